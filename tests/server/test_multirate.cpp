// Multirate rendering on virtual time (no threads): the contact's stiffness from the C API, the
// blend of body-step models at the tick, and the server core's multirate schedule against
// full-rate stepping on the paper scene's press (the numbers bench_multirate charts).
#include <Eigen/Dense>
#include <cmath>
#include <string>
#include <vector>

#include "counting_alloc.hpp"
#include "realtime/config.hpp"
#include "realtime/core.hpp"
#include "scene.hpp"
#include "support.hpp"

using namespace sbs::rt;

namespace {

constexpr int64_t kMs = 1000000;

sbs::Scene paper_scene() {
  sbs::Scene scene;
  std::string error;
  if (!sbs::load_scene(std::string(SB_SOURCE_DIR) + "/server/scenes/paper-sphere.json", scene,
                       error))
    fail_msg("%s", error.c_str());
  return scene;
}

// bench_multirate's press: from 2 mm above the block to 7 mm into it in 0.6 s, eased (no step
// in velocity), then held; lift > 0 then raises it at 3 cm/s from tick 1000.
double press_z(int64_t t, bool lift) {
  const double s = std::min(1.0, double(t) / 600.0);
  const double z = 0.072 - 0.009 * 0.5 * (1 - std::cos(M_PI * s));
  return lift && t > 1000 ? z + 0.00003 * double(t - 1000) : z;
}

struct Trace {
  std::vector<double> fz;
  std::vector<char> landing;
  std::vector<int32_t> contacts;
  std::vector<int32_t> model_contacts;  // of the newest landed model
};

Trace run(int divisor, bool hold, int64_t ticks, bool lift) {
  Config cfg;
  cfg.watchdog = 10;
  cfg.max_force_rate = 0;  // the rendering alone, without the limiter smoothing it
  cfg.multirate = divisor > 0;
  cfg.body_divisor = divisor > 0 ? divisor : 4;
  cfg.multirate_hold = hold;
  Core core;
  std::string error;
  if (!core.init(paper_scene(), cfg, 0, error)) fail_msg("%s", error.c_str());
  Trace r;
  r.fz.reserve(size_t(ticks));
  r.landing.reserve(size_t(ticks));
  r.contacts.reserve(size_t(ticks));
  r.model_contacts.reserve(size_t(ticks));
  Pose p;
  p.position[0] = 0.05, p.position[1] = 0.05;
  const long allocs = sbt::allocations();
  for (int64_t t = 0; t < ticks; ++t) {
    p.position[2] = press_z(t, lift);
    p.seq = t;
    assert_int_equal(core.offer_pose(p, t * kMs), -1);
    const int64_t before = divisor > 0 ? core.blend(0).landings() : 0;
    core.tick(t * kMs);
    r.fz.push_back(core.out(0).force[2]);
    r.landing.push_back(divisor > 0 && core.blend(0).landings() != before);
    r.contacts.push_back(core.out(0).contacts);
    r.model_contacts.push_back(divisor > 0 ? core.blend(0).newest().contacts : 0);
  }
  assert_int_equal(sbt::allocations(), allocs);  // no tick allocates, body steps included
  assert_int_equal(core.counters().splits_total, 0);
  return r;
}

double rms_error(const Trace& a, const Trace& b) {
  double s = 0;
  for (size_t i = 0; i < a.fz.size(); ++i) s += (a.fz[i] - b.fz[i]) * (a.fz[i] - b.fz[i]);
  return std::sqrt(s / double(a.fz.size()));
}
double max_error(const Trace& a, const Trace& b) {
  double m = 0;
  for (size_t i = 0; i < a.fz.size(); ++i) m = std::max(m, std::fabs(a.fz[i] - b.fz[i]));
  return m;
}
double peak(const Trace& a) {
  double m = 0;
  for (double f : a.fz) m = std::max(m, std::fabs(f));
  return m;
}

}  // namespace

// The stiffness query: zero without contact; in contact symmetric, positive semidefinite, and
// its zz term close to how the force actually grows through the press; never allocating;
// errors name the call.
static void test_contact_stiffness_query(void**) {
  Config cfg;
  cfg.watchdog = 10;
  Core core;
  std::string error;
  if (!core.init(paper_scene(), cfg, 0, error)) fail_msg("%s", error.c_str());
  double K[9];
  SB_CHECK(sb_tool_get_contact_stiffness(core.world(), 0, K));
  for (double k : K) assert_true(k == 0);  // above the block
  Pose p;
  p.position[0] = 0.05, p.position[1] = 0.05;
  double f_prev = 0, z_prev = 0;
  std::vector<double> ratios;
  for (int64_t t = 0; t < 600; ++t) {
    p.position[2] = press_z(t, false);
    assert_int_equal(core.offer_pose(p, t * kMs), -1);
    core.tick(t * kMs);
    const long allocs = sbt::allocations();
    SB_CHECK(sb_tool_get_contact_stiffness(core.world(), 0, K));
    assert_int_equal(sbt::allocations(), allocs);
    const double fz = core.out(0).force[2];
    // Over 50-tick windows while the press is fast (later the body's relaxation, which the
    // model leaves out, is most of the change): the observed dF/dz against K_zz.
    if (t % 50 == 0) {
      if (t >= 400 && t <= 450 && f_prev > 0)
        ratios.push_back(-(fz - f_prev) / (p.position[2] - z_prev) / K[8]);
      f_prev = fz, z_prev = p.position[2];
    }
  }
  assert_true(core.out(0).contacts > 0);
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) M(r, c) = K[3 * r + c];
  assert_true((M - M.transpose()).norm() == 0);
  const Eigen::Vector3d eig = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(M).eigenvalues();
  assert_true(eig.minCoeff() >= -1e-9 * eig.maxCoeff());
  assert_true(K[8] > 100 && K[8] > 2 * K[0]);  // pressing down: stiffest along z
  assert_true(!ratios.empty());
  for (double r : ratios) {
    std::printf("observed dF/dz / K_zz = %.2f\n", r);
    // The model holds the free nodes still; the body relaxes a little meanwhile: softer.
    assert_true(r > 0.5 && r < 1.1);
  }
  assert_int_equal(sb_tool_get_contact_stiffness(core.world(), 3, K), SB_ERR_RANGE);
  assert_non_null(std::strstr(sb_last_error(), "sb_tool_get_contact_stiffness"));
  assert_int_equal(sb_tool_get_contact_stiffness(core.world(), 0, nullptr), SB_ERR_NULL);
  assert_int_equal(sb_tool_get_contact_stiffness(nullptr, 0, K), SB_ERR_NULL);
}

// The tool's orientation is used: a cylinder lying along x (turned 90 degrees about y) pressed
// sideways into the block has contact normals in the y-z plane only, so K has no x row or
// column, while its round side gives y some stiffness (its flat end, were the turn ignored,
// would give neither). A destroyed tool is refused.
static void test_contact_stiffness_turned_tool(void**) {
  sb_world_def def = sb_default_world_def();
  def.fracture = 0;
  sb_world* w = sbt::paper_world(def);
  sb_tool_def t = sb_default_tool_def();
  t.shape = SB_TOOL_CYLINDER;
  t.radius = 0.01;
  t.half_length = 0.08;  // longer than the block: its flat ends stay outside
  const double h = std::sqrt(0.5);
  t.pose.orientation[0] = h, t.pose.orientation[2] = h;  // local z onto world x
  // The axis between two rows of nodes, so that both rows touch its round side off its bottom.
  t.pose.position[0] = 0.05, t.pose.position[1] = 0.045, t.pose.position[2] = 0.062;
  int32_t id = -1;
  SB_CHECK(sb_tool_create(w, &t, &id));
  for (int k = 0; k < 120; ++k) {
    sb_pose p = t.pose;
    p.position[2] = 0.062 - 0.00005 * k;  // 4 mm into the top at 5 cm/s
    SB_CHECK(sb_tool_set_pose(w, id, &p));
    SB_CHECK(sb_world_step(w, 1));
  }
  int32_t contacts = 0;
  SB_CHECK(sb_tool_get_wrench(w, id, nullptr, nullptr, &contacts));
  assert_true(contacts > 5);
  double K[9];
  SB_CHECK(sb_tool_get_contact_stiffness(w, id, K));
  std::printf("turned cylinder: Kxx %.3g Kyy %.3g Kzz %.3g N/m, %d contacts\n", K[0], K[4], K[8],
              contacts);
  assert_true(K[8] > 100);
  for (int i : {0, 1, 2, 3, 6}) assert_true(std::fabs(K[i]) <= 1e-9 * K[8]);
  assert_true(K[4] > 0.01 * K[8]);
  SB_CHECK(sb_tool_destroy(w, id));
  assert_int_equal(sb_tool_get_contact_stiffness(w, id, K), SB_ERR_RANGE);
  assert_non_null(std::strstr(sb_last_error(), "destroyed"));
  sb_world_destroy(w);
}

// The blend alone: a landing moves the output by 1/N of the models' difference, the new model
// is reached after N ticks, a contact-less model lands at once, and the model never pulls.
static void test_model_blend(void**) {
  ModelBlend b;
  b.configure(4, false);
  ContactModel a;
  a.f0[2] = 1.0, a.x0[2] = 0.06, a.K[8] = 100, a.contacts = 3;
  const double x[3] = {0, 0, 0.06};
  double f[3], tq[3];
  b.land(a, x);  // from nothing: 1/4, 2/4, 3/4, then all of a
  for (int k = 1; k <= 6; ++k) {
    b.render(x, f, tq);
    assert_true(std::fabs(f[2] - std::min(1.0, k / 4.0)) < 1e-12);
  }
  const double below[3] = {0, 0, 0.059};  // 1 mm further in: 1 + 100 * 0.001
  b.render(below, f, tq);
  assert_true(std::fabs(f[2] - 1.1) < 1e-12);
  ContactModel c = a;
  c.f0[2] = 2.0;
  b.land(c, below);
  b.render(below, f, tq);
  assert_true(std::fabs(f[2] - (1.1 + 0.25 * (2.1 - 1.1))) < 1e-12);
  const double lifted[3] = {0, 0, 0.08};  // 20 mm out: the linear model would pull; it does not
  for (int k = 0; k < 4; ++k) b.render(lifted, f, tq);
  assert_true(f[0] == 0 && f[1] == 0 && f[2] == 0);
  ContactModel none;
  b.land(c, below, 8);  // a body step that covered 8 ticks: the blend takes 8
  double first[3];
  b.render(below, first, tq);
  b.render(below, f, tq);
  assert_true(std::fabs((f[2] - first[2]) - (2.1 - first[2]) / 7.0) < 1e-12);
  b.land(c, below);
  b.render(below, f, tq);
  assert_true(f[2] > 1.0);
  b.land(none, below);  // contact lost: zero at the landing tick
  b.render(below, f, tq);
  assert_true(f[0] == 0 && f[1] == 0 && f[2] == 0);
}

// The schedule against full rate on the press: with the body stepping every tick (N = 1, one
// tick late) and every 4 ticks, the local model's force stays within bounds of full rate's, and
// closer than holding the last body force; landings make no jump.
static void test_multirate_against_full_rate(void**) {
  const int64_t ticks = 1000;
  const Trace full = run(0, false, ticks, false);
  const double top = peak(full);
  assert_true(top > 0.8);
  double full_change = 0;
  for (size_t i = 1; i < full.fz.size(); ++i)
    full_change = std::max(full_change, std::fabs(full.fz[i] - full.fz[i - 1]));
  struct Bound {
    int n;
    double rms, max;
  };
  // Measured (bench_multirate): rms 0.10 % and 0.74 % of the peak, largest 0.76 % and 5.3 %
  // (a node joining the contact, seen N ticks late). The bounds leave a factor of about 1.5
  // to 4 for changes in the body's numbers.
  for (const Bound& b : {Bound{1, 0.005, 0.02}, Bound{4, 0.015, 0.08}}) {
    const Trace lin = run(b.n, false, ticks, false);
    const Trace hold = run(b.n, true, ticks, false);
    const double rl = rms_error(lin, full) / top, rh = rms_error(hold, full) / top;
    const double ml = max_error(lin, full) / top;
    std::printf("N = %d: rms %.3f %% (hold %.3f %%), largest %.2f %% of %.3f N\n", b.n, 100 * rl,
                100 * rh, 100 * ml, top);
    assert_true(rl < b.rms);
    assert_true(ml < b.max);
    assert_true(rl < 0.9 * rh);  // the stiffness earns its keep
    double landing_jump = 0;
    int64_t landings = 0;
    for (size_t i = 1; i < lin.fz.size(); ++i) {
      if (!lin.landing[i]) continue;
      ++landings;
      landing_jump = std::max(landing_jump, std::fabs(lin.fz[i] - lin.fz[i - 1]));
    }
    assert_int_equal(landings, (ticks - 1) / b.n);  // one every N ticks from tick N
    // No larger than the largest change full rate itself makes in a tick, plus half of it.
    std::printf("  largest change at a landing %.4f N (full rate, any tick: %.4f N)\n",
                landing_jump, full_change);
    assert_true(landing_jump <= 1.5 * full_change);
  }
}

// Lifting out of the block: the force falls to exactly zero at the landing of the first body
// step without contact, and stays zero.
static void test_multirate_contact_lost(void**) {
  const Trace lin = run(4, false, 1600, true);
  int64_t lost = -1;
  for (size_t i = 1000; i < lin.fz.size(); ++i)
    if (lin.model_contacts[i] == 0 && lin.landing[i]) {
      lost = int64_t(i);
      break;
    }
  assert_true(lost > 1000);
  assert_true(lin.fz[size_t(lost) - 1] >= 0);
  for (size_t i = size_t(lost); i < lin.fz.size(); ++i) assert_true(lin.fz[i] == 0);
  const Trace full = run(0, false, 1600, true);
  int64_t full_lost = -1;
  for (size_t i = 1000; i < full.fz.size() && full_lost < 0; ++i)
    if (full.contacts[i] == 0) full_lost = int64_t(i);
  std::printf("contact lost at tick %lld at full rate, %lld multirate (N = 4)\n",
              (long long)full_lost, (long long)lost);
  assert_true(lost >= full_lost && lost <= full_lost + 8);  // seen within two body periods
}

// The virtual coupling and the passivity observer at the tick rate on the model's force: the
// omega preset's spring renders the press, the clamp holds, the port stays passive, and the
// result is close to the coupled full-rate run's.
static void test_multirate_coupled(void**) {
  double peak_full = 0, peak_multi = 0, worst = 0;
  for (int divisor : {0, 4}) {
    Config cfg;
    cfg.watchdog = 10;
    assert_true(apply_device_preset("omega", cfg));
    cfg.multirate = divisor > 0;
    cfg.body_divisor = 4;
    Core core;
    std::string error;
    if (!core.init(paper_scene(), cfg, 0, error)) fail_msg("%s", error.c_str());
    assert_true(core.coupled());
    Pose p;
    p.position[0] = 0.05, p.position[1] = 0.05;
    for (int64_t t = 0; t < 1000; ++t) {
      p.position[2] = press_z(t, false);
      assert_int_equal(core.offer_pose(p, t * kMs), -1);
      core.tick(t * kMs);
      const double* f = core.out(0).force;
      const double m = std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
      assert_true(m <= cfg.max_force + 1e-12);
      worst = std::min(worst, core.passivity_energy(0));
      (divisor ? peak_multi : peak_full) = std::max(divisor ? peak_multi : peak_full, f[2]);
    }
  }
  std::printf("coupled: peak %.3f N full rate, %.3f N multirate (N = 4); lowest energy %.3g J\n",
              peak_full, peak_multi, worst);
  assert_true(peak_full > 0.5);
  assert_true(std::fabs(peak_multi - peak_full) < 0.05 * peak_full);
  assert_true(worst >= 0);
}

static void test_multirate_config(void**) {
  Config c;
  std::string error;
  assert_true(config_from_scene_text(
      "{\"server\": {\"multirate\": true, \"body_divisor\": 8, \"max_model_stiffness\": 500}}", c,
      error));
  assert_true(c.multirate && c.body_divisor == 8 && c.max_model_stiffness == 500);
  const char* bad[][2] = {
      {"{\"server\": {\"body_divisor\": 2.5}}", "server.body_divisor"},
      {"{\"server\": {\"body_divisor\": 0}}", "server.body_divisor"},
      {"{\"server\": {\"body_divisor\": 65}}", "server.body_divisor"},
      {"{\"server\": {\"multirate\": 1}}", "server.multirate"},
  };
  for (const auto& b : bad) {
    Config d;
    error.clear();
    assert_false(config_from_scene_text(b[0], d, error));
    if (error.find(b[1]) == std::string::npos)
      fail_msg("'%s' does not name %s", error.c_str(), b[1]);
  }
  Config d;
  d.multirate = true;
  d.device_clock = true;
  assert_false(validate_config(d, error));
  assert_non_null(std::strstr(error.c_str(), "multirate"));
  // The world steps by the body period.
  Config m;
  m.multirate = true;
  m.body_divisor = 4;
  Core core;
  if (!core.init(paper_scene(), m, 0, error)) fail_msg("%s", error.c_str());
  sb_world_def def;
  SB_CHECK(sb_world_get_def(core.world(), &def));
  assert_true(def.dt == 0.004);
  // A body step told to cover 8 ticks (catching up) steps by 8 periods and says so; the next
  // of 4 goes back to 4.
  Core::BodyInput in;
  Core::BodyResult r;
  core.body_input(in);
  in.ticks = 8;
  core.body_step(in, r);
  assert_int_equal(r.ticks, 8);
  SB_CHECK(sb_world_get_def(core.world(), &def));
  assert_true(def.dt == 0.008);
  in.ticks = 0;
  core.body_step(in, r);
  assert_int_equal(r.ticks, 4);
  SB_CHECK(sb_world_get_def(core.world(), &def));
  assert_true(def.dt == 0.004);
  Config e;
  e.body_divisor = 8;
  e.max_body_divisor = 4;
  assert_false(validate_config(e, error));
  assert_non_null(std::strstr(error.c_str(), "server.max_body_divisor"));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_contact_stiffness_query),
      cmocka_unit_test(test_contact_stiffness_turned_tool),
      cmocka_unit_test(test_model_blend),
      cmocka_unit_test(test_multirate_against_full_rate),
      cmocka_unit_test(test_multirate_contact_lost),
      cmocka_unit_test(test_multirate_coupled),
      cmocka_unit_test(test_multirate_config),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
