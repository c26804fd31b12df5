"""The Python package against the C API: defaults, counts, arrays, errors, refusals."""

import ctypes
import inspect
import math
import os

import numpy as np
import pytest

import softbreak
from softbreak import _capi
from conftest import DATA


def box_world(**kw):
    w = softbreak.World(**kw)
    w.add_box()
    return w


# --- definitions: the keyword defaults are the C defaults -----------------------------------
def test_world_keyword_defaults_are_the_c_defaults():
    c = softbreak.default_world_def()
    params = inspect.signature(softbreak.World.__init__).parameters
    py = {k: p.default for k, p in params.items() if k != "self"}
    assert set(py) == set(c)
    for k, v in c.items():
        d = py[k]
        assert (tuple(d) if isinstance(d, tuple) else d) == v, k
    assert softbreak.World().definition == c


def test_table1_defaults_as_the_header_documents():
    c = softbreak.default_world_def()
    assert (c["node_mass"], c["damping_alpha"], c["spring_k"], c["stretch_limit"], c["dt"]) == (
        0.01, 10.0, 30.0, 1.3, 0.01,
    )  # fmt: skip
    assert c["cg_tolerance"] == 1e-8 and c["cg_max_iterations"] == 100
    assert c["max_splits_per_step"] == 16 and c["sleep_time"] == 0.1


def test_box_and_tool_keyword_defaults_are_the_c_defaults():
    b = _capi.lib.sb_default_box_def()
    p = inspect.signature(softbreak.World.add_box).parameters
    assert tuple(p["cells"].default) == tuple(b.cells)
    assert p["cell_size"].default == b.cell_size
    assert tuple(p["origin"].default) == tuple(b.origin)
    t = _capi.lib.sb_default_tool_def()
    p = inspect.signature(softbreak.World.add_tool).parameters
    assert p["radius"].default == t.radius and p["half_length"].default == t.half_length
    assert tuple(p["half_extents"].default) == tuple(t.half_extents)
    assert tuple(p["position"].default) == tuple(t.pose.position)
    assert tuple(p["orientation"].default) == tuple(t.pose.orientation)
    assert p["shape"].default == "sphere" and t.shape == 0
    assert p["contact"].default == "auto" and t.contact == 0


def test_render_def_mirrors_the_c_defaults():
    d = _capi.lib.sb_default_render_def()
    assert (d.width, d.height, d.supersample) == (640, 480, 2)
    assert tuple(d.camera.up) == (0, 0, 1) and d.camera.fov_degrees == 30
    assert d.style.tool_opacity == 0.35 and d.style.strain_max == 0.3
    assert d.style.lights == 2 and d.style.show_legend == 0
    assert tuple(d.style.crack_colour) == (0.90, 0.35, 0.20)


def test_set_definition_changes_stepping_and_refuses_masses():
    w = box_world()
    w.set_definition(integrator="implicit_euler", substeps=2, gravity=(0, 0, -1))
    d = w.definition
    assert d["integrator"] == "implicit_euler" and d["substeps"] == 2 and d["gravity"] == (0, 0, -1)
    with pytest.raises(softbreak.Error) as e:
        w.set_definition(node_mass=0.02)
    assert e.value.status_name == "SB_ERR_INVALID" and "node_mass" in e.value.message
    assert w.definition == d
    with pytest.raises(TypeError):
        w.set_definition(no_such_field=1)


def test_docstrings_come_from_the_header():
    assert "Table 1" in softbreak.World.__doc__
    for f in (softbreak.World.step, softbreak.World.add_box, softbreak.World.split_node,
              softbreak.World.add_mesh, softbreak.Tool.set_pose, softbreak.Tool.place):
        assert f.__doc__ and len(f.__doc__) > 40, f.__name__
    assert "positions" in inspect.signature(softbreak.World.add_mesh).parameters


# --- counts, arrays -------------------------------------------------------------------------
def test_quick_start_shape():
    w = softbreak.World()
    w.add_box()
    w.step(10)
    x = w.positions
    assert x.shape == (726, 3) and x.dtype == np.float64 and x.flags.c_contiguous
    assert w.stats.steps == 10 and w.stats.time == pytest.approx(0.1)


def test_box_counts_and_arrays_against_the_c_api():
    w = box_world()
    c = w.counts
    assert (c.nodes, c.springs, c.tets, c.anchored, c.capacity_nodes) == (726, 3625, 2500, 0, 10000)
    raw = _capi.Counts()
    assert _capi.lib.sb_world_get_counts(w.handle, ctypes.byref(raw)) == 0
    assert (raw.nodes, raw.springs, raw.tets) == (c.nodes, c.springs, c.tets)
    # The arrays' shapes and dtypes.
    shapes = {
        "positions": ((726, 3), np.float64), "velocities": ((726, 3), np.float64),
        "rest_positions": ((726, 3), np.float64), "masses": ((726,), np.float64),
        "anchors": ((726,), np.bool_), "tets": ((2500, 4), np.int32),
        "springs": ((3625, 2), np.int32), "rest_lengths": ((3625,), np.float64),
        "tet_fragments": ((2500,), np.int32),
    }  # fmt: skip
    for name, (shape, dtype) in shapes.items():
        a = getattr(w, name)
        assert a.shape == shape and a.dtype == dtype, name
    # Values: a grid of 1 cm, masses 0.01, springs as long as their ends' distance.
    x = w.positions
    assert np.array_equal(x, w.rest_positions)
    assert np.allclose(np.unique(x[:, 0]), np.arange(11) * 0.01)
    assert np.all(w.masses == 0.01) and w.stats.total_mass == pytest.approx(7.26, abs=1e-12)
    ends = w.springs
    assert np.allclose(np.linalg.norm(x[ends[:, 0]] - x[ends[:, 1]], axis=1), w.rest_lengths)
    # The C layout: flat x0 y0 z0 x1 ..., as the C call writes it.
    flat = (ctypes.c_double * (3 * 726))()
    assert _capi.lib.sb_world_get_positions(w.handle, flat, 726) == 0
    assert np.array_equal(np.frombuffer(flat, dtype=np.float64).reshape(-1, 3), x)
    s = w.surface
    assert s.triangles.shape[1] == 3 and s.triangles.dtype == np.int32
    assert s.crack.dtype == np.bool_ and not s.crack.any()  # no crack before a split
    assert len(s.tets) == len(s.triangles) == 2 * 2 * (100 + 50 + 50)  # two per outer square
    assert w.fragment_count == 1 and np.all(w.tet_fragments == 0)
    q = w.mesh_quality
    assert q.tets == 2500 and q.min_edge == pytest.approx(0.01) and q.max_dihedral_deg == 90


def test_arrays_are_copies_that_outlive_steps_and_the_world():
    w = box_world()
    t = w.add_tool(position=(0.05, 0.05, 0.055))
    x0 = w.positions
    kept = x0.copy()
    w.step(5)
    assert np.array_equal(x0, kept) and not np.array_equal(w.positions, x0)
    x0[:] = 0  # writing into a returned array does not touch the world
    assert not np.array_equal(w.positions, x0)
    w.close()
    assert np.array_equal(kept.shape, (726, 3))
    with pytest.raises(softbreak.Error) as e:
        w.step(1)
    assert e.value.status_name == "SB_ERR_NULL"
    with pytest.raises(softbreak.Error):
        t.set_pose((0, 0, 0))


def test_add_mesh_from_arrays_matches_the_box():
    box = box_world()
    w = softbreak.World()
    x64 = box.positions
    w.add_mesh(x64, box.tets.astype(np.int64))  # int64 indices are accepted (converted)
    assert w.counts == box.counts
    assert np.array_equal(w.positions, x64) and np.array_equal(w.tets, box.tets)


def test_loaders_tetgen_and_gmsh():
    a = softbreak.World()
    a.load_tetgen(os.path.join(DATA, "cube5.node"), os.path.join(DATA, "cube5.ele"))
    b = softbreak.World()
    b.load_gmsh(os.path.join(DATA, "cube5_v41.msh"))
    assert a.counts.tets == 5 and a.counts.nodes == 8
    assert b.counts.tets == a.counts.tets and b.counts.nodes == a.counts.nodes
    with pytest.raises(softbreak.Error) as e:
        a.load_gmsh(os.path.join(DATA, "no_such.msh"))
    assert e.value.status_name == "SB_ERR_IO" and "no_such.msh" in e.value.message
    with pytest.raises(softbreak.Error) as e:
        a.load_gmsh(os.path.join(DATA, "cube5_v22_truncated.msh"))
    assert e.value.status_name == "SB_ERR_PARSE"
    assert a.counts.tets == 5  # refused loads left the world as it was


# --- anchors, tools, splits, events, warnings, stats ----------------------------------------
def test_anchors_tools_and_the_force():
    w = box_world()
    assert w.anchor_region((-1, -1, -1e-3), (1, 1, 1e-3)) == 121
    w.anchor_node(0, False)
    a = w.anchors
    assert a.sum() == 120 and not a[0] and w.counts.anchored == 120
    w.anchor_node(0)
    t = w.add_tool("sphere", radius=0.02, position=(0.05, 0.05, 0.07))
    assert w.tools == (t,)
    for k in range(1, 101):
        t.set_pose((0.05, 0.05, 0.07 - 0.0002 * k))
        w.step(1)
    wr = t.wrench
    assert wr.force.shape == (3,) and wr.force[2] > 0 and wr.contacts > 0
    pos, quat = t.pose
    assert pos[2] == pytest.approx(0.05) and np.array_equal(quat, [1, 0, 0, 0])
    assert t.definition["shape"] == "sphere" and t.definition["radius"] == 0.02
    t.place((0.5, 0.5, 0.5))
    assert t.pose[0][0] == 0.5
    t.destroy()
    assert w.tools == ()
    with pytest.raises(softbreak.Error):
        t.set_pose((0, 0, 0))


def test_cut_plane_and_cut_surface():
    w = box_world()
    c0 = w.counts
    assert c0.capacity_tets == 2 * c0.tets and c0.cut_tets == 0
    assert len(w.cut_surface().triangles) == 0
    cut = w.cut_plane((0.0437, 0.05, 0.02), (1, 0, 0))
    c1 = w.counts
    assert cut > 100 and c1.cut_tets == 2 * cut and w.fragment_count == 2
    assert c1.tets == c0.tets + cut and c1.nodes > c0.nodes
    assert w.stats.total_mass == pytest.approx(7.26, abs=1e-12)
    cs = w.cut_surface()
    on_cut = cs.triangles[cs.crack]
    assert len(on_cut) > 0 and np.all(np.abs(on_cut[..., 0] - 0.0437) < 1e-12)
    assert set(np.unique(cs.tets)) <= set(range(c1.tets))
    with pytest.raises(softbreak.Error, match="plane_normal"):
        w.cut_plane((0, 0, 0), (0, 0, 0))
    small = softbreak.World(max_tets=2500)
    small.add_box()
    with pytest.raises(softbreak.Error, match="max_tets"):
        small.cut_plane((0.0437, 0.05, 0.02), (1, 0, 0))
    assert small.counts.tets == 2500


def test_blade_cuts_the_block_in_two():
    w = box_world()
    w.anchor_region((-1, -1, -1e-3), (1, 1, 1e-3))
    s = math.sqrt(0.5)  # the edge (local x) along world y
    t = w.add_tool(
        "blade", half_extents=(0.07, 0.00025, 0.03), position=(0.0437, 0.05, 0.09),
        orientation=(s, 0, 0, s),
    )  # fmt: skip
    assert t.definition["shape"] == "blade"
    cut = 0
    for k in range(1, 125):
        t.set_pose((0.0437, 0.05, 0.09 - 0.0005 * k), (s, 0, 0, s))
        w.step(1)
        cut += w.events.tets_cut
    assert cut == 250 and w.fragment_count == 2 and w.counts.cut_tets == 500
    with pytest.raises(softbreak.Error, match="half_extents"):
        w.add_tool("blade", half_extents=(0.07, 0.0, 0.03))


def test_split_node_events_warnings_and_stats():
    w = box_world()
    v0 = w.topology_version
    centre = int(np.argmin(np.linalg.norm(w.positions - (0.05, 0.05, 0.02), axis=1)))
    new = w.split_node(centre, (1, 0, 0))
    assert new == 726 and w.counts.nodes == 727 and w.topology_version != v0
    assert w.stats.splits_total == 1 and w.stats.total_mass == pytest.approx(7.26, abs=1e-12)
    # Fracture under a pressing sphere: events, warnings and stats as the C structs say.
    w = box_world()
    w.anchor_region((-1, -1, -1e-3), (1, 1, 1e-3))
    t = w.add_tool(position=(0.05, 0.05, 0.06))
    t.set_pose((0.05, 0.05, 0.02))
    w.step(1)
    ev = w.events
    assert set(ev.warnings) == set(softbreak.WARNINGS) and len(softbreak.WARNINGS) == 6
    assert ev.splits >= 0 and ev.splits_deferred >= 0
    for _ in range(60):
        w.step(1)
    st = w.stats
    assert st.steps == 61 and st.splits_total > 0 and w.counts.nodes == 726 + st.splits_total
    assert st.total_mass == 7.26 or math.isclose(st.total_mass, 7.26, rel_tol=0, abs_tol=1e-12)
    assert len(st.momentum) == 3 and st.kinetic_energy > 0
    assert w.warnings == {n: w.warning_count(n) for n in softbreak.WARNINGS}
    assert isinstance(w.state_hash, int) and 0 <= w.state_hash < 2**64


# --- errors: every refusal raises and leaves the world as it was ------------------------------
def refused(w, call, status_name, words=()):
    before = (w.state_hash, w.counts, w.topology_version)
    with pytest.raises(softbreak.Error) as e:
        call()
    assert e.value.status_name == status_name, e.value
    assert e.value.message and all(word in e.value.message for word in words), e.value.message
    assert e.value.message == _capi.lib.sb_last_error().decode()
    assert (w.state_hash, w.counts, w.topology_version) == before
    return e.value


def test_refusals_raise_with_the_c_message_and_change_nothing():
    w = box_world()
    w.step(3)
    x = w.positions
    bad_x = x.copy()
    bad_x[5, 1] = np.nan
    refused(w, lambda: w.step(-1), "SB_ERR_RANGE", ["steps"])
    refused(w, lambda: w.anchor_node(10**6, True), "SB_ERR_RANGE", ["node"])
    refused(w, lambda: w.set_state(positions=bad_x), "SB_ERR_INVALID")
    refused(w, lambda: w.add_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 2, 9]]),
            "SB_ERR_RANGE")  # fmt: skip
    refused(w, lambda: w.add_mesh([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], [[0, 1, 2, 3]]),
            "SB_ERR_INVALID", ["degenerate"])  # fmt: skip
    refused(w, lambda: w.add_box(cells=(0, 1, 1)), "SB_ERR_RANGE")
    refused(w, lambda: w.add_tool(radius=-1), "SB_ERR_INVALID", ["radius"])
    refused(w, lambda: w.add_tool(orientation=(0, 0, 0, 0)), "SB_ERR_INVALID")
    refused(w, lambda: w.split_node(0, (0, 0, 1)), "SB_ERR_INVALID")
    refused(w, lambda: w.warning_count(17), "SB_ERR_RANGE")
    refused(w, lambda: w.load_tetgen(os.path.join(DATA, "cube5.node"),
                                     os.path.join(DATA, "cube5_badindex.ele")),
            "SB_ERR_PARSE")  # fmt: skip
    assert np.array_equal(w.positions, x)
    t = w.add_tool(position=(1, 1, 1))
    refused(w, lambda: t.set_pose((0, 0, 0), (0, 0, 0, 0)), "SB_ERR_INVALID")
    refused(w, lambda: t.set_pose((np.inf, 0, 0)), "SB_ERR_INVALID")
    with pytest.raises(softbreak.Error) as e:
        softbreak.World(dt=-1)
    assert e.value.status_name == "SB_ERR_INVALID" and "dt" in e.value.message


def test_python_side_checks():
    w = box_world()
    with pytest.raises(ValueError):
        softbreak.World(integrator="runge_kutta")
    with pytest.raises(ValueError):
        w.add_mesh(np.zeros((4, 2)), [[0, 1, 2, 3]])
    with pytest.raises(ValueError):
        w.set_state(positions=np.zeros((3, 3)))
    with pytest.raises(ValueError):
        w.add_mesh(np.zeros((4, 3)), [[0, 1, 2, 2**40]])
    with pytest.raises(TypeError):
        softbreak.World(no_such_field=1)
    # an int32 field given a value it cannot hold is refused by name, not wrapped (2**32 + 2
    # would reach the library as 2)
    with pytest.raises(ValueError, match="threads"):
        softbreak.World(threads=2**32 + 2)
    with pytest.raises(softbreak.Error) as e:
        softbreak.World(threads=-1)
    assert e.value.status_name == "SB_ERR_RANGE" and "threads" in e.value.message


def test_unstable_step_raises_and_rolls_back():
    w = softbreak.World(integrator="symplectic_euler", dt=1.0, damping_alpha=0)
    w.add_box(cells=(2, 2, 2))
    v = np.zeros((27, 3))
    v[0] = (5, 0, 0)
    w.set_state(velocities=v)
    before = w.state_hash
    with pytest.raises(softbreak.UnstableError) as e:
        w.step(50)
    assert isinstance(e.value, softbreak.Error) and e.value.status_name == "SB_ERR_UNSTABLE"
    assert w.events.warnings["unstable"] == 1 and w.warning_count("unstable") == 1
    assert w.state_hash != before or w.stats.steps == 0  # earlier steps of the call stay done
    assert np.all(np.isfinite(w.positions))


def test_plastic_dent_stays_and_rest_lengths_restore():
    def press(w):
        w.add_box()
        w.anchor_region((-1, -1, -1e-3), (1, 1, 1e-3))
        s = w.add_tool("sphere", radius=0.02, position=(0.05, 0.05, 0.071))
        for k in list(range(1, 31)) + list(range(30, 0, -1)):
            s.set_pose((0.05, 0.05, 0.071 - 0.0002 * k))
            w.step(1)
        s.destroy()
        w.step(300)
        top = np.flatnonzero(np.all(np.abs(w.rest_positions - (0.05, 0.05, 0.05)) < 1e-9, axis=1))
        return 0.05 - w.positions[top[0], 2]

    assert press(softbreak.World()) < 2e-4  # elastic: it springs back (0.13 mm after 3 s)
    w = softbreak.World(yield_strain=0.02)
    assert 4e-3 < press(w) <= 5e-3  # 4.5 mm of the 5 mm pressed stay
    rest = w.rest_lengths
    w.set_rest_lengths(rest * 1.01)
    assert np.array_equal(w.rest_lengths, rest * 1.01)
    with pytest.raises(softbreak.Error) as e:
        w.set_rest_lengths(np.zeros_like(rest))
    assert "rest_lengths[0]" in e.value.message
    with pytest.raises(softbreak.Error) as e:
        softbreak.World(yield_strain=0.3)
    assert "yield_strain" in e.value.message


# --- the mirrored C layout: every field set from Python is the one C reads back ----------------
def test_struct_layouts_round_trip_through_c():
    wd = dict(
        node_mass=0.02, density=0.0, damping_alpha=5.0, spring_k=40.0, youngs_modulus=5000.0,
        poisson_ratio=0.3, stretch_limit=1.5, yield_strain=0.05, plastic_creep_rate=4.0,
        plastic_max_strain=0.2,
        dt=0.005, substeps=2, integrator="implicit_euler", gravity=(0.1, 0.2, -9.8),
        cg_max_iterations=50, cg_tolerance=1e-6, inversion_guard=False, guard_distance=0.2,
        guard_force=2.0, fracture=False, max_splits_per_step=8, mass_split="duplicate",
        fragment_contact=True, fracture_cuts=True,
        max_nodes=5000, max_tets=9000, max_kinetic_energy=100.0, sleep_speed=0.01, sleep_time=0.2,
        sleep_margin=0.003, threads=2, guard_ramp=0.5, contact_skin=0.25,
    )  # fmt: skip
    assert set(wd) == set(softbreak.default_world_def())
    assert softbreak.World(**wd).definition == wd
    w = box_world()
    # The library keeps the sizes a shape uses (the others read back as 0).
    t = w.add_tool("box", half_extents=(0.01, 0.02, 0.03), position=(1, 2, 3), contact="tets")
    d = t.definition
    assert (d["shape"], d["half_extents"], d["position"], d["contact"]) == (
        "box", (0.01, 0.02, 0.03), (1.0, 2.0, 3.0), "tets",
    )  # fmt: skip
    t = w.add_tool("cylinder", radius=0.03, half_length=0.04, orientation=(0, 0, 0, 2),
                   contact="nodes")  # fmt: skip
    d = t.definition
    assert (d["shape"], d["radius"], d["half_length"], d["orientation"], d["contact"]) == (
        "cylinder", 0.03, 0.04, (0.0, 0.0, 0.0, 1.0), "nodes",
    )  # fmt: skip
    if softbreak.HAVE_RENDER:
        style = dict(colour="strain", show_cracks=0, tools="wireframe", tool_opacity=0.5,
                     show_floor=0, show_anchors=0, show_edges=0, show_legend=1,
                     smooth_shading=0, lights=1, strain_max=0.5, body_colour=(0.1, 0.2, 0.3),
                     crack_colour=(0.4, 0.5, 0.6), tool_colour=(0.7, 0.8, 0.9),
                     background_top=(1, 1, 1), background_bottom=(0, 0, 0))  # fmt: skip
        camera = dict(position=(1, 2, 3), target=(0, 0, 0), up=(0, 1, 0), fov_degrees=40)
        r = softbreak.Renderer(width=100, height=90, supersample=3, camera=camera, **style)
        d = _capi.RenderDef()
        assert _capi.lib.sb_render_get_def(r._r, ctypes.byref(d)) == 0
        assert (d.width, d.height, d.supersample) == (100, 90, 3)
        assert (tuple(d.camera.position), tuple(d.camera.up), d.camera.fov_degrees) == (
            (1, 2, 3), (0, 1, 0), 40,
        )  # fmt: skip
        got = {f: getattr(d.style, f) for f, _ in d.style._fields_}
        got = {k: tuple(v) if not isinstance(v, (int, float)) else v for k, v in got.items()}
        assert got == dict(style, colour=2, tools=1)


def test_mirrored_structs_name_the_headers_fields_in_order():
    """Every struct _capi mirrors lists the header's fields, by name and in order: a field added
    to softbreak.h without its twin here would shift every field after it."""
    import re
    from pathlib import Path

    from softbreak import _capi

    root = Path(__file__).resolve().parents[2] / "include" / "softbreak"
    text = (root / "softbreak.h").read_text() + (root / "softbreak_render.h").read_text()
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    mirrored = {
        "sb_world_def": _capi.WorldDef, "sb_box_def": _capi.BoxDef, "sb_pose": _capi.Pose,
        "sb_tool_def": _capi.ToolDef, "sb_counts": _capi.Counts,
        "sb_mesh_quality": _capi.MeshQuality, "sb_step_events": _capi.StepEvents,
        "sb_stats": _capi.Stats, "sb_render_camera": _capi.RenderCamera,
        "sb_render_style": _capi.RenderStyle, "sb_render_def": _capi.RenderDef,
    }
    for name, cls in mirrored.items():
        m = re.search(r"typedef struct %s \{(.*?)\} %s;" % (name, name), text, re.S)
        assert m, name
        fields = []
        for decl in m.group(1).split(";"):
            decl = decl.strip()
            if not decl:
                continue
            for part in decl.split(",") if "," in decl else [decl]:
                words = re.findall(r"[A-Za-z_][A-Za-z0-9_]*", part.split("[")[0])
                fields.append(words[-1])
        assert [f[0] for f in cls._fields_] == fields, name


def test_material_springs_from_python():
    """youngs_modulus reaches C: the springs' k comes from the tets, not from spring_k."""
    paper = box_world()
    assert np.all(paper.spring_stiffness == 30.0)
    w = box_world(youngs_modulus=5000.0)
    assert w.definition["youngs_modulus"] == 5000.0
    k = w.spring_stiffness
    assert k.shape == (w.counts.springs,) and np.all(np.isfinite(k)) and np.all(k > 0)
    assert not np.all(k == 30.0)
    with pytest.raises(softbreak.Error) as e:
        softbreak.World(youngs_modulus=-1.0)
    assert "youngs_modulus" in e.value.message


# --- sleeping: a body built at rest asleep from the start -------------------------------------
def test_sleep_resting():
    w = box_world(sleep_speed=1e-4, fracture=False)
    w.anchor_region((-1, -1, -1e-3), (1, 1, 1e-3))
    assert w.sleep_resting() == 726 - 121  # every free node: no tool, no gravity
    w.step()
    assert w.stats.active_springs == 0
    off = box_world()
    with pytest.raises(softbreak.Error) as e:
        off.sleep_resting()
    assert "sleep_speed" in e.value.message
