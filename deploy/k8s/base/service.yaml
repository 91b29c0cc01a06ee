apiVersion: v1
kind: Service
metadata:
  name: saml
  labels:
    app: saml
spec:
  type: ClusterIP
  selector:
    app: saml
  ports:
    - name: http
      port: 8000
      targetPort: http
      protocol: TCP
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
