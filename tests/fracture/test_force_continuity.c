/* Forces continuous across topology changes: the paper's sphere (Fig. 5) and cylinder (Fig. 6)
 * scenes scripted through the C API as server/scenes/paper-*.json run them, the tool's force
 * read every tick with no rate limiter. When the block starts to break, a split must not make
 * the force jump: the paper's split gave both copies of a duplicated spring its whole k, so the
 * sphere's force rose from 1.69 to 3.24 N in three ticks as the contacts went from 9 to 20 (8.5x
 * its median change a tick at once; the cylinder 13x); copies now share the spring's k by their
 * tets (fracture/split.cpp).
 *
 * Asserted over every split tick of the first breaking episode (the split ticks until the first
 * five ticks without a split): the next tick's force change is at most twice the median change
 * a tick while pressing (measured: sphere 1.94x over ticks 105-116, cylinder 1.20x over 108-116;
 * before the fix 8.48x and 13.4x at the very first split; at the server's 1 kHz, dt = 1 ms,
 * 0.27x and 0.42x, from 54x and 51x: 1.678 -> 3.544 N within 4 ticks, the 1.68 -> 3.52 N users
 * measured, is now 1.678 -> 1.680 N); the force does not rise at the first
 * split; and the contact count grows by no more than the nodes the last tick split (each split
 * of a held node adds its copy) plus two.
 *
 * Later, while the tool tears through material broken down to single tets, corners flip in and
 * out of contact; the reaction's skin (sb_world_def.contact_skin 0.3, which the server's haptic
 * scenes set) fades a node's
 * share in and out instead of stepping it. Asserted over the split ticks after the first
 * episode: the largest change is at most 8x the median (measured with the skin: sphere 5.77x
 * at 10 ms, 5.67x at 1 ms; cylinder 4.86x, 3.79x; the worst are steep ramps over several ticks,
 * not steps), and at 1 ms without the skin (contact_skin 0, the paper's held set) above 20x
 * (79.6x and 39.4x), so that the bound shows what the skin does. tests/bench/bench_continuity
 * measures more (the guard's ramp, the guard off, what the worst ticks are made of). */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

#include "paper_press.h"
#include "softbreak/softbreak.h"

#define CHECK(call) assert_int_equal((call), SB_OK)
#define MAX_TICKS 3000 /* the tool moves down for 3 s: 300 steps of 0.01 s, 3000 of 1 ms */

typedef struct trace {
  int ticks;                   /* while the tool moves down */
  double force[MAX_TICKS + 1]; /* |force| after tick k (force[0] = 0 before the first) */
  int32_t contacts[MAX_TICKS + 1];
  int32_t splits[MAX_TICKS + 1]; /* splits made by tick k's fracture stage */
  int64_t splits_total;
  int32_t fragments;
} trace;

/* The scene's tool goes linearly from z0 to z1 over 3 s (pose at each step's end, as the
 * runner sets it). */
static void run(int cylinder, double dt, double skin, trace* out) {
  sb_world_def def = sb_default_world_def();
  def.dt = dt;
  def.contact_skin = skin;
  out->ticks = (int)lround(3.0 / dt);
  sb_world* w = NULL;
  CHECK(sb_world_create(&def, &w));
  sb_box_def box = sb_default_box_def();
  CHECK(sb_world_add_box(w, &box));
  const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
  CHECK(sb_world_anchor_region(w, lo, hi, NULL));
  double z0, z1;
  const sb_tool_def tool = paper_press_tool(cylinder, &z0, &z1);
  int32_t id = -1;
  CHECK(sb_tool_create(w, &tool, &id));
  int64_t before = 0;
  out->force[0] = 0, out->contacts[0] = 0, out->splits[0] = 0;
  for (int k = 1; k <= out->ticks; ++k) {
    sb_pose p = tool.pose;
    p.position[2] = z0 + (z1 - z0) * (k * dt / 3.0);
    CHECK(sb_tool_set_pose(w, id, &p));
    CHECK(sb_world_step(w, 1));
    double f[3];
    CHECK(sb_tool_get_wrench(w, id, f, NULL, &out->contacts[k]));
    out->force[k] = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    sb_stats st;
    CHECK(sb_world_get_stats(w, &st));
    out->splits[k] = (int32_t)(st.splits_total - before);
    before = st.splits_total;
  }
  out->splits_total = before;
  CHECK(sb_world_fragment_count(w, &out->fragments));
  sb_world_destroy(w);
}

static int by_value(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

/* Checks the first breaking episode; returns the largest change at a split tick after it over
 * the median change. */
static double check_continuity(int cylinder, double dt, double skin) {
  trace* t = calloc(1, sizeof *t);
  assert_non_null(t);
  run(cylinder, dt, skin, t);
  const char* name = cylinder ? "cylinder" : "sphere";
  const int ticks = t->ticks;
  /* The median change a tick over the ticks the tool touches the block. */
  static double changes[MAX_TICKS];
  int n = 0;
  for (int k = 2; k <= ticks; ++k)
    if (t->contacts[k] > 0 || t->contacts[k - 1] > 0)
      changes[n++] = fabs(t->force[k] - t->force[k - 1]);
  assert_true(n > 100);
  qsort(changes, (size_t)n, sizeof changes[0], by_value);
  const double median = changes[n / 2];
  /* The first breaking episode: split ticks until five ticks pass without one. */
  int first = -1, last = -1, episode = 0;
  double worst = 0, sustained = 0;
  int in_episode = 1;
  for (int k = 1; k < ticks; ++k) {
    if (!t->splits[k]) continue;
    if (last >= 0 && k - last >= 5) in_episode = 0;
    if (!in_episode) {
      const double change = fabs(t->force[k + 1] - t->force[k]);
      if (change > sustained) sustained = change;
      continue;
    }
    if (first < 0) first = k;
    last = k;
    ++episode;
    const double change = fabs(t->force[k + 1] - t->force[k]);
    if (change > worst) worst = change;
    /* Contacts: a held node that splits leaves two held nodes; nothing else may add more
     * than a couple in one tick. */
    const int32_t grown = t->contacts[k + 1] - t->contacts[k];
    if (grown > t->splits[k] + 2)
      fail_msg("%s tick %d: contacts %d -> %d after %d splits", name, k + 1, t->contacts[k],
               t->contacts[k + 1], t->splits[k]);
  }
  printf(
      "%s, dt %g s, skin %g: %lld splits, %d fragments; first split at tick %d, episode of %d "
      "split ticks to tick %d: largest change %.4f N = %.2f x the median %.4f N; force %.3f -> "
      "%.3f N over the next 4 ticks; after the episode: largest change %.2f x the median\n",
      name, dt, skin, (long long)t->splits_total, t->fragments, first, episode, last, worst,
      worst / median, median, t->force[first], t->force[first + 4], sustained / median);
  assert_true(first > 0 && episode >= 4);
  assert_true(worst <= 2 * median);
  for (int k = first + 1; k <= first + 4; ++k) assert_true(t->force[k] <= 1.02 * t->force[first]);
  /* The scene still breaks as the paper's does: hundreds of splits, many fragments. */
  assert_true(t->splits_total > 300);
  assert_true(t->fragments > 10);
  free(t);
  return sustained / median;
}

static void check_scene(int cylinder) {
  const double skin = 0.3; /* the server's haptic scenes' */
  assert_true(check_continuity(cylinder, 0.01, skin) <= 8);
  assert_true(check_continuity(cylinder, 0.001, skin) <= 8); /* the server's 1 kHz */
  assert_true(check_continuity(cylinder, 0.001, 0) > 20);    /* the default held set's steps */
}

static void test_sphere_force_continuous_at_splits(void** state) {
  (void)state;
  check_scene(0);
}

static void test_cylinder_force_continuous_at_splits(void** state) {
  (void)state;
  check_scene(1);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_sphere_force_continuous_at_splits),
      cmocka_unit_test(test_cylinder_force_continuous_at_splits),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
