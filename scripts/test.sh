#!/usr/bin/env bash
# README's test command: installs what is missing, builds (Release) and runs the whole suite with ctest.
# Exits non-zero on any failure. Tests that need ../shared/data find it through DISCERN_DATA_DIR and skip
# with a message where it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
step() { echo "== $1 ($(date +%T))"; }
t0=$(date +%s)
step "install + build"
scripts/build.sh
t1=$(date +%s)
echo "== build took $((t1 - t0)) s"
step "ctest"
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 900 "$@"
t2=$(date +%s)
echo "== ctest took $((t2 - t1)) s; total $((t2 - t0)) s"
