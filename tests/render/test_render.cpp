// The OSMesa renderer: headless, the body where the camera says, crack colour only after splits,
// identical bytes for identical state, snapshots that are copies, PNG files that read back, and
// every bad argument refused with a status and a message.
#include <png.h>
#include <stdlib.h>
#include <unistd.h>

#include <string>

#include "counting_alloc.hpp"  // capture between steps must not allocate
#include "render/snapshot.hpp"
#include "softbreak/softbreak_render.h"
#include "support.hpp"

namespace {

struct Image {
  int w = 0, h = 0;
  std::vector<uint8_t> rgba;
  const uint8_t* at(int x, int y) const { return &rgba[(size_t(y) * size_t(w) + size_t(x)) * 4]; }
};

sb_renderer* make_renderer(const sb_render_def& def) {
  sb_renderer* r = nullptr;
  SB_CHECK(sb_render_create(&def, &r));
  return r;
}

Image render(sb_renderer* r, const sb_world* w) {
  sb_render_def def;
  SB_CHECK(sb_render_get_def(r, &def));
  Image im;
  im.w = def.width, im.h = def.height;
  im.rgba.assign(size_t(im.w) * size_t(im.h) * 4, 0);
  SB_CHECK(sb_render_world(r, w, im.rgba.data(), int32_t(im.rgba.size())));
  return im;
}

// A plain white background and nothing but the body, for counting pixels.
sb_render_def bare_def() {
  sb_render_def d = sb_default_render_def();
  d.style.show_floor = 0;
  d.style.show_anchors = 0;
  d.style.tools = SB_RENDER_TOOLS_HIDDEN;
  for (int k = 0; k < 3; ++k) d.style.background_top[k] = d.style.background_bottom[k] = 1.0;
  return d;
}

bool is_background(const uint8_t* p) {
  return p[0] >= 250 && p[1] >= 250 && p[2] >= 250;
}

// The default crack colour is orange-red; lit or not, red dominates it, which neither the blue
// body, the grey tools and floor nor the background ever do.
bool is_crack(const uint8_t* p) {
  return p[0] > 60 && p[0] > 1.6 * p[1] && p[0] > 1.8 * p[2];
}

int count_crack(const Image& im) {
  int n = 0;
  for (int y = 0; y < im.h; ++y)
    for (int x = 0; x < im.w; ++x) n += is_crack(im.at(x, y));
  return n;
}

// Cuts the paper block in two along x = 0.05 (every node on that plane split) and moves the
// +x half 1 cm away, so that the crack faces face the camera.
void cut_block(sb_world* w) {
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> p(size_t(3 * c.nodes));
  SB_CHECK(sb_world_get_positions(w, p.data(), c.nodes));
  const double n[3] = {1, 0, 0};
  for (int32_t i = 0; i < c.nodes; ++i)
    if (std::fabs(p[size_t(3 * i)] - 0.05) < 1e-9) SB_CHECK(sb_world_split_node(w, i, n, nullptr));
  SB_CHECK(sb_world_get_counts(w, &c));
  assert_true(c.nodes > 726);
  int32_t fragments = 0;
  SB_CHECK(sb_world_fragment_count(w, &fragments));
  assert_int_equal(fragments, 2);
  // The +x half: the corners of tets whose centroid lies beyond the cut.
  std::vector<int32_t> tets(size_t(4 * c.tets));
  SB_CHECK(sb_world_get_tets(w, tets.data(), c.tets));
  p.resize(size_t(3 * c.nodes));
  SB_CHECK(sb_world_get_positions(w, p.data(), c.nodes));
  std::vector<uint8_t> right(size_t(c.nodes), 0);
  for (int32_t t = 0; t < c.tets; ++t) {
    double cx = 0;
    for (int k = 0; k < 4; ++k) cx += 0.25 * p[size_t(3 * tets[size_t(4 * t + k)])];
    if (cx > 0.05)
      for (int k = 0; k < 4; ++k) right[size_t(tets[size_t(4 * t + k)])] = 1;
  }
  for (int32_t i = 0; i < c.nodes; ++i)
    if (right[size_t(i)]) p[size_t(3 * i)] += 0.01;
  SB_CHECK(sb_world_set_state(w, p.data(), nullptr, c.nodes));
}

// Cuts the free paper block by the plane x = 0.0437 (off the lattice: the copies of the tets in
// the cells at 0.04 < x < 0.05 hold the material on their side, their whole shape reaching to
// their virtual nodes), then moves each half `apart` away from the plane along x.
void cut_block_off_lattice(sb_world* w, double apart) {
  sbt::cut_in_two(w, 0.0437);
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  assert_true(c.cut_tets > 0);
  std::vector<int32_t> tets(size_t(4 * c.tets)), frag(size_t(c.tets));
  SB_CHECK(sb_world_get_tets(w, tets.data(), c.tets));
  SB_CHECK(sb_world_get_tet_fragments(w, frag.data(), c.tets));
  std::vector<double> p(size_t(3 * c.nodes));
  SB_CHECK(sb_world_get_positions(w, p.data(), c.nodes));
  // A node's fragment is its tets' (virtual nodes belong to one copy); fragment 0 holds tet 0,
  // at the origin: the low-x half.
  std::vector<int32_t> node_frag(size_t(c.nodes), -1);
  for (int32_t t = 0; t < c.tets; ++t)
    for (int k = 0; k < 4; ++k) node_frag[size_t(tets[size_t(4 * t + k)])] = frag[size_t(t)];
  for (int32_t i = 0; i < c.nodes; ++i)
    p[size_t(3 * i)] += node_frag[size_t(i)] == 0 ? -apart : apart;
  SB_CHECK(sb_world_set_state(w, p.data(), nullptr, c.nodes));
}

bool read_png(const char* path, Image& out) {
  png_image img;
  std::memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&img, path)) return false;
  img.format = PNG_FORMAT_RGBA;
  out.w = int(img.width), out.h = int(img.height);
  out.rgba.assign(PNG_IMAGE_SIZE(img), 0);
  return png_image_finish_read(&img, nullptr, out.rgba.data(), 0, nullptr) != 0;
}

std::string temp_dir() {
  char dir[] = "/tmp/sb_renderXXXXXX";
  assert_non_null(mkdtemp(dir));
  return dir;
}

void expect_error(sb_status got, sb_status want, const char* needle) {
  if (got != want)
    fail_msg("status %s, expected %s (%s)", sb_status_name(got), sb_status_name(want),
             sb_last_error());
  if (!std::strstr(sb_last_error(), needle))
    fail_msg("message '%s' does not mention '%s'", sb_last_error(), needle);
}

}  // namespace

// No display, no X: the context is OSMesa's own, and the picture is not empty.
static void test_headless(void**) {
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
  sb_world* w = sbt::paper_world();
  sb_renderer* r = make_renderer(sb_default_render_def());
  const Image im = render(r, w);
  assert_int_equal(im.w, 640);
  assert_int_equal(im.h, 480);
  int distinct_rows = 0;
  for (int y = 1; y < im.h; ++y) distinct_rows += std::memcmp(im.at(0, y), im.at(0, y - 1), 3) != 0;
  for (size_t i = 3; i < im.rgba.size(); i += 4) assert_int_equal(im.rgba[i], 255);
  assert_true(distinct_rows > 10);  // a gradient and a body, not one flat colour
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// Looking straight down at the block, its top face covers exactly its projected rectangle.
static void test_body_where_camera_says(void**) {
  sb_world* w = sbt::paper_world();
  sb_render_def d = bare_def();
  const double height = 0.5, fov = 20;
  const double eye[3] = {0.05, 0.05, height}, target[3] = {0.05, 0.05, 0.0}, up[3] = {0, 1, 0};
  for (int k = 0; k < 3; ++k)
    d.camera.position[k] = eye[k], d.camera.target[k] = target[k], d.camera.up[k] = up[k];
  d.camera.fov_degrees = fov;
  sb_renderer* r = make_renderer(d);
  const Image im = render(r, w);
  // The top face z = 0.05 spans x, y in [0, 0.1]; from above its centre, nothing else shows.
  const double t = std::tan(fov * M_PI / 360), half = 0.05 / (height - 0.05);
  const double half_px_y = half / t * im.h / 2, half_px_x = half / t * im.h / 2;  // square pixels
  const double cx = im.w / 2.0, cy = im.h / 2.0, margin = 3;
  int inside = 0, inside_hit = 0, outside = 0, outside_hit = 0;
  for (int y = 0; y < im.h; ++y)
    for (int x = 0; x < im.w; ++x) {
      const double dx = std::fabs(x + 0.5 - cx), dy = std::fabs(y + 0.5 - cy);
      const bool hit = !is_background(im.at(x, y));
      if (dx < half_px_x - margin && dy < half_px_y - margin) ++inside, inside_hit += hit;
      if (dx > half_px_x + margin || dy > half_px_y + margin) ++outside, outside_hit += hit;
    }
  std::printf("inside %d/%d covered, outside %d/%d\n", inside_hit, inside, outside_hit, outside);
  assert_true(inside > 10000);
  assert_true(inside_hit > 0.95 * inside);
  assert_true(outside_hit < 0.01 * outside);
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// Top row first: a camera with up = +y puts a tool at +y above the body's centre in the image.
static void test_rows_top_first(void**) {
  sb_world* w = sbt::paper_world();
  sb_tool_def td = sb_default_tool_def();
  td.radius = 0.01;
  td.pose.position[0] = 0.05, td.pose.position[1] = 0.15, td.pose.position[2] = 0.05;
  int32_t id;
  SB_CHECK(sb_tool_create(w, &td, &id));
  sb_render_def d = bare_def();
  d.style.tools = SB_RENDER_TOOLS_TRANSLUCENT;
  d.style.tool_opacity = 1;
  const double eye[3] = {0.05, 0.05, 0.5}, target[3] = {0.05, 0.05, 0}, up[3] = {0, 1, 0};
  for (int k = 0; k < 3; ++k)
    d.camera.position[k] = eye[k], d.camera.target[k] = target[k], d.camera.up[k] = up[k];
  sb_renderer* r = make_renderer(d);
  const Image im = render(r, w);
  // Tool pixels are grey (r ~ g ~ b, not white); the body is blue (b well above r).
  int tool_rows_sum = 0, tool_count = 0;
  for (int y = 0; y < im.h; ++y)
    for (int x = 0; x < im.w; ++x) {
      const uint8_t* p = im.at(x, y);
      if (!is_background(p) && std::abs(int(p[2]) - int(p[0])) < 12)
        tool_rows_sum += y, ++tool_count;
    }
  assert_true(tool_count > 100);
  assert_true(tool_rows_sum / tool_count < im.h / 2 - 60);
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// The crack colour is absent from an intact block and present once it is cut and opened.
static void test_crack_colour_only_after_splits(void**) {
  sb_world* w = sbt::paper_world();
  sb_render_def d = sb_default_render_def();
  d.style.tools = SB_RENDER_TOOLS_HIDDEN;
  sb_renderer* r = make_renderer(d);
  const Image before = render(r, w);
  assert_int_equal(count_crack(before), 0);
  cut_block(w);
  const Image after = render(r, w);
  const int crack = count_crack(after);
  std::printf("crack-coloured pixels: before 0, after %d\n", crack);
  assert_true(crack > 500);
  // With show_cracks off the same state has none.
  d.style.show_cracks = 0;
  SB_CHECK(sb_render_set_style(r, &d.style));
  assert_int_equal(count_crack(render(r, w)), 0);
  // Fragment colours: the two halves differ in colour, so more distinct colours than plain.
  d.style.show_cracks = 1;
  d.style.colour = SB_RENDER_COLOUR_FRAGMENT;
  SB_CHECK(sb_render_set_style(r, &d.style));
  const Image frag = render(r, w);
  assert_int_not_equal(std::memcmp(frag.rgba.data(), after.rgba.data(), after.rgba.size()), 0);
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// Fracture by a tool, through the real stepping path, shows crack colour too.
static void test_crack_colour_after_fracture(void**) {
  sb_world* w = sbt::paper_world();
  sb_tool_def td = sb_default_tool_def();
  td.pose.position[0] = td.pose.position[1] = 0.05, td.pose.position[2] = 0.07;
  int32_t id;
  SB_CHECK(sb_tool_create(w, &td, &id));
  sb_render_def d = sb_default_render_def();
  d.style.tools = SB_RENDER_TOOLS_HIDDEN;
  sb_renderer* r = make_renderer(d);
  assert_int_equal(count_crack(render(r, w)), 0);
  for (int k = 1; k <= 250; ++k) {
    sb_pose p = td.pose;
    p.position[2] = 0.07 - 0.05 * k / 250.0;
    SB_CHECK(sb_tool_set_pose(w, id, &p));
    SB_CHECK(sb_world_step(w, 1));
  }
  sb_stats st;
  SB_CHECK(sb_world_get_stats(w, &st));
  assert_true(st.splits_total > 0);
  const int crack = count_crack(render(r, w));
  std::printf("%lld splits, %d crack-coloured pixels\n", (long long)st.splits_total, crack);
  assert_true(crack > 100);
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// Same state, same bytes: twice through the world, and through a snapshot.
static void test_deterministic(void**) {
  sb_world* w = sbt::paper_world();
  cut_block(w);
  sb_tool_def td = sb_default_tool_def();
  td.pose.position[0] = td.pose.position[1] = 0.05, td.pose.position[2] = 0.06;
  int32_t id;
  SB_CHECK(sb_tool_create(w, &td, &id));
  sb_renderer* r = make_renderer(sb_default_render_def());
  const Image a = render(r, w), b = render(r, w);
  assert_int_equal(std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size()), 0);
  sb_render_snapshot* s = nullptr;
  SB_CHECK(sb_render_snapshot_create(&s));
  SB_CHECK(sb_render_snapshot_capture(s, w));
  std::vector<uint8_t> c(a.rgba.size());
  SB_CHECK(sb_render_draw_snapshot(r, s, c.data(), int32_t(c.size())));
  assert_int_equal(std::memcmp(a.rgba.data(), c.data(), c.size()), 0);
  // A second renderer of the same definition draws the same bytes too.
  sb_renderer* r2 = make_renderer(sb_default_render_def());
  const Image e = render(r2, w);
  assert_int_equal(std::memcmp(a.rgba.data(), e.rgba.data(), a.rgba.size()), 0);
  sb_render_destroy(r2);
  sb_render_snapshot_destroy(s);
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// A snapshot is a copy: drawing it after the world moved on (and split) shows the old state;
// capturing again picks up the new topology.
static void test_snapshot_is_a_copy(void**) {
  sb_world* w = sbt::paper_world();
  sb_renderer* r = make_renderer(sb_default_render_def());
  const Image intact = render(r, w);
  sb_render_snapshot* s = nullptr;
  SB_CHECK(sb_render_snapshot_create(&s));
  SB_CHECK(sb_render_snapshot_capture(s, w));
  cut_block(w);
  std::vector<uint8_t> img(intact.rgba.size());
  SB_CHECK(sb_render_draw_snapshot(r, s, img.data(), int32_t(img.size())));
  assert_int_equal(std::memcmp(intact.rgba.data(), img.data(), img.size()), 0);
  SB_CHECK(sb_render_snapshot_capture(s, w));
  SB_CHECK(sb_render_draw_snapshot(r, s, img.data(), int32_t(img.size())));
  Image cut;
  cut.w = intact.w, cut.h = intact.h, cut.rgba = img;
  assert_true(count_crack(cut) > 500);
  // An empty snapshot draws the background only.
  sb_render_snapshot* empty = nullptr;
  SB_CHECK(sb_render_snapshot_create(&empty));
  SB_CHECK(sb_render_draw_snapshot(r, empty, img.data(), int32_t(img.size())));
  sb_render_snapshot_destroy(empty);
  sb_render_snapshot_destroy(s);
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// The snapshot's surface is keyed on the topology version: steps without a split keep it, a
// split re-reads it (unless capturing motion only), and another world with the same counts,
// even at a destroyed world's address, never passes for the first. A marker written into the
// cached triangles shows whether they were read again.
static void test_snapshot_keyed_on_topology_version(void**) {
  sb_world* w = sbt::paper_world();
  sbr::Snapshot s;
  SB_CHECK(sbr::capture(w, s));
  uint64_t v = 0;
  SB_CHECK(sb_world_topology_version(w, &v));
  assert_true(s.topology == v);
  assert_int_equal(s.triangle_count(), 800);
  s.triangles[0] = -1;
  SB_CHECK(sb_world_step(w, 3));
  SB_CHECK(sbr::capture(w, s));
  assert_int_equal(s.triangles[0], -1);  // same topology: kept
  const double n[3] = {1, 0, 0};
  const int32_t middle = 5 + 11 * 5 + 121 * 2;
  SB_CHECK(sb_world_split_node(w, middle, n, nullptr));
  SB_CHECK(sbr::capture(w, s, true));
  assert_int_equal(s.triangles[0], -1);  // motion only: kept across the split
  assert_true(s.topology == v);
  SB_CHECK(sbr::capture(w, s));
  assert_true(s.triangles[0] >= 0);  // read again
  SB_CHECK(sb_world_topology_version(w, &v));
  assert_true(s.topology == v);
  // A fresh world of the same body: same counts as the intact one, a version of its own.
  sb_world_destroy(w);
  w = sbt::paper_world();
  sbr::Snapshot t;
  SB_CHECK(sbr::capture(w, t));
  t.triangles[0] = -1;
  sb_world_destroy(w);
  w = sbt::paper_world();
  SB_CHECK(sbr::capture(w, t));
  assert_true(t.triangles[0] >= 0);
  SB_CHECK(sbr::capture(w, t, true));  // nor is it kept for motion
  t.triangles[0] = -1;
  sb_world* other = sbt::paper_world();
  SB_CHECK(sbr::capture(other, t, true));
  assert_true(t.triangles[0] >= 0);
  sb_world_destroy(other);
  sb_world_destroy(w);
}

// Capturing probes tool ids past the last one; that must not leave a message behind.
static void test_capture_keeps_last_error(void**) {
  sb_world* w = sbt::paper_world();
  sb_tool_def td = sb_default_tool_def();
  int32_t a, b;
  SB_CHECK(sb_tool_create(w, &td, &a));
  SB_CHECK(sb_tool_create(w, &td, &b));
  SB_CHECK(sb_tool_destroy(w, a));
  assert_int_equal(sb_world_anchor_node(w, 99999, 1), SB_ERR_RANGE);
  const std::string before = sb_last_error();
  sb_render_snapshot* s = nullptr;
  SB_CHECK(sb_render_snapshot_create(&s));
  SB_CHECK(sb_render_snapshot_capture(s, w));
  assert_string_equal(sb_last_error(), before.c_str());
  sb_render_snapshot_destroy(s);
  sb_world_destroy(w);
}

// Every tool shape and style draws; a destroyed tool does not stop the ones after it.
static void test_tools_and_styles(void**) {
  sb_world* w = sbt::paper_world();
  const sb_tool_shape shapes[4] = {SB_TOOL_SPHERE, SB_TOOL_CYLINDER, SB_TOOL_CAPSULE, SB_TOOL_BOX};
  int32_t ids[4];
  for (int i = 0; i < 4; ++i) {
    sb_tool_def td = sb_default_tool_def();
    td.shape = shapes[i];
    td.radius = 0.008, td.half_length = 0.015;
    for (double& e : td.half_extents) e = 0.008;
    td.pose.position[0] = 0.02 + 0.02 * i, td.pose.position[1] = 0.05, td.pose.position[2] = 0.08;
    td.pose.orientation[0] = std::cos(0.3), td.pose.orientation[1] = std::sin(0.3);
    SB_CHECK(sb_tool_create(w, &td, &ids[i]));
  }
  SB_CHECK(sb_tool_destroy(w, ids[0]));
  sb_render_def d = sb_default_render_def();
  d.width = 160, d.height = 120;
  sb_renderer* r = make_renderer(d);
  const Image plain = render(r, w);
  for (sb_render_tools t : {SB_RENDER_TOOLS_WIREFRAME, SB_RENDER_TOOLS_HIDDEN}) {
    d.style.tools = t;
    SB_CHECK(sb_render_set_style(r, &d.style));
    const Image other = render(r, w);
    assert_int_not_equal(std::memcmp(plain.rgba.data(), other.rgba.data(), plain.rgba.size()), 0);
  }
  d.style.colour = SB_RENDER_COLOUR_STRAIN;
  d.style.show_legend = 1;
  d.style.smooth_shading = 0;
  d.style.lights = 1;
  d.style.show_edges = 0;
  SB_CHECK(sb_render_set_style(r, &d.style));
  render(r, w);
  sb_render_camera cam = d.camera;
  const double dir[3] = {0, 0, -1};
  cam.up[0] = 0, cam.up[1] = 1, cam.up[2] = 0;
  SB_CHECK(sb_render_fit_camera(r, w, dir, &cam));
  assert_true(std::fabs(cam.target[0] - 0.05) < 1e-12 && std::fabs(cam.target[2] - 0.025) < 1e-12);
  assert_true(cam.position[2] > 0.1);
  SB_CHECK(sb_render_set_camera(r, &cam));
  render(r, w);
  // Supersampling off, and the largest one allowed, still give an image.
  sb_render_def big = sb_default_render_def();
  big.supersample = 1;
  big.width = 64, big.height = 48;
  sb_renderer* r1 = make_renderer(big);
  render(r1, w);
  sb_render_destroy(r1);
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// The strain colour map follows the stretch: a stretched block is not coloured like a rest one.
static void test_strain_colours(void**) {
  sb_world* w = sbt::paper_world(sb_default_world_def(), false);
  sb_render_def d = bare_def();
  d.style.colour = SB_RENDER_COLOUR_STRAIN;
  d.style.show_edges = 0;
  sb_renderer* r = make_renderer(d);
  const Image rest = render(r, w);
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> p(size_t(3 * c.nodes));
  SB_CHECK(sb_world_get_positions(w, p.data(), c.nodes));
  for (int32_t i = 0; i < c.nodes; ++i) p[size_t(3 * i + 2)] *= 1.2;  // 20 % taller
  SB_CHECK(sb_world_set_state(w, p.data(), nullptr, c.nodes));
  const Image stretched = render(r, w);
  // At rest every pixel of the body is viridis(0), a dark purple: g well below b.
  long long green_rest = 0, green_stretched = 0;
  for (int y = 0; y < rest.h; ++y)
    for (int x = 0; x < rest.w; ++x) {
      if (!is_background(rest.at(x, y))) green_rest += rest.at(x, y)[1];
      if (!is_background(stretched.at(x, y))) green_stretched += stretched.at(x, y)[1];
    }
  assert_true(green_stretched > green_rest);
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// A PNG written is read back by libpng at the right size, with the rendered pixels.
static void test_png_roundtrip(void**) {
  sb_world* w = sbt::paper_world();
  sb_render_def d = sb_default_render_def();
  d.width = 320, d.height = 200;
  sb_renderer* r = make_renderer(d);
  const Image im = render(r, w);
  const std::string dir = temp_dir(), path = dir + "/frame.png";
  SB_CHECK(sb_render_world_png(r, w, path.c_str()));
  Image back;
  assert_true(read_png(path.c_str(), back));
  assert_int_equal(back.w, 320);
  assert_int_equal(back.h, 200);
  assert_int_equal(std::memcmp(back.rgba.data(), im.rgba.data(), im.rgba.size()), 0);
  assert_int_not_equal(access((path + ".tmp").c_str(), F_OK), 0);  // no temporary left behind
  SB_CHECK(sb_render_write_png(path.c_str(), im.rgba.data(), im.w, im.h));
  assert_true(read_png(path.c_str(), back));
  assert_int_equal(back.w, 320);
  unlink(path.c_str());
  rmdir(dir.c_str());
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// Bad arguments: a status and a message naming what was wrong, and nothing created or drawn.
static void test_bad_arguments(void**) {
  sb_renderer* r = nullptr;
  expect_error(sb_render_create(nullptr, &r), SB_ERR_NULL, "def");
  sb_render_def d = sb_default_render_def();
  expect_error(sb_render_create(&d, nullptr), SB_ERR_NULL, "out_renderer");
  d.width = 0;
  expect_error(sb_render_create(&d, &r), SB_ERR_RANGE, "0 x 480");
  assert_null(r);
  d = sb_default_render_def();
  d.height = 8193;
  expect_error(sb_render_create(&d, &r), SB_ERR_RANGE, "8193");
  d = sb_default_render_def();
  d.width = -5;
  expect_error(sb_render_create(&d, &r), SB_ERR_RANGE, "-5");
  d = sb_default_render_def();
  d.supersample = 9;
  expect_error(sb_render_create(&d, &r), SB_ERR_RANGE, "supersample");
  d = sb_default_render_def();
  d.internal_cookie = 0;
  expect_error(sb_render_create(&d, &r), SB_ERR_INVALID, "sb_default_render_def");
  d = sb_default_render_def();
  for (int k = 0; k < 3; ++k) d.camera.target[k] = d.camera.position[k];
  expect_error(sb_render_create(&d, &r), SB_ERR_INVALID, "target");
  d = sb_default_render_def();
  d.camera.up[0] = d.camera.target[0] - d.camera.position[0];
  d.camera.up[1] = d.camera.target[1] - d.camera.position[1];
  d.camera.up[2] = d.camera.target[2] - d.camera.position[2];
  expect_error(sb_render_create(&d, &r), SB_ERR_INVALID, "parallel");
  d = sb_default_render_def();
  d.camera.fov_degrees = NAN;
  expect_error(sb_render_create(&d, &r), SB_ERR_INVALID, "fov_degrees is not finite");
  d = sb_default_render_def();
  d.style.tool_opacity = -NAN;  // named, never printed as "-nan"
  expect_error(sb_render_create(&d, &r), SB_ERR_INVALID, "tool_opacity is NaN");
  d = sb_default_render_def();
  d.style.strain_max = NAN;
  expect_error(sb_render_create(&d, &r), SB_ERR_INVALID, "strain_max is not finite");
  d = sb_default_render_def();
  d.style.body_colour[2] = NAN;
  expect_error(sb_render_create(&d, &r), SB_ERR_INVALID, "body_colour[2] is NaN");
  d = sb_default_render_def();
  const int seven = 7, minus_one = -1;  // as a C caller could store them
  std::memcpy(&d.style.colour, &seven, sizeof seven);
  expect_error(sb_render_create(&d, &r), SB_ERR_RANGE, "style.colour");
  d = sb_default_render_def();
  d.style.crack_colour[1] = 1.5;
  expect_error(sb_render_create(&d, &r), SB_ERR_INVALID, "crack_colour[1]");
  assert_null(r);

  sb_world* w = sbt::paper_world();
  d = sb_default_render_def();
  d.width = 64, d.height = 48;
  r = make_renderer(d);
  std::vector<uint8_t> img(64 * 48 * 4);
  expect_error(sb_render_world(nullptr, w, img.data(), int32_t(img.size())), SB_ERR_NULL,
               "renderer");
  expect_error(sb_render_world(r, nullptr, img.data(), int32_t(img.size())), SB_ERR_NULL, "world");
  expect_error(sb_render_world(r, w, nullptr, int32_t(img.size())), SB_ERR_NULL, "rgba_out");
  expect_error(sb_render_world(r, w, img.data(), 64 * 48 * 4 - 1), SB_ERR_CAPACITY, "12288");
  expect_error(sb_render_world(r, w, img.data(), -1), SB_ERR_CAPACITY, "capacity");
  expect_error(sb_render_world_png(r, w, nullptr), SB_ERR_NULL, "path");
  expect_error(sb_render_world_png(r, w, "/nonexistent/dir/x.png"), SB_ERR_IO,
               "/nonexistent/dir/x.png");
  expect_error(sb_render_world_png(r, w, ""), SB_ERR_IO, "empty");
  expect_error(sb_render_write_png("/nonexistent/dir/y.png", img.data(), 64, 48), SB_ERR_IO,
               "/nonexistent/dir/y.png");
  expect_error(sb_render_write_png("/tmp/x.png", img.data(), 0, 48), SB_ERR_RANGE, "0 x 48");
  expect_error(sb_render_write_png("/tmp/x.png", nullptr, 64, 48), SB_ERR_NULL, "rgba");
  sb_render_camera cam = d.camera;
  cam.position[1] = INFINITY;
  expect_error(sb_render_set_camera(r, &cam), SB_ERR_INVALID, "finite");
  expect_error(sb_render_set_camera(r, nullptr), SB_ERR_NULL, "camera");
  sb_render_style style = d.style;
  style.lights = 3;
  expect_error(sb_render_set_style(r, &style), SB_ERR_RANGE, "lights");
  style = d.style;
  style.show_cracks = 2;
  expect_error(sb_render_set_style(r, &style), SB_ERR_RANGE, "show_cracks");
  style = d.style;
  style.strain_max = 0;
  expect_error(sb_render_set_style(r, &style), SB_ERR_INVALID, "strain_max");
  style = d.style;
  std::memcpy(&style.tools, &minus_one, sizeof minus_one);
  expect_error(sb_render_set_style(r, &style), SB_ERR_RANGE, "style.tools");
  const double zero[3] = {0, 0, 0};
  expect_error(sb_render_fit_camera(r, w, zero, &cam), SB_ERR_INVALID, "view_direction");
  expect_error(sb_render_get_def(r, nullptr), SB_ERR_NULL, "out_def");
  // The refused calls changed nothing: the renderer still draws with its old camera and style.
  sb_render_def now;
  SB_CHECK(sb_render_get_def(r, &now));
  assert_int_equal(now.style.lights, d.style.lights);
  assert_true(now.camera.position[1] == d.camera.position[1]);
  SB_CHECK(sb_render_world(r, w, img.data(), int32_t(img.size())));
  // Snapshots.
  sb_render_snapshot* s = nullptr;
  expect_error(sb_render_snapshot_create(nullptr), SB_ERR_NULL, "out_snapshot");
  SB_CHECK(sb_render_snapshot_create(&s));
  expect_error(sb_render_snapshot_capture(s, nullptr), SB_ERR_NULL, "world");
  expect_error(sb_render_snapshot_capture(nullptr, w), SB_ERR_NULL, "snapshot");
  expect_error(sb_render_draw_snapshot(r, nullptr, img.data(), int32_t(img.size())), SB_ERR_NULL,
               "snapshot");
  expect_error(sb_render_draw_snapshot(r, s, img.data(), 10), SB_ERR_CAPACITY, "capacity");
  expect_error(sb_render_draw_snapshot_png(r, s, "/nonexistent/dir/z.png"), SB_ERR_IO,
               "/nonexistent/dir/z.png");
  // An empty world (no body yet) draws too; framing it is refused.
  sb_world* empty = nullptr;
  sb_world_def wd = sb_default_world_def();
  SB_CHECK(sb_world_create(&wd, &empty));
  SB_CHECK(sb_render_world(r, empty, img.data(), int32_t(img.size())));
  const double down[3] = {0, 0, -1};
  expect_error(sb_render_fit_camera(r, empty, down, &cam), SB_ERR_STATE, "no body");
  sb_world_destroy(empty);
  sb_render_snapshot_destroy(s);
  sb_render_snapshot_destroy(nullptr);
  sb_render_destroy(r);
  sb_render_destroy(nullptr);
  sb_world_destroy(w);
}

// A cut finer than the mesh shows as the material's surface: seen from above the gap between
// the halves pulled 1 cm apart from the plane x = 0.0437, the cut faces show in crack colour and
// the gap is empty. Drawn whole, the copies' faces would reach to their virtual nodes, 0.63 cm
// into the gap from the low half and 0.37 cm from the high one.
static void test_cut_plane_shows_material_only(void**) {
  sb_world* w = sbt::paper_world(sb_default_world_def(), false);
  const double apart = 0.01, mid = 0.0437;
  cut_block_off_lattice(w, apart);
  sb_render_def d = bare_def();
  const double height = 0.5, fov = 20;
  const double eye[3] = {mid, 0.05, height}, target[3] = {mid, 0.05, 0}, up[3] = {0, 1, 0};
  for (int k = 0; k < 3; ++k)
    d.camera.position[k] = eye[k], d.camera.target[k] = target[k], d.camera.up[k] = up[k];
  d.camera.fov_degrees = fov;
  sb_renderer* r = make_renderer(d);
  const Image im = render(r, w);
  // Image x of a point at world x and height z: (x - mid) / (height - z) / tan(fov / 2) * h / 2.
  const double px = im.h / 2.0 / std::tan(fov * M_PI / 360);
  auto column = [&](double x, double z) { return im.w / 2.0 + (x - mid) / (height - z) * px; };
  // The gap seen through to the floor: from the low half's cut face (x = mid - apart) at the
  // bottom to the high one's at the bottom, less a pixel of antialiasing each side; rows well
  // inside the block's y extent.
  const double gap_lo = column(mid - apart, 0) + 1.5, gap_hi = column(mid + apart, 0) - 1.5;
  const double ghost_lo = column(0.05 - apart, 0.05), ghost_hi = column(0.04 + apart, 0.05);
  std::printf("gap columns %.1f..%.1f; whole copies would fill up to %.1f and from %.1f\n", gap_lo,
              gap_hi, ghost_lo, ghost_hi);
  assert_true(ghost_lo > gap_lo + 5 && ghost_hi < gap_hi - 5);
  const int rows = int(0.04 / height * px);
  int gap = 0, gap_body = 0, crack = 0;
  for (int y = im.h / 2 - rows; y < im.h / 2 + rows; ++y)
    for (int x = 0; x < im.w; ++x) {
      if (x + 0.5 > gap_lo && x + 0.5 < gap_hi) ++gap, gap_body += !is_background(im.at(x, y));
      crack += is_crack(im.at(x, y));
    }
  std::printf("%d of %d gap pixels show the body; %d crack-coloured pixels\n", gap_body, gap,
              crack);
  assert_true(gap > 3000);
  assert_int_equal(gap_body, 0);
  // Each cut face, seen at a slant, is some 3 pixels wide over the rows counted.
  assert_true(crack > 2 * 2 * 2 * rows);
  // The oblique default view sees the high half's cut face across the gap, and fragment colours
  // give the halves' clipped faces their own colours, crack faces staying in crack colour.
  sb_render_def o = bare_def();
  sb_renderer* ro = make_renderer(o);
  const Image oblique = render(ro, w);
  o.style.colour = SB_RENDER_COLOUR_FRAGMENT;
  SB_CHECK(sb_render_set_style(ro, &o.style));
  const Image frag = render(ro, w);
  std::printf("oblique view: %d crack-coloured pixels, %d with fragment colours\n",
              count_crack(oblique), count_crack(frag));
  assert_true(count_crack(oblique) > 500);
  assert_true(count_crack(frag) > 500);
  assert_int_not_equal(std::memcmp(frag.rgba.data(), oblique.rgba.data(), frag.rgba.size()), 0);
  sb_render_destroy(ro);
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// The cut surface moves with the nodes: a snapshot re-reads it at every capture (no topology
// change, so no allocation) and draws what the world draws.
static void test_cut_surface_follows_motion(void**) {
  sb_world* w = sbt::paper_world(sb_default_world_def(), false);
  cut_block_off_lattice(w, 0.002);
  sb_renderer* r = make_renderer(bare_def());
  sb_render_snapshot* s = nullptr;
  SB_CHECK(sb_render_snapshot_create(&s));
  SB_CHECK(sb_render_snapshot_capture(s, w));
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> p(size_t(3 * c.nodes));
  SB_CHECK(sb_world_get_positions(w, p.data(), c.nodes));
  for (int32_t i = 0; i < c.nodes; ++i) p[size_t(3 * i + 2)] += 0.003;  // all up 3 mm
  SB_CHECK(sb_world_set_state(w, p.data(), nullptr, c.nodes));
  const long before = sbt::allocations();
  SB_CHECK(sb_render_snapshot_capture(s, w));
  SB_CHECK(sb_render_snapshot_capture_motion(s, w));
  assert_int_equal(sbt::allocations() - before, 0);
  const Image direct = render(r, w);
  std::vector<uint8_t> img(direct.rgba.size());
  SB_CHECK(sb_render_draw_snapshot(r, s, img.data(), int32_t(img.size())));
  assert_int_equal(std::memcmp(direct.rgba.data(), img.data(), img.size()), 0);
  sb_render_snapshot_destroy(s);
  sb_render_destroy(r);
  sb_world_destroy(w);
}

// Capturing between steps, as a haptic loop does, never allocates while the topology stays as
// it was: after a capture that read the surface, steps that move nodes (and tools, one of them
// destroyed) and the following captures, full or motion-only, allocate nothing. The message a
// failed capture records does not allocate either.
static void test_capture_does_not_allocate(void**) {
  sb_world* w = sbt::paper_world();
  cut_block(w);  // a split topology: crack faces and two fragments to copy
  sb_tool_def td = sb_default_tool_def();
  td.pose.position[0] = td.pose.position[1] = 0.05, td.pose.position[2] = 0.07;
  int32_t gone, id;
  SB_CHECK(sb_tool_create(w, &td, &gone));
  SB_CHECK(sb_tool_create(w, &td, &id));
  SB_CHECK(sb_tool_destroy(w, gone));
  sb_world_def def;
  SB_CHECK(sb_world_get_def(w, &def));
  def.fracture = 0;  // the topology stays as it is
  SB_CHECK(sb_world_set_def(w, &def));
  sb_render_snapshot* s = nullptr;
  SB_CHECK(sb_render_snapshot_create(&s));
  SB_CHECK(sb_render_snapshot_capture(s, w));  // reads the surface: may allocate
  const long before = sbt::allocations();
  for (int k = 0; k < 50; ++k) {
    sb_pose p = td.pose;
    p.position[2] = 0.07 - 0.0002 * k;  // pressing in: nodes move, the wrench changes
    SB_CHECK(sb_tool_set_pose(w, id, &p));
    SB_CHECK(sb_world_step(w, 1));
    SB_CHECK(sb_render_snapshot_capture(s, w));
    SB_CHECK(sb_render_snapshot_capture_motion(s, w));
  }
  assert_int_equal(sb_render_snapshot_capture(s, nullptr), SB_ERR_NULL);
  const long during = sbt::allocations() - before;
  std::printf("%ld allocations in 100 captures between 50 steps\n", during);
  assert_int_equal(during, 0);
  sb_render_snapshot_destroy(s);
  sb_world_destroy(w);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_headless),
      cmocka_unit_test(test_body_where_camera_says),
      cmocka_unit_test(test_rows_top_first),
      cmocka_unit_test(test_crack_colour_only_after_splits),
      cmocka_unit_test(test_crack_colour_after_fracture),
      cmocka_unit_test(test_deterministic),
      cmocka_unit_test(test_snapshot_is_a_copy),
      cmocka_unit_test(test_snapshot_keyed_on_topology_version),
      cmocka_unit_test(test_capture_keeps_last_error),
      cmocka_unit_test(test_tools_and_styles),
      cmocka_unit_test(test_strain_colours),
      cmocka_unit_test(test_png_roundtrip),
      cmocka_unit_test(test_bad_arguments),
      cmocka_unit_test(test_capture_does_not_allocate),
      cmocka_unit_test(test_cut_plane_shows_material_only),
      cmocka_unit_test(test_cut_surface_follows_motion),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
