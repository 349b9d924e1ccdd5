# The model store: one SQLite file (WAL mode) at /var/lib/discern/models.db. ReadWriteOnce on a node-local
# or block-backed volume: SQLite's WAL needs a local file system, never NFS or other network file systems.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: discern-models
  labels:
    app.kubernetes.io/name: discern
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 1Gi
