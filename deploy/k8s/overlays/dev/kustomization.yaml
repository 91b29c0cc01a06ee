# One replica, plain text, no tokens, /docs on: a developer's namespace.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: saml-dev
resources:
  - ../../base
replicas:
  - name: saml
    count: 1
patches:
  - path: dev-patch.yaml
