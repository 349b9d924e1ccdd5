#!/usr/bin/env bash
# The container test (docs/deploy.md): builds deploy/Containerfile with buildah and runs the image
# with podman, for real, then talks to it from the host's discern-client:
#   1. health: `discern-client health` from the host, and the image's own HEALTHCHECK (podman healthcheck run);
#   2. streaming: the synthetic sequence through StreamAnalyze, every frame answered, results written;
#   3. persistence: a model registered, the container restarted (same volume), the model listed again;
#   4. the container runs as the non-root user and stops cleanly on SIGTERM within the grace period;
#   5. PostgreSQL: two containers of the image on one PostgreSQL 15 started on the host (initdb + pg_ctl from
#      Debian's postgresql package, as an unprivileged user, password authentication over TCP with the
#      password in a file mounted into the containers): a model registered through one is recognised by the
#      other without a restart, and both report the postgresql back end at the same revision.
# .ci/run calls it as its own step after the unit tests. Exits non-zero on any failure, prints one line per
# check and each step's time. Warm (build base stored, ccache filled) it takes a few minutes; cold (no base
# image, empty ccache) the package install and the compile dominate (docs/deploy.md has both figures).
#
# Three images: debian:bookworm-slim (created here when missing); the build base
# localhost/discern-build-base:<hash of deploy/Containerfile.build-base + scripts/install_deps.sh>, built once
# and reused while the package list is unchanged; and the image, whose build stage compiles only the two
# binaries through ccache in a directory of this machine mounted at /ccache.
#
# Works without an image registry and without systemd: installs buildah, podman, runc and debootstrap with
# apt-get when missing, and creates debian:bookworm-slim locally (debootstrap --variant=minbase) when the
# store has no such image. Settings this sandbox needs are passed on the command line, never written to /etc.
#
# Environment: DISCERN_CLIENT (the host's discern-client; default build/bin/discern-client, built there when
# missing), DISCERN_CONTAINER_CONTEXT (head, the default: build the committed tree; worktree: the working
# tree), DISCERN_CONTAINER_WORK (default /var/tmp/discern-container: the base rootfs, logs, the test's
# output), DISCERN_CONTAINER_CCACHE (default $DISCERN_CONTAINER_WORK/ccache: the build stage's ccache),
# DISCERN_CONTAINER_JOBS (ninja -j in the build stage, default 2), DISCERN_DEBIAN_MIRROR (default
# http://deb.debian.org/debian), DISCERN_CONTAINER_PRUNE=0 keeps stale images (default: after a successful
# build, older build bases and dangling images are removed), DISCERN_CONTAINER_KEEP=1 keeps the test
# container and volume afterwards.
set -euo pipefail
# The whole script is one compound command, so bash reads it completely before running it: a checkout that
# changes the file while the test runs (a long build) cannot change what the running test executes.
{
cd "$(dirname "$0")/.."
ROOT=$PWD

IMAGE=$(sed -n 's/^image=//p' deploy/image.env)
BASE_IMAGE=docker.io/library/debian:bookworm-slim
WORK=${DISCERN_CONTAINER_WORK:-/var/tmp/discern-container}
MIRROR=${DISCERN_DEBIAN_MIRROR:-http://deb.debian.org/debian}
NAME=discern-container-test-$$
VOLUME=discern-container-test-store-$$
CCACHE_HOST_DIR=${DISCERN_CONTAINER_CCACHE:-$WORK/ccache}
JOBS=${DISCERN_CONTAINER_JOBS:-2}
mkdir -p "$WORK" "$CCACHE_HOST_DIR"

# step <name>: starts a step and closes the one before with its time; the summary at the end lists them all.
t_start=$(date +%s)
step_name=""
step_t0=0
step_times=()
end_step() {
  if [ -n "$step_name" ]; then
    local s=$(($(date +%s) - step_t0))
    echo "== container_test: $step_name took ${s} s"
    step_times+=("$(printf '%6d s  %s' "$s" "$step_name")")
  fi
  step_name=""
}
step() {
  end_step
  step_name=$1
  step_t0=$(date +%s)
  echo "== container_test: $1 ($(date +%T))"
}
pass=0
fail=0
check() {  # check <description> <command...>: one line per check, counted.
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

# ---- tools ----
step "tools"
need=()
for p in buildah podman runc debootstrap uidmap fuse-overlayfs slirp4netns; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "installing ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >"$WORK/apt.log" 2>&1 ||
    { tail -20 "$WORK/apt.log"; exit 1; }
fi
buildah --version
podman --version

# This sandbox (and many CI runners) cannot raise resource limits: podman's defaults (nofile 1048576) make
# runc fail with "error setting rlimits". Ask for what the caller already has, capped.
nofile=$(ulimit -Hn)
if [ "$nofile" = unlimited ] || [ "$nofile" -gt 65536 ]; then nofile=65536; fi
nproc=$(ulimit -Hu)
if [ "$nproc" = unlimited ] || [ "$nproc" -gt 32768 ]; then nproc=32768; fi
PODMAN_RUN_FLAGS=(--runtime runc --cgroup-manager cgroupfs)
RUN_FLAGS=(--network host --ulimit "nofile=$nofile:$nofile" --ulimit "nproc=$nproc:$nproc")
BUILDAH_FLAGS=(--isolation chroot --ulimit "nofile=$nofile:$nofile" --ulimit "nproc=$nproc:$nproc")

# ---- the base image, from Debian packages when no registry has it ----
step "base image"
if podman image exists "$BASE_IMAGE"; then
  echo "$BASE_IMAGE present"
else
  rootfs=$WORK/rootfs
  rm -rf "$rootfs"
  echo "debootstrap --variant=minbase bookworm from $MIRROR"
  debootstrap --variant=minbase bookworm "$rootfs" "$MIRROR" >"$WORK/debootstrap.log" 2>&1 ||
    { tail -20 "$WORK/debootstrap.log"; exit 1; }
  # What the official slim image also does: the three suites, no package caches, no documentation.
  rm -f "$rootfs/etc/apt/sources.list"
  cat >"$rootfs/etc/apt/sources.list.d/debian.sources" <<EOF
Types: deb
URIs: ${MIRROR}
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: ${MIRROR%/debian}/debian-security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
  rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/log/* \
    "$rootfs"/usr/share/doc/* "$rootfs"/usr/share/man/* "$rootfs"/usr/share/info/*
  tar --numeric-owner -C "$rootfs" -c . | podman import --change 'CMD ["bash"]' - "$BASE_IMAGE"
  rm -rf "$rootfs"
fi

# ---- the build base: the compilers and -dev packages, built once per package list ----
# The build context, and the Containerfiles and package list with it: the committed tree (git archive HEAD),
# so that files others have half-edited in a shared checkout do not break the build;
# DISCERN_CONTAINER_CONTEXT=worktree sends the working tree instead.
context=.
if [ "${DISCERN_CONTAINER_CONTEXT:-head}" = head ] && git rev-parse --verify -q HEAD >/dev/null; then
  context=$WORK/context
  rm -rf "$context"
  mkdir -p "$context"
  git archive HEAD | tar -x -C "$context"
  echo "context: HEAD $(git rev-parse --short HEAD)"
fi

BUILD_BASE_HASH=$(cat "$context/deploy/Containerfile.build-base" "$context/scripts/install_deps.sh" | sha256sum |
  cut -c1-12)
BUILD_BASE=localhost/discern-build-base:$BUILD_BASE_HASH
step "build base $BUILD_BASE"
if podman image exists "$BUILD_BASE"; then
  echo "$BUILD_BASE present (package list unchanged)"
else
  # Its context is the package list alone, so that no other change rebuilds it.
  base_context=$WORK/build-base-context
  rm -rf "$base_context"
  mkdir -p "$base_context/scripts"
  cp "$context/scripts/install_deps.sh" "$base_context/scripts/"
  buildah bud "${BUILDAH_FLAGS[@]}" --format docker --layers --pull=never \
    -f "$context/deploy/Containerfile.build-base" -t "$BUILD_BASE" "$base_context" 2>&1 |
    while IFS= read -r line; do printf '%(%T)T %s\n' -1 "$line"; done >"$WORK/build-base.log" ||
    { tail -40 "$WORK/build-base.log"; exit 1; }
  grep -E 'STEP|COMMIT|install_deps:' "$WORK/build-base.log" | cut -c1-160 || true
  rm -rf "$base_context"
fi

# ---- the image ----
step "build $IMAGE"
t0=$(date +%s)
# Each line of the log gets its time (bash's printf, no fork per line), so that the stages can be timed.
buildah bud "${BUILDAH_FLAGS[@]}" --format docker --layers --pull=never \
  --build-arg "BUILD_BASE_IMAGE=$BUILD_BASE" --build-arg "BUILD_JOBS=$JOBS" --volume "$CCACHE_HOST_DIR:/ccache" \
  --ignorefile "$context/deploy/Containerfile.dockerignore" -f "$context/deploy/Containerfile" -t "$IMAGE" \
  "$context" 2>&1 |
  while IFS= read -r line; do printf '%(%T)T %s\n' -1 "$line"; done >"$WORK/build.log" ||
  { tail -60 "$WORK/build.log"; exit 1; }
build_s=$(($(date +%s) - t0))
grep -E 'STEP|Using cache|COMMIT|Hits:|Misses:|[Hh]its *:|Cache size|runtime packages' "$WORK/build.log" |
  cut -c1-160 || true
echo "image built in ${build_s} s; $(podman image inspect "$IMAGE" --format '{{.Size}}' |
  awk '{printf "%.0f MB", $1 / 1e6}')"
if [ "$context" != . ]; then rm -rf "$context"; fi

# Stale images: build bases of older package lists, and dangling images (layers of earlier builds that no
# tagged image uses; a build stage's compile layer is one: it is rebuilt from ccache on the next commit anyway).
if [ "${DISCERN_CONTAINER_PRUNE:-1}" = 1 ]; then
  step "prune stale images"
  for old in $(podman images --format '{{.Repository}}:{{.Tag}}' localhost/discern-build-base); do
    if [ "$old" != "$BUILD_BASE" ]; then podman rmi "$old" >/dev/null && echo "removed $old" || true; fi
  done
  echo "removed $(podman image prune -f | wc -l) dangling images"
  du -sh "$CCACHE_HOST_DIR" | awk '{print "ccache directory: " $1}'
fi

# ---- what the image holds ----
step "image contents"
in_image() { podman run --rm "${PODMAN_RUN_FLAGS[@]}" "${RUN_FLAGS[@]}" --no-healthcheck --entrypoint /bin/sh "$IMAGE" -c "$1"; }
contents=$(in_image 'id -u; ls /usr/local/bin | tr "\n" " "; echo; dpkg-query -W -f="\${Package}\n" | grep -c -- "-dev$"; ls /usr/include 2>/dev/null | wc -l; command -v c++ g++ cc cmake | wc -l')
echo "$contents" | sed 's/^/  /'
{
  read -r uid
  read -r bins
  read -r dev_packages
  read -r include_entries
  read -r compilers
} <<<"$contents"
check "runs as the non-root user (uid $uid)" test "$uid" = 10001
check "carries only the two binaries in /usr/local/bin ($bins)" test "$bins" = "discern-client discern-server"
check "has no -dev packages ($dev_packages), no headers, no compiler" \
  test "$dev_packages" = 0 -a "$include_entries" -le 1 -a "$compilers" = 0

# ---- run it, and talk to it from the host ----
CLIENT=${DISCERN_CLIENT:-$ROOT/build/bin/discern-client}
if [ ! -x "$CLIENT" ]; then
  step "host client"
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build --target discern-client
fi
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
PORT=$(free_port)
MPORT=$(free_port)
SERVER=127.0.0.1:$PORT
OUT=$WORK/out
rm -rf "$OUT"
mkdir -p "$OUT"

cleanup() {
  if [ "${DISCERN_CONTAINER_KEEP:-0}" != 1 ]; then
    podman rm -f -t 0 "$NAME" >/dev/null 2>&1 || true
    podman volume rm -f "$VOLUME" >/dev/null 2>&1 || true
  fi
}
trap cleanup EXIT

start_container() {
  # The store volume is named, so a new container on it finds what the old one wrote. The image's
  # HEALTHCHECK timer needs systemd, which this sandbox lacks: the check is run by hand below instead.
  podman run -d --name "$NAME" "${PODMAN_RUN_FLAGS[@]}" "${RUN_FLAGS[@]}" --health-interval disable \
    -v "$VOLUME:/var/lib/discern" -e "FLAGS_port=$PORT" -e "FLAGS_metrics_port=$MPORT" "$IMAGE" >/dev/null
}
wait_serving() {  # seconds until `discern-client health` answers SERVING, or fails after 120 s
  local t0 i
  t0=$(date +%s)
  for i in $(seq 1 240); do
    if "$CLIENT" --server "$SERVER" --deadline-ms 2000 --attempts 1 health >/dev/null 2>&1; then
      echo $(($(date +%s) - t0))
      return 0
    fi
    if [ "$(podman inspect -f '{{.State.Running}}' "$NAME" 2>/dev/null)" != true ]; then break; fi
    sleep 0.5
  done
  podman logs "$NAME" 2>&1 | tail -20 >&2
  return 1
}

step "run $IMAGE on 127.0.0.1:$PORT (metrics $MPORT)"
podman volume create "$VOLUME" >/dev/null
start_container
serving_s=$(wait_serving) || { echo "FAIL - the container never became SERVING"; exit 1; }
echo "SERVING after ${serving_s} s"
check "discern-client health from the host answers SERVING" "$CLIENT" --server "$SERVER" health
check "the image's HEALTHCHECK (podman healthcheck run) is healthy" podman healthcheck run "$NAME"
check "the server process runs as uid 10001" \
  test "$(podman exec "$NAME" sh -c 'awk "/^Uid:/ {print \$2}" /proc/1/status')" = 10001

FRAMES=12
step "stream $FRAMES synthetic frames into the container"
t0=$(date +%s.%N)
check "discern-client stream synthetic:$FRAMES --rate max succeeds" \
  "$CLIENT" --server "$SERVER" --out "$OUT/stream" stream "synthetic:$FRAMES" --rate max
stream_s=$(python3 -c "import time; print(f'{time.time() - $t0:.1f}')")
echo "streamed in ${stream_s} s"
results_ok() {  # every frame answered once, in order, each result naming its frame and holding structures
  python3 - "$OUT/stream" "$FRAMES" <<'PY'
import json, pathlib, sys
files = sorted(pathlib.Path(sys.argv[1]).glob("*.json"))
want = int(sys.argv[2])
results = [json.loads(f.read_text()) for f in files]
ids = [r["frame_id"] for r in results]
with_structures = sum(1 for r in results if r.get("structures"))
print(f"  {len(files)} result files, {len(set(ids))} distinct frame ids, {with_structures} with structures")
ok = len(files) == want and len(set(ids)) == want and all(f.stem == r["frame_id"] for f, r in zip(files, results))
sys.exit(0 if ok and with_structures == want else 1)
PY
}
check "one result per frame, named by its frame id, each with structures" results_ok
metric() {  # metric <name> [label filter]: the sum of a Prometheus counter over matching series
  python3 - "http://127.0.0.1:$MPORT/metrics" "$1" "${2:-}" <<'PY'
import sys, urllib.request
text = urllib.request.urlopen(sys.argv[1], timeout=5).read().decode()
total = 0.0
for line in text.splitlines():
    if line.startswith(sys.argv[2]) and not line.startswith("#") and sys.argv[3] in line:
        name = line.split("{")[0].split(" ")[0]
        if name == sys.argv[2]:
            total += float(line.rsplit(" ", 1)[1])
print(int(total))
PY
}
peak_kb=$(podman exec "$NAME" awk '/^VmHWM:/ {print $2}' /proc/1/status)
echo "server peak resident memory after the stream: $((peak_kb / 1024)) MiB (sizes the k8s memory request)"
requests=$(metric discern_requests_total StreamAnalyze)
echo "discern_requests_total{StreamAnalyze} = $requests"
check "the container's metrics endpoint counts the stream" test "$requests" -ge 1

step "register a model, restart, find it again"
"$CLIENT" synth "$OUT/synth" --frames 1 >/dev/null
train=$(ls "$OUT"/synth/rgb/*.png | head -n1)
LABEL=container-test-model
check "discern-client register --label $LABEL succeeds" \
  "$CLIENT" --server "$SERVER" register --label "$LABEL" --image "$train"
listed() { "$CLIENT" --server "$SERVER" objects list --json | python3 -c "
import json, sys
models = json.load(sys.stdin)
models = models.get('models', models) if isinstance(models, dict) else models
sys.exit(0 if any(m.get('label') == '$LABEL' for m in models) else 1)"; }
check "the model is listed" listed

# A graceful stop: SIGTERM, in-flight work finishes within the grace period, exit status 0.
t0=$(date +%s.%N)
podman stop -t 30 "$NAME" >/dev/null
stop_s=$(python3 -c "import time; print(f'{time.time() - $t0:.1f}')")
exit_code=$(podman inspect -f '{{.State.ExitCode}}' "$NAME")
echo "stopped in ${stop_s} s with exit code $exit_code"
check "SIGTERM stops the server cleanly (exit 0) well within the grace period" \
  python3 -c "import sys; sys.exit(0 if $exit_code == 0 and $stop_s < 10 else 1)"
podman logs "$NAME" >"$WORK/server-1.log" 2>&1
podman rm "$NAME" >/dev/null
# A new container on the same volume, as a rescheduled pod would be.
start_container
serving_s=$(wait_serving) || { echo "FAIL - the restarted container never became SERVING"; exit 1; }
echo "a new container on the same volume SERVING after ${serving_s} s"
check "the model is still there after the restart" listed
models=$(metric discern_models)
check "the restarted server loaded it (discern_models = $models)" test "$models" -ge 1
podman logs "$NAME" >"$WORK/server-2.log" 2>&1

# ---- the same image on a PostgreSQL model store (docs/deploy.md) ----
step "PostgreSQL on the host, two containers on it"
PG_BIN=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n1)
PG_DIR=$(mktemp -d /tmp/discern_container_pg.XXXXXX)
chmod 755 "$PG_DIR"
PG_PORT=$(free_port)
pg_user=""
if [ "$(id -u)" -eq 0 ]; then
  pg_user=$(getent passwd postgres >/dev/null && echo postgres || echo nobody)
  chown "$pg_user" "$PG_DIR"
fi
as_pg() {  # PostgreSQL refuses to run as root
  if [ -n "$pg_user" ]; then
    setpriv --reuid="$pg_user" --regid="$(id -g "$pg_user")" --clear-groups -- "$@"
  else
    "$@"
  fi
}
pg_cleanup() {
  as_pg "$PG_BIN/pg_ctl" -D "$PG_DIR/data" -m immediate -w stop >/dev/null 2>&1 || true
  rm -rf "$PG_DIR"
}
NAME2=$NAME-2
cleanup_pg_containers() {
  podman rm -f -t 0 "$NAME-pg" "$NAME2" >/dev/null 2>&1 || true
}
trap 'cleanup; cleanup_pg_containers; pg_cleanup' EXIT
# The password in a file, mounted into the containers (readable by their uid 10001).
PG_SECRETS=$WORK/pg-secrets
rm -rf "$PG_SECRETS"
mkdir -p "$PG_SECRETS"
head -c 18 /dev/urandom | base64 | tr -d '/+=' >"$PG_SECRETS/password"
chmod 0644 "$PG_SECRETS/password"
cp "$PG_SECRETS/password" "$PG_DIR/pwfile"
[ -n "$pg_user" ] && chown "$pg_user" "$PG_DIR/pwfile"
pg_ok=1
if [ -z "$PG_BIN" ] ||
  ! as_pg "$PG_BIN/initdb" -D "$PG_DIR/data" -U discern --pwfile="$PG_DIR/pwfile" --auth-local=trust \
    --auth-host=scram-sha-256 -E UTF8 --locale=C --no-sync >"$WORK/pg-initdb.log" 2>&1 ||
  ! as_pg "$PG_BIN/pg_ctl" -D "$PG_DIR/data" -l "$PG_DIR/server.log" -w -t 60 \
    -o "-c listen_addresses=127.0.0.1 -c port=$PG_PORT -c unix_socket_directories=$PG_DIR" start \
    >"$WORK/pg-start.log" 2>&1 ||
  ! as_pg "$PG_BIN/createdb" -h "$PG_DIR" -p "$PG_PORT" -U discern discern >>"$WORK/pg-start.log" 2>&1; then
  pg_ok=0
  cat "$WORK/pg-initdb.log" "$WORK/pg-start.log" "$PG_DIR/server.log" 2>/dev/null | tail -20
fi
check "PostgreSQL started on the host (127.0.0.1:$PG_PORT, password authentication)" test "$pg_ok" -eq 1
if [ "$pg_ok" -eq 1 ]; then
  PG_URI="postgresql://discern@127.0.0.1:$PG_PORT/discern?sslmode=disable"
  PORT_A=$(free_port)
  MPORT_A=$(free_port)
  PORT_B=$(free_port)
  MPORT_B=$(free_port)
  start_pg_container() {  # start_pg_container <name> <port> <metrics port>
    podman run -d --name "$1" "${PODMAN_RUN_FLAGS[@]}" "${RUN_FLAGS[@]}" --health-interval disable \
      -v "$PG_SECRETS:/etc/discern/postgres:ro" -e "FLAGS_port=$2" -e "FLAGS_metrics_port=$3" \
      -e "FLAGS_model_store=$PG_URI" -e FLAGS_model_store_password_file=/etc/discern/postgres/password \
      "$IMAGE" >/dev/null
  }
  start_pg_container "$NAME-pg" "$PORT_A" "$MPORT_A"
  start_pg_container "$NAME2" "$PORT_B" "$MPORT_B"
  NAME_SAVED=$NAME SERVER_SAVED=$SERVER
  NAME=$NAME-pg SERVER=127.0.0.1:$PORT_A
  a_s=$(wait_serving) || a_s=-1
  NAME=$NAME2 SERVER=127.0.0.1:$PORT_B
  b_s=$(wait_serving) || b_s=-1
  NAME=$NAME_SAVED SERVER=$SERVER_SAVED
  echo "on PostgreSQL: container A SERVING after ${a_s} s, B after ${b_s} s"
  check "both containers on the PostgreSQL store are SERVING" test "$a_s" -ge 0 -a "$b_s" -ge 0
  info_b=$("$CLIENT" --server "127.0.0.1:$PORT_B" info 2>&1 || true)
  check "discern-client info names the postgresql store" grep -q "model store: postgresql" <<<"$info_b"
  check "register through container A" \
    "$CLIENT" --server "127.0.0.1:$PORT_A" register --label pg-shared-model --image "$train"
  models_b=0
  for _ in $(seq 1 50); do
    models_b=$(MPORT=$MPORT_B metric discern_models)
    [ "$models_b" -ge 1 ] && break
    sleep 0.1
  done
  check "container B recognises it without a restart (discern_models = $models_b)" test "$models_b" -ge 1
  rev_a=$(MPORT=$MPORT_A metric discern_model_store_revision)
  rev_b=$(MPORT=$MPORT_B metric discern_model_store_revision)
  check "both at the same store revision ($rev_a, $rev_b)" test "$rev_a" -ge 1 -a "$rev_a" -eq "$rev_b"
  podman logs "$NAME-pg" >"$WORK/server-pg-a.log" 2>&1 || true
  podman logs "$NAME2" >"$WORK/server-pg-b.log" 2>&1 || true
  check "the logs show the URI without the password" \
    test "$(grep -c "$(cat "$PG_SECRETS/password")" "$WORK/server-pg-a.log" "$WORK/server-pg-b.log" | awk -F: '{s += $2} END {print s}')" -eq 0
  t0=$(date +%s.%N)
  podman stop -t 30 "$NAME-pg" "$NAME2" >/dev/null
  check "both stop cleanly (exit 0)" test "$(podman inspect -f '{{.State.ExitCode}}' "$NAME-pg")$(podman inspect -f '{{.State.ExitCode}}' "$NAME2")" = 00
fi
cleanup_pg_containers
pg_cleanup

end_step
echo "== container_test: step times"
printf '%s\n' "${step_times[@]}"
echo "== container_test: image build ${build_s} s, whole test $(($(date +%s) - t_start)) s"
echo "container_test: $pass passed, $fail failed"
test "$fail" -eq 0
exit
}
