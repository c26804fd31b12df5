/* Determinism across builds (after Box2D's test_determinism.c): the paper's sphere scene,
 * scripted through the public API, ends in one committed state hash and split count. Built
 * twice from this file, against the static and the shared library, and run in the release and
 * the sanitizer builds: all four must give these values.
 *
 * The values change whenever the physics does (integrator, inversion guard, contact, fracture).
 * To regenerate: run the test; on a mismatch it prints the actual values as the two lines
 * below, to paste here once the change in physics is the intended one. */
#define EXPECTED_HASH UINT64_C(0x852acded84ddd2df)
#define EXPECTED_SPLITS 521
/* The same scene with sleeping on (sleep_speed 1e-3: the step over the awake set, nodes falling
 * asleep and waking, then sleeping suspended when it no longer pays). */
#define EXPECTED_HASH_SLEEPING UINT64_C(0x1fadd4967a687848)
#define EXPECTED_SPLITS_SLEEPING 551

#include <inttypes.h>
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "softbreak/softbreak.h"

#define CHECK(call) assert_int_equal((call), SB_OK)

typedef struct run_result {
  uint64_t hash;
  int64_t splits;
  int32_t nodes, fragments, sleeping, most_asleep;
} run_result;

/* A block, bottom anchored, pressed by the default sphere from its middle, z0 above, down by
 * `drop` a step for `steps` steps, fracture on. */
typedef struct press_scene {
  int32_t cells[3];
  double cell_size, dt, z0, drop;
  int steps;
} press_scene;

/* The paper's Fig. 5: the 10 x 10 x 5 block, the sphere from 8 cm down at 2 cm/s (0.2 mm a step)
 * for 300 steps of the default 0.01 s. */
static const press_scene kPaperSphere = {{10, 10, 5}, 0.01, 0.01, 0.08, 0.0002, 300};

/* The scene with `threads` threads a step (the results must not depend on it); with
 * change_threads the count goes 1, 2, 3 in turn every 20 steps (sb_world_set_def). */
static run_result press_run(const press_scene* sc, double sleep_speed, int32_t threads,
                            int change_threads) {
  sb_world_def def = sb_default_world_def();
  def.sleep_speed = sleep_speed;
  def.threads = threads;
  def.dt = sc->dt;
  sb_world* w = NULL;
  CHECK(sb_world_create(&def, &w));
  sb_box_def box = sb_default_box_def();
  for (int a = 0; a < 3; ++a) box.cells[a] = sc->cells[a];
  box.cell_size = sc->cell_size;
  CHECK(sb_world_add_box(w, &box));
  const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
  CHECK(sb_world_anchor_region(w, lo, hi, NULL));
  sb_tool_def tool = sb_default_tool_def();
  tool.pose.position[0] = 0.05, tool.pose.position[1] = 0.05, tool.pose.position[2] = sc->z0;
  int32_t id = -1;
  CHECK(sb_tool_create(w, &tool, &id));
  run_result r;
  sb_stats stats;
  r.most_asleep = 0;
  for (int step = 1; step <= sc->steps; ++step) {
    sb_pose pose = tool.pose;
    pose.position[2] = sc->z0 - sc->drop * step;
    CHECK(sb_tool_set_pose(w, id, &pose));
    CHECK(sb_world_step(w, 1));
    CHECK(sb_world_get_stats(w, &stats));
    if (stats.sleeping_nodes > r.most_asleep) r.most_asleep = stats.sleeping_nodes;
    if (change_threads && step % 20 == 0) {
      sb_world_def d;
      CHECK(sb_world_get_def(w, &d));
      d.threads = 1 + (step / 20) % 3;
      CHECK(sb_world_set_def(w, &d));
    }
  }
  sb_counts counts;
  CHECK(sb_world_get_stats(w, &stats));
  CHECK(sb_world_get_counts(w, &counts));
  CHECK(sb_world_fragment_count(w, &r.fragments));
  CHECK(sb_world_state_hash(w, &r.hash));
  r.splits = stats.splits_total;
  r.nodes = counts.nodes;
  r.sleeping = stats.sleeping_nodes;
  sb_world_destroy(w);
  return r;
}

static run_result paper_sphere_run(double sleep_speed) {
  return press_run(&kPaperSphere, sleep_speed, 1, 0);
}

static void test_paper_sphere_hash(void** state) {
  (void)state;
  const run_result a = paper_sphere_run(0);
  print_message("paper sphere, 300 steps: hash 0x%016" PRIx64
                ", %lld splits, %d nodes, %d "
                "fragments\n",
                a.hash, (long long)a.splits, (int)a.nodes, (int)a.fragments);
  const run_result b = paper_sphere_run(0);
  assert_true(a.hash == b.hash); /* twice in one process */
  assert_true(a.splits > 0);     /* the run exercises fracture */
  if (a.hash != EXPECTED_HASH || a.splits != EXPECTED_SPLITS)
    fail_msg(
        "not the committed values; if the physics changed on purpose, paste these:\n"
        "#define EXPECTED_HASH UINT64_C(0x%016" PRIx64 ")\n#define EXPECTED_SPLITS %lld",
        a.hash, (long long)a.splits);
}

static void test_paper_sphere_hash_sleeping(void** state) {
  (void)state;
  const run_result a = paper_sphere_run(1e-3);
  print_message("paper sphere, sleeping on, 300 steps: hash 0x%016" PRIx64
                ", %lld splits, %d nodes, %d fragments, up to %d asleep, %d at the end\n",
                a.hash, (long long)a.splits, (int)a.nodes, (int)a.fragments, (int)a.most_asleep,
                (int)a.sleeping);
  const run_result b = paper_sphere_run(1e-3);
  assert_true(a.hash == b.hash);
  assert_true(a.splits > 0);
  /* The run exercises sleeping: nodes fall asleep, then the sphere's crater wakes so much of
   * the block that sleeping no longer pays and is suspended (every node awake at the end). */
  assert_true(a.most_asleep > 500);
  assert_true(a.sleeping == 0);
  if (a.hash != EXPECTED_HASH_SLEEPING || a.splits != EXPECTED_SPLITS_SLEEPING)
    fail_msg(
        "not the committed values; if the physics changed on purpose, paste these:\n"
        "#define EXPECTED_HASH_SLEEPING UINT64_C(0x%016" PRIx64
        ")\n#define EXPECTED_SPLITS_SLEEPING %lld",
        a.hash, (long long)a.splits);
}

/* The same committed values with the step split among 2, 3 and one thread per core (0), and
 * with the count changed every 20 steps by sb_world_set_def (a change of the thread count alone
 * wakes no sleeper), with sleeping off and on (the suspended step over every node is the one
 * split among threads). */
static void test_paper_sphere_hash_threads(void** state) {
  (void)state;
  const int32_t counts[] = {2, 3, 0, 1}; /* the last with the count changed every 20 steps */
  for (size_t i = 0; i < sizeof counts / sizeof counts[0]; ++i) {
    const int change = i == 3;
    const run_result a = press_run(&kPaperSphere, 0, counts[i], change);
    if (a.hash != EXPECTED_HASH || a.splits != EXPECTED_SPLITS)
      fail_msg("threads = %d%s: hash 0x%016" PRIx64 ", %lld splits, not the committed values",
               (int)counts[i], change ? " then changed" : "", a.hash, (long long)a.splits);
    const run_result b = press_run(&kPaperSphere, 1e-3, counts[i], change);
    if (b.hash != EXPECTED_HASH_SLEEPING || b.splits != EXPECTED_SPLITS_SLEEPING)
      fail_msg("threads = %d%s, sleeping: hash 0x%016" PRIx64
               ", %lld splits, not the committed values",
               (int)counts[i], change ? " then changed" : "", b.hash, (long long)b.splits);
  }
}

/* A block large enough for many chunks of each kind (27 k springs, 20 k tets, 5 k nodes: 14, 10
 * and 10 chunks), pressed and torn by the sphere (from 6 cm, 0.1 mm a step of 1 ms, 160 steps)
 * with 1, 2 and 4 threads, and with the thread count changed every 20 steps by
 * sb_world_set_def: one hash. */
static void test_big_block_threads(void** state) {
  (void)state;
  const press_scene big = {{20, 20, 10}, 0.005, 1e-3, 0.06, 0.0001, 160};
  const run_result r1 = press_run(&big, 0, 1, 0), r2 = press_run(&big, 0, 2, 0),
                   r4 = press_run(&big, 0, 4, 0), rc = press_run(&big, 0, 2, 1);
  print_message("20 x 20 x 10 block, 160 steps: hash 0x%016" PRIx64 ", %lld splits\n", r1.hash,
                (long long)r1.splits);
  assert_true(r1.splits > 0); /* the run tears the block: rows change under the gather */
  assert_true(r1.hash == r2.hash);
  assert_true(r1.hash == r4.hash);
  assert_true(r1.hash == rc.hash);
  assert_true(r1.splits == r2.splits && r1.splits == r4.splits && r1.splits == rc.splits);
}

/* threads out of range is refused with the field named and the world unchanged. */
static void test_threads_refused(void** state) {
  (void)state;
  sb_world_def def = sb_default_world_def();
  assert_int_equal(def.threads, 1);
  def.threads = -1;
  sb_world* w = NULL;
  assert_int_equal(sb_world_create(&def, &w), SB_ERR_RANGE);
  assert_non_null(strstr(sb_last_error(), "threads"));
  assert_null(w);
  def.threads = 2;
  CHECK(sb_world_create(&def, &w));
  sb_world_def d;
  CHECK(sb_world_get_def(w, &d));
  d.threads = 257;
  assert_int_equal(sb_world_set_def(w, &d), SB_ERR_RANGE);
  CHECK(sb_world_get_def(w, &d));
  assert_int_equal(d.threads, 2);
  sb_world_destroy(w);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_paper_sphere_hash), cmocka_unit_test(test_paper_sphere_hash_sleeping),
      cmocka_unit_test(test_paper_sphere_hash_threads), cmocka_unit_test(test_big_block_threads),
      cmocka_unit_test(test_threads_refused)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
