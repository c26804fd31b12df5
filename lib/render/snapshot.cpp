#include "snapshot.hpp"

#include <cstdio>
#include <cstring>

#include "base/error.hpp"

namespace sbr {

void Snapshot::clear() {
  positions.clear();
  anchored.clear();
  triangles.clear();
  crack.clear();
  fragment.clear();
  tet_fragments.clear();
  tet_nodes.clear();
  cut_positions.clear();
  cut_crack.clear();
  cut_tets.clear();
  spring_ends.clear();
  spring_rest.clear();
  tools.clear();
  topology = 0;
  tets = -1;
}

namespace {

// The cut copies' material surface at the current positions. A copy has at most 10 triangles: its
// cut face (3 or 4 corners) and up to 4 boundary faces, each clipped to at most 4 corners.
sb_status read_cut_surface(const sb_world* w, const sb_counts& c, Snapshot& s) {
  const size_t room = size_t(10) * size_t(c.cut_tets);
  s.cut_positions.resize(9 * room);
  s.cut_crack.resize(room);
  s.cut_tets.resize(room);
  int32_t tris = 0;
  sb_status st = sb_world_get_cut_surface(w, s.cut_positions.data(), s.cut_crack.data(),
                                          s.cut_tets.data(), int32_t(room), &tris);
  if (st) return st;
  if (size_t(tris) > room)
    return sb::fail(SB_ERR_INTERNAL,
                    "sb_render_snapshot_capture: %d cut triangles for %d cut tets, more than the "
                    "%zu a copy's faces can give",
                    tris, c.cut_tets, room);
  s.cut_positions.resize(size_t(9) * size_t(tris));
  s.cut_crack.resize(size_t(tris));
  s.cut_tets.resize(size_t(tris));
  return SB_OK;
}

sb_status read_topology(const sb_world* w, const sb_counts& c, Snapshot& s) {
  // One call with room for every face of every tet (the most a surface can have), not a
  // counting call and then a filling one: extracting the surface is the costly part.
  const size_t room = size_t(4) * size_t(c.tets);
  s.triangles.resize(3 * room);
  s.crack.resize(room);
  s.tri_tets.resize(room);
  int32_t tris = 0;
  sb_status st = sb_world_get_surface(w, s.triangles.data(), s.crack.data(), s.tri_tets.data(),
                                      int32_t(room), &tris);
  if (st) return st;
  s.triangles.resize(size_t(3) * size_t(tris));
  s.crack.resize(size_t(tris));
  s.tri_tets.resize(size_t(tris));
  s.fragment.resize(size_t(tris));
  s.tet_fragments.resize(size_t(c.tets));
  if (c.tets > 0 && (st = sb_world_get_tet_fragments(w, s.tet_fragments.data(), c.tets))) return st;
  for (int32_t i = 0; i < tris; ++i) {
    const int32_t t = s.tri_tets[size_t(i)];
    s.fragment[size_t(i)] = t >= 0 && t < c.tets ? s.tet_fragments[size_t(t)] : 0;
  }
  s.tet_nodes.clear();
  if (c.cut_tets > 0) {
    // A cut copy's faces reach to its virtual nodes, where it has no material: they are left
    // out, and the cut surface (already read, and listing every copy: each has a cut face)
    // drawn instead. Its tets' nodes give the copies' strain colour.
    s.tet_is_copy.assign(size_t(c.tets), 0);
    for (const int32_t t : s.cut_tets)
      if (t >= 0 && t < c.tets) s.tet_is_copy[size_t(t)] = 1;
    int32_t kept = 0;
    for (int32_t i = 0; i < tris; ++i) {
      const int32_t t = s.tri_tets[size_t(i)];
      if (t >= 0 && t < c.tets && s.tet_is_copy[size_t(t)]) continue;
      for (int k = 0; k < 3; ++k)
        s.triangles[size_t(3 * kept + k)] = s.triangles[size_t(3 * i + k)];
      s.crack[size_t(kept)] = s.crack[size_t(i)];
      s.fragment[size_t(kept)] = s.fragment[size_t(i)];
      s.tri_tets[size_t(kept)] = t;
      ++kept;
    }
    s.triangles.resize(size_t(3) * size_t(kept));
    s.crack.resize(size_t(kept));
    s.fragment.resize(size_t(kept));
    s.tri_tets.resize(size_t(kept));
    s.tet_nodes.resize(size_t(4) * size_t(c.tets));
    if ((st = sb_world_get_tets(w, s.tet_nodes.data(), c.tets))) return st;
  }
  s.spring_ends.resize(size_t(2) * size_t(c.springs));
  s.spring_rest.resize(size_t(c.springs));
  if (c.springs > 0 &&
      (st = sb_world_get_springs(w, s.spring_ends.data(), s.spring_rest.data(), c.springs)))
    return st;
  return SB_OK;
}

// Alive tools in id order. Ids are never reused; a destroyed one answers SB_ERR_RANGE "was
// destroyed" and the first id past the last answers SB_ERR_RANGE "does not exist". The probe's
// message is not this call's failure, so the thread's last error is put back afterwards.
sb_status read_tools(const sb_world* w, Snapshot& s) {
  thread_local char saved[4096];  // as large as the core's message buffer; never allocates
  std::snprintf(saved, sizeof saved, "%s", sb_last_error());
  s.tools.clear();
  sb_status result = SB_OK;
  for (int32_t id = 0; id < (1 << 24); ++id) {
    sb_tool_def d;
    const sb_status st = sb_tool_get_def(w, id, &d);
    if (st == SB_OK) {
      ToolShape t;
      t.shape = d.shape;
      t.radius = d.radius;
      t.half_length = d.half_length;
      for (int k = 0; k < 3; ++k) t.half[k] = d.half_extents[k];
      t.pose = d.pose;
      s.tools.push_back(t);
      continue;
    }
    if (st == SB_ERR_RANGE && std::strstr(sb_last_error(), "destroyed")) continue;
    if (st != SB_ERR_RANGE) result = st;
    break;
  }
  if (result == SB_OK) sb::fail(SB_OK, "%s", saved);
  return result;
}

}  // namespace

sb_status capture(const sb_world* w, Snapshot& s, bool keep_surface) {
  if (!w) return sb::fail(SB_ERR_NULL, "sb_render_snapshot_capture: world is NULL");
  sb_counts c;
  uint64_t version = 0;
  sb_status st = sb_world_get_counts(w, &c);
  if (st == SB_OK) st = sb_world_topology_version(w, &version);
  // No two worlds share a version, so a surface of another world (even one at the address of a
  // destroyed one) is never taken for this one's.
  const bool same = s.topology != 0 && version == s.topology;
  // Keeping the surface is sound for the same world with no body added since (the same tets):
  // splits only append nodes, so the old triangles still name the same nodes; only the newest
  // crack faces are missing.
  const bool keep =
      keep_surface && s.topology != 0 && version >> 32 == s.topology >> 32 && c.tets == s.tets;
  // The cut surface first: it moves with the nodes, and a topology refresh needs its copies.
  if (st == SB_OK) {
    if (c.cut_tets > 0) {
      st = read_cut_surface(w, c, s);
    } else {
      s.cut_positions.clear(), s.cut_crack.clear(), s.cut_tets.clear();
    }
  }
  if (st == SB_OK && !same && !keep) {
    s.topology = 0;  // until the refresh is complete
    st = read_topology(w, c, s);
    if (st == SB_OK) s.topology = version, s.tets = c.tets;
  }
  if (st == SB_OK) {
    s.positions.resize(size_t(3) * size_t(c.nodes));
    s.anchored.resize(size_t(c.nodes));
    if (c.nodes > 0 && (st = sb_world_get_positions(w, s.positions.data(), c.nodes)) == SB_OK)
      st = sb_world_get_anchors(w, s.anchored.data(), c.nodes);
  }
  if (st == SB_OK) st = read_tools(w, s);
  if (st != SB_OK) s.clear();
  return st;
}

}  // namespace sbr
