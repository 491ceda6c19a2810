# The settings every worker pod reads (README, "Settings"); the secret ones are in secret.yaml.
apiVersion: v1
kind: ConfigMap
metadata:
  name: lagrangelab
  namespace: lagrangelab
data:
  LAGRANGELAB_HOST: "0.0.0.0"
  LAGRANGELAB_PORT: "8000"
  LAGRANGELAB_WARM: "1"  # /readyz waits for the built-in derivations
  LAGRANGELAB_LOG_FORMAT: json  # one object a line, for the cluster's log collector
  LAGRANGELAB_CACHE: /cache  # the derivation cache: an emptyDir of the pod (deployment.yaml)
  LAGRANGELAB_PUBLIC_ORIGINS: https://lab.example.edu  # the Ingress host, for the websockets
  # ingress-nginx's pods are the only clients of a worker: trust their X-Forwarded-For
  # (the cluster's pod network; narrow it to the controller's range if you can)
  LAGRANGELAB_FORWARDED_ALLOW_IPS: 10.0.0.0/8
  LAGRANGELAB_CHECK_WORKERS: "2"  # sandboxed checker processes per pod
