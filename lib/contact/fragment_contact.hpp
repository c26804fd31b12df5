// Contact between fragments: a node of one fragment is kept out of the material of every other
// (sb_world_def.fragment_contact). The seed paper lets broken pieces pass through the body and
// each other (its sec. 6 leaves collision between pieces as future work).
//
// Over arrays (no allocation: every array is reserved when a body is added):
//   1. broad phase, kept between steps (a Verlet list: Verlet 1967; Ericson, "Real-time collision
//      detection", sec. 7.1.6 on margins): each fragment's bounds grown by a margin, their
//      overlaps, the nodes near those overlaps and the tets around them hashed into a grid of
//      cells one reach wide (reach: the longest a tet edge can get before its spring breaks),
//      and per node the tets of other fragments whose bounds, grown by the margin, hold it. It
//      is made again when the topology changes or any node has moved more than half the margin
//      since, so that every tet that can hold a node is still on its list;
//   2. narrow phase: a node strictly inside the material of a tet of another fragment (a cut
//      copy, Topology::tet_fraction < 1, holds it only where its level set is >= 0) leaves
//      through the nearest piece of that fragment's material surface among the tets of its
//      cell: a face no other tet shares (for a copy, where its level set is >= 0) or a copy's cut
//      plane, skipping one whose far side is inside the fragment again (a closed crack), by
//      a position projection that moves the node and the surface's corners inversely to
//      their masses (position-based dynamics' point-triangle constraint: Mueller et al. 2007,
//      "Position based dynamics", sec. 3.3 and 4.4); their approach speed along that direction
//      is removed by the same weights (an inelastic, frictionless contact). Both keep the linear
//      momentum of the free nodes. Fixed nodes (anchored or asleep) count as infinitely heavy.
//      A node with no material of its own (a cut's virtual node, level set < 0 in all its tets)
//      is left alone: nothing of its fragment is there.
// The cost is nothing while the body is in one piece and follows the overlaps once it is broken
// (README, "Fragment contact", for what it costs and what it leaves). Within one fragment (the
// two lips of a crack that has not run through) nothing is done: a node pressing through its own
// fragment's faces is left to the inversion guard, so a piece can break off already overlapping.
#pragma once
#include <cstdint>
#include <vector>

#include "mesh/topology.hpp"

namespace sb {

struct FragmentContact {
  // --- labels, remade when the topology changes (FragmentContact::version) ---
  bool labelled = false;
  uint64_t version = 0;                // topology version the labels were made for
  int32_t count = 0;                   // fragments
  double reach = 0;                    // cell size: the longest a tet edge can get (see .cpp)
  std::vector<int32_t> tet_fragment;   // (tets)
  std::vector<int32_t> node_fragment;  // (node_capacity) -1: in no tet
  std::vector<uint8_t> node_material;  // (node_capacity) 1: level set >= 0 in one of its tets
  // The copies with a cut face, and its centre's barycentric weights in the copy (4 x tets).
  std::vector<int32_t> cut_tet;
  std::vector<double> cut_w;
  int32_t cut_count = 0;
  // Which faces of a tet are on its fragment's surface (bit f: face f), found when the narrow
  // phase first needs them after a relabel (faces_stamp == generation).
  std::vector<uint8_t> tet_faces;    // (tets)
  std::vector<int32_t> faces_stamp;  // (tets)
  int32_t generation = 0;

  // --- broad phase, kept while no node moved more than half the margin (built_x) ---
  bool built = false;
  int32_t built_generation = -1;  // labels' generation it was made for
  double margin = 0;              // how far bounds were grown
  std::vector<double> built_x;    // (3 x node_capacity) positions it was made from
  std::vector<double> bounds;     // (6 x tets) per fragment: lo xyz, hi xyz of its nodes
  std::vector<double> overlap;    // (6 x tets) per fragment: bounds of its overlaps with others
  // Candidates (node_capacity + tets): nodes, and the centres of copies' cut faces (node_tet
  // >= 0: the point of weights node_w, 4 per candidate, in that copy); the arrays marked
  // "(candidates)" are as long.
  std::vector<int32_t> nodes;
  std::vector<int32_t> node_tet;
  std::vector<double> node_w;
  std::vector<uint8_t> inner;       // (candidates): inside its own overlap bounds
  std::vector<uint8_t> stuck;       // (candidates): pushes with no free way out
  std::vector<int64_t> checked_at;  // (candidates): move_clock when looked at
  std::vector<int64_t> node_moved;  // (node_capacity) move_clock of the node's last push
  int64_t move_clock = 0;           // pushes made since the body was added
  std::vector<int32_t> pair_first;  // (candidates): its tets in pair_tet
  std::vector<int32_t> pair_count;  // (candidates); -1: too many, use the grid
  std::vector<int32_t> pair_wide;   // (candidates): tets near it after those
  std::vector<int32_t> pair_tet;    // (kPairsPerNode x node_capacity)
  std::vector<int32_t> near_tet;    // (tets) a push's tets of the fragment it leaves
  std::vector<double> near_bounds;  // (6 x tets) and their bounds
  std::vector<int32_t> order;       // (tets) fragments in the order of their bounds' low x
  std::vector<double> tet_box;      // (6 x tets) a hashed tet's bounds, grown by half the margin
  std::vector<int32_t> tet_stamp;   // (tets) stamp of the build that took the tet
  int32_t stamp = 0;
  int32_t candidates = 0;
  std::vector<int32_t> head;  // (buckets, a power of two) first entry, -1 when empty
  std::vector<int32_t> used;  // (buckets) the buckets filled, emptied at the next build
  int32_t used_count = 0;
  std::vector<int32_t> entry_tet;   // (kEntriesPerTet x tets)
  std::vector<int32_t> entry_next;  // (kEntriesPerTet x tets)

  // What the last step did (tests and benchmarks read them).
  int32_t last_candidates = 0;  // candidate nodes
  int32_t last_pushes = 0;      // node-out-of-tet projections
  int32_t last_dropped = 0;     // tets left out of the grid for want of room (see kEntriesPerTet)
  bool last_built = false;      // the broad phase was made again
  int64_t builds = 0;           // broad phases made since the body was added

  // Sizes every array for node_capacity nodes and tets tets (a body was added).
  void reserve(int32_t node_capacity, int32_t tets);
};

// Grid entries reserved per tet: a hashed tet touches at most 8 cells (27 when stretched past
// the reach); only the tets around overlaps are hashed, a fraction of the body. A step that
// would need more hashes the tets it can and counts the rest (FragmentContact::last_dropped).
constexpr int kEntriesPerTet = 8;
// Kept (node, tet) pairs per node on average; a node that would need more than the room left
// looks its tets up in the grid instead.
constexpr int kPairsPerNode = 16;

// Labels of the nodes from the tets' (tet_fragment, count filled by the caller), and the reach
// from the rest lengths (and how far a spring stretches before it breaks, with fracture on).
void fragment_contact_label(FragmentContact& fc, const Topology& topo, bool fracture,
                            double stretch_limit);

// One pass over (x1, v1) after the tools' contact; returns the number of projections made.
// mass and fixed are per node; skin is how far outside a face a projected node is put; margin
// is how far the kept broad phase's bounds are grown (it is made again once a node moved more
// than half of it).
int32_t fragment_contact_resolve(FragmentContact& fc, const Topology& topo, const double* mass,
                                 const uint8_t* fixed, double skin, double margin, double* x1,
                                 double* v1);

// Whether point p is strictly inside tet t (every face's signed distance below -tolerance), for
// the narrow phase and the tests. An inverted tet contains nothing.
bool point_in_tet(const Topology& topo, const double* x, int32_t t, const double* p,
                  double tolerance);
// Whether point p is strictly inside tet t's material: inside the tet and, for a cut copy, where
// its level set (Topology::tet_phi, linear in the tet) is > 0.
bool point_in_material(const Topology& topo, const double* x, int32_t t, const double* p);

}  // namespace sb
