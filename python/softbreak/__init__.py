"""softbreak: breakable soft bodies (tetrahedral mass-spring, fracture by node splitting).

A Python binding (ctypes) over the library's C API, ``softbreak.h`` and ``softbreak_render.h``::

    import softbreak
    w = softbreak.World()          # the paper's Table 1 (keyword arguments: sb_world_def)
    w.add_box()                    # the paper's 10 x 10 x 5 block of 1 cm cubes
    w.step(10)
    w.positions                    # (N, 3) float64

Conventions, as in C:

- Every call the library refuses raises :class:`Error` (:class:`UnstableError` for a diverged
  step) carrying ``sb_last_error()``'s message, and the world is left exactly as it was.
- Definition structs are keyword arguments whose defaults are the C defaults
  (``sb_default_*_def()``); enums are given by name (``integrator="implicit_euler"``) or value.
- Arrays: every getter returns a new numpy array that the C call fills directly (one copy, no
  intermediate buffer): the C API copies into caller buffers and never hands out its own memory,
  so there are no views into the world, and a returned array stays valid, and unchanged, after
  later steps and after the world is closed. Array inputs are passed to C without a copy when they
  are already C-contiguous with the C type (float64 for coordinates, int32 for indices), and
  converted once otherwise. Shapes are the C layout reshaped: positions ``(3 x nodes)`` doubles
  are ``(nodes, 3)``, tets ``(4 x tets)`` are ``(tets, 4)``.
- Units are the caller's; the defaults are SI. A world is not thread-safe.
"""

from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass
from typing import Dict, Optional, Sequence, Tuple, Union

import numpy as np

from . import _capi
from ._capi import lib as _lib

__all__ = [
    "Error",
    "UnstableError",
    "World",
    "Tool",
    "Counts",
    "Stats",
    "StepEvents",
    "MeshQuality",
    "Surface",
    "CutSurface",
    "Wrench",
    "Renderer",
    "write_png",
    "version",
    "HAVE_RENDER",
]

HAVE_RENDER: bool = _capi.HAVE_RENDER
"""True when the library was built with the OSMesa renderer."""

SB_OK = 0
SB_ERR_UNSTABLE = 7

_INTEGRATORS = {"exponential": 0, "symplectic_euler": 1, "implicit_euler": 2}
_MASS_SPLITS = {"conserve": 0, "duplicate": 1}
_SHAPES = {"sphere": 0, "cylinder": 1, "capsule": 2, "box": 3, "blade": 4}
_CONTACTS = {"auto": 0, "nodes": 1, "tets": 2}
_COLOURS = {"plain": 0, "fragment": 1, "strain": 2}
_TOOL_STYLES = {"translucent": 0, "wireframe": 1, "hidden": 2}
WARNINGS: Tuple[str, ...] = tuple(
    _lib.sb_warning_name(i).decode() for i in range(_capi.WARN_COUNT)
)
"""Warning kinds by their C value: unstable, split_deferred, capacity, cg_not_converged,
unsplittable, tool_sweep_limit."""

Vec3 = Sequence[float]


class Error(Exception):
    """A call the library refused: any status other than SB_OK.

    ``status`` is the C status value, ``status_name`` its constant name (``"SB_ERR_RANGE"``),
    ``message`` what ``sb_last_error()`` said. The world is left exactly as it was.
    """

    def __init__(self, status: int, message: str):
        self.status = int(status)
        self.status_name = _lib.sb_status_name(self.status).decode()
        self.message = message
        super().__init__(f"{self.status_name}: {message}")


class UnstableError(Error):
    """SB_ERR_UNSTABLE: a step diverged; the world was rolled back to before that step (earlier
    steps of the same call stay done)."""


def _check(status: int) -> None:
    if status != SB_OK:
        message = (_lib.sb_last_error() or b"").decode("utf-8", "replace")
        raise (UnstableError if status == SB_ERR_UNSTABLE else Error)(status, message)


def version() -> Tuple[int, int, int]:
    """Library version (major, minor, patch)."""
    v = _lib.sb_version()
    return v // 10000, v // 100 % 100, v % 100


def _enum(value: Union[str, int], names: Dict[str, int], what: str) -> int:
    if isinstance(value, str):
        if value not in names:
            raise ValueError(f"{what} must be one of {sorted(names)}, got {value!r}")
        return names[value]
    return int(value)  # the library checks the range


def _name(value: int, names: Dict[str, int]) -> Union[str, int]:
    for k, v in names.items():
        if v == value:
            return k
    return value


def _vec(values, n: int, what: str) -> Tuple[float, ...]:
    out = tuple(float(x) for x in values)
    if len(out) != n:
        raise ValueError(f"{what} needs {n} numbers, got {len(out)}")
    return out


def _rows(a, columns: int, dtype, what: str) -> np.ndarray:
    """A C-contiguous (rows, columns) array of dtype: the caller's own when it already is one."""
    if dtype == np.int32:
        wide = np.asarray(a)
        if wide.dtype != np.int32:
            wide = np.asarray(a, dtype=np.int64)
            if wide.size and (wide.min() < -(2**31) or wide.max() >= 2**31):
                raise ValueError(f"{what}: indices beyond the 32-bit range")
        arr = np.ascontiguousarray(wide, dtype=np.int32)
    else:
        arr = np.ascontiguousarray(a, dtype=dtype)
    if arr.ndim == 1 and arr.size % columns == 0:
        arr = arr.reshape(-1, columns)
    if arr.ndim != 2 or arr.shape[1] != columns:
        raise ValueError(f"{what} must have shape (n, {columns}), got {np.shape(a)}")
    return arr


def _ptr(a: np.ndarray, ctype):
    return a.ctypes.data_as(ctypes.POINTER(ctype))


def _arr(values, ctype, n):
    return (ctype * n)(*values)


@dataclass(frozen=True)
class Counts:
    """Current sizes of the world (sb_counts)."""

    nodes: int
    springs: int
    tets: int
    anchored: int
    capacity_nodes: int  #: room reserved for nodes, splits included
    capacity_tets: int  #: room reserved for tets, cut copies included
    cut_tets: int  #: tets holding part of their material (copies made by cuts)


@dataclass(frozen=True)
class StepEvents:
    """What happened during the last step() call (sb_step_events)."""

    splits: int  #: node splits by fracture during the last step() call
    splits_deferred: int  #: over-stretched springs left for later by the budget
    tets_cut: int  #: tets cut (by fracture or a blade) during the call
    warnings: Dict[str, int]  #: warnings raised during the last call, by kind


@dataclass(frozen=True)
class Stats:
    """Statistics of the current state (sb_stats); energies and momenta computed by the call."""

    steps: int  #: steps taken since creation (rolled-back ones excluded)
    time: float  #: simulated seconds
    last_step_seconds: float  #: wall-clock seconds of the last step (diagnostic only)
    splits_total: int  #: node splits since creation (scripted ones included)
    cg_iterations: int  #: implicit Euler: iterations of the last solve
    kinetic_energy: float  #: sum of m v^2 / 2 over the nodes
    elastic_energy: float  #: sum of k (l - l0)^2 / 2 over the springs
    total_mass: float  #: sum of node masses (compensated sum)
    momentum: Tuple[float, float, float]  #: sum of m v over the free nodes
    angular_momentum: Tuple[float, float, float]  #: sum of x cross m v over the free nodes
    sleeping_nodes: int  #: nodes asleep now
    active_springs: int  #: springs computed by the last completed step's force pass


@dataclass(frozen=True)
class MeshQuality:
    """Shape quality of the bodies at rest (sb_mesh_quality)."""

    tets: int
    min_edge: float
    max_edge: float
    min_dihedral_deg: float  #: smallest dihedral angle of any tet (regular tet: 70.53)
    max_dihedral_deg: float
    max_radius_edge_ratio: float  #: worst circumradius / shortest edge (regular: 0.612)
    worst_radius_edge_tet: int
    min_height_edge_ratio: float  #: smallest height over longest edge (regular: 0.816)
    min_height_tet: int


@dataclass(frozen=True)
class CutSurface:
    """The material's surface inside cut tets, in world coordinates at the current positions."""

    triangles: np.ndarray  #: (F, 3, 3) float64 corner positions, wound out of the material
    crack: np.ndarray  #: (F,) bool: a crack face (the cut itself, or inside the body)
    tets: np.ndarray  #: (F,) int32: the cut tet each triangle lies in


@dataclass(frozen=True)
class Surface:
    """Boundary triangles of the current topology, wound outward, in tet order then face order."""

    triangles: np.ndarray  #: (F, 3) int32 node indices
    crack: np.ndarray  #: (F,) bool: a crack face (inside the body when it was added)
    tets: np.ndarray  #: (F,) int32: the tet each triangle is a face of


@dataclass(frozen=True)
class Wrench:
    """Force and torque (about the tool's centre) the body exerted on the tool in the last step
    that was not refused, and the number of nodes in contact."""

    force: np.ndarray  #: (3,) float64, newtons with the SI defaults
    torque: np.ndarray  #: (3,) float64
    contacts: int


def _tuple3(a) -> Tuple[float, float, float]:
    return (a[0], a[1], a[2])


class World:
    """A world (sb_world): bodies, anchors, tools, and the state that steps.

    The keyword arguments are the fields of sb_world_def, with its defaults (the paper's
    Table 1; SI units):

    node_mass: mass of each node of a body added later, when density is 0.
    density: if > 0, node masses are density * (sum of incident tet volumes) / 4.
    damping_alpha: alpha of eq. 2: c_i = 2 sqrt(k m_i alpha^2).
    spring_k: spring constant k of eq. 5 for every spring.
    stretch_limit: l_p of eq. 7: a spring breaks beyond l_p * rest length.
    yield_strain, plastic_creep_rate, plastic_max_strain: plasticity (0 = off): past the yield
        strain a spring's rest length creeps toward its length at the rate (per second), within
        the cap (the most a rest length drifts from its first value, as a strain).
    dt: seconds per step. substeps: each step is this many substeps of dt / substeps.
    integrator: "exponential" (the paper's exact step of eq. 1 with f held constant),
        "symplectic_euler" or "implicit_euler" (linearised backward Euler, matrix-free PCG).
    gravity: acceleration applied to free nodes.
    cg_max_iterations, cg_tolerance: implicit Euler's conjugate-gradient cap and relative residual.
    inversion_guard, guard_distance, guard_force: eq. 6 scaled to each tet: a node closer to the
        plane of a face of its tet than guard_distance x its rest height over that face is pushed
        back with guard_force x k x that height.
    fracture: springs break past stretch_limit. max_splits_per_step: the budget a step.
    mass_split: "conserve" (a split shares the node's mass) or "duplicate" (the paper).
    fragment_contact: keep the nodes of one fragment out of the tets of every other.
    fracture_cuts: cut the tets of a spring no node split can separate (strands one tet thick).
    max_nodes: room reserved for nodes incl. future splits; 0 = 4 x tets.
    max_tets: room reserved for tets incl. the copies cuts make; 0 = 2 x tets.
    max_kinetic_energy: a step above it is unstable; 0 = total mass x (1000 body diagonals per
        second)^2 / 2.
    sleep_speed, sleep_time, sleep_margin: sleeping (0 = off): slow nodes far from tools stop
        being integrated until woken.
    threads: threads a step uses for its pass over every node (1 = the caller's alone, 0 = one
        per core); results are bit-identical for every count.
    guard_ramp: 0 = the guard's force is eq. 6's step at guard_distance; r in (0, 1] = it rises
        linearly from 0 there to its full value at (1 - r) x guard_distance (continuous).
    contact_skin: 0 = a tool feels the nodes it holds (a step when one comes or goes); s in
        (0, 1] = every free node within s median edges of its surface adds its normal force
        weighted 1 - d / s, so the force is continuous as nodes come and go.

    A world owns C memory: close() (or ``with softbreak.World() as w:``) frees it now; otherwise
    it is freed when the object is collected. A closed world refuses every call (SB_ERR_NULL).
    """

    def __init__(
        self,
        *,
        node_mass: float = 0.01,
        density: float = 0.0,
        damping_alpha: float = 10.0,
        spring_k: float = 30.0,
        youngs_modulus: float = 0.0,
        poisson_ratio: float = 0.25,
        stretch_limit: float = 1.3,
        yield_strain: float = 0.0,
        plastic_creep_rate: float = 10.0,
        plastic_max_strain: float = 0.5,
        dt: float = 0.01,
        substeps: int = 1,
        integrator: Union[str, int] = "exponential",
        gravity: Vec3 = (0.0, 0.0, 0.0),
        cg_max_iterations: int = 100,
        cg_tolerance: float = 1e-8,
        inversion_guard: bool = True,
        guard_distance: float = 0.1,
        guard_force: float = 1.0,
        fracture: bool = True,
        max_splits_per_step: int = 16,
        mass_split: Union[str, int] = "conserve",
        fragment_contact: bool = False,
        fracture_cuts: bool = False,
        max_nodes: int = 0,
        max_tets: int = 0,
        max_kinetic_energy: float = 0.0,
        sleep_speed: float = 0.0,
        sleep_time: float = 0.1,
        sleep_margin: float = 0.0,
        threads: int = 1,
        guard_ramp: float = 0.0,
        contact_skin: float = 0.0,
    ):
        self._w: Optional[int] = None
        fields = dict(locals())
        del fields["self"]
        d = _lib.sb_default_world_def()
        _fill_world_def(d, fields)
        handle = ctypes.c_void_p()
        _check(_lib.sb_world_create(ctypes.byref(d), ctypes.byref(handle)))
        self._w = handle.value
        self._tools: Dict[int, "Tool"] = {}

    # --- life cycle -----------------------------------------------------------------------
    def close(self) -> None:
        """Destroys the world and everything in it (sb_world_destroy); later calls are refused."""
        if self._w is not None:
            _lib.sb_world_destroy(self._w)
            self._w = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def __enter__(self) -> "World":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def handle(self) -> Optional[int]:
        """The sb_world* as an integer (None once closed), for other C code in the process."""
        return self._w

    # --- definition -----------------------------------------------------------------------
    @property
    def definition(self) -> Dict[str, object]:
        """The world's current definition (sb_world_get_def) as keyword arguments."""
        d = _capi.WorldDef()
        _check(_lib.sb_world_get_def(self._w, ctypes.byref(d)))
        return _world_def_dict(d)

    def set_definition(self, **changes) -> None:
        """Changes stepping parameters between steps (sb_world_set_def): dt, substeps,
        integrator, gravity, damping, k, l_p, guard and fracture switches. Node masses and
        capacity cannot change. Unnamed fields keep their current values."""
        d = _capi.WorldDef()
        _check(_lib.sb_world_get_def(self._w, ctypes.byref(d)))
        unknown = set(changes) - set(_world_def_dict(d))
        if unknown:
            raise TypeError(f"unknown world definition fields: {sorted(unknown)}")
        _fill_world_def(d, changes)
        _check(_lib.sb_world_set_def(self._w, ctypes.byref(d)))

    # --- bodies ---------------------------------------------------------------------------
    def add_box(
        self,
        cells: Sequence[int] = (10, 10, 5),
        cell_size: float = 0.01,
        origin: Vec3 = (0.0, 0.0, 0.0),
    ) -> None:
        """Appends a box of cubes (sb_world_add_box), each cut into 5 tets alternating by the
        parity of i+j+k so that faces match; one spring per unique tet edge. The defaults are
        the paper's 10 x 10 x 5 block of 1 cm cubes at the origin."""
        b = _lib.sb_default_box_def()
        c = [int(x) for x in cells]
        if len(c) != 3:
            raise ValueError(f"cells needs 3 numbers, got {len(c)}")
        b.cells[:] = c
        b.cell_size = float(cell_size)
        b.origin[:] = _vec(origin, 3, "origin")
        _check(_lib.sb_world_add_box(self._w, ctypes.byref(b)))

    def add_mesh(self, positions, tets) -> None:
        """Appends a body from arrays (sb_world_add_mesh): positions (N, 3), tets (T, 4), 0-based.
        Tets of negative orientation are reoriented; degenerate tets, nodes that belong to no
        tet, repeated corners and out-of-range indices are refused."""
        x = _rows(positions, 3, np.float64, "positions")
        t = _rows(tets, 4, np.int32, "tets")
        _check(
            _lib.sb_world_add_mesh(
                self._w, _ptr(x, ctypes.c_double), len(x), _ptr(t, ctypes.c_int32), len(t)
            )
        )

    def load_tetgen(self, node_path: Union[str, os.PathLike], ele_path: Union[str, os.PathLike]) -> None:
        """Appends a body from TetGen files (.node and .ele, 0- or 1-based). Nodes that no tet
        uses are dropped; the others keep their file order."""
        _check(_lib.sb_world_load_tetgen(self._w, os.fsencode(node_path), os.fsencode(ele_path)))

    def load_gmsh(self, msh_path: Union[str, os.PathLike]) -> None:
        """Appends a body from a Gmsh .msh file (ASCII 2.2 or 4.x; the 4-node tetrahedra)."""
        _check(_lib.sb_world_load_gmsh(self._w, os.fsencode(msh_path)))

    # --- anchors --------------------------------------------------------------------------
    def anchor_node(self, node: int, anchored: bool = True) -> None:
        """Fixes (True) or frees (False) one node; a fixed node keeps its position and zero
        velocity."""
        _check(_lib.sb_world_anchor_node(self._w, int(node), int(bool(anchored))))

    def anchor_region(self, lo: Vec3, hi: Vec3) -> int:
        """Fixes every node whose current position lies in the box [lo, hi]; returns how many
        nodes it fixed."""
        count = ctypes.c_int32()
        _check(
            _lib.sb_world_anchor_region(
                self._w,
                _arr(_vec(lo, 3, "lo"), ctypes.c_double, 3),
                _arr(_vec(hi, 3, "hi"), ctypes.c_double, 3),
                ctypes.byref(count),
            )
        )
        return count.value

    def sleep_resting(self) -> int:
        """Puts every free node at rest to sleep now (sb_world_sleep_resting): a body built at
        rest costs nothing until touched, from its first step on. Sleeping must be on
        (sleep_speed > 0); returns how many nodes fell asleep."""
        count = ctypes.c_int32()
        _check(_lib.sb_world_sleep_resting(self._w, ctypes.byref(count)))
        return count.value

    # --- stepping -------------------------------------------------------------------------
    def step(self, steps: int = 1) -> None:
        """Advances the world by steps steps of dt (sb_world_step). Raises UnstableError when a
        step produced a non-finite value or kinetic energy above the limit: the world is then
        exactly as it was before that step (earlier steps of this call stay done)."""
        _check(_lib.sb_world_step(self._w, int(steps)))

    # --- tools ----------------------------------------------------------------------------
    def add_tool(
        self,
        shape: Union[str, int] = "sphere",
        *,
        radius: float = 0.02,
        half_length: float = 0.05,
        half_extents: Vec3 = (0.01, 0.01, 0.01),
        position: Vec3 = (0.0, 0.0, 0.0),
        orientation: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
        contact: Union[str, int] = "auto",
    ) -> "Tool":
        """Adds a rigid convex tool (sb_tool_create); the defaults are sb_default_tool_def(): a
        sphere of radius 2 cm at the origin with identity orientation.

        shape: "sphere" (radius), "cylinder" (radius, half_length along local z), "capsule"
        (radius, half_length of the core segment), "box" (half_extents) or "blade" (a thin box
        that cuts what its mid-plane passes through: edge along local x, thickness along local
        y, depth along local z, as half_extents). position and
        orientation (unit quaternion w, x, y, z) are the initial pose. contact: "auto" (tets too
        when the tool is thinner than the body's cells), "nodes" (the paper's method) or "tets".
        """
        d = _lib.sb_default_tool_def()
        d.shape = _enum(shape, _SHAPES, "shape")
        d.radius = float(radius)
        d.half_length = float(half_length)
        d.half_extents[:] = _vec(half_extents, 3, "half_extents")
        d.pose.position[:] = _vec(position, 3, "position")
        d.pose.orientation[:] = _vec(orientation, 4, "orientation")
        d.contact = _enum(contact, _CONTACTS, "contact")
        tid = ctypes.c_int32()
        _check(_lib.sb_tool_create(self._w, ctypes.byref(d), ctypes.byref(tid)))
        tool = Tool(self, tid.value)
        self._tools[tid.value] = tool
        return tool

    @property
    def tools(self) -> Tuple["Tool", ...]:
        """The tools alive in this world, in creation order."""
        return tuple(self._tools.values())

    # --- fracture -------------------------------------------------------------------------
    def split_node(self, node: int, plane_normal: Vec3) -> int:
        """Splits node along the plane through its current position with normal plane_normal
        (sb_world_split_node): its tets whose centroids lie on the positive side move to a new
        node, whose index is returned. Refused (SB_ERR_INVALID) if every tet lies on one side,
        SB_ERR_CAPACITY if no room is left."""
        out = ctypes.c_int32()
        _check(
            _lib.sb_world_split_node(
                self._w,
                int(node),
                _arr(_vec(plane_normal, 3, "plane_normal"), ctypes.c_double, 3),
                ctypes.byref(out),
            )
        )
        return out.value

    def cut_plane(self, point: Vec3, plane_normal: Vec3) -> int:
        """Cuts the bodies by the plane through point with normal plane_normal, finer than the
        mesh (sb_world_cut_plane, the virtual node algorithm); returns the number of tets cut.
        Refused (SB_ERR_INVALID) for a zero or non-finite normal, SB_ERR_CAPACITY with the world
        unchanged if max_tets or max_nodes leave no room."""
        out = ctypes.c_int32()
        _check(
            _lib.sb_world_cut_plane(
                self._w,
                _arr(_vec(point, 3, "point"), ctypes.c_double, 3),
                _arr(_vec(plane_normal, 3, "plane_normal"), ctypes.c_double, 3),
                ctypes.byref(out),
            )
        )
        return out.value

    # --- queries --------------------------------------------------------------------------
    @property
    def counts(self) -> Counts:
        """Current sizes: nodes, springs, tets, anchored, capacity_nodes, capacity_tets,
        cut_tets."""
        c = _capi.Counts()
        _check(_lib.sb_world_get_counts(self._w, ctypes.byref(c)))
        return Counts(
            c.nodes, c.springs, c.tets, c.anchored, c.capacity_nodes, c.capacity_tets, c.cut_tets
        )

    @property
    def node_count(self) -> int:
        return self.counts.nodes

    @property
    def fragment_count(self) -> int:
        """Number of fragments: connected components of tets sharing a node."""
        n = ctypes.c_int32()
        _check(_lib.sb_world_fragment_count(self._w, ctypes.byref(n)))
        return n.value

    @property
    def tet_fragments(self) -> np.ndarray:
        """(T,) int32: fragment index of every tet, numbered 0.. in order of their lowest tet."""
        return self._array(_lib.sb_world_get_tet_fragments, self.counts.tets, np.int32)

    @property
    def topology_version(self) -> int:
        """Version of the topology: changes with every body added and every node split only."""
        v = ctypes.c_uint64()
        _check(_lib.sb_world_topology_version(self._w, ctypes.byref(v)))
        return v.value

    # (n,) array filled by a C getter(world, buffer, capacity = n).
    def _array(self, getter, n: int, dtype) -> np.ndarray:
        out = np.empty(n, dtype=dtype)
        ctype = ctypes.c_int32 if dtype is np.int32 else ctypes.c_double
        _check(getter(self._w, _ptr(out, ctype), n))
        return out

    def _nodes3(self, getter) -> np.ndarray:
        n = self.counts.nodes
        out = np.empty((n, 3), dtype=np.float64)
        _check(getter(self._w, _ptr(out, ctypes.c_double), n))
        return out

    @property
    def positions(self) -> np.ndarray:
        """(N, 3) float64: node positions (a copy; C layout x0 y0 z0 x1 ... reshaped)."""
        return self._nodes3(_lib.sb_world_get_positions)

    @property
    def velocities(self) -> np.ndarray:
        """(N, 3) float64: node velocities (a copy)."""
        return self._nodes3(_lib.sb_world_get_velocities)

    @property
    def rest_positions(self) -> np.ndarray:
        """(N, 3) float64: rest (material) positions; a node made by a split has its parent's."""
        return self._nodes3(_lib.sb_world_get_rest_positions)

    @property
    def masses(self) -> np.ndarray:
        """(N,) float64: node masses (a copy)."""
        return self._array(_lib.sb_world_get_masses, self.counts.nodes, np.float64)

    @property
    def anchors(self) -> np.ndarray:
        """(N,) bool: True for anchored nodes."""
        n = self.counts.nodes
        out = np.empty(n, dtype=np.uint8)
        _check(_lib.sb_world_get_anchors(self._w, _ptr(out, ctypes.c_uint8), n))
        return out.view(np.bool_)

    def set_state(self, positions=None, velocities=None) -> None:
        """Overwrites positions and/or velocities of all nodes ((N, 3) each; either may be None).
        Non-finite values are refused. Anchored nodes move too and stay anchored there."""
        n = self.counts.nodes
        args = []
        for a, what in ((positions, "positions"), (velocities, "velocities")):
            if a is None:
                args.append((None, None))
                continue
            arr = _rows(a, 3, np.float64, what)
            if len(arr) != n:
                raise ValueError(f"{what} must have {n} rows (one per node), got {len(arr)}")
            args.append((arr, _ptr(arr, ctypes.c_double)))
        _check(_lib.sb_world_set_state(self._w, args[0][1], args[1][1], n))

    def set_rest_lengths(self, rest_lengths) -> None:
        """Overwrites the springs' rest lengths ((S,), in the order of springs and rest_lengths),
        e.g. to restore a snapshot after plastic flow; each must be finite and > 0."""
        s = self.counts.springs
        arr = np.ascontiguousarray(rest_lengths, dtype=np.float64)
        if arr.shape != (s,):
            raise ValueError(f"rest_lengths must have shape ({s},) (one per spring), got {arr.shape}")
        _check(_lib.sb_world_set_rest_lengths(self._w, _ptr(arr, ctypes.c_double), s))

    @property
    def tets(self) -> np.ndarray:
        """(T, 4) int32: tet corner node indices."""
        n = self.counts.tets
        out = np.empty((n, 4), dtype=np.int32)
        _check(_lib.sb_world_get_tets(self._w, _ptr(out, ctypes.c_int32), n))
        return out

    def _springs(self):
        n = self.counts.springs
        ends = np.empty((n, 2), dtype=np.int32)
        rest = np.empty(n, dtype=np.float64)
        _check(
            _lib.sb_world_get_springs(
                self._w, _ptr(ends, ctypes.c_int32), _ptr(rest, ctypes.c_double), n
            )
        )
        return ends, rest

    @property
    def springs(self) -> np.ndarray:
        """(S, 2) int32: spring end nodes."""
        return self._springs()[0]

    @property
    def rest_lengths(self) -> np.ndarray:
        """(S,) float64: spring rest lengths."""
        return self._springs()[1]

    @property
    def spring_stiffness(self) -> np.ndarray:
        """(S,) float64: each spring's k (eq. 5), in the springs' order: spring_k for every
        spring in the paper's mode (a split shares a duplicated spring's k between its copies by
        their tets), from the tets sharing it when youngs_modulus is set."""
        return self._array(_lib.sb_world_get_spring_stiffness, self.counts.springs, np.float64)

    def _triangles(self, query, first, ctype) -> tuple:
        """A surface query's protocol (sb_world_get_surface, sb_world_get_cut_surface): the count,
        then the triangles (first: an (n, ...) array of `ctype` made for a count n), their crack
        flags and tets."""
        count = ctypes.c_int32()
        _check(query(self._w, None, None, None, 0, ctypes.byref(count)))
        n = count.value
        out = first(n)
        crack = np.empty(n, dtype=np.uint8)
        tets = np.empty(n, dtype=np.int32)
        _check(
            query(
                self._w,
                _ptr(out, ctype),
                _ptr(crack, ctypes.c_uint8),
                _ptr(tets, ctypes.c_int32),
                n,
                ctypes.byref(count),
            )
        )
        return out, crack.view(np.bool_), tets

    @property
    def surface(self) -> Surface:
        """Boundary triangles (wound outward), their crack flags and the tet of each."""
        return Surface(
            *self._triangles(
                _lib.sb_world_get_surface,
                lambda n: np.empty((n, 3), dtype=np.int32),
                ctypes.c_int32,
            )
        )

    def cut_surface(self) -> CutSurface:
        """The material's surface inside cut tets (sb_world_get_cut_surface): triangles in world
        coordinates, their crack flags and the tet of each; draw them instead of surface()'s
        faces of those tets."""
        return CutSurface(
            *self._triangles(
                _lib.sb_world_get_cut_surface,
                lambda n: np.empty((n, 3, 3), dtype=np.float64),
                ctypes.c_double,
            )
        )

    @property
    def mesh_quality(self) -> MeshQuality:
        """Shape quality of the bodies at rest; SB_ERR_STATE with no body."""
        q = _capi.MeshQuality()
        _check(_lib.sb_world_get_mesh_quality(self._w, ctypes.byref(q)))
        return MeshQuality(*(getattr(q, f) for f, _ in q._fields_))

    @property
    def events(self) -> StepEvents:
        """What happened during the last step() call."""
        e = _capi.StepEvents()
        _check(_lib.sb_world_get_events(self._w, ctypes.byref(e)))
        return StepEvents(
            e.splits, e.splits_deferred, e.tets_cut, dict(zip(WARNINGS, e.warnings))
        )

    def warning_count(self, warning: Union[str, int]) -> int:
        """Total warnings of one kind (a name of WARNINGS, or its value) since creation."""
        kind = _enum(warning, {n: i for i, n in enumerate(WARNINGS)}, "warning")
        out = ctypes.c_int64()
        _check(_lib.sb_world_warning_count(self._w, kind, ctypes.byref(out)))
        return out.value

    @property
    def warnings(self) -> Dict[str, int]:
        """Total warnings since creation, by kind."""
        return {n: self.warning_count(i) for i, n in enumerate(WARNINGS)}

    @property
    def stats(self) -> Stats:
        """Statistics of the current state."""
        s = _capi.Stats()
        _check(_lib.sb_world_get_stats(self._w, ctypes.byref(s)))
        return Stats(
            s.steps, s.time, s.last_step_seconds, s.splits_total, s.cg_iterations,
            s.kinetic_energy, s.elastic_energy, s.total_mass, _tuple3(s.momentum),
            _tuple3(s.angular_momentum), s.sleeping_nodes, s.active_springs,
        )  # fmt: skip

    @property
    def state_hash(self) -> int:
        """64-bit hash of everything that evolves; equal hashes mean bit-identical state."""
        h = ctypes.c_uint64()
        _check(_lib.sb_world_state_hash(self._w, ctypes.byref(h)))
        return h.value

    # --- output ---------------------------------------------------------------------------
    def write_vtu(self, path: Union[str, os.PathLike]) -> None:
        """Writes the body as one VTU file for ParaView (see softbreak.vtk)."""
        from . import vtk

        vtk.write_vtu(self, path)

    def render(self, **renderer_args) -> np.ndarray:
        """(H, W, 3) uint8 picture of the world from a renderer made for this call
        (Renderer's keyword arguments)."""
        with Renderer(**renderer_args) as r:
            return r.render(self)


class Tool:
    """A tool of a world (made by World.add_tool): a rigid convex shape posed between steps."""

    def __init__(self, world: World, tool_id: int):
        self.world = world
        self.id = tool_id

    def _pose(self, position: Vec3, orientation: Optional[Sequence[float]]):
        p = _capi.Pose()
        if orientation is None:
            _check(_lib.sb_tool_get_pose(self.world._w, self.id, ctypes.byref(p)))
        else:
            p.orientation[:] = _vec(orientation, 4, "orientation")
        p.position[:] = _vec(position, 3, "position")
        return p

    def set_pose(self, position: Vec3, orientation: Optional[Sequence[float]] = None) -> None:
        """Sets the pose the tool reaches at the end of the next step (sb_tool_set_pose); the
        orientation (w, x, y, z, normalised by the library) stays as it is when None."""
        p = self._pose(position, orientation)
        _check(_lib.sb_tool_set_pose(self.world._w, self.id, ctypes.byref(p)))

    def place(self, position: Vec3, orientation: Optional[Sequence[float]] = None) -> None:
        """Puts the tool at the pose now, without sweeping it there in the next step
        (sb_tool_place); nodes it then overlaps are pushed to its surface."""
        p = self._pose(position, orientation)
        _check(_lib.sb_tool_place(self.world._w, self.id, ctypes.byref(p)))

    @property
    def pose(self) -> Tuple[np.ndarray, np.ndarray]:
        """(position (3,), orientation (4,) w x y z): the tool's current pose."""
        p = _capi.Pose()
        _check(_lib.sb_tool_get_pose(self.world._w, self.id, ctypes.byref(p)))
        return np.array(p.position[:]), np.array(p.orientation[:])

    @property
    def definition(self) -> Dict[str, object]:
        """The definition the tool was created with, its pose the current one."""
        d = _capi.ToolDef()
        _check(_lib.sb_tool_get_def(self.world._w, self.id, ctypes.byref(d)))
        return {
            "shape": _name(d.shape, _SHAPES),
            "radius": d.radius,
            "half_length": d.half_length,
            "half_extents": tuple(d.half_extents),
            "position": tuple(d.pose.position),
            "orientation": tuple(d.pose.orientation),
            "contact": _name(d.contact, _CONTACTS),
        }

    @property
    def wrench(self) -> Wrench:
        """Force, torque and contacts of the last step that was not refused."""
        f = np.zeros(3)
        t = np.zeros(3)
        n = ctypes.c_int32()
        _check(
            _lib.sb_tool_get_wrench(
                self.world._w, self.id, _ptr(f, ctypes.c_double), _ptr(t, ctypes.c_double),
                ctypes.byref(n),
            )
        )  # fmt: skip
        return Wrench(f, t, n.value)

    @property
    def force(self) -> np.ndarray:
        """(3,) float64: the force the body exerted on the tool in the last step."""
        return self.wrench.force

    def destroy(self) -> None:
        """Removes the tool (sb_tool_destroy); its id is never reused by this world."""
        _check(_lib.sb_tool_destroy(self.world._w, self.id))
        self.world._tools.pop(self.id, None)


def _world_def_dict(d) -> Dict[str, object]:
    out: Dict[str, object] = {}
    for f, _ in d._fields_:
        if f == "internal_cookie":
            continue
        v = getattr(d, f)
        if f == "gravity":
            v = tuple(v)
        elif f == "integrator":
            v = _name(v, _INTEGRATORS)
        elif f == "mass_split":
            v = _name(v, _MASS_SPLITS)
        elif f in ("inversion_guard", "fracture", "fragment_contact", "fracture_cuts"):
            v = bool(v)
        out[f] = v
    return out


def _fill_world_def(d, fields: Dict[str, object]) -> None:
    for f, v in fields.items():
        if f == "gravity":
            d.gravity[:] = _vec(v, 3, "gravity")
        elif f == "integrator":
            d.integrator = _enum(v, _INTEGRATORS, "integrator")
        elif f == "mass_split":
            d.mass_split = _enum(v, _MASS_SPLITS, "mass_split")
        elif f in (
            "substeps",
            "cg_max_iterations",
            "max_splits_per_step",
            "max_nodes",
            "max_tets",
            "threads",
        ):
            n = int(v)
            # an int32_t in the C struct: ctypes would keep the low 32 bits of a larger value
            if not -(2**31) <= n < 2**31:
                raise ValueError(f"{f} = {n} does not fit the C field (a 32-bit integer)")
            d.__setattr__(f, n)
        elif f in ("inversion_guard", "fracture", "fragment_contact", "fracture_cuts"):
            d.__setattr__(f, int(bool(v)))
        else:
            d.__setattr__(f, float(v))


def default_world_def() -> Dict[str, object]:
    """sb_default_world_def() as keyword arguments of World."""
    return _world_def_dict(_lib.sb_default_world_def())


from ._render import Renderer, write_png  # noqa: E402  (uses the names above)
from . import vtk  # noqa: E402
