#!/usr/bin/python3
"""Draws the speed-against-accuracy charts (PNG) from the committed CSV files in
tests/bench/results.

    /usr/bin/python3 tests/bench/plot_charts.py [results dir]

Runs with Debian's python3-matplotlib (no other package): csv parsing is done by hand.
"""
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

RESULTS = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")

STYLE = {
    "exponential": dict(color="tab:blue", marker="o"),
    "exponential x4": dict(color="tab:cyan", marker="s", linestyle="--"),
    "symplectic": dict(color="tab:red", marker="^"),
    "symplectic x4": dict(color="tab:orange", marker="v", linestyle="--"),
    "implicit": dict(color="tab:green", marker="D"),
    "exponential sleep": dict(color="tab:purple", marker="x", linestyle=":"),
    "implicit sleep": dict(color="olive", marker="+", linestyle=":"),
}
MESH_MARKERS = {"5x5x3": "v", "10x10x5": "o", "20x20x10": "s", "40x40x20": "D"}


def read(name):
    path = os.path.join(RESULTS, name)
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(s):
    try:
        v = float(s)
    except (TypeError, ValueError):
        return math.nan
    return v


def finite(v):
    return v == v and not math.isinf(v)


# ----------------------------------------------------------------------------------------------
# Chart 1 and 2: accuracy against cost, convergence order
runs = read("accuracy_runs.csv")
refs = {(r["scene"], r["mesh"]): r for r in read("accuracy_reference.csv")}
methods = []
for r in runs:
    if r["method"] not in methods:
        methods.append(r["method"])


def linearly_unstable(r):
    # rho > 1 for the top mode (bench_accuracy's theory column) although bounded over the run
    return num(r.get("theory_rho_top_mode", "nan")) > 1 + 1e-9


def series(scene, mesh, method, err="pos_error", slow=None):
    pts = [r for r in runs if r["scene"] == scene and r["mesh"] == mesh and r["method"] == method]
    ok = [r for r in pts if r["status"] == "ok" and finite(num(r[err])) and not linearly_unstable(r)]
    if slow is not None:
        slow.extend(r for r in pts if r["status"] == "ok" and finite(num(r[err])) and linearly_unstable(r))
    bad = [r for r in pts if r["status"] != "ok"]
    ok.sort(key=lambda r: num(r["dt"]))
    return ok, bad


def work_precision(ax, scene, mesh, err, title, method_list):
    notes = []
    for m in method_list:
        slow = []
        ok, bad = series(scene, mesh, m, err, slow)
        if ok:
            st = dict(STYLE.get(m, {}))
            ls = st.pop("linestyle", "-")
            ax.loglog([num(r["cpu_s_per_sim_s"]) for r in ok], [num(r[err]) for r in ok], linestyle=ls,
                      label=m, markersize=4, **st)
        if slow:
            st = STYLE.get(m, {})
            ax.loglog([num(r["cpu_s_per_sim_s"]) for r in slow], [num(r[err]) for r in slow], linestyle="none",
                      marker=st.get("marker", "o"), markerfacecolor="none", markeredgecolor=st.get("color", "k"),
                      markersize=7)
            dts = sorted(num(r["dt"]) for r in slow)
            notes.append("%s: rho > 1 but bounded over the run at dt = %s (hollow)" % (
                m, ", ".join("%.3g" % d for d in dts)))
        for kind in ("unstable", "diverging"):
            dts = sorted(num(r["dt"]) for r in bad if r["status"] == kind)
            if dts:
                span = "dt = %.3g" % dts[0] if len(dts) == 1 else "dt = %.3g .. %.3g" % (dts[0], dts[-1])
                notes.append("%s: %s at %s (%d runs)" % (m, kind, span, len(dts)))
    # The paper's own setting: exponential, dt = 0.01 (level 2), on the paper block.
    paper = [r for r in runs if r["scene"] == scene and r["mesh"] == mesh and r["method"] == "exponential"
             and abs(num(r["dt"]) - 0.01) < 1e-12]
    if paper:
        p = paper[0]
        if p["status"] == "ok":
            ax.loglog([num(p["cpu_s_per_sim_s"])], [num(p[err])], marker="*", markersize=16, color="gold",
                      markeredgecolor="k", linestyle="none", label="paper: exponential, dt 0.01", zorder=5)
        else:
            notes.insert(0, "paper setting (exponential, dt 0.01): %s" % p["status"].upper())
    ref = refs.get((scene, mesh))
    if ref is not None:
        floor = num(ref["pos_error_estimate" if err == "pos_error" else "force_error_estimate"])
        lo = ax.get_ylim()[0]
        if finite(floor) and floor > 0 and floor >= lo:
            ax.axhline(floor, color="grey", linestyle=":", linewidth=1)
            ax.text(0.02, floor, " reference error estimate %.1e" % floor,
                    transform=ax.get_yaxis_transform(), va="bottom", fontsize=7, color="grey")
        elif finite(floor):
            notes.append("reference error estimate %.1e (below the axis)" % floor)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("CPU s per simulated s (thread CPU, median)")
    ax.set_ylabel("RMS error / largest displacement" if err == "pos_error" else "RMS force error / largest force")
    ax.grid(True, which="both", alpha=0.3)
    if notes:
        ax.text(0.02, 0.02, "\n".join(notes), transform=ax.transAxes, fontsize=6.5, va="bottom",
                bbox=dict(facecolor="white", alpha=0.8, edgecolor="none"))


panels = [
    ("sag", "10x10x5", "pos_error", "(a) sag under gravity, 10x10x5, k = 3000"),
    ("press", "10x10x5", "pos_error", "(b) sphere press, 10x10x5, Table 1: positions"),
    ("press", "10x10x5", "force_error", "(b) sphere press, 10x10x5: tool force"),
    ("tet alpha 10", "1 tet", "pos_error", "(c) breathing tet, alpha = 10 (Table 1)"),
    ("tet alpha 0.05", "1 tet", "pos_error", "(c) breathing tet, alpha = 0.05"),
]
fig, axes = plt.subplots(2, 3, figsize=(17, 10.5))
for ax, (scene, mesh, err, title) in zip(axes.flat, panels):
    work_precision(ax, scene, mesh, err, title, methods)
handles, labels = axes.flat[0].get_legend_handles_labels()
for ax in axes.flat[1:5]:
    for h, l in zip(*ax.get_legend_handles_labels()):
        if l not in labels:
            handles.append(h)
            labels.append(l)
axes.flat[5].axis("off")
axes.flat[5].legend(handles, labels, loc="center", fontsize=10, title="method (one line each)")
fig.suptitle("Chart 1: work-precision (error against cost; runs that diverged are listed, not drawn)")
fig.tight_layout()
fig.savefig(os.path.join(RESULTS, "chart1_work_precision.png"), dpi=110)
plt.close(fig)

# Chart 1b: mesh sizes (three integrators).
fig, axes = plt.subplots(1, 2, figsize=(15, 6.5))
for ax, scene, title in [(axes[0], "sag", "sag under gravity (k = 3000)"), (axes[1], "press", "sphere press (Table 1)")]:
    meshes = [m for m in MESH_MARKERS if any(r["scene"] == scene and r["mesh"] == m for r in runs)]
    for mesh in meshes:
        for m in ["exponential", "symplectic", "implicit"]:
            ok, _ = series(scene, mesh, m)
            if not ok:
                continue
            ax.loglog([num(r["cpu_s_per_sim_s"]) for r in ok], [num(r["pos_error"]) for r in ok],
                      color=STYLE[m]["color"], marker=MESH_MARKERS[mesh], markersize=4,
                      label="%s %s" % (m, mesh), alpha=0.85)
    ax.set_title("Chart 1b: %s, by mesh size" % title, fontsize=10)
    ax.set_xlabel("CPU s per simulated s")
    ax.set_ylabel("RMS error / largest displacement")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
fig.tight_layout()
fig.savefig(os.path.join(RESULTS, "chart1b_work_precision_meshes.png"), dpi=110)
plt.close(fig)

# Chart 2: observed order p = log2(e(2h) / e(h)) between neighbouring levels, drawn at h. Pairs
# whose finer error is within 3x the reference's own error estimate are left out (there the
# reference, not the method, sets the error). accuracy_orders.csv adds the slope of a log-log
# least-squares fit of error against dt over the same points (robust to the press scene's noise).
def floor_of(scene, mesh, err):
    ref = refs.get((scene, mesh))
    if ref is None:
        return 0.0
    v = num(ref["pos_error_estimate" if err == "pos_error" else "force_error_estimate"])
    return v if finite(v) else 0.0


def lsq_slope(xs, ys):
    lx = [math.log(x) for x in xs]
    ly = [math.log(y) for y in ys]
    n = len(lx)
    mx, my = sum(lx) / n, sum(ly) / n
    sxx = sum((x - mx) ** 2 for x in lx)
    return sum((x - mx) * (y - my) for x, y in zip(lx, ly)) / sxx if sxx > 0 else math.nan


orders_out = []
fig, axes = plt.subplots(2, 3, figsize=(17, 10))
for ax, (scene, mesh, err, title) in zip(axes.flat, panels):
    floor = floor_of(scene, mesh, err)
    for m in methods:
        ok, _ = series(scene, mesh, m, err)
        by_level = {int(r["level"]): (num(r["dt"]), num(r[err])) for r in ok if num(r[err]) >= 3 * floor}
        xs, ps = [], []
        for lvl in sorted(by_level):
            if lvl - 1 in by_level and by_level[lvl][1] > 0 and by_level[lvl - 1][1] > 0:
                xs.append(by_level[lvl][0])
                ps.append(math.log2(by_level[lvl - 1][1] / by_level[lvl][1]))
        if xs:
            st = dict(STYLE.get(m, {}))
            ls = st.pop("linestyle", "-")
            ax.semilogx(xs, ps, linestyle=ls, label=m, markersize=4, **st)
            fine = sorted(zip(xs, ps))[:3]
            pts = sorted(by_level.values())
            orders_out.append((scene, mesh, err, m, sum(p for _, p in fine) / len(fine),
                               lsq_slope([d for d, _ in pts], [e for _, e in pts]), len(pts),
                               pts[0][0], pts[-1][0]))
    ax.axhline(1.0, color="k", linewidth=0.8)
    ax.axhline(2.0, color="k", linewidth=0.5, linestyle=":")
    ax.set_ylim(-1.5, 3.5)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("dt (s) of the finer run of each pair")
    ax.set_ylabel("observed order log2(e(2 dt) / e(dt))")
    ax.grid(True, which="both", alpha=0.3)
    if floor > 0:
        ax.text(0.02, 0.02, "points with errors < 3 x the reference error (%.1e) left out" % floor,
                transform=ax.transAxes, fontsize=7)
handles, labels = [], []
for ax in axes.flat[:5]:
    for h, l in zip(*ax.get_legend_handles_labels()):
        if l not in labels:
            handles.append(h)
            labels.append(l)
axes.flat[5].axis("off")
axes.flat[5].legend(handles, labels, loc="center", fontsize=10)
fig.suptitle("Chart 2: observed convergence order against dt (1 = first order)")
fig.tight_layout()
fig.savefig(os.path.join(RESULTS, "chart2_convergence_order.png"), dpi=110)
plt.close(fig)
with open(os.path.join(RESULTS, "accuracy_orders.csv"), "w") as f:
    f.write("scene,mesh,error,method,mean_order_three_finest_pairs,loglog_slope,points,dt_min,dt_max\n")
    for o in orders_out:
        f.write("%s,%s,%s,%s,%.3f,%.3f,%d,%.4g,%.4g\n" % o)

# ----------------------------------------------------------------------------------------------
# Chart 3: largest stable dt against k, m, alpha; measured (markers) and theory (lines)
stab = read("stability.csv")
fig, axes = plt.subplots(1, 3, figsize=(17, 5.8))
xlabels = {"k": "spring constant k (N/m)", "m": "node mass m (kg)", "alpha": "damping alpha (eq. 2)"}
for ax, sweep in zip(axes, ["k", "m", "alpha"]):
    rows = [r for r in stab if r["sweep"] == sweep]
    for m, color in [("exponential", "tab:blue"), ("symplectic", "tab:red")]:
        rs = sorted([r for r in rows if r["method"] == m], key=lambda r: num(r["value"]))
        if not rs:
            continue
        xs = [num(r["value"]) for r in rs]
        ax.loglog(xs, [num(r["theory_dt"]) for r in rs], color=color, label="%s theory (rho = 1)" % m)
        ax.loglog(xs, [num(r["theory_detectable_dt"]) for r in rs], color=color, linestyle=":", linewidth=1,
                  label="%s theory (rho^N = 2, what N steps can see)" % m)
        ax.loglog(xs, [num(r["measured_dt"]) for r in rs], color=color, marker="o", linestyle="none",
                  markerfacecolor="none", markersize=8, label="%s measured (bisection)" % m)
    rs = sorted([r for r in rows if r["method"] == "implicit"], key=lambda r: num(r["value"]))
    if rs:
        ax.loglog([num(r["value"]) for r in rs], [num(r["measured_dt"]) for r in rs], color="tab:green",
                  marker="^", linestyle="none", markersize=8, label="implicit: stable at every dt tested (marker = largest)")
    ax.axhline(0.01, color="grey", linestyle="--", linewidth=0.8, label="dt = 0.01 (the paper's step)")
    paper_x = {"k": 30, "m": 0.01, "alpha": 10}[sweep]
    ax.loglog([paper_x], [0.01], marker="*", markersize=16, color="gold", markeredgecolor="k", linestyle="none",
              label="paper: dt = 0.01 at Table 1", zorder=5)
    ax.set_xlabel(xlabels[sweep])
    ax.set_ylabel("largest stable dt (s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title("against %s (others at Table 1)" % sweep, fontsize=10)
axes[0].legend(fontsize=7, loc="lower left")
fig.suptitle("Chart 3: stability limits on the paper block (bottom anchored, no gravity)")
fig.tight_layout()
fig.savefig(os.path.join(RESULTS, "chart3_stability.png"), dpi=110)
plt.close(fig)

# ----------------------------------------------------------------------------------------------
# Chart 4: indentation against Hertz, compression fits
curves = read("indentation_curves.csv")
summ = read("indentation_summary.csv")
comp = read("indentation_compression.csv")
meta = read("indentation_meta.csv")[0]
R = num(meta["sphere_radius_m"])
res = sorted(set(int(r["resolution"]) for r in curves))
colors = plt.cm.viridis([i / max(1, len(res) - 1) * 0.85 for i in range(len(res))])
fig, axes = plt.subplots(1, 3, figsize=(18, 6))
for n, col in zip(res, colors):
    for contact, ls, mk in [("tool", "-", "o"), ("frictionless", "--", "s")]:
        rs = [r for r in curves if int(r["resolution"]) == n and r["contact"] == contact]
        d = [1e3 * num(r["depth_m"]) for r in rs]
        F = [1e3 * num(r["force_N"]) for r in rs]
        lab = "%dx%dx%d %s" % (n, n, n // 2, "library tool" if contact == "tool" else "frictionless (imposed)")
        axes[0].plot(d, F, color=col, linestyle=ls, marker=mk, markersize=4, label=lab)
        axes[1].loglog(d, F, color=col, linestyle=ls, marker=mk, markersize=4, label=lab)
    s = [r for r in summ if int(r["resolution"]) == n and r["contact"] == "tool"][0]
    Es, Ef = num(s["E_star_Pa"]), num(s["fitted_E_star_Pa"])
    dd = [0.05 * i for i in range(1, 101)]
    hz = [1e3 * 4.0 / 3.0 * Es * math.sqrt(R) * (x * 1e-3) ** 1.5 for x in dd]
    fit = [1e3 * 4.0 / 3.0 * Ef * math.sqrt(R) * (x * 1e-3) ** 1.5 for x in dd]
    axes[0].plot(dd, hz, color=col, linestyle=":", linewidth=1.2)
    axes[0].plot(dd, fit, color=col, linestyle="-.", linewidth=0.8)
    axes[1].loglog(dd, hz, color=col, linestyle=":", linewidth=1.2)
axes[0].plot([], [], color="k", linestyle=":", label="Hertz predicted: E* = E/(1-nu^2), rollers")
axes[0].plot([], [], color="k", linestyle="-.", linewidth=0.8, label="Hertz fit (E* fitted, tool, d <= 2 mm)")
f0 = [num(r["force_N"]) for r in curves if num(r["depth_m"]) == 0.00025]
y0 = 1e3 * min(f0) if f0 else 1.0
axes[1].loglog([0.25, 5], [0.5 * y0, 0.5 * y0 * 20 ** 1.5], color="k", linewidth=0.6, linestyle="-.", label="slope 1.5")
axes[1].loglog([0.25, 5], [0.5 * y0, 0.5 * y0 * 20], color="grey", linewidth=0.6, linestyle="-.", label="slope 1")
axes[0].set_xlabel("depth d (mm)")
axes[0].set_ylabel("force F (mN)")
axes[0].set_title("force against depth, 2 cm sphere, block 10 x 10 x 5 cm, k scaled with the cell", fontsize=9)
axes[0].legend(fontsize=7)
axes[1].set_xlabel("depth d (mm)")
axes[1].set_ylabel("force F (mN)")
axes[1].set_title("the same, log-log (Hertz: slope 1.5); fit over d <= %.0f mm" % (1e3 * num(meta["fit_max_depth_m"])), fontsize=9)
axes[1].legend(fontsize=7)
for a in axes[:2]:
    a.grid(True, which="both", alpha=0.3)
for n, col in zip(res, colors):
    for test, ls in [("rollers", "-"), ("plate_fixed_bottom", "--")]:
        rs = [r for r in comp if int(r["resolution"]) == n and r["test"] == test]
        axes[2].plot([100 * num(r["strain"]) for r in rs], [num(r["stress_Pa"]) for r in rs], color=col,
                     linestyle=ls, marker="o", markersize=4,
                     label="%dx%dx%d %s" % (n, n, n // 2, "rollers (uniaxial stress)" if test == "rollers" else "plate, bottom anchored"))
axes[2].set_xlabel("axial strain (%)")
axes[2].set_ylabel("stress F / A (Pa)")
axes[2].set_title("compression: modulus fit (slope)", fontsize=9)
axes[2].legend(fontsize=7)
axes[2].grid(True, alpha=0.3)
lines = []
for s in summ:
    if s["contact"] != "tool":
        continue
    lines.append("%sx%sx%d: E %.0f Pa, nu %.3f; tool exponent %.2f, E*fit/E* %.2f" % (
        s["resolution"], s["resolution"], int(s["resolution"]) // 2, num(s["E_rollers_Pa"]), num(s["nu"]),
        num(s["fitted_exponent"]), num(s["fitted_over_predicted"])))
axes[2].text(0.98, 0.02, "\n".join(lines), transform=axes[2].transAxes, fontsize=7, va="bottom", ha="right",
             bbox=dict(facecolor="white", alpha=0.85, edgecolor="none"))
def mesh(n):
    return "%sx%sx%d" % (n, n, int(n) // 2)


fig.suptitle("Chart 4: indentation against Hertz. Coarsest mesh within 5 %% of the finest (%s): %s at every depth, "
             "%s for d >= 2.5 mm" % (mesh(meta["finest"]), mesh(meta["coarsest_within_5pct"]),
                                      mesh(meta["coarsest_within_5pct_d_ge_2.5mm"])))
fig.tight_layout()
fig.savefig(os.path.join(RESULTS, "chart4_indentation.png"), dpi=110)
plt.close(fig)

# ----------------------------------------------------------------------------------------------
# Chart 7: cost per step against the share of nodes awake (bench_step's awake-fraction sweep)
if os.path.exists(os.path.join(RESULTS, "bench_step_awake.csv")):
    sweep = read("bench_step_awake.csv")
    scenes = []
    for r in sweep:
        if r["scene"] not in scenes:
            scenes.append(r["scene"])
    fig, axes = plt.subplots(1, len(scenes), figsize=(6 * len(scenes), 4.5))
    if len(scenes) == 1:
        axes = [axes]
    for ax, scene in zip(axes, scenes):
        rows = [r for r in sweep if r["scene"] == scene]
        offs = [num(r["off_us_per_step_median"]) for r in rows]
        for name, label, style in (("awake set", "sleeping, step over the awake set",
                                    dict(color="tab:purple", marker="o")),
                                   ("every node", "sleeping, step over every node",
                                    dict(color="tab:gray", marker="s", linestyle="--"))):
            pts = sorted((num(r["awake_fraction"]), num(r["ratio_to_off"]))
                         for r in rows if r["pass"] == name)
            ax.plot([p[0] for p in pts], [p[1] for p in pts], label=label, **style)
        offs.sort()
        ax.axhline(1.0, color="black", linewidth=1,
                   label="sleeping off, stepped alternately (median %.0f us)" % offs[len(offs) // 2])
        ax.set_xlim(right=1.15)
        ax.axvline(0.9, color="tab:red", linewidth=0.8, linestyle=":", label="past 90 % awake sleeping suspends")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("share of nodes awake (mean over the measured steps)")
        ax.set_ylabel("us per step / us per step with sleeping off (same run)")
        ax.set_title(scene)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Chart 7: cost per step against the awake share, relative to sleeping off "
                 "(sleep_speed from 1e-5 to 3e-2)")
    fig.tight_layout()
    fig.savefig(os.path.join(RESULTS, "chart7_awake_fraction.png"), dpi=110)
    plt.close(fig)
print("charts written to", RESULTS)

# ----------------------------------------------------------------------------------------------
# Chart 5: accuracy at rate. Every uniform and graded mesh of bench_indentation's "meshes" study a
# point: the largest |error| of the sphere's force over depths 1..5 mm against the finest uniform
# box (the reference), against CPU microseconds per 1 ms step of the same mesh.
if os.path.exists(os.path.join(RESULTS, "indentation_meshes_summary.csv")):
    msum = read("indentation_meshes_summary.csv")
    mcur = read("indentation_meshes.csv")
    ref_name = msum[0]["reference"]
    fig, axes = plt.subplots(1, 2, figsize=(15, 6))
    ax = axes[0]
    floor = 0.3  # % : where the reference itself (error 0) is drawn
    for s in msum:
        x = num(s["us_per_step"])
        e = 100 * num(s["max_rel_error_vs_reference_1_5mm"])
        e3 = 100 * abs(num(s["rel_error_vs_reference_3mm"]))
        uniform = s["uniform"] == "1"
        paper = s["mesh"] == "box 10x10x5"
        is_ref = s["mesh"] == ref_name
        col = "tab:blue" if uniform else "tab:red"
        ax.loglog([x], [max(e, floor)], marker="*" if paper else ("o" if uniform else "D"),
                  markersize=16 if paper else 9, color=col, markeredgecolor="k", linestyle="none")
        if not is_ref:
            ax.loglog([x], [max(e3, floor)], marker="_", markersize=12, color=col, linestyle="none")
        lab = "%s\n%s nodes%s%s" % (s["mesh"], s["nodes"], "\n(the paper's block)" if paper else "",
                                    "\n(reference: error 0)" if is_ref else "")
        ax.annotate(lab, (x, max(e, floor)), textcoords="offset points", xytext=(8, -4), fontsize=7)
    ax.axvline(1000, color="k", linestyle="--", linewidth=1)
    ax.text(1000, 60, " 1 ms tick", fontsize=8, va="top")
    ax.axhline(5, color="grey", linestyle=":", linewidth=1)
    ax.text(ax.get_xlim()[0] * 1.1 if ax.get_xlim()[0] > 0 else 10, 5.3, "5 %", fontsize=8, color="grey")
    ax.plot([], [], "o", color="tab:blue", markeredgecolor="k", label="uniform box (max over 1..5 mm)")
    ax.plot([], [], "D", color="tab:red", markeredgecolor="k", label="graded Gmsh block (max over 1..5 mm)")
    ax.plot([], [], "_", color="k", markersize=12, label="error at 3 mm")
    ax.set_xlabel("CPU microseconds per step (exponential, dt 1 ms, sphere 3 mm deep, no fracture)")
    ax.set_ylabel("largest |F / F_ref - 1| over depths 1..5 mm (%)")
    ax.set_title("accuracy at rate: force error against the %s box, against cost" % ref_name.replace("box ", ""),
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    ax = axes[1]
    names = [s["mesh"] for s in msum]
    cols = plt.cm.viridis([i / max(1, len(names) - 1) * 0.85 for i in range(len(names))])
    for name, col in zip(names, cols):
        rs = [r for r in mcur if r["mesh"] == name]
        uniform = rs[0]["uniform"] == "1"
        ax.plot([1e3 * num(r["depth_m"]) for r in rs], [1e3 * num(r["force_N"]) for r in rs], color=col,
                marker="o" if uniform else "D", linestyle="-" if uniform else "--", label=name)
    rs = [r for r in mcur if r["mesh"] == names[0]]
    dd = [0.05 * i for i in range(1, 101)]
    h1 = num(rs[0]["hertz_force_N"]) / (num(rs[0]["depth_m"]) * 1e3) ** 1.5
    ax.plot(dd, [1e3 * h1 * x ** 1.5 for x in dd], color="k", linestyle=":",
            label="Hertz, half-space (E* = E / (1 - 1/16))")
    ax.set_xlabel("depth d (mm)")
    ax.set_ylabel("force F (mN)")
    ax.set_title("force against depth, 2 cm sphere, 10 x 10 x 5 cm block, E = 6 kPa (material mode), "
                 "bottom anchored", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle("Chart 5: accuracy at rate. Each mesh a point; the paper's block starred; "
                 "the 1 ms haptic tick dashed")
    fig.tight_layout()
    fig.savefig(os.path.join(RESULTS, "chart5_accuracy_at_rate.png"), dpi=110)
    plt.close(fig)
    print("chart 5 written to", RESULTS)
