#!/bin/sh
# Runs a script of tests/node with node (DISCERN_NODE, else the node on PATH): run_with_node.sh SCRIPT ARGS...
# Without node it says so and exits 77, which ctest counts as skipped (SKIP_RETURN_CODE).
node="${DISCERN_NODE:-$(command -v node)}"
if [ -z "$node" ]; then
  echo "skipped: node not found (scripts/install_deps.sh installs it)"
  exit 77
fi
exec "$node" "$@"
