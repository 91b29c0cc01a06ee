apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: saml
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app: saml
