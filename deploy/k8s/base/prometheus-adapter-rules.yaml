# Rules for prometheus-adapter (its chart's `rules.custom`, or this ConfigMap mounted as its
# --config): serves saml_requests_in_flight per pod to the custom metrics API the HPA reads.
apiVersion: v1
kind: ConfigMap
metadata:
  name: saml-prometheus-adapter-rules
data:
  config.yaml: |
    rules:
      - seriesQuery: 'saml_requests_in_flight{namespace!="",pod!=""}'
        resources:
          overrides:
            namespace: {resource: "namespace"}
            pod: {resource: "pod"}
        name:
          matches: "^saml_requests_in_flight$"
          as: "saml_requests_in_flight"
        metricsQuery: 'sum(<<.Series>>{<<.LabelMatchers>>}) by (<<.GroupBy>>)'
