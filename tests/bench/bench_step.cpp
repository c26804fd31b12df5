// Step cost benchmark (not a test): microseconds per step for the paper scene (sphere in
// contact, fracture on) and for larger boxes, medians over repeated runs, with a plain spring
// loop measured in the same run as a baseline against machine noise. Writes CSV.
//   bench_step [out.csv] [repeats]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "softbreak/softbreak.h"

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void check(sb_status s) {
  if (s != SB_OK) {
    std::fprintf(stderr, "bench_step: %s\n", sb_last_error());
    std::exit(1);
  }
}

struct Case {
  std::string name;
  int nx, ny, nz;
  bool tool;
  bool fracture;
  sb_integrator integrator;
  double sleep_speed;  // 0: no sleeping
  bool fragment_contact = false;
};

// A world with the box anchored at its bottom; the sphere (if any) pressed to a fixed depth,
// so that every measured step has contact (and, with fracture on, over-stretched springs).
sb_world* make_world(const Case& c, int32_t* tool) {
  sb_world_def def = sb_default_world_def();
  def.fracture = c.fracture;
  def.integrator = c.integrator;
  def.dt = c.integrator == SB_INTEGRATOR_EXPONENTIAL ? 0.01 : 0.001;
  def.sleep_speed = c.sleep_speed;
  def.fragment_contact = c.fragment_contact;
  sb_world* w;
  check(sb_world_create(&def, &w));
  sb_box_def box = sb_default_box_def();
  box.cells[0] = c.nx, box.cells[1] = c.ny, box.cells[2] = c.nz;
  check(sb_world_add_box(w, &box));
  const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
  check(sb_world_anchor_region(w, lo, hi, nullptr));
  *tool = -1;
  if (c.tool) {
    sb_tool_def t = sb_default_tool_def();
    const double cx = 0.005 * c.nx, cy = 0.005 * c.ny, top = 0.01 * c.nz;
    t.pose.position[0] = cx, t.pose.position[1] = cy, t.pose.position[2] = top + 0.03;
    check(sb_tool_create(w, &t, tool));
    // Press in over 100 steps to 1.5 cm below the top, then hold.
    for (int k = 1; k <= 120; ++k) {
      sb_pose p = t.pose;
      p.position[2] = top + 0.02 - 0.015 * std::min(1.0, k / 100.0);
      check(sb_tool_set_pose(w, *tool, &p));
      check(sb_world_step(w, 1));
    }
  }
  return w;
}

// The baseline: the plainest loop over the springs of eq. 5, on the same mesh.
double baseline_us(const sb_world* w, int reps) {
  sb_counts c;
  check(sb_world_get_counts(w, &c));
  std::vector<double> x(size_t(3 * c.nodes)), f(size_t(3 * c.nodes));
  std::vector<int32_t> ends(size_t(2 * c.springs));
  std::vector<double> rest(size_t(c.springs));
  check(sb_world_get_positions(w, x.data(), c.nodes));
  check(sb_world_get_springs(w, ends.data(), rest.data(), c.springs));
  std::vector<double> t;
  double sink = 0;
  for (int r = 0; r < reps; ++r) {
    const auto a = Clock::now();
    sbb::plain_spring_loop(x, ends, rest, f);
    const auto b = Clock::now();
    sink += f[0];
    t.push_back(std::chrono::duration<double, std::micro>(b - a).count());
  }
  if (sink == 12345.678) std::puts("");  // keep the loop
  return median(t);
}

}  // namespace

// Cost of one scripted split of an interior node (random plane) against mesh size: it must
// depend on the node's neighbourhood only. Median over many splits of distinct nodes.
void bench_splits(FILE* csv) {
  std::printf("\n%-12s %8s %12s %12s\n", "box", "nodes", "split us", "p90 us");
  std::fprintf(csv, "\nbox,nodes,split_us_median,split_us_p90\n");
  for (int n : {10, 20, 40}) {
    sb_world_def def = sb_default_world_def();
    sb_world* w;
    check(sb_world_create(&def, &w));
    sb_box_def box = sb_default_box_def();
    box.cells[0] = box.cells[1] = n, box.cells[2] = n / 2;
    check(sb_world_add_box(w, &box));
    sb_counts c;
    check(sb_world_get_counts(w, &c));
    std::vector<double> t;
    uint64_t seed = 12345;
    auto next = [&] {
      seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
      return seed;
    };
    for (int k = 0; k < 2000; ++k) {
      // An interior node (i, j, l) of the original grid, each at most once.
      const int i = 1 + int(next() % uint64_t(n - 1)), j = 1 + int(next() % uint64_t(n - 1)),
                l = 1 + int(next() % uint64_t(n / 2 - 1));
      const int32_t node = i + (n + 1) * (j + (n + 1) * l);
      const double normal[3] = {double(next() % 1000) - 500, double(next() % 1000) - 500,
                                double(next() % 1000) - 500};
      const auto a = Clock::now();
      const sb_status st = sb_world_split_node(w, node, normal, nullptr);
      const auto b = Clock::now();
      if (st == SB_OK) t.push_back(std::chrono::duration<double, std::micro>(b - a).count());
    }
    std::sort(t.begin(), t.end());
    const double med = t[t.size() / 2], p90 = t[t.size() * 9 / 10];
    std::printf("%-12s %8d %12.3f %12.3f\n",
                (std::to_string(n) + "x" + std::to_string(n) + "x" + std::to_string(n / 2)).c_str(),
                c.nodes, med, p90);
    std::fprintf(csv, "%dx%dx%d,%d,%.4f,%.4f\n", n, n, n / 2, c.nodes, med, p90);
    sb_world_destroy(w);
  }
}

int main(int argc, char** argv) {
  const char* out_path = argc > 1 ? argv[1] : "bench_step.csv";
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 5;
  const Case cases[] = {
      {"paper 10x10x5, sphere, fracture", 10, 10, 5, true, true, SB_INTEGRATOR_EXPONENTIAL, 0},
      {"paper 10x10x5, no tool, no fracture", 10, 10, 5, false, false, SB_INTEGRATOR_EXPONENTIAL,
       0},
      {"paper 10x10x5, sphere, fracture, sleeping", 10, 10, 5, true, true,
       SB_INTEGRATOR_EXPONENTIAL, 1e-4},
      {"paper 10x10x5, sphere, fracture, fragment contact", 10, 10, 5, true, true,
       SB_INTEGRATOR_EXPONENTIAL, 0, true},
      {"paper 10x10x5, sphere, fracture, implicit", 10, 10, 5, true, true,
       SB_INTEGRATOR_IMPLICIT_EULER, 0},
      {"20x20x10, sphere, fracture", 20, 20, 10, true, true, SB_INTEGRATOR_EXPONENTIAL, 0},
      {"40x40x20, sphere, fracture", 40, 40, 20, true, true, SB_INTEGRATOR_EXPONENTIAL, 0},
      {"40x40x20, sphere, fracture, sleeping", 40, 40, 20, true, true, SB_INTEGRATOR_EXPONENTIAL,
       1e-4},
  };
  FILE* csv = std::fopen(out_path, "w");
  if (!csv) {
    std::fprintf(stderr, "bench_step: cannot write %s\n", out_path);
    return 1;
  }
  std::fprintf(csv,
               "case,nodes,springs,tets,us_per_step_median,us_per_step_p90,baseline_spring_loop_us,"
               "splits\n");
  std::printf("%-44s %7s %8s %7s %10s %10s %12s %7s\n", "case", "nodes", "springs", "tets",
              "us/step", "p90", "plain loop", "splits");
  for (const Case& c : cases) {
    std::vector<double> per_step, p90s, base;
    int64_t splits = 0;
    sb_counts counts{};
    for (int r = 0; r < repeats; ++r) {
      int32_t tool;
      sb_world* w = make_world(c, &tool);
      sb_stats st0;
      check(sb_world_get_stats(w, &st0));
      const int steps = c.nx >= 40 ? 100 : 1000;
      std::vector<double> t;
      for (int k = 0; k < steps; ++k) {
        const auto a = Clock::now();
        check(sb_world_step(w, 1));
        t.push_back(std::chrono::duration<double, std::micro>(Clock::now() - a).count());
      }
      std::sort(t.begin(), t.end());
      per_step.push_back(t[t.size() / 2]);
      p90s.push_back(t[t.size() * 9 / 10]);
      base.push_back(baseline_us(w, steps));
      sb_stats st1;
      check(sb_world_get_stats(w, &st1));
      splits = st1.splits_total;
      check(sb_world_get_counts(w, &counts));
      sb_world_destroy(w);
    }
    const double m = median(per_step), p90 = median(p90s), b = median(base);
    std::printf("%-44s %7d %8d %7d %10.2f %10.2f %12.2f %7lld\n", c.name.c_str(), counts.nodes,
                counts.springs, counts.tets, m, p90, b, (long long)splits);
    std::fprintf(csv, "\"%s\",%d,%d,%d,%.3f,%.3f,%.3f,%lld\n", c.name.c_str(), counts.nodes,
                 counts.springs, counts.tets, m, p90, b, (long long)splits);
  }
  bench_splits(csv);
  std::fclose(csv);
  return 0;
}
