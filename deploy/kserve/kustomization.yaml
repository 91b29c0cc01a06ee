# The SAML service as a KServe custom predictor: `kubectl apply -k deploy/kserve`. KServe's
# own router talks to the container's HTTP port; the Open Inference Protocol routes are not
# served yet (issue 15, item 1), so the v1 API (/predict, /readyz) is what it exposes.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - inferenceservice.yaml
images:
  - name: saml-service
    newName: ghcr.io/saml-forecasting/saml-service
    newTag: "0.1.0"
