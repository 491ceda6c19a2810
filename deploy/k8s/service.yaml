apiVersion: v1
kind: Service
metadata:
  name: lagrangelab
  namespace: lagrangelab
  labels:
    app.kubernetes.io/name: lagrangelab
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: lagrangelab
  ports:
    - name: http
      port: 80
      targetPort: http
