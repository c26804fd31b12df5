#include "fracture/fracture.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "fracture/cut.hpp"
#include "fracture/split.hpp"

namespace sb {

void fracture_stage(sb_world* w, SplitCandidate* cand, int32_t count) {
  Topology& topo = w->topo;
  if (count == 0) return;
  // The budget is per step (fracture runs once a step), however many steps a call makes.
  const int32_t budget = std::max(0, w->def.max_splits_per_step);
  auto before = [](const SplitCandidate& l, const SplitCandidate& r) {
    if (l.stretch != r.stretch) return l.stretch > r.stretch;
    if (l.a != r.a) return l.a < r.a;
    return l.b < r.b;
  };
  // Only the first `budget` (plus a margin for candidates that no longer qualify) need order.
  // (64-bit: a budget near INT32_MAX, meaning "no limit", must not overflow.)
  const int32_t ordered = int32_t(std::min<int64_t>(count, int64_t(budget) + 64));
  std::partial_sort(cand, cand + ordered, cand + count, before);
  const double* x = w->pos();
  const double limit = w->def.stretch_limit;
  int32_t done = 0, i = 0;
  for (; i < ordered && done < budget; ++i) {
    const SplitCandidate& sc = cand[i];
    const int32_t s = topo.find_spring(sc.a, sc.b);
    if (s < 0) continue;  // an earlier split already re-attached this edge
    double d[3], len2 = 0;
    for (int k = 0; k < 3; ++k) {
      d[k] = x[3 * sc.b + k] - x[3 * sc.a + k];
      len2 += d[k] * d[k];
    }
    const double l0 = topo.spring_rest[size_t(s)];
    if (!(len2 > limit * limit * l0 * l0)) continue;
    // A spring of cut copies alone spans material that a cut already separated (a copy keeps
    // its tet's whole shape, fracture/cut.hpp): it is no fibre of the material to break.
    int32_t holding[kCutMaxStar];
    bool all_cut = false;
    const int32_t held_by = topo.cut_copies > 0 || w->def.fracture_cuts
                                ? edge_tets(topo, sc.a, sc.b, holding, kCutMaxStar, &all_cut)
                                : 0;
    if (held_by > 0 && all_cut) continue;
    // The end with the larger force splits; the plane's positive side faces the other end.
    const double* f = w->f.data();
    const double fa = f[3 * sc.a] * f[3 * sc.a] + f[3 * sc.a + 1] * f[3 * sc.a + 1] +
                      f[3 * sc.a + 2] * f[3 * sc.a + 2];
    const double fb = f[3 * sc.b] * f[3 * sc.b] + f[3 * sc.b + 1] * f[3 * sc.b + 1] +
                      f[3 * sc.b + 2] * f[3 * sc.b + 2];
    int32_t p = sc.a;
    double n[3] = {d[0], d[1], d[2]};
    if (fb > fa) {
      p = sc.b;
      for (double& k : n) k = -k;
    }
    int32_t q = split_node(w, p, n);
    const int32_t other = p == sc.a ? sc.b : sc.a;
    if (q == kSplitNothing) {
      for (double& k : n) k = -k;
      q = split_node(w, other, n);
    }
    // Both stars lie wholly between the ends: tear the tets of the spring off one end instead.
    if (q == kSplitNothing) q = split_node_from(w, p, other);
    if (q == kSplitNothing) q = split_node_from(w, other, p);
    if (q == kSplitNothing && w->def.fracture_cuts && held_by <= kCutMaxStar) {
      // No split separates the ends (a strand one tet thick: every tet of each end holds the
      // spring): cut those tets by the plane through the spring's middle, perpendicular to it,
      // inside them (the virtual node algorithm), so the strand breaks where it is stretched.
      const int32_t cut = cut_across_spring(w, sc.a, sc.b, holding, held_by);
      if (cut > 0) {
        ++done;
        continue;
      }
      if (cut == kCutNoRoomTets || cut == kCutNoRoomNodes) q = kSplitNoCapacity;
    }
    if (q == kSplitNoCapacity) {
      w->warn(SB_WARN_CAPACITY);
      break;
    }
    if (q == kSplitNothing) {
      w->warn(SB_WARN_UNSPLITTABLE);
      continue;
    }
    ++done;
  }
  const int32_t deferred = count - i;
  if (deferred > 0 && done >= budget) {
    w->events.splits_deferred += deferred;
    w->warn(SB_WARN_SPLIT_DEFERRED, deferred);
  }
}

}  // namespace sb
