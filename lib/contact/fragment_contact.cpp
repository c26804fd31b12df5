#include "contact/fragment_contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "physics/closest.hpp"

namespace sb {

namespace {

constexpr int kPasses = 8;   // narrow-phase passes: a push can move a face into another node
constexpr int kChoices = 4;  // nearest surface triangles tried as a node's way out
// Pushes of a node with no free way out (caught in a closed crack of the fragment it is in)
// until the broad phase is made again: each pries the crack's lips apart a little (the paper
// press keeps fewer overlaps with two than with one), more only push it back and forth between
// them at the cost of a full search every pass (eight cost 20 times the rest of the stage).
constexpr int kStuckPushes = 2;

// A way out for a node inside another fragment: the face (its corners q, the closest point's
// barycentric weights w, the point c) and the squared distance to it. A face has 3 corners
// (q[3] = -1); a copy's cut plane is spanned by its tet's 4.
struct Exit {
  int32_t q[4];
  double w[4], c[3], d2;
};

inline void sub3(const double* a, const double* b, double* o) {
  o[0] = a[0] - b[0], o[1] = a[1] - b[1], o[2] = a[2] - b[2];
}
inline double dot3(const double* a, const double* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
inline void cross3(const double* a, const double* b, double* o) {
  o[0] = a[1] * b[2] - a[2] * b[1];
  o[1] = a[2] * b[0] - a[0] * b[2];
  o[2] = a[0] * b[1] - a[1] * b[0];
}

// Signed distances of p from the planes of tet t's four faces (kFaceCorners, outward positive)
// and their unit normals. False for an inverted or degenerate tet.
bool face_distances(const Topology& topo, const double* x, int32_t t, const double* p, double s[4],
                    double n[4][3], double* height = nullptr) {
  const int32_t* tn = &topo.tet_nodes[4 * size_t(t)];
  double e1[3], e2[3], e3[3], c[3];
  sub3(x + 3 * tn[1], x + 3 * tn[0], e1);
  sub3(x + 3 * tn[2], x + 3 * tn[0], e2);
  sub3(x + 3 * tn[3], x + 3 * tn[0], e3);
  cross3(e2, e3, c);
  if (!(dot3(e1, c) > 0)) return false;
  for (int f = 0; f < 4; ++f) {
    const double* q0 = x + 3 * tn[kFaceCorners[f][0]];
    sub3(x + 3 * tn[kFaceCorners[f][1]], q0, e1);
    sub3(x + 3 * tn[kFaceCorners[f][2]], q0, e2);
    cross3(e1, e2, c);
    const double len = std::sqrt(dot3(c, c));
    if (!(len > 0)) return false;
    for (int k = 0; k < 3; ++k) n[f][k] = c[k] / len;
    double d[3];
    sub3(p, q0, d);
    s[f] = dot3(n[f], d);
    if (height) {  // corner f's distance from face f's plane (face f leaves corner f out)
      sub3(q0, x + 3 * tn[f], d);
      height[f] = dot3(n[f], d);
      if (!(height[f] > 0)) return false;
    }
  }
  return true;
}

inline double det3(const double* a, const double* b, const double* c) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
         a[2] * (b[0] * c[1] - b[1] * c[0]);
}
// Whether p is strictly inside tet t's material, from its barycentric weights (Cramer's rule,
// no square roots: the narrow phase's test of every kept pair). An inverted tet holds nothing;
// a cut copy holds only where its level set is > 0.
bool in_material(const Topology& topo, const double* x, int32_t t, const double* p) {
  const int32_t* tn = &topo.tet_nodes[4 * size_t(t)];
  const double* x0 = x + 3 * tn[0];
  double e1[3], e2[3], e3[3], d[3];
  sub3(x + 3 * tn[1], x0, e1);
  sub3(x + 3 * tn[2], x0, e2);
  sub3(x + 3 * tn[3], x0, e3);
  sub3(p, x0, d);
  const double vol = det3(e1, e2, e3);
  if (!(vol > 0)) return false;
  const double b1 = det3(d, e2, e3), b2 = det3(e1, d, e3), b3 = det3(e1, e2, d);
  const double b0 = vol - b1 - b2 - b3;
  if (!(b0 > 0 && b1 > 0 && b2 > 0 && b3 > 0)) return false;
  if (!(topo.tet_fraction[size_t(t)] < 1)) return true;
  const double* phi = &topo.tet_phi[4 * size_t(t)];
  return phi[0] * b0 + phi[1] * b1 + phi[2] * b2 + phi[3] * b3 > 0;
}

// Whether the face of tet t through nodes a, b, c is shared by another tet (then it is inside
// its fragment, not on a surface). Walks a's corners: O(degree).
bool face_shared(const Topology& topo, int32_t t, int32_t a, int32_t b, int32_t c) {
  for (int32_t k = topo.node_first_corner[size_t(a)]; k >= 0; k = topo.corner_next[size_t(k)]) {
    const int32_t u = k >> 2;
    if (u == t) continue;
    const int32_t* un = &topo.tet_nodes[4 * size_t(u)];
    bool hb = false, hc = false;
    for (int i = 0; i < 4; ++i) hb |= un[i] == b, hc |= un[i] == c;
    if (hb && hc) return true;
  }
  return false;
}

inline bool boxes_overlap(const double* a, const double* b) {
  return a[0] <= b[3] && b[0] <= a[3] && a[1] <= b[4] && b[1] <= a[4] && a[2] <= b[5] &&
         b[2] <= a[5];
}
inline bool box_empty(const double* a) {
  return !(a[0] <= a[3]);
}
inline bool in_box(const double* a, const double* p, double margin) {
  return p[0] >= a[0] - margin && p[0] <= a[3] + margin && p[1] >= a[1] - margin &&
         p[1] <= a[4] + margin && p[2] >= a[2] - margin && p[2] <= a[5] + margin;
}
inline void box_clear(double* a) {
  const double inf = std::numeric_limits<double>::infinity();
  a[0] = a[1] = a[2] = inf;
  a[3] = a[4] = a[5] = -inf;
}
inline void box_add(double* a, const double* p) {
  for (int k = 0; k < 3; ++k) a[k] = std::min(a[k], p[k]), a[k + 3] = std::max(a[k + 3], p[k]);
}
// Bounds of tet t's four corners.
inline void tet_bounds(const Topology& topo, const double* x, int32_t t, double box[6]) {
  box_clear(box);
  for (int k = 0; k < 4; ++k) box_add(box, x + 3 * topo.tet_nodes[4 * size_t(t) + k]);
}
// The point of triangle q with barycentric weights w.
inline void point_of(const double* x, const int32_t q[3], const double w[3], double out[3]) {
  for (int k = 0; k < 3; ++k)
    out[k] = w[0] * x[3 * q[0] + k] + w[1] * x[3 * q[1] + k] + w[2] * x[3 * q[2] + k];
}
// The level set of copy t at the point with barycentric weights w on its face f.
inline double face_level(const Topology& topo, int32_t t, int f, const double w[3]) {
  if (!(topo.tet_fraction[size_t(t)] < 1)) return 1;
  const double* phi = &topo.tet_phi[4 * size_t(t)];
  return w[0] * phi[kFaceCorners[f][0]] + w[1] * phi[kFaceCorners[f][1]] +
         w[2] * phi[kFaceCorners[f][2]];
}

// Cell index along one axis, clamped so that far-away nodes cannot overflow.
inline int64_t cell_of(double v, double inv_cell) {
  const double c = std::floor(v * inv_cell);
  return int64_t(std::max(-1e15, std::min(1e15, c)));
}
inline uint32_t bucket_of(int64_t i, int64_t j, int64_t k, uint32_t mask) {
  const uint64_t h = uint64_t(i) * 73856093u ^ uint64_t(j) * 19349663u ^ uint64_t(k) * 83492791u;
  return uint32_t(h ^ (h >> 29)) & mask;
}
inline void box_grow(double* a, double by) {
  for (int k = 0; k < 3; ++k) a[k] -= by, a[k + 3] += by;
}

// Candidate i's position: its node's, or a cut face's centre from its copy's corners.
inline void candidate_position(const FragmentContact& fc, const Topology& topo, int32_t i,
                               const double* x, double out[3]) {
  const int32_t t = fc.node_tet[size_t(i)];
  if (t < 0) {
    for (int d = 0; d < 3; ++d) out[d] = x[3 * fc.nodes[size_t(i)] + d];
    return;
  }
  const int32_t* tn = &topo.tet_nodes[4 * size_t(t)];
  const double* w = &fc.node_w[4 * size_t(i)];
  for (int d = 0; d < 3; ++d)
    out[d] = w[0] * x[3 * tn[0] + d] + w[1] * x[3 * tn[1] + d] + w[2] * x[3 * tn[2] + d] +
             w[3] * x[3 * tn[3] + d];
}

// The nearest point of copy t's cut plane (level set 0) from p, when p is in its material and
// that point is in the tet: the exit through the material's cut face (the cut polygon is the
// plane inside the tet; Molino et al. 2004, the virtual node algorithm). False otherwise.
bool cut_plane_exit(const Topology& topo, const double* x, int32_t t, const double* p, Exit& e) {
  double s[4], n[4][3], h[4];
  if (!face_distances(topo, x, t, p, s, n, h)) return false;
  const double* phi = &topo.tet_phi[4 * size_t(t)];
  // phi(p) = sum_f phi_f b_f(p), b_f = -s_f / h_f, so grad phi = -sum_f phi_f n_f / h_f.
  double b[4], g[3] = {0, 0, 0}, value = 0;
  for (int f = 0; f < 4; ++f) {
    b[f] = -s[f] / h[f];
    value += phi[f] * b[f];
    for (int k = 0; k < 3; ++k) g[k] -= phi[f] * n[f][k] / h[f];
  }
  const double g2 = dot3(g, g);
  if (!(value > 0) || !(g2 > 0)) return false;
  const double step = value / g2;  // c = p - step g lies on phi = 0
  double c[3];
  for (int k = 0; k < 3; ++k) c[k] = p[k] - step * g[k];
  const int32_t* tn = &topo.tet_nodes[4 * size_t(t)];
  for (int f = 0; f < 4; ++f) {
    // b_f(c) = b_f(p) + grad b_f . (c - p), grad b_f = -n_f / h_f.
    const double w = b[f] + step * dot3(n[f], g) / h[f];
    if (w < -1e-9) return false;
    e.w[f] = std::max(0.0, w);
    e.q[f] = tn[f];
  }
  const double sum = e.w[0] + e.w[1] + e.w[2] + e.w[3];
  for (int f = 0; f < 4; ++f) e.w[f] /= sum;
  for (int k = 0; k < 3; ++k) e.c[k] = c[k];
  e.d2 = step * step * g2;
  return true;
}

}  // namespace

void FragmentContact::reserve(int32_t node_capacity, int32_t tet_total) {
  const size_t t = size_t(tet_total);
  // candidates: nodes, and the centres of copies' cut faces (at most one per tet)
  const size_t n = size_t(node_capacity) + t;
  cut_tet.resize(t, 0);
  cut_w.resize(4 * t, 0.0);
  cut_count = 0;
  node_tet.resize(n, -1);
  node_w.resize(4 * n, 0.0);
  tet_fragment.resize(t, 0);
  const size_t nodes_only = size_t(node_capacity);
  node_fragment.resize(nodes_only, -1);
  node_material.resize(nodes_only, 1);
  built_x.resize(3 * nodes_only, 0.0);
  bounds.resize(6 * t, 0.0);
  overlap.resize(6 * t, 0.0);
  nodes.resize(n, 0);
  inner.resize(n, 0);
  stuck.resize(n, 0);
  checked_at.resize(n, 0);
  node_moved.assign(nodes_only, 0);
  move_clock = 0;
  pair_first.resize(n, 0);
  pair_count.resize(n, 0);
  pair_wide.resize(n, 0);
  pair_tet.resize(size_t(kPairsPerNode) * n, 0);
  order.resize(t, 0);
  near_tet.resize(t, 0);
  near_bounds.resize(6 * t, 0.0);
  tet_box.resize(6 * t, 0.0);
  tet_stamp.assign(t, 0);
  tet_faces.resize(t, 0);
  faces_stamp.assign(t, 0);
  generation = 0;
  stamp = 0;
  size_t buckets = 64;
  while (buckets < 2 * t) buckets *= 2;
  head.assign(buckets, -1);
  used.resize(buckets, 0);
  used_count = 0;
  candidates = 0;
  entry_tet.resize(kEntriesPerTet * t, 0);
  entry_next.resize(kEntriesPerTet * t, 0);
  labelled = false;
  built = false;
}

void fragment_contact_label(FragmentContact& fc, const Topology& topo, bool fracture,
                            double stretch_limit) {
  for (int32_t n = 0; n < topo.node_count; ++n) {
    const int32_t c = topo.node_first_corner[size_t(n)];
    fc.node_fragment[size_t(n)] = c >= 0 ? fc.tet_fragment[size_t(c >> 2)] : -1;
    // A cut's virtual node carries none of its fragment's material: level set < 0 at it in
    // every tet it is a corner of.
    uint8_t material = topo.cut_copies == 0;
    for (int32_t k = c; k >= 0 && !material; k = topo.corner_next[size_t(k)])
      material = topo.tet_phi[size_t(k)] >= 0;
    fc.node_material[size_t(n)] = material;
  }
  // The copies' cut faces: where a copy's level set is 0 (its edges' sign changes), the centre
  // of that polygon as weights of the copy's corners. It lies inside the tet, where the other
  // side's copy of the same tet holds it (the polygon's corners lie on edges, which the other
  // side's copies share with it, and a translation along them keeps them on their faces).
  fc.cut_count = 0;
  if (topo.cut_copies > 0)
    for (int32_t t = 0; t < topo.tet_count; ++t) {
      if (!(topo.tet_fraction[size_t(t)] < 1)) continue;
      const double* phi = &topo.tet_phi[4 * size_t(t)];
      double w[4] = {0, 0, 0, 0};
      int crossings = 0;
      for (const auto& e : kEdgeCorners) {
        const double pa = phi[e[0]], pb = phi[e[1]];
        if ((pa >= 0) == (pb >= 0)) continue;
        const double s = pa / (pa - pb);  // from corner e[0]
        w[e[0]] += 1 - s, w[e[1]] += s, ++crossings;
      }
      if (crossings < 3) continue;
      for (int k = 0; k < 4; ++k) fc.cut_w[4 * size_t(fc.cut_count) + size_t(k)] = w[k] / crossings;
      fc.cut_tet[size_t(fc.cut_count++)] = t;
    }
  // The longest a tet edge gets before its spring breaks is stretch_limit x its rest length;
  // without fracture, twice the longest rest edge covers a body stretched to twice its size.
  double longest = 0;
  for (int32_t s = 0; s < topo.spring_count; ++s)
    longest = std::max(longest, topo.spring_rest[size_t(s)]);
  fc.reach = (fracture ? stretch_limit : std::max(2.0, stretch_limit)) * longest;
  ++fc.generation;  // every tet's surface faces are found again when next needed
}

bool point_in_tet(const Topology& topo, const double* x, int32_t t, const double* p,
                  double tolerance) {
  double s[4], n[4][3];
  if (!face_distances(topo, x, t, p, s, n)) return false;
  return s[0] < -tolerance && s[1] < -tolerance && s[2] < -tolerance && s[3] < -tolerance;
}

bool point_in_material(const Topology& topo, const double* x, int32_t t, const double* p) {
  return in_material(topo, x, t, p);
}

namespace {

// Whether the kept broad phase still holds: made for these labels, and no node farther than
// half the margin from where it was (then a node and a tet's corners moved less than the margin
// together, and every tet that can hold a node is on the node's list).
bool broad_phase_holds(const FragmentContact& fc, const Topology& topo, const double* x) {
  if (!fc.built || fc.built_generation != fc.generation) return false;
  const double limit2 = 0.25 * fc.margin * fc.margin;
  const double* b = fc.built_x.data();
  // In blocks of 64 nodes without a branch inside (it vectorises); NaN fails the comparison.
  const int32_t n = topo.node_count;
  for (int32_t first = 0; first < n; first += 64) {
    const int32_t last = std::min(n, first + 64);
    bool far = false;
    for (int32_t i = 3 * first; i < 3 * last; i += 3) {
      const double dx = x[i] - b[i], dy = x[i + 1] - b[i + 1], dz = x[i + 2] - b[i + 2];
      far |= !(dx * dx + dy * dy + dz * dz <= limit2);
    }
    if (far) return false;
  }
  return true;
}

// Makes the broad phase from positions x: fragment bounds grown by half the margin and their
// overlaps, the candidate nodes, the grid of the tets around them (bounds grown by half the
// margin) and each inner candidate's tets of other fragments (within the margin). False when
// no two fragments' bounds overlap (then nothing is kept and nothing can touch).
bool build_broad_phase(FragmentContact& fc, const Topology& topo, const double* x, double skin) {
  const int32_t F = fc.count;
  const double half = 0.5 * fc.margin;
  for (int32_t u = 0; u < fc.used_count; ++u) fc.head[size_t(fc.used[size_t(u)])] = -1;
  fc.used_count = 0;
  fc.candidates = 0;
  std::copy(x, x + 3 * size_t(topo.node_count), fc.built_x.begin());
  fc.built = true;
  fc.built_generation = fc.generation;
  ++fc.builds;
  fc.last_built = true;
  // 1. Bounds of each fragment's nodes, and of its overlaps with the others (sweep along x).
  double* bounds = fc.bounds.data();
  double* overlap = fc.overlap.data();
  for (int32_t f = 0; f < F; ++f) box_clear(bounds + 6 * f), box_clear(overlap + 6 * f);
  for (int32_t n = 0; n < topo.node_count; ++n) {
    const int32_t f = fc.node_fragment[size_t(n)];
    if (f >= 0) box_add(bounds + 6 * f, x + 3 * n);
  }
  for (int32_t f = 0; f < F; ++f)
    if (!box_empty(bounds + 6 * f)) box_grow(bounds + 6 * f, half);
  int32_t* order = fc.order.data();
  for (int32_t f = 0; f < F; ++f) order[f] = f;
  std::sort(order, order + F, [&](int32_t a, int32_t b) {
    return bounds[6 * a] < bounds[6 * b] || (bounds[6 * a] == bounds[6 * b] && a < b);
  });
  bool any = false;
  for (int32_t i = 0; i < F; ++i) {
    const double* a = bounds + 6 * order[i];
    if (box_empty(a)) continue;
    for (int32_t j = i + 1; j < F && bounds[6 * order[j]] <= a[3]; ++j) {
      const double* b = bounds + 6 * order[j];
      if (box_empty(b) || !boxes_overlap(a, b)) continue;
      double lo[3], hi[3];
      for (int k = 0; k < 3; ++k)
        lo[k] = std::max(a[k], b[k]), hi[k] = std::min(a[k + 3], b[k + 3]);
      for (int32_t g : {order[i], order[j]})
        box_add(overlap + 6 * g, lo), box_add(overlap + 6 * g, hi);
      any = true;
    }
  }
  if (!any) return false;
  // 2. Candidate nodes (near an overlap of their fragment) and the tets around them, in a grid.
  if (fc.stamp == std::numeric_limits<int32_t>::max()) {
    std::fill(fc.tet_stamp.begin(), fc.tet_stamp.end(), 0);
    fc.stamp = 0;
  }
  const int32_t stamp = ++fc.stamp;
  // Cells one reach wide: a tet no longer than the reach touches at most 2 x 2 x 2 of them.
  const double reach = fc.reach, inv_cell = 1 / reach;
  const uint32_t mask = uint32_t(fc.head.size() - 1);
  const int32_t entry_capacity = int32_t(fc.entry_tet.size());
  int32_t candidates = 0, entries = 0, used = 0, dropped = 0;
  for (int32_t n = 0; n < topo.node_count; ++n) {
    const int32_t f = fc.node_fragment[size_t(n)];
    // (a node may move half the margin before the next build)
    if (f < 0 || box_empty(overlap + 6 * f) || !in_box(overlap + 6 * f, x + 3 * n, reach + half))
      continue;
    fc.nodes[size_t(candidates)] = n;
    fc.node_tet[size_t(candidates)] = -1;
    // Only a node with material of its own is kept out of the others'.
    fc.inner[size_t(candidates++)] =
        fc.node_material[size_t(n)] && in_box(overlap + 6 * f, x + 3 * n, skin + half);
    for (int32_t c = topo.node_first_corner[size_t(n)]; c >= 0; c = topo.corner_next[size_t(c)]) {
      const int32_t t = c >> 2;
      if (fc.tet_stamp[size_t(t)] == stamp) continue;
      fc.tet_stamp[size_t(t)] = stamp;
      double* box = &fc.tet_box[6 * size_t(t)];  // kept: the narrow phase's first filter
      tet_bounds(topo, x, t, box);
      box_grow(box, half);
      const int64_t i0 = cell_of(box[0], inv_cell), i1 = cell_of(box[3], inv_cell);
      const int64_t j0 = cell_of(box[1], inv_cell), j1 = cell_of(box[4], inv_cell);
      const int64_t k0 = cell_of(box[2], inv_cell), k1 = cell_of(box[5], inv_cell);
      // Only a tet reaching into its fragment's overlaps can hold a node of another fragment.
      // One wider than three cells (stretched past the reach, fracture off) is skipped: it
      // would cost its volume in cells; so is one the grid has no room left for.
      if (!boxes_overlap(box, overlap + 6 * fc.tet_fragment[size_t(t)])) continue;
      const int64_t cells = (i1 - i0 + 1) * (j1 - j0 + 1) * (k1 - k0 + 1);
      if (i1 - i0 > 2 || j1 - j0 > 2 || k1 - k0 > 2 || entries + cells > entry_capacity) {
        ++dropped;
        continue;
      }
      for (int64_t i = i0; i <= i1; ++i)
        for (int64_t j = j0; j <= j1; ++j)
          for (int64_t k = k0; k <= k1; ++k) {
            const uint32_t b = bucket_of(i, j, k, mask);
            if (fc.head[b] < 0) fc.used[size_t(used++)] = int32_t(b);
            fc.entry_tet[size_t(entries)] = t;
            fc.entry_next[size_t(entries)] = fc.head[b];
            fc.head[b] = entries++;
          }
    }
  }
  // The centres of the copies' cut faces near their fragment's overlaps: the material's boundary
  // there, which its nodes (a cell apart) leave free to pass into another fragment's material.
  // Their tets are hashed with their corners' (a copy's corners are near its centre).
  for (int32_t k = 0; k < fc.cut_count; ++k) {
    const int32_t t = fc.cut_tet[size_t(k)];
    const int32_t f = fc.tet_fragment[size_t(t)];
    if (box_empty(overlap + 6 * f)) continue;
    fc.nodes[size_t(candidates)] = topo.tet_nodes[4 * size_t(t)];  // (of fragment f)
    fc.node_tet[size_t(candidates)] = t;
    for (int c = 0; c < 4; ++c)
      fc.node_w[4 * size_t(candidates) + size_t(c)] = fc.cut_w[4 * size_t(k) + size_t(c)];
    double q[3];
    candidate_position(fc, topo, candidates, x, q);
    if (!in_box(overlap + 6 * f, q, skin + half)) continue;
    fc.inner[size_t(candidates++)] = 1;
  }
  fc.used_count = used;
  fc.candidates = candidates;
  fc.last_dropped = dropped;
  std::fill(fc.stuck.begin(), fc.stuck.begin() + candidates, uint8_t(0));
  // 3. Each inner candidate's tets of other fragments whose bounds, grown by the margin, hold it
  // (pair_count: any that can hold it before the next build), then those within 1.5 margins
  // and a skin more (pair_wide: any whose faces can be a way out within the margin).
  const int32_t pair_capacity = int32_t(fc.pair_tet.size());
  const double wide = 1.5 * fc.margin + skin;
  int32_t pairs = 0;
  for (int32_t i = 0; i < candidates; ++i) {
    fc.pair_first[size_t(i)] = pairs;
    fc.pair_count[size_t(i)] = fc.pair_wide[size_t(i)] = 0;
    if (!fc.inner[size_t(i)]) continue;
    const int32_t p = fc.nodes[size_t(i)];
    const int32_t fp = fc.node_fragment[size_t(p)];
    double xp[3];
    candidate_position(fc, topo, i, x, xp);
    const uint32_t b = bucket_of(cell_of(xp[0], inv_cell), cell_of(xp[1], inv_cell),
                                 cell_of(xp[2], inv_cell), mask);
    int32_t count = 0, more = 0;
    for (int pass = 0; pass < 2 && count >= 0; ++pass)
      for (int32_t e = fc.head[b]; e >= 0; e = fc.entry_next[size_t(e)]) {
        const int32_t t = fc.entry_tet[size_t(e)];
        if (fc.tet_fragment[size_t(t)] == fp) continue;
        // (its bounds grown by half the margin; the node may move the other half)
        const double* box = &fc.tet_box[6 * size_t(t)];
        if (pass == 0 ? !in_box(box, xp, half) : in_box(box, xp, half) || !in_box(box, xp, wide))
          continue;
        if (pairs + count + more >= pair_capacity) {
          count = -1;  // no room: this node looks its tets up in the grid
          break;
        }
        fc.pair_tet[size_t(pairs + count + more)] = t;
        (pass == 0 ? count : more) += 1;
      }
    fc.pair_count[size_t(i)] = count;
    fc.pair_wide[size_t(i)] = count >= 0 ? more : 0;
    if (count >= 0) pairs += count + more;
  }
  return true;
}

}  // namespace

int32_t fragment_contact_resolve(FragmentContact& fc, const Topology& topo, const double* mass,
                                 const uint8_t* fixed, double skin, double margin, double* x1,
                                 double* v1) {
  fc.last_candidates = fc.last_pushes = 0;
  fc.last_built = false;
  const int32_t F = fc.count;
  if (F < 2 || !(fc.reach > 0)) return 0;
  if (fc.margin != margin) fc.built = false, fc.margin = margin;
  if (!broad_phase_holds(fc, topo, x1)) {
    fc.last_dropped = 0;
    if (!build_broad_phase(fc, topo, x1, skin)) return 0;
  }
  const int32_t candidates = fc.candidates;
  if (candidates == 0) return 0;
  const double inv_cell = 1 / fc.reach;
  const uint32_t mask = uint32_t(fc.head.size() - 1);
  fc.last_candidates = candidates;
  // Narrow phase: each inner candidate node against its kept tets. A node found inside the
  // material of a tet of another fragment leaves through the nearest piece of that fragment's
  // material surface among the tets of its cell (the closest point, Ericson sec. 5.1.5): near a
  // fold of the surface the containing tet's own faces can lead into the next tet, the nearest
  // surface point cannot.
  int32_t pushes = 0;
  auto weight = [&](int32_t n) { return n < 0 || fixed[n] || !(mass[n] > 0) ? 0.0 : 1 / mass[n]; };
  auto surface_faces = [&](int32_t t) {
    if (fc.faces_stamp[size_t(t)] != fc.generation) {
      const int32_t* tn = &topo.tet_nodes[4 * size_t(t)];
      uint8_t bits = 0;
      for (int f = 0; f < 4; ++f)
        if (!face_shared(topo, t, tn[kFaceCorners[f][0]], tn[kFaceCorners[f][1]],
                         tn[kFaceCorners[f][2]]))
          bits = uint8_t(bits | (1u << f));
      fc.tet_faces[size_t(t)] = bits;
      fc.faces_stamp[size_t(t)] = fc.generation;
    }
    return fc.tet_faces[size_t(t)];
  };
  auto near_box = [&](int32_t t, const double* p, double grow) {
    double box[6];
    tet_bounds(topo, x1, t, box);
    return in_box(box, p, grow);
  };
  // Moves are counted (move_clock) and each node keeps the count of its last; after the first
  // pass a node is looked at again only if it or a corner of one of its tets moved since.
  int64_t* moved = fc.node_moved.data();
  auto moved_since = [&](int32_t i, int64_t since) {
    if (moved[fc.nodes[size_t(i)]] > since) return true;
    if (const int32_t t = fc.node_tet[size_t(i)]; t >= 0) {
      const int32_t* tn = &topo.tet_nodes[4 * size_t(t)];
      if (moved[tn[0]] > since || moved[tn[1]] > since || moved[tn[2]] > since ||
          moved[tn[3]] > since)
        return true;
    }
    const int32_t count = fc.pair_count[size_t(i)];
    if (count < 0) return true;
    const int32_t* list = &fc.pair_tet[size_t(fc.pair_first[size_t(i)])];
    for (int32_t k = 0; k < count; ++k) {
      const int32_t* tn = &topo.tet_nodes[4 * size_t(list[k])];
      if (moved[tn[0]] > since || moved[tn[1]] > since || moved[tn[2]] > since ||
          moved[tn[3]] > since)
        return true;
    }
    return false;
  };
  for (int pass = 0; pass < kPasses; ++pass) {
    int32_t pass_pushes = 0;
    for (int32_t i = 0; i < candidates; ++i) {
      if (!fc.inner[size_t(i)] || fc.stuck[size_t(i)] >= kStuckPushes) continue;
      if (pass > 0 && !moved_since(i, fc.checked_at[size_t(i)])) continue;
      fc.checked_at[size_t(i)] = fc.move_clock;
      // The point: a node, or the centre of copy pt's cut face.
      const int32_t p = fc.nodes[size_t(i)], pt = fc.node_tet[size_t(i)];
      const int32_t fp = fc.node_fragment[size_t(p)];
      double xp[3];
      candidate_position(fc, topo, i, x1, xp);
      // Its grid bucket, found only when needed (most candidates are inside nothing).
      auto bucket = [&] {
        return bucket_of(cell_of(xp[0], inv_cell), cell_of(xp[1], inv_cell),
                         cell_of(xp[2], inv_cell), mask);
      };
      int32_t inside = -1;
      auto holds = [&](int32_t t) {
        return fc.tet_fragment[size_t(t)] != fp && near_box(t, xp, 0) &&
               in_material(topo, x1, t, xp);
      };
      const int32_t count = fc.pair_count[size_t(i)];
      if (count >= 0) {
        const int32_t* list = &fc.pair_tet[size_t(fc.pair_first[size_t(i)])];
        for (int32_t k = 0; k < count && inside < 0; ++k)
          if (holds(list[k])) inside = list[k];
      } else {
        for (int32_t e = fc.head[bucket()]; e >= 0 && inside < 0; e = fc.entry_next[size_t(e)])
          if (holds(fc.entry_tet[size_t(e)])) inside = fc.entry_tet[size_t(e)];
      }
      if (inside < 0) continue;
      const uint32_t b = bucket();
      double s[4], nrm[4][3];  // the containing tet's faces, for the way out of last resort
      if (!face_distances(topo, x1, inside, xp, s, nrm)) continue;
      const int32_t fb = fc.tet_fragment[size_t(inside)];
      // The nearest pieces of fragment fb's material surface around p, nearest first
      // (kChoices): faces on its surface (a copy's where its level set is >= 0) and copies'
      // cut planes.
      Exit exits[kChoices];
      int32_t exit_count = 0;
      // Fragment fb's tets of the cell near p and their bounds, for the exits and their checks:
      // first those within the margin (a node pushed back every step, resting on a piece, leaves
      // by a way out that near), then, if no way out that near is free, all of the cell's.
      int32_t near_count = 0;
      int32_t* near = fc.near_tet.data();
      double* near_bounds = fc.near_bounds.data();
      auto consider = [&](int32_t t, double radius) {
        // The bounds it was hashed with hold its bounds now (no corner moved half the margin):
        // a first filter without its corners.
        if (fc.tet_fragment[size_t(t)] != fb || !in_box(&fc.tet_box[6 * size_t(t)], xp, radius))
          return;
        // (a tet hashed into several cells may be in one bucket more than once: the list holds
        // one entry a tet of capacity, so a repeat past that is passed over, not written)
        if (size_t(near_count) >= fc.near_tet.size()) return;
        double* box = near_bounds + 6 * near_count;
        tet_bounds(topo, x1, t, box);
        if (in_box(box, xp, radius)) near[near_count++] = t;
      };
      auto collect = [&](double radius) {
        near_count = 0;
        if (count >= 0 && radius <= fc.margin + skin) {  // the node's kept tets hold them all
          const int32_t* list = &fc.pair_tet[size_t(fc.pair_first[size_t(i)])];
          for (int32_t k = 0; k < count + fc.pair_wide[size_t(i)]; ++k) consider(list[k], radius);
          return;
        }
        for (int32_t e = fc.head[b]; e >= 0; e = fc.entry_next[size_t(e)])
          consider(fc.entry_tet[size_t(e)], radius);
      };
      // The kChoices nearest (within `radius`), nearest first.
      auto find_exits = [&](double radius) {
        exit_count = 0;
        auto offer = [&](const Exit& x) {
          if (!(x.d2 <= radius * radius)) return;
          int32_t at = std::min(exit_count, kChoices - 1);
          if (exit_count == kChoices && !(x.d2 < exits[at].d2)) return;
          while (at > 0 && x.d2 < exits[at - 1].d2) exits[at] = exits[at - 1], --at;
          exits[at] = x;
          exit_count = std::min(exit_count + 1, kChoices);
        };
        for (int32_t j = 0; j < near_count; ++j) {
          const int32_t t = near[j];
          const double worst = exit_count == kChoices ? std::sqrt(exits[kChoices - 1].d2) : radius;
          const bool copy = topo.tet_fraction[size_t(t)] < 1;
          const uint8_t bits = surface_faces(t);  // (cached) most tets have none
          if ((!copy && !bits) || !in_box(near_bounds + 6 * j, xp, worst)) continue;
          if (copy) {
            Exit x;
            if (cut_plane_exit(topo, x1, t, xp, x)) offer(x);
          }
          const int32_t* tn = &topo.tet_nodes[4 * size_t(t)];
          for (int f = 0; f < 4; ++f) {
            if (!(bits & (1u << f))) continue;
            Exit x;
            for (int k = 0; k < 3; ++k) x.q[k] = tn[kFaceCorners[f][k]];
            x.q[3] = -1, x.w[3] = 0;
            closest_on_triangle(xp, x1 + 3 * x.q[0], x1 + 3 * x.q[1], x1 + 3 * x.q[2], x.w);
            if (copy && face_level(topo, t, f, x.w) < 0) continue;  // no material there
            double d[3];
            point_of(x1, x.q, x.w, x.c);
            sub3(x.c, xp, d);
            x.d2 = dot3(d, d);
            offer(x);
          }
        }
      };
      // The first whose far side is free of fragment fb's material: the nearest surface point
      // can be on a closed crack inside fb (its two lips touch), where going through leads into
      // fb again.
      auto first_free = [&]() {
        for (int32_t k = 0; k < exit_count; ++k) {
          const double dist = std::sqrt(exits[k].d2);
          if (!(dist > 1e-3 * skin)) continue;
          double target[3];
          for (int a = 0; a < 3; ++a)
            target[a] = exits[k].c[a] + (exits[k].c[a] - xp[a]) * skin / dist;
          bool blocked = false;
          for (int32_t j = 0; j < near_count && !blocked; ++j)
            blocked = in_box(near_bounds + 6 * j, target, 0) &&
                      point_in_material(topo, x1, near[j], target);
          if (!blocked) return k;
        }
        return int32_t(-1);
      };
      // Within the margin, the same ways out in the same order as among all of the cell's
      // (any face that near has its tet's bounds that near, and so has any tet holding a
      // target skin beyond it); the first free one is the one the whole cell would give.
      const double inf = std::numeric_limits<double>::infinity();
      collect(margin + skin);
      find_exits(margin);
      int32_t chosen = first_free();
      if (chosen < 0 && exit_count < kChoices) {  // (kChoices that near: the cell has no nearer)
        collect(inf);
        find_exits(inf);
        chosen = first_free();
      }
      // No free way out (a node caught in a closed crack of fb): pushed through the nearest,
      // kStuckPushes times until the broad phase is made again (not one sitting on its
      // nearest surface point: that one leaves through its tet's face).
      if (chosen < 0 && exit_count > 0 && exits[0].d2 > 1e-6 * skin * skin) ++fc.stuck[size_t(i)];
      if (chosen < 0 && exit_count > 0 && exits[0].d2 > 1e-6 * skin * skin) chosen = 0;
      double best_w[4] = {0, 0, 0, 0}, best_d2 = std::numeric_limits<double>::infinity();
      int32_t best_q[4] = {-1, -1, -1, -1};
      if (chosen >= 0) {
        best_d2 = exits[chosen].d2;
        for (int k = 0; k < 4; ++k) best_q[k] = exits[chosen].q[k], best_w[k] = exits[chosen].w[k];
      }
      // Out along p -> its nearest surface point o, to skin beyond it; when p sits on that
      // point already (or no surface is in the cell), out through the containing tet's nearest
      // face instead.
      double dir[3], gap;
      const double dist = std::sqrt(best_d2);
      if (chosen >= 0 && dist > 1e-3 * skin) {
        const double* c = exits[chosen].c;  // nothing has moved since it was found
        for (int k = 0; k < 3; ++k) dir[k] = (c[k] - xp[k]) / dist;
        gap = -dist;
      } else {
        int f = 0;
        for (int g = 1; g < 4; ++g)
          if (s[g] > s[f]) f = g;
        const int32_t* tn = &topo.tet_nodes[4 * size_t(inside)];
        for (int k = 0; k < 3; ++k) best_q[k] = tn[kFaceCorners[f][k]], dir[k] = nrm[f][k];
        best_q[3] = -1, best_w[3] = 0;
        double c[3], d[3];
        closest_on_triangle(xp, x1 + 3 * best_q[0], x1 + 3 * best_q[1], x1 + 3 * best_q[2], best_w);
        point_of(x1, best_q, best_w, c);
        sub3(xp, c, d);
        gap = dot3(dir, d);
      }
      const int corners = best_q[3] >= 0 ? 4 : 3;
      // A cut face's centre moves its copy's four corners together, as one body of their masses
      // (moving them by their weights would fold the light copy instead of moving it): the
      // same constraint on a point of inverse mass wp.
      const int ends = pt >= 0 ? 4 : 1;
      const int32_t* pn = pt >= 0 ? &topo.tet_nodes[4 * size_t(pt)] : &p;
      double wp = weight(p);
      if (pt >= 0) {
        double total = 0;
        bool held = false;
        for (int a = 0; a < 4; ++a) total += mass[pn[a]], held |= !(weight(pn[a]) > 0);
        wp = held ? 0.0 : 1 / total;
      }
      // A copy's cut plane likewise moves its tet's four corners together (weight 1 each, of
      // inverse mass 1 / their masses), a face its corners by their weights.
      double qw[4] = {0, 0, 0, 0}, qinv[4] = {0, 0, 0, 0};
      if (corners == 4) {
        double total = 0;
        bool held = false;
        for (int m = 0; m < 4; ++m) total += mass[best_q[m]], held |= !(weight(best_q[m]) > 0);
        for (int m = 0; m < 4; ++m) qw[m] = 1, qinv[m] = held ? 0.0 : 1 / total;
      } else {
        for (int m = 0; m < 3; ++m) qw[m] = best_w[m], qinv[m] = weight(best_q[m]);
      }
      double wsum = wp;
      if (corners == 4)
        wsum += qinv[0];
      else
        for (int m = 0; m < 3; ++m) wsum += qw[m] * qw[m] * qinv[m];
      if (!(wsum > 0)) continue;  // every node involved is fixed
      // Constraint C = dir.(p - sum w_i q_i) - skin >= 0; lambda = -C / sum w_j |grad_j C|^2.
      const double lambda = (skin - gap) / wsum;
      for (int a = 0; a < ends; ++a)
        for (int k = 0; k < 3; ++k) x1[3 * pn[a] + k] += lambda * wp * dir[k];
      for (int m = 0; m < corners; ++m)
        for (int k = 0; k < 3; ++k) x1[3 * best_q[m] + k] -= lambda * qinv[m] * qw[m] * dir[k];
      // Inelastic along dir: the approach speed goes, with the same weights (a body's speed is
      // the mass-weighted mean of its nodes').
      auto mean_speed = [&](const int32_t* q, int count) {
        double mv = 0, m = 0;
        for (int a = 0; a < count; ++a)
          mv += mass[q[a]] * dot3(v1 + 3 * q[a], dir), m += mass[q[a]];
        return mv / m;
      };
      double vrel = pt >= 0 ? mean_speed(pn, 4) : dot3(v1 + 3 * p, dir);
      if (corners == 4)
        vrel -= mean_speed(best_q, 4);
      else
        for (int m = 0; m < 3; ++m) vrel -= best_w[m] * dot3(v1 + 3 * best_q[m], dir);
      if (vrel < 0) {
        const double mu = -vrel / wsum;
        for (int a = 0; a < ends; ++a)
          for (int k = 0; k < 3; ++k) v1[3 * pn[a] + k] += mu * wp * dir[k];
        for (int m = 0; m < corners; ++m)
          for (int k = 0; k < 3; ++k) v1[3 * best_q[m] + k] -= mu * qinv[m] * qw[m] * dir[k];
      }
      ++fc.move_clock;
      moved[p] = fc.move_clock;
      for (int a = 1; a < ends; ++a) moved[pn[a]] = fc.move_clock;
      for (int m = 0; m < corners; ++m) moved[best_q[m]] = fc.move_clock;
      ++pass_pushes;
    }
    pushes += pass_pushes;
    if (pass_pushes == 0) break;
  }
  fc.last_pushes = pushes;
  return pushes;
}

}  // namespace sb
