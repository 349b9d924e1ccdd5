# PostgreSQL 15 (the official image) with its data directory on a ReadWriteOnce volume per pod. The user
# `discern` owns the database `discern`; its password comes from the Secret discern-postgres-admin (key
# password), the same password the discern pods read from discern-postgres (overlays/postgres). discern-server
# creates and migrates its tables itself on first start.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: discern-postgres
  labels:
    app.kubernetes.io/name: discern
    app.kubernetes.io/component: postgres
spec:
  serviceName: discern-postgres
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: discern
      app.kubernetes.io/component: postgres
  template:
    metadata:
      labels:
        app.kubernetes.io/name: discern
        app.kubernetes.io/component: postgres
    spec:
      terminationGracePeriodSeconds: 60  # a clean shutdown checkpoints; a killed one replays WAL at start
      securityContext:
        runAsNonRoot: true
        runAsUser: 999  # the image's postgres user
        runAsGroup: 999
        fsGroup: 999
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: postgres
          image: postgres:15-bookworm
          imagePullPolicy: IfNotPresent
          env:
            - name: POSTGRES_USER
              value: discern
            - name: POSTGRES_DB
              value: discern
            - name: POSTGRES_PASSWORD_FILE
              value: /etc/discern/postgres-admin/password
            # A subdirectory: the volume's root holds lost+found on many file systems, which initdb refuses.
            - name: PGDATA
              value: /var/lib/postgresql/data/pgdata
          args:
            # discern's registrations rely on durable commits: keep PostgreSQL's defaults explicit.
            - -c
            - fsync=on
            - -c
            - synchronous_commit=on
            - -c
            - max_connections=200  # each discern pod holds up to 5 (4 for calls, 1 listening)
          ports:
            - name: postgres
              containerPort: 5432
              protocol: TCP
          readinessProbe:
            exec:
              command: ["pg_isready", "-U", "discern", "-d", "discern", "-h", "127.0.0.1"]
            periodSeconds: 5
            timeoutSeconds: 3
          livenessProbe:
            exec:
              command: ["pg_isready", "-U", "discern", "-d", "discern", "-h", "127.0.0.1"]
            initialDelaySeconds: 30
            periodSeconds: 10
            timeoutSeconds: 5
          resources:
            requests:
              cpu: 250m
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /var/lib/postgresql/data
            - name: admin
              mountPath: /etc/discern/postgres-admin
              readOnly: true
            - name: run
              mountPath: /var/run/postgresql
      volumes:
        - name: admin
          secret:
            secretName: discern-postgres-admin
            defaultMode: 0440  # readable through the pod's fsGroup
        - name: run
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: data
        labels:
          app.kubernetes.io/name: discern
          app.kubernetes.io/component: postgres
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 10Gi
