// cut_frames: the paper block cut in two by sb_world_cut_plane off the mesh's lattice (in
// position and in angle), its halves then pulled apart, rendered as PNG frames for
// make_contact_sheets.sh. The cut's copies are drawn as their material's surface
// (sb_world_get_cut_surface): flat crack-coloured cut faces, nothing beyond the plane.
//
//   cut_frames OUT_DIR [t1 t2 ...]   (simulated seconds; default 0 0.1 0.2 0.3 0.4)
//
// The block is free, without gravity, stepped by implicit Euler with no damping (eq. 2 damps
// absolute velocity and would stop the halves), each half given 5 cm/s along the plane's normal
// away from the other, as in test_cut's test_cut_halves_separate. Prints one line a frame: file,
// time, and the gap between the halves' material along the normal.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "softbreak/softbreak_render.h"

namespace {

bool ok(sb_status st, const char* what) {
  if (st == SB_OK) return true;
  std::fprintf(stderr, "cut_frames: %s: %s: %s\n", what, sb_status_name(st), sb_last_error());
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: cut_frames OUT_DIR [t1 t2 ...]\n");
    return 2;
  }
  const std::string dir = argv[1];
  std::vector<double> times;
  for (int i = 2; i < argc; ++i) times.push_back(std::atof(argv[i]));
  if (times.empty()) times = {0, 0.1, 0.2, 0.3, 0.4};

  sb_world_def def = sb_default_world_def();  // the paper's block and dt
  def.integrator = SB_INTEGRATOR_IMPLICIT_EULER;
  def.damping_alpha = 0;
  sb_world* w = nullptr;
  if (!ok(sb_world_create(&def, &w), "sb_world_create")) return 1;
  sb_box_def box = sb_default_box_def();
  if (!ok(sb_world_add_box(w, &box), "sb_world_add_box")) return 1;
  const double point[3] = {0.0437, 0.05, 0.02}, normal[3] = {1, 0.3, 0};
  const double nl = std::sqrt(normal[0] * normal[0] + normal[1] * normal[1]);
  const double unit[3] = {normal[0] / nl, normal[1] / nl, 0};
  int32_t cut = 0;
  if (!ok(sb_world_cut_plane(w, point, normal, &cut), "sb_world_cut_plane")) return 1;
  sb_counts c;
  if (!ok(sb_world_get_counts(w, &c), "sb_world_get_counts")) return 1;
  std::printf("%d tets cut into %d copies\n", cut, c.cut_tets);

  // A node's fragment is its tets' (a virtual node belongs to one copy); fragment 0 holds tet 0,
  // at the origin, on the plane's negative side.
  std::vector<int32_t> tets(size_t(4 * c.tets)), frag(size_t(c.tets)), node_frag(size_t(c.nodes));
  std::vector<double> x(size_t(3 * c.nodes)), v(x.size());
  if (!ok(sb_world_get_tets(w, tets.data(), c.tets), "sb_world_get_tets") ||
      !ok(sb_world_get_tet_fragments(w, frag.data(), c.tets), "sb_world_get_tet_fragments") ||
      !ok(sb_world_get_positions(w, x.data(), c.nodes), "sb_world_get_positions"))
    return 1;
  for (int32_t t = 0; t < c.tets; ++t)
    for (int k = 0; k < 4; ++k) node_frag[size_t(tets[size_t(4 * t + k)])] = frag[size_t(t)];
  const double speed = 0.05;
  for (int32_t i = 0; i < c.nodes; ++i)
    for (int d = 0; d < 3; ++d)
      v[size_t(3 * i + d)] = (node_frag[size_t(i)] == 0 ? -speed : speed) * unit[d];
  if (!ok(sb_world_set_state(w, x.data(), v.data(), c.nodes), "sb_world_set_state")) return 1;

  sb_render_def rd = sb_default_render_def();
  rd.style.tools = SB_RENDER_TOOLS_HIDDEN;
  const double eye[3] = {0.23, -0.19, 0.17}, target[3] = {0.05, 0.05, 0.02};
  for (int k = 0; k < 3; ++k) rd.camera.position[k] = eye[k], rd.camera.target[k] = target[k];
  sb_renderer* r = nullptr;
  if (!ok(sb_render_create(&rd, &r), "sb_render_create")) return 1;

  std::vector<double> cut_pos;
  std::vector<int32_t> cut_tets;
  int64_t step = 0;
  for (size_t f = 0; f < times.size(); ++f) {
    const int64_t target_step = std::llround(times[f] / def.dt);
    if (target_step > step && !ok(sb_world_step(w, int32_t(target_step - step)), "sb_world_step"))
      return 1;
    step = std::max(step, target_step);
    char name[64];
    std::snprintf(name, sizeof name, "cut_%02zu.png", f);
    const std::string path = dir + "/" + name;
    if (!ok(sb_render_world_png(r, w, path.c_str()), "sb_render_world_png")) return 1;
    // The gap: from the low half's material farthest along the normal to the high half's
    // nearest, over the cut surface's corners (the material's, virtual nodes left out).
    int32_t tris = 0;
    if (!ok(sb_world_get_cut_surface(w, nullptr, nullptr, nullptr, 0, &tris), "cut surface"))
      return 1;
    cut_pos.resize(size_t(9 * tris)), cut_tets.resize(size_t(tris));
    if (!ok(sb_world_get_cut_surface(w, cut_pos.data(), nullptr, cut_tets.data(), tris, &tris),
            "cut surface"))
      return 1;
    double low_max = -1e9, high_min = 1e9;
    for (int32_t i = 0; i < tris; ++i)
      for (int k = 0; k < 3; ++k) {
        const double* p = &cut_pos[size_t(9 * i + 3 * k)];
        const double s = (p[0] - point[0]) * unit[0] + (p[1] - point[1]) * unit[1];
        if (frag[size_t(cut_tets[size_t(i)])] == 0)
          low_max = std::max(low_max, s);
        else
          high_min = std::min(high_min, s);
      }
    std::printf("%s t=%.2f s: gap between the halves' material %.4f m\n", name,
                double(step) * def.dt, high_min - low_max);
  }
  sb_render_destroy(r);
  sb_world_destroy(w);
  return 0;
}
