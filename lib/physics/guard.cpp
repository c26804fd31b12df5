#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "physics/closest.hpp"
#include "physics/springs.hpp"

namespace sb {

namespace {

// One tet's edges from corner 0, a = p1 - p0, b = p2 - p0, c = p3 - p0, the minors of their
// determinant and six times the signed volume, in one order of operations that every pass uses.
struct OneTet {
  double ax, ay, az, bx, by, bz, cx, cy, cz;
  double m0, m1, m2, v;
};

inline OneTet one_tet(const int32_t* __restrict tn, const double* __restrict x) {
  const int32_t i0 = 3 * tn[0], i1 = 3 * tn[1], i2 = 3 * tn[2], i3 = 3 * tn[3];
  OneTet e;
  e.ax = x[i1] - x[i0], e.ay = x[i1 + 1] - x[i0 + 1], e.az = x[i1 + 2] - x[i0 + 2];
  e.bx = x[i2] - x[i0], e.by = x[i2 + 1] - x[i0 + 1], e.bz = x[i2 + 2] - x[i0 + 2];
  e.cx = x[i3] - x[i0], e.cy = x[i3 + 1] - x[i0 + 1], e.cz = x[i3 + 2] - x[i0 + 2];
  e.m0 = e.by * e.cz - e.bz * e.cy, e.m1 = e.bx * e.cz - e.bz * e.cx;
  e.m2 = e.bx * e.cy - e.by * e.cx;
  e.v = e.ax * e.m0 - e.ay * e.m1 + e.az * e.m2;
  return e;
}

// Pass 1: six times the signed volume of every tet, a determinant each.
void tet_volumes6_scalar(int32_t tets, const int32_t* __restrict tn, const double* __restrict x,
                         double* __restrict vol6) {
  for (int32_t t = 0; t < tets; ++t) vol6[t] = one_tet(tn + 4 * t, x).v;
}

#if defined(__x86_64__) && defined(__GNUC__)
// Four tets' edges from corner 0, a = p1 - p0, b = p2 - p0, c = p3 - p0, one component of the
// four tets a register (each corner in one masked load, which reads nothing past z), and the
// determinant's minors and six volume with the scalar loop's operations in its order.
struct FourTets {
  __m256d ax, ay, az, bx, by, bz, cx, cy, cz;
  __m256d m0, m1, m2, v;
};

__attribute__((target("avx2"))) inline FourTets four_tets_avx2(const int32_t* __restrict tn,
                                                               const double* __restrict x) {
  const __m256i xyz = _mm256_setr_epi64x(-1, -1, -1, 0);
  __m256d e[3][4];  // edge k of tet j: (x, y, z, 0)
  for (int j = 0; j < 4; ++j) {
    const int32_t* n = tn + 4 * j;
    const __m256d p0 = _mm256_maskload_pd(x + 3 * size_t(n[0]), xyz);
    for (int k = 0; k < 3; ++k)
      e[k][j] = _mm256_sub_pd(_mm256_maskload_pd(x + 3 * size_t(n[k + 1]), xyz), p0);
  }
  __m256d comp[3][3];  // comp[k][axis]: that component of edge k of the four tets
  for (int k = 0; k < 3; ++k) {
    const __m256d lo01 = _mm256_unpacklo_pd(e[k][0], e[k][1]),
                  hi01 = _mm256_unpackhi_pd(e[k][0], e[k][1]);
    const __m256d lo23 = _mm256_unpacklo_pd(e[k][2], e[k][3]),
                  hi23 = _mm256_unpackhi_pd(e[k][2], e[k][3]);
    comp[k][0] = _mm256_permute2f128_pd(lo01, lo23, 0x20);
    comp[k][1] = _mm256_permute2f128_pd(hi01, hi23, 0x20);
    comp[k][2] = _mm256_permute2f128_pd(lo01, lo23, 0x31);
  }
  FourTets f;
  f.ax = comp[0][0], f.ay = comp[0][1], f.az = comp[0][2];
  f.bx = comp[1][0], f.by = comp[1][1], f.bz = comp[1][2];
  f.cx = comp[2][0], f.cy = comp[2][1], f.cz = comp[2][2];
  f.m0 = _mm256_sub_pd(_mm256_mul_pd(f.by, f.cz), _mm256_mul_pd(f.bz, f.cy));
  f.m1 = _mm256_sub_pd(_mm256_mul_pd(f.bx, f.cz), _mm256_mul_pd(f.bz, f.cx));
  f.m2 = _mm256_sub_pd(_mm256_mul_pd(f.bx, f.cy), _mm256_mul_pd(f.by, f.cx));
  f.v = _mm256_add_pd(_mm256_sub_pd(_mm256_mul_pd(f.ax, f.m0), _mm256_mul_pd(f.ay, f.m1)),
                      _mm256_mul_pd(f.az, f.m2));
  return f;
}

// Four tets at a time, bit-identical to the scalar loop.
__attribute__((target("avx2"))) void tet_volumes6_avx2(int32_t tets, const int32_t* __restrict tn,
                                                       const double* __restrict x,
                                                       double* __restrict vol6) {
  int32_t t = 0;
  for (; t + 4 <= tets; t += 4) _mm256_storeu_pd(vol6 + t, four_tets_avx2(tn + 4 * t, x).v);
  tet_volumes6_scalar(tets - t, tn + 4 * t, x, vol6 + t);
}
#endif

// The same six volumes (the same bits) and, for the bound of GuardBlocks, over the tets: the
// smallest volume, the largest squared length of the edges from corner 0 and the largest sum of
// the squared gradients of the volume by the four corners (b x c, c x a, a x b and minus their
// sum, for edges a, b, c from corner 0). A NaN anywhere makes them all NaN.
struct BlockShape {
  double vmin, edge2, grad2;
};

BlockShape tet_volumes6_shape_scalar(int32_t tets, const int32_t* __restrict tn,
                                     const double* __restrict x, double* __restrict vol6) {
  BlockShape s{INFINITY, 0, 0};
  bool nan = false;
  for (int32_t t = 0; t < tets; ++t) {
    const OneTet o = one_tet(tn + 4 * t, x);
    const double ax = o.ax, ay = o.ay, az = o.az, bx = o.bx, by = o.by, bz = o.bz, cx = o.cx,
                 cy = o.cy, cz = o.cz, m0 = o.m0, m1 = o.m1, m2 = o.m2, v = o.v;
    vol6[t] = v;
    const double e = std::max(std::max(ax * ax + ay * ay + az * az, bx * bx + by * by + bz * bz),
                              cx * cx + cy * cy + cz * cz);
    // gradients: g1 = b x c = (m0, -m1, m2), g2 = c x a, g3 = a x b, g0 = -(g1 + g2 + g3)
    const double g2x = cy * az - cz * ay, g2y = cz * ax - cx * az, g2z = cx * ay - cy * ax;
    const double g3x = ay * bz - az * by, g3y = az * bx - ax * bz, g3z = ax * by - ay * bx;
    const double g0x = m0 + g2x + g3x, g0y = g2y + g3y - m1, g0z = m2 + g2z + g3z;
    const double g = (m0 * m0 + m1 * m1 + m2 * m2) + (g2x * g2x + g2y * g2y + g2z * g2z) +
                     (g3x * g3x + g3y * g3y + g3z * g3z) + (g0x * g0x + g0y * g0y + g0z * g0z);
    nan = nan || !(v == v && e == e && g == g);
    s.vmin = std::min(s.vmin, v);
    s.edge2 = std::max(s.edge2, e);
    s.grad2 = std::max(s.grad2, g);
  }
  if (nan) s.vmin = s.edge2 = s.grad2 = NAN;
  return s;
}

#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"))) inline __m256d norm2_avx2(__m256d px, __m256d py, __m256d pz) {
  return _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(px, px), _mm256_mul_pd(py, py)),
                       _mm256_mul_pd(pz, pz));
}

__attribute__((target("avx2"))) BlockShape tet_volumes6_shape_avx2(int32_t tets,
                                                                   const int32_t* __restrict tn,
                                                                   const double* __restrict x,
                                                                   double* __restrict vol6) {
  __m256d ve = _mm256_setzero_pd(), vg = _mm256_setzero_pd(), vm = _mm256_set1_pd(INFINITY),
          vnan = _mm256_setzero_pd();
  int32_t t = 0;
  for (; t + 4 <= tets; t += 4) {
    const FourTets f = four_tets_avx2(tn + 4 * t, x);
    const __m256d ax = f.ax, ay = f.ay, az = f.az, bx = f.bx, by = f.by, bz = f.bz, cx = f.cx,
                  cy = f.cy, cz = f.cz, m0 = f.m0, m1 = f.m1, m2 = f.m2, v = f.v;
    _mm256_storeu_pd(vol6 + t, v);
    const __m256d g2x = _mm256_sub_pd(_mm256_mul_pd(cy, az), _mm256_mul_pd(cz, ay));
    const __m256d g2y = _mm256_sub_pd(_mm256_mul_pd(cz, ax), _mm256_mul_pd(cx, az));
    const __m256d g2z = _mm256_sub_pd(_mm256_mul_pd(cx, ay), _mm256_mul_pd(cy, ax));
    const __m256d g3x = _mm256_sub_pd(_mm256_mul_pd(ay, bz), _mm256_mul_pd(az, by));
    const __m256d g3y = _mm256_sub_pd(_mm256_mul_pd(az, bx), _mm256_mul_pd(ax, bz));
    const __m256d g3z = _mm256_sub_pd(_mm256_mul_pd(ax, by), _mm256_mul_pd(ay, bx));
    const __m256d g0x = _mm256_add_pd(_mm256_add_pd(m0, g2x), g3x);
    const __m256d g0y = _mm256_sub_pd(_mm256_add_pd(g2y, g3y), m1);
    const __m256d g0z = _mm256_add_pd(_mm256_add_pd(m2, g2z), g3z);
    const __m256d g = _mm256_add_pd(
        _mm256_add_pd(_mm256_add_pd(norm2_avx2(m0, m1, m2), norm2_avx2(g2x, g2y, g2z)),
                      norm2_avx2(g3x, g3y, g3z)),
        norm2_avx2(g0x, g0y, g0z));
    const __m256d l2 = _mm256_max_pd(_mm256_max_pd(norm2_avx2(ax, ay, az), norm2_avx2(bx, by, bz)),
                                     norm2_avx2(cx, cy, cz));
    // (max and min drop a NaN they meet; it is kept apart)
    const __m256d all = _mm256_add_pd(_mm256_add_pd(v, l2), g);
    vnan = _mm256_or_pd(vnan, _mm256_cmp_pd(all, all, _CMP_UNORD_Q));
    vm = _mm256_min_pd(vm, v);
    ve = _mm256_max_pd(ve, l2);
    vg = _mm256_max_pd(vg, g);
  }
  BlockShape s = tet_volumes6_shape_scalar(tets - t, tn + 4 * t, x, vol6 + t);
  double m[4], l[4], gg[4];
  _mm256_storeu_pd(m, vm);
  _mm256_storeu_pd(l, ve);
  _mm256_storeu_pd(gg, vg);
  for (int j = 0; j < 4; ++j) {
    s.vmin = std::min(s.vmin, m[j]);
    s.edge2 = std::max(s.edge2, l[j]);
    s.grad2 = std::max(s.grad2, gg[j]);
  }
  if (_mm256_movemask_pd(vnan) || s.vmin != s.vmin) s.vmin = s.edge2 = s.grad2 = NAN;
  return s;
}
#endif

BlockShape tet_volumes6_shape(int32_t tets, const int32_t* tn, const double* x, double* vol6) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (spring_simd_enabled()) return tet_volumes6_shape_avx2(tets, tn, x, vol6);
#endif
  return tet_volumes6_shape_scalar(tets, tn, x, vol6);
}

void tet_volumes6(int32_t tets, const int32_t* tn, const double* x, double* vol6) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (spring_simd_enabled()) return tet_volumes6_avx2(tets, tn, x, vol6);
#endif
  tet_volumes6_scalar(tets, tn, x, vol6);
}

}  // namespace

TetView all_tets(const Topology& topo) {
  return {topo.tet_count, topo.tet_nodes.data(), nullptr};
}

namespace {

// Eq. 6 on tet entry t of tets, whose six volume is vol6 and which the body's longest edge did
// not reject.
void guard_tet(TetView tets, const GuardParams& g, const double* x, int32_t t, double vol6,
               double* f) {
  const int32_t id = tets.ids ? tets.ids[t] : t;
  const int32_t* n = tets.nodes + 4 * t;
  // The same bound with the tet's own longest edge: the body's longest spring is a coarse
  // cell's on a graded mesh, and no fine tet would pass the test above.
  double own_len2 = 0;
  for (const auto& e : kEdgeCorners) {
    const double* a = x + 3 * n[e[0]];
    const double* b = x + 3 * n[e[1]];
    const double dx = b[0] - a[0], dy = b[1] - a[1], dz = b[2] - a[2];
    own_len2 = std::max(own_len2, dx * dx + dy * dy + dz * dz);
  }
  if (vol6 > g.rel_distance * 0.8660254037844386 * own_len2 * g.max_height[id]) return;
  for (int face = 0; face < 4; ++face) {
    const double h = g.rest_height[4 * id + face];
    const int32_t ia = n[kFaceCorners[face][0]], ib = n[kFaceCorners[face][1]],
                  ic = n[kFaceCorners[face][2]], ip = n[face];
    const double* a = x + 3 * ia;
    const double* b = x + 3 * ib;
    const double* c = x + 3 * ic;
    const double* p = x + 3 * ip;
    const double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
    const double wx = c[0] - a[0], wy = c[1] - a[1], wz = c[2] - a[2];
    double nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;  // outward
    const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
    if (!(len > 0)) continue;  // collapsed face: no normal to push along
    nx /= len, ny /= len, nz /= len;
    const double d = -((p[0] - a[0]) * nx + (p[1] - a[1]) * ny + (p[2] - a[2]) * nz);
    const double d0 = g.rel_distance * h;
    if (d > d0) continue;
    // The pair of forces acts along the line from p to q, the point of the face closest to p:
    // on p away from q (towards q when p has passed through the plane, d < 0), the opposite
    // on the face at q with q's barycentric weights. Equal, opposite and on one line, so the
    // pair adds no momentum and no angular momentum; the weights stay in [0, 1] where the
    // projection's own would grow without bound on a collapsing face. With p over the face,
    // q is its projection and this is eq. 6's -n f_a0 exactly.
    double wgt[3];
    closest_on_triangle(p, a, b, c, wgt);
    double ex = p[0] - (wgt[0] * a[0] + wgt[1] * b[0] + wgt[2] * c[0]);
    double ey = p[1] - (wgt[0] * a[1] + wgt[1] * b[1] + wgt[2] * c[1]);
    double ez = p[2] - (wgt[0] * a[2] + wgt[1] * b[2] + wgt[2] * c[2]);
    const double e2 = ex * ex + ey * ey + ez * ez;
    if (e2 > 1e-18 * h * h && d != 0) {
      const double s = (d > 0 ? 1.0 : -1.0) / std::sqrt(e2);
      ex *= s, ey *= s, ez *= s;
    } else {  // p exactly in the face's plane: along the inward normal (no torque when p is
              // on the face itself; beside it, in a flat tet, a small one is accepted)
      ex = -nx, ey = -ny, ez = -nz;
    }
    // f_a0 of eq. 6 for this face (the product as before when every spring has one k)
    double fa0 = (g.tet_k ? g.force_per_height * g.tet_k[id] : g.force_per_height) * h;
    // The ramp makes the force continuous in p's position (eq. 6's step at d0 is not): linear
    // from 0 at d0 to f_a0 at d0 (1 - r). d > d0 (1 - r) >= 0 here, so d0 > 0.
    if (g.ramp > 0 && d > d0 * (1 - g.ramp)) fa0 *= (d0 - d) / (g.ramp * d0);
    const double fx = fa0 * ex, fy = fa0 * ey, fz = fa0 * ez;
    f[3 * ip] += fx;
    f[3 * ip + 1] += fy;
    f[3 * ip + 2] += fz;
    const int32_t q[3] = {ia, ib, ic};
    for (int k = 0; k < 3; ++k) {
      f[3 * q[k]] -= wgt[k] * fx;
      f[3 * q[k] + 1] -= wgt[k] * fy;
      f[3 * q[k] + 2] -= wgt[k] * fz;
    }
  }
}

// d = 6V / (2 area) >= 6V / (sqrt(3)/2 max_len2): a tet with a larger volume has no face within
// its largest d0 of the opposite node, so its determinant alone rejects it.
double guard_skip_scale(const GuardParams& g, double max_len2) {
  return g.rel_distance * 0.8660254037844386 * max_len2;
}

}  // namespace

void inversion_guard(TetView tets, const GuardParams& g, const double* x, double max_len2,
                     double* f, double* scratch) {
  const double skip_scale = guard_skip_scale(g, max_len2);
  tet_volumes6(tets.count, tets.nodes, x, scratch);
  for (int32_t t = 0; t < tets.count; ++t) {
    const int32_t id = tets.ids ? tets.ids[t] : t;
    if (scratch[t] > skip_scale * g.max_height[id]) continue;
    guard_tet(tets, g, x, t, scratch[t], f);
  }
}

void guard_volumes_range(TetView tets, int32_t t0, int32_t t1, const double* x, double* vol6) {
  tet_volumes6(t1 - t0, tets.nodes + 4 * size_t(t0), x, vol6 + t0);
}

int32_t guard_flag_range(TetView tets, const GuardParams& g, int32_t t0, int32_t t1,
                         double max_len2, const double* vol6, int32_t* out) {
  const double skip_scale = guard_skip_scale(g, max_len2);
  int32_t count = 0;
  for (int32_t t = t0; t < t1; ++t) {
    const int32_t id = tets.ids ? tets.ids[t] : t;
    if (!(vol6[t] > skip_scale * g.max_height[id])) out[count++] = t;
  }
  return count;
}

void guard_apply_listed(TetView tets, const GuardParams& g, const double* x, const int32_t* list,
                        int32_t count, const double* vol6, double* f) {
  for (int32_t j = 0; j < count; ++j) guard_tet(tets, g, x, list[j], vol6[list[j]], f);
}

namespace {
std::atomic<bool> g_block_bounds{true};
}  // namespace

bool guard_block_bounds(bool on) {
  return g_block_bounds.exchange(on);
}

void GuardBlocks::reserve(int32_t node_capacity, int32_t tet_capacity) {
  const size_t blocks = size_t(tet_capacity / kTetBlock) + 1;
  x_ref.resize(size_t(3) * size_t(node_capacity), 0.0);
  seen.resize(size_t(node_capacity), 0);
  drift2.resize(size_t(node_capacity), 0.0);
  chunk_drift2.resize(size_t(node_capacity / kDriftChunk) + 1, 0.0);
  block_chunks.resize(blocks * size_t(kChunksPerBlock), 0);
  block_chunk_count.resize(blocks, 0);
  nodes.resize(blocks * size_t(4 * kTetBlock), 0);
  for (auto* a : {&node_count, &max_node}) a->resize(blocks, 0);
  stamp.resize(blocks, 0);
  listed.resize(blocks, 0);
  bounded.resize(blocks, 0);
  for (auto* a : {&vmin, &lmax, &grad, &dref, &hmax}) a->resize(blocks, 0.0);
  tets = -1;  // a body was added: a new epoch, every block listed again
}

namespace {
void list_block(GuardBlocks& gb, const Topology& topo, int32_t b, int32_t t0, int32_t t1);
}  // namespace

void guard_blocks_begin(GuardBlocks& gb, const Topology& topo, const double* x) {
  const bool recount = gb.tets != topo.tet_count;
  const int32_t blocks = (topo.tet_count + kTetBlock - 1) / kTetBlock;
  if (recount || gb.passes >= GuardBlocks::kEpoch) {  // a new epoch
    if (recount) {
      // The blocks from the first one whose tets changed in number are listed again (a cut
      // appends copies at the end; a body added, or undone, too).
      const int32_t first = gb.tets < 0 ? 0 : std::min(gb.tets, topo.tet_count) / kTetBlock;
      std::memset(gb.listed.data() + first, 0, size_t(std::max(0, blocks - first)));
    }
    std::memcpy(gb.x_ref.data(), x, sizeof(double) * 3 * size_t(topo.node_count));
    gb.ref_nodes = topo.node_count;
    gb.tets = topo.tet_count;
    gb.passes = 0;
    std::memset(gb.bounded.data(), 0, size_t(blocks));
  }
  ++gb.passes;
  // The blocks a split relinked (or never listed) list their nodes again, here on one thread
  // (the stamps of the nodes' pass are shared).
  for (int32_t b = 0; b < blocks; ++b)
    if (gb.stamp[size_t(b)] != topo.tet_block_stamp[size_t(b)] || !gb.listed[size_t(b)])
      list_block(gb, topo, b, b * kTetBlock, std::min(topo.tet_count, (b + 1) * kTetBlock));
}

void guard_node_drift(GuardBlocks& gb, int32_t n0, int32_t n1, const double* x) {
  if (!g_block_bounds.load(std::memory_order_relaxed)) return;
  const double* __restrict r = gb.x_ref.data();
  double* __restrict d2 = gb.drift2.data();
  n1 = std::min(n1, gb.ref_nodes);
  for (int32_t c0 = n0; c0 < n1; c0 += GuardBlocks::kDriftChunk) {
    const int32_t c1 = std::min(n1, c0 + GuardBlocks::kDriftChunk);
    double most = 0, sum = 0;
    for (int32_t i = c0; i < c1; ++i) {
      const double dx = x[3 * i] - r[3 * i], dy = x[3 * i + 1] - r[3 * i + 1],
                   dz = x[3 * i + 2] - r[3 * i + 2];
      const double e = dx * dx + dy * dy + dz * dz;
      d2[i] = e;
      most = std::max(most, e);
      sum += e;  // (carries a NaN, which the maximum may drop)
    }
    gb.chunk_drift2[size_t(c0 / GuardBlocks::kDriftChunk)] = sum == sum ? most : NAN;
  }
}

namespace {

// Lists block b's distinct corner nodes, the node chunks they are in and its largest rest height.
void list_block(GuardBlocks& gb, const Topology& topo, int32_t b, int32_t t0, int32_t t1) {
  int32_t* list = gb.nodes.data() + size_t(b) * size_t(4 * kTetBlock);
  // distinct by a stamp per node (one pass, no sort); the order is the corners' first sight
  const uint32_t mark = ++gb.seen_mark;
  if (mark == 0) std::fill(gb.seen.begin(), gb.seen.end(), 0u), gb.seen_mark = 1;
  int32_t count = 0, most = -1;
  const int32_t* corners = topo.tet_nodes.data() + 4 * size_t(t0);
  for (int32_t c = 0; c < 4 * (t1 - t0); ++c) {
    const int32_t n = corners[c];
    if (gb.seen[size_t(n)] == gb.seen_mark) continue;
    gb.seen[size_t(n)] = gb.seen_mark;
    list[count++] = n;
    most = std::max(most, n);
  }
  gb.node_count[size_t(b)] = count;
  gb.max_node[size_t(b)] = most;
  // the chunks of guard_node_drift its nodes are in, if few (0: too many for the coarse bound)
  int32_t* chunks = gb.block_chunks.data() + size_t(b) * GuardBlocks::kChunksPerBlock;
  int32_t distinct = 0;
  for (int32_t j = 0; j < count && distinct >= 0; ++j) {
    const int32_t c = list[j] / GuardBlocks::kDriftChunk;
    if (std::find(chunks, chunks + distinct, c) != chunks + distinct) continue;
    if (distinct == GuardBlocks::kChunksPerBlock)
      distinct = -1;
    else
      chunks[distinct++] = c;
  }
  gb.block_chunk_count[size_t(b)] = uint8_t(std::max(distinct, 0));
  double h = 0;
  for (int32_t t = t0; t < t1; ++t) h = std::max(h, topo.tet_max_height[size_t(t)]);
  gb.hmax[size_t(b)] = h;
  gb.stamp[size_t(b)] = topo.tet_block_stamp[size_t(b)];
  gb.listed[size_t(b)] = 1;
  gb.bounded[size_t(b)] = 0;
}

// The largest distance of block b's nodes from their positions at the epoch, from
// guard_node_drift's squares (NaN if any is: the sum carries it, the maximum may not).
double block_drift(const GuardBlocks& gb, int32_t b) {
  const int32_t* list = gb.nodes.data() + size_t(b) * size_t(4 * kTetBlock);
  const double* d2 = gb.drift2.data();
  double most = 0, sum = 0;
  for (int32_t j = 0; j < gb.node_count[size_t(b)]; ++j) {
    const double e = d2[list[j]];
    most = std::max(most, e);
    sum += e;
  }
  return sum == sum ? std::sqrt(most) : NAN;
}

}  // namespace

int32_t guard_flag_blocks(TetView tets, const GuardParams& g, int32_t t0, int32_t t1,
                          double max_len2, const double* x, GuardBlocks& gb, double* vol6,
                          int32_t* out, int32_t* exact) {
  if (!g_block_bounds.load(std::memory_order_relaxed)) {  // every determinant, as before
    *exact = (t1 - t0 + kTetBlock - 1) / kTetBlock;
    guard_volumes_range(tets, t0, t1, x, vol6);
    return guard_flag_range(tets, g, t0, t1, max_len2, vol6, out);
  }
  const double skip_scale = guard_skip_scale(g, max_len2);
  int32_t count = 0;
  *exact = 0;
  for (int32_t b0 = t0; b0 < t1; b0 += kTetBlock) {
    const int32_t b = b0 / kTetBlock, b1 = std::min(t1, b0 + kTetBlock);
    const bool referenced = gb.max_node[size_t(b)] < gb.ref_nodes;
    // Whether no tet of the block can be flagged when its nodes are at most `drift` from x_ref.
    // Each has then moved by at most delta since the exact look: the volume's change is at most
    // its first order, delta x the sum of the gradients' lengths (at most twice the root of their
    // squares' sum, by Cauchy-Schwarz), plus 3 terms of two moved edges (each 2 delta long) and
    // one still at most L, plus one of three moved edges.
    const auto passed_over = [&](double drift) {
      const double L = gb.lmax[size_t(b)], delta = drift + gb.dref[size_t(b)];
      const double change =
          2 * delta * gb.grad[size_t(b)] + 12 * delta * delta * L + 8 * delta * delta * delta;
      // (1 + 1e-9) and 1e-12 (L + 2 delta)^3: the rounding of the determinants and of the bound
      const double reach = L + 2 * delta;
      return gb.vmin[size_t(b)] - change * (1 + 1e-9) - 1e-12 * reach * reach * reach >
             skip_scale * gb.hmax[size_t(b)];
    };
    if (referenced && gb.bounded[size_t(b)]) {
      // First the farthest any node of the block's chunks has gone (no walk of its nodes), which
      // passes over most of a body at rest; then the block's own nodes.
      const int32_t* chunks = gb.block_chunks.data() + size_t(b) * GuardBlocks::kChunksPerBlock;
      const int32_t nc = gb.block_chunk_count[size_t(b)];
      double coarse2 = nc > 0 ? 0.0 : NAN;
      for (int32_t j = 0; j < nc; ++j) {
        const double c2 = gb.chunk_drift2[size_t(chunks[j])];
        coarse2 = c2 > coarse2 || c2 != c2 ? c2 : coarse2;
      }
      if (passed_over(std::sqrt(coarse2))) continue;
    }
    const double drift = referenced ? block_drift(gb, b) : 0.0;
    if (referenced && gb.bounded[size_t(b)] && passed_over(drift)) continue;
    ++*exact;
    const BlockShape shape = tet_volumes6_shape(b1 - b0, tets.nodes + 4 * size_t(b0), x, vol6 + b0);
    for (int32_t t = b0; t < b1; ++t)
      if (!(vol6[t] > skip_scale * g.max_height[t])) out[count++] = t;
    gb.vmin[size_t(b)] = shape.vmin;
    gb.lmax[size_t(b)] = std::sqrt(shape.edge2);
    gb.grad[size_t(b)] = std::sqrt(shape.grad2);
    gb.dref[size_t(b)] = drift;
    // a NaN anywhere (volume, edge, gradient, drift) fails the test above: looked at again
    gb.bounded[size_t(b)] = referenced;
  }
  return count;
}

}  // namespace sb
