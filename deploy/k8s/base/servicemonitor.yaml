apiVersion: monitoring.coreos.com/v1
kind: ServiceMonitor
metadata:
  name: saml
spec:
  selector:
    matchLabels:
      app: saml
  endpoints:
    - port: http
      path: /metrics
      interval: 15s
      scrapeTimeout: 5s
