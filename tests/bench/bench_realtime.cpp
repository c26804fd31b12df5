// bench_realtime: the real-time server under a 1 kHz device stream (not a test).
//
// For each transport it runs the paper sphere scene at --rate (1000 Hz) for --seconds (60) while
// a client in this process streams poses at the same rate, pressing the sphere into the block
// and lifting it in cycles (the block breaks further every press). It reports the loop's missed
// deadlines and tick jitter (from the server's summary) and the client's pose-to-force round
// trip (send of a pose to receipt of the first force stamped with its seq):
//   tcpq        softbreak-hub and softbreak-server as processes, the client over two tcpq
//               connections (one publishes, one subscribes), all on loopback
//   tcpq-nolock the same with the server's phase lock off (poses wait up to a whole tick)
//   tcpq-device the same with --clock device: each pose's arrival starts its step at once
//   tcpq-multirate the same with --clock multirate: the body steps every --body-divisor (4)
//               ticks on a thread of its own, the tick renders its local contact model
//   memq        the server inside this process over memq:// (no sockets: the floor)
// Priorities: the server tries SCHED_FIFO 80/79 (its default); with --priority the hub gets 70
// and the client threads 60, as a deployment on a dedicated machine would have them.
//
//   bench_realtime --seconds 60 --csv bench_realtime.csv [--runs tcpq,tcpq-device,memq]
//                  [--no-priority]
//
// Prints one table row per run and writes them as CSV (one line per run); --samples PREFIX also
// writes every round trip (PREFIX_<run>.csv).
//
//   bench_realtime --trace FILE
//
// instead writes what the hand feels through one press of the scripted device (the same path,
// tick by tick on virtual time, no threads, so the trace is the same on every machine): force
// magnitude, contacts and splits against time, with and without the force-rate limiter and the
// virtual coupling (preset omega); tests/bench/plot_force_trace.py draws it.
#include <lcm/lcm.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "lcmtypes/softbreak_tool_force_t.h"
#include "lcmtypes/softbreak_tool_pose_t.h"
#include "realtime/channels.hpp"
#include "realtime/clock.hpp"
#include "realtime/core.hpp"
#include "realtime/realtime.hpp"

namespace {

using sbs::rt::mono_ns;

struct Args {
  double seconds = 60, rate = 1000;
  std::string csv = "bench_realtime.csv", samples, trace,
              scene = SB_SOURCE_DIR "/server/scenes/paper-sphere.json";
  std::vector<std::string> runs = {"tcpq", "memq"};
  bool priority = true;
  int body_divisor = 4;  // tcpq-multirate
  bool body_catch_up = false;
};

void try_fifo(int prio) {
  sched_param sp;
  std::memset(&sp, 0, sizeof sp);
  sp.sched_priority = prio;
  pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
}

// Where the scripted device starts: 9 mm below the scene's first tool's first path point (the
// paper scene: 1 mm above its block's top for the 2 cm sphere), set from the scene in main.
double g_device_start[3] = {0.05, 0.05, 0.071};

// The scripted device: down 3.1 cm at 5 cm/s from just above the block, 0.5 s held, up, 0.5 s.
void device(double t, double p[3]) {
  const double speed = 0.05, depth = 0.031, hold = 0.5;
  const double down = depth / speed, cycle = 2 * down + 2 * hold;
  const double u = std::fmod(t, cycle);
  double travel = u < down              ? u * speed
                  : u < down + hold     ? depth
                  : u < 2 * down + hold ? depth - (u - down - hold) * speed
                                        : 0;
  p[0] = g_device_start[0], p[1] = g_device_start[1], p[2] = g_device_start[2] - travel;
}

// Round trips, recorded from the thread that receives forces (preallocated: no allocation).
struct Rtt {
  std::vector<int64_t> sent_ns;  // by seq
  std::vector<double> rtt_us;
  std::atomic<int64_t> answered{0};
  int64_t last_seq = -1;
  explicit Rtt(size_t n) : sent_ns(n, 0) { rtt_us.reserve(n); }
  void on_force(const lcm_recv_buf_t* rb) {
    const int64_t now = mono_ns();
    softbreak_tool_force_t m;
    if (softbreak_tool_force_t_decode(rb->data, 0, int(rb->data_size), &m) < 0) return;
    if (m.pose_seq < 0 || m.pose_seq == last_seq || size_t(m.pose_seq) >= sent_ns.size()) return;
    last_seq = m.pose_seq;
    rtt_us.push_back(double(now - sent_ns[size_t(m.pose_seq)]) * 1e-3);
    answered = int64_t(rtt_us.size());
  }
  static void handler(const lcm_recv_buf_t* rb, const char*, void* user) {
    static_cast<Rtt*>(user)->on_force(rb);
  }
};

// Streams poses on absolute deadlines; returns how many were sent.
int64_t stream(lcm_t* lc, Rtt& rtt, const Args& a, bool prio) {
  if (prio) try_fifo(60);
  const int64_t period = int64_t(1e9 / a.rate), n = int64_t(a.seconds * a.rate);
  const int64_t t0 = mono_ns() + 1000000;
  softbreak_tool_pose_t p;
  std::memset(&p, 0, sizeof p);
  p.orientation[0] = 1;
  std::vector<uint8_t> buf(size_t(softbreak_tool_pose_t_encoded_size(&p)));
  for (int64_t k = 0; k < n; ++k) {
    const timespec ts = sbs::rt::to_timespec(t0 + k * period);
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    device(double(k) / a.rate, p.position);
    p.seq = k;
    p.utime = sbs::rt::wall_us();
    softbreak_tool_pose_t_encode(buf.data(), 0, int(buf.size()), &p);
    rtt.sent_ns[size_t(k)] = mono_ns();
    lcm_publish(lc, sbs::rt::kChannelPose, buf.data(), unsigned(buf.size()));
  }
  return n;
}

std::string scene_file(const Args& a, bool phase_lock) {
  std::ifstream in(a.scene);
  std::stringstream text;
  text << in.rdbuf();
  nlohmann::json s = nlohmann::json::parse(text.str());
  s["server"] = {{"phase_lock", phase_lock}};
  char path[] = "/tmp/sb_bench_sceneXXXXXX";
  const int fd = mkstemp(path);
  const std::string t = s.dump();
  if (write(fd, t.data(), t.size()) != ssize_t(t.size())) std::perror("write");
  close(fd);
  return path;
}

// A child process with stdout to a pipe; returns the pid (the read end in *out_fd).
pid_t spawn(const std::vector<std::string>& argv, int* out_fd) {
  int p[2];
  if (pipe(p) != 0) return -1;
  const pid_t pid = fork();
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    dup2(p[1], 1);
    close(p[0]);
    close(p[1]);
    std::vector<char*> args;
    for (const std::string& s : argv) args.push_back(const_cast<char*>(s.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  close(p[1]);
  *out_fd = p[0];
  return pid;
}

std::string read_all(int fd) {
  std::string s;
  char b[4096];
  ssize_t n;
  while ((n = read(fd, b, sizeof b)) > 0) s.append(b, size_t(n));
  close(fd);
  return s;
}

std::string read_line(int fd) {
  std::string s;
  char c;
  while (read(fd, &c, 1) == 1 && c != '\n') s += c;
  return s;
}

nlohmann::json last_json(const std::string& out) {
  const size_t end = out.find_last_not_of('\n');
  size_t start = out.rfind('\n', end);
  start = start == std::string::npos ? 0 : start + 1;
  return nlohmann::json::parse(out.substr(start, end - start + 1), nullptr, false);
}

struct Result {
  std::string run;
  nlohmann::json server;
  int64_t sent = 0;
  std::vector<double> rtt;
};

bool run_tcpq(const Args& a, bool phase_lock, const char* clock, Result& r) {
  int hub_out = -1, srv_out = -1;
  std::vector<std::string> hub_argv = {SB_HUB_BIN, "--port", "0", "--quiet"};
  if (a.priority) hub_argv.insert(hub_argv.end(), {"--priority", "70"});
  const pid_t hub = spawn(hub_argv, &hub_out);
  const std::string line = read_line(hub_out);
  const size_t colon = line.rfind(':');
  if (colon == std::string::npos) return false;
  const std::string url = "tcpq://127.0.0.1:" + line.substr(colon + 1);
  const std::string scene = scene_file(a, phase_lock);
  std::vector<std::string> srv_argv = {SB_SERVER_BIN, "--scene", scene, "--lcm-url", url};
  srv_argv.insert(srv_argv.end(), {"--rate", std::to_string(a.rate), "--clock", clock});
  srv_argv.insert(srv_argv.end(), {"--body-divisor", std::to_string(a.body_divisor)});
  if (a.body_catch_up) srv_argv.push_back("--body-catch-up");
  const pid_t srv = spawn(srv_argv, &srv_out);
  usleep(500000);
  lcm_t* pub = lcm_create(url.c_str());
  lcm_t* sub = lcm_create(url.c_str());
  if (!pub || !sub || lcm_get_fileno(pub) < 0 || lcm_get_fileno(sub) < 0) return false;
  const int one = 1;
  setsockopt(lcm_get_fileno(pub), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  setsockopt(lcm_get_fileno(sub), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  Rtt rtt(size_t(a.seconds * a.rate) + 16);
  lcm_subscribe(sub, sbs::rt::kChannelForce, &Rtt::handler, &rtt);
  std::atomic<bool> done{false};
  std::thread receiver([&] {
    if (a.priority) try_fifo(60);
    while (!done) {
      const int fd = lcm_get_fileno(sub);
      if (fd < 0) break;
      pollfd p = {fd, POLLIN, 0};
      if (poll(&p, 1, 20) > 0) lcm_handle(sub);
    }
  });
  usleep(200000);
  r.sent = stream(pub, rtt, a, a.priority);
  usleep(300000);
  done = true;
  receiver.join();
  lcm_destroy(pub);
  lcm_destroy(sub);
  kill(srv, SIGTERM);
  r.server = last_json(read_all(srv_out));
  waitpid(srv, nullptr, 0);
  kill(hub, SIGTERM);
  read_all(hub_out);
  waitpid(hub, nullptr, 0);
  unlink(scene.c_str());
  r.rtt = rtt.rtt_us;
  return !r.server.is_null();
}

bool run_memq(const Args& a, Result& r) {
  lcm_t* lc = lcm_create("memq://");
  Rtt rtt(size_t(a.seconds * a.rate) + 16);
  lcm_subscribe(lc, sbs::rt::kChannelForce, &Rtt::handler,
                &rtt);  // runs on the server's I/O thread
  sbs::Scene scene;
  std::string error;
  if (!sbs::load_scene(a.scene, scene, error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return false;
  }
  sbs::rt::Config cfg;
  cfg.rate_hz = a.rate;
  {
    sbs::rt::Server server;
    if (!server.init(scene, cfg, "memq://", lc, error) || !server.start(error)) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return false;
    }
    usleep(200000);
    r.sent = stream(lc, rtt, a, a.priority);
    usleep(300000);
    server.request_stop();
    server.join();
    r.server = nlohmann::json::parse(server.summary_json());
  }
  lcm_destroy(lc);
  r.rtt = rtt.rtt_us;
  return true;
}

// One press and lift of device() through the server's core at 1 kHz, per configuration.
bool write_trace(const Args& a) {
  sbs::Scene scene;
  std::string error;
  if (!sbs::load_scene(a.scene, scene, error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return false;
  }
  FILE* f = std::fopen(a.trace.c_str(), "w");
  if (!f) return false;
  std::fprintf(f, "config,t_s,force_n,contacts,splits,limited,passivity_energy_j\n");
  struct Variant {
    const char* name;
    bool limiter, coupling;
  };
  const Variant variants[] = {{"raw", false, false},
                              {"limiter", true, false},
                              {"coupling", false, true},
                              {"limiter+coupling", true, true}};
  for (const Variant& v : variants) {
    sbs::rt::Config cfg;
    cfg.max_force = 1e6;  // the clamp would hide the shape
    if (v.coupling) {
      sbs::rt::apply_device_preset("omega", cfg);
      cfg.max_force = 1e6;
    }
    if (!v.limiter) cfg.max_force_rate = 0;
    cfg.watchdog = 10;
    sbs::rt::Core core;
    if (!core.init(scene, cfg, 0, error)) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return false;
    }
    const int64_t ms = 1000000, n = 2240;  // one cycle of device(): 0.62 + 0.5 + 0.62 + 0.5 s
    sbs::rt::Pose p;
    for (int64_t k = 0; k < n; ++k) {
      device(double(k) * 1e-3, p.position);
      p.seq = k;
      core.offer_pose(p, k * ms);
      core.tick(k * ms);
      const sbs::rt::ToolOut& o = core.out(0);
      const double m =
          std::sqrt(o.force[0] * o.force[0] + o.force[1] * o.force[1] + o.force[2] * o.force[2]);
      std::fprintf(f, "%s,%.3f,%.5f,%d,%lld,%d,%.6g\n", v.name, double(k) * 1e-3, m, o.contacts,
                   (long long)core.counters().splits_total, int(o.limited),
                   core.passivity_energy(0));
    }
  }
  std::fclose(f);
  std::printf("wrote %s\n", a.trace.c_str());
  return true;
}

double quantile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = size_t(std::max(0.0, std::ceil(p * double(v.size())) - 1));
  return v[std::min(i, v.size() - 1)];
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string o = argv[i];
    const bool v = i + 1 < argc;
    if (o == "--seconds" && v)
      a.seconds = std::atof(argv[++i]);
    else if (o == "--rate" && v)
      a.rate = std::atof(argv[++i]);
    else if (o == "--csv" && v)
      a.csv = argv[++i];
    else if (o == "--samples" && v)
      a.samples = argv[++i];
    else if (o == "--trace" && v)
      a.trace = argv[++i];
    else if (o == "--scene" && v)
      a.scene = argv[++i];
    else if (o == "--body-catch-up")
      a.body_catch_up = true;
    else if (o == "--body-divisor" && v)
      a.body_divisor = std::atoi(argv[++i]);
    else if (o == "--no-priority")
      a.priority = false;
    else if (o == "--runs" && v) {
      a.runs.clear();
      std::stringstream s(argv[++i]);
      for (std::string t; std::getline(s, t, ',');) a.runs.push_back(t);
    } else {
      std::fprintf(
          stderr,
          "usage: bench_realtime [--seconds S] [--rate HZ] [--csv FILE] [--samples PREFIX]\n"
          "         [--runs tcpq,tcpq-nolock,tcpq-device,tcpq-multirate,memq] [--scene FILE]\n"
          "         [--body-divisor N] [--body-catch-up] [--no-priority]\n"
          "       bench_realtime --trace FILE [--scene FILE]\n");
      return 2;
    }
  }
  if (!(a.seconds > 0 && a.seconds <= 3600 && a.rate >= 1 && a.rate <= 10000)) {
    std::fprintf(stderr, "bench_realtime: --seconds must be in (0, 3600] and --rate in 1..10000\n");
    return 2;
  }
  {
    std::ifstream in(a.scene);
    std::stringstream text;
    text << in.rdbuf();
    const nlohmann::json s = nlohmann::json::parse(text.str(), nullptr, false);
    if (s.is_object() && s.contains("tools") && s["tools"].is_array() && !s["tools"].empty() &&
        s["tools"][0].contains("path") && !s["tools"][0]["path"].empty()) {
      const nlohmann::json& q = s["tools"][0]["path"][0]["position"];
      for (int d = 0; d < 3; ++d) g_device_start[d] = q[size_t(d)].get<double>();
      g_device_start[2] -= 0.009;
    }
  }
  if (!a.trace.empty()) return write_trace(a) ? 0 : 1;
  if (a.priority) mlockall(MCL_CURRENT | MCL_FUTURE);
  std::vector<Result> results;
  for (const std::string& run : a.runs) {
    Result r;
    r.run = run;
    std::fprintf(stderr, "bench_realtime: %s, %g s at %g Hz...\n", run.c_str(), a.seconds, a.rate);
    const bool ok = run == "memq"             ? run_memq(a, r)
                    : run == "tcpq"           ? run_tcpq(a, true, "fixed", r)
                    : run == "tcpq-nolock"    ? run_tcpq(a, false, "fixed", r)
                    : run == "tcpq-device"    ? run_tcpq(a, true, "device", r)
                    : run == "tcpq-multirate" ? run_tcpq(a, true, "multirate", r)
                                              : false;
    if (!ok) {
      std::fprintf(stderr, "bench_realtime: run %s failed\n", run.c_str());
      return 1;
    }
    results.push_back(r);
    if (!a.samples.empty()) {
      FILE* f = std::fopen((a.samples + "_" + run + ".csv").c_str(), "w");
      if (f) {
        std::fprintf(f, "rtt_us\n");
        for (double x : r.rtt) std::fprintf(f, "%.1f\n", x);
        std::fclose(f);
      }
    }
  }
  FILE* csv = std::fopen(a.csv.c_str(), "w");
  const char* header =
      "run,seconds,rate_hz,ticks,missed_deadlines,missed_pct,jitter_p50_us,jitter_p99_us,jitter_"
      "max_us,"
      "tick_p50_us,tick_p99_us,tick_max_us,rtt_p50_us,rtt_p99_us,rtt_max_us,server_pose_to_publish_"
      "p99_us,"
      "poses_sent,answered,splits,realtime_priority,body_divisor,body_steps,body_missed,"
      "body_step_p50_us,body_step_p99_us,body_step_max_us\n";
  if (csv) std::fputs(header, csv);
  std::printf("%-12s %8s %7s %9s %22s %22s %24s %7s\n", "run", "ticks", "missed", "missed%",
              "jitter p50/p99/max us", "tick p50/p99/max us", "round trip p50/p99/max us",
              "splits");
  for (const Result& r : results) {
    const nlohmann::json& s = r.server;
    std::fprintf(stderr, "%s server: %s\n", r.run.c_str(), s.dump().c_str());
    const double ticks = s["ticks"].get<double>(), missed = s["missed_deadlines"].get<double>();
    const double p50 = quantile(r.rtt, 0.5), p99 = quantile(r.rtt, 0.99), mx = quantile(r.rtt, 1.0);
    std::printf(
        "%-12s %8.0f %7.0f %8.3f%% %6.0f /%6.0f /%7.0f %6.0f /%6.0f /%7.0f %7.0f /%7.0f /%8.0f "
        "%7lld\n",
        r.run.c_str(), ticks, missed, 100 * missed / ticks, s["jitter_us"]["p50"].get<double>(),
        s["jitter_us"]["p99"].get<double>(), s["jitter_us"]["max"].get<double>(),
        s["tick_us"]["p50"].get<double>(), s["tick_us"]["p99"].get<double>(),
        s["tick_us"]["max"].get<double>(), p50, p99, mx, (long long)s["splits"].get<int64_t>());
    if (csv)
      std::fprintf(csv,
                   "%s,%g,%g,%.0f,%.0f,%.4f,%.1f,%.1f,%.1f,%.1f,%.1f,%.1f,%.1f,%.1f,%.1f,%.1f,%lld,"
                   "%zu,%lld,%s,%lld,%lld,%lld,%.1f,%.1f,%.1f\n",
                   r.run.c_str(), a.seconds, a.rate, ticks, missed, 100 * missed / ticks,
                   s["jitter_us"]["p50"].get<double>(), s["jitter_us"]["p99"].get<double>(),
                   s["jitter_us"]["max"].get<double>(), s["tick_us"]["p50"].get<double>(),
                   s["tick_us"]["p99"].get<double>(), s["tick_us"]["max"].get<double>(), p50, p99,
                   mx, s["pose_to_publish_us"]["p99"].get<double>(), (long long)r.sent,
                   r.rtt.size(), (long long)s["splits"].get<int64_t>(),
                   s["realtime_priority"].get<bool>() ? "true" : "false",
                   (long long)s.value("body_divisor", int64_t(0)),
                   (long long)s.value("body_steps", int64_t(0)),
                   (long long)s.value("body_missed", int64_t(0)),
                   s.contains("body_step_us") ? s["body_step_us"]["p50"].get<double>() : 0.0,
                   s.contains("body_step_us") ? s["body_step_us"]["p99"].get<double>() : 0.0,
                   s.contains("body_step_us") ? s["body_step_us"]["max"].get<double>() : 0.0);
    if (s.value("body_divisor", int64_t(0)) > 0)
      std::printf(
          "%-12s body: every %lld ticks, %lld steps, %lld missed, step p50/p99/max %.0f / "
          "%.0f / %.0f us\n",
          r.run.c_str(), (long long)s["body_divisor"].get<int64_t>(),
          (long long)s["body_steps"].get<int64_t>(), (long long)s["body_missed"].get<int64_t>(),
          s["body_step_us"]["p50"].get<double>(), s["body_step_us"]["p99"].get<double>(),
          s["body_step_us"]["max"].get<double>());
  }
  if (csv) std::fclose(csv);
  std::printf("wrote %s; reproduce with: bench_realtime --seconds %g --rate %g --runs ",
              a.csv.c_str(), a.seconds, a.rate);
  for (size_t i = 0; i < a.runs.size(); ++i) std::printf("%s%s", i ? "," : "", a.runs[i].c_str());
  std::printf("%s --csv %s\n", a.priority ? "" : " --no-priority", a.csv.c_str());
  return 0;
}
