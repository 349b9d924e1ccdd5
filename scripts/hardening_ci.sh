#!/usr/bin/env bash
# The CI hardening step (docs/hardening.md), called by .ci/run after the unit tests:
#   1. asan  - the whole test suite built with AddressSanitizer + UndefinedBehaviorSanitizer, run with ctest
#              (scripts/sanitize.sh asan; the few tests that cannot run under it are excluded there by name,
#              each with its reason)
#   2. tsan  - the server and concurrency tests built with ThreadSanitizer (scripts/sanitize.sh tsan)
#   3. fuzz  - (the fuzz targets are built in build-asan, with the suite) a libFuzzer run of every target, DISCERN_FUZZ_SECONDS each (default 60), one per core at a time, from the committed
#              seeds (scripts/fuzz.sh); a crash, timeout or OOM input is kept in tests/fuzz/regressions/<target>/
#              to be committed as a regression test, and the step fails.
# Every step runs even when an earlier one failed; the exit status is non-zero if any failed. Each step's time
# and the total are printed.
#
#   scripts/hardening_ci.sh [asan] [tsan] [fuzz]      (no argument: all three)
#
# ccache: CCACHE_BASEDIR is the checkout (as in scripts/build.sh), so a fresh clone in another folder hits the
# cache of an earlier run. Environment: DISCERN_DATA_DIR (the real-data tests skip without it), JOBS (default
# nproc), DISCERN_FUZZ_SECONDS.
set -uo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
export CCACHE_BASEDIR="$ROOT"
export CCACHE_NOHASHDIR=1
export JOBS="${JOBS:-$(nproc)}"
fuzz_seconds="${DISCERN_FUZZ_SECONDS:-60}"
steps=("$@")
if [ ${#steps[@]} -eq 0 ]; then steps=(asan tsan fuzz); fi

failed=()
summary=()
t0=$(date +%s)
for step in "${steps[@]}"; do
  echo "== hardening $step ($(date -u +%T) UTC)"
  start=$(date +%s)
  case "$step" in
    asan | tsan) "$ROOT/scripts/sanitize.sh" "$step" ;;
    fuzz) "$ROOT/scripts/fuzz.sh" "$fuzz_seconds" ;;
    *) echo "unknown step $step (asan, tsan, fuzz)" >&2; false ;;
  esac
  rc=$?
  took=$(($(date +%s) - start))
  if [ $rc -ne 0 ]; then failed+=("$step"); fi
  summary+=("$step $( [ $rc -eq 0 ] && echo ok || echo FAILED ) ${took} s")
  echo "== hardening $step: $( [ $rc -eq 0 ] && echo ok || echo "FAILED (exit $rc)" ) in ${took} s"
done
echo "== hardening summary: ${summary[*]/%/;} total $(($(date +%s) - t0)) s"
if command -v ccache >/dev/null; then ccache -s | grep -E 'Hits|Misses' | head -3; fi
if [ ${#failed[@]} -gt 0 ]; then
  echo "== hardening FAILED: ${failed[*]}"
  exit 1
fi
