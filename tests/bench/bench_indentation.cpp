// Accuracy of the model against physics: a benchmark, not a test.
//
// One physical block, 10 x 10 x 5 cm, at several resolutions (n x n x n/2 cubes of 10/n cm).
// Eq. 5 puts the same k on every spring, so a lattice of cell a has a Young's modulus E ~ k / a:
// at the paper's constant k = 30 N/m the material doubles in stiffness each time the cells are
// halved. Here k is scaled with the cell, k = 30 N/m x a / 1 cm, to keep the modulus fixed
// ("scaled"); the paper's constant k ("paper") is reported too. A static equilibrium of springs
// does not depend on k and its forces are linear in k (the guard force of eq. 6 is k x edge too),
// so the paper variant's forces are exactly the scaled ones times 1 cm / a; this is checked by
// running it at the coarsest resolution.
//
// Quasi-static loading by dynamic relaxation: symplectic Euler with light damping (alpha = 2/n,
// the slowest mode near critical), a step of half its stability bound (bench_stability) and every
// velocity zeroed each 50 steps. The exponential step is a poor relaxer here (gradient descent:
// ~lambda_max / lambda_min steps), and implicit Euler with large steps settles on a wrong state
// when contact is a projection after the solve (measured: the 10x10x5 block at 2 mm holds the
// sphere with 0.0587 N at dt = 1 s and 0.0489 N at 0.1 s against 0.0454 N at equilibrium).
// Each load level is ramped in, then held until the measured force changes by less than 1e-5
// relative over 50 steps, three times in a row. The support force (spring forces on the
// anchored nodes) is recorded beside the tool's wrench: it is the force that really goes
// through the block, and the two differ where the tool holds nodes sideways (its wrench keeps
// the normal part only).
//   compression  a rigid plate (box tool 20 x 20 cm) on the top of the block with its bottom
//                anchored, strains 0.25 .. 1 %: E_c = slope of sigma = F/A against eps. The
//                library's tools hold the nodes they touch (no sliding), so this is compression
//                between clamps. Also between rollers: top and bottom faces held in z only
//                through sb_world_set_state, free to slide, nothing anchored: true uniaxial
//                stress, E and nu (lateral strain of the x faces).
//   indentation  the 2 cm sphere pressed into the top centre, bottom anchored, depths 0.25 ..
//                5 mm, by the library's tool and by a frictionless sphere the benchmark imposes.
//                Hertz: F = 4/3 E* sqrt(R) d^1.5, E* = E / (1 - nu^2) from the rollers. Fitted:
//                exponent p of F = C d^p over d <= 2 mm (log-log least squares) and E* from C
//                with p fixed at 1.5. Resolution: the coarsest mesh whose force curve stays
//                within 5 % of the finest, at every depth and for d >= 2.5 mm.
// With "material", the springs come from Young's modulus (sb_world_def.youngs_modulus =
// kMaterialE) instead of the hand-scaled k; k in the tables is then the mean spring k.
// With "meshes", a different study (mesh_study below): the sphere's force at depths 1..5 mm on
// uniform boxes and on the graded Gmsh blocks of tests/data/graded, all in material mode, beside
// Hertz and against the finest uniform box, with each mesh's cost per 1 ms step measured in the
// same run: the accuracy-at-rate chart.
//   bench_indentation <results dir> [quick] [material | meshes]
#include <array>
#include <cstring>
#include <functional>

#include "bench_common.hpp"

namespace {

using sbb::check;

constexpr double kL = 0.1, kH = 0.05;  // block 10 x 10 x 5 cm
constexpr double kR = 0.02;            // sphere radius
constexpr double kK0 = 30.0;           // Table 1 k at 1 cm cells
constexpr double kMaterialE = 6000;    // Pa, asked in the material variant
double g_modulus = 0;                  // kMaterialE in the material variant, else 0

struct Block {
  int n;          // cells along x and y; n/2 along z
  double a;       // cell size
  double k;       // spring constant in use
  bool anchored;  // bottom fixed
};

struct Relaxer {
  sb_world* w = nullptr;
  int32_t nodes = 0;
  std::vector<double> rest;
  std::vector<uint8_t> anchors;
  std::vector<int32_t> ends;
  std::vector<double> rest_len;
  std::vector<double> spring_k;  // each spring's k
  double k = 0;
  int64_t steps = 0;
  int64_t unconverged = 0;
  std::string label;  // for messages
  std::vector<double> x_buf, v_buf;
};

Relaxer make_block(const Block& b, double mu, const char* label) {
  // Light damping: alpha ~ sqrt(lambda_min / k) damps the slowest (shear) mode near critical;
  // lambda_min / lambda_max of the layer falls like 1 / nz^2, so alpha ~ 1 / n (tuned once).
  sb_world_def def = sb_default_world_def();
  def.spring_k = b.k;
  def.youngs_modulus = g_modulus;
  def.damping_alpha = 2.0 / b.n;
  def.fracture = 0;
  def.integrator = SB_INTEGRATOR_SYMPLECTIC_EULER;
  const double m = def.node_mass, c = 2 * def.damping_alpha * std::sqrt(b.k * m);
  def.dt = mu > 0 ? 0.5 * sbb::symplectic_bound(mu * b.k, m, c) : 1e-3;
  Relaxer r;
  check(sb_world_create(&def, &r.w), "create");
  sb_box_def box = sb_default_box_def();
  box.cells[0] = box.cells[1] = b.n, box.cells[2] = b.n / 2;
  box.cell_size = b.a;
  check(sb_world_add_box(r.w, &box), "box");
  if (b.anchored) {
    const double lo[3] = {-1, -1, -1e-3 * b.a}, hi[3] = {1, 1, 1e-3 * b.a};
    check(sb_world_anchor_region(r.w, lo, hi, nullptr), "anchor");
  }
  sb_counts c2;
  check(sb_world_get_counts(r.w, &c2), "counts");
  r.nodes = c2.nodes;
  r.rest.resize(size_t(3 * r.nodes));
  r.anchors.resize(size_t(r.nodes));
  r.ends.resize(size_t(2 * c2.springs));
  r.rest_len.resize(size_t(c2.springs));
  check(sb_world_get_rest_positions(r.w, r.rest.data(), r.nodes), "rest");
  check(sb_world_get_anchors(r.w, r.anchors.data(), r.nodes), "anchors");
  check(sb_world_get_springs(r.w, r.ends.data(), r.rest_len.data(), c2.springs), "springs");
  r.k = b.k;
  r.spring_k.resize(size_t(c2.springs));
  check(sb_world_get_spring_stiffness(r.w, r.spring_k.data(), c2.springs), "spring k");
  r.label = std::string(label) + " " + std::to_string(b.n);
  return r;
}

sb_pose at(double x, double y, double z) {
  sb_pose p;
  p.position[0] = x, p.position[1] = y, p.position[2] = z;
  p.orientation[0] = 1, p.orientation[1] = p.orientation[2] = p.orientation[3] = 0;
  return p;
}

// A constraint the benchmark imposes between steps through sb_world_set_state (the library has
// no roller or frictionless contact: its tools hold a node that touches them where it touched,
// see the README): gets the positions and velocities after a step and corrects them.
using Constraint = std::function<void(std::vector<double>& x, std::vector<double>& v)>;

// After each step, the imposed constraint (if any). reset_velocities zeroes every velocity: done
// every 50 steps (a restarted heavy-ball relaxation). Besides helping convergence it removes the
// tangential velocity the library's tools leave on the nodes they hold in place (see the README:
// that velocity grows while the node cannot move and is released as a kick, which diverged a
// lightly damped indentation). A reset on every kinetic-energy peak (Cundall's kinetic damping)
// was tried and diverged: switching on the state can destabilise a stable step.
void apply(Relaxer& r, const Constraint& c, bool reset_velocities) {
  if (!c && !reset_velocities) return;
  std::vector<double>& x = r.x_buf;
  std::vector<double>& v = r.v_buf;
  x.resize(size_t(3 * r.nodes));
  v.resize(size_t(3 * r.nodes));
  if (c) check(sb_world_get_positions(r.w, x.data(), r.nodes), "positions");
  check(sb_world_get_velocities(r.w, v.data(), r.nodes), "velocities");
  if (c) c(x, v);
  if (reset_velocities) std::fill(v.begin(), v.end(), 0.0);
  check(sb_world_set_state(r.w, c ? x.data() : nullptr, v.data(), r.nodes), "set state");
}

// Ramps a load level in over ramp steps (set(s), s = i / ramp, called before each step: it
// poses the tool or moves the constraint), then holds until measure() changes by less than
// 1e-5 relative over 50 steps, three times in a row. Returns measure().
double load(Relaxer& r, const std::function<void(double)>& set, const Constraint& constraint,
            const std::function<double()>& measure, int ramp, int max_hold) {
  for (int i = 1; i <= ramp; ++i) {
    set(double(i) / ramp);
    check(sb_world_step(r.w, 1), r.label.c_str());
    apply(r, constraint, i == ramp);
  }
  r.steps += ramp;
  double prev = NAN, now = NAN;
  int quiet = 0;
  for (int held = 0; held < max_hold; held += 50) {
    for (int i = 0; i < 50; ++i) {
      check(sb_world_step(r.w, 1), r.label.c_str());
      apply(r, constraint, i == 49);
    }
    r.steps += 50;
    now = measure();
    if (std::fabs(now - prev) <= 1e-5 * std::fabs(now) + 1e-12) {
      if (++quiet >= 3) return now;
    } else {
      quiet = 0;
    }
    prev = now;
  }
  ++r.unconverged;
  return now;
}

// Net spring force (eq. 5) on a set of nodes: what must hold them where they are.
std::array<double, 3> spring_force_on(Relaxer& r, const std::vector<uint8_t>& in_set) {
  std::vector<double> x(size_t(3 * r.nodes));
  check(sb_world_get_positions(r.w, x.data(), r.nodes), "positions");
  std::array<double, 3> f = {0, 0, 0};
  for (size_t s = 0; s < r.rest_len.size(); ++s) {
    const int32_t a = r.ends[2 * s], b = r.ends[2 * s + 1];
    if (in_set[size_t(a)] == in_set[size_t(b)]) continue;
    double d[3], l = 0;
    for (int e = 0; e < 3; ++e)
      d[e] = x[size_t(3 * a + e)] - x[size_t(3 * b + e)], l += d[e] * d[e];
    l = std::sqrt(l);
    const double sc = -r.spring_k[s] * (l - r.rest_len[s]) / l;  // force on a
    const double sign = in_set[size_t(a)] ? 1.0 : -1.0;
    for (int e = 0; e < 3; ++e) f[size_t(e)] += sign * sc * d[e];
  }
  return f;
}

// Least squares slope through the origin.
double slope0(const std::vector<double>& x, const std::vector<double>& y) {
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < x.size(); ++i) sxy += x[i] * y[i], sxx += x[i] * x[i];
  return sxy / sxx;
}

// log-log least squares: y = C x^p; returns p, sets C.
double power_fit(const std::vector<double>& x, const std::vector<double>& y, double* C) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = double(x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    const double lx = std::log(x[i]), ly = std::log(y[i]);
    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
  }
  const double p = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  *C = std::exp((sy - p * sx) / n);
  return p;
}

// ---------------------------------------------------------------------------------------------
// The mesh study ("meshes"): accuracy at rate. Every body is the paper's 10 x 10 x 5 cm block in
// material mode (E = kMaterialE, density 1000 kg/m^3), bottom anchored, pressed at the top centre
// by the library's 2 cm sphere (node contact, sliding) to depths 1..5 mm. Relaxation as
// in tests/physics/test_material.cpp, so that the test's committed reference is this study's
// number: symplectic Euler at 0.9 of its Gershgorin bound, alpha of eq. 2 near critical for the
// slowest mode (a quarter wave over the height), every velocity zeroed each 50 steps, held until
// the force changes by less than 1e-6 relative over 50 steps, three times in a row. Hertz:
// F = 4/3 E* sqrt(R) d^1.5 with E* = E / (1 - nu^2), nu = 1/4 (the edge lattice's), for a
// half-space; the block is 5 cm thick, only 2.5 to 5 contact radii at these depths, so the
// anchored bottom stiffens it above Hertz more as d grows. The cost: the same mesh in the
// haptic configuration (exponential step of 1 ms, fracture on, sphere held 3 mm deep), CPU
// microseconds per step, median of repeats, with the plain spring loop timed in the same run.

constexpr double kDensity = 1000;
constexpr double kNu = 0.25;

struct MeshBody {
  std::string name;
  std::string file;  // under tests/data; empty: a box of n x n x n/2 cells
  int n;
  bool uniform;
};

sb_world* make_mesh(const MeshBody& b, sb_world_def def) {
  def.youngs_modulus = kMaterialE;
  def.density = kDensity;
  def.max_nodes = 400000;  // the 80x80x40 box has 269001 nodes; 0 would reserve 4 x tets
  sb_world* w = nullptr;
  check(sb_world_create(&def, &w), "create");
  if (b.file.empty()) {
    sb_box_def box = sb_default_box_def();
    box.cells[0] = box.cells[1] = b.n, box.cells[2] = b.n / 2;
    box.cell_size = kL / b.n;
    check(sb_world_add_box(w, &box), "box");
  } else {
    const std::string path = std::string(SB_SOURCE_DIR) + "/tests/data/" + b.file;
    check(sb_world_load_gmsh(w, path.c_str()), path.c_str());
  }
  const double lo[3] = {-1, -1, -1e-6}, hi[3] = {1, 1, 1e-6};
  check(sb_world_anchor_region(w, lo, hi, nullptr), "anchor");
  return w;
}

struct MeshResult {
  MeshBody body;
  sb_counts counts{};
  double min_edge = 0;
  std::vector<double> F, support;
  std::vector<double> spread;  // (max - min) / mean of the force over the averaged windows
  std::vector<int32_t> contacts;
  int64_t steps = 0;
  bool converged = true;
  double us_per_step = 0, us_per_step_fracture = 0, baseline_ns = 0;
  int64_t splits = 0;
  bool stable = true;
  double relax_cpu = 0;
};

// Quasi-static indentation (see above) at each depth, in order. Where the nodes at the rim of
// the contact keep entering and leaving it, the force never settles to 1e-6: after
// kMaxHold steps held it is the mean over the last kAverage windows of 50 steps (the spread is
// reported: 2 % on the 1.25 mm graded block at 4 and 5 mm, the only loads that chatter).
constexpr int kMaxHold = 20000, kAverage = 40;
void mesh_indent(MeshResult& r, const std::vector<double>& depths) {
  sb_world_def def = sb_default_world_def();
  def.fracture = 0;
  def.integrator = SB_INTEGRATOR_SYMPLECTIC_EULER;
  sb_world* w = make_mesh(r.body, def);
  check(sb_world_get_counts(w, &r.counts), "counts");
  const int32_t n = r.counts.nodes, ns = r.counts.springs;
  std::vector<int32_t> ends(static_cast<size_t>(2 * ns));
  std::vector<double> rest_len(static_cast<size_t>(ns)), k(static_cast<size_t>(ns)),
      m(static_cast<size_t>(n));
  std::vector<uint8_t> anchored(static_cast<size_t>(n));
  check(sb_world_get_springs(w, ends.data(), rest_len.data(), ns), "springs");
  check(sb_world_get_spring_stiffness(w, k.data(), ns), "k");
  check(sb_world_get_masses(w, m.data(), n), "masses");
  check(sb_world_get_anchors(w, anchored.data(), n), "anchors");
  // Gershgorin: a node's row of M^-1 K is at most 2 sum k over its springs / m.
  std::vector<double> row(static_cast<size_t>(n), 0.0);
  for (int32_t s = 0; s < ns; ++s)
    for (int e = 0; e < 2; ++e) row[size_t(ends[size_t(2 * s + e)])] += 2 * k[size_t(s)];
  double lmax = 0, kbar = 0, mbar = 0;
  for (int32_t i = 0; i < n; ++i) lmax = std::max(lmax, row[size_t(i)] / m[size_t(i)]);
  for (double x : k) kbar += x / ns;
  for (double x : m) mbar += x / n;
  r.min_edge = *std::min_element(rest_len.begin(), rest_len.end());
  const double omega_min = 1.5707963 * std::sqrt(kMaterialE / kDensity) / kH;
  def.dt = 0.9 * 2.0 / std::sqrt(lmax);
  def.damping_alpha = omega_min / std::sqrt(kbar / mbar);
  def.youngs_modulus = kMaterialE, def.density = kDensity, def.max_nodes = 400000;
  check(sb_world_set_def(w, &def), "def");
  sb_tool_def sphere = sb_default_tool_def();
  sphere.radius = kR;
  sphere.contact = SB_CONTACT_NODES;
  double cz = kH + kR + 0.001;
  sphere.pose = at(kL / 2, kL / 2, cz);
  int32_t tool = -1;
  check(sb_tool_create(w, &sphere, &tool), "sphere");
  std::vector<double> x(size_t(3 * n)), v(size_t(3 * n));
  auto step = [&](bool reset) {
    check(sb_world_step(w, 1), r.body.name.c_str());
    ++r.steps;
    if (!reset) return;
    std::fill(v.begin(), v.end(), 0.0);
    check(sb_world_set_state(w, nullptr, v.data(), n), "reset");
  };
  auto force = [&](int32_t* contacts) {
    double f[3];
    check(sb_tool_get_wrench(w, tool, f, nullptr, contacts), "wrench");
    return f[2];
  };
  const double t0 = sbb::thread_cpu_seconds();
  for (double d : depths) {
    const double z0 = cz, z1 = kH + kR - d;
    const int ramp = 200;
    for (int i = 1; i <= ramp; ++i) {
      cz = z0 + (z1 - z0) * i / ramp;
      const sb_pose p = at(kL / 2, kL / 2, cz);
      check(sb_tool_set_pose(w, tool, &p), "pose");
      step(i % 50 == 0);
    }
    double prev = NAN, F = NAN;
    int quiet = 0;
    bool converged = false;
    std::vector<double> window;  // the force after each 50 steps held
    for (int held = 0; held < kMaxHold && !converged; held += 50) {
      for (int i = 0; i < 50; ++i) step(i == 49);
      F = force(nullptr);
      window.push_back(F);
      quiet = std::fabs(F - prev) <= 1e-6 * std::fabs(F) ? quiet + 1 : 0;
      converged = quiet >= 3;
      prev = F;
    }
    double spread = 0;
    if (!converged) {  // contact chatter: the mean of the last kAverage windows, and their spread
      const size_t k = std::min(window.size(), size_t(kAverage));
      double lo = 1e300, hi = -1e300, sum = 0;
      for (size_t i = window.size() - k; i < window.size(); ++i)
        sum += window[i], lo = std::min(lo, window[i]), hi = std::max(hi, window[i]);
      F = sum / double(k), spread = (hi - lo) / std::fabs(F);
    }
    r.spread.push_back(spread);
    r.converged = r.converged && converged;
    int32_t contacts = 0;
    force(&contacts);
    r.F.push_back(F);
    r.contacts.push_back(contacts);
    // the spring forces on the anchored nodes: what goes through the block
    check(sb_world_get_positions(w, x.data(), n), "positions");
    double support = 0;
    for (int32_t s = 0; s < ns; ++s) {
      const int32_t a = ends[size_t(2 * s)], b = ends[size_t(2 * s + 1)];
      if (anchored[size_t(a)] == anchored[size_t(b)]) continue;
      double dd[3], l = 0;
      for (int e = 0; e < 3; ++e)
        dd[e] = x[size_t(3 * a + e)] - x[size_t(3 * b + e)], l += dd[e] * dd[e];
      l = std::sqrt(l);
      const double sc = -k[size_t(s)] * (l - rest_len[size_t(s)]) / l;  // force on a, along z
      support += (anchored[size_t(a)] ? 1.0 : -1.0) * sc * dd[2];
    }
    r.support.push_back(-support);
    std::printf("  %-22s d = %.1f mm: F %.5f N (%d nodes touched, %lld steps%s)\n",
                r.body.name.c_str(), 1e3 * d, r.F.back(), contacts, (long long)r.steps,
                converged ? ""
                          : (", chattering: mean of the last windows, spread " +
                             std::to_string(100 * spread) + " %")
                                .c_str());
    std::fflush(stdout);
  }
  r.relax_cpu = sbb::thread_cpu_seconds() - t0;
  sb_world_destroy(w);
}

// The haptic configuration's cost: exponential step of 1 ms (the tick), the sphere pressed 3 mm
// in over 100 steps and held; CPU time per step over `steps` steps, median of `repeats`. Without
// fracture (the elastic step whose force the study measures) and with it (the scene as a haptic
// server runs it: the splits it makes are counted and their cost is in the time).
void mesh_cost(MeshResult& r, int repeats, int steps) {
  for (int fracture = 0; fracture < 2; ++fracture) {
    sb_world_def def = sb_default_world_def();
    def.dt = 0.001;
    def.fracture = fracture;
    sb_world* w = make_mesh(r.body, def);
    sb_tool_def sphere = sb_default_tool_def();
    sphere.radius = kR;
    sphere.pose = at(kL / 2, kL / 2, kH + kR + 0.001);
    int32_t tool = -1;
    check(sb_tool_create(w, &sphere, &tool), "sphere");
    for (int i = 1; i <= 100; ++i) {
      const sb_pose p = at(kL / 2, kL / 2, kH + kR + 0.001 - 0.004 * i / 100.0);
      check(sb_tool_set_pose(w, tool, &p), "pose");
      if (sb_world_step(w, 1) != SB_OK) r.stable = false;
    }
    std::vector<double> t;
    for (int rep = 0; rep < repeats; ++rep) {
      const double a = sbb::thread_cpu_seconds();
      for (int i = 0; i < steps; ++i)
        if (sb_world_step(w, 1) != SB_OK) r.stable = false;
      t.push_back((sbb::thread_cpu_seconds() - a) / steps);
    }
    if (fracture) {
      r.us_per_step_fracture = 1e6 * sbb::median(t);
      sb_stats st;
      check(sb_world_get_stats(w, &st), "stats");
      r.splits = st.splits_total;
    } else {
      r.us_per_step = 1e6 * sbb::median(t);
      r.baseline_ns = sbb::baseline_ns_per_spring(w);
    }
    sb_world_destroy(w);
  }
}

int mesh_study(const std::string& dir, bool quick) {
  std::vector<MeshBody> bodies = {
      {"box 10x10x5", "", 10, true},
      {"box 20x20x10", "", 20, true},
      {"box 40x40x20", "", 40, true},
      {"graded 2.5 mm", "graded/block_f2p5_v41.msh", 0, false},
      {"graded 1.25 mm", "graded/block_f1p25_v41.msh", 0, false},
  };
  if (!quick) bodies.insert(bodies.begin() + 3, {"box 80x80x40", "", 80, true});
  const std::vector<double> depths = {0.001, 0.002, 0.003, 0.004, 0.005};
  const double Estar = kMaterialE / (1 - kNu * kNu);
  std::vector<MeshResult> res;
  for (const MeshBody& b : bodies) {
    MeshResult r;
    r.body = b;
    mesh_indent(r, depths);
    mesh_cost(r, quick ? 3 : 7, r.counts.nodes > 100000 ? 20 : 100);
    std::printf(
        "%-22s %6d nodes %7d springs %7d tets, shortest edge %.2f mm: %.1f us/step "
        "(plain loop %.2f ns/spring); with fracture %.1f us/step, %lld splits%s; relaxed in "
        "%.1f s CPU\n",
        b.name.c_str(), r.counts.nodes, r.counts.springs, r.counts.tets, 1e3 * r.min_edge,
        r.us_per_step, r.baseline_ns, r.us_per_step_fracture, (long long)r.splits,
        r.stable ? "" : ", UNSTABLE", r.relax_cpu);
    std::fflush(stdout);
    res.push_back(r);
  }
  // The reference: the finest uniform box of this run.
  const MeshResult* ref = nullptr;
  for (const MeshResult& r : res)
    if (r.body.uniform && (!ref || r.body.n > ref->body.n)) ref = &r;
  FILE* cur = sbb::open_csv(dir + "/indentation_meshes.csv");
  std::fprintf(cur,
               "mesh,uniform,nodes,depth_m,force_N,support_force_N,hertz_force_N,"
               "rel_error_vs_hertz,reference_force_N,rel_error_vs_reference,contacts,"
               "chatter_spread\n");
  FILE* sum = sbb::open_csv(dir + "/indentation_meshes_summary.csv");
  std::fprintf(sum,
               "mesh,uniform,nodes,springs,tets,shortest_edge_m,us_per_step,"
               "baseline_ns_per_spring,cost_over_reference,inside_1ms_tick,"
               "max_rel_error_vs_reference_1_5mm,rel_error_vs_reference_3mm,"
               "max_rel_error_vs_hertz_1_5mm,reference,us_per_step_fracture,splits_in_fracture_run,"
               "stable,converged\n");
  for (const MeshResult& r : res) {
    double worst = 0, worst_h = 0;
    for (size_t i = 0; i < depths.size(); ++i) {
      const double hertz = 4.0 / 3.0 * Estar * std::sqrt(kR) * std::pow(depths[i], 1.5);
      const double e = r.F[i] / ref->F[i] - 1, eh = r.F[i] / hertz - 1;
      worst = std::max(worst, std::fabs(e)), worst_h = std::max(worst_h, std::fabs(eh));
      std::fprintf(cur, "%s,%d,%d,%.4f,%.6e,%.6e,%.6e,%.5f,%.6e,%.5f,%d,%.5f\n",
                   r.body.name.c_str(), int(r.body.uniform), r.counts.nodes, depths[i], r.F[i],
                   r.support[i], hertz, eh, ref->F[i], e, r.contacts[i], r.spread[i]);
    }
    const double e3 = r.F[2] / ref->F[2] - 1, ratio = r.us_per_step / ref->us_per_step;
    std::fprintf(sum, "%s,%d,%d,%d,%d,%.6g,%.2f,%.4f,%.4f,%d,%.5f,%.5f,%.5f,%s,%.2f,%lld,%d,%d\n",
                 r.body.name.c_str(), int(r.body.uniform), r.counts.nodes, r.counts.springs,
                 r.counts.tets, r.min_edge, r.us_per_step, r.baseline_ns, ratio,
                 int(r.us_per_step < 1000), worst, e3, worst_h, ref->body.name.c_str(),
                 r.us_per_step_fracture, (long long)r.splits, int(r.stable), int(r.converged));
    std::printf(
        "%-22s force vs %s: largest |error| over 1..5 mm %.1f %%, at 3 mm %+.1f %%; vs Hertz "
        "%.1f %%; cost %.3f x the reference's (%s a 1 ms tick)\n",
        r.body.name.c_str(), ref->body.name.c_str(), 100 * worst, 100 * e3, 100 * worst_h, ratio,
        r.us_per_step < 1000 ? "inside" : "outside");
  }
  std::printf("Hertz: E* = %.1f Pa (E %.0f Pa, nu %.2f), R = %.0f mm; F(1..5 mm) =", Estar,
              kMaterialE, kNu, 1e3 * kR);
  for (double d : depths)
    std::printf(" %.5f", 4.0 / 3.0 * Estar * std::sqrt(kR) * std::pow(d, 1.5));
  std::printf(" N\n");
  std::fclose(cur);
  std::fclose(sum);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : ".";
  bool quick = false, meshes = false;
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "quick") == 0) quick = true;
    if (std::strcmp(argv[i], "material") == 0) g_modulus = kMaterialE;
    if (std::strcmp(argv[i], "meshes") == 0) meshes = true;
  }
  if (meshes) return mesh_study(dir, quick);
  const std::vector<int> resolutions =
      quick ? std::vector<int>{10, 20} : std::vector<int>{10, 20, 30, 40};
  const std::vector<double> strains = {0.0025, 0.005, 0.0075, 0.01};
  const std::vector<double> depths = {0.00025, 0.0005, 0.00075, 0.001, 0.0015,
                                      0.002,   0.0025, 0.003,   0.004, 0.005};
  constexpr double kFitDepth = 0.002;

  FILE* comp = sbb::open_csv(dir + "/indentation_compression.csv");
  std::fprintf(comp,
               "resolution,cell_m,k_N_per_m,test,strain,force_N,stress_Pa,lateral_strain,"
               "support_force_N,steps\n");
  FILE* ind = sbb::open_csv(dir + "/indentation_curves.csv");
  std::fprintf(ind,
               "resolution,cell_m,k_N_per_m,contact,depth_m,force_N,support_force_N,"
               "hertz_force_N,rel_error_vs_hertz,contacts\n");
  FILE* sum = sbb::open_csv(dir + "/indentation_summary.csv");
  std::fprintf(sum,
               "resolution,cell_m,k_scaled_N_per_m,contact,E_plate_fixed_bottom_Pa,"
               "E_rollers_Pa,nu,E_star_Pa,fitted_exponent,fitted_E_star_Pa,"
               "fitted_over_predicted,max_rel_error_vs_hertz_d_le_2mm,"
               "E_rollers_paper_constant_k_Pa,max_rel_dev_vs_finest,"
               "max_rel_dev_vs_finest_d_ge_2.5mm,unconverged_loads,cpu_s\n");

  struct Curve {
    std::vector<double> F;
    double p = 0, Estar_fit = 0, max_err = 0;
  };
  struct Row {
    int n;
    double a, k, E_plate, E, nu, Estar, cpu;
    int64_t unconverged;
    Curve tool, frictionless;
  };
  std::vector<Row> rows;
  double paper_check_ratio = NAN;
  for (int n : resolutions) {
    const double t0 = sbb::thread_cpu_seconds();
    Row row{};
    row.n = n;
    row.a = kL / n;
    row.k = kK0 * row.a / 0.01;
    double mu;  // lambda_max / k of the anchored block: sets the relaxation step
    {
      Relaxer probe = make_block({n, row.a, row.k, true}, 0, "probe");
      if (g_modulus > 0) {  // k: the mean of the springs' own
        double sum = 0;
        for (double k : probe.spring_k) sum += k;
        row.k = sum / double(probe.spring_k.size());
        mu = 1.05 * sbb::stiffness_lambda_max(probe.w, sbb::kWorldK, 400) / row.k;
      } else {
        mu = 1.05 * sbb::stiffness_lambda_max(probe.w, 1.0, 400);  // from below: keep a margin
      }
      sb_world_destroy(probe.w);
    }
    const Block fixed{n, row.a, row.k, true}, floating{n, row.a, row.k, false};
    const int ramp = 2 * n, hold = 400000;
    const double top_z = kH + 0.01;  // centre of a 1 cm thick plate resting on the top

    // --- compression by a plate (library box tool) on the top, bottom anchored ---
    {
      Relaxer r = make_block(fixed, mu, "plate");
      sb_tool_def plate = sb_default_tool_def();
      plate.shape = SB_TOOL_BOX;
      plate.half_extents[0] = plate.half_extents[1] = 0.1, plate.half_extents[2] = 0.01;
      plate.pose = at(kL / 2, kL / 2, top_z);
      plate.contact = SB_CONTACT_NODES;
      int32_t tool;
      check(sb_tool_create(r.w, &plate, &tool), "plate");
      std::vector<double> eps, sig;
      double z = top_z;
      for (double e : strains) {
        const double z0 = z, z1 = top_z - e * kH;
        auto set = [&](double s) {
          const sb_pose p = at(kL / 2, kL / 2, z0 + (z1 - z0) * s);
          check(sb_tool_set_pose(r.w, tool, &p), "pose");
        };
        auto measure = [&] {
          double f[3];
          check(sb_tool_get_wrench(r.w, tool, f, nullptr, nullptr), "wrench");
          return f[2];
        };
        const double F = load(r, set, nullptr, measure, ramp, hold);
        z = z1;
        const double support = -spring_force_on(r, r.anchors)[2];
        eps.push_back(e);
        sig.push_back(F / (kL * kL));
        std::fprintf(comp, "%d,%.6g,%.6g,plate_fixed_bottom,%.5f,%.6e,%.6e,,%.6e,%lld\n", n, row.a,
                     row.k, e, F, F / (kL * kL), support, (long long)r.steps);
      }
      row.E_plate = slope0(eps, sig);
      row.unconverged += r.unconverged;
      sb_world_destroy(r.w);
    }
    // --- compression between rollers: top and bottom faces held in z only (imposed through
    // sb_world_set_state), free to slide: uniaxial stress, E and nu ---
    {
      Relaxer r = make_block(floating, mu, "rollers");
      std::vector<uint8_t> top(size_t(r.nodes), 0), bottom(size_t(r.nodes), 0);
      std::vector<int32_t> left, right;
      for (int32_t i = 0; i < r.nodes; ++i) {
        const double* p = &r.rest[size_t(3 * i)];
        top[size_t(i)] = std::fabs(p[2] - kH) < 1e-9;
        bottom[size_t(i)] = std::fabs(p[2]) < 1e-9;
        if (std::fabs(p[0]) < 1e-9) left.push_back(i);
        if (std::fabs(p[0] - kL) < 1e-9) right.push_back(i);
      }
      double zt = kH;
      auto roller = [&](std::vector<double>& x, std::vector<double>& v) {
        for (int32_t i = 0; i < r.nodes; ++i) {
          if (!top[size_t(i)] && !bottom[size_t(i)]) continue;
          x[size_t(3 * i + 2)] = top[size_t(i)] ? zt : 0.0;
          v[size_t(3 * i + 2)] = 0;
        }
      };
      std::vector<double> eps, sig, lat;
      for (double e : strains) {
        const double z0 = zt, z1 = kH * (1 - e);
        auto set = [&](double s) { zt = z0 + (z1 - z0) * s; };
        auto measure = [&] { return spring_force_on(r, top)[2]; };
        const double F = load(r, set, roller, measure, ramp, hold);
        const double Fb = -spring_force_on(r, bottom)[2];
        std::vector<double> x(size_t(3 * r.nodes));
        check(sb_world_get_positions(r.w, x.data(), r.nodes), "positions");
        double xl = 0, xr = 0;
        for (int32_t i : left) xl += x[size_t(3 * i)] / double(left.size());
        for (int32_t i : right) xr += x[size_t(3 * i)] / double(right.size());
        const double lateral = (xr - xl - kL) / kL;
        eps.push_back(e);
        sig.push_back(F / (kL * kL));
        lat.push_back(lateral);
        std::fprintf(comp, "%d,%.6g,%.6g,rollers,%.5f,%.6e,%.6e,%.6e,%.6e,%lld\n", n, row.a, row.k,
                     e, F, F / (kL * kL), lateral, Fb, (long long)r.steps);
      }
      row.E = slope0(eps, sig);
      row.nu = slope0(eps, lat);  // lateral expansion per axial shortening
      row.unconverged += r.unconverged;
      sb_world_destroy(r.w);
    }
    row.Estar = row.E / (1 - row.nu * row.nu);
    std::fflush(comp);

    // --- indentation by the 2 cm sphere: the library's tool, and a frictionless sphere imposed
    // through sb_world_set_state (nodes inside are moved radially to its surface) ---
    auto indent = [&](const Block& b, bool library_tool, const std::vector<double>& ds,
                      Curve* curve, bool write) {
      Relaxer r = make_block(b, mu, library_tool ? "sphere tool" : "frictionless sphere");
      double cz = kH + kR + 0.001;  // sphere centre
      int32_t tool = -1;
      if (library_tool) {
        sb_tool_def sphere = sb_default_tool_def();
        sphere.radius = kR;
        sphere.contact = SB_CONTACT_NODES;
        sphere.pose = at(kL / 2, kL / 2, cz);
        check(sb_tool_create(r.w, &sphere, &tool), "sphere");
      }
      const double cx = kL / 2, cy = kL / 2;
      auto frictionless = [&](std::vector<double>& x, std::vector<double>& v) {
        for (int32_t i = 0; i < r.nodes; ++i) {
          if (r.anchors[size_t(i)]) continue;
          double* p = &x[size_t(3 * i)];
          const double d[3] = {p[0] - cx, p[1] - cy, p[2] - cz};
          const double l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
          if (!(l < kR) || l == 0) continue;
          const double nrm[3] = {d[0] / l, d[1] / l, d[2] / l};
          double* q = &v[size_t(3 * i)];
          const double vn = q[0] * nrm[0] + q[1] * nrm[1] + q[2] * nrm[2];
          for (int e = 0; e < 3; ++e) {
            p[e] = (e == 0 ? cx : e == 1 ? cy : cz) + kR * nrm[e];
            if (vn < 0) q[e] -= vn * nrm[e];
          }
        }
      };
      std::vector<double> fd, ff;
      for (double d : ds) {
        const double z0 = cz, z1 = kH + kR - d;
        auto set = [&](double s) {
          cz = z0 + (z1 - z0) * s;
          if (tool >= 0) {
            const sb_pose p = at(cx, cy, cz);
            check(sb_tool_set_pose(r.w, tool, &p), "pose");
          }
        };
        auto support = [&] { return -spring_force_on(r, r.anchors)[2]; };
        auto wrench = [&] {
          double f[3];
          check(sb_tool_get_wrench(r.w, tool, f, nullptr, nullptr), "wrench");
          return f[2];
        };
        const double F = library_tool ? load(r, set, nullptr, wrench, ramp, hold)
                                      : load(r, set, frictionless, support, ramp, hold);
        const double S = support();
        int32_t contacts = 0;
        if (library_tool) {
          check(sb_tool_get_wrench(r.w, tool, nullptr, nullptr, &contacts), "wrench");
        } else {
          std::vector<double> x(size_t(3 * r.nodes));
          check(sb_world_get_positions(r.w, x.data(), r.nodes), "positions");
          for (int32_t i = 0; i < r.nodes; ++i) {
            const double* p = &x[size_t(3 * i)];
            const double l = std::sqrt((p[0] - cx) * (p[0] - cx) + (p[1] - cy) * (p[1] - cy) +
                                       (p[2] - cz) * (p[2] - cz));
            contacts += l < kR * (1 + 1e-9);
          }
        }
        const double hertz = 4.0 / 3.0 * row.Estar * std::sqrt(kR) * std::pow(d, 1.5);
        if (write) {
          std::fprintf(ind, "%d,%.6g,%.6g,%s,%.6g,%.6e,%.6e,%.6e,%.5f,%d\n", b.n, b.a, b.k,
                       library_tool ? "tool" : "frictionless", d, F, S, hertz, F / hertz - 1,
                       contacts);
          std::fflush(ind);
        }
        curve->F.push_back(F);
        if (d <= kFitDepth + 1e-12) {
          fd.push_back(d);
          ff.push_back(F);
          curve->max_err = std::max(curve->max_err, std::fabs(F / hertz - 1));
        }
      }
      if (fd.size() >= 2) {
        double C;
        curve->p = power_fit(fd, ff, &C);
        std::vector<double> d15;  // exponent fixed at 1.5: F against d^1.5 through the origin
        for (double d : fd) d15.push_back(std::pow(d, 1.5));
        curve->Estar_fit = slope0(d15, ff) * 3.0 / (4.0 * std::sqrt(kR));
      }
      const int64_t unconverged = r.unconverged;
      sb_world_destroy(r.w);
      return unconverged;
    };
    row.unconverged += indent(fixed, true, depths, &row.tool, true);
    row.unconverged += indent(fixed, false, depths, &row.frictionless, true);
    // The paper's constant k at the coarsest resolution: forces must scale by 30 / k exactly.
    if (n == resolutions.front() && g_modulus == 0) {
      Block paper = fixed;
      paper.k = kK0;
      Curve c;
      indent(paper, true, {0.001, 0.002}, &c, false);
      paper_check_ratio = (c.F[1] / row.tool.F[5]) / (kK0 / row.k);
    }
    row.cpu = sbb::thread_cpu_seconds() - t0;
    std::printf(
        "%dx%dx%d (a = %.2f mm, k = %.3g N/m): E plate+fixed bottom %.1f Pa, E rollers "
        "%.1f Pa, nu %.3f, E* %.1f Pa\n",
        n, n, n / 2, 1e3 * row.a, row.k, row.E_plate, row.E, row.nu, row.Estar);
    for (const Curve* c : {&row.tool, &row.frictionless})
      std::printf(
          "    %-12s exponent %.3f, fitted E* %.1f Pa (%.3f x predicted), max |F/F_Hertz - "
          "1| (d <= 2 mm) %.3f\n",
          c == &row.tool ? "tool" : "frictionless", c->p, c->Estar_fit, c->Estar_fit / row.Estar,
          c->max_err);
    std::printf("    %lld unconverged loads, %.1f s CPU\n", (long long)row.unconverged, row.cpu);
    std::fflush(stdout);
    rows.push_back(row);
  }
  // Resolution: the coarsest mesh whose force curve stays within 5 % of the finest's (library
  // tool; every depth).
  // Also over the deeper half of the curve only (d >= 2.5 mm, contact radius sqrt(R d) >= 7 mm):
  // below it the force is carried by one to a few dozen nodes and depends on where the grid
  // nodes fall under the sphere more than on the material.
  const Row& finest = rows.back();
  int answer = finest.n, answer_deep = finest.n;
  for (const Row& r : rows) {
    for (const Curve* c : {&r.tool, &r.frictionless}) {
      const Curve& fc = c == &r.tool ? finest.tool : finest.frictionless;
      double dev = 0, dev_deep = 0;
      for (size_t i = 0; i < depths.size(); ++i) {
        const double e = std::fabs(c->F[i] / fc.F[i] - 1);
        dev = std::max(dev, e);
        if (depths[i] >= 0.0025 - 1e-12) dev_deep = std::max(dev_deep, e);
      }
      std::fprintf(
          sum, "%d,%.6g,%.6g,%s,%.6e,%.6e,%.5f,%.6e,%.5f,%.6e,%.5f,%.5f,%.6e,%.5f,%.5f,%lld,%.1f\n",
          r.n, r.a, r.k, c == &r.tool ? "tool" : "frictionless", r.E_plate, r.E, r.nu, r.Estar,
          c->p, c->Estar_fit, c->Estar_fit / r.Estar, c->max_err, r.E * kK0 / r.k, dev, dev_deep,
          (long long)r.unconverged, r.cpu);
      if (c == &r.tool && dev <= 0.05 && r.n < answer) answer = r.n;
      if (c == &r.tool && dev_deep <= 0.05 && r.n < answer_deep) answer_deep = r.n;
      std::printf(
          "%dx%dx%d %-12s: largest deviation from the %dx%dx%d force curve %.1f %% (all "
          "depths), %.1f %% (d >= 2.5 mm)\n",
          r.n, r.n, r.n / 2, c == &r.tool ? "tool" : "frictionless", finest.n, finest.n,
          finest.n / 2, 100 * dev, 100 * dev_deep);
    }
  }
  std::printf(
      "resolution: the coarsest mesh whose tool force curve stays within 5 %% of the "
      "finest (%dx%dx%d) is %dx%dx%d%s at every depth, %dx%dx%d for d >= 2.5 mm\n",
      finest.n, finest.n, finest.n / 2, answer, answer, answer / 2,
      answer == finest.n ? " (none coarser is)" : "", answer_deep, answer_deep, answer_deep / 2);
  std::printf("paper constant k check at %dx%dx%d: F(k = 30) / F(scaled k) / (30 / k) = %.6f\n",
              rows.front().n, rows.front().n, rows.front().n / 2, paper_check_ratio);
  std::fclose(comp);
  std::fclose(ind);
  std::fclose(sum);
  FILE* meta = sbb::open_csv(dir + "/indentation_meta.csv");
  std::fprintf(meta,
               "finest,coarsest_within_5pct,coarsest_within_5pct_d_ge_2.5mm,"
               "paper_k_force_ratio_check,sphere_radius_m,fit_max_depth_m\n");
  std::fprintf(meta, "%d,%d,%d,%.6f,%g,%g\n", finest.n, answer, answer_deep, paper_check_ratio, kR,
               kFitDepth);
  std::fclose(meta);
  return 0;
}
