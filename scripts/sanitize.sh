#!/usr/bin/env bash
# Sanitizer builds of the test suite (docs/hardening.md), each in its own build directory, run with ctest.
#
#   scripts/sanitize.sh asan   build-asan: the whole suite with AddressSanitizer + UndefinedBehaviorSanitizer
#   scripts/sanitize.sh tsan   build-tsan: the server and concurrency tests with ThreadSanitizer
#   scripts/sanitize.sh        both, one after the other
#
# Any sanitizer report fails the test that triggered it (halt_on_error, abort_on_error); exits non-zero then.
# Environment: CC / CXX (default gcc / g++; clang works too), JOBS (default nproc), DISCERN_DATA_DIR (tests that
# need the shared data skip without it). Prints the time of each build and each ctest run.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
JOBS="${JOBS:-$(nproc)}"
CC="${CC:-gcc}"
CXX="${CXX:-g++}"
# The tests that exercise threads: the service end to end (streams, worker pool, shutdown), the server binary,
# the bad-input catalogue (client killed mid-stream), the model store and the recognizer (concurrent use).
TSAN_TESTS='^(server_service_test|server_binary_test|server_proto_conversions_test|hardening_bad_input_test|store_test|recognition_test)$'
TSAN_TARGETS=(server_service_test server_binary_test server_proto_conversions_test hardening_bad_input_test
              hardening_vanishing_client discern-server store_test recognition_test)

configure() {  # dir flags
  cmake -S "$ROOT" -B "$1" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER="$CC" -DCMAKE_CXX_COMPILER="$CXX" \
    -DCMAKE_C_FLAGS="$2" -DCMAKE_CXX_FLAGS="$2" -DCMAKE_EXE_LINKER_FLAGS="$2" >/dev/null
}

timed() {  # label command...
  local start
  start=$(date +%s)
  "${@:2}"
  echo "== $1 took $(($(date +%s) - start)) s"
}

run_asan() {
  local dir="$ROOT/build-asan"
  configure "$dir" "-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
  timed "asan build" ninja -C "$dir" -j"$JOBS"
  ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_leaks=1:detect_stack_use_after_return=1" \
  UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1" \
    timed "asan ctest" ctest --test-dir "$dir" --output-on-failure -j "$JOBS" --timeout 1800
}

run_tsan() {
  local dir="$ROOT/build-tsan"
  configure "$dir" "-fsanitize=thread -fno-omit-frame-pointer"
  timed "tsan build" ninja -C "$dir" -j"$JOBS" "${TSAN_TARGETS[@]}"
  TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1" \
    timed "tsan ctest" ctest --test-dir "$dir" --output-on-failure -j "$JOBS" --timeout 1800 -R "$TSAN_TESTS"
}

case "${1:-all}" in
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) run_asan; run_tsan ;;
  *) echo "usage: $0 [asan|tsan|all]" >&2; exit 2 ;;
esac
