// The contact's stiffness for haptic rendering between steps: which nodes a tool holds, read
// from where they are now, and the springs' stiffness seen through the contact normals.
#include <cmath>

#include "contact/contact.hpp"
#include "contact/pose.hpp"
#include "contact/shapes.hpp"
#include "physics/springs.hpp"
#include "query/query.hpp"

namespace sb {

namespace {

// The tool at its current pose, and the test contact's reaction sum applies to a node.
struct HeldTest {
  const sb_world* w;
  const Tool* tool;
  double R[9];
  double reach2, touch2;

  // True when node i touches the tool (within touch of its surface, or inside) and its load
  // presses into it, as core/contact_stage.cpp and contact_reaction count it; n: the outward
  // normal of the tool there (world frame).
  bool held(int32_t i, double n[3]) const {
    if (w->fixed[size_t(i)]) return false;  // not integrated: contact never holds it
    const double* p = w->pos() + 3 * size_t(i);
    const double* c = tool->pose.position;
    const double d[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
    if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > reach2) return false;
    double local[3], q[3], nl[3];
    pose_inverse_apply(R, c, p, local);
    shape_project(tool->shape, local, q, nl);
    const double e[3] = {local[0] - q[0], local[1] - q[1], local[2] - q[2]};
    if (!shape_contains(tool->shape, local) && e[0] * e[0] + e[1] * e[1] + e[2] * e[2] > touch2)
      return false;
    rotate(R, nl, n);
    return contact_normal_load(w->topo, w->pos(), w->mass[size_t(i)], w->def.gravity, i, n) < 0;
  }
};

}  // namespace

void tool_contact_stiffness(const sb_world* w, const Tool& tool, double K[9]) {
  for (int k = 0; k < 9; ++k) K[k] = 0;
  HeldTest t{w, &tool, {}, 0, 0};
  quat_to_matrix(tool.pose.orientation, t.R);
  // The contact stage's touch distance (a twentieth of a cell).
  const double touch = 0.05 * w->median_edge;
  const double reach = shape_bounding_radius(tool.shape) + touch;
  t.reach2 = reach * reach;
  t.touch2 = touch * touch;
  const Topology& topo = w->topo;
  const double* x = w->pos();
  for (int32_t a = 0; a < topo.node_count; ++a) {
    double na[3];
    if (!t.held(a, na)) continue;
    for (int32_t e = topo.node_first_end[size_t(a)]; e >= 0; e = topo.end_next[size_t(e)]) {
      const int32_t b = topo.spring_nodes[size_t(e ^ 1)];
      double nb[3] = {0, 0, 0};
      const bool b_held = t.held(b, nb);
      if (b_held && b < a) continue;  // a spring between two held nodes counts once
      const double d[3] = {x[3 * b] - x[3 * a], x[3 * b + 1] - x[3 * a + 1],
                           x[3 * b + 2] - x[3 * a + 2]};
      const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      if (!(len > 0)) continue;
      const double u[3] = {d[0] / len, d[1] / len, d[2] / len};
      // g = (N_a - N_b) u: how the spring's length changes per unit motion of the tool.
      const double sa = na[0] * u[0] + na[1] * u[1] + na[2] * u[2];
      const double sb = nb[0] * u[0] + nb[1] * u[1] + nb[2] * u[2];
      const double g[3] = {sa * na[0] - sb * nb[0], sa * na[1] - sb * nb[1],
                           sa * na[2] - sb * nb[2]};
      const double k = topo.spring_k[size_t(e >> 1)];
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) K[3 * r + c] += k * g[r] * g[c];
    }
  }
  for (int r = 0; r < 3; ++r)  // exactly symmetric whatever the order of the sums
    for (int c = r + 1; c < 3; ++c)
      K[3 * r + c] = K[3 * c + r] = 0.5 * (K[3 * r + c] + K[3 * c + r]);
}

}  // namespace sb
