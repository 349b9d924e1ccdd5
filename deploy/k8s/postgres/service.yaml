# The database's stable name for the discern pods: discern-postgres:5432 (the host in the overlay's URI).
apiVersion: v1
kind: Service
metadata:
  name: discern-postgres
  labels:
    app.kubernetes.io/name: discern
    app.kubernetes.io/component: postgres
spec:
  selector:
    app.kubernetes.io/name: discern
    app.kubernetes.io/component: postgres
  ports:
    - name: postgres
      port: 5432
      targetPort: postgres
      protocol: TCP
