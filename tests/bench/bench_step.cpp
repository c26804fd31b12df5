// Step cost benchmark (not a test): microseconds per step for the paper scene (sphere in
// contact, fracture on) and for larger boxes, medians over repeated runs, with a plain spring
// loop measured in the same run as a baseline against machine noise. Writes CSV.
//   bench_step [out.csv] [repeats] [awake.csv]
// The awake-fraction sweep (cost per step against the share of nodes awake, for the paper block
// and the 40x40x20 press, with the step over the awake set and over every node) goes to
// awake.csv (default: bench_step_awake.csv beside out.csv).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "core/sleep.hpp"  // sleep_awake_pass_share: which pass the sweep measures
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
  int warmup = 120;            // steps before measuring (the press reaches its depth at 100)
  int threads = 1;             // sb_world_def.threads
  bool fracture_cuts = false;  // sb_world_def.fracture_cuts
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
  def.fracture_cuts = c.fracture_cuts;
  def.threads = c.threads;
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
    for (int k = 1; k <= c.warmup; ++k) {
      sb_pose p = t.pose;
      p.position[2] = top + 0.02 - 0.015 * std::min(1.0, k / 100.0);
      check(sb_tool_set_pose(w, *tool, &p));
      check(sb_world_step(w, 1));
    }
  }
  return w;
}

// Steps w `steps` times one at a time, each step's wall time (µs) into t; returns the mean share
// of nodes awake over those steps.
double time_steps(sb_world* w, int steps, std::vector<double>& t) {
  double asleep = 0;
  for (int k = 0; k < steps; ++k) {
    const auto a = Clock::now();
    check(sb_world_step(w, 1));
    t.push_back(std::chrono::duration<double, std::micro>(Clock::now() - a).count());
    sb_stats st;
    check(sb_world_get_stats(w, &st));
    asleep += st.sleeping_nodes;
  }
  sb_counts cn;
  check(sb_world_get_counts(w, &cn));
  return 1.0 - asleep / steps / cn.nodes;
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

// The cost a split adds with sleeping on and off: a body at rest (asleep, with sleeping on), a
// scripted split of an interior node followed by a step, against a step without a split just
// before it. Reported: the split call alone, and the whole marginal cost (split and step less
// the step without: what the split wakes or gathers again included). Medians. With sleeping off
// on the 40x40x20 box the marginal cost is a difference of two 2 ms steps, within their noise:
// the split call alone is the number to compare there.
void bench_split_sleeping(FILE* csv) {
  std::printf("\n%-12s %10s %14s %14s %12s %12s\n", "box", "sleeping", "step us", "split+step us",
              "split call", "marginal us");
  std::fprintf(csv,
               "\nbox,sleep_speed,step_us_median,split_and_step_us_median,split_call_us_median,"
               "split_us_median\n");
  for (int n : {10, 40}) {
    for (double sleep : {0.0, 1e-3}) {
      sb_world_def def = sb_default_world_def();
      def.fracture = 0;
      def.sleep_speed = sleep;
      sb_world* w;
      check(sb_world_create(&def, &w));
      sb_box_def box = sb_default_box_def();
      box.cells[0] = box.cells[1] = n, box.cells[2] = n / 2;
      check(sb_world_add_box(w, &box));
      const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
      check(sb_world_anchor_region(w, lo, hi, nullptr));
      check(sb_world_step(w, 30));  // settled (and asleep, with sleeping on)
      uint64_t seed = 777;
      auto next = [&] {
        seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
        return seed;
      };
      std::vector<double> plain, split, diff, call;
      for (int k = 0; k < 300; ++k) {
        auto a = Clock::now();
        check(sb_world_step(w, 1));
        const double t0 = std::chrono::duration<double, std::micro>(Clock::now() - a).count();
        const int i = 1 + int(next() % uint64_t(n - 1)), j = 1 + int(next() % uint64_t(n - 1)),
                  l = 1 + int(next() % uint64_t(n / 2 - 1));
        const int32_t node = i + (n + 1) * (j + (n + 1) * l);
        const double normal[3] = {double(next() % 1000) - 500, double(next() % 1000) - 500,
                                  double(next() % 1000) - 500};
        a = Clock::now();
        const sb_status st = sb_world_split_node(w, node, normal, nullptr);
        const auto b = Clock::now();
        check(sb_world_step(w, 1));
        const double t1 = std::chrono::duration<double, std::micro>(Clock::now() - a).count();
        if (st != SB_OK) continue;
        plain.push_back(t0), split.push_back(t1), diff.push_back(t1 - t0);
        call.push_back(std::chrono::duration<double, std::micro>(b - a).count());
        // Let it settle between splits (and fall asleep again with sleeping on).
        check(sb_world_step(w, 15));
      }
      const double p = median(plain), s = median(split), d = median(diff), k = median(call);
      std::printf(
          "%-12s %10g %14.2f %14.2f %12.2f %12.2f\n",
          (std::to_string(n) + "x" + std::to_string(n) + "x" + std::to_string(n / 2)).c_str(),
          sleep, p, s, k, d);
      std::fprintf(csv, "%dx%dx%d,%g,%.3f,%.3f,%.3f,%.3f\n", n, n, n / 2, sleep, p, s, k, d);
      sb_world_destroy(w);
    }
  }
}

// Cost per step against the share of nodes awake: the paper block and the 40x40x20 press with
// sleep_speed from 1e-5 up, each with the step over the awake set (share 1) and over every node
// (share 0). Each configuration's world is stepped alternately with the same scene with sleeping
// off, so that the ratio of their medians is a same-run comparison (the machines are shared and
// a burst of load moves both); medians over repeats.
void bench_awake_sweep(FILE* csv, int repeats) {
  std::printf("\n%-24s %10s %10s %10s %10s %10s %8s\n", "scene", "sleep", "pass", "awake",
              "us/step", "off us", "ratio");
  std::fprintf(csv,
               "scene,sleep_speed,pass,awake_fraction,us_per_step_median,off_us_per_step_median,"
               "ratio_to_off\n");
  const double before = sb::sleep_awake_pass_share(-1);
  for (int big = 0; big < 2; ++big) {
    for (double sleep : {1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2}) {
      for (int pass = 0; pass < 2; ++pass) {
        auto scene = [&](double s) {
          return big ? Case{"40x40x20 press",          40, 40,    20, true, true,
                            SB_INTEGRATOR_EXPONENTIAL, s,  false, 200}
                     : Case{"paper 10x10x5 sphere",    10, 10, 5, true, true,
                            SB_INTEGRATOR_EXPONENTIAL, s};
        };
        const Case c = scene(sleep), off = scene(0);
        std::vector<double> per_step, per_step_off, ratio, awake;
        for (int r = 0; r < repeats; ++r) {
          sb::sleep_awake_pass_share(pass == 0 ? 1.0 : 0.0);
          int32_t tool, tool_off;
          sb_world* w = make_world(c, &tool);
          sb_world* w_off = make_world(off, &tool_off);
          const int steps = big ? 100 : 1000;
          std::vector<double> t, t_off;
          double asleep = 0;
          int sampled = 0;
          sb_counts cn;
          check(sb_world_get_counts(w, &cn));
          for (int k = 0; k < steps; ++k) {
            auto a = Clock::now();
            check(sb_world_step(w_off, 1));
            auto b = Clock::now();
            check(sb_world_step(w, 1));
            auto e = Clock::now();
            // The awake share every 10 steps; the pair after it is not timed (the statistics
            // pass over the whole body leaves the caches unlike a step does).
            if (k % 10 == 1) continue;
            t_off.push_back(std::chrono::duration<double, std::micro>(b - a).count());
            t.push_back(std::chrono::duration<double, std::micro>(e - b).count());
            if (k % 10 == 0) {
              sb_stats st;
              check(sb_world_get_stats(w, &st));
              asleep += st.sleeping_nodes, ++sampled;
            }
          }
          awake.push_back(1.0 - asleep / sampled / cn.nodes);
          per_step.push_back(median(t));
          per_step_off.push_back(median(t_off));
          ratio.push_back(median(t) / median(t_off));
          sb_world_destroy(w);
          sb_world_destroy(w_off);
        }
        const char* name = pass == 0 ? "awake set" : "every node";
        std::printf("%-24s %10g %10s %10.4f %10.2f %10.2f %8.3f\n", c.name.c_str(), sleep, name,
                    median(awake), median(per_step), median(per_step_off), median(ratio));
        std::fprintf(csv, "\"%s\",%g,%s,%.5f,%.3f,%.3f,%.4f\n", c.name.c_str(), sleep, name,
                     median(awake), median(per_step), median(per_step_off), median(ratio));
      }
    }
  }
  sb::sleep_awake_pass_share(before);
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
      // Cuts where no split separates a spring (fracture_cuts), and with fragment contact too.
      {"paper 10x10x5, sphere, fracture, cuts", 10, 10, 5, true, true, SB_INTEGRATOR_EXPONENTIAL, 0,
       false, 120, 1, true},
      {"paper 10x10x5, sphere, fracture, cuts, fragment contact", 10, 10, 5, true, true,
       SB_INTEGRATOR_EXPONENTIAL, 0, true, 120, 1, true},
      {"20x20x10, sphere, fracture", 20, 20, 10, true, true, SB_INTEGRATOR_EXPONENTIAL, 0},
      {"40x40x20, sphere, fracture", 40, 40, 20, true, true, SB_INTEGRATOR_EXPONENTIAL, 0},
      // The pass over every node split among the world's threads (sb_world_def.threads).
      {"paper 10x10x5, sphere, fracture, 2 threads", 10, 10, 5, true, true,
       SB_INTEGRATOR_EXPONENTIAL, 0, false, 120, 2},
      {"20x20x10, sphere, fracture, 2 threads", 20, 20, 10, true, true, SB_INTEGRATOR_EXPONENTIAL,
       0, false, 120, 2},
      {"40x40x20, sphere, fracture, 2 threads", 40, 40, 20, true, true, SB_INTEGRATOR_EXPONENTIAL,
       0, false, 120, 2},
      {"40x40x20, sphere, fracture, sleeping", 40, 40, 20, true, true, SB_INTEGRATOR_EXPONENTIAL,
       1e-4},
      // The press of issue 15: measured after 200 steps (steps 201-300), sleep_speed 1e-3.
      {"40x40x20 press, sleeping off", 40, 40, 20, true, true, SB_INTEGRATOR_EXPONENTIAL, 0, false,
       200},
      {"40x40x20 press, sleeping 1e-3", 40, 40, 20, true, true, SB_INTEGRATOR_EXPONENTIAL, 1e-3,
       false, 200},
      {"paper 10x10x5, sphere, fracture, sleeping 1e-3", 10, 10, 5, true, true,
       SB_INTEGRATOR_EXPONENTIAL, 1e-3},
      {"paper 10x10x5, sphere, fracture, implicit, sleeping 1e-3", 10, 10, 5, true, true,
       SB_INTEGRATOR_IMPLICIT_EULER, 1e-3},
  };
  FILE* csv = std::fopen(out_path, "w");
  if (!csv) {
    std::fprintf(stderr, "bench_step: cannot write %s\n", out_path);
    return 1;
  }
  std::fprintf(csv,
               "case,nodes,springs,tets,us_per_step_median,us_per_step_p90,baseline_spring_loop_us,"
               "splits,awake_fraction\n");
  std::printf("%-44s %7s %8s %7s %10s %10s %12s %7s %6s\n", "case", "nodes", "springs", "tets",
              "us/step", "p90", "plain loop", "splits", "awake");
  // SOFTBREAK_BENCH_ONLY=text: only the cases whose name holds it, and no split or sleep tables
  // (a quick look at a few rows).
  const char* only = std::getenv("SOFTBREAK_BENCH_ONLY");
  for (const Case& c : cases) {
    if (only && c.name.find(only) == std::string::npos) continue;
    std::vector<double> per_step, p90s, base, awake;
    int64_t splits = 0;
    sb_counts counts{};
    for (int r = 0; r < repeats; ++r) {
      int32_t tool;
      sb_world* w = make_world(c, &tool);
      sb_stats st0;
      check(sb_world_get_stats(w, &st0));
      const int steps = c.nx >= 40 ? 100 : 1000;
      std::vector<double> t;
      awake.push_back(time_steps(w, steps, t));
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
    const double m = median(per_step), p90 = median(p90s), b = median(base), aw = median(awake);
    std::printf("%-44s %7d %8d %7d %10.2f %10.2f %12.2f %7lld %6.3f\n", c.name.c_str(),
                counts.nodes, counts.springs, counts.tets, m, p90, b, (long long)splits, aw);
    std::fprintf(csv, "\"%s\",%d,%d,%d,%.3f,%.3f,%.3f,%lld,%.4f\n", c.name.c_str(), counts.nodes,
                 counts.springs, counts.tets, m, p90, b, (long long)splits, aw);
  }
  if (only) {
    std::fclose(csv);
    return 0;
  }
  bench_splits(csv);
  bench_split_sleeping(csv);
  std::fclose(csv);
  std::string awake_path = argc > 3 ? argv[3] : std::string(out_path);
  if (argc <= 3) {
    const size_t dot = awake_path.rfind(".csv");
    awake_path = (dot == std::string::npos ? awake_path : awake_path.substr(0, dot)) + "_awake.csv";
  }
  FILE* awake_csv = std::fopen(awake_path.c_str(), "w");
  if (!awake_csv) {
    std::fprintf(stderr, "bench_step: cannot write %s\n", awake_path.c_str());
    return 1;
  }
  bench_awake_sweep(awake_csv, repeats);
  std::fclose(awake_csv);
  return 0;
}
