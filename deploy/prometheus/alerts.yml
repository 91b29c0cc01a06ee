# Alert rules of the SAML service. The latency budget is the paper's 21 ms per scene; the request
# histogram has a bucket edge at 0.021 s and the service counts budget misses itself
# (saml_latency_budget_miss_total, forecasting endpoints only).
groups:
  - name: saml-service
    rules:
      - alert: SamlLatencyBudgetMisses
        expr: |
          sum by (transport) (rate(saml_latency_budget_miss_total[5m]))
            / sum by (transport) (rate(saml_request_duration_seconds_count{endpoint=~"/predict|Predict|StreamPredict|/v2/models/saml/infer|ModelInfer"}[5m]))
            > 0.01
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "More than 1% of {{ $labels.transport }} forecasts miss the 21 ms budget"
          description: "{{ $value | humanizePercentage }} of {{ $labels.transport }} forecasts took longer than the latency budget over 5 minutes."

      - alert: SamlP99LatencyOverBudget
        expr: |
          histogram_quantile(0.99, sum by (le, transport) (
            rate(saml_request_duration_seconds_bucket{endpoint=~"/predict|Predict|StreamPredict|/v2/models/saml/infer|ModelInfer"}[5m])))
            > 0.021
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "p99 {{ $labels.transport }} forecast latency above 21 ms"
          description: "p99 is {{ $value | humanizeDuration }} over 5 minutes."

      - alert: SamlTailEventSpike
        expr: |
          sum by (category) (rate(saml_tail_events_total[5m]))
            > 3 * sum by (category) (rate(saml_tail_events_total[1h] offset 5m))
          and sum by (category) (rate(saml_tail_events_total[5m])) > 0.1
        for: 5m
        labels:
          severity: info
        annotations:
          summary: "Tail events ({{ $labels.category }}) at 3x their hourly rate"
          description: "{{ $value }} tail events/s of category {{ $labels.category }}: the traffic is unusually hard (or the input drifted)."

      - alert: SamlServerErrors
        expr: |
          sum(rate(saml_errors_total{code=~"5..|INTERNAL|UNAVAILABLE|RESOURCE_EXHAUSTED|DEADLINE_EXCEEDED"}[5m]))
            / sum(rate(saml_request_duration_seconds_count{endpoint=~"/predict|Predict|StreamPredict|/v2/models/saml/infer|ModelInfer"}[5m]))
            > 0.01
        for: 5m
        labels:
          severity: critical
        annotations:
          summary: "More than 1% of forecasts fail on the server side"
          description: "{{ $value | humanizePercentage }} of forecasts answered 503 / INTERNAL / UNAVAILABLE / RESOURCE_EXHAUSTED / DEADLINE_EXCEEDED (client hang-ups are saml_client_disconnects_total, not errors)."

      - alert: SamlNotReady
        expr: saml_model_ready == 0 or up{job="saml"} == 0
        for: 2m
        labels:
          severity: critical
        annotations:
          summary: "The SAML service is down or its model is not ready"
          description: "Scrape of {{ $labels.instance }}: model not loaded/warmed, or the target is down."
