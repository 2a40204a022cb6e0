# The writer, for writes (uploads, bundles, scans) and for the replicas'
# snapshots and change feed (DSOND_FOLLOW in deployment.yaml names it).
apiVersion: v1
kind: Service
metadata:
  name: dsond-writer
  labels:
    app.kubernetes.io/name: dsond
    app.kubernetes.io/component: writer
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: dsond
    app.kubernetes.io/component: writer
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
