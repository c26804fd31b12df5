// Physics: each integrator against the analytic damped two-node spring (convergence order),
// stability limits with rollback, momentum conservation, the inversion guard, determinism.
#include <cstring>

#include "mesh/mesh_data.hpp"
#include "mesh/topology.hpp"
#include "physics/integrators.hpp"
#include "physics/springs.hpp"
#include "counting_alloc.hpp"  // so that tests can assert a step never allocates
#include "support.hpp"

namespace {

// Two nodes of mass m joined by one spring (k, l0), each with ground damping c (eq. 1-2).
// The stretch u = l - l0 obeys m u'' = -2 k u - c u', whose solution is known exactly.
struct TwoNode {
  double m = 0.01, k = 30, l0 = 0.01, alpha = 0.05, u0 = 0.002;
  double c() const { return 2 * alpha * std::sqrt(k * m); }
  double exact_u(double t) const {
    const double w0 = std::sqrt(2 * k / m), g = c() / (2 * m), wd = std::sqrt(w0 * w0 - g * g);
    return u0 * std::exp(-g * t) * (std::cos(wd * t) + g / wd * std::sin(wd * t));
  }
  // Integrates to time T with step h; returns the final stretch.
  double simulate(sb_integrator method, double h, double T) const {
    sb::Topology topo;
    topo.reserve(2, 0, 1);
    topo.node_count = 2;
    topo.add_spring(0, 1, l0, 1, k);
    std::vector<double> x = {-(l0 + u0) / 2, 0, 0, (l0 + u0) / 2, 0, 0}, v(6, 0), x1(6), v1(6),
                        f(6);
    const double mass[2] = {m, m}, damp[2] = {c(), c()}, g[3] = {0, 0, 0};
    const uint8_t anchored[2] = {0, 0};
    double coef[8];
    for (int i = 0; i < 2; ++i) sb::node_coefficients(method, m, c(), h, coef + 4 * i);
    std::vector<double> jac(6), s[5];
    for (auto& a : s) a.resize(6);
    double* scratch[5] = {s[0].data(), s[1].data(), s[2].data(), s[3].data(), s[4].data()};
    alignas(32) double scratch4[4];
    const int steps = int(std::llround(T / h));
    for (int n = 0; n < steps; ++n) {
      std::fill(f.begin(), f.end(), 0.0);
      sb::spring_forces(sb::all_springs(topo), x.data(), f.data(), 1e9, nullptr, nullptr, scratch4,
                        1);
      if (method == SB_INTEGRATOR_IMPLICIT_EULER) {
        sb::integrate_implicit(topo, h, mass, damp, anchored, g, x.data(), v.data(), f.data(),
                               x1.data(), v1.data(), jac.data(), scratch, 50, 1e-14, nullptr);
      } else {
        sb::integrate_explicit(method, 2, coef, mass, anchored, g, x.data(), v.data(), f.data(),
                               x1.data(), v1.data());
      }
      x.swap(x1);
      v.swap(v1);
    }
    return x[3] - x[0] - l0;
  }
};

}  // namespace

static void test_integrators_converge_first_order(void**) {
  const TwoNode sys;
  const double T = 0.1;
  const double exact = sys.exact_u(T);
  for (int m = 0; m < SB_INTEGRATOR_COUNT; ++m) {
    const sb_integrator method = sb_integrator(m);
    double err[3];
    const double hs[3] = {4e-5, 2e-5, 1e-5};
    for (int i = 0; i < 3; ++i) err[i] = std::fabs(sys.simulate(method, hs[i], T) - exact);
    const double order1 = std::log2(err[0] / err[1]), order2 = std::log2(err[1] / err[2]);
    std::printf("integrator %d: errors %.3e %.3e %.3e, observed orders %.3f %.3f\n", m, err[0],
                err[1], err[2], order1, order2);
    assert_true(err[2] < 2e-3 * sys.u0);         // close to the exact answer at the finest step
    assert_true(order1 > 0.85 && order1 < 1.2);  // all three are first-order methods
    assert_true(order2 > 0.85 && order2 < 1.2);
  }
}

static void test_exponential_exact_without_springs(void**) {
  // With f = 0 eq. 3-4 are the exact solution of m v' = -c v for any step: one big step equals
  // many small ones.
  const double m = 0.01, c = 2 * 10 * std::sqrt(30 * 0.01), v0 = 0.3;
  const double T = 0.05;
  double coef[4];
  sb::node_coefficients(SB_INTEGRATOR_EXPONENTIAL, m, c, T, coef);
  const double v_exact = v0 * std::exp(-c / m * T),
               x_exact = v0 * m / c * (1 - std::exp(-c / m * T));
  assert_true(std::fabs(coef[0] * v0 - v_exact) < 1e-15);
  assert_true(std::fabs(coef[1] * v0 - x_exact) < 1e-15);
  // c = 0: the step is x + h v + h^2 f / 2m and v + h f / m.
  sb::node_coefficients(SB_INTEGRATOR_EXPONENTIAL, m, 0, 0.01, coef);
  assert_true(std::fabs(coef[0] - 1) < 1e-15 && std::fabs(coef[1] - 0.01) < 1e-15);
  assert_true(std::fabs(coef[2] - 1.0) < 1e-12 && std::fabs(coef[3] - 0.005) < 1e-12);
}

// A time step past an explicit method's limit: the step returns SB_ERR_UNSTABLE and leaves the
// world exactly as it was before that step.
static void expect_unstable(sb_world_def def) {
  def.gravity[2] = -9.81;
  def.fracture = 0;
  sb_world* w = sbt::paper_world(def);
  sb_status st = SB_OK;
  int taken = 0;
  uint64_t before = 0;
  for (; taken < 500 && st == SB_OK; ++taken) {
    before = sbt::hash(w);
    st = sb_world_step(w, 1);
  }
  assert_int_equal(st, SB_ERR_UNSTABLE);
  assert_non_null(strstr(sb_last_error(), "rolled back"));
  assert_true(sbt::hash(w) == before);
  int64_t warned = 0;
  SB_CHECK(sb_world_warning_count(w, SB_WARN_UNSTABLE, &warned));
  assert_int_equal(warned, 1);
  std::vector<double> x(726 * 3);
  SB_CHECK(sb_world_get_positions(w, x.data(), 726));
  for (double v : x) assert_true(std::isfinite(v));
  sb_stats s;
  SB_CHECK(sb_world_get_stats(w, &s));
  assert_int_equal(s.steps, taken - 1);  // the diverged step is not counted
  sb_world_destroy(w);
}

static void test_symplectic_past_limit_unstable(void**) {
  sb_world_def def = sb_default_world_def();
  def.integrator = SB_INTEGRATOR_SYMPLECTIC_EULER;  // needs dt < 2 m / c = 1.8 ms here
  def.dt = 0.01;
  expect_unstable(def);
}

static void test_exponential_past_limit_unstable(void**) {
  sb_world_def def = sb_default_world_def();
  def.spring_k = 3000;  // h lambda_max / c > 2: the held force overshoots
  def.dt = 0.01;
  expect_unstable(def);
}

static void test_stable_below_limit_and_implicit_beyond(void**) {
  for (int m = 0; m < 3; ++m) {
    sb_world_def def = sb_default_world_def();
    def.gravity[2] = -9.81;
    def.fracture = 0;
    def.integrator = sb_integrator(m);
    def.dt = m == SB_INTEGRATOR_SYMPLECTIC_EULER ? 0.001 : 0.01;
    if (m == SB_INTEGRATOR_IMPLICIT_EULER) def.spring_k = 3000;  // where exponential failed
    sb_world* w = sbt::paper_world(def);
    SB_CHECK(sb_world_step(w, 300));
    sb_stats s;
    SB_CHECK(sb_world_get_stats(w, &s));
    assert_true(std::isfinite(s.kinetic_energy) && s.kinetic_energy < 1e-2);
    sb_world_destroy(w);
  }
}

static void test_substeps_extend_explicit_limit(void**) {
  sb_world_def def = sb_default_world_def();
  def.integrator = SB_INTEGRATOR_SYMPLECTIC_EULER;
  def.gravity[2] = -9.81;
  def.dt = 0.01;
  def.substeps = 10;  // 1 ms substeps: inside the limit
  sb_world* w = sbt::paper_world(def);
  SB_CHECK(sb_world_step(w, 100));
  sb_stats s;
  SB_CHECK(sb_world_get_stats(w, &s));
  assert_true(std::fabs(s.time - 1.0) < 1e-12);
  sb_world_destroy(w);
}

// Internal forces conserve linear and angular momentum of a free body (no damping, gravity,
// anchors or tools), whatever the deformation.
static void test_momentum_conserved(void**) {
  for (int m = 0; m < SB_INTEGRATOR_COUNT; ++m) {
    sb_world_def def = sb_default_world_def();
    def.damping_alpha = 0;
    def.fracture = 0;
    def.inversion_guard = 0;
    def.integrator = sb_integrator(m);
    def.dt = 1e-4;
    def.cg_tolerance = 1e-13;
    sb_world* w = sbt::paper_world(def, false);
    std::vector<double> x(726 * 3), v(726 * 3);
    SB_CHECK(sb_world_get_positions(w, x.data(), 726));
    sbt::Rng rng(42);
    for (int i = 0; i < 726 * 3; ++i) {
      x[size_t(i)] += rng.range(-1e-3, 1e-3);
      v[size_t(i)] = rng.range(-0.05, 0.05) + (i % 3 == 0 ? 0.1 : 0);
    }
    // Spin about z too, so that angular momentum is not trivially zero.
    for (int i = 0; i < 726; ++i) {
      v[size_t(3 * i)] += -2.0 * (x[size_t(3 * i + 1)] - 0.05);
      v[size_t(3 * i + 1)] += 2.0 * (x[size_t(3 * i)] - 0.05);
    }
    SB_CHECK(sb_world_set_state(w, x.data(), v.data(), 726));
    sb_stats a, b;
    SB_CHECK(sb_world_get_stats(w, &a));
    SB_CHECK(sb_world_step(w, 200));
    SB_CHECK(sb_world_get_stats(w, &b));
    const double p = std::sqrt(a.momentum[0] * a.momentum[0] + a.momentum[1] * a.momentum[1] +
                               a.momentum[2] * a.momentum[2]);
    const double L = std::sqrt(a.angular_momentum[0] * a.angular_momentum[0] +
                               a.angular_momentum[1] * a.angular_momentum[1] +
                               a.angular_momentum[2] * a.angular_momentum[2]);
    double dp = 0, dL = 0;
    for (int d = 0; d < 3; ++d) {
      dp = std::max(dp, std::fabs(b.momentum[d] - a.momentum[d]));
      dL = std::max(dL, std::fabs(b.angular_momentum[d] - a.angular_momentum[d]));
    }
    std::printf("integrator %d: |dP|/|P| = %.2e, |dL|/|L| = %.2e\n", m, dp / p, dL / L);
    assert_true(dp / p < (m == SB_INTEGRATOR_IMPLICIT_EULER ? 1e-9 : 1e-12));
    // Symplectic Euler keeps L exactly (it is a variational method); the others drift by O(h)
    // over a fixed time (1e-5 here at h = 1e-4).
    assert_true(dL / L < (m == SB_INTEGRATOR_SYMPLECTIC_EULER ? 1e-12 : 1e-4));
    sb_world_destroy(w);
  }
}

static double world_tet_volume6(const sb_world* w) {
  int32_t t[4];
  SB_CHECK(sb_world_get_tets(w, t, 1));
  double x[12];
  SB_CHECK(sb_world_get_positions(w, x, 4));
  return sb::tet_volume6(x + 3 * t[0], x + 3 * t[1], x + 3 * t[2], x + 3 * t[3]);
}

// A tet crushed inside out stays mirrored without the guard (paper Fig. 3a) and recovers its
// orientation with it (eq. 6).
static void test_inversion_guard_uninverts(void**) {
  for (int guard = 0; guard < 2; ++guard) {
    sb_world_def def = sb_default_world_def();
    def.inversion_guard = guard;
    def.fracture = 0;
    sb_world* w;
    SB_CHECK(sb_world_create(&def, &w));
    const double pos[] = {0, 0, 0, 0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01};
    const int32_t tet[] = {0, 1, 2, 3};
    SB_CHECK(sb_world_add_mesh(w, pos, 4, tet, 1));
    double x[12];
    SB_CHECK(sb_world_get_positions(w, x, 4));
    x[11] = -0.004;  // node 3 pushed through the opposite face
    SB_CHECK(sb_world_set_state(w, x, nullptr, 4));
    assert_true(world_tet_volume6(w) < 0);
    SB_CHECK(sb_world_step(w, 200));
    if (guard) {
      assert_true(world_tet_volume6(w) > 0);
    } else {
      assert_true(world_tet_volume6(w) < 0);
    }
    sb_world_destroy(w);
  }
}

// The guard of eq. 6 measures each tet against its own rest heights: a sliver whose heights are
// far below any global length is not pushed at rest, and is pushed, with f_a0 = guard_force x
// k x h along its inward normal, only once squashed below guard_distance x h.
static void test_guard_scales_with_each_tet(void**) {
  const double eps = 1e-4;  // node 3's rest height over face 3 is 1e-4 of the 1 cm edges
  const double rest[] = {0, 0, 0, 0.01, 0, 0, 0, 0.01, 0, 0.003, 0.003, 0.01 * eps};
  sb::MeshData mesh;
  mesh.positions.assign(rest, rest + 12);
  mesh.tets = {0, 1, 2, 3};
  assert_true(sb::validate_and_orient(mesh, "sliver").ok());
  double h[4];
  const double* p = mesh.positions.data();
  sb::tet_heights(p, p + 3, p + 6, p + 9, h);
  const int32_t* c = mesh.tets.data();
  // Heights against the definition: 6V over twice the opposite face's area.
  const double v6 = sb::tet_volume6(p + 3 * c[0], p + 3 * c[1], p + 3 * c[2], p + 3 * c[3]);
  assert_true(std::fabs(h[3] - v6 / (0.01 * 0.01)) < 1e-15);
  double hmax = std::max(std::max(h[0], h[1]), std::max(h[2], h[3]));
  const double k = 30, rel = 0.1;
  const sb::GuardParams g{rel, 1.0 * k, nullptr, h, &hmax};
  const sb::TetView tets{1, c, nullptr};
  double f[12] = {}, scratch[1];
  sb::inversion_guard(tets, g, p, 2e-4, f, scratch);
  for (double fi : f) assert_true(fi == 0);  // at rest: nothing pushed
  // The same with a bound so large that the determinant shortcut cannot reject the tet: each
  // face's own test (d > guard_distance x h) must.
  sb::inversion_guard(tets, g, p, 1e30, f, scratch);
  for (double fi : f) assert_true(fi == 0);
  // A flat tet has all four heights small, so every face of the squashed sliver may fire; the
  // pair of forces still sums to no force and no torque, and node 3 goes back up.
  std::vector<double> x(rest, rest + 12);
  x[11] = 0.05 * rest[11];
  sb::inversion_guard(tets, g, x.data(), 2e-4, f, scratch);
  assert_true(f[11] > 0);
  double scale = 0;
  for (double fi : f) scale = std::max(scale, std::fabs(fi));
  double sum[3] = {0, 0, 0}, torque[3] = {0, 0, 0};
  for (int i = 0; i < 4; ++i) {
    const double* xi = &x[size_t(3 * i)];
    const double* fi = &f[3 * i];
    for (int d = 0; d < 3; ++d) sum[d] += fi[d];
    torque[0] += xi[1] * fi[2] - xi[2] * fi[1];
    torque[1] += xi[2] * fi[0] - xi[0] * fi[2];
    torque[2] += xi[0] * fi[1] - xi[1] * fi[0];
  }
  for (int d = 0; d < 3; ++d) {
    assert_true(std::fabs(sum[d]) < 1e-15 * scale);
    assert_true(std::fabs(torque[d]) < 1e-15 * scale * 0.01);
  }
  // The exact force of eq. 6 on a corner tet: node 3, 1 cm over face 012, squashed to 8 % of
  // that (below d0 = 10 %; node 0 stays above 10 % of its height over face 123, and nodes 1
  // and 2 keep theirs) gets f_a0 = k x 1 cm along +z; node 0, where it projects, takes -f_a0.
  const double corner[] = {0, 0, 0, 0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.0008};
  const double corner_h[4] = {0.01 / std::sqrt(3.0), 0.01, 0.01, 0.01}, corner_hmax = 0.01;
  const sb::GuardParams gc{rel, k, nullptr, corner_h, &corner_hmax};
  double fc[12] = {};
  sb::inversion_guard(tets, gc, corner, 2e-4, fc, scratch);
  const double expect[12] = {0, 0, -k * 0.01, 0, 0, 0, 0, 0, 0, 0, 0, k * 0.01};
  for (int i = 0; i < 12; ++i) assert_true(std::fabs(fc[i] - expect[i]) < 1e-15);
  // Through the API: the sliver at rest stays exactly at rest for every integrator.
  for (int m = 0; m < SB_INTEGRATOR_COUNT; ++m) {
    sb_world_def def = sb_default_world_def();
    def.integrator = sb_integrator(m);
    sb_world* w;
    SB_CHECK(sb_world_create(&def, &w));
    SB_CHECK(sb_world_add_mesh(w, rest, 4, c, 1));
    SB_CHECK(sb_world_step(w, 1000));
    sb_stats st;
    SB_CHECK(sb_world_get_stats(w, &st));
    assert_true(st.kinetic_energy == 0);
    assert_int_equal(st.splits_total, 0);
    sb_world_destroy(w);
  }
}

// guard_ramp: the force on the corner tet's node 3 (face 012 at height h = 1 cm, d0 = 1 mm)
// rises linearly from 0 at d0 to f_a0 = k h at d0 (1 - r) and stays f_a0 below; r = 0 is eq. 6's
// step. Through the API, a ramp outside [0, 1] is refused naming the field.
static void test_guard_ramp_continuous_in_position(void**) {
  const double k = 30, h = 0.01, fa0 = k * h;
  // node 0's rest height over face 123 made tiny, so that its own guard stays off however flat
  // the tet gets and node 3's force is its face's alone
  const double heights[4] = {1e-9, h, h, h}, hmax = h;
  const int32_t c[4] = {0, 1, 2, 3};
  const sb::TetView tets{1, c, nullptr};
  auto push = [&](double ramp, double d) {
    const double x[12] = {0, 0, 0, h, 0, 0, 0, h, 0, 0, 0, d};
    const sb::GuardParams g{0.1, k, nullptr, heights, &hmax, ramp};
    double f[12] = {}, scratch[1];
    sb::inversion_guard(tets, g, x, 1e30, f, scratch);
    return f[11];
  };
  const double d0 = 0.1 * h;
  assert_true(push(0, d0) == fa0);  // the step: full at d0, nothing just above
  assert_true(push(0, d0 * 1.0001) == 0);
  for (double r : {0.25, 0.5, 1.0}) {
    assert_true(push(r, d0 * 1.0001) == 0);
    assert_true(std::fabs(push(r, d0 * (1 - 0.5 * r)) - 0.5 * fa0) < 1e-12 * fa0);
    assert_true(std::fabs(push(r, d0 * (1 - 0.25 * r)) - 0.25 * fa0) < 1e-12 * fa0);
    if (r < 1) assert_true(push(r, d0 * (1 - r) * 0.999) == fa0);  // full below the ramp
    // continuous: no jump larger than the slope allows over a small move anywhere in [0, d0]
    double worst = 0;
    for (int j = 1; j <= 1000; ++j)
      worst = std::max(worst, std::fabs(push(r, d0 * (j + 1) / 1000) - push(r, d0 * j / 1000)));
    assert_true(worst <= 1.0001 * fa0 / (1000 * r));
  }
  for (double bad : {-0.1, 1.5, std::nan("")}) {
    sb_world_def def = sb_default_world_def();
    def.guard_ramp = bad;
    sb_world* w = nullptr;
    assert_int_equal(sb_world_create(&def, &w), SB_ERR_INVALID);
    assert_null(w);
    assert_non_null(std::strstr(sb_last_error(), "guard_ramp"));
  }
}

// A free body crushed flat while it spins: the guard pushes hundreds of faces, and with the
// reaction on the face at the point closest to the pushed node (one line of action), the guard
// keeps linear and angular momentum, as the springs do. Symplectic Euler keeps both exactly for
// forces that do, so any drift would be the guard's.
static void test_guard_keeps_angular_momentum(void**) {
  double drift[2] = {0, 0};
  uint64_t hashes[2] = {0, 0};
  for (int guard = 0; guard < 2; ++guard) {
    sb_world_def def = sb_default_world_def();
    def.damping_alpha = 0;
    def.fracture = 0;
    def.inversion_guard = guard;
    def.integrator = SB_INTEGRATOR_SYMPLECTIC_EULER;
    def.dt = 1e-4;
    sb_world* w = sbt::paper_world(def, false);
    std::vector<double> x(726 * 3), v(726 * 3);
    SB_CHECK(sb_world_get_positions(w, x.data(), 726));
    for (int i = 0; i < 726; ++i) {
      x[size_t(3 * i + 2)] *= 0.05;  // crushed to 5 % of its height: below d0 of every tet
      v[size_t(3 * i)] = -20.0 * (x[size_t(3 * i + 1)] - 0.05);
      v[size_t(3 * i + 1)] = 20.0 * (x[size_t(3 * i)] - 0.05);
    }
    SB_CHECK(sb_world_set_state(w, x.data(), v.data(), 726));
    sb_stats a, b;
    SB_CHECK(sb_world_get_stats(w, &a));
    SB_CHECK(sb_world_step(w, 300));
    SB_CHECK(sb_world_get_stats(w, &b));
    const double L = std::sqrt(a.angular_momentum[0] * a.angular_momentum[0] +
                               a.angular_momentum[1] * a.angular_momentum[1] +
                               a.angular_momentum[2] * a.angular_momentum[2]);
    double dL = 0, dP = 0;
    for (int d = 0; d < 3; ++d) {
      dL = std::max(dL, std::fabs(b.angular_momentum[d] - a.angular_momentum[d]));
      dP = std::max(dP, std::fabs(b.momentum[d] - a.momentum[d]));
    }
    drift[guard] = dL / L;
    hashes[guard] = sbt::hash(w);
    std::printf("guard %d: |dL|/|L| = %.2e, |dP| = %.2e kg m/s\n", guard, dL / L, dP);
    assert_true(dP < 1e-12 * a.total_mass);  // m/s scale: rounding only
    sb_world_destroy(w);
  }
  assert_true(hashes[0] != hashes[1]);  // the guard did push
  assert_true(drift[0] < 1e-12);
  assert_true(drift[1] < 1e-12);
}

// The step's scratch arena: aligned takes, a stack given back by scopes, and a refusal (not an
// allocation) past its room; and in a world, the room reserved with the body is enough for every
// stage (a short arena makes the step fail with SB_ERR_INTERNAL), for every integrator, with
// substeps, tools and fracture, refused steps included.
static void test_scratch_arena(void**) {
  sb::ScratchArena a;
  assert_null(a.take<double>(1));  // nothing reserved yet
  a.reserve(1000);
  const size_t room = a.capacity();
  {
    const sb::ScratchScope scope(a);
    double* p = a.take<double>(10);
    int32_t* q = a.take<int32_t>(3);
    assert_non_null(p);
    assert_non_null(q);
    assert_int_equal(reinterpret_cast<uintptr_t>(p) % 64, 0);
    assert_int_equal(reinterpret_cast<uintptr_t>(q) % 64, 0);
    assert_true(reinterpret_cast<unsigned char*>(q) >= reinterpret_cast<unsigned char*>(p + 10));
    assert_null(a.take<double>(1000));  // past the room: refused
  }
  assert_int_equal(a.mark(), 0);
  assert_int_equal(a.capacity(), room);
  for (int m = 0; m < SB_INTEGRATOR_COUNT; ++m) {
    sb_world_def def = sb_default_world_def();
    def.integrator = sb_integrator(m);
    def.substeps = 10;  // 1 ms: inside symplectic Euler's limit
    sb_world* w = sbt::paper_world(def);
    sb_tool_def tool = sb_default_tool_def();
    tool.pose.position[0] = tool.pose.position[1] = 0.05;
    tool.pose.position[2] = 0.07;
    int32_t id;
    SB_CHECK(sb_tool_create(w, &tool, &id));
    for (int k = 0; k < 60; ++k) {
      sb_pose p = tool.pose;
      p.position[2] = 0.07 - 0.0006 * k;
      SB_CHECK(sb_tool_set_pose(w, id, &p));
      // Symplectic Euler may diverge once splits make nodes light: a refused step must give
      // its scratch back too.
      const sb_status st = sb_world_step(w, 1);
      assert_true(st == SB_OK || st == SB_ERR_UNSTABLE);
      if (st != SB_OK) SB_CHECK(sb_tool_place(w, id, &p));
      assert_int_equal(w->scratch.mark(), 0);
    }
    assert_true(w->scratch.high_water() > 0 && w->scratch.high_water() <= w->scratch.capacity());
    std::printf("integrator %d: scratch arena %zu bytes, at most %zu taken at once\n", m,
                w->scratch.capacity(), w->scratch.high_water());
    sb_world_destroy(w);
  }
}

// Memory running out while a second body is added, at each allocation in turn: the add fails
// with SB_ERR_NOMEM, the world is as it was (counts, capacity, state hash) and still steps.
static void test_failed_add_leaves_the_world_as_it_was(void**) {
  for (long fail_at = 0;; ++fail_at) {
    sb_world* w = sbt::paper_world();
    sb_counts c0;
    SB_CHECK(sb_world_get_counts(w, &c0));
    const uint64_t h0 = sbt::hash(w);
    sb_box_def box = sb_default_box_def();
    box.cells[0] = box.cells[1] = box.cells[2] = 3;
    box.origin[0] = 0.2;
    sbt::t_fail_after = fail_at;
    const sb_status st = sb_world_add_box(w, &box);
    sbt::t_fail_after = -1;
    if (st == SB_OK) {
      assert_true(fail_at > 10);  // the add allocates many buffers; every one of them was tried
      sb_world_destroy(w);
      break;
    }
    assert_int_equal(st, SB_ERR_NOMEM);
    sb_counts c1;
    SB_CHECK(sb_world_get_counts(w, &c1));
    assert_memory_equal(&c0, &c1, sizeof c0);
    assert_true(sbt::hash(w) == h0);
    SB_CHECK(sb_world_step(w, 3));  // the arena still fits the capacities the stages use
    sb_world_destroy(w);
  }
}

static void test_paper_block_settles_under_gravity(void**) {
  // The paper's k = 30 N/m cannot carry the block's own weight at 1 cm cells (it collapses);
  // a stiffer block sags a little and comes to rest.
  sb_world_def def = sb_default_world_def();
  def.gravity[2] = -9.81;
  def.fracture = 0;
  def.spring_k = 3000;
  def.dt = 0.001;
  sb_world* w = sbt::paper_world(def);
  SB_CHECK(sb_world_step(w, 3000));
  sb_stats s;
  SB_CHECK(sb_world_get_stats(w, &s));
  std::printf("after 3 s under gravity: kinetic energy %.3e J\n", s.kinetic_energy);
  assert_true(s.kinetic_energy < 1e-6);  // at rest
  std::vector<double> x(726 * 3);
  SB_CHECK(sb_world_get_positions(w, x.data(), 726));
  // The top sags but stays above the bottom, and the anchored bottom did not move.
  const double top = x[3 * 725 + 2];
  std::printf("top corner sags to z = %.5f\n", top);
  assert_true(top < 0.0499 && top > 0.04);
  assert_true(x[2] == 0.0);
  sb_world_destroy(w);
}

static void test_determinism(void**) {
  // Runs 0 and 1 repeat each other; run 2 uses the scalar spring pass instead of AVX2 (when the
  // CPU has it): the bits must not depend on the machine's vector unit.
  uint64_t h[3];
  for (int run = 0; run < 3; ++run) {
    const bool simd = sb::spring_simd(run < 2);
    if (run == 2 && !simd) std::printf("no AVX2 here: the scalar pass ran all three times\n");
    sb_world_def def = sb_default_world_def();
    def.gravity[2] = -9.81;
    sb_world* w = sbt::paper_world(def);
    sbt::press_sphere(w, 250);
    sb_stats s;
    SB_CHECK(sb_world_get_stats(w, &s));
    assert_true(s.splits_total > 0);  // the run exercises fracture too
    h[run] = sbt::hash(w);
    sb_world_destroy(w);
  }
  sb::spring_simd(true);
  assert_true(h[0] == h[1]);
  assert_true(h[0] == h[2]);
}

// The core is built for haptic rates: a step, contact and fracture included, never allocates.
static void test_steps_do_not_allocate(void**) {
  for (int m = 0; m < SB_INTEGRATOR_COUNT; ++m) {
    sb_world_def def = sb_default_world_def();
    def.integrator = sb_integrator(m);
    def.dt = m == SB_INTEGRATOR_SYMPLECTIC_EULER ? 0.001 : 0.01;
    // Split nodes are lighter, and an explicit step's limit shrinks with the mass: substeps.
    def.substeps = m == SB_INTEGRATOR_SYMPLECTIC_EULER ? 10 : 1;
    def.sleep_speed = m == SB_INTEGRATOR_EXPONENTIAL ? 1e-4 : 0;
    def.yield_strain = m == SB_INTEGRATOR_SYMPLECTIC_EULER ? 0 : 0.05;  // plastic flow too
    sb_world* w = sbt::paper_world(def);
    sb_tool_def t = sb_default_tool_def();
    t.pose.position[0] = 0.05, t.pose.position[1] = 0.05, t.pose.position[2] = 0.07;
    int32_t id;
    SB_CHECK(sb_tool_create(w, &t, &id));
    t.shape = SB_TOOL_BOX;  // a thin blade: tet contact through libccd
    t.half_extents[0] = 0.001, t.half_extents[1] = 0.02, t.half_extents[2] = 0.02;
    t.pose.position[0] = 0.02;
    int32_t blade;
    SB_CHECK(sb_tool_create(w, &t, &blade));
    const long before = sbt::allocations();
    for (int k = 0; k < 300; ++k) {
      sb_pose p = t.pose;
      p.position[0] = 0.05;
      p.position[2] = 0.07 - 0.0001 * k * (m == SB_INTEGRATOR_SYMPLECTIC_EULER ? 1.5 : 3);
      SB_CHECK(sb_tool_set_pose(w, id, &p));
      p.position[0] = 0.02;
      SB_CHECK(sb_tool_set_pose(w, blade, &p));
      SB_CHECK(sb_world_step(w, 1));
    }
    const long during = sbt::allocations() - before;
    sb_stats s;
    SB_CHECK(sb_world_get_stats(w, &s));
    std::printf("integrator %d: %lld splits, %ld allocations in 300 steps\n", m,
                (long long)s.splits_total, during);
    assert_true(s.splits_total > 0);
    assert_int_equal(during, 0);
    sb_world_destroy(w);
  }
}

// Every query into caller buffers, the topology ones included, and every call that changes
// state between steps, never allocates, after splits too; nor does a refused call (its message
// goes into a fixed buffer). The calls that may allocate are named so in softbreak.h.
static void test_queries_do_not_allocate(void**) {
  sb_world* w = sbt::paper_world();
  const int32_t id = sbt::press_sphere(w, 150, 0.0003, 0);
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  const int32_t cap = c.capacity_nodes;
  const size_t nc = size_t(cap), nt = size_t(c.tets);
  std::vector<double> x(3 * nc), v(3 * nc), m(nc), rest(3 * nc), rest_len(6 * nt);
  std::vector<uint8_t> anchors(nc), crack(4 * nt);
  std::vector<int32_t> tets(4 * nt), fragments(nt), tri(12 * nt), tri_tets(4 * nt), ends(12 * nt);
  const double n[3] = {0, 0, 1};
  const long before = sbt::allocations();
  int32_t fragment_count = 0, triangles = 0, count = 0, new_node = -1;
  for (int k = 0; k < 3; ++k) {
    SB_CHECK(sb_world_get_counts(w, &c));
    SB_CHECK(sb_world_fragment_count(w, &fragment_count));
    SB_CHECK(sb_world_get_tet_fragments(w, fragments.data(), c.tets));
    SB_CHECK(sb_world_get_surface(w, nullptr, nullptr, nullptr, 0, &triangles));
    SB_CHECK(
        sb_world_get_surface(w, tri.data(), crack.data(), tri_tets.data(), 4 * c.tets, &triangles));
    SB_CHECK(sb_world_get_positions(w, x.data(), cap));
    SB_CHECK(sb_world_get_velocities(w, v.data(), cap));
    SB_CHECK(sb_world_get_masses(w, m.data(), cap));
    SB_CHECK(sb_world_get_rest_positions(w, rest.data(), cap));
    SB_CHECK(sb_world_get_anchors(w, anchors.data(), cap));
    SB_CHECK(sb_world_get_tets(w, tets.data(), c.tets));
    SB_CHECK(sb_world_get_springs(w, ends.data(), rest_len.data(), 6 * c.tets));
    sb_step_events ev;
    sb_stats st;
    sb_world_def def;
    int64_t warned;
    uint64_t h;
    SB_CHECK(sb_world_get_events(w, &ev));
    SB_CHECK(sb_world_warning_count(w, SB_WARN_SPLIT_DEFERRED, &warned));
    SB_CHECK(sb_world_get_stats(w, &st));
    SB_CHECK(sb_world_state_hash(w, &h));
    SB_CHECK(sb_world_get_def(w, &def));
    SB_CHECK(sb_world_set_def(w, &def));
    sb_tool_def td;
    sb_pose pose;
    double f[3], tq[3];
    SB_CHECK(sb_tool_get_def(w, id, &td));
    SB_CHECK(sb_tool_get_pose(w, id, &pose));
    SB_CHECK(sb_tool_get_wrench(w, id, f, tq, &count));
    SB_CHECK(sb_tool_set_pose(w, id, &pose));
    SB_CHECK(sb_tool_place(w, id, &pose));
    SB_CHECK(sb_world_set_state(w, x.data(), v.data(), c.nodes));
    SB_CHECK(sb_world_anchor_node(w, c.nodes - 1, 0));
    const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
    SB_CHECK(sb_world_anchor_region(w, lo, hi, &count));
    const sb_status split = sb_world_split_node(w, 2 * 121 + 5 * 11 + 5, n, &new_node);  // inside
    assert_true(split == SB_OK || split == SB_ERR_INVALID);
    // Refusals, each with a message.
    assert_int_equal(sb_world_get_positions(w, x.data(), 0), SB_ERR_CAPACITY);
    assert_int_equal(sb_world_get_surface(w, tri.data(), nullptr, nullptr, 1, &triangles),
                     SB_ERR_CAPACITY);
    assert_int_equal(sb_world_anchor_node(w, -1, 1), SB_ERR_RANGE);
    assert_int_equal(sb_tool_get_pose(w, 99, &pose), SB_ERR_RANGE);
    assert_int_equal(sb_world_step(w, -1), SB_ERR_RANGE);
  }
  const long during = sbt::allocations() - before;
  std::printf("%d nodes, %d fragments, %d triangles: %ld allocations in the queries\n", c.nodes,
              fragment_count, triangles, during);
  assert_true(c.nodes > 726);  // splits happened: the topology queries see a changed mesh
  assert_int_equal(during, 0);
  sb_world_destroy(w);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_integrators_converge_first_order),
      cmocka_unit_test(test_exponential_exact_without_springs),
      cmocka_unit_test(test_symplectic_past_limit_unstable),
      cmocka_unit_test(test_exponential_past_limit_unstable),
      cmocka_unit_test(test_stable_below_limit_and_implicit_beyond),
      cmocka_unit_test(test_substeps_extend_explicit_limit),
      cmocka_unit_test(test_momentum_conserved),
      cmocka_unit_test(test_inversion_guard_uninverts),
      cmocka_unit_test(test_guard_scales_with_each_tet),
      cmocka_unit_test(test_guard_keeps_angular_momentum),
      cmocka_unit_test(test_guard_ramp_continuous_in_position),
      cmocka_unit_test(test_scratch_arena),
      cmocka_unit_test(test_failed_add_leaves_the_world_as_it_was),
      cmocka_unit_test(test_paper_block_settles_under_gravity),
      cmocka_unit_test(test_determinism),
      cmocka_unit_test(test_steps_do_not_allocate),
      cmocka_unit_test(test_queries_do_not_allocate),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
