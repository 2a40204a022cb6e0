apiVersion: v1
kind: Service
metadata:
  name: dsond
  labels:
    app.kubernetes.io/name: dsond
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: dsond
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
