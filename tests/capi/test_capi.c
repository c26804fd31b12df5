/* The C boundary, from C: every public function refuses NULL and out-of-range arguments with a
 * status and a message, leaves the world as it was, and two worlds never share state. */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "softbreak/softbreak.h"

static sb_world* make_world(void) {
  sb_world_def def = sb_default_world_def();
  sb_world* w = NULL;
  assert_int_equal(sb_world_create(&def, &w), SB_OK);
  sb_box_def box = sb_default_box_def();
  box.cells[0] = box.cells[1] = box.cells[2] = 2;
  assert_int_equal(sb_world_add_box(w, &box), SB_OK);
  return w;
}

static uint64_t hash_of(const sb_world* w) {
  uint64_t h = 0;
  assert_int_equal(sb_world_state_hash(w, &h), SB_OK);
  return h;
}

#define EXPECT(call, status)                  \
  do {                                        \
    assert_int_equal((call), (status));       \
    assert_true(strlen(sb_last_error()) > 0); \
  } while (0)

static void test_null_arguments(void** state) {
  (void)state;
  sb_world* w = make_world();
  sb_world_def def = sb_default_world_def();
  sb_box_def box = sb_default_box_def();
  sb_tool_def tool = sb_default_tool_def();
  double buf[3 * 64];
  int32_t ibuf[4 * 64];
  uint8_t bytes[64];
  int32_t n;
  int64_t n64;
  uint64_t u64;
  sb_counts counts;
  sb_stats stats;
  sb_step_events events;
  sb_pose pose = tool.pose;
  const double v3[3] = {1, 0, 0};
  int32_t id;
  assert_int_equal(sb_tool_create(w, &tool, &id), SB_OK);
  const uint64_t h = hash_of(w);

  EXPECT(sb_world_create(NULL, &w), SB_ERR_NULL);
  EXPECT(sb_world_create(&def, NULL), SB_ERR_NULL);
  EXPECT(sb_world_get_def(NULL, &def), SB_ERR_NULL);
  EXPECT(sb_world_get_def(w, NULL), SB_ERR_NULL);
  EXPECT(sb_world_set_def(NULL, &def), SB_ERR_NULL);
  EXPECT(sb_world_set_def(w, NULL), SB_ERR_NULL);
  EXPECT(sb_world_add_box(NULL, &box), SB_ERR_NULL);
  EXPECT(sb_world_add_box(w, NULL), SB_ERR_NULL);
  EXPECT(sb_world_add_mesh(NULL, buf, 4, ibuf, 1), SB_ERR_NULL);
  EXPECT(sb_world_add_mesh(w, NULL, 4, ibuf, 1), SB_ERR_NULL);
  EXPECT(sb_world_add_mesh(w, buf, 4, NULL, 1), SB_ERR_NULL);
  EXPECT(sb_world_load_tetgen(NULL, "a", "b"), SB_ERR_NULL);
  EXPECT(sb_world_load_tetgen(w, NULL, "b"), SB_ERR_NULL);
  EXPECT(sb_world_load_tetgen(w, "a", NULL), SB_ERR_NULL);
  EXPECT(sb_world_load_gmsh(NULL, "a"), SB_ERR_NULL);
  EXPECT(sb_world_load_gmsh(w, NULL), SB_ERR_NULL);
  EXPECT(sb_world_anchor_node(NULL, 0, 1), SB_ERR_NULL);
  EXPECT(sb_world_anchor_region(NULL, v3, v3, &n), SB_ERR_NULL);
  EXPECT(sb_world_anchor_region(w, NULL, v3, &n), SB_ERR_NULL);
  EXPECT(sb_world_anchor_region(w, v3, NULL, &n), SB_ERR_NULL);
  EXPECT(sb_world_step(NULL, 1), SB_ERR_NULL);
  EXPECT(sb_tool_create(NULL, &tool, &id), SB_ERR_NULL);
  EXPECT(sb_tool_create(w, NULL, &id), SB_ERR_NULL);
  EXPECT(sb_tool_create(w, &tool, NULL), SB_ERR_NULL);
  EXPECT(sb_tool_destroy(NULL, id), SB_ERR_NULL);
  EXPECT(sb_tool_set_pose(NULL, id, &pose), SB_ERR_NULL);
  EXPECT(sb_tool_set_pose(w, id, NULL), SB_ERR_NULL);
  EXPECT(sb_tool_get_pose(NULL, id, &pose), SB_ERR_NULL);
  EXPECT(sb_tool_get_pose(w, id, NULL), SB_ERR_NULL);
  EXPECT(sb_tool_get_wrench(NULL, id, buf, buf, &n), SB_ERR_NULL);
  EXPECT(sb_world_split_node(NULL, 0, v3, &n), SB_ERR_NULL);
  EXPECT(sb_world_split_node(w, 0, NULL, &n), SB_ERR_NULL);
  EXPECT(sb_world_get_counts(NULL, &counts), SB_ERR_NULL);
  EXPECT(sb_world_get_counts(w, NULL), SB_ERR_NULL);
  EXPECT(sb_world_fragment_count(NULL, &n), SB_ERR_NULL);
  EXPECT(sb_world_fragment_count(w, NULL), SB_ERR_NULL);
  EXPECT(sb_world_get_tet_fragments(NULL, ibuf, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_tet_fragments(w, NULL, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_positions(NULL, buf, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_positions(w, NULL, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_velocities(NULL, buf, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_velocities(w, NULL, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_masses(NULL, buf, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_masses(w, NULL, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_rest_positions(NULL, buf, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_rest_positions(w, NULL, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_anchors(NULL, bytes, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_anchors(w, NULL, 64), SB_ERR_NULL);
  EXPECT(sb_world_set_state(NULL, buf, buf, 27), SB_ERR_NULL);
  EXPECT(sb_world_get_tets(NULL, ibuf, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_tets(w, NULL, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_springs(NULL, ibuf, buf, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_springs(w, NULL, buf, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_spring_stiffness(NULL, buf, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_spring_stiffness(w, NULL, 64), SB_ERR_NULL);
  EXPECT(sb_world_get_surface(NULL, ibuf, bytes, NULL, 64, &n), SB_ERR_NULL);
  EXPECT(sb_world_get_surface(w, ibuf, bytes, NULL, 64, NULL), SB_ERR_NULL);
  EXPECT(sb_world_get_events(NULL, &events), SB_ERR_NULL);
  EXPECT(sb_world_get_events(w, NULL), SB_ERR_NULL);
  EXPECT(sb_world_warning_count(NULL, SB_WARN_UNSTABLE, &n64), SB_ERR_NULL);
  EXPECT(sb_world_warning_count(w, SB_WARN_UNSTABLE, NULL), SB_ERR_NULL);
  EXPECT(sb_world_get_stats(NULL, &stats), SB_ERR_NULL);
  EXPECT(sb_world_get_stats(w, NULL), SB_ERR_NULL);
  EXPECT(sb_world_state_hash(NULL, &u64), SB_ERR_NULL);
  EXPECT(sb_world_state_hash(w, NULL), SB_ERR_NULL);
  sb_world_destroy(NULL); /* allowed */
  assert_true(hash_of(w) == h);
  sb_world_destroy(w);
}

static void test_out_of_range_arguments(void** state) {
  (void)state;
  sb_world* w = make_world(); /* 27 nodes, 40 tets */
  const uint64_t h = hash_of(w);
  double buf[3 * 64];
  int32_t ibuf[4 * 64];
  uint8_t bytes[64];
  int32_t n;
  int64_t n64;
  const double v3[3] = {1, 0, 0};
  EXPECT(sb_world_step(w, -1), SB_ERR_RANGE);
  EXPECT(sb_world_anchor_node(w, 27, 1), SB_ERR_RANGE);
  EXPECT(sb_world_anchor_node(w, -1, 1), SB_ERR_RANGE);
  EXPECT(sb_world_split_node(w, 27, v3, &n), SB_ERR_RANGE);
  EXPECT(sb_tool_set_pose(w, 0, NULL), SB_ERR_NULL);
  EXPECT(sb_tool_destroy(w, 0), SB_ERR_RANGE);
  EXPECT(sb_tool_get_wrench(w, -1, NULL, NULL, NULL), SB_ERR_RANGE);
  EXPECT(sb_world_get_positions(w, buf, 26), SB_ERR_CAPACITY);
  EXPECT(sb_world_get_velocities(w, buf, 0), SB_ERR_CAPACITY);
  EXPECT(sb_world_get_masses(w, buf, 3), SB_ERR_CAPACITY);
  EXPECT(sb_world_get_anchors(w, bytes, 3), SB_ERR_CAPACITY);
  EXPECT(sb_world_get_rest_positions(w, buf, 3), SB_ERR_CAPACITY);
  EXPECT(sb_world_get_tets(w, ibuf, 39), SB_ERR_CAPACITY);
  EXPECT(sb_world_get_tet_fragments(w, ibuf, 39), SB_ERR_CAPACITY);
  EXPECT(sb_world_get_springs(w, ibuf, NULL, 3), SB_ERR_CAPACITY);
  EXPECT(sb_world_get_spring_stiffness(w, buf, 3), SB_ERR_CAPACITY);
  EXPECT(sb_world_get_surface(w, ibuf, bytes, NULL, 3, &n), SB_ERR_CAPACITY);
  EXPECT(sb_world_set_state(w, buf, NULL, 26), SB_ERR_RANGE);
  EXPECT(sb_world_warning_count(w, SB_WARN_COUNT, &n64), SB_ERR_RANGE);
  EXPECT(sb_world_warning_count(w, (sb_warning)-1, &n64), SB_ERR_RANGE);
  assert_int_equal(sb_world_get_positions(w, buf, 64), SB_OK);
  buf[5] = NAN;
  EXPECT(sb_world_set_state(w, buf, NULL, 27), SB_ERR_INVALID);
  assert_non_null(strstr(sb_last_error(), "node 1"));
  /* A box far larger than this machine's memory: refused up front (reserving it would end in
   * the kernel's OOM killer, not in an error), the world as it was. */
  sb_box_def huge = sb_default_box_def();
  huge.cells[0] = huge.cells[1] = 1000;
  huge.cells[2] = 40;
  EXPECT(sb_world_add_box(w, &huge), SB_ERR_NOMEM);
  assert_non_null(strstr(sb_last_error(), "GB"));
  assert_true(hash_of(w) == h); /* nothing changed by any refusal */
  sb_counts c;
  assert_int_equal(sb_world_get_counts(w, &c), SB_OK);
  assert_int_equal(c.nodes, 27);
  assert_int_equal(sb_world_step(w, 2), SB_OK); /* and it still works */
  sb_world_destroy(w);
}

static void test_bad_world_defs(void** state) {
  (void)state;
  sb_world* w = NULL;
  sb_world_def def;
  memset(&def, 0, sizeof def);
  EXPECT(sb_world_create(&def, &w), SB_ERR_INVALID);
  assert_non_null(strstr(sb_last_error(), "sb_default_world_def"));
  assert_null(w);
  struct {
    const char* field;
    void (*spoil)(sb_world_def*);
  } cases[] = {
      {"node_mass", NULL}, {"spring_k", NULL},   {"dt", NULL},      {"stretch_limit", NULL},
      {"substeps", NULL},  {"integrator", NULL}, {"gravity", NULL}, {"damping_alpha", NULL},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    def = sb_default_world_def();
    switch (i) {
      case 0:
        def.node_mass = -1;
        break;
      case 1:
        def.spring_k = 0;
        break;
      case 2:
        def.dt = NAN;
        break;
      case 3:
        def.stretch_limit = 0.9;
        break;
      case 4:
        def.substeps = 0;
        break;
      case 5:
        def.integrator = (sb_integrator)7;
        break;
      case 6:
        def.gravity[1] = INFINITY;
        break;
      case 7:
        def.damping_alpha = -2;
        break;
    }
    EXPECT(sb_world_create(&def, &w), i == 4 || i == 5 ? SB_ERR_RANGE : SB_ERR_INVALID);
    assert_non_null(strstr(sb_last_error(), cases[i].field));
    assert_null(w);
  }
  /* set_def: the same checks, and masses cannot change after create. */
  w = make_world();
  def = sb_default_world_def();
  def.node_mass = 1;
  EXPECT(sb_world_set_def(w, &def), SB_ERR_INVALID);
  def = sb_default_world_def();
  def.dt = -1;
  EXPECT(sb_world_set_def(w, &def), SB_ERR_INVALID);
  def = sb_default_world_def();
  def.dt = 0.001;
  def.integrator = SB_INTEGRATOR_IMPLICIT_EULER;
  assert_int_equal(sb_world_set_def(w, &def), SB_OK);
  sb_world_def got;
  assert_int_equal(sb_world_get_def(w, &got), SB_OK);
  assert_true(got.dt == 0.001 && got.integrator == SB_INTEGRATOR_IMPLICIT_EULER);
  assert_int_equal(sb_world_step(w, 3), SB_OK);
  sb_world_destroy(w);
}

static void test_defaults_are_table_1(void** state) {
  (void)state;
  sb_world_def d = sb_default_world_def();
  assert_true(d.node_mass == 0.01 && d.damping_alpha == 10.0 && d.spring_k == 30.0);
  assert_true(d.stretch_limit == 1.3 && d.dt == 0.01);
  assert_int_equal(d.integrator, SB_INTEGRATOR_EXPONENTIAL);
  assert_int_equal(d.inversion_guard, 1);
  assert_int_equal(d.fracture, 1);
  sb_box_def b = sb_default_box_def();
  assert_int_equal(b.cells[0] * b.cells[1] * b.cells[2], 500);
  assert_string_equal(sb_status_name(SB_ERR_UNSTABLE), "SB_ERR_UNSTABLE");
  assert_string_equal(sb_status_name((sb_status)99), "SB_ERR_UNKNOWN");
  assert_string_equal(sb_warning_name(SB_WARN_CAPACITY), "capacity");
  assert_true(sb_version() >= 100);
}

/* Two worlds in one process: stepping one never changes the other. */
static void test_worlds_independent(void** state) {
  (void)state;
  sb_world* a = make_world();
  sb_world* b = make_world();
  const uint64_t hb = hash_of(b);
  sb_world_def def;
  assert_int_equal(sb_world_get_def(a, &def), SB_OK);
  def.gravity[2] = -9.81;
  assert_int_equal(sb_world_set_def(a, &def), SB_OK);
  assert_int_equal(sb_world_step(a, 20), SB_OK);
  assert_true(hash_of(b) == hb);
  assert_true(hash_of(a) != hb);
  /* An error in one world does not disturb the other. */
  EXPECT(sb_world_step(a, -3), SB_ERR_RANGE);
  assert_int_equal(sb_world_step(b, 1), SB_OK);
  sb_world_destroy(a);
  sb_world_destroy(b);
}

static void test_missing_files(void** state) {
  (void)state;
  sb_world* w = make_world();
  const uint64_t h = hash_of(w);
  EXPECT(sb_world_load_gmsh(w, "/nonexistent/file.msh"), SB_ERR_IO);
  assert_non_null(strstr(sb_last_error(), "/nonexistent/file.msh"));
  EXPECT(sb_world_load_tetgen(w, "/nonexistent/a.node", "/nonexistent/a.ele"), SB_ERR_IO);
  assert_true(hash_of(w) == h);
  sb_world_destroy(w);
}

/* Everything a caller can read, to compare before and after a step. */
typedef struct readout {
  sb_counts counts;
  double *x, *v, *m, *rest, *spring_rest;
  uint8_t *anchors, *crack;
  int32_t *tets, *springs, *tris, *tri_tets, *fragments;
  int32_t triangles, fragment_count;
  sb_stats stats;
  int64_t warnings[SB_WARN_COUNT];
  sb_pose pose[2];
  sb_tool_def tool_def[2];
  double force[2][3], torque[2][3];
  int32_t contacts[2];
  uint64_t hash;
} readout;

static void read_all(const sb_world* w, int32_t tools, readout* r) {
  memset(r, 0, sizeof *r);
  assert_int_equal(sb_world_get_counts(w, &r->counts), SB_OK);
  const int32_t n = r->counts.nodes, t = r->counts.tets, s = r->counts.springs;
  r->x = malloc(sizeof(double) * 3 * (size_t)n);
  r->v = malloc(sizeof(double) * 3 * (size_t)n);
  r->rest = malloc(sizeof(double) * 3 * (size_t)n);
  r->m = malloc(sizeof(double) * (size_t)n);
  r->anchors = malloc((size_t)n);
  r->tets = malloc(sizeof(int32_t) * 4 * (size_t)t);
  r->fragments = malloc(sizeof(int32_t) * (size_t)t);
  r->springs = malloc(sizeof(int32_t) * 2 * (size_t)s);
  r->spring_rest = malloc(sizeof(double) * (size_t)s);
  assert_int_equal(sb_world_get_positions(w, r->x, n), SB_OK);
  assert_int_equal(sb_world_get_velocities(w, r->v, n), SB_OK);
  assert_int_equal(sb_world_get_rest_positions(w, r->rest, n), SB_OK);
  assert_int_equal(sb_world_get_masses(w, r->m, n), SB_OK);
  assert_int_equal(sb_world_get_anchors(w, r->anchors, n), SB_OK);
  assert_int_equal(sb_world_get_tets(w, r->tets, t), SB_OK);
  assert_int_equal(sb_world_get_tet_fragments(w, r->fragments, t), SB_OK);
  assert_int_equal(sb_world_fragment_count(w, &r->fragment_count), SB_OK);
  assert_int_equal(sb_world_get_springs(w, r->springs, r->spring_rest, s), SB_OK);
  assert_int_equal(sb_world_get_surface(w, NULL, NULL, NULL, 0, &r->triangles), SB_OK);
  r->tris = malloc(sizeof(int32_t) * 3 * (size_t)r->triangles);
  r->crack = malloc((size_t)r->triangles);
  r->tri_tets = malloc(sizeof(int32_t) * (size_t)r->triangles);
  assert_int_equal(
      sb_world_get_surface(w, r->tris, r->crack, r->tri_tets, r->triangles, &r->triangles), SB_OK);
  assert_int_equal(sb_world_get_stats(w, &r->stats), SB_OK);
  for (int k = 0; k < SB_WARN_COUNT; ++k)
    assert_int_equal(sb_world_warning_count(w, (sb_warning)k, &r->warnings[k]), SB_OK);
  for (int32_t i = 0; i < tools; ++i) {
    assert_int_equal(sb_tool_get_pose(w, i, &r->pose[i]), SB_OK);
    assert_int_equal(sb_tool_get_def(w, i, &r->tool_def[i]), SB_OK);
    assert_int_equal(sb_tool_get_wrench(w, i, r->force[i], r->torque[i], &r->contacts[i]), SB_OK);
  }
  r->hash = hash_of(w);
}

static void free_all(readout* r) {
  void* p[] = {r->x,         r->v,       r->rest,        r->m,    r->anchors, r->tets,
               r->fragments, r->springs, r->spring_rest, r->tris, r->crack,   r->tri_tets};
  for (size_t i = 0; i < sizeof p / sizeof p[0]; ++i) free(p[i]);
}

#define SAME_BYTES(field, bytes) assert_memory_equal(a->field, b->field, (bytes))
#define SAME(field) assert_memory_equal(&a->field, &b->field, sizeof a->field)

/* Bit for bit (memcmp: NaN-safe, and -0 is not 0). Warnings: the unstable count is one more. */
static void assert_same_readout(const readout* a, const readout* b, int32_t tools) {
  SAME(counts.nodes), SAME(counts.springs), SAME(counts.tets), SAME(counts.anchored);
  SAME(counts.capacity_nodes);
  const size_t n = (size_t)a->counts.nodes, t = (size_t)a->counts.tets,
               s = (size_t)a->counts.springs;
  SAME_BYTES(x, sizeof(double) * 3 * n);
  SAME_BYTES(v, sizeof(double) * 3 * n);
  SAME_BYTES(rest, sizeof(double) * 3 * n);
  SAME_BYTES(m, sizeof(double) * n);
  SAME_BYTES(anchors, n);
  SAME_BYTES(tets, sizeof(int32_t) * 4 * t);
  SAME_BYTES(fragments, sizeof(int32_t) * t);
  SAME(fragment_count);
  SAME_BYTES(springs, sizeof(int32_t) * 2 * s);
  SAME_BYTES(spring_rest, sizeof(double) * s);
  SAME(triangles);
  SAME_BYTES(tris, sizeof(int32_t) * 3 * (size_t)a->triangles);
  SAME_BYTES(crack, (size_t)a->triangles);
  SAME_BYTES(tri_tets, sizeof(int32_t) * (size_t)a->triangles);
  SAME(stats.steps), SAME(stats.time), SAME(stats.last_step_seconds), SAME(stats.splits_total);
  SAME(stats.cg_iterations), SAME(stats.kinetic_energy), SAME(stats.elastic_energy);
  SAME(stats.total_mass), SAME(stats.momentum), SAME(stats.angular_momentum);
  SAME(stats.sleeping_nodes), SAME(stats.active_springs);
  for (int k = 0; k < SB_WARN_COUNT; ++k)
    assert_true(b->warnings[k] == a->warnings[k] + (k == SB_WARN_UNSTABLE));
  for (int32_t i = 0; i < tools; ++i) {
    SAME(pose[i]), SAME(force[i]), SAME(torque[i]), SAME(contacts[i]);
    SAME(tool_def[i].shape), SAME(tool_def[i].radius), SAME(tool_def[i].half_length);
    SAME(tool_def[i].half_extents), SAME(tool_def[i].pose), SAME(tool_def[i].contact);
  }
  SAME(hash);
}

/* A step refused as unstable leaves every readable value as it was before it, the tools'
 * wrenches and contacts included (what a device renders then is the caller's choice); only the
 * events of the call and the unstable warning count report the refusal. Three ways to diverge:
 * a tool swept through the body, symplectic Euler far past its limit with substeps (rolled back
 * from the step-start copy), and the exponential step far past its limit, each with a sphere
 * pressing (a force to keep) and a blade; and the substepped one again with sleeping on (the
 * step over the awake set copies the awake nodes alone for its rollback). */
static void test_unstable_step_changes_nothing(void** state) {
  (void)state;
  for (int scenario = 0; scenario < 4; ++scenario) {
    sb_world_def def = sb_default_world_def();
    if (scenario == 3) def.sleep_speed = 1e-3;
    sb_world* w = NULL;
    assert_int_equal(sb_world_create(&def, &w), SB_OK);
    sb_box_def box = sb_default_box_def();
    const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
    assert_int_equal(sb_world_add_box(w, &box), SB_OK);
    assert_int_equal(sb_world_anchor_region(w, lo, hi, NULL), SB_OK);
    sb_tool_def sphere = sb_default_tool_def();
    sphere.pose.position[0] = 0.05, sphere.pose.position[1] = 0.05, sphere.pose.position[2] = 0.07;
    sb_tool_def blade = sb_default_tool_def();
    blade.shape = SB_TOOL_BOX;
    blade.half_extents[0] = 0.001, blade.half_extents[1] = 0.02, blade.half_extents[2] = 0.02;
    blade.pose.position[0] = 0.02, blade.pose.position[1] = 0.05, blade.pose.position[2] = 0.07;
    int32_t ids[2];
    assert_int_equal(sb_tool_create(w, &sphere, &ids[0]), SB_OK);
    assert_int_equal(sb_tool_create(w, &blade, &ids[1]), SB_OK);
    for (int k = 1; k <= 80; ++k) { /* 16 mm in: the sphere presses and cuts */
      sb_pose p = sphere.pose, q = blade.pose;
      p.position[2] -= 0.0002 * k, q.position[2] -= 0.0002 * k;
      assert_int_equal(sb_tool_set_pose(w, ids[0], &p), SB_OK);
      assert_int_equal(sb_tool_set_pose(w, ids[1], &q), SB_OK);
      assert_int_equal(sb_world_step(w, 1), SB_OK);
    }
    sb_pose far;
    assert_int_equal(sb_tool_get_pose(w, ids[0], &far), SB_OK);
    if (scenario == 0) { /* 1.35 m down in 0.1 ms, through the block: it drags nodes along */
      def.dt = 1e-4;
      assert_int_equal(sb_world_set_def(w, &def), SB_OK);
      far.position[2] = -1.3;
      assert_int_equal(sb_tool_set_pose(w, ids[0], &far), SB_OK);
    } else {
      const int substepped = scenario == 1 || scenario == 3;
      def.integrator = substepped ? SB_INTEGRATOR_SYMPLECTIC_EULER : SB_INTEGRATOR_EXPONENTIAL;
      def.dt = substepped ? 0.05 : 1.0;
      def.substeps = substepped ? 2 : 1;
      assert_int_equal(sb_world_set_def(w, &def), SB_OK);
      if (scenario == 3) { /* the resting part asleep again (set_def woke every node) */
        int32_t asleep = 0;
        assert_int_equal(sb_world_sleep_resting(w, &asleep), SB_OK);
        assert_true(asleep > 300);
      }
    }
    sb_status st = SB_OK;
    readout before, after;
    for (int k = 0; k < 200 && st == SB_OK; ++k) {
      read_all(w, 2, &before);
      st = sb_world_step(w, 1);
      if (st == SB_OK) free_all(&before);
    }
    print_message("scenario %d: %s\n", scenario, sb_last_error());
    assert_int_equal(st, SB_ERR_UNSTABLE);
    assert_non_null(strstr(sb_last_error(), "rolled back"));
    const double* f = before.force[0];
    assert_true(f[0] * f[0] + f[1] * f[1] + f[2] * f[2] > 0 && before.contacts[0] > 0);
    read_all(w, 2, &after);
    assert_same_readout(&before, &after, 2);
    sb_step_events ev;
    assert_int_equal(sb_world_get_events(w, &ev), SB_OK);
    assert_int_equal(ev.warnings[SB_WARN_UNSTABLE], 1); /* the events report the refusal */
    assert_int_equal(ev.splits, 0);
    free_all(&before);
    free_all(&after);
    sb_world_destroy(w);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_null_arguments),
      cmocka_unit_test(test_out_of_range_arguments),
      cmocka_unit_test(test_bad_world_defs),
      cmocka_unit_test(test_defaults_are_table_1),
      cmocka_unit_test(test_worlds_independent),
      cmocka_unit_test(test_missing_files),
      cmocka_unit_test(test_unstable_step_changes_nothing),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
