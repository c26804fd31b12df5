#include "query/query.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "physics/springs.hpp"

namespace sb {

bool tet_face_on_surface(const Topology& topo, int32_t t, int f) {
  // A face is on the boundary when no other tet has all three of its nodes; the other tets
  // that could are on the corner list of any one of them, so each test walks one short list.
  const int32_t* tn = topo.tet_nodes.data();
  const int32_t a = tn[4 * t + kFaceCorners[f][0]], b = tn[4 * t + kFaceCorners[f][1]],
                c = tn[4 * t + kFaceCorners[f][2]];
  for (int32_t k = topo.node_first_corner[size_t(a)]; k >= 0; k = topo.corner_next[size_t(k)]) {
    const int32_t other = k >> 2;
    if (other == t) continue;
    const int32_t* o = tn + 4 * other;
    const bool has_b = o[0] == b || o[1] == b || o[2] == b || o[3] == b;
    const bool has_c = o[0] == c || o[1] == c || o[2] == c || o[3] == c;
    if (has_b && has_c) return false;
  }
  return true;
}

int32_t world_surface(const sb_world* w, int32_t* triangles, uint8_t* crack, int32_t* tets,
                      int32_t capacity) {
  const Topology& topo = w->topo;
  const int32_t* tn = topo.tet_nodes.data();
  int32_t count = 0;
  for (int32_t t = 0; t < topo.tet_count; ++t) {
    for (int f = 0; f < 4; ++f) {
      if (!tet_face_on_surface(topo, t, f)) continue;
      if (count < capacity) {
        const size_t i = size_t(count);
        if (triangles)
          for (int k = 0; k < 3; ++k) triangles[3 * i + size_t(k)] = tn[4 * t + kFaceCorners[f][k]];
        if (crack) crack[i] = (topo.tet_outer_faces[size_t(t)] >> f) & 1 ? 0 : 1;
        if (tets) tets[i] = t;
      }
      ++count;
    }
  }
  return count;
}

namespace {

// A polygon of up to 5 points with the level set's value at each (Sutherland & Hodgman's
// clipping of a triangle by phi >= 0 gives at most 4).
struct Polygon {
  double p[5][3];
  double phi[5];
  int n = 0;
  void add(const double* q, double value) {
    for (int d = 0; d < 3; ++d) p[n][d] = q[d];
    phi[n++] = value;
  }
};

void clip_positive(const Polygon& in, Polygon& out) {
  out.n = 0;
  for (int i = 0; i < in.n; ++i) {
    const int j = (i + 1) % in.n;
    const double a = in.phi[i], b = in.phi[j];
    if (a >= 0) out.add(in.p[i], a);
    if ((a >= 0) != (b >= 0)) {
      const double t = a / (a - b);
      double q[3];
      for (int d = 0; d < 3; ++d) q[d] = in.p[i][d] + t * (in.p[j][d] - in.p[i][d]);
      out.add(q, 0);
    }
  }
}

}  // namespace

int32_t world_cut_surface(const sb_world* w, double* positions, uint8_t* crack, int32_t* tets,
                          int32_t capacity) {
  const Topology& topo = w->topo;
  if (topo.cut_copies == 0) return 0;
  const double* x = w->pos();
  int32_t count = 0;
  auto emit = [&](const double* a, const double* b, const double* c, uint8_t is_crack, int32_t t) {
    if (count < capacity) {
      const size_t i = size_t(count);
      if (positions)
        for (int d = 0; d < 3; ++d) {
          positions[9 * i + size_t(d)] = a[d];
          positions[9 * i + 3 + size_t(d)] = b[d];
          positions[9 * i + 6 + size_t(d)] = c[d];
        }
      if (crack) crack[i] = is_crack;
      if (tets) tets[i] = t;
    }
    ++count;
  };
  for (int32_t t = 0; t < topo.tet_count; ++t) {
    if (!(topo.tet_fraction[size_t(t)] < 1)) continue;
    const int32_t* tn = &topo.tet_nodes[size_t(4 * t)];
    const double* phi = &topo.tet_phi[size_t(4 * t)];
    // The cut face: where phi = 0 crosses the tet's edges (3 or 4 points, a convex polygon).
    Polygon cut;
    int pos[4], neg[4], np = 0, nn = 0;
    for (int c = 0; c < 4; ++c) (phi[c] >= 0 ? pos[np++] : neg[nn++]) = c;
    auto crossing = [&](int i, int j) {
      const double s = phi[i] / (phi[i] - phi[j]);
      double q[3];
      for (int d = 0; d < 3; ++d)
        q[d] = x[3 * tn[i] + d] + s * (x[3 * tn[j] + d] - x[3 * tn[i] + d]);
      cut.add(q, 0);
    };
    if (np == 1 || nn == 1) {
      const int lone = np == 1 ? pos[0] : neg[0];
      for (int j = 0; j < 4; ++j)
        if (j != lone) crossing(lone, j);
    } else if (np == 2) {  // in order around the quad: p0-n0, p0-n1, p1-n1, p1-n0
      crossing(pos[0], neg[0]);
      crossing(pos[0], neg[1]);
      crossing(pos[1], neg[1]);
      crossing(pos[1], neg[0]);
    }
    if (cut.n >= 3) {
      // Wound out of the material: its normal points from the positive corners to the others.
      double mp[3] = {0, 0, 0}, mn[3] = {0, 0, 0};
      for (int c = 0; c < 4; ++c)
        for (int d = 0; d < 3; ++d)
          (phi[c] >= 0 ? mp : mn)[d] += x[3 * tn[c] + d] / (phi[c] >= 0 ? np : nn);
      const double u[3] = {cut.p[1][0] - cut.p[0][0], cut.p[1][1] - cut.p[0][1],
                           cut.p[1][2] - cut.p[0][2]};
      const double v[3] = {cut.p[2][0] - cut.p[0][0], cut.p[2][1] - cut.p[0][1],
                           cut.p[2][2] - cut.p[0][2]};
      const double nrm[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                             u[0] * v[1] - u[1] * v[0]};
      const double out =
          nrm[0] * (mn[0] - mp[0]) + nrm[1] * (mn[1] - mp[1]) + nrm[2] * (mn[2] - mp[2]);
      for (int k = 1; k + 1 < cut.n; ++k) {
        if (out >= 0)
          emit(cut.p[0], cut.p[k], cut.p[k + 1], 1, t);
        else
          emit(cut.p[0], cut.p[k + 1], cut.p[k], 1, t);
      }
    }
    // Its boundary faces, clipped to the material.
    for (int f = 0; f < 4; ++f) {
      if (!tet_face_on_surface(topo, t, f)) continue;
      Polygon face, kept;
      for (int k = 0; k < 3; ++k) {
        const int c = kFaceCorners[f][k];
        face.add(x + 3 * tn[c], phi[c]);
      }
      clip_positive(face, kept);
      const uint8_t is_crack = (topo.tet_outer_faces[size_t(t)] >> f) & 1 ? 0 : 1;
      for (int k = 1; k + 1 < kept.n; ++k) emit(kept.p[0], kept.p[k], kept.p[k + 1], is_crack, t);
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
  if (t.cut_copies > 0) {  // (cuts: the copies' material)
    mix_array(t.tet_fraction, c / 4);
    mix_array(t.tet_phi, c);
  }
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
  out->capacity_tets = world->topo.tet_capacity;
  out->cut_tets = world->topo.cut_copies;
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
