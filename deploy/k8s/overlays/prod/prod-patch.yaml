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
            - name: SAML_TLS_CERT
              value: /etc/saml/tls/tls.crt
            - name: SAML_TLS_KEY
              value: /etc/saml/tls/tls.key
            - name: SAML_TLS_CLIENT_CA
              value: /etc/saml/tls/ca.crt
            - name: SAML_AUTH_TOKEN_FILE
              value: /etc/saml/tokens/tokens
            - name: SAML_RATE_LIMIT
              value: "200"
            - name: SAML_RATE_BURST
              value: "400"
          # Kubernetes' gRPC probes speak plain text only: with TLS the start-up probe is HTTPS.
          startupProbe:
            grpc: null
            httpGet:
              path: /healthz
              port: http
              scheme: HTTPS
          readinessProbe:
            httpGet:
              scheme: HTTPS
          livenessProbe:
            httpGet:
              scheme: HTTPS
          volumeMounts:
            - name: tls
              mountPath: /etc/saml/tls
              readOnly: true
            - name: tokens
              mountPath: /etc/saml/tokens
              readOnly: true
      volumes:
        - name: tls
          secret:
            secretName: saml-tls
            defaultMode: 0440
        - name: tokens
          secret:
            secretName: saml-tokens
            defaultMode: 0440
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: saml
spec:
  minReplicas: 3
  maxReplicas: 40
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: saml
spec:
  minAvailable: 2
---
apiVersion: monitoring.coreos.com/v1
kind: ServiceMonitor
metadata:
  name: saml
spec:
  endpoints:
    - port: http
      path: /metrics
      interval: 15s
      scrapeTimeout: 5s
      scheme: https
      tlsConfig:
        ca:
          secret:
            name: saml-tls
            key: ca.crt
        serverName: saml
