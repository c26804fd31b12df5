// Helpers for the real-time server tests: child processes (hub, server, LCM tools) started and
// stopped by PID with bounded waits, an LCM test client that collects what the server publishes,
// and scene files. Every wait here has a deadline, so a broken server fails a test, never hangs.
#pragma once
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "lcmtypes/softbreak_command_t.h"
#include "lcmtypes/softbreak_fracture_event_t.h"
#include "lcmtypes/softbreak_mesh_topology_t.h"
#include "lcmtypes/softbreak_node_positions_t.h"
#include "lcmtypes/softbreak_server_status_t.h"
#include "lcmtypes/softbreak_tool_force_t.h"
#include "lcmtypes/softbreak_tool_pose_t.h"
#include "realtime/channels.hpp"
#include "realtime/clock.hpp"
#include "realtime/lcm_link.hpp"
#include "support.hpp"

namespace rtt {

using Clock = std::chrono::steady_clock;

// The loop rate the real-time tests run the server at: 1 kHz, except under the sanitizers,
// whose instrumented step (about half a millisecond on the paper scene) leaves no margin at
// 1 kHz on a shared 2-core machine. The assertions are written in ticks and in fractions of
// what was sent, so they mean the same at either rate; the rate itself is measured by the
// benchmarks, on release builds.
#ifndef SB_TEST_RATE
#define SB_TEST_RATE 1000
#endif
constexpr double kRate = SB_TEST_RATE;
inline std::string rate_arg() {
  return std::to_string(int(kRate));
}

// CMocka leaves a failed test by longjmp, so the destructors of the test's locals never run: a
// server, client or child-process reader thread would go on writing into a stack frame that is
// gone, and turn one failed assertion into a crash of the tests after it. Tests therefore make
// everything that owns a thread with keep(), and register with RT_TEST, whose teardown deletes
// those objects (newest first) whether the test passed or failed.
inline std::vector<std::function<void()>>& kept_objects() {
  static std::vector<std::function<void()>> v;
  return v;
}
template <class T, class... Args>
T& keep(Args&&... args) {
  T* p = new T(std::forward<Args>(args)...);
  kept_objects().push_back([p] { delete p; });
  return *p;
}
inline int release_kept(void**) {
  std::vector<std::function<void()>>& v = kept_objects();
  while (!v.empty()) {
    const std::function<void()> destroy = std::move(v.back());
    v.pop_back();
    destroy();
  }
  return 0;
}
#define RT_TEST(f) cmocka_unit_test_teardown(f, rtt::release_kept)

inline void sleep_s(double s) {
  std::this_thread::sleep_for(std::chrono::duration<double>(s));
}

// Polls pred every few ms until it holds or seconds pass; returns whether it held.
inline bool wait_for(const std::function<bool()>& pred, double seconds) {
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    if (pred()) return true;
    sleep_s(0.002);
  }
  return pred();
}

// ------------------------------------------------------------------------------ processes

// A child process whose stdout is collected by a reader thread (stderr goes to the test's).
class Proc {
 public:
  Proc() = default;
  Proc(const Proc&) = delete;
  Proc& operator=(const Proc&) = delete;
  ~Proc() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      wait_exit(5);
    }
    if (reader_.joinable()) reader_.join();
  }

  bool start(const std::vector<std::string>& argv) {
    int pipefd[2];
    if (pipe(pipefd) != 0) return false;
    pid_ = fork();
    if (pid_ < 0) return false;
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);  // a failed assertion skips destructors: no orphans
      dup2(pipefd[1], 1);
      close(pipefd[0]);
      close(pipefd[1]);
      std::vector<char*> args;
      for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      execv(args[0], args.data());
      std::fprintf(stderr, "cannot run %s: %s\n", args[0], std::strerror(errno));
      _exit(127);
    }
    close(pipefd[1]);
    const int fd = pipefd[0];
    reader_ = std::thread([this, fd] {
      char buf[4096];
      ssize_t n;
      while ((n = read(fd, buf, sizeof buf)) > 0) {
        std::lock_guard<std::mutex> lock(mu_);
        out_.append(buf, size_t(n));
      }
      close(fd);
    });
    return true;
  }
  pid_t pid() const { return pid_; }
  bool running() {
    if (pid_ <= 0) return false;
    int st;
    const pid_t r = waitpid(pid_, &st, WNOHANG);
    if (r == pid_) {
      status_ = st;
      pid_ = -1;
      return false;
    }
    return true;
  }
  void signal(int sig) {
    if (pid_ > 0) kill(pid_, sig);
  }
  // Waits up to seconds for the child to end; returns its exit status, or -1 (still running or
  // killed by a signal: see term_signal()).
  int wait_exit(double seconds) {
    wait_for([&] { return !running(); }, seconds);
    if (pid_ > 0) return -1;
    return WIFEXITED(status_) ? WEXITSTATUS(status_) : -1;
  }
  int term_signal() const { return WIFSIGNALED(status_) ? WTERMSIG(status_) : 0; }
  std::string out() {
    std::lock_guard<std::mutex> lock(mu_);
    return out_;
  }
  void join_output() {
    if (reader_.joinable()) reader_.join();
  }
  // The last line of stdout parsed as JSON (the summaries); null if it is not JSON.
  nlohmann::json last_json() {
    join_output();
    const std::string o = out();
    size_t end = o.find_last_not_of('\n');
    if (end == std::string::npos) return nullptr;
    size_t start = o.rfind('\n', end);
    start = start == std::string::npos ? 0 : start + 1;
    return nlohmann::json::parse(o.substr(start, end - start + 1), nullptr, false);
  }

 private:
  pid_t pid_ = -1;
  int status_ = 0;
  std::thread reader_;
  std::mutex mu_;
  std::string out_;
};

// softbreak-hub on a free loopback port (--port 0), or on a given one (a restart).
struct Hub {
  Proc proc;
  int port = 0;
  bool start(int want_port = 0, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> argv = {SB_HUB_BIN, "--port", std::to_string(want_port), "--quiet"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    if (!proc.start(argv)) return false;
    if (!wait_for(
            [&] {
              return proc.out().find("listening on") != std::string::npos &&
                     proc.out().find('\n') != std::string::npos;
            },
            5))
      return false;
    const std::string o = proc.out();
    const size_t colon = o.find(':', o.find("listening on"));
    port = std::atoi(o.c_str() + colon + 1);
    return port > 0;
  }
  std::string url() const { return "tcpq://127.0.0.1:" + std::to_string(port); }
  nlohmann::json stop() {
    proc.signal(SIGTERM);
    proc.wait_exit(5);
    return proc.last_json();
  }
};

// ------------------------------------------------------------------------------ scenes

inline std::string read_file(const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return "";
  std::string s;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  std::fclose(f);
  return s;
}

// The paper's sphere scene with a "server" section; written to a temporary file.
inline std::string paper_scene(const nlohmann::json& server = nlohmann::json::object(),
                               const std::string& base = "paper-sphere.json") {
  nlohmann::json s =
      nlohmann::json::parse(read_file(std::string(SB_SOURCE_DIR) + "/server/scenes/" + base));
  s["server"] = server;
  char path[] = "/tmp/sb_rt_sceneXXXXXX";
  const int fd = mkstemp(path);
  const std::string text = s.dump();
  if (write(fd, text.data(), text.size()) != ssize_t(text.size()))
    fail_msg("cannot write %s", path);
  close(fd);
  return path;
}

// ------------------------------------------------------------------------------ LCM client

struct Force {
  int64_t tick, pose_seq, pose_utime, recv_ns, refused_seq;
  int32_t tool, contacts, pose_source, refused_source;
  int8_t refusal;
  double force[3], torque[3];
  bool clamped, limited;
  int8_t state;
  double magnitude() const {
    return std::sqrt(force[0] * force[0] + force[1] * force[1] + force[2] * force[2]);
  }
};

struct Status {
  int64_t tick = 0, missed = 0, received = 0, applied = 0, superseded = 0, commands = 0;
  int64_t splits = 0, watchdog_trips = 0, reconnects = 0;
  double measured_rate = 0;
  int8_t mode = 0, state = 0;
  bool connected = false, watchdog0 = false;
  double passivity_energy0 = 0;
  int64_t passivity_corrections = 0;
  nlohmann::json refusals = nlohmann::json::object();
  int32_t fragments = 0, nodes = 0;
};

// Collects the server's messages. With tcpq it owns a thread and an LcmLink (so it survives a
// hub restart); with memq it shares the server's lcm_t, whose handlers run on the server's I/O
// thread (memq delivers only within one lcm_t), and publishes from the caller's thread.
class Client {
 public:
  explicit Client(const std::string& url, lcm_t* shared = nullptr) : shared_(shared) {
    if (shared_) {
      lcm_subscribe(shared_, sbs::rt::kChannelForce, &Client::on_force, this);
      lcm_subscribe(shared_, sbs::rt::kChannelStatus, &Client::on_status, this);
      lcm_subscribe(shared_, sbs::rt::kChannelTopology, &Client::on_topology, this);
      lcm_subscribe(shared_, sbs::rt::kChannelPositions, &Client::on_positions, this);
      lcm_subscribe(shared_, sbs::rt::kChannelFracture, &Client::on_fracture, this);
      return;
    }
    link_.reset(new sbs::rt::LcmLink(url, nullptr, 0.02, 0.2));
    link_->subscribe(sbs::rt::kChannelForce, &Client::on_force, this);
    link_->subscribe(sbs::rt::kChannelStatus, &Client::on_status, this);
    link_->subscribe(sbs::rt::kChannelTopology, &Client::on_topology, this);
    link_->subscribe(sbs::rt::kChannelPositions, &Client::on_positions, this);
    link_->subscribe(sbs::rt::kChannelFracture, &Client::on_fracture, this);
    wake_ = eventfd(0, EFD_NONBLOCK);
    thread_ = std::thread([this] { run(); });
  }
  ~Client() {
    stop_ = true;
    if (wake_ >= 0) {
      const uint64_t one = 1;
      if (write(wake_, &one, 8) < 0) std::perror("eventfd");
    }
    if (thread_.joinable()) thread_.join();
    if (wake_ >= 0) close(wake_);
    // memq: the handlers point here, so the server (whose I/O thread runs them) must be
    // destroyed first: declare the Client before the Server.
  }

  // Raw bytes on a channel (malformed messages, foreign types).
  void publish_raw(const char* channel, const void* data, size_t size) {
    if (shared_) {
      lcm_publish(shared_, channel, data, unsigned(size));
      return;
    }
    {
      std::lock_guard<std::mutex> lock(out_mu_);
      outbox_.push_back({channel, std::string(static_cast<const char*>(data), size)});
      ++queued_;
    }
    const uint64_t one = 1;
    if (write(wake_, &one, 8) < 0) std::perror("eventfd");
  }
  void pose(int64_t seq, const double pos[3], const double q[4] = nullptr, int32_t tool = 0,
            int32_t source = 0) {
    softbreak_tool_pose_t p;
    p.utime = sbs::rt::wall_us();
    p.source = source;
    p.seq = seq;
    p.tool = tool;
    for (int i = 0; i < 3; ++i) p.position[i] = pos[i];
    const double id[4] = {1, 0, 0, 0};
    for (int i = 0; i < 4; ++i) p.orientation[i] = q ? q[i] : id[i];
    std::vector<uint8_t> buf(size_t(softbreak_tool_pose_t_encoded_size(&p)));
    softbreak_tool_pose_t_encode(buf.data(), 0, int(buf.size()), &p);
    publish_raw(sbs::rt::kChannelPose, buf.data(), buf.size());
  }
  void command(int8_t c) {
    softbreak_command_t m;
    m.utime = sbs::rt::wall_us();
    m.command = c;
    std::vector<uint8_t> buf(size_t(softbreak_command_t_encoded_size(&m)));
    softbreak_command_t_encode(buf.data(), 0, int(buf.size()), &m);
    publish_raw(sbs::rt::kChannelCommand, buf.data(), buf.size());
  }

  std::vector<Force> forces() {
    std::lock_guard<std::mutex> lock(mu_);
    return forces_;
  }
  size_t force_count() {
    std::lock_guard<std::mutex> lock(mu_);
    return forces_.size();
  }
  Force last_force() {
    std::lock_guard<std::mutex> lock(mu_);
    return forces_.empty() ? Force() : forces_.back();
  }
  void clear_forces() {
    std::lock_guard<std::mutex> lock(mu_);
    forces_.clear();
  }
  Status status() {
    std::lock_guard<std::mutex> lock(mu_);
    return status_;
  }
  int64_t status_count() {
    std::lock_guard<std::mutex> lock(mu_);
    return status_count_;
  }
  int64_t topologies() {
    std::lock_guard<std::mutex> lock(mu_);
    return topologies_;
  }
  int64_t positions() {
    std::lock_guard<std::mutex> lock(mu_);
    return positions_;
  }
  int64_t fracture_splits() {
    std::lock_guard<std::mutex> lock(mu_);
    return fracture_splits_;
  }
  int32_t last_topology_triangles() {
    std::lock_guard<std::mutex> lock(mu_);
    return last_triangles_;
  }
  int32_t last_topology_cracks() {
    std::lock_guard<std::mutex> lock(mu_);
    return last_cracks_;
  }
  bool connected() { return shared_ || link_up_.load(); }
  // Waits until everything published so far has been handed to LCM; false on timeout.
  bool flush(double seconds) {
    if (shared_) return true;
    return wait_for(
        [&] {
          std::lock_guard<std::mutex> lock(out_mu_);
          return handed_.load() == queued_;
        },
        seconds);
  }

 private:
  void run() {
    while (!stop_) {
      link_->ensure(sbs::rt::mono_ns());
      link_up_ = link_->up();
      std::vector<std::pair<std::string, std::string>> out;
      {
        std::lock_guard<std::mutex> lock(out_mu_);
        out.swap(outbox_);
      }
      for (const auto& m : out)
        link_->publish(m.first.c_str(), m.second.data(), unsigned(m.second.size()));
      handed_ += int64_t(out.size());
      pollfd fds[2] = {{wake_, POLLIN, 0}, {link_->fd(), POLLIN, 0}};
      poll(fds, 2, link_->up() ? 20 : 5);
      if (fds[0].revents & POLLIN) {
        uint64_t n;
        if (read(wake_, &n, 8) < 0) continue;
      }
      if (fds[1].fd >= 0 && fds[1].revents) link_->handle(64);
    }
  }
  static void on_force(const lcm_recv_buf_t* rb, const char*, void* user) {
    softbreak_tool_force_t m;
    if (softbreak_tool_force_t_decode(rb->data, 0, int(rb->data_size), &m) < 0) return;
    Force f;
    f.tick = m.tick;
    f.pose_seq = m.pose_seq;
    f.pose_utime = m.pose_utime;
    f.pose_source = m.pose_source;
    f.refusal = m.refusal;
    f.refused_source = m.refused_source;
    f.refused_seq = m.refused_seq;
    f.recv_ns = sbs::rt::mono_ns();
    f.tool = m.tool;
    f.contacts = m.contacts;
    std::memcpy(f.force, m.force, sizeof f.force);
    std::memcpy(f.torque, m.torque, sizeof f.torque);
    f.clamped = m.clamped;
    f.limited = m.limited;
    f.state = m.state;
    Client* c = static_cast<Client*>(user);
    std::lock_guard<std::mutex> lock(c->mu_);
    c->forces_.push_back(f);
  }
  static void on_status(const lcm_recv_buf_t* rb, const char*, void* user) {
    softbreak_server_status_t m;
    if (softbreak_server_status_t_decode(rb->data, 0, int(rb->data_size), &m) < 0) return;
    Status s;
    s.tick = m.tick;
    s.missed = m.missed_deadlines;
    s.received = m.poses_received;
    s.applied = m.poses_applied;
    s.superseded = m.poses_superseded;
    s.commands = m.commands_received;
    s.splits = m.splits_total;
    s.watchdog_trips = m.watchdog_trips;
    s.reconnects = m.reconnects;
    s.measured_rate = m.measured_rate_hz;
    s.mode = m.mode;
    s.state = m.state;
    s.connected = m.connected;
    s.watchdog0 = m.num_tools > 0 && m.watchdog[0];
    s.passivity_energy0 = m.num_tools > 0 ? m.passivity_energy[0] : 0;
    s.passivity_corrections = m.passivity_corrections;
    for (int i = 0; i < m.num_refusals; ++i) s.refusals[m.refusal_reason[i]] = m.refusals[i];
    s.fragments = m.fragments;
    s.nodes = m.num_nodes;
    softbreak_server_status_t_decode_cleanup(&m);
    Client* c = static_cast<Client*>(user);
    std::lock_guard<std::mutex> lock(c->mu_);
    c->status_ = s;
    ++c->status_count_;
  }
  static void on_topology(const lcm_recv_buf_t* rb, const char*, void* user) {
    softbreak_mesh_topology_t m;
    if (softbreak_mesh_topology_t_decode(rb->data, 0, int(rb->data_size), &m) < 0) return;
    int32_t cracks = 0;
    for (int32_t i = 0; i < m.num_triangles; ++i) cracks += m.crack[i];
    Client* c = static_cast<Client*>(user);
    {
      std::lock_guard<std::mutex> lock(c->mu_);
      ++c->topologies_;
      c->last_triangles_ = m.num_triangles;
      c->last_cracks_ = cracks;
    }
    softbreak_mesh_topology_t_decode_cleanup(&m);
  }
  static void on_positions(const lcm_recv_buf_t* rb, const char*, void* user) {
    softbreak_node_positions_t m;
    if (softbreak_node_positions_t_decode(rb->data, 0, int(rb->data_size), &m) < 0) return;
    softbreak_node_positions_t_decode_cleanup(&m);
    Client* c = static_cast<Client*>(user);
    std::lock_guard<std::mutex> lock(c->mu_);
    ++c->positions_;
  }
  static void on_fracture(const lcm_recv_buf_t* rb, const char*, void* user) {
    softbreak_fracture_event_t m;
    if (softbreak_fracture_event_t_decode(rb->data, 0, int(rb->data_size), &m) < 0) return;
    Client* c = static_cast<Client*>(user);
    std::lock_guard<std::mutex> lock(c->mu_);
    c->fracture_splits_ += m.splits;
  }

  lcm_t* shared_ = nullptr;
  std::unique_ptr<sbs::rt::LcmLink> link_;
  std::thread thread_;
  std::atomic<bool> stop_{false}, link_up_{false};
  int wake_ = -1;
  std::mutex out_mu_;
  std::vector<std::pair<std::string, std::string>> outbox_;
  int64_t queued_ = 0;  // under out_mu_
  std::atomic<int64_t> handed_{0};
  std::mutex mu_;
  std::vector<Force> forces_;
  Status status_;
  int64_t status_count_ = 0, topologies_ = 0, positions_ = 0, fracture_splits_ = 0;
  int32_t last_triangles_ = 0, last_cracks_ = 0;
};

// A straight press into the paper block: the position of the sphere's centre after t seconds.
inline void press_position(double t, double speed, double depth, double out[3]) {
  out[0] = 0.05;
  out[1] = 0.05;
  out[2] = 0.071 - std::min(depth, speed * t);
}

// Streams the press at rate Hz on absolute deadlines from this thread; returns poses sent.
inline int64_t stream_press(Client& c, double seconds, double speed, double depth,
                            int64_t first_seq = 0, double rate = kRate) {
  const auto t0 = rtt::Clock::now();
  int64_t n = 0;
  for (;; ++n) {
    const auto at = t0 + std::chrono::duration<double>(double(n) / rate);
    if (double(n) / rate >= seconds) break;
    std::this_thread::sleep_until(at);
    double p[3];
    rtt::press_position(double(n) / rate, speed, depth, p);
    c.pose(first_seq + n, p);
  }
  return n;
}

// Whether a run's loop kept its rate (the server's JSON summary). A loop blocked by I/O misses
// every deadline while it is blocked; the bound leaves room for a shared machine's noise, since
// tests assert behaviour, not timings (bench_realtime measures the deadlines themselves).
inline bool kept_rate(const nlohmann::json& summary, double most_missed = 0.2) {
  return summary["missed_deadlines"].get<double>() < most_missed * summary["ticks"].get<double>();
}

inline double peak_and_min_after(const std::vector<Force>& f, double* min_after, size_t* at_peak) {
  double peak = 0, lo = 0;
  for (size_t i = 0; i < f.size(); ++i) {
    const double m = f[i].magnitude();
    if (m > peak) peak = lo = m, *at_peak = i;
    lo = std::min(lo, m);
  }
  *min_after = lo;
  return peak;
}

// Whether the force grows as a press goes in: the mean magnitude of the forces around 1/8 of the
// way to the peak below the mean around 1/4, each over a window of a fortieth of the way on
// either side (31 forces at 1 kHz, 7 at the sanitizers' 250 Hz). Means rather than two single
// forces, because one force can be from a tick that missed its pose on shared cores (a
// single-force check failed about once in ten runs).
inline bool force_grows(const std::vector<Force>& f, size_t at_peak) {
  const size_t half = std::max<size_t>(1, at_peak / 40);
  if (at_peak / 8 < half || f.size() <= at_peak) return false;
  auto mean_around = [&](size_t at) {
    double sum = 0;
    for (size_t i = at - half; i <= at + half; ++i) sum += f[i].magnitude();
    return sum / double(2 * half + 1);
  };
  const double m8 = mean_around(at_peak / 8), m4 = mean_around(at_peak / 4);
  std::printf("force %.3f N around 1/8 of the way to the peak, %.3f N around 1/4\n", m8, m4);
  return m8 < m4;
}

// softbreak-server as a process on a scene file and an LCM URL.
struct ServerProc {
  Proc proc;
  bool start(const std::string& scene, const std::string& url,
             const std::vector<std::string>& extra = {}) {
    std::vector<std::string> argv = {SB_SERVER_BIN, "--scene", scene,     "--lcm-url",
                                     url,           "--rate",  rate_arg()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return proc.start(argv);
  }
  // SIGTERM, then the summary line (null if the server did not end cleanly within 10 s).
  nlohmann::json stop() {
    proc.signal(SIGTERM);
    const int status = proc.wait_exit(10);
    if (status != 0) return nullptr;
    return proc.last_json();
  }
};
}  // namespace rtt
