# The read replicas, for every query. Writes go to dsond-writer
# (service-writer.yaml): a replica answers them 405 read-only.
apiVersion: v1
kind: Service
metadata:
  name: dsond
  labels:
    app.kubernetes.io/name: dsond
    app.kubernetes.io/component: replica
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: dsond
    app.kubernetes.io/component: replica
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
