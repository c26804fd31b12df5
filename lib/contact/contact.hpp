// Tool contact (paper sec. 3): nodes that entered a tool are projected back out of it.
#pragma once
#include <cstdint>

#include "contact/shapes.hpp"
#include "mesh/topology.hpp"
#include "physics/integrators.hpp"
#include "softbreak/softbreak.h"

namespace sb {

// What the step's divergence check needs of the nodes contact moved: their kinetic energy after
// contact (a lower bound of the total's), and whether they and the tools' forces are finite. A
// tool jumping far in one step drags nodes at its speed; the integrator's own sums, taken before
// contact, cannot see that.
struct ContactCheck {
  double kinetic = 0;
  bool finite = true;
  bool scratch = true;  // false: the step's scratch was too small (a sizing bug, reported)
};

// --- contact's kernels, each over flat arrays (core/contact_stage.cpp runs them per tool) ---

// A tool over one substep: rotation (row-major) and centre at its start (a) and end (b).
struct SweptTool {
  const Shape* shape = nullptr;
  double Ra[9], Rb[9];
  double ca[3], cb[3];
  double vt[3];      // velocity of the centre over the substep
  double reach = 0;  // bounding radius + centre motion + the rotation's sweep at that radius
};
// The tool between poses pa and pb over the substep h.
SweptTool swept_tool(const Shape& shape, const sb_pose& pa, const sb_pose& pb, double h);

// Broad phase: the nodes of n0..n1-1, not anchored, whose path x0 -> x1 can reach the tool: its
// end lies within tool.reach + the path's length of the tool's centre at the end pose. Writes
// them in ascending order from out[0] (room for n1 - n0) and returns how many. (The pass over
// every node runs it in chunks: core/contact_stage.cpp.)
int32_t contact_broad_phase_range(const SweptTool& tool, int32_t n0, int32_t n1,
                                  const uint8_t* anchored, const double* x0, const double* x1,
                                  int32_t* out);
// Whether no node of a range whose free nodes ended the substep in box (physics/
// integrators.hpp) can pass the broad phase: the box is farther from the tool's centre than
// tool.reach plus the farthest any of them moved, with a margin for rounding, so that the
// range's list would be empty. False for a NaN box. Process-wide switch for tests: off, never.
bool contact_box_out_of_reach(const SweptTool& tool, const NodeBox& box);
bool contact_box_skipping(bool on);  // returns the setting before
// The same test over the n nodes listed (the awake set), in their order.
int32_t contact_broad_phase_list(const SweptTool& tool, const int32_t* list, int32_t n,
                                 const double* x0, const double* x1, int32_t* out);

// The reaction's skin (sb_world_def.contact_skin): the free nodes near the tool that it does not
// hold, each with its weight in (0, 1] and the world normal of the surface point nearest to it.
struct ContactSkin {
  double width = 0;           // the skin's thickness (a length); 0: no skin
  int32_t* nodes = nullptr;   // room for as many as the projection is given
  double* normals = nullptr;  // 3 a node
  double* weights = nullptr;  // 1 - d / width, d the node's distance from the surface
  int32_t count = 0;
};

// Per-node projection of the count nodes listed: a node within touch (squared: touch2) of the
// surface at the start slides to the nearest surface point if its end is inside; one that
// started clearly outside and whose path enters is held at the entry point. A held node's
// velocity into the tool is removed; it is appended to held, with the world normal at its point
// to normals (3 a node). Returns the number held. With a skin, each listed node left outside
// within skin->width of the surface is appended to the skin's lists (in list order).
int32_t contact_project_nodes(const SweptTool& tool, double touch2, const int32_t* nodes,
                              int32_t count, const double* x0, double* x1, double* v1,
                              int32_t* held, double* normals, ContactSkin* skin = nullptr);

// Tet push-out: every tet with a corner within reach of the tool's end centre (tested in node
// order, as earlier pushes have moved the nodes) that the tool's swept hull penetrates is moved
// out along the penetration direction; its free nodes lose their velocity into the tool. Tets
// are visited once: tet_mark[t] == mark marks a visited one. Pushed nodes not yet listed since
// index count are appended to held (while fewer than capacity). Returns the new count.
// The tets are found through their corners within reach: of every node, or of the
// node_list_count nodes of node_list when it is not null (the awake ones: a sleeper within reach
// was woken before the step, and a fixed node is never moved).
int32_t contact_push_tets(const SweptTool& tool, double reach, const Topology& topo,
                          const uint8_t* anchored, double* x1, double* v1, int32_t* tet_mark,
                          int32_t mark, int32_t* held, double* normals, int32_t count,
                          int32_t capacity, const int32_t* node_list = nullptr,
                          int32_t node_list_count = 0);

// The normal part along n of node i's spring force (springs of stiffness k) plus its weight
// m g: negative when the node presses into a tool whose outward normal there is n.
double contact_normal_load(const Topology& topo, const double* x, double m, const double g[3],
                           int32_t i, const double n[3]);

// Reaction sum: each held node presses on the tool with the normal part of its spring force
// (springs of stiffness k) and weight m g, when that part points into the tool. Adds those
// forces to force and their moments about centre to torque, and the held nodes' kinetic energy
// and finiteness to check.
// With a skin (width > 0; its nodes must not be held), every held node (weight 1) and skin node
// (its weight) adds its weighted normal part whatever its sign, so that the sum does not step
// when a node starts or stops being held (it fades over the skin) nor when a held node splits
// (its copies' parts add up to its own, which a per-node clip would not keep); the sum is added
// only when it does not oppose the sum of the pressing parts alone (a tool never pulls), and
// only when the tool holds a node (one that holds none touches nothing: no force).
void contact_reaction(const Topology& topo, const double* mass, const double gravity[3],
                      const double* x1, const double* v1, const int32_t* held,
                      const double* normals, int32_t count, const double centre[3], double force[3],
                      double torque[3], ContactCheck& check, const ContactSkin* skin = nullptr);

}  // namespace sb
