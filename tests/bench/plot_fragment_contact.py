#!/usr/bin/python3
"""Draws bench_fragment_contact's numbers: the paper press's step with fragment contact off and
on, and the stage alone, per repeat (medians over its steps), before and after a change, both
measured in the same run.

    /usr/bin/python3 tests/bench/plot_fragment_contact.py BEFORE.csv AFTER.csv OUT.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

before_csv, after_csv, out = sys.argv[1:4]


def rows(path):
    return [r for r in csv.DictReader(open(path, newline="")) if r["repeat"] != "median"]


fig, ax = plt.subplots(figsize=(8, 4.6))
columns = (("off_us", "step, fragment contact off"), ("on_us", "step, fragment contact on"),
           ("stage_us", "the stage alone"))
colours = ("tab:gray", "tab:blue", "tab:orange")
for g, (label, path) in enumerate((("before", before_csv), ("after", after_csv))):
    data = rows(path)
    for c, ((key, name), colour) in enumerate(zip(columns, colours)):
        values = sorted(float(r[key]) for r in data)
        x = g * 4 + c
        ax.bar(x, values[len(values) // 2], color=colour, label=name if g == 0 else None)
        ax.plot([x] * len(values), values, "k.", ms=3)
ax.set_xticks([1, 5], ["before", "after"])
ax.set_ylabel("µs per step (median over steps; dots: repeats)")
ax.set_yscale("log")
ax.set_title("Fragment contact on the paper press (10x10x5, sphere, fracture)")
ax.grid(alpha=0.3, axis="y")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(out, dpi=110)
