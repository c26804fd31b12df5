// The world behind the C handle: material constants, topology, state arrays, tools, counters.
// State is structure-of-arrays with sizes beside each array; every array is sized to capacity
// when a body is added so a step never allocates.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "contact/fragment_contact.hpp"
#include "contact/shapes.hpp"
#include "mesh/topology.hpp"
#include "parallel/pool.hpp"
#include "physics/integrators.hpp"
#include "physics/springs.hpp"
#include "state/arena.hpp"
#include "softbreak/softbreak.h"

namespace sb {

struct Tool {
  bool alive = false;
  Shape shape;
  sb_contact_mode contact = SB_CONTACT_AUTO;
  bool blade = false;  // SB_TOOL_BLADE: a box (shape) that also cuts (core/blade_stage.hpp)
  sb_pose pose_prev;   // pose at the start of the next step
  sb_pose pose;        // pose the next step moves to
  // Reaction of the last step (force, torque about the centre), read by haptic devices.
  double force[3] = {0, 0, 0};
  double torque[3] = {0, 0, 0};
  int32_t contacts = 0;
  double last_motion[3] = {0, 0, 0};  // displacement of the centre in the last step
  // The reaction before the step that is running, put back if that step is rolled back.
  double saved_force[3] = {0, 0, 0}, saved_torque[3] = {0, 0, 0};
  int32_t saved_contacts = 0;
};

// Which tets contact's push-out visited, by mark, kept across steps so that it never has to
// clear them (sized when a body is added).
struct ContactMarks {
  std::vector<int32_t> tet_mark;   // (tets) tets the push-out visited, by mark
  int32_t mark = 0;                // the current visit's mark
  int64_t chunks_passed_over = 0;  // node chunks the broad phase passed over by their boxes
};

}  // namespace sb

struct sb_world {
  sb_world_def def;

  // --- derived material constants (set when a body is added or the def changes) ---
  double median_edge = 0;    // median rest edge of the bodies (sets the automatic values)
  double energy_limit = 0;   // kinetic energy beyond which a step is unstable
  double body_diagonal = 0;  // of the rest bounding box of all bodies

  sb::Topology topo;
  // Bumped by every body added and every split: caches of the surface key on it.
  uint64_t topology_version = 0;  // set by sb_world_create from core/world.hpp's new_world_version

  // --- node state (3 x node_capacity unless said) ---
  int cur = 0;                    // which of the double buffers holds the current state
  std::vector<double> x[2];       // positions (current and scratch)
  std::vector<double> v[2];       // velocities
  std::vector<double> f;          // forces of the last force pass (springs + guard)
  std::vector<double> rest;       // rest positions
  std::vector<double> mass;       // (node_capacity)
  std::vector<uint8_t> anchored;  // (node_capacity) 1 = fixed by the caller
  std::vector<uint8_t> asleep;    // (node_capacity) 1 = sleeping (core/sleep.hpp)
  std::vector<uint8_t> fixed;     // (node_capacity) anchored or asleep: not integrated
  std::vector<int32_t> quiet;     // (node_capacity) consecutive quiet steps
  int32_t sleeping = 0;           // nodes asleep
  bool sleep_suspended = false;   // sleeping does not pay now (core/sleep.hpp)
  int64_t sleep_mode_steps = 0;   // sleep stages since sleeping was last suspended or engaged
  int64_t sleep_hold = 0;         // the stages the current mode lasts at least (0: 2 sleep_time)
  // Springs with an awake end, as the force pass's list when some nodes sleep.
  std::vector<int32_t> active_ends;       // (2 x spring_capacity)
  std::vector<double> active_rest;        // (spring_capacity)
  std::vector<double> active_k;           // (spring_capacity)
  int32_t active_count = -1;              // -1: the force pass uses all springs and tets
  std::vector<int32_t> active_tet_nodes;  // (4 x tets) tets with a node that is not fixed
  std::vector<int32_t> active_tet_ids;    // (tets) their tet indices
  int32_t active_tet_count = 0;
  // A spring's rest length or k may have changed since the awake pass's lists copied them
  // (plastic flow, set_rest_lengths, a new spring_k, a split, a new body): copied again.
  bool listed_values_stale = true;
  // Sleeping on: the awake nodes (neither anchored nor asleep), kept by state/nodes.cpp in O(1)
  // a change (swap-remove, as Box2D's awake island list), so a step can walk them alone.
  std::vector<int32_t> awake;       // (node_capacity) the awake nodes, in no particular order
  std::vector<int32_t> awake_slot;  // (node_capacity) a node's index in awake, -1 if not awake
  int32_t awake_count = 0;
  // Per step: the sleepers next to an awake node (the force pass computes all their springs,
  // so their force is whole and can wake them), found by walking the awake nodes' springs.
  std::vector<int32_t> border_list;  // (node_capacity)
  int32_t border_count = 0;          // (the awake pass lists them at the head of touched_list)
  std::vector<uint32_t> visit;       // (node_capacity) stamps of the lists' last gathering
  uint32_t visit_mark = 0;
  // The awake pass's lists (active_*) stay valid while neither the awake set nor the topology
  // changes; each step then only re-reads the listed springs' rest lengths and k by index and
  // zeroes the forces of the nodes they touch (awake ones, then touched_list: the border
  // sleepers first, then the deeper sleepers and anchors a listed spring reaches).
  std::vector<int32_t> active_ids;    // (spring_capacity) topology index of each listed spring
  std::vector<int32_t> touched_list;  // (node_capacity)
  int32_t touched_count = 0;
  uint64_t awake_version = 1;       // bumped by every change of a node's flags but falling asleep
  int32_t asleep_since_gather = 0;  // nodes fallen asleep since (the lists may wait for a batch)
  // What each node was at the last gathering: 0 not listed, 1 awake (its springs and tets
  // listed), 2 a border sleeper (all its springs listed), 3 reached from a border sleeper. A
  // border sleeper woken since has its tets appended and counts as 1 (core/sleep.cpp).
  std::vector<uint8_t> gather_state;                   // (node_capacity)
  int32_t woken_since_gather = 0;                      // border sleepers woken and appended since
  uint64_t gathered_awake = 0, gathered_topology = 0;  // versions the lists were gathered at
  // Sleepers binned by position in a uniform grid over the bodies' box (clamped at its sides,
  // so any position has a cell): a tool finds the sleepers it may reach without a pass over
  // the mesh. Doubly linked per cell; updated when a node falls asleep or wakes.
  std::vector<int32_t> grid_head;                        // (cells) first sleeper of each cell, -1
  std::vector<int32_t> grid_next, grid_prev, grid_cell;  // (node_capacity)
  double grid_lo[3] = {0, 0, 0};
  double grid_inv_cell = 0;  // 1 / cell size
  int32_t grid_dims[3] = {0, 0, 0};
  bool awake_pass = false;      // whether the last force pass ran over the awake set
  std::vector<double> damping;  // (node_capacity) c_i of eq. 2
  // Per-node integration coefficients for the current substep (see physics/integrators.hpp);
  // recomputed when a mass or dt changes. (4 x node_capacity)
  std::vector<double> coef;
  double coef_h = -1;  // substep the coefficients were made for

  // --- scratch for the step: one arena sized when a body is added (core/world.cpp), lent to the
  // stages in turn (core/step.cpp); contact keeps its visit marks across steps ---
  sb::ScratchArena scratch;
  // The threads of def.threads (core/step.cpp splits the pass over every node among them).
  std::unique_ptr<sb::WorkerPool> pool = std::make_unique<sb::WorkerPool>();
  sb::ContactMarks contact;
  sb::GuardBlocks guard_blocks;  // what the inversion guard's pass over every tet keeps
  // (node chunks) where each chunk's free nodes ended the last substep's explicit pass over every
  // node; contact's broad phase passes over the chunks no tool can reach (core/contact_stage.cpp)
  std::vector<sb::NodeBox> node_boxes;
  bool node_boxes_valid = false;
  sb::FragmentContact fragments;  // fragment contact's labels, broad phase and grid
  sb::CutWork cut_work;           // a cut's lists (fracture/cut.cpp)
  // (tets) union-find for sb_world_fragment_count: a query of a const world, never allocating.
  mutable std::vector<int32_t> query_scratch;

  // --- tools ---
  std::vector<sb::Tool> tools;

  // --- counters ---
  int64_t steps = 0;
  double time = 0;
  double last_step_seconds = 0;
  int64_t splits_total = 0;
  int32_t cg_iterations = 0;
  int32_t force_pass_springs = -1;  // springs of the last completed step's force pass (-1: none)
  int64_t warnings[SB_WARN_COUNT] = {};
  sb_step_events events = {};

  double* pos() { return x[cur].data(); }
  double* vel() { return v[cur].data(); }
  const double* pos() const { return x[cur].data(); }
  const double* vel() const { return v[cur].data(); }
  void warn(sb_warning w, int32_t n = 1) {
    warnings[w] += n;
    events.warnings[w] += n;
  }
};
