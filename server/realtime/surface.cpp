#include "realtime/surface.hpp"

#include <algorithm>

namespace sbs::rt {

namespace {

// The library's face order of a tet, each wound outward (sb_world_get_surface's order).
constexpr int kFaceCorners[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};

}  // namespace

bool SurfaceOrigin::take(const sb_world* world, sb_status* status) {
  sb_counts c;
  *status = sb_world_get_counts(world, &c);
  if (*status != SB_OK) return false;
  node_capacity = c.capacity_nodes;
  outer_faces.assign(size_t(std::max(c.capacity_tets, 0)), 0);  // (room for the tets cuts add)
  *status = sb_world_get_tet_outer_faces(world, outer_faces.data(), c.capacity_tets);
  return *status == SB_OK;
}

void SurfaceCopy::reserve(int32_t tets, int32_t node_capacity) {
  const size_t faces = size_t(4) * size_t(std::max(tets, 0));
  triangles.assign(3 * faces, 0);
  crack.assign(faces, 0);
  tet_fragments.assign(size_t(std::max(tets, 0)), 0);
  node_head_.assign(size_t(std::max(node_capacity, 0)), -1);
  corner_next_.assign(faces, -1);
  triangle_count = fragments = 0;
}

sb_status SurfaceCopy::read(const sb_world* world) {
  const int32_t tets = int32_t(tet_fragments.size());
  triangle_count = fragments = 0;
  int32_t count = 0;
  sb_status st =
      sb_world_get_surface(world, triangles.data(), crack.data(), nullptr, 4 * tets, &count);
  if (st == SB_OK) st = sb_world_get_tet_fragments(world, tet_fragments.data(), tets);
  if (st != SB_OK) return st;
  triangle_count = count;
  // Fragments are numbered 0.. in order of their lowest tet: the count is the largest plus one.
  for (int32_t t = 0; t < tets; ++t) fragments = std::max(fragments, tet_fragments[size_t(t)] + 1);
  return SB_OK;
}

sb_status SurfaceCopy::compute(const int32_t* tets, int32_t tet_count,
                               const SurfaceOrigin& origin) {
  triangle_count = fragments = 0;
  const int32_t nodes = std::min<int32_t>(origin.node_capacity, int32_t(node_head_.size()));
  if (tet_count < 0 || size_t(tet_count) > tet_fragments.size() ||
      size_t(tet_count) > origin.outer_faces.size())
    return SB_ERR_CAPACITY;
  for (int32_t c = 0; c < 4 * tet_count; ++c)
    if (tets[c] < 0 || tets[c] >= nodes) return SB_ERR_CAPACITY;
  // The tets at each node (each corner linked into its node's list).
  std::fill(node_head_.begin(), node_head_.begin() + nodes, -1);
  for (int32_t c = 4 * tet_count - 1; c >= 0; --c) {
    corner_next_[size_t(c)] = node_head_[size_t(tets[c])];
    node_head_[size_t(tets[c])] = c;
  }
  // A face is on the boundary when no other tet has its three nodes (as the library decides).
  int32_t count = 0;
  for (int32_t t = 0; t < tet_count; ++t)
    for (int f = 0; f < 4; ++f) {
      const int32_t a = tets[4 * t + kFaceCorners[f][0]], b = tets[4 * t + kFaceCorners[f][1]],
                    c = tets[4 * t + kFaceCorners[f][2]];
      bool shared = false;
      for (int32_t k = node_head_[size_t(a)]; k >= 0 && !shared; k = corner_next_[size_t(k)]) {
        const int32_t* o = tets + 4 * (k >> 2);
        if ((k >> 2) == t) continue;
        shared = (o[0] == b || o[1] == b || o[2] == b || o[3] == b) &&
                 (o[0] == c || o[1] == c || o[2] == c || o[3] == c);
      }
      if (shared) continue;
      triangles[size_t(3 * count)] = a, triangles[size_t(3 * count + 1)] = b,
                           triangles[size_t(3 * count + 2)] = c;
      crack[size_t(count)] = (origin.outer_faces[size_t(t)] >> f) & 1 ? 0 : 1;
      ++count;
    }
  triangle_count = count;
  // Fragments: tets joined through shared nodes (union by the lower index), labelled in order
  // of their lowest tet, as sb_world_get_tet_fragments labels them.
  int32_t* parent = tet_fragments.data();
  for (int32_t t = 0; t < tet_count; ++t) parent[t] = t;
  auto find = [&](int32_t t) {
    while (parent[t] != t) t = parent[t] = parent[parent[t]];
    return t;
  };
  for (int32_t n = 0; n < nodes; ++n) {
    const int32_t c0 = node_head_[size_t(n)];
    if (c0 < 0) continue;
    for (int32_t c = corner_next_[size_t(c0)]; c >= 0; c = corner_next_[size_t(c)]) {
      const int32_t a = find(c0 >> 2), b = find(c >> 2);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  }
  for (int32_t t = 0; t < tet_count; ++t)
    parent[t] = parent[t] == t ? -1 - fragments++ : parent[parent[t]];
  for (int32_t t = 0; t < tet_count; ++t) parent[t] = -1 - parent[t];
  return SB_OK;
}

}  // namespace sbs::rt
