#!/usr/bin/env bash
# The README's speed numbers from one command: builds bench_step and the peer benchmark (Bullet's
# btSoftBody from Debian's libbullet-dev, installed here if missing) in their own Release build
# directory, runs them one after the other (run nothing heavy beside them) and draws the peer
# chart.
#   bash tests/bench/run_speed.sh                  # about 3 minutes on 2 cores
#   SB_SKIP_DEPS=1 bash tests/bench/run_speed.sh   # skip installing packages
#   SB_REPEATS=5 SB_BUILD_DIR=/tmp/b bash tests/bench/run_speed.sh
# Outputs: tests/bench/bench_step.csv, tests/bench/results/bench_peers.csv and
# chart6_speed_peers.png, and each program's log beside them.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
results="$root/tests/bench/results"
build="${SB_BUILD_DIR:-$root/build-speed}"
repeats="${SB_REPEATS:-5}"

if [ "${SB_SKIP_DEPS:-0}" != 1 ]; then
  bash tests/install_deps.sh
  if ! pkg-config --exists bullet; then
    apt-get install -y -q libbullet-dev
  fi
fi

cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSOFTBREAK_BUILD_SERVER=OFF \
  -DSOFTBREAK_BUILD_RENDER=OFF -DSOFTBREAK_BUILD_TESTS=ON -DSOFTBREAK_BUILD_BENCH=ON \
  -DSOFTBREAK_BENCH_PEERS=ON >/dev/null
cmake --build "$build" -j "$(nproc)" --target bench_step bench_peers

mkdir -p "$results"
echo "=== bench_step"
"$build/tests/bench/bench_step" tests/bench/bench_step.csv "$repeats" | tee "$results/bench_step.log"
echo "=== bench_peers"
"$build/tests/bench/bench_peers" "$results/bench_peers.csv" "$((repeats + 2))" |
  tee "$results/bench_peers.log"
/usr/bin/python3 tests/bench/plot_peers.py "$results/bench_peers.csv" "$results/chart6_speed_peers.png"
