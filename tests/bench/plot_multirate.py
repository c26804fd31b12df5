#!/usr/bin/python3
"""Draws bench_multirate's numbers: the force error of multirate rendering against full-rate
stepping, by body rate divisor, for the local linear model and the zero-order hold (left), and
the force of a stretch of the wobble at N = 4 with the ticks a body step landed on (right).

    /usr/bin/python3 tests/bench/plot_multirate.py ERRORS.csv TRACE.csv OUT.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

errors_csv, trace_csv, out = sys.argv[1:4]
rows = list(csv.DictReader(open(errors_csv, newline="")))
trace = list(csv.DictReader(open(trace_csv, newline="")))

fig, (ae, at) = plt.subplots(1, 2, figsize=(12, 4.6), gridspec_kw=dict(width_ratios=[1, 1.3]))
style = {"linear": dict(color="tab:blue", marker="o"), "hold": dict(color="tab:red", marker="s")}
for motion, ls in (("press", "-"), ("wobble", "--")):
    for model in ("linear", "hold"):
        sel = [r for r in rows if r["motion"] == motion and r["rendering"] == model]
        n = [int(r["divisor"]) for r in sel]
        ae.plot(n, [100 * float(r["rms_rel"]) for r in sel], ls=ls, **style[model],
                label=f"{motion}, {'local linear model' if model == 'linear' else 'zero-order hold'}")
ae.set_xscale("log", base=2)
ae.set_xticks([1, 2, 4, 8], ["1", "2", "4", "8"])
ae.set_xlabel("body steps every N ticks (body rate 1000 / N Hz)")
ae.set_ylabel("RMS force error (% of the full-rate peak)")
ae.set_title("Multirate against full-rate stepping, paper block")
ae.grid(alpha=0.3)
ae.legend(fontsize=8)

window = [r for r in trace if 1100 <= int(r["tick"]) < 1300]
t = [int(r["tick"]) for r in window]
at.plot(t, [float(r["full_rate_fz"]) for r in window], color="black", lw=1.6,
        label="full rate (body step every tick)")
at.plot(t, [float(r["linear4_fz"]) for r in window], color="tab:blue", lw=1.0,
        label="N = 4, local linear model")
at.plot(t, [float(r["hold4_fz"]) for r in window], color="tab:red", lw=1.0,
        label="N = 4, zero-order hold")
for r in window:
    if r["landing4"] == "1":
        at.axvline(int(r["tick"]), color="0.85", lw=0.5, zorder=0)
at.set_xlabel("tick (1 ms); grey: a body step lands")
at.set_ylabel("force z (N)")
at.set_title("Wobble, 1 mm at 2 Hz at 7 mm depth")
at.legend(fontsize=8)
fig.tight_layout()
fig.savefig(out, dpi=110)
print("wrote", out)
