# The SAML service on plain Kubernetes: `kubectl apply -k deploy/k8s/overlays/prod` (or dev).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/name: saml
      app.kubernetes.io/part-of: saml-forecasting
    includeSelectors: false
resources:
  - deployment.yaml
  - service.yaml
  - hpa.yaml
  - pdb.yaml
  - networkpolicy.yaml
  - servicemonitor.yaml
  - prometheus-adapter-rules.yaml
images:
  - name: saml-service
    newName: ghcr.io/saml-forecasting/saml-service
    newTag: "0.1.0"
