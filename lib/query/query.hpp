// Read-only queries of a world for the C API: surface, fragments and the state hash. None of
// them allocates: results go into caller buffers, or into scratch reserved when a body is added.
#pragma once
#include <cstdint>

#include "state/world.hpp"

namespace sb {

// Boundary faces (faces of exactly one tet) in tet order, then face order. Writes the first
// `capacity` of them into the buffers that are not NULL (triangles wound outward, 3 a face;
// crack flags; tets) and returns how many there are.
int32_t world_surface(const sb_world* w, int32_t* triangles, uint8_t* crack, int32_t* tets,
                      int32_t capacity);

// Fragment of every tet (connected through shared nodes), numbered by lowest tet, into out
// (tet_count entries); returns the number of fragments.
// Triangles of the material's surface inside cut copies (positions, 9 a triangle): see
// sb_world_get_cut_surface. Writes the first `capacity`, returns the count.
int32_t world_cut_surface(const sb_world* w, double* positions, uint8_t* crack, int32_t* tets,
                          int32_t capacity);
// Whether face f of tet t is on the boundary (no other tet has its three nodes).
bool tet_face_on_surface(const Topology& topo, int32_t t, int f);

int32_t world_tet_fragments(const sb_world* w, int32_t* out);

// The number of fragments, through the world's query scratch.
int32_t world_fragment_count(const sb_world* w);

// Sizes (sb_world_get_counts) and statistics (sb_world_get_stats: energies and momenta computed
// now, the total mass by compensated summation).
void world_counts(const sb_world* w, sb_counts* out);
void world_stats(const sb_world* w, sb_stats* out);

// FNV-1a over everything that evolves: see sb_world_state_hash in softbreak.h.
uint64_t world_state_hash(const sb_world* w);

// The contact stiffness of tool (sb_tool_get_contact_stiffness) into K (3 x 3, row-major).
void tool_contact_stiffness(const sb_world* w, const Tool& tool, double K[9]);

}  // namespace sb
