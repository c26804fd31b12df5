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
#include <cmocka.h>

#include "softbreak/softbreak.h"

#define CHECK(call) assert_int_equal((call), SB_OK)

typedef struct run_result {
  uint64_t hash;
  int64_t splits;
  int32_t nodes, fragments, sleeping, most_asleep;
} run_result;

/* The paper's Fig. 5: the 10 x 10 x 5 block, bottom anchored, the default sphere from 8 cm
 * down at 2 cm/s (0.2 mm a step) for 300 steps of the default 0.01 s, fracture on. */
static run_result paper_sphere_run(double sleep_speed) {
  sb_world_def def = sb_default_world_def();
  def.sleep_speed = sleep_speed;
  sb_world* w = NULL;
  CHECK(sb_world_create(&def, &w));
  sb_box_def box = sb_default_box_def();
  CHECK(sb_world_add_box(w, &box));
  const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
  CHECK(sb_world_anchor_region(w, lo, hi, NULL));
  sb_tool_def tool = sb_default_tool_def();
  tool.pose.position[0] = 0.05, tool.pose.position[1] = 0.05, tool.pose.position[2] = 0.08;
  int32_t id = -1;
  CHECK(sb_tool_create(w, &tool, &id));
  run_result r;
  sb_stats stats;
  r.most_asleep = 0;
  for (int step = 1; step <= 300; ++step) {
    sb_pose pose = tool.pose;
    pose.position[2] = 0.08 - 0.0002 * step;
    CHECK(sb_tool_set_pose(w, id, &pose));
    CHECK(sb_world_step(w, 1));
    CHECK(sb_world_get_stats(w, &stats));
    if (stats.sleeping_nodes > r.most_asleep) r.most_asleep = stats.sleeping_nodes;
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

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_paper_sphere_hash),
                                     cmocka_unit_test(test_paper_sphere_hash_sleeping)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
