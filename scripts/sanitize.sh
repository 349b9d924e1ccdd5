#!/usr/bin/env bash
# Sanitizer builds of the test suite (docs/hardening.md), each in its own build directory, run with ctest.
#
#   scripts/sanitize.sh asan   build-asan: the whole suite with AddressSanitizer + UndefinedBehaviorSanitizer
#   scripts/sanitize.sh tsan   build-tsan: the server and concurrency tests with ThreadSanitizer
#   scripts/sanitize.sh        both, one after the other
#   scripts/sanitize.sh configure-asan [DIR]   only configure DIR (default build-asan) as asan does
#
# Any sanitizer report fails the test that triggered it (halt_on_error, abort_on_error); exits non-zero then.
# Both builds are optimised (-O2, line tables only: -g1), like the Release code the data-heavy tests normally
# run; -O0 would make the real-data tests several times slower under the sanitizer.
# Environment: CXX (TSan compiler, default g++), ASAN_CXX (default clang++), JOBS (default nproc), DISCERN_DATA_DIR (tests that
# need the shared data skip without it). ccache is keyed relative to the checkout (CCACHE_BASEDIR), so a clone
# in another folder reuses the cache. Prints the time of each build and each ctest run.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
JOBS="${JOBS:-$(nproc)}"
CXX="${CXX:-g++}"
export CCACHE_BASEDIR="$ROOT"
export CCACHE_NOHASHDIR=1

# Tests that cannot run under the sanitizer, by exact ctest name, each with its reason.
#  - server_python_client_test: the client is CPython + grpcio (not instrumented); it only starts
#    discern-server and talks to it, which server_service_test / server_binary_test cover under the sanitizer.
#  - server_hostile_client_test: CPython clients again, and it measures latency and resident memory, which
#    ASan's slowdown and quarantine change; its hostile inputs are refused by code that server_service_test,
#    server_request_path_test, hardening_bad_input_test and the request fuzz targets run under the sanitizer.
#  - deploy_*: Python/shell checks of the manifests and the multi-replica recipe; they exercise the deploy
#    files, not the C++ (the servers they start are covered by server_binary_test and client_e2e_test).
#  - lccp_eval_learn_sample: PCL's LCCP, the comparison baseline (tests/bench), not discern's code. PCL's
#    uninstrumented SupervoxelClustering allocates a shared_ptr block with Eigen's aligned malloc that the
#    instrumented inline template code frees with operator delete, which ASan reports as an
#    alloc-dealloc-mismatch inside PCL (libpcl_segmentation's getVoxels).
ASAN_EXCLUDE=(server_python_client_test server_hostile_client_test deploy_k8s_manifests_agree_with_server
              deploy_k8s_check_catches_mismatches deploy_multi_replica_recipe lccp_eval_learn_sample)
# The binaries whose tests run under TSan: the model store and the recognizer (concurrent use; the recognizer's
# parallel area search runs on std::thread, which TSan sees), the proto conversions, and the gRPC-threaded server
# tests: the service over loopback channels (ServiceTest: streams, cancellation, deadlines, the worker pool and
# the metrics endpoint), the discern-server binary (ServerBinary) and the bad-input catalogue through the real
# server (BadInputCatalogueTest, with the SIGKILLed client). Debian's gRPC is not instrumented;
# tests/hardening/tsan_grpc.cc gives TSan gRPC's per-operation happens-before edges (a batch's start before its
# completion, a callback request's allocation before its completion, OnCancel and OnDone after the reactions
# gRPC orders them after), and every TSan run builds and runs the canary tests/hardening/tsan_grpc_race.cc: a
# deliberate race through a gRPC callback, which must be reported (docs/hardening.md). segmentation_test: the FH
# threshold runner (a mutex and condition variable over a queue of passes, fed from a helper thread and finished
# on several; ParallelFor in the graph builders), 31 tests in ~15 s under TSan. common_test: ParallelFor's pool itself
# (nested calls, eight callers at once, the cancel token on its helpers, a forked child).
# TSAN_WITH_CLIENT=1 adds client_e2e_test (the discern-client CLI against a discern-server child, both TSan
# builds: clean, but ~480 s of test time at -j2, which the CI budget of the step does not have; the server paths
# it drives are the ones ServiceTest and ServerBinary cover).
TSAN_BINARIES=(store_test recognition_test server_proto_conversions_test server_service_test server_binary_test
               hardening_bad_input_test segmentation_test common_test)
TSAN_TARGETS=("${TSAN_BINARIES[@]}" hardening_vanishing_client discern-server tsan_grpc_race)
if [ "${TSAN_WITH_CLIENT:-0}" = 1 ]; then
  TSAN_BINARIES+=(client_e2e_test)
  TSAN_TARGETS+=(client_e2e_test discern-client)
fi
# Tests of those binaries left out of TSan (extended regex on the ctest name), with the reason: the recognition
# quality tests over real data and synthetic sweeps (MosdRecognition: the 45-scene mOSD learn set;
# SyntheticRecognition: the corner sweeps, under any instantiation prefix, 30-150 s each in Release) run on one
# thread of discern's, take minutes in Release and 10x more under TSan; the ASan suite runs them (so does the
# viewpoint sweep BoxPairTest.QuadCornersStayWithin3PxUnderStrongViewpointChange: 32 SIFT searches of 1024x768). The recognizer's
# concurrency test (ConcurrentRecognitionWhileModelsAreAddedAndRemoved) stays. The model store's kill -9 test
# (ModelStoreDurability.AcknowledgedModelsSurviveSigkillAtRandomInstants, on both back ends) SIGKILLs a child
# writer at random instants and insists that half the rounds committed something first; under TSan's slowdown the child commits in
# 6 of 30 rounds and the test's own power check fails (no TSan report); it is single-threaded, ASan runs it.
# ServiceTest.HundredStreamedFramesAllArriveInOrderWithTheirIds streams 100 full analyses under its own 120 s
# deadline, which TSan's slowdown exceeds (DEADLINE_EXCEEDED at 121-127 s, no report), and alone would take most
# of the step's budget; EightConcurrentStreamsStayIsolated covers the streaming concurrency (8 streams at once).
TSAN_EXCLUDE='^(MosdRecognition\.|([A-Za-z]+/)?SyntheticRecognition\.|([A-Za-z]+/)?ModelStoreDurability\.AcknowledgedModelsSurviveSigkillAtRandomInstants(/[A-Za-z]+( .*)?)?$|ServiceTest\.HundredStreamedFramesAllArriveInOrderWithTheirIds$|BoxPairTest\.QuadCornersStayWithin3PxUnderStrongViewpointChange$)'

# build-asan: clang (libFuzzer needs it) with ASan + UBSan, and the coverage instrumentation of libFuzzer
# (fuzzer-no-link) everywhere, so that the same build runs the whole suite and the fuzz targets of
# scripts/fuzz.sh (DISCERN_FUZZ=ON: tests/fuzz builds fuzz_<target>, replayed by ctest as fuzz_replay_<target>).
configure_asan() {  # dir
  local flags="-fsanitize=address,undefined -fsanitize=fuzzer-no-link -fno-sanitize-recover=all -fno-omit-frame-pointer"
  cmake -S "$ROOT" -B "$1" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_COMPILER="${ASAN_CXX:-clang++}" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
    -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" -DDISCERN_FUZZ=ON >/dev/null
}

timed() {  # label command...
  local start rc=0
  start=$(date +%s)
  "${@:2}" || rc=$?
  echo "== $1 took $(($(date +%s) - start)) s"
  return $rc
}

# Regex (CMake syntax) matching exactly the given ctest names: ^(a|b|...)$ with the specials escaped.
exact_regex() {
  python3 -c '
import sys
special = set("^$.*+?[]()|\\")
print("^(" + "|".join("".join("\\" + c if c in special else c for c in n) for n in sys.argv[1:]) + ")$")' "$@"
}

# The ctest names of every test whose command runs one of the given binaries (gtest discovery names each TEST).
tests_of_binaries() {  # dir binary...
  local dir="$1" json try
  shift
  # gtest discovery (PRE_TEST) lists each binary's tests with a 5 s timeout, which a TSan binary (start-up with
  # every shared library mapped under TSan) can miss on a loaded machine; a listing that succeeded is cached,
  # so a retry only redoes the ones that timed out.
  for try in 1 2 3 4 5; do
    json=$(ctest --test-dir "$dir" --show-only=json-v1 2>/dev/null) || true
    if printf '%s' "$json" | python3 -c 'import json, sys; json.load(sys.stdin)' 2>/dev/null; then break; fi
    echo "tsan: test discovery timed out (try $try), again" >&2
  done
  printf '%s' "$json" | python3 -c '
import json, os, sys
want = set(sys.argv[1:])
for t in json.load(sys.stdin)["tests"]:
    cmd = t.get("command") or [""]
    if os.path.basename(cmd[0]) in want and not t["name"].endswith("_NOT_BUILT"):
        print(t["name"])' "$@"
}

run_asan() {
  local dir="$ROOT/build-asan"
  configure_asan "$dir"
  # Everything ctest runs; the benchmarks and the structure_eval tool are left out (they are not tests).
  local targets
  mapfile -t targets < <(ninja -C "$dir" -t targets | awk -F: '$2 == " phony" {print $1}' |
    grep -v -E '(/|^(all|test|edit_cache|rebuild_cache|install.*|list_install_components|structure_eval)$|_bench$)')
  timed "asan build" ninja -C "$dir" -j"$JOBS" "${targets[@]}"
  # ASAN_MAX_RELEASE_SECONDS=N (CI sets it): leave out the tests that took more than N s in the Release run of
  # the same checkout (build/Testing/Temporary/CTestCostData.txt, written by scripts/test.sh's ctest). Those are
  # the whole-data-set quality sweeps (mOSD learn set, synthetic seed sets, recognition sweeps); they run tens
  # of minutes under ASan, which the CI budget does not have, and step 1 runs them in Release. Listed by name.
  local exclude=("${ASAN_EXCLUDE[@]}")
  local cost="$ROOT/build/Testing/Temporary/CTestCostData.txt"
  if [ -n "${ASAN_MAX_RELEASE_SECONDS:-}" ] && [ -f "$cost" ]; then
    local slow
    mapfile -t slow < <(awk -v max="$ASAN_MAX_RELEASE_SECONDS" '$0 == "---" {exit} NF == 3 && $3 > max {print $1}' "$cost")
    echo "== asan: ${#slow[@]} tests over ${ASAN_MAX_RELEASE_SECONDS} s in Release left out: ${slow[*]}"
    exclude+=("${slow[@]}")
  fi
  ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_leaks=1:detect_stack_use_after_return=1" \
  UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1" \
    timed "asan ctest" ctest --test-dir "$dir" --output-on-failure -j "$JOBS" --timeout 1800 \
    -E "$(exact_regex "${exclude[@]}")"
}

run_tsan() {
  local dir="$ROOT/build-tsan"
  # The TSan shims for Debian's uninstrumented libraries, linked into every TSan executable (docs/hardening.md):
  #  - tests/hardening/tsan_absl_mutex.cc: absl::Mutex / CondVar lock, unlock and wait, and absl::Notification's
  #    Notify and waits, wrapped (-Wl,--wrap) to tell TSan;
  #  - tests/hardening/tsan_grpc.cc: gRPC's per-operation happens-before (batch start -> its completion, a
  #    callback request's allocation -> its completion, OnCancel / OnDone inline after the reactions gRPC orders
  #    them after), defined under gRPC's own names and exported (-Wl,--export-dynamic-symbol) so libgrpc++'s
  #    calls into libgrpc and its own exported functions reach them.
  mkdir -p "$dir"
  local shim changed=0
  for shim in tsan_absl_mutex tsan_grpc; do
    # shellcheck disable=SC2046  # pkg-config prints a list of flags
    "$CXX" -std=c++20 -O2 -g1 -fsanitize=thread -fno-omit-frame-pointer $(pkg-config --cflags grpc++) \
      -c "$ROOT/tests/hardening/$shim.cc" -o "$dir/$shim.o.new"
    if ! cmp -s "$dir/$shim.o.new" "$dir/$shim.o"; then
      mv "$dir/$shim.o.new" "$dir/$shim.o"
      changed=1
    fi
    rm -f "$dir/$shim.o.new"
  done
  if [ $changed = 1 ]; then
    # The objects are link flags, not ninja dependencies: a changed shim relinks the TSan executables.
    find "$dir" -type f -perm -u+x \( -false $(printf -- '-o -name %s ' "${TSAN_TARGETS[@]}") \) -delete
  fi
  local link
  link="$(nm "$dir/tsan_absl_mutex.o" | awk '$2 == "T" && $3 ~ /^__wrap_/ {sub("__wrap_", "", $3); printf "-Wl,--wrap=%s ", $3}')"
  link+="$(nm "$dir/tsan_grpc.o" | awk '$2 == "T" {printf "-Wl,--export-dynamic-symbol=%s ", $3}')"
  link+="$dir/tsan_absl_mutex.o $dir/tsan_grpc.o -labsl_synchronization"
  cmake -S "$ROOT" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_COMPILER="$CXX" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
    -DCMAKE_CXX_FLAGS="-fsanitize=thread -fno-omit-frame-pointer" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread $link" >/dev/null
  timed "tsan build" ninja -C "$dir" -j"$JOBS" "${TSAN_TARGETS[@]}"
  # ignore_noninstrumented_modules: the interceptors (new/delete, memcpy, pthread) called from uninstrumented
  # libraries (OpenCV on Debian's TBB, gRPC, protobuf, Abseil) are not reported: their synchronisation is
  # invisible, so e.g. OpenCV's TBB workers' new/delete were reported as races with the caller (seen: SIFT keypoint
  # vectors in BuildView). Races in discern's own (instrumented) code are still reported. tsan.supp names the
  # remaining suppressions, each with its report. Set for the test listing too (gtest discovery runs the binaries).
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:ignore_noninstrumented_modules=1:suppressions=$ROOT/tests/hardening/tsan.supp"
  # The canary: the same shims, options and suppressions must still report deliberate races through gRPC
  # callbacks (tests/hardening/tsan_grpc_race.cc); the step fails if TSan stays silent.
  local canary="$dir/tests/hardening/tsan_grpc_race"
  # Two races: through OnReadDone (a reaction gRPC runs on its callback thread) and through OnCancel (which the
  # shim runs inline); each must be reported with the racing reaction on one side.
  local mode reaction canary_rc
  for mode in read cancel; do
    reaction=OnReadDone
    [ $mode = cancel ] && reaction=OnCancel
    canary_rc=0
    timeout 120 "$canary" $mode >"$dir/tsan_grpc_race_$mode.log" 2>&1 || canary_rc=$?
    if [ $canary_rc -ne 0 ] && grep -q 'WARNING: ThreadSanitizer: data race' "$dir/tsan_grpc_race_$mode.log" &&
       grep -q "$reaction .*tsan_grpc_race.cc" "$dir/tsan_grpc_race_$mode.log"; then
      echo "tsan canary ($mode): the deliberate race through $reaction was reported (exit $canary_rc), as it must be"
    else
      echo "tsan canary ($mode): the deliberate race through $reaction in tests/hardening/tsan_grpc_race.cc was NOT" \
           "reported (exit $canary_rc): the TSan setup hides races through gRPC" >&2
      cat "$dir/tsan_grpc_race_$mode.log" >&2
      return 1
    fi
  done
  local names
  mapfile -t names < <(tests_of_binaries "$dir" "${TSAN_BINARIES[@]}" | grep -v -E "$TSAN_EXCLUDE")
  echo "tsan: ${#names[@]} tests from ${TSAN_BINARIES[*]}"
  if [ ${#names[@]} -eq 0 ]; then
    echo "tsan: no tests found" >&2
    return 1
  fi
  timed "tsan ctest" ctest --test-dir "$dir" --output-on-failure -j "$JOBS" --timeout 1800 \
    -R "$(exact_regex "${names[@]}")"
}

case "${1:-all}" in
  configure-asan) configure_asan "${2:-$ROOT/build-asan}" ;;
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) rc=0; run_asan || rc=$?; run_tsan || rc=$?; exit $rc ;;
  *) echo "usage: $0 [asan|tsan|all]" >&2; exit 2 ;;
esac
