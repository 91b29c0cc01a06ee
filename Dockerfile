# The SAML prediction service: REST on 8000, gRPC on 50051.
#   docker build -t saml .
#   docker run -p 8000:8000 -p 50051:50051 -v "$PWD/runs/highway:/models:ro" saml
# (or `docker compose up` with Prometheus and Grafana, see docker-compose.yml).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /app

# CPU torch first, from its own index: `pip install .` then finds torch==2.13.0 satisfied and
# never resolves it to a multi-GB CUDA build.
RUN pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu

COPY requirements/serve.lock ./requirements/
RUN pip install --require-hashes --no-deps -r requirements/serve.lock
COPY pyproject.toml README.md ./
COPY model ./model
COPY service ./service
COPY proto ./proto
# The gRPC code in service/_proto is generated from proto/ and checked in; the server only
# regenerates it (with grpcio-tools, a dev dependency) when it is stale.
RUN pip install --no-deps '.[serve]' && pip check && python -m service.codegen --check

RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin saml \
 && mkdir -p /models && chown saml:saml /models
USER saml

ENV SAML_HOST=0.0.0.0 \
    SAML_HTTP_PORT=8000 \
    SAML_GRPC_PORT=50051 \
    SAML_LOG_LEVEL=info \
    SAML_DOCS=false
EXPOSE 8000 50051

# Healthy = model loaded and warmed up (/readyz); the start period covers loading and warm-up.
# With SAML_TLS_CERT set the probe speaks HTTPS to loopback (the certificate names the service,
# not 127.0.0.1, so it is not verified here); /readyz needs no token.
HEALTHCHECK --interval=10s --timeout=3s --start-period=60s --retries=3 \
  CMD ["python", "-c", "import os, ssl, urllib.request; tls = bool(os.environ.get('SAML_TLS_CERT')); urllib.request.urlopen(('https' if tls else 'http') + '://127.0.0.1:%s/readyz' % os.environ.get('SAML_HTTP_PORT', '8000'), timeout=2, context=ssl._create_unverified_context() if tls else None)"]

# SIGTERM drains in-flight calls for SAML_GRACE_PERIOD_S (default 10 s) and exits 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["saml"]
CMD ["serve", "--checkpoint", "/models/best.pt"]
