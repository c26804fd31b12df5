#!/usr/bin/env bash
# Soak of the real-time server under load: bench_realtime for SB_SOAK_SECONDS (600) at 1 kHz
# through softbreak-hub on loopback, while stress-ng (Debian, installed if missing) keeps both
# cores busy at normal priority; /proc/stat is read before and after so that the time the
# hypervisor took (steal) and the time stress-ng got are shown beside the misses, not guessed.
# Bounded: stress-ng stops by itself after the soak (its own --timeout) and is ended by PID.
#   bash tests/bench/soak_realtime.sh [build dir]      # about 10 minutes
#   SB_SOAK_SECONDS=60 SB_SOAK_RUNS=tcpq-device bash tests/bench/soak_realtime.sh
# Writes tests/bench/results/soak_realtime_<seconds>s.csv (bench_realtime's row per run, the load's
# columns and the steal readings added) and soak_realtime_<seconds>s.log.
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
trap 'rm -rf "$tmp"; [ -n "${stress_pid:-}" ] && kill "$stress_pid" 2>/dev/null || true;
  [ -n "${sampler_pid:-}" ] && kill "$sampler_pid" 2>/dev/null || true' EXIT
before=$(read_cpu)
stress-ng --cpu 2 --timeout "$((seconds + 30))s" --quiet &
stress_pid=$!
# Steal per virtual CPU, read every 10 ms for the soak's length (it stops by itself): how long
# the longest stretches are in which the hypervisor ran nothing of ours on a CPU.
python3 - "$((seconds + 5))" "$tmp/steal.txt" <<'PY' &
import sys, time
end = time.monotonic() + float(sys.argv[1])
out = open(sys.argv[2], "w")
def steal():
    vals = {}
    with open("/proc/stat") as f:
        for line in f:
            if line.startswith("cpu") and line[3].isdigit():
                p = line.split()
                vals[p[0]] = int(p[8])
    return vals
prev = steal()
run = {c: 0 for c in prev}
longest = {c: 0 for c in prev}
bursts = {c: 0 for c in prev}
while time.monotonic() < end:
    time.sleep(0.01)
    now = steal()
    for c in now:
        d = now[c] - prev[c]
        if d > 0:
            run[c] += d
            longest[c] = max(longest[c], run[c])
        else:
            if run[c] >= 2:
                bursts[c] += 1
            run[c] = 0
    prev = now
for c in sorted(longest):
    # /proc/stat counts in USER_HZ (100 a second): ticks of 10 ms
    out.write(f"{c} longest_steal_ms {10 * longest[c]} bursts_of_20ms_or_more {bursts[c]}\n")
PY
sampler_pid=$!
sleep 2
"$bench" --seconds "$seconds" --runs "$runs" --csv "$tmp/soak.csv" | sed "s|$tmp/||g" |
  tee "$results/soak_realtime_${seconds}s.log"
after=$(read_cpu)
wait "$sampler_pid" 2>/dev/null || true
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
} >"$results/soak_realtime_${seconds}s.csv"
echo "CPU time over the soak (both cores): see the last columns of $results/soak_realtime_${seconds}s.csv" |
  tee -a "$results/soak_realtime_${seconds}s.log"
tail -n +2 "$results/soak_realtime_${seconds}s.csv" | tee -a "$results/soak_realtime_${seconds}s.log"
echo "steal per virtual CPU, read every 10 ms:" | tee -a "$results/soak_realtime_${seconds}s.log"
tee -a "$results/soak_realtime_${seconds}s.log" <"$tmp/steal.txt"
