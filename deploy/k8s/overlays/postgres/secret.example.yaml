# The form of the Secret the PostgreSQL overlay reads (not applied by the kustomization: create your own,
#   kubectl create secret generic discern-postgres \
#     --from-literal=uri='postgresql://discern@discern-postgres:5432/discern?sslmode=prefer' \
#     --from-file=password=./discern-db-password [--from-file=ca.crt=./db-ca.crt]
# ). `uri` is a libpq URI without the password; `password` is the password alone; `ca.crt`, when present, is
# what sslrootcert= in the URI names (mounted at /etc/discern/postgres/ca.crt). The URI below reaches the
# StatefulSet of deploy/k8s/postgres; for a managed database use its host and sslmode=verify-full.
apiVersion: v1
kind: Secret
metadata:
  name: discern-postgres
  labels:
    app.kubernetes.io/name: discern
type: Opaque
stringData:
  uri: postgresql://discern@discern-postgres:5432/discern?sslmode=prefer
  password: change-me
