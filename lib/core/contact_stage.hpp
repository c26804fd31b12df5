// The contact stage (paper sec. 3): the world's tools and nodes through contact's kernels.
#pragma once
#include "contact/contact.hpp"
#include "state/world.hpp"

namespace sb {

// Moves every tool from its pose at fraction s0 of the step (between pose_prev and pose) to its
// pose at s1, over the substep h. For each free node, the path of the node relative to the tool
// (from x0 in the first pose's frame to x1 in the second's) is tested against the tool: a node
// that started clearly outside and whose path enters the tool is put back at the entry point, so
// a tool moving farther than a cell in one step pushes nodes ahead of it instead of passing
// them; a node that started touching (or inside) goes to the nearest surface point, so it slides
// without friction. Tools in tet contact also push out the tets that
// overlap their swept hull (libccd MPR), so a tool thinner than a cell cannot slip between nodes.
// Normal velocity into the tool is removed. The reaction of the held nodes (the normal part of
// their spring force + weight) is summed into each tool's force and torque. A tool that moved
// more than kMaxSweep body diagonals in the step is not swept (SB_WARN_TOOL_SWEEP_LIMIT).
constexpr double kMaxSweep = 10;
// Returns what the step's divergence check needs (contact/contact.hpp's ContactCheck).
ContactCheck contact_stage(sb_world* w, double s0, double s1, double h, const double* x0,
                           double* x1, double* v1);

// True when the tool uses tet contact (explicitly, or automatically for thin tools).
bool tool_uses_tets(const sb_world* w, const Tool& tool);

}  // namespace sb
