// Shared by the fuzz harnesses: the file loaders take paths, so an input is written to a file of
// this process's own (in TMPDIR) and loaded from there.
#pragma once
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>

#include "softbreak/softbreak.h"

namespace sbf {

// A directory of this process's own, made once and removed at exit.
inline const std::string& work_dir() {
  static const std::string dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/softbreak-fuzz-XXXXXX";
    if (!mkdtemp(&pattern[0])) std::abort();
    static std::string keep = pattern;
    std::atexit([] {
      const std::string cmd = "rm -rf '" + keep + "'";
      if (std::system(cmd.c_str()) != 0)
        std::fprintf(stderr, "could not remove %s\n", keep.c_str());
    });
    return pattern;
  }();
  return dir;
}

// A loaded body cut by a plane through its nodes' mean, then stepped: whatever the mesh, the cut
// succeeds or is refused with a message (no room, a crowded node), and the topology queries
// stay consistent with the counts.
inline void cut_and_step(sb_world* world) {
  sb_counts c;
  if (sb_world_get_counts(world, &c) != SB_OK || c.nodes > 20000) return;
  std::string buffer(size_t(c.nodes) * 3 * sizeof(double), '\0');
  double* x = reinterpret_cast<double*>(&buffer[0]);
  if (sb_world_get_positions(world, x, c.nodes) != SB_OK) std::abort();
  double mid[3] = {0, 0, 0};
  for (int32_t i = 0; i < c.nodes; ++i)
    for (int d = 0; d < 3; ++d) mid[d] += x[3 * i + d] / c.nodes;
  const double normal[3] = {1, 0.3, 0.1};
  int32_t cut = 0;
  const sb_status st = sb_world_cut_plane(world, mid, normal, &cut);
  if (st != SB_OK && (st != SB_ERR_CAPACITY && st != SB_ERR_RANGE)) std::abort();
  sb_counts after;
  if (sb_world_get_counts(world, &after) != SB_OK || after.tets < c.tets ||
      after.tets > after.capacity_tets || after.cut_tets > after.tets)
    std::abort();
  int32_t tris = 0;
  if (sb_world_get_cut_surface(world, nullptr, nullptr, nullptr, 0, &tris) != SB_OK) std::abort();
  sb_world_step(world, 1);  // may be refused as unstable, never crash
}

// Writes size bytes to work_dir()/name and returns the path.
inline std::string write_file(const char* name, const uint8_t* data, size_t size) {
  const std::string path = work_dir() + "/" + name;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return path;
}

}  // namespace sbf
