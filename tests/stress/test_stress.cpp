// Stress cases: inputs where methods fail. Each must end in a defined outcome
// that the test asserts: the world stays finite and recovers, or the step returns
// SB_ERR_UNSTABLE with the state rolled back (state hash unchanged) and the warning counted. No
// crash, and no NaN reaching the caller (positions, velocities, statistics, tool wrenches are
// checked after every step). A case that shows a library bug fails with "LIBRARY BUG" in its
// message instead of being skipped.
#include "bench/bench_common.hpp"  // theoretical step bounds and lambda_max (power iteration)
#include "mesh/mesh_data.hpp"
#include "support.hpp"

namespace {

int64_t warnings(const sb_world* w, sb_warning kind) {
  int64_t n = 0;
  SB_CHECK(sb_world_warning_count(w, kind, &n));
  return n;
}

// Everything the caller can read is finite.
void assert_finite(const sb_world* w) {
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> x(size_t(3 * c.nodes)), v(size_t(3 * c.nodes)), m(size_t(c.nodes));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
  SB_CHECK(sb_world_get_velocities(w, v.data(), c.nodes));
  SB_CHECK(sb_world_get_masses(w, m.data(), c.nodes));
  for (size_t i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i]) || !std::isfinite(v[i]))
      fail_msg("LIBRARY BUG: node %zu has a non-finite position or velocity", i / 3);
  for (double mi : m)
    if (!(std::isfinite(mi) && mi > 0)) fail_msg("LIBRARY BUG: a node mass is %g", mi);
  sb_stats s;
  SB_CHECK(sb_world_get_stats(w, &s));
  const double vals[] = {s.time,        s.kinetic_energy, s.elastic_energy, s.total_mass,
                         s.momentum[0], s.momentum[1],    s.momentum[2]};
  for (double val : vals)
    if (!std::isfinite(val)) fail_msg("LIBRARY BUG: a statistic is not finite");
}

void assert_tool_finite(const sb_world* w, int32_t tool) {
  double f[3], t[3];
  int32_t contacts = -1;
  SB_CHECK(sb_tool_get_wrench(w, tool, f, t, &contacts));
  for (int d = 0; d < 3; ++d)
    if (!std::isfinite(f[d]) || !std::isfinite(t[d]))
      fail_msg("LIBRARY BUG: tool wrench not finite");
  assert_true(contacts >= 0);
}

// One step with the defined-outcome contract. Returns the status (SB_OK or SB_ERR_UNSTABLE).
sb_status checked_step(sb_world* w) {
  const uint64_t before = sbt::hash(w);
  const int64_t warned = warnings(w, SB_WARN_UNSTABLE);
  sb_stats s0;
  SB_CHECK(sb_world_get_stats(w, &s0));
  const sb_status st = sb_world_step(w, 1);
  if (st == SB_ERR_UNSTABLE) {
    if (sbt::hash(w) != before) fail_msg("LIBRARY BUG: SB_ERR_UNSTABLE but the state changed");
    assert_int_equal(warnings(w, SB_WARN_UNSTABLE), warned + 1);
    assert_non_null(strstr(sb_last_error(), "rolled back"));
    sb_stats s1;
    SB_CHECK(sb_world_get_stats(w, &s1));
    assert_int_equal(s1.steps, s0.steps);
  } else if (st != SB_OK) {
    fail_msg("step returned %s: %s", sb_status_name(st), sb_last_error());
  }
  assert_finite(w);
  return st;
}

sb_pose at(double x, double y, double z) {
  sb_pose p;
  p.position[0] = x, p.position[1] = y, p.position[2] = z;
  p.orientation[0] = 1, p.orientation[1] = p.orientation[2] = p.orientation[3] = 0;
  return p;
}

double top_height(const sb_world* w) {
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> x(size_t(3 * c.nodes));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
  double z = -INFINITY;
  for (int32_t i = 0; i < c.nodes; ++i) z = std::max(z, x[size_t(3 * i + 2)]);
  return z;
}

int32_t inverted_tets(const sb_world* w) {
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> x(size_t(3 * c.nodes));
  std::vector<int32_t> t(size_t(4 * c.tets));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
  SB_CHECK(sb_world_get_tets(w, t.data(), c.tets));
  int32_t inverted = 0;
  for (int32_t e = 0; e < c.tets; ++e) {
    const double* p[4];
    for (int k = 0; k < 4; ++k) p[k] = &x[size_t(3 * t[size_t(4 * e + k)])];
    const double v6 = sb::tet_volume6(p[0], p[1], p[2], p[3]);
    inverted += v6 < 0;
  }
  return inverted;
}

// The paper block perturbed by 1e-6 m along the top eigenvectors of K, as bench_stability does.
void perturb(sb_world* w) {
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> mode, x(size_t(3 * c.nodes));
  sbb::stiffness_lambda_max(w, 1.0, 300, &mode);
  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
  double mx = 0;
  for (double m : mode) mx = std::max(mx, std::fabs(m));
  for (size_t i = 0; i < x.size(); ++i) x[i] += 1e-6 * mode[i] / mx;
  SB_CHECK(sb_world_set_state(w, x.data(), nullptr, c.nodes));
}

}  // namespace

// 1. A step 1.5 x past the theoretical bound of each explicit method (bench_common.hpp:
// symplectic Euler h < (sqrt(c^2 + 4 m lambda) - c) / lambda, the exponential step's spectral
// radius of eq. 3-4): SB_ERR_UNSTABLE, rolled back, counted; with 4 substeps too (rollback from
// the step-start snapshot). Implicit Euler at the same step survives.
static void test_step_past_explicit_bound(void**) {
  sb_world_def def = sb_default_world_def();
  def.fracture = 0;
  sb_world* probe = sbt::paper_world(def);
  const double lambda = sbb::stiffness_lambda_max(probe, def.spring_k, 2000);
  sb_world_destroy(probe);
  const double m = def.node_mass, c = 2 * def.damping_alpha * std::sqrt(def.spring_k * m);
  const double bounds[2] = {sbb::exponential_bound(lambda, m, c),
                            sbb::symplectic_bound(lambda, m, c)};
  std::printf("lambda_max %.4f: exponential bound %.5f s, symplectic %.6f s\n", lambda, bounds[0],
              bounds[1]);
  for (int method = 0; method < 2; ++method) {
    for (int substeps : {1, 4}) {
      sb_world_def d = def;
      d.integrator = sb_integrator(method);
      d.substeps = substeps;
      d.dt = 1.5 * bounds[method] * substeps;
      sb_world* w = sbt::paper_world(d);
      perturb(w);
      sb_status st = SB_OK;
      int taken = 0;
      for (; taken < 2000 && st == SB_OK; ++taken) st = checked_step(w);
      std::printf("method %d x%d at 1.5 x bound: %s after %d steps\n", method, substeps,
                  sb_status_name(st), taken);
      assert_int_equal(st, SB_ERR_UNSTABLE);
      assert_int_equal(warnings(w, SB_WARN_UNSTABLE), 1);
      // Retrying the same step fails the same way and leaves the state alone again.
      const uint64_t h = sbt::hash(w);
      assert_int_equal(sb_world_step(w, 1), SB_ERR_UNSTABLE);
      assert_true(sbt::hash(w) == h);
      assert_int_equal(warnings(w, SB_WARN_UNSTABLE), 2);
      sb_world_destroy(w);
    }
    // Implicit Euler at the same dt: stable.
    sb_world_def d = def;
    d.integrator = SB_INTEGRATOR_IMPLICIT_EULER;
    d.dt = 1.5 * bounds[method];
    sb_world* w = sbt::paper_world(d);
    perturb(w);
    for (int i = 0; i < 200; ++i) assert_int_equal(checked_step(w), SB_OK);
    sb_world_destroy(w);
  }
}

// 2. A rigid plate crushes the block to a tenth of its height and leaves again.
static void test_crush_to_a_tenth(void**) {
  for (int fracture = 0; fracture < 2; ++fracture) {
    sb_world_def def = sb_default_world_def();
    def.fracture = fracture;
    def.max_splits_per_step = 64;
    sb_world* w = sbt::paper_world(def);
    sb_tool_def plate = sb_default_tool_def();
    plate.shape = SB_TOOL_BOX;
    plate.half_extents[0] = plate.half_extents[1] = 0.1, plate.half_extents[2] = 0.01;
    plate.pose = at(0.05, 0.05, 0.06);
    int32_t tool;
    SB_CHECK(sb_tool_create(w, &plate, &tool));
    int unstable = 0, inverted_max = 0;
    // 0.5 s down to 0.5 cm, hold 0.5 s, 0.5 s back up and away, 28.5 s to recover (Table 1's
    // block creeps back: its slowest mode relaxes in about 4 s).
    for (int s = 1; s <= 3000; ++s) {
      const double bottom = s <= 50    ? 0.05 - 0.045 * s / 50.0
                            : s <= 100 ? 0.005
                            : s <= 150 ? 0.005 + 0.095 * (s - 100) / 50.0
                                       : 0.1;
      const sb_pose p = at(0.05, 0.05, bottom + 0.01);
      SB_CHECK(sb_tool_set_pose(w, tool, &p));
      unstable += checked_step(w) == SB_ERR_UNSTABLE;
      assert_tool_finite(w, tool);
      if (s == 100) {
        inverted_max = inverted_tets(w);
        std::printf("fracture %d: crushed to %.4f m, %d tets inverted\n", fracture, top_height(w),
                    inverted_max);
        assert_true(top_height(w) < 0.0051);
      }
    }
    sb_stats s;
    SB_CHECK(sb_world_get_stats(w, &s));
    const int32_t inverted = inverted_tets(w);
    std::printf(
        "fracture %d: after release top at %.4f m, %d tets inverted, KE %.3e J, %lld "
        "splits, %d unstable steps\n",
        fracture, top_height(w), inverted, s.kinetic_energy, (long long)s.splits_total, unstable);
    // Outcome: recovers. No step diverged and every tet is upright again (the guard of eq. 6).
    // Without fracture the block stands up again to within 5 % of its height and is at rest;
    // with fracture it is torn through (thousands of splits), its highest node comes back to
    // about two thirds of the height, the torn pieces are still creeping,
    // and the topology is intact. With fracture, 3 of the 2500 tets stay inside out: petals
    // hanging by one or two nodes that the plate turned over whole (all four faces through
    // their planes, d = -0.1 to -0.27 of the rest height). The guard pushes each corner
    // towards its face, which squeezes such a tet rather than turning it back, and its step
    // force keeps them jittering (the kinetic energy stays near 1.5e-4 J instead of decaying);
    // this shows since split copies share their springs' k (softer petals under the same
    // guard force; a guard scaled by each tet's current k had none inverted, 2e-5 J, but made
    // the sphere's force less continuous). Inverted elements need an invertible element model
    // (Irving, Teran & Fedkiw, "Invertible finite elements", SCA 2004), not this guard.
    assert_int_equal(unstable, 0);
    assert_true(top_height(w) > (fracture ? 0.5 : 0.95) * 0.05);
    assert_true(inverted <= (fracture ? 3 : 0));
    if (fracture) {
      assert_true(s.splits_total > 100);
      assert_true(s.kinetic_energy < 1e-3);
      sbt::check_topology(w);
    } else {
      assert_true(s.kinetic_energy < 1e-6);
    }
    sb_world_destroy(w);
  }
}

// 3. A sphere teleports through the block in one step (from 5 cm above to 5 cm below).
static void test_tool_teleports_through(void**) {
  for (int fracture = 0; fracture < 2; ++fracture) {
    sb_world_def def = sb_default_world_def();
    def.fracture = fracture;
    sb_world* w = sbt::paper_world(def);
    sb_tool_def sphere = sb_default_tool_def();
    sphere.pose = at(0.05, 0.05, 0.1);
    int32_t tool;
    SB_CHECK(sb_tool_create(w, &sphere, &tool));
    const uint64_t before = sbt::hash(w);
    const sb_pose through = at(0.05, 0.05, -0.05);
    SB_CHECK(sb_tool_set_pose(w, tool, &through));
    const sb_status first = checked_step(w);
    assert_tool_finite(w, tool);
    int32_t contacts;
    SB_CHECK(sb_tool_get_wrench(w, tool, nullptr, nullptr, &contacts));
    std::printf("fracture %d: teleport step %s, %d nodes held, lowest node z %.4f\n", fracture,
                sb_status_name(first), contacts, [&] {
                  sb_counts c;
                  SB_CHECK(sb_world_get_counts(w, &c));
                  std::vector<double> x(size_t(3 * c.nodes));
                  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
                  double z = INFINITY;
                  for (int32_t i = 0; i < c.nodes; ++i) z = std::min(z, x[size_t(3 * i + 2)]);
                  return z;
                }());
    int unstable = first == SB_ERR_UNSTABLE;
    if (first == SB_ERR_UNSTABLE) assert_true(sbt::hash(w) == before);
    // The tool is then removed (moving it away in one step would sweep the held nodes along
    // again); the body must recover: 30 s of Table 1.
    SB_CHECK(sb_tool_destroy(w, tool));
    double ke_mid = 0;
    for (int s = 0; s < 3000; ++s) {
      unstable += checked_step(w) == SB_ERR_UNSTABLE;
      if (s == 2899) {
        sb_stats st;
        SB_CHECK(sb_world_get_stats(w, &st));
        ke_mid = st.kinetic_energy;
      }
    }
    sb_stats s;
    SB_CHECK(sb_world_get_stats(w, &s));
    std::printf(
        "fracture %d: after 30 s top at %.4f m, KE %.3e J, %lld splits, %d unstable steps, "
        "%d inverted\n",
        fracture, top_height(w), s.kinetic_energy, (long long)s.splits_total, unstable,
        inverted_tets(w));
    // Outcome: recovers. The sweep drags the nodes it meets to below the block (contact.hpp);
    // without fracture the springs pull them all back and the block is whole and at rest again;
    // with fracture they tear off and the pieces come slowly to rest.
    assert_int_equal(unstable, 0);
    if (fracture) {
      assert_true(s.splits_total > 0);
      assert_true(s.kinetic_energy < 1e-3 && s.kinetic_energy < ke_mid);
      sbt::check_topology(w);
    } else {
      assert_true(s.kinetic_energy < 1e-9);
      assert_true(std::fabs(top_height(w) - 0.05) < 1e-3);
      assert_int_equal(inverted_tets(w), 0);
    }
    sb_world_destroy(w);
  }
}

// 3b. Jumps too long to be a motion. (a) 1.4 m down through the block at dt = 0.1 ms: swept, it
// would drag the nodes it meets at 14 km/s; the step is refused and rolled back (the check
// covers what contact did after the integrator), and the world goes on once the tool is gone.
// (b) 100 m and 1e200 m away (over 10 body diagonals): a teleport, not swept; the block stays
// where it is and the sweep-limit warning says so.
static void test_tool_jumps_too_far(void**) {
  sb_world_def def = sb_default_world_def();
  def.dt = 1e-4;
  sb_world* w = sbt::paper_world(def);
  sb_tool_def sphere = sb_default_tool_def();
  sphere.pose = at(0.05, 0.05, 0.1);
  int32_t tool;
  SB_CHECK(sb_tool_create(w, &sphere, &tool));
  const sb_pose down = at(0.05, 0.05, -1.3);
  SB_CHECK(sb_tool_set_pose(w, tool, &down));
  assert_int_equal(checked_step(w), SB_ERR_UNSTABLE);
  std::printf("1.4 m jump: %s\n", sb_last_error());
  assert_non_null(strstr(sb_last_error(), "tool"));
  assert_tool_finite(w, tool);
  SB_CHECK(sb_tool_destroy(w, tool));
  for (int s = 0; s < 10; ++s) assert_int_equal(checked_step(w), SB_OK);
  sb_world_destroy(w);

  for (const double z : {-100.0, -1e200}) {
    w = sbt::paper_world(sb_default_world_def());
    SB_CHECK(sb_tool_create(w, &sphere, &tool));
    const sb_pose far = at(0.05, 0.05, z);
    SB_CHECK(sb_tool_set_pose(w, tool, &far));
    assert_int_equal(checked_step(w), SB_OK);
    assert_int_equal(warnings(w, SB_WARN_TOOL_SWEEP_LIMIT), 1);
    int32_t contacts = -1;
    SB_CHECK(sb_tool_get_wrench(w, tool, nullptr, nullptr, &contacts));
    assert_int_equal(contacts, 0);
    sb_counts c;
    SB_CHECK(sb_world_get_counts(w, &c));
    std::vector<double> x(size_t(3 * c.nodes));
    SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
    for (int32_t i = 0; i < c.nodes; ++i) assert_true(x[size_t(3 * i + 2)] > -1e-3);
    // Back from there in one step: again not swept, no warning for ordinary steps after it.
    SB_CHECK(sb_tool_set_pose(w, tool, &sphere.pose));
    assert_int_equal(checked_step(w), SB_OK);
    assert_int_equal(checked_step(w), SB_OK);
    assert_int_equal(warnings(w, SB_WARN_TOOL_SWEEP_LIMIT), 2);
    sb_world_destroy(w);
  }
}

// 4. Thousands of splits in one run: a low stretch limit and a sphere ploughing through,
// fracture budget raised; the topology invariants hold throughout and mass is conserved.
static void test_thousands_of_splits(void**) {
  sb_world_def def = sb_default_world_def();
  def.stretch_limit = 1.02;
  def.max_splits_per_step = 200;
  sb_world* w = sbt::paper_world(def);
  const double mass0 = sbt::total_mass(w);
  sb_tool_def sphere = sb_default_tool_def();
  sphere.radius = 0.015;
  sphere.pose = at(0.0, 0.05, 0.06);
  int32_t tool;
  SB_CHECK(sb_tool_create(w, &sphere, &tool));
  int unstable = 0;
  int64_t deferred = 0, capacity = 0;
  for (int s = 1; s <= 400; ++s) {
    // Down into the block, across it, and back, twice.
    const double u = (s % 200) / 200.0;
    const sb_pose p = at(0.1 * u, 0.05 + 0.02 * std::sin(6.283 * u), 0.03);
    SB_CHECK(sb_tool_set_pose(w, tool, &p));
    unstable += checked_step(w) == SB_ERR_UNSTABLE;
    sb_step_events ev;
    SB_CHECK(sb_world_get_events(w, &ev));
    deferred += ev.warnings[SB_WARN_SPLIT_DEFERRED];
    capacity += ev.warnings[SB_WARN_CAPACITY];
    if (s % 100 == 0) sbt::check_topology(w);
  }
  sb_stats st;
  SB_CHECK(sb_world_get_stats(w, &st));
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  int32_t fragments;
  SB_CHECK(sb_world_fragment_count(w, &fragments));
  std::printf(
      "%lld splits, %d nodes of %d capacity, %d fragments, %lld deferred, %lld capacity "
      "warnings, %d unstable steps\n",
      (long long)st.splits_total, c.nodes, c.capacity_nodes, fragments, (long long)deferred,
      (long long)capacity, unstable);
  assert_true(st.splits_total >= 2000);
  assert_true(c.nodes <= c.capacity_nodes);
  assert_int_equal(c.nodes, 726 + st.splits_total);
  assert_true(std::fabs(st.total_mass - mass0) < 1e-9 * mass0);  // SB_MASS_SPLIT_CONSERVE
  assert_int_equal(unstable, 0);
  sbt::check_topology(w);
  sb_world_destroy(w);
}

// 5. A body with a sliver tet: four nearly coplanar corners (the classic sliver: a square with
// two opposite corners lifted by eps), with a regular tet on its top face so it is not alone.
// Accepted above the loader's degeneracy threshold (1e-9 of a regular tet's volume), refused
// below it; once accepted every integrator keeps it finite.
static void test_sliver_tet(void**) {
  for (double eps : {1e-3, 1e-6, 1e-12}) {
    for (int method = 0; method < SB_INTEGRATOR_COUNT; ++method) {
      sb_world_def def = sb_default_world_def();
      def.integrator = sb_integrator(method);
      def.dt = method == SB_INTEGRATOR_SYMPLECTIC_EULER ? 1e-3 : 0.01;
      sb_world* w;
      SB_CHECK(sb_world_create(&def, &w));
      const double a = 0.01, e = eps * a;
      const double pos[] = {0, 0, 0, a, a, 0, a, 0, e, 0, a, e, a / 2, a / 2, a};
      const int32_t tets[] = {0, 1, 2, 3, 2, 3, 1, 4};
      const sb_status added = sb_world_add_mesh(w, pos, 5, tets, 2);
      if (eps < 1e-9) {
        assert_int_equal(added, SB_ERR_INVALID);  // defined refusal: degenerate
        assert_non_null(strstr(sb_last_error(), "degenerate"));
        sb_world_destroy(w);
        continue;
      }
      SB_CHECK(added);
      // Free body, no load: the sliver's nodes start inside the guard distance d0 of eq. 6, so
      // the guard pushes them apart against springs that want the sliver back.
      int unstable = 0;
      const int steps = method == SB_INTEGRATOR_SYMPLECTIC_EULER ? 5000 : 500;
      for (int s = 0; s < steps; ++s) unstable += checked_step(w) == SB_ERR_UNSTABLE;
      sb_stats st;
      SB_CHECK(sb_world_get_stats(w, &st));
      std::printf("sliver eps %g, integrator %d: %d unstable steps, KE %.3e, %d inverted\n", eps,
                  method, unstable, st.kinetic_energy, inverted_tets(w));
      // Outcome: recovers (finite, at rest).
      assert_int_equal(unstable, 0);
      assert_true(st.kinetic_energy < 1e-6);
      sb_world_destroy(w);
    }
  }
}

// 6. A node pulled to 100 x its rest distance from its neighbours (sb_world_set_state) and
// released, with fracture off (springs pull it back) and on (it tears off).
static void test_node_pulled_100x(void**) {
  for (int fracture = 0; fracture < 2; ++fracture) {
    for (int method = 0; method < SB_INTEGRATOR_COUNT; ++method) {
      sb_world_def def = sb_default_world_def();
      def.fracture = fracture;
      def.integrator = sb_integrator(method);
      def.dt = method == SB_INTEGRATOR_SYMPLECTIC_EULER ? 1e-3 : 0.01;
      sb_world* w = sbt::paper_world(def);
      std::vector<double> x(726 * 3);
      SB_CHECK(sb_world_get_positions(w, x.data(), 726));
      const int32_t node = 5 + 11 * (5 + 11 * 5);  // top centre (5, 5, 5)
      x[size_t(3 * node + 2)] += 100 * 0.01;       // 1 m up: 100 x the 1 cm edge
      SB_CHECK(sb_world_set_state(w, x.data(), nullptr, 726));
      int unstable = 0, remedied = 0;
      const int steps = method == SB_INTEGRATOR_SYMPLECTIC_EULER ? 5000 : 500;
      for (int s = 0; s < steps; ++s) {
        if (checked_step(w) != SB_ERR_UNSTABLE) continue;
        ++unstable;
        // The documented remedy (the error message's "more substeps"): splits share a node's
        // mass (SB_MASS_SPLIT_CONSERVE), and with eq. 2 the symplectic bound 2 m / c =
        // sqrt(m / k) / alpha shrinks with it: quarter masses halve the bound.
        sb_world_def d;
        SB_CHECK(sb_world_get_def(w, &d));
        d.substeps = 8;
        SB_CHECK(sb_world_set_def(w, &d));
        ++remedied;
      }
      sb_stats st;
      SB_CHECK(sb_world_get_stats(w, &st));
      sb_counts c;
      SB_CHECK(sb_world_get_counts(w, &c));
      x.resize(size_t(3 * c.nodes));
      SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
      std::printf(
          "fracture %d integrator %d: %d unstable steps, node at z %.4f, KE %.3e, %lld "
          "splits\n",
          fracture, method, unstable, x[size_t(3 * node + 2)], st.kinetic_energy,
          (long long)st.splits_total);
      // Outcomes: without fracture every integrator pulls the node back onto the block and
      // comes to rest. With fracture the node tears off (splits) and the pieces come to rest;
      // symplectic Euler at 1 ms first diverges once (the split nodes are lighter: rolled back
      // and counted, checked_step), then recovers with 8 substeps.
      const bool expect_unstable = fracture && method == SB_INTEGRATOR_SYMPLECTIC_EULER;
      assert_int_equal(unstable, expect_unstable ? 1 : 0);
      assert_true(st.kinetic_energy < 1e-6);
      if (!fracture) {
        assert_true(std::fabs(x[size_t(3 * node + 2)] - 0.05) < 0.005);  // back on the block
        assert_int_equal(st.splits_total, 0);
      } else {
        assert_true(st.splits_total > 0);
        sbt::check_topology(w);
      }
      sb_world_destroy(w);
    }
  }
}

// 7. Nodes a tool holds in place must not carry a velocity. A tet (k = 3000, Table 1 otherwise)
// rests on a box tool under gravity with a sideways part (a slope). Whether contact sticks or
// slides, a node's reported velocity must match how it moves; the library's contact keeps a held
// node at its entry point but removes only the normal part of its velocity, so the tangential
// part keeps integrating the force (v -> f_t / c here, without bound when c = 0) while the node
// stands still. With light damping that hidden velocity is released as a kick when the node
// leaves the tool, which diverged a quasi-static indentation (bench_indentation notes).
static void test_tool_held_nodes_have_no_phantom_velocity(void**) {
  sb_world_def def = sb_default_world_def();
  def.spring_k = 3000;
  def.fracture = 0;
  def.gravity[0] = 3.0, def.gravity[2] = -9.81;
  sb_world* w;
  SB_CHECK(sb_world_create(&def, &w));
  const double pos[] = {0, 0, 0, 0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01};
  const int32_t tet[] = {0, 1, 2, 3};
  SB_CHECK(sb_world_add_mesh(w, pos, 4, tet, 1));
  sb_tool_def floor = sb_default_tool_def();
  floor.shape = SB_TOOL_BOX;
  floor.half_extents[0] = floor.half_extents[1] = 1, floor.half_extents[2] = 0.01;
  floor.pose = at(0, 0, -0.01);  // top face at z = 0, under the tet's base
  int32_t tool;
  SB_CHECK(sb_tool_create(w, &floor, &tool));
  for (int s = 0; s < 300; ++s) assert_int_equal(checked_step(w), SB_OK);
  double x0[12], x1[12], v[12];
  SB_CHECK(sb_world_get_positions(w, x0, 4));
  assert_int_equal(checked_step(w), SB_OK);
  SB_CHECK(sb_world_get_positions(w, x1, 4));
  SB_CHECK(sb_world_get_velocities(w, v, 4));
  double worst = 0;
  int worst_node = -1;
  for (int i = 0; i < 4; ++i)
    for (int d = 0; d < 3; ++d) {
      const double moved = (x1[3 * i + d] - x0[3 * i + d]) / def.dt;
      if (std::fabs(v[3 * i + d] - moved) > worst)
        worst = std::fabs(v[3 * i + d] - moved), worst_node = i;
    }
  std::printf(
      "largest |v - dx/dt| %.3e m/s at node %d (m g_x / c = %.3e m/s)\n", worst, worst_node,
      def.node_mass * 3.0 / (2 * def.damping_alpha * std::sqrt(def.spring_k * def.node_mass)));
  sb_world_destroy(w);  // before failing: cmocka's longjmp would leak it
  if (worst > 1e-7)
    fail_msg(
        "LIBRARY BUG (lib/contact/contact.cpp, contact_stage: a node held at its entry point "
        "keeps its tangential velocity): node %d stands still but reports %.3e m/s",
        worst_node, worst);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_step_past_explicit_bound),
      cmocka_unit_test(test_crush_to_a_tenth),
      cmocka_unit_test(test_tool_teleports_through),
      cmocka_unit_test(test_tool_jumps_too_far),
      cmocka_unit_test(test_thousands_of_splits),
      cmocka_unit_test(test_sliver_tet),
      cmocka_unit_test(test_node_pulled_100x),
      cmocka_unit_test(test_tool_held_nodes_have_no_phantom_velocity),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
