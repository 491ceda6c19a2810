# More pods as the class arrives. A scale-down moves students (their sessions restart on
# another pod), so it is slow; a scale-up is quick.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: lagrangelab
  namespace: lagrangelab
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: lagrangelab
  minReplicas: 4
  maxReplicas: 120
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 0
      policies:
        - type: Percent
          value: 100
          periodSeconds: 30
    scaleDown:
      stabilizationWindowSeconds: 1800
      policies:
        - type: Pods
          value: 1
          periodSeconds: 300
