# Replace the values (or create it yourself and drop this file from kustomization.yaml):
#   kubectl -n lagrangelab create secret generic lagrangelab \
#     --from-literal=LAGRANGELAB_DATABASE_URL='postgresql://lab:…@db.example.internal/lab?sslmode=require' \
#     --from-literal=LAGRANGELAB_INSTRUCTOR_TOKEN="$(openssl rand -hex 24)"
# The database is a managed PostgreSQL (Cloud SQL, RDS, Azure Database, a CloudNativePG
# cluster): every worker pod shares it; the pods migrate its schema at start-up, one at a
# time (an advisory lock).
apiVersion: v1
kind: Secret
metadata:
  name: lagrangelab
  namespace: lagrangelab
type: Opaque
stringData:
  LAGRANGELAB_DATABASE_URL: postgresql://lagrangelab:CHANGE-ME@db.example.internal:5432/lagrangelab?sslmode=require&connect_timeout=5
  LAGRANGELAB_INSTRUCTOR_TOKEN: CHANGE-ME
