// Shared helpers for the C++ tests: CMocka includes, a world builder, topology invariants.
#pragma once
// clang-format off
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
extern "C" {
#include <cmocka.h>
}
// clang-format on
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>
#include <vector>

#include "state/world.hpp"
#include "softbreak/softbreak.h"

#define SB_CHECK(call)                                                                       \
  do {                                                                                       \
    sb_status st_ = (call);                                                                  \
    if (st_ != SB_OK) fail_msg("%s -> %s: %s", #call, sb_status_name(st_), sb_last_error()); \
  } while (0)

namespace sbt {

// Deterministic generator (xorshift64*), so tests never depend on rand().
struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(seed ? seed : 1) {}
  uint64_t next() {
    s ^= s >> 12, s ^= s << 25, s ^= s >> 27;
    return s * 2685821657736338717ull;
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0,1)
  double range(double a, double b) { return a + (b - a) * uniform(); }
};

inline sb_world* paper_world(sb_world_def def = sb_default_world_def(), bool anchor_bottom = true) {
  sb_world* w = nullptr;
  SB_CHECK(sb_world_create(&def, &w));
  sb_box_def box = sb_default_box_def();
  SB_CHECK(sb_world_add_box(w, &box));
  if (anchor_bottom) {
    const double lo[3] = {-1, -1, -1e-3}, hi[3] = {1, 1, 1e-3};
    SB_CHECK(sb_world_anchor_region(w, lo, hi, nullptr));
  }
  return w;
}

// The default sphere, started over the paper block's middle, pressed `down` a step (0.2 mm) and
// drifting `drift` a step along x (0.05 mm), one step per call: a scripted press that fractures.
// after_step() runs after each step (a test's per-step counts).
template <class AfterStep>
inline int32_t press_sphere_each(sb_world* w, int steps, AfterStep after_step, double down = 0.0002,
                                 double drift = 0.00005) {
  sb_tool_def t = sb_default_tool_def();
  t.pose.position[0] = 0.05, t.pose.position[1] = 0.05, t.pose.position[2] = 0.07;
  int32_t id = -1;
  SB_CHECK(sb_tool_create(w, &t, &id));
  for (int k = 0; k < steps; ++k) {
    sb_pose p = t.pose;
    p.position[2] = 0.07 - down * k;
    p.position[0] = 0.05 + drift * k;
    SB_CHECK(sb_tool_set_pose(w, id, &p));
    SB_CHECK(sb_world_step(w, 1));
    after_step();
  }
  return id;
}
inline int32_t press_sphere(sb_world* w, int steps, double down = 0.0002, double drift = 0.00005) {
  return press_sphere_each(
      w, steps, [] {}, down, drift);
}

// Cuts the paper block in two by the plane x = `x` (sb_world_cut_plane) and checks that it made
// two fragments.
inline void cut_in_two(sb_world* w, double x) {
  const double point[3] = {x, 0.05, 0.02}, normal[3] = {1, 0, 0};
  int32_t cut = 0;
  SB_CHECK(sb_world_cut_plane(w, point, normal, &cut));
  assert_true(cut > 0);
  int32_t fragments = 0;
  SB_CHECK(sb_world_fragment_count(w, &fragments));
  assert_int_equal(fragments, 2);
}

inline uint64_t hash(const sb_world* w) {
  uint64_t h = 0;
  SB_CHECK(sb_world_state_hash(w, &h));
  return h;
}

// Every structural invariant of the topology; fails the test with the first broken one.
inline void check_topology(const sb_world* w) {
  const sb::Topology& t = w->topo;
  const int32_t n = t.node_count;
  // Tet corners: valid, distinct, and each on its node's corner list exactly once.
  std::vector<int32_t> listed(size_t(4 * t.tet_count), 0);
  for (int32_t i = 0; i < n; ++i)
    for (int32_t c = t.node_first_corner[size_t(i)]; c >= 0; c = t.corner_next[size_t(c)]) {
      if (t.tet_nodes[size_t(c)] != i)
        fail_msg("corner %d listed under node %d but is node %d", c, i, t.tet_nodes[size_t(c)]);
      listed[size_t(c)]++;
    }
  for (int32_t c = 0; c < 4 * t.tet_count; ++c) {
    const int32_t v = t.tet_nodes[size_t(c)];
    if (v < 0 || v >= n) fail_msg("tet %d corner %d node %d out of range", c / 4, c % 4, v);
    if (listed[size_t(c)] != 1) fail_msg("corner %d listed %d times", c, listed[size_t(c)]);
  }
  // Edges of tets, counted, against the springs.
  std::map<std::pair<int32_t, int32_t>, int32_t> edge_tets;
  for (int32_t e = 0; e < t.tet_count; ++e) {
    const int32_t* c = &t.tet_nodes[size_t(4 * e)];
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) {
        if (c[a] == c[b]) fail_msg("tet %d repeats node %d", e, c[a]);
        edge_tets[{std::min(c[a], c[b]), std::max(c[a], c[b])}]++;
      }
  }
  std::set<std::pair<int32_t, int32_t>> springs;
  for (int32_t s = 0; s < t.spring_count; ++s) {
    const int32_t a = t.spring_nodes[size_t(2 * s)], b = t.spring_nodes[size_t(2 * s + 1)];
    if (a < 0 || a >= n || b < 0 || b >= n || a == b)
      fail_msg("spring %d has bad ends %d %d", s, a, b);
    const auto key = std::make_pair(std::min(a, b), std::max(a, b));
    if (!springs.insert(key).second) fail_msg("spring %d-%d duplicated", a, b);
    auto it = edge_tets.find(key);
    if (it == edge_tets.end()) fail_msg("spring %d-%d is used by no tet", a, b);
    if (it->second != t.spring_tets[size_t(s)])
      fail_msg("spring %d-%d counts %d tets, really %d", a, b, t.spring_tets[size_t(s)],
               it->second);
    double d2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double d = w->rest[size_t(3 * a + k)] - w->rest[size_t(3 * b + k)];
      d2 += d * d;
    }
    // (the length it was made with: plastic flow moves spring_rest, never spring_rest0)
    if (std::fabs(std::sqrt(d2) - t.spring_rest0[size_t(s)]) > 1e-12)
      fail_msg("spring %d-%d rest length when made %g, rest positions say %g", a, b,
               t.spring_rest0[size_t(s)], std::sqrt(d2));
    if (w->def.yield_strain == 0 && t.spring_rest[size_t(s)] != t.spring_rest0[size_t(s)])
      fail_msg("spring %d-%d rest length %g moved without plasticity (made %g)", a, b,
               t.spring_rest[size_t(s)], t.spring_rest0[size_t(s)]);
    if (t.find_spring(a, b) != s || t.find_spring(b, a) != s)
      fail_msg("spring %d-%d not found by its ends", a, b);
  }
  if (springs.size() != edge_tets.size())
    fail_msg("%zu tet edges but %zu springs", edge_tets.size(), springs.size());
  // Surface: closed and consistently wound (every directed edge has its reverse).
  int32_t tris = 0;
  SB_CHECK(sb_world_get_surface(w, nullptr, nullptr, nullptr, 0, &tris));
  std::vector<int32_t> tri(size_t(3 * tris));
  SB_CHECK(sb_world_get_surface(w, tri.data(), nullptr, nullptr, tris, &tris));
  std::map<std::pair<int32_t, int32_t>, int32_t> directed;
  for (int32_t i = 0; i < tris; ++i)
    for (int k = 0; k < 3; ++k)
      directed[{tri[size_t(3 * i + k)], tri[size_t(3 * i + (k + 1) % 3)]}]++;
  for (const auto& d : directed) {
    auto rev = directed.find({d.first.second, d.first.first});
    if (rev == directed.end() || rev->second != d.second)
      fail_msg("surface edge %d->%d appears %d times, its reverse %d times", d.first.first,
               d.first.second, d.second, rev == directed.end() ? 0 : rev->second);
  }
}

inline double total_mass(const sb_world* w) {
  sb_stats s;
  SB_CHECK(sb_world_get_stats(w, &s));
  return s.total_mass;
}

}  // namespace sbt
