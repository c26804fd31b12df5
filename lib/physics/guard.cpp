#include <algorithm>
#include <cmath>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "physics/closest.hpp"
#include "physics/springs.hpp"

namespace sb {

namespace {

// Pass 1: six times the signed volume of every tet, a determinant each.
void tet_volumes6_scalar(int32_t tets, const int32_t* __restrict tn, const double* __restrict x,
                         double* __restrict vol6) {
  for (int32_t t = 0; t < tets; ++t) {
    const int32_t i0 = 3 * tn[4 * t], i1 = 3 * tn[4 * t + 1], i2 = 3 * tn[4 * t + 2],
                  i3 = 3 * tn[4 * t + 3];
    const double ax = x[i1] - x[i0], ay = x[i1 + 1] - x[i0 + 1], az = x[i1 + 2] - x[i0 + 2];
    const double bx = x[i2] - x[i0], by = x[i2 + 1] - x[i0 + 1], bz = x[i2 + 2] - x[i0 + 2];
    const double cx = x[i3] - x[i0], cy = x[i3 + 1] - x[i0 + 1], cz = x[i3 + 2] - x[i0 + 2];
    vol6[t] = ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx);
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
// Four tets at a time: the edge vectors are formed in scalar code and packed, the determinant
// runs in AVX2 lanes with the scalar loop's operations in its order (bit-identical results).
__attribute__((target("avx2"))) void tet_volumes6_avx2(int32_t tets, const int32_t* __restrict tn,
                                                       const double* __restrict x,
                                                       double* __restrict vol6) {
  int32_t t = 0;
  for (; t + 4 <= tets; t += 4) {
    double e[9][4];
    for (int j = 0; j < 4; ++j) {
      const int32_t* n = tn + 4 * (t + j);
      const double* p0 = x + 3 * n[0];
      for (int c = 0; c < 3; ++c) {
        const double* p = x + 3 * n[c + 1];
        e[3 * c][j] = p[0] - p0[0];
        e[3 * c + 1][j] = p[1] - p0[1];
        e[3 * c + 2][j] = p[2] - p0[2];
      }
    }
    const __m256d ax = _mm256_loadu_pd(e[0]), ay = _mm256_loadu_pd(e[1]),
                  az = _mm256_loadu_pd(e[2]);
    const __m256d bx = _mm256_loadu_pd(e[3]), by = _mm256_loadu_pd(e[4]),
                  bz = _mm256_loadu_pd(e[5]);
    const __m256d cx = _mm256_loadu_pd(e[6]), cy = _mm256_loadu_pd(e[7]),
                  cz = _mm256_loadu_pd(e[8]);
    const __m256d m0 = _mm256_sub_pd(_mm256_mul_pd(by, cz), _mm256_mul_pd(bz, cy));
    const __m256d m1 = _mm256_sub_pd(_mm256_mul_pd(bx, cz), _mm256_mul_pd(bz, cx));
    const __m256d m2 = _mm256_sub_pd(_mm256_mul_pd(bx, cy), _mm256_mul_pd(by, cx));
    const __m256d v = _mm256_add_pd(_mm256_sub_pd(_mm256_mul_pd(ax, m0), _mm256_mul_pd(ay, m1)),
                                    _mm256_mul_pd(az, m2));
    _mm256_storeu_pd(vol6 + t, v);
  }
  tet_volumes6_scalar(tets - t, tn + 4 * t, x, vol6 + t);
}
#endif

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

}  // namespace sb
