// One step: a fixed list of stages (DESIGN: forces -> integrator -> contact -> checks ->
// fracture). Each substep integrates from one buffer into the other, so a step that diverges is
// undone by not swapping; fracture runs once per step, after the checks, so topology never needs
// undoing.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "core/blade_stage.hpp"
#include "core/contact_stage.hpp"
#include "core/fragment_stage.hpp"
#include "base/error.hpp"
#include "core/world.hpp"
#include "fracture/fracture.hpp"
#include "physics/integrators.hpp"
#include "core/sleep.hpp"
#include "physics/springs.hpp"

namespace sb {

namespace {

// What the step takes from the world's scratch arena for its whole length: the over-stretched
// springs found by the last force pass (read by fracture) and, with substeps, the state at the
// start (a rollback's copy).
struct StepScratch {
  SplitCandidate* candidates = nullptr;  // (spring_capacity) when fracture is on
  int32_t candidate_count = 0;
  double* start_x = nullptr;  // (3 x saved nodes) when substeps > 1
  double* start_v = nullptr;
  // The nodes saved: every node, or with the pass over the awake set only the awake ones (the
  // only ones a step moves: sleepers and anchors hold the same position in both buffers).
  const int32_t* saved = nullptr;  // node indices, nullptr: nodes 0..saved_count-1
  int32_t saved_count = 0;
};

// The start of a substepped step, for a rollback: positions and velocities of the saved nodes.
void save_start(const sb_world* w, const StepScratch& s) {
  const double *x = w->pos(), *v = w->vel();
  if (!s.saved) {
    std::memcpy(s.start_x, x, sizeof(double) * 3 * size_t(s.saved_count));
    std::memcpy(s.start_v, v, sizeof(double) * 3 * size_t(s.saved_count));
    return;
  }
  for (int32_t j = 0; j < s.saved_count; ++j)
    for (int d = 0; d < 3; ++d) {
      s.start_x[3 * j + d] = x[3 * s.saved[j] + d];
      s.start_v[3 * j + d] = v[3 * s.saved[j] + d];
    }
}

void restore_start(sb_world* w, const StepScratch& s) {
  double *x = w->pos(), *v = w->vel();
  if (!s.saved) {
    std::memcpy(x, s.start_x, sizeof(double) * 3 * size_t(s.saved_count));
    std::memcpy(v, s.start_v, sizeof(double) * 3 * size_t(s.saved_count));
    return;
  }
  for (int32_t j = 0; j < s.saved_count; ++j)
    for (int d = 0; d < 3; ++d) {
      x[3 * s.saved[j] + d] = s.start_x[3 * j + d];
      v[3 * s.saved[j] + d] = s.start_v[3 * j + d];
    }
}

// The guard's parameters: f_a0 = guard_force x k x h with the one k, or each tet's (the mean of
// its springs' k; in the paper's mode once a cut made copies, the one k scaled by the copy's
// material, fracture/cut.hpp).
GuardParams guard_params(const sb_world* w) {
  const Topology& topo = w->topo;
  const bool per_tet = topo.material_springs || topo.cut_copies > 0;
  return GuardParams{w->def.guard_distance,
                     per_tet ? w->def.guard_force : w->def.guard_force * w->def.spring_k,
                     per_tet ? topo.tet_k.data() : nullptr,
                     topo.tet_rest_height.data(),
                     topo.tet_max_height.data(),
                     w->def.guard_ramp};
}

// The pass over every node in chunks for the world's pool (one thread runs them in turn). Each
// chunk writes only its own index range, so the result is the same bits whoever runs which
// chunk and equal to the spring-order scatter of spring_forces (the gather adds in its order).
//   job 1: per-spring forces (spring chunks) and how far each node is from where the guard's
//          bounds were made (node chunks), from x alone;
//   job 2: each node's force gathered from its row (node chunks) and the tets the guard must
//          look at (tet chunks, which need job 1's longest spring), from the six volumes of the
//          blocks of tets that a bound cannot pass over (GuardBlocks);
//   then, on the caller's thread, eq. 6 on those few tets in tet order (it adds to the forces).
struct ForcePass {
  const Topology* topo;
  const double* x;
  double* f;
  SpringView springs;
  TetView tets;
  GuardParams guard;
  double stretch_limit;
  double* F;                   // (4 x springs)
  double* vol6;                // (tets)
  int32_t* flagged;            // (tets) per tet chunk, from its first tet
  SplitCandidate* candidates;  // per spring chunk, from its first spring; NULL: fracture off
  int32_t* candidate_counts;   // (spring chunks)
  double* chunk_max_len2;      // (spring chunks)
  int32_t* flagged_counts;     // (tet chunks)
  int32_t* exact_counts;       // (tet chunks) blocks whose volumes were computed
  GuardBlocks* blocks;
  int32_t spring_chunks, tet_chunks, node_chunks;
  const int32_t* order;  // job chunk -> this pass's chunk (see merge_chunks)
  double max_len2;
};

// The chunks of two kinds (a spring or node chunks, then b tet chunks) in one job, merged by
// their place in their own array, so that each thread's contiguous share of a job (WorkerPool)
// is the same part of the body for both kinds and in every job: what a thread wrote, it mostly
// reads next (its cache, not the other core's). order[c] is a chunk of the first kind (< a) or
// a + a chunk of the second.
void merge_chunks(int32_t a, int32_t b, int32_t* order) {
  int32_t i = 0, j = 0, c = 0;
  while (i < a || j < b) {
    const bool first = j >= b || (i < a && int64_t(2 * i + 1) * b <= int64_t(2 * j + 1) * a);
    order[c++] = first ? i++ : a + j++;
  }
}

// Chunk c of job 1: a spring chunk (c < spring chunks) or a node chunk's drift.
void force_job_springs_and_drift_one(ForcePass& p, int32_t c) {
  if (c >= p.spring_chunks) {
    const int32_t n0 = (c - p.spring_chunks) * kNodeChunk;
    guard_node_drift(*p.blocks, n0, std::min(p.topo->node_count, n0 + kNodeChunk), p.x);
    return;
  }
  const int32_t s0 = c * kSpringChunk, s1 = std::min(p.springs.count, s0 + kSpringChunk);
  p.chunk_max_len2[c] =
      spring_pass_range(p.springs, s0, s1, p.x, p.stretch_limit, p.F,
                        p.candidates ? p.candidates + s0 : nullptr, &p.candidate_counts[c]);
}

void force_job_springs_and_drift(void* ctx, int32_t job_chunk) {
  ForcePass& p = *static_cast<ForcePass*>(ctx);
  force_job_springs_and_drift_one(p, p.order[job_chunk]);
}

// Chunk c of job 2: a node chunk's gather (c < node chunks) or a tet chunk's guard.
void force_job_gather_and_flag_one(ForcePass& p, int32_t c) {
  if (c < p.node_chunks) {
    const int32_t n0 = c * kNodeChunk;
    gather_spring_forces(*p.topo, n0, std::min(p.topo->node_count, n0 + kNodeChunk), p.F, p.f);
    return;
  }
  const int32_t k = c - p.node_chunks, t0 = k * kTetChunk;
  p.flagged_counts[k] =
      guard_flag_blocks(p.tets, p.guard, t0, std::min(p.tets.count, t0 + kTetChunk), p.max_len2,
                        p.x, *p.blocks, p.vol6, p.flagged + t0, &p.exact_counts[k]);
}

void force_job_gather_and_flag(void* ctx, int32_t job_chunk) {
  ForcePass& p = *static_cast<ForcePass*>(ctx);
  force_job_gather_and_flag_one(p, p.order[job_chunk]);
}

static_assert(kTetChunk % kTetBlock == 0, "a chunk of tets holds whole blocks (GuardBlocks)");
static_assert(kNodeChunk % GuardBlocks::kDriftChunk == 0, "node chunks hold whole drift chunks");
static_assert(kNodeChunk == Topology::kRowChunk, "row_chunk_max is kept by node chunk");

int32_t chunks_of(int32_t count, int32_t chunk) {
  return (count + chunk - 1) / chunk;
}

bool stage_forces_all_nodes(sb_world* w, const double* x, StepScratch& step) {
  Topology& topo = w->topo;
  topo.refresh_rows();  // the rows the splits since the last pass changed (O(their degree))
  const ScratchScope scope(w->scratch);
  ForcePass p;
  p.topo = &topo;
  p.x = x;
  p.f = w->f.data();
  p.springs = all_springs(topo);
  if (!topo.material_springs && !topo.k_shared)
    p.springs.k = nullptr, p.springs.k_uniform = w->def.spring_k;
  const bool guard = w->def.inversion_guard != 0;
  p.tets = all_tets(topo);
  p.guard = guard_params(w);
  p.stretch_limit = w->def.stretch_limit;
  p.spring_chunks = chunks_of(p.springs.count, kSpringChunk);
  p.tet_chunks = guard ? chunks_of(p.tets.count, kTetChunk) : 0;
  p.node_chunks = chunks_of(topo.node_count, kNodeChunk);
  p.F = w->scratch.take<double>(4 * size_t(topo.spring_capacity));
  p.vol6 = w->scratch.take<double>(size_t(topo.tet_count));
  p.flagged = w->scratch.take<int32_t>(size_t(topo.tet_count));
  p.candidate_counts = w->scratch.take<int32_t>(size_t(p.spring_chunks) + 1);
  p.chunk_max_len2 = w->scratch.take<double>(size_t(p.spring_chunks) + 1);
  p.flagged_counts = w->scratch.take<int32_t>(size_t(p.tet_chunks) + 1);
  p.exact_counts = w->scratch.take<int32_t>(size_t(p.tet_chunks) + 1);
  const size_t most_chunks = size_t(std::max(p.spring_chunks, p.tet_chunks) + p.node_chunks);
  int32_t* order = w->scratch.take<int32_t>(most_chunks + 1);
  if (!p.F || !p.vol6 || !p.flagged || !p.candidate_counts || !p.chunk_max_len2 ||
      !p.flagged_counts || !p.exact_counts || !order)
    return false;
  p.candidates = step.candidates;
  p.order = order;
  p.blocks = &w->guard_blocks;
  if (guard) guard_blocks_begin(w->guard_blocks, topo, x);
  WorkerPool& pool = *w->pool;
  const int32_t drift_chunks = guard ? p.node_chunks : 0;
  if (pool.threads() == 1) {
    // One thread: the same chunks, each node chunk gathered as soon as the spring chunks its rows
    // name are computed (Topology::row_chunk_max), so that most spring forces are read back
    // from the cache that just wrote them rather than after the whole pass (6 MB at 40x40x20).
    // Each node's sum is its own, so the order of the chunks changes no bit.
    int32_t* first = order;                       // (spring chunks) node chunks due after it
    int32_t* next = order + p.spring_chunks + 1;  // (node chunks) the next due with it
    const int32_t last = std::max(p.spring_chunks - 1, 0);
    std::fill(first, first + last + 1, -1);
    for (int32_t c = p.node_chunks - 1; c >= 0; --c) {
      const int32_t due = std::min(last, std::max(topo.row_chunk_max[size_t(c)], 0) / kSpringChunk);
      next[c] = first[due];
      first[due] = c;
    }
    for (int32_t c = 0; c < drift_chunks; ++c)
      force_job_springs_and_drift_one(p, p.spring_chunks + c);
    for (int32_t k = 0; k <= last; ++k) {
      if (k < p.spring_chunks) force_job_springs_and_drift_one(p, k);
      for (int32_t c = first[k]; c >= 0; c = next[c]) force_job_gather_and_flag_one(p, c);
    }
  } else {
    merge_chunks(p.spring_chunks, drift_chunks, order);
    pool.run(p.spring_chunks + drift_chunks, force_job_springs_and_drift, &p);
  }
  p.max_len2 = 0;
  for (int32_t c = 0; c < p.spring_chunks; ++c)
    p.max_len2 = std::max(p.max_len2, p.chunk_max_len2[c]);
  step.candidate_count = p.candidates ? join_chunk_lists(p.candidates, p.spring_chunks,
                                                         kSpringChunk, p.candidate_counts)
                                      : 0;
  if (pool.threads() == 1) {
    for (int32_t k = 0; k < p.tet_chunks; ++k) force_job_gather_and_flag_one(p, p.node_chunks + k);
  } else {
    merge_chunks(p.node_chunks, p.tet_chunks, order);
    pool.run(p.node_chunks + p.tet_chunks, force_job_gather_and_flag, &p);
  }
  int32_t exact = 0;
  for (int32_t k = 0; k < p.tet_chunks; ++k) {
    guard_apply_listed(p.tets, p.guard, x, p.flagged + size_t(k) * kTetChunk, p.flagged_counts[k],
                       p.vol6, p.f);
    exact += p.exact_counts[k];
  }
  w->guard_blocks.exact_blocks += exact;
  w->guard_blocks.skipped_blocks += chunks_of(p.tets.count, kTetBlock) * int32_t(guard) - exact;
  return true;
}

// Stage 1: internal forces at x: springs (eq. 5, collecting over-stretched ones for eq. 7) and
// the inversion guard (eq. 6). Its per-spring forces and per-tet volumes are scratch for the
// stage alone. False when the scratch arena is too small (a sizing bug).
bool stage_forces(sb_world* w, const double* x, StepScratch& step) {
  if (!w->awake_pass) return stage_forces_all_nodes(w, x, step);
  // Over the awake set, on the caller's thread. Tried on the pool (the listed springs and tets in
  // chunks, the scatter and the guard's tets serial, the integrator and the broad phase over the
  // awake list in chunks: the same bits), 2 threads made the 40x40x20 press 1.7x slower at 5 %
  // awake (a 60 µs step) and 0.9x at 14 % (bench_step): the awake list is in no spatial order,
  // so no thread's share of one job is its share of the next.
  const Topology& topo = w->topo;
  const ScratchScope scope(w->scratch);
  double* spring_scratch = w->scratch.take<double>(4 * size_t(topo.spring_capacity));
  double* tet_scratch = w->scratch.take<double>(size_t(topo.tet_count));
  if (!spring_scratch || !tet_scratch) return false;
  sleep_zero_forces(w);  // what its lists add to
  // Springs between two sleeping nodes are skipped (their force moves nothing).
  SpringView springs{w->active_count, w->active_ends.data(), w->active_rest.data(),
                     w->active_k.data()};
  // The paper's mode: one k for every spring, read once rather than from a per-spring array
  // (until a split shares a spring's k between its copies).
  if (!topo.material_springs && !topo.k_shared)
    springs.k = nullptr, springs.k_uniform = w->def.spring_k;
  const double max_len2 =
      spring_forces(springs, x, w->f.data(), w->def.stretch_limit, step.candidates,
                    &step.candidate_count, spring_scratch, topo.spring_capacity);
  if (!step.candidates) step.candidate_count = 0;
  if (w->def.inversion_guard) {
    const TetView tets{w->active_tet_count, w->active_tet_nodes.data(), w->active_tet_ids.data()};
    inversion_guard(tets, guard_params(w), x, max_len2, w->f.data(), tet_scratch);
  }
  return true;
}

// The explicit integrator over every node in chunks of kNodeChunk for the pool; each chunk's
// sums are its own and are added in chunk order, so they too are the same for any thread count.
struct IntegratePass {
  sb_integrator method;
  int32_t nodes;
  const double *coef, *mass, *g, *x0, *v0, *f;
  const uint8_t* fixed;
  double *x1, *v1;
  StepSums* sums;  // (chunks)
  // (chunks) where each chunk's free nodes ended, for contact to pass over far ones; NULL
  // without tools (no contact stage follows)
  NodeBox* boxes;
};

void integrate_job(void* ctx, int32_t c) {
  IntegratePass& p = *static_cast<IntegratePass*>(ctx);
  const int32_t n0 = c * kNodeChunk, n = std::min(p.nodes, n0 + kNodeChunk) - n0;
  const size_t i3 = 3 * size_t(n0);
  p.sums[c] = integrate_explicit(p.method, n, p.coef + kCoefPerNode * size_t(n0), p.mass + n0,
                                 p.fixed + n0, p.g, p.x0 + i3, p.v0 + i3, p.f + i3, p.x1 + i3,
                                 p.v1 + i3, p.boxes ? &p.boxes[c] : nullptr);
}

// Stage 2: the integrator, from (x0, v0) into (x1, v1); implicit Euler's Jacobian and CG vectors
// are scratch for the stage alone. False when the scratch arena is too small.
bool stage_integrate(sb_world* w, double h, const double* x0, const double* v0, double* x1,
                     double* v1, StepSums* sums) {
  const Topology& topo = w->topo;
  w->node_boxes_valid = false;  // (set by the explicit pass over every node)
  if (w->def.integrator == SB_INTEGRATOR_IMPLICIT_EULER) {
    const ScratchScope scope(w->scratch);
    const size_t n3 = 3 * size_t(topo.node_capacity);
    double* jacobian = w->scratch.take<double>(6 * size_t(topo.spring_capacity));
    double* cg[6];
    for (double*& c : cg) c = w->scratch.take<double>(n3);
    for (double* c : cg)
      if (!c) return false;
    if (!jacobian) return false;
    ImplicitSolve solve;
    if (w->awake_pass) {
      // over the awake nodes and the listed springs (sleepers and anchors held still)
      const SpringView springs{w->active_count, w->active_ends.data(), w->active_rest.data(),
                               w->active_k.data()};
      *sums = integrate_implicit_list(
          springs, w->awake.data(), w->awake_count, w->awake_slot.data(), h, w->mass.data(),
          w->damping.data(), w->fixed.data(), w->def.gravity, x0, v0, w->f.data(), x1, v1, jacobian,
          cg, w->def.cg_max_iterations, w->def.cg_tolerance, &solve);
    } else {
      *sums = integrate_implicit(topo, h, w->mass.data(), w->damping.data(), w->fixed.data(),
                                 w->def.gravity, x0, v0, w->f.data(), x1, v1, jacobian, cg,
                                 w->def.cg_max_iterations, w->def.cg_tolerance, &solve);
    }
    w->cg_iterations = solve.iterations;
    if (!solve.converged) w->warn(SB_WARN_CG_NOT_CONVERGED);
    return true;
  }
  if (w->awake_pass) {
    *sums =
        integrate_explicit_list(w->def.integrator, w->awake.data(), w->awake_count, w->coef.data(),
                                w->mass.data(), w->def.gravity, x0, v0, w->f.data(), x1, v1);
    return true;
  }
  const ScratchScope scope(w->scratch);
  const int32_t chunks = chunks_of(topo.node_count, kNodeChunk);
  IntegratePass p{w->def.integrator,
                  topo.node_count,
                  w->coef.data(),
                  w->mass.data(),
                  w->def.gravity,
                  x0,
                  v0,
                  w->f.data(),
                  w->fixed.data(),
                  x1,
                  v1,
                  w->scratch.take<StepSums>(size_t(chunks) + 1),
                  w->tools.empty() ? nullptr : w->node_boxes.data()};
  if (!p.sums) return false;
  w->pool->run(chunks, integrate_job, &p);
  w->node_boxes_valid = p.boxes != nullptr;
  *sums = StepSums{};
  for (int32_t c = 0; c < chunks; ++c) {
    sums->kinetic += p.sums[c].kinetic;
    sums->checksum += p.sums[c].checksum;
  }
  return true;
}

// Stage 6: plastic flow (off unless def.yield_strain > 0), once a step over the springs. After
// the checks, so a step rolled back never moved a rest length; after fracture, which judged the
// springs by the rest lengths the force pass saw.
void stage_plastic(sb_world* w) {
  Topology& topo = w->topo;
  const PlasticParams p{w->def.yield_strain, std::min(1.0, w->def.plastic_creep_rate * w->def.dt),
                        w->def.plastic_max_strain};
  // With the pass over the awake set, over its listed springs (a spring between two sleepers
  // keeps its length, and its rest length waits with them), unless a split this step renumbered
  // the springs.
  const bool listed =
      w->awake_pass && w->active_count >= 0 && w->gathered_topology == w->topology_version;
  const int32_t changed = plastic_flow(
      listed ? w->active_count : topo.spring_count, listed ? w->active_ids.data() : nullptr,
      topo.spring_nodes.data(), topo.spring_rest0.data(), topo.spring_rest.data(), w->pos(), p);
  if (changed > 0) w->listed_values_stale = true;  // the awake pass's copy of rest lengths
}

sb_status scratch_too_small(const sb_world* w, const char* stage) {
  return fail(SB_ERR_INTERNAL,
              "step %lld: the %s stage needs more scratch than the %zu bytes reserved (a "
              "softbreak bug: please report it); nothing was changed",
              (long long)w->steps, stage, w->scratch.capacity());
}

}  // namespace

sb_status world_step(sb_world* w) {
  const auto start = std::chrono::steady_clock::now();
  const int32_t S = w->def.substeps;
  const double h = w->def.dt / S;
  if (w->coef_h != h) world_refresh_constants(w);
  if (w->def.sleep_speed > 0) {
    // Sleeping: first wake what the tools may reach in this step, then run over the awake set
    // (or over every node when most are awake: sleep_use_awake_pass).
    sleep_wake_near_tools(w, kMaxSweep * w->body_diagonal);
    w->awake_pass = sleep_use_awake_pass(w);
    if (w->awake_pass) {
      sleep_gather_awake(w);
    } else {
      w->active_count = -1;
      sleep_forget_lists(w);
    }
  } else {
    // Sleeping off: every spring and tet. Skipping the springs between two anchored nodes
    // (the paper block's bottom layer, a tenth of its springs) needed a list rebuilt over the
    // whole mesh after every split, a spike of 1.6 ms per split at 40x40x20; the forces those
    // springs add land on anchored nodes only, which nothing reads, so the result is the same.
    w->awake_pass = false;
    sleep_forget_lists(w);
    w->active_count = -1;
  }
  const int32_t pass_springs = w->active_count >= 0 ? w->active_count : w->topo.spring_count;
  const ScratchScope scope(w->scratch);  // the step gives back all it took, however it ends
  StepScratch step;
  if (w->def.fracture)
    step.candidates = w->scratch.take<SplitCandidate>(size_t(w->topo.spring_capacity));
  if (S > 1) {
    // (fragment contact may move any node)
    const bool awake_only = w->awake_pass && !w->def.fragment_contact;
    step.saved = awake_only ? w->awake.data() : nullptr;
    step.saved_count = awake_only ? w->awake_count : w->topo.node_count;
    step.start_x = w->scratch.take<double>(3 * size_t(step.saved_count));
    step.start_v = w->scratch.take<double>(3 * size_t(step.saved_count));
    if (!step.start_x || !step.start_v) return scratch_too_small(w, "substep");
    save_start(w, step);
  }
  if (w->def.fracture && !step.candidates) return scratch_too_small(w, "fracture");
  // Contact rewrites the tools' wrenches during the step; a rollback puts them back.
  for (Tool& t : w->tools) {
    std::memcpy(t.saved_force, t.force, sizeof t.force);
    std::memcpy(t.saved_torque, t.torque, sizeof t.torque);
    t.saved_contacts = t.contacts;
  }
  const int32_t cg_iterations = w->cg_iterations;
  for (int32_t s = 0; s < S; ++s) {
    const int nxt = 1 - w->cur;
    const double* x0 = w->x[w->cur].data();
    const double* v0 = w->v[w->cur].data();
    double* x1 = w->x[nxt].data();
    double* v1 = w->v[nxt].data();
    StepSums sums;
    ContactCheck touched;
    const char* short_of = !stage_forces(w, x0, step)                      ? "force"
                           : !stage_integrate(w, h, x0, v0, x1, v1, &sums) ? "integrator"
                                                                           : nullptr;
    if (!short_of && !w->tools.empty()) {
      touched = contact_stage(w, double(s) / S, double(s + 1) / S, h, x0, x1, v1);
      if (!touched.scratch) short_of = "contact";
    }
    // Stage 3b: broken pieces kept out of each other (off unless def.fragment_contact).
    if (!short_of && w->def.fragment_contact) fragment_contact_stage(w, x1, v1);
    // Undoes this step: every readable value as before it (what to render instead is the
    // caller's choice).
    auto roll_back = [&] {
      if (S > 1) restore_start(w, step);
      for (Tool& t : w->tools) {
        std::memcpy(t.force, t.saved_force, sizeof t.force);
        std::memcpy(t.torque, t.saved_torque, sizeof t.torque);
        t.contacts = t.saved_contacts;
      }
      w->cg_iterations = cg_iterations;
    };
    if (short_of) {
      roll_back();
      return scratch_too_small(w, short_of);
    }
    // Stage 4: checks, of the integrator's sums and of the nodes contact moved afterwards. A
    // diverged step leaves the current buffers as they were before it.
    const bool nan = !std::isfinite(sums.checksum) || !touched.finite;
    const bool by_contact = !(touched.kinetic <= w->energy_limit);
    if (nan || by_contact || !(sums.kinetic <= w->energy_limit)) {
      roll_back();
      w->warn(SB_WARN_UNSTABLE);
      if (by_contact && !nan)
        return fail(SB_ERR_UNSTABLE,
                    "step %lld: a tool dragged nodes past the kinetic energy limit (%g J; it moved "
                    "too far in one step): rolled back; move tools by less per step",
                    (long long)w->steps, w->energy_limit);
      return fail(SB_ERR_UNSTABLE,
                  "step %lld diverged (%s) with the %s integrator at dt = %g: rolled back; use a "
                  "smaller dt, more substeps or the implicit integrator",
                  (long long)w->steps, nan ? "non-finite state" : "kinetic energy above limit",
                  sb_integrator_name(w->def.integrator), w->def.dt);
    }
    w->cur = nxt;
  }
  w->force_pass_springs = pass_springs;
  // Stage 4b: blades cut what they swept through this step (core/blade_stage.hpp).
  for (const Tool& t : w->tools)
    if (t.alive && t.blade) {
      int32_t* list = w->scratch.take<int32_t>(size_t(w->topo.tet_capacity));
      if (!list) return scratch_too_small(w, "blade");
      blade_cut_stage(w, list);
      break;
    }
  for (Tool& t : w->tools) {
    for (int k = 0; k < 3; ++k) t.last_motion[k] = t.pose.position[k] - t.pose_prev.position[k];
    t.pose_prev = t.pose;
  }
  // Stage 5: fracture, once per step on the over-stretched springs of the last force pass.
  if (w->def.fracture) fracture_stage(w, step.candidates, step.candidate_count);
  if (w->def.yield_strain > 0) stage_plastic(w);
  // Stage 7: sleeping (off unless def.sleep_speed > 0).
  sleep_stage(w);
  ++w->steps;
  w->time += w->def.dt;
  w->last_step_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return SB_OK;
}

}  // namespace sb
