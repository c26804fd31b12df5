#include "realtime/realtime.hpp"

#include <malloc.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <memory>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <thread>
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
#include "realtime/core.hpp"
#include "realtime/lcm_link.hpp"
#include "realtime/mailbox.hpp"
#include "realtime/stats.hpp"
#include "realtime/surface.hpp"
#include "dump.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define SBS_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SBS_ASAN 1
#endif
#endif

namespace sbs::rt {

namespace {

constexpr int kMaxMessagesPerWake = 64;  // then outputs go out, so a flood cannot starve them
constexpr int64_t kTopologyRepeatNs = 1000000000;  // for viewers that join late

struct ForceBatch {
  int64_t tick = 0;
  int64_t utime = 0;
  int32_t tools = 0;
  ToolOut out[kMaxTools];
};

struct PositionsSnap {
  int64_t tick = 0, utime = 0;
  int32_t version = 0, nodes = 0, tools = 0;
  std::vector<float> pos;  // 3 x node capacity
  float tool_pos[kMaxTools][3] = {};
  float tool_q[kMaxTools][4] = {};
};

struct TopologySnap {
  int64_t tick = 0, utime = 0;
  int32_t version = -1, nodes = 0, tets = 0;
  std::vector<float> pos;    // 3 x node capacity
  std::vector<int32_t> tet;  // 4 x tet capacity (cuts add tets)
  SurfaceOrigin origin;      // these tets' outer faces (a cut's copies have their tet's)
  SurfaceCopy surface;       // the surface and fragments of these tets (the viewer computes it)
  FractureSpan span;         // splits since the previous snapshot taken by the I/O side
  int64_t splits_total = 0;
};

struct StatusSnap {
  int64_t tick = 0, utime = 0;
  double measured_rate = 0;
  int8_t state = kStateRunning;
  float jitter[3] = {}, work[3] = {};  // p50, p99, max (us)
  int64_t missed = 0, applied = 0, too_fast = 0, watchdog_trips = 0, splits_total = 0;
  int64_t passivity_corrections = 0;
  int32_t nodes = 0, unstable = 0, tools = 0;
  bool watchdog[kMaxTools] = {};
  double passivity_energy[kMaxTools] = {};
};

// The newest pose refused for a tool since its last published force (I/O thread only).
struct PendingRefusal {
  int8_t reason = 0;  // tool_force_t.REFUSAL_*, 0: none
  int32_t source = -1;
  int64_t seq = -1;
};

// Refusal (core.hpp) to tool_force_t.REFUSAL_*; 0 for reasons that are not about a pose.
int8_t force_refusal_code(int refusal) {
  switch (refusal) {
    case kRefuseNotFinite:
      return SOFTBREAK_TOOL_FORCE_T_REFUSAL_NOT_FINITE;
    case kRefuseNotUnit:
      return SOFTBREAK_TOOL_FORCE_T_REFUSAL_NOT_UNIT;
    case kRefuseTooFast:
      return SOFTBREAK_TOOL_FORCE_T_REFUSAL_TOO_FAST;
    case kRefuseUnknownTool:
      return SOFTBREAK_TOOL_FORCE_T_REFUSAL_UNKNOWN_TOOL;
    default:
      return SOFTBREAK_TOOL_FORCE_T_REFUSAL_NONE;
  }
}

// A message ready to publish: the viewer thread encodes, the I/O thread only sends.
struct Encoded {
  const char* channel;
  std::vector<uint8_t> bytes;
};

template <class M>
Encoded encode(const char* channel, const M* msg, int (*size)(const M*),
               int (*enc)(void*, int, int, const M*)) {
  Encoded e{channel, std::vector<uint8_t>(size_t(size(msg)))};
  if (enc(e.bytes.data(), 0, int(e.bytes.size()), msg) < 0) e.bytes.clear();
  return e;
}

void quantiles(const Histogram& h, float out[3]) {
  out[0] = float(h.quantile_us(0.5));
  out[1] = float(h.quantile_us(0.99));
  out[2] = float(h.max_us());
}

// Tries SCHED_FIFO for the calling thread; false (with the reason) when not permitted.
bool try_fifo(int priority, std::string& why) {
  sched_param sp;
  std::memset(&sp, 0, sizeof sp);
  sp.sched_priority = priority;
  const int r = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (r == 0) return true;
  why = std::strerror(r);
  return false;
}

// Touches stack pages now so the loop does not fault them in during a tick.
void prefault_stack() {
  volatile unsigned char buf[64 * 1024];
  for (size_t i = 0; i < sizeof buf; i += 4096) buf[i] = 0;
}

}  // namespace

struct Server::Impl {
  // --- configuration (set by init, then read only) ---
  Scene scene;
  Config cfg;
  std::string url;
  int64_t period_ns = 1000000;
  int64_t display_every = 16, status_every = 100;  // ticks

  // --- loop-thread state ---
  Core core;
  Histogram jitter, work, mailbox, step;  // ns per tick
  Histogram pose_age;  // from a pose's arrival to the release of the tick that used it
  int64_t missed = 0;
  int64_t last_status_tick = 0, last_status_ns = 0;
  int32_t published_version = -1;  // topology version last handed to the viewer
  FractureSpan carry;              // splits of a topology snapshot the viewer never took
  sb_world* retire_later = nullptr;
  int64_t phase_shift_ns = 0;               // total phase moved by the phase lock (telemetry)
  int64_t pose_steps = 0, clock_steps = 0;  // device clock: steps a pose started, the clock

  // --- multirate: the body thread steps the world; the tick loop renders from its models ---
  Latest<Core::BodyInput> body_in;    // tick loop -> body thread: the tools' poses
  Latest<Core::BodyResult> body_out;  // body thread -> tick loop: each body step's models
  std::atomic<bool> body_paused{false};
  std::thread body_thread;
  Histogram body_work;                               // body thread: the work of a body step
  int64_t body_steps = 0, body_missed = 0;           // body thread (read after join)
  int64_t body_ticks_total = 0, body_ticks_max = 0;  // periods the body steps covered
  int64_t body_landed = 0;                           // tick loop: body steps it took

  // --- hand-over between the threads ---
  Latest<Pose> pose_box[kMaxTools];
  Ring<int8_t, 64> commands;                    // PAUSE / RESUME
  std::atomic<sb_world*> fresh_world{nullptr};  // RESET: built by the I/O thread
  sb_counts initial_counts{};  // of the world the server started with (RESET checks)
  std::vector<int32_t> initial_tets;
  Ring<sb_world*, 8> retired;  // old worlds for the I/O thread to destroy
  Ring<ForceBatch, 256> forces;
  Latest<PositionsSnap> positions;
  Latest<TopologySnap> topology;
  Latest<StatusSnap> status;
  int wake_fd = -1;  // eventfd: the loop (or request_stop) wakes the I/O thread
  std::atomic<bool> stop{false};
  std::atomic<bool> loop_done{false};
  std::atomic<bool> io_done{false};

  // --- counters written by the I/O side, read by anyone ---
  std::atomic<int64_t> poses_received{0}, superseded{0}, commands_received{0};
  std::atomic<int64_t> refusals[kRefusalCount] = {};
  std::atomic<int64_t> forces_dropped{0};  // force ring full (I/O side far behind)
  std::atomic<bool> rt_priority{false}, memory_locked{false};

  // --- viewer-thread state: topology, positions and fracture events, encoded off the I/O
  // thread (a topology message is large, the forces cannot wait for it) ---
  std::atomic<int32_t> fragments{1};
  int64_t last_topology_ns = 0;
  bool have_topology = false;
  int view_fd = -1;    // eventfd: the loop wakes the viewer at display rate
  std::mutex view_mu;  // viewer and I/O thread only; the loop never takes it
  std::vector<Encoded> view_queue;
  std::atomic<int64_t> view_dropped{0};
  std::vector<float*> pos_rows;
  std::vector<int32_t*> tet_rows, tri_rows;
  std::vector<double*> size_rows;
  std::vector<double> tool_sizes;
  std::vector<int8_t> tool_shapes;
  std::vector<float*> tool_pos_rows, tool_q_rows;

  // --- I/O-thread state ---
  std::unique_ptr<LcmLink> link;
  JumpGate gate[kMaxTools];           // the jump test, before the mailbox (real-time modes)
  PendingRefusal pending[kMaxTools];  // flagged on the tool's next force
  int64_t last_seq[kMaxTools];
  Histogram pose_to_publish;  // arrival of a pose -> its first force published
  int64_t forces_published = 0, dropped_offline = 0;
  bool was_up = false;
  std::vector<uint8_t> enc_small;  // forces and status, encoded in place

  // --- frame dumps (--dump): the loop copies the state into a free snapshot every few ticks
  // (try_lock: it never waits), a thread of its own draws and writes the PNG ---
  std::unique_ptr<FrameDumper> dumper;
  Snapshot dump_snap[2];
  std::mutex dump_mu;     // guards the three fields below
  int dump_ready = -1;    // snapshot waiting to be drawn
  int dump_drawing = -1;  // snapshot being drawn
  int64_t dump_frame_of[2] = {0, 0};
  bool dump_stop = false;
  std::condition_variable dump_cv;
  std::atomic<int64_t> dumps_written{0}, dumps_skipped{0};
  std::thread dump_thread;

  std::thread loop_thread, io_thread, view_thread;
  int64_t started_ns = 0, ended_ns = 0;

  // ----------------------------------------------------------------------------- inputs
  void refuse(int reason) { refusals[reason].fetch_add(1, std::memory_order_relaxed); }

  static void on_pose(const lcm_recv_buf_t* rbuf, const char*, void* user) {
    static_cast<Impl*>(user)->handle_pose(rbuf);
  }
  static void on_command(const lcm_recv_buf_t* rbuf, const char*, void* user) {
    static_cast<Impl*>(user)->handle_command(rbuf);
  }

  void handle_pose(const lcm_recv_buf_t* rbuf) {
    softbreak_tool_pose_t m;
    if (softbreak_tool_pose_t_decode(rbuf->data, 0, int(rbuf->data_size), &m) < 0) {
      refuse(kRefuseMalformedPose);  // garbage, or another type on this channel
      return;
    }
    poses_received.fetch_add(1, std::memory_order_relaxed);
    Pose p;
    p.source = m.source;
    p.tool = m.tool;
    p.seq = m.seq;
    p.utime = m.utime;
    std::memcpy(p.position, m.position, sizeof p.position);
    std::memcpy(p.orientation, m.orientation, sizeof p.orientation);
    p.recv_ns = mono_ns();
    int bad = check_pose(p, core.tool_count(), cfg.quaternion_tolerance);
    if (bad >= 0) refuse_pose(p, bad);
    if (cfg.deterministic) {
      step_on_pose(p, bad < 0);
      return;
    }
    if (bad >= 0) return;
    // The jump test runs here, before the mailbox: a pose it refuses must not replace the
    // device's good pose of this tick (latest wins there).
    if (gate[p.tool].offer(p.position, p.recv_ns, &p.place) >= 0) {
      refuse_pose(p, kRefuseTooFast);
      return;
    }
    Latest<Pose>& box = pose_box[p.tool];
    box.back() = p;
    if (box.publish()) superseded.fetch_add(1, std::memory_order_relaxed);
  }

  // Counts a refused pose and flags it on the next force of its tool (of every tool when the
  // tool index is not in the scene), with its source and seq.
  void refuse_pose(const Pose& p, int reason) {
    refuse(reason);
    const PendingRefusal r{force_refusal_code(reason), p.source, p.seq};
    if (p.tool >= 0 && p.tool < core.tool_count())
      pending[p.tool] = r;
    else
      for (int i = 0; i < core.tool_count(); ++i) pending[i] = r;
  }

  void handle_command(const lcm_recv_buf_t* rbuf) {
    softbreak_command_t m;
    if (softbreak_command_t_decode(rbuf->data, 0, int(rbuf->data_size), &m) < 0) {
      refuse(kRefuseMalformedCommand);
      return;
    }
    commands_received.fetch_add(1, std::memory_order_relaxed);
    if (m.command == SOFTBREAK_COMMAND_T_RESET) {
      sb_world* w = build_fresh_world();
      if (!w) return;
      if (cfg.deterministic) {
        sb_world_destroy(core.swap_world(w));
        return;
      }
      if (sb_world* old = fresh_world.exchange(w)) sb_world_destroy(old);  // two resets in a row
    } else if (m.command == SOFTBREAK_COMMAND_T_PAUSE || m.command == SOFTBREAK_COMMAND_T_RESUME) {
      if (cfg.deterministic)
        core.set_paused(m.command == SOFTBREAK_COMMAND_T_PAUSE);
      else if (!commands.push(m.command))
        refuse(kRefuseUnknownCommand);  // 64 unread commands: the loop is not running
    } else {
      refuse(kRefuseUnknownCommand);
    }
  }

  // RESET builds the world here, on the I/O side, so the loop only swaps a pointer.
  sb_world* build_fresh_world() {
    Scene s = scene;
    s.world.dt = 1.0 / cfg.rate_hz;
    sb_world* w = nullptr;
    std::vector<int32_t> ids;
    std::string error;
    if (!build_world(s, &w, ids, error)) {
      std::fprintf(stderr, "softbreak-server: reset failed: %s\n", error.c_str());
      return nullptr;
    }
    // The body is read again from the scene's files; the loop's buffers are sized for the body
    // the server started with, so a body that changed on disk meanwhile is refused, not swapped
    // in.
    sb_counts c;
    sb_world_get_counts(w, &c);
    std::vector<int32_t> tets(size_t(4) * size_t(std::max(c.tets, 0)));
    const bool same = c.nodes == initial_counts.nodes && c.tets == initial_counts.tets &&
                      c.springs == initial_counts.springs &&
                      c.capacity_nodes == initial_counts.capacity_nodes &&
                      c.capacity_tets == initial_counts.capacity_tets &&
                      sb_world_get_tets(w, tets.data(), c.tets) == SB_OK && tets == initial_tets;
    if (!same) {
      std::fprintf(stderr,
                   "softbreak-server: reset refused: the scene's body changed on disk since the "
                   "server started (%d nodes, %d tets then; %d nodes, %d tets now)\n",
                   initial_counts.nodes, initial_counts.tets, c.nodes, c.tets);
      sb_world_destroy(w);
      return nullptr;
    }
    return w;
  }

  // ------------------------------------------------------------------- loop-side outputs
  ForceBatch force_batch(int64_t tick) const {
    ForceBatch b;
    b.tick = tick;
    b.utime = wall_us();
    b.tools = core.tool_count();
    for (int i = 0; i < b.tools; ++i) b.out[i] = core.out(i);
    return b;
  }

  void produce_forces() {
    if (!forces.push(force_batch(core.ticks() - 1)))
      forces_dropped.fetch_add(1, std::memory_order_relaxed);
  }

  // The world's positions (and topology when it changed) for the viewer, from the thread that
  // steps the world: the tick loop, or in multirate the body thread (tick and poses: the body
  // step's input).
  void produce_display(const Core::BodyInput* body = nullptr) {
    const int64_t tick = body ? body->tick : core.ticks() - 1;
    PositionsSnap& p = positions.back();
    p.tick = tick;
    p.utime = wall_us();
    p.version = core.topology_version();
    p.nodes = core.copy_positions(p.pos.data());
    p.tools = core.tool_count();
    for (int i = 0; i < p.tools; ++i) {
      if (!body) {
        core.tool_pose(i, p.tool_pos[i], p.tool_q[i]);
        continue;
      }
      for (int k = 0; k < 3; ++k) p.tool_pos[i][k] = float(body->pose[i].position[k]);
      for (int k = 0; k < 4; ++k) p.tool_q[i][k] = float(body->pose[i].orientation[k]);
    }
    positions.publish();
    if (core.topology_version() == published_version) return;
    TopologySnap& t = topology.back();
    t.tick = tick;
    t.utime = p.utime;
    t.version = core.topology_version();
    t.nodes = p.nodes;
    t.tets = core.tet_count();
    std::copy(p.pos.begin(), p.pos.begin() + 3 * p.nodes, t.pos.begin());
    // (the surface of these tets is the viewer thread's work: view_step)
    core.copy_tets(t.tet.data());
    core.copy_outer_faces(t.origin.outer_faces.data());
    const FractureSpan s = core.take_fracture();
    t.span = carry;
    if (s.splits > 0) {
      if (t.span.splits == 0)
        t.span.tick_first = s.tick_first, t.span.first_new_node = s.first_new_node;
      t.span.splits += s.splits;
      t.span.tick_last = s.tick_last;
    }
    t.splits_total = core.body_splits();  // counted where the world steps
    // A snapshot the I/O side never took is replaced, but its splits are carried forward.
    carry = topology.publish() ? topology.back().span : FractureSpan();
    published_version = t.version;
  }

  void produce_status(int64_t now_ns) {
    StatusSnap& s = status.back();
    s.tick = core.ticks();
    s.utime = wall_us();
    const double dt = double(now_ns - last_status_ns) * 1e-9;
    s.measured_rate = dt > 0 ? double(s.tick - last_status_tick) / dt : 0;
    last_status_tick = s.tick;
    last_status_ns = now_ns;
    s.state = core.paused() ? kStatePaused : kStateRunning;
    quantiles(jitter, s.jitter);
    quantiles(work, s.work);
    s.missed = missed;
    const Core::Counters& c = core.counters();
    s.applied = c.applied;
    s.too_fast = c.too_fast;  // the deterministic loop's; the I/O side counts the others
    s.watchdog_trips = c.watchdog_trips;
    s.passivity_corrections = c.passivity_corrections;
    s.splits_total = c.splits_total;
    s.unstable = int32_t(c.unstable);
    s.nodes = core.node_count();
    s.tools = core.tool_count();
    for (int i = 0; i < s.tools; ++i) {
      s.watchdog[i] = core.watchdog(i);
      s.passivity_energy[i] = core.passivity_energy(i);
    }
    status.publish();
  }

  // ------------------------------------------------------------------- I/O-side outputs
  void drain_outputs(int64_t now_ns) {
    const bool up = link->up();
    if (up != was_up) {
      std::fprintf(stderr, "softbreak-server: LCM %s (%s)\n", up ? "connected" : "connection lost",
                   url.c_str());
      was_up = up;
    }
    for (sb_world* w = nullptr; retired.pop(w);) sb_world_destroy(w);
    ForceBatch b;
    while (forces.pop(b)) publish_forces(b);  // first: they are what the device waits for
    std::vector<Encoded> views;
    if (cfg.deterministic) {
      view_step(now_ns, views);  // one thread: no loop to protect from the encoding's cost
    } else {
      std::lock_guard<std::mutex> lock(view_mu);
      views.swap(view_queue);
    }
    for (const Encoded& e : views)
      if (!e.bytes.empty() && !link->publish(e.channel, e.bytes.data(), unsigned(e.bytes.size())))
        ++dropped_offline;
    if (status.take()) publish_status(status.front());
  }

  // Viewer side: the newest topology (with its fracture event) and positions, encoded.
  void view_step(int64_t now_ns, std::vector<Encoded>& out) {
    if (topology.take()) {
      // The surface of the new tets, from the copy: off the loop thread, whose 1 kHz tick the
      // library's surface queries would overrun on a large body. A failure (none is expected)
      // sends no triangles.
      TopologySnap& t = topology.front();
      t.surface.compute(t.tet.data(), t.tets, t.origin);
      encode_topology(t, true, out);
      have_topology = true;
      last_topology_ns = now_ns;
    } else if (have_topology && now_ns - last_topology_ns > kTopologyRepeatNs) {
      encode_topology(topology.front(), false, out);
      last_topology_ns = now_ns;
    }
    if (positions.take()) encode_positions(positions.front(), out);
  }

  void view_loop() {
    while (!loop_done.load()) {
      pollfd p = {view_fd, POLLIN, 0};
      if (poll(&p, 1, 100) > 0) {
        uint64_t n;
        ssize_t r = read(view_fd, &n, sizeof n);
        (void)r;
      }
      std::vector<Encoded> out;
      view_step(mono_ns(), out);
      if (out.empty()) continue;
      {
        std::lock_guard<std::mutex> lock(view_mu);
        // A viewer message the I/O side has not sent yet is stale by now: keep a few only.
        while (view_queue.size() > 8) {
          view_queue.erase(view_queue.begin());
          view_dropped.fetch_add(1, std::memory_order_relaxed);
        }
        for (Encoded& e : out) view_queue.push_back(std::move(e));
      }
      wake_io();
    }
  }

  template <class M>
  bool send(const char* channel, const M* msg, int (*size)(const M*),
            int (*encode)(void*, int, int, const M*), std::vector<uint8_t>& buf) {
    const int n = size(msg);
    buf.resize(size_t(n));
    if (encode(buf.data(), 0, n, msg) < 0) return false;
    if (link->publish(channel, buf.data(), unsigned(n))) return true;
    ++dropped_offline;
    return false;
  }
  void publish_forces(const ForceBatch& b) {
    for (int i = 0; i < b.tools; ++i) {
      const ToolOut& o = b.out[i];
      softbreak_tool_force_t m;
      m.utime = b.utime;
      m.tick = b.tick;
      m.tool = i;
      m.pose_source = o.pose_source;
      m.pose_seq = o.pose_seq;
      m.refusal = pending[i].reason;
      m.refused_source = pending[i].source;
      m.refused_seq = pending[i].seq;
      m.pose_utime = o.pose_utime;
      std::memcpy(m.force, o.force, sizeof m.force);
      std::memcpy(m.torque, o.torque, sizeof m.torque);
      m.contacts = o.contacts;
      m.clamped = o.clamped;
      m.limited = o.limited;
      m.state = o.state;
      if (send(kChannelForce, &m, softbreak_tool_force_t_encoded_size,
               softbreak_tool_force_t_encode, enc_small)) {
        ++forces_published;
        pending[i] = PendingRefusal();  // flagged once
      }
      if (o.pose_seq >= 0 && o.pose_seq != last_seq[i]) {
        last_seq[i] = o.pose_seq;
        pose_to_publish.add(mono_ns() - o.pose_recv_ns);
      }
    }
  }

  // LCM's generated C types take 2-D arrays as row pointers: points them into a flat array of
  // `width` values a row (out has room for n; the encoders only read through them).
  template <class T>
  static T** rows(const std::vector<T>& flat, int width, int32_t n, std::vector<T*>& out) {
    for (int32_t i = 0; i < n; ++i)
      out[size_t(i)] = const_cast<T*>(&flat[size_t(width) * size_t(i)]);
    return out.data();
  }

  void encode_topology(const TopologySnap& t, bool fresh, std::vector<Encoded>& out) {
    const SurfaceCopy& surface = t.surface;
    const int32_t ntri = surface.triangle_count;
    fragments = surface.fragments;
    softbreak_mesh_topology_t m;
    m.utime = t.utime;
    m.tick = t.tick;
    m.version = t.version;
    m.num_nodes = t.nodes;
    m.positions = rows(t.pos, 3, t.nodes, pos_rows);
    m.num_tets = t.tets;
    m.tets = rows(t.tet, 4, t.tets, tet_rows);
    m.num_triangles = ntri;
    tri_rows.resize(size_t(ntri));
    m.triangles = rows(surface.triangles, 3, ntri, tri_rows);
    // 0 or 1 either way; the LCM type declares int8.
    m.crack = reinterpret_cast<int8_t*>(const_cast<uint8_t*>(surface.crack.data()));
    m.num_fragments = fragments;
    m.num_tools = core.tool_count();
    m.tool_shape = tool_shapes.data();
    m.tool_size = size_rows.data();
    out.push_back(encode(kChannelTopology, &m, softbreak_mesh_topology_t_encoded_size,
                         softbreak_mesh_topology_t_encode));
    if (!fresh || t.span.splits == 0) return;
    softbreak_fracture_event_t f;
    f.utime = t.utime;
    f.tick_first = t.span.tick_first;
    f.tick_last = t.span.tick_last;
    f.splits = t.span.splits;
    f.splits_total = t.splits_total;
    f.first_new_node = t.span.first_new_node;
    f.num_nodes = t.nodes;
    f.fragments = fragments;
    f.topology_version = t.version;
    double c[3] = {0, 0, 0};
    const int32_t first = std::min(t.span.first_new_node, t.nodes);
    for (int32_t n = first; n < t.nodes; ++n)
      for (int k = 0; k < 3; ++k) c[k] += t.pos[size_t(3 * n + k)];
    for (int k = 0; k < 3; ++k)
      f.position[k] = t.nodes > first ? float(c[k] / (t.nodes - first)) : 0;
    out.push_back(encode(kChannelFracture, &f, softbreak_fracture_event_t_encoded_size,
                         softbreak_fracture_event_t_encode));
  }

  void encode_positions(const PositionsSnap& p, std::vector<Encoded>& out) {
    softbreak_node_positions_t m;
    m.utime = p.utime;
    m.tick = p.tick;
    m.topology_version = p.version;
    m.num_nodes = p.nodes;
    m.positions = rows(p.pos, 3, p.nodes, pos_rows);
    m.num_tools = p.tools;
    for (int i = 0; i < p.tools; ++i) {
      tool_pos_rows[size_t(i)] = const_cast<float*>(p.tool_pos[i]);
      tool_q_rows[size_t(i)] = const_cast<float*>(p.tool_q[i]);
    }
    m.tool_position = tool_pos_rows.data();
    m.tool_orientation = tool_q_rows.data();
    out.push_back(encode(kChannelPositions, &m, softbreak_node_positions_t_encoded_size,
                         softbreak_node_positions_t_encode));
  }

  void publish_status(const StatusSnap& s) {
    softbreak_server_status_t m;
    m.utime = s.utime;
    m.tick = s.tick;
    m.rate_hz = cfg.rate_hz;
    m.measured_rate_hz = s.measured_rate;
    m.mode = cfg.deterministic  ? SOFTBREAK_SERVER_STATUS_T_MODE_DETERMINISTIC
             : cfg.device_clock ? SOFTBREAK_SERVER_STATUS_T_MODE_DEVICE_CLOCK
                                : SOFTBREAK_SERVER_STATUS_T_MODE_REALTIME;
    m.state = s.state;
    m.jitter_us_p50 = s.jitter[0];
    m.jitter_us_p99 = s.jitter[1];
    m.jitter_us_max = s.jitter[2];
    m.tick_us_p50 = s.work[0];
    m.tick_us_p99 = s.work[1];
    m.tick_us_max = s.work[2];
    m.missed_deadlines = s.missed;
    m.poses_received = poses_received.load(std::memory_order_relaxed);
    m.poses_applied = s.applied;
    m.poses_superseded = superseded.load(std::memory_order_relaxed);
    m.commands_received = commands_received.load(std::memory_order_relaxed);
    const char* names[kRefusalCount];
    int64_t counts[kRefusalCount];
    for (int r = 0; r < kRefusalCount; ++r) {
      names[r] = refusal_name(r);
      counts[r] =
          refusals[r].load(std::memory_order_relaxed) + (r == kRefuseTooFast ? s.too_fast : 0);
    }
    m.num_refusals = kRefusalCount;
    m.refusal_reason = const_cast<char**>(names);
    m.refusals = counts;
    m.splits_total = s.splits_total;
    m.fragments = fragments.load(std::memory_order_relaxed);
    m.num_nodes = s.nodes;
    m.unstable_steps = s.unstable;
    m.num_tools = s.tools;
    int8_t wd[kMaxTools];
    double energy[kMaxTools];
    for (int i = 0; i < s.tools; ++i) wd[i] = s.watchdog[i], energy[i] = s.passivity_energy[i];
    m.watchdog = wd;
    m.passivity_energy = energy;
    m.passivity_corrections = s.passivity_corrections;
    m.watchdog_trips = s.watchdog_trips;
    m.reconnects = link->reconnects();
    m.connected = link->up();
    m.realtime_priority = rt_priority.load();
    m.memory_locked = memory_locked.load();
    send(kChannelStatus, &m, softbreak_server_status_t_encoded_size,
         softbreak_server_status_t_encode, enc_small);
  }

  // ------------------------------------------------------------------------ the loops
  void wake_io() {
    const uint64_t one = 1;
    ssize_t r = write(wake_fd, &one, sizeof one);  // non-blocking eventfd: never waits
    (void)r;
  }

  // Device clock: this thread owns the LCM link too (no hand-over between a receiving and a
  // stepping thread: the step starts on the thread the pose arrived on, as a device's servo
  // callback would). Handles input until a pose is waiting or `until`; true if one is.
  bool wait_pose(int64_t until) {
    while (true) {
      const int64_t now = mono_ns();
      if (!link->ensure(now)) {
        std::fprintf(stderr, "softbreak-server: %s\n", link->error().c_str());
        stop = true;
      }
      for (int i = 0; i < core.tool_count(); ++i)
        if (pose_box[i].fresh()) return true;
      if (now >= until || stop.load(std::memory_order_relaxed)) return false;
      int64_t wait = until - now;
      if (!link->up()) wait = std::clamp<int64_t>(link->next_attempt_ns() - now, 0, wait);
      const timespec ts = to_timespec(wait);
      pollfd fds[2] = {{wake_fd, POLLIN, 0}, {link->fd(), POLLIN, 0}};
      const int r = ppoll(fds, 2, &ts, nullptr);
      if (r < 0 && errno != EINTR) return false;  // ppoll failed: the clock steps
      if (r <= 0) continue;
      if (fds[0].revents & POLLIN) {  // the viewer queued messages, or a stop
        uint64_t n;
        ssize_t got = read(wake_fd, &n, sizeof n);
        (void)got;
        drain_outputs(mono_ns());
      }
      if (fds[1].fd >= 0 && (fds[1].revents & (POLLIN | POLLERR | POLLHUP)))
        link->handle(kMaxMessagesPerWake);
    }
  }

  // The tick loop. Fixed clock: absolute deadlines, latest poses, one step per tick. Device
  // clock: a step starts as soon as a pose arrives (no sooner than a quarter period after the
  // previous one, so a burst is one step); when none comes for device_timeout the clock steps,
  // so the watchdog still trips when the device stops.
  void tick_loop() {
    std::string why;
    if (cfg.realtime_priority) {
      if (try_fifo(cfg.priority, why))
        rt_priority = true;
      else
        std::fprintf(stderr,
                     "softbreak-server: SCHED_FIFO not permitted (%s); the loop runs at normal "
                     "priority\n",
                     why.c_str());
    }
    prefault_stack();
    const int64_t device_wait = int64_t(cfg.device_timeout * 1e9);
    int64_t release = mono_ns() + period_ns;
    last_status_ns = release;
    int64_t ramp_left = -1;  // ticks of the shutdown ramp still to run (-1: not stopping)
    while (true) {
      if (ramp_left < 0 && stop.load(std::memory_order_relaxed)) {
        core.begin_stop();  // forces ramp to zero over ramp_down, then the STOPPED message
        ramp_left = core.ramp_ticks();
      }
      if (ramp_left == 0) break;
      int64_t wake;
      if (cfg.device_clock && ramp_left < 0) {
        // release: the earliest start of this step; the pose's arrival starts it.
        const timespec early = to_timespec(release);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &early, nullptr) == EINTR) {
        }
        const bool by_pose = wait_pose(release - period_ns / 4 + device_wait);
        wake = mono_ns();
        ++(by_pose ? pose_steps : clock_steps);
      } else {
        const timespec ts = to_timespec(release);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
        }
        wake = mono_ns();
        jitter.add(wake - release);
      }
      if (ramp_left > 0) --ramp_left;
      const int64_t now = cfg.device_clock ? wake : release;
      // Inputs: commands, a world rebuilt by RESET, the newest pose of each tool.
      for (int8_t c; commands.pop(c);) {
        core.set_paused(c == SOFTBREAK_COMMAND_T_PAUSE);
        body_paused.store(core.paused(), std::memory_order_relaxed);
      }
      if (!cfg.multirate) {  // in multirate the body thread owns the world and swaps it
        if (sb_world* w = fresh_world.exchange(nullptr)) retire(core.swap_world(w));
        if (retire_later && retired.push(retire_later)) retire_later = nullptr;
      }
      int64_t latest_arrival = INT64_MIN;
      for (int i = 0; i < core.tool_count(); ++i) {
        if (!pose_box[i].take()) continue;
        const Pose& p = pose_box[i].front();
        core.offer_pose(p, now, true);  // the I/O thread ran the jump gate
        latest_arrival = std::max(latest_arrival, p.recv_ns);
        pose_age.add(now - p.recv_ns);
        // Device clock: the wait from a pose's arrival to the start of its step.
        if (cfg.device_clock) jitter.add(wake - p.recv_ns);
      }
      const int64_t t_in = mono_ns();
      if (cfg.multirate) {
        // The newest body step's models (older unread ones are superseded), the tick rendered
        // from them, and the poses handed to the body thread's next step.
        if (body_out.take()) {
          core.land(body_out.front());
          ++body_landed;
        }
        core.render_tick(now);
        core.body_input(body_in.back());
        body_in.publish();
      } else {
        core.tick(now);
      }
      const int64_t t_step = mono_ns();
      produce_forces();
      if (cfg.device_clock)
        drain_outputs(mono_ns());  // this thread sends: the force goes out now
      else
        wake_io();  // the forces go out now, while this thread copies for the viewer
      const int64_t tick = core.ticks() - 1;
      if (tick % display_every == 0 && !cfg.multirate) {
        produce_display();
        wake_viewer();
      }
      if (tick % status_every == 0) produce_status(wake);
      if (dumper && !cfg.multirate && tick % dumper->every() == 0)
        offer_dump(tick / dumper->every());
      if (tick % status_every == 0) {  // the status snapshot too
        if (cfg.device_clock)
          drain_outputs(mono_ns());
        else
          wake_io();
      }
      const int64_t end = mono_ns();
      work.add(end - wake);
      step.add(t_step - t_in);
      mailbox.add((t_in - wake) + (end - t_step));
      if (cfg.device_clock && ramp_left < 0) {
        // The next step may start a quarter period after this one began; a tick whose work
        // took longer than a period missed the device's next sample.
        release = wake + period_ns / 4;
        if (end - wake > period_ns) ++missed;
        continue;
      }
      const int64_t used = release;
      release += period_ns;
      if (end > release) {  // this tick ran past the next release: a missed deadline
        ++missed;
        if (end > release + period_ns) {  // skip releases already gone rather than burst
          const int64_t skip = (end - release) / period_ns;
          release += skip * period_ns;
          missed += skip;
        }
      }
      if (cfg.phase_lock && !cfg.device_clock && latest_arrival != INT64_MIN)
        lock_phase(used, latest_arrival, release);
    }
    core.stop_outputs();
    const ForceBatch last = force_batch(core.ticks());
    for (int tries = 0; !forces.push(last) && tries < 1000; ++tries) usleep(100);  // 0.1 s at most
    if (retire_later && !cfg.multirate) {  // in multirate the body thread's
      sb_world_destroy(retire_later);
      retire_later = nullptr;
    }
    if (cfg.device_clock) {
      drain_outputs(mono_ns());  // the last (zero) forces
      loop_done = true;
      io_done = true;
      return;
    }
    loop_done = true;
    wake_io();
  }

  void wake_viewer() {
    const uint64_t one = 1;
    ssize_t r = write(view_fd, &one, sizeof one);  // non-blocking eventfd
    (void)r;
  }

  // Multirate's body thread: steps the world every body_divisor periods on absolute deadlines,
  // each step by that many periods with the poses the tick loop handed over last, and hands
  // back each tool's contact model; it also serves the viewer, the dumps and RESET, which need
  // the world. At normal priority (not SCHED_FIFO): every real-time thread, the hub's and the
  // device's included, preempts it, and a body step that runs long (a fracture) cannot make the
  // kernel throttle the real-time threads of its CPU (sched_rt_runtime_us), the tick loop's.
  void body_loop() {
    prefault_stack();
    const int64_t divisor = core.body_divisor();
    const int64_t most = int64_t(cfg.max_body_divisor);
    const int64_t display_body = std::max<int64_t>(1, display_every / divisor);
    Core::BodyInput in;  // tools == 0 until the tick loop's first hand-over
    // Time in ticks from t0: the body's steps have simulated up to `covered`; the next may
    // start at covered + divisor.
    const int64_t t0 = mono_ns();
    int64_t covered = 0;
    while (!stop.load(std::memory_order_relaxed)) {
      const int64_t target = covered + divisor;
      const timespec ts = to_timespec(t0 + target * period_ns);
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
      const int64_t wake = mono_ns();
      const int64_t now_tick = std::max(target, (wake - t0) / period_ns);
      int64_t ticks = divisor;
      if (cfg.body_catch_up) {
        // This step covers every tick since the last one started (a long step is followed by
        // a longer one, not by slow motion), up to max_body_divisor; beyond, time is dropped.
        ticks = now_tick - covered;
        if (ticks > most) {
          body_missed += (ticks - most + divisor - 1) / divisor;
          ticks = most;
        }
        covered = now_tick;
      } else {
        // Whole body periods already gone are skipped (and counted), not caught up in a burst.
        const int64_t late = (now_tick - target) / divisor;
        body_missed += late;
        covered = target + late * divisor;
      }
      if (body_in.take()) in = body_in.front();
      in.ticks = int32_t(ticks);
      if (in.tools > 0) {
        if (sb_world* w = fresh_world.exchange(nullptr)) retire(core.swap_world_body(w, in));
        if (retire_later && retired.push(retire_later)) retire_later = nullptr;
        if (!body_paused.load(std::memory_order_relaxed)) {
          core.body_step(in, body_out.back());
          body_out.publish();
          ++body_steps;
          body_ticks_total += ticks;
          body_ticks_max = std::max(body_ticks_max, ticks);
        }
        if (body_steps % display_body == 0) {
          produce_display(&in);
          wake_viewer();
        }
        if (dumper && in.tick / dumper->every() != (in.tick - ticks) / dumper->every())
          offer_dump(in.tick / dumper->every());
      }
      body_work.add(mono_ns() - wake);
    }
    if (retire_later) {
      sb_world_destroy(retire_later);
      retire_later = nullptr;
    }
  }

  // In the tick: copy the world into a snapshot the drawing thread is not using. Skipped (and
  // counted) when the lock is busy; a frame not yet drawn is replaced by the newer one.
  void offer_dump(int64_t frame) {
    std::unique_lock<std::mutex> lock(dump_mu, std::try_to_lock);
    if (!lock.owns_lock()) {
      dumps_skipped.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    const int slot =
        dump_drawing == 0 ? 1 : (dump_drawing == 1 ? 0 : (dump_ready >= 0 ? dump_ready : 0));
    if (slot == dump_ready) dumps_skipped.fetch_add(1, std::memory_order_relaxed);
    std::string error;
    if (!FrameDumper::capture(core.world(), dump_snap[slot], error)) {
      dumps_skipped.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    dump_frame_of[slot] = frame;
    dump_ready = slot;
    lock.unlock();
    dump_cv.notify_one();
  }

  // The drawing thread: renders the newest snapshot handed over, off the loop.
  void dump_loop() {
    std::unique_lock<std::mutex> lock(dump_mu);
    while (true) {
      dump_cv.wait(lock, [&] { return dump_ready >= 0 || dump_stop; });
      if (dump_ready < 0) break;  // stopping, nothing left to draw
      dump_drawing = dump_ready;
      dump_ready = -1;
      const int64_t frame = dump_frame_of[dump_drawing];
      lock.unlock();
      std::string error;
      if (dumper->render_snapshot(dump_snap[dump_drawing], frame, error)) {
        dumps_written.fetch_add(1, std::memory_order_relaxed);
      } else {
        std::fprintf(stderr, "softbreak-server: frame %lld: %s\n", (long long)frame, error.c_str());
      }
      lock.lock();
      dump_drawing = -1;
    }
  }

  void retire(sb_world* old) {
    if (!retired.push(old)) {
      if (retire_later) sb_world_destroy(retire_later);  // unreachable in practice: 8 resets
      retire_later = old;                                // within one I/O wake-up
    }
  }

  // Slides the tick phase so that poses arrive phase_lead before a release: the sampling wait
  // (up to a whole period otherwise) is most of the pose-to-force latency. Bounded per tick.
  void lock_phase(int64_t used_release, int64_t arrival, int64_t& next_release) {
    int64_t err = used_release - arrival - int64_t(cfg.phase_lead * 1e9);
    if (err > period_ns / 2) err -= period_ns;  // arrived just too late for the release before
    const int64_t max_step = int64_t(cfg.max_phase_step * 1e9);
    const int64_t shift = std::clamp(-err / 8, -max_step, max_step);
    next_release += shift;
    phase_shift_ns += shift;
  }

  // I/O loop of the fixed-rate mode.
  void io_loop() {
    std::string why;
    if (cfg.realtime_priority) try_fifo(cfg.priority - 1, why);  // the loop says if it cannot
    while (true) {
      const int64_t now = mono_ns();
      if (!link->ensure(now)) {
        std::fprintf(stderr, "softbreak-server: %s\n", link->error().c_str());
        stop = true;
      }
      const bool finishing = loop_done.load();
      drain_outputs(now);
      if (finishing) break;  // the loop's last (zero) forces are out
      // A failed poll ends the loop too: nobody would publish its forces.
      if (!wait_io(now, now + 100000000)) stop = true;
    }
    io_done = true;
  }

  // Waits for the loop's wake-up or LCM input until `until` (or the next reconnection attempt,
  // at most 100 ms) and handles what came. False if poll() itself failed.
  bool wait_io(int64_t now, int64_t until) {
    if (!link->up()) until = std::min(until, link->next_attempt_ns());
    const int timeout_ms = int(std::clamp<int64_t>((until - now) / 1000000 + 1, 1, 100));
    pollfd fds[2] = {{wake_fd, POLLIN, 0}, {link->fd(), POLLIN, 0}};  // fd -1 is ignored
    if (poll(fds, 2, timeout_ms) < 0) {
      if (errno == EINTR) return true;
      std::fprintf(stderr, "softbreak-server: poll: %s; stopping\n", std::strerror(errno));
      return false;
    }
    if (fds[0].revents & POLLIN) {
      uint64_t n;
      ssize_t r = read(wake_fd, &n, sizeof n);
      (void)r;
    }
    if (fds[1].fd >= 0 && (fds[1].revents & (POLLIN | POLLERR | POLLHUP)))
      link->handle(kMaxMessagesPerWake);
    return true;
  }

  // Deterministic loop: one thread; each received pose advances exactly one step.
  void step_on_pose(const Pose& p, bool valid) {
    const int64_t now = core.ticks() * period_ns;  // virtual time: the same on every replay
    if (valid && core.offer_pose(p, now) >= 0)
      pending[p.tool] = {SOFTBREAK_TOOL_FORCE_T_REFUSAL_TOO_FAST, p.source, p.seq};
    core.tick(now);
    produce_forces();
    if ((core.ticks() - 1) % display_every == 0) produce_display();
    drain_outputs(mono_ns());
  }

  void deterministic_loop() {
    int64_t next_status = mono_ns();
    last_status_ns = next_status;
    while (!stop.load()) {
      const int64_t now = mono_ns();
      if (!link->ensure(now)) {
        std::fprintf(stderr, "softbreak-server: %s\n", link->error().c_str());
        break;
      }
      if (now >= next_status) {
        produce_status(now);
        next_status = now + int64_t(1e9 / cfg.status_rate);
      }
      drain_outputs(now);
      if (!wait_io(now, next_status)) break;
    }
    core.stop_outputs();
    if (!forces.push(force_batch(core.ticks()))) forces_dropped.fetch_add(1);
    drain_outputs(mono_ns());
    loop_done = true;
    io_done = true;
  }
};

Server::Server() : impl_(new Impl) {}

Server::~Server() {
  request_stop();
  join();
  if (impl_->wake_fd >= 0) close(impl_->wake_fd);
  if (impl_->view_fd >= 0) close(impl_->view_fd);
  if (sb_world* w = impl_->fresh_world.exchange(nullptr)) sb_world_destroy(w);
  for (sb_world* w = nullptr; impl_->retired.pop(w);) sb_world_destroy(w);
}

bool Server::init(const Scene& scene, const Config& cfg, const std::string& url, lcm_t* shared,
                  std::string& error) {
  Impl& m = *impl_;
  if (!validate_config(cfg, error)) return false;
  m.scene = scene;
  m.cfg = cfg;
  m.url = url;
  m.started_ns = mono_ns();
  if (!m.core.init(scene, cfg, cfg.deterministic ? 0 : m.started_ns, error)) return false;
  m.period_ns = m.core.period_ns();
  m.display_every = std::max<int64_t>(1, std::llround(cfg.rate_hz / cfg.display_rate));
  m.status_every = std::max<int64_t>(1, std::llround(cfg.rate_hz / cfg.status_rate));
  const size_t cap = size_t(m.core.node_capacity()), tets = size_t(m.core.tet_count()),
               tet_cap = size_t(m.core.tet_capacity());
  m.positions.for_each([&](PositionsSnap& p) { p.pos.assign(3 * cap, 0.f); });
  m.topology.for_each([&](TopologySnap& t) {
    t.pos.assign(3 * cap, 0.f);
    t.tet.assign(4 * tet_cap, 0);
    t.origin.outer_faces.assign(tet_cap, 0);
    t.origin.node_capacity = int32_t(cap);
    t.surface.reserve(int32_t(tet_cap), int32_t(cap));
  });
  sb_status origin_status = SB_OK;
  SurfaceOrigin origin;  // (each topology snapshot copies the outer faces of its tets)
  if (!origin.take(m.core.world(), &origin_status)) {
    error = std::string("reading the body's surface: ") + sb_last_error();
    return false;
  }
  m.pos_rows.resize(cap);
  m.tet_rows.resize(tet_cap);
  m.tri_rows.reserve(4 * tet_cap);
  std::vector<int32_t> t0(4 * tets);
  m.core.copy_tets(t0.data());
  m.initial_tets = t0;
  sb_world_get_counts(m.core.world(), &m.initial_counts);
  const int nt = m.core.tool_count();
  m.tool_shapes.resize(size_t(nt));
  m.tool_sizes.assign(size_t(3 * nt), 0.0);
  m.size_rows.resize(size_t(nt));
  m.tool_pos_rows.resize(size_t(nt));
  m.tool_q_rows.resize(size_t(nt));
  for (int i = 0; i < nt; ++i) {
    const sb_tool_def& d = m.core.tool_def(i);
    m.tool_shapes[size_t(i)] = int8_t(d.shape);
    double* s = &m.tool_sizes[size_t(3 * i)];
    if (d.shape == SB_TOOL_BOX || d.shape == SB_TOOL_BLADE)
      std::copy(d.half_extents, d.half_extents + 3, s);
    else
      s[0] = d.radius, s[1] = d.shape == SB_TOOL_SPHERE ? 0 : d.half_length;
    m.size_rows[size_t(i)] = s;
    m.last_seq[i] = -1;
  }
  for (int i = 0; i < nt; ++i)
    m.gate[i].configure(cfg.max_tool_speed, m.period_ns, int64_t(std::llround(cfg.watchdog * 1e9)));
  m.wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  m.view_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (m.wake_fd < 0 || m.view_fd < 0) {
    error = std::string("eventfd: ") + std::strerror(errno);
    return false;
  }
  m.link.reset(new LcmLink(url, shared, cfg.reconnect_min, cfg.reconnect_max));
  m.link->subscribe(kChannelPose, &Impl::on_pose, &m);
  m.link->subscribe(kChannelCommand, &Impl::on_command, &m);
  if (!m.link->ensure(mono_ns())) {
    error = m.link->error();
    return false;
  }
  m.was_up = m.link->up();
  if (!m.was_up)
    std::fprintf(stderr, "softbreak-server: no LCM hub at %s yet; retrying in the background\n",
                 url.c_str());
  return true;
}

bool Server::start(std::string& error) {
  Impl& m = *impl_;
  if (m.cfg.lock_memory) {
#ifdef SBS_ASAN
    std::fprintf(stderr, "softbreak-server: mlockall skipped under AddressSanitizer\n");
#else
    // Locked memory is not given back, and blocks are not mapped one by one: otherwise every
    // freed topology buffer would be an munmap, which takes the lock the loop's faults need.
    mallopt(M_TRIM_THRESHOLD, -1);
    mallopt(M_MMAP_MAX, 0);
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0)
      m.memory_locked = true;
    else
      std::fprintf(stderr, "softbreak-server: mlockall not permitted (%s); memory may page\n",
                   std::strerror(errno));
#endif
  }
  m.started_ns = mono_ns();
  try {
    if (m.cfg.deterministic) {
      m.loop_thread = std::thread([&m] { m.deterministic_loop(); });
    } else {
      if (m.cfg.multirate) m.body_thread = std::thread([&m] { m.body_loop(); });
      m.loop_thread = std::thread([&m] { m.tick_loop(); });
      if (!m.cfg.device_clock) m.io_thread = std::thread([&m] { m.io_loop(); });
      m.view_thread = std::thread([&m] { m.view_loop(); });
      if (m.dumper) m.dump_thread = std::thread([&m] { m.dump_loop(); });
    }
  } catch (const std::exception& e) {
    error = std::string("cannot start the server threads: ") + e.what();
    m.stop = true;
    return false;
  }
  return true;
}

bool Server::enable_dumps(const Options& options, std::string& error) {
  Impl& m = *impl_;
  m.dumper.reset(new FrameDumper(options, m.scene));
  if (!m.dumper->ok() || !m.dumper->frame_body(m.core.world(), error)) {
    if (error.empty()) error = m.dumper->error();
    m.dumper.reset();
    return false;
  }
  // Grow both snapshots now, so that the tick's copies reuse their buffers.
  for (Snapshot& s : m.dump_snap)
    if (!FrameDumper::capture(m.core.world(), s, error)) return false;
  return true;
}

void Server::request_stop() {
  impl_->stop.store(true);
  if (impl_->wake_fd >= 0) impl_->wake_io();
}

bool Server::finished() const {
  return impl_->io_done.load() && impl_->loop_done.load();
}

void Server::join() {
  Impl& m = *impl_;
  if (m.loop_thread.joinable()) m.loop_thread.join();
  if (m.body_thread.joinable()) m.body_thread.join();  // multirate: it ends when stop is set
  if (m.io_thread.joinable()) m.io_thread.join();
  if (m.view_thread.joinable()) m.view_thread.join();
  if (m.dump_thread.joinable()) {
    {
      std::lock_guard<std::mutex> lock(m.dump_mu);
      m.dump_stop = true;
    }
    m.dump_cv.notify_one();
    m.dump_thread.join();
  }
  if (m.ended_ns == 0) m.ended_ns = mono_ns();
}

std::string Server::summary_json() const {
  const Impl& m = *impl_;
  const Core::Counters& c = m.core.counters();
  int32_t fragments = 0;
  sb_world_fragment_count(m.core.world(), &fragments);
  const double seconds = double(m.ended_ns - m.started_ns) * 1e-9;
  const int64_t ticks = m.core.ticks();
  char refused[512];
  int at = 0;
  for (int r = 0; r < kRefusalCount; ++r)
    at += std::snprintf(refused + at, sizeof refused - size_t(at), "%s\"%s\":%lld", r ? "," : "",
                        refusal_name(r),
                        (long long)(m.refusals[r].load() + (r == kRefuseTooFast ? c.too_fast : 0)));
  auto q = [](const Histogram& h) {
    char b[128];
    std::snprintf(b, sizeof b, "{\"p50\":%.1f,\"p99\":%.1f,\"max\":%.1f}", h.quantile_us(0.5),
                  h.quantile_us(0.99), h.max_us());
    return std::string(b);
  };
  char head[1024];
  std::snprintf(
      head, sizeof head,
      "{\"scene\":\"%s\",\"mode\":\"%s\",\"clock\":\"%s\",\"status\":\"ok\",\"url\":\"%s\","
      "\"rate_hz\":%g,\"seconds\":%.3f,\"ticks\":%lld,\"missed_deadlines\":%lld,"
      "\"missed_fraction\":%.6f,\"pose_steps\":%lld,\"clock_steps\":%lld,"
      "\"passivity_energy\":%.9g,\"passivity_corrections\":%lld,",
      m.scene.name.c_str(), m.cfg.deterministic ? "deterministic" : "realtime",
      m.cfg.device_clock ? "device" : (m.cfg.multirate ? "multirate" : "fixed"), m.url.c_str(),
      m.cfg.rate_hz, seconds, (long long)ticks, (long long)m.missed,
      ticks > 0 ? double(m.missed) / double(ticks) : 0.0, (long long)m.pose_steps,
      (long long)m.clock_steps, m.core.passivity_energy(0), (long long)c.passivity_corrections);
  char tail[2048];
  std::snprintf(
      tail, sizeof tail,
      "\"poses_received\":%lld,\"poses_applied\":%lld,\"poses_superseded\":%lld,"
      "\"commands\":%lld,\"refused\":{%s},\"forces_published\":%lld,\"dropped_offline\":%lld,"
      "\"forces_dropped\":%lld,\"viewer_dropped\":%lld,\"splits\":%lld,\"fragments\":%d,\"nodes\":%"
      "d,"
      "\"unstable_steps\":%lld,\"watchdog_trips\":%lld,\"reconnects\":%lld,\"reconnect_gap_ms\":%."
      "3f,"
      "\"body_divisor\":%lld,\"body_steps\":%lld,\"body_missed\":%lld,\"body_landed\":%lld,"
      "\"body_catch_up\":%s,\"body_ticks_mean\":%.3f,\"body_ticks_max\":%lld,"
      "\"phase_shift_us\":%.1f,\"realtime_priority\":%s,\"memory_locked\":%s,"
      "\"dump_frames\":%lld,\"dump_skipped\":%lld}",
      (long long)m.poses_received.load(), (long long)c.applied, (long long)m.superseded.load(),
      (long long)m.commands_received.load(), refused, (long long)m.forces_published,
      (long long)m.dropped_offline, (long long)m.forces_dropped.load(),
      (long long)m.view_dropped.load(), (long long)c.splits_total, fragments, m.core.node_count(),
      (long long)c.unstable, (long long)c.watchdog_trips, (long long)m.link->reconnects(),
      double(m.link->reconnect_gap_ns()) * 1e-6, (long long)m.core.body_divisor(),
      (long long)m.body_steps, (long long)m.body_missed, (long long)m.body_landed,
      m.cfg.body_catch_up ? "true" : "false",
      m.body_steps > 0 ? double(m.body_ticks_total) / double(m.body_steps) : 0.0,
      (long long)m.body_ticks_max, double(m.phase_shift_ns) * 1e-3,
      m.rt_priority.load() ? "true" : "false", m.memory_locked.load() ? "true" : "false",
      (long long)m.dumps_written.load(), (long long)m.dumps_skipped.load());
  return std::string(head) + "\"jitter_us\":" + q(m.jitter) + ",\"tick_us\":" + q(m.work) +
         ",\"step_us\":" + q(m.step) + ",\"body_step_us\":" + q(m.body_work) +
         ",\"mailbox_us\":" + q(m.mailbox) + ",\"pose_age_us\":" + q(m.pose_age) +
         ",\"pose_to_publish_us\":" + q(m.pose_to_publish) + "," + tail;
}

int run_realtime(const Scene& scene, const Options& options) {
  Config cfg;
  cfg.rate_hz = options.rate_hz;
  cfg.deterministic = options.deterministic;
  cfg.device_clock = options.device_clock;
  cfg.multirate = options.multirate;
  std::string error;
  if (cfg.deterministic && cfg.device_clock) {
    std::fprintf(stderr,
                 "softbreak-server: --deterministic has no clock; it cannot take --clock device\n");
    return 2;
  }
  if (!load_config(options.scene_path, cfg, error)) {
    std::fprintf(stderr, "softbreak-server: %s\n", error.c_str());
    return 2;
  }
  if (options.multirate) cfg.multirate = true;  // the flags win over the scene's keys
  if (options.body_divisor > 0) cfg.body_divisor = options.body_divisor;
  if (options.body_catch_up) cfg.body_catch_up = true;
  std::string url = options.lcm_url;
  if (url.empty() && std::getenv("LCM_DEFAULT_URL")) url = std::getenv("LCM_DEFAULT_URL");
  if (url.empty()) {
    std::fprintf(
        stderr,
        "softbreak-server: real-time mode needs --lcm-url URL (e.g. "
        "tcpq://127.0.0.1:7700 with softbreak-hub) or LCM_DEFAULT_URL; or use --offline\n");
    return 2;
  }
  // SIGINT/SIGTERM are taken by sigtimedwait below; the threads inherit the blocked mask.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  Server server;
  if (!server.init(scene, cfg, url, nullptr, error) ||
      (!options.dump_dir.empty() && !server.enable_dumps(options, error)) || !server.start(error)) {
    std::fprintf(stderr, "softbreak-server: %s\n", error.c_str());
    return 2;
  }
  std::fprintf(stderr,
               "softbreak-server: scene %s, %zu tool(s), %s at %g Hz (world dt %g s, the scene's "
               "%g s replaced; %d substep(s)), LCM %s\n",
               scene.name.c_str(), scene.tools.size(),
               cfg.deterministic  ? "one tick per pose"
               : cfg.device_clock ? "device-clocked steps (clock fallback)"
               : cfg.multirate    ? "multirate (body steps on their own thread)"
                                  : "fixed rate",
               cfg.rate_hz, 1.0 / cfg.rate_hz, scene.world.dt, scene.world.substeps, url.c_str());
  while (!server.finished()) {
    const timespec wait = {0, 100000000};
    const int sig = sigtimedwait(&set, nullptr, &wait);
    if (sig == SIGINT || sig == SIGTERM) server.request_stop();
  }
  server.join();
  std::printf("%s\n", server.summary_json().c_str());
  std::fflush(stdout);
  return 0;
}

}  // namespace sbs::rt
