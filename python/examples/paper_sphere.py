"""The paper's sphere scene (Fig. 5) scripted in Python: a 2 cm sphere pressed 6 cm down into
the 10 x 10 x 5 block in 3 s, held for 0.5 s; plots the force on the sphere and the splits.

    python python/examples/paper_sphere.py [out.png] [--vtk DIR]

It is step for step what ``softbreak-server --offline --scene server/scenes/paper-sphere.json``
runs: the same state hash at the end (the package's tests check it).
"""

import sys

import numpy as np

import softbreak

START, END, T_END = (0.05, 0.05, 0.08), (0.05, 0.05, 0.02), 3.0  # the sphere's path


def sphere_position(t):
    """The scene's waypoints, interpolated as the runner does."""
    if t <= 0.0:
        return START
    if t >= T_END:
        return END
    s = (t - 0.0) / (T_END - 0.0)
    return tuple(a + s * (b - a) for a, b in zip(START, END))


def run(duration=3.5, vtk_dir=None, vtk_every=10):
    # Table 1, and the reaction over a skin the server's scene sets (the tool's force continuous)
    w = softbreak.World(dt=0.01, integrator="exponential", fracture=True, contact_skin=0.3)
    w.add_box(cells=(10, 10, 5), cell_size=0.01)
    w.anchor_region((-1, -1, -0.001), (1, 1, 0.001))  # the bottom face
    sphere = w.add_tool("sphere", radius=0.02, position=START)
    series = softbreak.vtk.VtkSeries(vtk_dir) if vtk_dir else None
    steps = round(duration / 0.01)
    t, force, splits = np.zeros(steps), np.zeros((steps, 3)), np.zeros(steps, dtype=int)
    if series:
        series.write(w)
    for k in range(steps):
        sphere.set_pose(sphere_position((k + 1) * 0.01), (1.0, 0.0, 0.0, 0.0))
        w.step(1)
        t[k], force[k], splits[k] = w.stats.time, sphere.force, w.stats.splits_total
        if series and ((k + 1) % vtk_every == 0 or k + 1 == steps):
            series.write(w)
    return w, t, force, splits


def plot(t, force, splits, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.6), dpi=110)
    ax.plot(t, force[:, 2], color="tab:blue", label="force on the sphere, up (N)")
    ax.axvline(T_END, color="grey", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force (N)")
    ax2 = ax.twinx()
    ax2.plot(t, splits, color="tab:orange", label="node splits (total)")
    ax2.set_ylabel("node splits")
    lines = ax.get_lines()[:1] + ax2.get_lines()
    ax.legend(lines, [line.get_label() for line in lines], loc="upper left", fontsize=8)
    ax.set_title("paper sphere scene: 2 cm sphere pressed 6 cm in 3 s into the 10x10x5 block", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)


if __name__ == "__main__":
    args = sys.argv[1:]
    vtk_dir = None
    if "--vtk" in args:
        i = args.index("--vtk")
        vtk_dir = args[i + 1]
        del args[i : i + 2]
    out = args[0] if args else "paper-sphere-force.png"
    w, t, force, splits = run(vtk_dir=vtk_dir)
    print(f"{w.stats.steps} steps, {w.stats.splits_total} splits, {w.fragment_count} fragments, "
          f"max force {np.linalg.norm(force, axis=1).max():.4g} N, state hash {w.state_hash:016x}")
    plot(t, force, splits, out)
    print("wrote", out)
