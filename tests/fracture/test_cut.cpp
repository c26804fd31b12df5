// Cuts inside tets (fracture/cut.hpp, the virtual node algorithm): a scripted planar cut, its
// conservation of mass and momentum, forces at the instant of the cut, the cut surface on the
// plane, stepping after a cut, refusals that leave the world as it was.
#include "counting_alloc.hpp"  // so that a test can assert a cut made no allocation
#include "fracture/cut.hpp"
#include "fracture/split.hpp"
#include "physics/integrators.hpp"
#include "physics/springs.hpp"
#include "support.hpp"

namespace {

const double kCell = 0.01;  // the paper block's cell (10 cm / 10)

struct Snapshot {
  int32_t nodes;
  std::vector<double> mass;
};
Snapshot snapshot(const sb_world* w) {
  return {w->topo.node_count,
          std::vector<double>(w->mass.begin(), w->mass.begin() + w->topo.node_count)};
}

// Every node the last cut copied and its virtual copies sum to the node's old mass exactly
// (added in the order share_exactly makes exact: the node, then its copies last to first).
void check_mass_shared_exactly(const sb_world* w, const Snapshot& before) {
  const int32_t added = w->topo.node_count - before.nodes;
  std::vector<std::vector<int32_t>> copies(size_t(before.nodes));
  for (int32_t j = 0; j < added; ++j)
    copies[size_t(w->cut_work.twin_of[size_t(j)])].push_back(before.nodes + j);
  for (int32_t i = 0; i < before.nodes; ++i) {
    double sum = w->mass[size_t(i)];
    for (auto it = copies[size_t(i)].rbegin(); it != copies[size_t(i)].rend(); ++it)
      sum += w->mass[size_t(*it)];
    if (sum != before.mass[size_t(i)])
      fail_msg("node %d: mass %.17g became %.17g with its %zu copies", i, before.mass[size_t(i)],
               sum, copies[size_t(i)].size());
    for (int32_t q : copies[size_t(i)])
      if (!(w->mass[size_t(q)] > 0)) fail_msg("virtual node %d has mass %g", q, w->mass[size_t(q)]);
  }
}

sb_world* free_paper_block(sb_world_def def = sb_default_world_def()) {
  def.gravity[2] = 0;
  return sbt::paper_world(def, false);
}

int32_t fragments(const sb_world* w) {
  int32_t n = 0;
  SB_CHECK(sb_world_fragment_count(w, &n));
  return n;
}

// Everything a cut writes that later steps read, hashed: the state hash (nodes, topology,
// incidence lists, copies' material) and what it leaves out, the tets' shares of k, every
// spring's k and original rest length, the nodes' damping and integrator coefficients, the
// awake list's order, the versions the step's lists follow, and the cut's own links between a
// material point's nodes (which later cuts search).
uint64_t cut_result_hash(const sb_world* w) {
  uint64_t h = sbt::hash(w);
  auto mix = [&](const void* data, size_t bytes) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;  // FNV-1a 64
  };
  const sb::Topology& t = w->topo;
  const size_t n = size_t(t.node_count), tets = size_t(t.tet_count), s = size_t(t.spring_count);
  mix(t.tet_edge_k.data(), sizeof(double) * 6 * tets);
  mix(t.tet_k.data(), sizeof(double) * tets);
  mix(t.tet_fraction.data(), sizeof(double) * tets);
  mix(t.tet_phi.data(), sizeof(double) * 4 * tets);
  mix(t.spring_k.data(), sizeof(double) * s);
  mix(t.spring_rest0.data(), sizeof(double) * s);
  mix(w->damping.data(), sizeof(double) * n);
  mix(w->coef.data(), sizeof(double) * size_t(sb::kCoefPerNode) * n);
  mix(w->fixed.data(), n);
  mix(&w->awake_count, sizeof w->awake_count);
  mix(w->awake.data(), sizeof(int32_t) * size_t(w->awake_count));
  mix(w->cut_work.origin.data(), sizeof(int32_t) * n);
  mix(w->cut_work.twin_next.data(), sizeof(int32_t) * n);
  // (the topology version's count of changes only: its upper half numbers the world within the
  // process, which would make the hash depend on the tests run before)
  const uint64_t versions[3] = {w->topology_version & 0xffffffffu, w->awake_version,
                                uint64_t(w->events.tets_cut)};
  mix(versions, sizeof versions);
  mix(&t.cut_copies, sizeof t.cut_copies);
  mix(&t.k_shared, sizeof t.k_shared);
  return h;
}

// The tets holding spring a-b cut by the plane through its middle perpendicular to it (what
// fracture_cuts does for a strand no split can separate); returns cut_by_plane's result.
int32_t local_cut(sb_world* w, int32_t a, int32_t b) {
  int32_t tets[sb::kCutMaxStar];
  const int32_t count =
      std::min(sb::edge_tets(w->topo, a, b, tets, sb::kCutMaxStar), sb::kCutMaxStar);
  return sb::cut_across_spring(w, a, b, tets, count);
}

}  // namespace

// The material fraction of a linear level set in a tet: known values, symmetry, and a Monte
// Carlo estimate for random level sets of every sign pattern.
static void test_positive_fraction(void**) {
  const double corner[4] = {1, -1, -1, -1};
  assert_true(std::fabs(sb::tet_positive_fraction(corner) - 0.125) < 1e-15);
  const double half[4] = {1, 1, -1, -1};
  assert_true(std::fabs(sb::tet_positive_fraction(half) - 0.5) < 1e-15);
  sbt::Rng rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    double phi[4], neg[4];
    for (int c = 0; c < 4; ++c) phi[c] = rng.range(-1, 1), neg[c] = -phi[c];
    const double f = sb::tet_positive_fraction(phi);
    if (std::fabs(f + sb::tet_positive_fraction(neg) - 1) > 1e-12)
      fail_msg("trial %d: fractions of the two sides sum to %.17g", trial,
               f + sb::tet_positive_fraction(neg));
    if (trial % 20 != 0) continue;
    int inside = 0;
    const int samples = 200000;
    for (int k = 0; k < samples; ++k) {
      // uniform in the tet: sorted uniforms give barycentric coordinates
      double u[3] = {rng.uniform(), rng.uniform(), rng.uniform()};
      std::sort(u, u + 3);
      const double b[4] = {u[0], u[1] - u[0], u[2] - u[1], 1 - u[2]};
      inside += b[0] * phi[0] + b[1] * phi[1] + b[2] * phi[2] + b[3] * phi[3] >= 0;
    }
    const double mc = double(inside) / samples;
    if (std::fabs(mc - f) > 0.005)
      fail_msg("trial %d: fraction %.5f, Monte Carlo %.5f", trial, f, mc);
  }
}

// A plane through the paper block, off the lattice's planes: two fragments whose cut faces lie
// on the plane, mass shared exactly, momentum kept, a valid topology, and no allocation.
static void test_cut_plane_through_block(void**) {
  for (int material = 0; material < 2; ++material) {
    sb_world_def def = sb_default_world_def();
    if (material) def.youngs_modulus = 4500;
    sb_world* w = free_paper_block(def);
    // give the body a velocity field so that momentum is not trivially zero
    std::vector<double> x(size_t(3 * w->topo.node_count)), v(x.size());
    SB_CHECK(sb_world_get_positions(w, x.data(), w->topo.node_count));
    for (int32_t i = 0; i < w->topo.node_count; ++i)
      for (int d = 0; d < 3; ++d) v[size_t(3 * i + d)] = 0.01 * (d + 1) + 0.1 * x[size_t(3 * i)];
    SB_CHECK(sb_world_set_state(w, x.data(), v.data(), w->topo.node_count));
    sb_stats s0;
    SB_CHECK(sb_world_get_stats(w, &s0));
    const Snapshot before = snapshot(w);
    assert_int_equal(fragments(w), 1);

    const double point[3] = {0.0437, 0.05, 0.02}, normal[3] = {1, 0.3, 0.1};
    int32_t cut = 0;
    const long a0 = sbt::allocations();
    SB_CHECK(sb_world_cut_plane(w, point, normal, &cut));
    assert_int_equal(sbt::allocations(), a0);
    std::printf("material %d: %d tets cut, %d virtual nodes\n", material, cut,
                w->topo.node_count - before.nodes);
    assert_true(cut > 100);
    assert_int_equal(fragments(w), 2);
    sbt::check_topology(w);
    check_mass_shared_exactly(w, before);
    sb_stats s1;
    SB_CHECK(sb_world_get_stats(w, &s1));
    assert_true(std::fabs(s1.total_mass - s0.total_mass) <= 4e-16 * s0.total_mass);
    for (int d = 0; d < 3; ++d) assert_true(std::fabs(s1.momentum[d] - s0.momentum[d]) <= 1e-14);
    sb_counts c;
    SB_CHECK(sb_world_get_counts(w, &c));
    // every cut tet with material on both sides became two copies; the rest kept theirs whole
    assert_true(c.cut_tets > 0 && c.cut_tets % 2 == 0 && c.cut_tets <= 2 * cut);
    assert_int_equal(c.capacity_tets, 2 * 2500);

    // The cut faces lie on the plane (within 1 % of a cell; they are on it to rounding), each
    // fragment's nodes where it has material are on its side, and the cut surface closes the
    // fragments' surfaces where copies are cut.
    int32_t tris = 0;
    SB_CHECK(sb_world_get_cut_surface(w, nullptr, nullptr, nullptr, 0, &tris));
    std::vector<double> pos(size_t(9 * tris));
    std::vector<uint8_t> crack(static_cast<size_t>(tris));
    std::vector<int32_t> tets(static_cast<size_t>(tris));
    SB_CHECK(sb_world_get_cut_surface(w, pos.data(), crack.data(), tets.data(), tris, &tris));
    const double nl = std::sqrt(1 + 0.09 + 0.01);
    double worst = 0, cut_area = 0;
    int32_t cut_faces = 0;
    for (int32_t i = 0; i < tris; ++i) {
      if (!crack[size_t(i)]) continue;
      const double* p = &pos[size_t(9 * i)];
      bool on_plane = true;
      for (int k = 0; k < 3; ++k) {
        double dist = 0;
        for (int d = 0; d < 3; ++d) dist += (p[3 * k + d] - point[d]) * normal[d] / nl;
        worst = std::max(worst, std::fabs(dist));
        on_plane = on_plane && std::fabs(dist) < 0.01 * kCell;
      }
      if (!on_plane) continue;  // a crack face clipped to material (none here: the block is whole)
      ++cut_faces;
      double u[3], v[3];
      for (int d = 0; d < 3; ++d) u[d] = p[3 + d] - p[d], v[d] = p[6 + d] - p[d];
      const double cx = u[1] * v[2] - u[2] * v[1], cy = u[2] * v[0] - u[0] * v[2],
                   cz = u[0] * v[1] - u[1] * v[0];
      cut_area += 0.5 * std::sqrt(cx * cx + cy * cy + cz * cz);
    }
    std::printf("  %d cut faces, farthest corner from the plane %.3g m, area %.5f m^2\n", cut_faces,
                worst, cut_area);
    assert_true(cut_faces > 0);
    assert_true(worst < 0.01 * kCell);
    // Each fragment has a cut face over the whole section: the plane's section through the 10 x
    // 10 x 5 cm block (|n| tilted, so a little more than 10 x 5 cm), once a fragment.
    const double section = 0.10 * 0.05 * nl / 1.0;  // the plane meets x = const sections tilted
    assert_true(cut_area > 2 * 0.9 * 0.10 * 0.05 && cut_area < 2 * 1.1 * section);
    sb_world_destroy(w);
  }
}

// At the instant of a cut, every node and its virtual copies together feel the force the node
// felt, and every other node what it felt: the copies' shares of k sum to the tet's.
static void test_cut_keeps_forces(void**) {
  for (int material = 0; material < 2; ++material) {
    sb_world_def def = sb_default_world_def();
    def.fracture = 0;
    if (material) def.youngs_modulus = 4500;
    sb_world* w = sbt::paper_world(def);
    sbt::press_sphere(w, 60);
    const sb::Topology& t = w->topo;
    const int32_t n = t.node_count;
    std::vector<double> before(size_t(3 * n));
    for (int32_t i = 0; i < n; ++i) sb::node_spring_force(t, w->pos(), i, &before[size_t(3 * i)]);
    const double e0 = sb::elastic_energy(t, w->pos());
    const double point[3] = {0.05, 0.0512, 0.03}, normal[3] = {0.2, 1, 0.4};
    int32_t cut = 0;
    SB_CHECK(sb_world_cut_plane(w, point, normal, &cut));
    assert_true(cut > 50);
    std::vector<double> after(size_t(3 * n), 0.0);
    for (int32_t i = 0; i < t.node_count; ++i) {
      double f[3];
      sb::node_spring_force(t, w->pos(), i, f);
      const int32_t owner = i < n ? i : w->cut_work.twin_of[size_t(i - n)];
      for (int d = 0; d < 3; ++d) after[size_t(3 * owner + d)] += f[d];
    }
    double worst = 0, scale = 0;
    for (size_t k = 0; k < before.size(); ++k) {
      worst = std::max(worst, std::fabs(after[k] - before[k]));
      scale = std::max(scale, std::fabs(before[k]));
    }
    const double e1 = sb::elastic_energy(t, w->pos());
    std::printf(
        "material %d: %d tets cut, largest force change %.3g N of %.3g, energy %.6g -> "
        "%.6g J\n",
        material, cut, worst, scale, e0, e1);
    assert_true(worst <= 1e-9 * scale);
    assert_true(std::fabs(e1 - e0) <= 1e-9 * e0);
    sbt::check_topology(w);
    // Splits after the cut move each tet's own share of k (a copy's is its fraction of its
    // tet's, not the spring's mean), so they too change no force.
    int32_t checked = 0;
    double split_worst = 0;
    for (int32_t p = 3; p < t.node_count; p += 37) {
      const int32_t m = t.node_count;
      std::vector<double> f0(size_t(3 * m));
      for (int32_t i = 0; i < m; ++i) sb::node_spring_force(t, w->pos(), i, &f0[size_t(3 * i)]);
      const double nrm[3] = {0.3, 1, 0.2};
      const int32_t q = sb::split_node(w, p, nrm);
      if (q < 0) continue;
      ++checked;
      for (int32_t i = 0; i < m; ++i) {
        double f[3], fq[3];
        sb::node_spring_force(t, w->pos(), i, f);
        if (i == p) {
          sb::node_spring_force(t, w->pos(), q, fq);
          for (int d = 0; d < 3; ++d) f[d] += fq[d];
        }
        for (int d = 0; d < 3; ++d)
          split_worst = std::max(split_worst, std::fabs(f[d] - f0[size_t(3 * i + d)]));
      }
    }
    std::printf("  then %d splits: largest force change %.3g N\n", checked, split_worst);
    assert_true(checked > 10);
    assert_true(split_worst <= 1e-9 * scale);
    sbt::check_topology(w);
    sb_world_destroy(w);
  }
}

// After a cut, the two halves of a free block pulled apart separate cleanly and stably: no
// spring joins them, the gap opens at the speed given, and nothing goes non-finite.
static void test_cut_halves_separate(void**) {
  sb_world_def def = sb_default_world_def();
  def.damping_alpha = 0;  // (eq. 2 damps absolute velocity: the halves would stop)
  def.integrator = SB_INTEGRATOR_IMPLICIT_EULER;  // (the explicit ones need damping at this dt,
                                                  // cut or not)
  sb_world* w = free_paper_block(def);
  const double point[3] = {0.0537, 0.05, 0.02}, normal[3] = {1, 0, 0};
  SB_CHECK(sb_world_cut_plane(w, point, normal, nullptr));
  const int32_t n = w->topo.node_count;
  std::vector<int32_t> frag(size_t(w->topo.tet_count));
  SB_CHECK(sb_world_get_tet_fragments(w, frag.data(), int32_t(frag.size())));
  std::vector<int32_t> node_frag(size_t(n), -1);
  for (int32_t t = 0; t < w->topo.tet_count; ++t)
    for (int c = 0; c < 4; ++c)
      node_frag[size_t(w->topo.tet_nodes[size_t(4 * t + c)])] = frag[size_t(t)];
  for (int32_t s = 0; s < w->topo.spring_count; ++s)
    assert_int_equal(node_frag[size_t(w->topo.spring_nodes[size_t(2 * s)])],
                     node_frag[size_t(w->topo.spring_nodes[size_t(2 * s + 1)])]);
  std::vector<double> x(size_t(3 * n)), v(x.size(), 0.0);
  SB_CHECK(sb_world_get_positions(w, x.data(), n));
  // fragment of the low-x half
  const int32_t low = node_frag[0];
  for (int32_t i = 0; i < n; ++i) v[size_t(3 * i)] = node_frag[size_t(i)] == low ? -0.05 : 0.05;
  SB_CHECK(sb_world_set_state(w, x.data(), v.data(), n));
  SB_CHECK(sb_world_step(w, 400));  // 4 s at the paper's dt of 10 ms
  SB_CHECK(sb_world_get_positions(w, x.data(), n));
  SB_CHECK(sb_world_get_velocities(w, v.data(), n));
  double low_max = -1e9, high_min = 1e9;
  for (int32_t i = 0; i < n; ++i) {
    assert_true(std::isfinite(x[size_t(3 * i)]) && std::isfinite(v[size_t(3 * i)]));
    if (node_frag[size_t(i)] == low)
      low_max = std::max(low_max, x[size_t(3 * i)]);
    else
      high_min = std::min(high_min, x[size_t(3 * i)]);
  }
  std::printf("gap after 4 s: %.4f m (0.4 m expected less the virtual nodes' cell)\n",
              high_min - low_max);
  assert_true(high_min - low_max > 0.3);
  int64_t unstable = 0;
  SB_CHECK(sb_world_warning_count(w, SB_WARN_UNSTABLE, &unstable));
  assert_int_equal(unstable, 0);
  sb_world_destroy(w);
}

// A cut plane passing within a hair of nodes makes no copy smaller than kCutMinFraction, and a
// second cut across the first leaves a valid topology with mass shared exactly.
static void test_cut_near_nodes_and_twice(void**) {
  sb_world* w = free_paper_block();
  const double point[3] = {0.03 + 1e-9, 0.05, 0.02}, normal[3] = {1, 0, 0};
  int32_t cut = 0;
  SB_CHECK(sb_world_cut_plane(w, point, normal, &cut));
  for (int32_t t = 0; t < w->topo.tet_count; ++t)
    assert_true(w->topo.tet_fraction[size_t(t)] >= sb::kCutMinFraction);
  std::printf("plane 1e-9 m from a lattice plane: %d tets cut, %d fragments\n", cut, fragments(w));
  assert_int_equal(fragments(w), 2);
  const Snapshot before = snapshot(w);
  const double point2[3] = {0.05, 0.0333, 0.02}, normal2[3] = {0.1, 1, 0};
  SB_CHECK(sb_world_cut_plane(w, point2, normal2, &cut));
  std::printf("second cut across the first: %d tets cut, %d fragments\n", cut, fragments(w));
  // The second cut moves mass among a point's nodes, the first cut's virtual ones included:
  // each point (a node and all its copies) keeps its mass (to rounding where a copy that had
  // mass receives more).
  std::vector<double> point_before(size_t(before.nodes), 0.0),
      point_after(size_t(before.nodes), 0.0);
  for (int32_t i = 0; i < before.nodes; ++i)
    point_before[size_t(w->cut_work.origin[size_t(i)])] += before.mass[size_t(i)];
  for (int32_t i = 0; i < w->topo.node_count; ++i)
    point_after[size_t(w->cut_work.origin[size_t(i)])] += w->mass[size_t(i)];
  for (int32_t i = 0; i < before.nodes; ++i)
    if (std::fabs(point_after[size_t(i)] - point_before[size_t(i)]) >
        1e-15 * point_before[size_t(i)])
      fail_msg("point %d: mass %.17g became %.17g", i, point_before[size_t(i)],
               point_after[size_t(i)]);
  sbt::check_topology(w);
  assert_true(fragments(w) >= 3);
  sb_world_destroy(w);
}

// The paper press on a block cut across its middle beforehand: the explicit integrator at the
// paper's dt stays stable with copies as small as kCutMinFraction, and the tool's force is
// finite and pushes up.
static void test_press_after_cut(void**) {
  sb_world* w = sbt::paper_world();
  const double point[3] = {0.0501, 0.05, 0.02}, normal[3] = {1, 0.05, 0};
  SB_CHECK(sb_world_cut_plane(w, point, normal, nullptr));
  const int32_t tool = sbt::press_sphere(w, 150);
  double f[3], torque[3];
  SB_CHECK(sb_tool_get_wrench(w, tool, f, torque, nullptr));
  std::printf("force after 150 steps pressing the cut block: %.3f %.3f %.3f N\n", f[0], f[1], f[2]);
  assert_true(std::isfinite(f[0] + f[1] + f[2]) && f[2] > 0.1);
  int64_t unstable = 0;
  SB_CHECK(sb_world_warning_count(w, SB_WARN_UNSTABLE, &unstable));
  assert_int_equal(unstable, 0);
  sbt::check_topology(w);
  sb_world_destroy(w);
}

// Fracture with fracture_cuts: a spring no node split can separate (a strand one tet thick) is
// cut inside its tets instead of warned about; the paper press then raises no unsplittable
// warning, keeps mass and a valid topology, and stays stable. Without it the warnings come.
static void test_fracture_cuts_strands(void**) {
  for (int cuts = 0; cuts < 2; ++cuts) {
    sb_world_def def = sb_default_world_def();
    def.fracture_cuts = cuts;
    sb_world* w = sbt::paper_world(def);
    const double m0 = sbt::total_mass(w);
    int64_t tets_cut = 0;
    sbt::press_sphere_each(w, 300, [&] {
      sb_step_events e;
      SB_CHECK(sb_world_get_events(w, &e));
      tets_cut += e.tets_cut;
    });
    int64_t unsplittable = 0, unstable = 0;
    SB_CHECK(sb_world_warning_count(w, SB_WARN_UNSPLITTABLE, &unsplittable));
    SB_CHECK(sb_world_warning_count(w, SB_WARN_UNSTABLE, &unstable));
    std::printf(
        "fracture_cuts %d: %lld unsplittable warnings, %lld tets cut, %lld splits, %d "
        "fragments\n",
        cuts, (long long)unsplittable, (long long)tets_cut, (long long)w->splits_total,
        fragments(w));
    if (cuts) {
      assert_int_equal(unsplittable, 0);
      assert_true(tets_cut > 0);
    } else {
      assert_true(unsplittable > 100);
      assert_int_equal(tets_cut, 0);
    }
    assert_int_equal(unstable, 0);
    assert_true(std::fabs(sbt::total_mass(w) - m0) <= 4e-16 * m0);
    sbt::check_topology(w);
    sb_world_destroy(w);
  }
}

namespace {
// A blade (edge along y, plane normal along x) lowered through the anchored paper block at
// x = 0.0437, down to depth `bottom` for its edge, 0.5 mm a step; returns the world.
sb_world* blade_through_block(double bottom, int32_t* out_nodes_made) {
  sb_world* w = sbt::paper_world();
  const int32_t n0 = w->topo.node_count;
  sb_tool_def t = sb_default_tool_def();
  t.shape = SB_TOOL_BLADE;
  t.half_extents[0] = 0.07, t.half_extents[1] = 0.00025, t.half_extents[2] = 0.03;
  const double s = std::sqrt(0.5);  // local x -> world y: a quarter turn about z
  t.pose.orientation[0] = s, t.pose.orientation[1] = 0, t.pose.orientation[2] = 0,
  t.pose.orientation[3] = s;
  t.pose.position[0] = 0.0437, t.pose.position[1] = 0.05, t.pose.position[2] = 0.09;
  int32_t id = -1;
  SB_CHECK(sb_tool_create(w, &t, &id));
  sb_tool_def back;
  SB_CHECK(sb_tool_get_def(w, id, &back));
  assert_int_equal(back.shape, SB_TOOL_BLADE);
  for (double z = 0.09; z - 0.03 > bottom;) {
    z -= 0.0005;
    sb_pose p = t.pose;
    p.position[2] = z;
    SB_CHECK(sb_tool_set_pose(w, id, &p));
    SB_CHECK(sb_world_step(w, 1));
  }
  SB_CHECK(sb_world_step(w, 20));  // let it settle with the blade in the cut
  *out_nodes_made = w->topo.node_count - n0;
  return w;
}
}  // namespace

// A blade lowered through the block cuts it in two, finer than the mesh: the cut faces lie on
// the blade's plane, mass is kept, and the tets it cut in turn share their virtual nodes (about
// as many as one scripted cut by the same plane makes). Lowered half way, it leaves the block
// one piece: the material below its edge is whole.
static void test_blade_cuts_block(void**) {
  int32_t made = 0;
  sb_world* w = blade_through_block(-0.002, &made);
  const double m0 = 0.01 * 726;
  sb_stats st;
  SB_CHECK(sb_world_get_stats(w, &st));
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  int32_t tris = 0;
  SB_CHECK(sb_world_get_cut_surface(w, nullptr, nullptr, nullptr, 0, &tris));
  std::vector<double> pos(size_t(9 * tris));
  std::vector<uint8_t> crack(static_cast<size_t>(tris));
  SB_CHECK(sb_world_get_cut_surface(w, pos.data(), crack.data(), nullptr, tris, &tris));
  double worst = 0;
  int32_t cut_faces = 0;
  for (int32_t i = 0; i < tris; ++i) {
    if (!crack[size_t(i)]) continue;
    ++cut_faces;
    for (int k = 0; k < 3; ++k)
      worst = std::max(worst, std::fabs(pos[size_t(9 * i + 3 * k)] - 0.0437));
  }
  // The same plane cut by script, for the count of virtual nodes.
  sb_world* ref = sbt::paper_world();
  const int32_t r0 = ref->topo.node_count;
  const double point[3] = {0.0437, 0.05, 0.02}, normal[3] = {1, 0, 0};
  int32_t scripted = 0;
  SB_CHECK(sb_world_cut_plane(ref, point, normal, &scripted));
  const int32_t ref_made = ref->topo.node_count - r0;
  std::printf(
      "blade through: %d fragments, %d tets cut (scripted %d), %d new nodes (scripted "
      "%d), %d cut faces, farthest %.2g m from the plane, mass %.17g\n",
      fragments(w), c.cut_tets / 2, scripted, made, ref_made, cut_faces, worst, st.total_mass);
  assert_int_equal(fragments(w), 2);
  assert_true(c.cut_tets > 0);
  assert_true(cut_faces > 0 && worst < 0.1 * kCell);
  assert_true(std::fabs(st.total_mass - m0) <= 4e-16 * m0);
  assert_true(made <= ref_made + ref_made / 4);
  sbt::check_topology(w);
  sb_world_destroy(ref);
  sb_world_destroy(w);

  w = blade_through_block(0.025, &made);
  std::printf("blade half way: %d fragments, %d new nodes\n", fragments(w), made);
  assert_int_equal(fragments(w), 1);
  assert_true(made > 0);
  sbt::check_topology(w);
  sb_world_destroy(w);

  // A blade of no size is refused with the field named.
  w = sbt::paper_world();
  sb_tool_def t = sb_default_tool_def();
  t.shape = SB_TOOL_BLADE;
  t.half_extents[0] = 0.05, t.half_extents[1] = 0, t.half_extents[2] = 0.03;
  int32_t id = -1;
  assert_int_equal(sb_tool_create(w, &t, &id), SB_ERR_INVALID);
  assert_non_null(std::strstr(sb_last_error(), "half_extents[1]"));
  sb_world_destroy(w);
}

// A cut in a world that sleeps and steps on threads: the sleepers it touches wake, and one
// script (press, cut across the pressed block, press on) ends in one state hash for 1 and 2
// threads, with sleeping off and with it on.
static void test_cut_sleeping_and_threads(void**) {
  uint64_t hashes[2][2];
  for (int sleeping = 0; sleeping < 2; ++sleeping)
    for (int threads = 1; threads <= 2; ++threads) {
      sb_world_def def = sb_default_world_def();
      def.threads = threads;
      def.fracture_cuts = 1;
      if (sleeping) def.sleep_speed = 1e-3;
      sb_world* w = sbt::paper_world(def);
      if (sleeping) SB_CHECK(sb_world_sleep_resting(w, nullptr));
      const int32_t tool = sbt::press_sphere(w, 60);
      const double point[3] = {0.0437, 0.05, 0.02}, normal[3] = {1, 0.2, 0};
      int32_t cut = 0;
      SB_CHECK(sb_world_cut_plane(w, point, normal, &cut));
      assert_true(cut > 100);
      if (sleeping) assert_true(w->sleeping < w->topo.node_count);
      for (int k = 0; k < 60; ++k) {
        sb_pose p;
        SB_CHECK(sb_tool_get_pose(w, tool, &p));
        p.position[2] -= 0.0002;
        SB_CHECK(sb_tool_set_pose(w, tool, &p));
        SB_CHECK(sb_world_step(w, 1));
      }
      sbt::check_topology(w);
      hashes[sleeping][threads - 1] = sbt::hash(w);
      sb_world_destroy(w);
    }
  std::printf("hashes: sleeping off %016llx %016llx, on %016llx %016llx\n",
              (unsigned long long)hashes[0][0], (unsigned long long)hashes[0][1],
              (unsigned long long)hashes[1][0], (unsigned long long)hashes[1][1]);
  assert_true(hashes[0][0] == hashes[0][1]);
  assert_true(hashes[1][0] == hashes[1][1]);
}

// Cuts in turn across a pressed block (local cuts, a plane through every third tet, the rest of
// that plane, a second plane across it, local cuts across the copies), then steps: stable. A
// later cut moves mass onto an earlier cut's virtual node, which is no corner of the tets it
// cuts; its integrator coefficients were once left for its old, lighter mass, and the next
// step diverged.
static void test_cut_series_stays_stable(void**) {
  const int L = 11;  // nodes a side of the paper block's lattice
  auto node = [&](int i, int j, int l) { return int32_t(i + L * (j + L * l)); };
  for (int material = 0; material < 2; ++material) {
    sb_world_def def = sb_default_world_def();
    if (material) def.youngs_modulus = 4500;
    sb_world* w = sbt::paper_world(def);
    sbt::press_sphere(w, 40);
    const double m0 = sbt::total_mass(w);
    local_cut(w, node(3, 3, 2), node(4, 3, 2));
    local_cut(w, node(4, 3, 2), node(5, 3, 2));
    local_cut(w, node(6, 6, 3), node(6, 7, 3));
    std::vector<int32_t> listed;
    for (int32_t t = 0; t < w->topo.tet_count; t += 3) listed.push_back(t);
    const double p1[3] = {0.05, 0.0437, 0.02}, n1[3] = {0.1, 1, 0.2};
    const double nl = std::sqrt(0.01 + 1 + 0.04);
    const double u1[3] = {n1[0] / nl, n1[1] / nl, n1[2] / nl};
    assert_true(sb::cut_by_plane(w, p1, u1, listed.data(), int32_t(listed.size())) > 0);
    assert_true(sb::cut_by_plane(w, p1, u1, nullptr, 0) > 0);
    const double p2[3] = {0.0437, 0.05, 0.02}, n2[3] = {1, 0.3, 0.1};
    SB_CHECK(sb_world_cut_plane(w, p2, n2, nullptr));
    local_cut(w, node(4, 5, 2), node(5, 5, 2));
    local_cut(w, node(5, 4, 3), node(5, 5, 3));
    for (int k = 0; k < 30; ++k) SB_CHECK(sb_world_step(w, 1));
    int64_t unstable = 0;
    SB_CHECK(sb_world_warning_count(w, SB_WARN_UNSTABLE, &unstable));
    assert_int_equal(unstable, 0);
    assert_true(std::fabs(sbt::total_mass(w) - m0) <= 1e-15 * m0);
    std::printf("material %d: %d cut copies, %d fragments, stable\n", material, w->topo.cut_copies,
                fragments(w));
    sb_world_destroy(w);
  }
}

// A node a cut could leave in no tet with no mass is held still by the integrators' coefficients
// instead of dividing by its zero mass (which would make every later step non-finite).
static void test_massless_node_held(void**) {
  for (int m = 0; m < SB_INTEGRATOR_COUNT; ++m) {
    double coef[4] = {1, 1, 1, 1};
    sb::node_coefficients(sb_integrator(m), 0.0, 0.0, 0.01, coef);
    for (double k : coef) assert_true(k == 0);
  }
}

// Bad planes and cuts without room are refused with the reason named and the world unchanged.
static void test_cut_refusals(void**) {
  sb_world_def def = sb_default_world_def();
  def.max_tets = 2500;  // no room for a copy
  sb_world* w = sbt::paper_world(def);
  const uint64_t h0 = sbt::hash(w);
  const uint64_t v0 = w->topology_version;
  const double point[3] = {0.0537, 0.05, 0.02};
  const double zero[3] = {0, 0, 0}, nan3[3] = {NAN, 1, 0}, inf3[3] = {INFINITY, 0, 0},
               good[3] = {1, 0, 0};
  assert_int_equal(sb_world_cut_plane(w, point, zero, nullptr), SB_ERR_INVALID);
  assert_non_null(std::strstr(sb_last_error(), "plane_normal"));
  assert_int_equal(sb_world_cut_plane(w, point, nan3, nullptr), SB_ERR_INVALID);
  assert_int_equal(sb_world_cut_plane(w, point, inf3, nullptr), SB_ERR_INVALID);
  assert_int_equal(sb_world_cut_plane(w, nan3, good, nullptr), SB_ERR_INVALID);
  assert_non_null(std::strstr(sb_last_error(), "point"));
  assert_int_equal(sb_world_cut_plane(w, point, good, nullptr), SB_ERR_CAPACITY);
  assert_non_null(std::strstr(sb_last_error(), "max_tets"));
  assert_int_equal(sb_world_cut_plane(nullptr, point, good, nullptr), SB_ERR_NULL);
  assert_true(sbt::hash(w) == h0);
  assert_true(w->topology_version == v0);
  // a plane that misses the body cuts nothing and changes nothing
  const double far[3] = {5, 0, 0};
  int32_t cut = -1;
  SB_CHECK(sb_world_cut_plane(w, far, good, &cut));
  assert_int_equal(cut, 0);
  assert_true(sbt::hash(w) == h0);
  sb_world_destroy(w);
  // max_tets below the bodies' tets is refused when the body is added, and it must be >= 0
  def.max_tets = 100;
  sb_world* w2 = nullptr;
  SB_CHECK(sb_world_create(&def, &w2));
  sb_box_def box = sb_default_box_def();
  assert_int_equal(sb_world_add_box(w2, &box), SB_ERR_CAPACITY);
  assert_non_null(std::strstr(sb_last_error(), "max_tets"));
  sb_world_destroy(w2);
  def.max_tets = -1;
  assert_int_equal(sb_world_create(&def, &w2), SB_ERR_RANGE);
  assert_non_null(std::strstr(sb_last_error(), "max_tets"));
}

// The results of a fixed series of cuts, pinned to the last bit: local cuts of single springs
// (next to each other, at the anchored bottom, across copies cut before, of a spring a cut
// made), a plane through listed tets and one through the whole block, then steps; in the
// paper's mode and with a material. And the paper press with fracture_cuts, and a blade
// lowered through the block (tets cut in turn, a step apart, sharing the virtual nodes of
// earlier cuts). A faster cut must leave these as they are (node numbering, spring order,
// masses, shares of k, lists' order). To regenerate after an intended change: run the test; it
// prints the values to paste here.
static void test_cut_results_pinned(void**) {
  // [material][after the cuts, after the steps]
  const uint64_t expected_series[2][2] = {{0x140675e390a56bafull, 0xea0ee973387cbbafull},
                                          {0x1fab926adc388426ull, 0xd83cde86c185ea0bull}};
  const uint64_t expected_press = 0xea8ac8b506e29823ull;
  const uint64_t expected_blade = 0xadf778cab9676769ull;
  const int32_t L = 11;  // nodes a side of the paper block's lattice (10 x 10 x 5 cells)
  auto node = [&](int i, int j, int l) { return int32_t(i + L * (j + L * l)); };
  bool ok = true;
  for (int material = 0; material < 2; ++material) {
    sb_world_def def = sb_default_world_def();
    if (material) def.youngs_modulus = 4500;
    sb_world* w = sbt::paper_world(def);
    sbt::press_sphere(w, 40);  // a deformed block: the planes meet the lattice off its nodes
    int64_t cut_sum = 0;
    const long a0 = sbt::allocations();
    // local cuts: x, y, z and diagonal springs, two sharing a node, one at the anchored bottom
    const int32_t springs[][2] = {{node(3, 3, 2), node(4, 3, 2)}, {node(4, 3, 2), node(5, 3, 2)},
                                  {node(6, 6, 3), node(6, 7, 3)}, {node(2, 7, 1), node(2, 7, 2)},
                                  {node(5, 5, 0), node(6, 5, 0)}, {node(7, 2, 4), node(7, 3, 4)},
                                  {node(4, 4, 2), node(4, 4, 3)}};
    for (const auto& sp : springs) cut_sum = cut_sum * 31 + local_cut(w, sp[0], sp[1]);
    // diagonals: the first spring of a few nodes that is not on the lattice's axes
    for (int32_t a : {node(5, 6, 2), node(8, 8, 3)}) {
      const sb::Topology& t = w->topo;
      for (int32_t e = t.node_first_end[size_t(a)]; e >= 0; e = t.end_next[size_t(e)]) {
        const int32_t b = t.spring_nodes[size_t(e ^ 1)];
        if (b < t.node_count && std::abs(b - a) != 1 && std::abs(b - a) != L &&
            std::abs(b - a) != L * L) {
          cut_sum = cut_sum * 31 + local_cut(w, a, b);
          break;
        }
      }
    }
    assert_int_equal(sbt::allocations(), a0);
    // a plane through listed tets (every third tet), then one through the whole block
    std::vector<int32_t> listed;
    for (int32_t t = 0; t < w->topo.tet_count; t += 3) listed.push_back(t);
    const double p1[3] = {0.05, 0.0437, 0.02}, n1[3] = {0.1, 1, 0.2};
    const double nl1 = std::sqrt(0.01 + 1 + 0.04);
    const double u1[3] = {n1[0] / nl1, n1[1] / nl1, n1[2] / nl1};
    const long a1 = sbt::allocations();
    cut_sum = cut_sum * 31 + sb::cut_by_plane(w, p1, u1, listed.data(), int32_t(listed.size()));
    // the rest of that plane's tets, cut in a second call (they meet the first call's copies)
    cut_sum = cut_sum * 31 + sb::cut_by_plane(w, p1, u1, nullptr, 0);
    const double p2[3] = {0.0437, 0.05, 0.02}, n2[3] = {1, 0.3, 0.1};
    int32_t cut = 0;
    SB_CHECK(sb_world_cut_plane(w, p2, n2, &cut));
    cut_sum = cut_sum * 31 + cut;
    // local cuts across copies cut before, and of the newest spring (between copies' nodes)
    cut_sum = cut_sum * 31 + local_cut(w, node(4, 5, 2), node(5, 5, 2));
    cut_sum = cut_sum * 31 + local_cut(w, node(5, 4, 3), node(5, 5, 3));
    {
      const sb::Topology& t = w->topo;
      const int32_t s = t.spring_count - 1;
      cut_sum = cut_sum * 31 +
                local_cut(w, t.spring_nodes[size_t(2 * s)], t.spring_nodes[size_t(2 * s + 1)]);
    }
    assert_int_equal(sbt::allocations(), a1);
    const uint64_t after_cuts = cut_result_hash(w) ^ uint64_t(cut_sum);
    // (the steps are stable: test_cut_series_stays_stable; their status is pinned too)
    const int stepped = int(sb_world_step(w, 30));
    assert_int_equal(stepped, SB_OK);
    const uint64_t after_steps = cut_result_hash(w) ^ uint64_t(uint32_t(stepped));
    std::printf("material %d: %d nodes, %d tets, %d springs; cuts %lld; steps: %d\n", material,
                w->topo.node_count, w->topo.tet_count, w->topo.spring_count, (long long)cut_sum,
                int(stepped));
    std::printf("  expected_series[%d] = {0x%016llxull, 0x%016llxull}\n", material,
                (unsigned long long)after_cuts, (unsigned long long)after_steps);
    ok = ok && after_cuts == expected_series[material][0] &&
         after_steps == expected_series[material][1];
    sb_world_destroy(w);
  }
  // The paper press of test_fracture_cuts_strands with fracture_cuts on.
  sb_world_def def = sb_default_world_def();
  def.fracture_cuts = 1;
  sb_world* w = sbt::paper_world(def);
  sbt::press_sphere(w, 300);
  const uint64_t press = cut_result_hash(w);
  std::printf("fracture_cuts press: %d cut copies, %lld splits\n", w->topo.cut_copies,
              (long long)w->splits_total);
  assert_true(w->topo.cut_copies > 0);
  std::printf("  expected_press = 0x%016llxull\n", (unsigned long long)press);
  ok = ok && press == expected_press;
  sb_world_destroy(w);
  // The blade of test_blade_cuts_block lowered through the block.
  int32_t made = 0;
  w = blade_through_block(-0.002, &made);
  const uint64_t blade = cut_result_hash(w);
  std::printf("blade: %d new nodes, %d cut copies\n", made, w->topo.cut_copies);
  assert_true(made > 0);
  std::printf("  expected_blade = 0x%016llxull\n", (unsigned long long)blade);
  ok = ok && blade == expected_blade;
  sb_world_destroy(w);
  assert_true(ok);
}

// A node in hundreds of tets: a fan of `ring` wedges around the axis through the node, above and
// below it, the upper ones cut by the plane across their shared edge's middle. With 150 a side
// the node's star holds 450 tets and copies (its faces fill most of the search's table); the
// cut keeps mass exactly and its result is pinned to the last bit. With 260 a side the star is
// more than a cut can sort and the cut is refused, the world unchanged.
static void test_cut_large_star(void**) {
  const uint64_t expected = 0x8205370146519110ull;
  for (int ring : {150, 260}) {
    std::vector<double> x = {0, 0, 0, 0, 0, 0.01, 0, 0, -0.01};  // centre, top, bottom
    std::vector<int32_t> tets;
    for (int i = 0; i < ring; ++i) {
      const double a = 2 * M_PI * i / ring;
      x.insert(x.end(), {0.01 * std::cos(a), 0.01 * std::sin(a), 0});
    }
    for (int i = 0; i < ring; ++i) {
      const int32_t p = 3 + i, q = 3 + (i + 1) % ring;
      tets.insert(tets.end(), {0, p, q, 1});
      tets.insert(tets.end(), {0, q, p, 2});
    }
    sb_world_def def = sb_default_world_def();
    def.gravity[2] = 0;
    sb_world* w = nullptr;
    SB_CHECK(sb_world_create(&def, &w));
    SB_CHECK(sb_world_add_mesh(w, x.data(), int32_t(x.size() / 3), tets.data(),
                               int32_t(tets.size() / 4)));
    const Snapshot before = snapshot(w);
    const uint64_t h0 = sbt::hash(w);
    const int32_t cut = local_cut(w, 0, 1);
    if (ring == 260) {
      assert_int_equal(cut, sb::kCutStarTooLarge);
      assert_true(sbt::hash(w) == h0);
    } else {
      assert_int_equal(cut, ring);
      check_mass_shared_exactly(w, before);
      const uint64_t h = cut_result_hash(w);
      std::printf("large star: %d nodes, %d tets; expected = 0x%016llxull\n", w->topo.node_count,
                  w->topo.tet_count, (unsigned long long)h);
      assert_true(h == expected);
    }
    sb_world_destroy(w);
  }
}

int main() {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_positive_fraction),
      cmocka_unit_test(test_cut_plane_through_block),
      cmocka_unit_test(test_cut_keeps_forces),
      cmocka_unit_test(test_cut_halves_separate),
      cmocka_unit_test(test_cut_near_nodes_and_twice),
      cmocka_unit_test(test_cut_refusals),
      cmocka_unit_test(test_press_after_cut),
      cmocka_unit_test(test_fracture_cuts_strands),
      cmocka_unit_test(test_blade_cuts_block),
      cmocka_unit_test(test_cut_sleeping_and_threads),
      cmocka_unit_test(test_massless_node_held),
      cmocka_unit_test(test_cut_series_stays_stable),
      cmocka_unit_test(test_cut_results_pinned),
      cmocka_unit_test(test_cut_large_star),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
