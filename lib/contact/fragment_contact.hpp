// Contact between fragments: a node of one fragment is kept out of the tets of every other
// (sb_world_def.fragment_contact). The seed paper lets broken pieces pass through the body and
// each other (its sec. 6 leaves collision between pieces as future work).
//
// Per step, after the tools' contact, over arrays (no allocation: every array is reserved when a
// body is added):
//   1. broad phase: each fragment's bounds; per fragment the bounds of its overlaps with the
//      others; the nodes near those overlaps and the tets around them, hashed into a grid of
//      cells one reach wide (reach: the longest a tet edge can get before its spring breaks);
//   2. narrow phase: a node strictly inside a tet of another fragment leaves through the
//      nearest triangle of that fragment's surface (faces no other tet shares) among the tets of
//      its cell, skipping one whose far side is inside the fragment again (a closed crack), by
//      a position projection that moves the node and the triangle's three corners inversely to
//      their masses (position-based dynamics' point-triangle constraint: Mueller et al. 2007,
//      "Position based dynamics", sec. 3.3 and 4.4); their approach speed along that direction
//      is removed by the same weights (an inelastic, frictionless contact). Both keep the linear
//      momentum of the free nodes. Fixed nodes (anchored or asleep) count as infinitely heavy.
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
  // Which faces of a tet are on its fragment's surface (bit f: face f), found when the narrow
  // phase first needs them after a relabel (faces_stamp == generation).
  std::vector<uint8_t> tet_faces;    // (tets)
  std::vector<int32_t> faces_stamp;  // (tets)
  int32_t generation = 0;

  // --- broad phase, per step ---
  std::vector<double> bounds;      // (6 x tets) per fragment: lo xyz, hi xyz of its nodes
  std::vector<double> overlap;     // (6 x tets) per fragment: bounds of its overlaps with others
  std::vector<int32_t> nodes;      // (node_capacity) candidate nodes
  std::vector<uint8_t> inner;      // (node_capacity) per candidate: inside its own overlap bounds
  std::vector<int32_t> order;      // (tets) fragments in the order of their bounds' low x
  std::vector<int32_t> tet_stamp;  // (tets) stamp of the step that took the tet
  int32_t stamp = 0;
  std::vector<int32_t> head;        // (buckets, a power of two) first entry, -1 when empty
  std::vector<int32_t> used;        // (buckets) the buckets this step filled, emptied at its end
  std::vector<int32_t> entry_tet;   // (kEntriesPerTet x tets)
  std::vector<int32_t> entry_next;  // (kEntriesPerTet x tets)

  // What the last step did (tests and benchmarks read them).
  int32_t last_candidates = 0;  // candidate nodes
  int32_t last_pushes = 0;      // node-out-of-tet projections
  int32_t last_dropped = 0;     // tets left out of the grid for want of room (see kEntriesPerTet)

  // Sizes every array for node_capacity nodes and tets tets (a body was added).
  void reserve(int32_t node_capacity, int32_t tets);
};

// Grid entries reserved per tet: a hashed tet touches at most 8 cells (27 when stretched past
// the reach); only the tets around overlaps are hashed, a fraction of the body. A step that
// would need more hashes the tets it can and counts the rest (FragmentContact::last_dropped).
constexpr int kEntriesPerTet = 8;

// Labels of the nodes from the tets' (tet_fragment, count filled by the caller), and the reach
// from the rest lengths (and how far a spring stretches before it breaks, with fracture on).
void fragment_contact_label(FragmentContact& fc, const Topology& topo, bool fracture,
                            double stretch_limit);

// One pass over (x1, v1) after the tools' contact; returns the number of projections made.
// mass and fixed are per node; skin is how far outside a face a projected node is put.
int32_t fragment_contact_resolve(FragmentContact& fc, const Topology& topo, const double* mass,
                                 const uint8_t* fixed, double skin, double* x1, double* v1);

// Whether point p is strictly inside tet t (every face's signed distance below -tolerance), for
// the narrow phase and the tests. An inverted tet contains nothing.
bool point_in_tet(const Topology& topo, const double* x, int32_t t, const double* p,
                  double tolerance);

}  // namespace sb
