#!/usr/bin/env bash
# The local multi-replica recipe of docs/deploy.md, run as written: three discern-server processes, each with
# its own model store, and discern-client's client-side round-robin over `--server a,b,c`.
# Checks (one line each, then "N passed, N failed"):
#   - a stream through the comma list gets every result, counted by the replicas' metrics endpoints;
#   - with a store each, a model registered through the list is stored by exactly one replica, and only that
#     replica lists it (docs/deploy.md, "How replicas share object models": replicas share models by sharing a
#     store);
#   - two servers on one store file: a model registered through one is recognised by the other within seconds
#     without a restart (live reload; tests/deploy/replicas_test.cc measures it, and runs PostgreSQL too).
# Usage: multi_replica_test.sh DISCERN_SERVER DISCERN_CLIENT
set -euo pipefail
SERVER_BIN=$1
CLIENT_BIN=$2
WORK=$(mktemp -d "${TMPDIR:-/tmp}/discern_multi_replica.XXXXXX")
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  rm -rf "$WORK"
}
trap cleanup EXIT
pass=0
fail=0
check() {
  local what=$1
  shift
  if "$@"; then
    echo "ok   - $what"
    pass=$((pass + 1))
  else
    echo "FAIL - $what"
    fail=$((fail + 1))
  fi
}

# Three replicas on free ports (--port 0 / --metrics_port 0 print the ports they chose).
addresses=()
metrics=()
for i in 1 2 3; do
  "$SERVER_BIN" --port 0 --metrics_port 0 --model_store "$WORK/replica$i.db" \
    >"$WORK/replica$i.out" 2>"$WORK/replica$i.log" &
  pids+=($!)
done
for i in 1 2 3; do
  for _ in $(seq 1 600); do  # up to 60 s each: a loaded CI machine starts slowly
    grep -q "metrics on" "$WORK/replica$i.out" 2>/dev/null && break
    kill -0 "${pids[$((i - 1))]}" 2>/dev/null || break
    sleep 0.1
  done
  address=$(sed -n 's/^discern-server listening on //p' "$WORK/replica$i.out")
  metrics_address=$(sed -n 's/^discern-server metrics on //p' "$WORK/replica$i.out")
  if [ -z "$address" ] || [ -z "$metrics_address" ]; then
    echo "FAIL - replica $i did not start:"
    cat "$WORK/replica$i.log"
    exit 1
  fi
  addresses+=("$address")
  metrics+=("$metrics_address")
done
list=$(IFS=,; echo "${addresses[*]}")
echo "replicas: $list"

requests() {  # requests <metrics host:port>: the replica's StreamAnalyze count
  python3 - "http://$1/metrics" <<'PY'
import sys, urllib.request
text = urllib.request.urlopen(sys.argv[1], timeout=10).read().decode()
print(int(sum(float(l.rsplit(" ", 1)[1]) for l in text.splitlines()
              if l.startswith("discern_requests_total{") and 'method="StreamAnalyze"' in l)))
PY
}

# The recipe's stream through the comma list: every frame answered. That the client spreads concurrent streams
# over all replicas is tested by the client's own ClientRoundRobin.EveryReplicaReceivesStreams
# (tests/client/client_e2e_test.cc); here the per-replica counts are printed for the record.
FRAMES=3
"$CLIENT_BIN" --server "$list" --pipeline tabletop --out "$WORK/out" stream "synthetic:$FRAMES" --rate max \
  >"$WORK/stream.out" 2>&1 || { cat "$WORK/stream.out"; exit 1; }
results=$(ls "$WORK"/out/*.json | wc -l)
check "a stream through --server a,b,c gets every result ($results of $FRAMES)" test "$results" -eq "$FRAMES"
counts=()
for i in 1 2 3; do counts+=("$(requests "${metrics[$((i - 1))]}")"); done
total=$((counts[0] + counts[1] + counts[2]))
echo "StreamAnalyze requests per replica: ${counts[*]}"
check "the replicas counted those frames between them ($total)" test "$total" -ge "$FRAMES"

# A registration through the list goes to one replica; the others never see it.
"$CLIENT_BIN" synth "$WORK/synth" --frames 1 >/dev/null
"$CLIENT_BIN" --server "$list" register --label shared-or-not --image "$(ls "$WORK"/synth/rgb/*.png | head -n1)" \
  >"$WORK/register.out" 2>&1 || { cat "$WORK/register.out"; exit 1; }
listed() {  # listed <address> <label>: the number of models with that label the replica lists
  "$CLIENT_BIN" --server "$1" objects list --label "$2" --json |
    python3 -c "import json, sys; print(len(json.load(sys.stdin).get('models', [])))"
}
gauge() {  # gauge <metrics host:port> <name>: a gauge's value
  python3 - "http://$1/metrics" "$2" <<'PY'
import sys, urllib.request
text = urllib.request.urlopen(sys.argv[1], timeout=10).read().decode()
print(int(sum(float(l.rsplit(" ", 1)[1]) for l in text.splitlines() if l.split(" ")[0].split("{")[0] == sys.argv[2])))
PY
}
holders=0
holder=0
for i in 1 2 3; do
  if [ "$(listed "${addresses[$((i - 1))]}" shared-or-not)" -gt 0 ]; then
    holders=$((holders + 1))
    holder=$i
  fi
done
check "the registered model is held by exactly one replica ($holders of 3)" test "$holders" -eq 1

# Two servers on one store file (what the Kubernetes Deployment's replicas do on their shared volume): the
# second loads the models it finds at start; a model registered later through the first is listed by both and,
# by live reload, recognised by both (discern_models) without a restart.
if [ "$holder" -gt 0 ]; then
  "$SERVER_BIN" --port 0 --metrics_port 0 --model_store "$WORK/replica$holder.db" \
    >"$WORK/shared.out" 2>"$WORK/shared.log" &
  pids+=($!)
  for _ in $(seq 1 600); do
    grep -q "metrics on" "$WORK/shared.out" 2>/dev/null && break
    sleep 0.1
  done
  shared=$(sed -n 's/^discern-server listening on //p' "$WORK/shared.out")
  shared_metrics=$(sed -n 's/^discern-server metrics on //p' "$WORK/shared.out")
  check "a second server on the same store file loaded the model at start" \
    test "$(gauge "$shared_metrics" discern_models)" -eq 1
  "$CLIENT_BIN" --server "${addresses[$((holder - 1))]}" register --label registered-later \
    --image "$(ls "$WORK"/synth/rgb/*.png | head -n1)" >>"$WORK/register.out" 2>&1
  check "it lists a model registered later through the first server" test "$(listed "$shared" registered-later)" -eq 1
  shared_models=0
  for _ in $(seq 1 50); do  # live reload: SQLite's change counter is read every 200 ms
    shared_models=$(gauge "$shared_metrics" discern_models)
    [ "$shared_models" -eq 2 ] && break
    sleep 0.1
  done
  first_models=$(gauge "${metrics[$((holder - 1))]}" discern_models)
  check "and both recognise it without a restart (discern_models $first_models and $shared_models)" \
    test "$first_models" -eq 2 -a "$shared_models" -eq 2
  revisions="$(gauge "${metrics[$((holder - 1))]}" discern_model_store_revision) $(gauge "$shared_metrics" discern_model_store_revision)"
  check "at the same store revision ($revisions)" test "${revisions% *}" -eq "${revisions#* }"
fi

echo "multi_replica: $pass passed, $fail failed"
test "$fail" -eq 0
