# Prometheus for the SAML service (docker-compose.yml mounts this file and alerts.yml).
global:
  scrape_interval: 5s
  evaluation_interval: 15s

rule_files:
  - /etc/prometheus/alerts.yml

scrape_configs:
  - job_name: saml
    metrics_path: /metrics
    static_configs:
      - targets: ["saml:8000"]
        labels:
          service: saml
