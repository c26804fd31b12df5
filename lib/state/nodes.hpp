// The one place that writes a node's flags and derived constants, so that the invariants
//   fixed = anchored or asleep,   sleeping = number of nodes asleep,
//   any change of which nodes move but falling asleep bumps awake_version (the awake pass's
//   lists follow it)
// hold wherever a node is anchored, freed, put to sleep, woken or made by a split.
#pragma once
#include <cstdint>

#include "state/world.hpp"

namespace sb {

// Anchors (1) or frees (0) node i; an anchored node is held still (zero velocity) and awake.
void node_set_anchored(sb_world* w, int32_t i, bool anchored);

// Puts node i to sleep (held still until woken) / wakes it; both restart its quiet count.
void node_fall_asleep(sb_world* w, int32_t i);
void node_wake(sb_world* w, int32_t i);

// Flags of a node that has just come into being (a body added, a split): anchored or not,
// awake, not quiet.
void node_init(sb_world* w, int32_t i, bool anchored);

// The sleepers' grid (state/world.hpp): the cell holding position p (clamped to the grid), and
// a new grid of cells of size `cell` over the box lo..hi, every sleeper binned again. May
// allocate; called only when a body is added.
int32_t grid_cell_of(const sb_world* w, const double* p);
void grid_reset(sb_world* w, const double lo[3], const double hi[3], double cell);

// Damping c_i of eq. 2 and the integrator's coefficients of node i, from its mass.
void node_refresh_coefficients(sb_world* w, int32_t i);

}  // namespace sb
