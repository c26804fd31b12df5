#include "physics/integrators.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace sb {

void node_coefficients(sb_integrator method, double m, double c, double h, double out[4]) {
  if (!(m > 0)) {  // a node with no mass (left in no tet by a cut's repartition) is held still
    out[0] = out[1] = out[2] = out[3] = 0;
    return;
  }
  if (method == SB_INTEGRATOR_SYMPLECTIC_EULER) {
    out[0] = 1.0 - h * c / m;
    out[1] = h / m;
    out[2] = h;
    out[3] = 0;
    return;
  }
  const double beta = c * h / m;
  double e, phi, psi;
  if (beta < 1e-3) {  // series: the closed forms cancel catastrophically as beta -> 0
    e = std::exp(-beta);
    phi = 1 - beta / 2 + beta * beta / 6 - beta * beta * beta / 24;
    psi = 0.5 - beta / 6 + beta * beta / 24 - beta * beta * beta / 120;
  } else {
    const double em1 = std::expm1(-beta);  // e^-beta - 1
    e = 1 + em1;
    phi = -em1 / beta;
    psi = (beta + em1) / (beta * beta);
  }
  out[0] = e;
  out[1] = h * phi;
  out[2] = h * phi / m;
  out[3] = h * h * psi / m;
}

namespace {
// One free node of an explicit method (the same arithmetic for the pass over every node and
// the one over a list, so that both give the same node the same bits).
inline void explicit_node(bool symplectic, int32_t i, const double* c, double m, const double g[3],
                          const double* x0, const double* v0, const double* f, double* x1,
                          double* v1, StepSums& sums) {
  double vv = 0;
  for (int d = 0; d < 3; ++d) {
    const double ft = f[3 * i + d] + m * g[d];
    const double v = v0[3 * i + d];
    double xn, vn;
    if (symplectic) {
      vn = c[0] * v + c[1] * ft;
      xn = x0[3 * i + d] + c[2] * vn;
    } else {
      vn = c[0] * v + c[2] * ft;
      xn = x0[3 * i + d] + c[1] * v + c[3] * ft;
    }
    x1[3 * i + d] = xn;
    v1[3 * i + d] = vn;
    vv += vn * vn;
    sums.checksum += xn + vn;
  }
  sums.kinetic += 0.5 * m * vv;
}
}  // namespace

StepSums integrate_explicit(sb_integrator method, int32_t nodes, const double* coef,
                            const double* mass, const uint8_t* anchored, const double g[3],
                            const double* x0, const double* v0, const double* f, double* x1,
                            double* v1, NodeBox* box) {
  StepSums sums;
  const bool symplectic = method == SB_INTEGRATOR_SYMPLECTIC_EULER;
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  double motion2 = 0, sum = 0;
  for (int32_t i = 0; i < nodes; ++i) {
    if (anchored[i]) {
      for (int d = 0; d < 3; ++d) {
        x1[3 * i + d] = x0[3 * i + d];
        v1[3 * i + d] = 0;
        sums.checksum += x0[3 * i + d];
      }
      continue;
    }
    explicit_node(symplectic, i, coef + kCoefPerNode * i, mass[i], g, x0, v0, f, x1, v1, sums);
    if (!box) continue;
    double m2 = 0;
    for (int d = 0; d < 3; ++d) {
      const double p = x1[3 * i + d], dp = p - x0[3 * i + d];
      lo[d] = std::min(lo[d], p);
      hi[d] = std::max(hi[d], p);
      m2 += dp * dp;
    }
    motion2 = std::max(motion2, m2);
    sum += m2;  // (carries a NaN, which min and max may drop)
  }
  if (box) {
    const bool finite = std::isfinite(sum);
    for (int d = 0; d < 3; ++d) {
      box->lo[d] = finite ? lo[d] : NAN;
      box->hi[d] = finite ? hi[d] : NAN;
    }
    box->motion2 = finite ? motion2 : NAN;
  }
  return sums;
}

StepSums integrate_explicit_list(sb_integrator method, const int32_t* list, int32_t count,
                                 const double* coef, const double* mass, const double g[3],
                                 const double* x0, const double* v0, const double* f, double* x1,
                                 double* v1) {
  StepSums sums;
  const bool symplectic = method == SB_INTEGRATOR_SYMPLECTIC_EULER;
  for (int32_t j = 0; j < count; ++j) {
    const int32_t i = list[j];
    explicit_node(symplectic, i, coef + kCoefPerNode * i, mass[i], g, x0, v0, f, x1, v1, sums);
  }
  return sums;
}

namespace {
using Vec = Eigen::Map<Eigen::VectorXd>;

// The nodes the solve runs over, in a compact numbering: all of them (slot null: node i is i),
// or a list (node list[i] is i, slot[node] its index or -1 for a node held still).
struct SolveNodes {
  int32_t count;
  const int32_t* list;
  const int32_t* slot;
  int32_t node(int32_t i) const { return list ? list[i] : i; }
  int32_t index(int32_t node) const { return slot ? slot[node] : node; }
};

// y = K p over the springs (jac holds each spring's symmetric 3x3 block xx xy xz yy yz zz), p and
// y in the solve's numbering; a held node's p is zero and its y is not kept.
void stiffness_product(const SpringView& springs, const SolveNodes& nodes, const double* jac,
                       const double* p, double* y) {
  for (int32_t i = 0; i < 3 * nodes.count; ++i) y[i] = 0;
  static const double kZero[3] = {0, 0, 0};
  for (int32_t s = 0; s < springs.count; ++s) {
    const int32_t a = nodes.index(springs.ends[2 * s]), b = nodes.index(springs.ends[2 * s + 1]);
    const double* J = jac + 6 * s;
    const double* pa = a >= 0 ? p + 3 * a : kZero;
    const double* pb = b >= 0 ? p + 3 * b : kZero;
    const double dx = pa[0] - pb[0], dy = pa[1] - pb[1], dz = pa[2] - pb[2];
    const double rx = J[0] * dx + J[1] * dy + J[2] * dz;
    const double ry = J[1] * dx + J[3] * dy + J[4] * dz;
    const double rz = J[2] * dx + J[4] * dy + J[5] * dz;
    if (a >= 0) y[3 * a] += rx, y[3 * a + 1] += ry, y[3 * a + 2] += rz;
    if (b >= 0) y[3 * b] -= rx, y[3 * b + 1] -= ry, y[3 * b + 2] -= rz;
  }
}

StepSums solve_implicit(const SpringView& springs, const SolveNodes& nodes, double h,
                        const double* mass, const double* damping, const uint8_t* anchored,
                        const double g[3], const double* x0, const double* v0, const double* f,
                        double* x1, double* v1, double* jac, double* const scratch[6],
                        int32_t max_iter, double tol, ImplicitSolve* out_solve) {
  const int32_t n = nodes.count, n3 = 3 * n;
  double *r = scratch[0], *p = scratch[1], *z = scratch[2], *q = scratch[3], *diag = scratch[4];
  // dv in the solve's numbering: in place in v1 when that is the nodes' own numbering
  double* dv = nodes.list ? scratch[5] : v1;

  // Spring blocks K_s = k [(1 - b) d d^T + b I], b = max(0, 1 - l0/l) (b < 0 clamped: PSD).
  for (int32_t s = 0; s < springs.count; ++s) {
    const int32_t a = springs.ends[2 * s], bn = springs.ends[2 * s + 1];
    double d[3] = {x0[3 * a] - x0[3 * bn], x0[3 * a + 1] - x0[3 * bn + 1],
                   x0[3 * a + 2] - x0[3 * bn + 2]};
    const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    double* J = jac + 6 * s;
    if (len <= 0) {
      for (int i = 0; i < 6; ++i) J[i] = 0;
      continue;
    }
    for (double& di : d) di /= len;
    double b = 1.0 - springs.rest[s] / len;
    b = b > 0 ? b : 0;
    const double k = springs.k ? springs.k[s] : springs.k_uniform;
    const double t = k * (1 - b);
    J[0] = t * d[0] * d[0] + k * b;
    J[1] = t * d[0] * d[1];
    J[2] = t * d[0] * d[2];
    J[3] = t * d[1] * d[1] + k * b;
    J[4] = t * d[1] * d[2];
    J[5] = t * d[2] * d[2] + k * b;
  }
  // Jacobi preconditioner: diagonal of M + h C + h^2 K.
  for (int32_t i = 0; i < n; ++i) {
    const int32_t node = nodes.node(i);
    // (a node with no mass, held still, has an all-zero row: 1 keeps the quotient finite)
    const double md = mass[node] + h * damping[node];
    diag[3 * i] = diag[3 * i + 1] = diag[3 * i + 2] = md > 0 ? md : 1.0;
  }
  for (int32_t s = 0; s < springs.count; ++s) {
    const double* J = jac + 6 * s;
    for (int e = 0; e < 2; ++e) {
      const int32_t a = nodes.index(springs.ends[2 * s + e]);
      if (a < 0) continue;
      diag[3 * a] += h * h * J[0];
      diag[3 * a + 1] += h * h * J[3];
      diag[3 * a + 2] += h * h * J[5];
    }
  }
  // Right-hand side b = h (f + M g - C v0) - h^2 K v0, zero on anchored nodes (K v0 over the
  // solve's nodes: a held node's velocity is zero).
  const double* v0s = v0;
  if (nodes.list) {
    for (int32_t i = 0; i < n; ++i)
      for (int d = 0; d < 3; ++d) z[3 * i + d] = v0[3 * nodes.node(i) + d];
    v0s = z;
  }
  stiffness_product(springs, nodes, jac, v0s, q);
  for (int32_t i = 0; i < n; ++i) {
    const int32_t node = nodes.node(i);
    for (int d = 0; d < 3; ++d) {
      const int32_t j = 3 * i + d, jn = 3 * node + d;
      r[j] = anchored[node]
                 ? 0.0
                 : h * (f[jn] + mass[node] * g[d] - damping[node] * v0[jn]) - h * h * q[j];
      dv[j] = 0;
    }
  }
  Vec R(r, n3), P(p, n3), Z(z, n3), Q(q, n3), D(diag, n3), DV(dv, n3);
  const double bnorm = R.norm();
  ImplicitSolve solve;
  if (bnorm > 0) {
    Z = R.cwiseQuotient(D);
    P = Z;
    double rz = R.dot(Z);
    solve.converged = false;
    for (int32_t it = 0; it < max_iter; ++it) {
      // q = A p = (M + h C) p + h^2 K p, filtered on anchored nodes.
      stiffness_product(springs, nodes, jac, p, q);
      for (int32_t i = 0; i < n; ++i) {
        const int32_t node = nodes.node(i);
        const double md = mass[node] + h * damping[node];
        for (int d = 0; d < 3; ++d) {
          const int32_t j = 3 * i + d;
          q[j] = anchored[node] ? 0.0 : md * p[j] + h * h * q[j];
        }
      }
      const double pq = P.dot(Q);
      if (!(pq > 0)) break;  // A is SPD on free nodes; a non-positive curvature means breakdown
      const double alpha = rz / pq;
      DV += alpha * P;
      R -= alpha * Q;
      solve.iterations = it + 1;
      if (R.norm() <= tol * bnorm) {
        solve.converged = true;
        break;
      }
      Z = R.cwiseQuotient(D);
      const double rz_new = R.dot(Z);
      P = Z + (rz_new / rz) * P;
      rz = rz_new;
    }
  }
  if (out_solve) *out_solve = solve;

  StepSums sums;
  for (int32_t i = 0; i < n; ++i) {
    const int32_t node = nodes.node(i);
    double vv = 0;
    for (int d = 0; d < 3; ++d) {
      const int32_t jn = 3 * node + d;
      const double vn = anchored[node] ? 0.0 : v0[jn] + dv[3 * i + d];
      v1[jn] = vn;
      x1[jn] = x0[jn] + h * vn;
      vv += vn * vn;
      sums.checksum += x1[jn] + vn;
    }
    sums.kinetic += 0.5 * mass[node] * vv;
  }
  return sums;
}

}  // namespace

StepSums integrate_implicit(const Topology& topo, double h, const double* mass,
                            const double* damping, const uint8_t* anchored, const double g[3],
                            const double* x0, const double* v0, const double* f, double* x1,
                            double* v1, double* jac, double* const scratch[5], int32_t max_iter,
                            double tol, ImplicitSolve* out_solve) {
  double* const six[6] = {scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], nullptr};
  return solve_implicit(all_springs(topo), SolveNodes{topo.node_count, nullptr, nullptr}, h, mass,
                        damping, anchored, g, x0, v0, f, x1, v1, jac, six, max_iter, tol,
                        out_solve);
}

StepSums integrate_implicit_list(const SpringView& springs, const int32_t* list, int32_t count,
                                 const int32_t* slot, double h, const double* mass,
                                 const double* damping, const uint8_t* held, const double g[3],
                                 const double* x0, const double* v0, const double* f, double* x1,
                                 double* v1, double* jac, double* const scratch[6],
                                 int32_t max_iter, double tol, ImplicitSolve* out_solve) {
  return solve_implicit(springs, SolveNodes{count, list, slot}, h, mass, damping, held, g, x0, v0,
                        f, x1, v1, jac, scratch, max_iter, tol, out_solve);
}

}  // namespace sb
