#!/usr/bin/python3
"""Draws bench_continuity's numbers: the largest change of the tool's force a tick at a split
tick of the sustained tearing, over the median change a tick, for each inversion guard ramp with
the paper's held-set reaction and with the reaction's skin (contact_skin), per scene and time
step (bars), with the guard off as a dashed line.

    /usr/bin/python3 tests/bench/plot_continuity.py RAMPS.csv NO_GUARD.csv OUT.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ramps_csv, no_guard_csv, out = sys.argv[1:4]
rows = list(csv.DictReader(open(ramps_csv, newline="")))
off = {(r["scene"], r["dt"]): float(r["sustained_ratio"])
       for r in csv.DictReader(open(no_guard_csv, newline=""))
       if float(r.get("skin", 0)) == 0}
fig, axes = plt.subplots(1, 2, figsize=(11, 5.4))
for ax, dt in zip(axes, ("0.01", "0.001")):
    scenes = ["sphere", "cylinder"]
    combos = sorted({(float(r.get("skin", 0)), float(r["ramp"])) for r in rows})
    width = 0.8 / len(combos)
    for j, (skin, ramp) in enumerate(combos):
        vals = [next(float(r["sustained_ratio"]) for r in rows
                     if r["scene"] == s and r["dt"] == dt and float(r["ramp"]) == ramp
                     and float(r.get("skin", 0)) == skin)
                for s in scenes]
        label = f"guard_ramp {ramp:g}" + (" (eq. 6's step)" if ramp == 0 else "")
        if skin > 0:
            label = f"contact_skin {skin:g}, " + label
        ax.bar([i + (j - (len(combos) - 1) / 2) * width for i in range(len(scenes))], vals, width,
               label=label, hatch="//" if skin > 0 else None)
    for i, s in enumerate(scenes):
        if (s, dt) in off:
            ax.hlines(off[(s, dt)], i - 0.42, i + 0.42, colors="k", linestyles="--",
                      label="guard off" if i == 0 else None)
    ax.axhline(2, color="tab:red", lw=1, label="target 2x")
    ax.set_xticks(range(len(scenes)), scenes)
    ax.set_title(f"dt = {float(dt) * 1000:g} ms")
    ax.set_ylabel("largest change at a split tick / median change")
    ax.set_yscale("log")
fig.suptitle("Sustained tearing: the tool's force change at split ticks (bench_continuity)")
handles, labels = axes[0].get_legend_handles_labels()
fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=7)
fig.tight_layout(rect=(0, 0.16, 1, 1))
fig.savefig(out, dpi=110)
