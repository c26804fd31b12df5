/* softbreak: breakable soft bodies (tetrahedral mass-spring, fracture by node splitting).
 *
 * One plain C99 header over a C++ core. Conventions:
 *  - Every fallible call returns an sb_status; SB_OK is 0. On failure sb_last_error() gives a
 *    message naming what was wrong, and the world is left exactly as it was.
 *  - Definition structs come from sb_default_*_def() with every field filled in; change fields,
 *    then pass a pointer to the matching create/add call (Box2D style).
 *  - Arrays are flat: positions are (3 * node_count) doubles x0 y0 z0 x1 ...; tets are
 *    (4 * tet_count) node indices. Caller buffers are owned by the caller; the library never keeps
 *    a pointer it was given.
 *  - Units are the caller's; the defaults are SI (metres, kilograms, seconds, newtons).
 *  - Nothing is global: two worlds in one process never share state. A world is not thread-safe;
 *    distinct worlds may be used from distinct threads. sb_last_error() is per thread.
 *  - Each function says whether it may allocate. Those that never do (stepping, posing tools,
 *    every query into caller buffers) are safe on a real-time thread; a failure never allocates
 *    either (its message goes into a fixed per-thread buffer).
 */
#ifndef SOFTBREAK_SOFTBREAK_H
#define SOFTBREAK_SOFTBREAK_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32) && defined(SOFTBREAK_SHARED)
#if defined(SOFTBREAK_BUILDING)
#define SB_API __declspec(dllexport)
#else
#define SB_API __declspec(dllimport)
#endif
#elif defined(__GNUC__)
#define SB_API __attribute__((visibility("default")))
#else
#define SB_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

#define SOFTBREAK_VERSION_MAJOR 0
#define SOFTBREAK_VERSION_MINOR 1
#define SOFTBREAK_VERSION_PATCH 0

/* ============================================================================================
 * Errors
 * ========================================================================================== */

typedef enum sb_status {
  SB_OK = 0,
  SB_ERR_NULL = 1,     /* a required pointer argument was NULL */
  SB_ERR_RANGE = 2,    /* an index, count or size is out of range */
  SB_ERR_INVALID = 3,  /* a value is not acceptable (NaN, negative mass, degenerate tet, ...) */
  SB_ERR_IO = 4,       /* a file could not be opened, read or written */
  SB_ERR_PARSE = 5,    /* a file is malformed; the message gives file, line and reason */
  SB_ERR_CAPACITY = 6, /* a caller buffer or the world's reserved room is too small */
  SB_ERR_UNSTABLE = 7, /* a step diverged; the world was rolled back to before that step */
  SB_ERR_STATE = 8,    /* the call does not fit the world's state (e.g. no body yet) */
  SB_ERR_NOMEM = 9,    /* memory could not be allocated */
  SB_ERR_INTERNAL = 10 /* a bug in softbreak: please report the message */
} sb_status;

/* Short constant name of a status ("SB_ERR_RANGE"); never NULL. (never allocates) */
SB_API const char* sb_status_name(sb_status status);

/* Message of the last failed call on this thread ("" if none yet); valid until the next call.
 * (never allocates) */
SB_API const char* sb_last_error(void);

/* Library version as MAJOR * 10000 + MINOR * 100 + PATCH. (never allocates) */
SB_API int sb_version(void);

/* ============================================================================================
 * World
 * ========================================================================================== */

typedef struct sb_world sb_world; /* opaque */

typedef enum sb_integrator {
  SB_INTEGRATOR_EXPONENTIAL =
      0, /* the paper's exact step of eq. 1 with f held constant (eq. 3-4) */
  SB_INTEGRATOR_SYMPLECTIC_EULER = 1, /* explicit: v += dt/m (f - c v), then x += dt v */
  SB_INTEGRATOR_IMPLICIT_EULER = 2,   /* linearised backward Euler, matrix-free preconditioned CG */
  SB_INTEGRATOR_COUNT = 3
} sb_integrator;

/* Name of an integrator as scene files spell it: "exponential", "symplectic_euler",
 * "implicit_euler"; "unknown" for any other value; never NULL. */
SB_API const char* sb_integrator_name(sb_integrator integrator);

typedef enum sb_mass_split {
  SB_MASS_SPLIT_CONSERVE = 0, /* a split shares the node's mass between the two sides (default) */
  SB_MASS_SPLIT_DUPLICATE = 1 /* the paper: the new node gets the old node's full mass */
} sb_mass_split;

typedef struct sb_world_def {
  /* material (defaults: the paper's Table 1) */
  double node_mass;     /* mass of each node of a body added later, when density is 0 (0.01) */
  double density;       /* if > 0, node masses are density * (sum of incident tet volumes) / 4 */
  double damping_alpha; /* alpha of eq. 2: c_i = 2 sqrt(k m_i alpha^2) (10) */
  double spring_k; /* spring constant k of eq. 5 for every spring (30); unused with a modulus */
  /* springs from the material: if youngs_modulus > 0 (Pa), every body added afterwards gets
     springs whose k comes from the tets sharing each (their volumes and the edge's rest length),
     so the body responds as this modulus whatever its mesh; damping (eq. 2) then uses the mean k
     of each node's springs and the inversion guard the mean k of each tet's. 0 = spring_k for
     every spring, as in the paper (0). Cannot change once a body exists. */
  double youngs_modulus;
  /* Poisson ratio asked for, in (-1, 0.5). Springs along the tet edges act along their own line
     only, so the lattice behaves as a Poisson ratio of 1/4 whatever is asked: the modulus is
     kept (a body pressed along one axis shortens as E says) and the lateral expansion is that of
     1/4; the value is checked and kept for callers. (0.25) */
  double poisson_ratio;
  double stretch_limit; /* l_p of eq. 7: a spring breaks beyond l_p * rest length (1.3) */
  /* plasticity (Mueller & Gross 2004): a spring whose elastic strain |l - l0| / L0 (L0 its rest
     length when made) exceeds yield_strain moves its rest length l0 toward its length l by
     plastic_creep_rate x dt of the way each step, with |l0 / L0 - 1| kept within
     plastic_max_strain, so a dent stays after the tool leaves. 0 = purely elastic (0); must be
     below the breaking strain stretch_limit - 1 when fracture is on */
  double yield_strain;
  double plastic_creep_rate; /* per second, >= 0; rate x dt above 1 counts as 1 (10) */
  double plastic_max_strain; /* the most a rest length can drift from L0, in [0, 1) (0.5) */
  /* time stepping */
  double dt;                 /* seconds per step (0.01) */
  int32_t substeps;          /* each step is this many substeps of dt / substeps (1) */
  sb_integrator integrator;  /* (SB_INTEGRATOR_EXPONENTIAL) */
  double gravity[3];         /* acceleration applied to free nodes (0 0 0) */
  int32_t cg_max_iterations; /* implicit Euler: conjugate-gradient iteration cap (100) */
  double cg_tolerance;       /* implicit Euler: relative residual to stop at (1e-8) */
  /* inversion guard, eq. 6, scaled to each tet: a node closer to the plane of a face of its tet
     than guard_distance x its rest height over that face is pushed back with
     guard_force x k x that height, so a tet at rest is never pushed, however thin */
  int32_t inversion_guard; /* 1 = on (1) */
  double guard_distance;   /* d0 of eq. 6 as a fraction of each rest height, in [0, 1) (0.1);
                              0 pushes only nodes already through their face's plane (before
                              the guard scaled with each tet, 0 meant "automatic") */
  double guard_force;      /* f_a0 of eq. 6 over k x the rest height, >= 0 (1); with a modulus, k is
                              the mean of the tet's springs */
  /* fracture, sec. 5 */
  int32_t fracture;            /* 1 = springs break past stretch_limit (1) */
  int32_t max_splits_per_step; /* budget; further splits wait for the next step (16) */
  sb_mass_split mass_split;    /* (SB_MASS_SPLIT_CONSERVE) */
  /* 1 = the nodes of one fragment are kept out of the tets of every other (broken pieces rest on
     the body instead of falling through it): after the tools' contact, a node inside another
     fragment's tet is projected out through that fragment's surface, moving the node and the
     face inversely to their masses (momentum kept), and its approach speed along the face normal
     is removed. A cut tet's copy counts only where it holds material (its side of the cut),
     and the centres of its cut faces are kept out too. Costs nothing while the body is one
     piece. Two lips of one crack are one fragment and are not kept apart. (0) */
  int32_t fragment_contact;
  /* 1 = where no node split can separate an over-stretched spring (a strand one tet thick: every
     tet of both ends holds it), fracture cuts the tets holding it by the plane through its
     middle, inside them (sb_world_cut_plane's virtual nodes), instead of warning
     SB_WARN_UNSPLITTABLE; springs that only cut copies hold are then no longer broken. Off by
     default so that the paper's scenes stay node splitting alone. (0) */
  int32_t fracture_cuts;
  /* capacity and safety */
  int32_t max_nodes;         /* room reserved for nodes incl. future splits; 0 = 4 x tets, the most
                                splitting can ever make (0) */
  int32_t max_tets;          /* room reserved for tets incl. the copies cuts make (a cut tet
                                becomes two); 0 = 2 x tets, every tet cut once (0) */
  double max_kinetic_energy; /* a step whose kinetic energy exceeds this is unstable;
                                0 = total mass x (1000 body diagonals per second)^2 / 2 (0) */
  /* sleeping: model no more than the scene needs */
  double sleep_speed;  /* nodes slower than this, whose force could not make them faster within
                          sleep_time, farther than sleep_margin from every tool, for sleep_time
                          seconds, stop being integrated until a push from a neighbour or a tool
                          wakes them; springs between two held nodes are skipped. 0 = off (0) */
  double sleep_time;   /* seconds a node must stay quiet before it sleeps (0.1) */
  double sleep_margin; /* distance from a tool's bounds that keeps nodes awake; 0 = 2 median
                          rest edges (0) */
  /* threads a step uses for its pass over every node (springs, inversion guard, integration,
     contact's broad phase), the caller's thread included: 1 = none besides it, 0 = one per core
     this process may use, at most 256. Results are bit-identical for every count. The pass over
     the awake set (sleeping), implicit Euler, contact's projection and fracture run on the
     caller's thread. The workers are started by sb_world_create / sb_world_set_def. (1) */
  int32_t threads;
  /* the inversion guard's force against the node's distance d from the face's plane: 0 = eq. 6's
     step (f_a0 for d <= d0, nothing above); r in (0, 1] = continuous in position, rising
     linearly from 0 at d = d0 to f_a0 at d = d0 (1 - r) and f_a0 below (0) */
  double guard_ramp;
  /* the tool's reaction (its force and torque) over a skin, as a fraction of the median rest
     edge, in [0, 1]: 0 = the paper's contact, each node the tool holds adds the part of its
     spring force and weight that presses into the tool, so the force steps when a node starts
     or stops being held; s > 0 = continuous in the held set: every free node within s median
     edges of the tool's surface adds its normal part (pressing or pulling) weighted 1 - d / s
     (d its distance, 0 for a held node), and the tool feels the sum unless it pulls against
     what presses or the tool holds no node (then nothing). The motion of the body is the same
     either way. On the paper's presses 0.3 makes the force before fracture 0.1 to 1.5 % smaller,
     and while the block tears up to 45 % larger (nodes about to touch count), so it is off by
     default, and the server's haptic scenes turn it on (0) */
  double contact_skin;
  int32_t internal_cookie; /* set by sb_default_world_def(); do not touch */
} sb_world_def;

/* The paper's Table 1 parameters with every other field at its documented default.
 * (never allocates) */
SB_API sb_world_def sb_default_world_def(void);

/* Creates an empty world (no body yet) from def, which must come from sb_default_world_def().
 * (may allocate: the world) */
SB_API sb_status sb_world_create(const sb_world_def* def, sb_world** out_world);

/* Destroys a world and everything in it; NULL is allowed and does nothing.
 * (frees; never allocates) */
SB_API void sb_world_destroy(sb_world* world);

/* Copies the world's current definition (material, integrator, ...) into *out_def.
 * (never allocates) */
SB_API sb_status sb_world_get_def(const sb_world* world, sb_world_def* out_def);

/* Changes stepping parameters between steps: dt, substeps, integrator, gravity, damping, k, l_p,
 * guard and fracture switches. Node masses and capacity cannot change; those fields must be
 * equal to the current ones, and so must youngs_modulus and poisson_ratio once a body exists
 * (its springs were made from them; spring_k changes every spring only in the paper's mode).
 * A change wakes every sleeping node, except a change of `threads` alone, which leaves the
 * state and the results as they were.
 * (never allocates: the step's scratch, substep copies included, is reserved with each body;
 * a new `threads` starts or stops worker threads) */
SB_API sb_status sb_world_set_def(sb_world* world, const sb_world_def* def);

/* ============================================================================================
 * Mesh: bodies
 * Each add call appends a body (its node and tet indices follow the ones already there) and
 * reserves room for its future splits. A failed add leaves the world unchanged.
 * ========================================================================================== */

typedef struct sb_box_def {
  int32_t cells[3]; /* nx, ny, nz cubes (10 10 5: the paper's block) */
  double cell_size; /* edge of a cube (0.01) */
  double origin[3]; /* position of the corner node (0,0,0) of the box (0 0 0) */
} sb_box_def;

/* The paper's 10 x 10 x 5 block of 1 cm cubes at the origin. (never allocates) */
SB_API sb_box_def sb_default_box_def(void);

/* Appends a box of cubes, each cut into 5 tets alternating by the parity of i+j+k so that faces
 * match; one spring per unique tet edge. (may allocate: the body and the room for its splits) */
SB_API sb_status sb_world_add_box(sb_world* world, const sb_box_def* def);

/* Appends a body from arrays: positions (3 x node_count), tets (4 x tet_count, 0-based). Tets of
 * negative orientation are reoriented; degenerate tets, nodes that belong to no tet, repeated
 * corners and out-of-range indices are refused.
 * (may allocate: the body and the room for its splits) */
SB_API sb_status sb_world_add_mesh(sb_world* world, const double* positions, int32_t node_count,
                                   const int32_t* tets, int32_t tet_count);

/* Appends a body from TetGen files (.node and .ele, 0- or 1-based). Nodes that no tet uses are
 * dropped (here and for Gmsh); the others keep their file order.
 * (may allocate: the file's text, the body and the room for its splits) */
SB_API sb_status sb_world_load_tetgen(sb_world* world, const char* node_path, const char* ele_path);

/* Appends a body from a Gmsh .msh file (ASCII 2.2 or 4.x; the 4-node tetrahedra are used).
 * (may allocate: as sb_world_load_tetgen) */
SB_API sb_status sb_world_load_gmsh(sb_world* world, const char* msh_path);

/* ============================================================================================
 * Anchors
 * ========================================================================================== */

/* Fixes (anchored = 1) or frees (0) one node; a fixed node keeps its position and zero velocity.
 * (never allocates) */
SB_API sb_status sb_world_anchor_node(sb_world* world, int32_t node, int32_t anchored);

/* Puts to sleep at once every awake, free node that is at rest: slower than sleep_speed, with a
 * spring force (and gravity) that could not speed it past sleep_speed within sleep_time, and
 * farther from every tool's centre than the tool's bounding radius plus sleep_margin (2 median
 * rest edges when 0) plus its last motion; the rest wait for sleep_time of quiet as usual. A body
 * built at rest then costs nothing until it is touched, from its first step on (without it,
 * every node is integrated for the first sleep_time). Sleeping, if it was suspended for not
 * paying, is engaged again. *out_count (may be NULL) receives how many nodes fell asleep.
 * Sleeping must be on (sleep_speed > 0) and the world must have a body. (never allocates) */
SB_API sb_status sb_world_sleep_resting(sb_world* world, int32_t* out_count);

/* Fixes every node whose current position lies in the box [lo, hi]; *out_count (may be NULL)
 * receives how many nodes it fixed. (never allocates) */
SB_API sb_status sb_world_anchor_region(sb_world* world, const double lo[3], const double hi[3],
                                        int32_t* out_count);

/* ============================================================================================
 * Stepping
 * ========================================================================================== */

/* Advances the world by steps steps of dt. Returns SB_OK, or SB_ERR_UNSTABLE when a step produced
 * a non-finite value or kinetic energy above the limit: the world is then exactly as it was
 * before that step (earlier steps of this call stay done): every value a getter reads is as it
 * was, the tools' wrenches and contacts included (what to render instead is the caller's
 * choice). Only sb_world_get_events and the warning counts change: they report the refusal
 * (SB_WARN_UNSTABLE, and any warning the refused step raised).
 * (never allocates, contact and fracture included: every array is reserved when a body is added) */
SB_API sb_status sb_world_step(sb_world* world, int32_t steps);

/* ============================================================================================
 * Tools
 * A tool is a rigid convex shape posed between steps; during a step it moves from its previous
 * pose to the new one, and nodes in the swept volume are projected out of it (paper sec. 3).
 * ========================================================================================== */

typedef enum sb_tool_shape {
  SB_TOOL_SPHERE = 0,   /* radius */
  SB_TOOL_CYLINDER = 1, /* radius, half_length along the tool's local z */
  SB_TOOL_CAPSULE = 2,  /* radius, half_length of the core segment along local z */
  SB_TOOL_BOX = 3,      /* half_extents */
  SB_TOOL_BLADE = 4,    /* half_extents: a thin box that cuts (a scalpel): its edge along local x
                           (half length half_extents[0]), its thickness along local y
                           (half_extents[1]), its depth along local z (half_extents[2]). It
                           pushes as a box, and each step cuts, inside them (sb_world_cut_plane's
                           virtual nodes), the tets its mid-plane (local y = 0) reached that step:
                           a point where the plane crosses one of the tet's edges lies in the
                           rectangle swept from the last pose to the new (a translation; a turn
                           within a step is taken at the new pose). The cut runs at most a tet
                           ahead of the edge. Its contact SB_CONTACT_AUTO is node contact (tet
                           contact would push cut copies' empty parts). */
  SB_TOOL_SHAPE_COUNT = 5
} sb_tool_shape;

typedef enum sb_contact_mode {
  SB_CONTACT_AUTO = 0,  /* tets too when the tool is thinner than the body's cells (default) */
  SB_CONTACT_NODES = 1, /* project nodes only: the paper's method, cheapest */
  SB_CONTACT_TETS = 2   /* nodes, then tets overlapping the tool are pushed out (libccd MPR) */
} sb_contact_mode;

typedef struct sb_pose {
  double position[3];    /* world position of the tool's centre */
  double orientation[4]; /* unit quaternion w, x, y, z rotating tool axes into world axes */
} sb_pose;

typedef struct sb_tool_def {
  sb_tool_shape shape;     /* (SB_TOOL_SPHERE) */
  double radius;           /* sphere, cylinder, capsule (0.02) */
  double half_length;      /* cylinder, capsule: half length along local z (0.05) */
  double half_extents[3];  /* box (0.01 0.01 0.01) */
  sb_pose pose;            /* initial pose (origin, identity) */
  sb_contact_mode contact; /* (SB_CONTACT_AUTO) */
  int32_t internal_cookie; /* set by sb_default_tool_def(); do not touch */
} sb_tool_def;

/* A sphere of radius 2 cm at the origin with identity orientation. (never allocates) */
SB_API sb_tool_def sb_default_tool_def(void);

/* Adds a tool; *out_tool receives its id (>= 0), valid until sb_tool_destroy.
 * (may allocate: the world's list of tools) */
SB_API sb_status sb_tool_create(sb_world* world, const sb_tool_def* def, int32_t* out_tool);

/* Removes a tool; its id is never reused by this world. (never allocates) */
SB_API sb_status sb_tool_destroy(sb_world* world, int32_t tool);

/* Sets the pose the tool reaches at the end of the next step (the orientation is normalised;
 * a zero or non-finite quaternion is refused). (never allocates) */
SB_API sb_status sb_tool_set_pose(sb_world* world, int32_t tool, const sb_pose* pose);

/* Puts the tool at the pose now, without sweeping it there in the next step: for a tool that
 * was lifted and put down elsewhere, or whose device went silent and came back, or after a
 * step refused as unstable (which leaves the tool where it was, so the next step would sweep
 * the same path again). Nodes it then overlaps are pushed to its surface. Same checks as
 * sb_tool_set_pose. (never allocates) */
SB_API sb_status sb_tool_place(sb_world* world, int32_t tool, const sb_pose* pose);

/* Copies the definition the tool was created with (shape, sizes, contact mode); its pose field
 * holds the current pose. (never allocates) */
SB_API sb_status sb_tool_get_def(const sb_world* world, int32_t tool, sb_tool_def* out_def);

/* Reads the tool's current pose. (never allocates) */
SB_API sb_status sb_tool_get_pose(const sb_world* world, int32_t tool, sb_pose* out_pose);

/* Force and torque (about the tool's centre) that the body exerted on the tool in the last step
 * that was not refused, the reaction of the nodes it holds out: what a haptic device renders. Any
 * out pointer may be NULL. out_contacts receives the number of nodes in contact.
 * (never allocates) */
SB_API sb_status sb_tool_get_wrench(const sb_world* world, int32_t tool, double out_force[3],
                                    double out_torque[3], int32_t* out_contacts);

/* Stiffness of the tool's contact now (3 x 3, row-major, N/m in scene units, symmetric positive
 * semidefinite): how the force of sb_tool_get_wrench changes, to first order, when the tool
 * moves by dx with the nodes it holds following it along their contact normals and every other
 * node still, dF = -K dx. The sum over springs with a held end of k g g^T, g = (N_a - N_b) e, with
 * N = n n^T for a node that touches the tool and presses into it (0 otherwise) and e the spring's
 * direction: the springs' stiffness seen through the contact normals (a local linear model of
 * the contact for rendering between steps; Cavusoglu & Tendick 2000). Zero without contact.
 * (never allocates) */
SB_API sb_status sb_tool_get_contact_stiffness(const sb_world* world, int32_t tool,
                                               double out_stiffness[9]);

/* ============================================================================================
 * Fracture
 * ========================================================================================== */

/* Splits node along the plane through its current position with normal plane_normal: the node's
 * tets whose centroids lie on the positive side move to a new node (same position and velocity;
 * mass shared, or duplicated per mass_split); springs follow the tets that use them.
 * *out_new_node (may be NULL) receives the new node's index. SB_ERR_INVALID if every tet of the
 * node lies on one side (nothing to split); SB_ERR_CAPACITY if no room is left.
 * (never allocates: the room was reserved when the body was added) */
SB_API sb_status sb_world_split_node(sb_world* world, int32_t node, const double plane_normal[3],
                                     int32_t* out_new_node);

/* Cuts the bodies by the plane through point with normal plane_normal (need not be unit), at the
 * current positions, finer than the mesh: every tet the plane crosses becomes two copies, each
 * with the tet's whole shape but only the material on its side of the plane (the virtual node
 * algorithm, Molino, Bao & Fedkiw 2004), and the nodes where a copy has no material are new
 * (virtual) nodes that move with it. Mass is shared between the copies by their material
 * volumes and kept to the last bit; positions and velocities are unchanged. A tet cut before is
 * not cut again, and a copy with less than a millionth of its tet's material is not made (its
 * sliver goes with the other side). The cut surface is in sb_world_get_cut_surface.
 * *out_tets_cut (may be NULL) receives the number of tets cut. SB_ERR_INVALID for a zero or
 * non-finite normal or point; SB_ERR_CAPACITY, with the world unchanged, if the tets or nodes
 * the cut needs exceed the room reserved (max_tets, max_nodes).
 * (never allocates: the room was reserved when the body was added) */
SB_API sb_status sb_world_cut_plane(sb_world* world, const double point[3],
                                    const double plane_normal[3], int32_t* out_tets_cut);

/* ============================================================================================
 * Queries
 * ========================================================================================== */

typedef struct sb_counts {
  int32_t nodes;
  int32_t springs;
  int32_t tets;
  int32_t anchored;
  int32_t capacity_nodes; /* room reserved for nodes, splits included */
  int32_t capacity_tets;  /* room reserved for tets, cut copies included */
  int32_t cut_tets;       /* tets holding part of their material (copies made by cuts) */
} sb_counts;

/* Current sizes of the world. (never allocates) */
SB_API sb_status sb_world_get_counts(const sb_world* world, sb_counts* out_counts);

/* Number of fragments: connected components of tets sharing a node. (never allocates: it uses
 * scratch inside the world, so, as for any call, not while another thread uses the world) */
SB_API sb_status sb_world_fragment_count(const sb_world* world, int32_t* out_count);

/* Fragment index of every tet, numbered 0.. in order of their lowest tet (tet_count entries).
 * (never allocates) */
SB_API sb_status sb_world_get_tet_fragments(const sb_world* world, int32_t* out, int32_t capacity);

/* Version of the world's topology (tet corners, springs, surface, fragments). It changes with
 * every body added, every node split, by fracture or by sb_world_split_node, and every cut (by
 * sb_world_cut_plane, a blade or fracture_cuts, which also add tets), and with nothing
 * else: steps without a split, anchors, poses and set_state leave it. Two worlds of a process
 * never share a value (the upper 32 bits number the world, the lower 32 count its changes), so
 * a copy of the surface can be keyed on the version alone. */
SB_API sb_status sb_world_topology_version(const sb_world* world, uint64_t* out_version);

/* Node positions, velocities (3 x nodes doubles each) and masses (nodes doubles); capacity is in
 * nodes and must be at least the node count. (never allocates) */
SB_API sb_status sb_world_get_positions(const sb_world* world, double* out, int32_t capacity);
SB_API sb_status sb_world_get_velocities(const sb_world* world, double* out, int32_t capacity);
SB_API sb_status sb_world_get_masses(const sb_world* world, double* out, int32_t capacity);

/* Rest (material) positions of the nodes; a node made by a split has its parent's.
 * (never allocates) */
SB_API sb_status sb_world_get_rest_positions(const sb_world* world, double* out, int32_t capacity);

/* 1 for anchored nodes, 0 for free ones (nodes entries). (never allocates) */
SB_API sb_status sb_world_get_anchors(const sb_world* world, uint8_t* out, int32_t capacity);

/* Overwrites positions and velocities of all nodes (3 x nodes doubles each; either may be NULL).
 * Non-finite values are refused. Anchored nodes move too and stay anchored there.
 * (never allocates) */
SB_API sb_status sb_world_set_state(sb_world* world, const double* positions,
                                    const double* velocities, int32_t node_count);

/* Overwrites the springs' rest lengths (spring_count doubles, in sb_world_get_springs' order, as
 * it returns them), e.g. to restore a snapshot taken with sb_world_get_springs, positions and
 * velocities after plastic flow (yield_strain) moved them. spring_count must be the current
 * count and every length finite and > 0. Sleeping nodes wake. (never allocates) */
SB_API sb_status sb_world_set_rest_lengths(sb_world* world, const double* rest_lengths,
                                           int32_t spring_count);

/* Tet corner indices (4 x tets); capacity is in tets. (never allocates) */
SB_API sb_status sb_world_get_tets(const sb_world* world, int32_t* out, int32_t capacity);

/* Spring end nodes (2 x springs) and rest lengths (springs; may be NULL); capacity in springs.
 * (never allocates) */
SB_API sb_status sb_world_get_springs(const sb_world* world, int32_t* out_ends,
                                      double* out_rest_lengths, int32_t capacity);

/* Stiffness k of eq. 5 of each spring (springs entries, in sb_world_get_springs' order): def's
 * spring_k for every spring in the paper's mode until a split shares a duplicated spring's k
 * between its copies (each keeps k x its tets / the spring's tets before), from the tets sharing
 * it with youngs_modulus.
 * For stability bounds and energies. (never allocates) */
SB_API sb_status sb_world_get_spring_stiffness(const sb_world* world, double* out,
                                               int32_t capacity);

/* Boundary triangles of the current topology, wound outward (3 x count node indices); per
 * triangle 1 if it is a crack face (inside the body when it was added), else 0; and the tet each
 * triangle is a face of. Any buffer may be NULL; with all three NULL only *out_count is set.
 * capacity is in triangles; *out_count is always the number of triangles, and when it exceeds
 * capacity the call returns SB_ERR_CAPACITY with the first capacity triangles written. The
 * order is deterministic (tet order, then face order). (never allocates) */
SB_API sb_status sb_world_get_surface(const sb_world* world, int32_t* out_triangles,
                                      uint8_t* out_crack, int32_t* out_tets, int32_t capacity,
                                      int32_t* out_count);

/* Per tet, bit f set when its face f (the one opposite corner f) was on the body's surface when
 * the body was added (a cut copy has its tet's): what sb_world_get_surface's crack flag is made
 * of, for callers that derive the surface from sb_world_get_tets themselves. capacity is in tets.
 * (never allocates) */
SB_API sb_status sb_world_get_tet_outer_faces(const sb_world* world, uint8_t* out,
                                              int32_t capacity);

/* The surface of the material inside cut tets (sb_world_cut_plane, a blade, fracture's cuts), in
 * world coordinates at the current positions, 9 doubles a triangle (3 corners x, y, z): each
 * cut copy's face on its cut plane (crack 1), wound out of its material, and the part of each of
 * its boundary faces that holds material (crack as in sb_world_get_surface). sb_world_get_surface
 * reports a cut copy's faces whole (its nodes where it has no material included): a renderer
 * draws these triangles instead of those faces, the ones whose tet is in out_tets. Buffers,
 * capacity and *out_count as for sb_world_get_surface. (never allocates) */
SB_API sb_status sb_world_get_cut_surface(const sb_world* world, double* out_positions,
                                          uint8_t* out_crack, int32_t* out_tets, int32_t capacity,
                                          int32_t* out_count);

typedef struct sb_mesh_quality {
  int32_t tets;                 /* tets measured (all of the world's) */
  double min_edge, max_edge;    /* shortest and longest rest edge of any tet */
  double min_dihedral_deg;      /* smallest dihedral angle of any tet (regular tet: 70.53) */
  double max_dihedral_deg;      /* largest (regular tet: 70.53; a sliver: near 180) */
  double max_radius_edge_ratio; /* worst circumradius / shortest edge (regular: 0.612) */
  int32_t worst_radius_edge_tet;
  double min_height_edge_ratio; /* smallest height of a tet over its longest edge (regular:
                                   0.816; a sliver or a needle: near 0) */
  int32_t min_height_tet;       /* the tet with it */
} sb_mesh_quality;

/* Shape quality of the bodies at rest (splits do not change it: tets keep their rest shape), so
 * that slivers are seen before they are simulated. SB_ERR_STATE with no body. (never allocates) */
SB_API sb_status sb_world_get_mesh_quality(const sb_world* world, sb_mesh_quality* out_quality);

typedef enum sb_warning {
  SB_WARN_UNSTABLE = 0,         /* a step diverged and was rolled back */
  SB_WARN_SPLIT_DEFERRED = 1,   /* a split waited for a later step (budget) */
  SB_WARN_CAPACITY = 2,         /* a split was skipped: no room reserved for another node */
  SB_WARN_CG_NOT_CONVERGED = 3, /* implicit Euler hit its iteration cap */
  SB_WARN_UNSPLITTABLE = 4,     /* an over-stretched spring had no end node that could split */
  SB_WARN_TOOL_SWEEP_LIMIT = 5, /* a tool jumped over 10 body diagonals in a step: not swept,
                                   it touched the body at its new pose only */
  SB_WARN_COUNT = 6
} sb_warning;

/* Short constant name of a warning kind; never NULL. (never allocates) */
SB_API const char* sb_warning_name(sb_warning warning);

typedef struct sb_step_events {
  int32_t splits;                  /* node splits by fracture during the last sb_world_step call */
  int32_t splits_deferred;         /* over-stretched springs left for later by the budget */
  int32_t tets_cut;                /* tets cut (by fracture or a blade) during the call */
  int32_t warnings[SB_WARN_COUNT]; /* warnings raised during the last call, by kind */
} sb_step_events;

/* What happened during the last sb_world_step call. (never allocates) */
SB_API sb_status sb_world_get_events(const sb_world* world, sb_step_events* out_events);

/* Total warnings of one kind since the world was created. (never allocates) */
SB_API sb_status sb_world_warning_count(const sb_world* world, sb_warning warning,
                                        int64_t* out_count);

typedef struct sb_stats {
  int64_t steps;              /* steps taken since creation (rolled-back ones excluded) */
  double time;                /* simulated seconds */
  double last_step_seconds;   /* wall-clock seconds of the last step (diagnostic only) */
  int64_t splits_total;       /* node splits since creation (scripted ones included) */
  int32_t cg_iterations;      /* implicit Euler: iterations of the last solve */
  double kinetic_energy;      /* sum of m v^2 / 2 over the nodes */
  double elastic_energy;      /* sum of k (l - l0)^2 / 2 over the springs */
  double total_mass;          /* sum of node masses (compensated sum) */
  double momentum[3];         /* sum of m v over the free (not anchored) nodes */
  double angular_momentum[3]; /* sum of x cross m v over the free nodes, about the origin */
  int32_t sleeping_nodes;     /* nodes asleep now (see sleep_speed) */
  int32_t active_springs;     /* springs computed by the last completed step's force pass */
} sb_stats;

/* Statistics of the current state (energies and momenta are computed by this call).
 * (never allocates) */
SB_API sb_status sb_world_get_stats(const sb_world* world, sb_stats* out_stats);

/* A 64-bit hash of everything that evolves: node positions, velocities, masses and the tet
 * corners' mass shares, rest positions, anchors, topology (tets, springs, rest lengths, the
 * springs' k when they come from a material, and the per-node incidence lists whose order steers
 * later splits), sleep state, tools (alive, poses, wrenches), steps, time and split count. Equal
 * hashes after two runs mean bit-identical state (determinism checks); on one platform, release,
 * sanitizer, shared and static builds give the same value. (never allocates) */
SB_API sb_status sb_world_state_hash(const sb_world* world, uint64_t* out_hash);

#ifdef __cplusplus
}
#endif

#endif /* SOFTBREAK_SOFTBREAK_H */
