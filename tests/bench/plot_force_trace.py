#!/usr/bin/python3
"""Draws the force trace of one press of the scripted device (bench_realtime --trace): the force
the hand feels, the contacts and the splits against time, with and without the force-rate
limiter and the virtual coupling.

    /usr/bin/python3 tests/bench/plot_force_trace.py TRACE.csv OUT.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

src, out = sys.argv[1:3]
runs = {}
with open(src, newline="") as f:
    for r in csv.DictReader(f):
        d = runs.setdefault(r["config"], {"t": [], "f": [], "c": [], "s": []})
        d["t"].append(float(r["t_s"]))
        d["f"].append(float(r["force_n"]))
        d["c"].append(int(r["contacts"]))
        d["s"].append(int(r["splits"]))

style = {"raw": dict(color="black", lw=0.6, zorder=5), "limiter": dict(color="tab:blue", lw=1.6),
         "coupling": dict(color="tab:orange", lw=1.0),
         "limiter+coupling": dict(color="tab:green", lw=1.0, ls="--")}
fig, (ax, ac, az) = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True,
                                 gridspec_kw=dict(height_ratios=[3, 1.2, 1.2]))
for name, d in runs.items():
    ax.plot(d["t"], d["f"], label=name, **style.get(name, {}))
ax.set_ylabel("force on the hand (N)")
ax.legend(loc="upper right", fontsize=8)
ax.set_title("One press of the paper block at 5 cm/s, 1 kHz (bench_realtime --trace)")
raw = runs.get("raw") or next(iter(runs.values()))
ac.plot(raw["t"], raw["c"], color="tab:red", lw=0.8)
ac.set_ylabel("contacts")
az.plot(raw["t"], raw["s"], color="tab:purple", lw=1.0)
az.set_ylabel("splits")
az.set_xlabel("time (s)")
for a in (ax, ac, az):
    a.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(out, dpi=110)
print("wrote " + out)
