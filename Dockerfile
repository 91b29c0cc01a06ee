# Minimal image; the service issue completes it (non-root user, healthcheck, ports).
FROM python:3.11-slim
WORKDIR /app
COPY pyproject.toml README.md ./
COPY model ./model
COPY service ./service
RUN pip install --no-cache-dir torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu \
 && pip install --no-cache-dir '.[sim]'
ENTRYPOINT ["saml"]
CMD ["--help"]
