apiVersion: 1
providers:
  - name: saml
    folder: SAML
    type: file
    disableDeletion: true
    allowUiUpdates: false
    options:
      path: /var/lib/grafana/dashboards
