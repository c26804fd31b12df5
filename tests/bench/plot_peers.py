#!/usr/bin/python3
"""Draws the peer chart: microseconds per step against node count (log-log) for softbreak, the
plain spring loop and Bullet's btSoftBody at 1 and 10 iterations, from bench_peers' CSV (one run,
so the columns share the machine's noise), with the 1 kHz tick as a line. Unstable runs are drawn
hollow and labelled.

    /usr/bin/python3 tests/bench/plot_peers.py [bench_peers.csv] [out.png]
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
src = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "results", "bench_peers.csv")
out = sys.argv[2] if len(sys.argv) > 2 else os.path.join(HERE, "results", "chart6_speed_peers.png")

with open(src, newline="") as f:
    rows = list(csv.DictReader(f))
nodes = [int(r["nodes"]) for r in rows]

SERIES = [
    ("softbreak, 1 thread", "softbreak_us", "softbreak_stable", dict(color="tab:blue", marker="o")),
    ("softbreak, 2 threads (wall time)", "softbreak2_us", "softbreak2_stable",
     dict(color="tab:green", marker="s")),
    ("plain spring loop (no contact, no fracture)", "plain_loop_us", None,
     dict(color="gray", marker=".", linestyle="--")),
    ("Bullet btSoftBody, 1 iteration", "bullet1_us", "bullet1_stable", dict(color="tab:red", marker="^")),
    ("Bullet btSoftBody, 10 iterations", "bullet10_us", "bullet10_stable",
     dict(color="tab:orange", marker="v")),
]
fig, ax = plt.subplots(figsize=(7, 5))
for label, col, stable_col, style in SERIES:
    if col not in rows[0]:  # a CSV from before the column
        continue
    us = [float(r[col]) for r in rows]
    ax.plot(nodes, us, label=label, **style)
    if stable_col:
        for n, u, r in zip(nodes, us, rows):
            if r[stable_col] != "1":
                ax.plot([n], [u], marker=style["marker"], color=style["color"], markersize=14,
                        markerfacecolor="none")
                ax.annotate("unstable", (n, u), textcoords="offset points", xytext=(6, -12),
                            color=style["color"], fontsize=8)
ax.axhline(1000, color="black", linewidth=1)
ax.text(nodes[0], 1100, "1 kHz tick (1 ms)", fontsize=8)
for n, r in zip(nodes, rows):
    ax.annotate(r["mesh"], (n, float(r["softbreak_us"])), textcoords="offset points", xytext=(-10, 8),
                fontsize=8, color="tab:blue")
ax.set_xscale("log")
ax.set_yscale("log")
ax.set_xlabel("nodes")
ax.set_ylabel("µs per step (thread CPU time, median)")
ax.set_title("Cost per step: sphere pressed 1.5 cm, dt 1 ms, bottom anchored")
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize=8, loc="upper left")
fig.tight_layout()
fig.savefig(out, dpi=110)
print("wrote", out)
