host: 0.0.0.0
port: 50051
metrics_port: 9090
model_store: /var/lib/discern/models.db
worker_threads: 2
max_streams: 16
max_receive_message_bytes: 16777216
auth_tokens: [abc, def]
shutdown_grace_s: 5.5
log_level: warning
