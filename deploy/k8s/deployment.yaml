# discern-server replicas. Configuration is by environment: the server reads FLAGS_<flag> variables through
# abseil's --tryfromenv (see deploy/Containerfile), so every server flag can be set here without a config file.
# The values that must agree with the server and the image are checked offline by tests/deploy/k8s_check.py.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: discern
  labels:
    app.kubernetes.io/name: discern
    app.kubernetes.io/component: server
spec:
  replicas: 2  # the HorizontalPodAutoscaler (hpa.yaml) takes over from here
  selector:
    matchLabels:
      app.kubernetes.io/name: discern
      app.kubernetes.io/component: server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: discern
        app.kubernetes.io/component: server
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      # The server's shutdown grace (FLAGS_shutdown_grace_s below) plus a 5 s margin for closing the store and
      # exiting: SIGTERM stops accepting, in-flight frames finish, then the process exits by itself.
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001  # the model store volume becomes writable by the image's discern user
        seccompProfile:
          type: RuntimeDefault
      # All replicas share the one ReadWriteOnce model store volume (pvc.yaml), so they must run on the node
      # that has it mounted. docs/deploy.md explains what this means for registrations.
      affinity:
        podAffinity:
          requiredDuringSchedulingIgnoredDuringExecution:
            - labelSelector:
                matchLabels:
                  app.kubernetes.io/name: discern
                  app.kubernetes.io/component: server
              topologyKey: kubernetes.io/hostname
      containers:
        - name: discern-server
          image: localhost/discern:0.1.0
          imagePullPolicy: IfNotPresent
          env:
            - name: FLAGS_host
              value: "0.0.0.0"
            - name: FLAGS_port
              value: "50051"
            - name: FLAGS_metrics_host
              value: "0.0.0.0"
            - name: FLAGS_metrics_port
              value: "9464"
            - name: FLAGS_model_store
              value: /var/lib/discern/models.db
            - name: FLAGS_shutdown_grace_s
              value: "10"
            # Every client connection gets a GOAWAY after 5 minutes (+-10 % jitter): the client reconnects
            # by itself and re-resolves the headless Service, so connected clients spread onto pods the HPA
            # added. Open streams run on until they end (grace -1); only new calls use the new connection.
            - name: FLAGS_max_connection_age_s
              value: "300"
            - name: FLAGS_max_connection_age_grace_s
              value: "-1"
            - name: FLAGS_worker_threads
              value: "2"
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9464
              protocol: TCP
          # Kubernetes' own gRPC probes (1.24+) call grpc.health.v1.Health/Check; service "" is the whole
          # server, which reports SERVING only once the model store is open and the models are loaded.
          startupProbe:
            grpc:
              port: 50051
              service: ""
            periodSeconds: 2
            failureThreshold: 60  # up to 2 minutes to open the store and index the models
          readinessProbe:
            grpc:
              port: 50051
              service: ""
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
              service: ""
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: models
              mountPath: /var/lib/discern
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: models
          persistentVolumeClaim:
            claimName: discern-models
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
