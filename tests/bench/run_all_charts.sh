#!/usr/bin/env bash
# Regenerates every speed-against-accuracy CSV and chart on a fresh machine: installs what is
# missing, builds the benchmarks (Release, own build directory), runs them one after the other
# (they time themselves with thread CPU clocks, so run nothing heavy beside them) and draws the
# PNGs.
#   bash tests/bench/run_all_charts.sh            # everything (about 21 minutes on 2 cores)
#   SB_SKIP_DEPS=1 bash tests/bench/run_all_charts.sh   # skip tests/install_deps.sh
#   SB_BUILD_DIR=/tmp/b bash tests/bench/run_all_charts.sh
# Outputs: tests/bench/results/*.csv, *.png; a log of each program's output beside them.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
results="$root/tests/bench/results"
build="${SB_BUILD_DIR:-$root/build-charts}"
start=$(date +%s)

if [ "${SB_SKIP_DEPS:-0}" != 1 ]; then
  bash tests/install_deps.sh
fi

echo "=== configure and build (Release) in $build"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSOFTBREAK_BUILD_SERVER=OFF \
  -DSOFTBREAK_BUILD_RENDER=OFF -DSOFTBREAK_BUILD_TESTS=ON -DSOFTBREAK_BUILD_BENCH=ON >/dev/null
cmake --build "$build" -j "$(nproc)" --target bench_accuracy bench_stability bench_indentation \
  bench_step

mkdir -p "$results"
# run NAME [LOG [ARGS...]]: one benchmark, its output also in results/LOG.log (default NAME)
run() {
  local name=$1 log=${2:-$1}
  shift $(( $# < 2 ? $# : 2 ))
  echo "=== $log"
  local t0
  t0=$(date +%s)
  "$build/tests/bench/$name" "$results" "$@" | tee "$results/$log.log"
  echo "--- $log: $(( $(date +%s) - t0 )) s"
}
run bench_stability
run bench_indentation
# accuracy at rate (chart 5): uniform and graded meshes in material mode, about 7 minutes of CPU
run bench_indentation bench_indentation_meshes meshes
run bench_accuracy
echo "=== bench_step (step cost, split cost, awake-fraction sweep)"
"$build/tests/bench/bench_step" "$results/bench_step.csv" 3 "$results/bench_step_awake.csv" |
  tee "$results/bench_step.log"

echo "=== charts"
/usr/bin/python3 tests/bench/plot_charts.py "$results"
echo "=== all done in $(( $(date +%s) - start )) s; results in $results"
