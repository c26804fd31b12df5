// Springs from the material: Young's modulus fitted back from a compression test, as a user
// would, on meshes of different resolutions and grading; and the paper's mode unchanged.
//
// The test: the body's bottom face on rollers (held in z, free to slide: the test puts it back
// after every step through sb_world_set_state), a flat box tool wider than the body pressing the
// whole top face down by 1 % strain, relaxed to rest; E = F / (A x strain) with F the tool's
// force. The rollers' lateral slip and the top face's give Poisson's ratio. The same with the
// bottom anchored (as the paper anchors it) reads stiffer: its excess is measured too.
//
// Relaxation: symplectic Euler at 0.9 of its stability bound (Gershgorin on the springs' k and
// the node masses), damping alpha of eq. 2 near critical for the slowest mode, every velocity
// zeroed each 50 steps; held until the force changes by less than 1e-6 relative over 50 steps,
// three times in a row.
#include <string>

#include "fracture/split.hpp"
#include "physics/springs.hpp"
#include "support.hpp"

namespace {

constexpr double kE = 5000;       // Pa: the paper's block is about 6 kPa at its resolution
constexpr double kRho = 1000;     // kg/m^3
constexpr double kStrain = 0.01;  // 1 %

struct Body {
  const char* name;
  const char* file;  // under tests/data; NULL: a box of cells[] cubes of size cell
  int cells[3];
  double cell;
  double area;  // cross-section normal to z (m^2)
};

// The paper's 10 x 10 x 5 cm block at four resolutions (10x10x5 and 40x40x20 are the two whose
// hand-scaled k drifted from 6.26 to 5.60 kPa), the same block graded by Gmsh (0.5 mm at one top
// corner, 1 cm elsewhere), the two blocks graded for the sphere of tests/data/graded (2.5 and
// 1.25 mm under the top centre, 1 cm away from it), an irregular Gmsh cube (8 cm, OpenCASCADE,
// three volumes of the one material) and TetGen's L-shaped prism (quality 1.4, 27 cm^2
// cross-section).
const Body kBodies[] = {
    {"box 4x4x2", nullptr, {4, 4, 2}, 0.025, 0.01},
    {"box 10x10x5", nullptr, {10, 10, 5}, 0.01, 0.01},
    {"box 20x20x10", nullptr, {20, 20, 10}, 0.005, 0.01},
    {"box 40x40x20", nullptr, {40, 40, 20}, 0.0025, 0.01},
    {"graded_block (Gmsh)", "corpus/graded_block_v41.msh", {0, 0, 0}, 0, 0.01},
    {"graded block 2.5 mm", "graded/block_f2p5_v41.msh", {0, 0, 0}, 0, 0.01},
    {"graded block 1.25 mm", "graded/block_f1p25_v41.msh", {0, 0, 0}, 0, 0.01},
    {"inclusions (Gmsh)", "corpus/inclusions_v41.msh", {0, 0, 0}, 0, 0.0064},
    {"l_prism (TetGen)", "corpus/l_prism.node", {0, 0, 0}, 0, 0.0027},
};

sb_world* make(const Body& b, sb_world_def def) {
  sb_world* w = nullptr;
  SB_CHECK(sb_world_create(&def, &w));
  if (!b.file) {
    sb_box_def box = sb_default_box_def();
    for (int a = 0; a < 3; ++a) box.cells[a] = b.cells[a];
    box.cell_size = b.cell;
    SB_CHECK(sb_world_add_box(w, &box));
    return w;
  }
  const std::string path = std::string(SB_TEST_DATA_DIR) + "/" + b.file;
  if (path.compare(path.size() - 5, 5, ".node") == 0) {
    SB_CHECK(
        sb_world_load_tetgen(w, path.c_str(), (path.substr(0, path.size() - 5) + ".ele").c_str()));
  } else {
    SB_CHECK(sb_world_load_gmsh(w, path.c_str()));
  }
  return w;
}

struct Fit {
  double E;   // F / (A strain)
  double nu;  // lateral strain of the rollers' slip over the axial strain
  int64_t steps;
  bool converged;
};

// Largest stable step of symplectic Euler, from Gershgorin's bound on M^-1 K: a node's row of K
// is at most 2 sum k over its springs.
double stable_dt(const sb_world* w) {
  const sb::Topology& t = w->topo;
  std::vector<double> row(size_t(t.node_count), 0.0);
  for (int32_t s = 0; s < t.spring_count; ++s)
    for (int e = 0; e < 2; ++e)
      row[size_t(t.spring_nodes[size_t(2 * s + e)])] += 2 * t.spring_k[size_t(s)];
  double lmax = 0;
  for (int32_t i = 0; i < t.node_count; ++i)
    lmax = std::max(lmax, row[size_t(i)] / w->mass[size_t(i)]);
  return 2.0 / std::sqrt(lmax);
}

Fit compress(const Body& b, bool anchored_bottom) {
  sb_world_def def = sb_default_world_def();
  def.youngs_modulus = kE;
  def.density = kRho;
  def.fracture = 0;
  def.max_nodes = 40000;  // no split here: no room for them (the 40x40x20 box has 35301 nodes)
  def.integrator = SB_INTEGRATOR_SYMPLECTIC_EULER;
  sb_world* w = make(b, def);
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  const int32_t n = c.nodes;
  std::vector<double> rest(size_t(3 * n)), x(size_t(3 * n)), v(size_t(3 * n));
  SB_CHECK(sb_world_get_rest_positions(w, rest.data(), n));
  double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
  for (int32_t i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) {
      lo[d] = std::min(lo[d], rest[size_t(3 * i + d)]);
      hi[d] = std::max(hi[d], rest[size_t(3 * i + d)]);
    }
  const double H = hi[2] - lo[2], tol = 1e-6 * H;
  std::vector<int32_t> bottom;
  for (int32_t i = 0; i < n; ++i)
    if (rest[size_t(3 * i + 2)] < lo[2] + tol) bottom.push_back(i);
  if (anchored_bottom) {
    const double alo[3] = {-1, -1, lo[2] - tol}, ahi[3] = {1, 1, lo[2] + tol};
    SB_CHECK(sb_world_anchor_region(w, alo, ahi, nullptr));
  }
  // Step and damping: alpha of eq. 2 so that the slowest mode (a quarter wave over the height,
  // omega = pi/2 sqrt(E/rho)/H) is near critical: c/m = 2 alpha sqrt(k/m) ~ 2 omega_min.
  const double dt = 0.9 * stable_dt(w);
  double kbar = 0, mbar = 0;
  for (int32_t s = 0; s < w->topo.spring_count; ++s) kbar += w->topo.spring_k[size_t(s)];
  for (int32_t i = 0; i < n; ++i) mbar += w->mass[size_t(i)];
  kbar /= w->topo.spring_count, mbar /= n;
  const double omega_min = 1.5707963 * std::sqrt(kE / kRho) / H;
  def.dt = dt;
  def.damping_alpha = omega_min / std::sqrt(kbar / mbar);
  SB_CHECK(sb_world_set_def(w, &def));

  sb_tool_def plate = sb_default_tool_def();
  plate.shape = SB_TOOL_BOX;
  plate.half_extents[0] = plate.half_extents[1] = 1.0, plate.half_extents[2] = 0.01;
  plate.contact = SB_CONTACT_NODES;
  const double cx = 0.5 * (lo[0] + hi[0]), cy = 0.5 * (lo[1] + hi[1]);
  auto pose_at = [&](double z) {
    sb_pose p;
    p.position[0] = cx, p.position[1] = cy, p.position[2] = z + 0.01;
    p.orientation[0] = 1, p.orientation[1] = p.orientation[2] = p.orientation[3] = 0;
    return p;
  };
  plate.pose = pose_at(hi[2]);
  int32_t tool = -1;
  SB_CHECK(sb_tool_create(w, &plate, &tool));

  int64_t steps = 0;
  auto step = [&](bool reset) {
    SB_CHECK(sb_world_step(w, 1));
    ++steps;
    if (anchored_bottom && !reset) return;
    SB_CHECK(sb_world_get_positions(w, x.data(), n));
    SB_CHECK(sb_world_get_velocities(w, v.data(), n));
    if (!anchored_bottom)
      for (int32_t i : bottom) x[size_t(3 * i + 2)] = lo[2], v[size_t(3 * i + 2)] = 0;
    if (reset) std::fill(v.begin(), v.end(), 0.0);
    SB_CHECK(sb_world_set_state(w, x.data(), v.data(), n));
  };
  const int ramp = 200;
  for (int i = 1; i <= ramp; ++i) {
    const sb_pose p = pose_at(hi[2] - kStrain * H * i / ramp);
    SB_CHECK(sb_tool_set_pose(w, tool, &p));
    step(i % 50 == 0);
  }
  double prev = NAN, F = NAN;
  int quiet = 0;
  bool converged = false;
  for (int held = 0; held < 200000 && !converged; held += 50) {
    for (int i = 0; i < 50; ++i) step(i == 49);
    double f[3];
    SB_CHECK(sb_tool_get_wrench(w, tool, f, nullptr, nullptr));
    F = f[2];
    quiet = std::fabs(F - prev) <= 1e-6 * std::fabs(F) ? quiet + 1 : 0;
    converged = quiet >= 3;
    prev = F;
  }
  // Poisson's ratio from the rollers: the slip of the bottom face's x extremes.
  SB_CHECK(sb_world_get_positions(w, x.data(), n));
  double xlo = 1e9, xhi = -1e9, x0lo = 1e9, x0hi = -1e9;
  for (int32_t i : bottom) {
    xlo = std::min(xlo, x[size_t(3 * i)]), xhi = std::max(xhi, x[size_t(3 * i)]);
    x0lo = std::min(x0lo, rest[size_t(3 * i)]), x0hi = std::max(x0hi, rest[size_t(3 * i)]);
  }
  const double lateral = ((xhi - xlo) - (x0hi - x0lo)) / (x0hi - x0lo);
  sb_world_destroy(w);
  return {F / (b.area * kStrain), lateral / kStrain, steps, converged};
}

void material_fit(void** state) {
  const Body& b = *static_cast<const Body*>(*state);
  const Fit rollers = compress(b, false);
  const Fit anchored = compress(b, true);
  std::printf(
      "  %-22s E in %.0f Pa: rollers E %.1f Pa (%+.2f %%), nu %.3f (%lld steps%s); "
      "bottom anchored E %.1f Pa (%+.2f %%)\n",
      b.name, kE, rollers.E, 100 * (rollers.E / kE - 1), rollers.nu, (long long)rollers.steps,
      rollers.converged ? "" : ", NOT converged", anchored.E, 100 * (anchored.E / kE - 1));
  assert_true(rollers.converged && anchored.converged);
  // Measured (1 % strain): rollers -2.2 % (box 4x4x2) .. +2.8 % (graded block), the boxes
  // -1.3 % (10x10x5) and -0.9 % (40x40x20); the target 5 %.
  assert_true(std::fabs(rollers.E / kE - 1) <= 0.05);
  // The lattice's Poisson ratio is 1/4 (measured 0.215 .. 0.276 from the rollers' slip, which
  // the plate holding the top face lowers on the meshes).
  assert_true(rollers.nu > 0.2 && rollers.nu < 0.3);
  // Anchored, the bottom cannot spread: stiffer, by 1.3 % (inclusions) .. 7.0 % (box 4x4x2);
  // the boxes 10x10x5 and 40x40x20 read 5175 and 5170 Pa.
  assert_true(anchored.E > rollers.E && anchored.E < 1.08 * rollers.E);
}

// The sphere's force on a graded block at 3 mm, against the finest uniform box's. The study of
// bench_indentation ("meshes") exactly: E = 6 kPa, density 1000 kg/m^3, bottom anchored, the
// library's 2 cm sphere at the top centre taken 1, 2, 3 mm deep (200 steps each), each depth
// relaxed as compress() does (symplectic Euler at 0.9 of the Gershgorin bound, damping near
// critical for the slowest mode, velocities zeroed each 50 steps) until the force changes by less
// than 1e-6 relative over 50 steps three times in a row, or, where the rim's nodes chatter, for
// 20000 steps and then the mean over the last 40 windows.
double sphere_force_3mm(const char* file) {
  constexpr double kIndentE = 6000, kR = 0.02, kH = 0.05;
  sb_world_def def = sb_default_world_def();
  def.youngs_modulus = kIndentE;
  def.density = kRho;
  def.fracture = 0;
  def.max_nodes = 40000;
  def.integrator = SB_INTEGRATOR_SYMPLECTIC_EULER;
  const Body b = {file, file, {0, 0, 0}, 0, 0.01};
  sb_world* w = make(b, def);
  const double alo[3] = {-1, -1, -1e-6}, ahi[3] = {1, 1, 1e-6};
  SB_CHECK(sb_world_anchor_region(w, alo, ahi, nullptr));
  const int32_t n = w->topo.node_count;
  double kbar = 0, mbar = 0;
  for (int32_t s = 0; s < w->topo.spring_count; ++s)
    kbar += w->topo.spring_k[size_t(s)] / w->topo.spring_count;
  for (int32_t i = 0; i < n; ++i) mbar += w->mass[size_t(i)] / n;
  def.dt = 0.9 * stable_dt(w);
  def.damping_alpha = 1.5707963 * std::sqrt(kIndentE / kRho) / kH / std::sqrt(kbar / mbar);
  SB_CHECK(sb_world_set_def(w, &def));
  sb_tool_def sphere = sb_default_tool_def();
  sphere.radius = kR;
  sphere.contact = SB_CONTACT_NODES;
  auto pose_at = [&](double z) {
    sb_pose p;
    p.position[0] = 0.05, p.position[1] = 0.05, p.position[2] = z;
    p.orientation[0] = 1, p.orientation[1] = p.orientation[2] = p.orientation[3] = 0;
    return p;
  };
  double cz = kH + kR + 0.001;
  sphere.pose = pose_at(cz);
  int32_t tool = -1;
  SB_CHECK(sb_tool_create(w, &sphere, &tool));
  std::vector<double> v(size_t(3 * n), 0.0);
  auto step = [&](bool reset) {
    SB_CHECK(sb_world_step(w, 1));
    if (reset) SB_CHECK(sb_world_set_state(w, nullptr, v.data(), n));
  };
  double F = NAN;
  for (double d : {0.001, 0.002, 0.003}) {
    const double z0 = cz, z1 = kH + kR - d;
    for (int i = 1; i <= 200; ++i) {
      cz = z0 + (z1 - z0) * i / 200;
      const sb_pose p = pose_at(cz);
      SB_CHECK(sb_tool_set_pose(w, tool, &p));
      step(i % 50 == 0);
    }
    std::vector<double> window;
    double prev = NAN;
    int quiet = 0;
    bool converged = false;
    for (int held = 0; held < 20000 && !converged; held += 50) {
      for (int i = 0; i < 50; ++i) step(i == 49);
      double f[3];
      SB_CHECK(sb_tool_get_wrench(w, tool, f, nullptr, nullptr));
      F = f[2];
      window.push_back(F);
      quiet = std::fabs(F - prev) <= 1e-6 * std::fabs(F) ? quiet + 1 : 0;
      converged = quiet >= 3;
      prev = F;
    }
    if (!converged) {
      const size_t k = std::min(window.size(), size_t(40));
      F = 0;
      for (size_t i = window.size() - k; i < window.size(); ++i) F += window[i] / double(k);
    }
  }
  sb_world_destroy(w);
  return F;
}

void graded_indentation(void**) {
  // bench_indentation ... meshes, 2026-12-16 (tests/bench/results/indentation_meshes.csv)
  constexpr double kReference = 0.20808;    // N at 3 mm on the 80x80x40 box (269001 nodes)
  constexpr double kGradedBench = 0.20807;  // N at 3 mm, this block in the same study
  const double F = sphere_force_3mm("graded/block_f2p5_v41.msh");
  std::printf("  graded block 2.5 mm, sphere 3 mm deep: %.5f N (%+.2f %% against the %s box)\n", F,
              100 * (F / kReference - 1), "80x80x40");
  // the study's number, to its printed digits (the same computation)
  assert_true(std::fabs(F / kGradedBench - 1) <= 5e-5);
  // the target: within 5 % of the finest uniform mesh (measured -0.005 % at 3 mm; over 1..5 mm
  // the largest difference is 2.0 %, at 5 mm), at 1/200 of its cost per step
  assert_true(std::fabs(F / kReference - 1) <= 0.05);
}

// Every spring's k is the sum of the shares of the tets that hold its edge now, recomputed here
// from scratch over all tets.
void check_spring_k(const sb_world* w) {
  const sb::Topology& t = w->topo;
  std::map<std::pair<int32_t, int32_t>, double> k;
  for (int32_t e = 0; e < t.tet_count; ++e)
    for (int j = 0; j < 6; ++j) {
      const int32_t a = t.tet_nodes[size_t(4 * e + sb::kEdgeCorners[j][0])];
      const int32_t b = t.tet_nodes[size_t(4 * e + sb::kEdgeCorners[j][1])];
      k[{std::min(a, b), std::max(a, b)}] += t.tet_edge_k[size_t(6 * e + j)];
    }
  assert_int_equal(int32_t(k.size()), t.spring_count);
  for (int32_t s = 0; s < t.spring_count; ++s) {
    const int32_t a = t.spring_nodes[size_t(2 * s)], b = t.spring_nodes[size_t(2 * s + 1)];
    const double want = k[{std::min(a, b), std::max(a, b)}];
    if (!(std::fabs(t.spring_k[size_t(s)] - want) <= 1e-12 * want))
      fail_msg("spring %d (%d-%d): k %.17g, its tets' shares sum to %.17g", s, a, b,
               t.spring_k[size_t(s)], want);
  }
}

// A split that duplicates springs gives each copy its own tets' share; the body's total
// stiffness budget (sum of k l0^2) is unchanged by splits.
void split_keeps_shares(void**) {
  sb_world_def def = sb_default_world_def();
  def.youngs_modulus = kE;
  def.density = kRho;
  sb_world* w = nullptr;
  SB_CHECK(sb_world_create(&def, &w));
  sb_box_def box = sb_default_box_def();
  box.cells[0] = box.cells[1] = box.cells[2] = 4;
  SB_CHECK(sb_world_add_box(w, &box));
  check_spring_k(w);
  auto budget = [&] {
    double b = 0;
    for (int32_t s = 0; s < w->topo.spring_count; ++s)
      b += w->topo.spring_k[size_t(s)] * w->topo.spring_rest[size_t(s)] *
           w->topo.spring_rest[size_t(s)];
    return b;
  };
  const double before = budget();
  // 6 E V per tet over the whole box (volume 4 cm cube)
  assert_true(std::fabs(before - 6 * kE * 0.04 * 0.04 * 0.04) <= 1e-12 * before);
  const double normals[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0.6, 0.8}};
  int splits = 0;
  for (int32_t p = 0; p < 125; p += 7) {
    for (const auto& n : normals)
      if (sb::split_node(w, p, n) >= 0) ++splits;
  }
  assert_true(splits > 10);
  sbt::check_topology(w);
  check_spring_k(w);
  assert_true(std::fabs(budget() - before) <= 1e-12 * before);
  // and the C API reads them back
  std::vector<double> k(size_t(w->topo.spring_count));
  SB_CHECK(sb_world_get_spring_stiffness(w, k.data(), w->topo.spring_count));
  assert_memory_equal(k.data(), w->topo.spring_k.data(), sizeof(double) * k.size());
  // eq. 2 with the mean k of each node's springs
  for (int32_t i = 0; i < w->topo.node_count; ++i) {
    const double c =
        2 * def.damping_alpha * std::sqrt(sb::node_mean_k(w->topo, i) * w->mass[size_t(i)]);
    assert_true(std::fabs(w->damping[size_t(i)] - c) <= 1e-12 * c);
  }
  sb_world_destroy(w);
}

// The paper's pressed-and-torn scene with springs from a modulus (4.5 kPa: about the paper's k at
// its 1 cm cells): bit-identical with the AVX2 and the scalar spring pass, and after its splits
// every spring still has exactly its tets' shares.
void material_scene_determinism(void**) {
  if (!sb::spring_simd(true)) {  // no AVX2 here: both runs would take the scalar pass
    std::printf("no AVX2 on this CPU: the two passes cannot be compared here\n");
    skip();
  }
  uint64_t h[2];
  int64_t splits = 0;
  for (int run = 0; run < 2; ++run) {
    sb::spring_simd(run == 0);
    sb_world_def def = sb_default_world_def();
    def.youngs_modulus = 4500;
    sb_world* w = sbt::paper_world(def);
    sbt::press_sphere(w, 250);
    sb_stats st;
    SB_CHECK(sb_world_get_stats(w, &st));
    splits = st.splits_total;
    sbt::check_topology(w);
    check_spring_k(w);
    h[run] = sbt::hash(w);
    sb_world_destroy(w);
  }
  sb::spring_simd(true);
  std::printf("  material scene: %lld splits\n", (long long)splits);
  assert_true(splits > 0);
  assert_true(h[0] == h[1]);
}

// The same scene with implicit Euler (its Jacobian takes each spring's k): it steps without a
// refusal, and splits keep the shares. (Symplectic Euler, even in 1 ms substeps, diverges here
// after the first splits in the paper's mode too: README, "Split nodes are lighter".)
void material_scene_implicit(void**) {
  for (sb_integrator method : {SB_INTEGRATOR_IMPLICIT_EULER}) {
    sb_world_def def = sb_default_world_def();
    def.youngs_modulus = 4500;
    def.integrator = method;
    sb_world* w = sbt::paper_world(def);
    sbt::press_sphere(w, 250, 0.0002, 0);
    sb_stats st;
    SB_CHECK(sb_world_get_stats(w, &st));
    std::printf("  %s: %lld splits\n", sb_integrator_name(method), (long long)st.splits_total);
    assert_true(st.splits_total > 0);
    sbt::check_topology(w);
    check_spring_k(w);
    sb_world_destroy(w);
  }
}

// The paper's mode: every spring has def.spring_k until a split duplicates it; then its copies
// share that k in proportion to the tets each holds (k / tets a tet), summing to def.spring_k,
// through splits and sb_world_set_def.
void paper_mode_unchanged(void**) {
  sb_world_def def = sb_default_world_def();
  sb_world* w = sbt::paper_world(def);
  const sb::Topology& t = w->topo;
  for (int32_t s = 0; s < t.spring_count; ++s) assert_true(t.spring_k[size_t(s)] == 30);
  const double normals[2][3] = {{1, 0, 0}, {0, 0.6, 0.8}};
  for (int32_t p = 0; p < 600; p += 13)
    for (const auto& n : normals) sb::split_node(w, p, n);
  assert_true(t.k_shared);
  auto all_k = [&](double k) {
    // The copies of one edge join the same two rest positions (a split node keeps its parent's).
    std::map<std::vector<double>, std::pair<double, int32_t>> edges;  // k and tets summed
    auto key = [&](int32_t s) {
      const int32_t a = t.spring_nodes[size_t(2 * s)], b = t.spring_nodes[size_t(2 * s + 1)];
      std::vector<double> ra(&w->rest[size_t(3 * a)], &w->rest[size_t(3 * a + 3)]);
      std::vector<double> rb(&w->rest[size_t(3 * b)], &w->rest[size_t(3 * b + 3)]);
      if (rb < ra) std::swap(ra, rb);
      ra.insert(ra.end(), rb.begin(), rb.end());
      return ra;
    };
    for (int32_t s = 0; s < t.spring_count; ++s) {
      auto& e = edges[key(s)];
      e.first += t.spring_k[size_t(s)];
      e.second += t.spring_tets[size_t(s)];
    }
    int32_t shared = 0;
    for (int32_t s = 0; s < t.spring_count; ++s) {
      const auto& e = edges[key(s)];
      const double expect = k * t.spring_tets[size_t(s)] / e.second;
      shared += t.spring_k[size_t(s)] != k;
      if (std::fabs(t.spring_k[size_t(s)] - expect) > 1e-12 * k ||
          std::fabs(e.first - k) > 1e-12 * k)
        fail_msg("spring %d: k %.17g, not %.17g (its edge's copies sum to %.17g, not %g)", s,
                 t.spring_k[size_t(s)], expect, e.first, k);
    }
    assert_true(shared > 0);  // the splits did duplicate springs
  };
  all_k(30);
  assert_false(w->topo.material_springs);
  def.spring_k = 40;
  SB_CHECK(sb_world_set_def(w, &def));
  all_k(40);
  SB_CHECK(sb_world_step(w, 5));
  all_k(40);
  sb_world_destroy(w);
}

// Refused with the field named: a negative or non-finite modulus, a Poisson ratio outside
// (-1, 0.5), a material changed once a body exists, shares that would not be finite.
void bad_material(void**) {
  struct Case {
    double E, nu;
    const char* field;
  } cases[] = {{-1, 0.25, "youngs_modulus"},       {NAN, 0.25, "youngs_modulus"},
               {INFINITY, 0.25, "youngs_modulus"}, {kE, 0.5, "poisson_ratio"},
               {kE, -1, "poisson_ratio"},          {kE, NAN, "poisson_ratio"}};
  for (const Case& c : cases) {
    sb_world_def def = sb_default_world_def();
    def.youngs_modulus = c.E, def.poisson_ratio = c.nu;
    sb_world* w = nullptr;
    assert_int_equal(sb_world_create(&def, &w), SB_ERR_INVALID);
    if (!std::strstr(sb_last_error(), c.field))
      fail_msg("%s does not name %s", sb_last_error(), c.field);
  }
  sb_world_def def = sb_default_world_def();
  sb_world* w = sbt::paper_world(def);
  def.youngs_modulus = kE;
  assert_int_equal(sb_world_set_def(w, &def), SB_ERR_INVALID);
  assert_non_null(std::strstr(sb_last_error(), "youngs_modulus"));
  sb_world_destroy(w);
  // 6 E V overflows: the tet is refused, and the world is left empty.
  def.youngs_modulus = 1e308;
  SB_CHECK(sb_world_create(&def, &w));
  const double pos[12] = {0, 0, 0, 10, 0, 0, 0, 10, 0, 0, 0, 10};
  const int32_t tet[4] = {0, 1, 2, 3};
  assert_int_equal(sb_world_add_mesh(w, pos, 4, tet, 1), SB_ERR_INVALID);
  assert_non_null(std::strstr(sb_last_error(), "youngs_modulus"));
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  assert_int_equal(c.nodes, 0);
  sb_world_destroy(w);
}

}  // namespace

int main(void) {
  constexpr size_t n = sizeof kBodies / sizeof kBodies[0];
  static CMUnitTest tests[n + 6];
  for (size_t i = 0; i < n; ++i)
    tests[i] = {kBodies[i].name, material_fit, nullptr, nullptr, const_cast<Body*>(&kBodies[i])};
  tests[n] = cmocka_unit_test(split_keeps_shares);
  tests[n + 1] = cmocka_unit_test(paper_mode_unchanged);
  tests[n + 2] = cmocka_unit_test(bad_material);
  tests[n + 3] = cmocka_unit_test(material_scene_determinism);
  tests[n + 4] = cmocka_unit_test(material_scene_implicit);
  tests[n + 5] = cmocka_unit_test(graded_indentation);
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
