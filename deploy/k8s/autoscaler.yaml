# More replicas when recognition keeps their CPUs busy.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: affordd-replica
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: affordd-replica
  minReplicas: 2
  maxReplicas: 8
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
