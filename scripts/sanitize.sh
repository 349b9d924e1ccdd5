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
#  - deploy_*: Python/shell checks of the manifests and the multi-replica recipe; they exercise the deploy
#    files, not the C++ (the servers they start are covered by server_binary_test and client_e2e_test).
ASAN_EXCLUDE=(server_python_client_test deploy_k8s_manifests_agree_with_server deploy_k8s_check_catches_mismatches
              deploy_multi_replica_recipe)
# The binaries whose tests run under TSan: the model store and the recognizer (concurrent use) and the proto
# conversions. The gRPC ones (server_service_test, server_binary_test, hardening_bad_input_test,
# client_e2e_test) run only with TSAN_WITH_GRPC=1: Debian's gRPC is not instrumented, so the hand-over of calls,
# messages and reactors between gRPC's threads (synchronised inside libgrpc) is invisible to TSan. Measured: 3
# ServiceTest tests gave 142 reports, every one with gRPC's own header code (grpcpp/impl/call_op_set.h,
# interceptor_common.h, callback_common.h, server_callback_handlers.h) or a reactor's OnDone / destructor after
# gRPC's last callback on one side (docs/hardening.md). They need a TSan-built gRPC to mean anything.
TSAN_BINARIES=(store_test recognition_test server_proto_conversions_test)
TSAN_TARGETS=("${TSAN_BINARIES[@]}")
if [ "${TSAN_WITH_GRPC:-0}" = 1 ]; then
  TSAN_BINARIES+=(server_service_test server_binary_test hardening_bad_input_test client_e2e_test)
  TSAN_TARGETS+=(server_service_test server_binary_test hardening_bad_input_test client_e2e_test
                 hardening_vanishing_client discern-server discern-client)
fi
# Tests of those binaries left out of TSan (extended regex on the ctest name), with the reason: the recognition
# quality tests over real data (the 45-scene mOSD learn set, the synthetic corner sweep) run on one thread of
# discern's, take minutes in Release and 10x more under TSan; the ASan suite runs them. The recognizer's
# concurrency test (ConcurrentRecognitionWhileModelsAreAddedAndRemoved) stays. The model store's kill -9 test
# (ModelStoreDurability.AcknowledgedModelsSurviveSigkillAtRandomInstants) SIGKILLs a child writer at random
# instants and insists that half the rounds committed something first; under TSan's slowdown the child commits in
# 6 of 30 rounds and the test's own power check fails (no TSan report); it is single-threaded, ASan runs it.
TSAN_EXCLUDE='^(MosdRecognition\.|SiftModes/SyntheticRecognition\.|ModelStoreDurability\.AcknowledgedModelsSurviveSigkillAtRandomInstants$)'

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
  local dir="$1"
  shift
  ctest --test-dir "$dir" --show-only=json-v1 | python3 -c '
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
  # Debian's Abseil is not instrumented, so TSan cannot see absl::Mutex; tests/hardening/tsan_absl_mutex.cc wraps
  # its lock/unlock/wait entry points (-Wl,--wrap) to tell TSan (see that file).
  mkdir -p "$dir"
  "$CXX" -std=c++20 -O2 -fsanitize=thread -c "$ROOT/tests/hardening/tsan_absl_mutex.cc" -o "$dir/tsan_absl_mutex.o.new"
  if ! cmp -s "$dir/tsan_absl_mutex.o.new" "$dir/tsan_absl_mutex.o"; then
    # The object is a link flag, not a ninja dependency: a changed wrapper relinks the TSan executables.
    mv "$dir/tsan_absl_mutex.o.new" "$dir/tsan_absl_mutex.o"
    find "$dir" -type f -perm -u+x \( -false $(printf -- '-o -name %s ' "${TSAN_TARGETS[@]}") \) -delete
  fi
  rm -f "$dir/tsan_absl_mutex.o.new"
  local wraps
  wraps=$(nm "$dir/tsan_absl_mutex.o" | awk '$2 == "T" && $3 ~ /^__wrap_/ {sub("__wrap_", "", $3); printf "-Wl,--wrap=%s ", $3}')
  cmake -S "$ROOT" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_COMPILER="$CXX" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
    -DCMAKE_CXX_FLAGS="-fsanitize=thread -fno-omit-frame-pointer" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread $wraps $dir/tsan_absl_mutex.o -labsl_synchronization" >/dev/null
  timed "tsan build" ninja -C "$dir" -j"$JOBS" "${TSAN_TARGETS[@]}"
  # ignore_noninstrumented_modules: OpenCV's parallel_for runs on Debian's uninstrumented TBB, whose
  # synchronisation TSan cannot see; without this its workers' new/delete (intercepted, called from OpenCV) are
  # reported as races with the caller (seen: SIFT keypoint vectors in BuildView). Races in discern's own
  # (instrumented) code are still reported.
  # Set for the test listing too (gtest discovery runs the binaries).
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:ignore_noninstrumented_modules=1:suppressions=$ROOT/tests/hardening/tsan.supp"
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
