#include "fracture/split.hpp"

#include "state/nodes.hpp"

#include <cmath>

namespace sb {

// The split itself, for any rule that says which of p's tet corners move (a pure function of
// the corner, asked twice: once to count, once to move).
template <class Moves>
int32_t split_by(sb_world* w, int32_t p, Moves moves) {
  Topology& topo = w->topo;
  int32_t moved = 0, kept = 0;
  double moved_mass = 0, kept_mass = 0;
  for (int32_t c = topo.node_first_corner[size_t(p)]; c >= 0; c = topo.corner_next[size_t(c)]) {
    if (moves(c)) {
      ++moved;
      moved_mass += topo.corner_mass[size_t(c)];
    } else {
      ++kept;
      kept_mass += topo.corner_mass[size_t(c)];
    }
  }
  if (moved == 0 || kept == 0) return kSplitNothing;
  // Springs need no check: each is an edge of some tet at every point of the loop below (the old
  // spring loses a tet before the new one gains it), so there are never more than 6 x tets, the
  // capacity reserved.
  if (topo.node_count >= topo.node_capacity) return kSplitNoCapacity;

  const int32_t q = topo.node_count++;
  for (int d = 0; d < 3; ++d) {
    for (auto& buf : w->x) buf[size_t(3 * q + d)] = buf[size_t(3 * p + d)];
    for (auto& buf : w->v) buf[size_t(3 * q + d)] = buf[size_t(3 * p + d)];
    w->rest[size_t(3 * q + d)] = w->rest[size_t(3 * p + d)];
    w->f[size_t(3 * q + d)] = 0;
  }
  node_init(w, q, w->anchored[size_t(p)]);
  node_wake(w, p);
  w->listed_values_stale = true;  // spring indices and ends change below
  topo.node_first_corner[size_t(q)] = -1;
  topo.node_first_end[size_t(q)] = -1;

  // Mass shared between the sides (or duplicated, as the paper does).
  const double m = w->mass[size_t(p)];
  double mp, mq;
  if (w->def.mass_split == SB_MASS_SPLIT_DUPLICATE) {
    mp = mq = m;
  } else {
    const double total = moved_mass + kept_mass;
    const double share = total > 0 ? moved_mass / total : double(moved) / double(moved + kept);
    share_exactly(m, share * m, &mp, &mq);
  }
  const double scale_moved = moved_mass > 0 ? mq / moved_mass : 0;
  const double scale_kept = kept_mass > 0 ? mp / kept_mass : 0;

  // Re-attach the moved corners and their springs (walk a snapshot of the list: it changes).
  int32_t c = topo.node_first_corner[size_t(p)];
  while (c >= 0) {
    const int32_t next = topo.corner_next[size_t(c)];
    const int32_t tet = c >> 2, k = c & 3;
    const int32_t* tn = &topo.tet_nodes[size_t(4 * tet)];
    if (moves(c)) {
      topo.corner_mass[size_t(c)] *= scale_moved;
      topo.unlink_corner(c);
      topo.link_corner(c, q);
      for (int o = 0; o < 4; ++o) {
        if (o == k) continue;
        const int32_t r = tn[o];
        const int32_t s_old = topo.find_spring(p, r);
        double l0 = 0, l0_made = 0, k_old = w->def.spring_k;
        if (s_old < 0) {  // cannot happen while every tet edge has its spring; stay correct anyway
          double d2 = 0;
          for (int d = 0; d < 3; ++d) {
            const double e = w->rest[size_t(3 * p + d)] - w->rest[size_t(3 * r + d)];
            d2 += e * e;
          }
          l0 = l0_made = std::sqrt(d2);
        } else {
          // the copy keeps the spring's rest length, plastic flow included, and its origin
          l0 = topo.spring_rest[size_t(s_old)];
          l0_made = topo.spring_rest0[size_t(s_old)];
          k_old = topo.spring_k[size_t(s_old)];
          if (!topo.per_tet_shares()) {
            // The paper's mode: the moving tet takes its share of the spring's k (k over the
            // tets holding it) to the copy, as the material mode's per-tet shares do. Stiffness
            // belongs to the tets, as in element-based fracture (O'Brien & Hodgins, "Graphical
            // modeling and animation of brittle fracture", SIGGRAPH 1999: a split re-assigns
            // elements, it never duplicates them), so at the instant of a split p and q together
            // pull exactly as p did and every other node feels what it felt: no force jump. The
            // paper gives each copy the whole k, which doubled the stiffness of every spring in
            // the crack plane and made the tool's force rise as the block broke.
            k_old /= double(topo.spring_tets[size_t(s_old)]);
            topo.spring_k[size_t(s_old)] -= k_old;
            topo.k_shared = true;
          }
          if (--topo.spring_tets[size_t(s_old)] == 0) {
            topo.remove_spring(s_old);
          } else if (topo.per_tet_shares()) {  // the tets still holding it keep their share
            topo.spring_k[size_t(s_old)] = topo.spring_k_of_tets(p, r);
          }
        }
        int32_t s_new = topo.find_spring(q, r);
        if (s_new >= 0) {
          ++topo.spring_tets[size_t(s_new)];
          if (!topo.per_tet_shares()) topo.spring_k[size_t(s_new)] += k_old;  // its share joins
        } else {  // the paper's mode: the moved tet's share; the material's is set just below
          s_new = topo.add_spring(q, r, l0, 1, k_old);
          topo.spring_rest0[size_t(s_new)] = l0_made;
        }
        if (topo.per_tet_shares()) {
          topo.spring_k[size_t(s_new)] = topo.spring_k_of_tets(q, r);
          node_refresh_coefficients(w, r);  // r's mean k (its damping) changed with them
        }
      }
    } else {
      topo.corner_mass[size_t(c)] *= scale_kept;
    }
    c = next;
  }
  w->mass[size_t(p)] = mp;
  w->mass[size_t(q)] = mq;
  node_refresh_coefficients(w, p);
  node_refresh_coefficients(w, q);
  ++w->splits_total;
  ++w->events.splits;
  ++w->topology_version;
  return q;
}

int32_t split_node(sb_world* w, int32_t p, const double n[3]) {
  const double* x = w->pos();
  const double* xp = x + 3 * p;
  const int32_t* nodes = w->topo.tet_nodes.data();
  return split_by(w, p, [=](int32_t corner) {
    const int32_t* tn = nodes + 4 * (corner >> 2);
    double side = 0;
    for (int d = 0; d < 3; ++d) {
      const double centroid =
          0.25 * (x[3 * tn[0] + d] + x[3 * tn[1] + d] + x[3 * tn[2] + d] + x[3 * tn[3] + d]);
      side += (centroid - xp[d]) * n[d];
    }
    return side > 0;
  });
}

int32_t split_node_from(sb_world* w, int32_t p, int32_t j) {
  const int32_t* nodes = w->topo.tet_nodes.data();
  return split_by(w, p, [=](int32_t corner) {
    const int32_t* tn = nodes + 4 * (corner >> 2);
    return tn[0] == j || tn[1] == j || tn[2] == j || tn[3] == j;
  });
}

}  // namespace sb
