apiVersion: apps/v1
kind: Deployment
metadata:
  name: saml
spec:
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app: saml
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app: saml
    spec:
      # longer than the preStop pause (5 s) plus the drain (SAML_GRACE_PERIOD_S = 10 s)
      terminationGracePeriodSeconds: 30
      automountServiceAccountToken: false
      enableServiceLinks: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: saml
          image: saml-service
          imagePullPolicy: IfNotPresent
          args: ["serve", "--checkpoint", "/models/model.pt", "--backend", "onnx",
                 "--export-cache", "/tmp/exports"]
          env:
            - name: SAML_HOST
              value: "0.0.0.0"
            - name: SAML_GRACE_PERIOD_S
              value: "10"
            - name: SAML_WORKERS
              value: "1"
            - name: SAML_INTRA_OP_THREADS
              value: "1"
            - name: SAML_DOCS
              value: "false"
            - name: SAML_GRPC_MAX_CONNECTION_AGE_S
              value: "600"  # behind a balancer: connections rebalance over new replicas
          ports:
            - name: http
              containerPort: 8000
              protocol: TCP
            - name: grpc
              containerPort: 50051
              protocol: TCP
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              cpu: "1"
              memory: 2Gi
          startupProbe:  # loading, exporting and warming the model up
            grpc:
              port: 50051
              service: saml.v1.MotionForecaster
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          lifecycle:
            preStop:  # let the endpoints controller take the pod out of the Service first
              sleep:
                seconds: 5
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            privileged: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: models
              mountPath: /models
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: models
          persistentVolumeClaim:
            claimName: saml-models
            readOnly: true
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi
