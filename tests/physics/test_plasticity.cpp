// Plasticity (sb_world_def.yield_strain): a dent stays after the tool leaves; off, the block
// springs back; plastic flow moves rest lengths only; rolled-back steps and restored snapshots
// carry rest lengths.
#include "support.hpp"

namespace {

constexpr double kTop = 0.05;  // the paper block's top face
constexpr double kCentre = 0.05;

// The default sphere (radius 2 cm) over the block's middle, its lowest point 1 mm above the top:
// pressed `depth` into the block at 0.2 mm a step, held `hold` steps, lifted back at the same
// speed and taken away; then the block relaxes for `relax` steps. Returns the tool.
int32_t press_and_lift(sb_world* w, double depth, int hold, int relax) {
  sb_tool_def t = sb_default_tool_def();
  const double z0 = kTop + t.radius + 0.001;
  t.pose.position[0] = kCentre, t.pose.position[1] = kCentre, t.pose.position[2] = z0;
  int32_t id = -1;
  SB_CHECK(sb_tool_create(w, &t, &id));
  const int down = int(std::lround((depth + 0.001) / 0.0002));
  sb_pose p = t.pose;
  for (int k = 1; k <= down + hold + down; ++k) {
    const int moved = k <= down ? k : k <= down + hold ? down : down - (k - down - hold);
    p.position[2] = z0 - 0.0002 * moved;
    SB_CHECK(sb_tool_set_pose(w, id, &p));
    SB_CHECK(sb_world_step(w, 1));
  }
  SB_CHECK(sb_tool_destroy(w, id));
  SB_CHECK(sb_world_step(w, relax));
  return id;
}

// Depth of the dent: how far the top face's middle node sits below the top.
double dent_depth(const sb_world* w) {
  const double* x = w->pos();
  const double* r = w->rest.data();
  for (int32_t i = 0; i < w->topo.node_count; ++i)
    if (std::fabs(r[3 * i] - kCentre) < 1e-9 && std::fabs(r[3 * i + 1] - kCentre) < 1e-9 &&
        std::fabs(r[3 * i + 2] - kTop) < 1e-9)
      return kTop - x[3 * i + 2];
  fail_msg("no node at the top face's middle");
  return 0;
}

// The largest distance of any node from its rest position.
double max_displacement(const sb_world* w) {
  double worst = 0;
  for (int32_t i = 0; i < w->topo.node_count; ++i) {
    double d2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double d = w->pos()[3 * i + k] - w->rest[size_t(3 * i + k)];
      d2 += d * d;
    }
    worst = std::max(worst, std::sqrt(d2));
  }
  return worst;
}

sb_world_def plastic_def(double yield) {
  sb_world_def def = sb_default_world_def();
  def.yield_strain = yield;
  return def;
}

// Pressed 5 mm, held 0.5 s and lifted, the block keeps a dent. Bounds: creep only moves rest
// lengths toward the current shape, so the dent is at most the 5 mm pressed; once a spring has
// crept, at most yield_strain of elastic strain is left in it, so a column under the tip can
// spring back by at most yield_strain x the block's height (H = 5 cm): the dent is at least
// 5 mm - yield x H (4 mm at 0.02, 2.5 mm at 0.05). A higher yield leaves a shallower dent.
void dent_stays(void**) {
  const double yields[3] = {0.02, 0.05, 0.1};
  double dents[3];
  for (int i = 0; i < 3; ++i) {
    sb_world* w = sbt::paper_world(plastic_def(yields[i]));
    press_and_lift(w, 0.005, 50, 1000);
    sb_stats st;
    SB_CHECK(sb_world_get_stats(w, &st));
    dents[i] = dent_depth(w);
    std::printf("yield %.2f: dent %.3f mm, KE %.2e J, %lld splits\n", yields[i], 1e3 * dents[i],
                st.kinetic_energy, (long long)st.splits_total);
    assert_int_equal(st.splits_total, 0);   // 5 mm dents, nothing breaks
    assert_true(st.kinetic_energy < 1e-9);  // at rest: the dent is the new shape, not motion
    assert_true(dents[i] <= 0.005);
    assert_true(dents[i] >= 0.005 - yields[i] * kTop);
    sbt::check_topology(w);
    sb_world_destroy(w);
  }
  assert_true(dents[0] > dents[1] && dents[1] > dents[2]);
  assert_true(dents[2] > 0.001);  // 20 x what the elastic block keeps (below)
  // With sleeping on, nodes that creep back slower than sleep_speed stop where they are, the
  // dent's springback among them: the dent is a little deeper, as the elastic block's is.
  double sleeping_dent[2];
  for (int plastic = 0; plastic < 2; ++plastic) {
    sb_world_def def = plastic_def(plastic ? 0.05 : 0);
    def.sleep_speed = 1e-4;
    sb_world* w = sbt::paper_world(def);
    press_and_lift(w, 0.005, 50, 1000);
    sb_stats st;
    SB_CHECK(sb_world_get_stats(w, &st));
    sleeping_dent[plastic] = dent_depth(w);
    std::printf("yield %.2f, sleeping: dent %.3f mm, %d nodes asleep\n", plastic ? 0.05 : 0.0,
                1e3 * sleeping_dent[plastic], st.sleeping_nodes);
    assert_true(st.sleeping_nodes > 0);
    sb_world_destroy(w);
  }
  // Measured: 0.183 mm elastic; 4.205 mm against 4.038 mm awake. The plastic flow itself is
  // the same (the force pass's copy of the rest lengths is rebuilt whenever they move).
  assert_true(sleeping_dent[1] >= dents[1]);
  assert_true(sleeping_dent[1] <= dents[1] + sleeping_dent[0] + 2e-5);
}

// Without plasticity (the default) the same press leaves no dent: every node comes back to
// within 1 % of the 5 mm pressed (0.05 mm) of its rest position, and no rest length moved.
void elastic_recovers(void**) {
  sb_world* w = sbt::paper_world();
  press_and_lift(w, 0.005, 50, 1000);
  std::printf("elastic: dent %.4f mm, largest displacement %.4f mm\n", 1e3 * dent_depth(w),
              1e3 * max_displacement(w));
  assert_true(max_displacement(w) < 0.01 * 0.005);
  const sb::Topology& t = w->topo;
  for (int32_t s = 0; s < t.spring_count; ++s)
    assert_true(t.spring_rest[size_t(s)] == t.spring_rest0[size_t(s)]);
  sb_world_destroy(w);
}

// Plastic flow moves rest lengths only: a free block (no anchor, no gravity) stretched by 20 %
// along x and let go keeps its mass to the last bit and its zero momentum and angular momentum
// (to rounding), while its rest lengths creep; the flow stops at the cap.
void flow_keeps_mass_and_momentum(void**) {
  sb_world_def def = plastic_def(0.02);
  def.plastic_max_strain = 0.1;
  sb_world* w = sbt::paper_world(def, false);
  const int32_t n = w->topo.node_count;
  std::vector<double> x(w->pos(), w->pos() + 3 * n);
  for (int32_t i = 0; i < n; ++i) x[size_t(3 * i)] = kCentre + 1.2 * (x[size_t(3 * i)] - kCentre);
  SB_CHECK(sb_world_set_state(w, x.data(), nullptr, n));
  sb_stats s0, s1;
  SB_CHECK(sb_world_get_stats(w, &s0));
  SB_CHECK(sb_world_step(w, 200));
  SB_CHECK(sb_world_get_stats(w, &s1));
  assert_true(s1.total_mass == s0.total_mass);
  for (int k = 0; k < 3; ++k) {
    assert_true(std::fabs(s1.momentum[k]) < 1e-15);
    assert_true(std::fabs(s1.angular_momentum[k]) < 1e-15);
  }
  const sb::Topology& t = w->topo;
  int32_t moved = 0, capped = 0;
  for (int32_t s = 0; s < t.spring_count; ++s) {
    const double strain = t.spring_rest[size_t(s)] / t.spring_rest0[size_t(s)] - 1;
    moved += strain > 0.01;
    capped += std::fabs(strain - 0.1) < 1e-12;
    assert_true(strain <= 0.1 + 1e-12);
  }
  std::printf("%d of %d rest lengths grew, %d to the cap; momentum %.1e %.1e %.1e\n", moved,
              t.spring_count, capped, s1.momentum[0], s1.momentum[1], s1.momentum[2]);
  assert_true(moved > t.spring_count / 4);
  assert_true(capped > 0);
  // Mass is per node: every node's, not just the total, is untouched.
  std::vector<double> m(static_cast<size_t>(n));
  SB_CHECK(sb_world_get_masses(w, m.data(), n));
  for (int32_t i = 0; i < n; ++i) assert_true(m[size_t(i)] == def.node_mass);
  sb_world_destroy(w);
}

std::vector<double> rest_lengths(const sb_world* w) {
  const int32_t s = w->topo.spring_count;
  std::vector<int32_t> ends(static_cast<size_t>(2 * s));
  std::vector<double> rest(static_cast<size_t>(s));
  SB_CHECK(sb_world_get_springs(w, ends.data(), rest.data(), s));
  return rest;
}

// A step that diverges is rolled back with the rest lengths it found: plastic flow runs after the
// checks. A snapshot (positions, velocities, rest lengths) restored with sb_world_set_state and
// sb_world_set_rest_lengths replays the same steps bit for bit; without the rest lengths, not.
void rollback_and_snapshot_carry_rest_lengths(void**) {
  sb_world* w = sbt::paper_world(plastic_def(0.02));
  sb_tool_def t = sb_default_tool_def();
  t.pose.position[0] = kCentre, t.pose.position[1] = kCentre, t.pose.position[2] = 0.071;
  int32_t id = -1;
  SB_CHECK(sb_tool_create(w, &t, &id));
  sb_pose p = t.pose;
  for (int k = 1; k <= 25; ++k) {
    p.position[2] = 0.071 - 0.0002 * k;
    SB_CHECK(sb_tool_set_pose(w, id, &p));
    SB_CHECK(sb_world_step(w, 1));
  }
  const std::vector<double> rest = rest_lengths(w);
  int32_t crept = 0;
  for (int32_t s = 0; s < w->topo.spring_count; ++s)
    crept += rest[size_t(s)] != w->topo.spring_rest0[size_t(s)];
  assert_true(crept > 0);
  const int32_t n = w->topo.node_count;
  std::vector<double> x(w->pos(), w->pos() + 3 * n), v(w->vel(), w->vel() + 3 * n);
  const uint64_t before = sbt::hash(w);
  // A kinetic energy limit below what the moving block has: the step is refused and rolled back.
  sb_world_def def = plastic_def(0.02), strict = def;
  strict.max_kinetic_energy = 1e-30;
  SB_CHECK(sb_world_set_def(w, &strict));
  assert_int_equal(sb_world_step(w, 1), SB_ERR_UNSTABLE);
  SB_CHECK(sb_world_set_def(w, &def));
  assert_true(rest_lengths(w) == rest);
  assert_true(sbt::hash(w) == before);  // nothing else moved either
  // Ten more steps from the snapshot, twice: once as is, once after restoring it.
  auto ten_steps = [&] {
    SB_CHECK(sb_world_step(w, 10));
    return std::vector<double>(w->pos(), w->pos() + 3 * n);
  };
  const std::vector<double> first = ten_steps();
  assert_true(rest_lengths(w) != rest);  // the press kept creeping
  SB_CHECK(sb_world_set_state(w, x.data(), v.data(), n));
  const std::vector<double> without_rest = ten_steps();
  SB_CHECK(sb_world_set_state(w, x.data(), v.data(), n));
  SB_CHECK(sb_world_set_rest_lengths(w, rest.data(), int32_t(rest.size())));
  assert_true(rest_lengths(w) == rest);
  const std::vector<double> again = ten_steps();
  assert_true(again == first);
  assert_true(without_rest != first);
  sb_world_destroy(w);
}

// A split duplicates springs: each copy keeps the rest length it had crept to, and its origin.
void split_copies_keep_rest_lengths(void**) {
  sb_world* w = sbt::paper_world(plastic_def(0.02));
  press_and_lift(w, 0.005, 20, 0);
  const sb::Topology& t = w->topo;
  // The top face's middle node: its springs have crept.
  int32_t p = -1;
  for (int32_t i = 0; i < t.node_count && p < 0; ++i)
    if (std::fabs(w->rest[size_t(3 * i)] - kCentre) < 1e-9 &&
        std::fabs(w->rest[size_t(3 * i + 1)] - kCentre) < 1e-9 &&
        std::fabs(w->rest[size_t(3 * i + 2)] - kTop) < 1e-9)
      p = i;
  std::map<int32_t, std::pair<double, double>> before;  // other end -> rest, rest when made
  for (int32_t e = t.node_first_end[size_t(p)]; e >= 0; e = t.end_next[size_t(e)])
    before[t.spring_nodes[size_t(e ^ 1)]] = {t.spring_rest[size_t(e >> 1)],
                                             t.spring_rest0[size_t(e >> 1)]};
  int32_t crept = 0;
  for (const auto& b : before) crept += b.second.first != b.second.second;
  assert_true(crept > 0);
  int32_t q = -1;
  const double n[3] = {1, 0, 0};
  SB_CHECK(sb_world_split_node(w, p, n, &q));
  int32_t copies = 0;
  for (int32_t node : {p, q})
    for (int32_t e = t.node_first_end[size_t(node)]; e >= 0; e = t.end_next[size_t(e)]) {
      const auto it = before.find(t.spring_nodes[size_t(e ^ 1)]);
      assert_true(it != before.end());
      assert_true(t.spring_rest[size_t(e >> 1)] == it->second.first);
      assert_true(t.spring_rest0[size_t(e >> 1)] == it->second.second);
      ++copies;
    }
  assert_true(copies > int32_t(before.size()));  // some springs were duplicated
  sbt::check_topology(w);
  sb_world_destroy(w);
}

// Refused with the field named, the world unchanged: a negative or non-finite yield strain, one
// at or past the breaking strain (stretch_limit - 1) with fracture on, a negative or non-finite
// creep rate or cap, a cap of 1 or more; bad rest lengths for sb_world_set_rest_lengths.
void bad_plasticity(void**) {
  struct Case {
    double yield, rate, cap;
    int32_t fracture;
    const char* field;
  } cases[] = {
      {-0.01, 10, 0.5, 1, "yield_strain"},
      {NAN, 10, 0.5, 1, "yield_strain"},
      {INFINITY, 10, 0.5, 0, "yield_strain"},
      {0.3, 10, 0.5, 1, "yield_strain"},
      {0.5, 10, 0.5, 1, "stretch_limit"},
      {0.02, -1, 0.5, 1, "plastic_creep_rate"},
      {0.02, NAN, 0.5, 1, "plastic_creep_rate"},
      {0.02, 10, -0.1, 1, "plastic_max_strain"},
      {0.02, 10, INFINITY, 1, "plastic_max_strain"},
      {0.02, 10, 1, 1, "plastic_max_strain"},
  };
  sb_world* w = sbt::paper_world();
  const uint64_t h = sbt::hash(w);
  for (const Case& c : cases) {
    sb_world_def def = sb_default_world_def();
    def.yield_strain = c.yield, def.plastic_creep_rate = c.rate, def.plastic_max_strain = c.cap;
    def.fracture = c.fracture;
    sb_world* made = nullptr;
    assert_int_equal(sb_world_create(&def, &made), SB_ERR_INVALID);
    assert_null(made);
    assert_non_null(std::strstr(sb_last_error(), c.field));
    assert_int_equal(sb_world_set_def(w, &def), SB_ERR_INVALID);
    if (!std::strstr(sb_last_error(), c.field)) fail_msg("%s: %s", c.field, sb_last_error());
  }
  // Past the breaking strain is fine when nothing breaks.
  sb_world_def elastic_only = plastic_def(0.5);
  elastic_only.fracture = 0;
  sb_world* ok = nullptr;
  SB_CHECK(sb_world_create(&elastic_only, &ok));
  sb_world_destroy(ok);
  std::vector<double> rest = rest_lengths(w);
  assert_int_equal(sb_world_set_rest_lengths(w, rest.data(), int32_t(rest.size()) - 1),
                   SB_ERR_RANGE);
  assert_non_null(std::strstr(sb_last_error(), "spring_count"));
  for (double bad : {0.0, -0.01, double(NAN), double(INFINITY)}) {
    std::vector<double> r = rest;
    r[17] = bad;
    assert_int_equal(sb_world_set_rest_lengths(w, r.data(), int32_t(r.size())), SB_ERR_INVALID);
    assert_non_null(std::strstr(sb_last_error(), "rest_lengths[17]"));
  }
  assert_int_equal(sb_world_set_rest_lengths(w, nullptr, int32_t(rest.size())), SB_ERR_NULL);
  assert_true(sbt::hash(w) == h);
  assert_true(rest_lengths(w) == rest);
  sb_world_destroy(w);
}

}  // namespace

int main() {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(dent_stays),
      cmocka_unit_test(elastic_recovers),
      cmocka_unit_test(flow_keeps_mass_and_momentum),
      cmocka_unit_test(rollback_and_snapshot_carry_rest_lengths),
      cmocka_unit_test(split_copies_keep_rest_lengths),
      cmocka_unit_test(bad_plasticity),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
