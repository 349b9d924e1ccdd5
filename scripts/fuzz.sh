#!/usr/bin/env bash
# libFuzzer runs of every decoder of outside bytes (docs/hardening.md).
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]   build the fuzz targets in build-asan (clang, -fsanitize=fuzzer,address,
#                                           undefined) and run each SECONDS (default 60) from tests/fuzz/corpus/<target>/
#   scripts/fuzz.sh --seeds BUILD_DIR       rewrite tests/fuzz/corpus from DISCERN_DATA_DIR with BUILD_DIR's
#                                           fuzz_make_seeds (a normal build)
#
# Targets run one per core at a time (FUZZ_PARALLEL). Targets: frame_proto analyze_request stream_request image pcd rle config intrinsics mcap cdr ros1bag. A crash input is kept in
# tests/fuzz/regressions/<target>/ (commit it: the normal and the ASan build replay it as the ctest test
# fuzz_replay_<target>); the script then exits 1.
# Environment: DISCERN_FUZZ_BUILD (default build-asan), JOBS (ninja -j, default 2), DISCERN_FUZZ_SEED (libFuzzer's
# -seed, default 1: a fresh build from the same commit then mutates the same inputs in the same order, so CI's run
# repeats a developer's run of that commit instead of drawing new inputs each time; 0 = a random seed, for longer
# exploratory runs by hand).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
# ccache keyed relative to the checkout, so a clone in another folder reuses the cache.
export CCACHE_BASEDIR="$ROOT"
export CCACHE_NOHASHDIR=1
ALL_TARGETS=(frame_proto analyze_request stream_request image pcd rle config intrinsics mcap cdr ros1bag)

if [ "${1:-}" = "--seeds" ]; then
  build="${2:?usage: fuzz.sh --seeds BUILD_DIR}"
  : "${DISCERN_DATA_DIR:?set DISCERN_DATA_DIR to the shared data folder}"
  ninja -C "$build" fuzz_make_seeds
  "$build/tests/fuzz/fuzz_make_seeds" "$ROOT/tests/fuzz/corpus"
  exit 0
fi

seconds="${1:-60}"
if [ $# -gt 0 ]; then shift; fi
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then targets=("${ALL_TARGETS[@]}"); fi
# The fuzz targets live in the ASan + UBSan build of the suite (scripts/sanitize.sh configures it with clang,
# -fsanitize=fuzzer-no-link,address,undefined and DISCERN_FUZZ=ON), so the code is compiled once for both.
build="${DISCERN_FUZZ_BUILD:-$ROOT/build-asan}"
"$ROOT/scripts/sanitize.sh" configure-asan "$build"
start=$(date +%s)
ninja -C "$build" -j"${JOBS:-2}" "${targets[@]/#/fuzz_}"
echo "== fuzz build took $(($(date +%s) - start)) s"

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
mkdir -p "$build/fuzz-work"
# One target's run; its verdict is the exit status and its lines are printed when it ends.
fuzz_one() {  # target
  local t="$1" work="$build/fuzz-work/$1" keep="$ROOT/tests/fuzz/regressions/$1" start
  mkdir -p "$work" "$keep"
  start=$(date +%s)
  if ! "$build/tests/fuzz/fuzz_$t" -max_total_time="$seconds" -seed="${DISCERN_FUZZ_SEED:-1}" -timeout=25 -rss_limit_mb=2560 \
      -max_len=65536 -print_final_stats=1 -artifact_prefix="$keep/" "$work" "$ROOT/tests/fuzz/corpus/$t" \
      2>"$build/fuzz-work/$t.log"; then
    echo "fuzz_$t FAILED after $(($(date +%s) - start))s; input kept in $keep/, log $build/fuzz-work/$t.log"
    grep -m1 -A25 "ERROR\|runtime error\|deadly signal\|timeout" "$build/fuzz-work/$t.log" || true
    return 1
  fi
  echo "fuzz_$t: clean in $(($(date +%s) - start))s ($(grep -m1 'stat::number_of_executed_units' "$build/fuzz-work/$t.log" || true))"
}

# Targets run FUZZ_PARALLEL at a time (default: one per core). Each is single-threaded with a fixed seed, so
# running side by side changes only how many inputs fit in its time, not which ones it tries first.
parallel="${FUZZ_PARALLEL:-$(nproc)}"
echo "=== ${#targets[@]} targets, ${seconds}s each, $parallel at a time"
failed=()
for t in "${targets[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$parallel" ]; do wait -n || true; done
  rm -f "$build/fuzz-work/$t.rc"
  (if fuzz_one "$t"; then rc=0; else rc=1; fi; echo "$rc" >"$build/fuzz-work/$t.rc") &
done
wait
for t in "${targets[@]}"; do
  if [ "$(cat "$build/fuzz-work/$t.rc" 2>/dev/null)" != 0 ]; then failed+=("$t"); fi
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "crashes in: ${failed[*]}"
  exit 1
fi
echo "all clean: ${targets[*]}"
