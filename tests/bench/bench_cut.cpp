// What a cut costs (fracture/cut.hpp) against mesh size, on the box meshes 10x10x5, 20x20x10 and
// 40x40x20 (the paper's block and two finer ones of the same size):
//   - one local cut: the tets holding one interior spring, cut by the plane through its middle
//     perpendicular to it (what fracture_cuts does for a strand no split can separate), median
//     and p90 over many springs, each cut once, on fresh bodies until at least 500 cuts are
//     timed; a body's first cut apart (in the paper's mode it also sets every tet's shares of k
//     from the springs', once: O(tets));
//   - a plane through the whole body (sb_world_cut_plane): the call, and the call per tet cut.
// Prints a table and writes a CSV (default tests/bench/bench_cut.csv, or the first argument).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "fracture/cut.hpp"
#include "softbreak/softbreak.h"

namespace {
using Clock = std::chrono::steady_clock;
double us(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}
}  // namespace

int main(int argc, char** argv) {
  const char* out_path = argc > 1 ? argv[1] : "tests/bench/bench_cut.csv";
  FILE* csv = std::fopen(out_path, "w");
  if (!csv) {
    std::fprintf(stderr, "cannot write %s\n", out_path);
    return 1;
  }
  std::fprintf(csv,
               "box,nodes,tets,local_cut_us_median,local_cut_us_p90,local_cuts,first_cut_us,"
               "plane_cut_us,plane_tets_cut,plane_us_per_tet\n");
  std::printf("%-10s %7s %7s %14s %12s %8s %14s %14s %10s %12s\n", "box", "nodes", "tets",
              "local cut us", "p90 us", "cuts", "first cut us", "plane cut us", "tets cut",
              "us per tet");
  for (int n : {10, 20, 40}) {
    sb_world_def def = sb_default_world_def();
    sb_world* w = nullptr;
    sb_box_def box = sb_default_box_def();
    box.cells[0] = box.cells[1] = n, box.cells[2] = n / 2;
    sb_counts c;
    // Local cuts: interior springs of the lattice spread over the body (x axis edges of interior
    // nodes), each cut once, far enough apart that no two share a tet.
    std::vector<double> t, first;
    for (int body = 0; t.size() < 500; ++body) {
      sbb::check(sb_world_create(&def, &w), "sb_world_create");
      sbb::check(sb_world_add_box(w, &box), "sb_world_add_box");
      sbb::check(sb_world_get_counts(w, &c), "sb_world_get_counts");
      bool first_cut = true;
      for (int i = 2; i < n - 1; i += 3)
        for (int j = 2; j < n - 1; j += 3)
          for (int l = 2; l < n / 2 - 1; l += 3) {
            const int32_t a = i + (n + 1) * (j + (n + 1) * l), b = a + 1;  // an x edge
            int32_t tets[sb::kCutMaxStar];
            const int32_t count =
                std::min(sb::edge_tets(w->topo, a, b, tets, sb::kCutMaxStar), sb::kCutMaxStar);
            if (count == 0) continue;
            const auto t0 = Clock::now();
            const int32_t cut = sb::cut_across_spring(w, a, b, tets, count);
            const auto t1 = Clock::now();
            if (cut > 0) (first_cut ? first : t).push_back(us(t0, t1));
            first_cut = first_cut && cut <= 0;
          }
      sb_world_destroy(w);
      if (body > 1000) break;  // (a mesh with no interior spring to cut)
    }
    std::sort(t.begin(), t.end());
    std::sort(first.begin(), first.end());
    const double med = t.empty() ? 0 : t[t.size() / 2], p90 = t.empty() ? 0 : t[t.size() * 9 / 10];
    const double first_med = first.empty() ? 0 : first[first.size() / 2];
    // A plane through the whole body, off the lattice, on a fresh block (median of 5).
    std::vector<double> plane;
    int32_t plane_cut = 0;
    for (int rep = 0; rep < 5; ++rep) {
      sbb::check(sb_world_create(&def, &w), "sb_world_create");
      sbb::check(sb_world_add_box(w, &box), "sb_world_add_box");
      const double point[3] = {0.0437, 0.05, 0.02}, normal[3] = {1, 0.3, 0.1};
      const auto t0 = Clock::now();
      sbb::check(sb_world_cut_plane(w, point, normal, &plane_cut), "sb_world_cut_plane");
      plane.push_back(us(t0, Clock::now()));
      sb_world_destroy(w);
    }
    std::sort(plane.begin(), plane.end());
    const double pl = plane[plane.size() / 2];
    const std::string name =
        std::to_string(n) + "x" + std::to_string(n) + "x" + std::to_string(n / 2);
    std::printf("%-10s %7d %7d %14.2f %12.2f %8zu %14.1f %14.1f %10d %12.2f\n", name.c_str(),
                c.nodes, c.tets, med, p90, t.size(), first_med, pl, plane_cut, pl / plane_cut);
    std::fprintf(csv, "%s,%d,%d,%.3f,%.3f,%zu,%.2f,%.2f,%d,%.3f\n", name.c_str(), c.nodes, c.tets,
                 med, p90, t.size(), first_med, pl, plane_cut, pl / plane_cut);
  }
  std::fclose(csv);
  std::printf("wrote %s\n", out_path);
  return 0;
}
