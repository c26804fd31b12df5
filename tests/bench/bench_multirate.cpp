// bench_multirate: the multirate scheme's force error against full-rate stepping (not a test).
//
// The paper sphere scene through the server's core on virtual time (no threads, the same on
// every machine): the world stepped every tick (full rate, the reference) and every N ticks by
// N periods (N = 1, 2, 4, 8), the tick rendering either from the local linear model of the
// contact (force and stiffness of the last body step) or from the last body force held
// (zero-order hold). A body step lands a body period after it started, as a body thread that
// takes the whole period would hand it over. Two device motions, both in contact without
// fracture: "press" (from 2 mm above the block to 7 mm into it in 0.6 s, eased, then held) and
// "wobble" (the same press, then 1 mm up and down at 2 Hz). For each it prints and writes (CSV) the
// RMS and largest force error relative to the full-rate force's peak, and the largest tick-to-tick
// change of the rendered force at body-step landings and at other ticks.
//
//   bench_multirate [--csv tests/bench/results/bench_multirate.csv] [--trace FILE]
//
// --trace writes the force of every tick for N = 4 (both renderings) and full rate, wobble.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "realtime/config.hpp"
#include "realtime/core.hpp"
#include "scene.hpp"

using namespace sbs::rt;

namespace {

constexpr int64_t kMs = 1000000;
constexpr int64_t kTicks = 2000;

// Smooth motions (no step in velocity: a tool stopped dead in one tick leaves the body for a
// tick at full rate, as the pressed nodes' momentum carries them off, which is not what this
// measures). The sphere's lowest point meets the block's top at z = 0.07.
double device_z(const std::string& motion, int64_t t) {
  const double s = std::min(1.0, double(t) / 600.0);
  const double approach = 0.072 - 0.009 * 0.5 * (1 - std::cos(M_PI * s));  // to 7 mm in 0.6 s
  if (motion == "press" || t < 600) return approach;
  // wobble: 1 mm up and down at 2 Hz about 7 mm, easing in over its first period
  const double u = double(t - 600) * 1e-3, ease = std::min(1.0, u / 0.5);
  return 0.063 + 0.001 * ease * std::sin(2 * M_PI * 2.0 * u);
}

// Force (z and magnitude) of every tick, and which ticks a body step landed on.
struct Run {
  std::vector<double> fz, fmag;
  std::vector<char> landing;
  int64_t contacts_peak = 0;
};

Run run(const sbs::Scene& scene, const std::string& motion, int divisor, bool hold) {
  Config cfg;
  cfg.watchdog = 10;
  cfg.max_force_rate = 0;  // the rendering itself, without the rate limiter's help
  cfg.multirate = divisor > 0;
  cfg.body_divisor = divisor > 0 ? divisor : 1;
  cfg.multirate_hold = hold;
  Core core;
  std::string error;
  if (!core.init(scene, cfg, 0, error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    std::exit(1);
  }
  Run r;
  Pose p;
  p.position[0] = 0.05, p.position[1] = 0.05;
  for (int64_t t = 0; t < kTicks; ++t) {
    p.position[2] = device_z(motion, t);
    p.seq = t;
    if (core.offer_pose(p, t * kMs) != -1) {
      std::fprintf(stderr, "pose %lld refused\n", (long long)t);
      std::exit(1);
    }
    const int64_t before = divisor > 0 ? core.blend(0).landings() : 0;
    core.tick(t * kMs);
    const double* f = core.out(0).force;
    r.fz.push_back(f[2]);
    r.fmag.push_back(std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]));
    r.landing.push_back(divisor > 0 && core.blend(0).landings() != before);
    r.contacts_peak = std::max<int64_t>(r.contacts_peak, core.out(0).contacts);
    if (core.counters().splits_total > 0) {
      std::fprintf(stderr, "%s N=%d: the block split; the comparison needs no fracture\n",
                   motion.c_str(), divisor);
      std::exit(1);
    }
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string csv = "bench_multirate.csv", trace;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--csv")) csv = argv[i + 1];
    if (!std::strcmp(argv[i], "--trace")) trace = argv[i + 1];
  }
  sbs::Scene scene;
  std::string error;
  if (!sbs::load_scene(std::string(SB_SOURCE_DIR) + "/server/scenes/paper-sphere.json", scene,
                       error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  FILE* out = std::fopen(csv.c_str(), "w");
  if (!out) {
    std::fprintf(stderr, "cannot write %s\n", csv.c_str());
    return 1;
  }
  std::fprintf(out,
               "motion,divisor,rendering,peak_N,rms_error_N,max_error_N,rms_rel,max_rel,"
               "max_jump_landing_N,max_jump_between_N,max_jump_full_rate_N\n");
  std::printf("%-7s %3s %-6s %8s %10s %10s %8s %8s %6s %12s %12s\n", "motion", "N", "model",
              "peak N", "rms err N", "max err N", "rms %", "max %", "at", "jump land N",
              "jump else N");
  for (const char* motion : {"press", "wobble"}) {
    const Run full = run(scene, motion, 0, false);
    double peak = 0, full_jump = 0;
    for (size_t i = 0; i < full.fmag.size(); ++i) {
      peak = std::max(peak, full.fmag[i]);
      if (i > 0) full_jump = std::max(full_jump, std::fabs(full.fz[i] - full.fz[i - 1]));
    }
    std::vector<Run> traced;
    for (int n : {1, 2, 4, 8}) {
      for (bool hold : {false, true}) {
        const Run r = run(scene, motion, n, hold);
        double se = 0, me = 0, jl = 0, jo = 0;
        size_t worst = 0;
        for (size_t i = 0; i < r.fz.size(); ++i) {
          const double e = std::fabs(r.fz[i] - full.fz[i]);
          se += e * e;
          if (e > me) me = e, worst = i;
          if (i == 0) continue;
          const double j = std::fabs(r.fz[i] - r.fz[i - 1]);
          (r.landing[i] ? jl : jo) = std::max(r.landing[i] ? jl : jo, j);
        }
        const double rms = std::sqrt(se / double(r.fz.size()));
        const char* name = hold ? "hold" : "linear";
        std::printf("%-7s %3d %-6s %8.3f %10.4f %10.4f %8.2f %8.2f %6zu %12.4f %12.4f\n", motion, n,
                    name, peak, rms, me, 100 * rms / peak, 100 * me / peak, worst, jl, jo);
        std::fprintf(out, "%s,%d,%s,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", motion, n, name,
                     peak, rms, me, rms / peak, me / peak, jl, jo, full_jump);
        if (n == 4 && !std::strcmp(motion, "wobble")) traced.push_back(r);
      }
    }
    if (!trace.empty() && !std::strcmp(motion, "wobble")) {
      FILE* tf = std::fopen(trace.c_str(), "w");
      if (!tf) return 1;
      std::fprintf(tf, "tick,device_z,full_rate_fz,linear4_fz,hold4_fz,landing4\n");
      for (int64_t t = 0; t < kTicks; ++t)
        std::fprintf(tf, "%lld,%.6f,%.6f,%.6f,%.6f,%d\n", (long long)t, device_z(motion, t),
                     full.fz[size_t(t)], traced[0].fz[size_t(t)], traced[1].fz[size_t(t)],
                     int(traced[0].landing[size_t(t)]));
      std::fclose(tf);
    }
    std::printf("%-7s full rate: peak %.3f N, largest tick-to-tick change %.4f N\n", motion, peak,
                full_jump);
  }
  std::fclose(out);
  return 0;
}
