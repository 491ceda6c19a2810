# Lagrange Lab on Kubernetes: `kubectl apply -k deploy/k8s/` (docs/deploy.md, "A cluster for
# 5,000"). Edit the host (ingress.yaml, configmap.yaml), the image (deployment.yaml) and the
# secret (secret.yaml) first. PostgreSQL is a managed service outside the cluster.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: lagrangelab
labels:
  - pairs:
      app.kubernetes.io/part-of: lagrangelab
resources:
  - namespace.yaml
  - configmap.yaml
  - secret.yaml
  - deployment.yaml
  - service.yaml
  - ingress.yaml
  - pdb.yaml
  - hpa.yaml
