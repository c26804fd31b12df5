// Operations on a world, used by the C API: adding bodies, the derived constants, the step
// (step.cpp). The world's data is lib/state/world.hpp.
#pragma once
#include <cstdint>

#include "mesh/mesh_data.hpp"
#include "state/world.hpp"

namespace sb {

// Chunks of the pass over every node (core/step.cpp), for the world's pool. The force pass's
// results do not depend on them at all; the integrator's energy sums are added per node chunk,
// so kNodeChunk fixes their order whatever the thread count.
constexpr int32_t kSpringChunk = 2048;
constexpr int32_t kTetChunk = 2048;
constexpr int32_t kNodeChunk = 512;

// A new world's topology version: its serial number in the process in the upper 32 bits, no
// changes yet in the lower (see sb_world_topology_version).
uint64_t new_world_version();

// Whether bodies of add_nodes nodes and add_tets tets fit: supported sizes, max_nodes, and the
// machine's memory for everything reserved for them (4 nodes a tet, 6 springs a tet).
sb_status world_check_room(const sb_world* w, int64_t add_nodes, int64_t add_tets,
                           const char* what);
sb_status world_add_mesh(sb_world* w, MeshData& mesh, const char* what);
sb_status world_step(sb_world* w);          // one step of dt (its substeps included)
void world_refresh_constants(sb_world* w);  // after def or mass changes
int32_t world_auto_capacity(const sb_world* w, int32_t tets_total);
// Anchors every node whose current position lies in the box [lo, hi]; returns how many.
int32_t world_anchor_region(sb_world* w, const double lo[3], const double hi[3]);

}  // namespace sb
