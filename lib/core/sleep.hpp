// Sleeping: model no more than the scene needs. Nodes that stay slow for sleep_time, feel no
// force that would speed them up within that time, and are away from every tool stop being
// integrated (they are held like anchors) and springs between two sleeping nodes are skipped by the
// force pass. A moving neighbour, a tool coming near, a split or a state change wakes them.
#pragma once
#include "state/world.hpp"

namespace sb {

// After a successful step: counts quiet steps, puts nodes to sleep, wakes nodes next to moving
// ones or near tools. Does nothing when def.sleep_speed is 0.
void sleep_stage(sb_world* w);

// Sleeping pays only where the force pass's lists leave out a good part of the springs: on the
// paper block at sleep_speed 1e-5 they held 90 % of them (a small body's awake region and its
// border sleepers cover most of it) and the step cost 1.6x the step without sleeping (1.3x at
// 3e-5, 80 to 90 %), the lists and the judging costing more than the sleepers saved; at 60 to
// 70 % (1e-4) it cost 0.78x. Past kSleepSuspendSpringShare (or past kAwakePassShare awake)
// sleeping is suspended for a hold (every node awake, nothing judged per node) and engages
// again when the lists that the nodes quiet for sleep_time would leave, counted at the hold's
// end, hold at most kSleepEngageSpringShare of the springs; holds start at twice sleep_time and
// double while suspensions follow each other, up to kSleepMaxHold times.
constexpr double kSleepSuspendSpringShare = 0.8;
constexpr double kSleepEngageSpringShare = 0.7;
constexpr int64_t kSleepMaxHold = 64;
constexpr int32_t kMaxToolsNear = 16;  // tools whose reach is computed once a stage

// Puts every awake, free node at rest to sleep now (sb_world_sleep_resting): slower than
// sleep_speed, a spring force and gravity that could not speed it past it within sleep_time,
// away from every tool. Returns how many fell asleep. O(awake nodes x degree).
int32_t sleep_resting_nodes(sb_world* w);

// Wakes every node (their quiet counts restart).
void sleep_wake_all(sb_world* w);

// Sleeping on (def.sleep_speed > 0), the step runs over the awake set (state/world.hpp's awake
// list, kept in O(1) a change) when some node sleeps and the awake ones are under this share of
// the nodes, and over every node otherwise (past the share, sleeping is suspended: sleep_stage).
constexpr double kAwakePassShare = 0.9;
bool sleep_use_awake_pass(const sb_world* w);
// Benchmarks and tests set the share (process-wide; 0: never the awake pass, 1: always when
// sleeping); a negative share only reads it. Returns the share before the call.
double sleep_awake_pass_share(double share);

// The force pass's lists for the awake set, into the world's active_* arrays: every spring
// with an awake end, every spring of a border sleeper (asleep next to an awake node, found
// here: border_list), every tet with an awake corner.
// O(degree of the awake and border nodes), nothing over the mesh.
// The lists are kept while the topology does not change (woken nodes are appended); rest
// lengths and k are copied again when they changed.
void sleep_gather_awake(sb_world* w);
// Zeroes the forces the awake pass's lists add to: before each force pass over them (each
// substep's).
void sleep_zero_forces(sb_world* w);
// Another pass wrote the world's active_* arrays: the next awake pass gathers again.
void sleep_forget_lists(sb_world* w);
// The border sleepers alone (for a step that ran the pass over every node).
void sleep_find_border(sb_world* w);

// Before a step: wakes the sleepers within a tool's bounding radius plus sleep_margin of the
// path its centre sweeps in the step (not swept past `sweep_limit`: its new pose alone), found
// through the sleepers' grid: O(cells and sleepers the tool reaches).
void sleep_wake_near_tools(sb_world* w, double sweep_limit);

}  // namespace sb
