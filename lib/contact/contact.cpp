#include "contact/contact.hpp"

#include <ccd/ccd.h>

#include <atomic>
#include <cmath>
#include <cstdint>

#include "contact/pose.hpp"
#include "physics/springs.hpp"

namespace sb {

namespace {

// libccd support of the tool's swept hull: the larger of its supports at the two poses.
void swept_support(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const SweptTool& t = *static_cast<const SweptTool*>(obj);
  double best = -INFINITY;
  for (int k = 0; k < 2; ++k) {
    const double* R = k ? t.Rb : t.Ra;
    const double* c = k ? t.cb : t.ca;
    const double d[3] = {ccdVec3X(dir), ccdVec3Y(dir), ccdVec3Z(dir)};
    const double origin[3] = {0, 0, 0};
    double local_dir[3], local[3], world[3];
    pose_inverse_apply(R, origin, d, local_dir);
    shape_support(*t.shape, local_dir, local);
    pose_apply(R, c, local, world);
    const double s = world[0] * d[0] + world[1] * d[1] + world[2] * d[2];
    if (s > best) {
      best = s;
      ccdVec3Set(out, world[0], world[1], world[2]);
    }
  }
}
void swept_center(const void* obj, ccd_vec3_t* out) {
  const SweptTool& t = *static_cast<const SweptTool*>(obj);
  ccdVec3Set(out, 0.5 * (t.ca[0] + t.cb[0]), 0.5 * (t.ca[1] + t.cb[1]), 0.5 * (t.ca[2] + t.cb[2]));
}

struct TetShape {
  const double* x;
  const int32_t* nodes;
};
void tet_support(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const TetShape& t = *static_cast<const TetShape*>(obj);
  double best = -INFINITY;
  for (int c = 0; c < 4; ++c) {
    const double* p = t.x + 3 * t.nodes[c];
    const double s = p[0] * ccdVec3X(dir) + p[1] * ccdVec3Y(dir) + p[2] * ccdVec3Z(dir);
    if (s > best) {
      best = s;
      ccdVec3Set(out, p[0], p[1], p[2]);
    }
  }
}
void tet_center(const void* obj, ccd_vec3_t* out) {
  const TetShape& t = *static_cast<const TetShape*>(obj);
  double c[3] = {0, 0, 0};
  for (int k = 0; k < 4; ++k)
    for (int d = 0; d < 3; ++d) c[d] += 0.25 * t.x[3 * t.nodes[k] + d];
  ccdVec3Set(out, c[0], c[1], c[2]);
}

// Removes the velocity component into the tool (relative to the tool's motion).
void stop_normal_velocity(double* v, const double n[3], const double vt[3]) {
  const double vn = (v[0] - vt[0]) * n[0] + (v[1] - vt[1]) * n[1] + (v[2] - vt[2]) * n[2];
  if (vn < 0)
    for (int d = 0; d < 3; ++d) v[d] -= vn * n[d];
}

}  // namespace

SweptTool swept_tool(const Shape& shape, const sb_pose& pa, const sb_pose& pb, double h) {
  SweptTool t;
  t.shape = &shape;
  quat_to_matrix(pa.orientation, t.Ra);
  quat_to_matrix(pb.orientation, t.Rb);
  for (int d = 0; d < 3; ++d) {
    t.ca[d] = pa.position[d];
    t.cb[d] = pb.position[d];
    t.vt[d] = (t.cb[d] - t.ca[d]) / h;
  }
  const double rb = shape_bounding_radius(shape);
  const double disp = std::sqrt((t.cb[0] - t.ca[0]) * (t.cb[0] - t.ca[0]) +
                                (t.cb[1] - t.ca[1]) * (t.cb[1] - t.ca[1]) +
                                (t.cb[2] - t.ca[2]) * (t.cb[2] - t.ca[2]));
  const double turn = rb * quat_angle(pa.orientation, pb.orientation);
  t.reach = rb + disp + turn;
  return t;
}

namespace {
// The relative path of node i can reach the bounding sphere only if its end is within reach of
// it: bound + tool motion + rotation sweep + node motion.
inline bool may_reach(const SweptTool& tool, const double* x0, const double* x1, int32_t i) {
  const double* c = tool.cb;
  const double* xi = x1 + 3 * i;
  const double* xo = x0 + 3 * i;
  const double dx = xi[0] - c[0], dy = xi[1] - c[1], dz = xi[2] - c[2];
  const double mx = xi[0] - xo[0], my = xi[1] - xo[1], mz = xi[2] - xo[2];
  const double reach = tool.reach + std::sqrt(mx * mx + my * my + mz * mz);
  return !(dx * dx + dy * dy + dz * dz > reach * reach);
}
}  // namespace

int32_t contact_broad_phase_range(const SweptTool& tool, int32_t n0, int32_t n1,
                                  const uint8_t* anchored, const double* x0, const double* x1,
                                  int32_t* out) {
  int32_t count = 0;
  for (int32_t i = n0; i < n1; ++i)
    if (!anchored[i] && may_reach(tool, x0, x1, i)) out[count++] = i;
  return count;
}

namespace {
std::atomic<bool> g_box_skipping{true};
}  // namespace

bool contact_box_skipping(bool on) {
  return g_box_skipping.exchange(on);
}

bool contact_box_out_of_reach(const SweptTool& tool, const NodeBox& box) {
  if (!g_box_skipping.load(std::memory_order_relaxed)) return false;
  if (box.lo[0] > box.hi[0]) return true;  // no free node
  // |x1 - c| >= the box's distance from c for each node in it; may_reach needs
  // |x1 - c| <= reach + |x1 - x0| <= reach + sqrt(motion2).
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double c = tool.cb[k];
    const double gap = c < box.lo[k] ? box.lo[k] - c : c > box.hi[k] ? c - box.hi[k] : 0.0;
    d2 += gap * gap;
  }
  const double reach = (tool.reach + std::sqrt(box.motion2)) * (1 + 1e-9) + 1e-300;
  return d2 > reach * reach;  // (false for NaN)
}

int32_t contact_broad_phase_list(const SweptTool& tool, const int32_t* list, int32_t n,
                                 const double* x0, const double* x1, int32_t* out) {
  int32_t count = 0;
  for (int32_t j = 0; j < n; ++j)
    if (may_reach(tool, x0, x1, list[j])) out[count++] = list[j];
  return count;
}

int32_t contact_project_nodes(const SweptTool& tool, double touch2, const int32_t* nodes,
                              int32_t count, const double* x0, double* x1, double* v1,
                              int32_t* held, double* normals, ContactSkin* skin) {
  const Shape& shape = *tool.shape;
  int32_t out = 0;
  for (int32_t j = 0; j < count; ++j) {
    const int32_t i = nodes[j];
    double* xi = x1 + 3 * i;
    const double* xo = x0 + 3 * i;
    double r0[3], r1[3], local[3], normal[3], t;
    pose_inverse_apply(tool.Ra, tool.ca, xo, r0);
    pose_inverse_apply(tool.Rb, tool.cb, xi, r1);
    // A node that started on (or within touch of) the tool's surface slides: it goes to the
    // nearest surface point, frictionless. One that started clearly outside and whose path
    // entered the tool (or passed right through it) is put back where it entered, so a fast
    // tool pushes it ahead instead of passing it.
    double on_surface[3], unused[3];
    shape_project(shape, r0, on_surface, unused);
    const double g0 = r0[0] - on_surface[0], g1 = r0[1] - on_surface[1], g2 = r0[2] - on_surface[2];
    const bool touching = shape_contains(shape, r0) || g0 * g0 + g1 * g1 + g2 * g2 <= touch2;
    if (!touching && shape_segment_entry(shape, r0, r1, &t, local, normal)) {
      // entered during the substep: held at the entry point
    } else if (shape_contains(shape, r1)) {
      shape_project(shape, r1, local, normal);
    } else {
      if (skin && skin->width > 0) {  // outside: in the reaction's skin?
        shape_project(shape, r1, local, normal);
        const double d[3] = {r1[0] - local[0], r1[1] - local[1], r1[2] - local[2]};
        const double dist = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if (dist < skin->width) {
          const int32_t k = skin->count++;
          skin->nodes[k] = i;
          skin->weights[k] = 1 - dist / skin->width;
          rotate(tool.Rb, normal, skin->normals + 3 * k);
        }
      }
      continue;
    }
    double nw[3];
    pose_apply(tool.Rb, tool.cb, local, xi);
    rotate(tool.Rb, normal, nw);
    stop_normal_velocity(v1 + 3 * i, nw, tool.vt);
    held[out] = i;
    for (int d = 0; d < 3; ++d) normals[3 * out + d] = nw[d];
    ++out;
  }
  return out;
}

int32_t contact_push_tets(const SweptTool& tool, double reach, const Topology& topo,
                          const uint8_t* anchored, double* x1, double* v1, int32_t* tet_mark,
                          int32_t mark, int32_t* held, double* normals, int32_t count,
                          int32_t capacity, const int32_t* node_list, int32_t node_list_count) {
  // Tets that overlap the swept hull are pushed out along libccd's penetration direction.
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = swept_support;
  ccd.center1 = swept_center;
  ccd.support2 = tet_support;
  ccd.center2 = tet_center;
  ccd.max_iterations = 100;
  ccd.mpr_tolerance = 1e-12;
  const double* cb = tool.cb;
  const int32_t first = count;  // pushed nodes are listed once among those added here
  const int32_t nodes = node_list ? node_list_count : topo.node_count;
  for (int32_t j = 0; j < nodes; ++j) {
    const int32_t i = node_list ? node_list[j] : j;
    const double* xi = x1 + 3 * i;
    const double dx = xi[0] - cb[0], dy = xi[1] - cb[1], dz = xi[2] - cb[2];
    if (dx * dx + dy * dy + dz * dz > reach * reach) continue;
    for (int32_t c = topo.node_first_corner[size_t(i)]; c >= 0; c = topo.corner_next[size_t(c)]) {
      const int32_t tet = c >> 2;
      if (tet_mark[tet] == mark) continue;
      tet_mark[tet] = mark;
      TetShape ts{x1, &topo.tet_nodes[size_t(4 * tet)]};
      ccd_real_t depth;
      ccd_vec3_t dir, where;
      if (ccdMPRPenetration(&tool, &ts, &ccd, &depth, &dir, &where) != 0 || !(depth > 0)) continue;
      const double nd[3] = {ccdVec3X(&dir), ccdVec3Y(&dir), ccdVec3Z(&dir)};
      for (int k = 0; k < 4; ++k) {
        const int32_t node = ts.nodes[k];
        if (anchored[node]) continue;
        for (int d = 0; d < 3; ++d) x1[3 * node + d] += depth * nd[d];
        stop_normal_velocity(v1 + 3 * node, nd, tool.vt);
        bool listed = false;
        for (int32_t h = first; h < count && !listed; ++h) listed = held[h] == node;
        if (!listed && count < capacity) {
          held[count] = node;
          for (int d = 0; d < 3; ++d) normals[3 * count + d] = nd[d];
          ++count;
        }
      }
    }
  }
  return count;
}

double contact_normal_load(const Topology& topo, const double* x, double m, const double g[3],
                           int32_t i, const double n[3]) {
  double fs[3];
  node_spring_force(topo, x, i, fs);
  for (int d = 0; d < 3; ++d) fs[d] += m * g[d];
  return fs[0] * n[0] + fs[1] * n[1] + fs[2] * n[2];
}

namespace {
// Adds F, acting at p, to force and its moment about centre to torque.
void add_wrench(const double F[3], const double* p, const double centre[3], double force[3],
                double torque[3]) {
  const double r[3] = {p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]};
  for (int d = 0; d < 3; ++d) force[d] += F[d];
  torque[0] += r[1] * F[2] - r[2] * F[1];
  torque[1] += r[2] * F[0] - r[0] * F[2];
  torque[2] += r[0] * F[1] - r[1] * F[0];
}
}  // namespace

void contact_reaction(const Topology& topo, const double* mass, const double gravity[3],
                      const double* x1, const double* v1, const int32_t* held,
                      const double* normals, int32_t count, const double centre[3], double force[3],
                      double torque[3], ContactCheck& check, const ContactSkin* skin) {
  for (int32_t j = 0; j < count; ++j) {
    const double* xv = x1 + 3 * held[j];
    const double* vv = v1 + 3 * held[j];
    check.kinetic += 0.5 * mass[held[j]] * (vv[0] * vv[0] + vv[1] * vv[1] + vv[2] * vv[2]);
    check.finite = check.finite && std::isfinite(xv[0] + xv[1] + xv[2]);
  }
  if (skin && skin->width > 0) {
    if (count == 0) return;  // a tool that holds no node touches nothing: no force
    double sum[3] = {0, 0, 0}, moment[3] = {0, 0, 0}, pressing[3] = {0, 0, 0};
    for (int32_t j = 0; j < count + skin->count; ++j) {
      const bool is_held = j < count;
      const int32_t i = is_held ? held[j] : skin->nodes[j - count];
      const double* nw = is_held ? normals + 3 * j : skin->normals + 3 * (j - count);
      const double weight = is_held ? 1.0 : skin->weights[j - count];
      const double fn = weight * contact_normal_load(topo, x1, mass[i], gravity, i, nw);
      const double F[3] = {fn * nw[0], fn * nw[1], fn * nw[2]};
      add_wrench(F, x1 + 3 * i, centre, sum, moment);
      if (fn < 0)
        for (int d = 0; d < 3; ++d) pressing[d] += F[d];
    }
    if (sum[0] * pressing[0] + sum[1] * pressing[1] + sum[2] * pressing[2] > 0)
      for (int d = 0; d < 3; ++d) force[d] += sum[d], torque[d] += moment[d];
    return;
  }
  // Frictionless and quasi-static: only the part of the node's load along the normal, and only
  // when it presses into the tool.
  for (int32_t j = 0; j < count; ++j) {
    const int32_t i = held[j];
    const double* nw = normals + 3 * j;
    const double fn = contact_normal_load(topo, x1, mass[i], gravity, i, nw);
    if (fn >= 0) continue;
    const double F[3] = {fn * nw[0], fn * nw[1], fn * nw[2]};
    add_wrench(F, x1 + 3 * i, centre, force, torque);
  }
}

}  // namespace sb
