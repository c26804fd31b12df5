#include "physics/springs.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace sb {

namespace {

// Where the pass writes: per spring the force on its first end (F: x, y, z, 0 at 4 s, one
// aligned 32-byte block a spring, so that the gather reads a spring's force in one load and the
// scatter has no store-to-load chains through f), and the over-stretched springs of eq. 7
// (l = l0) in spring order; lim2 = +inf when fracture is off, so none is.
struct PassOut {
  double* __restrict F;
  double lim2;
  SplitCandidate* out;
  int32_t count;
};

// Pass 1 of eq. 5, free of scatter, with the stretch test of eq. 7 on the same squared length.
// Uniform: every spring has stiffness ku (the paper's one k), so no per-spring k is read.
template <bool Uniform>
double spring_pass_scalar(int32_t n, const int32_t* __restrict ends, const double* __restrict rest,
                          const double* __restrict k, double ku, const double* __restrict x,
                          PassOut& o) {
  double max_len2 = 0;
  for (int32_t s = 0; s < n; ++s) {
    const int32_t a = ends[2 * s], b = ends[2 * s + 1];
    const double dx = x[3 * a] - x[3 * b], dy = x[3 * a + 1] - x[3 * b + 1],
                 dz = x[3 * a + 2] - x[3 * b + 2];
    const double len2 = dx * dx + dy * dy + dz * dz;
    const double len = std::sqrt(len2);
    // Coincident ends have no direction and get no force (selects: no branch, no zero divisor).
    const double safe_len = len2 > 0 ? len : 1.0;
    const double raw = -(Uniform ? ku : k[s]) * (len - rest[s]) / safe_len;
    const double scale = len2 > 0 ? raw : 0.0;
    o.F[4 * s] = scale * dx;
    o.F[4 * s + 1] = scale * dy;
    o.F[4 * s + 2] = scale * dz;
    o.F[4 * s + 3] = 0;
    if (len2 > o.lim2 * rest[s] * rest[s]) o.out[o.count++] = {a, b, std::sqrt(len2) / rest[s]};
    max_len2 = len2 > max_len2 ? len2 : max_len2;
  }
  return max_len2;
}

#if defined(__x86_64__) && defined(__GNUC__)
// The same pass four springs at a time with AVX2. The square root and the division, which
// bound the scalar loop, run packed; every lane does the scalar loop's IEEE operations in the
// same order (no fused multiply-add), so the results are bit-identical to it. The stretch test
// is a packed compare; the rare lanes that pass it are appended in lane (spring) order.
template <bool Uniform>
__attribute__((target("avx2"))) double spring_pass_avx2(int32_t n, const int32_t* __restrict ends,
                                                        const double* __restrict rest,
                                                        const double* __restrict k, double ku,
                                                        const double* __restrict x, PassOut& o) {
  __m256d vmax = _mm256_setzero_pd();
  const __m256d sign = _mm256_set1_pd(-0.0), one = _mm256_set1_pd(1.0), zero = _mm256_setzero_pd();
  const __m256d vlim2 = _mm256_set1_pd(o.lim2);
  const __m256d vku = _mm256_xor_pd(_mm256_set1_pd(ku), sign);  // -ku, exactly
  int32_t s = 0;
  // (x, y, z) of a node in one masked load, which reads nothing past z: no padding needed
  const __m256i xyz = _mm256_setr_epi64x(-1, -1, -1, 0);
  for (; s + 4 <= n; s += 4) {
    __m256d e[4];  // (x_a - x_b, y_a - y_b, z_a - z_b, 0) of each spring
    for (int j = 0; j < 4; ++j) {
      const int32_t a = ends[2 * (s + j)], b = ends[2 * (s + j) + 1];
      e[j] = _mm256_sub_pd(_mm256_maskload_pd(x + 3 * size_t(a), xyz),
                           _mm256_maskload_pd(x + 3 * size_t(b), xyz));
    }
    // transposed: dx, dy, dz of the four springs
    const __m256d lo01 = _mm256_unpacklo_pd(e[0], e[1]), hi01 = _mm256_unpackhi_pd(e[0], e[1]);
    const __m256d lo23 = _mm256_unpacklo_pd(e[2], e[3]), hi23 = _mm256_unpackhi_pd(e[2], e[3]);
    const __m256d dx = _mm256_permute2f128_pd(lo01, lo23, 0x20);
    const __m256d dy = _mm256_permute2f128_pd(hi01, hi23, 0x20);
    const __m256d dz = _mm256_permute2f128_pd(lo01, lo23, 0x31);
    const __m256d len2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                                       _mm256_mul_pd(dz, dz));
    const __m256d len = _mm256_sqrt_pd(len2);
    const __m256d positive = _mm256_cmp_pd(len2, zero, _CMP_GT_OQ);
    const __m256d safe_len = _mm256_blendv_pd(one, len, positive);
    const __m256d r = _mm256_loadu_pd(rest + s);
    const __m256d vk = Uniform ? vku : _mm256_xor_pd(_mm256_loadu_pd(k + s), sign);  // -k
    const __m256d raw = _mm256_div_pd(_mm256_mul_pd(vk, _mm256_sub_pd(len, r)), safe_len);
    const __m256d scale = _mm256_and_pd(raw, positive);
    // each spring's (fx, fy, fz, 0): its scale times its (dx, dy, dz, 0), the same products (a
    // scale that is not finite cannot be: it comes from a finite state or the step is undone)
    _mm256_store_pd(o.F + 4 * s, _mm256_mul_pd(_mm256_permute4x64_pd(scale, 0x00), e[0]));
    _mm256_store_pd(o.F + 4 * s + 4, _mm256_mul_pd(_mm256_permute4x64_pd(scale, 0x55), e[1]));
    _mm256_store_pd(o.F + 4 * s + 8, _mm256_mul_pd(_mm256_permute4x64_pd(scale, 0xAA), e[2]));
    _mm256_store_pd(o.F + 4 * s + 12, _mm256_mul_pd(_mm256_permute4x64_pd(scale, 0xFF), e[3]));
    const int stretched = _mm256_movemask_pd(
        _mm256_cmp_pd(len2, _mm256_mul_pd(_mm256_mul_pd(vlim2, r), r), _CMP_GT_OQ));
    if (stretched) {
      double l2[4];
      _mm256_storeu_pd(l2, len2);
      for (int j = 0; j < 4; ++j)
        if (stretched & (1 << j))
          o.out[o.count++] = {ends[2 * (s + j)], ends[2 * (s + j) + 1],
                              std::sqrt(l2[j]) / rest[s + j]};
    }
    vmax = _mm256_max_pd(vmax, len2);
  }
  double m[4];
  _mm256_storeu_pd(m, vmax);
  PassOut tail_out = {o.F + 4 * s, o.lim2, o.out, o.count};
  const double tail = spring_pass_scalar<Uniform>(n - s, ends + 2 * s, rest + s,
                                                  Uniform ? k : k + s, ku, x, tail_out);
  o.count = tail_out.count;
  return std::max(std::max(std::max(m[0], m[1]), std::max(m[2], m[3])), tail);
}
#endif

bool cpu_has_avx2() {
#if defined(__x86_64__) && defined(__GNUC__)
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}
std::atomic<bool> g_use_simd{cpu_has_avx2()};

double spring_pass(int32_t n, const int32_t* ends, const double* rest, const double* k, double ku,
                   const double* x, PassOut& o) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (g_use_simd.load(std::memory_order_relaxed))
    return k ? spring_pass_avx2<false>(n, ends, rest, k, ku, x, o)
             : spring_pass_avx2<true>(n, ends, rest, k, ku, x, o);
#endif
  return k ? spring_pass_scalar<false>(n, ends, rest, k, ku, x, o)
           : spring_pass_scalar<true>(n, ends, rest, k, ku, x, o);
}

}  // namespace

bool spring_simd_enabled() {
  return g_use_simd.load(std::memory_order_relaxed);
}

bool spring_simd(bool on) {
  const bool available = cpu_has_avx2();
  g_use_simd.store(on && available);
  return available;
}

SpringView all_springs(const Topology& topo) {
  return {topo.spring_count, topo.spring_nodes.data(), topo.spring_rest.data(),
          topo.spring_k.data()};
}

double spring_forces(SpringView springs, const double* x, double* f, double stretch_limit,
                     SplitCandidate* out, int32_t* out_count, double* scratch,
                     int32_t scratch_capacity) {
  (void)scratch_capacity;  // 4 x springs.count at least (the caller's sizing)
  const int32_t n = springs.count;
  const int32_t* ends = springs.ends;
  const double* rest = springs.rest;
  double* F = scratch;
  PassOut o = {F, out ? stretch_limit * stretch_limit : INFINITY, out, 0};
  const double max_len2 = spring_pass(n, ends, rest, springs.k, springs.k_uniform, x, o);
  // Pass 2: scatter. Springs are built sorted by their first end, so runs share node a: its sum
  // stays in registers and is stored once per run, which breaks the store-to-load chain on f[a].
  // (gather_spring_forces does the same additions in the same order, node by node.)
  int32_t s = 0;
  while (s < n) {
    const int32_t a = ends[2 * s];
    double sx = 0, sy = 0, sz = 0;
    for (; s < n && ends[2 * s] == a; ++s) {
      const int32_t b = ends[2 * s + 1];
      const double* fs = F + 4 * s;
      sx += fs[0], sy += fs[1], sz += fs[2];
      f[3 * b] -= fs[0];
      f[3 * b + 1] -= fs[1];
      f[3 * b + 2] -= fs[2];
    }
    f[3 * a] += sx;
    f[3 * a + 1] += sy;
    f[3 * a + 2] += sz;
  }
  if (out_count) *out_count = o.count;
  return max_len2;
}

double spring_pass_range(SpringView springs, int32_t s0, int32_t s1, const double* x,
                         double stretch_limit, double* F, SplitCandidate* out, int32_t* out_count) {
  PassOut o = {F + 4 * size_t(s0), out ? stretch_limit * stretch_limit : INFINITY, out, 0};
  const double max_len2 =
      spring_pass(s1 - s0, springs.ends + 2 * size_t(s0), springs.rest + s0,
                  springs.k ? springs.k + s0 : nullptr, springs.k_uniform, x, o);
  *out_count = o.count;
  return max_len2;
}

namespace {

// Node n's force from its row: the scatter's operations on f[n] in its order. The scatter
// visits springs in index order; a spring whose second end is n subtracts its force from f[n],
// and a run of consecutive springs whose first end is n adds the run's sum (begun at +0) once
// the run ends. A row lists n's springs by index, so consecutive first-end entries whose
// indices follow each other are one run.
void gather_scalar(const int32_t* __restrict row, int32_t len, const double* __restrict F,
                   double* __restrict out) {
  double ax = 0, ay = 0, az = 0, rx = 0, ry = 0, rz = 0;
  bool in_run = false;
  int32_t prev = -2;
  for (int32_t j = 0; j < len; ++j) {
    const int32_t v = row[j];
    if (v >= 0) {
      if (!(in_run && v == prev + 1)) {
        if (in_run) ax += rx, ay += ry, az += rz;
        rx = ry = rz = 0;
        in_run = true;
      }
      const double* fs = F + 4 * size_t(v);
      rx += fs[0], ry += fs[1], rz += fs[2];
      prev = v;
    } else {
      if (in_run) ax += rx, ay += ry, az += rz;
      in_run = false;
      const double* fs = F + 4 * size_t(~v);
      ax -= fs[0], ay -= fs[1], az -= fs[2];
    }
  }
  if (in_run) ax += rx, ay += ry, az += rz;
  out[0] = ax, out[1] = ay, out[2] = az;
}

#if defined(__x86_64__) && defined(__GNUC__)
// The same with a spring's (x, y, z, 0) in one AVX register: each lane does the scalar
// additions in their order, so the results are the scalar gather's bits.
__attribute__((target("avx2"))) void gather_avx2(const int32_t* __restrict row, int32_t len,
                                                 const double* __restrict F,
                                                 double* __restrict out) {
  __m256d acc = _mm256_setzero_pd(), run = _mm256_setzero_pd();
  bool in_run = false;
  int32_t prev = -2;
  for (int32_t j = 0; j < len; ++j) {
    const int32_t v = row[j];
    if (v >= 0) {
      if (!(in_run && v == prev + 1)) {
        if (in_run) acc = _mm256_add_pd(acc, run);
        run = _mm256_setzero_pd();
        in_run = true;
      }
      run = _mm256_add_pd(run, _mm256_load_pd(F + 4 * size_t(v)));
      prev = v;
    } else {
      if (in_run) acc = _mm256_add_pd(acc, run);
      in_run = false;
      acc = _mm256_sub_pd(acc, _mm256_load_pd(F + 4 * size_t(~v)));
    }
  }
  if (in_run) acc = _mm256_add_pd(acc, run);
  alignas(32) double a[4];
  _mm256_store_pd(a, acc);
  out[0] = a[0], out[1] = a[1], out[2] = a[2];
}

// A row of `lead` second-end entries, then one run of first-end springs with consecutive
// indices (Topology::row_lead): the same additions as gather_avx2, in two loops without a test
// per entry, whose two sums (the leading subtractions, the run) are independent chains.
__attribute__((target("avx2"))) void gather_simple_avx2(const int32_t* __restrict row, int32_t lead,
                                                        int32_t len, const double* __restrict F,
                                                        double* __restrict out) {
  __m256d acc = _mm256_setzero_pd(), run = _mm256_setzero_pd();
  for (int32_t j = 0; j < lead; ++j)
    acc = _mm256_sub_pd(acc, _mm256_load_pd(F + 4 * size_t(~row[j])));
  if (lead < len) {
    const double* r = F + 4 * size_t(row[lead]);
    for (int32_t j = 0; j < len - lead; ++j) run = _mm256_add_pd(run, _mm256_load_pd(r + 4 * j));
    acc = _mm256_add_pd(acc, run);
  }
  alignas(32) double a[4];
  _mm256_store_pd(a, acc);
  out[0] = a[0], out[1] = a[1], out[2] = a[2];
}
#endif

}  // namespace

void gather_spring_forces(const Topology& topo, int32_t n0, int32_t n1, const double* F,
                          double* f) {
  const int32_t* entries = topo.row_entries.data();
#if defined(__x86_64__) && defined(__GNUC__)
  if (g_use_simd.load(std::memory_order_relaxed)) {
    for (int32_t n = n0; n < n1; ++n) {
      const int32_t* row = entries + topo.row_start[size_t(n)];
      const int32_t len = topo.row_len[size_t(n)], lead = topo.row_lead[size_t(n)];
      if (lead < 0) {
        gather_avx2(row, len, F, f + 3 * n);
        continue;
      }
      gather_simple_avx2(row, lead, len, F, f + 3 * n);
    }
    return;
  }
#endif
  for (int32_t n = n0; n < n1; ++n)
    gather_scalar(entries + topo.row_start[size_t(n)], topo.row_len[size_t(n)], F, f + 3 * n);
}

int32_t plastic_flow(int32_t count, const int32_t* ids, const int32_t* ends, const double* rest0,
                     double* rest, const double* x, const PlasticParams& p) {
  int32_t changed = 0;
  for (int32_t j = 0; j < count; ++j) {
    const int32_t s = ids ? ids[j] : j;
    const int32_t a = ends[2 * s], b = ends[2 * s + 1];
    const double dx = x[3 * a] - x[3 * b], dy = x[3 * a + 1] - x[3 * b + 1],
                 dz = x[3 * a + 2] - x[3 * b + 2];
    const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double l0 = rest[s], made = rest0[s];
    if (!(std::fabs(len - l0) > p.yield_strain * made)) continue;
    double next = l0 + p.fraction * (len - l0);
    next = std::min(std::max(next, made * (1 - p.max_strain)), made * (1 + p.max_strain));
    if (next != l0) {
      rest[s] = next;
      ++changed;
    }
  }
  return changed;
}

void node_spring_force(const Topology& topo, const double* x, int32_t n, double out[3]) {
  out[0] = out[1] = out[2] = 0;
  for (int32_t e = topo.node_first_end[size_t(n)]; e >= 0; e = topo.end_next[size_t(e)]) {
    const int32_t m = topo.spring_nodes[size_t(e ^ 1)];
    const double dx = x[3 * n] - x[3 * m], dy = x[3 * n + 1] - x[3 * m + 1],
                 dz = x[3 * n + 2] - x[3 * m + 2];
    const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (len <= 0) continue;
    const double scale =
        -topo.spring_k[size_t(e >> 1)] * (len - topo.spring_rest[size_t(e >> 1)]) / len;
    out[0] += scale * dx;
    out[1] += scale * dy;
    out[2] += scale * dz;
  }
}

double elastic_energy(const Topology& topo, const double* x) {
  double e = 0;
  for (int32_t s = 0; s < topo.spring_count; ++s) {
    const int32_t a = topo.spring_nodes[size_t(2 * s)], b = topo.spring_nodes[size_t(2 * s + 1)];
    const double dx = x[3 * a] - x[3 * b], dy = x[3 * a + 1] - x[3 * b + 1],
                 dz = x[3 * a + 2] - x[3 * b + 2];
    const double d = std::sqrt(dx * dx + dy * dy + dz * dz) - topo.spring_rest[size_t(s)];
    e += 0.5 * topo.spring_k[size_t(s)] * d * d;
  }
  return e;
}

double node_mean_k(const Topology& topo, int32_t n) {
  double sum = 0;
  int32_t count = 0;
  for (int32_t e = topo.node_first_end[size_t(n)]; e >= 0; e = topo.end_next[size_t(e)]) {
    sum += topo.spring_k[size_t(e >> 1)];
    ++count;
  }
  return count > 0 ? sum / count : 0.0;
}

}  // namespace sb
