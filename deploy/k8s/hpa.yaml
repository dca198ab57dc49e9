# Planning is CPU-bound (one worker thread per core), so CPU utilization
# against the 2-core request tracks load. A queue-based signal
# (trajopt_queue_depth through prometheus-adapter) would react earlier; it
# needs a custom-metrics adapter this manifest does not assume.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: trajopt-server
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: trajopt-server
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
      # Plans last seconds; avoid flapping on bursty load.
      stabilizationWindowSeconds: 300
