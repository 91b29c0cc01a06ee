apiVersion: apps/v1
kind: Deployment
metadata:
  name: saml
spec:
  template:
    spec:
      containers:
        - name: saml
          env:
            - name: SAML_DOCS
              value: "true"
            - name: SAML_LOG_LEVEL
              value: debug
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: saml
spec:
  minReplicas: 1
  maxReplicas: 2
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: saml
spec:
  minAvailable: 0
