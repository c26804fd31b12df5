#include "core/contact_stage.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "contact/pose.hpp"
#include "core/world.hpp"

namespace sb {

namespace {

// The broad phase over every node in node chunks for the world's pool: each chunk lists its own
// nodes from its first node's slot of out, and the lists are joined in chunk order (node order,
// as one pass would list them).
struct BroadPhase {
  const SweptTool* tool;
  const uint8_t* fixed;
  const double *x0, *x1;
  int32_t nodes;
  int32_t* out;
  int32_t* counts;       // (chunks)
  const NodeBox* boxes;  // (chunks) where the chunks' free nodes are, or NULL
  uint8_t* passed;       // (chunks) 1: passed over by its box
};

void broad_phase_job(void* ctx, int32_t c) {
  BroadPhase& p = *static_cast<BroadPhase*>(ctx);
  const int32_t n0 = c * kNodeChunk, n1 = std::min(p.nodes, n0 + kNodeChunk);
  // a chunk no node of which can reach the tool lists nothing: passed over (the same list)
  p.passed[c] = p.boxes && contact_box_out_of_reach(*p.tool, p.boxes[c]);
  if (p.passed[c]) {
    p.counts[c] = 0;
    return;
  }
  p.counts[c] = contact_broad_phase_range(*p.tool, n0, n1, p.fixed, p.x0, p.x1, p.out + n0);
}

// boxes: the integrator's boxes of the node chunks while x1 is still its output (for the first
// tool: a tool's contact moves nodes), else NULL.
int32_t broad_phase_all_nodes(sb_world* w, const SweptTool& st, const double* x0, const double* x1,
                              int32_t* out, int32_t* counts, const NodeBox* boxes,
                              uint8_t* passed) {
  const int32_t nodes = w->topo.node_count, chunks = (nodes + kNodeChunk - 1) / kNodeChunk;
  BroadPhase p{&st, w->fixed.data(), x0, x1, nodes, out, counts, boxes, passed};
  w->pool->run(chunks, broad_phase_job, &p);
  for (int32_t c = 0; c < chunks; ++c) w->contact.chunks_passed_over += passed[c];
  return join_chunk_lists(out, chunks, kNodeChunk, counts);
}

}  // namespace

bool tool_uses_tets(const sb_world* w, const Tool& tool) {
  if (tool.contact == SB_CONTACT_TETS) return true;
  if (tool.contact == SB_CONTACT_NODES) return false;
  // A tool narrower than 0.75 of a cell can sit between nodes of a face (the farthest a face
  // point is from its nearest node is half a face diagonal, ~0.71 of a cell edge).
  return shape_min_half_width(tool.shape) < 0.75 * w->median_edge;
}

ContactCheck contact_stage(sb_world* w, double s0, double s1, double h, const double* x0,
                           double* x1, double* v1) {
  ContactCheck check;
  const Topology& topo = w->topo;
  ContactMarks& scratch = w->contact;
  const ScratchScope scope(w->scratch);  // given back when contact ends
  const size_t n = size_t(topo.node_capacity);
  int32_t* candidates = w->scratch.take<int32_t>(n);
  int32_t* held = w->scratch.take<int32_t>(n);
  double* normals = w->scratch.take<double>(3 * n);
  int32_t* chunk_counts = w->scratch.take<int32_t>(n / kNodeChunk + 1);
  uint8_t* chunk_passed = w->scratch.take<uint8_t>(n / kNodeChunk + 1);
  if (!candidates || !held || !normals || !chunk_counts || !chunk_passed) {
    check.scratch = false;
    return check;
  }
  // The reaction's skin (sb_world_def.contact_skin): its lists, and the broad phase's reach
  // widened by it so that every node within it is a candidate.
  ContactSkin skin;
  skin.width = w->def.contact_skin * w->median_edge;
  if (skin.width > 0) {
    skin.nodes = w->scratch.take<int32_t>(n);
    skin.normals = w->scratch.take<double>(3 * n);
    skin.weights = w->scratch.take<double>(n);
    if (!skin.nodes || !skin.normals || !skin.weights) {
      check.scratch = false;
      return check;
    }
  }
  // Within this distance of the surface a node counts as touching the tool (a twentieth of a
  // cell: nodes held in the last step sit on the surface up to rounding).
  const double touch = 0.05 * w->median_edge, touch2 = touch * touch;
  bool integrated_x1 = w->node_boxes_valid;  // x1 as the integrator left it, its boxes valid
  for (Tool& tool : w->tools) {
    if (!tool.alive) continue;
    tool.force[0] = tool.force[1] = tool.force[2] = 0;
    tool.torque[0] = tool.torque[1] = tool.torque[2] = 0;
    tool.contacts = 0;
    // A tool that jumped farther than kMaxSweep body diagonals in one step was put somewhere
    // else, not moved through the body: sweeping it would drag every node on its way along (and
    // at astronomic distances overflow the tests). It touches the body at its new pose only.
    const double* p0 = tool.pose_prev.position;
    const double* p1 = tool.pose.position;
    const double jump =
        std::sqrt((p1[0] - p0[0]) * (p1[0] - p0[0]) + (p1[1] - p0[1]) * (p1[1] - p0[1]) +
                  (p1[2] - p0[2]) * (p1[2] - p0[2]));
    const bool teleport = !(jump <= kMaxSweep * w->body_diagonal);
    if (teleport && s0 == 0) w->warn(SB_WARN_TOOL_SWEEP_LIMIT);
    const sb_pose pa = teleport ? tool.pose : pose_lerp(tool.pose_prev, tool.pose, s0);
    const sb_pose pb = teleport ? tool.pose : pose_lerp(tool.pose_prev, tool.pose, s1);
    const SweptTool st = swept_tool(tool.shape, pa, pb, h);
    SweptTool wide = st;
    wide.reach += skin.width;
    // Nodes that are not integrated (anchored, or asleep) are not touched: a sleeper the tool
    // may reach was woken before the step (core/sleep.hpp).
    const int32_t near =
        w->awake_pass
            ? contact_broad_phase_list(wide, w->awake.data(), w->awake_count, x0, x1, candidates)
            : broad_phase_all_nodes(w, wide, x0, x1, candidates, chunk_counts,
                                    integrated_x1 ? w->node_boxes.data() : nullptr, chunk_passed);
    integrated_x1 = false;  // the tool's contact may move nodes below
    skin.count = 0;
    int32_t count =
        contact_project_nodes(st, touch2, candidates, near, x0, x1, v1, held, normals, &skin);
    const int32_t projected = count;
    if (tool_uses_tets(w, tool)) {
      if (scratch.mark == INT32_MAX) {  // wrap: clear the marks once every 2^31 uses
        for (int32_t t = 0; t < topo.tet_count; ++t) scratch.tet_mark[size_t(t)] = 0;
        scratch.mark = 0;
      }
      const int32_t mark = ++scratch.mark;
      count =
          contact_push_tets(st, st.reach + 2 * w->median_edge, topo, w->fixed.data(), x1, v1,
                            scratch.tet_mark.data(), mark, held, normals, count, topo.node_capacity,
                            w->awake_pass ? w->awake.data() : nullptr, w->awake_count);
    }
    // A skin node the push-out moved is held now: it counts once, as held.
    if (count > projected && skin.count > 0) {
      int32_t kept = 0;
      for (int32_t k = 0; k < skin.count; ++k) {
        bool pushed = false;
        for (int32_t j = projected; j < count && !pushed; ++j) pushed = held[j] == skin.nodes[k];
        if (pushed) continue;
        skin.nodes[kept] = skin.nodes[k];
        skin.weights[kept] = skin.weights[k];
        for (int d = 0; d < 3; ++d) skin.normals[3 * kept + d] = skin.normals[3 * k + d];
        ++kept;
      }
      skin.count = kept;
    }
    contact_reaction(topo, w->mass.data(), w->def.gravity, x1, v1, held, normals, count, st.cb,
                     tool.force, tool.torque, check, &skin);
    tool.contacts = count;
    check.finite = check.finite && std::isfinite(tool.force[0] + tool.force[1] + tool.force[2] +
                                                 tool.torque[0] + tool.torque[1] + tool.torque[2]);
  }
  check.finite = check.finite && std::isfinite(check.kinetic);
  return check;
}

}  // namespace sb
