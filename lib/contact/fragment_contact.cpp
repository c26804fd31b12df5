#include "contact/fragment_contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "physics/closest.hpp"

namespace sb {

namespace {

constexpr int kPasses = 8;   // narrow-phase passes: a push can move a face into another node
constexpr int kChoices = 4;  // nearest surface triangles tried as a node's way out

// A way out for a node inside another fragment: the face (its corners q, the closest point's
// barycentric weights w, the point c) and the squared distance to it.
struct Exit {
  int32_t q[3];
  double w[3], c[3], d2;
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
                    double n[4][3]) {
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
  }
  return true;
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

// Cell index along one axis, clamped so that far-away nodes cannot overflow.
inline int64_t cell_of(double v, double inv_cell) {
  const double c = std::floor(v * inv_cell);
  return int64_t(std::max(-1e15, std::min(1e15, c)));
}
inline uint32_t bucket_of(int64_t i, int64_t j, int64_t k, uint32_t mask) {
  const uint64_t h = uint64_t(i) * 73856093u ^ uint64_t(j) * 19349663u ^ uint64_t(k) * 83492791u;
  return uint32_t(h ^ (h >> 29)) & mask;
}

}  // namespace

void FragmentContact::reserve(int32_t node_capacity, int32_t tet_total) {
  const size_t n = size_t(node_capacity), t = size_t(tet_total);
  tet_fragment.resize(t, 0);
  node_fragment.resize(n, -1);
  bounds.resize(6 * t, 0.0);
  overlap.resize(6 * t, 0.0);
  nodes.resize(n, 0);
  inner.resize(n, 0);
  order.resize(t, 0);
  tet_stamp.assign(t, 0);
  tet_faces.resize(t, 0);
  faces_stamp.assign(t, 0);
  generation = 0;
  stamp = 0;
  size_t buckets = 64;
  while (buckets < 2 * t) buckets *= 2;
  head.assign(buckets, -1);
  used.resize(buckets, 0);
  entry_tet.resize(kEntriesPerTet * t, 0);
  entry_next.resize(kEntriesPerTet * t, 0);
  labelled = false;
}

void fragment_contact_label(FragmentContact& fc, const Topology& topo, bool fracture,
                            double stretch_limit) {
  for (int32_t n = 0; n < topo.node_count; ++n) {
    const int32_t c = topo.node_first_corner[size_t(n)];
    fc.node_fragment[size_t(n)] = c >= 0 ? fc.tet_fragment[size_t(c >> 2)] : -1;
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

int32_t fragment_contact_resolve(FragmentContact& fc, const Topology& topo, const double* mass,
                                 const uint8_t* fixed, double skin, double* x1, double* v1) {
  fc.last_candidates = fc.last_pushes = fc.last_dropped = 0;
  const int32_t F = fc.count;
  if (F < 2 || !(fc.reach > 0)) return 0;
  // 1. Bounds of each fragment's nodes, and of its overlaps with the others (sweep along x).
  double* bounds = fc.bounds.data();
  double* overlap = fc.overlap.data();
  for (int32_t f = 0; f < F; ++f) box_clear(bounds + 6 * f), box_clear(overlap + 6 * f);
  for (int32_t n = 0; n < topo.node_count; ++n) {
    const int32_t f = fc.node_fragment[size_t(n)];
    if (f >= 0) box_add(bounds + 6 * f, x1 + 3 * n);
  }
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
  if (!any) return 0;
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
    if (f < 0 || box_empty(overlap + 6 * f) || !in_box(overlap + 6 * f, x1 + 3 * n, reach))
      continue;
    fc.nodes[size_t(candidates)] = n;
    fc.inner[size_t(candidates++)] = in_box(overlap + 6 * f, x1 + 3 * n, skin);
    for (int32_t c = topo.node_first_corner[size_t(n)]; c >= 0; c = topo.corner_next[size_t(c)]) {
      const int32_t t = c >> 2;
      if (fc.tet_stamp[size_t(t)] == stamp) continue;
      fc.tet_stamp[size_t(t)] = stamp;
      double box[6];
      tet_bounds(topo, x1, t, box);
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
  fc.last_candidates = candidates;
  fc.last_dropped = dropped;
  // 3. Narrow phase: each candidate node inside an overlap against the tets of its cell. A node
  // found inside a tet of another fragment leaves through the nearest surface triangle of that
  // fragment among the tets of its cell (the closest point, Ericson sec. 5.1.5): near a fold of
  // the surface the containing tet's own faces can lead into the next tet, the nearest surface
  // point cannot.
  int32_t pushes = 0;
  auto weight = [&](int32_t n) { return fixed[n] || !(mass[n] > 0) ? 0.0 : 1 / mass[n]; };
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
  auto near_box = [&](int32_t t, const double* p, double margin) {
    double box[6];
    tet_bounds(topo, x1, t, box);
    return in_box(box, p, margin);
  };
  for (int pass = 0; pass < kPasses; ++pass) {
    int32_t pass_pushes = 0;
    for (int32_t i = 0; i < candidates; ++i) {
      if (!fc.inner[size_t(i)]) continue;
      const int32_t p = fc.nodes[size_t(i)];
      const int32_t fp = fc.node_fragment[size_t(p)];
      double* xp = x1 + 3 * p;
      const uint32_t b = bucket_of(cell_of(xp[0], inv_cell), cell_of(xp[1], inv_cell),
                                   cell_of(xp[2], inv_cell), mask);
      int32_t inside = -1;
      double s[4], nrm[4][3];
      for (int32_t e = fc.head[b]; e >= 0 && inside < 0; e = fc.entry_next[size_t(e)]) {
        const int32_t t = fc.entry_tet[size_t(e)];
        if (fc.tet_fragment[size_t(t)] == fp || !near_box(t, xp, 0)) continue;
        if (!face_distances(topo, x1, t, xp, s, nrm)) continue;
        if (s[0] < 0 && s[1] < 0 && s[2] < 0 && s[3] < 0) inside = t;
      }
      if (inside < 0) continue;
      const int32_t fb = fc.tet_fragment[size_t(inside)];
      // The nearest surface triangles of fragment fb around p, nearest first (kChoices).
      Exit exits[kChoices];
      int32_t exit_count = 0;
      for (int32_t e = fc.head[b]; e >= 0; e = fc.entry_next[size_t(e)]) {
        const int32_t t = fc.entry_tet[size_t(e)];
        const double worst = exit_count == kChoices ? exits[kChoices - 1].d2
                                                    : std::numeric_limits<double>::infinity();
        if (fc.tet_fragment[size_t(t)] != fb || !near_box(t, xp, std::sqrt(worst))) continue;
        const uint8_t bits = surface_faces(t);
        const int32_t* tn = &topo.tet_nodes[4 * size_t(t)];
        for (int f = 0; f < 4; ++f) {
          if (!(bits & (1u << f))) continue;
          Exit x;
          for (int k = 0; k < 3; ++k) x.q[k] = tn[kFaceCorners[f][k]];
          closest_on_triangle(xp, x1 + 3 * x.q[0], x1 + 3 * x.q[1], x1 + 3 * x.q[2], x.w);
          double d[3];
          point_of(x1, x.q, x.w, x.c);
          sub3(x.c, xp, d);
          x.d2 = dot3(d, d);
          int32_t at = std::min(exit_count, kChoices - 1);
          if (exit_count == kChoices && !(x.d2 < exits[at].d2)) continue;
          while (at > 0 && x.d2 < exits[at - 1].d2) exits[at] = exits[at - 1], --at;
          exits[at] = x;
          exit_count = std::min(exit_count + 1, kChoices);
        }
      }
      // The first whose far side is free of fragment fb: the nearest surface point can be on a
      // closed crack inside fb (its two lips touch), where going through leads into fb again.
      int32_t chosen = -1;
      for (int32_t k = 0; k < exit_count && chosen < 0; ++k) {
        const double dist = std::sqrt(exits[k].d2);
        if (!(dist > 1e-3 * skin)) continue;
        double target[3];
        for (int a = 0; a < 3; ++a)
          target[a] = exits[k].c[a] + (exits[k].c[a] - xp[a]) * skin / dist;
        bool blocked = false;
        for (int32_t e = fc.head[b]; e >= 0 && !blocked; e = fc.entry_next[size_t(e)]) {
          const int32_t t = fc.entry_tet[size_t(e)];
          if (fc.tet_fragment[size_t(t)] != fb || !near_box(t, target, 0)) continue;
          blocked = point_in_tet(topo, x1, t, target, 0);
        }
        if (!blocked) chosen = k;
      }
      if (chosen < 0 && exit_count > 0 && exits[0].d2 > 1e-6 * skin * skin) chosen = 0;
      double best_w[3] = {0, 0, 0}, best_d2 = std::numeric_limits<double>::infinity();
      int32_t best_q[3] = {-1, -1, -1};
      if (chosen >= 0) {
        best_d2 = exits[chosen].d2;
        for (int k = 0; k < 3; ++k) best_q[k] = exits[chosen].q[k], best_w[k] = exits[chosen].w[k];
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
        double c[3], d[3];
        closest_on_triangle(xp, x1 + 3 * best_q[0], x1 + 3 * best_q[1], x1 + 3 * best_q[2], best_w);
        point_of(x1, best_q, best_w, c);
        sub3(xp, c, d);
        gap = dot3(dir, d);
      }
      const double wp = weight(p);
      double wsum = wp;
      for (int k = 0; k < 3; ++k) wsum += best_w[k] * best_w[k] * weight(best_q[k]);
      if (!(wsum > 0)) continue;  // every node involved is fixed
      // Constraint C = dir.(p - sum w_i q_i) - skin >= 0; lambda = -C / sum w_j |grad_j C|^2.
      const double lambda = (skin - gap) / wsum;
      for (int k = 0; k < 3; ++k) xp[k] += lambda * wp * dir[k];
      for (int m = 0; m < 3; ++m) {
        const double wq = lambda * weight(best_q[m]) * best_w[m];
        for (int k = 0; k < 3; ++k) x1[3 * best_q[m] + k] -= wq * dir[k];
      }
      // Inelastic along dir: the approach speed goes, with the same weights.
      double vrel = dot3(v1 + 3 * p, dir);
      for (int m = 0; m < 3; ++m) vrel -= best_w[m] * dot3(v1 + 3 * best_q[m], dir);
      if (vrel < 0) {
        const double mu = -vrel / wsum;
        for (int k = 0; k < 3; ++k) v1[3 * p + k] += mu * wp * dir[k];
        for (int m = 0; m < 3; ++m) {
          const double wq = mu * weight(best_q[m]) * best_w[m];
          for (int k = 0; k < 3; ++k) v1[3 * best_q[m] + k] -= wq * dir[k];
        }
      }
      ++pass_pushes;
    }
    pushes += pass_pushes;
    if (pass_pushes == 0) break;
  }
  for (int32_t u = 0; u < used; ++u) fc.head[size_t(fc.used[size_t(u)])] = -1;
  fc.last_pushes = pushes;
  return pushes;
}

}  // namespace sb
