# Scales the Deployment on CPU: the analyses are CPU-bound (2 worker threads per pod by default), so CPU use
# relative to the 1-CPU request is the load signal. Scale-down waits 5 minutes so that streams are not cut
# off by short lulls.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: discern
  labels:
    app.kubernetes.io/name: discern
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: discern
  minReplicas: 2
  maxReplicas: 6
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
