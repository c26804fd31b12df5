// Fracture: node splitting by script and by stretch, conservation and topology invariants; the
// topology version and the allocation-free topology queries.
#include "counting_alloc.hpp"  // so that a test can assert a query made no allocation
#include "fracture/split.hpp"
#include "physics/springs.hpp"
#include "support.hpp"

static void momentum(const sb_world* w, double p[3]) {
  sb_stats s;
  SB_CHECK(sb_world_get_stats(w, &s));
  for (int d = 0; d < 3; ++d) p[d] = s.momentum[d];
}

// Hundreds of scripted splits of a moving free body, with steps in between: total mass is kept
// to the last bits and every split keeps linear momentum; the topology stays valid throughout.
// A split changes no force at the instant it happens: with both copies of a node at its place,
// every other node feels the spring force it felt, and the two copies together feel what the
// node did (each copy of a duplicated spring keeps its tets' share of k). The same holds for the
// elastic energy. Checked for splits across a pressed paper block, in the paper's mode and with
// a material; in the paper's mode the copies' k sum to the spring's.
static void test_split_keeps_forces(void**) {
  for (int material = 0; material < 2; ++material) {
    sb_world_def def = sb_default_world_def();
    def.fracture = 0;
    if (material) def.youngs_modulus = 4500;
    sb_world* w = sbt::paper_world(def);
    sbt::press_sphere(w, 60);  // 6 mm deep and drifting: every spring has some strain
    const sb::Topology& t = w->topo;
    int32_t checked = 0;
    for (int32_t p = 5; p < 700; p += 23) {
      const int32_t n = t.node_count;
      std::vector<double> before(size_t(3 * n));
      for (int32_t i = 0; i < n; ++i) sb::node_spring_force(t, w->pos(), i, &before[size_t(3 * i)]);
      const double e0 = sb::elastic_energy(t, w->pos());
      const double normal[3] = {0.3, 1, 0.2};
      const int32_t q = sb::split_node(w, p, normal);
      if (q < 0) continue;
      ++checked;
      double worst = 0, fq[3], fp[3];
      for (int32_t i = 0; i < n; ++i) {
        double f[3];
        sb::node_spring_force(t, w->pos(), i, f);
        if (i == p) {
          sb::node_spring_force(t, w->pos(), q, fq);
          for (int d = 0; d < 3; ++d) fp[d] = f[d] + fq[d];
          for (int d = 0; d < 3; ++d) f[d] = fp[d];
        }
        for (int d = 0; d < 3; ++d)
          worst = std::max(worst, std::fabs(f[d] - before[size_t(3 * i + d)]));
      }
      if (worst > 1e-12)
        fail_msg("material %d: split of %d changed a force by %g N", material, p, worst);
      const double e1 = sb::elastic_energy(t, w->pos());
      if (std::fabs(e1 - e0) > 1e-12 * (1 + e0))
        fail_msg("material %d: split of %d changed the elastic energy %.17g -> %.17g", material, p,
                 e0, e1);
    }
    std::printf("material %d: %d splits, forces and energy kept\n", material, checked);
    assert_true(checked > 10);
    sbt::check_topology(w);
    sb_world_destroy(w);
  }
}

static void test_scripted_splits_conserve(void**) {
  sb_world_def def = sb_default_world_def();
  def.fracture = 0;
  def.damping_alpha = 0;  // no ground drag: momentum only changes through splits (it must not)
  def.dt = 1e-3;
  sb_world* w = sbt::paper_world(def, false);
  std::vector<double> v(726 * 3);
  sbt::Rng rng(7);
  for (double& c : v) c = rng.range(-0.1, 0.1);
  SB_CHECK(sb_world_set_state(w, nullptr, v.data(), 726));
  const double m0 = sbt::total_mass(w);
  int done = 0, refused = 0;
  for (int k = 0; done < 400 && k < 5000; ++k) {
    sb_counts c;
    SB_CHECK(sb_world_get_counts(w, &c));
    const int32_t node = int32_t(rng.next() % uint64_t(c.nodes));
    const double n[3] = {rng.range(-1, 1), rng.range(-1, 1), rng.range(-1, 1)};
    double p0[3], p1[3];
    momentum(w, p0);
    int32_t q = -1;
    const sb_status st = sb_world_split_node(w, node, n, &q);
    if (st == SB_ERR_INVALID) {  // nothing on one side: refused, nothing changed
      ++refused;
      continue;
    }
    SB_CHECK(st);
    assert_int_equal(q, c.nodes);
    momentum(w, p1);
    for (int d = 0; d < 3; ++d)
      assert_true(std::fabs(p1[d] - p0[d]) <= 1e-15 * (1 + std::fabs(p0[d])));
    ++done;
    if (done % 50 == 0) {
      sbt::check_topology(w);
      SB_CHECK(sb_world_step(w, 5));
    }
  }
  assert_int_equal(done, 400);
  assert_true(refused > 0);
  const double m1 = sbt::total_mass(w);
  std::printf("mass before %.17g after %.17g (%d splits)\n", m0, m1, done);
  assert_true(std::fabs(m1 - m0) <= 4e-16 * m0);
  sbt::check_topology(w);
  // Split nodes became crack faces on the surface.
  int32_t tris = 0;
  SB_CHECK(sb_world_get_surface(w, nullptr, nullptr, nullptr, 0, &tris));
  std::vector<uint8_t> crack(static_cast<size_t>(tris));
  std::vector<int32_t> tri(size_t(3 * tris));
  SB_CHECK(sb_world_get_surface(w, tri.data(), crack.data(), nullptr, tris, &tris));
  int cracks = 0;
  for (uint8_t c : crack) cracks += c;
  assert_true(cracks > 0);
  sb_world_destroy(w);
}

// Thousands of scripted splits with random planes take a 2x2x2 box (40 tets) apart until most
// tets stand alone: the capacity bound (4 nodes a tet) holds and the topology stays valid.
static void test_shatter_to_separate_tets(void**) {
  sb_world_def def = sb_default_world_def();
  sb_world* w;
  SB_CHECK(sb_world_create(&def, &w));
  sb_box_def box = sb_default_box_def();
  box.cells[0] = box.cells[1] = box.cells[2] = 2;
  SB_CHECK(sb_world_add_box(w, &box));
  const double m0 = sbt::total_mass(w);
  sbt::Rng rng(99);
  int splits = 0;
  for (int round = 0; round < 200; ++round) {
    sb_counts c;
    SB_CHECK(sb_world_get_counts(w, &c));
    for (int32_t i = 0; i < c.nodes; ++i) {
      const double d[3] = {rng.range(-1, 1), rng.range(-1, 1), rng.range(-1, 1)};
      const sb_status st = sb_world_split_node(w, i, d, nullptr);
      assert_true(st == SB_OK || st == SB_ERR_INVALID);
      splits += st == SB_OK;
    }
  }
  sbt::check_topology(w);
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  int32_t frags = 0;
  SB_CHECK(sb_world_fragment_count(w, &frags));
  std::printf("2x2x2 box shattered by %d splits: %d nodes (bound %d), %d fragments\n", splits,
              c.nodes, c.capacity_nodes, frags);
  assert_int_equal(c.nodes, 27 + splits);
  assert_true(c.nodes <= c.capacity_nodes);
  assert_true(c.nodes >= 150);
  assert_true(frags >= 30);
  assert_true(std::fabs(sbt::total_mass(w) - m0) <= 4e-16 * m0);
  sb_world_destroy(w);
}

// Pull the top of an anchored block upward until springs pass l_p: fracture splits nodes,
// conserves mass, respects the per-step budget and keeps the topology valid. A budget of
// INT32_MAX means no limit (it once overflowed the candidate ordering).
static void test_stretch_fracture_budget(void**) {
  for (const int32_t budget : {3, INT32_MAX}) {
    sb_world_def def = sb_default_world_def();
    def.max_splits_per_step = budget;
    def.dt = 0.01;
    sb_world* w = sbt::paper_world(def);
    const double m0 = sbt::total_mass(w);
    std::vector<double> x(726 * 3);
    SB_CHECK(sb_world_get_positions(w, x.data(), 726));
    // Lift the top layer 5 mm per step for a while by anchoring it and moving it.
    std::vector<int32_t> top;
    for (int32_t i = 0; i < 726; ++i)
      if (x[size_t(3 * i + 2)] > 0.0499) top.push_back(i);
    for (int32_t i : top) SB_CHECK(sb_world_anchor_node(w, i, 1));
    int max_splits = 0, deferred = 0;
    for (int k = 0; k < 60; ++k) {
      sb_counts c;
      SB_CHECK(sb_world_get_counts(w, &c));
      std::vector<double> y(size_t(3 * c.nodes));
      SB_CHECK(sb_world_get_positions(w, y.data(), c.nodes));
      for (int32_t i : top) y[size_t(3 * i + 2)] += 0.0005;
      SB_CHECK(sb_world_set_state(w, y.data(), nullptr, c.nodes));
      SB_CHECK(sb_world_step(w, 1));
      sb_step_events e;
      SB_CHECK(sb_world_get_events(w, &e));
      assert_true(e.splits <= budget);
      max_splits = std::max(max_splits, e.splits);
      deferred += e.splits_deferred;
    }
    sb_stats s;
    SB_CHECK(sb_world_get_stats(w, &s));
    std::printf("pulled block, budget %d: %lld splits, %d deferred, at most %d in a step\n", budget,
                (long long)s.splits_total, deferred, max_splits);
    if (budget == 3) {
      assert_int_equal(max_splits, 3);
      assert_true(deferred > 0);
    } else {
      assert_int_equal(deferred, 0);
      assert_true(max_splits > 3);
    }
    assert_true(std::fabs(s.total_mass - m0) <= 4e-16 * m0);
    sbt::check_topology(w);
    sb_world_destroy(w);
  }
}

// The budget is per step, not per sb_world_step call: n calls of one step and one call of n
// steps give the same state and the same splits (each step may split up to the budget).
static void test_budget_per_step_not_per_call(void**) {
  uint64_t hashes[2];
  int64_t splits[2];
  for (int grouped = 0; grouped < 2; ++grouped) {
    sb_world_def def = sb_default_world_def();
    def.max_splits_per_step = 3;
    sb_world* w = sbt::paper_world(def);
    std::vector<double> x(726 * 3);
    SB_CHECK(sb_world_get_positions(w, x.data(), 726));
    for (int32_t i = 0; i < 726; ++i)  // the top layer pulled up 1 cm, held there
      if (x[size_t(3 * i + 2)] > 0.0499) {
        x[size_t(3 * i + 2)] += 0.01;
        SB_CHECK(sb_world_anchor_node(w, i, 1));
      }
    SB_CHECK(sb_world_set_state(w, x.data(), nullptr, 726));
    if (grouped) {
      SB_CHECK(sb_world_step(w, 20));
    } else {
      for (int k = 0; k < 20; ++k) SB_CHECK(sb_world_step(w, 1));
    }
    sb_stats s;
    SB_CHECK(sb_world_get_stats(w, &s));
    hashes[grouped] = sbt::hash(w);
    splits[grouped] = s.splits_total;
    sb_world_destroy(w);
  }
  assert_int_equal(splits[0], 20 * 3);  // the budget, every step
  assert_int_equal(splits[1], splits[0]);
  assert_true(hashes[0] == hashes[1]);
}

static void test_fracture_off_no_splits(void**) {
  sb_world_def def = sb_default_world_def();
  def.fracture = 0;
  sb_world* w = sbt::paper_world(def);
  std::vector<double> x(726 * 3);
  SB_CHECK(sb_world_get_positions(w, x.data(), 726));
  for (int32_t i = 0; i < 726; ++i)
    if (x[size_t(3 * i + 2)] > 0.0499) x[size_t(3 * i + 2)] += 0.03;  // far past l_p
  SB_CHECK(sb_world_set_state(w, x.data(), nullptr, 726));
  SB_CHECK(sb_world_step(w, 20));
  sb_stats s;
  SB_CHECK(sb_world_get_stats(w, &s));
  assert_int_equal(s.splits_total, 0);
  sb_world_destroy(w);
}

static void test_paper_mass_duplication_option(void**) {
  sb_world_def def = sb_default_world_def();
  def.mass_split = SB_MASS_SPLIT_DUPLICATE;
  sb_world* w = sbt::paper_world(def, false);
  const double n[3] = {1, 0, 0};
  int32_t node = 5 + 11 * 5 + 121 * 2;  // an interior node
  SB_CHECK(sb_world_split_node(w, node, n, nullptr));
  std::vector<double> m(727);
  SB_CHECK(sb_world_get_masses(w, m.data(), 727));
  assert_true(m[size_t(node)] == 0.01 && m[726] == 0.01);  // the paper duplicates mass
  sb_world_destroy(w);
  w = sbt::paper_world(sb_default_world_def(), false);
  SB_CHECK(sb_world_split_node(w, node, n, nullptr));
  SB_CHECK(sb_world_get_masses(w, m.data(), 727));
  assert_true(m[size_t(node)] + m[726] == 0.01);  // shared exactly
  assert_true(m[size_t(node)] > 0 && m[726] > 0);
  sb_world_destroy(w);
}

static void test_split_refusals(void**) {
  sb_world* w = sbt::paper_world();
  const double n[3] = {1, 0, 0}, zero[3] = {0, 0, 0}, nan3[3] = {NAN, 0, 0};
  const uint64_t h = sbt::hash(w);
  assert_int_equal(sb_world_split_node(w, -1, n, nullptr), SB_ERR_RANGE);
  assert_int_equal(sb_world_split_node(w, 726, n, nullptr), SB_ERR_RANGE);
  assert_int_equal(sb_world_split_node(w, 0, zero, nullptr), SB_ERR_INVALID);
  assert_int_equal(sb_world_split_node(w, 0, nan3, nullptr), SB_ERR_INVALID);
  assert_int_equal(sb_world_split_node(w, 0, nullptr, nullptr), SB_ERR_NULL);
  // Node 0 is a corner with one tet: nothing to split.
  assert_int_equal(sb_world_split_node(w, 0, n, nullptr), SB_ERR_INVALID);
  assert_non_null(strstr(sb_last_error(), "one side"));
  assert_true(sbt::hash(w) == h);
  sb_world_destroy(w);
}

static void test_capacity_limit(void**) {
  sb_world_def def = sb_default_world_def();
  def.max_nodes = 728;  // room for two splits
  sb_world* w = sbt::paper_world(def, false);
  const double n[3] = {1, 0, 0};
  const int32_t a = 5 + 11 * 5 + 121 * 2, b = 4 + 11 * 5 + 121 * 2, c = 3 + 11 * 5 + 121 * 2;
  SB_CHECK(sb_world_split_node(w, a, n, nullptr));
  SB_CHECK(sb_world_split_node(w, b, n, nullptr));
  assert_int_equal(sb_world_split_node(w, c, n, nullptr), SB_ERR_CAPACITY);
  sbt::check_topology(w);
  sb_world_destroy(w);
  def.max_nodes = 100;  // less than the body itself
  sb_world* w2;
  SB_CHECK(sb_world_create(&def, &w2));
  sb_box_def box = sb_default_box_def();
  assert_int_equal(sb_world_add_box(w2, &box), SB_ERR_CAPACITY);
  sb_world_destroy(w2);
}

static uint64_t topology_version(const sb_world* w) {
  uint64_t v = 0;
  SB_CHECK(sb_world_topology_version(w, &v));
  return v;
}

// The version counts bodies added and splits, scripted or by fracture, and nothing else; two
// worlds never share one.
static void test_topology_version(void**) {
  sb_world_def def = sb_default_world_def();
  sb_world* w = nullptr;
  SB_CHECK(sb_world_create(&def, &w));
  const uint64_t v0 = topology_version(w);
  assert_true((v0 & 0xffffffffu) == 0 && v0 != 0);
  sb_box_def box = sb_default_box_def();
  SB_CHECK(sb_world_add_box(w, &box));
  assert_true(topology_version(w) == v0 + 1);
  box.origin[0] = 0.2;
  SB_CHECK(sb_world_add_box(w, &box));
  assert_true(topology_version(w) == v0 + 2);
  box.cells[0] = 0;  // refused: no change
  assert_int_equal(sb_world_add_box(w, &box), SB_ERR_RANGE);
  assert_true(topology_version(w) == v0 + 2);
  sb_world* other = sbt::paper_world();
  assert_true(topology_version(other) >> 32 != v0 >> 32);
  assert_true(topology_version(other) != topology_version(w));
  sb_world_destroy(other);
  // Steps, anchors and state changes without a split leave it.
  const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
  SB_CHECK(sb_world_anchor_region(w, lo, hi, nullptr));
  SB_CHECK(sb_world_step(w, 20));
  sb_step_events ev;
  SB_CHECK(sb_world_get_events(w, &ev));
  assert_int_equal(ev.splits, 0);
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> x(size_t(3 * c.nodes));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
  SB_CHECK(sb_world_set_state(w, x.data(), nullptr, c.nodes));
  assert_true(topology_version(w) == v0 + 2);
  // A scripted split bumps it; a refused one does not.
  const double n[3] = {1, 0, 0};
  const int32_t middle = 5 + 11 * 5 + 121 * 2;  // an inner node of the first box
  SB_CHECK(sb_world_split_node(w, middle, n, nullptr));
  assert_true(topology_version(w) == v0 + 3);
  const double away[3] = {-1, -1, -1};
  assert_int_equal(sb_world_split_node(w, 0, away, nullptr), SB_ERR_INVALID);  // a corner
  assert_true(topology_version(w) == v0 + 3);
  // Splits by fracture: a node pulled 5 cm up breaks its springs.
  SB_CHECK(sb_world_get_counts(w, &c));
  x.resize(size_t(3 * c.nodes));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
  const int32_t top = 5 + 11 * 5 + 121 * 5;
  x[size_t(3 * top + 2)] += 0.05;
  SB_CHECK(sb_world_set_state(w, x.data(), nullptr, c.nodes));
  SB_CHECK(sb_world_step(w, 1));
  SB_CHECK(sb_world_get_events(w, &ev));
  assert_true(ev.splits > 0);
  assert_true(topology_version(w) == v0 + 3 + uint64_t(ev.splits));
  sb_world_destroy(w);
}

// Surface, fragments and version into caller buffers allocate nothing. The block cut in two
// along x = 0.05: two fragments split by that plane, crack faces on it, and a buffer too small
// for the surface gets its first triangles and the full count.
static void test_topology_queries_into_buffers(void**) {
  sb_world* w = sbt::paper_world();
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> x(size_t(3 * c.capacity_nodes));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.capacity_nodes));
  const double n[3] = {1, 0, 0};
  for (int32_t i = 0; i < c.nodes; ++i)
    if (std::fabs(x[size_t(3 * i)] - 0.05) < 1e-9) sb_world_split_node(w, i, n, nullptr);
  SB_CHECK(sb_world_get_counts(w, &c));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
  std::vector<int32_t> tets(size_t(4 * c.tets)), tri(size_t(3 * 4 * c.tets)),
      tri_tets(size_t(4 * c.tets)), fragments(size_t(c.tets)), small(3 * 10);
  std::vector<uint8_t> crack(size_t(4 * c.tets));
  SB_CHECK(sb_world_get_tets(w, tets.data(), c.tets));
  int32_t count = 0, counted = 0, partial = 0;
  uint64_t version = 0;
  const long before = sbt::allocations();
  SB_CHECK(sb_world_get_surface(w, nullptr, nullptr, nullptr, 0, &counted));
  SB_CHECK(sb_world_get_surface(w, tri.data(), crack.data(), tri_tets.data(), 4 * c.tets, &count));
  SB_CHECK(sb_world_get_tet_fragments(w, fragments.data(), c.tets));
  SB_CHECK(sb_world_topology_version(w, &version));
  assert_int_equal(sb_world_get_surface(w, small.data(), nullptr, nullptr, 10, &partial),
                   SB_ERR_CAPACITY);
  assert_int_equal(sbt::allocations() - before, 0);
  assert_int_equal(count, counted);
  assert_int_equal(partial, count);
  for (int k = 0; k < 30; ++k) assert_int_equal(small[size_t(k)], tri[size_t(k)]);
  // 10 x 10 x 5 cubes, two triangles a square: 2 (100 + 100 + 4 x 50) outer, and the cut adds
  // 2 x 50 squares, one per side.
  assert_int_equal(count, 800 + 200);
  int cracks = 0;
  for (int32_t i = 0; i < count; ++i) {
    cracks += crack[size_t(i)];
    const int32_t* t = &tri[size_t(3 * i)];
    const int32_t* tn = &tets[size_t(4 * tri_tets[size_t(i)])];
    for (int k = 0; k < 3; ++k)  // each triangle is a face of its tet
      assert_true(t[k] == tn[0] || t[k] == tn[1] || t[k] == tn[2] || t[k] == tn[3]);
  }
  assert_int_equal(cracks, 200);
  for (int32_t t = 0; t < c.tets; ++t) {
    double cx = 0;
    for (int k = 0; k < 4; ++k) cx += 0.25 * x[size_t(3 * tets[size_t(4 * t + k)])];
    assert_int_equal(fragments[size_t(t)], cx < 0.05 ? 0 : 1);  // tet 0 is at x < 0.05
  }
  sb_world_destroy(w);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_scripted_splits_conserve),
      cmocka_unit_test(test_shatter_to_separate_tets),
      cmocka_unit_test(test_stretch_fracture_budget),
      cmocka_unit_test(test_budget_per_step_not_per_call),
      cmocka_unit_test(test_fracture_off_no_splits),
      cmocka_unit_test(test_paper_mass_duplication_option),
      cmocka_unit_test(test_split_refusals),
      cmocka_unit_test(test_capacity_limit),
      cmocka_unit_test(test_topology_version),
      cmocka_unit_test(test_topology_queries_into_buffers),
      cmocka_unit_test(test_split_keeps_forces),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
