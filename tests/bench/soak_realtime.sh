#!/usr/bin/env bash
# Soak of the real-time server under load: bench_realtime for SB_SOAK_SECONDS (600) at 1 kHz
# through softbreak-hub on loopback, while stress-ng (Debian, installed if missing) keeps both
# cores busy at normal priority; /proc/stat is read before and after so that the time the
# hypervisor took (steal) and the time stress-ng got are shown beside the misses, not guessed.
# Bounded: stress-ng stops by itself after the soak (its own --timeout) and is ended by PID.
#   bash tests/bench/soak_realtime.sh [build dir]      # about 10 minutes
#   SB_SOAK_SECONDS=60 SB_SOAK_RUNS=tcpq-device bash tests/bench/soak_realtime.sh
# Writes tests/bench/results/soak_realtime.csv (bench_realtime's row per run, the load's
# columns added) and soak_realtime.log.
set -euo pipefail
cd "$(dirname "$0")/../.."
build="${1:-build-release}"
seconds="${SB_SOAK_SECONDS:-600}"
runs="${SB_SOAK_RUNS:-tcpq}"
results=tests/bench/results
bench="$build/tests/bench/bench_realtime"
[ -x "$bench" ] || { echo "no $bench: build the Release configuration first" >&2; exit 1; }
command -v stress-ng >/dev/null || apt-get install -y -q stress-ng >/dev/null

# cpu line of /proc/stat: user nice system idle iowait irq softirq steal (in ticks of 1/100 s)
read_cpu() { awk '/^cpu /{print $2, $3, $4, $5, $6, $7, $8, $9}' /proc/stat; }

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"; [ -n "${stress_pid:-}" ] && kill "$stress_pid" 2>/dev/null || true' EXIT
before=$(read_cpu)
stress-ng --cpu 2 --timeout "$((seconds + 30))s" --quiet &
stress_pid=$!
sleep 2
"$bench" --seconds "$seconds" --runs "$runs" --csv "$tmp/soak.csv" | sed "s|$tmp/||g" |
  tee "$results/soak_realtime.log"
after=$(read_cpu)
kill "$stress_pid" 2>/dev/null || true
wait "$stress_pid" 2>/dev/null || true
stress_pid=
# Shares of the whole soak's CPU time (both cores) by kind.
shares=$(python3 - "$before" "$after" <<'PY'
import sys
b = [int(v) for v in sys.argv[1].split()]
a = [int(v) for v in sys.argv[2].split()]
d = [y - x for x, y in zip(b, a)]
total = sum(d) or 1
names = ["user", "nice", "system", "idle", "iowait", "irq", "softirq", "steal"]
print(",".join(f"{100.0 * v / total:.2f}" for v in d))
print("; ".join(f"{n} {100.0 * v / total:.2f} %" for n, v in zip(names, d)), file=sys.stderr)
PY
)
{
  head -1 "$tmp/soak.csv" | sed 's/$/,load,cpu_user_pct,cpu_nice_pct,cpu_system_pct,cpu_idle_pct,cpu_iowait_pct,cpu_irq_pct,cpu_softirq_pct,cpu_steal_pct/'
  tail -n +2 "$tmp/soak.csv" | sed "s/\$/,stress-ng --cpu 2,$shares/"
} >"$results/soak_realtime.csv"
echo "CPU time over the soak (both cores): see the last columns of $results/soak_realtime.csv" |
  tee -a "$results/soak_realtime.log"
tail -n +2 "$results/soak_realtime.csv" | tee -a "$results/soak_realtime.log"
