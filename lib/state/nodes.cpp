#include "state/nodes.hpp"

#include <algorithm>
#include <cmath>

#include "physics/integrators.hpp"
#include "physics/springs.hpp"

namespace sb {

namespace {

void hold_still(sb_world* w, int32_t i) {
  for (auto& buf : w->v)
    for (int k = 0; k < 3; ++k) buf[size_t(3 * i + k)] = 0;
}

// Both state buffers hold node i's position: a node that is not integrated (anchored or
// asleep) is skipped by the awake-set integrator, which then never writes the other buffer.
void sync_buffers(sb_world* w, int32_t i) {
  const double* from = w->x[w->cur].data() + 3 * i;
  double* to = w->x[1 - w->cur].data() + 3 * i;
  for (int k = 0; k < 3; ++k) to[k] = from[k];
}

// Membership of the awake list follows the flags (O(1): swap-remove with the slot index).
void awake_update(sb_world* w, int32_t i) {
  const size_t n = size_t(i);
  const bool awake = !w->fixed[n];
  int32_t& slot = w->awake_slot[n];
  if (awake && slot < 0) {
    slot = w->awake_count;
    w->awake[size_t(w->awake_count++)] = i;
  } else if (!awake && slot >= 0) {
    const int32_t last = w->awake[size_t(--w->awake_count)];
    w->awake[size_t(slot)] = last;
    w->awake_slot[size_t(last)] = slot;
    slot = -1;
  }
}

// Membership of the sleepers' grid follows asleep (O(1): doubly linked per cell).
void grid_update(sb_world* w, int32_t i) {
  if (w->grid_head.empty()) return;
  const size_t n = size_t(i);
  const bool in = w->grid_cell[n] >= 0;
  if (w->asleep[n] && !in) {
    const int32_t c = grid_cell_of(w, w->pos() + 3 * i);
    w->grid_cell[n] = c;
    w->grid_prev[n] = -1;
    w->grid_next[n] = w->grid_head[size_t(c)];
    if (w->grid_next[n] >= 0) w->grid_prev[size_t(w->grid_next[n])] = i;
    w->grid_head[size_t(c)] = i;
  } else if (!w->asleep[n] && in) {
    const int32_t prev = w->grid_prev[n], next = w->grid_next[n];
    if (prev >= 0) {
      w->grid_next[size_t(prev)] = next;
    } else {
      w->grid_head[size_t(w->grid_cell[n])] = next;
    }
    if (next >= 0) w->grid_prev[size_t(next)] = prev;
    w->grid_cell[n] = -1;
  }
}

// The only writer of anchored, asleep and fixed.
void set_flags(sb_world* w, int32_t i, bool anchored, bool asleep) {
  const size_t n = size_t(i);
  const bool was_fixed = w->fixed[n], was_asleep = w->asleep[n];
  w->anchored[n] = uint8_t(anchored);
  w->asleep[n] = uint8_t(asleep);
  w->fixed[n] = uint8_t(anchored || asleep);
  w->sleeping += int32_t(asleep) - int32_t(was_asleep);
  awake_update(w, i);
  grid_update(w, i);
  // Falling asleep leaves the awake pass's lists a superset of what they must hold (springs of
  // held nodes computed for nothing): they may wait for a batch. Anything that starts a node
  // moving cannot (core/sleep.cpp).
  if (asleep && !was_asleep && !anchored) {
    ++w->asleep_since_gather;
  } else if (w->fixed[n] != was_fixed || w->asleep[n] != was_asleep) {
    ++w->awake_version;
  }
}

}  // namespace

void node_set_anchored(sb_world* w, int32_t i, bool anchored) {
  w->quiet[size_t(i)] = 0;
  set_flags(w, i, anchored, false);
  if (anchored) hold_still(w, i), sync_buffers(w, i);
}

void node_fall_asleep(sb_world* w, int32_t i) {
  w->quiet[size_t(i)] = 0;
  set_flags(w, i, w->anchored[size_t(i)], true);
  hold_still(w, i);
  sync_buffers(w, i);
}

void node_wake(sb_world* w, int32_t i) {
  w->quiet[size_t(i)] = 0;
  if (w->asleep[size_t(i)]) set_flags(w, i, w->anchored[size_t(i)], false);
}

void node_init(sb_world* w, int32_t i, bool anchored) {
  const size_t n = size_t(i);
  w->anchored[n] = uint8_t(anchored);
  w->asleep[n] = 0;
  w->fixed[n] = uint8_t(anchored);
  w->quiet[n] = 0;
  w->awake_slot[n] = -1;
  w->grid_cell[n] = -1;
  awake_update(w, i);
  ++w->awake_version;
}

int32_t grid_cell_of(const sb_world* w, const double* p) {
  int32_t c[3];
  for (int d = 0; d < 3; ++d) {
    const double u = (p[d] - w->grid_lo[d]) * w->grid_inv_cell;
    // clamped: a node outside the box is binned at its side (NaN goes to cell 0)
    c[d] = u >= double(w->grid_dims[d] - 1) ? w->grid_dims[d] - 1 : u > 0 ? int32_t(u) : 0;
  }
  return c[0] + w->grid_dims[0] * (c[1] + w->grid_dims[1] * c[2]);
}

void grid_reset(sb_world* w, const double lo[3], const double hi[3], double cell) {
  int64_t cells = 1;
  for (int d = 0; d < 3; ++d) {
    w->grid_lo[d] = lo[d];
    const double span = hi[d] - lo[d];
    w->grid_dims[d] = std::max<int32_t>(1, int32_t(std::min(1024.0, std::ceil(span / cell))));
    cells *= w->grid_dims[d];
  }
  w->grid_inv_cell = 1.0 / cell;
  w->grid_head.assign(size_t(cells), -1);  // may allocate: only when a body is added
  for (int32_t i = 0; i < w->topo.node_count; ++i) {
    w->grid_cell[size_t(i)] = -1;
    grid_update(w, i);
  }
}

namespace {
// The share of its tets' material a node's corners hold: 1 unless a cut made copies of its tets
// (fracture/cut.hpp), whose corner masses and springs hold only their material fraction. The
// paper's one k is scaled by it, so that c_i / m_i, and with it the explicit integrators' bound
// on the damping term, stays what it was for a node's virtual copies, however light.
double node_material_share(const Topology& topo, int32_t i) {
  if (topo.cut_copies == 0) return 1;
  double held = 0, whole = 0;
  bool in_copy = false;
  for (int32_t c = topo.node_first_corner[size_t(i)]; c >= 0; c = topo.corner_next[size_t(c)]) {
    const double f = topo.tet_fraction[size_t(c >> 2)], cm = topo.corner_mass[size_t(c)];
    held += cm;
    whole += cm / f;
    in_copy = in_copy || f < 1;
  }
  return in_copy && whole > 0 ? held / whole : 1;
}
}  // namespace

void node_refresh_coefficients(sb_world* w, int32_t i) {
  const double m = w->mass[size_t(i)];
  // c_i = 2 sqrt(k m_i alpha^2) (eq. 2), with the mean k of the node's springs when they come
  // from the material (README, "Decisions"), the one k scaled by the material a cut left it
  const double k = w->topo.material_springs ? node_mean_k(w->topo, i)
                                            : w->def.spring_k * node_material_share(w->topo, i);
  const double c = 2.0 * w->def.damping_alpha * std::sqrt(k * m);
  w->damping[size_t(i)] = c;
  node_coefficients(w->def.integrator, m, c, w->def.dt / w->def.substeps,
                    &w->coef[size_t(kCoefPerNode) * size_t(i)]);
}

}  // namespace sb
