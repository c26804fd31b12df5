"""ctypes declarations of softbreak.h and softbreak_render.h (the C layout, field for field).

Every struct here mirrors its C counterpart in order and type; enums are C ``int``. The
package's tests check the mirrored defaults against the values the header documents.
"""

from __future__ import annotations

import ctypes
import os
from ctypes import POINTER, Structure, c_char_p, c_double, c_int, c_int32, c_int64, c_uint8, c_uint64

_d3 = c_double * 3
_d4 = c_double * 4
_i3 = c_int32 * 3


class WorldDef(Structure):
    _fields_ = [
        ("node_mass", c_double),
        ("density", c_double),
        ("damping_alpha", c_double),
        ("spring_k", c_double),
        ("youngs_modulus", c_double),
        ("poisson_ratio", c_double),
        ("stretch_limit", c_double),
        ("yield_strain", c_double),
        ("plastic_creep_rate", c_double),
        ("plastic_max_strain", c_double),
        ("dt", c_double),
        ("substeps", c_int32),
        ("integrator", c_int),
        ("gravity", _d3),
        ("cg_max_iterations", c_int32),
        ("cg_tolerance", c_double),
        ("inversion_guard", c_int32),
        ("guard_distance", c_double),
        ("guard_force", c_double),
        ("fracture", c_int32),
        ("max_splits_per_step", c_int32),
        ("mass_split", c_int),
        ("fragment_contact", c_int32),
        ("fracture_cuts", c_int32),
        ("max_nodes", c_int32),
        ("max_tets", c_int32),
        ("max_kinetic_energy", c_double),
        ("sleep_speed", c_double),
        ("sleep_time", c_double),
        ("sleep_margin", c_double),
        ("threads", c_int32),
        ("guard_ramp", c_double),
        ("contact_skin", c_double),
        ("internal_cookie", c_int32),
    ]


class BoxDef(Structure):
    _fields_ = [("cells", _i3), ("cell_size", c_double), ("origin", _d3)]


class Pose(Structure):
    _fields_ = [("position", _d3), ("orientation", _d4)]


class ToolDef(Structure):
    _fields_ = [
        ("shape", c_int),
        ("radius", c_double),
        ("half_length", c_double),
        ("half_extents", _d3),
        ("pose", Pose),
        ("contact", c_int),
        ("internal_cookie", c_int32),
    ]


class Counts(Structure):
    _fields_ = [
        ("nodes", c_int32),
        ("springs", c_int32),
        ("tets", c_int32),
        ("anchored", c_int32),
        ("capacity_nodes", c_int32),
        ("capacity_tets", c_int32),
        ("cut_tets", c_int32),
    ]


class MeshQuality(Structure):
    _fields_ = [
        ("tets", c_int32),
        ("min_edge", c_double),
        ("max_edge", c_double),
        ("min_dihedral_deg", c_double),
        ("max_dihedral_deg", c_double),
        ("max_radius_edge_ratio", c_double),
        ("worst_radius_edge_tet", c_int32),
        ("min_height_edge_ratio", c_double),
        ("min_height_tet", c_int32),
    ]


WARN_COUNT = 6


class StepEvents(Structure):
    _fields_ = [
        ("splits", c_int32),
        ("splits_deferred", c_int32),
        ("tets_cut", c_int32),
        ("warnings", c_int32 * WARN_COUNT),
    ]


class Stats(Structure):
    _fields_ = [
        ("steps", c_int64),
        ("time", c_double),
        ("last_step_seconds", c_double),
        ("splits_total", c_int64),
        ("cg_iterations", c_int32),
        ("kinetic_energy", c_double),
        ("elastic_energy", c_double),
        ("total_mass", c_double),
        ("momentum", _d3),
        ("angular_momentum", _d3),
        ("sleeping_nodes", c_int32),
        ("active_springs", c_int32),
    ]


class RenderCamera(Structure):
    _fields_ = [("position", _d3), ("target", _d3), ("up", _d3), ("fov_degrees", c_double)]


class RenderStyle(Structure):
    _fields_ = [
        ("colour", c_int),
        ("show_cracks", c_int32),
        ("tools", c_int),
        ("tool_opacity", c_double),
        ("show_floor", c_int32),
        ("show_anchors", c_int32),
        ("show_edges", c_int32),
        ("show_legend", c_int32),
        ("smooth_shading", c_int32),
        ("lights", c_int32),
        ("strain_max", c_double),
        ("body_colour", _d3),
        ("crack_colour", _d3),
        ("tool_colour", _d3),
        ("background_top", _d3),
        ("background_bottom", _d3),
    ]


class RenderDef(Structure):
    _fields_ = [
        ("width", c_int32),
        ("height", c_int32),
        ("supersample", c_int32),
        ("camera", RenderCamera),
        ("style", RenderStyle),
        ("internal_cookie", c_int32),
    ]


def _load() -> ctypes.CDLL:
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.environ.get("SOFTBREAK_LIBRARY") or os.path.join(here, "libsoftbreak.so")
    return ctypes.CDLL(path)


lib = _load()

_p = ctypes.c_void_p  # sb_world*, sb_renderer*, sb_render_snapshot*
_dp = POINTER(c_double)
_ip = POINTER(c_int32)
_u8p = POINTER(c_uint8)


def _sig(name: str, restype, *argtypes) -> None:
    f = getattr(lib, name)
    f.restype = restype
    f.argtypes = list(argtypes)


_sig("sb_status_name", c_char_p, c_int)
_sig("sb_last_error", c_char_p)
_sig("sb_version", c_int)
_sig("sb_integrator_name", c_char_p, c_int)
_sig("sb_warning_name", c_char_p, c_int)
_sig("sb_default_world_def", WorldDef)
_sig("sb_world_create", c_int, POINTER(WorldDef), POINTER(_p))
_sig("sb_world_destroy", None, _p)
_sig("sb_world_get_def", c_int, _p, POINTER(WorldDef))
_sig("sb_world_set_def", c_int, _p, POINTER(WorldDef))
_sig("sb_default_box_def", BoxDef)
_sig("sb_world_add_box", c_int, _p, POINTER(BoxDef))
_sig("sb_world_add_mesh", c_int, _p, _dp, c_int32, _ip, c_int32)
_sig("sb_world_load_tetgen", c_int, _p, c_char_p, c_char_p)
_sig("sb_world_load_gmsh", c_int, _p, c_char_p)
_sig("sb_world_anchor_node", c_int, _p, c_int32, c_int32)
_sig("sb_world_anchor_region", c_int, _p, _dp, _dp, _ip)
_sig("sb_world_sleep_resting", c_int, _p, _ip)
_sig("sb_world_step", c_int, _p, c_int32)
_sig("sb_default_tool_def", ToolDef)
_sig("sb_tool_create", c_int, _p, POINTER(ToolDef), _ip)
_sig("sb_tool_destroy", c_int, _p, c_int32)
_sig("sb_tool_set_pose", c_int, _p, c_int32, POINTER(Pose))
_sig("sb_tool_place", c_int, _p, c_int32, POINTER(Pose))
_sig("sb_tool_get_def", c_int, _p, c_int32, POINTER(ToolDef))
_sig("sb_tool_get_pose", c_int, _p, c_int32, POINTER(Pose))
_sig("sb_tool_get_wrench", c_int, _p, c_int32, _dp, _dp, _ip)
_sig("sb_world_split_node", c_int, _p, c_int32, _dp, _ip)
_sig("sb_world_cut_plane", c_int, _p, _dp, _dp, _ip)
_sig("sb_world_get_counts", c_int, _p, POINTER(Counts))
_sig("sb_world_fragment_count", c_int, _p, _ip)
_sig("sb_world_get_tet_fragments", c_int, _p, _ip, c_int32)
_sig("sb_world_topology_version", c_int, _p, POINTER(c_uint64))
for _n in ("positions", "velocities", "masses", "rest_positions"):
    _sig("sb_world_get_" + _n, c_int, _p, _dp, c_int32)
_sig("sb_world_get_anchors", c_int, _p, _u8p, c_int32)
_sig("sb_world_set_state", c_int, _p, _dp, _dp, c_int32)
_sig("sb_world_set_rest_lengths", c_int, _p, _dp, c_int32)
_sig("sb_world_get_tets", c_int, _p, _ip, c_int32)
_sig("sb_world_get_springs", c_int, _p, _ip, _dp, c_int32)
_sig("sb_world_get_spring_stiffness", c_int, _p, _dp, c_int32)
_sig("sb_world_get_surface", c_int, _p, _ip, _u8p, _ip, c_int32, _ip)
_sig("sb_world_get_cut_surface", c_int, _p, _dp, _u8p, _ip, c_int32, _ip)
_sig("sb_world_get_mesh_quality", c_int, _p, POINTER(MeshQuality))
_sig("sb_world_get_events", c_int, _p, POINTER(StepEvents))
_sig("sb_world_warning_count", c_int, _p, c_int, POINTER(c_int64))
_sig("sb_world_get_stats", c_int, _p, POINTER(Stats))
_sig("sb_world_state_hash", c_int, _p, POINTER(c_uint64))

# The renderer is in the same library when it was built with it (SOFTBREAK_BUILD_RENDER).
HAVE_RENDER = hasattr(lib, "sb_default_render_def")
if HAVE_RENDER:
    _sig("sb_default_render_def", RenderDef)
    _sig("sb_render_create", c_int, POINTER(RenderDef), POINTER(_p))
    _sig("sb_render_destroy", None, _p)
    _sig("sb_render_get_def", c_int, _p, POINTER(RenderDef))
    _sig("sb_render_set_camera", c_int, _p, POINTER(RenderCamera))
    _sig("sb_render_set_style", c_int, _p, POINTER(RenderStyle))
    _sig("sb_render_fit_camera", c_int, _p, _p, _dp, POINTER(RenderCamera))
    _sig("sb_render_world", c_int, _p, _p, _u8p, c_int32)
    _sig("sb_render_world_png", c_int, _p, _p, c_char_p)
    _sig("sb_render_write_png", c_int, c_char_p, _u8p, c_int32, c_int32)
