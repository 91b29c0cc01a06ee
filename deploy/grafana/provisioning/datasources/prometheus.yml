# The dashboards reference this datasource by its fixed uid (never ${DS_PROMETHEUS}).
apiVersion: 1
datasources:
  - name: Prometheus
    uid: saml-prometheus
    type: prometheus
    access: proxy
    url: http://prometheus:9090
    isDefault: true
    editable: false
    jsonData:
      timeInterval: 5s
