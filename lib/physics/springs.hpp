// Spring forces of eq. 5 and the quantities derived from them, as kernels over the arrays.
#pragma once
#include <cstdint>
#include <vector>

#include "mesh/topology.hpp"

namespace sb {

// One over-stretched spring found by the force pass, by its end nodes (spring indices move
// when springs are removed, node pairs do not).
struct SplitCandidate {
  int32_t a, b;
  double stretch;  // l / l0
};

// Adds the forces of the springs to f (3 x nodes; the caller zeroes it):
//   f_i += -k_ij (x_i - x_j)/|x_i - x_j| (|x_i - x_j| - l0_ij)         (eq. 5)
// with each spring's own k_ij (Topology::spring_k: the paper's one k, or from the material).
// Returns the largest squared spring length (bounds face areas for the inversion guard). When
// out is not null, springs longer than stretch_limit x l0 (eq. 7, with l = l0) are appended to
// out (room for every spring) and *out_count is set. scratch holds 4 x scratch_capacity doubles
// (scratch_capacity >= springs.count), 32-byte aligned.
struct SpringView {
  int32_t count;
  const int32_t* ends;   // (2 x count)
  const double* rest;    // (count)
  const double* k;       // (count) stiffness; NULL: every spring has k_uniform
  double k_uniform = 0;  // the paper's one k, read once instead of once a spring
};
SpringView all_springs(const Topology& topo);

// The spring pass and the guard's volumes use AVX2 when the CPU has it, with bit-identical
// results to the scalar loops. Tests switch it (process-wide); returns whether AVX2 is there.
bool spring_simd(bool on);
bool spring_simd_enabled();
double spring_forces(SpringView springs, const double* x, double* f, double stretch_limit,
                     SplitCandidate* out, int32_t* out_count, double* scratch,
                     int32_t scratch_capacity);

// The same pass in two halves that split into independent chunks (core/step.cpp runs them on
// the world's pool), with results bit-identical to spring_forces whatever the chunks:
// spring_pass_range writes the force on the first end of the springs [s0, s1) into F (x, y, z, 0
// at 4 s; F 32-byte aligned, 4 x springs.count) and appends their over-stretched springs to out
// (room for s1 - s0; NULL: fracture off), returning their largest squared length;
// gather_spring_forces then sets f of the nodes [n0, n1) from their rows (Topology::rows, fresh:
// refresh_rows), each node's sum in the order the scatter of spring_forces would make it.
// The gather needs the springs of the whole topology (springs = all_springs).
double spring_pass_range(SpringView springs, int32_t s0, int32_t s1, const double* x,
                         double stretch_limit, double* F, SplitCandidate* out, int32_t* out_count);
void gather_spring_forces(const Topology& topo, int32_t n0, int32_t n1, const double* F, double* f);

// Plastic flow along each spring (Mueller & Gross, "Interactive virtual materials", Graphics
// Interface 2004: elastic strain past c_yield flows into the plastic strain at the rate
// c_creep, which is kept within c_max), in the 1D form of a spring: where the elastic strain
// |l - l0| / L0 exceeds yield_strain, l0 += fraction x (l - l0) (fraction = min(1, creep x dt)),
// then l0 is clamped to L0 (1 +- max_strain). L0 is the rest length the spring was made with.
// Returns how many rest lengths changed. Only rest lengths change: no node's mass, position or
// velocity, and the spring forces stay equal and opposite, so momentum is untouched.
struct PlasticParams {
  double yield_strain;
  double fraction;    // of the way from l0 to l in one step
  double max_strain;  // |l0 / L0 - 1| at most
};
int32_t plastic_flow(int32_t count, const int32_t* ids, const int32_t* ends, const double* rest0,
                     double* rest, const double* x, const PlasticParams& p);

// Net spring force on node n alone, walking its spring list (O(degree)).
void node_spring_force(const Topology& topo, const double* x, int32_t n, double out[3]);

// Sum of k (l - l0)^2 / 2 over the springs, each with its own k.
double elastic_energy(const Topology& topo, const double* x);

// Stiffness of node n for its damping (eq. 2) in the material mode: the mean k of its springs
// (walks its spring list: O(degree)); 0 for a node without springs.
double node_mean_k(const Topology& topo, int32_t n);

// Inversion guard of eq. 6, scaled to each tet: for each tet face with opposite node p at
// signed distance d (> 0 on p's own side) from the face's plane, if d <= d0 = rel_distance x h,
// where h is p's rest height over that face, p is pushed with f_a0 = force_per_height x h back
// to its own side. A tet at rest has d = h > d0 (rel_distance < 1), so nothing is pushed until
// a tet is squashed to a fraction of its own height, however small or thin it is (a global d0
// pushed slivers at rest). The pair of forces acts on the line from p to q, the point of the
// face closest to p, the opposite force on the face at q with q's barycentric weights (the
// paper applies the force to p only): both linear and angular momentum are kept. With p over
// the face, q is its projection and p's force is eq. 6's -n f_a0 exactly.
// max_len2 (largest squared edge) lets most tets be skipped after one determinant: a face's area
// is at most sqrt(3)/4 max_len2. scratch holds tets.count doubles.
struct TetView {
  int32_t count;
  const int32_t* nodes;  // (4 x count)
  const int32_t* ids;    // (count) tet index of each entry, for the rest heights; NULL: 0..count-1
};
TetView all_tets(const Topology& topo);
struct GuardParams {
  double rel_distance;        // d0 / h
  double force_per_height;    // f_a0 / h (a stiffness: guard_force x k; guard_force with tet_k)
  const double* tet_k;        // (tets) per-tet stiffness multiplying force_per_height, or NULL
  const double* rest_height;  // (4 x tets) Topology::tet_rest_height
  const double* max_height;   // (tets) Topology::tet_max_height
  double ramp = 0;            // 0: eq. 6's step at d0; r > 0: 0 at d0 rising to f_a0 at d0 (1 - r)
};
void inversion_guard(TetView tets, const GuardParams& g, const double* x, double max_len2,
                     double* f, double* scratch);
// The guard in chunks, with inversion_guard's results: the six volumes of tets [t0, t1) into
// vol6 (indexed by tet entry); the entries of [t0, t1) the body's longest edge cannot reject,
// appended to out (returns how many); eq. 6 on the listed entries, in their order.
void guard_volumes_range(TetView tets, int32_t t0, int32_t t1, const double* x, double* vol6);
int32_t guard_flag_range(TetView tets, const GuardParams& g, int32_t t0, int32_t t1,
                         double max_len2, const double* vol6, int32_t* out);
void guard_apply_listed(TetView tets, const GuardParams& g, const double* x, const int32_t* list,
                        int32_t count, const double* vol6, double* f);

// What the pass over every tet keeps between steps so that it can pass over a block of tets
// (kTetBlock consecutive tets) without their determinants when it can prove that none of them is
// within reach of eq. 6. At a block's last exact look, at positions x_t, its smallest six volume
// was vmin, each of its tets' edges from corner 0 was at most lmax long and the squared lengths of
// the volume's gradients by its four corners summed to at most grad^2 a tet. Expanding the
// determinant of the three edges by multilinearity and bounding each term by Hadamard's
// inequality, corners moved by at most delta change it by at most
// 2 grad delta + 12 lmax delta^2 + 8 delta^3 (first order: the gradients; then two and three
// moved edges, each at most 2 delta). delta bounds how far each of the block's nodes has moved
// since: its distance from x_ref (positions at the epoch) now plus dref (the largest such
// distance at the exact look). So while vmin minus that change > skip_scale x hmax, with a margin
// for rounding,
// every tet of the block has vol6 > skip_scale x max_height and the guard would flag none: the
// block is passed over, and the forces are the same bits as with every determinant computed.
// The nodes of each block are listed once (again when a split relinks a corner of one of its
// tets: Topology::tet_block_stamp). Every kGuardEpoch passes, when the tets change in number
// (a cut, a body added) or at first, x_ref is set to the positions and every block is looked at.
struct GuardBlocks {
  static constexpr int32_t kEpoch = 64;
  std::vector<double> x_ref;   // (3 x node_capacity)
  std::vector<double> drift2;  // (node_capacity) squared distance from x_ref (guard_node_drift)
  std::vector<uint32_t> seen;  // (node_capacity) a block's listing, by stamp
  uint32_t seen_mark = 0;
  // The largest drift2 of each chunk of kDriftChunk nodes, and the (at most kChunksPerBlock)
  // chunks each block's nodes are in (a count of 0: more), a coarser bound that needs no walk of
  // the block's nodes.
  static constexpr int32_t kDriftChunk = 512, kChunksPerBlock = 4;
  std::vector<double> chunk_drift2;        // (node_capacity / kDriftChunk + 1)
  std::vector<int32_t> block_chunks;       // (kChunksPerBlock per block)
  std::vector<uint8_t> block_chunk_count;  // (blocks)
  int32_t ref_nodes = 0;                   // nodes that have an x_ref (a later node bounds nothing)
  int32_t tets = -1;                       // tet_count at the epoch (-1: none yet)
  int32_t passes = 0;                      // passes since the epoch
  std::vector<int32_t> nodes;  // (4 kTetBlock per block) each block's distinct corner nodes
  std::vector<int32_t> node_count, max_node;  // (blocks) how many, the largest index
  std::vector<uint32_t> stamp;                // (blocks) Topology::tet_block_stamp when listed
  std::vector<uint8_t> listed;                // (blocks) the list is made
  std::vector<uint8_t> bounded;               // (blocks) vmin, lmax, grad, dref hold in this epoch
  std::vector<double> vmin, lmax, grad, dref, hmax;  // (blocks)
  int64_t exact_blocks = 0, skipped_blocks = 0;      // over the world's life (tests, benchmarks)
  void reserve(int32_t node_capacity, int32_t tet_capacity);
};
// Whether the pass uses the bound (process-wide, for tests and benchmarks: off, every block is
// looked at, the same bits); returns the setting before.
bool guard_block_bounds(bool on);
// Before a pass over every tet: a new epoch when one is due (serial; O(nodes) then), and the
// blocks whose tets a split relinked listed again (O(blocks) to find them).
void guard_blocks_begin(GuardBlocks& gb, const Topology& topo, const double* x);
// The squared distances of nodes [n0, n1) from x_ref and their chunks' largest, for
// guard_flag_blocks (n0 a multiple of kDriftChunk; node chunks in parallel, before it).
void guard_node_drift(GuardBlocks& gb, int32_t n0, int32_t n1, const double* x);
// guard_flag_range over the blocks of [t0, t1) (t0 a multiple of kTetBlock, tets of the whole
// topology: ids NULL): the same entries in the same order, vol6 written for the blocks looked at
// (the only ones whose tets can be listed). Blocks of one range are the range's alone, so ranges
// run in parallel. Returns how many entries; *exact the blocks looked at.
int32_t guard_flag_blocks(TetView tets, const GuardParams& g, int32_t t0, int32_t t1,
                          double max_len2, const double* x, GuardBlocks& gb, double* vol6,
                          int32_t* out, int32_t* exact);

}  // namespace sb
