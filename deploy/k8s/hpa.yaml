# Transform queries are CPU-bound; read replicas are independent, so CPU is
# the scaling signal. A new replica serves once its init container has
# fetched the writer's snapshot, so scale-up lags by that download (about
# the cache's size at the cluster's network speed), not by an ingest.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: dsond
  labels:
    app.kubernetes.io/name: dsond
    app.kubernetes.io/component: replica
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: dsond
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 1
          periodSeconds: 60
