// World life cycle: bodies, capacity, derived constants.
#include "core/world.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <new>
#if defined(__unix__) || defined(__APPLE__)
#include <unistd.h>  // sysconf: the machine's memory
#endif

#include "fracture/cut.hpp"
#include "mesh/mesh_data.hpp"
#include "physics/integrators.hpp"
#include "state/nodes.hpp"

namespace sb {

uint64_t new_world_version() {
  // Numbers worlds, not their state: worlds stay independent, but no two report one version.
  static std::atomic<uint32_t> serial{0};
  return uint64_t(serial.fetch_add(1, std::memory_order_relaxed) + 1) << 32;
}

void world_refresh_constants(sb_world* w) {
  Topology& topo = w->topo;
  // The paper's mode: every spring has the def's k (which sb_world_set_def may change), or the
  // share of it that its tets carry once a split has shared it between copies (fracture/split).
  if (!topo.material_springs && topo.paper_k != w->def.spring_k) {
    const double scale = w->def.spring_k / topo.paper_k;
    for (int32_t s = 0; s < topo.spring_count; ++s) {
      double& k = topo.spring_k[size_t(s)];
      k = k == topo.paper_k ? w->def.spring_k : k * scale;
    }
    for (int32_t t = 0; t < topo.tet_count; ++t) {  // the guard's k of each tet (cut copies')
      double& k = topo.tet_k[size_t(t)];
      k = k == topo.paper_k ? w->def.spring_k : k * scale;
    }
    if (topo.per_tet_shares())  // (after a cut: each tet's shares)
      for (int32_t e = 0; e < 6 * topo.tet_count; ++e) topo.tet_edge_k[size_t(e)] *= scale;
    topo.paper_k = w->def.spring_k;
    w->listed_values_stale = true;
  }
  for (int32_t i = 0; i < topo.node_count; ++i) node_refresh_coefficients(w, i);
  w->coef_h = w->def.dt / w->def.substeps;
  if (w->def.max_kinetic_energy > 0) {
    w->energy_limit = w->def.max_kinetic_energy;
  } else {
    double total = 0;
    for (int32_t i = 0; i < topo.node_count; ++i) total += w->mass[size_t(i)];
    const double speed = 1000.0 * w->body_diagonal;  // 1000 body diagonals per second
    w->energy_limit = 0.5 * total * speed * speed;
  }
}

int32_t world_auto_capacity(const sb_world* w, int32_t tets_total) {
  // Splitting can at most give every tet corner its own node: 4 nodes a tet.
  const int64_t bound = int64_t(4) * tets_total;
  int64_t cap = w->def.max_nodes > 0 ? w->def.max_nodes : bound;
  return int32_t(std::min<int64_t>(std::min(cap, bound), INT32_MAX / 8));
}

int32_t world_tet_capacity(const sb_world* w, int32_t tets_total) {
  // A cut (fracture/cut.hpp) makes a second copy of each tet it cuts, once a tet.
  const int64_t cap = w->def.max_tets > 0 ? w->def.max_tets : int64_t(2) * tets_total;
  return int32_t(std::min<int64_t>(std::max<int64_t>(cap, tets_total), INT32_MAX / 8));
}

namespace {

// Bytes of the step's scratch arena: what the step holds throughout (the split candidates and,
// with substeps, the start state) plus the hungriest of the stages that take theirs in turn
// (forces: per-spring forces, per-tet volumes; implicit Euler: Jacobian and six CG vectors;
// contact: candidate and held node lists, normals, and the reaction skin's lists). Substeps may be
// switched on later by sb_world_set_def, so their copy is always counted.
size_t step_scratch_bytes(int64_t nodes, int64_t springs, int64_t tets) {
  using A = ScratchArena;
  const size_t n3 = size_t(3 * nodes), s = size_t(springs), t = size_t(tets);
  const size_t whole_step = A::need<SplitCandidate>(s) + 2 * A::need<double>(n3);
  // per-spring forces, tet volumes and the tets flagged for the guard, per-chunk results
  const size_t chunks = s / kSpringChunk + t / kTetChunk + 2;
  const size_t node_chunks = size_t(nodes) / kNodeChunk + 1;
  const size_t forces = A::need<double>(4 * s) + A::need<double>(t) + A::need<int32_t>(t) +
                        3 * A::need<int32_t>(chunks) + A::need<double>(chunks) +
                        A::need<int32_t>(chunks + node_chunks);
  const size_t integrate = A::need<StepSums>(size_t(nodes) / kNodeChunk + 1);
  const size_t implicit = A::need<double>(6 * s) + 6 * A::need<double>(n3);
  const size_t contact = 2 * A::need<int32_t>(size_t(nodes)) + A::need<double>(n3) +
                         A::need<int32_t>(node_chunks) + A::need<uint8_t>(node_chunks) +
                         A::need<int32_t>(size_t(nodes)) + A::need<double>(n3) +
                         A::need<double>(size_t(nodes));
  const size_t blade = A::need<int32_t>(t);  // the tets a blade cuts (core/blade_stage.hpp)
  return whole_step +
         std::max(std::max(std::max(forces, integrate), std::max(implicit, contact)), blade);
}

// Bytes of the per-node, per-spring and per-tet buffers world_add_mesh sizes (a lower bound).
double world_bytes_needed(int64_t nodes, int64_t springs, int64_t tets) {
  // state, lists, flags, the gather's rows
  const double per_node = 8.0 * (6 * 3 + 2 + kCoefPerNode) + 4 * 13 + 6 + 4 * 8 + 1;
  // topology, the gather's rows (3 entries a spring), active list
  const double per_spring = 4 * 2 + 8 + 4 + 8 + 4 * 4 + 4 * 3 + 4 * 2 + 8 + 8 + 4;
  // corners, masses, rest heights, shares of k, contact marks, fragment queries
  const double per_tet = 4 * 4 * 4 + 8 * 4 + 8 * 5 + 8 * 7 + 4 + 4 + 4;
  return per_node * double(nodes) + per_spring * double(springs) + per_tet * double(tets) +
         double(step_scratch_bytes(nodes, springs, tets));
}

// Physical memory of the machine, 0 when unknown.
double physical_memory_bytes() {
#if defined(_SC_PHYS_PAGES) && defined(_SC_PAGESIZE)
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  if (pages > 0 && page > 0) return double(pages) * double(page);
#endif
  return 0;
}

}  // namespace

sb_status world_check_room(const sb_world* w, int64_t add_nodes, int64_t add_tets,
                           const char* what) {
  const int64_t nodes_total = int64_t(w->topo.node_count) + add_nodes;
  const int64_t tets_total = int64_t(w->topo.tet_count) + add_tets;
  if (tets_total > INT32_MAX / 8)
    return fail(SB_ERR_RANGE, "%s: %lld tets in the world is more than supported", what,
                (long long)tets_total);
  const int32_t node_cap = world_auto_capacity(w, int32_t(tets_total));
  if (node_cap < nodes_total)
    return fail(SB_ERR_CAPACITY, "%s: max_nodes = %d is less than the %lld nodes of the bodies",
                what, w->def.max_nodes, (long long)nodes_total);
  if (w->def.max_tets > 0 && w->def.max_tets < tets_total)
    return fail(SB_ERR_CAPACITY, "%s: max_tets = %d is less than the %lld tets of the bodies", what,
                w->def.max_tets, (long long)tets_total);
  const int32_t tet_cap = world_tet_capacity(w, int32_t(tets_total));
  // Reserving more than the machine has would not fail cleanly: the zero-filled buffers are
  // touched page by page and the kernel's OOM killer ends the process. Refuse it up front.
  const double need = world_bytes_needed(node_cap, 6 * int64_t(tet_cap), tet_cap);
  const double have = physical_memory_bytes();
  if (have > 0 && need > have)
    return fail(SB_ERR_NOMEM,
                "%s: %lld tets with room for %d nodes need about %.1f GB, more than the %.1f GB "
                "of memory here (max_nodes lowers the room reserved for splits)",
                what, (long long)tets_total, node_cap, need / 1e9, have / 1e9);
  return SB_OK;
}

sb_status world_add_mesh(sb_world* w, MeshData& mesh, const char* what) {
  const Failure bad = validate_and_orient(mesh, what);
  if (!bad.ok()) return fail(bad);
  const sb_status room = world_check_room(w, mesh.node_count(), mesh.tet_count(), what);
  if (room != SB_OK) return room;
  // Springs from the material: every share of k must be a finite positive stiffness.
  if (w->def.youngs_modulus > 0) {
    for (int32_t t = 0; t < mesh.tet_count(); ++t) {
      const double* p = mesh.positions.data();
      const int32_t* c = &mesh.tets[size_t(4 * t)];
      double share[6];
      if (!tet_edge_shares(p + 3 * c[0], p + 3 * c[1], p + 3 * c[2], p + 3 * c[3],
                           w->def.youngs_modulus, mesh.edge_share_exponent, share))
        return fail(SB_ERR_INVALID,
                    "%s would give a spring a stiffness that is not finite and > 0 from "
                    "youngs_modulus = %g (a degenerate tet?)",
                    mesh_tet_where(mesh, t, what).c_str(), w->def.youngs_modulus);
    }
  }
  Topology& topo = w->topo;
  const int64_t tets_total = int64_t(topo.tet_count) + mesh.tet_count();
  const int32_t node_cap = world_auto_capacity(w, int32_t(tets_total));
  const int32_t tet_cap = world_tet_capacity(w, int32_t(tets_total));
  const int32_t spring_cap = int32_t(6 * int64_t(tet_cap));  // every tet edge its own, at most

  const int32_t n0 = topo.node_count, t0 = topo.tet_count, s0 = topo.spring_count;
  // The capacities the stages size their scratch by: put back with the counts if an allocation
  // fails, so the world keeps stepping with the arena it has (arrays left larger are harmless).
  const int32_t node_cap0 = topo.node_capacity, spring_cap0 = topo.spring_capacity,
                tet_cap0 = topo.tet_capacity;
  try {
    // Allocate first: if anything throws here, the counts are untouched and the world is as it was.
    topo.reserve(node_cap, tet_cap, spring_cap);
    w->cut_work.reserve(node_cap, tet_cap);
    w->cut_work.scratch.resize(cut_scratch_words());
    const size_t n3 = size_t(3) * size_t(node_cap);
    for (auto* a : {&w->x[0], &w->x[1], &w->v[0], &w->v[1], &w->f, &w->rest}) a->resize(n3, 0.0);
    w->mass.resize(size_t(node_cap), 0.0);
    w->damping.resize(size_t(node_cap), 0.0);
    w->anchored.resize(size_t(node_cap), 0);
    w->asleep.resize(size_t(node_cap), 0);
    w->fixed.resize(size_t(node_cap), 0);
    w->quiet.resize(size_t(node_cap), 0);
    w->awake.resize(size_t(node_cap), 0);
    w->awake_slot.resize(size_t(node_cap), -1);
    w->border_list.resize(size_t(node_cap), 0);
    w->visit.resize(size_t(node_cap), 0);
    w->touched_list.resize(size_t(node_cap), 0);
    w->gather_state.resize(size_t(node_cap), 0);
    w->active_ids.resize(size_t(spring_cap), 0);
    for (auto* a : {&w->grid_next, &w->grid_prev, &w->grid_cell}) a->resize(size_t(node_cap), -1);
    w->active_ends.resize(size_t(2) * size_t(spring_cap), 0);
    w->active_rest.resize(size_t(spring_cap), 0.0);
    w->active_k.resize(size_t(spring_cap), 0.0);
    w->active_tet_nodes.resize(size_t(4) * size_t(tet_cap), 0);
    w->active_tet_ids.resize(size_t(tet_cap), 0);
    w->coef.resize(size_t(kCoefPerNode) * size_t(node_cap), 0.0);
    w->contact.tet_mark.resize(size_t(tet_cap), 0);
    w->guard_blocks.reserve(node_cap, tet_cap);
    w->node_boxes.resize(size_t(node_cap / kNodeChunk) + 1);
    w->fragments.reserve(node_cap, tet_cap);
    w->query_scratch.resize(size_t(tet_cap), 0);
    w->scratch.reserve(step_scratch_bytes(node_cap, spring_cap, tet_cap));
    // Rest and current positions of the new nodes.
    for (int32_t i = 0; i < 3 * mesh.node_count(); ++i) {
      const size_t j = size_t(3 * n0 + i);
      w->rest[j] = w->x[0][j] = w->x[1][j] = mesh.positions[size_t(i)];
      w->v[0][j] = w->v[1][j] = 0;
    }
    append_mesh(topo, mesh, w->rest,
                SpringMaterial{w->def.spring_k, w->def.youngs_modulus, mesh.edge_share_exponent});

    // Masses: per node (the paper) or from density; each corner carries a volume-weighted share.
    std::vector<double> volume(size_t(mesh.tet_count())), node_volume(size_t(mesh.node_count()), 0);
    for (int32_t t = 0; t < mesh.tet_count(); ++t) {
      const int32_t* c = &topo.tet_nodes[size_t(4 * (t0 + t))];
      const double* r = w->rest.data();
      const double v6 = tet_volume6(r + 3 * c[0], r + 3 * c[1], r + 3 * c[2], r + 3 * c[3]);
      volume[size_t(t)] = v6 / 6.0;
      for (int a = 0; a < 4; ++a) node_volume[size_t(c[a] - n0)] += v6 / 6.0;
    }
    for (int32_t i = 0; i < mesh.node_count(); ++i) {
      w->mass[size_t(n0 + i)] =
          w->def.density > 0 ? w->def.density * node_volume[size_t(i)] / 4.0 : w->def.node_mass;
      node_init(w, n0 + i, false);
    }
    for (int32_t t = 0; t < mesh.tet_count(); ++t)
      for (int a = 0; a < 4; ++a) {
        const int32_t corner = 4 * (t0 + t) + a, node = topo.tet_nodes[size_t(corner)];
        topo.corner_mass[size_t(corner)] =
            w->mass[size_t(node)] * volume[size_t(t)] / node_volume[size_t(node - n0)];
      }

    // Derived scales over all bodies: median rest edge, rest bounding box diagonal.
    std::vector<double> edges(topo.spring_rest.begin(),
                              topo.spring_rest.begin() + topo.spring_count);
    std::nth_element(edges.begin(), edges.begin() + edges.size() / 2, edges.end());
    w->median_edge = edges[edges.size() / 2];
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int32_t i = 0; i < topo.node_count; ++i)
      for (int d = 0; d < 3; ++d) {
        lo[d] = std::min(lo[d], w->rest[size_t(3 * i + d)]);
        hi[d] = std::max(hi[d], w->rest[size_t(3 * i + d)]);
      }
    w->body_diagonal =
        std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                  (hi[2] - lo[2]) * (hi[2] - lo[2]));
    // The sleepers' grid: cells of two median edges (a tool's query then visits a few cells per
    // cell of the body it reaches), coarser if that would make more than 2^18 cells.
    const double box_volume = std::max(hi[0] - lo[0], w->median_edge) *
                              std::max(hi[1] - lo[1], w->median_edge) *
                              std::max(hi[2] - lo[2], w->median_edge);
    grid_reset(w, lo, hi, std::max(2 * w->median_edge, std::cbrt(box_volume / double(1 << 18))));
  } catch (const std::exception& e) {
    // Undo the partial append: the new nodes' lists and the new tets and springs go.
    // (reserve may have thrown between the two resizes: each list by its own size)
    for (size_t i = size_t(n0); i < topo.node_first_corner.size(); ++i)
      topo.node_first_corner[i] = -1;
    for (size_t i = size_t(n0); i < topo.node_first_end.size(); ++i) topo.node_first_end[i] = -1;
    topo.node_count = n0;
    for (int32_t k = w->awake_count - 1; k >= 0; --k)  // the new nodes leave the awake list
      if (w->awake[size_t(k)] >= n0) {
        w->awake_slot[size_t(w->awake[size_t(k)])] = -1;
        const int32_t last = w->awake[size_t(--w->awake_count)];
        if (k < w->awake_count) w->awake[size_t(k)] = last, w->awake_slot[size_t(last)] = k;
      }
    topo.tet_count = t0;
    topo.tet_nodes.resize(size_t(4 * t0));
    topo.corner_next.resize(size_t(4 * t0));
    topo.corner_mass.resize(size_t(4 * t0));
    topo.tet_outer_faces.resize(size_t(t0));
    topo.tet_rest_height.resize(size_t(4 * t0));
    topo.tet_max_height.resize(size_t(t0));
    topo.tet_edge_k.resize(size_t(6 * t0));
    topo.tet_k.resize(size_t(t0));
    topo.tet_fraction.resize(size_t(t0));
    topo.tet_phi.resize(size_t(4 * t0));
    topo.spring_count = s0;
    topo.tet_capacity = tet_cap0;
    topo.node_capacity = node_cap0;
    topo.spring_capacity = spring_cap0;
    const bool oom = dynamic_cast<const std::bad_alloc*>(&e) != nullptr;
    return fail(oom ? SB_ERR_NOMEM : SB_ERR_INTERNAL, "%s: %s adding %d nodes and %d tets", what,
                oom ? "out of memory" : e.what(), mesh.node_count(), mesh.tet_count());
  }
  // The paper's mode after a cut: the new body's tets carry their shares too (cut.hpp).
  if (!topo.material_springs && topo.cut_copies > 0) topo.paper_shares_from_springs(t0);
  w->listed_values_stale = true;
  ++w->topology_version;
  world_refresh_constants(w);
  return SB_OK;
}

int32_t world_anchor_region(sb_world* w, const double lo[3], const double hi[3]) {
  int32_t count = 0;
  const double* x = w->pos();
  for (int32_t i = 0; i < w->topo.node_count; ++i) {
    const double* p = x + 3 * i;
    if (p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1] && p[2] >= lo[2] &&
        p[2] <= hi[2]) {
      node_set_anchored(w, i, true);
      ++count;
    }
  }
  return count;
}

}  // namespace sb
