// A snapshot: everything a frame draws, copied out of a world so that it can be drawn later, on
// another thread, while the world steps on.
#pragma once
#include <cstdint>
#include <vector>

#include "softbreak/softbreak.h"

namespace sbr {

struct ToolShape {
  sb_tool_shape shape = SB_TOOL_SPHERE;
  double radius = 0, half_length = 0, half[3] = {0, 0, 0};
  sb_pose pose;
};

struct Snapshot {
  // Per node.
  std::vector<double> positions;  // 3 x nodes
  std::vector<uint8_t> anchored;  // 1 = anchored
  // Topology, re-read only when the key below changes.
  std::vector<int32_t> triangles;      // 3 x triangles, wound outward; no faces of cut copies
  std::vector<uint8_t> crack;          // per triangle: 1 = made by fracture
  std::vector<int32_t> fragment;       // per triangle: fragment of its tet
  std::vector<int32_t> tet_fragments;  // per tet
  std::vector<int32_t> tet_nodes;      // 4 per tet, read only when the world holds cut copies
  // The material's surface inside cut copies (sb_world_get_cut_surface), drawn instead of their
  // faces, which reach to virtual nodes where there is no material: world positions, re-read at
  // every capture since they move with the nodes.
  std::vector<double> cut_positions;  // 9 x cut triangles, wound outward
  std::vector<uint8_t> cut_crack;     // per cut triangle: 1 = on a cut plane or made by fracture
  std::vector<int32_t> cut_tets;      // per cut triangle: its copy tet
  std::vector<int32_t> spring_ends;
  std::vector<double> spring_rest;
  std::vector<ToolShape> tools;  // alive tools, in id order
  // Cache key of the topology: sb_world_topology_version when it was read (0: none held; the
  // upper 32 bits name the world), and the tet count then.
  uint64_t topology = 0;
  int32_t tets = -1;
  // Scratch for a topology refresh, kept to avoid allocating again.
  std::vector<int32_t> tri_tets;
  std::vector<uint8_t> tet_is_copy;

  int32_t node_count() const { return int32_t(positions.size() / 3); }
  int32_t triangle_count() const { return int32_t(crack.size()); }
  int32_t cut_triangle_count() const { return int32_t(cut_crack.size()); }
  void clear();
};

// Copies the world into s (topology only when its version changed, or, with keep_surface, only
// when s holds no surface of this world yet, or the world has gained a body since). On failure s is
// left empty and the status returned with its message recorded.
sb_status capture(const sb_world* world, Snapshot& s, bool keep_surface = false);

}  // namespace sbr
