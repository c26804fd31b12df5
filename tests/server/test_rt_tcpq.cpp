// softbreak-server and softbreak-hub as processes, over tcpq on loopback: the press end to end
// (sequence numbers, force up then down as the block breaks, viewer messages) and a clean
// SIGTERM with a final zero force; the example C client; the hub killed and restarted while the
// server keeps its rate and reconnects; several clients flooding poses; malformed messages and
// a client killed mid-stream.
#include "rt_support.hpp"

namespace {

using rtt::Client;
using rtt::Force;

// Poses held above the block at the test rate from a thread until stopped.
struct Streamer {
  std::atomic<bool> stop{false};
  std::atomic<int64_t> sent{0};
  std::thread t;
  Streamer(Client& c, int64_t first_seq, double z = 0.08) {
    t = std::thread([&c, this, first_seq, z] {
      const auto t0 = rtt::Clock::now();
      for (int64_t n = 0; !stop; ++n) {
        std::this_thread::sleep_until(t0 + std::chrono::duration<double>(double(n) / rtt::kRate));
        const double p[3] = {0.05, 0.05, z};
        c.pose(first_seq + n, p);
        sent = n + 1;
      }
    });
  }
  ~Streamer() { finish(); }
  int64_t finish() {  // stops the stream; returns the poses sent
    stop = true;
    if (t.joinable()) t.join();
    return sent;
  }
};

// The press through the hub until the block breaks, then SIGTERM: the force ramps down
// (STOPPING, ramp_down = 20 ms) and ends with a zero STOPPED message. clock: fixed or device.
void press_and_sigterm(const char* clock) {
  rtt::Hub& hub = rtt::keep<rtt::Hub>();
  assert_true(hub.start());
  rtt::ServerProc& server = rtt::keep<rtt::ServerProc>();
  assert_true(server.start(rtt::paper_scene(), hub.url(), {"--clock", clock}));
  Client& c = rtt::keep<Client>(hub.url());
  assert_true(rtt::wait_for([&] { return c.force_count() > 10; }, 10));  // up and connected
  c.clear_forces();
  const int64_t sent = rtt::stream_press(c, 1.4, 0.05, 0.031);
  assert_true(rtt::wait_for([&] { return c.last_force().pose_seq == sent - 1; }, 3));
  std::vector<Force> f;
  int64_t last = -1;
  for (const Force& x : c.forces()) {
    if (x.pose_seq < 0) continue;
    assert_true(x.pose_seq >= last && x.pose_seq < sent);
    last = x.pose_seq;
    f.push_back(x);
  }
  size_t at_peak = 0;
  double after = 0;
  const double peak = rtt::peak_and_min_after(f, &after, &at_peak);
  std::printf("tcpq press: %zu forces, peak %.3f N, then %.3f N; %lld splits, %lld topologies\n",
              f.size(), peak, after, (long long)c.fracture_splits(), (long long)c.topologies());
  assert_true(double(f.size()) > 0.7 * double(sent));  // a force for (nearly) every pose
  // The force grows as the sphere presses in (not up to the peak: the block gives way once on
  // the way there, as in test_rt_memq's real-time press).
  assert_true(rtt::force_grows(f, at_peak));
  assert_true(peak > 1.0 && after < 0.8 * peak);
  assert_true(c.fracture_splits() > 0);
  assert_true(c.topologies() >= 2 && c.last_topology_cracks() > 0);
  assert_true(c.positions() > 40);    // about 60 Hz
  assert_true(c.status_count() > 5);  // about 10 Hz
  const nlohmann::json j = server.stop();
  assert_false(j.is_null());
  std::printf("%s\n", j.dump().c_str());
  assert_string_equal(j["mode"].get<std::string>().c_str(), "realtime");
  assert_string_equal(j["clock"].get<std::string>().c_str(), clock);
  if (std::string(clock) == "device")  // poses started (nearly) every step they were in
    assert_true(j["pose_steps"].get<double>() > 0.8 * double(j["poses_applied"].get<int64_t>()));
  else
    assert_int_equal(j["pose_steps"].get<int64_t>(), 0);
  // Ticks for the 1.4 s of the press, less the few a loaded machine makes the loop skip.
  assert_true(j["ticks"].get<int64_t>() > int64_t(0.9 * 1.4 * rtt::kRate));
  assert_int_equal(j["poses_received"].get<int64_t>(), sent);
  assert_true(rtt::wait_for(
      [&] { return c.last_force().state == SOFTBREAK_TOOL_FORCE_T_STATE_STOPPED; }, 2));
  const Force final_force = c.last_force();
  assert_true(final_force.magnitude() == 0);
  assert_true(final_force.torque[0] == 0 && final_force.torque[1] == 0 &&
              final_force.torque[2] == 0);
  int stopping = 0;
  for (const Force& x : c.forces()) stopping += x.state == SOFTBREAK_TOOL_FORCE_T_STATE_STOPPING;
  assert_true(stopping > 0 && stopping <= int(0.02 * rtt::kRate));  // the ramp's ticks
  hub.stop();
}

}  // namespace

static void test_tcpq_press_and_sigterm(void**) {
  press_and_sigterm("fixed");
}

static void test_tcpq_device_clock_press(void**) {
  press_and_sigterm("device");
}

static void test_tcpq_press_client_example(void**) {
  rtt::Hub& hub = rtt::keep<rtt::Hub>();
  assert_true(hub.start());
  rtt::ServerProc& server = rtt::keep<rtt::ServerProc>();
  assert_true(server.start(rtt::paper_scene(), hub.url()));
  Client& watcher = rtt::keep<Client>(hub.url());
  assert_true(rtt::wait_for([&] { return watcher.force_count() > 10; }, 10));
  rtt::Proc& press = rtt::keep<rtt::Proc>();
  assert_true(press.start(
      {SB_PRESS_BIN, "--url", hub.url(), "--quiet", "--timeout", "10", "--rate", rtt::rate_arg()}));
  const int status = press.wait_exit(20);
  const nlohmann::json j = press.last_json();
  std::printf("%s\n", j.dump().c_str());
  assert_int_equal(status, 0);
  assert_true(j["broke"].get<bool>());
  assert_true(j["splits"].get<int>() > 0);
  // Most poses answered by a force carrying their seq (a tick answers the latest pose only).
  assert_true(j["answered"].get<double>() > 0.5 * j["poses_sent"].get<double>());
  assert_true(j["answered"].get<int>() > 20);
  assert_true(j["rtt_us"]["p50"].get<double>() > 0);
  assert_true(j["peak_force"].get<double>() > 1.0);
  assert_false(server.stop().is_null());
  hub.stop();
}

static void test_tcpq_hub_restart(void**) {
  rtt::Hub& hub = rtt::keep<rtt::Hub>();
  assert_true(hub.start());
  const int port = hub.port;
  rtt::ServerProc& server = rtt::keep<rtt::ServerProc>();
  assert_true(server.start(rtt::paper_scene(), hub.url()));
  Client& c = rtt::keep<Client>(hub.url());
  assert_true(rtt::wait_for([&] { return c.force_count() > 10; }, 10));
  Streamer& s = rtt::keep<Streamer>(c, 0);
  rtt::sleep_s(0.5);
  const Force before = c.last_force();
  assert_int_equal(before.state, SOFTBREAK_TOOL_FORCE_T_STATE_RUNNING);
  hub.proc.signal(SIGKILL);  // the hub dies without a word
  hub.proc.wait_exit(5);
  const auto down_at = rtt::Clock::now();
  rtt::sleep_s(0.8);
  assert_true(server.proc.running());
  rtt::Hub& again = rtt::keep<rtt::Hub>();
  assert_true(again.start(port));
  const double down_s = std::chrono::duration<double>(rtt::Clock::now() - down_at).count();
  // Both the server and this client reconnect by themselves; forces flow again.
  assert_true(rtt::wait_for(
      [&] {
        const Force f = c.last_force();
        return f.tick > before.tick + int64_t(0.5 * rtt::kRate) &&
               f.state == SOFTBREAK_TOOL_FORCE_T_STATE_RUNNING;
      },
      10));
  const Force after = c.last_force();
  assert_true(after.pose_seq > before.pose_seq);
  assert_true(rtt::wait_for([&] { return c.status().reconnects >= 1 && c.status().connected; }, 3));
  s.stop = true;
  const nlohmann::json j = server.stop();
  std::printf("hub down %.2f s; ticks %lld -> %lld\n%s\n", down_s, (long long)before.tick,
              (long long)after.tick, j.dump().c_str());
  assert_false(j.is_null());
  assert_true(j["reconnects"].get<int>() >= 1);
  assert_true(j["dropped_offline"].get<int>() > 0);  // forces while the hub was down
  // The link came up again soon after the last attempt that found the hub down. Retries are at
  // most reconnect_max = 10 ms apart (test_rt_units checks the schedule; 11 ms measured here on
  // a loaded machine); the bound is loose for load but fails the old 1 s backoff ceiling, whose
  // gap after 0.8 s down was 640 ms.
  std::printf("reconnected %.1f ms after the last failed attempt\n",
              j["reconnect_gap_ms"].get<double>());
  assert_true(j["reconnect_gap_ms"].get<double>() > 0);
  assert_true(j["reconnect_gap_ms"].get<double>() < 200);
  // The loop kept its rate while the hub was away: ticks kept pace with the clock.
  assert_true(after.tick - before.tick > int64_t(0.8 * down_s * rtt::kRate));
  assert_true(rtt::kept_rate(j));
  again.stop();
}

static void test_tcpq_flood_from_several_clients(void**) {
  rtt::Hub& hub = rtt::keep<rtt::Hub>();
  assert_true(hub.start());
  rtt::ServerProc& server = rtt::keep<rtt::ServerProc>();
  assert_true(server.start(rtt::paper_scene(), hub.url()));
  Client& steady = rtt::keep<Client>(hub.url());
  assert_true(rtt::wait_for([&] { return steady.force_count() > 10; }, 10));
  const int64_t flood_each = 30000;
  int64_t steady_sent = 0, first_tick = 0, last_tick = 0;
  double window_s = 0;
  {
    Streamer& s = rtt::keep<Streamer>(steady, 0);
    rtt::sleep_s(0.2);
    std::vector<Client*> flooders;
    for (int k = 0; k < 3; ++k) flooders.push_back(&rtt::keep<Client>(hub.url()));
    assert_true(rtt::wait_for(
        [&] {
          for (Client* f : flooders)
            if (!f->connected()) return false;
          return true;
        },
        5));
    first_tick = steady.last_force().tick;
    const auto t0 = rtt::Clock::now();
    std::vector<std::thread> threads;
    for (int k = 0; k < 3; ++k)
      threads.emplace_back([&, k] {
        const double p[3] = {0.05 + 1e-5 * k, 0.05, 0.08};
        for (int64_t i = 0; i < flood_each; ++i)
          flooders[size_t(k)]->pose(1000000 * (k + 1) + i, p);
      });
    for (std::thread& t : threads) t.join();
    for (Client* f : flooders) assert_true(f->flush(30));
    window_s = std::chrono::duration<double>(rtt::Clock::now() - t0).count();
    steady_sent = s.finish();
    assert_true(steady.flush(5));
    // The flood drains through the hub: wait until the server's count stops growing.
    int64_t last = -1, still = 0;
    rtt::wait_for(
        [&] {
          const int64_t r = steady.status().received;
          still = r == last ? still + 1 : 0;
          last = r;
          return still > 150;  // 0.3 s, three status periods, without a new pose
        },
        30);
    last_tick = steady.last_force().tick;
  }
  const nlohmann::json j = server.stop();
  const nlohmann::json h = hub.stop();
  std::printf("%.2f s of flood, ticks %lld..%lld\n%s\n%s\n", window_s, (long long)first_tick,
              (long long)last_tick, j.dump().c_str(), h.dump().c_str());
  assert_false(j.is_null());
  // Every pose reached the server, but those the hub dropped for it (counted) if it fell behind.
  const int64_t received = j["poses_received"].get<int64_t>();
  assert_int_equal(received + h["dropped"].get<int64_t>(), 3 * flood_each + steady_sent);
  assert_true(j["poses_superseded"].get<int64_t>() > flood_each);  // latest wins
  // Through the flood the server published a force every tick, and the steady client got each
  // one (however late its own thread read them); the loop kept its rate.
  int64_t expect = first_tick;
  for (const Force& f : steady.forces()) {
    if (f.tick < first_tick || f.tick > last_tick) continue;
    assert_int_equal(f.tick, expect);
    ++expect;
  }
  assert_int_equal(expect, last_tick + 1);
  assert_true(last_tick - first_tick > int64_t(0.8 * window_s * rtt::kRate));
  assert_true(rtt::kept_rate(j, 0.5));  // flooders, hub and server share the 2 cores
  assert_int_equal(j["refused"]["too_fast"].get<int>(), 0);
}

static void test_tcpq_malformed_and_vanishing_client(void**) {
  rtt::Hub& hub = rtt::keep<rtt::Hub>();
  assert_true(hub.start());
  rtt::ServerProc& server = rtt::keep<rtt::ServerProc>();
  assert_true(server.start(rtt::paper_scene(), hub.url()));
  Client& c = rtt::keep<Client>(hub.url());
  assert_true(rtt::wait_for([&] { return c.force_count() > 10 && c.status_count() > 0; }, 10));
  const char junk[] = "not an LCM message";
  c.publish_raw(sbs::rt::kChannelPose, junk, sizeof junk);
  c.publish_raw(sbs::rt::kChannelCommand, junk, 3);
  assert_true(rtt::wait_for(
      [&] {
        const rtt::Status s = c.status();
        return s.refusals.value("malformed_pose", 0) == 1 &&
               s.refusals.value("malformed_command", 0) == 1;
      },
      3));
  // A device bridge killed in the middle of its stream.
  rtt::Proc& press = rtt::keep<rtt::Proc>();
  assert_true(press.start({SB_PRESS_BIN, "--url", hub.url(), "--quiet", "--duration", "30",
                           "--rate", rtt::rate_arg()}));
  assert_true(rtt::wait_for(
      [&] { return c.last_force().state == SOFTBREAK_TOOL_FORCE_T_STATE_RUNNING; }, 5));
  rtt::sleep_s(0.3);
  press.signal(SIGKILL);
  press.wait_exit(5);
  const int64_t tick = c.last_force().tick;
  assert_true(rtt::wait_for(
      [&] {
        const Force f = c.last_force();
        return f.state == SOFTBREAK_TOOL_FORCE_T_STATE_WATCHDOG && f.magnitude() == 0 &&
               f.tick > tick + int64_t(0.06 * rtt::kRate);
      },
      3));
  assert_true(
      rtt::wait_for([&] { return c.status().watchdog0 && c.status().watchdog_trips == 1; }, 3));
  const nlohmann::json j = server.stop();
  assert_false(j.is_null());
  assert_int_equal(j["refused"]["malformed_pose"].get<int>(), 1);
  assert_int_equal(j["watchdog_trips"].get<int>(), 1);
  hub.stop();
}

// The example device bridge when the server dies mid-stream (SIGKILL: no final zero force):
// after 100 ms without a force it renders zero, once, and says so in its summary.
static void test_tcpq_press_zeroes_a_stale_force(void**) {
  rtt::Hub& hub = rtt::keep<rtt::Hub>();
  assert_true(hub.start());
  rtt::ServerProc& server = rtt::keep<rtt::ServerProc>();
  assert_true(server.start(rtt::paper_scene(), hub.url()));
  Client& watcher = rtt::keep<Client>(hub.url());
  assert_true(rtt::wait_for([&] { return watcher.force_count() > 10; }, 10));
  rtt::Proc& press = rtt::keep<rtt::Proc>();
  assert_true(press.start({SB_PRESS_BIN, "--url", hub.url(), "--quiet", "--duration", "1.5",
                           "--rate", rtt::rate_arg()}));
  rtt::sleep_s(0.8);  // pressing in: a force on the device
  server.proc.signal(SIGKILL);
  assert_int_equal(press.wait_exit(10), 0);
  const nlohmann::json j = press.last_json();
  std::printf("%s\n", j.dump().c_str());
  assert_true(j["forces_received"].get<int>() > 100);
  assert_true(j["peak_force"].get<double>() > 0.1);
  assert_int_equal(j["force_timeouts"].get<int>(), 1);
  assert_true(j["last_force"].get<double>() == 0);
  hub.stop();
}

static void test_tcpq_settings_refused(void**) {
  // A bad "server" section, and real-time mode without an URL: exit status 2, field named.
  rtt::Proc& bad = rtt::keep<rtt::Proc>();
  assert_true(bad.start({SB_SERVER_BIN, "--scene", rtt::paper_scene({{"max_force", -3}}),
                         "--lcm-url", "tcpq://127.0.0.1:1"}));
  assert_int_equal(bad.wait_exit(10), 2);
  rtt::Proc& no_url = rtt::keep<rtt::Proc>();
  unsetenv("LCM_DEFAULT_URL");
  assert_true(no_url.start({SB_SERVER_BIN, "--scene", rtt::paper_scene()}));
  assert_int_equal(no_url.wait_exit(10), 2);
  // An unknown clock, and a clock for the mode that has none.
  rtt::Proc& bad_clock = rtt::keep<rtt::Proc>();
  assert_true(bad_clock.start({SB_SERVER_BIN, "--scene", rtt::paper_scene(), "--lcm-url",
                               "tcpq://127.0.0.1:1", "--clock", "sideways"}));
  assert_int_equal(bad_clock.wait_exit(10), 2);
  rtt::Proc& det_clock = rtt::keep<rtt::Proc>();
  assert_true(det_clock.start({SB_SERVER_BIN, "--scene", rtt::paper_scene(), "--lcm-url",
                               "tcpq://127.0.0.1:1", "--deterministic", "--clock", "device"}));
  assert_int_equal(det_clock.wait_exit(10), 2);
  // A bad device preset names the field.
  rtt::Proc& bad_device = rtt::keep<rtt::Proc>();
  assert_true(bad_device.start({SB_SERVER_BIN, "--scene", rtt::paper_scene({{"device", "phantom"}}),
                                "--lcm-url", "tcpq://127.0.0.1:1"}));
  assert_int_equal(bad_device.wait_exit(10), 2);
  // A hub that is not there yet: the server waits for it instead of failing.
  rtt::ServerProc& early = rtt::keep<rtt::ServerProc>();
  assert_true(early.start(rtt::paper_scene(), "tcpq://127.0.0.1:1"));
  rtt::sleep_s(0.5);
  assert_true(early.proc.running());
  assert_false(early.stop().is_null());
}

int main(void) {
  const struct CMUnitTest tests[] = {
      RT_TEST(test_tcpq_press_and_sigterm),
      RT_TEST(test_tcpq_device_clock_press),
      RT_TEST(test_tcpq_press_client_example),
      RT_TEST(test_tcpq_hub_restart),
      RT_TEST(test_tcpq_flood_from_several_clients),
      RT_TEST(test_tcpq_malformed_and_vanishing_client),
      RT_TEST(test_tcpq_press_zeroes_a_stale_force),
      RT_TEST(test_tcpq_settings_refused),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
