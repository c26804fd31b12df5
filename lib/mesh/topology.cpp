#include "mesh/topology.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "mesh/mesh_data.hpp"

namespace sb {

void Topology::reserve(int32_t nodes, int32_t tets, int32_t springs) {
  if (nodes > node_capacity) {
    node_first_corner.resize(size_t(nodes), -1);
    node_first_end.resize(size_t(nodes), -1);
    row_start.resize(size_t(nodes), 0);
    row_len.resize(size_t(nodes), 0);
    row_cap.resize(size_t(nodes), 0);
    row_lead.resize(size_t(nodes), 0);
    row_dirty.resize(size_t(nodes), 0);
    row_dirty_list.resize(size_t(nodes), 0);
    row_chunk_max.resize(size_t(nodes / kRowChunk) + 1, -1);
    node_capacity = nodes;
  }
  tet_nodes.reserve(size_t(4) * size_t(tets));
  corner_next.reserve(size_t(4) * size_t(tets));
  corner_mass.reserve(size_t(4) * size_t(tets));
  tet_outer_faces.reserve(size_t(tets));
  tet_rest_height.reserve(size_t(4) * size_t(tets));
  tet_max_height.reserve(size_t(tets));
  tet_edge_k.reserve(size_t(6) * size_t(tets));
  tet_k.reserve(size_t(tets));
  tet_fraction.reserve(size_t(tets));
  tet_phi.reserve(size_t(4) * size_t(tets));
  tet_capacity = std::max(tet_capacity, tets);
  tet_block_stamp.resize(size_t(tet_capacity / kTetBlock) + 1, 0);
  if (springs > spring_capacity) {
    spring_nodes.resize(size_t(2) * size_t(springs));
    spring_rest.resize(size_t(springs));
    spring_rest0.resize(size_t(springs));
    spring_tets.resize(size_t(springs));
    spring_k.resize(size_t(springs));
    end_next.resize(size_t(2) * size_t(springs));
    end_prev.resize(size_t(2) * size_t(springs));
    spring_capacity = springs;
  }
  // Every row with its slack (2 entries a spring, kRowSlack a node), and as much again as half
  // the springs' entries for rows that outgrow their room until the next compaction.
  const size_t entries =
      size_t(3) * size_t(spring_capacity) + size_t(kRowSlack) * size_t(node_capacity);
  if (entries > row_entries.size()) row_entries.resize(entries, 0);
  rows_valid = false;
}

void Topology::mark_row(int32_t n) {
  if (!rows_valid || row_dirty[size_t(n)]) return;
  row_dirty[size_t(n)] = 1;
  row_dirty_list[size_t(row_dirty_count++)] = n;
}

bool Topology::write_row(int32_t n) {
  int32_t degree = 0;
  for (int32_t e = node_first_end[size_t(n)]; e >= 0; e = end_next[size_t(e)]) ++degree;
  if (degree > row_cap[size_t(n)]) {
    const int64_t cap = int64_t(degree) + kRowSlack;
    if (int64_t(row_used) + cap > int64_t(row_entries.size())) return false;
    row_start[size_t(n)] = row_used;
    row_cap[size_t(n)] = int32_t(cap);
    row_used += cap;
  }
  int32_t* row = &row_entries[size_t(row_start[size_t(n)])];
  int32_t len = 0;
  for (int32_t e = node_first_end[size_t(n)]; e >= 0; e = end_next[size_t(e)]) {
    // Insertion sort by spring index as the row is written (rows are short).
    const int32_t v = (e & 1) ? ~(e >> 1) : (e >> 1);
    const int32_t key = e >> 1;
    int32_t j = len++;
    for (; j > 0; --j) {
      const int32_t u = row[j - 1];
      if ((u < 0 ? ~u : u) < key) break;
      row[j] = u;
    }
    row[j] = v;
  }
  row_len[size_t(n)] = len;
  if (len > 0) {  // (sorted by spring index: the last entry is the largest)
    int32_t& most = row_chunk_max[size_t(n / kRowChunk)];
    most = std::max(most, row[len - 1] < 0 ? ~row[len - 1] : row[len - 1]);
  }
  int32_t lead = 0;
  while (lead < len && row[lead] < 0) ++lead;
  bool simple = true;
  for (int32_t j = lead + 1; j < len && simple; ++j) simple = row[j] == row[j - 1] + 1;
  row_lead[size_t(n)] = simple ? lead : -1;
  return true;
}

void Topology::build_all_rows() {
  row_used = 0;
  std::fill(row_chunk_max.begin(), row_chunk_max.end(), -1);
  for (int32_t n = 0; n < node_capacity; ++n) {
    row_cap[size_t(n)] = 0;
    row_len[size_t(n)] = 0;
    row_lead[size_t(n)] = 0;
  }
  // Fits: the rows hold 2 entries a spring and kRowSlack a node, within the reserved size.
  for (int32_t n = 0; n < node_count; ++n) write_row(n);
  rows_valid = true;
}

void Topology::refresh_rows() {
  bool rebuild = !rows_valid;
  for (int32_t i = 0; i < row_dirty_count && !rebuild; ++i)
    rebuild = !write_row(row_dirty_list[size_t(i)]);
  for (int32_t i = 0; i < row_dirty_count; ++i) row_dirty[size_t(row_dirty_list[size_t(i)])] = 0;
  row_dirty_count = 0;
  if (rebuild) build_all_rows();
}

void Topology::link_end(int32_t end, int32_t n) {
  mark_row(n);
  const int32_t head = node_first_end[size_t(n)];
  end_prev[size_t(end)] = -1;
  end_next[size_t(end)] = head;
  if (head >= 0) end_prev[size_t(head)] = end;
  node_first_end[size_t(n)] = end;
}

void Topology::unlink_end(int32_t end) {
  const int32_t n = spring_nodes[size_t(end)];
  mark_row(n);
  const int32_t p = end_prev[size_t(end)], q = end_next[size_t(end)];
  if (p >= 0) {
    end_next[size_t(p)] = q;
  } else {
    node_first_end[size_t(n)] = q;
  }
  if (q >= 0) end_prev[size_t(q)] = p;
}

int32_t Topology::add_spring(int32_t a, int32_t b, double l0, int32_t n, double k) {
  const int32_t s = spring_count++;
  spring_nodes[size_t(2 * s)] = a;
  spring_nodes[size_t(2 * s + 1)] = b;
  spring_rest[size_t(s)] = l0;
  spring_rest0[size_t(s)] = l0;
  spring_tets[size_t(s)] = n;
  spring_k[size_t(s)] = k;
  link_end(2 * s, a);
  link_end(2 * s + 1, b);
  return s;
}

void Topology::remove_spring(int32_t s) {
  unlink_end(2 * s);
  unlink_end(2 * s + 1);
  const int32_t last = --spring_count;
  if (s == last) return;
  // Move the last spring into slot s and re-point the list links that named it.
  for (int e = 0; e < 2; ++e) {
    const int32_t from = 2 * last + e, to = 2 * s + e;
    spring_nodes[size_t(to)] = spring_nodes[size_t(from)];
    mark_row(spring_nodes[size_t(to)]);  // its entry names the spring by its new index
    end_prev[size_t(to)] = end_prev[size_t(from)];
    end_next[size_t(to)] = end_next[size_t(from)];
    if (end_prev[size_t(to)] >= 0) {
      end_next[size_t(end_prev[size_t(to)])] = to;
    } else {
      node_first_end[size_t(spring_nodes[size_t(to)])] = to;
    }
    if (end_next[size_t(to)] >= 0) end_prev[size_t(end_next[size_t(to)])] = to;
  }
  spring_rest[size_t(s)] = spring_rest[size_t(last)];
  spring_rest0[size_t(s)] = spring_rest0[size_t(last)];
  spring_tets[size_t(s)] = spring_tets[size_t(last)];
  spring_k[size_t(s)] = spring_k[size_t(last)];
}

double Topology::spring_k_of_tets(int32_t a, int32_t b) const {
  double k = 0;
  for (int32_t c = node_first_corner[size_t(a)]; c >= 0; c = corner_next[size_t(c)]) {
    const int32_t t = c >> 2, ca = c & 3;
    const int32_t* n = &tet_nodes[size_t(4 * t)];
    for (int e = 0; e < 6; ++e) {
      const int c0 = kEdgeCorners[e][0], c1 = kEdgeCorners[e][1];
      if ((c0 == ca && n[c1] == b) || (c1 == ca && n[c0] == b)) k += tet_edge_k[size_t(6 * t + e)];
    }
  }
  return k;
}

bool tet_edge_shares(const double* p0, const double* p1, const double* p2, const double* p3,
                     double youngs_modulus, double exponent, double out[6]) {
  const double* p[4] = {p0, p1, p2, p3};
  const double volume = tet_volume6(p0, p1, p2, p3) / 6.0;
  double len2[6], weight[6], total = 0;
  for (int e = 0; e < 6; ++e) {
    const double* a = p[kEdgeCorners[e][0]];
    const double* b = p[kEdgeCorners[e][1]];
    len2[e] = (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
              (a[2] - b[2]) * (a[2] - b[2]);
    weight[e] = exponent == 0 ? 1.0 : std::pow(len2[e], exponent);
    total += weight[e];
  }
  bool ok = true;
  for (int e = 0; e < 6; ++e) {
    out[e] = 6.0 * youngs_modulus * volume * (weight[e] / total) / len2[e];
    ok = ok && std::isfinite(out[e]) && out[e] > 0;
  }
  return ok;
}

int32_t Topology::find_spring(int32_t a, int32_t b) const {
  for (int32_t e = node_first_end[size_t(a)]; e >= 0; e = end_next[size_t(e)]) {
    if (spring_nodes[size_t(e ^ 1)] == b) return e >> 1;
  }
  return -1;
}

void Topology::link_corner(int32_t corner, int32_t n) {
  tet_nodes[size_t(corner)] = n;
  ++tet_block_stamp[size_t(corner / (4 * kTetBlock))];
  corner_next[size_t(corner)] = node_first_corner[size_t(n)];
  node_first_corner[size_t(n)] = corner;
}

void Topology::unlink_corner(int32_t corner) {
  const int32_t n = tet_nodes[size_t(corner)];
  int32_t* link = &node_first_corner[size_t(n)];
  while (*link != corner) link = &corner_next[size_t(*link)];
  *link = corner_next[size_t(corner)];
}

int32_t Topology::corner_count(int32_t n) const {
  int32_t count = 0;
  for (int32_t c = node_first_corner[size_t(n)]; c >= 0; c = corner_next[size_t(c)]) ++count;
  return count;
}

namespace {
using Tri = std::array<int32_t, 3>;
Tri sorted_face(const int32_t* t, int f) {
  Tri k = {t[kFaceCorners[f][0]], t[kFaceCorners[f][1]], t[kFaceCorners[f][2]]};
  std::sort(k.begin(), k.end());
  return k;
}
struct FaceKey {
  Tri nodes;
  int32_t tet, face;
  bool operator<(const FaceKey& o) const {
    if (nodes != o.nodes) return nodes < o.nodes;
    if (tet != o.tet) return tet < o.tet;
    return face < o.face;
  }
};
void sorted_faces(const Topology& topo, int32_t first_tet, std::vector<FaceKey>& keys) {
  keys.clear();
  keys.reserve(size_t(4) * size_t(topo.tet_count - first_tet));
  for (int32_t t = first_tet; t < topo.tet_count; ++t) {
    for (int f = 0; f < 4; ++f)
      keys.push_back({sorted_face(&topo.tet_nodes[size_t(4 * t)], f), t, f});
  }
  std::sort(keys.begin(), keys.end());
}
}  // namespace

void append_mesh(Topology& topo, const MeshData& mesh, const std::vector<double>& rest,
                 const SpringMaterial& material) {
  const bool from_material = material.youngs_modulus > 0;
  if (topo.tet_count == 0) topo.material_springs = from_material;
  if (!from_material) topo.paper_k = material.spring_k;
  const int32_t node0 = topo.node_count, tet0 = topo.tet_count;
  topo.rows_valid = false;  // every row is built again before the next gather
  topo.node_count += mesh.node_count();
  for (int32_t t = 0; t < mesh.tet_count(); ++t) {
    const int32_t tet = topo.tet_count++;
    topo.tet_nodes.resize(size_t(4) * size_t(topo.tet_count));
    topo.corner_next.resize(size_t(4) * size_t(topo.tet_count));
    topo.corner_mass.resize(size_t(4) * size_t(topo.tet_count), 0.0);
    topo.tet_outer_faces.push_back(0);
    for (int c = 0; c < 4; ++c) topo.link_corner(4 * tet + c, node0 + mesh.tets[size_t(4 * t + c)]);
    const int32_t* n = &topo.tet_nodes[size_t(4 * tet)];
    double h[4];
    tet_heights(&rest[size_t(3 * n[0])], &rest[size_t(3 * n[1])], &rest[size_t(3 * n[2])],
                &rest[size_t(3 * n[3])], h);
    for (int f = 0; f < 4; ++f) topo.tet_rest_height.push_back(h[f]);
    topo.tet_max_height.push_back(std::max(std::max(h[0], h[1]), std::max(h[2], h[3])));
    double share[6] = {0, 0, 0, 0, 0, 0};
    if (from_material)
      tet_edge_shares(&rest[size_t(3 * n[0])], &rest[size_t(3 * n[1])], &rest[size_t(3 * n[2])],
                      &rest[size_t(3 * n[3])], material.youngs_modulus,
                      material.edge_share_exponent, share);
    for (double k : share) topo.tet_edge_k.push_back(k);
    // (the paper's mode: the one k, which the guard reads per tet once a cut made copies)
    topo.tet_k.push_back(from_material ? 0 : material.spring_k);
    topo.tet_fraction.push_back(1.0);
    for (int c = 0; c < 4; ++c) topo.tet_phi.push_back(1.0);
  }
  // Springs: the unique tet edges, sorted so the order does not depend on the tet order's hash
  // (each edge with the tet edge it came from, 6 t + e, so that its shares are summed in tet
  // order).
  std::vector<std::pair<uint64_t, int64_t>> edges;
  edges.reserve(size_t(6) * size_t(mesh.tet_count()));
  for (int32_t t = tet0; t < topo.tet_count; ++t) {
    const int32_t* n = &topo.tet_nodes[size_t(4 * t)];
    for (int e = 0; e < 6; ++e) {
      const int32_t n0 = n[kEdgeCorners[e][0]], n1 = n[kEdgeCorners[e][1]];
      const uint32_t a = uint32_t(std::min(n0, n1)), b = uint32_t(std::max(n0, n1));
      edges.push_back({(uint64_t(a) << 32) | b, int64_t(6) * t + e});
    }
  }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    double k = 0;
    for (; j < edges.size() && edges[j].first == edges[i].first; ++j)
      k += topo.tet_edge_k[size_t(edges[j].second)];
    const int32_t a = int32_t(edges[i].first >> 32), b = int32_t(edges[i].first & 0xffffffffu);
    const double dx = rest[size_t(3 * a)] - rest[size_t(3 * b)];
    const double dy = rest[size_t(3 * a + 1)] - rest[size_t(3 * b + 1)];
    const double dz = rest[size_t(3 * a + 2)] - rest[size_t(3 * b + 2)];
    topo.add_spring(a, b, std::sqrt(dx * dx + dy * dy + dz * dz), int32_t(j - i),
                    from_material ? k : material.spring_k);
    i = j;
  }
  // The guard's stiffness of each tet: the mean k of its springs as added.
  if (from_material) {
    for (int32_t t = tet0; t < topo.tet_count; ++t) {
      const int32_t* n = &topo.tet_nodes[size_t(4 * t)];
      double sum = 0;
      for (const auto& e : kEdgeCorners)
        sum += topo.spring_k[size_t(topo.find_spring(n[e[0]], n[e[1]]))];
      topo.tet_k[size_t(t)] = sum / 6.0;
    }
  }
  // Outer faces: a face of this mesh that no other tet shares.
  std::vector<FaceKey> keys;
  sorted_faces(topo, tet0, keys);
  for (size_t i = 0; i < keys.size();) {
    size_t j = i;
    while (j < keys.size() && keys[j].nodes == keys[i].nodes) ++j;
    if (j - i == 1) topo.tet_outer_faces[size_t(keys[i].tet)] |= uint8_t(1u << keys[i].face);
    i = j;
  }
}

// Union-find over tets, joined through each node's corner list, in parent (tet_count). A root
// is the lowest tet of its component and every other entry points to a lower tet.
int32_t Topology::append_tet_like(int32_t from, const int32_t nodes[4]) {
  const int32_t t = tet_count++;
  tet_nodes.resize(size_t(4) * size_t(tet_count));
  corner_next.resize(size_t(4) * size_t(tet_count));
  corner_mass.resize(size_t(4) * size_t(tet_count), 0.0);
  for (int c = 0; c < 4; ++c) link_corner(4 * t + c, nodes[c]);
  tet_outer_faces.push_back(tet_outer_faces[size_t(from)]);
  for (int f = 0; f < 4; ++f) tet_rest_height.push_back(tet_rest_height[size_t(4 * from + f)]);
  tet_max_height.push_back(tet_max_height[size_t(from)]);
  for (int e = 0; e < 6; ++e) tet_edge_k.push_back(tet_edge_k[size_t(6 * from + e)]);
  tet_k.push_back(tet_k[size_t(from)]);
  tet_fraction.push_back(tet_fraction[size_t(from)]);
  for (int c = 0; c < 4; ++c) tet_phi.push_back(tet_phi[size_t(4 * from + c)]);
  return t;
}

void Topology::paper_shares_from_springs(int32_t first_tet) {
  for (int32_t t = first_tet; t < tet_count; ++t)
    for (int e = 0; e < 6; ++e) {
      const int32_t s = find_spring(tet_nodes[size_t(4 * t + kEdgeCorners[e][0])],
                                    tet_nodes[size_t(4 * t + kEdgeCorners[e][1])]);
      tet_edge_k[size_t(6 * t + e)] =
          s >= 0 ? spring_k[size_t(s)] / double(spring_tets[size_t(s)]) : 0.0;
    }
}

void join_tets(const Topology& topo, int32_t* parent) {
  for (int32_t t = 0; t < topo.tet_count; ++t) parent[t] = t;
  auto find = [&](int32_t t) {
    while (parent[t] != t) {
      parent[t] = parent[parent[t]];
      t = parent[t];
    }
    return t;
  };
  for (int32_t n = 0; n < topo.node_count; ++n) {
    const int32_t c0 = topo.node_first_corner[size_t(n)];
    if (c0 < 0) continue;
    for (int32_t c = topo.corner_next[size_t(c0)]; c >= 0; c = topo.corner_next[size_t(c)]) {
      const int32_t a = find(c0 >> 2), b = find(c >> 2);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  }
}

int32_t tet_fragments(const Topology& topo, int32_t* out) {
  join_tets(topo, out);
  // In place: in tet order a root gets the next label, and any other tet the label its lower
  // parent already has (labels are stored as -1 - label until the end).
  int32_t count = 0;
  for (int32_t t = 0; t < topo.tet_count; ++t) out[t] = out[t] == t ? -1 - count++ : out[out[t]];
  for (int32_t t = 0; t < topo.tet_count; ++t) out[t] = -1 - out[t];
  return count;
}

}  // namespace sb
