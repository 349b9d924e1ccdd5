# discern on a PostgreSQL model store: kubectl apply -k deploy/k8s/overlays/postgres
# The base (deploy/k8s: the SQLite single-node layout) less what a shared database makes unnecessary: the
# ReadWriteOnce volume and the affinity that kept every replica on the node mounting it. The replicas spread
# over the nodes instead, and every one reads and writes the same database, seeing the others' registrations
# and deletions within a second (live reload, docs/deploy.md).
#
# Before applying, create the Secret the pods read the database's address and password from (never commit
# it): secret.example.yaml shows its form, for a managed PostgreSQL or the StatefulSet in deploy/k8s/postgres.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ../..
patches:
  - path: deployment-patch.yaml
  - path: delete-pvc.yaml
