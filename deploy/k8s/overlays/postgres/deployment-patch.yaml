# Strategic-merge patch of the base Deployment for a PostgreSQL model store (checked offline by
# tests/deploy/k8s_check.py, which renders the overlay itself).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: discern
spec:
  template:
    spec:
      # No shared volume, so no reason to pack the replicas onto one node: drop the base's podAffinity and
      # spread them over the nodes where the scheduler can.
      affinity: null
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: discern
              app.kubernetes.io/component: server
      containers:
        - name: discern-server
          env:
            # A libpq URI, e.g. postgresql://discern@db.example.internal:5432/discern?sslmode=verify-full&sslrootcert=/etc/discern/postgres/ca.crt
            - name: FLAGS_model_store
              value: null
              valueFrom:
                secretKeyRef:
                  name: discern-postgres
                  key: uri
            # The password as a file (not in the URI, so it is not in the pod's environment or its logs).
            - name: FLAGS_model_store_password_file
              value: /etc/discern/postgres/password
          volumeMounts:
            - mountPath: /var/lib/discern
              $patch: delete
            - name: postgres
              mountPath: /etc/discern/postgres
              readOnly: true
      volumes:
        - name: models
          $patch: delete
        - name: postgres
          secret:
            secretName: discern-postgres
            defaultMode: 0440  # readable through the pod's fsGroup
