# Voluntary disruptions (node drains, upgrades) take at most one replica at
# a time; with minReplicas 2 one always serves.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: trajopt-server
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: trajopt-server
