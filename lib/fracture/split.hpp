// Node splitting (paper sec. 5): the one topological operation fracture is made of.
#pragma once
#include "state/world.hpp"

namespace sb {

constexpr int32_t kSplitNothing = -1;     // every incident tet lies on one side of the plane
constexpr int32_t kSplitNoCapacity = -2;  // no room reserved for another node

// m = a + b exactly in floating point: b is given, a is rounded so that a + b has no error
// (Sterbenz: x - y is exact when y/2 <= x <= 2y), so total mass never drifts over many splits
// and cuts.
inline void share_exactly(double m, double b, double* a_out, double* b_out) {
  if (b >= 0.5 * m) {
    *a_out = m - b;  // exact by Sterbenz since m/2 <= b <= m
    *b_out = b;
  } else {
    const double a = m - b;  // a > m/2, so m - a below is exact
    *a_out = a;
    *b_out = m - a;
  }
}

// Splits node p by the plane through its current position with normal n (need not be unit):
// incident tets whose centroid lies strictly on the positive side move to a new node q with p's
// position, velocity, rest position and anchor flag. For each moved tet, the springs p-r of its
// edges lose that tet (deleted when no tet is left) and springs q-r gain it (created with the
// same rest length when new), so springs used by both sides are duplicated; each copy keeps the
// stiffness of the tets it holds (the paper's mode: k / tets a tet; with a material, the tets'
// shares), so the copies sum to the old spring and no force jumps at the split. Mass: the moved
// corners' share goes to q and the rest stays with p, summing exactly to the old mass (or
// duplicated, SB_MASS_SPLIT_DUPLICATE); equal velocities keep linear momentum. Cost is
// O(degree of p), independent of mesh size. Returns q or a kSplit* code.
int32_t split_node(sb_world* w, int32_t p, const double n[3]);

// The same, moving exactly p's tets that also contain node j. Fracture falls back to it when
// neither end of an over-stretched spring p-j can be split by the plane: each end's tets all lie
// on the far side (a bridge of material between two crack lips); the bridge then tears off p.
int32_t split_node_from(sb_world* w, int32_t p, int32_t j);

}  // namespace sb
