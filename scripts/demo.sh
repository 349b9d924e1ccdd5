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
source scripts/local_server.sh
cleanup() { stop_local_server; rm -rf "$work"; }
trap cleanup EXIT
start_local_server "$work" demo
echo "demo: discern-server on 127.0.0.1:$port"
build/bin/discern-client --server "127.0.0.1:$port" --out "$out" --labels --overlays --report \
  stream synthetic --max-frames 15
echo
echo "demo: overlays in $out/overlays, report at $out/index.html"
