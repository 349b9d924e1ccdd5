# Headless: DNS returns one A record per ready pod, so gRPC clients balance across replicas themselves
# (dns:///discern.<namespace>.svc.cluster.local:50051 with the round_robin policy; discern-client does this
# with --server). A ClusterIP service would pin each long-lived HTTP/2 connection, and so each stream, to one pod.
apiVersion: v1
kind: Service
metadata:
  name: discern
  labels:
    app.kubernetes.io/name: discern
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: discern
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
    - name: metrics
      port: 9464
      targetPort: metrics
      protocol: TCP
