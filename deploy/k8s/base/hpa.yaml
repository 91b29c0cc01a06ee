# CPU and the in-flight requests per pod (saml_requests_in_flight, served to the HPA by
# prometheus-adapter: prometheus-adapter-rules.yaml).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: saml
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: saml
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
    - type: Pods
      pods:
        metric:
          name: saml_requests_in_flight
        target:
          type: AverageValue
          averageValue: "4"
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
