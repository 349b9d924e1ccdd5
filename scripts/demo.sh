#!/usr/bin/env bash
# README's demo command: installs what is missing, builds (Release), starts discern-server on its embedded
# defaults (a free port, a fresh model store), streams the project's synthetic recorded sequence through
# discern-client, prints the ranked structures per frame and writes overlays and an HTML report.
#   scripts/demo.sh [OUT_DIR]        (default: demo-out/ in the checkout)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-$PWD/demo-out}"
scripts/build.sh
mkdir -p "$out"
work=$(mktemp -d)
server_log="$work/server.log"
build/bin/discern-server --port 0 --model_store "$work/models.db" >"$server_log" 2>&1 &
server_pid=$!
cleanup() { kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT
port=""
for _ in $(seq 1 300); do
  port=$(sed -n 's/.*discern-server listening on [^:]*:\([0-9][0-9]*\).*/\1/p' "$server_log" | head -n 1)
  [ -n "$port" ] && break
  kill -0 "$server_pid" 2>/dev/null || { cat "$server_log"; echo "demo: the server exited" >&2; exit 1; }
  sleep 0.1
done
[ -n "$port" ] || { cat "$server_log"; echo "demo: the server did not report its port" >&2; exit 1; }
echo "demo: discern-server on 127.0.0.1:$port"
build/bin/discern-client --server "127.0.0.1:$port" --out "$out" --labels --overlays --report \
  stream synthetic --max-frames 15
echo
echo "demo: overlays in $out/overlays, report at $out/index.html"
