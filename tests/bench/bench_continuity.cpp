// The tool's force tick to tick while the paper's sphere (Fig. 5) and cylinder (Fig. 6) scenes
// break the block, scripted as tests/fracture/test_force_continuity.c scripts them (the tool
// moves down for 3 s, no rate limiter), for each reaction skin (sb_world_def.contact_skin) and
// inversion guard ramp (sb_world_def.guard_ramp):
//   ratios: the largest |force| change a tick at a split tick (the change to the next tick, as
//     the test measures it) over the median change a tick while the tool touches the block
//     (the test's median; "pre" = over the contact ticks before the first split), for the first
//     breaking episode (split ticks until five pass without one) and for the sustained tearing
//     (every split tick after that episode); "kink": the largest change of the change a tick,
//     |F(k+1) - 2 F(k) + F(k-1)|, at a sustained split tick over the median change (a step in
//     the force makes it large, a steep but steady ramp does not);
//   what the worst sustained ticks are made of: the reaction is a sum over held nodes (with a
//     skin: over the nodes within it, weighted, signed), so its change splits exactly into
//     nodes that start being held, stop being held, and stay held;
//     for each, how many are corners of a single tet and how many had a guard face active
//     (d <= d0 at the end of the tick before, which sets the next step's guard force).
// Not a test (no assertions); prints a table and writes CSV.
//   bench_continuity [--csv FILE] [--ramps 0,0.25,0.5,1] [--dts 0.01,0.001] [--skins 0,0.3]
//                    [--worst N] [--no-guard]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "contact/pose.hpp"
#include "contact/shapes.hpp"
#include "physics/springs.hpp"
#include "../fracture/paper_press.h"
#include "softbreak/softbreak.h"
#include "state/world.hpp"

namespace {

void check(sb_status s, const char* what) {
  if (s != SB_OK) {
    std::fprintf(stderr, "%s: %s: %s\n", what, sb_status_name(s), sb_last_error());
    std::exit(1);
  }
}

std::vector<double> parse_list(const char* s) {
  std::vector<double> out;
  for (const char* p = s; *p;) {
    char* end = nullptr;
    out.push_back(std::strtod(p, &end));
    if (end == p) break;
    p = *end == ',' ? end + 1 : end;
  }
  return out;
}

// What one tick's reaction is made of (after the step of that tick).
struct Tick {
  double force = 0;  // |tool force| from the API
  double recon = 0;  // |sum of held nodes' reactions| recomputed here (a check)
  int32_t contacts = 0, splits = 0;
  int32_t guard_faces = 0;   // (tet, face) pairs with d <= d0 at the end of the tick
  int32_t held_guarded = 0;  // held nodes with a guard face active
  int32_t held_single = 0;   // held nodes that are a corner of one tet only
  // change to this tick's reaction from the last: nodes that start, stop, stay held
  int32_t enter = 0, leave = 0;
  double d_enter = 0, d_leave = 0, d_stay = 0;   // |vector change| of each group
  int32_t enter_single = 0, leave_single = 0;    // of them, single-tet corners
  int32_t enter_guarded = 0, leave_guarded = 0;  // guard active at the tick before
  int32_t stay_guard_flips = 0;                  // held both ticks, guard state changed
};

struct Run {
  std::vector<Tick> ticks;  // ticks[0]: before the first step
  int64_t splits = 0;
  int32_t fragments = 0, unstable = 0;
  int64_t unsplittable = 0;
};

struct Scene {
  const char* name;
  bool cylinder;
};

// Per node after a step: held (on the tool's surface, not fixed) and its reaction (the pressing
// part of its spring force along the normal, as contact_reaction computes it).
void held_reactions(const sb_world* w, const sb::Shape& shape, const sb_pose& pose, double skin,
                    std::vector<uint8_t>& held, std::vector<double>& react) {
  const int32_t n = w->topo.node_count;
  const double* x = w->x[w->cur].data();
  double R[9];
  sb::quat_to_matrix(pose.orientation, R);
  // contact leaves every node it holds on the surface (projected there), up to rounding
  const double touch = skin > 0 ? skin * w->median_edge : 1e-9 * w->median_edge;
  held.assign(size_t(n), 0);
  react.assign(3 * size_t(n), 0);
  for (int32_t i = 0; i < n; ++i) {
    if (w->fixed[size_t(i)]) continue;
    double local[3], pt[3], nl[3], nw[3];
    sb::pose_inverse_apply(R, pose.position, x + 3 * i, local);
    sb::shape_project(shape, local, pt, nl);
    const double dx = local[0] - pt[0], dy = local[1] - pt[1], dz = local[2] - pt[2];
    if (dx * dx + dy * dy + dz * dz >= touch * touch) continue;
    const double wgt = skin > 0 ? 1 - std::sqrt(dx * dx + dy * dy + dz * dz) / touch : 1;
    held[size_t(i)] = 1;
    sb::rotate(R, nl, nw);
    double fs[3];
    sb::node_spring_force(w->topo, x, i, fs);
    if (skin > 0)
      for (int k = 0; k < 3; ++k) fs[k] += w->mass[size_t(i)] * w->def.gravity[k];
    const double fn = fs[0] * nw[0] + fs[1] * nw[1] + fs[2] * nw[2];
    if (fn >= 0 && !(skin > 0)) continue;  // (with a skin, signed)
    for (int d = 0; d < 3; ++d) react[3 * size_t(i) + d] = wgt * fn * nw[d];
  }
}

// Per node: 1 when the guard acts on it as the opposite node of some face of its tets (d <= d0
// at these positions), and the number of (tet, face) pairs doing so.
int32_t guard_state(const sb_world* w, std::vector<uint8_t>& guarded) {
  const sb::Topology& topo = w->topo;
  const double* x = w->x[w->cur].data();
  guarded.assign(size_t(topo.node_count), 0);
  if (!w->def.inversion_guard) return 0;
  int32_t faces = 0;
  for (int32_t t = 0; t < topo.tet_count; ++t) {
    const int32_t* nd = topo.tet_nodes.data() + 4 * t;
    for (int face = 0; face < 4; ++face) {
      const double* a = x + 3 * nd[sb::kFaceCorners[face][0]];
      const double* b = x + 3 * nd[sb::kFaceCorners[face][1]];
      const double* c = x + 3 * nd[sb::kFaceCorners[face][2]];
      const double* p = x + 3 * nd[face];
      const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
      const double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      const double nx = u[1] * v[2] - u[2] * v[1], ny = u[2] * v[0] - u[0] * v[2],
                   nz = u[0] * v[1] - u[1] * v[0];
      const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
      if (!(len > 0)) continue;
      const double d = -((p[0] - a[0]) * nx + (p[1] - a[1]) * ny + (p[2] - a[2]) * nz) / len;
      if (d > w->def.guard_distance * topo.tet_rest_height[4 * size_t(t) + face]) continue;
      ++faces;
      guarded[size_t(nd[face])] = 1;
    }
  }
  return faces;
}

Run run(const Scene& scene, double dt, double ramp, double skin, bool guard) {
  sb_world_def def = sb_default_world_def();
  def.dt = dt;
  def.guard_ramp = ramp;
  def.contact_skin = skin;
  def.inversion_guard = guard ? 1 : 0;
  const int ticks = int(std::lround(3.0 / dt));
  sb_world* w = nullptr;
  check(sb_world_create(&def, &w), "sb_world_create");
  sb_box_def box = sb_default_box_def();
  check(sb_world_add_box(w, &box), "sb_world_add_box");
  const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
  check(sb_world_anchor_region(w, lo, hi, nullptr), "sb_world_anchor_region");
  double z0, z1;
  const sb_tool_def tool = paper_press_tool(scene.cylinder, &z0, &z1);
  sb::Shape shape;
  shape.kind = tool.shape;
  shape.radius = tool.radius;
  shape.half_length = tool.half_length;
  int32_t id = -1;
  check(sb_tool_create(w, &tool, &id), "sb_tool_create");
  Run out;
  out.ticks.resize(size_t(ticks) + 1);
  std::vector<uint8_t> held, held_prev, guarded, guarded_prev;
  std::vector<double> react, react_prev;
  std::vector<int32_t> tets_of;
  held_reactions(w, shape, tool.pose, skin, held_prev, react_prev);
  guard_state(w, guarded_prev);
  int64_t before = 0;
  for (int k = 1; k <= ticks; ++k) {
    sb_pose p = tool.pose;
    p.position[2] = z0 + (z1 - z0) * (k * dt / 3.0);
    check(sb_tool_set_pose(w, id, &p), "sb_tool_set_pose");
    const sb_status s = sb_world_step(w, 1);
    if (s == SB_ERR_UNSTABLE)
      ++out.unstable;
    else
      check(s, "sb_world_step");
    Tick& t = out.ticks[size_t(k)];
    double f[3];
    check(sb_tool_get_wrench(w, id, f, nullptr, &t.contacts), "sb_tool_get_wrench");
    t.force = std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    sb_stats st;
    check(sb_world_get_stats(w, &st), "sb_world_get_stats");
    t.splits = int32_t(st.splits_total - before);
    before = st.splits_total;

    held_reactions(w, shape, p, skin, held, react);
    t.guard_faces = guard_state(w, guarded);
    const int32_t n = w->topo.node_count;
    tets_of.assign(size_t(n), 0);
    for (int32_t j = 0; j < 4 * w->topo.tet_count; ++j) ++tets_of[size_t(w->topo.tet_nodes[j])];
    held_prev.resize(size_t(n), 0);  // nodes a split made were not held before
    react_prev.resize(3 * size_t(n), 0);
    guarded_prev.resize(size_t(n), 0);
    double sum[3] = {0, 0, 0}, de[3] = {0, 0, 0}, dl[3] = {0, 0, 0}, ds[3] = {0, 0, 0};
    for (int32_t i = 0; i < n; ++i) {
      const size_t u = size_t(i);
      const bool now = held[u], was = held_prev[u], single = tets_of[u] == 1;
      if (now) {
        t.held_guarded += guarded[u];
        t.held_single += single;
      }
      double* acc = now && was ? ds : now ? de : was ? dl : nullptr;
      if (!acc) continue;
      for (int d = 0; d < 3; ++d) {
        sum[d] += react[3 * u + d];
        acc[d] += react[3 * u + d] - react_prev[3 * u + d];
      }
      if (now && !was) ++t.enter, t.enter_single += single, t.enter_guarded += guarded_prev[u];
      if (was && !now) ++t.leave, t.leave_single += single, t.leave_guarded += guarded_prev[u];
      if (now && was && guarded[u] != guarded_prev[u]) ++t.stay_guard_flips;
    }
    auto norm = [](const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); };
    t.recon = norm(sum);
    t.d_enter = norm(de), t.d_leave = norm(dl), t.d_stay = norm(ds);
    held.swap(held_prev), react.swap(react_prev), guarded.swap(guarded_prev);
  }
  out.splits = before;
  check(sb_world_fragment_count(w, &out.fragments), "sb_world_fragment_count");
  check(sb_world_warning_count(w, SB_WARN_UNSPLITTABLE, &out.unsplittable), "warning count");
  sb_world_destroy(w);
  return out;
}

double median_of(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string csv_path = "bench_continuity.csv";
  std::vector<double> ramps = {0, 0.25, 0.5, 1}, dts = {0.01, 0.001}, skins = {0, 0.3};
  int worst_count = 0;
  bool guard = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--csv" && i + 1 < argc)
      csv_path = argv[++i];
    else if (a == "--ramps" && i + 1 < argc)
      ramps = parse_list(argv[++i]);
    else if (a == "--dts" && i + 1 < argc)
      dts = parse_list(argv[++i]);
    else if (a == "--worst" && i + 1 < argc)
      worst_count = std::atoi(argv[++i]);
    else if (a == "--skins" && i + 1 < argc)
      skins = parse_list(argv[++i]);
    else if (a == "--no-guard")
      guard = false;
    else {
      std::fprintf(stderr,
                   "usage: %s [--csv FILE] [--ramps 0,0.25,0.5,1] [--dts 0.01,0.001] "
                   "[--skins 0,0.3] [--worst N] [--no-guard]\n",
                   argv[0]);
      return 2;
    }
  }
  FILE* csv = std::fopen(csv_path.c_str(), "w");
  if (!csv) {
    std::fprintf(stderr, "cannot write %s\n", csv_path.c_str());
    return 1;
  }
  std::fprintf(csv,
               "scene,dt,guard,ramp,skin,median,median_pre,first_split,episode_end,first_ratio,"
               "sustained_ratio,sustained_ratio_pre,sustained_p90_ratio,sustained_kink_ratio,"
               "worst_tick,force_before_split,splits,fragments,unsplittable,unstable,"
               "max_recon_error\n");
  std::printf("%-8s %6s %5s %4s %9s %6s %7s %7s %7s %6s %6s %7s %6s %5s %7s %4s %s\n", "scene",
              "dt", "ramp", "skin", "median N", "first", "sust", "sust/pre", "p90", "kink", "worst",
              "F@split", "splits", "frag", "unsplit", "rollb", "recon err");
  const Scene scenes[] = {{"sphere", false}, {"cylinder", true}};
  for (const Scene& scene : scenes)
    for (double dt : dts)
      for (double skin : skins)
        for (double ramp : ramps) {
          const Run r = run(scene, dt, ramp, skin, guard);
          const int ticks = int(r.ticks.size()) - 1;
          std::vector<double> changes, pre;
          int first = -1;
          for (int k = 1; k <= ticks; ++k)
            if (first < 0 && r.ticks[size_t(k)].splits) first = k;
          for (int k = 2; k <= ticks; ++k)
            if (r.ticks[size_t(k)].contacts > 0 || r.ticks[size_t(k - 1)].contacts > 0) {
              const double c = std::fabs(r.ticks[size_t(k)].force - r.ticks[size_t(k - 1)].force);
              changes.push_back(c);
              if (first < 0 || k <= first) pre.push_back(c);
            }
          const double median = median_of(changes), median_pre = median_of(pre);
          // the first episode: split ticks until five pass without one; the rest is sustained
          int last = -1;
          double first_worst = 0, sust_worst = 0, sust_kink = 0;
          int worst_tick = -1;
          std::vector<double> sust;
          std::vector<int> sust_ticks;
          bool in_episode = true;
          for (int k = 1; k < ticks; ++k) {
            if (!r.ticks[size_t(k)].splits) continue;
            if (in_episode && last >= 0 && k - last >= 5) in_episode = false;
            const double c = std::fabs(r.ticks[size_t(k + 1)].force - r.ticks[size_t(k)].force);
            if (in_episode) {
              last = k;
              first_worst = std::max(first_worst, c);
            } else {
              sust.push_back(c);
              sust_ticks.push_back(k);
              // the change of the change: a step in the force makes it, a steady ramp does not
              const double kink =
                  std::fabs(r.ticks[size_t(k + 1)].force - 2 * r.ticks[size_t(k)].force +
                            r.ticks[size_t(k - 1)].force);
              sust_kink = std::max(sust_kink, kink);
              if (c > sust_worst) sust_worst = c, worst_tick = k;
            }
          }
          std::vector<double> sorted = sust;
          std::sort(sorted.begin(), sorted.end());
          const double p90 = sorted.empty() ? NAN : sorted[size_t(0.9 * double(sorted.size() - 1))];
          double recon_err = 0;
          for (const Tick& t : r.ticks)
            recon_err = std::max(recon_err, std::fabs(t.recon - t.force));
          const double before_split = first > 1 ? r.ticks[size_t(first - 1)].force : NAN;
          std::printf(
              "%-8s %6g %5g %4g %9.5f %6.2f %7.2f %7.2f %7.2f %6.2f %6d %7.4f %6lld %5d %7lld %4d "
              "%.1e\n",
              scene.name, dt, ramp, skin, median, first_worst / median, sust_worst / median,
              sust_worst / median_pre, p90 / median, sust_kink / median, worst_tick, before_split,
              (long long)r.splits, r.fragments, (long long)r.unsplittable, r.unstable, recon_err);
          std::fprintf(csv,
                       "%s,%g,%d,%g,%g,%.6g,%.6g,%d,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%.6g,%lld,%d,%"
                       "lld,%d,%.3g\n",
                       scene.name, dt, guard ? 1 : 0, ramp, skin, median, median_pre, first, last,
                       first_worst / median, sust_worst / median, sust_worst / median_pre,
                       p90 / median, sust_kink / median, worst_tick, before_split,
                       (long long)r.splits, r.fragments, (long long)r.unsplittable, r.unstable,
                       recon_err);
          // Over the sustained split ticks whose change exceeds 2x the median: the share of the
          // change from nodes that start or stop being held, and what those nodes are.
          {
            double moved = 0, stayed = 0;
            long nodes = 0, single = 0, guarded = 0, big = 0;
            for (size_t j = 0; j < sust.size(); ++j) {
              if (sust[j] <= 2 * median) continue;
              const Tick& b = r.ticks[size_t(sust_ticks[j] + 1)];
              ++big;
              moved += b.d_enter + b.d_leave, stayed += b.d_stay;
              nodes += b.enter + b.leave;
              single += b.enter_single + b.leave_single;
              guarded += b.enter_guarded + b.leave_guarded;
            }
            std::printf(
                "  %ld split ticks > 2x median: |dF| of nodes entering/leaving contact %.0f %% "
                "(vs staying); of those %ld nodes, %.0f %% corners of one tet, %.0f %% guard "
                "active the tick before\n",
                big, 100 * moved / std::max(1e-300, moved + stayed), nodes,
                100.0 * double(single) / double(std::max(1L, nodes)),
                100.0 * double(guarded) / double(std::max(1L, nodes)));
          }
          // The worst sustained ticks: the change k -> k+1 and what it is made of.
          if (worst_count > 0) {
            std::vector<size_t> order(sust.size());
            for (size_t j = 0; j < order.size(); ++j) order[j] = j;
            std::sort(order.begin(), order.end(),
                      [&](size_t a, size_t b) { return sust[a] > sust[b]; });
            std::printf(
                "  tick  x med  force -> next  contacts  splits | enter(1tet,grd) |dF|  leave(1tet,"
                "grd) |dF|  stay |dF| grd-flips | held: 1tet grd | guard faces\n");
            for (size_t j = 0; j < order.size() && int(j) < worst_count; ++j) {
              const int k = sust_ticks[order[j]];
              const Tick& a = r.ticks[size_t(k)];
              const Tick& b = r.ticks[size_t(k + 1)];
              std::printf(
                  "  %4d %6.2f  %.3f -> %.3f  %3d -> %3d  %3d | %2d(%2d,%2d) %.3f  %2d(%2d,%2d) "
                  "%.3f  %.3f %2d | %3d %3d | %d -> %d\n",
                  k, sust[order[j]] / median, a.force, b.force, a.contacts, b.contacts, a.splits,
                  b.enter, b.enter_single, b.enter_guarded, b.d_enter, b.leave, b.leave_single,
                  b.leave_guarded, b.d_leave, b.d_stay, b.stay_guard_flips, b.held_single,
                  b.held_guarded, a.guard_faces, b.guard_faces);
            }
          }
          std::fflush(stdout);
        }
  std::fclose(csv);
  return 0;
}
