# Voluntary disruptions (node drains, upgrades) leave at least one read
# replica. The writer has none: while it is away, replicas serve what they
# have and catch up when it is back.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: dsond
  labels:
    app.kubernetes.io/name: dsond
    app.kubernetes.io/component: replica
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: dsond
      app.kubernetes.io/component: replica
