// blade_frames: a blade (SB_TOOL_BLADE, 14 cm edge along y, 0.5 mm thick) lowered through the
// paper block at x = 4.37 cm, off the lattice, 0.5 mm a step, the block anchored at its bottom
// and fracture on (the paper's defaults): frames for make_contact_sheets.sh as it cuts, then
// with the blade lifted out and the two halves drawn a little apart (sb_world_set_state) so
// that the flat cut faces show.
//
//   blade_frames OUT_DIR
//
// Prints one line a frame: file, the blade edge's height, tets cut, fragments.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "softbreak/softbreak_render.h"

namespace {
bool ok(sb_status st, const char* what) {
  if (st == SB_OK) return true;
  std::fprintf(stderr, "blade_frames: %s: %s: %s\n", what, sb_status_name(st), sb_last_error());
  return false;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: blade_frames OUT_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  sb_world_def def = sb_default_world_def();
  sb_world* w = nullptr;
  if (!ok(sb_world_create(&def, &w), "sb_world_create")) return 1;
  sb_box_def box = sb_default_box_def();
  if (!ok(sb_world_add_box(w, &box), "sb_world_add_box")) return 1;
  const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
  if (!ok(sb_world_anchor_region(w, lo, hi, nullptr), "sb_world_anchor_region")) return 1;
  sb_tool_def t = sb_default_tool_def();
  t.shape = SB_TOOL_BLADE;
  t.half_extents[0] = 0.07, t.half_extents[1] = 0.00025, t.half_extents[2] = 0.03;
  const double s = std::sqrt(0.5);  // local x (the edge) -> world y: a quarter turn about z
  t.pose.orientation[0] = s, t.pose.orientation[3] = s;
  t.pose.orientation[1] = t.pose.orientation[2] = 0;
  t.pose.position[0] = 0.0437, t.pose.position[1] = 0.05, t.pose.position[2] = 0.09;
  int32_t blade = -1;
  if (!ok(sb_tool_create(w, &t, &blade), "sb_tool_create")) return 1;

  sb_render_def rd = sb_default_render_def();
  const double eye[3] = {0.23, -0.19, 0.17}, target[3] = {0.05, 0.05, 0.02};
  for (int k = 0; k < 3; ++k) rd.camera.position[k] = eye[k], rd.camera.target[k] = target[k];
  sb_renderer* r = nullptr;
  if (!ok(sb_render_create(&rd, &r), "sb_render_create")) return 1;
  int frame = 0;
  auto shoot = [&](double edge) {
    char name[64];
    std::snprintf(name, sizeof name, "blade_%02d.png", frame++);
    if (!ok(sb_render_world_png(r, w, (dir + "/" + name).c_str()), "sb_render_world_png"))
      return false;
    sb_counts c;
    int32_t fragments = 0;
    if (!ok(sb_world_get_counts(w, &c), "counts") ||
        !ok(sb_world_fragment_count(w, &fragments), "fragments"))
      return false;
    std::printf("%s edge at %.4f m: %d cut copies, %d fragment(s)\n", name, edge, c.cut_tets,
                fragments);
    return true;
  };
  // The edge from 1 cm above the block's top (5 cm) to 2 mm below its bottom, a frame at
  // 5, 3.5, 2, 0.5 and -0.2 cm.
  const double stops[] = {0.05, 0.035, 0.02, 0.005, -0.002};
  double z = 0.09;
  for (double stop : stops) {
    while (z - 0.03 > stop + 1e-12) {
      z -= 0.0005;
      sb_pose p = t.pose;
      p.position[2] = z;
      if (!ok(sb_tool_set_pose(w, blade, &p), "sb_tool_set_pose") ||
          !ok(sb_world_step(w, 1), "sb_world_step"))
        return 1;
    }
    if (!shoot(z - 0.03)) return 1;
  }
  // Lifted out, the halves drawn 5 mm apart along x (the low half's nodes moved by -5 mm).
  if (!ok(sb_tool_destroy(w, blade), "sb_tool_destroy")) return 1;
  sb_counts c;
  if (!ok(sb_world_get_counts(w, &c), "counts")) return 1;
  std::vector<int32_t> tets(size_t(4 * c.tets)), frag(size_t(c.tets)), node_frag(size_t(c.nodes));
  std::vector<double> x(size_t(3 * c.nodes));
  if (!ok(sb_world_get_tets(w, tets.data(), c.tets), "tets") ||
      !ok(sb_world_get_tet_fragments(w, frag.data(), c.tets), "fragments") ||
      !ok(sb_world_get_positions(w, x.data(), c.nodes), "positions"))
    return 1;
  for (int32_t i = 0; i < c.tets; ++i)
    for (int k = 0; k < 4; ++k) node_frag[size_t(tets[size_t(4 * i + k)])] = frag[size_t(i)];
  for (int32_t i = 0; i < c.nodes; ++i)
    if (node_frag[size_t(i)] == node_frag[0]) x[size_t(3 * i)] -= 0.005;
  if (!ok(sb_world_set_state(w, x.data(), nullptr, c.nodes), "sb_world_set_state")) return 1;
  if (!shoot(0.09)) return 1;
  sb_render_destroy(r);
  sb_world_destroy(w);
  return 0;
}
