// The real-time server inside the test process over memq:// (in-process LCM): poses in and
// forces out with the right sequence numbers; the force grows as the sphere presses in and drops
// when the block breaks (both loop modes); bad poses, malformed and foreign messages refused and
// counted; the watchdog; force clamp and bounded change through a fracture; pause, resume and
// reset; a flood of poses from several threads.
#include <algorithm>

#include "rt_support.hpp"
#include "realtime/core.hpp"
#include "realtime/realtime.hpp"

namespace {

using rtt::Client;
using rtt::Force;

struct Memq {
  lcm_t* lcm = lcm_create("memq://");
  ~Memq() { lcm_destroy(lcm); }
};

sbs::Scene paper() {
  sbs::Scene scene;
  std::string error;
  if (!sbs::load_scene(std::string(SB_SOURCE_DIR) + "/server/scenes/paper-sphere.json", scene,
                       error))
    fail_msg("%s", error.c_str());
  return scene;
}

sbs::rt::Config test_config(bool deterministic = false) {
  sbs::rt::Config c;
  c.deterministic = deterministic;
  c.lock_memory = false;  // a test process (and AddressSanitizer) does not want mlockall
  if (!deterministic) c.rate_hz = rtt::kRate;  // the deterministic runs keep 1 ms steps
  return c;
}

void start(sbs::rt::Server& s, const sbs::rt::Config& cfg, lcm_t* lcm,
           const sbs::Scene& scene = paper()) {
  std::string error;
  if (!s.init(scene, cfg, "memq://", lcm, error) || !s.start(error)) fail_msg("%s", error.c_str());
}

nlohmann::json summary(sbs::rt::Server& s) {
  s.request_stop();
  s.join();
  const nlohmann::json j = nlohmann::json::parse(s.summary_json());
  std::printf("%s\n", j.dump().c_str());
  return j;
}

}  // namespace

static void test_memq_sequence_numbers(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  start(s, test_config(), mq.lcm);
  assert_true(rtt::wait_for([&] { return c.force_count() > 5; }, 5));
  const Force before = c.last_force();
  assert_int_equal(before.pose_seq, -1);  // nothing answered yet: the watchdog holds it at zero
  assert_int_equal(before.state, SOFTBREAK_TOOL_FORCE_T_STATE_WATCHDOG);
  assert_true(before.magnitude() == 0);
  c.clear_forces();
  const int64_t sent = rtt::stream_press(c, 0.3, 0.0, 0.0, 1000);  // hold above the block
  assert_true(rtt::wait_for([&] { return c.last_force().pose_seq == 1000 + sent - 1; }, 2));
  const std::vector<Force> f = c.forces();
  int64_t last = -1;
  for (const Force& x : f) {
    assert_int_equal(x.tool, 0);
    if (x.pose_seq < 0) continue;
    assert_true(x.pose_seq >= 1000 && x.pose_seq < 1000 + sent);
    assert_true(x.pose_seq >= last);  // answers never go back in time
    last = x.pose_seq;
    if (x.tick > f.front().tick + int64_t(0.1 * rtt::kRate))
      assert_int_equal(x.state, SOFTBREAK_TOOL_FORCE_T_STATE_RUNNING);
  }
  for (size_t i = 1; i < f.size(); ++i) assert_true(f[i].tick == f[i - 1].tick + 1);  // every tick
  assert_true(rtt::wait_for(
      [&] { return c.status_count() > 1 && c.topologies() > 0 && c.positions() > 5; }, 2));
  const rtt::Status st = c.status();
  assert_int_equal(st.mode, SOFTBREAK_SERVER_STATUS_T_MODE_REALTIME);
  assert_true(st.connected);
  const nlohmann::json j = summary(s);
  assert_int_equal(j["poses_received"].get<int64_t>(), sent);
  assert_int_equal(j["poses_applied"].get<int64_t>() + j["poses_superseded"].get<int64_t>(), sent);
  assert_int_equal(j["refused"]["too_fast"].get<int64_t>(), 0);
  assert_true(j["ticks"].get<int64_t>() > int64_t(0.2 * rtt::kRate));
}

// Each pose is one step: the run is exact, so the profile can be asserted tightly.
static void test_memq_deterministic_press_breaks(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  start(s, test_config(true), mq.lcm);
  const int n = 1500;
  for (int i = 0; i < n; ++i) {
    double p[3];
    rtt::press_position(i * 1e-3, 0.05, 0.031, p);
    c.pose(i, p);
  }
  assert_true(rtt::wait_for([&] { return c.force_count() >= size_t(n); }, 30));
  const std::vector<Force> f = c.forces();
  assert_int_equal(f.size(), n);
  for (int i = 0; i < n; ++i) {
    assert_int_equal(f[size_t(i)].pose_seq, i);  // one force per pose, in order
    assert_int_equal(f[size_t(i)].tick, i);
  }
  size_t at_peak = 0;
  double after = 0;
  const double peak = rtt::peak_and_min_after(f, &after, &at_peak);
  std::printf("deterministic press: peak %.3f N at pose %zu, then down to %.3f N\n", peak, at_peak,
              after);
  // Grows while pressing in: contact near pose 20 (1 mm), then rising at 1/4 and 1/2 of the way.
  const double q1 = f[at_peak / 4].magnitude(), q2 = f[at_peak / 2].magnitude();
  assert_true(q1 < q2 && q2 < peak);
  assert_true(peak > 1.0);
  assert_true(after < 0.8 * peak);  // the block gave way
  assert_true(rtt::wait_for([&] { return c.fracture_splits() > 0 && c.topologies() > 1; }, 2));
  assert_true(c.last_topology_cracks() > 0);
  const nlohmann::json j = summary(s);
  assert_string_equal(j["mode"].get<std::string>().c_str(), "deterministic");
  assert_int_equal(j["ticks"].get<int64_t>(), n);
  assert_true(j["splits"].get<int64_t>() > 0);
  assert_int_equal(j["splits"].get<int64_t>(), c.fracture_splits());
}

// The forces that answered the poses of a press streamed into the block (sent of them), checked:
// nearly one a pose, growing as the sphere presses in (not up to the peak: the block gives way
// once near a third of the way, 1.7 -> 1.3 N, before the deeper press reaches it), above 1 N at
// the peak and falling by a fifth after it (the block gave way).
static std::vector<Force> press_forces_break(Client& c, int64_t sent, const char* what) {
  std::vector<Force> f;
  for (const Force& x : c.forces())
    if (x.pose_seq >= 0) f.push_back(x);
  size_t at_peak = 0;
  double after = 0;
  const double peak = rtt::peak_and_min_after(f, &after, &at_peak);
  std::printf("%s press: %zu forces, peak %.3f N at %zu, then down to %.3f N, %lld splits\n", what,
              f.size(), peak, at_peak, after, (long long)c.fracture_splits());
  assert_true(double(f.size()) > 0.7 * double(sent));
  assert_true(rtt::force_grows(f, at_peak));
  assert_true(peak > 1.0);
  assert_true(after < 0.8 * peak);
  return f;
}

static void test_memq_realtime_press_breaks(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  start(s, test_config(), mq.lcm);
  const int64_t sent = rtt::stream_press(c, 1.4, 0.05, 0.031);
  press_forces_break(c, sent, "real-time");
  assert_true(c.fracture_splits() > 0);
  summary(s);
}

// Multirate: the body thread steps every N ticks, the tick loop renders each tick from the last
// body step's contact model. Every tick still sends a force, the press still grows and breaks
// the block, the body thread's steps are counted and reach the tick loop, and RESET (which
// the body thread performs) gives the fresh block back.
static void multirate_press(bool catch_up) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config();
  cfg.multirate = true;
  cfg.body_catch_up = catch_up;
  cfg.body_divisor = rtt::kRate >= 1000 ? 4 : 2;  // body steps of 4 ms (8 ms at 250 Hz)
  cfg.watchdog = 5.0;
  start(s, cfg, mq.lcm);
  const int64_t sent = rtt::stream_press(c, 1.4, 0.05, 0.031);
  const std::vector<Force> f = press_forces_break(c, sent, "multirate");
  for (size_t i = 1; i < f.size(); ++i) assert_true(f[i].pose_seq >= f[i - 1].pose_seq);
  assert_true(rtt::wait_for([&] { return c.status().splits > 0 && c.topologies() > 1; }, 2));
  const int lift = int(0.4 * rtt::kRate);  // out of the block, then RESET
  for (int i = 0; i <= lift; ++i, rtt::sleep_s(1 / rtt::kRate)) {
    const double p[3] = {0.05, 0.05, 0.04 + 0.04 * i / double(lift)};
    c.pose(20000 + i, p);
  }
  c.command(SOFTBREAK_COMMAND_T_RESET);
  assert_true(rtt::wait_for([&] { return c.status().splits == 0 && c.status().nodes == 726; }, 2));
  const nlohmann::json j = summary(s);
  assert_string_equal(j["clock"].get<std::string>().c_str(), "multirate");
  const int64_t ticks = j["ticks"].get<int64_t>(), steps = j["body_steps"].get<int64_t>();
  const int64_t n = j["body_divisor"].get<int64_t>();
  assert_int_equal(n, int64_t(cfg.body_divisor));
  const int64_t covered = std::llround(j["body_ticks_mean"].get<double>() * double(steps));
  if (catch_up) {
    // The body's steps cover the wall's ticks (less the shutdown ramp's, when it no longer
    // steps), each at least N.
    assert_true(j["body_ticks_max"].get<int64_t>() >= n);
    assert_true(covered <= ticks + n);
    assert_true(covered >= ticks - 2 * n - int64_t(cfg.ramp_down * cfg.rate_hz));
  } else {
    // One body step every N ticks, less those the body thread missed (counted).
    assert_true(steps + j["body_missed"].get<int64_t>() <= ticks / n + 2);
    assert_int_equal(j["body_ticks_max"].get<int64_t>(), n);
  }
  assert_true(steps >= ticks / n / 2);
  assert_true(j["body_landed"].get<int64_t>() <= steps);
  assert_true(j["body_landed"].get<int64_t>() >= steps / 2);
  assert_int_equal(j["unstable_steps"].get<int64_t>(), 0);
}

// Multirate without a clock (replay): one tick per pose, a body step every N of them landing N
// ticks later; the forces sent are those of the core driven directly with the same poses, to
// the bit.
static void test_memq_deterministic_multirate(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config(true);
  cfg.multirate = true;
  cfg.body_divisor = 4;
  start(s, cfg, mq.lcm);
  sbs::rt::Core& core = rtt::keep<sbs::rt::Core>();
  std::string error;
  if (!core.init(paper(), cfg, 0, error)) fail_msg("%s", error.c_str());
  const int n = 800;
  std::vector<double> want(size_t(3 * n));
  for (int i = 0; i < n; ++i) {
    double p[3];
    rtt::press_position(i * 1e-3, 0.05, 0.012, p);
    c.pose(i, p);
    sbs::rt::Pose q;
    q.seq = i;
    std::memcpy(q.position, p, sizeof q.position);
    assert_int_equal(core.offer_pose(q, core.ticks() * core.period_ns()), -1);
    core.tick(core.ticks() * core.period_ns());
    std::memcpy(&want[size_t(3 * i)], core.out(0).force, 3 * sizeof(double));
  }
  assert_true(core.out(0).contacts > 0);
  assert_true(rtt::wait_for([&] { return c.force_count() >= size_t(n); }, 30));
  const std::vector<Force> f = c.forces();
  assert_int_equal(f.size(), n);
  for (int i = 0; i < n; ++i) {
    assert_int_equal(f[size_t(i)].pose_seq, i);
    assert_memory_equal(f[size_t(i)].force, &want[size_t(3 * i)], 3 * sizeof(double));
  }
  assert_true(f[size_t(n - 1)].magnitude() > 0.3);
  const nlohmann::json j = summary(s);
  assert_string_equal(j["mode"].get<std::string>().c_str(), "deterministic");
  assert_string_equal(j["clock"].get<std::string>().c_str(), "multirate");
}

static void test_memq_multirate_press_breaks(void**) {
  multirate_press(false);
}

// The same with catch-up: a body step that ran late makes the next cover the ticks it took.
static void test_memq_multirate_catch_up(void**) {
  multirate_press(true);
}

static void test_memq_bad_poses_refused(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config();
  cfg.watchdog = 1.0;
  start(s, cfg, mq.lcm);
  const double good[3] = {0.05, 0.05, 0.08};
  int64_t seq = 0;
  auto send_good = [&](int k) {
    for (int i = 0; i < k; ++i, rtt::sleep_s(1 / rtt::kRate)) c.pose(seq++, good);
  };
  send_good(50);
  const double nan_pos[3] = {0.05, NAN, 0.08}, inf_pos[3] = {INFINITY, 0.05, 0.08};
  const double not_unit[4] = {1, 1, 0, 0}, nan_q[4] = {NAN, 0, 0, 0};
  const double far[3] = {0.05, 0.05, 0.18};  // 10 cm in one tick: 25 m/s or more
  const std::vector<int64_t> bad = {seq, seq + 1, seq + 2, seq + 3, seq + 4, seq + 5};
  c.pose(seq++, nan_pos);
  c.pose(seq++, inf_pos);
  c.pose(seq++, good, not_unit);
  c.pose(seq++, good, nan_q);
  c.pose(seq++, good, nullptr, 5);  // the scene has one tool
  rtt::sleep_s(0.02);
  c.pose(seq++, far);
  rtt::sleep_s(0.02);
  send_good(50);
  assert_true(rtt::wait_for([&] { return c.last_force().pose_seq == seq - 1; }, 2));
  for (const Force& f : c.forces())
    for (int64_t b : bad) assert_true(f.pose_seq != b);
  const nlohmann::json j = summary(s);
  const nlohmann::json& r = j["refused"];
  assert_int_equal(r["not_finite"].get<int>(), 3);
  assert_int_equal(r["not_unit_quaternion"].get<int>(), 1);
  assert_int_equal(r["unknown_tool"].get<int>(), 1);
  assert_int_equal(r["too_fast"].get<int>(), 1);
  assert_int_equal(j["poses_received"].get<int>(), seq);
}

// A far pose after every good one, 200 times (a second publisher, source 9, sending garbage):
// the jump test refuses each far pose before the mailbox, so none displaces the device's good
// pose (source 7): every good pose is applied or superseded by a good one, every far one is
// counted, and the forces name the good source and flag the refused one.
static void test_memq_far_poses_never_replace_good_ones(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config();
  cfg.watchdog = 1.0;
  start(s, cfg, mq.lcm);
  const int n = 200;
  const double far[3] = {0.05, 0.05, 0.5};
  for (int k = 0; k < n; ++k, rtt::sleep_s(1 / rtt::kRate)) {
    const double good[3] = {0.05, 0.05, 0.08 - 1e-5 * k};
    c.pose(k, good, nullptr, 0, 7);
    c.pose(100000 + k, far, nullptr, 0, 9);
  }
  assert_true(rtt::wait_for([&] { return c.last_force().pose_seq == n - 1; }, 2));
  rtt::sleep_s(0.01);
  int flagged = 0;
  for (const Force& f : c.forces()) {
    assert_true(f.pose_seq < n);  // never a far pose
    if (f.pose_seq >= 0) assert_int_equal(f.pose_source, 7);
    if (f.refusal == SOFTBREAK_TOOL_FORCE_T_REFUSAL_NONE) continue;
    assert_int_equal(f.refusal, SOFTBREAK_TOOL_FORCE_T_REFUSAL_TOO_FAST);
    assert_int_equal(f.refused_source, 9);
    assert_true(f.refused_seq >= 100000 && f.refused_seq < 100000 + n);
    ++flagged;
  }
  const nlohmann::json j = summary(s);
  std::printf("%d forces flagged a refused pose\n", flagged);
  assert_true(flagged > 0);
  assert_int_equal(j["refused"]["too_fast"].get<int>(), n);
  assert_int_equal(j["poses_received"].get<int>(), 2 * n);
  assert_int_equal(j["poses_applied"].get<int>() + j["poses_superseded"].get<int>(), n);
}

// --clock device: every pose that arrives alone starts a step (pose_steps), a burst is one step
// (the rest superseded), and when poses stop the clock steps on and trips the watchdog.
static void test_memq_device_clock(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config();
  cfg.device_clock = true;
  cfg.device_timeout = 4 / rtt::kRate;
  cfg.watchdog = 0.05;
  start(s, cfg, mq.lcm);
  const int n = 100;
  for (int k = 0; k < n; ++k, rtt::sleep_s(2 / rtt::kRate)) {
    const double p[3] = {0.05, 0.05, 0.08 - 1e-5 * k};
    c.pose(k, p);
  }
  assert_true(rtt::wait_for([&] { return c.last_force().pose_seq == n - 1; }, 2));
  for (int k = 0; k < 50; ++k) {  // a burst
    const double p[3] = {0.05, 0.05, 0.079};
    c.pose(1000 + k, p);
  }
  assert_true(rtt::wait_for([&] { return c.last_force().pose_seq == 1049; }, 2));
  assert_true(rtt::wait_for(
      [&] { return c.last_force().state == SOFTBREAK_TOOL_FORCE_T_STATE_WATCHDOG; }, 2));
  const nlohmann::json j = summary(s);
  const int64_t pose_steps = j["pose_steps"].get<int64_t>();
  assert_string_equal(j["clock"].get<std::string>().c_str(), "device");
  assert_int_equal(j["poses_applied"].get<int>() + j["poses_superseded"].get<int>(), n + 50);
  assert_true(pose_steps >= int64_t(0.9 * n));  // a pose caught by a clock step is not counted
  assert_true(pose_steps <= n + 10);            // the burst: a few steps, not 50
  assert_true(j["poses_superseded"].get<int>() >= 40);
  assert_true(j["clock_steps"].get<int64_t>() > 0);
  assert_true(j["watchdog_trips"].get<int64_t>() >= 1);  // the clock stepped on, it tripped
}

static void test_memq_watchdog(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config();
  cfg.watchdog = 0.05;
  start(s, cfg, mq.lcm);
  rtt::stream_press(c, 0.4, 0.02, 0.006);  // 6 mm in, then held: a steady force
  const Force pressed = c.last_force();
  std::printf("pressed: %.3f N, state %d\n", pressed.magnitude(), pressed.state);
  assert_true(pressed.magnitude() > 0.05);
  assert_int_equal(pressed.state, SOFTBREAK_TOOL_FORCE_T_STATE_RUNNING);
  const int64_t silent_from = sbs::rt::mono_ns();
  rtt::sleep_s(0.2);  // the client goes quiet
  int zero_after = 0;
  for (const Force& f : c.forces()) {
    if (f.recv_ns < silent_from + 70000000) continue;  // 50 ms watchdog, 20 ms to spare
    assert_int_equal(f.state, SOFTBREAK_TOOL_FORCE_T_STATE_WATCHDOG);
    assert_true(f.magnitude() == 0);
    ++zero_after;
  }
  assert_true(zero_after > int64_t(0.05 * rtt::kRate));  // 130 ms of ticks: well over 50 ms
  assert_true(
      rtt::wait_for([&] { return c.status().watchdog0 && c.status().watchdog_trips >= 1; }, 1));
  // Poses again (from where the device is): the force comes back.
  c.clear_forces();
  double p[3];
  rtt::press_position(1, 0.02, 0.006, p);
  for (int i = 0; i < 100; ++i, rtt::sleep_s(1 / rtt::kRate)) c.pose(100000 + i, p);
  const Force back = c.last_force();
  assert_int_equal(back.state, SOFTBREAK_TOOL_FORCE_T_STATE_RUNNING);
  assert_true(back.magnitude() > 0.05);
  assert_true(rtt::wait_for([&] { return !c.status().watchdog0; }, 1));
  const nlohmann::json j = summary(s);
  assert_int_equal(j["watchdog_trips"].get<int>(), 1);
}

static void test_memq_malformed_messages(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config();
  cfg.watchdog = 1.0;
  start(s, cfg, mq.lcm);
  const unsigned char junk[] = {0xde, 0xad, 0xbe, 0xef, 1, 2, 3};
  c.publish_raw(sbs::rt::kChannelPose, junk, sizeof junk);
  c.publish_raw(sbs::rt::kChannelPose, junk, 0);
  // A valid pose cut short.
  softbreak_tool_pose_t p;
  std::memset(&p, 0, sizeof p);
  p.orientation[0] = 1;
  std::vector<uint8_t> buf(size_t(softbreak_tool_pose_t_encoded_size(&p)));
  softbreak_tool_pose_t_encode(buf.data(), 0, int(buf.size()), &p);
  c.publish_raw(sbs::rt::kChannelPose, buf.data(), 20);
  // A foreign type on the pose channel: a command_t.
  softbreak_command_t cmd = {0, SOFTBREAK_COMMAND_T_PAUSE};
  std::vector<uint8_t> cb(size_t(softbreak_command_t_encoded_size(&cmd)));
  softbreak_command_t_encode(cb.data(), 0, int(cb.size()), &cmd);
  c.publish_raw(sbs::rt::kChannelPose, cb.data(), cb.size());
  // And the other way round, plus an unknown command code.
  c.publish_raw(sbs::rt::kChannelCommand, buf.data(), buf.size());
  c.command(99);
  const double pos[3] = {0.05, 0.05, 0.08};
  for (int i = 0; i < 30; ++i, rtt::sleep_s(1 / rtt::kRate)) c.pose(i, pos);
  assert_true(rtt::wait_for([&] { return c.last_force().pose_seq == 29; }, 2));
  assert_int_equal(c.last_force().state, SOFTBREAK_TOOL_FORCE_T_STATE_RUNNING);  // not paused
  assert_true(
      rtt::wait_for([&] { return c.status().refusals.value("malformed_pose", 0) == 4; }, 2));
  const nlohmann::json j = summary(s);
  assert_int_equal(j["refused"]["malformed_pose"].get<int>(), 4);
  assert_int_equal(j["refused"]["malformed_command"].get<int>(), 1);
  assert_int_equal(j["refused"]["unknown_command"].get<int>(), 1);
  assert_int_equal(j["poses_received"].get<int>(), 30);
}

namespace {
// The deterministic press with the given limits and the scene's reaction skin (contact_skin;
// negative: the default); returns the forces (one per pose).
std::vector<Force> limited_press(double max_force, double max_force_rate, double skin = -1) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config(true);
  cfg.max_force = max_force;
  cfg.max_force_rate = max_force_rate;
  sbs::Scene scene = paper();
  if (skin >= 0) scene.world.contact_skin = skin;
  start(s, cfg, mq.lcm, scene);
  const int n = 900;
  for (int i = 0; i < n; ++i) {
    double p[3];
    rtt::press_position(i * 1e-3, 0.05, 0.031, p);
    c.pose(i, p);
  }
  if (!rtt::wait_for([&] { return c.force_count() >= size_t(n); }, 30)) fail_msg("no forces");
  s.request_stop();
  s.join();
  std::vector<Force> f = c.forces();
  f.resize(size_t(n));
  return f;
}
// The part of the change from a to b that the limiter bounds: b's distance from the nearest
// point of the segment [0, a] (a fall toward zero along a is free).
double bounded_part(const double a[3], const double b[3]) {
  const double aa = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
  const double ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const double s = aa > 0 ? std::clamp(ab / aa, 0.0, 1.0) : 0.0;
  double d2 = 0;
  for (int k = 0; k < 3; ++k) d2 += (b[k] - s * a[k]) * (b[k] - s * a[k]);
  return std::sqrt(d2);
}
double max_rise(const std::vector<Force>& f) {
  double m = 0;
  for (size_t i = 1; i < f.size(); ++i) m = std::max(m, bounded_part(f[i - 1].force, f[i].force));
  return m;
}
double max_change(const std::vector<Force>& f) {
  double m = 0;
  for (size_t i = 1; i < f.size(); ++i) {
    double d2 = 0;
    for (int k = 0; k < 3; ++k)
      d2 += (f[i].force[k] - f[i - 1].force[k]) * (f[i].force[k] - f[i - 1].force[k]);
    m = std::max(m, std::sqrt(d2));
  }
  return m;
}
}  // namespace

// With the paper's held set for the reaction (contact_skin 0), node contacts and fracture make
// the raw force jump by tenths of a newton in one step; the bound keeps each tick's rise (or
// turn, or reversal) under max_force_rate / rate, the clamp the magnitude, and a fall passes as
// the physics has it. With the default skin the raw force has no such jump (0.022 N at most
// measured).
static void test_memq_force_limits_through_fracture(void**) {
  const std::vector<Force> raw = limited_press(1000, 0, 0);
  const std::vector<Force> slewed = limited_press(1000, 100, 0);  // 0.1 N per 1 ms tick
  const std::vector<Force> clamped = limited_press(2.0, 0, 0);
  const std::vector<Force> skinned = limited_press(1000, 0);
  const double skinned_jump = max_change(skinned);
  std::printf("largest change in one tick with the default contact_skin: %.3f N\n", skinned_jump);
  assert_true(skinned_jump < 0.1);
  const double raw_jump = max_change(raw), slewed_jump = max_rise(slewed);
  double slewed_fall = 0;
  for (size_t i = 1; i < slewed.size(); ++i)
    slewed_fall = std::max(slewed_fall, slewed[i - 1].magnitude() - slewed[i].magnitude());
  double peak_raw = 0, peak_clamped = 0;
  int limited = 0, clamped_flags = 0;
  for (const Force& f : raw) peak_raw = std::max(peak_raw, f.magnitude());
  for (const Force& f : slewed) limited += f.limited;
  for (const Force& f : clamped) {
    peak_clamped = std::max(peak_clamped, f.magnitude());
    clamped_flags += f.clamped;
  }
  std::printf(
      "largest change in one tick: %.3f N unbounded, rise %.3f N bounded to 0.1 N (%d ticks cut),"
      " largest fall %.3f N; peak %.3f N, clamped to %.3f N (%d ticks)\n",
      raw_jump, slewed_jump, limited, slewed_fall, peak_raw, peak_clamped, clamped_flags);
  assert_true(raw_jump > 0.3);              // the spike the bound is for
  assert_true(slewed_jump <= 0.1 + 1e-12);  // never more than the bound
  assert_true(slewed_fall > 0.1);           // a fall is not held back
  assert_true(limited > 0);
  assert_true(peak_raw > 2.5);
  assert_true(peak_clamped <= 2.0 + 1e-12 && peak_clamped > 1.99);
  assert_true(clamped_flags > 0);
  for (size_t i = 0; i < raw.size(); ++i) assert_false(raw[i].clamped || raw[i].limited);
}

static void test_memq_pause_resume_reset(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config();
  cfg.watchdog = 5.0;
  start(s, cfg, mq.lcm);
  rtt::stream_press(c, 1.0, 0.05, 0.031);  // breaks the block
  assert_true(rtt::wait_for([&] { return c.status().splits > 0; }, 2));
  c.command(SOFTBREAK_COMMAND_T_PAUSE);
  assert_true(rtt::wait_for(
      [&] { return c.last_force().state == SOFTBREAK_TOOL_FORCE_T_STATE_PAUSED; }, 1));
  assert_true(
      rtt::wait_for([&] { return c.status().state == SOFTBREAK_TOOL_FORCE_T_STATE_PAUSED; }, 1));
  const int64_t ticks = c.last_force().tick;
  rtt::sleep_s(0.05);
  assert_true(c.last_force().tick > ticks + int64_t(0.02 * rtt::kRate));  // ticking while paused
  assert_true(c.last_force().magnitude() == 0);
  c.command(SOFTBREAK_COMMAND_T_RESUME);
  assert_true(rtt::wait_for(
      [&] { return c.last_force().state == SOFTBREAK_TOOL_FORCE_T_STATE_RUNNING; }, 1));
  // Lift the sphere out first: the rebuilt block keeps the tool where the device is.
  const int lift = int(0.4 * rtt::kRate);  // 4 cm in 0.4 s
  for (int i = 0; i <= lift; ++i, rtt::sleep_s(1 / rtt::kRate)) {
    const double p[3] = {0.05, 0.05, 0.04 + 0.04 * i / double(lift)};
    c.pose(20000 + i, p);
  }
  const int64_t topologies = c.topologies();
  c.command(SOFTBREAK_COMMAND_T_RESET);
  assert_true(rtt::wait_for([&] { return c.status().splits == 0 && c.status().nodes == 726; }, 2));
  assert_true(rtt::wait_for([&] { return c.topologies() > topologies; }, 1));
  const nlohmann::json j = summary(s);
  assert_int_equal(j["commands"].get<int>(), 3);
}

// Silence longer than the watchdog, then a pose 1.4 m away (through the block): the path in
// between is unknown, so the tool is placed there, not swept through the body (which dragged
// the nodes it met and made every later step unstable). A far first pose no longer locks the
// tool out either: once the watchdog trips, the device's real poses are taken again.
static void test_memq_far_poses_are_placed(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config();
  cfg.max_tool_speed = 2.0;
  start(s, cfg, mq.lcm);
  const double far_first[3] = {50, 0.05, 0.08};  // a first reading 50 m away
  c.pose(0, far_first);
  rtt::sleep_s(0.02);
  const double above[3] = {0.05, 0.05, 0.08};
  int64_t seq = 1;
  for (int i = 0; i < int(0.3 * rtt::kRate); ++i, rtt::sleep_s(1 / rtt::kRate))
    c.pose(seq++, above);
  assert_true(rtt::wait_for([&] { return c.last_force().pose_seq == seq - 1; }, 2));
  assert_int_equal(c.last_force().state, SOFTBREAK_TOOL_FORCE_T_STATE_RUNNING);
  rtt::sleep_s(0.3);  // silent: the watchdog trips
  const double through[3] = {0.05, 0.05, -1.3};
  c.pose(seq++, through);
  assert_true(rtt::wait_for([&] { return c.last_force().pose_seq == seq - 1; }, 2));
  rtt::sleep_s(0.05);
  const nlohmann::json j = summary(s);
  assert_int_equal(j["unstable_steps"].get<int64_t>(), 0);
  assert_true(j["refused"]["too_fast"].get<int64_t>() > 0);  // the poses right after the far one
  assert_int_equal(j["nodes"].get<int64_t>(), 726);          // nothing was torn off by a sweep
}

// RESET while the sphere presses: the rendered force rises from the old world's to the new
// one's within the rate bound (the limiters are not zeroed; a fall passes), in RUNNING state.
static void test_memq_reset_in_contact_is_bounded(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config();
  cfg.max_force_rate = 20;  // N/s
  cfg.watchdog = 5.0;
  start(s, cfg, mq.lcm);
  rtt::stream_press(c, 0.6, 0.05, 0.012);  // 12 mm in, held: a steady force
  const double pressed = c.last_force().magnitude();
  c.command(SOFTBREAK_COMMAND_T_RESET);
  double p[3];
  rtt::press_position(1, 0.05, 0.012, p);
  for (int i = 0; i < int(0.5 * rtt::kRate); ++i, rtt::sleep_s(1 / rtt::kRate))
    c.pose(50000 + i, p);
  const std::vector<Force> f = c.forces();
  const nlohmann::json j = summary(s);
  assert_int_equal(j["commands"].get<int>(), 1);
  const double bound = cfg.max_force_rate / rtt::kRate;
  double worst = 0;
  for (size_t i = 1; i < f.size(); ++i) {
    if (f[i].state != SOFTBREAK_TOOL_FORCE_T_STATE_RUNNING ||
        f[i - 1].state != SOFTBREAK_TOOL_FORCE_T_STATE_RUNNING)
      continue;
    worst = std::max(worst, bounded_part(f[i - 1].force, f[i].force));
  }
  std::printf("pressed %.3f N; largest rise in a tick across the reset %.4f N (bound %.4f)\n",
              pressed, worst, bound);
  assert_true(pressed > 4 * bound);  // a reset that zeroed the force would jump past the bound
  assert_true(worst <= bound + 1e-12);
}

// RESET reads the body from the scene's files again: a body that changed on disk since the
// server started is refused (the loop's buffers are sized for the first), and the server goes on.
static void test_memq_reset_refuses_a_changed_body(void**) {
  char dir[] = "/tmp/sb_reset_XXXXXX";
  assert_non_null(mkdtemp(dir));
  const std::string d = dir, data = std::string(SB_SOURCE_DIR) + "/tests/data/";
  const auto copy = [](const std::string& from, const std::string& to) {
    const std::string text = rtt::read_file(from);
    FILE* out = std::fopen(to.c_str(), "wb");
    assert_non_null(out);
    assert_int_equal(std::fwrite(text.data(), 1, text.size(), out), text.size());
    std::fclose(out);
  };
  copy(data + "cube5.node", d + "/body.node");
  copy(data + "cube5.ele", d + "/body.ele");
  const std::string scene_path = d + "/scene.json";
  {
    FILE* out = std::fopen(scene_path.c_str(), "wb");
    std::fprintf(out,
                 "{\"name\":\"mesh\",\"body\":{\"type\":\"tetgen\",\"node\":\"body.node\","
                 "\"ele\":\"body.ele\"},\"tools\":[{\"path\":[{\"t\":0,\"position\":"
                 "[5,5,5]}]}]}");
    std::fclose(out);
  }
  sbs::Scene scene;
  std::string error;
  if (!sbs::load_scene(scene_path, scene, error)) fail_msg("%s", error.c_str());
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  sbs::rt::Config cfg = test_config();
  cfg.watchdog = 5.0;
  if (!s.init(scene, cfg, "memq://", mq.lcm, error) || !s.start(error))
    fail_msg("%s", error.c_str());
  assert_true(rtt::wait_for([&] { return c.status_count() > 0; }, 5));
  const int32_t nodes = c.status().nodes;
  copy(data + "tet10.node", d + "/body.node");  // another body under the same names
  copy(data + "tet10.ele", d + "/body.ele");
  c.command(SOFTBREAK_COMMAND_T_RESET);
  rtt::sleep_s(0.3);
  const int64_t tick = c.last_force().tick;
  assert_true(rtt::wait_for([&] { return c.last_force().tick > tick + 10; }, 2));  // still ticking
  assert_int_equal(c.status().nodes, nodes);
  const nlohmann::json j = summary(s);
  assert_int_equal(j["nodes"].get<int32_t>(), nodes);
  for (const char* f : {"/body.node", "/body.ele", "/scene.json"}) unlink((d + f).c_str());
  rmdir(dir);
}

static void test_memq_flood(void**) {
  Memq& mq = rtt::keep<Memq>();
  Client& c = rtt::keep<Client>("memq://", mq.lcm);
  sbs::rt::Server& s = rtt::keep<sbs::rt::Server>();
  start(s, test_config(), mq.lcm);
  const int threads = 4, each = 5000;
  std::vector<std::thread> flood;
  const auto t0 = rtt::Clock::now();
  for (int t = 0; t < threads; ++t)
    flood.emplace_back([&c, t] {
      for (int i = 0; i < each; ++i) {
        const double p[3] = {0.05 + 1e-5 * t, 0.05, 0.08};  // close together: never a jump
        c.pose(int64_t(t) * each + i, p);
      }
    });
  for (std::thread& t : flood) t.join();
  const double flood_s = std::chrono::duration<double>(rtt::Clock::now() - t0).count();
  const size_t during = c.force_count();
  assert_true(rtt::wait_for([&] { return c.status().received == threads * each; }, 10));
  rtt::sleep_s(0.02);  // a tick takes the last pose from its mailbox
  const nlohmann::json j = summary(s);
  std::printf("%d poses in %.3f s; %zu forces meanwhile\n", threads * each, flood_s, during);
  assert_int_equal(j["poses_received"].get<int>(), threads * each);
  assert_true(j["poses_superseded"].get<int>() > 0);  // latest wins
  assert_int_equal(j["poses_applied"].get<int>() + j["poses_superseded"].get<int>(),
                   threads * each);
  assert_true(j["ticks"].get<int64_t>() > int64_t(0.1 * rtt::kRate));
  // The flood never held the loop up (the flooding threads share the 2 cores with it, hence
  // the looser bound).
  assert_true(rtt::kept_rate(j, 0.5));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      RT_TEST(test_memq_sequence_numbers),
      RT_TEST(test_memq_deterministic_press_breaks),
      RT_TEST(test_memq_realtime_press_breaks),
      RT_TEST(test_memq_multirate_press_breaks),
      RT_TEST(test_memq_multirate_catch_up),
      RT_TEST(test_memq_deterministic_multirate),
      RT_TEST(test_memq_bad_poses_refused),
      RT_TEST(test_memq_far_poses_never_replace_good_ones),
      RT_TEST(test_memq_device_clock),
      RT_TEST(test_memq_watchdog),
      RT_TEST(test_memq_malformed_messages),
      RT_TEST(test_memq_force_limits_through_fracture),
      RT_TEST(test_memq_pause_resume_reset),
      RT_TEST(test_memq_far_poses_are_placed),
      RT_TEST(test_memq_reset_in_contact_is_bounded),
      RT_TEST(test_memq_reset_refuses_a_changed_body),
      RT_TEST(test_memq_flood),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
