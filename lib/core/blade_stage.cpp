#include "core/blade_stage.hpp"

#include <algorithm>
#include <cmath>

#include "contact/pose.hpp"
#include "fracture/cut.hpp"

namespace sb {

int32_t blade_cut_stage(sb_world* w, int32_t* list) {
  Topology& topo = w->topo;
  int32_t total = 0;
  for (Tool& tool : w->tools) {
    if (!tool.alive || !tool.blade) continue;
    double R[9];
    quat_to_matrix(tool.pose.orientation, R);
    const double* c = tool.pose.position;
    // The blade's frame: edge u (local x), plane normal n (local y), depth v (local z).
    const double u[3] = {R[0], R[3], R[6]}, n[3] = {R[1], R[4], R[7]}, v[3] = {R[2], R[5], R[8]};
    auto dot = [](const double* a, const double* b) {
      return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    };
    // The swept rectangle in the new pose's plane: both poses' rectangles and what lies between
    // (the last centre's in-plane offset stretches the bounds).
    const double* c0 = tool.pose_prev.position;
    const double back[3] = {c0[0] - c[0], c0[1] - c[1], c0[2] - c[2]};
    const double bu = dot(back, u), bv = dot(back, v);
    const double hu = tool.shape.half[0], hv = tool.shape.half[2];
    const double lo_u = std::min(-hu, bu - hu), hi_u = std::max(hu, bu + hu);
    const double lo_v = std::min(-hv, bv - hv), hi_v = std::max(hv, bv + hv);
    // Nodes of tets the plane can cross there: within the longest a tet edge gets before its
    // spring breaks of the rectangle.
    const double reach = 2 * w->median_edge * std::max(1.0, w->def.stretch_limit);
    ContactMarks& marks = w->contact;
    if (marks.mark == INT32_MAX) {
      std::fill(marks.tet_mark.begin(), marks.tet_mark.end(), 0);
      marks.mark = 0;
    }
    const int32_t mark = ++marks.mark;
    const double* x = w->pos();
    int32_t count = 0;
    for (int32_t i = 0; i < topo.node_count; ++i) {
      const double r[3] = {x[3 * i] - c[0], x[3 * i + 1] - c[1], x[3 * i + 2] - c[2]};
      const double a = dot(r, u), b = dot(r, v), d = dot(r, n);
      if (std::fabs(d) > reach || a < lo_u - reach || a > hi_u + reach || b < lo_v - reach ||
          b > hi_v + reach)
        continue;
      for (int32_t k = topo.node_first_corner[size_t(i)]; k >= 0; k = topo.corner_next[size_t(k)]) {
        const int32_t t = k >> 2;
        if (marks.tet_mark[size_t(t)] == mark) continue;
        marks.tet_mark[size_t(t)] = mark;
        if (topo.tet_fraction[size_t(t)] < 1) continue;  // (a cut tet is not cut again)
        const int32_t* tn = &topo.tet_nodes[size_t(4 * t)];
        double phi[4], pa[4], pb[4];
        bool pos = false, neg = false;
        for (int q = 0; q < 4; ++q) {
          const double rq[3] = {x[3 * tn[q]] - c[0], x[3 * tn[q] + 1] - c[1],
                                x[3 * tn[q] + 2] - c[2]};
          phi[q] = dot(rq, n);
          pa[q] = dot(rq, u);
          pb[q] = dot(rq, v);
          (phi[q] >= 0 ? pos : neg) = true;
        }
        if (!(pos && neg)) continue;
        bool reached = false;
        for (const auto& e : kEdgeCorners) {
          const int p = e[0], q = e[1];
          if ((phi[p] >= 0) == (phi[q] >= 0)) continue;
          const double s = phi[p] / (phi[p] - phi[q]);
          const double ea = pa[p] + s * (pa[q] - pa[p]), eb = pb[p] + s * (pb[q] - pb[p]);
          reached = reached || (ea >= lo_u && ea <= hi_u && eb >= lo_v && eb <= hi_v);
        }
        if (reached) list[count++] = t;
      }
    }
    if (count == 0) continue;
    const int32_t cut = cut_by_plane(w, c, n, list, count);
    if (cut == kCutNoRoomTets || cut == kCutNoRoomNodes) {
      w->warn(SB_WARN_CAPACITY);
      continue;
    }
    if (cut > 0) total += cut;
  }
  return total;
}

}  // namespace sb
