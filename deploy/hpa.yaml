# The solver is CPU-bound and the service stateless: scale the replicas on CPU.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: smoothpath
  labels:
    app.kubernetes.io/name: smoothpath
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: smoothpath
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
