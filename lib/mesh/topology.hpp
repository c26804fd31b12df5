// Mesh topology that changes under fracture: tets, springs (one per unique tet edge) and the
// per-node incidence lists that make a split cost depend on a node's neighbourhood only.
//
// Every array is preallocated to its capacity when a body is added, so nothing here allocates
// during a step. Springs are kept compact (deleting one moves the last into its slot), so the
// force loop runs over a dense range.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace sb {

// Corner c of tet t has the id 4 t + c; face f of a tet is the one opposite corner f.
// kFaceCorners[f] lists the face's corners wound outward for a positive tet.
constexpr int kFaceCorners[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
// The 6 edges of a tet as corner pairs.
constexpr int kEdgeCorners[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
// Tets t with the same t / kTetBlock form a block, the unit over which the inversion guard
// bounds volumes between steps (physics/springs.hpp, GuardBlocks).
constexpr int32_t kTetBlock = 64;

struct Topology {
  // --- nodes ---
  int32_t node_count = 0;
  int32_t node_capacity = 0;
  std::vector<int32_t> node_first_corner;  // (node_capacity) head of the node's corner list, -1
  std::vector<int32_t> node_first_end;     // (node_capacity) head of the node's spring-end list

  // --- tets (a split moves their corners; a cut, fracture/cut.hpp, appends copies of cut tets
  // into the room reserved, tet_capacity) ---
  int32_t tet_count = 0;
  int32_t tet_capacity = 0;
  std::vector<int32_t> tet_nodes;        // (4 x tets) corner nodes, positive orientation at rest
  std::vector<int32_t> corner_next;      // (4 x tets) next corner of the same node, -1 at the end
  std::vector<double> corner_mass;       // (4 x tets) the share of its node's mass a corner carries
  std::vector<uint8_t> tet_outer_faces;  // (tets) bit f set: face f was on the surface when added
  // (tet_capacity / kTetBlock + 1) bumped whenever a corner of a tet of the block is (re)linked,
  // so that what is kept per block (its nodes) is known to be stale.
  std::vector<uint32_t> tet_block_stamp;
  // Rest geometry of each tet, fixed for its life (a split moves corners, never rest positions):
  // what the inversion guard (eq. 6) measures each tet against, so that it scales with the tet.
  std::vector<double> tet_rest_height;  // (4 x tets) rest distance of corner f from face f's plane
  std::vector<double> tet_max_height;   // (tets) the largest of the four
  // Stiffness from a material (Topology::material_springs): the share of a spring's k that each
  // tet carries for each of its 6 edges (kEdgeCorners order), fixed for the tet's life like its
  // rest heights, and the mean k of the tet's springs when it was added (the inversion guard's
  // stiffness). Empty in the paper's mode, where every spring has one k.
  std::vector<double> tet_edge_k;  // (6 x tets)
  std::vector<double> tet_k;       // (tets)
  bool material_springs = false;   // springs' k are sums of their tets' shares
  // Cuts (fracture/cut.hpp, the virtual node algorithm): a tet a cut plane crosses becomes two
  // copies, each with the tet's whole rest geometry but only the material on one side of the
  // plane. tet_fraction is the share of its tet's material a tet holds (1: whole), and scales
  // its corner masses, its shares of k and its guard's stiffness; tet_phi is a level set at its
  // 4 corners, linear inside (so it deforms with the tet), the material where it is >= 0 (all 1
  // for a whole tet). cut_copies counts the tets with fraction < 1.
  // Whether each tet carries its own share of its edges' k (tet_edge_k): with a material, and in
  // the paper's mode once a cut made copies, each with its fraction of its tet's share (a split
  // must then move a tet's own share, not a spring's mean).
  bool per_tet_shares() const { return material_springs || cut_copies > 0; }
  // The paper's mode: sets the shares of tets first.. to each edge's spring's k over the tets
  // holding it (the share a split gives each tet), before the first cut makes them per tet.
  void paper_shares_from_springs(int32_t first_tet);
  std::vector<double> tet_fraction;  // (tets)
  std::vector<double> tet_phi;       // (4 x tets)
  int32_t cut_copies = 0;
  // The paper's mode: the one k the springs were made with (a whole spring's k), and whether a
  // split has shared a spring's k between its copies, so that springs no longer all have it
  // (the force pass then reads spring_k).
  double paper_k = 0;
  bool k_shared = false;

  // --- springs (compact) ---
  int32_t spring_count = 0;
  int32_t spring_capacity = 0;
  std::vector<int32_t> spring_nodes;  // (2 x spring_capacity) end nodes a, b
  std::vector<double> spring_rest;    // (spring_capacity) rest length l0 (plastic flow moves it)
  std::vector<double> spring_rest0;   // (spring_capacity) l0 when made: plastic strain's origin
  std::vector<int32_t> spring_tets;   // (spring_capacity) number of tets having this edge
  std::vector<double> spring_k;       // (spring_capacity) stiffness k of eq. 5
  // Spring end e of spring s has the id 2 s + e; doubly linked per node.
  std::vector<int32_t> end_next;  // (2 x spring_capacity)
  std::vector<int32_t> end_prev;  // (2 x spring_capacity)

  // --- rows of the force gather (physics/springs.hpp) ---
  // Per node, its spring ends sorted by spring index (s where it is the spring's first end, ~s
  // where it is the second), with room to grow: the node-centric form of the incidence lists.
  // A change of a node's springs marks its row (O(1)); refresh_rows() rewrites the marked rows
  // before the next gather (O(degree) each, into the room kept: never an allocation), or all
  // rows when the room is used up or a body was added.
  std::vector<int64_t> row_start;  // (node_capacity) first entry
  // (node_capacity / kRowChunk + 1) at least the largest spring index a row of the chunk's nodes
  // holds (-1: none): raised as rows are written, lowered only when all rows are built again,
  // so the pass that gathers a chunk once its springs are computed (core/step.cpp) never reads
  // a spring force not yet made.
  static constexpr int32_t kRowChunk = 512;
  std::vector<int32_t> row_chunk_max;
  std::vector<int32_t> row_len, row_cap;  // (node_capacity)
  // (node_capacity) how many second-end entries lead the row when the rest of it is one run of
  // first-end springs with consecutive indices (the form every row of a body as built has, and
  // most keep: the gather then needs no test per entry); -1 for any other row.
  std::vector<int32_t> row_lead;
  std::vector<int32_t> row_entries;     // (kRowEntriesPerSpring x springs + ...)
  int32_t row_used = 0;                 // entries handed out to rows
  std::vector<uint8_t> row_dirty;       // (node_capacity) 1 = marked
  std::vector<int32_t> row_dirty_list;  // (node_capacity) the marked nodes
  int32_t row_dirty_count = 0;
  bool rows_valid = false;  // false: every row is built again by the next refresh
  void refresh_rows();
  // Room a row gets beyond its degree when written, so that a split's extra spring rarely moves it.
  static constexpr int32_t kRowSlack = 2;

  // Grows every array to the capacities (never shrinks); called only when a body is added.
  void reserve(int32_t nodes, int32_t tets, int32_t springs);
  // Appends a tet with the corners, rest geometry, outer faces and shares of k of tet `from`
  // (its corners linked to nodes[0..3], its corner masses zero); returns its index. The caller
  // has checked tet_count < tet_capacity.
  int32_t append_tet_like(int32_t from, const int32_t nodes[4]);

  // Appends a spring a-b with rest length l0 (also its original one), tet count n and stiffness
  // k; returns its index.
  int32_t add_spring(int32_t a, int32_t b, double l0, int32_t n, double k);
  // Removes spring s; the last spring moves into slot s.
  void remove_spring(int32_t s);
  // Index of the spring joining a and b, or -1 (walks a's list: O(degree)).
  int32_t find_spring(int32_t a, int32_t b) const;

  // Links corner id (4 t + c) into node n's corner list / unlinks it from its node's list.
  void link_corner(int32_t corner, int32_t n);
  void unlink_corner(int32_t corner);

  // Material mode: the sum of the shares of k that the tets now holding edge a-b carry (walks
  // a's corner list: O(degree)). A split sets each spring it touches to this, so each copy of a
  // duplicated spring keeps its own tets' share.
  double spring_k_of_tets(int32_t a, int32_t b) const;

  // Degree helpers for tests and splits.
  int32_t corner_count(int32_t n) const;

 private:
  void link_end(int32_t end, int32_t n);
  void unlink_end(int32_t end);
  void mark_row(int32_t n);
  void build_all_rows();
  bool write_row(int32_t n);  // false: no room left (build_all_rows compacts)
};

// Work arrays of a cut (fracture/cut.cpp), sized with the capacities when a body is added so
// that a cut never allocates. Per tet being cut (its slot in the cut's list): the tet, its
// original corners, the material fraction on the plane's positive side, which copies it gets
// (bit 0: the positive side's, bit 1: the negative's) and the node each copy's corners use.
struct CutWork {
  std::vector<int32_t> tet_slot;   // (tet capacity) slot of a tet in the cut's list, -1
  std::vector<int32_t> tets;       // (tet capacity)
  std::vector<int32_t> orig;       // (4 x tet capacity)
  std::vector<double> fraction;    // (tet capacity)
  std::vector<uint8_t> copies;     // (tet capacity)
  std::vector<int32_t> inst;       // (8 x tet capacity) [slot][side][corner]
  std::vector<int32_t> node_mark;  // (node capacity) the cut that listed a node
  std::vector<int32_t> nodes;      // (node capacity) the cut tets' nodes, each once
  std::vector<uint8_t> node_side;  // (node capacity) 1: on the positive side (phi >= 0)
  std::vector<int32_t> twin_of;    // (node capacity) the node each new node copies
  // The material points of the mesh: a node a cut made is a virtual copy of the point its
  // source stands for (origin, its first node), and each point's nodes are listed from it
  // (twin_next, -1 at the end), so a later cut sees the copies an earlier one made there.
  std::vector<int32_t> origin;      // (node capacity) i for nodes no cut made
  std::vector<int32_t> twin_next;   // (node capacity)
  std::vector<int32_t> point_mark;  // (node capacity) the cut that handled a point
  // Mass a cut moves from a node to a copy of it (summed per pair before it moves).
  struct Transfer {
    int32_t to, from, order;
    double mass;
  };
  std::vector<Transfer> transfers;  // (8 x tet capacity)
  // The star search's and spring lookups' arrays (fracture/cut.cpp's CutScratch), sized by
  // cut_scratch_words when a body is added.
  std::vector<uint64_t> scratch;
  int32_t mark = 0;
  void reserve(int32_t node_capacity, int32_t tet_capacity) {
    const size_t t = size_t(tet_capacity);
    tet_slot.resize(t, -1);
    tets.resize(t);
    orig.resize(4 * t);
    inst.resize(8 * t);
    fraction.resize(t);
    copies.resize(size_t(tet_capacity));
    for (auto* a : {&node_mark, &nodes, &twin_of, &point_mark}) a->resize(size_t(node_capacity), 0);
    node_side.resize(size_t(node_capacity));
    const size_t had = origin.size();
    origin.resize(size_t(node_capacity));
    for (size_t i = had; i < origin.size(); ++i) origin[i] = int32_t(i);
    twin_next.resize(size_t(node_capacity), -1);
    transfers.resize(8 * t);
  }
};

// Fragments: tets joined through shared nodes. join_tets leaves a union-find forest in parent
// (tet_count; each root the lowest tet of its fragment); tet_fragments labels the tets 0.. in
// the order of their lowest tet and returns the count. O(corners), never allocating.
void join_tets(const Topology& topo, int32_t* parent);
int32_t tet_fragments(const Topology& topo, int32_t* out);

struct MeshData;

// Appends a validated, oriented mesh to the topology: tets, incidence lists, springs for the
// unique edges (in a deterministic order), and the outer-face bits. Node indices of the mesh are
// offset by the current node count. The caller has reserved room.
// Springs' stiffness: k for every spring (the paper's mode, youngs_modulus = 0), or from the
// material when youngs_modulus > 0 (tet_edge_shares).
struct SpringMaterial {
  double spring_k;
  double youngs_modulus;
  double edge_share_exponent;  // MeshData::edge_share_exponent
};
void append_mesh(Topology& topo, const MeshData& mesh, const std::vector<double>& rest_positions,
                 const SpringMaterial& material);

// The share of k that a tet with corners p[0..3] carries for each of its 6 edges (kEdgeCorners
// order) for Young's modulus E. Each tet spends a budget of sum_e k_e l_e^2 = 6 E V, shared
// among its edges in proportion to w_e = (l_e^2)^exponent. With exponent 0 this is Van Gelder's
// rule (1998), k_e = E V / l_e^2 from every tet holding the edge: the isotropic part of the tet's
// spring stiffness tensor is then that of an isotropic solid of modulus E and Poisson ratio 1/4,
// so a mesh whose edges have no preferred directions responds with E (README, "Decisions").
// Returns false if a share is not finite and > 0 (a degenerate tet).
bool tet_edge_shares(const double* p0, const double* p1, const double* p2, const double* p3,
                     double youngs_modulus, double exponent, double out[6]);
// The box generator's lattice (axis and face-diagonal springs only, cubic) would read 1.2 E
// along an axis with equal shares (C11 = 4/3 E, C12 = C44 = E/3). Its corner tets give their
// face diagonals 7/3 the weight of their axis edges (0.6 and 1.4 E V of the budget each; the
// central tet's edges are all face diagonals, equal), so that C11 = 3 C12 and the box responds
// with E and Poisson ratio 1/4: (2 h^2 / h^2)^exponent = 7/3.
const double kBoxEdgeShareExponent = 1.2223924213364481;  // log(7/3) / log(2)

}  // namespace sb
