#!/usr/bin/env bash
# Regenerates docs/results.md, the project's measured figures, from a fresh build (scripts/build.sh):
#
#   scripts/bench.sh            quality and speed
#   scripts/bench.sh quality    only the quality tables (objects_cv, lccp_eval, discern-client eval through a server it starts)
#   scripts/bench.sh speed      only the speed tables (the benchmarks of tests/bench)
#
# The raw outputs of each half are kept in build/bench-results/{quality,speed}/; a subset run rewrites its own
# half and renders docs/results.md from it and the other half's last outputs (each half names its machine,
# load average and commit). README's results table is the head of docs/results.md; the ctest test
# docs_readme_figures_in_results checks that every figure of it appears there.
# Environment: DISCERN_DATA_DIR (default ../shared/data), BENCH_REPETITIONS (default 5), SKIP_BUILD=1 to use
# build/ as it is.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"
what="${1:-all}"
case "$what" in
  all) halves=(quality speed) ;;
  quality | speed) halves=("$what") ;;
  *) echo "usage: scripts/bench.sh [all|quality|speed]" >&2; exit 2 ;;
esac
export DISCERN_DATA_DIR="${DISCERN_DATA_DIR:-$root/../shared/data}"
if [ ! -d "$DISCERN_DATA_DIR/mosd/learn" ]; then
  echo "bench: no mOSD learn set under DISCERN_DATA_DIR=$DISCERN_DATA_DIR (see ../shared/data/README.md)" >&2
  exit 2
fi
reps="${BENCH_REPETITIONS:-5}"
results="$root/build/bench-results"
t_all=$(date +%s)
t_step=0
step() { t_step=$(date +%s); echo "== $1"; }
done_step() { echo "   took $(($(date +%s) - t_step)) s"; }

# The machine and the commit, written into each half's folder when that half starts.
describe() {
  local dir="$1"
  mkdir -p "$dir"
  {
    echo "cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -n 1)"
    echo "cores=$(nproc)"
    echo "load=$(cut -d' ' -f1-3 /proc/loadavg)"
    local commit
    commit=$(git rev-parse --short HEAD)
    if ! git diff --quiet HEAD -- core server client proto tests 2>/dev/null; then commit="$commit (with local changes)"; fi
    echo "commit=$commit"
  } >"$dir/machine.txt"
}

if [ "${SKIP_BUILD:-0}" != 1 ]; then
  step "build (scripts/build.sh)"
  scripts/build.sh >"$results.build.log" 2>&1 || { tail -n 30 "$results.build.log"; exit 1; }
  done_step
fi

run_quality() {
  local dir="$results/quality.new"
  rm -rf "$dir"
  describe "$dir"
  step "objects_cv: 5-fold cross-validation over the mOSD learn set, synthetic simple and clutter (30 each)"
  build/tests/core/objects/objects_cv --simple=30 --clutter=30 >"$dir/objects_cv.txt"
  done_step
  step "lccp_eval: PCL's LCCP scored like structure discovery (mOSD learn, synthetic simple and clutter)"
  build/tests/bench/lccp_eval --simple=30 --clutter=30 >"$dir/lccp_eval.txt"
  done_step

  local work
  work=$(mktemp -d)
  source scripts/local_server.sh
  trap 'stop_local_server; rm -rf "$work"' EXIT
  start_local_server "$work" bench
  for p in structure_discovery hough_mean_shift tabletop; do
    for d in mosd synthetic synthetic-clutter; do
      local set="$d:30"
      [ "$d" = mosd ] && set="$DISCERN_DATA_DIR/mosd/learn"
      step "discern-client --pipeline $p eval $d"
      build/bin/discern-client --server "127.0.0.1:$port" --pipeline "$p" eval "$set" --json \
        >"$dir/eval_${p}_${d}.json" 2>"$dir/eval_${p}_${d}.log"
      done_step
    done
  done
  stop_local_server
  trap - EXIT
  rm -rf "$work" "$results/quality"
  mv "$dir" "$results/quality"
}

run_speed() {
  local dir="$results/speed.new"
  rm -rf "$dir"
  describe "$dir"
  local common=(--benchmark_repetitions="$reps" --benchmark_report_aggregates_only=true --benchmark_out_format=json)
  step "structure_bench: DiscoverStructures, FH against OpenCV ximgproc (paired per frame)"
  build/tests/bench/structure_bench --benchmark_filter='BM_Structure_|BM_Fh10_PairedWithOpenCv' "${common[@]}" \
    --benchmark_out="$dir/structure_bench.json" >"$dir/structure_bench.txt"
  done_step
  step "lccp_bench: PCL's LCCP against DiscoverStructures at 1 and 2 threads"
  build/tests/bench/lccp_bench "${common[@]}" --benchmark_out="$dir/lccp_bench.json" >"$dir/lccp_bench.txt"
  done_step
  step "objects_bench: roles and the object segmentation"
  build/tests/bench/objects_bench "${common[@]}" --benchmark_out="$dir/objects_bench.json" >"$dir/objects_bench.txt"
  done_step
  step "planes_bench: Hough + mean shift, PCL tabletop"
  build/tests/bench/planes_bench "${common[@]}" --benchmark_out="$dir/planes_bench.json" >"$dir/planes_bench.txt"
  done_step
  step "recognition_bench: Recognize with the defaults, SIFT alone"
  build/tests/bench/recognition_bench --benchmark_filter='BM_Recognize/models:(10|100)/mode:0/|BM_SiftOnly/double_image:0' \
    "${common[@]}" --benchmark_out="$dir/recognition_bench.json" >"$dir/recognition_bench.txt"
  done_step
  rm -rf "$results/speed"
  mv "$dir" "$results/speed"
}

for h in "${halves[@]}"; do "run_$h"; done
step "docs/results.md"
python3 scripts/bench_report.py "$results" docs/results.md
done_step
echo "== bench.sh $what took $(($(date +%s) - t_all)) s"
