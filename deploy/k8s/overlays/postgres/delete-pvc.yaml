# The model store is the database: no volume to claim.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: discern-models
$patch: delete
