#include "query/query.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "physics/springs.hpp"

namespace sb {

int32_t world_surface(const sb_world* w, int32_t* triangles, uint8_t* crack, int32_t* tets,
                      int32_t capacity) {
  // A face is on the boundary when no other tet has all three of its nodes; the other tets
  // that could are on the corner list of any one of them, so each test walks one short list.
  const Topology& topo = w->topo;
  const int32_t* tn = topo.tet_nodes.data();
  int32_t count = 0;
  for (int32_t t = 0; t < topo.tet_count; ++t) {
    for (int f = 0; f < 4; ++f) {
      const int32_t a = tn[4 * t + kFaceCorners[f][0]], b = tn[4 * t + kFaceCorners[f][1]],
                    c = tn[4 * t + kFaceCorners[f][2]];
      bool shared = false;
      for (int32_t k = topo.node_first_corner[size_t(a)]; k >= 0 && !shared;
           k = topo.corner_next[size_t(k)]) {
        const int32_t other = k >> 2;
        if (other == t) continue;
        const int32_t* o = tn + 4 * other;
        const bool has_b = o[0] == b || o[1] == b || o[2] == b || o[3] == b;
        const bool has_c = o[0] == c || o[1] == c || o[2] == c || o[3] == c;
        shared = has_b && has_c;
      }
      if (shared) continue;
      if (count < capacity) {
        const size_t i = size_t(count);
        if (triangles) triangles[3 * i] = a, triangles[3 * i + 1] = b, triangles[3 * i + 2] = c;
        if (crack) crack[i] = (topo.tet_outer_faces[size_t(t)] >> f) & 1 ? 0 : 1;
        if (tets) tets[i] = t;
      }
      ++count;
    }
  }
  return count;
}

int32_t world_tet_fragments(const sb_world* w, int32_t* out) {
  return tet_fragments(w->topo, out);
}

int32_t world_fragment_count(const sb_world* w) {
  int32_t* parent = w->query_scratch.data();
  join_tets(w->topo, parent);
  int32_t count = 0;
  for (int32_t t = 0; t < w->topo.tet_count; ++t) count += parent[t] == t;
  return count;
}

uint64_t world_state_hash(const sb_world* w) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a 64
  auto mix = [&](const void* data, size_t bytes) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  auto mix_array = [&](const auto& v, size_t count) {  // the live part of a reserved array
    if (count > 0) mix(v.data(), sizeof v[0] * count);
  };
  const Topology& t = w->topo;
  const size_t n = size_t(t.node_count), c = size_t(4) * size_t(t.tet_count),
               s = size_t(t.spring_count);
  mix(&t.node_count, sizeof t.node_count);
  mix(&t.tet_count, sizeof t.tet_count);
  mix(&t.spring_count, sizeof t.spring_count);
  // Node state.
  if (n > 0) {
    mix(w->pos(), sizeof(double) * 3 * n);
    mix(w->vel(), sizeof(double) * 3 * n);
  }
  mix_array(w->mass, n);
  mix_array(w->rest, 3 * n);
  mix_array(w->anchored, n);
  mix_array(w->asleep, n);
  mix_array(w->quiet, n);
  if (w->def.sleep_speed > 0) {  // (not mixed with sleeping off, where they never change)
    const int64_t mode[3] = {int64_t(w->sleep_suspended), w->sleep_mode_steps, w->sleep_hold};
    mix(mode, sizeof mode);
  }
  // Topology, incidence lists included: their order decides how later splits go.
  mix_array(t.tet_nodes, c);
  mix_array(t.corner_mass, c);
  mix_array(t.corner_next, c);
  mix_array(t.node_first_corner, n);
  mix_array(t.spring_nodes, 2 * s);
  mix_array(t.spring_rest, s);
  mix_array(t.spring_tets, s);
  // (the paper's mode: one k, in the def, until a split shares it between a spring's copies)
  if (t.material_springs || t.k_shared) mix_array(t.spring_k, s);
  mix_array(t.end_next, 2 * s);
  mix_array(t.end_prev, 2 * s);
  mix_array(t.node_first_end, n);
  // Tools, and time.
  for (const Tool& tool : w->tools) {
    const uint8_t alive = tool.alive;
    mix(&alive, 1);
    mix(&tool.pose, sizeof tool.pose);
    mix(&tool.pose_prev, sizeof tool.pose_prev);
    mix(tool.force, sizeof tool.force);
    mix(tool.torque, sizeof tool.torque);
    mix(&tool.contacts, sizeof tool.contacts);
  }
  mix(&w->steps, sizeof w->steps);
  mix(&w->time, sizeof w->time);
  mix(&w->splits_total, sizeof w->splits_total);
  return h;
}

void world_counts(const sb_world* world, sb_counts* out) {
  out->nodes = world->topo.node_count;
  out->springs = world->topo.spring_count;
  out->tets = world->topo.tet_count;
  out->anchored = 0;
  for (int32_t i = 0; i < world->topo.node_count; ++i) out->anchored += world->anchored[size_t(i)];
  out->capacity_nodes = world->topo.node_capacity;
}

void world_stats(const sb_world* world, sb_stats* out) {
  std::memset(out, 0, sizeof *out);
  out->steps = world->steps;
  out->time = world->time;
  out->last_step_seconds = world->last_step_seconds;
  out->splits_total = world->splits_total;
  out->cg_iterations = world->cg_iterations;
  const double* x = world->pos();
  const double* v = world->vel();
  double sum = 0, comp = 0;  // Neumaier summation: the total mass is exact to the last bit or so
  for (int32_t i = 0; i < world->topo.node_count; ++i) {
    const double m = world->mass[size_t(i)];
    const double t = sum + m;
    comp += std::fabs(sum) >= std::fabs(m) ? (sum - t) + m : (m - t) + sum;
    sum = t;
    const double* vi = v + 3 * i;
    out->kinetic_energy += 0.5 * m * (vi[0] * vi[0] + vi[1] * vi[1] + vi[2] * vi[2]);
    if (world->anchored[size_t(i)]) continue;
    const double* xi = x + 3 * i;
    for (int d = 0; d < 3; ++d) out->momentum[d] += m * vi[d];
    out->angular_momentum[0] += m * (xi[1] * vi[2] - xi[2] * vi[1]);
    out->angular_momentum[1] += m * (xi[2] * vi[0] - xi[0] * vi[2]);
    out->angular_momentum[2] += m * (xi[0] * vi[1] - xi[1] * vi[0]);
  }
  out->total_mass = sum + comp;
  out->sleeping_nodes = world->sleeping;
  // The last completed step's count: a refused step's force pass is not reported.
  out->active_springs = world->force_pass_springs >= 0 ? world->force_pass_springs
                        : world->active_count >= 0     ? world->active_count
                                                       : world->topo.spring_count;
  out->elastic_energy = elastic_energy(world->topo, x);
}

}  // namespace sb
