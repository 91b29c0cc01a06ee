# The service with Prometheus (scraping it, with the alert rules) and Grafana (datasource and
# dashboard provisioned from deploy/). Put a checkpoint at ${SAML_MODEL_DIR:-./runs/highway}/best.pt
# (saml train ... --out runs/highway), then `GRAFANA_ADMIN_PASSWORD=... docker compose up --build`:
# REST http://localhost:8000/docs, gRPC localhost:50051, Prometheus :9090, Grafana :3000.
# Every port is published on 127.0.0.1 only; SAML_BIND_ADDRESS=0.0.0.0 publishes them on every
# interface (put TLS and authentication in front first). Grafana has no anonymous access and no
# default admin password: compose refuses to start without GRAFANA_ADMIN_PASSWORD.
services:
  saml:
    build: .
    image: saml-service:latest
    command: ["serve", "--checkpoint", "/models/best.pt"]
    environment:
      SAML_HOST: 0.0.0.0
      SAML_HTTP_PORT: "8000"
      SAML_GRPC_PORT: "50051"
      SAML_GRACE_PERIOD_S: "10"
      SAML_LOG_LEVEL: info
    volumes:
      - ${SAML_MODEL_DIR:-./runs/highway}:/models:ro
    ports:
      - "${SAML_BIND_ADDRESS:-127.0.0.1}:8000:8000"
      - "${SAML_BIND_ADDRESS:-127.0.0.1}:50051:50051"
    stop_grace_period: 15s
    restart: unless-stopped

  prometheus:
    image: prom/prometheus:v2.53.0
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.retention.time=7d
    volumes:
      - ./deploy/prometheus/prometheus.yml:/etc/prometheus/prometheus.yml:ro
      - ./deploy/prometheus/alerts.yml:/etc/prometheus/alerts.yml:ro
    ports:
      - "${SAML_BIND_ADDRESS:-127.0.0.1}:9090:9090"
    depends_on:
      - saml
    restart: unless-stopped

  grafana:
    image: grafana/grafana:11.1.0
    environment:
      GF_AUTH_ANONYMOUS_ENABLED: "false"
      GF_USERS_ALLOW_SIGN_UP: "false"
      GF_SECURITY_ADMIN_PASSWORD: ${GRAFANA_ADMIN_PASSWORD:?set GRAFANA_ADMIN_PASSWORD for Grafana's admin user}
      GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH: /var/lib/grafana/dashboards/saml-service.json
    volumes:
      - ./deploy/grafana/provisioning:/etc/grafana/provisioning:ro
      - ./deploy/grafana/dashboards:/var/lib/grafana/dashboards:ro
    ports:
      - "${SAML_BIND_ADDRESS:-127.0.0.1}:3000:3000"
    depends_on:
      - prometheus
    restart: unless-stopped
