// The inversion guard's blocks (physics/springs.hpp, GuardBlocks): a block of tets is passed over
// only when a bound proves the guard would flag none of its tets, so a world steps to the same
// bits with the bound as without it, through presses, splits, cuts, a node moved by hand and
// any thread count; the bound itself holds for random tets moved at random; and it does pass
// over most of a body at rest.
#include <random>

#include "physics/springs.hpp"
#include "support.hpp"

namespace {

// Two copies of one scene, stepped in lockstep, the first with the bound and the second
// without it (the switch is process-wide, so it is set before each step).
struct Pair {
  sb_world* on;
  sb_world* off;
  void step() {
    sb::guard_block_bounds(true);
    SB_CHECK(sb_world_step(on, 1));
    sb::guard_block_bounds(false);
    SB_CHECK(sb_world_step(off, 1));
    sb::guard_block_bounds(true);
  }
  // The default sphere over the block's middle, lowered 0.2 mm a step for `lower` steps and
  // moved along x by `drift` a step, in both worlds, each step compared; after(k) after each.
  template <class After>
  void press(int steps, int lower, double drift, After after) {
    sb_tool_def t = sb_default_tool_def();
    t.pose.position[0] = 0.05, t.pose.position[1] = 0.05, t.pose.position[2] = 0.05 + t.radius;
    int32_t a = -1, b = -1;
    SB_CHECK(sb_tool_create(on, &t, &a));
    SB_CHECK(sb_tool_create(off, &t, &b));
    for (int k = 1; k <= steps; ++k) {
      sb_pose pose = t.pose;
      pose.position[2] -= 0.0002 * std::min(k, lower);
      pose.position[0] += drift * k;
      SB_CHECK(sb_tool_set_pose(on, a, &pose));
      SB_CHECK(sb_tool_set_pose(off, b, &pose));
      step();
      assert_same();
      after(k);
    }
  }
  void assert_same() const {
    assert_true(sbt::hash(on) == sbt::hash(off));
    const size_t n3 = 3 * size_t(on->topo.node_count);
    assert_int_equal(on->topo.node_count, off->topo.node_count);
    assert_memory_equal(on->f.data(), off->f.data(), sizeof(double) * n3);
  }
};

int64_t blocks_passed_over(const sb_world* w) {
  return w->guard_blocks.skipped_blocks;
}

int64_t blocks_looked_at(const sb_world* w) {
  return w->guard_blocks.exact_blocks;
}

}  // namespace

// The scripted press that fractures the paper block, with and without the bound, on one thread
// and on two: the same state and forces after every step, and the bound passes over blocks.
static void test_press_same_bits(void**) {
  for (int threads = 1; threads <= 2; ++threads) {
    sb_world_def def = sb_default_world_def();
    def.fracture = 1;
    def.threads = threads;
    Pair p{sbt::paper_world(def), sbt::paper_world(def)};
    p.press(300, 120, 0.00005, [](int) {});
    sb_counts c;
    SB_CHECK(sb_world_get_counts(p.on, &c));
    assert_true(c.nodes > 726);  // it split
    // Blocks away from the sphere are passed over, those it keeps moving are looked at
    // (measured: 30 % passed over in this press, which moves the whole time; 86 % in the bench
    // programs' press held at its depth).
    const double passed = double(blocks_passed_over(p.on)) /
                          double(blocks_passed_over(p.on) + blocks_looked_at(p.on));
    print_message("threads %d: %.1f %% of the blocks passed over\n", threads, 100 * passed);
    assert_true(passed > 0.2);
    assert_int_equal(blocks_passed_over(p.off), 0);
    sb_world_destroy(p.on);
    sb_world_destroy(p.off);
  }
}

// With sleeping, steps over every node (the bound) alternate with steps over the awake set
// (every listed tet's determinant): the same bits as without the bound, where the awake-set
// pass runs a few steps (3e-5 m/s) and most of them (1e-3).
static void test_sleeping_same_bits(void**) {
  for (double speed : {3e-5, 1e-3}) {
    sb_world_def def = sb_default_world_def();
    def.fracture = 1;
    def.sleep_speed = speed;
    Pair p{sbt::paper_world(def), sbt::paper_world(def)};
    int awake_passes = 0;
    p.press(400, 90, 0.0, [&](int) { awake_passes += p.on->awake_pass; });
    print_message("sleep_speed %g: %d awake-set passes, %lld blocks passed over\n", speed,
                  awake_passes, (long long)blocks_passed_over(p.on));
    assert_true(awake_passes > 20);  // (measured: 25 at 3e-5, 390 at 1e-3)
    assert_true(blocks_passed_over(p.on) > 0);
    sb_world_destroy(p.on);
    sb_world_destroy(p.off);
  }
}

// A body at rest: after the first exact look every block is passed over. Then one node far from
// everything is moved by hand (sb_world_set_state) into its tets, deep enough for eq. 6: the
// next step looks at its block and the guard pushes, as without the bound.
static void test_node_moved_by_hand(void**) {
  Pair p{sbt::paper_world(), sbt::paper_world()};
  for (int k = 0; k < 80; ++k) p.step();
  const int64_t before = blocks_passed_over(p.on);
  const int32_t blocks = (p.on->topo.tet_count + sb::kTetBlock - 1) / sb::kTetBlock;
  p.step();
  assert_int_equal(blocks_passed_over(p.on) - before, blocks);  // all of them, at rest
  p.assert_same();
  // The top corner node at (0.1, 0.1, 0.05), pushed 9 mm down and in: its corner tet is
  // squashed past guard_distance of its height.
  sb_counts c;
  SB_CHECK(sb_world_get_counts(p.on, &c));
  std::vector<double> x(size_t(3 * c.nodes)), v(size_t(3 * c.nodes), 0.0);
  SB_CHECK(sb_world_get_positions(p.on, x.data(), c.nodes));
  int32_t corner = -1;
  for (int32_t i = 0; i < c.nodes; ++i)
    if (std::fabs(x[size_t(3 * i)] - 0.1) < 1e-9 && std::fabs(x[size_t(3 * i + 1)] - 0.1) < 1e-9 &&
        std::fabs(x[size_t(3 * i + 2)] - 0.05) < 1e-6)
      corner = i;
  assert_true(corner >= 0);
  for (int d = 0; d < 3; ++d) x[size_t(3 * corner + d)] -= 0.009;
  SB_CHECK(sb_world_set_state(p.on, x.data(), v.data(), c.nodes));
  SB_CHECK(sb_world_set_state(p.off, x.data(), v.data(), c.nodes));
  // The same move without the guard gives other forces: the guard acts in this step.
  sb_world_def nog = sb_default_world_def();
  nog.inversion_guard = 0;
  sb_world* bare = sbt::paper_world(nog);
  SB_CHECK(sb_world_set_state(bare, x.data(), v.data(), c.nodes));
  SB_CHECK(sb_world_step(bare, 1));
  const int64_t looked = blocks_looked_at(p.on);
  p.step();
  p.assert_same();
  assert_true(blocks_looked_at(p.on) > looked);
  const double* fo = p.on->f.data();
  const double* fb = bare->f.data();
  double most = 0;
  for (int d = 0; d < 3; ++d)
    most = std::max(most, std::fabs(fo[3 * corner + d] - fb[3 * corner + d]));
  assert_true(most > 1e-3);  // N: eq. 6's push on the squashed corner
  for (int k = 0; k < 50; ++k) p.step();
  p.assert_same();
  sb_world_destroy(bare);
  sb_world_destroy(p.on);
  sb_world_destroy(p.off);
}

// Cuts append tets (a new epoch, the blocks from the first changed one listed again): a plane
// cut and the fracture_cuts press keep the bits too.
static void test_cuts_same_bits(void**) {
  sb_world_def def = sb_default_world_def();
  def.fracture = 1;
  def.fracture_cuts = 1;
  Pair p{sbt::paper_world(def), sbt::paper_world(def)};
  for (int k = 0; k < 70; ++k) p.step();
  const double point[3] = {0.0437, 0.05, 0.05}, normal[3] = {1, 0, 0};
  SB_CHECK(sb_world_cut_plane(p.on, point, normal, nullptr));
  SB_CHECK(sb_world_cut_plane(p.off, point, normal, nullptr));
  for (int k = 0; k < 20; ++k) p.step();
  p.assert_same();
  sb_tool_def t = sb_default_tool_def();
  t.pose.position[0] = 0.07, t.pose.position[1] = 0.05, t.pose.position[2] = 0.05 + t.radius;
  int32_t a = -1, b = -1;
  SB_CHECK(sb_tool_create(p.on, &t, &a));
  SB_CHECK(sb_tool_create(p.off, &t, &b));
  for (int k = 1; k <= 200; ++k) {
    sb_pose pose = t.pose;
    pose.position[2] -= 0.0002 * std::min(k, 120);
    SB_CHECK(sb_tool_set_pose(p.on, a, &pose));
    SB_CHECK(sb_tool_set_pose(p.off, b, &pose));
    p.step();
    p.assert_same();
  }
  sb_counts c;
  SB_CHECK(sb_world_get_counts(p.on, &c));
  assert_true(c.cut_tets > 0);
  sb_world_destroy(p.on);
  sb_world_destroy(p.off);
}

// The bound: random tets, their corners moved by at most delta, change six times their volume by
// at most 2 grad delta + 12 L delta^2 + 8 delta^3 (grad: the root of the summed squared
// gradients, L: the longest edge from corner 0), and the bound is within a small factor of the
// largest change seen (so it is not vacuous).
static void test_volume_change_bound(void**) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  double tightest = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    double p[4][3], q[4][3];
    for (auto& c : p)
      for (double& v : c) v = u(rng);
    const double delta = std::pow(10.0, -3 + 3 * (u(rng) + 1) / 2);  // 1e-3 .. 1
    for (int i = 0; i < 4; ++i) {
      double d[3], n = 0;
      for (double& v : d) v = u(rng), n += v * v;
      const double s = delta * std::pow((u(rng) + 1) / 2, 0.2) / std::sqrt(n);
      for (int k = 0; k < 3; ++k) q[i][k] = p[i][k] + s * d[k];
    }
    auto vol6 = [](const double(&x)[4][3]) {
      double e[3][3];
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < 3; ++k) e[c][k] = x[c + 1][k] - x[0][k];
      return e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1]) -
             e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0]) +
             e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
    };
    double e[3][3], L2 = 0;
    for (int c = 0; c < 3; ++c) {
      double n = 0;
      for (int k = 0; k < 3; ++k) e[c][k] = p[c + 1][k] - p[0][k], n += e[c][k] * e[c][k];
      L2 = std::max(L2, n);
    }
    auto cross = [](const double* a, const double* b, double* o) {
      o[0] = a[1] * b[2] - a[2] * b[1];
      o[1] = a[2] * b[0] - a[0] * b[2];
      o[2] = a[0] * b[1] - a[1] * b[0];
    };
    double g[4][3];
    cross(e[1], e[2], g[1]);
    cross(e[2], e[0], g[2]);
    cross(e[0], e[1], g[3]);
    double g2 = 0;
    for (int k = 0; k < 3; ++k) g[0][k] = -(g[1][k] + g[2][k] + g[3][k]);
    for (auto& c : g)
      for (double v : c) g2 += v * v;
    const double L = std::sqrt(L2);
    const double bound =
        2 * delta * std::sqrt(g2) + 12 * L * delta * delta + 8 * delta * delta * delta;
    const double change = std::fabs(vol6(q) - vol6(p));
    assert_true(change <= bound * (1 + 1e-12));
    tightest = std::max(tightest, change / bound);
  }
  print_message("largest change / bound: %.3f\n", tightest);
  assert_true(tightest > 0.2);
}

int main() {
  const CMUnitTest tests[] = {
      cmocka_unit_test(test_press_same_bits), cmocka_unit_test(test_sleeping_same_bits),
      cmocka_unit_test(test_node_moved_by_hand), cmocka_unit_test(test_cuts_same_bits),
      cmocka_unit_test(test_volume_change_bound)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
