// The C boundary: argument checks with messages that name the bad value, and no C++ exception
// ever crossing into C. Every entry point that can fail runs its body inside guarded().
#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <new>

#include "contact/pose.hpp"
#include "base/boundary.hpp"
#include "core/world.hpp"
#include "fracture/cut.hpp"
#include "fracture/split.hpp"
#include "mesh/box.hpp"
#include "mesh/mesh_data.hpp"
#include "mesh/quality.hpp"
#include "core/sleep.hpp"
#include "state/nodes.hpp"
#include "physics/springs.hpp"
#include "query/query.hpp"

using namespace sb;

namespace {

constexpr int32_t kWorldCookie = 0x5b3011d;
constexpr int32_t kToolCookie = 0x5b7001;

// For a value that must be finite: NaN would print as "-nan", so the message says what it is.
sb_status not_finite(const char* fn, const char* name) {
  return fail(SB_ERR_INVALID, "%s: %s is not finite", fn, name);
}

// Node indices are checked against the node count; with no node, "0..-1" would be no range.
sb_status bad_node(const sb_world* w, int32_t node, const char* fn) {
  if (w->topo.node_count == 0)
    return fail(SB_ERR_RANGE, "%s: node %d does not exist: the world has no nodes", fn, node);
  return fail(SB_ERR_RANGE, "%s: node %d out of range 0..%d", fn, node, w->topo.node_count - 1);
}

// memcpy with a count that may be 0, when the source or destination may then be NULL (an
// empty vector's data()): passing NULL to memcpy is undefined even for 0 bytes.
void copy_bytes(void* out, const void* src, size_t bytes) {
  if (bytes > 0) std::memcpy(out, src, bytes);
}

sb_status check_world_def(const sb_world_def& d, const char* fn) {
  if (d.internal_cookie != kWorldCookie)
    return fail(SB_ERR_INVALID, "%s: def was not made by sb_default_world_def()", fn);
  auto positive = [&](double v, const char* name) {
    if (!std::isfinite(v)) return not_finite(fn, name);
    return v > 0 ? SB_OK : fail(SB_ERR_INVALID, "%s: %s = %g must be > 0", fn, name, v);
  };
  auto nonneg = [&](double v, const char* name) {
    if (!std::isfinite(v)) return not_finite(fn, name);
    return v >= 0 ? SB_OK : fail(SB_ERR_INVALID, "%s: %s = %g must be >= 0", fn, name, v);
  };
  sb_status s;
  if ((s = positive(d.node_mass, "node_mass")) || (s = nonneg(d.density, "density")) ||
      (s = nonneg(d.damping_alpha, "damping_alpha")) || (s = positive(d.spring_k, "spring_k")) ||
      (s = positive(d.dt, "dt")) || (s = positive(d.cg_tolerance, "cg_tolerance")) ||
      (s = nonneg(d.guard_force, "guard_force")) ||
      (s = nonneg(d.max_kinetic_energy, "max_kinetic_energy")) ||
      (s = nonneg(d.sleep_speed, "sleep_speed")) || (s = nonneg(d.sleep_margin, "sleep_margin")))
    return s;
  // The guard's d0 is a fraction of each tet's rest height: at 1 or more a tet at rest is pushed.
  if (!(std::isfinite(d.guard_distance) && d.guard_distance >= 0 && d.guard_distance < 1))
    return fail(SB_ERR_INVALID,
                "%s: guard_distance = %g must be in [0, 1) (a fraction of each tet's height)", fn,
                d.guard_distance);
  if (!(std::isfinite(d.guard_ramp) && d.guard_ramp >= 0 && d.guard_ramp <= 1))
    return fail(SB_ERR_INVALID,
                "%s: guard_ramp = %g must be in [0, 1] (0: eq. 6's step; a fraction of d0)", fn,
                d.guard_ramp);
  if (!(std::isfinite(d.contact_skin) && d.contact_skin >= 0 && d.contact_skin <= 1))
    return fail(SB_ERR_INVALID,
                "%s: contact_skin = %g must be in [0, 1] (a fraction of the median rest edge)", fn,
                d.contact_skin);
  if ((s = positive(d.sleep_time, "sleep_time")) ||
      (s = nonneg(d.youngs_modulus, "youngs_modulus")))
    return s;
  if (!(std::isfinite(d.poisson_ratio) && d.poisson_ratio > -1 && d.poisson_ratio < 0.5))
    return fail(SB_ERR_INVALID, "%s: poisson_ratio = %g must be in (-1, 0.5)", fn, d.poisson_ratio);
  if (!std::isfinite(d.stretch_limit)) return not_finite(fn, "stretch_limit");
  if (!(d.stretch_limit > 1))
    return fail(SB_ERR_INVALID, "%s: stretch_limit = %g must be > 1", fn, d.stretch_limit);
  if (d.substeps < 1 || d.substeps > 10000)
    return fail(SB_ERR_RANGE, "%s: substeps = %d must be in 1..10000", fn, d.substeps);
  if (raw_enum(d.integrator) < 0 || raw_enum(d.integrator) >= SB_INTEGRATOR_COUNT)
    return fail(SB_ERR_RANGE, "%s: integrator = %d is not an sb_integrator", fn,
                raw_enum(d.integrator));
  if (!finite3(d.gravity)) return fail(SB_ERR_INVALID, "%s: gravity must be finite", fn);
  if (d.cg_max_iterations < 1 || d.cg_max_iterations > 100000)
    return fail(SB_ERR_RANGE, "%s: cg_max_iterations = %d must be in 1..100000", fn,
                d.cg_max_iterations);
  if (d.max_splits_per_step < 0)
    return fail(SB_ERR_RANGE, "%s: max_splits_per_step = %d must be >= 0", fn,
                d.max_splits_per_step);
  if (raw_enum(d.mass_split) != SB_MASS_SPLIT_CONSERVE &&
      raw_enum(d.mass_split) != SB_MASS_SPLIT_DUPLICATE)
    return fail(SB_ERR_RANGE, "%s: mass_split = %d is not an sb_mass_split", fn,
                raw_enum(d.mass_split));
  if (d.max_nodes < 0)
    return fail(SB_ERR_RANGE, "%s: max_nodes = %d must be >= 0", fn, d.max_nodes);
  if (d.max_tets < 0) return fail(SB_ERR_RANGE, "%s: max_tets = %d must be >= 0", fn, d.max_tets);
  if ((d.inversion_guard != 0 && d.inversion_guard != 1) || (d.fracture != 0 && d.fracture != 1))
    return fail(SB_ERR_RANGE, "%s: inversion_guard and fracture must be 0 or 1", fn);
  if (d.fragment_contact != 0 && d.fragment_contact != 1)
    return fail(SB_ERR_RANGE, "%s: fragment_contact = %d must be 0 or 1", fn, d.fragment_contact);
  if (d.fracture_cuts != 0 && d.fracture_cuts != 1)
    return fail(SB_ERR_RANGE, "%s: fracture_cuts = %d must be 0 or 1", fn, d.fracture_cuts);
  if (d.threads < 0 || d.threads > 256)
    return fail(SB_ERR_RANGE, "%s: threads = %d must be in 0..256 (0: one per core)", fn,
                d.threads);
  // Plasticity: a yield past the breaking strain would never be reached before the spring breaks.
  if ((s = nonneg(d.yield_strain, "yield_strain")) ||
      (s = nonneg(d.plastic_creep_rate, "plastic_creep_rate")) ||
      (s = nonneg(d.plastic_max_strain, "plastic_max_strain")))
    return s;
  if (d.fracture && d.yield_strain > 0 && !(1 + d.yield_strain < d.stretch_limit))
    return fail(SB_ERR_INVALID,
                "%s: yield_strain = %g must be below the breaking strain stretch_limit - 1 = %g "
                "when fracture is on",
                fn, d.yield_strain, d.stretch_limit - 1);
  if (!(d.plastic_max_strain < 1))
    return fail(SB_ERR_INVALID,
                "%s: plastic_max_strain = %g must be < 1 (a rest length cannot shrink to zero)", fn,
                d.plastic_max_strain);
  return SB_OK;
}

sb_status check_tool(const sb_world* w, int32_t tool, const char* fn) {
  if (tool < 0 || tool >= int32_t(w->tools.size()))
    return fail(SB_ERR_RANGE, "%s: tool %d does not exist (%d created)", fn, tool,
                int32_t(w->tools.size()));
  if (!w->tools[size_t(tool)].alive)
    return fail(SB_ERR_RANGE, "%s: tool %d was destroyed", fn, tool);
  return SB_OK;
}

sb_status check_pose(const sb_pose& p, const char* fn, sb_pose* normalised) {
  if (!finite3(p.position)) return fail(SB_ERR_INVALID, "%s: pose position is not finite", fn);
  *normalised = p;
  const double* q = p.orientation;
  if (!(std::isfinite(q[0]) && finite3(q + 1)))
    return fail(SB_ERR_INVALID, "%s: pose orientation is not finite", fn);
  if (!quat_normalize(normalised->orientation))
    return fail(SB_ERR_INVALID, "%s: pose orientation (%g %g %g %g) is zero", fn, q[0], q[1], q[2],
                q[3]);
  return SB_OK;
}

// A caller buffer of `capacity` entries must hold `count` of `what`.
sb_status check_room(int32_t capacity, int32_t count, const char* what, const char* fn) {
  if (capacity < count)
    return fail(SB_ERR_CAPACITY, "%s: capacity %d is less than the %d %s", fn, capacity, count,
                what);
  return SB_OK;
}

sb_status check_node_buffer(const sb_world* w, const void* out, int32_t capacity, const char* fn) {
  if (!w) return fail(SB_ERR_NULL, "%s: world is NULL", fn);
  if (!out) return fail(SB_ERR_NULL, "%s: out is NULL", fn);
  return check_room(capacity, w->topo.node_count, "nodes", fn);
}

sb_status add_mesh(sb_world* w, MeshData& mesh, const char* what) {
  return world_add_mesh(w, mesh, what);
}

}  // namespace

namespace {
// The surface queries' protocol: with every buffer NULL only the count; else the first
// `capacity` triangles written and SB_ERR_CAPACITY when there are more.
template <class Query>
sb_status triangles_query(const char* fn, bool counting, int32_t capacity, int32_t* out_count,
                          Query query) {
  const int32_t count = query(counting ? 0 : std::max(capacity, 0));
  *out_count = count;
  if (!counting && capacity < count)
    return fail(SB_ERR_CAPACITY, "%s: capacity %d is less than the %d triangles", fn, capacity,
                count);
  return SB_OK;
}
}  // namespace

extern "C" {

/* ---------------------------------------------------------------- errors */

const char* sb_status_name(sb_status status) {
  switch (raw_enum(status)) {
    case SB_OK:
      return "SB_OK";
    case SB_ERR_NULL:
      return "SB_ERR_NULL";
    case SB_ERR_RANGE:
      return "SB_ERR_RANGE";
    case SB_ERR_INVALID:
      return "SB_ERR_INVALID";
    case SB_ERR_IO:
      return "SB_ERR_IO";
    case SB_ERR_PARSE:
      return "SB_ERR_PARSE";
    case SB_ERR_CAPACITY:
      return "SB_ERR_CAPACITY";
    case SB_ERR_UNSTABLE:
      return "SB_ERR_UNSTABLE";
    case SB_ERR_STATE:
      return "SB_ERR_STATE";
    case SB_ERR_NOMEM:
      return "SB_ERR_NOMEM";
    case SB_ERR_INTERNAL:
      return "SB_ERR_INTERNAL";
  }
  return "SB_ERR_UNKNOWN";
}

const char* sb_last_error(void) {
  return sb::last_error();
}

int sb_version(void) {
  return SOFTBREAK_VERSION_MAJOR * 10000 + SOFTBREAK_VERSION_MINOR * 100 + SOFTBREAK_VERSION_PATCH;
}

const char* sb_warning_name(sb_warning warning) {
  switch (raw_enum(warning)) {
    case SB_WARN_UNSTABLE:
      return "unstable";
    case SB_WARN_SPLIT_DEFERRED:
      return "split_deferred";
    case SB_WARN_CAPACITY:
      return "capacity";
    case SB_WARN_CG_NOT_CONVERGED:
      return "cg_not_converged";
    case SB_WARN_UNSPLITTABLE:
      return "unsplittable";
    case SB_WARN_TOOL_SWEEP_LIMIT:
      return "tool_sweep_limit";
    case SB_WARN_COUNT:
      break;
  }
  return "unknown";
}

const char* sb_integrator_name(sb_integrator integrator) {
  switch (raw_enum(integrator)) {
    case SB_INTEGRATOR_EXPONENTIAL:
      return "exponential";
    case SB_INTEGRATOR_SYMPLECTIC_EULER:
      return "symplectic_euler";
    case SB_INTEGRATOR_IMPLICIT_EULER:
      return "implicit_euler";
    case SB_INTEGRATOR_COUNT:
      break;
  }
  return "unknown";
}

/* ---------------------------------------------------------------- world */

sb_world_def sb_default_world_def(void) {
  sb_world_def d;
  std::memset(&d, 0, sizeof d);
  d.node_mass = 0.01;  // Table 1
  d.density = 0;
  d.damping_alpha = 10.0;  // Table 1
  d.spring_k = 30.0;       // Table 1
  d.stretch_limit = 1.3;   // Table 1
  d.yield_strain = 0;      // elastic until it breaks, as in the paper
  d.plastic_creep_rate = 10;
  d.plastic_max_strain = 0.5;
  d.youngs_modulus = 0;    // the paper's one k
  d.poisson_ratio = 0.25;  // what a lattice of edge springs gives
  d.dt = 0.01;             // Table 1
  d.substeps = 1;
  d.integrator = SB_INTEGRATOR_EXPONENTIAL;
  d.cg_max_iterations = 100;
  d.cg_tolerance = 1e-8;
  d.inversion_guard = 1;
  d.guard_distance = 0.1;
  d.guard_force = 1.0;
  d.fracture = 1;
  d.max_splits_per_step = 16;
  d.mass_split = SB_MASS_SPLIT_CONSERVE;
  d.sleep_speed = 0;
  d.sleep_time = 0.1;
  d.sleep_margin = 0;
  d.threads = 1;
  d.guard_ramp = 0;
  d.contact_skin = 0;
  d.internal_cookie = kWorldCookie;
  return d;
}

sb_status sb_world_create(const sb_world_def* def, sb_world** out_world) {
  SB_REQUIRE(def);
  SB_REQUIRE(out_world);
  *out_world = nullptr;
  return guarded(__func__, [&] {
    if (sb_status s = check_world_def(*def, "sb_world_create")) return s;
    std::unique_ptr<sb_world> w(new sb_world());
    w->topology_version = new_world_version();
    w->def = *def;
    if (!w->pool->set_threads(def->threads))
      return fail(SB_ERR_NOMEM,
                  "sb_world_create: threads = %d: a worker thread could not be started",
                  def->threads);
    *out_world = w.release();
    return SB_OK;
  });
}

void sb_world_destroy(sb_world* world) {
  delete world;
}

sb_status sb_world_get_def(const sb_world* world, sb_world_def* out_def) {
  SB_REQUIRE(world);
  SB_REQUIRE(out_def);
  *out_def = world->def;
  return SB_OK;
}

sb_status sb_world_set_def(sb_world* world, const sb_world_def* def) {
  SB_REQUIRE(world);
  SB_REQUIRE(def);
  return guarded(__func__, [&] {
    if (sb_status s = check_world_def(*def, "sb_world_set_def")) return s;
    const sb_world_def& o = world->def;
    if (def->node_mass != o.node_mass || def->density != o.density ||
        def->max_nodes != o.max_nodes || def->max_tets != o.max_tets)
      return fail(
          SB_ERR_INVALID,
          "sb_world_set_def: node_mass, density, max_nodes and max_tets cannot change after "
          "create");
    // The springs of the bodies there were made from the modulus (or from spring_k): a new
    // material would apply to part of the world only.
    if (world->topo.tet_count > 0 &&
        (def->youngs_modulus != o.youngs_modulus || def->poisson_ratio != o.poisson_ratio))
      return fail(SB_ERR_INVALID,
                  "sb_world_set_def: youngs_modulus and poisson_ratio cannot change once a body "
                  "exists (its springs were made from them)");
    if (def->threads != o.threads && !world->pool->set_threads(def->threads)) {
      world->pool->set_threads(o.threads);
      return fail(SB_ERR_NOMEM,
                  "sb_world_set_def: threads = %d: a worker thread could not be started; the def "
                  "is as it was",
                  def->threads);
    }
    // Only the thread count changed: the physics is the same, so nothing is woken or
    // recomputed, and the run goes on to the bit as with the old count. (Compared as bytes: a
    // def whose padding differs takes the path of any other change, which is only slower.)
    sb_world_def same = o;
    same.threads = def->threads;
    if (std::memcmp(&same, def, sizeof same) == 0) {
      world->def.threads = def->threads;
      return SB_OK;
    }
    world->def = *def;
    sleep_wake_all(world);  // new parameters: every node is judged again
    world_refresh_constants(world);
    return SB_OK;
  });
}

/* ---------------------------------------------------------------- mesh */

sb_box_def sb_default_box_def(void) {
  sb_box_def b;
  b.cells[0] = 10, b.cells[1] = 10, b.cells[2] = 5;
  b.cell_size = 0.01;
  b.origin[0] = b.origin[1] = b.origin[2] = 0;
  return b;
}

sb_status sb_world_add_box(sb_world* world, const sb_box_def* def) {
  SB_REQUIRE(world);
  SB_REQUIRE(def);
  return guarded(__func__, [&] {
    const Failure bad = check_box(*def);
    if (!bad.ok()) return fail(bad.status, "sb_world_add_box: %s", bad.message.c_str());
    // Whether it fits, before the mesh is built (a box too large for memory must not be made).
    const sb_status room =
        world_check_room(world, box_node_count(*def), box_tet_count(*def), "sb_world_add_box");
    if (room != SB_OK) return room;
    MeshData mesh;
    const Failure f = make_box(*def, mesh);
    if (!f.ok()) return fail(f.status, "sb_world_add_box: %s", f.message.c_str());
    return add_mesh(world, mesh, "sb_world_add_box");
  });
}

sb_status sb_world_add_mesh(sb_world* world, const double* positions, int32_t node_count,
                            const int32_t* tets, int32_t tet_count) {
  SB_REQUIRE(world);
  SB_REQUIRE(positions);
  SB_REQUIRE(tets);
  if (node_count < 4 || tet_count < 1)
    return fail(SB_ERR_RANGE, "sb_world_add_mesh: node_count = %d (>= 4) and tet_count = %d (>= 1)",
                node_count, tet_count);
  return guarded(__func__, [&] {
    MeshData mesh;
    mesh.positions.assign(positions, positions + size_t(3) * size_t(node_count));
    mesh.tets.assign(tets, tets + size_t(4) * size_t(tet_count));
    return add_mesh(world, mesh, "sb_world_add_mesh");
  });
}

sb_status sb_world_load_tetgen(sb_world* world, const char* node_path, const char* ele_path) {
  SB_REQUIRE(world);
  SB_REQUIRE(node_path);
  SB_REQUIRE(ele_path);
  return guarded(__func__, [&] {
    MeshData mesh;
    const Failure f = load_tetgen(node_path, ele_path, mesh);
    if (!f.ok()) return fail(f);
    drop_unused_nodes(mesh);
    return add_mesh(world, mesh, node_path);
  });
}

sb_status sb_world_load_gmsh(sb_world* world, const char* msh_path) {
  SB_REQUIRE(world);
  SB_REQUIRE(msh_path);
  return guarded(__func__, [&] {
    MeshData mesh;
    const Failure f = load_gmsh(msh_path, mesh);
    if (!f.ok()) return fail(f);
    drop_unused_nodes(mesh);
    return add_mesh(world, mesh, msh_path);
  });
}

/* ---------------------------------------------------------------- anchors */

sb_status sb_world_anchor_node(sb_world* world, int32_t node, int32_t anchored) {
  SB_REQUIRE(world);
  if (node < 0 || node >= world->topo.node_count)
    return bad_node(world, node, "sb_world_anchor_node");
  if (anchored != 0 && anchored != 1)
    return fail(SB_ERR_RANGE, "sb_world_anchor_node: anchored = %d must be 0 or 1", anchored);
  node_set_anchored(world, node, anchored != 0);
  return SB_OK;
}

sb_status sb_world_anchor_region(sb_world* world, const double lo[3], const double hi[3],
                                 int32_t* out_count) {
  SB_REQUIRE(world);
  SB_REQUIRE(lo);
  SB_REQUIRE(hi);
  if (!finite3(lo) || !finite3(hi))
    return fail(SB_ERR_INVALID, "sb_world_anchor_region: lo and hi must be finite");
  for (int d = 0; d < 3; ++d)
    if (lo[d] > hi[d])
      return fail(SB_ERR_INVALID, "sb_world_anchor_region: lo[%d] = %g > hi[%d] = %g", d, lo[d], d,
                  hi[d]);
  const int32_t count = world_anchor_region(world, lo, hi);
  if (out_count) *out_count = count;
  return SB_OK;
}

sb_status sb_world_sleep_resting(sb_world* world, int32_t* out_count) {
  SB_REQUIRE(world);
  if (!(world->def.sleep_speed > 0))
    return fail(SB_ERR_STATE, "sb_world_sleep_resting: sleeping is off (sleep_speed = 0)");
  if (world->topo.tet_count == 0)
    return fail(SB_ERR_STATE, "sb_world_sleep_resting: the world has no body yet");
  const int32_t count = sleep_resting_nodes(world);
  if (out_count) *out_count = count;
  return SB_OK;
}

/* ---------------------------------------------------------------- stepping */

sb_status sb_world_step(sb_world* world, int32_t steps) {
  SB_REQUIRE(world);
  if (steps < 0) return fail(SB_ERR_RANGE, "sb_world_step: steps = %d must be >= 0", steps);
  if (world->topo.tet_count == 0)
    return fail(SB_ERR_STATE, "sb_world_step: the world has no body yet");
  return guarded(__func__, [&] {
    world->events = sb_step_events();
    for (int32_t i = 0; i < steps; ++i)
      if (sb_status s = world_step(world)) return s;
    return SB_OK;
  });
}

/* ---------------------------------------------------------------- tools */

sb_tool_def sb_default_tool_def(void) {
  sb_tool_def t;
  std::memset(&t, 0, sizeof t);
  t.shape = SB_TOOL_SPHERE;
  t.radius = 0.02;
  t.half_length = 0.05;
  t.half_extents[0] = t.half_extents[1] = t.half_extents[2] = 0.01;
  t.pose.orientation[0] = 1;
  t.contact = SB_CONTACT_AUTO;
  t.internal_cookie = kToolCookie;
  return t;
}

sb_status sb_tool_create(sb_world* world, const sb_tool_def* def, int32_t* out_tool) {
  SB_REQUIRE(world);
  SB_REQUIRE(def);
  SB_REQUIRE(out_tool);
  return guarded(__func__, [&] {
    if (def->internal_cookie != kToolCookie)
      return fail(SB_ERR_INVALID, "sb_tool_create: def was not made by sb_default_tool_def()");
    if (raw_enum(def->shape) < 0 || raw_enum(def->shape) >= SB_TOOL_SHAPE_COUNT)
      return fail(SB_ERR_RANGE, "sb_tool_create: shape = %d is not an sb_tool_shape",
                  raw_enum(def->shape));
    if (raw_enum(def->contact) < 0 || raw_enum(def->contact) > SB_CONTACT_TETS)
      return fail(SB_ERR_RANGE, "sb_tool_create: contact = %d is not an sb_contact_mode",
                  raw_enum(def->contact));
    Tool t;
    t.shape.kind = def->shape;
    auto positive = [](double v) { return std::isfinite(v) && v > 0; };
    switch (def->shape) {
      case SB_TOOL_BLADE:
        t.shape.kind = SB_TOOL_BOX;  // contact as a box; the step's blade stage cuts
        t.blade = true;
        [[fallthrough]];
      case SB_TOOL_BOX:
        for (int d = 0; d < 3; ++d)
          if (!positive(def->half_extents[d]))
            return std::isfinite(def->half_extents[d])
                       ? fail(SB_ERR_INVALID, "sb_tool_create: half_extents[%d] = %g must be > 0",
                              d, def->half_extents[d])
                       : fail(SB_ERR_INVALID, "sb_tool_create: half_extents[%d] is not finite", d);
        for (int d = 0; d < 3; ++d) t.shape.half[d] = def->half_extents[d];
        break;
      case SB_TOOL_CYLINDER:
      case SB_TOOL_CAPSULE:
        if (!positive(def->half_length))
          return std::isfinite(def->half_length)
                     ? fail(SB_ERR_INVALID, "sb_tool_create: half_length = %g must be > 0",
                            def->half_length)
                     : not_finite("sb_tool_create", "half_length");
        t.shape.half_length = def->half_length;
        [[fallthrough]];
      case SB_TOOL_SPHERE:
        if (!positive(def->radius))
          return std::isfinite(def->radius)
                     ? fail(SB_ERR_INVALID, "sb_tool_create: radius = %g must be > 0", def->radius)
                     : not_finite("sb_tool_create", "radius");
        t.shape.radius = def->radius;
        break;
      default:
        break;
    }
    sb_pose pose;
    if (sb_status s = check_pose(def->pose, "sb_tool_create", &pose)) return s;
    t.alive = true;
    t.contact = def->contact;
    // A blade's own cut separates the material it enters; pushing whole tets out of it (the
    // thin-tool default) would push a cut copy's empty part, and the material ahead, apart.
    if (t.blade && t.contact == SB_CONTACT_AUTO) t.contact = SB_CONTACT_NODES;
    t.pose = t.pose_prev = pose;
    world->tools.push_back(t);
    *out_tool = int32_t(world->tools.size() - 1);
    return SB_OK;
  });
}

sb_status sb_tool_destroy(sb_world* world, int32_t tool) {
  SB_REQUIRE(world);
  if (sb_status s = check_tool(world, tool, "sb_tool_destroy")) return s;
  world->tools[size_t(tool)].alive = false;
  return SB_OK;
}

sb_status sb_tool_set_pose(sb_world* world, int32_t tool, const sb_pose* pose) {
  SB_REQUIRE(world);
  SB_REQUIRE(pose);
  if (sb_status s = check_tool(world, tool, "sb_tool_set_pose")) return s;
  sb_pose p;
  if (sb_status s = check_pose(*pose, "sb_tool_set_pose", &p)) return s;
  world->tools[size_t(tool)].pose = p;
  return SB_OK;
}

sb_status sb_tool_place(sb_world* world, int32_t tool, const sb_pose* pose) {
  SB_REQUIRE(world);
  SB_REQUIRE(pose);
  if (sb_status s = check_tool(world, tool, "sb_tool_place")) return s;
  sb_pose p;
  if (sb_status s = check_pose(*pose, "sb_tool_place", &p)) return s;
  Tool& t = world->tools[size_t(tool)];
  t.pose = t.pose_prev = p;  // no path to sweep: contact sees the new pose only
  return SB_OK;
}

sb_status sb_tool_get_def(const sb_world* world, int32_t tool, sb_tool_def* out_def) {
  SB_REQUIRE(world);
  SB_REQUIRE(out_def);
  if (sb_status s = check_tool(world, tool, "sb_tool_get_def")) return s;
  const Tool& t = world->tools[size_t(tool)];
  *out_def = sb_default_tool_def();
  out_def->shape = t.blade ? SB_TOOL_BLADE : t.shape.kind;
  out_def->radius = t.shape.radius;
  out_def->half_length = t.shape.half_length;
  for (int d = 0; d < 3; ++d) out_def->half_extents[d] = t.shape.half[d];
  out_def->pose = t.pose;
  out_def->contact = t.contact;
  return SB_OK;
}

sb_status sb_tool_get_pose(const sb_world* world, int32_t tool, sb_pose* out_pose) {
  SB_REQUIRE(world);
  SB_REQUIRE(out_pose);
  if (sb_status s = check_tool(world, tool, "sb_tool_get_pose")) return s;
  *out_pose = world->tools[size_t(tool)].pose;
  return SB_OK;
}

sb_status sb_tool_get_wrench(const sb_world* world, int32_t tool, double out_force[3],
                             double out_torque[3], int32_t* out_contacts) {
  SB_REQUIRE(world);
  if (sb_status s = check_tool(world, tool, "sb_tool_get_wrench")) return s;
  const Tool& t = world->tools[size_t(tool)];
  for (int d = 0; d < 3; ++d) {
    if (out_force) out_force[d] = t.force[d];
    if (out_torque) out_torque[d] = t.torque[d];
  }
  if (out_contacts) *out_contacts = t.contacts;
  return SB_OK;
}

/* ---------------------------------------------------------------- fracture */

sb_status sb_world_split_node(sb_world* world, int32_t node, const double plane_normal[3],
                              int32_t* out_new_node) {
  SB_REQUIRE(world);
  SB_REQUIRE(plane_normal);
  if (node < 0 || node >= world->topo.node_count)
    return bad_node(world, node, "sb_world_split_node");
  const double nn = plane_normal[0] * plane_normal[0] + plane_normal[1] * plane_normal[1] +
                    plane_normal[2] * plane_normal[2];
  if (!finite3(plane_normal) || !(nn > 0))
    return fail(SB_ERR_INVALID, "sb_world_split_node: plane_normal must be finite and non-zero");
  return guarded(__func__, [&] {
    const int32_t q = split_node(world, node, plane_normal);
    if (q == kSplitNothing)
      return fail(SB_ERR_INVALID,
                  "sb_world_split_node: every tet of node %d lies on one side of the plane", node);
    if (q == kSplitNoCapacity)
      return fail(SB_ERR_CAPACITY,
                  "sb_world_split_node: no room reserved for another node "
                  "(capacity %d nodes)",
                  world->topo.node_capacity);
    if (out_new_node) *out_new_node = q;
    return SB_OK;
  });
}

sb_status sb_world_cut_plane(sb_world* world, const double point[3], const double plane_normal[3],
                             int32_t* out_tets_cut) {
  SB_REQUIRE(world);
  SB_REQUIRE(point);
  SB_REQUIRE(plane_normal);
  if (!finite3(point)) return fail(SB_ERR_INVALID, "sb_world_cut_plane: point must be finite");
  const double nn = plane_normal[0] * plane_normal[0] + plane_normal[1] * plane_normal[1] +
                    plane_normal[2] * plane_normal[2];
  if (!finite3(plane_normal) || !(nn > 0) || !std::isfinite(nn))
    return fail(SB_ERR_INVALID, "sb_world_cut_plane: plane_normal must be finite and non-zero");
  return guarded(__func__, [&] {
    const double len = std::sqrt(nn);
    const double unit[3] = {plane_normal[0] / len, plane_normal[1] / len, plane_normal[2] / len};
    const int32_t cut = cut_by_plane(world, point, unit, nullptr, 0);
    if (cut == kCutNoRoomTets)
      return fail(SB_ERR_CAPACITY,
                  "sb_world_cut_plane: the cut needs more tets than the %d reserved (max_tets)",
                  world->topo.tet_capacity);
    if (cut == kCutNoRoomNodes)
      return fail(SB_ERR_CAPACITY,
                  "sb_world_cut_plane: the cut needs more nodes than the %d reserved (max_nodes)",
                  world->topo.node_capacity);
    if (cut == kCutStarTooLarge)
      return fail(SB_ERR_RANGE,
                  "sb_world_cut_plane: a node the plane passes has more than %d tet copies "
                  "around it",
                  kCutMaxStar);
    if (out_tets_cut) *out_tets_cut = cut;
    return SB_OK;
  });
}

/* ---------------------------------------------------------------- queries */

sb_status sb_world_get_counts(const sb_world* world, sb_counts* out) {
  SB_REQUIRE(world);
  SB_REQUIRE(out);
  world_counts(world, out);
  return SB_OK;
}

sb_status sb_world_fragment_count(const sb_world* world, int32_t* out_count) {
  SB_REQUIRE(world);
  SB_REQUIRE(out_count);
  *out_count = world_fragment_count(world);
  return SB_OK;
}

sb_status sb_world_get_tet_fragments(const sb_world* world, int32_t* out, int32_t capacity) {
  SB_REQUIRE(world);
  SB_REQUIRE(out);
  if (sb_status st =
          check_room(capacity, world->topo.tet_count, "tets", "sb_world_get_tet_fragments"))
    return st;
  world_tet_fragments(world, out);
  return SB_OK;
}

sb_status sb_world_get_tet_outer_faces(const sb_world* world, uint8_t* out, int32_t capacity) {
  SB_REQUIRE(world);
  SB_REQUIRE(out);
  if (sb_status st =
          check_room(capacity, world->topo.tet_count, "tets", "sb_world_get_tet_outer_faces"))
    return st;
  copy_bytes(out, world->topo.tet_outer_faces.data(), size_t(world->topo.tet_count));
  return SB_OK;
}

sb_status sb_world_topology_version(const sb_world* world, uint64_t* out_version) {
  SB_REQUIRE(world);
  SB_REQUIRE(out_version);
  *out_version = world->topology_version;
  return SB_OK;
}

static sb_status copy_nodes3(const sb_world* w, const double* src, double* out, int32_t cap,
                             const char* fn) {
  if (sb_status s = check_node_buffer(w, out, cap, fn)) return s;
  copy_bytes(out, src, sizeof(double) * size_t(3 * w->topo.node_count));
  return SB_OK;
}

sb_status sb_world_get_positions(const sb_world* world, double* out, int32_t capacity) {
  SB_REQUIRE(world);
  return copy_nodes3(world, world->pos(), out, capacity, __func__);
}
sb_status sb_world_get_velocities(const sb_world* world, double* out, int32_t capacity) {
  SB_REQUIRE(world);
  return copy_nodes3(world, world->vel(), out, capacity, __func__);
}
sb_status sb_world_get_rest_positions(const sb_world* world, double* out, int32_t capacity) {
  SB_REQUIRE(world);
  return copy_nodes3(world, world->rest.data(), out, capacity, __func__);
}
sb_status sb_world_get_masses(const sb_world* world, double* out, int32_t capacity) {
  if (sb_status s = check_node_buffer(world, out, capacity, __func__)) return s;
  copy_bytes(out, world->mass.data(), sizeof(double) * size_t(world->topo.node_count));
  return SB_OK;
}
sb_status sb_world_get_anchors(const sb_world* world, uint8_t* out, int32_t capacity) {
  if (sb_status s = check_node_buffer(world, out, capacity, __func__)) return s;
  copy_bytes(out, world->anchored.data(), size_t(world->topo.node_count));
  return SB_OK;
}

sb_status sb_world_set_state(sb_world* world, const double* positions, const double* velocities,
                             int32_t node_count) {
  SB_REQUIRE(world);
  if (node_count != world->topo.node_count)
    return fail(SB_ERR_RANGE, "sb_world_set_state: node_count = %d but the world has %d nodes",
                node_count, world->topo.node_count);
  const size_t n3 = size_t(3) * size_t(node_count);
  for (const double* a : {positions, velocities}) {
    if (!a) continue;
    for (size_t i = 0; i < n3; ++i)
      if (!std::isfinite(a[i]))
        return fail(SB_ERR_INVALID, "sb_world_set_state: %s of node %zu is not finite",
                    a == positions ? "position" : "velocity", i / 3);
  }
  if (positions) copy_bytes(world->pos(), positions, sizeof(double) * n3);
  if (velocities) copy_bytes(world->vel(), velocities, sizeof(double) * n3);
  sleep_wake_all(world);
  return SB_OK;
}

sb_status sb_world_set_rest_lengths(sb_world* world, const double* rest_lengths,
                                    int32_t spring_count) {
  SB_REQUIRE(world);
  SB_REQUIRE(rest_lengths);
  sb::Topology& t = world->topo;
  if (spring_count != t.spring_count)
    return fail(SB_ERR_RANGE,
                "sb_world_set_rest_lengths: spring_count = %d but the world has %d springs",
                spring_count, t.spring_count);
  for (int32_t s = 0; s < spring_count; ++s)
    if (!(std::isfinite(rest_lengths[s]) && rest_lengths[s] > 0))
      return fail(SB_ERR_INVALID,
                  "sb_world_set_rest_lengths: rest_lengths[%d] = %g must be finite and > 0", s,
                  rest_lengths[s]);
  copy_bytes(t.spring_rest.data(), rest_lengths, sizeof(double) * size_t(spring_count));
  world->listed_values_stale = true;  // the force pass's copy of the rest lengths
  sleep_wake_all(world);
  return SB_OK;
}

sb_status sb_world_get_tets(const sb_world* world, int32_t* out, int32_t capacity) {
  SB_REQUIRE(world);
  SB_REQUIRE(out);
  if (sb_status st = check_room(capacity, world->topo.tet_count, "tets", "sb_world_get_tets"))
    return st;
  copy_bytes(out, world->topo.tet_nodes.data(),
             sizeof(int32_t) * size_t(4 * world->topo.tet_count));
  return SB_OK;
}

sb_status sb_world_get_springs(const sb_world* world, int32_t* out_ends, double* out_rest,
                               int32_t capacity) {
  SB_REQUIRE(world);
  SB_REQUIRE(out_ends);
  if (sb_status st =
          check_room(capacity, world->topo.spring_count, "springs", "sb_world_get_springs"))
    return st;
  const int32_t s = world->topo.spring_count;
  copy_bytes(out_ends, world->topo.spring_nodes.data(), sizeof(int32_t) * size_t(2 * s));
  if (out_rest) copy_bytes(out_rest, world->topo.spring_rest.data(), sizeof(double) * size_t(s));
  return SB_OK;
}

sb_status sb_world_get_spring_stiffness(const sb_world* world, double* out, int32_t capacity) {
  SB_REQUIRE(world);
  SB_REQUIRE(out);
  if (sb_status st = check_room(capacity, world->topo.spring_count, "springs",
                                "sb_world_get_spring_stiffness"))
    return st;
  copy_bytes(out, world->topo.spring_k.data(), sizeof(double) * size_t(world->topo.spring_count));
  return SB_OK;
}

sb_status sb_world_get_surface(const sb_world* world, int32_t* out_triangles, uint8_t* out_crack,
                               int32_t* out_tets, int32_t capacity, int32_t* out_count) {
  SB_REQUIRE(world);
  SB_REQUIRE(out_count);
  return triangles_query(
      __func__, !out_triangles && !out_crack && !out_tets, capacity, out_count,
      [&](int32_t room) { return world_surface(world, out_triangles, out_crack, out_tets, room); });
}

sb_status sb_world_get_cut_surface(const sb_world* world, double* out_positions, uint8_t* out_crack,
                                   int32_t* out_tets, int32_t capacity, int32_t* out_count) {
  SB_REQUIRE(world);
  SB_REQUIRE(out_count);
  return triangles_query(
      __func__, !out_positions && !out_crack && !out_tets, capacity, out_count, [&](int32_t room) {
        return world_cut_surface(world, out_positions, out_crack, out_tets, room);
      });
}

sb_status sb_world_get_events(const sb_world* world, sb_step_events* out) {
  SB_REQUIRE(world);
  SB_REQUIRE(out);
  *out = world->events;
  return SB_OK;
}

sb_status sb_world_warning_count(const sb_world* world, sb_warning warning, int64_t* out_count) {
  SB_REQUIRE(world);
  SB_REQUIRE(out_count);
  if (raw_enum(warning) < 0 || raw_enum(warning) >= SB_WARN_COUNT)
    return fail(SB_ERR_RANGE, "sb_world_warning_count: warning = %d is not an sb_warning",
                raw_enum(warning));
  *out_count = world->warnings[warning];
  return SB_OK;
}

sb_status sb_world_get_stats(const sb_world* world, sb_stats* out) {
  SB_REQUIRE(world);
  SB_REQUIRE(out);
  world_stats(world, out);
  return SB_OK;
}

sb_status sb_world_state_hash(const sb_world* world, uint64_t* out_hash) {
  SB_REQUIRE(world);
  SB_REQUIRE(out_hash);
  *out_hash = world_state_hash(world);
  return SB_OK;
}

sb_status sb_world_get_mesh_quality(const sb_world* world, sb_mesh_quality* out) {
  SB_REQUIRE(world);
  SB_REQUIRE(out);
  if (world->topo.tet_count == 0)
    return fail(SB_ERR_STATE, "sb_world_get_mesh_quality: the world has no body yet");
  mesh_quality(world->topo, world->rest.data(), out);
  return SB_OK;
}

}  // extern "C"
