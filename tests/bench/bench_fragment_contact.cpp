// Fragment contact's cost benchmark (not a test): the paper press (10x10x5 block anchored at its
// bottom, the sphere pressed 1.5 cm deep over 100 steps and held, fracture on, as bench_step's
// row) stepped with fragment contact off and on, interleaved in the same run, medians of per-step
// thread CPU time over repeated runs; and the stage alone (core/fragment_stage.hpp) timed in a
// third world pressed as the second, then switched off (sb_world_set_def) to run the stage
// itself on its state after each step (the same work as inside the step, one stage later), so
// that the two simulations' different pieces do not hide its cost. Writes CSV.
//   bench_fragment_contact [out.csv] [repeats] [steps]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "bench_common.hpp"
#include "core/fragment_stage.hpp"  // the stage alone
#include "softbreak/softbreak.h"
#include "state/world.hpp"

namespace {

constexpr int kWarmup = 120;  // the press reaches its depth at 100

sb_world* press_world(bool fragment_contact, int32_t* tool, sb_pose* pose) {
  sb_world_def def = sb_default_world_def();
  def.fracture = 1;
  def.integrator = SB_INTEGRATOR_EXPONENTIAL;
  def.dt = 0.01;
  def.fragment_contact = fragment_contact;
  sb_world* w = nullptr;
  sbb::check(sb_world_create(&def, &w), "create");
  sb_box_def box = sb_default_box_def();
  sbb::check(sb_world_add_box(w, &box), "box");
  const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
  sbb::check(sb_world_anchor_region(w, lo, hi, nullptr), "anchor");
  sb_tool_def t = sb_default_tool_def();
  const double top = 0.05;
  t.pose.position[0] = 0.05, t.pose.position[1] = 0.05, t.pose.position[2] = top + 0.03;
  sbb::check(sb_tool_create(w, &t, tool), "tool");
  for (int k = 1; k <= kWarmup; ++k) {
    sb_pose p = t.pose;
    p.position[2] = top + 0.02 - 0.015 * std::min(1.0, k / 100.0);
    sbb::check(sb_tool_set_pose(w, *tool, &p), "pose");
    sbb::check(sb_world_step(w, 1), "step");
    *pose = p;
  }
  return w;
}

struct Run {
  double off_us, on_us, stage_us;
  int32_t fragments, candidates_max, pushes;
  int64_t builds;  // broad phases made by the stage alone over the measured steps
};

Run run_once(int steps) {
  int32_t tools[3];
  sb_pose poses[3];
  sb_world* off = press_world(false, &tools[0], &poses[0]);
  sb_world* on = press_world(true, &tools[1], &poses[1]);
  sb_world* probe = press_world(true, &tools[2], &poses[2]);
  sb_world_def def;
  sbb::check(sb_world_get_def(probe, &def), "def");
  def.fragment_contact = 0;
  sbb::check(sb_world_set_def(probe, &def), "def");
  const int64_t builds = probe->fragments.builds;
  std::vector<double> t_off, t_on, t_stage;
  Run r{};
  for (int k = 0; k < steps; ++k) {
    for (sb_world* w : {off, on}) {
      const double a = sbb::thread_cpu_seconds();
      sbb::check(sb_world_step(w, 1), "step");
      (w == off ? t_off : t_on).push_back(1e6 * (sbb::thread_cpu_seconds() - a));
    }
    sbb::check(sb_world_step(probe, 1), "step");
    const double a = sbb::thread_cpu_seconds();
    r.pushes += sb::fragment_contact_stage(probe, probe->pos(), probe->vel());
    t_stage.push_back(1e6 * (sbb::thread_cpu_seconds() - a));
    r.candidates_max = std::max(r.candidates_max, probe->fragments.last_candidates);
  }
  r.builds = probe->fragments.builds - builds;
  sbb::check(sb_world_fragment_count(on, &r.fragments), "fragments");
  r.off_us = sbb::median(t_off);
  r.on_us = sbb::median(t_on);
  r.stage_us = sbb::median(t_stage);
  for (sb_world* w : {off, on, probe}) sb_world_destroy(w);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const char* out_path = argc > 1 ? argv[1] : "bench_fragment_contact.csv";
  const int repeats = argc > 2 ? std::max(1, std::atoi(argv[2])) : 5;
  const int steps = argc > 3 ? std::max(1, std::atoi(argv[3])) : 300;
  FILE* csv = sbb::open_csv(out_path);
  std::fprintf(csv,
               "repeat,steps,off_us,on_us,ratio,stage_us,stage_share,fragments,"
               "candidates_max,pushes,builds\n");
  std::vector<double> off, on, ratio, stage, share;
  std::printf("%6s %10s %10s %8s %10s %8s %9s %10s %8s %7s\n", "repeat", "off us", "on us", "ratio",
              "stage us", "share", "fragments", "candidates", "pushes", "builds");
  for (int r = 0; r < repeats; ++r) {
    const Run x = run_once(steps);
    off.push_back(x.off_us), on.push_back(x.on_us), ratio.push_back(x.on_us / x.off_us);
    stage.push_back(x.stage_us), share.push_back(x.stage_us / x.off_us);
    std::printf("%6d %10.1f %10.1f %8.3f %10.1f %8.3f %9d %10d %8d %7lld\n", r, x.off_us, x.on_us,
                ratio.back(), x.stage_us, share.back(), x.fragments, x.candidates_max, x.pushes,
                (long long)x.builds);
    std::fprintf(csv, "%d,%d,%.3f,%.3f,%.4f,%.3f,%.4f,%d,%d,%d,%lld\n", r, steps, x.off_us, x.on_us,
                 ratio.back(), x.stage_us, share.back(), x.fragments, x.candidates_max, x.pushes,
                 (long long)x.builds);
  }
  std::printf("median %10.1f %10.1f %8.3f %10.1f %8.3f\n", sbb::median(off), sbb::median(on),
              sbb::median(ratio), sbb::median(stage), sbb::median(share));
  std::fprintf(csv, "median,%d,%.3f,%.3f,%.4f,%.3f,%.4f,,,,\n", steps, sbb::median(off),
               sbb::median(on), sbb::median(ratio), sbb::median(stage), sbb::median(share));
  std::fclose(csv);
  return 0;
}
