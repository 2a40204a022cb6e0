# Transform queries are CPU-bound; replicas are independent, so CPU is the
# scaling signal. A new pod serves once its init container has warmed its
# cache from the content volume, so scale-up lags by that time.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: dsond
  labels:
    app.kubernetes.io/name: dsond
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
