#include "realtime/core.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace sbs::rt {

const char* refusal_name(int refusal) {
  switch (refusal) {
    case kRefuseNotFinite:
      return "not_finite";
    case kRefuseNotUnit:
      return "not_unit_quaternion";
    case kRefuseTooFast:
      return "too_fast";
    case kRefuseUnknownTool:
      return "unknown_tool";
    case kRefuseMalformedPose:
      return "malformed_pose";
    case kRefuseMalformedCommand:
      return "malformed_command";
    case kRefuseUnknownCommand:
      return "unknown_command";
    default:
      return "unknown";
  }
}

int check_pose(const Pose& p, int tool_count, double quaternion_tolerance) {
  if (p.tool < 0 || p.tool >= tool_count) return kRefuseUnknownTool;
  double q2 = 0;
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(p.position[i])) return kRefuseNotFinite;
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(p.orientation[i])) return kRefuseNotFinite;
    q2 += p.orientation[i] * p.orientation[i];
  }
  if (!(std::fabs(std::sqrt(q2) - 1.0) <= quaternion_tolerance)) return kRefuseNotUnit;
  return -1;
}

namespace {
double dot(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
}  // namespace

int JumpGate::offer(const double p[3], int64_t now_ns, bool* place) {
  // The allowance grows with the time since the last pose that passed (at least one period).
  const bool fresh = !ever_ || now_ns - passed_ns_ > watchdog_ns_;
  if (!fresh) {
    const double d[3] = {p[0] - position_[0], p[1] - position_[1], p[2] - position_[2]};
    const int64_t elapsed = std::max(period_ns_, now_ns - passed_ns_);
    if (std::sqrt(dot(d, d)) > max_speed_ * double(elapsed) * 1e-9) return kRefuseTooFast;
  }
  std::memcpy(position_, p, sizeof position_);
  passed_ns_ = now_ns;
  ever_ = true;
  *place = fresh;
  return -1;
}

void Limiter::apply(const double in[3], double out[3], bool* clamped, bool* limited) {
  double v[3] = {in[0], in[1], in[2]};
  double m = std::sqrt(dot(v, v));
  if (!std::isfinite(m)) {  // the last line of defence: never a NaN or infinity to a device
    v[0] = v[1] = v[2] = m = 0;
    *clamped = true;
  }
  if (m > max_magnitude_) {
    for (double& c : v) c *= max_magnitude_ / m;
    *clamped = true;
  }
  if (max_step_ > 0) {
    // The nearest point r of the segment [0, last]: getting there is a fall, and free.
    const double l2 = dot(last_, last_);
    const double s = l2 > 0 ? std::clamp(dot(v, last_) / l2, 0.0, 1.0) : 0.0;
    const double r[3] = {s * last_[0], s * last_[1], s * last_[2]};
    const double d[3] = {v[0] - r[0], v[1] - r[1], v[2] - r[2]};
    const double dm = std::sqrt(dot(d, d));
    if (dm > max_step_) {
      for (int i = 0; i < 3; ++i) v[i] = r[i] + d[i] * (max_step_ / dm);
      *limited = true;
    }
  }
  for (int i = 0; i < 3; ++i) out[i] = last_[i] = v[i];
}

bool PassivityPort::apply(double f[3], const double v[3], double dt, bool control, double max_force,
                          bool* clamped) {
  bool acted = false;
  const double v2 = dot(v, v);
  const double next = energy_ - dot(f, v) * dt;
  if (control && next < 0 && v2 > 1e-18) {
    // Hannaford & Ryu 2002, eq. 12 (impedance causality): the damping that dissipates -E now.
    const double alpha = -next / (dt * v2);
    for (int i = 0; i < 3; ++i) f[i] -= alpha * v[i];
    const double m = std::sqrt(dot(f, f));
    if (m > max_force) {
      for (int i = 0; i < 3; ++i) f[i] *= max_force / m;
      *clamped = true;
    }
    acted = true;
  }
  energy_ -= dot(f, v) * dt;
  return acted;
}

void ContactModel::force_at(const double x[3], double f[3]) const {
  const double d[3] = {x[0] - x0[0], x[1] - x0[1], x[2] - x0[2]};
  for (int i = 0; i < 3; ++i)
    f[i] = f0[i] - (K[3 * i] * d[0] + K[3 * i + 1] * d[1] + K[3 * i + 2] * d[2]);
  if (dot(f, f0) <= 0) f[0] = f[1] = f[2] = 0;  // one-sided: a contact pushes, never pulls
}

double ModelBlend::weight() const {
  // 1 / N at the landing tick, 1 after N ticks: the landing moves the output by 1 / N of the
  // difference between the models.
  return std::min(1.0, double(since_ + 1) / double(blend_ticks_));
}

void ModelBlend::land(const ContactModel& m, const double x[3], int64_t blend_ticks) {
  ++landings_;
  if (blend_ticks > 0) blend_ticks_ = blend_ticks;
  if (m.contacts == 0) {  // contact lost: zero at once, as at full rate
    from_ = to_ = m;
    since_ = blend_ticks_;
    return;
  }
  // The blend in progress, frozen at x, becomes the model the new one blends from: its force
  // there, and the blended stiffness and torque (a blend of two linear models is linear).
  const double s = since_ >= blend_ticks_ ? 1.0 : double(since_) / double(blend_ticks_);
  ContactModel now;
  double fa[3], fb[3];
  from_.force_at(x, fa);
  to_.force_at(x, fb);
  for (int i = 0; i < 3; ++i) {
    now.f0[i] = (1 - s) * fa[i] + s * fb[i];
    now.torque[i] = (1 - s) * from_.torque[i] + s * to_.torque[i];
    now.x0[i] = x[i];
  }
  for (int i = 0; i < 9; ++i) now.K[i] = (1 - s) * from_.K[i] + s * to_.K[i];
  now.contacts = to_.contacts;
  from_ = now;
  to_ = m;
  if (hold_only_) {
    for (double& k : to_.K) k = 0;
    for (double& k : from_.K) k = 0;
  }
  since_ = 0;
}

void ModelBlend::render(const double x[3], double f[3], double torque[3]) {
  const double s = weight();
  double fa[3], fb[3];
  from_.force_at(x, fa);
  to_.force_at(x, fb);
  for (int i = 0; i < 3; ++i) {
    f[i] = (1 - s) * fa[i] + s * fb[i];
    torque[i] = (1 - s) * from_.torque[i] + s * to_.torque[i];
  }
  if (since_ < blend_ticks_) ++since_;
}

Core::~Core() {
  sb_world_destroy(world_);
}

bool Core::init(const Scene& scene, const Config& cfg, int64_t now_ns, std::string& error) {
  if (scene.tools.empty()) {
    error = "scene " + scene.name + " has no tools: the real-time server needs at least one";
    return false;
  }
  if (scene.tools.size() > size_t(kMaxTools)) {
    error = "scene " + scene.name + " has " + std::to_string(scene.tools.size()) +
            " tools; the real-time server takes at most " + std::to_string(kMaxTools);
    return false;
  }
  // One tick advances the world by the tick period, so simulated time keeps up with the wall.
  Scene s = scene;
  divisor_ = cfg.multirate ? int64_t(cfg.body_divisor) : 0;
  // Multirate: a body step covers body_divisor ticks.
  s.world.dt = double(std::max<int64_t>(divisor_, 1)) / cfg.rate_hz;
  std::vector<int32_t> ids;
  if (!build_world(s, &world_, ids, error)) return false;
  period_ns_ = int64_t(std::llround(1e9 / cfg.rate_hz));
  watchdog_ns_ = int64_t(std::llround(cfg.watchdog * 1e9));
  max_speed_ = cfg.max_tool_speed;
  max_force_ = cfg.max_force;
  coupling_k_ = cfg.coupling_stiffness;
  coupling_b_ = cfg.coupling_damping;
  coupling_m_ = cfg.coupling_mass;
  passivity_control_ = cfg.passivity_control;
  ramp_ticks_ = int64_t(std::llround(cfg.ramp_down * cfg.rate_hz));
  tools_.assign(ids.size(), Tool());
  for (size_t i = 0; i < ids.size(); ++i) {
    Tool& t = tools_[i];
    t.id = ids[i];
    sb_tool_get_def(world_, t.id, &t.def);
    t.pose = t.world_pose = t.def.pose;
    t.accepted_ns = now_ns;
    t.gate.configure(max_speed_, period_ns_, watchdog_ns_);
    t.force.configure(cfg.max_force, cfg.max_force_rate / cfg.rate_hz);
    t.torque.configure(cfg.max_torque, cfg.max_torque_rate / cfg.rate_hz);
    t.blend.configure(divisor_, cfg.multirate_hold);
  }
  max_model_k_ = cfg.max_model_stiffness;
  rate_hz_ = cfg.rate_hz;
  body_ticks_ = std::max<int64_t>(divisor_, 1);
  sb_counts c;
  sb_world_get_counts(world_, &c);
  nodes_ = landed_nodes_ = c.nodes;
  capacity_nodes_ = c.capacity_nodes;
  tets_ = c.tets;
  capacity_tets_ = c.capacity_tets;
  scratch_.assign(size_t(3 * capacity_nodes_), 0.0);
  return true;
}

int Core::offer_pose(const Pose& p, int64_t now_ns, bool gated) {
  Tool& t = tools_[size_t(p.tool)];
  bool place = p.place;
  if (!gated) {
    if (t.gate.offer(p.position, now_ns, &place) >= 0) {
      ++counters_.too_fast;
      return kRefuseTooFast;
    }
  }
  // A tool's first pose, and the first after the watchdog tripped, have no recent reading of
  // the device to be compared with: they are placed there, not swept (the path in between is
  // unknown; sweeping it would drag the body along, and a refused far pose would otherwise lock
  // the tool out until the device came back to it).
  place = place || !t.ever_accepted || now_ns - t.accepted_ns > watchdog_ns_;
  sb_pose pose;
  std::memcpy(pose.position, p.position, sizeof pose.position);
  std::memcpy(pose.orientation, p.orientation, sizeof pose.orientation);
  if (multirate() && (!coupled() || place)) {
    // The body step moves the world's tool (this may be another thread than the world's).
    t.world_pose = pose;
    if (place) ++t.place_seq;
  } else if (!coupled() || place) {
    // Coupled, a placed pose puts the simulated tool there at rest too; otherwise the tick
    // moves it through the coupling.
    const sb_status st =
        place ? sb_tool_place(world_, t.id, &pose) : sb_tool_set_pose(world_, t.id, &pose);
    if (st != SB_OK) {  // check_pose ran: not expected
      ++counters_.too_fast;
      return kRefuseTooFast;
    }
    t.world_pose = pose;
  }
  if (place) {
    for (int i = 0; i < 3; ++i) t.tool_v[i] = t.body_force[i] = 0;
    t.have_prev = false;  // a placement is not a motion of the device
  }
  t.pose = pose;
  t.ever_accepted = true;
  t.accepted_ns = now_ns;
  t.out.pose_source = p.source;
  t.out.pose_seq = p.seq;
  t.out.pose_utime = p.utime;
  t.out.pose_recv_ns = p.recv_ns;
  ++counters_.applied;
  return -1;
}

void Core::set_paused(bool paused) {
  paused_ = paused;
}

void Core::begin_stop() {
  stopping_ = true;
}

// Virtual coupling (Adams & Hannaford 1999): the simulated tool, of mass m, hangs on a spring k
// and damper b from the device, and the body pushes it with the force of the last step. The
// spring-damper is integrated implicitly (backward Euler), so the coupling alone is stable for
// any k and b; the body's force enters explicitly.
void Core::couple(Tool& t, bool move_world_tool) {
  const double dt = double(period_ns_) * 1e-9;
  const double k = coupling_k_, b = coupling_b_, m = coupling_m_;
  double* x = t.world_pose.position;
  const double* xd = t.pose.position;
  const double denom = m / dt + k * dt + b;
  for (int i = 0; i < 3; ++i) {
    t.tool_v[i] =
        (m * t.tool_v[i] / dt + t.body_force[i] + k * (xd[i] - x[i]) + b * t.device_v[i]) / denom;
    x[i] += dt * t.tool_v[i];
  }
  std::memcpy(t.world_pose.orientation, t.pose.orientation, sizeof t.world_pose.orientation);
  if (move_world_tool) sb_tool_set_pose(world_, t.id, &t.world_pose);
}

void Core::ramp(Tool& t, int8_t state) {
  ToolOut& o = t.out;
  if (t.ramp_tick < 0) {
    std::memcpy(t.ramp_force, o.force, sizeof o.force);
    std::memcpy(t.ramp_torque, o.torque, sizeof o.torque);
    t.ramp_tick = 0;
  }
  ++t.ramp_tick;
  const double s =
      ramp_ticks_ > 0 ? std::max(0.0, 1.0 - double(t.ramp_tick) / double(ramp_ticks_)) : 0.0;
  for (int i = 0; i < 3; ++i) {
    o.force[i] = s * t.ramp_force[i];
    o.torque[i] = s * t.ramp_torque[i];
  }
  t.force.set_last(o.force);  // a resume rises from here within the bound
  t.torque.set_last(o.torque);
  o.state = state;
}

sb_world* Core::swap_world(sb_world* fresh) {
  sb_world* old = world_;
  world_ = fresh;
  // The tools stay where the devices are, placed (not swept from the scene's start poses), and
  // the force limiters keep their last outputs, so the rendered force moves from the old
  // world's to the new one's within the rate bound.
  for (Tool& t : tools_) {
    sb_tool_place(world_, t.id, &t.world_pose);
    for (int i = 0; i < 3; ++i) t.tool_v[i] = t.body_force[i] = 0;
  }
  sb_counts c;
  sb_world_get_counts(world_, &c);
  nodes_ = c.nodes;
  tets_ = c.tets;  // (cuts add tets: sb_world_cut_plane, a blade, fracture_cuts)
  counters_.splits_total = body_splits_ = 0;
  span_ = FractureSpan();
  inflight_valid_ = false;  // multirate: a step of the old world does not land
  ++topology_version_;
  return old;
}

void Core::device_velocities() {
  const double dt = double(period_ns_) * 1e-9;
  for (Tool& t : tools_) {  // the device's velocity over the last tick (passivity, coupling)
    for (int i = 0; i < 3; ++i) {
      t.device_v[i] = t.have_prev ? (t.pose.position[i] - t.device_prev[i]) / dt : 0.0;
      t.device_prev[i] = t.pose.position[i];
    }
    t.have_prev = t.ever_accepted;
  }
}

bool Core::tick(int64_t now_ns) {
  if (multirate()) {
    // Deterministic multirate: the body step started at a body tick lands at the next one,
    // a body period later, as a body thread that takes the whole period would hand it over.
    if (!paused_ && !stopping_ && ticks_ % divisor_ == 0) {
      if (inflight_valid_) land(inflight_);
      BodyInput in;
      body_input(in);
      body_step(in, inflight_);
      inflight_valid_ = true;
    }
    render_tick(now_ns);
    return inflight_.stable;
  }
  device_velocities();
  bool stable = true;
  if (!paused_ && !stopping_) {
    if (coupled())
      for (Tool& t : tools_)
        if (t.ever_accepted && now_ns - t.accepted_ns <= watchdog_ns_) couple(t, true);
    const int32_t before = nodes_;
    if (sb_world_step(world_, 1) != SB_OK) {
      ++counters_.unstable;  // the library rolled the step back; the world is as it was
      stable = false;
      // The tools are still where the refused step started: placing them at their poses keeps
      // the next step from sweeping the same path and failing the same way, tick after tick.
      for (Tool& t : tools_) {
        sb_tool_place(world_, t.id, &t.world_pose);
        for (int i = 0; i < 3; ++i) t.tool_v[i] = 0;
      }
    }
    note_splits(before, ticks_);
  }
  outputs(now_ns, stable);
  return stable;
}

void Core::note_splits(int32_t before, int64_t tick) {
  sb_step_events ev;
  sb_world_get_events(world_, &ev);
  if (ev.splits <= 0 && ev.tets_cut <= 0) return;
  sb_counts c;
  sb_world_get_counts(world_, &c);
  nodes_ = c.nodes;
  tets_ = c.tets;  // (cuts add tets: sb_world_cut_plane, a blade, fracture_cuts)
  if (span_.splits == 0) {
    span_.tick_first = tick;
    span_.first_new_node = before;
  }
  span_.splits += ev.splits;
  span_.tick_last = tick;
  body_splits_ += ev.splits;
  if (!multirate()) counters_.splits_total = body_splits_;  // else land() hands it over
  ++topology_version_;
}

void Core::body_input(BodyInput& in) const {
  in.tools = tool_count();
  in.tick = ticks_;
  for (int i = 0; i < in.tools; ++i) {
    in.pose[i] = tools_[size_t(i)].world_pose;
    in.place_seq[i] = tools_[size_t(i)].place_seq;
  }
}

void Core::body_step(const BodyInput& in, BodyResult& out) {
  const int64_t ticks = in.ticks > 0 ? in.ticks : divisor_;
  if (ticks != body_ticks_) {  // catching up: this step covers the time the last one took
    sb_world_def def;
    sb_world_get_def(world_, &def);
    def.dt = double(ticks) / rate_hz_;
    if (sb_world_set_def(world_, &def) == SB_OK) body_ticks_ = ticks;
  }
  out.ticks = int32_t(body_ticks_);
  for (int i = 0; i < in.tools; ++i) {
    Tool& t = tools_[size_t(i)];
    if (in.place_seq[i] != t.body_place_seq) {
      sb_tool_place(world_, t.id, &in.pose[i]);
      t.body_place_seq = in.place_seq[i];
    } else {
      sb_tool_set_pose(world_, t.id, &in.pose[i]);
    }
  }
  const int32_t before = nodes_;
  out.stable = sb_world_step(world_, 1) == SB_OK;
  if (!out.stable) {
    ++body_unstable_;
    for (int i = 0; i < in.tools; ++i) sb_tool_place(world_, tools_[size_t(i)].id, &in.pose[i]);
  }
  note_splits(before, in.tick);
  for (int i = 0; i < in.tools; ++i) {
    ContactModel& m = out.model[i];
    const int32_t id = tools_[size_t(i)].id;
    sb_tool_get_wrench(world_, id, m.f0, m.torque, &m.contacts);
    std::memcpy(m.x0, in.pose[i].position, sizeof m.x0);
    if (m.contacts == 0 || sb_tool_get_contact_stiffness(world_, id, m.K) != SB_OK)
      for (double& k : m.K) k = 0;
    // The tick renders at most max_model_k_: the trace bounds K's largest eigenvalue (K >= 0).
    const double trace = m.K[0] + m.K[4] + m.K[8];
    if (trace > max_model_k_)
      for (double& k : m.K) k *= max_model_k_ / trace;
  }
  out.splits_total = body_splits_;
  out.unstable = body_unstable_;
  out.nodes = nodes_;
  out.topology_version = topology_version_;
}

void Core::land(const BodyResult& r) {
  counters_.splits_total = r.splits_total;
  counters_.unstable = r.unstable;
  landed_nodes_ = r.nodes;
  if (!r.stable) return;  // a refused step made no new model: the old one goes on
  for (int i = 0; i < tool_count(); ++i) {
    Tool& t = tools_[size_t(i)];
    t.blend.land(r.model[i], t.world_pose.position, r.ticks);
  }
}

void Core::render_tick(int64_t now_ns) {
  device_velocities();
  if (!paused_ && !stopping_ && coupled())
    for (Tool& t : tools_)
      if (t.ever_accepted && now_ns - t.accepted_ns <= watchdog_ns_) couple(t, false);
  outputs(now_ns, true);
}

sb_world* Core::swap_world_body(sb_world* fresh, const BodyInput& in) {
  sb_world* old = world_;
  world_ = fresh;
  for (int i = 0; i < in.tools; ++i) sb_tool_place(world_, tools_[size_t(i)].id, &in.pose[i]);
  sb_counts c;
  sb_world_get_counts(world_, &c);
  nodes_ = c.nodes;
  tets_ = c.tets;  // (cuts add tets: sb_world_cut_plane, a blade, fracture_cuts)
  body_splits_ = 0;
  span_ = FractureSpan();
  ++topology_version_;
  return old;
}

void Core::outputs(int64_t now_ns, bool stable) {
  const double dt = double(period_ns_) * 1e-9;
  for (Tool& t : tools_) {
    ToolOut& o = t.out;
    const bool starved = !t.ever_accepted || now_ns - t.accepted_ns > watchdog_ns_;
    if (starved && o.state == kStateRunning) ++counters_.watchdog_trips;
    o.clamped = o.limited = false;
    double f[3] = {0, 0, 0}, tq[3] = {0, 0, 0};
    if (multirate()) {
      // The local model at the (simulated) tool's position now.
      t.blend.render(t.world_pose.position, f, tq);
      o.contacts = t.blend.newest().contacts;
    } else {
      sb_tool_get_wrench(world_, t.id, f, tq, &o.contacts);
    }
    if (stable) std::memcpy(t.body_force, f, sizeof t.body_force);
    bool control = false;
    if (starved) {
      // Safety first: no ramp, the device lets go at once.
      t.force.zero();
      t.torque.zero();
      for (int i = 0; i < 3; ++i) o.force[i] = o.torque[i] = 0;
      o.state = paused_ ? kStatePaused : kStateWatchdog;
      t.ramp_tick = -1;
    } else if (paused_ || stopping_) {
      ramp(t, stopping_ ? kStateStopping : kStatePaused);
    } else if (!stable) {
      // A refused step made no new force (the library kept the last step's wrench): the device
      // holds what it rendered last, rather than dropping to zero and back on each refusal.
      o.state = kStateRunning;
    } else {
      if (coupled()) {
        // The coupling's force on the device: the spring-damper pulls it toward the tool.
        for (int i = 0; i < 3; ++i)
          f[i] = coupling_k_ * (t.world_pose.position[i] - t.pose.position[i]) +
                 coupling_b_ * (t.tool_v[i] - t.device_v[i]);
      }
      t.force.apply(f, o.force, &o.clamped, &o.limited);
      t.torque.apply(tq, o.torque, &o.clamped, &o.limited);
      o.state = kStateRunning;
      t.ramp_tick = -1;
      control = passivity_control_;
    }
    if (t.port.apply(o.force, t.device_v, dt, control, max_force_, &o.clamped)) {
      ++counters_.passivity_corrections;
      t.force.set_last(o.force);
    }
  }
  ++ticks_;
}

void Core::stop_outputs() {
  for (Tool& t : tools_) {
    t.force.zero();
    t.torque.zero();
    ToolOut& o = t.out;
    for (int i = 0; i < 3; ++i) o.force[i] = o.torque[i] = 0;
    o.clamped = o.limited = false;
    o.state = kStateStopped;
  }
}

FractureSpan Core::take_fracture() {
  const FractureSpan s = span_;
  span_ = FractureSpan();
  return s;
}

int32_t Core::copy_positions(float* out3) {
  sb_world_get_positions(world_, scratch_.data(), capacity_nodes_);
  for (int32_t i = 0; i < 3 * nodes_; ++i) out3[i] = float(scratch_[size_t(i)]);
  return nodes_;
}

void Core::copy_tets(int32_t* out4) const {
  sb_world_get_tets(world_, out4, tets_);
}

void Core::copy_outer_faces(uint8_t* out) const {
  sb_world_get_tet_outer_faces(world_, out, tets_);
}

void Core::tool_pose(int tool, float position[3], float orientation[4]) const {
  const sb_pose& p = tools_[size_t(tool)].world_pose;  // the simulated tool
  for (int i = 0; i < 3; ++i) position[i] = float(p.position[i]);
  for (int i = 0; i < 4; ++i) orientation[i] = float(p.orientation[i]);
}

}  // namespace sbs::rt
