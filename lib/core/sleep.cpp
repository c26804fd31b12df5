#include "core/sleep.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>

#include "contact/shapes.hpp"
#include "physics/springs.hpp"
#include "state/nodes.hpp"

namespace sb {

void sleep_wake_all(sb_world* w) {
  for (int32_t i = 0; i < w->topo.node_count; ++i) node_wake(w, i);
  // Sleeping starts over, engaged, its holds counted in steps of the (maybe new) dt.
  w->sleep_suspended = false;
  w->sleep_mode_steps = 0;
  w->sleep_hold = 0;
  // A state set through the C API is in the current buffer only; the pass over the awake set
  // never writes an anchored node, so both buffers must hold it (held still).
  const bool sleeping = w->def.sleep_speed > 0;
  double *x = w->pos(), *xo = w->x[1 - w->cur].data();
  for (int32_t i = 0; i < w->topo.node_count; ++i) {
    if (!w->anchored[size_t(i)]) continue;
    for (int d = 0; d < 3; ++d) {
      xo[3 * i + d] = x[3 * i + d];
      if (sleeping) w->v[0][size_t(3 * i + d)] = w->v[1][size_t(3 * i + d)] = 0;
    }
  }
}

namespace {

// The other end of spring end e (2 s + side).
inline int32_t other_end(const Topology& t, int32_t e) {
  return t.spring_nodes[size_t(e ^ 1)];
}

// A fresh per-step pair of stamps, mark and mark + 1 (cleared once every 2^31 steps).
uint32_t next_mark(sb_world* w) {
  if (w->visit_mark >= UINT32_MAX - 3) {
    for (int32_t i = 0; i < w->topo.node_count; ++i) w->visit[size_t(i)] = 0;
    w->visit_mark = 0;
  }
  w->visit_mark += 2;
  return w->visit_mark;
}

double sleep_margin_of(const sb_world* w) {
  return w->def.sleep_margin > 0 ? w->def.sleep_margin : 2 * w->median_edge;
}

// Whether the last awake pass's lists are still those of the current awake set and topology, so
// that woken nodes can be appended to them (lists_take_woken).
bool lists_current(const sb_world* w) {
  return w->awake_pass && w->gathered_awake == w->awake_version &&
         w->gathered_topology == w->topology_version;
}

}  // namespace

void sleep_find_border(sb_world* w) {
  const Topology& t = w->topo;
  const uint32_t mark = next_mark(w);
  int32_t nb = 0;
  for (int32_t k = 0; k < w->awake_count; ++k) {
    const int32_t a = w->awake[size_t(k)];
    for (int32_t e = t.node_first_end[size_t(a)]; e >= 0; e = t.end_next[size_t(e)]) {
      const int32_t o = other_end(t, e);
      if (w->asleep[size_t(o)] && w->visit[size_t(o)] != mark) {
        w->visit[size_t(o)] = mark;
        w->border_list[size_t(nb++)] = o;
      }
    }
  }
  w->border_count = nb;
}

namespace {
std::atomic<double> g_awake_pass_share{kAwakePassShare};
}  // namespace

double sleep_awake_pass_share(double share) {
  const double before = g_awake_pass_share.load(std::memory_order_relaxed);
  if (share >= 0) g_awake_pass_share.store(share, std::memory_order_relaxed);
  return before;
}

bool sleep_use_awake_pass(const sb_world* w) {
  // Past that share of awake nodes the lists save too little: the pass over every spring and
  // tet is used.
  const double share = g_awake_pass_share.load(std::memory_order_relaxed);
  // (nothing asleep: the lists would hold every spring; a forced share of 1 is the benchmarks'
  // and tests' knob)
  return w->def.sleep_speed > 0 && !w->sleep_suspended &&
         (share >= 1 ||
          (w->sleeping > 0 && double(w->awake_count) < share * double(w->topo.node_count)));
}

namespace {

// The awake pass's lists, gathered again after the awake set or the topology changed
// (O(degree of the awake and border nodes)).
void gather_lists(sb_world* w) {
  const Topology& t = w->topo;
  const uint32_t mark = next_mark(w);
  int32_t* ends = w->active_ends.data();
  int32_t* ids = w->active_ids.data();
  const int32_t* slot = w->awake_slot.data();
  int32_t n = 0, nb = 0, nt = 0;
  uint8_t* state = w->gather_state.data();
  for (int32_t j = 0; j < w->touched_count; ++j) state[w->touched_list[size_t(j)]] = 0;
  // The nodes the lists add force to: the awake ones now (some may fall asleep before the
  // next gathering), then those reached from them.
  for (int32_t j = 0; j < w->awake_count; ++j) {
    const int32_t a = w->awake[size_t(j)];
    w->touched_list[size_t(nt++)] = a;
    state[a] = 1;
  }
  auto push = [&](int32_t s) {
    ids[n] = s;
    ends[2 * n] = t.spring_nodes[size_t(2 * s)],
             ends[2 * n + 1] = t.spring_nodes[size_t(2 * s + 1)];
    ++n;
  };
  // The awake nodes' springs (a spring between two awake nodes from its smaller end), finding
  // the border sleepers (and the anchors next to awake nodes) on the way.
  for (int32_t j = 0; j < w->awake_count; ++j) {
    const int32_t a = w->awake[size_t(j)];
    for (int32_t e = t.node_first_end[size_t(a)]; e >= 0; e = t.end_next[size_t(e)]) {
      const int32_t o = other_end(t, e);
      if (slot[o] >= 0) {
        if (o > a) push(e >> 1);
        continue;
      }
      push(e >> 1);
      if (w->visit[size_t(o)] == mark) continue;
      w->visit[size_t(o)] = mark;
      w->touched_list[size_t(nt++)] = o;
      state[o] = 3;
      if (w->asleep[size_t(o)]) w->border_list[size_t(nb++)] = o, state[o] = 2;
    }
  }
  // Border sleepers keep every spring, so that their force is whole and can wake them; their
  // springs to awake nodes are listed already, those between two borders from the smaller end.
  // (mark: reached from an awake node, so a border sleeper if asleep; mark + 1: a deeper
  // sleeper or an anchor reached from a border sleeper.)
  for (int32_t j = 0; j < nb; ++j) {
    const int32_t b = w->border_list[size_t(j)];
    for (int32_t e = t.node_first_end[size_t(b)]; e >= 0; e = t.end_next[size_t(e)]) {
      const int32_t o = other_end(t, e);
      if (slot[o] >= 0) continue;
      const uint32_t v = w->visit[size_t(o)];
      const bool border = v == mark && w->asleep[size_t(o)];
      if (border && o < b) continue;
      push(e >> 1);
      if (v != mark && v != mark + 1) {
        w->visit[size_t(o)] = mark + 1;
        w->touched_list[size_t(nt++)] = o;
        state[o] = 3;
      }
    }
  }
  w->border_count = nb;
  w->touched_count = nt;
  w->active_count = n;
  // The inversion guard: the tets with an awake corner, each from its first awake corner.
  int32_t m = 0;
  for (int32_t j = 0; j < w->awake_count; ++j) {
    const int32_t a = w->awake[size_t(j)];
    for (int32_t c = t.node_first_corner[size_t(a)]; c >= 0; c = t.corner_next[size_t(c)]) {
      const int32_t tet = c >> 2, corner = c & 3;
      const int32_t* tn = &t.tet_nodes[size_t(4 * tet)];
      bool first = true;
      for (int q = 0; q < corner; ++q) first = first && w->awake_slot[size_t(tn[q])] < 0;
      if (!first) continue;
      for (int q = 0; q < 4; ++q) w->active_tet_nodes[size_t(4 * m + q)] = tn[q];
      w->active_tet_ids[size_t(m)] = tet;
      ++m;
    }
  }
  w->active_tet_count = m;
  w->listed_values_stale = true;  // new lists: their rest lengths and k copied below
  w->gathered_awake = w->awake_version;
  w->gathered_topology = w->topology_version;
  w->asleep_since_gather = 0;
  w->woken_since_gather = 0;
}

// Appends the springs of node o that are not listed yet: those to nodes in state 0 or 3 (a
// spring with an end in state 1, awake at the gathering or woken since, or 2, a border sleeper
// all of whose springs are listed, is listed already); the nodes they reach are zeroed from then
// on (touched_list).
void append_springs(sb_world* w, int32_t o) {
  const Topology& t = w->topo;
  uint8_t* state = w->gather_state.data();
  int32_t n = w->active_count, nt = w->touched_count;
  if (state[o] == 0) state[o] = 3, w->touched_list[size_t(nt++)] = o;
  for (int32_t e = t.node_first_end[size_t(o)]; e >= 0; e = t.end_next[size_t(e)]) {
    const int32_t p = other_end(t, e);
    if (state[p] == 1 || state[p] == 2) continue;
    const int32_t s = e >> 1;
    w->active_ids[size_t(n)] = s;
    w->active_ends[size_t(2 * n)] = t.spring_nodes[size_t(2 * s)];
    w->active_ends[size_t(2 * n + 1)] = t.spring_nodes[size_t(2 * s + 1)];
    w->active_rest[size_t(n)] = t.spring_rest[size_t(s)];
    w->active_k[size_t(n)] = t.spring_k[size_t(s)];
    ++n;
    if (state[p] == 0) state[p] = 3, w->touched_list[size_t(nt++)] = p;
  }
  w->active_count = n;
  w->touched_count = nt;
}

// Node b woke since the lists were gathered: what the lists would hold had it been awake then
// is appended, so they serve on without gathering again over the awake set. b's springs not
// listed yet (append_springs) and its tets without a corner in state 1 are appended, b counts as
// awake (state 1), and its sleeping neighbours that were not border sleepers become ones: all
// their springs listed (state 2) and in border_list, so that their force is whole and can wake
// them, as after a gathering. Each spring, tet and border sleeper is listed once. Woken nodes
// count toward the batch that gathers again (tidier lists, no stale sleepers).
void lists_take_woken(sb_world* w, int32_t b) {
  uint8_t* state = w->gather_state.data();
  if (state[b] == 1) {
    // awake at the gathering, asleep since, awake again: the lists are as they were
    if (w->asleep_since_gather > 0) --w->asleep_since_gather;
    return;
  }
  const Topology& t = w->topo;
  if (state[b] != 2) append_springs(w, b);
  int32_t m = w->active_tet_count;
  for (int32_t c = t.node_first_corner[size_t(b)]; c >= 0; c = t.corner_next[size_t(c)]) {
    const int32_t* tn = &t.tet_nodes[size_t(4 * (c >> 2))];
    if (state[tn[0]] == 1 || state[tn[1]] == 1 || state[tn[2]] == 1 || state[tn[3]] == 1) continue;
    for (int q = 0; q < 4; ++q) w->active_tet_nodes[size_t(4 * m + q)] = tn[q];
    w->active_tet_ids[size_t(m++)] = c >> 2;
  }
  w->active_tet_count = m;
  state[b] = 1;
  for (int32_t e = t.node_first_end[size_t(b)]; e >= 0; e = t.end_next[size_t(e)]) {
    const int32_t o = other_end(t, e);
    if (!w->asleep[size_t(o)] || state[o] == 1 || state[o] == 2) continue;
    append_springs(w, o);
    state[o] = 2;
    w->border_list[size_t(w->border_count++)] = o;
  }
  ++w->woken_since_gather;
}

}  // namespace

void sleep_gather_awake(sb_world* w) {
  // Nodes fallen asleep since the last gathering are listed still (their springs computed for
  // nothing, held all the same) until a batch of them has gathered, an eighth of the awake set;
  // nodes woken since are appended (lists_take_woken), and gathered again after four batches,
  // so that their sleeping neighbours become border sleepers again.
  const int32_t batch = std::max<int32_t>(16, w->awake_count / 8);
  if (w->gathered_awake != w->awake_version || w->gathered_topology != w->topology_version ||
      w->asleep_since_gather > batch || w->woken_since_gather > 4 * batch)
    gather_lists(w);
  // The listed springs' rest length and k from the topology, when they may have changed
  // without a change of topology (plasticity, set_rest_lengths, a new def) or were gathered.
  const Topology& t = w->topo;
  if (w->listed_values_stale) {
    const int32_t* ids = w->active_ids.data();
    double* rest = w->active_rest.data();
    double* k = w->active_k.data();
    for (int32_t j = 0; j < w->active_count; ++j) {
      rest[j] = t.spring_rest[size_t(ids[j])];
      k[j] = t.spring_k[size_t(ids[j])];
    }
    w->listed_values_stale = false;
  }
}

void sleep_zero_forces(sb_world* w) {
  // Wherever the pass adds force (every corner of a listed tet is an end of a listed spring).
  // Fracture reads the force at both ends of a spring it splits, so the touched sleepers are
  // zeroed too.
  double* f = w->f.data();
  for (int32_t j = 0; j < w->touched_count; ++j) {
    double* fi = f + 3 * w->touched_list[size_t(j)];
    fi[0] = fi[1] = fi[2] = 0;
  }
}

void sleep_forget_lists(sb_world* w) {
  w->gathered_awake = 0;
}

void sleep_wake_near_tools(sb_world* w, double sweep_limit) {
  if (!(w->def.sleep_speed > 0) || w->sleeping == 0 || w->grid_head.empty()) return;
  const double margin = sleep_margin_of(w);
  const bool lists_serve = lists_current(w);  // the woken nodes are appended to them
  for (const Tool& tool : w->tools) {
    if (!tool.alive) continue;
    // The segment the tool's centre sweeps in the coming step (its new pose alone after a
    // jump the contact stage does not sweep), thickened by its bounding radius and the margin.
    const double* p1 = tool.pose.position;
    const double* p0 = tool.pose_prev.position;
    double seg[3], len2 = 0;
    for (int d = 0; d < 3; ++d) seg[d] = p1[d] - p0[d], len2 += seg[d] * seg[d];
    if (!(len2 <= sweep_limit * sweep_limit)) p0 = p1, len2 = 0;
    for (int d = 0; d < 3; ++d) seg[d] = p1[d] - p0[d];
    const double reach = shape_bounding_radius(tool.shape) + margin;
    // Cell ranges of the segment's box, clamped to the grid (cells at its sides hold
    // everything beyond them).
    int32_t c0[3], c1[3];
    for (int d = 0; d < 3; ++d) {
      auto cell = [&](double u) {
        const double c = (u - w->grid_lo[d]) * w->grid_inv_cell;
        return c >= double(w->grid_dims[d] - 1) ? w->grid_dims[d] - 1 : c > 0 ? int32_t(c) : 0;
      };
      c0[d] = cell(std::min(p0[d], p1[d]) - reach);
      c1[d] = cell(std::max(p0[d], p1[d]) + reach);
    }
    for (int32_t cz = c0[2]; cz <= c1[2]; ++cz)
      for (int32_t cy = c0[1]; cy <= c1[1]; ++cy)
        for (int32_t cx = c0[0]; cx <= c1[0]; ++cx) {
          const int32_t cell = cx + w->grid_dims[0] * (cy + w->grid_dims[1] * cz);
          int32_t i = w->grid_head[size_t(cell)];
          while (i >= 0) {
            const int32_t next = w->grid_next[size_t(i)];  // waking unlinks i
            const double* p = w->pos() + 3 * i;
            // distance from p to the segment p0 + u seg, u in [0, 1]
            double u = 0, d2 = 0;
            if (len2 > 0) {
              for (int d = 0; d < 3; ++d) u += (p[d] - p0[d]) * seg[d];
              u = std::min(1.0, std::max(0.0, u / len2));
            }
            for (int d = 0; d < 3; ++d) {
              const double r = p[d] - p0[d] - u * seg[d];
              d2 += r * r;
            }
            if (d2 <= reach * reach) {
              node_wake(w, i);
              if (lists_serve) lists_take_woken(w, i);
            }
            i = next;
          }
        }
  }
  if (lists_serve) w->gathered_awake = w->awake_version;
}

namespace {

// A node is near a tool when it is within the tool's bounds plus the margin plus the tool's
// last motion: it stays awake (sleepers a tool comes near are woken before the step that brings
// it, sleep_wake_near_tools). The reach of the first kMaxToolsNear tools is computed once.
class NearTools {
 public:
  NearTools(const sb_world* w, double margin) : w_(w), margin_(margin) {
    n_ = std::min<int32_t>(kMaxToolsNear, int32_t(w->tools.size()));
    for (int32_t j = 0; j < n_; ++j) reach2_[j] = reach2(w->tools[size_t(j)]);
  }
  bool operator()(const double* p) const {
    for (int32_t j = 0; j < int32_t(w_->tools.size()); ++j) {
      const Tool& t = w_->tools[size_t(j)];
      if (!t.alive) continue;
      double d2 = 0;
      for (int k = 0; k < 3; ++k) d2 += (p[k] - t.pose.position[k]) * (p[k] - t.pose.position[k]);
      if (d2 <= (j < n_ ? reach2_[j] : reach2(t))) return true;
    }
    return false;
  }

 private:
  double reach2(const Tool& t) const {
    double m2 = 0;
    for (int k = 0; k < 3; ++k) m2 += t.last_motion[k] * t.last_motion[k];
    const double reach = shape_bounding_radius(t.shape) + margin_ + std::sqrt(m2);
    return reach * reach;
  }
  const sb_world* w_;
  double margin_;
  int32_t n_ = 0;
  double reach2_[kMaxToolsNear];
};

// The speed node i's force f (and gravity) would give it from rest within the quiet period tau,
// squared: tau f / (m + tau c), the damped response over tau (near f / c when damping
// dominates). It and the quiet period are times, not steps, so sleeping means the same at any dt.
double speed_gain2_of(const sb_world* w, int32_t i, const double* f, double tau) {
  const double m = w->mass[size_t(i)];
  double f2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double fk = f[k] + m * w->def.gravity[k];
    f2 += fk * fk;
  }
  const double g = tau / (m + tau * w->damping[size_t(i)]);
  return f2 * g * g;
}

}  // namespace

namespace {

// The share of the springs the awake pass's lists would hold were the nodes quiet for
// quiet_steps asleep: those with an end that stays awake or is a sleeper next to one (a border
// sleeper keeps all its springs). O(springs), once a suspension's hold.
double predicted_list_share(sb_world* w, int32_t quiet_steps) {
  const Topology& t = w->topo;
  const uint32_t mark = next_mark(w);  // mark: stays awake; mark + 1: a border sleeper then
  for (int32_t j = 0; j < w->awake_count; ++j) {
    const int32_t i = w->awake[size_t(j)];
    if (w->quiet[size_t(i)] < quiet_steps) w->visit[size_t(i)] = mark;
  }
  for (int32_t j = 0; j < w->awake_count; ++j) {
    const int32_t a = w->awake[size_t(j)];
    if (w->visit[size_t(a)] != mark) continue;
    for (int32_t e = t.node_first_end[size_t(a)]; e >= 0; e = t.end_next[size_t(e)]) {
      const int32_t o = other_end(t, e);
      if (w->awake_slot[size_t(o)] >= 0 && w->visit[size_t(o)] != mark)
        w->visit[size_t(o)] = mark + 1;
    }
  }
  int32_t listed = 0;
  for (int32_t s = 0; s < t.spring_count; ++s) {
    const uint32_t va = w->visit[size_t(t.spring_nodes[size_t(2 * s)])];
    const uint32_t vb = w->visit[size_t(t.spring_nodes[size_t(2 * s + 1)])];
    listed += va == mark || vb == mark || va == mark + 1 || vb == mark + 1;
  }
  return t.spring_count > 0 ? double(listed) / double(t.spring_count) : 0;
}

}  // namespace

int32_t sleep_resting_nodes(sb_world* w) {
  const double thr2 = w->def.sleep_speed * w->def.sleep_speed;
  const NearTools near_tool(w, sleep_margin_of(w));
  const double *x = w->pos(), *v = w->vel();
  int32_t count = 0;
  w->sleep_suspended = false;  // (engaged from now on, for at least the hold)
  w->sleep_mode_steps = 0;
  // From the end: a node falling asleep swaps the last (judged already) into its slot.
  for (int32_t j = w->awake_count - 1; j >= 0; --j) {
    const int32_t i = w->awake[size_t(j)];
    const double* vi = v + 3 * i;
    double f[3];
    node_spring_force(w->topo, x, i, f);
    if (vi[0] * vi[0] + vi[1] * vi[1] + vi[2] * vi[2] < thr2 &&
        speed_gain2_of(w, i, f, w->def.sleep_time) < thr2 && !near_tool(x + 3 * i)) {
      node_fall_asleep(w, i);
      ++count;
    }
  }
  return count;
}

void sleep_stage(sb_world* w) {
  const double thr = w->def.sleep_speed;
  if (!(thr > 0)) return;
  const double* x = w->pos();
  const double tau = w->def.sleep_time;
  const int32_t quiet_steps = int32_t(std::min(2e9, std::ceil(tau / w->def.dt)));
  // Suspended (see the end of this function): nothing per node until the hold is nearly over,
  // then quiet counts over the last sleep_time; sleeping engages again when enough nodes could
  // sleep, else the hold doubles. Engaged, it is judged after twice sleep_time.
  const int64_t base_hold = 2 * int64_t(quiet_steps);
  const int64_t max_hold = kSleepMaxHold * base_hold;
  const int64_t hold = w->sleep_hold > 0 ? w->sleep_hold : base_hold;
  const int64_t count_from = hold - quiet_steps;
  ++w->sleep_mode_steps;
  if (w->sleep_suspended && w->sleep_mode_steps < count_from) return;
  const NearTools near_tool(w, sleep_margin_of(w));
  auto gain2_of = [&](int32_t i, const double* f) { return speed_gain2_of(w, i, f, tau); };
  auto speed_gain2 = [&](int32_t i) { return gain2_of(i, &w->f[size_t(3 * i)]); };
  const double thr2 = thr * thr;
  const double* v = w->vel();
  // Whether awake node i is quiet now: slow, no force that would speed it past sleep_speed
  // within sleep_time, away from every tool.
  auto quiet_now = [&](int32_t i) {
    const double* vi = v + 3 * i;
    const double v2 = vi[0] * vi[0] + vi[1] * vi[1] + vi[2] * vi[2];
    return v2 < thr2 && speed_gain2(i) < thr2 && !near_tool(x + 3 * i);
  };
  if (w->sleep_suspended) {
    for (int32_t j = 0; j < w->awake_count; ++j) {
      const int32_t i = w->awake[size_t(j)];
      int32_t& q = w->quiet[size_t(i)];
      if (w->sleep_mode_steps == count_from) q = 0;
      q = quiet_now(i) ? std::min(q + 1, quiet_steps) : 0;
    }
    if (w->sleep_mode_steps < hold) return;
    if (predicted_list_share(w, quiet_steps) <= kSleepEngageSpringShare) {
      w->sleep_suspended = false;  // the ready nodes fall asleep at the next stage
    } else {
      w->sleep_hold = std::min(2 * hold, max_hold);
    }
    w->sleep_mode_steps = 0;
    return;
  }
  // The border sleepers of this step's force pass have their whole force: a push wakes them.
  // (Judged first: a node falling asleep below has no whole force yet.)
  const int32_t judged = w->awake_count;
  if (!w->awake_pass) {
    if (w->sleeping > 0)
      sleep_find_border(w);
    else
      w->border_count = 0;
  }
  // Wakes keep the awake pass's lists when they can (lists_take_woken), else the next step
  // gathers them again.
  bool lists_serve = lists_current(w);
  auto wake = [&](int32_t i) {
    node_wake(w, i);
    if (lists_serve) lists_take_woken(w, i);
  };
  // (those a wake below makes border sleepers have their whole force from the next pass on)
  const int32_t borders = w->border_count;
  for (int32_t j = 0; j < borders; ++j) {
    const int32_t b = w->border_list[size_t(j)];
    if (w->asleep[size_t(b)] && speed_gain2(b) >= thr2) wake(b);
  }
  // That force is the one at the step's start. A sleeper next to a node that moved faster than
  // sleep_speed in the step is judged again by its spring force now, so that a push wakes it
  // for the next step (not one later): O(degree) per moving node, nothing for still ones.
  const Topology& topo = w->topo;
  const double* xp = w->x[1 - w->cur].data();
  const double moved2 = thr * thr * (w->def.dt / w->def.substeps) * (w->def.dt / w->def.substeps);
  const uint32_t mark = next_mark(w);  // each sleeper judged once
  for (int32_t j = 0; j < (w->sleeping > 0 ? judged : 0); ++j) {
    const int32_t a = w->awake[size_t(j)];
    double d2 = 0;
    for (int k = 0; k < 3; ++k)
      d2 += (x[3 * a + k] - xp[3 * a + k]) * (x[3 * a + k] - xp[3 * a + k]);
    if (!(d2 > moved2)) continue;
    for (int32_t e = topo.node_first_end[size_t(a)]; e >= 0; e = topo.end_next[size_t(e)]) {
      const int32_t o = topo.spring_nodes[size_t(e ^ 1)];
      if (!w->asleep[size_t(o)] || w->visit[size_t(o)] == mark) continue;
      w->visit[size_t(o)] = mark;
      double f[3];
      node_spring_force(topo, x, o, f);
      if (gain2_of(o, f) >= thr2) wake(o);
    }
  }
  if (lists_serve) w->gathered_awake = w->awake_version;
  // The nodes awake before those wakes, from the end: one falling asleep swaps the last
  // (judged already, or just woken and left for the next step) into its slot.
  for (int32_t j = judged - 1; j >= 0; --j) {
    const int32_t i = w->awake[size_t(j)];
    if (!quiet_now(i)) {
      w->quiet[size_t(i)] = 0;
      continue;
    }
    if (++w->quiet[size_t(i)] < quiet_steps) continue;
    node_fall_asleep(w, i);
  }
  // Sleeping that does not pay: the force pass ran over every spring because most nodes are
  // awake (kAwakePassShare), or over lists that hold more than kSleepSuspendSpringShare of them
  // (the lists and the judging then cost more than the sleepers save). Every sleeper wakes (at
  // rest: no energy added) and sleeping is suspended for the hold: doubled (up to kSleepMaxHold)
  // when sleeping was engaged for less than four base holds since the last suspension, back to
  // twice sleep_time when it lasted longer.
  const bool pays =
      w->awake_pass
          ? double(w->active_count) <= kSleepSuspendSpringShare * double(w->topo.spring_count)
          : double(w->awake_count) < kAwakePassShare * double(w->topo.node_count);
  if (w->sleep_mode_steps >= base_hold && !pays) {
    for (int32_t i = 0; i < w->topo.node_count && w->sleeping > 0; ++i)
      if (w->asleep[size_t(i)]) node_wake(w, i);
    w->sleep_hold = w->sleep_mode_steps < 4 * base_hold ? std::min(2 * hold, max_hold) : 0;
    w->sleep_suspended = true;
    w->sleep_mode_steps = 0;
  }
}

}  // namespace sb
