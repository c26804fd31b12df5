#include "fracture/cut.hpp"

#include <algorithm>
#include <cmath>

#include "fracture/split.hpp"
#include "state/nodes.hpp"

namespace sb {

namespace {

// |det| of four points in barycentric coordinates: the volume of their tet as a share of the
// tet they are coordinates in.
double bary_volume(const double a[4], const double b[4], const double c[4], const double d[4]) {
  auto det3 = [](double m00, double m01, double m02, double m10, double m11, double m12, double m20,
                 double m21, double m22) {
    return m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20) +
           m02 * (m10 * m21 - m11 * m20);
  };
  // Barycentric coordinates sum to 1, so the 4x4 determinant is that of the differences' first
  // three coordinates.
  const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  const double w[3] = {d[0] - a[0], d[1] - a[1], d[2] - a[2]};
  return std::fabs(det3(u[0], u[1], u[2], v[0], v[1], v[2], w[0], w[1], w[2]));
}

// The point where the plane crosses edge i-j (phi[i] >= 0 > phi[j]), in barycentric coordinates.
void crossing(const double phi[4], int i, int j, double out[4]) {
  const double t = phi[i] / (phi[i] - phi[j]);  // in [0, 1): from i towards j
  for (int k = 0; k < 4; ++k) out[k] = 0;
  out[i] = 1 - t;
  out[j] = t;
}

// One tet (or one of the new copies of a cut tet) around a material point during the search
// for which of them share a node there.
enum ItemKind : int8_t { kWhole, kEarlierCopy, kNewCopy };
constexpr int8_t kNotKnown = -1;
struct StarItem {
  int32_t tet;
  int32_t ref;  // the node its corner at the point uses now (a new copy: its tet's)
  int8_t kind;
  int8_t side;  // new copy: 1 the positive side's, 2 the negative's; earlier copy: the side of
                // the plane its material lies on; whole: 0
  int8_t corner;
  bool material_at_point;
  int8_t crossing;  // whole: the plane crosses it (a tet the cut does not take, ahead of its
                    // front); kNotKnown until a new copy's join asks
  int32_t parent;   // union-find
};
struct StarFace {
  uint64_t key;  // the face's two other corners' points
  int32_t item;
  int32_t u, v;  // its two other corners' nodes
  bool material;
};

// (a link only ever points to a lower item, so a root is its piece's lowest)
int32_t find_root(StarItem* items, int32_t i) {
  while (items[i].parent != i) {
    items[i].parent = items[items[i].parent].parent;
    i = items[i].parent;
  }
  return i;
}
void join(StarItem* items, int32_t a, int32_t b) {
  a = find_root(items, a), b = find_root(items, b);
  if (a != b) items[std::max(a, b)].parent = std::min(a, b);
}

struct EdgeBefore {
  int32_t a, b;
  double rest, rest_made;
};

// Two nodes, either way round, as one key: an edge, or a face of a node's star by its other two.
uint64_t node_pair_key(int32_t u, int32_t v) {
  return (uint64_t(uint32_t(std::min(u, v))) << 32) | uint32_t(std::max(u, v));
}

// A node's bit in a 32-bit mask of nodes, to rule out most nodes of a small set at once.
uint32_t node_bit(int32_t n) {
  return uint32_t(1) << (n & 31);
}

// The 3 edges at each corner of a tet: {edge (kEdgeCorners), the edge's other corner}.
constexpr int kCornerEdges[4][3][2] = {{{0, 1}, {1, 2}, {2, 3}},
                                       {{0, 0}, {3, 2}, {4, 3}},
                                       {{1, 0}, {3, 1}, {5, 3}},
                                       {{2, 0}, {4, 1}, {5, 2}}};

// Fetches the spring-end lists of the cut's nodes, which the cut then walks one node after
// another looking for springs (SpringFinder, refresh_springs_k_local). A list is a chain of
// loads, a cache miss each link in a large body; walked side by side here, the nodes' chains
// wait on their misses together. Reads only.
void fetch_end_lists(const Topology& topo, const CutWork& cw, int32_t node_count) {
  constexpr int32_t kLanes = 8;
  for (int32_t first = 0; first < node_count; first += kLanes) {
    const int32_t lanes = std::min(kLanes, node_count - first);
    int32_t end[kLanes];
    for (int32_t l = 0; l < lanes; ++l)
      end[l] = topo.node_first_end[size_t(cw.nodes[size_t(first + l)])];
    for (bool more = true; more;) {
      more = false;
      for (int32_t l = 0; l < lanes; ++l)
        if (end[l] >= 0) {
          __builtin_prefetch(&topo.spring_nodes[size_t(end[l] ^ 1)]);
          end[l] = topo.end_next[size_t(end[l])];
          more = true;
        }
    }
  }
}

// Springs by their ends during one cut. Topology::find_spring walks an end's list, and a cut
// asks for the same few springs many times (the tets of a local cut share most of their
// edges). An answer is kept only while its spring still joins the two nodes (a removal moves
// the last spring into the removed one's slot) and a spring not found is looked for again (it
// may have been added since), so every answer is find_spring's.
class SpringFinder {
 public:
  static constexpr int32_t kSize = 1024;
  SpringFinder(const Topology& topo, int32_t cut, uint64_t* keys, int32_t* springs)
      : topo_(topo), key_(keys), spring_(springs) {
    while (size_ < kSize && size_ < 2 * 18 * cut) size_ *= 2;  // 18 edges a cut tet
    std::fill(key_, key_ + size_, uint64_t(0));  // (0: empty; no spring joins node 0 to itself)
  }
  int32_t find(int32_t a, int32_t b) {
    const uint64_t key = node_pair_key(a, b);
    uint32_t h = uint32_t((key * 0x9E3779B97F4A7C15ull) >> 40) & uint32_t(size_ - 1);
    for (; key_[h] != 0; h = (h + 1) & uint32_t(size_ - 1))
      if (key_[h] == key) {
        const int32_t s = spring_[h];
        if (s < 0 || s >= topo_.spring_count ||
            node_pair_key(topo_.spring_nodes[size_t(2 * s)],
                          topo_.spring_nodes[size_t(2 * s + 1)]) != key)
          spring_[h] = topo_.find_spring(a, b);
        return spring_[h];
      }
    const int32_t s = topo_.find_spring(a, b);
    if (2 * (used_ + 1) <= size_) {  // (full: find_spring alone)
      ++used_;
      key_[h] = key;
      spring_[h] = s;
    }
    return s;
  }

 private:
  const Topology& topo_;
  uint64_t* key_;    // (kSize, in CutScratch)
  int32_t* spring_;  // (kSize)
  int32_t size_ = 64, used_ = 0;
};

// The corners of a cut tet as it was (copy -1) or of its copy 0 (the positive side's) or 1.
bool has_version(const CutWork& cw, int32_t slot, int copy) {
  return copy < 0 || (cw.copies[size_t(slot)] & (1 << copy));
}
const int32_t* version_nodes(const CutWork& cw, int32_t slot, int copy) {
  return copy < 0 ? &cw.orig[size_t(4 * slot)] : &cw.inst[size_t(8 * slot + 4 * copy)];
}

// A cut of at most this many tets sets its springs' k in one walk of each end's lists (what a
// local cut is: the few tets of one spring); a larger one spring by spring.
constexpr int32_t kLocalCutTets = 32;

// Sets every spring of the cut tets as they were and of their copies to the sum of its tets'
// shares of k (Topology::spring_k_of_tets), as the loop over them spring by spring does, with
// the same bits: each spring once, summed from the end it was last visited from (the sum runs
// in that end's corner order), and each end's corner and spring lists walked once for all its
// springs instead of once a spring. Needs cut <= kLocalCutTets.
struct LocalEdge {
  int32_t a, b;  // summed from a's corners
  double k;
};
constexpr int32_t kMaxLocalEdges = 18 * kLocalCutTets;  // 6 a tet as it was and a copy
constexpr int32_t kLocalEdgeTable = 4096;  // open addressing, a power of two, <= 1/4 full
static_assert(kLocalEdgeTable >= 4 * kMaxLocalEdges, "the table must hold a local cut's edges");

void refresh_springs_k_local(Topology& topo, const CutWork& cw, int32_t cut, LocalEdge* edges,
                             int32_t* table) {
  using Edge = LocalEdge;
  constexpr int32_t kTable = kLocalEdgeTable;
  int32_t size = 64;  // (the power of two >= 4 edges a cut's edge, within the table)
  while (size < 4 * 18 * cut && size < kTable) size *= 2;
  std::fill(table, table + size, -1);
  // The edges, each once with its last visit's orientation: visited last to first.
  int32_t count = 0;
  for (int32_t slot = cut - 1; slot >= 0; --slot)
    for (int copy = 1; copy >= -1; --copy) {
      if (!has_version(cw, slot, copy)) continue;
      const int32_t* tn = version_nodes(cw, slot, copy);
      for (int e = 5; e >= 0; --e) {
        const int32_t a = tn[kEdgeCorners[e][0]], b = tn[kEdgeCorners[e][1]];
        const uint64_t key = node_pair_key(a, b);
        uint32_t h = uint32_t((key * 0x9E3779B97F4A7C15ull) >> 40) & uint32_t(size - 1);
        bool seen = false;
        for (; table[h] >= 0; h = (h + 1) & uint32_t(size - 1)) {
          const Edge& o = edges[table[h]];
          if ((o.a == a && o.b == b) || (o.a == b && o.b == a)) {
            seen = true;
            break;
          }
        }
        if (seen) continue;
        table[h] = count;
        edges[count++] = Edge{a, b, 0};
      }
    }
  // By their first end, so that each end's lists are walked once.
  std::sort(edges, edges + count,
            [](const Edge& l, const Edge& r) { return l.a != r.a ? l.a < r.a : l.b < r.b; });
  for (int32_t i = 0; i < count;) {
    const int32_t a = edges[i].a;
    int32_t j = i;
    // The group's other ends by their bits (node_bit), to pass over most of a's neighbours at
    // once: the group's edge of each bit, -1 for none, -2 for more than one.
    uint32_t b_bits = 0;
    int32_t by_bit[32];
    std::fill(by_bit, by_bit + 32, -1);
    for (; j < count && edges[j].a == a; ++j) {
      b_bits |= node_bit(edges[j].b);
      int32_t& slot = by_bit[edges[j].b & 31];
      slot = slot == -1 ? j : -2;
    }
    auto add = [&](int32_t b, int32_t share) {  // (the share read only for an edge wanted)
      const int32_t q = by_bit[b & 31];
      if (q >= 0) {
        if (edges[q].b == b) edges[q].k += topo.tet_edge_k[size_t(share)];
      } else if (q == -2) {
        for (int32_t r = i; r < j; ++r)
          if (edges[r].b == b) edges[r].k += topo.tet_edge_k[size_t(share)];
      }
    };
    // spring_k_of_tets for each: the shares of a's tets holding the edge, in a's corner order
    for (int32_t c = topo.node_first_corner[size_t(a)]; c >= 0; c = topo.corner_next[size_t(c)]) {
      const int32_t t = c >> 2;
      const int32_t* n = &topo.tet_nodes[size_t(4 * t)];
      if (!((node_bit(n[0]) | node_bit(n[1]) | node_bit(n[2]) | node_bit(n[3])) & b_bits)) continue;
      for (const auto& ce : kCornerEdges[c & 3]) add(n[ce[1]], 6 * t + ce[0]);
    }
    // find_spring for each: the first of a's spring ends whose other end is b
    for (int32_t e = topo.node_first_end[size_t(a)]; e >= 0; e = topo.end_next[size_t(e)]) {
      const int32_t other = topo.spring_nodes[size_t(e ^ 1)];
      if (!(b_bits & node_bit(other))) continue;
      for (int32_t q = i; q < j; ++q)
        if (edges[q].b == other) topo.spring_k[size_t(e >> 1)] = edges[q].k;
    }
    i = j;
  }
}

}  // namespace

namespace {
// By a key's hash: its last face so far, or -1; at most half full (a star has at most
// 3 kCutMaxStar faces).
constexpr int32_t kFaceTable = 4096;
static_assert(kFaceTable >= 2 * 3 * kCutMaxStar, "the face table must stay half empty");
}  // namespace

// A cut's work arrays, in the world's CutWork::scratch (sized by cut_scratch_bytes).
struct CutScratch {
  StarItem items[kCutMaxStar];
  StarFace faces[3 * kCutMaxStar];
  int32_t face_next[3 * kCutMaxStar];
  int32_t key_last[kFaceTable];
  int32_t piece_node[kCutMaxStar], piece_had[kCutMaxStar];
  uint64_t finder_keys[SpringFinder::kSize];
  int32_t finder_springs[SpringFinder::kSize];
  LocalEdge local_edges[kMaxLocalEdges];
  int32_t local_table[kLocalEdgeTable];
};

size_t cut_scratch_words() {
  return (sizeof(CutScratch) + sizeof(uint64_t) - 1) / sizeof(uint64_t);
}

int32_t edge_tets(const Topology& topo, int32_t a, int32_t b, int32_t* out, int32_t room,
                  bool* all_cut) {
  int32_t n = 0;
  bool every = true;
  for (int32_t c = topo.node_first_corner[size_t(a)]; c >= 0; c = topo.corner_next[size_t(c)]) {
    const int32_t t = c >> 2;
    const int32_t* tn = &topo.tet_nodes[size_t(4 * t)];
    if (tn[0] != b && tn[1] != b && tn[2] != b && tn[3] != b) continue;
    every = every && topo.tet_fraction[size_t(t)] < 1;
    if (n < room) out[n] = t;
    ++n;
  }
  if (all_cut) *all_cut = every;
  return n;
}

double tet_positive_fraction(const double phi[4]) {
  int pos[4], neg[4], np = 0, nn = 0;
  for (int i = 0; i < 4; ++i) (phi[i] >= 0 ? pos[np++] : neg[nn++]) = i;
  if (nn == 0) return 1;
  if (np == 0) return 0;
  if (np == 1 || nn == 1) {
    // A corner cut off: a tet similar in its three edges, each shortened to phi_i/(phi_i-phi_j).
    const int i = np == 1 ? pos[0] : neg[0];
    double f = 1;
    for (int j = 0; j < 4; ++j)
      if (j != i) f *= phi[i] / (phi[i] - phi[j]);
    return np == 1 ? f : 1 - f;
  }
  // Two and two: the positive part is a prism from the positive corners' triangles of crossings
  // (its quads lie in the tet's faces and the plane, so three tets fill it exactly).
  const double e[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
  double a1[4], a2[4], b1[4], b2[4];
  crossing(phi, pos[0], neg[0], a1);
  crossing(phi, pos[0], neg[1], a2);
  crossing(phi, pos[1], neg[0], b1);
  crossing(phi, pos[1], neg[1], b2);
  const double* a0 = e[pos[0]];
  const double* b0 = e[pos[1]];
  return bary_volume(a0, a1, a2, b2) + bary_volume(a0, a1, b1, b2) + bary_volume(a0, b0, b1, b2);
}

int32_t cut_by_plane(sb_world* w, const double point[3], const double normal[3],
                     const int32_t* list, int32_t list_count) {
  Topology& topo = w->topo;
  CutWork& cw = w->cut_work;
  const double* x = w->pos();
  auto phi_of = [&](int32_t n) {
    const double* p = x + 3 * n;
    return (p[0] - point[0]) * normal[0] + (p[1] - point[1]) * normal[1] +
           (p[2] - point[2]) * normal[2];
  };

  // 1. The tets the plane crosses, their material fractions and the copies they get.
  int32_t cut = 0, new_tets = 0;
  const int32_t total = list ? list_count : topo.tet_count;
  for (int32_t i = 0; i < total; ++i) {
    const int32_t t = list ? list[i] : i;
    if (topo.tet_fraction[size_t(t)] < 1 || cw.tet_slot[size_t(t)] >= 0) continue;
    const int32_t* tn = &topo.tet_nodes[size_t(4 * t)];
    double phi[4];
    bool pos = false, neg = false;
    for (int c = 0; c < 4; ++c) {
      phi[c] = phi_of(tn[c]);
      (phi[c] >= 0 ? pos : neg) = true;
    }
    if (!(pos && neg)) continue;
    const double fp = tet_positive_fraction(phi);
    const uint8_t copies =
        uint8_t((fp >= kCutMinFraction ? 1 : 0) | (1 - fp >= kCutMinFraction ? 2 : 0));
    const int32_t slot = cut++;
    cw.tet_slot[size_t(t)] = slot;
    cw.tets[size_t(slot)] = t;
    cw.fraction[size_t(slot)] = fp;
    cw.copies[size_t(slot)] = copies;
    for (int c = 0; c < 4; ++c) cw.orig[size_t(4 * slot + c)] = tn[c];
    if (copies == 3) ++new_tets;
  }
  auto abandon = [&](int32_t code) {
    for (int32_t s = 0; s < cut; ++s) cw.tet_slot[size_t(cw.tets[size_t(s)])] = -1;
    return code;
  };
  if (cut == 0) return 0;
  if (int64_t(topo.tet_count) + new_tets > topo.tet_capacity) return abandon(kCutNoRoomTets);

  // 2. The cut tets' nodes, each once, with their side.
  if (cw.mark == INT32_MAX) {
    std::fill(cw.node_mark.begin(), cw.node_mark.end(), 0);
    cw.mark = 0;
  }
  const int32_t mark = ++cw.mark;
  int32_t node_count = 0;
  for (int32_t s = 0; s < 4 * cut; ++s) {
    const int32_t n = cw.orig[size_t(s)];
    if (cw.node_mark[size_t(n)] == mark) continue;
    cw.node_mark[size_t(n)] = mark;
    cw.nodes[size_t(node_count++)] = n;
    cw.node_side[size_t(n)] = phi_of(n) >= 0 ? 1 : 0;
  }

  // 3. Around each material point, which copies share a node there: the virtual node
  // algorithm's rule, that copies of tets meeting in a face whose materials meet on it are one
  // piece there. Tets already joined keep their nodes; a new copy joins whole tets through
  // faces with its material on them (but not a whole tet the plane crosses: what lies ahead of
  // a cut's front stays joined only to what it was), new copies on its side of the plane, and
  // earlier copies whose material is on its side. Each piece keeps the node of a tet in it with
  // material at the point, else of any tet in it that had one; a piece of new copies alone gets
  // a new (virtual) node. The point's earlier virtual nodes are in the search (a blade cuts a
  // tet a step), so that copies cut in turn share them. Nothing changes yet, so a refusal
  // leaves the world as it was.
  // (the work arrays, some 100 KB, are the world's: CutScratch, reserved with the body, so
  // that a cut needs little of the calling thread's stack)
  CutScratch& scratch = *reinterpret_cast<CutScratch*>(cw.scratch.data());
  StarItem* items = scratch.items;
  StarFace* faces = scratch.faces;
  int32_t* face_next = scratch.face_next;  // the next face on the same two points, or -1
  int32_t* key_last = scratch.key_last;
  // Whether the plane crosses a whole tet, found when first asked (most are never asked).
  auto whole_crossed = [&](StarItem& it) {
    if (it.crossing == kNotKnown) {
      const int32_t* tn = &topo.tet_nodes[size_t(4 * it.tet)];
      bool pos = false, neg = false;
      for (int q = 0; q < 4; ++q) (phi_of(tn[q]) >= 0 ? pos : neg) = true;
      it.crossing = pos && neg;
    }
    return it.crossing != 0;
  };
  int32_t added = 0;
  for (int32_t i = 0; i < node_count; ++i) {
    const int32_t point = cw.origin[size_t(cw.nodes[size_t(i)])];
    if (cw.point_mark[size_t(point)] == mark) continue;
    cw.point_mark[size_t(point)] = mark;
    int32_t m = 0;
    for (int32_t g = point; g >= 0; g = cw.twin_next[size_t(g)])
      for (int32_t c = topo.node_first_corner[size_t(g)]; c >= 0; c = topo.corner_next[size_t(c)]) {
        const int32_t t = c >> 2, slot = cw.tet_slot[size_t(t)];
        // (fetched on the way, while this walk waits on the list's next link: the tet's corners,
        // which the search reads next, and what the node's coefficients are refreshed from at
        // the end in the paper's mode; in a large body each is a cache miss)
        __builtin_prefetch(&topo.tet_nodes[size_t(4 * t)]);
        __builtin_prefetch(&topo.corner_mass[size_t(c)]);
        __builtin_prefetch(&topo.tet_fraction[size_t(t)]);
        const int8_t k = int8_t(c & 3);
        const int32_t* tn = &topo.tet_nodes[size_t(4 * t)];
        if (slot >= 0) {
          for (int8_t side = 1; side <= 2; ++side) {
            if (!(cw.copies[size_t(slot)] & (1 << (side - 1)))) continue;
            if (m == kCutMaxStar) return abandon(kCutStarTooLarge);
            const bool material = (side == 1) == (cw.node_side[size_t(g)] != 0);
            items[m] = StarItem{t, g, kNewCopy, side, k, material, false, m};
            ++m;
          }
          continue;
        }
        if (m == kCutMaxStar) return abandon(kCutStarTooLarge);
        if (topo.tet_fraction[size_t(t)] < 1) {
          // Which side of this plane its material is on: that of its material corners' mean.
          const double* phi = &topo.tet_phi[size_t(4 * t)];
          double mean = 0;
          int nm = 0;
          for (int q = 0; q < 4; ++q)
            if (phi[q] >= 0) mean += phi_of(tn[q]), ++nm;
          const int8_t side = nm > 0 && mean / nm >= 0 ? 1 : 2;
          items[m] = StarItem{t, g, kEarlierCopy, side, k, phi[k] >= 0, false, m};
        } else {
          items[m] = StarItem{t, g, kWhole, 0, k, true, kNotKnown, m};
        }
        ++m;
      }
    // The three faces of each that hold the point, keyed by their two other corners' points.
    int32_t nf = 0;
    for (int32_t j = 0; j < m; ++j) {
      const StarItem& it = items[j];
      const int32_t* tn = &topo.tet_nodes[size_t(4 * it.tet)];
      const double* phi = &topo.tet_phi[size_t(4 * it.tet)];
      int other[3], no = 0;
      for (int c = 0; c < 4; ++c)
        if (c != it.corner) other[no++] = c;
      for (int f = 0; f < 3; ++f) {
        const int cu = other[f], cv = other[(f + 1) % 3];
        const int32_t u = tn[cu], v = tn[cv];
        bool material = true;
        if (it.kind == kNewCopy) {
          const uint8_t want = it.side == 1 ? 1 : 0;
          material = cw.node_side[size_t(it.ref)] == want || cw.node_side[size_t(u)] == want ||
                     cw.node_side[size_t(v)] == want;
        } else if (it.kind == kEarlierCopy) {
          material = phi[it.corner] > 0 || phi[cu] > 0 || phi[cv] > 0;
        }
        const uint32_t pu = uint32_t(cw.origin[size_t(u)]), pv = uint32_t(cw.origin[size_t(v)]);
        faces[nf++] = StarFace{(uint64_t(std::min(pu, pv)) << 32) | std::max(pu, pv), j,
                               std::min(u, v), std::max(u, v), material};
      }
    }
    // Faces on the same two points, and only they, are compared, pair by pair: each face is
    // linked to the next with its key (a small open-addressing table finds a key's last face).
    // Which faces join does not depend on the order they are compared in, nor do the pieces
    // (a root is always its piece's lowest item).
    int32_t table_size = 64;
    while (table_size < 2 * nf) table_size *= 2;
    std::fill(key_last, key_last + table_size, -1);
    for (int32_t f = 0; f < nf; ++f) {
      face_next[f] = -1;
      const uint64_t key = faces[f].key;
      uint32_t h = uint32_t((key * 0x9E3779B97F4A7C15ull) >> 40) & uint32_t(table_size - 1);
      while (key_last[h] >= 0 && faces[key_last[h]].key != key)
        h = (h + 1) & uint32_t(table_size - 1);
      if (key_last[h] >= 0) face_next[key_last[h]] = f;
      key_last[h] = f;
    }
    for (int32_t p = 0; p < nf; ++p)
      for (int32_t q = face_next[p]; q >= 0; q = face_next[q]) {
        const StarFace &fp = faces[p], &fq = faces[q];
        StarItem &ip = items[fp.item], &iq = items[fq.item];
        if (ip.tet == iq.tet) continue;
        // (the same face as the tets have it now, not only the same points: an earlier
        // cut may have parted them there)
        const bool same_face = ip.ref == iq.ref && fp.u == fq.u && fp.v == fq.v;
        const bool both = fp.material && fq.material;
        bool joined;
        if (ip.kind != kNewCopy && iq.kind != kNewCopy) {  // as they are joined now
          joined = same_face;
        } else if (ip.kind == kNewCopy && iq.kind == kNewCopy) {
          joined = same_face && both && ip.side == iq.side;
        } else {
          const StarItem& fresh = ip.kind == kNewCopy ? ip : iq;
          StarItem& old = ip.kind == kNewCopy ? iq : ip;
          // an earlier copy by the points alone: its face has the virtual nodes the new
          // copy's tet does not have yet (a blade's cut a step earlier, beside it)
          joined = both &&
                   (old.kind == kWhole ? same_face && !whole_crossed(old) : old.side == fresh.side);
        }
        if (joined) join(items, fp.item, fq.item);
      }
    // Each piece's node: of a tet with material at the point, else of a tet that was there,
    // else a new one (numbered in the order of the pieces' first items: a root is its piece's
    // lowest item).
    // (every link points to a lower item, so one pass in order sets each item's to its root)
    int32_t* piece_node = scratch.piece_node;
    int32_t* piece_had = scratch.piece_had;
    for (int32_t j = 0; j < m; ++j) {
      items[j].parent = items[items[j].parent].parent;
      piece_node[j] = piece_had[j] = -1;
    }
    for (int32_t j = 0; j < m; ++j) {
      const int32_t root = items[j].parent;
      if (items[j].material_at_point && piece_node[root] < 0) piece_node[root] = items[j].ref;
      if (items[j].kind != kNewCopy && piece_had[root] < 0) piece_had[root] = items[j].ref;
    }
    for (int32_t j = 0; j < m; ++j) {
      const int32_t root = items[j].parent;
      if (root == j && piece_node[j] < 0) {
        if (piece_had[j] >= 0) {
          piece_node[j] = piece_had[j];
        } else {
          if (int64_t(topo.node_count) + added >= topo.node_capacity)
            return abandon(kCutNoRoomNodes);
          cw.twin_of[size_t(added)] = items[j].ref;
          piece_node[j] = topo.node_count + added++;
        }
      }
      if (items[j].kind == kNewCopy) {
        const int32_t slot = cw.tet_slot[size_t(items[j].tet)];
        cw.inst[size_t(8 * slot + 4 * (items[j].side - 1) + items[j].corner)] = piece_node[root];
      }
    }
  }

  // 4. The virtual nodes: where their node is, moving with it, massless until their corners come.
  const int32_t first_new = topo.node_count;
  for (int32_t j = 0; j < added; ++j) {
    const int32_t q = first_new + j, p = cw.twin_of[size_t(j)];
    for (int d = 0; d < 3; ++d) {
      for (auto& buf : w->x) buf[size_t(3 * q + d)] = buf[size_t(3 * p + d)];
      for (auto& buf : w->v) buf[size_t(3 * q + d)] = buf[size_t(3 * p + d)];
      w->rest[size_t(3 * q + d)] = w->rest[size_t(3 * p + d)];
      w->f[size_t(3 * q + d)] = 0;
    }
    topo.node_first_corner[size_t(q)] = -1;
    topo.node_first_end[size_t(q)] = -1;
    w->mass[size_t(q)] = 0;
    node_init(w, q, w->anchored[size_t(p)]);
    const int32_t point = cw.origin[size_t(p)];  // q is a copy of p's material point
    cw.origin[size_t(q)] = point;
    cw.twin_next[size_t(q)] = cw.twin_next[size_t(point)];
    cw.twin_next[size_t(point)] = q;
  }
  topo.node_count += added;
  for (int32_t i = 0; i < node_count; ++i) node_wake(w, cw.nodes[size_t(i)]);
  w->listed_values_stale = true;

  // 5. Each cut tet: its springs lose it, its first copy takes its slot and the second is
  // appended, each copy's shares of k scaled by its material; every spring touched is then the
  // sum of its tets' shares again. (The paper's mode keeps one k a spring until the first cut;
  // its shares become per tet here: the share a split gives each tet, k over the tets.)
  if (!topo.per_tet_shares()) topo.paper_shares_from_springs(0);
  const int32_t first_appended = topo.tet_count;  // the second copies follow in slot order
  fetch_end_lists(topo, cw, node_count);
  SpringFinder springs(topo, cut, scratch.finder_keys, scratch.finder_springs);
  for (int32_t slot = 0; slot < cut; ++slot) {
    const int32_t t = cw.tets[size_t(slot)];
    const int32_t* orig = &cw.orig[size_t(4 * slot)];
    EdgeBefore edge[6];
    for (int e = 0; e < 6; ++e) {
      EdgeBefore& eb = edge[e];
      eb.a = orig[kEdgeCorners[e][0]];
      eb.b = orig[kEdgeCorners[e][1]];
      const int32_t s = springs.find(eb.a, eb.b);
      if (s < 0) {  // every tet edge has its spring; stay correct anyway
        double d2 = 0;
        for (int d = 0; d < 3; ++d) {
          const double dd = w->rest[size_t(3 * eb.a + d)] - w->rest[size_t(3 * eb.b + d)];
          d2 += dd * dd;
        }
        eb.rest = eb.rest_made = std::sqrt(d2);
        continue;
      }
      eb.rest = topo.spring_rest[size_t(s)];  // plastic flow included, and its origin
      eb.rest_made = topo.spring_rest0[size_t(s)];
      if (--topo.spring_tets[size_t(s)] == 0) topo.remove_spring(s);
    }
    const uint8_t copies = cw.copies[size_t(slot)];
    const double fp = cw.fraction[size_t(slot)];
    const int first_side = copies & 1 ? 0 : 1;  // 0: positive
    // The corners of the first copy move in place; the second copy is appended.
    int32_t t2 = -1;
    if (copies == 3) t2 = topo.append_tet_like(t, &cw.inst[size_t(8 * slot + 4)]);
    for (int c = 0; c < 4; ++c) {
      const int32_t node = cw.inst[size_t(8 * slot + 4 * first_side + c)];
      if (node != orig[c]) {
        topo.unlink_corner(4 * t + c);
        topo.link_corner(4 * t + c, node);
      }
    }
    if (copies == 3) {
      // Corner masses and stiffness by material volume; the level sets face each copy's material.
      for (int c = 0; c < 4; ++c) {
        double m1, m2;
        const double cm = topo.corner_mass[size_t(4 * t + c)];
        share_exactly(cm, (1 - fp) * cm, &m1, &m2);
        topo.corner_mass[size_t(4 * t + c)] = m1;
        topo.corner_mass[size_t(4 * t2 + c)] = m2;
      }
      for (int copy = 0; copy < 2; ++copy) {
        const int32_t tt = copy == 0 ? t : t2;
        const double f = copy == 0 ? fp : 1 - fp;
        topo.tet_fraction[size_t(tt)] = f;
        for (int e = 0; e < 6; ++e) topo.tet_edge_k[size_t(6 * tt + e)] *= f;
        topo.tet_k[size_t(tt)] *= f;
        for (int c = 0; c < 4; ++c)
          topo.tet_phi[size_t(4 * tt + c)] = (copy == 0 ? 1 : -1) * phi_of(orig[c]);
      }
      topo.cut_copies += 2;
    }
    // (one copy: the tet keeps all its material and moves its far corners to virtual nodes)
    for (int copy = 0; copy < (copies == 3 ? 2 : 1); ++copy) {
      const int32_t* tn = &topo.tet_nodes[size_t(4 * (copy == 0 ? t : t2))];
      for (int e = 0; e < 6; ++e) {
        const int32_t a = tn[kEdgeCorners[e][0]], b = tn[kEdgeCorners[e][1]];
        const int32_t s = springs.find(a, b);
        if (s >= 0) {
          ++topo.spring_tets[size_t(s)];
        } else {
          topo.spring_rest0[size_t(topo.add_spring(a, b, edge[e].rest, 1, 0))] = edge[e].rest_made;
        }
      }
    }
  }
  topo.k_shared = true;  // (the paper's mode: springs no longer all have the one k)
  if (cut <= kLocalCutTets) {
    refresh_springs_k_local(topo, cw, cut, scratch.local_edges, scratch.local_table);
  } else {
    for (int32_t slot = 0; slot < cut; ++slot)
      for (int copy = -1; copy < 2; ++copy) {  // the springs of the tet as it was, then its copies'
        if (!has_version(cw, slot, copy)) continue;
        const int32_t* tn = version_nodes(cw, slot, copy);
        for (int e = 0; e < 6; ++e) {
          const int32_t a = tn[kEdgeCorners[e][0]], b = tn[kEdgeCorners[e][1]];
          const int32_t s = topo.find_spring(a, b);
          if (s >= 0) topo.spring_k[size_t(s)] = topo.spring_k_of_tets(a, b);
        }
      }
  }

  // 7. Masses: what each new copy's corners carry moves from the node its tet's corner had to
  // the node the copy's corner has now, summed per pair and shared so that the pair's masses
  // sum to what the first had exactly (for a new virtual node, which starts at 0, every node
  // and its copies then sum to its old mass to the last bit; velocities are equal, so momentum
  // is kept too).
  int32_t nt = 0;
  for (int32_t slot = 0, appended = 0; slot < cut; ++slot) {
    const uint8_t copies = cw.copies[size_t(slot)];
    const int first_side = copies & 1 ? 0 : 1;
    const int32_t t = cw.tets[size_t(slot)];
    const int32_t t2 = copies == 3 ? first_appended + appended++ : -1;
    for (int copy = 0; copy < 2; ++copy) {
      if (!(copies & (1 << copy))) continue;
      const int32_t tt = copy == first_side ? t : t2;
      for (int c = 0; c < 4; ++c) {
        const int32_t from = cw.orig[size_t(4 * slot + c)];
        const int32_t to = cw.inst[size_t(8 * slot + 4 * copy + c)];
        if (to != from) {
          cw.transfers[size_t(nt)] = {to, from, nt, topo.corner_mass[size_t(4 * tt + c)]};
          ++nt;
        }
      }
    }
  }
  std::sort(cw.transfers.begin(), cw.transfers.begin() + nt,  // (a total order: no buffer)
            [](const CutWork::Transfer& l, const CutWork::Transfer& r) {
              if (l.to != r.to) return l.to < r.to;
              return l.from != r.from ? l.from < r.from : l.order < r.order;
            });
  for (int32_t a = 0; a < nt;) {
    int32_t b = a;
    double moved = 0;
    for (; b < nt && cw.transfers[size_t(b)].to == cw.transfers[size_t(a)].to &&
           cw.transfers[size_t(b)].from == cw.transfers[size_t(a)].from;
         ++b)
      moved += cw.transfers[size_t(b)].mass;
    const int32_t from = cw.transfers[size_t(a)].from, to = cw.transfers[size_t(a)].to;
    double kept, given;
    share_exactly(w->mass[size_t(from)], std::min(moved, w->mass[size_t(from)]), &kept, &given);
    w->mass[size_t(from)] = kept;
    w->mass[size_t(to)] += given;
    a = b;
  }
  // Every node whose mass or springs changed gets its damping and integrator coefficients
  // again: the cut tets' nodes, the new virtual nodes, and an earlier virtual node that took
  // mass (it is no corner of a cut tet; its old coefficients were for its old, lighter mass).
  for (int32_t i = 0; i < node_count; ++i) node_refresh_coefficients(w, cw.nodes[size_t(i)]);
  for (int32_t j = 0; j < added; ++j) node_refresh_coefficients(w, first_new + j);
  for (int32_t i = 0; i < nt; ++i) {
    const int32_t to = cw.transfers[size_t(i)].to;
    if (to < first_new && cw.node_mark[size_t(to)] != mark) {
      node_wake(w, to);
      node_refresh_coefficients(w, to);
    }
  }

  for (int32_t s = 0; s < cut; ++s) cw.tet_slot[size_t(cw.tets[size_t(s)])] = -1;
  w->events.tets_cut += cut;
  ++w->topology_version;
  return cut;
}

int32_t cut_across_spring(sb_world* w, int32_t a, int32_t b, const int32_t* tets, int32_t count) {
  const double* x = w->pos();
  double d[3], len2 = 0;
  for (int k = 0; k < 3; ++k) {
    d[k] = x[3 * b + k] - x[3 * a + k];
    len2 += d[k] * d[k];
  }
  const double len = std::sqrt(len2);
  double mid[3], unit[3];
  for (int k = 0; k < 3; ++k) {
    mid[k] = x[3 * a + k] + 0.5 * d[k];
    unit[k] = d[k] / len;
  }
  return cut_by_plane(w, mid, unit, tets, count);
}

}  // namespace sb
