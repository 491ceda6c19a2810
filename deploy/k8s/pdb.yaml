# A node drain takes one worker at a time: its students' pages rebuild their sessions
# elsewhere while the others carry on.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: lagrangelab
  namespace: lagrangelab
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: lagrangelab
