// The server's simulation core, shared by the fixed-rate, device-clocked, multirate and
// deterministic loops: the world, per-tool safety state (jump test, watchdog, force clamp and
// bounded rise, ramps), the optional virtual coupling and the passivity observer and controller,
// the multirate contact models, and the copies the outputs need. No threads, no I/O, and no
// allocation after init(). In multirate real time two threads share it: the body thread calls
// body_step, swap_world_body, copy_positions, copy_tets, take_fracture and world(); the tick
// loop everything else but tick() (the state each side writes is its own; they exchange only
// BodyInput and BodyResult, by copy).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "realtime/config.hpp"
#include "scene.hpp"
#include "softbreak/softbreak.h"

namespace sbs::rt {

constexpr int kMaxTools = 16;

// Why a message was refused; counted per reason and reported by name in the status.
enum Refusal : int {
  kRefuseNotFinite = 0,     // a pose with NaN or infinity
  kRefuseNotUnit,           // orientation is not a unit quaternion (within the tolerance)
  kRefuseTooFast,           // the pose jumps farther than max_tool_speed allows
  kRefuseUnknownTool,       // tool index not in the scene
  kRefuseMalformedPose,     // bytes on the pose channel that do not decode as tool_pose_t
  kRefuseMalformedCommand,  // bytes on the command channel that do not decode as command_t
  kRefuseUnknownCommand,    // a command_t with an unknown command code
  kRefusalCount
};
const char* refusal_name(int refusal);

// Matches tool_force_t.STATE_*.
enum ToolState : int8_t {
  kStateRunning = 0,
  kStateWatchdog = 1,
  kStatePaused = 2,
  kStateStopped = 3,
  kStateStopping = 4
};

struct Pose {
  int32_t source = 0;  // the client's id, echoed back
  int32_t tool = 0;
  int64_t seq = -1;
  int64_t utime = 0;  // the client's stamp, echoed back
  double position[3] = {0, 0, 0};
  double orientation[4] = {1, 0, 0, 0};
  int64_t recv_ns = 0;  // server CLOCK_MONOTONIC time of arrival (latency telemetry)
  bool place = false;   // the jump gate found no recent pose: place the tool, do not sweep it
};

// The jump test of one tool: a pose farther from the last one that passed than max_speed allows
// over the time since then (at least one period) is refused. A first pose, and one after a
// silence longer than the watchdog, pass from anywhere with *place set: there is no recent
// reading to compare with, and the path in between is unknown. The real-time loops run it on the
// I/O thread before the mailbox, so a refused pose never replaces a good one there.
class JumpGate {
 public:
  void configure(double max_speed, int64_t period_ns, int64_t watchdog_ns) {
    max_speed_ = max_speed;
    period_ns_ = period_ns;
    watchdog_ns_ = watchdog_ns;
  }
  // -1 when the pose passes (it becomes the reference), else kRefuseTooFast.
  int offer(const double position[3], int64_t now_ns, bool* place);

 private:
  double max_speed_ = 0;
  int64_t period_ns_ = 1000000, watchdog_ns_ = 50000000;
  bool ever_ = false;
  int64_t passed_ns_ = 0;
  double position_[3] = {0, 0, 0};
};

// The checks that need no state: finite numbers, unit quaternion, a tool of the scene.
// Returns -1 when the pose passes, else the Refusal.
int check_pose(const Pose& pose, int tool_count, double quaternion_tolerance);

// Clamps a vector's magnitude, then bounds its rises and reversals (max_step <= 0: no bound), so
// a fracture cannot make the rendered force jump. A fall is not bounded: the output may move
// freely toward zero along the last output (to any point of the segment from it to zero), and
// only the part of the change beyond the nearest point of that segment is bounded to max_step a
// tick. So the force drops to what the physics says at once (0 the tick contact is lost), while
// a rise, a turn or a reversal past zero moves at the bounded rate.
class Limiter {
 public:
  void configure(double max_magnitude, double max_step) {
    max_magnitude_ = max_magnitude;
    max_step_ = max_step;
  }
  void apply(const double in[3], double out[3], bool* clamped, bool* limited);
  void zero() { last_[0] = last_[1] = last_[2] = 0; }
  void set_last(const double v[3]) { last_[0] = v[0], last_[1] = v[1], last_[2] = v[2]; }
  const double* last() const { return last_; }

 private:
  double max_magnitude_ = 0, max_step_ = 0;
  double last_[3] = {0, 0, 0};
};

// The passivity observer of one device port (Hannaford & Ryu 2002, eq. 9 and 12): the energy
// the operator has put into the simulation, E(n) = E(n-1) - f(n).v(n) dt with f the force on the
// device and v the device's velocity; E < 0 means the simulation gave out energy it never
// received (it was active). With the controller on, when E would go negative a damping
// alpha = -E / (dt |v|^2) is added to the force (f - alpha v), which brings E back to zero.
class PassivityPort {
 public:
  // Returns true if the controller acted. f is changed in place; max_force clamps the result.
  bool apply(double f[3], const double v[3], double dt, bool control, double max_force,
             bool* clamped);
  double energy() const { return energy_; }
  void reset() { energy_ = 0; }

 private:
  double energy_ = 0;
};

// The contact of one tool as a body step left it, for rendering at the tick rate between
// body steps (multirate): the force f0 and torque the step computed with the tool at x0, and
// the contact's stiffness K (sb_tool_get_contact_stiffness), so that near x0 the force is
// f0 - K (x - x0) (Cavusoglu & Tendick 2000's local linear model).
struct ContactModel {
  double f0[3] = {0, 0, 0}, torque[3] = {0, 0, 0};
  double x0[3] = {0, 0, 0};
  double K[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  int32_t contacts = 0;
  // The force at x: f0 - K (x - x0), or 0 where that would pull the tool (f . f0 <= 0: the
  // model's own loss of contact, the contact being one-sided).
  void force_at(const double x[3], double f[3]) const;
};

// Rendering from the newest body step's model at every tick. A new model does not replace the
// old one at once: over the body period (blend_ticks) the output moves from the old model's
// force to the new one's, both evaluated at the tool's current position, so a body step landing
// makes no jump (Courtecuisse et al. 2015 interpolate their constraint forces between
// simulation steps the same way). A model without contacts lands at once: contact lost is zero
// force that tick, as at full rate. With hold_only the model's stiffness is ignored (zero-order
// hold, blended the same way), for comparison.
class ModelBlend {
 public:
  void configure(int64_t blend_ticks, bool hold_only) {
    blend_ticks_ = blend_ticks < 1 ? 1 : blend_ticks;
    hold_only_ = hold_only;
  }
  // A new body step's model, landing with the tool at x.
  // blend_ticks > 0: the blend's length from now on (the body period that step covered).
  void land(const ContactModel& m, const double x[3], int64_t blend_ticks = 0);
  // The force and torque to render with the tool at x; advances the blend by one tick.
  void render(const double x[3], double f[3], double torque[3]);
  const ContactModel& newest() const { return to_; }
  int64_t landings() const { return landings_; }

 private:
  double weight() const;
  ContactModel from_, to_;
  int64_t blend_ticks_ = 1, since_ = 0, landings_ = 0;
  bool hold_only_ = false;
};

struct ToolOut {
  int32_t pose_source = -1;
  int64_t pose_seq = -1;  // the pose this force answers
  int64_t pose_utime = 0;
  int64_t pose_recv_ns = 0;
  double force[3] = {0, 0, 0};
  double torque[3] = {0, 0, 0};
  int32_t contacts = 0;
  bool clamped = false, limited = false;
  int8_t state = kStateWatchdog;
};

// Splits gathered since the outputs last took them.
struct FractureSpan {
  int32_t splits = 0;
  int64_t tick_first = 0, tick_last = 0;
  int32_t first_new_node = 0;  // node count before the first of these splits
};

class Core {
 public:
  Core() = default;
  Core(const Core&) = delete;
  Core& operator=(const Core&) = delete;
  ~Core();

  // Builds the world of the scene; the tick period is 1 / cfg.rate_hz (the scene's dt is
  // replaced, its substeps kept). now_ns is the time the tools' jump allowance counts from.
  bool init(const Scene& scene, const Config& cfg, int64_t now_ns, std::string& error);

  int tool_count() const { return int(tools_.size()); }
  int64_t period_ns() const { return period_ns_; }

  // Offers a pose that passed check_pose; returns -1 when it is accepted (the next tick moves the
  // tool there), kRefuseTooFast when it jumps too far for the time since the last accepted one.
  // gated: the caller ran the tool's jump gate already (the I/O thread); the pose is taken.
  int offer_pose(const Pose& pose, int64_t now_ns, bool gated = false);

  // Paused: no steps; the force ramps to zero over ramp_ticks() (then zero) in state PAUSED.
  void set_paused(bool paused);
  bool paused() const { return paused_; }
  // Shutting down: no steps; the force ramps to zero over ramp_ticks() in state STOPPING.
  void begin_stop();
  int64_t ramp_ticks() const { return ramp_ticks_; }
  bool coupled() const { return coupling_k_ > 0; }
  double passivity_energy(int tool) const { return tools_[size_t(tool)].port.energy(); }

  // Replaces the world by a freshly built one of the same scene (reset) and returns the old one,
  // for the caller to destroy off the loop. Tools are moved to their last accepted poses.
  sb_world* swap_world(sb_world* fresh);

  // One tick at time now_ns: steps by the period unless paused, reads the wrenches and applies
  // the safety stage. Multirate (one thread: tests, replay): every body_divisor() ticks the body
  // step started a body period before lands and the next one is taken; each tick renders. Returns
  // false if the step was unstable (rolled back by the library); the outputs then hold their last
  // forces (the step made none) and the tools are placed.
  bool tick(int64_t now_ns);

  // Every tool's output set to zero with state kStateStopped (the shutdown message).
  void stop_outputs();

  const ToolOut& out(int tool) const { return tools_[size_t(tool)].out; }
  bool watchdog(int tool) const { return tools_[size_t(tool)].out.state == kStateWatchdog; }
  int64_t ticks() const { return ticks_; }
  int32_t topology_version() const { return topology_version_; }
  // Multirate: as of the last body step landed (the tick side's view; nodes_ is the body's).
  int32_t node_count() const { return multirate() ? landed_nodes_ : nodes_; }
  int32_t node_capacity() const { return capacity_nodes_; }
  int32_t tet_count() const { return tets_; }
  int32_t tet_capacity() const { return capacity_tets_; }  // room for tets, cut copies included
  const sb_world* world() const { return world_; }
  const sb_tool_def& tool_def(int tool) const { return tools_[size_t(tool)].def; }

  // Takes the splits gathered since the last call (splits == 0: none).
  FractureSpan take_fracture();

  // Copies for the outputs into caller buffers sized from node_capacity() and tet_count().
  int32_t copy_positions(float* out3);  // returns the node count
  void copy_tets(int32_t* out4) const;
  void copy_outer_faces(uint8_t* out) const;  // per tet, its outer-face bits (tet_count())
  void tool_pose(int tool, float position[3], float orientation[4]) const;

  // --- multirate (Config::multirate): the body steps every body_divisor() ticks, by that many
  // periods, and each tick renders from the contact model of the newest body step ---
  // What the body step needs of the tick side: where each tool is, and whether to place it.
  struct BodyInput {
    int32_t tools = 0;
    int64_t tick = 0;   // the tick it was taken at (fracture spans)
    int32_t ticks = 0;  // periods the step is to cover (0: body_divisor())
    sb_pose pose[kMaxTools];
    int64_t place_seq[kMaxTools] = {};  // a tool whose count moved is placed, not swept
  };
  // What a body step hands back: each tool's contact model and the body's counts.
  struct BodyResult {
    bool stable = true;  // false: the library refused the step; the models are not new
    int32_t ticks = 0;   // periods the step covered
    ContactModel model[kMaxTools];
    int64_t splits_total = 0, unstable = 0;
    int32_t nodes = 0, topology_version = 0;
  };
  bool multirate() const { return divisor_ > 0; }
  int64_t body_divisor() const { return divisor_; }
  // Tick side.
  void body_input(BodyInput& in) const;
  void land(const BodyResult& r);
  // One tick that renders from the models and does not step (the real-time loop's tick, with
  // a body thread stepping): poses, watchdog, safety, ramps as tick().
  void render_tick(int64_t now_ns);
  // Body side: steps the world by the body period with the tools at in's poses.
  void body_step(const BodyInput& in, BodyResult& out);
  const ModelBlend& blend(int tool) const { return tools_[size_t(tool)].blend; }
  // Splits of the world so far, as the thread that steps it counts them (the viewer's count).
  int64_t body_splits() const { return body_splits_; }
  // RESET on the body side: the tools are placed at in's poses.
  sb_world* swap_world_body(sb_world* fresh, const BodyInput& in);

  struct Counters {
    int64_t applied = 0;         // poses that reached the world
    int64_t too_fast = 0;        // refused by the jump test
    int64_t unstable = 0;        // ticks whose step the library rolled back
    int64_t watchdog_trips = 0;  // ok -> tripped transitions
    int64_t splits_total = 0;
    int64_t passivity_corrections = 0;  // ticks the passivity controller added damping
  };
  const Counters& counters() const { return counters_; }

 private:
  struct Tool {
    int32_t id = -1;  // the world's tool id
    sb_tool_def def;
    sb_pose pose;        // last accepted (device) pose (the scene's initial one before any)
    sb_pose world_pose;  // where the world's tool is: pose, or the coupled tool's
    bool ever_accepted = false;
    int64_t accepted_ns = 0;  // time of the last accepted pose, or of init
    JumpGate gate;            // the jump test when the caller did not run one
    Limiter force, torque;
    ToolOut out;
    // virtual coupling: the simulated tool's position and velocity, the body's force on it
    double tool_v[3] = {0, 0, 0};
    double device_v[3] = {0, 0, 0};  // over the last tick
    double body_force[3] = {0, 0, 0};
    // passivity: device position at the last tick, for its velocity
    double device_prev[3] = {0, 0, 0};
    bool have_prev = false;
    PassivityPort port;
    // ramp down (pause, stop): ticks into it (-1: none) and the outputs it started from
    int64_t ramp_tick = -1;
    double ramp_force[3] = {0, 0, 0}, ramp_torque[3] = {0, 0, 0};
    // multirate: the models the tick renders from; placements for the body step
    ModelBlend blend;
    int64_t place_seq = 0;       // tick side: bumped by each placement
    int64_t body_place_seq = 0;  // body side: the last placement it made
  };
  void couple(Tool& t, bool move_world_tool);
  void device_velocities();
  void outputs(int64_t now_ns, bool stable);
  void note_splits(int32_t nodes_before, int64_t tick);
  void ramp(Tool& t, int8_t state);
  sb_world* world_ = nullptr;
  std::vector<Tool> tools_;
  std::vector<double> scratch_;  // 3 x capacity: positions as the library gives them
  int64_t period_ns_ = 1000000;
  int64_t watchdog_ns_ = 50000000;
  double max_speed_ = 0;
  double max_force_ = 10;
  double coupling_k_ = 0, coupling_b_ = 0, coupling_m_ = 0.01;
  bool passivity_control_ = false;
  int64_t ramp_ticks_ = 0;
  bool paused_ = false, stopping_ = false;
  int64_t ticks_ = 0;
  int64_t divisor_ = 0;  // multirate: ticks a body step; 0: a step every tick
  BodyResult inflight_;  // tick(): the body step that lands at the next body tick
  bool inflight_valid_ = false;
  double max_model_k_ = 0;
  double rate_hz_ = 1000;
  int64_t body_ticks_ = 0;  // body side: periods the world's dt is now
  int32_t landed_nodes_ = 0;
  int64_t body_splits_ = 0, body_unstable_ = 0;  // body side's counts (handed over by land())
  int32_t nodes_ = 0, capacity_nodes_ = 0, tets_ = 0, capacity_tets_ = 0;
  int32_t topology_version_ = 0;
  FractureSpan span_;
  Counters counters_;
};

}  // namespace sbs::rt
