// Sleeping: quiet nodes far from tools stop being integrated, springs between sleepers are
// skipped, and tools, forces and state changes wake them.
#include "core/sleep.hpp"
#include "physics/springs.hpp"
#include "support.hpp"

namespace {
sb_stats stats_of(const sb_world* w) {
  sb_stats s;
  SB_CHECK(sb_world_get_stats(w, &s));
  return s;
}
sb_world* resting_block(double sleep_speed) {
  sb_world_def def = sb_default_world_def();
  def.sleep_speed = sleep_speed;
  def.fracture = 0;
  return sbt::paper_world(def);
}
}  // namespace

static void test_sleep_off_by_default(void**) {
  sb_world* w = resting_block(0);
  SB_CHECK(sb_world_step(w, 50));
  const sb_stats s = stats_of(w);
  assert_int_equal(s.sleeping_nodes, 0);
  // Sleeping off, the force pass takes every spring (none is skipped, not even the 320 among
  // the anchored bottom nodes, whose list would have to be rebuilt at every split).
  assert_int_equal(s.active_springs, 3625);
  sb_world_destroy(w);
}

// A block at rest falls asleep after sleep_time (0.1 s: 10 steps) of quiet and then costs no spring
// work; the state does not move while it sleeps.
static void test_resting_block_sleeps(void**) {
  sb_world* w = resting_block(1e-4);
  SB_CHECK(sb_world_step(w, 9));
  assert_int_equal(stats_of(w).sleeping_nodes, 0);  // 10 quiet steps are needed
  SB_CHECK(sb_world_step(w, 2));
  sb_stats s = stats_of(w);
  assert_int_equal(s.sleeping_nodes, 726 - 121);  // every free node
  SB_CHECK(sb_world_step(w, 1));                  // the next force pass skips every spring
  s = stats_of(w);
  assert_int_equal(s.active_springs, 0);
  // Positions and velocities (the hash covers time as well, which goes on).
  std::vector<double> x0(3 * 726), v0(3 * 726), x1(3 * 726), v1(3 * 726);
  SB_CHECK(sb_world_get_positions(w, x0.data(), 726));
  SB_CHECK(sb_world_get_velocities(w, v0.data(), 726));
  SB_CHECK(sb_world_step(w, 20));
  SB_CHECK(sb_world_get_positions(w, x1.data(), 726));
  SB_CHECK(sb_world_get_velocities(w, v1.data(), 726));
  assert_true(x0 == x1 && v0 == v1);
  sb_world_destroy(w);
}

// A tool coming near wakes the nodes around it, and they press back on it as without sleeping.
// With two substeps too (each substep's force pass over the awake set starts from zero force).
static void tool_wakes_and_force_matches(int32_t substeps,
                                         sb_integrator integrator = SB_INTEGRATOR_EXPONENTIAL) {
  double force[2];
  for (int run = 0; run < 2; ++run) {
    sb_world* w = resting_block(run ? 1e-4 : 0);
    if (substeps > 1 || integrator != SB_INTEGRATOR_EXPONENTIAL) {
      sb_world_def def;
      SB_CHECK(sb_world_get_def(w, &def));
      def.substeps = substeps;
      def.integrator = integrator;
      SB_CHECK(sb_world_set_def(w, &def));
    }
    SB_CHECK(sb_world_step(w, 20));
    sb_tool_def t = sb_default_tool_def();
    t.pose.position[0] = 0.05, t.pose.position[1] = 0.05, t.pose.position[2] = 0.09;
    int32_t id;
    SB_CHECK(sb_tool_create(w, &t, &id));
    for (int k = 1; k <= 200; ++k) {
      sb_pose p = t.pose;
      p.position[2] = 0.09 - 0.025 * std::min(1.0, k / 100.0);  // 5 mm deep, then held
      SB_CHECK(sb_tool_set_pose(w, id, &p));
      SB_CHECK(sb_world_step(w, 1));
      if (run && k == 1) assert_true(stats_of(w).sleeping_nodes > 0);
    }
    const sb_stats s = stats_of(w);
    if (run) {
      std::printf("sleeping while held: %d nodes, %d of %d springs active\n", s.sleeping_nodes,
                  s.active_springs, 3625);
      assert_true(s.sleeping_nodes < 726 - 121);  // the region under the tool woke up
      assert_true(s.sleeping_nodes > 0);          // far corners sleep on
    }
    double f[3];
    SB_CHECK(sb_tool_get_wrench(w, id, f, nullptr, nullptr));
    force[run] = f[2];
    sb_world_destroy(w);
  }
  std::printf("held force, %s, %d substep(s): awake %.5f N, with sleeping %.5f N\n",
              sb_integrator_name(integrator), substeps, force[0], force[1]);
  assert_true(force[0] > 0.1);
  assert_true(std::fabs(force[1] - force[0]) < 0.05 * force[0]);
}

static void test_tool_wakes_and_force_matches(void**) {
  tool_wakes_and_force_matches(1);
  tool_wakes_and_force_matches(2);
  tool_wakes_and_force_matches(1, SB_INTEGRATOR_IMPLICIT_EULER);
}

// The pass over the awake set with every node awake is the pass over every node up to the order
// of the sums, substeps included (each substep's force pass starts from zero force), the implicit
// solve too: a press with two substeps, sleeping on at a speed nothing falls below, the awake pass
// forced, ends where the same press with sleeping off ends, within rounding (18 steps: before the
// first judgement of whether sleeping pays, at twice sleep_time, would suspend it).
static void awake_pass_matches(sb_integrator integrator, int32_t substeps) {
  std::vector<double> x[2];
  const double before = sb::sleep_awake_pass_share(1.0);
  for (int run = 0; run < 2; ++run) {
    sb_world_def def = sb_default_world_def();
    def.fracture = 0;
    def.substeps = substeps;
    def.integrator = integrator;
    def.sleep_speed = run ? 1e-12 : 0;
    sb_world* w = sbt::paper_world(def);
    sb_tool_def t = sb_default_tool_def();
    t.pose.position[0] = 0.05, t.pose.position[1] = 0.05, t.pose.position[2] = 0.07;
    int32_t id;
    SB_CHECK(sb_tool_create(w, &t, &id));
    for (int k = 1; k <= 18; ++k) {
      sb_pose p = t.pose;
      p.position[2] = 0.062 - 0.0002 * k;
      SB_CHECK(sb_tool_set_pose(w, id, &p));
      SB_CHECK(sb_world_step(w, 1));
      if (run) assert_true(w->awake_pass && w->sleeping == 0);
    }
    x[run].assign(w->pos(), w->pos() + 3 * w->topo.node_count);
    sb_world_destroy(w);
  }
  sb::sleep_awake_pass_share(before);
  double worst = 0;
  for (size_t i = 0; i < x[0].size(); ++i) worst = std::max(worst, std::fabs(x[1][i] - x[0][i]));
  std::printf("awake pass against every node, %s, %d substep(s): largest difference %.3e m\n",
              sb_integrator_name(integrator), substeps, worst);
  assert_true(worst < 1e-12);
}

static void test_awake_pass_matches_with_substeps(void**) {
  awake_pass_matches(SB_INTEGRATOR_EXPONENTIAL, 2);
  // the implicit solve over the awake nodes and listed springs: the same system, summed in
  // another order
  awake_pass_matches(SB_INTEGRATOR_IMPLICIT_EULER, 1);
  awake_pass_matches(SB_INTEGRATOR_IMPLICIT_EULER, 2);
}

// The same with a thin blade (contact by tet push-out, which walks the awake nodes' tets with
// the pass over the awake set): the held force is near the one without sleeping, and no free
// node is left inside the blade.
static void test_blade_force_matches(void**) {
  double force[2];
  for (int run = 0; run < 2; ++run) {
    // a 20 x 20 x 10 block, so that the blade's neighbourhood is a small part of it
    sb_world_def def = sb_default_world_def();
    def.sleep_speed = run ? 1e-4 : 0;
    def.fracture = 0;
    sb_world* w;
    SB_CHECK(sb_world_create(&def, &w));
    sb_box_def box = sb_default_box_def();
    box.cells[0] = box.cells[1] = 20, box.cells[2] = 10;
    SB_CHECK(sb_world_add_box(w, &box));
    const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
    SB_CHECK(sb_world_anchor_region(w, lo, hi, nullptr));
    SB_CHECK(sb_world_step(w, 20));
    sb_tool_def t = sb_default_tool_def();
    t.shape = SB_TOOL_BOX;
    t.half_extents[0] = 0.001, t.half_extents[1] = 0.015, t.half_extents[2] = 0.01;
    t.pose.position[0] = 0.095, t.pose.position[1] = 0.1, t.pose.position[2] = 0.115;
    int32_t id;
    SB_CHECK(sb_tool_create(w, &t, &id));
    int32_t awake_passes = 0;
    for (int k = 1; k <= 200; ++k) {
      sb_pose p = t.pose;
      p.position[2] = 0.115 - 0.02 * std::min(1.0, k / 100.0);  // 5 mm deep, then held
      SB_CHECK(sb_tool_set_pose(w, id, &p));
      SB_CHECK(sb_world_step(w, 1));
      awake_passes += w->awake_pass;
    }
    if (run)
      std::printf("%d of 200 steps over the awake set, %d asleep\n", awake_passes, w->sleeping);
    if (run) assert_true(awake_passes > 150);
    for (int32_t i = 0; i < w->topo.node_count; ++i) {
      if (w->fixed[size_t(i)]) continue;
      const double* x = w->pos() + 3 * i;
      const bool inside = std::fabs(x[0] - 0.095) < 0.001 - 1e-6 &&
                          std::fabs(x[1] - 0.1) < 0.015 - 1e-6 && std::fabs(x[2] - 0.095) < 0.01;
      assert_false(inside);
    }
    double f[3];
    SB_CHECK(sb_tool_get_wrench(w, id, f, nullptr, nullptr));
    force[run] = f[2];
    sb_world_destroy(w);
  }
  std::printf("held blade force: awake %.5f N, with sleeping %.5f N\n", force[0], force[1]);
  assert_true(force[0] > 0.05);
  // 4.8 % measured (0.6 % for the sphere): the blade's 2 cm long edge presses a wider region,
  // whose far sleepers are held (the same with the push-out over every node)
  assert_true(std::fabs(force[1] - force[0]) < 0.08 * force[0]);
}

static void test_state_change_wakes_all(void**) {
  sb_world* w = resting_block(1e-4);
  SB_CHECK(sb_world_step(w, 15));
  assert_true(stats_of(w).sleeping_nodes > 0);
  std::vector<double> x(726 * 3);
  SB_CHECK(sb_world_get_positions(w, x.data(), 726));
  x[3 * 725 + 2] += 0.002;  // lift the top corner
  SB_CHECK(sb_world_set_state(w, x.data(), nullptr, 726));
  assert_int_equal(stats_of(w).sleeping_nodes, 0);
  SB_CHECK(sb_world_step(w, 1));
  SB_CHECK(sb_world_get_positions(w, x.data(), 726));
  assert_true(x[3 * 725 + 2] < 0.05 + 0.002);  // it moves back: it was not asleep
  sb_world_def def;
  SB_CHECK(sb_world_get_def(w, &def));
  def.sleep_time = 0;
  assert_int_equal(sb_world_set_def(w, &def), SB_ERR_INVALID);
  def.sleep_time = 0.05;
  def.sleep_speed = -1;
  assert_int_equal(sb_world_set_def(w, &def), SB_ERR_INVALID);
  sb_world_destroy(w);
}

// Sleeping is a matter of time, not of steps: at a tiny dt a body still moving is not frozen
// (a stretched free tet must relax as it does with sleeping off).
static void test_sleep_independent_of_dt(void**) {
  double r[2];
  for (int run = 0; run < 2; ++run) {
    sb_world_def def = sb_default_world_def();
    def.dt = 0.04 / 32768;
    def.fracture = 0;
    def.sleep_speed = run ? 1e-4 : 0;
    sb_world* w;
    SB_CHECK(sb_world_create(&def, &w));
    const double pos[] = {0, 0, 0, 0.011, 0, 0, 0, 0.011, 0, 0, 0, 0.011};  // 10 % stretched
    const double rest[] = {0, 0, 0, 0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01};
    const int32_t tet[] = {0, 1, 2, 3};
    SB_CHECK(sb_world_add_mesh(w, rest, 4, tet, 1));
    SB_CHECK(sb_world_set_state(w, pos, nullptr, 4));
    SB_CHECK(sb_world_step(w, 6554));  // 8 ms
    double x[12];
    SB_CHECK(sb_world_get_positions(w, x, 4));
    r[run] = x[3];
    sb_world_destroy(w);
  }
  std::printf("node 1 after 8 ms: x = %.6e (awake) %.6e (sleeping on)\n", r[0], r[1]);
  assert_true(r[0] < 0.011 - 3e-5);  // it moved (by 57 um)
  assert_true(std::fabs(r[1] - r[0]) < 1e-6);
}

// The awake set and the sleepers' grid follow the flags exactly, and the awake pass's lists are
// exactly the springs with an awake or border end (each once) and the tets with an awake corner,
// through a fracturing press with nodes falling asleep and waking all along.
static int32_t kept_lists = 0;  // checks that found the lists kept from an earlier step
static void check_awake_lists(sb_world* w) {
  const sb::Topology& t = w->topo;
  int32_t awake = 0;
  for (int32_t i = 0; i < t.node_count; ++i) {
    const bool is_awake = !w->fixed[size_t(i)];
    awake += is_awake;
    const int32_t slot = w->awake_slot[size_t(i)];
    assert_int_equal(slot >= 0, is_awake);
    if (slot >= 0) assert_int_equal(w->awake[size_t(slot)], i);
    assert_int_equal(w->grid_cell[size_t(i)] >= 0, w->asleep[size_t(i)]);
  }
  assert_int_equal(awake, w->awake_count);
  int32_t binned = 0;
  for (size_t c = 0; c < w->grid_head.size(); ++c)
    for (int32_t i = w->grid_head[c]; i >= 0; i = w->grid_next[size_t(i)]) {
      assert_int_equal(w->grid_cell[size_t(i)], int32_t(c));
      ++binned;
    }
  assert_int_equal(binned, w->sleeping);
  // Lists kept across steps (nodes fallen asleep since still listed, border sleepers woken since
  // appended) hold every spring and tet the next step needs, each once.
  if (w->gathered_awake == w->awake_version && w->gathered_topology == w->topology_version) {
    std::vector<int32_t> seen(size_t(t.spring_count), 0), seen_tet(size_t(t.tet_count), 0);
    for (int32_t j = 0; j < w->active_count; ++j) ++seen[size_t(w->active_ids[size_t(j)])];
    for (int32_t j = 0; j < w->active_tet_count; ++j)
      ++seen_tet[size_t(w->active_tet_ids[size_t(j)])];
    for (int32_t s = 0; s < t.spring_count; ++s) {
      assert_true(seen[size_t(s)] <= 1);
      if (!w->fixed[size_t(t.spring_nodes[size_t(2 * s)])] ||
          !w->fixed[size_t(t.spring_nodes[size_t(2 * s + 1)])])
        assert_int_equal(seen[size_t(s)], 1);
    }
    for (int32_t e = 0; e < t.tet_count; ++e) {
      assert_true(seen_tet[size_t(e)] <= 1);
      const int32_t* c = &t.tet_nodes[size_t(4 * e)];
      if (!w->fixed[size_t(c[0])] || !w->fixed[size_t(c[1])] || !w->fixed[size_t(c[2])] ||
          !w->fixed[size_t(c[3])])
        assert_int_equal(seen_tet[size_t(e)], 1);
    }
    ++kept_lists;
  }
  // The lists gathered now, against a pass over the whole mesh.
  sb::sleep_forget_lists(w);
  sb::sleep_gather_awake(w);
  std::vector<uint8_t> border(size_t(t.node_count), 0);
  for (int32_t s = 0; s < t.spring_count; ++s) {
    const int32_t a = t.spring_nodes[size_t(2 * s)], b = t.spring_nodes[size_t(2 * s + 1)];
    if (w->asleep[size_t(a)] && !w->fixed[size_t(b)]) border[size_t(a)] = 1;
    if (w->asleep[size_t(b)] && !w->fixed[size_t(a)]) border[size_t(b)] = 1;
  }
  std::multiset<int32_t> want, got;
  for (int32_t s = 0; s < t.spring_count; ++s) {
    const int32_t a = t.spring_nodes[size_t(2 * s)], b = t.spring_nodes[size_t(2 * s + 1)];
    if (!w->fixed[size_t(a)] || !w->fixed[size_t(b)] || border[size_t(a)] || border[size_t(b)])
      want.insert(s);
  }
  for (int32_t j = 0; j < w->active_count; ++j) {
    const int32_t s = w->active_ids[size_t(j)];
    got.insert(s);
    assert_int_equal(w->active_ends[size_t(2 * j)], t.spring_nodes[size_t(2 * s)]);
    assert_int_equal(w->active_ends[size_t(2 * j + 1)], t.spring_nodes[size_t(2 * s + 1)]);
    assert_true(w->active_rest[size_t(j)] == t.spring_rest[size_t(s)]);
  }
  assert_true(want == got);
  int32_t tets = 0;
  for (int32_t e = 0; e < t.tet_count; ++e) {
    const int32_t* c = &t.tet_nodes[size_t(4 * e)];
    tets += !w->fixed[size_t(c[0])] || !w->fixed[size_t(c[1])] || !w->fixed[size_t(c[2])] ||
            !w->fixed[size_t(c[3])];
  }
  assert_int_equal(w->active_tet_count, tets);
  int32_t nb = 0;
  for (int32_t i = 0; i < t.node_count; ++i) nb += border[size_t(i)];
  assert_int_equal(w->border_count, nb);
}

static void test_awake_lists_follow_the_flags(void**) {
  const double share = sb::sleep_awake_pass_share(1.0);  // the awake pass at every step
  sb_world_def def = sb_default_world_def();
  def.sleep_speed = 1e-3;
  sb_world* w = sbt::paper_world(def);
  int32_t most_asleep = 0, changes = 0, last = 0;
  sb_tool_def td = sb_default_tool_def();
  td.pose.position[0] = 0.05, td.pose.position[1] = 0.05, td.pose.position[2] = 0.07;
  int32_t id;
  SB_CHECK(sb_tool_create(w, &td, &id));
  for (int k = 0; k < 260; ++k) {
    sb_pose p = td.pose;
    p.position[2] = 0.07 - 0.0002 * std::min(k, 150);
    p.position[0] = 0.05 + 0.00005 * k;
    SB_CHECK(sb_tool_set_pose(w, id, &p));
    SB_CHECK(sb_world_step(w, 1));
    check_awake_lists(w);
    most_asleep = std::max(most_asleep, w->sleeping);
    changes += w->sleeping != last;
    last = w->sleeping;
  }
  sb_stats s = stats_of(w);
  std::printf("press: %lld splits, up to %d asleep, %d steps changed the sleepers, %d kept lists\n",
              (long long)s.splits_total, most_asleep, changes, kept_lists);
  assert_true(kept_lists > 20);
  assert_true(s.splits_total > 0);
  assert_true(most_asleep > 300);
  assert_true(changes > 20);
  sbt::check_topology(w);
  sb_world_destroy(w);
  sb::sleep_awake_pass_share(share);
}

// A push from an awake neighbour: freeing the anchored bottom of a sleeping block that carries
// its weight (k = 3000, the README's self-supporting block), the freed nodes fall. After every
// step, no sleeper next to a node that moved faster than sleep_speed in it feels a spring force
// that would speed it past sleep_speed within sleep_time (it was woken for the next step), the
// wake spreads through the block, and the block falls as it does without sleeping.
static void test_neighbour_push_wakes(void**) {
  double z[2], z0[2];
  auto mean_z = [](const sb_world* w) {
    double m = 0;
    for (int32_t i = 0; i < 726; ++i) m += w->pos()[3 * i + 2] / 726;
    return m;
  };
  for (int run = 0; run < 2; ++run) {
    sb_world_def def = sb_default_world_def();
    def.fracture = 0;
    def.spring_k = 3000;
    def.dt = 0.001;
    def.gravity[2] = -9.81;
    def.sleep_speed = run ? 3e-4 : 0;  // a third of the sinking speed
    sb_world* w = sbt::paper_world(def);
    SB_CHECK(sb_world_step(w, 800));
    if (run) assert_true(w->sleeping > 500);
    z0[run] = mean_z(w);
    for (int32_t i = 0; i < 726; ++i)
      if (w->anchored[size_t(i)]) SB_CHECK(sb_world_anchor_node(w, i, 0));
    const sb::Topology& t = w->topo;
    int32_t checked = 0;
    for (int k = 0; k < 100; ++k) {
      std::vector<double> before(w->pos(), w->pos() + 3 * 726);
      SB_CHECK(sb_world_step(w, 1));
      if (!run) continue;
      const double* x = w->pos();
      for (int32_t a = 0; a < 726; ++a) {
        double d2 = 0;
        for (int d = 0; d < 3; ++d) d2 += std::pow(x[3 * a + d] - before[size_t(3 * a + d)], 2);
        if (w->asleep[size_t(a)] || !(d2 > std::pow(def.sleep_speed * def.dt, 2))) continue;
        for (int32_t e = t.node_first_end[size_t(a)]; e >= 0; e = t.end_next[size_t(e)]) {
          const int32_t o = t.spring_nodes[size_t(e ^ 1)];
          if (!w->asleep[size_t(o)]) continue;
          double f[3];
          sb::node_spring_force(t, x, o, f);
          f[2] += w->mass[size_t(o)] * def.gravity[2];
          const double g =
              def.sleep_time / (w->mass[size_t(o)] + def.sleep_time * w->damping[size_t(o)]);
          assert_true(g * std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]) < def.sleep_speed);
          ++checked;
        }
      }
    }
    z[run] = mean_z(w);
    if (run) {
      std::printf("%d sleepers next to moving nodes checked; %d asleep after 0.1 s\n", checked,
                  w->sleeping);
      assert_true(checked > 100);
      assert_int_equal(w->sleeping, 0);  // falling: nothing is quiet
    }
    sb_world_destroy(w);
  }
  // (heavily damped: it sinks at about m g / c = 0.9 mm/s)
  std::printf("mean height fell in 0.1 s by %.3e m (awake), %.3e m (sleeping on)\n", z0[0] - z[0],
              z0[1] - z[1]);
  assert_true(z0[0] - z[0] > 5e-5);
  // Sleepers wake only once pushed past sleep_speed, a third of the speed here: 2.6 % behind
  // (20 % with sleep_speed at the sinking speed itself).
  assert_true(std::fabs((z0[1] - z[1]) - (z0[0] - z[0])) < 0.05 * (z0[0] - z[0]));
}

// Sleeping that does not pay is suspended, and engages again when the body calms: the paper's
// sphere scene (sleep_speed 1e-3) first puts most of the block to sleep; the crater then wakes
// so much that the force pass's lists hold more than kSleepSuspendSpringShare of the springs,
// and every node wakes (held still, nothing added to the energy) with the step over every node.
// Once the sphere has left, the block comes to rest and sleeps again, for good (no second
// suspension), and the hold before it re-engages is at least twice sleep_time.
static void test_suspended_when_it_does_not_pay(void**) {
  sb_world_def def = sb_default_world_def();
  def.sleep_speed = 1e-3;
  sb_world* w = sbt::paper_world(def);
  sb_tool_def tool = sb_default_tool_def();
  tool.pose.position[0] = 0.05, tool.pose.position[1] = 0.05, tool.pose.position[2] = 0.08;
  int32_t id = -1;
  SB_CHECK(sb_tool_create(w, &tool, &id));
  int32_t most_asleep = 0, suspended_at = -1;
  for (int step = 1; step <= 300; ++step) {
    sb_pose pose = tool.pose;
    pose.position[2] = 0.08 - 0.0002 * step;
    SB_CHECK(sb_tool_set_pose(w, id, &pose));
    const std::vector<uint8_t> asleep_before(w->asleep.begin(),
                                             w->asleep.begin() + w->topo.node_count);
    SB_CHECK(sb_world_step(w, 1));
    most_asleep = std::max(most_asleep, w->sleeping);
    if (suspended_at < 0 && w->sleep_suspended) {
      suspended_at = step;
      // the sleepers woke at rest: the suspension adds no kinetic energy
      for (size_t i = 0; i < asleep_before.size(); ++i)
        if (asleep_before[i])
          for (int d = 0; d < 3; ++d) assert_true(w->vel()[3 * i + size_t(d)] == 0.0);
      // the step that suspends: the lists held too many springs
      assert_true(double(w->force_pass_springs) >
                  sb::kSleepSuspendSpringShare * double(w->topo.spring_count));
      assert_int_equal(w->sleeping, 0);
      int32_t anchored = 0;
      for (int32_t i = 0; i < w->topo.node_count; ++i) anchored += w->anchored[size_t(i)];
      assert_int_equal(w->awake_count, w->topo.node_count - anchored);  // every free node
    }
    if (w->sleep_suspended) {
      assert_false(sb::sleep_use_awake_pass(w));
      assert_int_equal(w->sleeping, 0);
    }
  }
  std::printf("suspended at step %d (up to %d asleep before)\n", suspended_at, most_asleep);
  assert_true(most_asleep > 500);
  assert_true(suspended_at > 100);
  assert_true(w->sleep_suspended);
  // The sphere leaves; the block comes to rest and sleeps again.
  sb_pose away = tool.pose;
  away.position[2] = 0.5;
  SB_CHECK(sb_tool_set_pose(w, id, &away));
  int32_t engaged_at = -1;
  for (int step = 1; step <= 2000 && engaged_at < 0; ++step) {
    SB_CHECK(sb_world_step(w, 1));
    if (!w->sleep_suspended) engaged_at = step;
  }
  std::printf("engaged again %d steps after the sphere left\n", engaged_at);
  assert_true(engaged_at >= 20);  // at least the hold, twice sleep_time (10 steps)
  for (int step = 0; step < 300; ++step) {
    SB_CHECK(sb_world_step(w, 1));
    assert_false(w->sleep_suspended);
  }
  assert_true(w->sleeping > w->awake_count);
  sb_world_destroy(w);
}

// sb_world_sleep_resting: a block at rest falls asleep at once but for the nodes near a tool,
// the next step computes only their springs and moves nothing else; without sleeping, or
// without a body, the call is refused and changes nothing; under gravity nothing is at rest.
static void test_sleep_resting(void**) {
  sb_world_def def = sb_default_world_def();
  def.fracture = 0;
  sb_world* off = sbt::paper_world(def);
  int32_t count = -1;
  assert_int_equal(sb_world_sleep_resting(off, &count), SB_ERR_STATE);
  assert_non_null(std::strstr(sb_last_error(), "sleep_speed"));
  assert_int_equal(count, -1);
  assert_int_equal(off->sleeping, 0);
  sb_world_destroy(off);
  def.sleep_speed = 1e-4;
  sb_world* empty;
  SB_CHECK(sb_world_create(&def, &empty));
  assert_int_equal(sb_world_sleep_resting(empty, &count), SB_ERR_STATE);
  sb_world_destroy(empty);
  sb_world* w = sbt::paper_world(def);
  sb_tool_def tool = sb_default_tool_def();
  tool.pose.position[0] = 0.0, tool.pose.position[1] = 0.0, tool.pose.position[2] = 0.07;
  int32_t id;
  SB_CHECK(sb_tool_create(w, &tool, &id));  // 2 cm above a corner: a few nodes within reach
  SB_CHECK(sb_world_sleep_resting(w, &count));
  std::printf("%d of %d free nodes asleep at once\n", count, 726 - 121);
  assert_int_equal(count, w->sleeping);
  assert_true(count > 500 && count < 726 - 121);
  for (int32_t i = 0; i < 726; ++i)  // the awake ones are those near the tool
    if (!w->anchored[size_t(i)] && !w->asleep[size_t(i)]) {
      double d2 = 0;
      for (int k = 0; k < 3; ++k) d2 += std::pow(w->pos()[3 * i + k] - tool.pose.position[k], 2);
      assert_true(std::sqrt(d2) < 0.02 + 2 * 0.01 + 1e-9);  // radius + 2 median edges
    }
  std::vector<double> x0(w->pos(), w->pos() + 3 * 726);
  SB_CHECK(sb_world_step(w, 1));
  sb_stats s = stats_of(w);
  assert_true(s.active_springs < 3625 / 4);
  for (int32_t i = 0; i < 3 * 726; ++i) assert_true(w->pos()[i] == x0[size_t(i)]);
  sb_world_destroy(w);
  def.gravity[2] = -9.81;
  sb_world* g = sbt::paper_world(def);
  SB_CHECK(sb_world_sleep_resting(g, &count));
  assert_int_equal(count, 0);
  sb_world_destroy(g);
}

// A tool within sleep_margin: a sleeper within the tool's bounding radius plus the margin of
// the path it sweeps is awake before the step that brings the tool (created there, or jumping
// there from afar), and the first contact's force is the one without sleeping.
static void test_tool_within_margin_wakes(void**) {
  for (int jump = 0; jump < 2; ++jump) {
    double force[2];
    for (int run = 0; run < 2; ++run) {
      sb_world_def def = sb_default_world_def();
      def.fracture = 0;
      def.sleep_speed = run ? 1e-4 : 0;
      def.sleep_margin = 0.015;
      sb_world* w = sbt::paper_world(def);
      SB_CHECK(sb_world_step(w, 15));
      sb_tool_def td = sb_default_tool_def();  // a 1 cm sphere
      td.pose.position[0] = jump ? 0.5 : 0.05, td.pose.position[1] = 0.05;
      td.pose.position[2] = jump ? 0.5 : 0.05 + 0.01 + 0.012;  // 12 mm over the top
      int32_t id;
      SB_CHECK(sb_tool_create(w, &td, &id));
      if (run && !jump) {
        const int32_t before = w->sleeping;
        SB_CHECK(sb_world_step(w, 1));
        std::printf("created 12 mm over the top: %d sleepers woke\n", before - w->sleeping);
        const double reach = 0.01 + 0.015;
        const double* x = w->pos();
        int32_t near = 0;
        for (int32_t i = 0; i < w->topo.node_count; ++i) {
          double d2 = 0;
          for (int d = 0; d < 3; ++d) {
            const double e = x[3 * i + d] - td.pose.position[d];
            d2 += e * e;
          }
          if (d2 <= reach * reach) ++near, assert_int_equal(w->asleep[size_t(i)], 0);
        }
        assert_true(near > 0);
        assert_true(w->sleeping > 0);  // the rest sleeps on
      }
      sb_pose p = td.pose;  // pressed 2 mm into the top in one step
      p.position[0] = 0.05, p.position[2] = 0.05 + 0.01 - 0.002;
      SB_CHECK(sb_tool_set_pose(w, id, &p));
      SB_CHECK(sb_world_step(w, 1));
      double f[3];
      SB_CHECK(sb_tool_get_wrench(w, id, f, nullptr, nullptr));
      force[run] = f[2];
      sb_world_destroy(w);
    }
    std::printf("first contact (%s): %.6f N awake, %.6f N sleeping\n",
                jump ? "jumping in" : "from 12 mm", force[0], force[1]);
    assert_true(force[0] > 0.01);
    assert_true(std::fabs(force[1] - force[0]) < 1e-3 * force[0]);
  }
}

// A split wakes the node split and makes the new one awake at once; their sleeping neighbours
// are border sleepers in the next force pass; mass is kept.
static void test_split_wakes(void**) {
  sb_world* w = resting_block(1e-4);
  SB_CHECK(sb_world_step(w, 15));
  assert_int_equal(w->sleeping, 726 - 121);
  const double m0 = stats_of(w).total_mass;
  const int32_t p = 5 + 11 * (5 + 11 * 2);  // an interior node
  assert_int_equal(w->asleep[size_t(p)], 1);
  const double n[3] = {1, 0.3, 0.2};
  int32_t q = -1;
  SB_CHECK(sb_world_split_node(w, p, n, &q));
  assert_int_equal(w->asleep[size_t(p)], 0);
  assert_int_equal(w->asleep[size_t(q)], 0);
  assert_true(w->awake_slot[size_t(p)] >= 0 && w->awake_slot[size_t(q)] >= 0);
  SB_CHECK(sb_world_step(w, 1));
  assert_true(std::fabs(stats_of(w).total_mass - m0) <= 1e-15 * m0);
  check_awake_lists(w);
  sb_world_destroy(w);
}

// A def change wakes every node (each is judged again by the new parameters).
static void test_def_change_wakes_all(void**) {
  sb_world* w = resting_block(1e-4);
  SB_CHECK(sb_world_step(w, 15));
  assert_true(stats_of(w).sleeping_nodes > 0);
  sb_world_def def;
  SB_CHECK(sb_world_get_def(w, &def));
  def.sleep_time = 0.2;
  SB_CHECK(sb_world_set_def(w, &def));
  assert_int_equal(stats_of(w).sleeping_nodes, 0);
  assert_int_equal(w->awake_count, 726 - 121);
  SB_CHECK(sb_world_step(w, 15));
  assert_int_equal(stats_of(w).sleeping_nodes, 0);  // 20 quiet steps are needed now
  SB_CHECK(sb_world_step(w, 6));
  assert_int_equal(stats_of(w).sleeping_nodes, 726 - 121);
  sb_world_destroy(w);
}

// Falling asleep and waking neither add energy nor make momentum: a free, strained block in
// zero gravity relaxes with nodes sleeping and waking; its energy never grows from one step
// to the next (as without sleeping), and its momentum stays within what the sleepers can have
// taken: their speed below sleep_speed when they fell asleep, and the force on them (below
// what would speed them past sleep_speed within sleep_time) while held.
static void test_transitions_conserve(void**) {
  const double thr = 2e-3;
  for (int run = 0; run < 2; ++run) {
    sb_world_def def = sb_default_world_def();
    def.gravity[2] = 0;
    def.fracture = 0;
    def.sleep_speed = run ? thr : 0;
    sb_world* w = sbt::paper_world(def, false);
    std::vector<double> x(3 * 726);
    SB_CHECK(sb_world_get_positions(w, x.data(), 726));
    sbt::Rng rng(7);
    for (int32_t i = 0; i < 726; ++i)
      if (x[size_t(3 * i + 2)] > 0.04) x[size_t(3 * i)] += rng.range(-1e-3, 1e-3);  // top layer
    SB_CHECK(sb_world_set_state(w, x.data(), nullptr, 726));
    sb_stats s = stats_of(w);
    double e_last = s.kinetic_energy + s.elastic_energy, bound = 0;
    const double m = w->mass[0], c = w->damping[0], tau = def.sleep_time, h = def.dt;
    int32_t transitions = 0, last = 0;
    for (int k = 0; k < 400; ++k) {
      SB_CHECK(sb_world_step(w, 1));
      s = stats_of(w);
      const double e = s.kinetic_energy + s.elastic_energy;
      assert_true(e <= e_last * (1 + 1e-12));
      e_last = e;
      const int32_t fell = std::max(0, s.sleeping_nodes - last);
      transitions += s.sleeping_nodes != last;
      last = s.sleeping_nodes;
      bound += fell * m * thr + s.sleeping_nodes * h * thr * (m + tau * c) / tau;
      const double p = std::sqrt(s.momentum[0] * s.momentum[0] + s.momentum[1] * s.momentum[1] +
                                 s.momentum[2] * s.momentum[2]);
      assert_true(p <= bound + 1e-12);
    }
    if (run) {
      std::printf("free block: %d steps changed the sleepers, %d asleep at the end\n", transitions,
                  s.sleeping_nodes);
      assert_true(transitions > 5);
      assert_true(s.sleeping_nodes > 0);
    }
    sb_world_destroy(w);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_sleep_off_by_default),
      cmocka_unit_test(test_resting_block_sleeps),
      cmocka_unit_test(test_tool_wakes_and_force_matches),
      cmocka_unit_test(test_awake_pass_matches_with_substeps),
      cmocka_unit_test(test_blade_force_matches),
      cmocka_unit_test(test_state_change_wakes_all),
      cmocka_unit_test(test_sleep_independent_of_dt),
      cmocka_unit_test(test_awake_lists_follow_the_flags),
      cmocka_unit_test(test_neighbour_push_wakes),
      cmocka_unit_test(test_suspended_when_it_does_not_pay),
      cmocka_unit_test(test_sleep_resting),
      cmocka_unit_test(test_tool_within_margin_wakes),
      cmocka_unit_test(test_split_wakes),
      cmocka_unit_test(test_def_change_wakes_all),
      cmocka_unit_test(test_transitions_conserve),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
