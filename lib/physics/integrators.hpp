// Time integrators over the node arrays. Each reads the state (x0, v0) and the forces f of the
// force pass and writes the next state (x1, v1) into separate buffers, so a step that diverges
// is rolled back by not swapping the buffers. Anchored nodes are copied unchanged with v = 0.
#pragma once
#include <cstdint>

#include "mesh/topology.hpp"
#include "physics/springs.hpp"
#include "softbreak/softbreak.h"

namespace sb {

constexpr int kCoefPerNode = 4;

// Per-node coefficients for a substep h, from the node's mass m and damping c (eq. 2).
// Exponential (eq. 3-4 rewritten with beta = c h / m so that c -> 0 is exact):
//   v1 = e^-beta v0 + (h/m) phi f,  x1 = x0 + h phi v0 + (h^2/m) psi f,
//   phi = (1 - e^-beta)/beta, psi = (beta - 1 + e^-beta)/beta^2  -> coef {e^-beta, h phi, h phi/m,
//   h^2 psi/m}
// Symplectic Euler: v1 = (1 - h c/m) v0 + (h/m) f, x1 = x0 + h v1 -> coef {1 - h c/m, h/m, h, 0}
void node_coefficients(sb_integrator method, double m, double c, double h, double out[4]);

struct StepSums {
  double kinetic = 0;   // sum of m v1^2 / 2
  double checksum = 0;  // sum of every x1 and v1 component: not finite iff some value is not
};

// Where the free nodes of a range ended a substep: the box around their x1 and the largest
// squared distance one moved (x1 - x0), so that contact can pass over a range no tool can reach
// (contact/contact.hpp, contact_box_out_of_reach). Empty (no free node): lo > hi. A value that
// is not finite leaves the box NaN (it is then never passed over).
struct NodeBox {
  double lo[3], hi[3];
  double motion2;
};

// Explicit methods (exponential, symplectic Euler) with gravity g added as m g; with box, the
// box of the range's free nodes too.
StepSums integrate_explicit(sb_integrator method, int32_t nodes, const double* coef,
                            const double* mass, const uint8_t* anchored, const double g[3],
                            const double* x0, const double* v0, const double* f, double* x1,
                            double* v1, NodeBox* box = nullptr);
// The same over the count free nodes listed (the awake set); nodes not listed are not read or
// written, so both buffers must already hold them (held still).
StepSums integrate_explicit_list(sb_integrator method, const int32_t* list, int32_t count,
                                 const double* coef, const double* mass, const double g[3],
                                 const double* x0, const double* v0, const double* f, double* x1,
                                 double* v1);

// Linearised backward Euler (Baraff & Witkin 1998):
//   (M + h C + h^2 K) dv = h (f + M g - C v0 - h K v0),  v1 = v0 + dv,  x1 = x0 + h v1,
// with K the stiffness matrix of the springs (each its own k), its transverse part clamped at zero
// for compressed springs so that it stays positive semi-definite. Solved matrix-free by
// Jacobi-preconditioned conjugate gradients over preallocated vectors (no allocation, and the
// matrix follows topology changes for free). scratch: 5 arrays of 3 x nodes; jac: 6 x springs.
struct ImplicitSolve {
  int32_t iterations = 0;
  bool converged = true;
};
StepSums integrate_implicit(const Topology& topo, double h, const double* mass,
                            const double* damping, const uint8_t* anchored, const double g[3],
                            const double* x0, const double* v0, const double* f, double* x1,
                            double* v1, double* jac, double* const scratch[5], int32_t max_iter,
                            double tol, ImplicitSolve* out_solve);

// The same over the count nodes of list alone (slot[node]: a node's index in list, -1 for one
// held still: anchored or asleep, its velocity zero and its position kept) and the springs of
// springs (those with an end in list, and any to held nodes), for the step over the awake set.
// held must be 0 for the listed nodes. scratch: 6 arrays of 3 x count.
StepSums integrate_implicit_list(const SpringView& springs, const int32_t* list, int32_t count,
                                 const int32_t* slot, double h, const double* mass,
                                 const double* damping, const uint8_t* held, const double g[3],
                                 const double* x0, const double* v0, const double* f, double* x1,
                                 double* v1, double* jac, double* const scratch[6],
                                 int32_t max_iter, double tol, ImplicitSolve* out_solve);

}  // namespace sb
