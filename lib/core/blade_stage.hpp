// The blade tool's cut (SB_TOOL_BLADE): once a step, after the step's motion, the tets the
// blade's mid-plane has reached are cut by that plane inside them (fracture/cut.hpp).
#pragma once
#include "state/world.hpp"

namespace sb {

// Cuts, for every live blade, the tets that its mid-plane (local y = 0) crosses at the node
// positions after the step and that the rectangle the blade swept from pose_prev to pose (its
// local x-z extent, stretched along its in-plane motion) has reached: a point where the plane
// crosses one of the tet's edges lies in it. A tet is cut whole as soon as the edge enters it,
// so the blade never has to push uncut material apart (which tore the block by fracture ahead
// of it); the cut runs at most one tet ahead of the edge. Nodes are found by one pass over the
// nodes; `list` has room for every tet. Returns the tets cut (events.tets_cut counts them too).
int32_t blade_cut_stage(sb_world* w, int32_t* list);

}  // namespace sb
