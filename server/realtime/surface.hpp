// The surface (boundary triangles, crack flags) and fragment count of a world's topology, into
// buffers sized once for the body. Two ways to fill it: read() asks the library on the loop
// thread (its allocation-free queries walk the world); compute() derives the same triangles,
// flags and count from a copy of the tets alone, so that the viewer thread can do it and the
// loop thread only copies the tets after a split (on a 160 000-tet body the library's queries
// take about 20 ms, twenty 1 kHz ticks).
#pragma once
#include <cstdint>
#include <vector>

#include "softbreak/softbreak.h"

namespace sbs::rt {

// What compute() needs of the body: which tet faces were on its surface when it was added (a
// face made by fracture later is a crack face; a cut's copy has its tet's), from the library
// (sb_world_get_tet_outer_faces), with room for every tet cuts may add.
struct SurfaceOrigin {
  std::vector<uint8_t> outer_faces;  // per tet: bit f set when face f was on the surface
  int32_t node_capacity = 0;
  // False (with the library's status in *status) when the world's queries fail.
  bool take(const sb_world* world, sb_status* status);
};

struct SurfaceCopy {
  std::vector<int32_t> triangles;      // 3 x triangle_count, wound outward
  std::vector<uint8_t> crack;          // per triangle: 1 = made by fracture
  std::vector<int32_t> tet_fragments;  // per tet: its fragment
  int32_t triangle_count = 0;
  int32_t fragments = 0;

  // Room for a body of tets tets: 4 faces a tet is the most its surface can have (and, for
  // compute(), lists over node_capacity nodes).
  void reserve(int32_t tets, int32_t node_capacity = 0);
  // Reads the world's surface and fragments; allocates nothing. A world of more tets than
  // reserved for, or a failed query, leaves the copy empty and returns the library's status.
  sb_status read(const sb_world* world);
  // The same from tets (4 x tet_count node indices, as sb_world_get_tets gives them) and the
  // body's origin: the library's order (tet order, then its face order) and flags. Allocates
  // nothing; more tets or nodes than reserved for leave the copy empty (SB_ERR_CAPACITY).
  sb_status compute(const int32_t* tets, int32_t tet_count, const SurfaceOrigin& origin);

 private:
  std::vector<int32_t> node_head_, corner_next_;  // the tets at each node, as linked corners
};

}  // namespace sbs::rt
