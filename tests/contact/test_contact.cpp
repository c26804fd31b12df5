// Contact: tools pressing into the block, swept contact of fast tools, thin tools and tet
// contact, the reaction wrench a haptic device renders, and tool argument checks; then each of
// the contact stage's kernels alone, on arrays with known answers.
#include "contact/contact.hpp"
#include "contact/shapes.hpp"
#include "state/world.hpp"
#include "support.hpp"

namespace {

sb_world* world_for_contact() {
  sb_world_def def = sb_default_world_def();
  def.fracture = 0;
  return sbt::paper_world(def);
}

// Is any free node strictly inside the tool at its current pose (a little tolerance)?
int nodes_inside(const sb_world* w, const sb_tool_def& t, const sb_pose& p, double shrink) {
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> x(size_t(3 * c.nodes));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
  sb::Shape s;
  s.kind = t.shape;
  s.radius = t.radius - shrink;
  s.half_length = t.half_length - shrink;
  for (int d = 0; d < 3; ++d) s.half[d] = t.half_extents[d] - shrink;
  // Only axis-aligned or identity poses are used here: transform by the inverse quaternion.
  const double w0 = p.orientation[0], qx = -p.orientation[1], qy = -p.orientation[2],
               qz = -p.orientation[3];
  int inside = 0;
  for (int32_t i = 0; i < c.nodes; ++i) {
    double d[3] = {x[size_t(3 * i)] - p.position[0], x[size_t(3 * i + 1)] - p.position[1],
                   x[size_t(3 * i + 2)] - p.position[2]};
    // v' = v + 2 w (q x v) + 2 q x (q x v)
    const double cx = qy * d[2] - qz * d[1], cy = qz * d[0] - qx * d[2], cz = qx * d[1] - qy * d[0];
    const double r[3] = {d[0] + 2 * (w0 * cx + qy * cz - qz * cy),
                         d[1] + 2 * (w0 * cy + qz * cx - qx * cz),
                         d[2] + 2 * (w0 * cz + qx * cy - qy * cx)};
    inside += sb::shape_contains(s, r) ? 1 : 0;
  }
  return inside;
}

}  // namespace

// A sphere pressed into the anchored block: the body pushes it back up, harder the deeper it
// goes, with no sideways force or torque for a centred press, and no node left inside it.
static void test_sphere_press_force_grows(void**) {
  sb_world* w = world_for_contact();
  sb_tool_def t = sb_default_tool_def();
  t.pose.position[0] = 0.05, t.pose.position[1] = 0.05, t.pose.position[2] = 0.075;
  int32_t id;
  SB_CHECK(sb_tool_create(w, &t, &id));
  double last = 0;
  int increases = 0;
  for (int k = 1; k <= 150; ++k) {
    sb_pose p = t.pose;
    p.position[2] = 0.075 - 0.0002 * k;  // down 3 cm over 1.5 s; contact from step 26
    SB_CHECK(sb_tool_set_pose(w, id, &p));
    SB_CHECK(sb_world_step(w, 1));
    double f[3], tq[3];
    int32_t n;
    SB_CHECK(sb_tool_get_wrench(w, id, f, tq, &n));
    if (k < 25) {
      assert_int_equal(n, 0);
      assert_true(f[2] == 0);
      continue;
    }
    assert_true(n > 0);
    assert_true(f[2] > 0);
    // Centred press: sideways force and torque stay small (the 5-tet split is not mirror
    // symmetric, so they are not zero).
    if (k % 25 == 0)
      std::printf("step %d: f = %.4f %.4f %.4f N, torque = %.2e %.2e %.2e N m\n", k, f[0], f[1],
                  f[2], tq[0], tq[1], tq[2]);
    assert_true(std::fabs(f[0]) < 0.05 * f[2] && std::fabs(f[1]) < 0.05 * f[2]);
    for (double c : tq) assert_true(std::fabs(c) < 0.05 * f[2] * t.radius);
    if (k < 30) continue;
    if (k % 10 == 0) {
      if (f[2] > last) ++increases;
      last = f[2];
    }
    assert_int_equal(nodes_inside(w, t, p, 1e-9), 0);
  }
  std::printf("sphere 2 cm deep: %.3f N up\n", last);
  assert_true(increases >= 11);  // rises steadily with depth
  assert_true(last > 0.5 && last < 100);
  sb_world_destroy(w);
}

// The reaction's skin (contact_skin) changes what the tool feels, never how the body moves: the
// same press with the skin off (the default) and at 0.3 (fracture on) moves every node to the
// same bits and makes the same splits; before the first split the two forces agree within
// 1.5 % (measured 0.1 to 0.2 %, the skin's nodes near the rim); after it they part (the held
// set steps as nodes come and go). Bad values are refused with the field named, and leave the
// world as it was.
static void test_contact_skin_moves_nothing(void**) {
  std::vector<double> x[2];
  std::vector<double> fz[2];
  std::vector<int64_t> splits[2];
  for (int run = 0; run < 2; ++run) {
    sb_world_def def = sb_default_world_def();
    assert_true(def.contact_skin == 0);
    if (run == 1) def.contact_skin = 0.3;
    sb_world* w = sbt::paper_world(def);
    sbt::press_sphere_each(w, 150, [&] {
      double f[3];
      SB_CHECK(sb_tool_get_wrench(w, 0, f, nullptr, nullptr));
      fz[run].push_back(f[2]);
      sb_stats st;
      SB_CHECK(sb_world_get_stats(w, &st));
      splits[run].push_back(st.splits_total);
    });
    sb_counts c;
    SB_CHECK(sb_world_get_counts(w, &c));
    x[run].resize(size_t(3 * c.nodes));
    SB_CHECK(sb_world_get_positions(w, x[run].data(), c.nodes));
    if (run == 1) {
      for (double bad : {-0.1, 1.5, std::nan("")}) {
        sb_world_def d = def;
        d.contact_skin = bad;
        assert_int_equal(sb_world_set_def(w, &d), SB_ERR_INVALID);
        assert_non_null(std::strstr(sb_last_error(), "contact_skin"));
        sb_world_def now;
        SB_CHECK(sb_world_get_def(w, &now));
        assert_true(now.contact_skin == 0.3);
        sb_world* w2 = nullptr;
        assert_int_equal(sb_world_create(&d, &w2), SB_ERR_INVALID);
        assert_null(w2);
      }
    }
    sb_world_destroy(w);
  }
  assert_true(x[0] == x[1]);
  assert_true(splits[0] == splits[1]);
  assert_true(splits[0].back() > 0);  // the press broke the block
  int pressed = 0;
  double worst = 0, differs = 0;
  for (size_t k = 0; k < fz[0].size(); ++k) {
    if (fz[0][k] < 0.2) continue;
    if (splits[0][k] == 0) {
      ++pressed;
      worst = std::max(worst, std::fabs(fz[1][k] - fz[0][k]) / fz[0][k]);
    } else {
      differs = std::max(differs, std::fabs(fz[1][k] - fz[0][k]));
    }
  }
  std::printf(
      "contact_skin 0.3 against 0: largest difference %.2f %% over %d pressed steps "
      "before the first split, %.3f N after\n",
      100 * worst, pressed, differs);
  assert_true(pressed > 20);
  assert_true(worst > 0 && worst < 0.015);
  assert_true(differs > 0.01);
}

// A tool that jumps 4.5 cm in one step (4.5 cells) pushes the nodes it swept ahead of it: the
// top centre node ends under the sphere, not behind it, and nothing is inside the tool.
static void test_swept_contact_catches_fast_tool(void**) {
  sb_world* w = world_for_contact();
  sb_tool_def t = sb_default_tool_def();
  t.pose.position[0] = 0.05, t.pose.position[1] = 0.05, t.pose.position[2] = 0.08;
  int32_t id;
  SB_CHECK(sb_tool_create(w, &t, &id));
  sb_pose p = t.pose;
  p.position[2] = 0.035;
  SB_CHECK(sb_tool_set_pose(w, id, &p));
  SB_CHECK(sb_world_step(w, 1));
  std::vector<double> x(726 * 3);
  SB_CHECK(sb_world_get_positions(w, x.data(), 726));
  const int32_t top_centre = 5 + 11 * 5 + 121 * 5;
  std::printf("top centre node after the jump: z = %.4f (sphere centre 0.035)\n",
              x[3 * top_centre + 2]);
  assert_true(x[3 * top_centre + 2] < 0.035 - 0.019);  // on the sphere's lower surface
  assert_int_equal(nodes_inside(w, t, p, 1e-9), 0);
  double f[3];
  SB_CHECK(sb_tool_get_wrench(w, id, f, nullptr, nullptr));
  assert_true(f[2] > 0);
  sb_world_destroy(w);
}

// A blade 2 mm thick between two node columns: node contact alone lets it slip in with no
// force; tet contact (automatic for a tool thinner than a cell) stops it.
static void test_thin_tool_cannot_slip(void**) {
  double force[3] = {0, 0, 0};
  const sb_contact_mode modes[] = {SB_CONTACT_NODES, SB_CONTACT_AUTO, SB_CONTACT_TETS};
  for (int m = 0; m < 3; ++m) {
    sb_world* w = world_for_contact();
    sb_tool_def t = sb_default_tool_def();
    t.shape = SB_TOOL_BOX;
    t.half_extents[0] = 0.001, t.half_extents[1] = 0.03, t.half_extents[2] = 0.02;
    t.pose.position[0] = 0.055, t.pose.position[1] = 0.05, t.pose.position[2] = 0.075;
    t.contact = modes[m];
    int32_t id;
    SB_CHECK(sb_tool_create(w, &t, &id));
    for (int k = 1; k <= 60; ++k) {
      sb_pose p = t.pose;
      p.position[2] = 0.075 - 0.0005 * k;  // blade bottom 5 mm into the block at the end
      SB_CHECK(sb_tool_set_pose(w, id, &p));
      SB_CHECK(sb_world_step(w, 1));
    }
    double f[3];
    SB_CHECK(sb_tool_get_wrench(w, id, f, nullptr, nullptr));
    force[m] = f[2];
    sb_world_destroy(w);
  }
  std::printf("blade force: nodes only %.4f N, auto %.4f N, tets %.4f N\n", force[0], force[1],
              force[2]);
  assert_true(force[0] < 1e-9);
  assert_true(force[1] > 0.05);
  assert_true(force[2] > 0.05);
}

// Every shape presses back, and a rotated cylinder works like the paper's Fig. 6.
static void test_all_shapes_press(void**) {
  const double h = 0.7071067811865476;
  for (int s = 0; s < SB_TOOL_SHAPE_COUNT; ++s) {
    sb_world* w = world_for_contact();
    sb_tool_def t = sb_default_tool_def();
    t.shape = sb_tool_shape(s);
    t.radius = 0.012;
    t.half_length = 0.03;
    t.half_extents[0] = t.half_extents[1] = 0.015, t.half_extents[2] = 0.01;
    if (s == SB_TOOL_CYLINDER || s == SB_TOOL_CAPSULE) {  // axis along world y
      t.pose.orientation[0] = h, t.pose.orientation[1] = h;
    }
    const double start = 0.05 + (s == SB_TOOL_BOX ? 0.01 : 0.012) + 0.002;
    t.pose.position[0] = 0.05, t.pose.position[1] = 0.05, t.pose.position[2] = start;
    int32_t id;
    SB_CHECK(sb_tool_create(w, &t, &id));
    sb_pose p = t.pose;
    for (int k = 1; k <= 50; ++k) {
      p.position[2] = start - 0.0002 * k;
      SB_CHECK(sb_tool_set_pose(w, id, &p));
      SB_CHECK(sb_world_step(w, 1));
    }
    double f[3];
    int32_t n;
    SB_CHECK(sb_tool_get_wrench(w, id, f, nullptr, &n));
    std::printf("shape %d: %d contacts, %.4f N\n", s, n, f[2]);
    assert_true(n > 0 && f[2] > 0.01);
    assert_int_equal(nodes_inside(w, t, p, 1e-9), 0);
    sb_world_destroy(w);
  }
}

static void test_tool_arguments(void**) {
  sb_world* w = world_for_contact();
  sb_tool_def t = sb_default_tool_def();
  int32_t id = -7;
  t.radius = 0;
  assert_int_equal(sb_tool_create(w, &t, &id), SB_ERR_INVALID);
  assert_non_null(strstr(sb_last_error(), "radius"));
  t = sb_default_tool_def();
  t.shape = sb_tool_shape(9);
  assert_int_equal(sb_tool_create(w, &t, &id), SB_ERR_RANGE);
  t = sb_default_tool_def();
  t.pose.orientation[0] = 0;
  assert_int_equal(sb_tool_create(w, &t, &id), SB_ERR_INVALID);
  sb_tool_def raw;
  std::memset(&raw, 0, sizeof raw);
  assert_int_equal(sb_tool_create(w, &raw, &id), SB_ERR_INVALID);
  assert_non_null(strstr(sb_last_error(), "sb_default_tool_def"));
  t = sb_default_tool_def();
  SB_CHECK(sb_tool_create(w, &t, &id));
  sb_pose p = t.pose;
  p.position[1] = INFINITY;
  assert_int_equal(sb_tool_set_pose(w, id, &p), SB_ERR_INVALID);
  p = t.pose;
  p.orientation[0] = 2;  // normalised, accepted
  SB_CHECK(sb_tool_set_pose(w, id, &p));
  sb_pose got;
  SB_CHECK(sb_tool_get_pose(w, id, &got));
  assert_true(std::fabs(got.orientation[0] - 1) < 1e-15);
  assert_int_equal(sb_tool_set_pose(w, id + 1, &p), SB_ERR_RANGE);
  assert_int_equal(sb_tool_place(w, id + 1, &p), SB_ERR_RANGE);
  assert_int_equal(sb_tool_place(w, id, nullptr), SB_ERR_NULL);
  p.position[1] = NAN;
  assert_int_equal(sb_tool_place(w, id, &p), SB_ERR_INVALID);
  p = t.pose;
  SB_CHECK(sb_tool_destroy(w, id));
  assert_int_equal(sb_tool_set_pose(w, id, &p), SB_ERR_RANGE);
  assert_non_null(strstr(sb_last_error(), "destroyed"));
  assert_int_equal(sb_tool_get_wrench(w, id, nullptr, nullptr, nullptr), SB_ERR_RANGE);
  sb_world_destroy(w);
}

// sb_tool_place puts a tool down without a path: from above the block to below it in one step,
// set_pose sweeps through and drags the nodes it meets down; place leaves the block alone.
static void test_place_does_not_sweep(void**) {
  for (const bool place : {false, true}) {
    sb_world* w = sbt::paper_world(sb_default_world_def());
    sb_tool_def t = sb_default_tool_def();
    t.pose.position[0] = t.pose.position[1] = 0.05;
    t.pose.position[2] = 0.1;
    int32_t id;
    SB_CHECK(sb_tool_create(w, &t, &id));
    sb_pose below = t.pose;
    below.position[2] = -0.05;
    SB_CHECK(place ? sb_tool_place(w, id, &below) : sb_tool_set_pose(w, id, &below));
    SB_CHECK(sb_world_step(w, 1));
    int32_t contacts = -1;
    SB_CHECK(sb_tool_get_wrench(w, id, nullptr, nullptr, &contacts));
    std::vector<double> x(3 * 726);
    SB_CHECK(sb_world_get_positions(w, x.data(), 726));
    double lowest = INFINITY;
    for (int32_t i = 0; i < 726; ++i) lowest = std::min(lowest, x[size_t(3 * i + 2)]);
    std::printf("%s: %d contacts, lowest node at %.4f m\n", place ? "placed" : "swept", contacts,
                lowest);
    if (place) {
      assert_int_equal(contacts, 0);
      assert_true(lowest > -1e-6);
    } else {
      assert_true(contacts > 0 && lowest < -0.01);
    }
    sb_world_destroy(w);
  }
}

// --- the kernels alone ----------------------------------------------------------------------

namespace {

sb::Shape sphere_shape(double r) {
  sb::Shape s;
  s.kind = SB_TOOL_SPHERE;
  s.radius = r;
  return s;
}

sb_pose pose_at(double x, double y, double z) {
  sb_pose p = sb_default_tool_def().pose;
  p.position[0] = x, p.position[1] = y, p.position[2] = z;
  return p;
}

// One tet with a right-angle corner at the origin and legs of 2 cm along the axes.
sb_world* one_tet_world(sb_world_def def = sb_default_world_def()) {
  sb_world* w = nullptr;
  SB_CHECK(sb_world_create(&def, &w));
  const double x[12] = {0, 0, 0, 0.02, 0, 0, 0, 0.02, 0, 0, 0, 0.02};
  const int32_t t[4] = {0, 1, 2, 3};
  SB_CHECK(sb_world_add_mesh(w, x, 4, t, 1));
  return w;
}

}  // namespace

// The swept tool's reach is bound + centre motion + rotation sweep; the broad phase keeps the
// free nodes whose path end lies within reach plus the node's own motion, in node order.
static void test_kernel_broad_phase(void**) {
  const sb::Shape s = sphere_shape(0.1);
  const sb::SweptTool t = sb::swept_tool(s, pose_at(0, 0, 0), pose_at(0.03, 0.04, 0), 0.5);
  assert_true(std::fabs(t.reach - 0.15) < 1e-15);  // no rotation: 0.1 + 0.05
  assert_true(t.vt[0] == 0.06 && t.vt[1] == 0.08 && t.vt[2] == 0);
  const double x1[] = {
      0.03,  0.04, 0,     // 0: at the centre
      0.03,  0.04, 0.16,  // 1: just out of reach, not moving
      0.03,  0.04, 0.16,  // 2: the same end, but it moved 0.02: in reach
      0.03,  0.04, 0.01,  // 3: inside, anchored
      -0.11, 0.04, 0,     // 4: 0.14 from the end centre, not moving
      1,     1,    1,     // 5: far
  };
  double x0[18];
  for (int i = 0; i < 18; ++i) x0[i] = x1[i];
  x0[3 * 2 + 2] = 0.18;
  const uint8_t anchored[] = {0, 0, 0, 1, 0, 0};
  int32_t out[6];
  const int32_t n = sb::contact_broad_phase_range(t, 0, 6, anchored, x0, x1, out);
  assert_int_equal(n, 3);
  assert_int_equal(out[0], 0);
  assert_int_equal(out[1], 2);
  assert_int_equal(out[2], 4);
  // A chunk of the nodes: its own, from out[0].
  assert_int_equal(sb::contact_broad_phase_range(t, 2, 6, anchored, x0, x1, out), 2);
  assert_int_equal(out[0], 2);
  assert_int_equal(out[1], 4);
  // A quarter turn of a capsule adds its bounding radius x the angle.
  sb::Shape c;
  c.kind = SB_TOOL_CAPSULE;
  c.radius = 0.01, c.half_length = 0.03;  // bounding radius 0.04
  sb_pose turned = pose_at(0, 0, 0);
  turned.orientation[0] = turned.orientation[3] = std::sqrt(0.5);
  const sb::SweptTool r = sb::swept_tool(c, pose_at(0, 0, 0), turned, 1);
  assert_true(std::fabs(r.reach - (0.04 + 0.04 * M_PI / 2)) < 1e-12);
}

// Per-node projection: a node that started inside slides to the nearest surface point, one that
// entered from outside is held where it entered, one that passed by is left alone; held nodes
// lose the velocity into the tool only.
static void test_kernel_project_nodes(void**) {
  const sb::Shape s = sphere_shape(0.1);
  const sb::SweptTool t = sb::swept_tool(s, pose_at(0, 0, 0), pose_at(0, 0, 0), 0.01);
  const double x0[] = {0.05, 0, 0, 0, 0.3, 0, 0.3, 0.3, 0};
  double x1[] = {0.06, 0, 0, 0, 0, 0, 0.3, 0.2, 0};
  double v1[] = {-1, 0.5, 0, 0, -2, 0.25, -1, -1, 0};
  const int32_t nodes[] = {0, 1, 2};
  int32_t held[3] = {-1, -1, -1};
  double normals[9] = {};
  const int32_t n = sb::contact_project_nodes(t, 1e-8, nodes, 3, x0, x1, v1, held, normals);
  assert_int_equal(n, 2);
  assert_int_equal(held[0], 0);
  assert_int_equal(held[1], 1);
  const double want_x[] = {0.1, 0, 0, 0, 0.1, 0};
  const double want_n[] = {1, 0, 0, 0, 1, 0};
  const double want_v[] = {0, 0.5, 0, 0, 0, 0.25};
  for (int k = 0; k < 6; ++k) {
    assert_true(std::fabs(x1[k] - want_x[k]) < 1e-15);
    assert_true(std::fabs(normals[k] - want_n[k]) < 1e-15);
    assert_true(std::fabs(v1[k] - want_v[k]) < 1e-15);
  }
  for (int k = 6; k < 9; ++k) assert_true(x1[k] == (k == 6 ? 0.3 : k == 7 ? 0.2 : 0));
  assert_true(v1[6] == -1 && v1[7] == -1);  // untouched
}

// The reaction's skin: a node the projection leaves outside within the skin is listed with its
// weight 1 - d / width and the normal of its nearest surface point, in list order; a held node
// and a node beyond the skin are not; without a skin nothing is listed.
static void test_kernel_project_nodes_skin(void**) {
  const sb::Shape s = sphere_shape(0.1);
  const sb::SweptTool t = sb::swept_tool(s, pose_at(0, 0, 0), pose_at(0, 0, 0), 0.01);
  // node 0 inside (held), 1 at 0.104 on y (in the skin of 0.01: weight 0.6), 2 at 0.2 (beyond),
  // 3 at 0.1075 along (0, 0.6, 0.8) (weight 0.25)
  const double x0[] = {0.05, 0, 0, 0, 0.104, 0, 0, 0.2, 0, 0, 0.0645, 0.086};
  for (const bool with_skin : {true, false}) {
    double x1[12];
    for (int k = 0; k < 12; ++k) x1[k] = x0[k];
    double v1[12] = {};
    const int32_t nodes[] = {0, 1, 2, 3};
    int32_t held[4] = {-1, -1, -1, -1}, skin_nodes[4] = {-1, -1, -1, -1};
    double normals[12] = {}, skin_normals[12] = {}, weights[4] = {};
    sb::ContactSkin skin;
    skin.width = with_skin ? 0.01 : 0;
    skin.nodes = skin_nodes, skin.normals = skin_normals, skin.weights = weights;
    const int32_t n =
        sb::contact_project_nodes(t, 1e-8, nodes, 4, x0, x1, v1, held, normals, &skin);
    assert_int_equal(n, 1);
    assert_int_equal(held[0], 0);
    if (!with_skin) {
      assert_int_equal(skin.count, 0);
      continue;
    }
    assert_int_equal(skin.count, 2);
    assert_int_equal(skin_nodes[0], 1);
    assert_int_equal(skin_nodes[1], 3);
    assert_true(std::fabs(weights[0] - 0.6) < 1e-12);
    assert_true(std::fabs(weights[1] - 0.25) < 1e-12);
    const double want_n[] = {0, 1, 0, 0, 0.6, 0.8};
    for (int k = 0; k < 6; ++k) assert_true(std::fabs(skin_normals[k] - want_n[k]) < 1e-12);
    for (int k = 3; k < 12; ++k) assert_true(x1[k] == x0[k]);  // only the held node moved
  }
}

// Tet push-out: a sphere whose cap rises 2 mm through the tet's base pushes the whole tet up by
// 2 mm (the shortest way out), stops its nodes' downward velocity and lists the free ones; an
// anchored corner stays; a tet already marked is not visited again.
static void test_kernel_push_tets(void**) {
  sb_world* w = one_tet_world();
  const sb::Topology& topo = w->topo;
  const sb::Shape s = sphere_shape(0.01);
  const sb_pose at = pose_at(0.005, 0.005, -0.008);
  const sb::SweptTool t = sb::swept_tool(s, at, at, 0.01);
  for (const bool anchor_first : {false, true}) {
    std::vector<double> x(w->rest.begin(), w->rest.begin() + 12), v(12, 0.0);
    for (int i = 0; i < 4; ++i) v[size_t(3 * i + 2)] = -1, v[size_t(3 * i)] = 0.5;
    const uint8_t anchored[4] = {uint8_t(anchor_first), 0, 0, 0};
    int32_t mark[1] = {0};
    int32_t held[8] = {2, -1, -1, -1, -1, -1, -1, -1};  // node 2 already held by node contact
    double normals[24] = {};
    const int32_t n = sb::contact_push_tets(t, 1, topo, anchored, x.data(), v.data(), mark, 7, held,
                                            normals, 1, 8);
    assert_int_equal(mark[0], 7);
    // Nodes pushed are listed once among those the push-out adds (node 2 again, too).
    assert_int_equal(n, anchor_first ? 4 : 5);
    for (int32_t j = 1; j < n; ++j) {
      assert_int_equal(held[j], j - (anchor_first ? 0 : 1));
      assert_true(std::fabs(normals[3 * j + 2] - 1) < 1e-9);
    }
    for (int i = 0; i < 4; ++i) {
      const bool fixed = anchor_first && i == 0;
      const double dz = x[size_t(3 * i + 2)] - w->rest[size_t(3 * i + 2)];
      assert_true(std::fabs(dz - (fixed ? 0 : 0.002)) < 1e-9);
      assert_true(std::fabs(x[size_t(3 * i)] - w->rest[size_t(3 * i)]) < 1e-9);
      assert_true(std::fabs(v[size_t(3 * i + 2)] - (fixed ? -1 : 0)) < 1e-9);
      assert_true(std::fabs(v[size_t(3 * i)] - 0.5) < 1e-9);  // tangential: kept
    }
    // Visited already under this mark: nothing moves.
    const std::vector<double> before = x;
    assert_int_equal(sb::contact_push_tets(t, 1, topo, anchored, x.data(), v.data(), mark, 7, held,
                                           normals, 0, 8),
                     0);
    assert_true(x == before);
  }
  sb_world_destroy(w);
}

// Reaction sum: a held node pressed 2 mm down into its springs pushes back along the normal
// (the normal part of spring force + weight only); a node whose load points away from the tool
// adds nothing; both add their kinetic energy.
static void test_kernel_reaction(void**) {
  sb_world* w = one_tet_world();
  const double k = 30, m = 0.01, g[3] = {0.5, 0, -1};
  std::vector<double> x(w->rest.begin(), w->rest.begin() + 12);
  x[11] -= 0.002;  // node 3 (0, 0, 0.02) down to 0.018
  std::vector<double> v(12, 0.0);
  v[9] = 1, v[10] = 2, v[11] = 2;  // node 3: |v|^2 = 9
  v[0] = 1;                        // node 0: |v|^2 = 1
  // Node 3's springs by hand: to node 0 along z, to nodes 1 and 2 along the diagonals.
  double fs[3] = {m * g[0], m * g[1], m * g[2]};
  for (int other = 0; other < 3; ++other) {
    double d[3], l = 0;
    for (int c = 0; c < 3; ++c)
      d[c] = x[size_t(9 + c)] - x[size_t(3 * other + c)], l += d[c] * d[c];
    l = std::sqrt(l);
    const double l0 = other == 0 ? 0.02 : 0.02 * std::sqrt(2.0);
    for (int c = 0; c < 3; ++c) fs[c] -= k * (l - l0) * d[c] / l;
  }
  assert_true(fs[2] > 0);  // compressed: it pushes up, into a tool pressing down
  const int32_t held[2] = {3, 0};
  const double normals[6] = {0, 0, -1, 0, 0, -1};
  const double centre[3] = {0.01, 0, 0.03};
  double force[3] = {0, 0, 0}, torque[3] = {0, 0, 0};
  sb::ContactCheck check;
  sb::contact_reaction(w->topo, w->mass.data(), g, x.data(), v.data(), held, normals, 2, centre,
                       force, torque, check);
  assert_true(force[0] == 0 && force[1] == 0);
  assert_true(std::fabs(force[2] - fs[2]) < 1e-12);
  // torque = r x F with r = x3 - centre = (-0.01, 0, -0.012), F = (0, 0, fs_z)
  assert_true(std::fabs(torque[0] - 0) < 1e-15);
  assert_true(std::fabs(torque[1] - 0.01 * fs[2]) < 1e-14);
  assert_true(std::fabs(torque[2]) < 1e-15);
  assert_true(std::fabs(check.kinetic - 0.5 * m * 10) < 1e-15);
  assert_true(check.finite);
  v[10] = NAN;
  sb::contact_reaction(w->topo, w->mass.data(), g, x.data(), v.data(), held, normals, 1, centre,
                       force, torque, check);
  assert_false(std::isfinite(check.kinetic));
  x[9] = INFINITY;
  check = sb::ContactCheck();
  sb::contact_reaction(w->topo, w->mass.data(), g, x.data(), v.data(), held, normals, 1, centre,
                       force, torque, check);
  assert_false(check.finite);
  sb_world_destroy(w);
}

// The reaction with a skin: every node adds its weighted normal part whatever its sign (held
// ones at weight 1), so a pulling node takes from a pressing one; a sum that opposes the
// pressing parts, or a tool holding no node, gives no force.
static void test_kernel_reaction_skin(void**) {
  sb_world* w = one_tet_world();
  const double g[3] = {0.5, 0, -1};
  std::vector<double> x(w->rest.begin(), w->rest.begin() + 12);
  x[11] -= 0.002;  // node 3 pressed 2 mm down: it pushes up, node 0 below it is pushed down
  const std::vector<double> v(12, 0.0);
  auto load = [&](int32_t i) {  // spring force + weight
    double f[3];
    sb::node_spring_force(w->topo, x.data(), i, f);
    for (int c = 0; c < 3; ++c) f[c] += w->mass[size_t(i)] * g[c];
    return std::vector<double>{f[0], f[1], f[2]};
  };
  const std::vector<double> f3 = load(3), f0 = load(0);
  assert_true(f3[2] > 0 && f0[2] < 0);
  const double down[3] = {0, 0, -1};  // the tool's outward normal at both nodes
  const double centre[3] = {0.01, 0, 0.03};
  // The reaction of the held nodes (count of them, normal down) and of one skin node at
  // weight (none if skin_node < 0), into fresh sums; with_skin false: the paper's held set.
  struct Wrench {
    double force[3] = {0, 0, 0}, torque[3] = {0, 0, 0};
  };
  auto react = [&](const int32_t* held, int32_t count, int32_t skin_node, double weight,
                   bool with_skin = true) {
    int32_t nodes[1] = {skin_node};
    double normals[3] = {0, 0, -1}, weights[1] = {weight};
    sb::ContactSkin skin;
    skin.width = 0.003, skin.nodes = nodes, skin.normals = normals, skin.weights = weights;
    skin.count = skin_node < 0 ? 0 : 1;
    Wrench r;
    sb::ContactCheck check;
    sb::contact_reaction(w->topo, w->mass.data(), g, x.data(), v.data(), held, down, count, centre,
                         r.force, r.torque, check, with_skin ? &skin : nullptr);
    assert_true(check.finite);
    return r;
  };
  auto zero = [](const Wrench& r) {
    for (int d = 0; d < 3; ++d)
      if (r.force[d] != 0 || r.torque[d] != 0) return false;
    return true;
  };
  const int32_t held3[1] = {3}, held0[1] = {0};
  {
    // node 3 held presses (fn = -f3z), node 0 in the skin pulls (fn = -f0z > 0) at weight 0.5:
    // the force is (f3z + 0.5 f0z) up, its moment about the centre from both points
    const Wrench r = react(held3, 1, 0, 0.5);
    const double fz3 = f3[2], fz0 = 0.5 * f0[2];
    assert_true(fz3 + fz0 > 0);
    assert_true(r.force[0] == 0 && r.force[1] == 0);
    assert_true(std::fabs(r.force[2] - (fz3 + fz0)) < 1e-12);
    // r3 = (-0.01, 0, -0.012), r0 = (-0.01, 0, -0.03): torque_y = -r_x F_z
    assert_true(std::fabs(r.torque[1] - 0.01 * (fz3 + fz0)) < 1e-14);
    // without the skin the same held node gives the paper's reaction, f3z
    assert_true(std::fabs(react(held3, 1, 0, 0.5, false).force[2] - fz3) < 1e-12);
  }
  // node 0 held pulls and node 3 in the skin presses at a weight that makes the pressing part a
  // tenth of the pull: the sum opposes what presses, no force; at full weight the press wins by
  // f3z + f0z
  assert_true(zero(react(held0, 1, 3, 0.1 * -f0[2] / f3[2])));
  assert_true(f3[2] + f0[2] > 0);
  assert_true(std::fabs(react(held0, 1, 3, 1).force[2] - (f3[2] + f0[2])) < 1e-12);
  // a pulling node alone: nothing presses, no force
  assert_true(zero(react(held0, 1, -1, 0)));
  // a pressing node in the skin but none held: the tool touches nothing
  assert_true(zero(react(nullptr, 0, 3, 1)));
  sb_world_destroy(w);
}

// The broad phase passes over a node chunk whose box (where its free nodes ended the substep,
// and how far the farthest moved) is out of the tool's reach: empty and far boxes are passed
// over, a box within reach or one that is not finite is not, and the margin keeps a node exactly
// at the reach listed.
static void test_kernel_box_out_of_reach(void**) {
  const sb::Shape s = sphere_shape(0.02);
  const sb::SweptTool st = sb::swept_tool(s, pose_at(0, 0, 0), pose_at(0, 0, 0), 1e-3);
  sb::NodeBox box{{0.1, -1, -1}, {0.2, 1, 1}, 0.0};
  assert_true(sb::contact_box_out_of_reach(st, box));
  box.motion2 = 0.09 * 0.09;  // a node moved 9 cm: within reach + 9 cm
  assert_false(sb::contact_box_out_of_reach(st, box));
  box.motion2 = 0;
  box.lo[0] = st.reach;  // a node at the reach exactly is listed by the broad phase
  assert_false(sb::contact_box_out_of_reach(st, box));
  const double node[3] = {st.reach, 0, 0};
  int32_t out[1];
  const uint8_t free_node = 0;
  assert_int_equal(sb::contact_broad_phase_range(st, 0, 1, &free_node, node, node, out), 1);
  box.lo[0] = NAN;
  assert_false(sb::contact_box_out_of_reach(st, box));
  const sb::NodeBox empty{{INFINITY, INFINITY, INFINITY}, {-INFINITY, -INFINITY, -INFINITY}, 0};
  assert_true(sb::contact_box_out_of_reach(st, empty));
  sb::contact_box_skipping(false);
  assert_false(sb::contact_box_out_of_reach(st, empty));
  sb::contact_box_skipping(true);
}

// A 20x20x10 block (ten node chunks) pressed by two spheres: with the chunks' boxes the steps
// are the same bits as without, on one thread and two (the second tool's broad phase, after the
// first moved nodes, does without them).
static void test_boxes_same_bits(void**) {
  for (int threads = 1; threads <= 2; ++threads) {
    sb_world* w[2];
    int32_t tool[2][2];
    sb_tool_def t = sb_default_tool_def();
    t.radius = 0.01;
    for (int k = 0; k < 2; ++k) {
      sb_world_def def = sb_default_world_def();
      def.fracture = 1;
      def.threads = threads;
      SB_CHECK(sb_world_create(&def, &w[k]));
      sb_box_def box = sb_default_box_def();
      box.cells[0] = box.cells[1] = 20, box.cells[2] = 10;
      box.cell_size = 0.005;
      SB_CHECK(sb_world_add_box(w[k], &box));
      const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
      SB_CHECK(sb_world_anchor_region(w[k], lo, hi, nullptr));
      t.pose.position[0] = 0.05, t.pose.position[1] = 0.05, t.pose.position[2] = 0.061;
      SB_CHECK(sb_tool_create(w[k], &t, &tool[k][0]));
      t.pose.position[0] = 0.02, t.pose.position[1] = 0.08;
      SB_CHECK(sb_tool_create(w[k], &t, &tool[k][1]));
    }
    for (int step = 1; step <= 150; ++step) {
      for (int k = 0; k < 2; ++k) {
        for (int j = 0; j < 2; ++j) {
          sb_pose p;
          SB_CHECK(sb_tool_get_pose(w[k], tool[k][j], &p));
          p.position[2] -= 0.0001;
          SB_CHECK(sb_tool_set_pose(w[k], tool[k][j], &p));
        }
        sb::contact_box_skipping(k == 0);
        SB_CHECK(sb_world_step(w[k], 1));
        sb::contact_box_skipping(true);
      }
      assert_true(sbt::hash(w[0]) == sbt::hash(w[1]));
      for (int j = 0; j < 2; ++j) {
        double f0[3], f1[3], q0[3], q1[3];
        SB_CHECK(sb_tool_get_wrench(w[0], tool[0][j], f0, q0, nullptr));
        SB_CHECK(sb_tool_get_wrench(w[1], tool[1][j], f1, q1, nullptr));
        assert_memory_equal(f0, f1, sizeof f0);
      }
    }
    double f[3], q[3];
    SB_CHECK(sb_tool_get_wrench(w[0], tool[0][0], f, q, nullptr));
    assert_true(f[2] > 0.1);  // N: it pressed
    // the first tool's broad phase passed over most of the ten chunks each step (measured: 7.2
    // a step); the second tool's and the run without boxes over none
    print_message("chunks passed over: %lld in 150 steps\n",
                  (long long)w[0]->contact.chunks_passed_over);
    assert_true(w[0]->contact.chunks_passed_over > 150);
    assert_int_equal(w[1]->contact.chunks_passed_over, 0);
    for (sb_world* x : w) sb_world_destroy(x);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_sphere_press_force_grows),
      cmocka_unit_test(test_swept_contact_catches_fast_tool),
      cmocka_unit_test(test_thin_tool_cannot_slip),
      cmocka_unit_test(test_all_shapes_press),
      cmocka_unit_test(test_tool_arguments),
      cmocka_unit_test(test_place_does_not_sweep),
      cmocka_unit_test(test_kernel_broad_phase),
      cmocka_unit_test(test_contact_skin_moves_nothing),
      cmocka_unit_test(test_kernel_project_nodes),
      cmocka_unit_test(test_kernel_project_nodes_skin),
      cmocka_unit_test(test_kernel_reaction_skin),
      cmocka_unit_test(test_kernel_push_tets),
      cmocka_unit_test(test_kernel_reaction),
      cmocka_unit_test(test_kernel_box_out_of_reach),
      cmocka_unit_test(test_boxes_same_bits),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
