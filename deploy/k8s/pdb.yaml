# Voluntary disruptions (node drains, upgrades) leave at least one replica.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: dsond
  labels:
    app.kubernetes.io/name: dsond
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: dsond
