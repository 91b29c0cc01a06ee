apiVersion: serving.kserve.io/v1beta1
kind: InferenceService
metadata:
  name: saml
  annotations:
    serving.kserve.io/deploymentMode: RawDeployment
spec:
  predictor:
    minReplicas: 2
    maxReplicas: 20
    scaleMetric: cpu
    scaleTarget: 70
    containers:
      - name: kserve-container
        image: saml-service
        args: ["serve", "--checkpoint", "/mnt/models/model.pt", "--backend", "onnx",
               "--export-cache", "/tmp/exports", "--http-port", "8080", "--grpc-port", "8081"]
        env:
          - name: SAML_HOST
            value: "0.0.0.0"
          - name: SAML_DOCS
            value: "false"
          - name: STORAGE_URI  # KServe's storage initializer downloads it into /mnt/models
            value: "pvc://saml-models/highway"
        ports:
          - name: http1
            containerPort: 8080
            protocol: TCP
        resources:
          requests:
            cpu: "1"
            memory: 1Gi
          limits:
            cpu: "1"
            memory: 2Gi
        readinessProbe:
          httpGet:
            path: /readyz
            port: 8080
          periodSeconds: 5
        livenessProbe:
          httpGet:
            path: /healthz
            port: 8080
          periodSeconds: 10
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
          readOnlyRootFilesystem: true
          capabilities:
            drop: ["ALL"]
        volumeMounts:
          - name: tmp
            mountPath: /tmp
    volumes:
      - name: tmp
        emptyDir:
          sizeLimit: 256Mi
