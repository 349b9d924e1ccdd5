# A PostgreSQL 15 for discern's model store, for clusters without a managed database:
#   kubectl create secret generic discern-postgres-admin --from-file=password=./discern-db-password
#   kubectl apply -k deploy/k8s/postgres
# One instance with its data on a ReadWriteOnce volume (no replication: for high availability use a managed
# database or an operator). The discern pods reach it as discern-postgres:5432 (overlays/postgres).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - statefulset.yaml
  - service.yaml
