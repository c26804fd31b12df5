// Peer benchmark (not a test; built with -DSOFTBREAK_BENCH_PEERS=ON, needs Debian's
// libbullet-dev): the same meshes stepped by softbreak and by Bullet's btSoftBody, in one run, so
// that machine noise hits both alike. Per box (10x10x5, 20x20x10, 40x40x20 cells of 1 cm: the
// paper's block and bench_step's larger boxes), bottom anchored, the 1 cm sphere pressed 1.5 cm
// into the top centre over 100 steps and held, as in bench_step:
//   - softbreak's step (sphere in contact, fracture on, the paper's explicit Euler at 1 ms),
//   - the plain spring loop of bench_step (eq. 5 over the same springs: the noise baseline),
//   - Bullet 3.24's btSoftBody (links from the same springs, tets for the volume, pinned bottom
//     nodes, a kinematic btSphereShape driven along the same path) at 1 and 10 position
//     iterations, at the same 1 ms step.
// Cost is thread CPU time per step (medians over repeated blocks of steps). Stability: a run is
// unstable when a node becomes non-finite or leaves a box of 3x the block's size around it, or
// when the mean node speed after the hold exceeds 1 m/s (the body "boils"); both programs are
// judged by the same rule on their own node positions and velocities.
//   bench_peers [out.csv] [repeats]
#include <btBulletDynamicsCommon.h>

#include <BulletSoftBody/btDefaultSoftBodySolver.h>
#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <BulletSoftBody/btSoftRigidDynamicsWorld.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench_common.hpp"

namespace {

constexpr double kDt = 0.001;
constexpr int kPress = 100, kSettle = 20;  // steps to press 1.5 cm, then steps held before timing

struct Box {
  const char* name;
  int n[3];
};
const Box kBoxes[] = {
    {"10x10x5", {10, 10, 5}}, {"20x20x10", {20, 20, 10}}, {"40x40x20", {40, 40, 20}}};

constexpr double kCell = 0.01;  // the default box's cell
double centre(const Box& b, int axis) {
  return 0.5 * kCell * b.n[axis];
}
double top(const Box& b) {
  return kCell * b.n[2];
}
double size(const Box& b) {
  return kCell * std::max(b.n[0], std::max(b.n[1], b.n[2]));
}

// The sphere's centre at step k of the press (the path bench_step uses).
double tool_z(int k, double top) {
  return top + 0.02 - 0.015 * std::min(1.0, k / double(kPress));
}

struct Result {
  double us = NAN;  // median µs per step
  bool stable = true;
  double mean_speed = 0;  // m/s over the nodes after the timed steps
};

// The same stability rule for both: every coordinate finite and inside [-L, 2L] of the block
// (L its largest side), and the mean node speed small.
bool judge(const std::vector<double>& x, const std::vector<double>& v, double L, double* speed) {
  double s = 0;
  for (size_t i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i]) || x[i] < -L || x[i] > 2 * L) return false;
  for (size_t i = 0; i + 2 < v.size(); i += 3)
    s += std::sqrt(v[i] * v[i] + v[i + 1] * v[i + 1] + v[i + 2] * v[i + 2]);
  *speed = v.empty() ? 0 : s / double(v.size() / 3);
  return std::isfinite(*speed) && *speed < 1.0;
}

sb_world* make_softbreak(const Box& b, int32_t* tool, int32_t threads = 1) {
  sb_world_def def = sb_default_world_def();
  def.fracture = 1;
  def.threads = threads;
  def.dt = kDt;
  sb_world* w = nullptr;
  sbb::check(sb_world_create(&def, &w), "create");
  sb_box_def box = sb_default_box_def();
  for (int a = 0; a < 3; ++a) box.cells[a] = b.n[a];
  sbb::check(sb_world_add_box(w, &box), "box");
  const double lo[3] = {-1, -1, -1e-4}, hi[3] = {1, 1, 1e-4};
  sbb::check(sb_world_anchor_region(w, lo, hi, nullptr), "anchor");
  sb_tool_def t = sb_default_tool_def();
  t.pose.position[0] = centre(b, 0), t.pose.position[1] = centre(b, 1);
  t.pose.position[2] = top(b) + 0.03;
  sbb::check(sb_tool_create(w, &t, tool), "tool");
  return w;
}

// One thread: the thread's CPU time (as Bullet's); more: wall time (the workers' time is not the
// caller's).
Result time_softbreak(const Box& b, int repeats, int block, double* plain_us, int64_t* splits,
                      int32_t threads = 1) {
  int32_t tool = -1;
  sb_world* w = make_softbreak(b, &tool, threads);
  sb_pose p = sb_default_tool_def().pose;
  p.position[0] = centre(b, 0), p.position[1] = centre(b, 1);
  for (int k = 1; k <= kPress + kSettle; ++k) {
    p.position[2] = tool_z(k, top(b));
    sbb::check(sb_tool_set_pose(w, tool, &p), "pose");
    sbb::check(sb_world_step(w, 1), "step");
  }
  Result r;
  std::vector<double> t;
  for (int rep = 0; rep < repeats; ++rep) {
    const auto wall = std::chrono::steady_clock::now();
    const double a = sbb::thread_cpu_seconds();
    sbb::check(sb_world_step(w, block), "step");
    const double cpu = sbb::thread_cpu_seconds() - a,
                 elapsed =
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count();
    t.push_back(1e6 * (threads == 1 ? cpu : elapsed) / block);
  }
  r.us = sbb::median(t);
  sb_counts c;
  sbb::check(sb_world_get_counts(w, &c), "counts");
  std::vector<double> x(size_t(3 * c.nodes)), v(size_t(3 * c.nodes));
  sbb::check(sb_world_get_positions(w, x.data(), c.nodes), "x");
  sbb::check(sb_world_get_velocities(w, v.data(), c.nodes), "v");
  r.stable = judge(x, v, size(b), &r.mean_speed);
  sb_stats st;
  sbb::check(sb_world_get_stats(w, &st), "stats");
  *splits = st.splits_total;
  // The plain loop on the mesh as it is now (splits included).
  const double ns = sbb::baseline_ns_per_spring(w);
  *plain_us = 1e-3 * ns * c.springs;
  sb_world_destroy(w);
  return r;
}

// Bullet's soft body from softbreak's mesh at rest: nodes with the same lumped masses, one link
// per spring, the tets, bottom nodes pinned (mass 0). Bullet's links are position-based
// constraints (kLST in [0, 1]); 1 is the stiffest, the fairest match for the paper's stiff block.
struct BulletScene {
  btSoftBodyRigidBodyCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDefaultSoftBodySolver soft_solver;
  std::unique_ptr<btSoftRigidDynamicsWorld> world;
  btSoftBodyWorldInfo info;
  btSoftBody* body = nullptr;
  btSphereShape sphere{0.01};
  std::unique_ptr<btRigidBody> tool;
  double cx = 0, cy = 0;

  BulletScene(const Box& b, int iterations) {
    world = std::make_unique<btSoftRigidDynamicsWorld>(&dispatcher, &broadphase, &solver, &config,
                                                       &soft_solver);
    world->setGravity(btVector3(0, 0, -9.81));
    info.m_broadphase = &broadphase;
    info.m_dispatcher = &dispatcher;
    info.m_gravity = btVector3(0, 0, -9.81);
    info.m_sparsesdf.Initialize();

    int32_t unused = -1;
    sb_world* w = make_softbreak(b, &unused);
    sb_counts c;
    sbb::check(sb_world_get_counts(w, &c), "counts");
    std::vector<double> x(size_t(3 * c.nodes)), m(size_t(c.nodes)), rest(size_t(c.springs));
    std::vector<uint8_t> anchored(size_t(c.nodes));
    std::vector<int32_t> ends(size_t(2 * c.springs)), tets(size_t(4 * c.tets));
    sbb::check(sb_world_get_positions(w, x.data(), c.nodes), "x");
    sbb::check(sb_world_get_masses(w, m.data(), c.nodes), "m");
    sbb::check(sb_world_get_anchors(w, anchored.data(), c.nodes), "anchors");
    sbb::check(sb_world_get_springs(w, ends.data(), rest.data(), c.springs), "springs");
    sbb::check(sb_world_get_tets(w, tets.data(), c.tets), "tets");
    sb_world_destroy(w);

    body = new btSoftBody(&info);
    // The world-info constructor makes no material, and appendNode takes the first one.
    btSoftBody::Material* mat = body->appendMaterial();
    mat->m_kLST = 1;
    for (int32_t i = 0; i < c.nodes; ++i)
      body->appendNode(btVector3(btScalar(x[size_t(3 * i)]), btScalar(x[size_t(3 * i + 1)]),
                                 btScalar(x[size_t(3 * i + 2)])),
                       anchored[size_t(i)] ? 0 : btScalar(m[size_t(i)]));
    for (int32_t s = 0; s < c.springs; ++s)
      body->appendLink(ends[size_t(2 * s)], ends[size_t(2 * s + 1)], mat);
    for (int32_t t = 0; t < c.tets; ++t)
      body->appendTetra(tets[size_t(4 * t)], tets[size_t(4 * t + 1)], tets[size_t(4 * t + 2)],
                        tets[size_t(4 * t + 3)], mat);
    body->m_cfg.piterations = iterations;
    body->m_cfg.kDP = 0.01f;  // a little damping, as the paper's alpha
    body->m_cfg.collisions = btSoftBody::fCollision::SDF_RS;
    body->getCollisionShape()->setMargin(0.001f);
    world->addSoftBody(body);

    btTransform start;
    start.setIdentity();
    start.setOrigin(
        btVector3(btScalar(centre(b, 0)), btScalar(centre(b, 1)), btScalar(top(b) + 0.03)));
    cx = centre(b, 0), cy = centre(b, 1);
    btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, &sphere);
    ci.m_startWorldTransform = start;
    tool = std::make_unique<btRigidBody>(ci);
    tool->setCollisionFlags(tool->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    tool->setActivationState(DISABLE_DEACTIVATION);
    world->addRigidBody(tool.get());
  }
  ~BulletScene() {
    world->removeRigidBody(tool.get());
    world->removeSoftBody(body);
    delete body;
  }
  void step(double z) {
    btTransform tr;
    tr.setIdentity();
    tr.setOrigin(btVector3(btScalar(cx), btScalar(cy), btScalar(z)));
    tool->setWorldTransform(tr);
    world->stepSimulation(btScalar(kDt), 0);  // no substeps: exactly one step of kDt
  }
  void state(std::vector<double>& x, std::vector<double>& v) const {
    x.clear(), v.clear();
    for (int i = 0; i < body->m_nodes.size(); ++i)
      for (int a = 0; a < 3; ++a) {
        x.push_back(double(body->m_nodes[i].m_x[a]));
        v.push_back(double(body->m_nodes[i].m_v[a]));
      }
  }
};

Result time_bullet(const Box& b, int iterations, int repeats, int block) {
  BulletScene s(b, iterations);
  int k = 1;
  for (; k <= kPress + kSettle; ++k) s.step(tool_z(k, top(b)));
  Result r;
  std::vector<double> t;
  for (int rep = 0; rep < repeats; ++rep) {
    const double a = sbb::thread_cpu_seconds();
    for (int i = 0; i < block; ++i) s.step(tool_z(k, top(b)));
    t.push_back(1e6 * (sbb::thread_cpu_seconds() - a) / block);
  }
  r.us = sbb::median(t);
  std::vector<double> x, v;
  s.state(x, v);
  r.stable = judge(x, v, size(b), &r.mean_speed);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "bench_peers.csv";
  const int repeats = argc > 2 ? std::max(3, std::atoi(argv[2])) : 7;
  FILE* csv = sbb::open_csv(out);
  std::fprintf(
      csv,
      "mesh,nodes,springs,tets,softbreak_us,softbreak_stable,softbreak_splits,plain_loop_us,"
      "bullet1_us,bullet1_stable,bullet10_us,bullet10_stable,softbreak2_us,softbreak2_stable\n");
  std::printf("%-10s %7s %7s %7s | %11s %8s %9s | %11s %7s | %11s %7s | %7s\n", "mesh", "nodes",
              "springs", "tets", "softbreak", "splits", "plain", "bullet 1it", "stable",
              "bullet 10it", "stable", "x ahead");
  for (const Box& b : kBoxes) {
    int32_t unused = -1;
    sb_world* w = make_softbreak(b, &unused);
    sb_counts c;
    sbb::check(sb_world_get_counts(w, &c), "counts");
    sb_world_destroy(w);
    // About 20 ms of work per timed block whatever the mesh size.
    const int block = std::max(5, int(2e6 / double(c.springs)));
    double plain = NAN;
    int64_t splits = 0;
    const Result sb = time_softbreak(b, repeats, block, &plain, &splits);
    double plain2 = NAN;
    int64_t splits2 = 0;
    const Result sb2 = time_softbreak(b, repeats, block, &plain2, &splits2, 2);
    const Result b1 = time_bullet(b, 1, repeats, std::max(3, block / 4));
    const Result b10 = time_bullet(b, 10, repeats, std::max(3, block / 20));
    std::printf(
        "%-10s %7d %7d %7d | %9.1f us %8lld %6.1f us | %8.1f us %7s | %8.1f us %7s | %6.1fx | 2 "
        "threads %9.1f us\n",
        b.name, c.nodes, c.springs, c.tets, sb.us, (long long)splits, plain, b1.us,
        b1.stable ? "yes" : "NO", b10.us, b10.stable ? "yes" : "NO", b1.us / sb.us, sb2.us);
    std::fprintf(csv, "%s,%d,%d,%d,%.3f,%d,%lld,%.3f,%.3f,%d,%.3f,%d,%.3f,%d\n", b.name, c.nodes,
                 c.springs, c.tets, sb.us, sb.stable ? 1 : 0, (long long)splits, plain, b1.us,
                 b1.stable ? 1 : 0, b10.us, b10.stable ? 1 : 0, sb2.us, sb2.stable ? 1 : 0);
    std::fflush(stdout);
  }
  std::fclose(csv);
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
