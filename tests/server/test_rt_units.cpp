// The real-time server's parts alone: the "server" section of a scene, pose checks, the force
// limiter, the mailboxes between threads, the timing histogram, the copy of the surface and
// fragments the loop hands to the viewer thread, and the core's jump test and watchdog on a
// synthetic clock.
#include "rt_support.hpp"
#include "realtime/config.hpp"
#include "realtime/core.hpp"
#include "realtime/lcm_link.hpp"
#include "realtime/mailbox.hpp"
#include "realtime/stats.hpp"
#include "realtime/surface.hpp"

using namespace sbs::rt;

static void test_config_section(void**) {
  Config c;
  std::string error;
  assert_true(config_from_scene_text("{\"body\": {}}", c, error));
  assert_true(
      config_from_scene_text("{\"server\": {\"max_force\": 3.5, \"watchdog\": 0.02, "
                             "\"phase_lock\": false, \"priority\": 50}}",
                             c, error));
  assert_true(c.max_force == 3.5 && c.watchdog == 0.02 && !c.phase_lock && c.priority == 50);
  const char* bad[][2] = {
      {"{\"server\": {\"max_force\": -1}}", "server.max_force"},
      {"{\"server\": {\"max_force\": \"big\"}}", "server.max_force"},
      {"{\"server\": {\"watchdog\": 0}}", "server.watchdog"},
      {"{\"server\": {\"speed\": 1}}", "server.speed"},
      {"{\"server\": {\"phase_lock\": 1}}", "server.phase_lock"},
      {"{\"server\": {\"priority\": 100}}", "server.priority"},
      {"{\"server\": {\"reconnect_min\": 2, \"reconnect_max\": 1}}", "server.reconnect_max"},
      {"{\"server\": 3}", "server"},
  };
  for (const auto& b : bad) {
    Config d;
    error.clear();
    assert_false(config_from_scene_text(b[0], d, error));
    if (error.find(b[1]) == std::string::npos)
      fail_msg("'%s' does not name %s", error.c_str(), b[1]);
  }
  c = Config();
  c.rate_hz = 0.5;
  assert_false(validate_config(c, error));
  assert_true(error.find("0.5") != std::string::npos);
}

static void test_check_pose(void**) {
  Pose p;
  assert_int_equal(check_pose(p, 1, 0.01), -1);
  p.orientation[0] = 1.005;
  assert_int_equal(check_pose(p, 1, 0.01), -1);  // within the tolerance
  p.orientation[0] = 1.02;
  assert_int_equal(check_pose(p, 1, 0.01), kRefuseNotUnit);
  p.orientation[0] = 0;
  assert_int_equal(check_pose(p, 1, 0.01), kRefuseNotUnit);
  p.orientation[0] = NAN;
  assert_int_equal(check_pose(p, 1, 0.01), kRefuseNotFinite);
  p = Pose();
  p.position[2] = -INFINITY;
  assert_int_equal(check_pose(p, 1, 0.01), kRefuseNotFinite);
  p = Pose();
  p.tool = 1;
  assert_int_equal(check_pose(p, 1, 0.01), kRefuseUnknownTool);
  p.tool = -1;
  assert_int_equal(check_pose(p, 1, 0.01), kRefuseUnknownTool);
  for (int r = 0; r < kRefusalCount; ++r) assert_string_not_equal(refusal_name(r), "unknown");
}

static void test_limiter(void**) {
  Limiter l;
  l.configure(2.0, 0.5);
  double out[3];
  bool clamped = false, limited = false;
  const double big[3] = {10, 0, 0};
  l.apply(big, out, &clamped, &limited);  // clamped to 2, then at most 0.5 from 0
  assert_true(clamped && limited);
  assert_true(std::fabs(out[0] - 0.5) < 1e-15);
  for (int i = 0; i < 10; ++i) l.apply(big, out, &clamped, &limited);
  assert_true(std::fabs(out[0] - 2.0) < 1e-15);
  clamped = limited = false;
  const double small[3] = {1.9, 0, 0};
  l.apply(small, out, &clamped, &limited);
  assert_false(clamped || limited);
  assert_true(out[0] == 1.9);
  l.zero();
  Limiter free_running;
  free_running.configure(1e9, 0);  // no bound on the change
  free_running.apply(big, out, &clamped, &limited);
  assert_true(out[0] == 10);
  // A fall is free: to any point between the last output and zero, in one tick.
  Limiter fall;
  fall.configure(10.0, 0.5);
  const double three[3] = {3, 0, 0};
  for (int i = 0; i < 6; ++i) fall.apply(three, out, &clamped, &limited);
  assert_true(out[0] == 3);
  clamped = limited = false;
  const double lower[3] = {1.2, 0, 0};
  fall.apply(lower, out, &clamped, &limited);
  assert_true(out[0] == 1.2 && !limited);
  const double none[3] = {0, 0, 0};
  fall.apply(none, out, &clamped, &limited);
  assert_true(out[0] == 0 && out[1] == 0 && out[2] == 0 && !limited);  // contact lost: 0 at once
  // Rises, turns and reversals past zero are bounded from the nearest point of [0, last].
  const double one_x[3] = {1, 0, 0};
  for (int i = 0; i < 2; ++i) fall.apply(one_x, out, &clamped, &limited);
  assert_true(out[0] == 1);
  limited = false;
  const double back[3] = {-1, 0, 0};
  fall.apply(back, out, &clamped, &limited);  // falls to 0 free, then 0.5 the other way
  assert_true(limited && std::fabs(out[0] + 0.5) < 1e-15);
  fall.apply(one_x, out, &clamped, &limited);  // to 0 free, then +0.5
  assert_true(std::fabs(out[0] - 0.5) < 1e-15);
  fall.apply(one_x, out, &clamped, &limited);
  limited = false;
  const double turn[3] = {1, 1, 0};
  fall.apply(turn, out, &clamped, &limited);  // the sideways part is a rise: bounded
  assert_true(limited && out[0] == 1 && std::fabs(out[1] - 0.5) < 1e-15);
  // A non-finite wrench never reaches the device: it renders as zero (flagged; a fall, so at
  // once), and the rise bound holds on the next finite input.
  Limiter guard;
  guard.configure(2.0, 0.5);
  for (const double bad : {double(NAN), double(INFINITY), -double(INFINITY)}) {
    guard.zero();
    const double one[3] = {1, 0, 0};
    for (int i = 0; i < 4; ++i) guard.apply(one, out, &clamped, &limited);
    assert_true(out[0] == 1);
    clamped = limited = false;
    const double nan_in[3] = {bad, 0, 0};
    guard.apply(nan_in, out, &clamped, &limited);
    assert_true(clamped);
    for (double c : out) assert_true(std::isfinite(c));
    assert_true(out[0] == 0);
    const double two[3] = {2, 0, 0};
    guard.apply(two, out, &clamped, &limited);
    assert_true(std::fabs(out[0] - 0.5) < 1e-15);  // from 0, bounded again
  }
}

static void test_mailboxes_across_threads(void**) {
  struct Item {
    int64_t a, b;  // b == -a always: a torn read would show
  };
  Latest<Item> box;
  Ring<int64_t, 64> ring;
  const int64_t n = 50000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (int64_t i = 1; i <= n; ++i) {
      box.back() = {i, -i};
      box.publish();
      while (!ring.push(i)) std::this_thread::yield();
    }
    done = true;
  });
  int64_t last = 0, next = 1;
  while (!done || next <= n) {
    if (box.take()) {
      const Item& it = box.front();
      assert_true(it.b == -it.a);
      assert_true(it.a > last);  // newer every time
      last = it.a;
    }
    int64_t v;
    bool any = false;
    while (ring.pop(v)) {
      assert_true(v == next);  // in order, none lost
      ++next;
      any = true;
    }
    if (!any) std::this_thread::yield();  // two spinning threads on two cores starve the rest
  }
  writer.join();
  assert_int_equal(next, n + 1);
  Latest<int> l;
  l.back() = 1;
  assert_false(l.publish());
  l.back() = 2;
  assert_true(l.publish());  // replaced an unread value
  assert_true(l.take());
  assert_int_equal(l.front(), 2);
  assert_false(l.take());
}

static void test_histogram(void**) {
  Histogram h;
  assert_true(h.quantile_us(0.5) == 0);
  for (int i = 1; i <= 1000; ++i) h.add(int64_t(i) * 1000);  // 1..1000 us
  assert_true(std::fabs(h.quantile_us(0.5) - 500) <= 1);
  assert_true(std::fabs(h.quantile_us(0.99) - 990) <= 1);
  assert_true(h.max_us() == 1000);
  h.add(30000000);  // 30 ms: coarse bins
  assert_true(h.max_us() == 30000);
  h.add(int64_t(1) << 40);  // beyond the last bin
  assert_int_equal(h.count(), 1002);
  assert_true(h.quantile_us(1.0) == h.max_us());
}

// The block cut in two by scripted splits along x = 0.05: the copy holds the library's surface
// (crack faces on the cut) and its two fragments, read without allocating into buffers reserved
// for the body; a world larger than reserved for leaves it empty, with the status.
static void test_surface_copy(void**) {
  sb_world* w = sbt::paper_world();
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  SurfaceCopy copy;
  copy.reserve(c.tets);
  const size_t room = copy.triangles.capacity();
  std::vector<double> x(size_t(3 * c.capacity_nodes));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.capacity_nodes));
  const double n[3] = {1, 0, 0};
  for (int32_t i = 0; i < c.nodes; ++i)
    if (std::fabs(x[size_t(3 * i)] - 0.05) < 1e-9) sb_world_split_node(w, i, n, nullptr);
  SB_CHECK(copy.read(w));
  assert_int_equal(copy.triangles.capacity(), room);
  int32_t lib_count = 0;
  SB_CHECK(sb_world_get_surface(w, nullptr, nullptr, nullptr, 0, &lib_count));
  std::vector<int32_t> lib_tri(size_t(3 * lib_count));
  std::vector<uint8_t> lib_crack(static_cast<size_t>(lib_count));
  SB_CHECK(
      sb_world_get_surface(w, lib_tri.data(), lib_crack.data(), nullptr, lib_count, &lib_count));
  assert_int_equal(copy.triangle_count, lib_count);
  assert_int_equal(copy.triangle_count, 1000);  // 800 outer, 2 x 100 on the cut
  int cracks = 0;
  for (int32_t i = 0; i < lib_count; ++i) {
    for (int k = 0; k < 3; ++k)
      assert_int_equal(copy.triangles[size_t(3 * i + k)], lib_tri[size_t(3 * i + k)]);
    assert_int_equal(copy.crack[size_t(i)], lib_crack[size_t(i)]);
    cracks += copy.crack[size_t(i)];
  }
  assert_int_equal(cracks, 200);
  int32_t lib_fragments = 0;
  SB_CHECK(sb_world_fragment_count(w, &lib_fragments));
  assert_int_equal(copy.fragments, lib_fragments);
  assert_int_equal(lib_fragments, 2);
  SurfaceCopy small;
  small.reserve(c.tets - 1);
  assert_int_equal(small.read(w), SB_ERR_CAPACITY);
  assert_int_equal(small.triangle_count, 0);
  assert_int_equal(small.fragments, 0);
  sb_world_destroy(w);
}

// compute() from a copy of the tets gives what the library's queries give (triangles in order,
// crack flags, per-tet fragments), before and after the block is cut in two and opened at 200
// random nodes, and after a plane cuts it inside its tets (the copies appended, with their
// tet's outer faces); it allocates nothing, and tets past what it was sized for or node
// indices past the body's capacity leave it empty with SB_ERR_CAPACITY.
static void test_surface_from_tets(void**) {
  sb_world* w = sbt::paper_world();
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  SurfaceOrigin origin;
  sb_status st = SB_OK;
  assert_true(origin.take(w, &st));
  SurfaceCopy lib, own;
  lib.reserve(c.capacity_tets, c.capacity_nodes);
  own.reserve(c.capacity_tets, c.capacity_nodes);
  const size_t room = own.triangles.capacity();
  std::vector<int32_t> tets(size_t(4 * c.capacity_tets));
  std::vector<double> x(size_t(3 * c.capacity_nodes));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.capacity_nodes));
  sbt::Rng rng(7);
  for (int round = 0; round < 4; ++round) {
    if (round == 1) {  // cut in two along x = 0.05
      const double n[3] = {1, 0, 0};
      for (int32_t i = 0; i < c.nodes; ++i)
        if (std::fabs(x[size_t(3 * i)] - 0.05) < 1e-9) sb_world_split_node(w, i, n, nullptr);
    }
    if (round == 2)  // and split at random nodes along random planes
      for (int k = 0; k < 200; ++k) {
        const double n[3] = {rng.range(-1, 1), rng.range(-1, 1), rng.range(-1, 1)};
        sb_world_split_node(w, int32_t(rng.next() % uint64_t(c.nodes)), n, nullptr);
      }
    if (round == 3) {  // a plane through the tets, off the lattice: copies are appended
      const double point[3] = {0.0437, 0.05, 0.02}, n[3] = {1, 0.2, 0};
      SB_CHECK(sb_world_cut_plane(w, point, n, nullptr));
      SB_CHECK(sb_world_get_tet_outer_faces(w, origin.outer_faces.data(), c.capacity_tets));
    }
    sb_counts now;
    SB_CHECK(sb_world_get_counts(w, &now));
    SB_CHECK(sb_world_get_tets(w, tets.data(), now.tets));
    SB_CHECK(lib.read(w));
    SB_CHECK(own.compute(tets.data(), now.tets, origin));
    std::printf("round %d: %d triangles, %d fragments\n", round, own.triangle_count, own.fragments);
    assert_int_equal(own.triangle_count, lib.triangle_count);
    assert_int_equal(own.fragments, lib.fragments);
    for (int32_t i = 0; i < 3 * lib.triangle_count; ++i)
      assert_int_equal(own.triangles[size_t(i)], lib.triangles[size_t(i)]);
    for (int32_t i = 0; i < lib.triangle_count; ++i)
      assert_int_equal(own.crack[size_t(i)], lib.crack[size_t(i)]);
    for (int32_t t = 0; t < now.tets; ++t)
      assert_int_equal(own.tet_fragments[size_t(t)], lib.tet_fragments[size_t(t)]);
    if (round == 0) assert_int_equal(own.fragments, 1);
    if (round == 1) assert_int_equal(own.fragments, 2);
    if (round == 2) assert_true(own.triangle_count > 2000);  // many crack faces
    if (round == 3) assert_true(now.tets > c.tets);
  }
  assert_int_equal(own.triangles.capacity(), room);
  assert_int_equal(own.compute(tets.data(), c.capacity_tets + 1, origin), SB_ERR_CAPACITY);
  assert_int_equal(own.triangle_count, 0);
  tets[5] = c.capacity_nodes;
  assert_int_equal(own.compute(tets.data(), c.tets, origin), SB_ERR_CAPACITY);
  assert_int_equal(own.fragments, 0);
  sb_world_destroy(w);
}

static void test_core_jump_and_watchdog(void**) {
  sbs::Scene scene;
  std::string error;
  if (!sbs::load_scene(std::string(SB_SOURCE_DIR) + "/server/scenes/paper-sphere.json", scene,
                       error))
    fail_msg("%s", error.c_str());
  Config cfg;
  cfg.max_tool_speed = 1.0;  // 1 mm per 1 ms tick
  cfg.watchdog = 0.01;       // 10 ticks
  Core core;
  if (!core.init(scene, cfg, 0, error)) fail_msg("%s", error.c_str());
  sb_world_def def;
  SB_CHECK(sb_world_get_def(core.world(), &def));
  assert_true(def.dt == 0.001);  // the tick period, not the scene's 0.01
  const int64_t ms = 1000000;
  assert_true(core.tick(0));
  assert_int_equal(core.out(0).state, kStateWatchdog);  // no pose yet
  Pose p;
  p.position[0] = 0.05, p.position[1] = 0.05, p.position[2] = 0.08;  // the scene's start
  p.position[2] += 0.0009;
  p.seq = 1;
  assert_int_equal(core.offer_pose(p, 1 * ms), -1);
  core.tick(1 * ms);
  assert_int_equal(core.out(0).state, kStateRunning);
  assert_int_equal(core.out(0).pose_seq, 1);
  p.position[2] += 0.0015;  // 1.5 mm in 1 ms: too fast
  p.seq = 2;
  assert_int_equal(core.offer_pose(p, 2 * ms), kRefuseTooFast);
  assert_int_equal(core.out(0).pose_seq, 1);
  assert_int_equal(core.offer_pose(p, 3 * ms), -1);  // 2 ms after the last accepted one: fine
  for (int64_t t = 4; t <= 13; ++t) core.tick(t * ms);
  assert_int_equal(core.out(0).state, kStateRunning);  // 10 ms since: not yet
  core.tick(14 * ms);
  assert_int_equal(core.out(0).state, kStateWatchdog);
  assert_int_equal(core.counters().watchdog_trips, 1);
  core.set_paused(true);
  core.tick(15 * ms);
  assert_int_equal(core.out(0).state, kStatePaused);
  core.stop_outputs();
  assert_int_equal(core.out(0).state, kStateStopped);
  assert_int_equal(core.counters().too_fast, 1);
}

// A step the library refuses renders no new force: the device holds the force it had (the
// server decides; the library keeps the last step's wrench), and the next step does not sweep
// the refused path again (the tool was placed), so the force then moves within the rate bound.
static void test_core_refused_step_holds_force(void**) {
  sbs::Scene scene;
  std::string error;
  if (!sbs::load_scene(std::string(SB_SOURCE_DIR) + "/server/scenes/paper-sphere.json", scene,
                       error))
    fail_msg("%s", error.c_str());
  Config cfg;
  cfg.max_tool_speed = 2000;  // lets the 1.35 m jump below through
  cfg.watchdog = 1.0;
  Core core;
  if (!core.init(scene, cfg, 0, error)) fail_msg("%s", error.c_str());
  const int64_t ms = 1000000;
  Pose p;
  p.position[0] = 0.05, p.position[1] = 0.05, p.position[2] = 0.08;
  int64_t t = 0;
  for (; t < 60; ++t) {  // 0.5 mm a tick down to 8 mm into the block, then held
    p.position[2] = std::max(0.062, 0.08 - 0.0005 * double(t));
    p.seq = t;
    assert_int_equal(core.offer_pose(p, t * ms), -1);
    assert_true(core.tick(t * ms));
  }
  const ToolOut held = core.out(0);
  assert_int_equal(held.state, kStateRunning);
  assert_true(held.force[2] > 0.1);
  p.position[2] = -1.3;  // swept through the block in one tick: nodes dragged at 1350 m/s
  p.seq = t;
  assert_int_equal(core.offer_pose(p, t * ms), -1);
  assert_false(core.tick(t * ms));
  assert_int_equal(core.counters().unstable, 1);
  assert_int_equal(core.out(0).state, kStateRunning);
  assert_memory_equal(core.out(0).force, held.force, sizeof held.force);
  assert_memory_equal(core.out(0).torque, held.torque, sizeof held.torque);
  ++t;
  assert_true(core.tick(t * ms));  // placed below the block: not swept again, nothing touched
  assert_int_equal(core.counters().unstable, 1);
  // Nothing touches the tool there: the force falls to zero at once (a fall is not bounded).
  assert_int_equal(core.out(0).contacts, 0);
  for (int i = 0; i < 3; ++i) assert_true(core.out(0).force[i] == 0);
  assert_false(core.out(0).limited);
}

namespace {
Core& paper_core(const Config& cfg) {
  sbs::Scene scene;
  std::string error;
  if (!sbs::load_scene(std::string(SB_SOURCE_DIR) + "/server/scenes/paper-sphere.json", scene,
                       error))
    fail_msg("%s", error.c_str());
  Core& core = rtt::keep<Core>();
  if (!core.init(scene, cfg, 0, error)) fail_msg("%s", error.c_str());
  return core;
}
double magnitude(const double v[3]) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}
constexpr int64_t kMs = 1000000;
// Presses the sphere from its start 0.05 mm a tick (5 cm/s) down to depth below the block's
// top, then holds it there until `ticks` have passed; returns the next tick.
int64_t press_to(Core& core, double depth, int64_t t, int64_t ticks) {
  Pose p;
  p.position[0] = 0.05, p.position[1] = 0.05;
  for (int64_t k = 0; k < ticks; ++k, ++t) {
    p.position[2] = std::max(0.07 - depth, 0.08 - 0.00005 * double(t));
    p.seq = t;
    if (core.offer_pose(p, t * kMs) != -1) fail_msg("pose %lld refused", (long long)t);
    core.tick(t * kMs);
  }
  return t;
}
}  // namespace

// The rate bound holds on rises; a fall is free: the tick contact is lost, the force is zero.
static void test_core_force_falls_when_contact_is_lost(void**) {
  Config cfg;
  cfg.max_force_rate = 100;  // 0.1 N a tick: the press's rise is cut
  cfg.watchdog = 1.0;
  Core& core = paper_core(cfg);
  int64_t t = press_to(core, 0.008, 0, 600);
  const double pressed = magnitude(core.out(0).force);
  assert_true(pressed > 0.3);
  assert_true(core.out(0).contacts > 0);
  Pose p;
  p.position[0] = 0.05, p.position[1] = 0.05, p.position[2] = 0.062;
  double last = pressed;
  int64_t lost_at = -1;
  int limited_rises = 0;
  for (int k = 0; k < 400 && lost_at < 0; ++k, ++t) {
    p.position[2] += 0.00005;  // up 0.05 mm a tick: the body's surface follows for a while
    p.seq = t;
    assert_int_equal(core.offer_pose(p, t * kMs), -1);
    core.tick(t * kMs);
    const double f = magnitude(core.out(0).force);
    limited_rises += core.out(0).limited;
    assert_true(f <= last + cfg.max_force_rate / cfg.rate_hz + 1e-12);
    last = f;
    if (core.out(0).contacts == 0) lost_at = k;
  }
  assert_true(lost_at >= 0);
  assert_true(magnitude(core.out(0).force) == 0);  // the very tick the contact went
  std::printf("pressed %.3f N; contact lost after %lld ticks of lifting, force 0 that tick\n",
              pressed, (long long)lost_at);
}

// PAUSE and shutdown take the force to zero linearly over ramp_down (20 ticks at 1 kHz by
// default); the watchdog stays immediate.
static void test_core_pause_stop_ramp_watchdog_immediate(void**) {
  Config cfg;
  cfg.watchdog = 0.01;
  cfg.ramp_down = 0.02;
  Core& core = paper_core(cfg);
  assert_int_equal(core.ramp_ticks(), 20);
  int64_t t = press_to(core, 0.008, 0, 600);
  const double pressed = magnitude(core.out(0).force);
  assert_true(pressed > 0.3);
  Pose hold;
  hold.position[0] = 0.05, hold.position[1] = 0.05, hold.position[2] = 0.062;
  core.set_paused(true);
  for (int k = 1; k <= 25; ++k, ++t) {
    assert_int_equal(core.offer_pose(hold, t * kMs), -1);  // the device goes on sending
    core.tick(t * kMs);
    const double f = magnitude(core.out(0).force);
    assert_int_equal(core.out(0).state, kStatePaused);
    const double want = pressed * std::max(0.0, 1.0 - k / 20.0);
    if (std::fabs(f - want) > 1e-12) fail_msg("pause tick %d: %.6f N, want %.6f N", k, f, want);
    if (k < 20) assert_true(f > 0);
  }
  core.set_paused(false);
  for (int k = 0; k < 60; ++k, ++t) {  // resumes within the rise bound
    const double before = magnitude(core.out(0).force);
    assert_int_equal(core.offer_pose(hold, t * kMs), -1);
    core.tick(t * kMs);
    assert_int_equal(core.out(0).state, kStateRunning);
    assert_true(magnitude(core.out(0).force) <= before + cfg.max_force_rate / cfg.rate_hz + 1e-12);
  }
  const double again = magnitude(core.out(0).force);
  assert_true(again > 0.3);
  core.begin_stop();
  for (int k = 1; k <= 20; ++k, ++t) {
    assert_int_equal(core.offer_pose(hold, t * kMs), -1);
    core.tick(t * kMs);
    assert_int_equal(core.out(0).state, kStateStopping);
    assert_true(std::fabs(magnitude(core.out(0).force) - again * (1.0 - k / 20.0)) < 1e-12);
  }
  // The watchdog: a fresh core pressed, then silent: zero at once when it trips.
  Config wcfg;
  wcfg.watchdog = 0.01;
  Core& w = paper_core(wcfg);
  int64_t u = press_to(w, 0.008, 0, 600);
  assert_true(magnitude(w.out(0).force) > 0.3);
  const int64_t last_pose = u - 1;
  for (; w.out(0).state == kStateRunning; ++u) w.tick(u * kMs);
  assert_int_equal(u - 1 - last_pose, 11);  // 10 ms after the last pose: the next tick trips
  assert_true(magnitude(w.out(0).force) == 0);
}

// The jump gate keeps the reference of the last pose that passed: a far pose is refused and does
// not move it, the next good pose passes; after a silence longer than the watchdog any pose is
// taken and marked to be placed.
static void test_jump_gate(void**) {
  JumpGate g;
  g.configure(1.0, kMs, 10 * kMs);  // 1 mm a tick
  bool place = false;
  const double a[3] = {0, 0, 0}, far[3] = {0, 0, 0.5}, near_a[3] = {0, 0, 0.0009};
  assert_int_equal(g.offer(a, 0, &place), -1);
  assert_true(place);  // the first: from anywhere
  for (int k = 1; k <= 200; ++k) {
    assert_int_equal(g.offer(far, k * kMs, &place), kRefuseTooFast);
    const double good[3] = {0, 0, 0.0009 * (k % 2)};
    assert_int_equal(g.offer(good, k * kMs, &place), -1);
    assert_false(place);
  }
  assert_int_equal(g.offer(near_a, 201 * kMs, &place), -1);
  assert_int_equal(g.offer(far, 230 * kMs, &place), -1);  // 29 ms of silence: taken, placed
  assert_true(place);
}

// The observer on a spring rendered at 1 kHz against a device moving sinusoidally: with the
// force of the current position the port is passive (E >= 0, the controller never acts); with
// the force of the previous tick's position (a delayed spring, active) E goes negative, and the
// controller keeps it at zero or above, acting only on the ticks that needed it.
static void test_passivity_observer_and_controller(void**) {
  const double k = 2000, dt = 1e-3;
  auto run = [&](int delay, bool control, double* min_e, int* acted) {
    PassivityPort port;
    double x_prev = 0, x_old = 0;
    *min_e = 0;
    *acted = 0;
    for (int n = 1; n <= 2000; ++n) {
      const double x = 0.01 * std::sin(2 * M_PI * 5 * n * dt);
      const double v[3] = {0, 0, (x - x_prev) / dt};
      double f[3] = {0, 0, -k * (delay ? x_prev : x)};
      bool clamped = false;
      *acted += port.apply(f, v, dt, control, 100, &clamped);
      *min_e = std::min(*min_e, port.energy());
      x_old = x_prev;
      x_prev = x;
    }
    (void)x_old;
    return port.energy();
  };
  double min_e;
  int acted;
  run(0, true, &min_e, &acted);
  assert_true(min_e >= 0);
  assert_int_equal(acted, 0);
  const double active = run(1, false, &min_e, &acted);
  assert_true(active < 0 && min_e < 0);
  std::printf("delayed spring: observer %.3g J after 2 s (uncontrolled)\n", active);
  run(1, true, &min_e, &acted);
  assert_true(min_e >= -1e-12);
  assert_true(acted > 0 && acted < 2000);
}

// The presets' coupling on the paper block: the force follows the coupling spring (the tool
// stops on the body while the device goes deeper), the port stays passive all through a press
// and release, so the controller never acts, and the force stays within the preset's clamp.
static void test_coupling_presets_are_passive(void**) {
  for (const char* preset : {"touch", "omega"}) {
    Config cfg;
    assert_true(apply_device_preset(preset, cfg));
    cfg.passivity_control = true;
    cfg.watchdog = 1.0;
    Core& core = paper_core(cfg);
    assert_true(core.coupled());
    int64_t t = press_to(core, 0.008, 0, 600);
    const double pressed = magnitude(core.out(0).force);
    float tool[3], q[4];
    core.tool_pose(0, tool, q);
    const double stretch = double(tool[2]) - 0.062;  // the tool rides above the device
    std::printf("%s: %.3f N pressed, tool %.2f mm above the device, E %.4f J\n", preset, pressed,
                1e3 * stretch, core.passivity_energy(0));
    assert_true(pressed > 0.2 && pressed <= cfg.max_force + 1e-12);
    assert_true(stretch > 0);
    assert_true(std::fabs(pressed - cfg.coupling_stiffness * stretch) < 0.05 * pressed);
    double min_e = 0;
    Pose p;
    p.position[0] = 0.05, p.position[1] = 0.05;
    for (int k = 0; k < 400; ++k, ++t) {  // out again at 5 cm/s
      p.position[2] = std::min(0.08, 0.062 + 0.00005 * k);
      p.seq = t;
      assert_int_equal(core.offer_pose(p, t * kMs), -1);
      core.tick(t * kMs);
      min_e = std::min(min_e, core.passivity_energy(0));
    }
    assert_true(min_e >= 0);
    assert_int_equal(core.counters().passivity_corrections, 0);
  }
  Config c;
  assert_true(apply_device_preset("touch", c));
  assert_true(c.max_force == 3.3 && c.coupling_stiffness == 400);
  assert_true(apply_device_preset("omega", c));
  assert_true(c.max_force == 12 && c.coupling_stiffness == 5000);
  assert_false(apply_device_preset("phantom", c));
  std::string error;
  Config d;
  assert_true(
      config_from_scene_text("{\"server\": {\"device\": \"touch\", \"max_force\": 2}}", d, error));
  assert_true(d.max_force == 2 && d.coupling_stiffness == 400);  // a key beside the preset wins
  assert_false(config_from_scene_text("{\"server\": {\"device\": \"phantom\"}}", d, error));
  assert_true(error.find("server.device") != std::string::npos);
}

// Reconnection retries back off from reconnect_min and never wait longer than reconnect_max
// (10 ms by default), however long the hub has been away: forces return within about that of
// the hub's return. Synthetic time; the hub's port refuses at once (nothing listens there).
static void test_reconnect_backoff_is_capped(void**) {
  const Config cfg;
  assert_true(cfg.reconnect_max <= 0.01);
  LcmLink link("tcpq://127.0.0.1:1", nullptr, cfg.reconnect_min, cfg.reconnect_max);
  int64_t now = 0, longest = 0;
  for (int i = 0; i < 200; ++i) {
    assert_true(link.ensure(now));
    assert_false(link.up());
    longest = std::max(longest, link.next_attempt_ns() - now);
    now = link.next_attempt_ns();
  }
  assert_int_equal(link.failed_attempts(), 200);
  assert_true(longest == int64_t(cfg.reconnect_max * 1e9));
  assert_true(now > int64_t(1.5e9));  // 1.5 s of outage simulated
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_config_section),
      cmocka_unit_test(test_check_pose),
      cmocka_unit_test(test_limiter),
      cmocka_unit_test(test_mailboxes_across_threads),
      cmocka_unit_test(test_histogram),
      cmocka_unit_test(test_surface_copy),
      cmocka_unit_test(test_surface_from_tets),
      cmocka_unit_test(test_core_jump_and_watchdog),
      cmocka_unit_test(test_core_refused_step_holds_force),
      RT_TEST(test_core_force_falls_when_contact_is_lost),
      RT_TEST(test_core_pause_stop_ramp_watchdog_immediate),
      cmocka_unit_test(test_jump_gate),
      cmocka_unit_test(test_passivity_observer_and_controller),
      cmocka_unit_test(test_reconnect_backoff_is_capped),
      RT_TEST(test_coupling_presets_are_passive),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
