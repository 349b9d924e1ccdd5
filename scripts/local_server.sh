# Sourced by scripts/demo.sh and scripts/bench.sh: starts build/bin/discern-server on a free loopback port with a
# fresh model store in WORK_DIR, and sets server_pid and port (the port the server reports).
#   start_local_server WORK_DIR NAME      NAME prefixes the error messages
#   stop_local_server
start_local_server() {
  local work="$1" name="$2"
  build/bin/discern-server --port 0 --model_store "$work/models.db" >"$work/server.log" 2>&1 &
  server_pid=$!
  port=""
  for _ in $(seq 1 300); do
    port=$(sed -n 's/.*discern-server listening on [^:]*:\([0-9][0-9]*\).*/\1/p' "$work/server.log" | head -n 1)
    [ -n "$port" ] && return 0
    kill -0 "$server_pid" 2>/dev/null || { cat "$work/server.log"; echo "$name: the server exited" >&2; exit 1; }
    sleep 0.1
  done
  cat "$work/server.log"
  echo "$name: the server did not report its port" >&2
  exit 1
}

stop_local_server() {
  kill "$server_pid" 2>/dev/null || true
  wait "$server_pid" 2>/dev/null || true
}
