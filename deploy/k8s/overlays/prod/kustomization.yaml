# Three replicas or more, TLS (Secret saml-tls: tls.crt, tls.key, ca.crt for mutual TLS on
# gRPC), bearer tokens (Secret saml-tokens: key "tokens", one a line) and per-client limits.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: saml
resources:
  - ../../base
replicas:
  - name: saml
    count: 3
patches:
  - path: prod-patch.yaml
