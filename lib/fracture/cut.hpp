// Cuts finer than the mesh: the virtual node algorithm (Molino, Bao & Fedkiw, "A virtual node
// algorithm for changing mesh topology during simulation", SIGGRAPH 2004).
//
// A tet the cut plane crosses is replaced by two copies of itself. Each copy keeps the tet's
// whole rest shape (so no sliver element is ever made, and the step's stability bound is the
// uncut mesh's) but holds only the material on one side of the plane: its corner masses, its
// shares of k and its guard stiffness are the tet's scaled by that material's volume fraction,
// and a level set at its corners (Topology::tet_phi) says where in it the material is. A copy's
// corners on its own side are the real nodes; its corners on the other side are nodes where it
// has no material, made for it (virtual nodes). Copies that touch through a face with material
// on it share that face's nodes (the paper's rule, section 4), so a plane across the body makes
// one virtual node per node and side, and a cut that ends inside the body leaves the copies at
// its front joined to the uncut tets ahead of it.
//
// Node splitting (fracture/split.hpp) separates tets along their faces; a cut separates the
// material inside them. Fracture uses a cut where no split can separate an over-stretched
// spring (a strand one tet thick), and the blade tool cuts what it passes through.
#pragma once
#include "state/world.hpp"

namespace sb {

// A copy is made only for a side with at least this share of the tet's material: the sliver of
// a plane passing within about 1 % of a cell of a node stays with the other side.
constexpr double kCutMinFraction = 1e-6;

// What a cut refused (it then changed nothing).
constexpr int32_t kCutNoRoomTets = -1;    // the copies would exceed the tets reserved
constexpr int32_t kCutNoRoomNodes = -2;   // the virtual nodes would exceed the nodes reserved
constexpr int32_t kCutStarTooLarge = -3;  // a node has more tets than a cut can sort (kCutMaxStar)
constexpr int32_t kCutMaxStar = 512;      // copies around one node a cut can handle

// 64-bit words of the work arrays a cut uses (CutWork::scratch, sized when a body is added).
size_t cut_scratch_words();

// The share of a tet's volume where the linear function with corner values phi is >= 0.
double tet_positive_fraction(const double phi[4]);

// The tets holding edge a-b, in a's corner order (walks a's corners: O(degree)), the first
// `room` of them into out; returns their count, and in *all_cut (may be null) whether every one
// of them is a cut copy. A spring's tets, for a cut across it (fracture_cuts).
int32_t edge_tets(const Topology& topo, int32_t a, int32_t b, int32_t* out, int32_t room,
                  bool* all_cut = nullptr);

// Cuts, by the plane through `point` with unit normal `normal` at the current positions, the
// tets of `tets` (count of them; nullptr: every tet of the world) that the plane crosses and
// that were not cut before. Mass is kept to the last bit (each node's mass is shared exactly
// between it and its virtual copies), momentum too (copies move with their node). The cost is
// O(the cut tets and their nodes' neighbourhoods), never allocating. Returns the number of tets
// cut, or a kCut* code with the world unchanged.
int32_t cut_by_plane(sb_world* w, const double point[3], const double normal[3],
                     const int32_t* tets, int32_t count);

// cut_by_plane with the plane through the middle of spring a-b, perpendicular to it, at the
// current positions: what fracture_cuts does for a strand no split can separate. tets: the
// spring's (edge_tets). The ends must not coincide.
int32_t cut_across_spring(sb_world* w, int32_t a, int32_t b, const int32_t* tets, int32_t count);

}  // namespace sb
