// Fragment contact (sb_world_def.fragment_contact): a piece dropped on the block rests on it, no
// node of one fragment is ever inside a tet of another, momentum is kept through a collision,
// the paper's press with its broken pieces stays deterministic, bad values are refused.
//
// The penetration check is the test's own (barycentric coordinates from 4x4 determinants over
// the public queries), not the library's narrow phase.
#include "contact/fragment_contact.hpp"
#include "support.hpp"

namespace {

struct Frame {
  std::vector<double> x;
  std::vector<int32_t> tets, tet_fragment, node_fragment;
  int32_t fragments = 0;
};

Frame frame_of(const sb_world* w) {
  Frame f;
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  f.x.resize(size_t(3 * c.nodes));
  f.tets.resize(size_t(4 * c.tets));
  f.tet_fragment.resize(size_t(c.tets));
  f.node_fragment.assign(size_t(c.nodes), -1);
  SB_CHECK(sb_world_get_positions(w, f.x.data(), c.nodes));
  SB_CHECK(sb_world_get_tets(w, f.tets.data(), c.tets));
  SB_CHECK(sb_world_get_tet_fragments(w, f.tet_fragment.data(), c.tets));
  SB_CHECK(sb_world_fragment_count(w, &f.fragments));
  for (int32_t t = 0; t < c.tets; ++t)
    for (int k = 0; k < 4; ++k)
      f.node_fragment[size_t(f.tets[size_t(4 * t + k)])] = f.tet_fragment[size_t(t)];
  return f;
}

double det3(const double* a, const double* b, const double* c) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
         a[2] * (b[0] * c[1] - b[1] * c[0]);
}

// Nodes of one fragment strictly inside a tet of another: every barycentric coordinate above
// `margin` (a fraction of the tet's volume). Returns how many (node, tet) pairs.
int32_t penetrations(const Frame& f, double margin = 1e-6) {
  int32_t bad = 0;
  const int32_t tets = int32_t(f.tet_fragment.size()), nodes = int32_t(f.node_fragment.size());
  for (int32_t t = 0; t < tets; ++t) {
    const double* q[4];
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (int k = 0; k < 4; ++k) {
      q[k] = &f.x[size_t(3 * f.tets[size_t(4 * t + k)])];
      for (int a = 0; a < 3; ++a)
        lo[a] = std::min(lo[a], q[k][a]), hi[a] = std::max(hi[a], q[k][a]);
    }
    double e[3][3];
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) e[k][a] = q[k + 1][a] - q[0][a];
    const double vol = det3(e[0], e[1], e[2]);
    if (!(vol > 0)) continue;  // an inverted tet contains nothing
    for (int32_t n = 0; n < nodes; ++n) {
      if (f.node_fragment[size_t(n)] < 0 || f.node_fragment[size_t(n)] == f.tet_fragment[size_t(t)])
        continue;
      const double* p = &f.x[size_t(3 * n)];
      if (p[0] <= lo[0] || p[0] >= hi[0] || p[1] <= lo[1] || p[1] >= hi[1] || p[2] <= lo[2] ||
          p[2] >= hi[2])
        continue;
      double d[3];
      for (int a = 0; a < 3; ++a) d[a] = p[a] - q[0][a];
      // Cramer: p - q0 = b1 e0 + b2 e1 + b3 e2.
      const double b1 = det3(d, e[1], e[2]) / vol, b2 = det3(e[0], d, e[2]) / vol,
                   b3 = det3(e[0], e[1], d) / vol, b0 = 1 - b1 - b2 - b3;
      if (b0 > margin && b1 > margin && b2 > margin && b3 > margin) {
        ++bad;
      }
    }
  }
  return bad;
}

// The paper's block from a material (5 kPa, 1000 kg/m^3) anchored at the bottom, under gravity,
// and a 2 x 2 x 2 cm piece of the same material 1 cm above its top's middle.
sb_world* drop_world(bool fragment_contact) {
  sb_world_def def = sb_default_world_def();
  def.youngs_modulus = 5000;
  def.density = 1000;
  def.integrator = SB_INTEGRATOR_SYMPLECTIC_EULER;
  def.dt = 5e-4;
  def.damping_alpha = 0.2;
  def.gravity[2] = -9.81;
  def.fracture = 0;
  def.fragment_contact = fragment_contact;
  sb_world* w = sbt::paper_world(def);
  sb_box_def piece = sb_default_box_def();
  piece.cells[0] = piece.cells[1] = piece.cells[2] = 2;
  piece.origin[0] = 0.04, piece.origin[1] = 0.04, piece.origin[2] = 0.06;
  SB_CHECK(sb_world_add_box(w, &piece));
  return w;
}

constexpr int32_t kBlockNodes = 11 * 11 * 6;  // the piece's nodes follow the block's

struct PieceState {
  double min_z = 1e300, max_speed = 0;
};
PieceState piece_state(const sb_world* w) {
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> x(size_t(3 * c.nodes)), v(size_t(3 * c.nodes));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
  SB_CHECK(sb_world_get_velocities(w, v.data(), c.nodes));
  PieceState s;
  for (int32_t n = kBlockNodes; n < c.nodes; ++n) {
    s.min_z = std::min(s.min_z, x[size_t(3 * n + 2)]);
    const double* u = &v[size_t(3 * n)];
    s.max_speed = std::max(s.max_speed, std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]));
  }
  return s;
}

// The block's top under the piece, averaged over the top nodes the piece's 2 x 2 cm covers.
double top_under_piece(const sb_world* w) {
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> x(size_t(3 * c.nodes));
  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
  double sum = 0;
  int n = 0;
  for (int i = 4; i <= 6; ++i)
    for (int j = 4; j <= 6; ++j) sum += x[size_t(3 * ((5 * 11 + j) * 11 + i) + 2)], ++n;
  return sum / n;
}

void piece_rests_on_the_block(void**) {
  sb_world* w = drop_world(true);
  int32_t fragments = 0;
  SB_CHECK(sb_world_fragment_count(w, &fragments));
  assert_int_equal(fragments, 2);
  int64_t pushes = 0;
  double z_before = 0;
  for (int step = 0; step < 2000; ++step) {
    SB_CHECK(sb_world_step(w, 1));
    if (step == 1599) z_before = piece_state(w).min_z;
    pushes += w->fragments.last_pushes;
    const int32_t bad = penetrations(frame_of(w));
    if (bad) fail_msg("step %d: %d nodes inside a tet of another fragment", step, bad);
  }
  const PieceState s = piece_state(w);
  const double top = top_under_piece(w);
  std::printf(
      "  piece at rest: lowest node %.5f m (%.5f m 0.2 s before), block top under it %.5f m, "
      "fastest node %.2e m/s, %lld projections\n",
      s.min_z, z_before, top, s.max_speed, (long long)pushes);
  assert_true(pushes > 0);
  // On the block (its top sags a little under the piece), not in it, and at rest: no node
  // faster than 1 cm/s (the block still rings a little: alpha is low so that the piece falls),
  // and the piece no lower than 0.2 s before, to a hundredth of a millimetre.
  assert_true(s.min_z > top - 0.001 && s.min_z < top + 0.002);
  assert_true(s.max_speed < 0.01);
  assert_true(std::fabs(s.min_z - z_before) < 1e-5);
  sb_world_destroy(w);
}

// Without fragment contact (the default) the piece falls through the block: the test above
// would fail if the stage did nothing.
void without_it_the_piece_falls_through(void**) {
  assert_int_equal(sb_default_world_def().fragment_contact, 0);
  sb_world* w = drop_world(false);
  SB_CHECK(sb_world_step(w, 2000));
  assert_true(piece_state(w).min_z < 0.02);
  assert_int_equal(w->fragments.last_pushes, 0);
  sb_world_destroy(w);
}

// Two free bodies, no damping, no gravity: a piece thrown at a block. The collision projects
// and stops nodes with mass weights, so the total momentum stays what it was, and the kinetic
// energy does not grow.
void collision_keeps_momentum(void**) {
  sb_world_def def = sb_default_world_def();
  def.youngs_modulus = 5000;
  def.density = 1000;
  def.integrator = SB_INTEGRATOR_SYMPLECTIC_EULER;
  def.dt = 2e-4;
  def.damping_alpha = 0;
  def.fracture = 0;
  def.fragment_contact = 1;
  sb_world* w = nullptr;
  SB_CHECK(sb_world_create(&def, &w));
  sb_box_def block = sb_default_box_def();
  block.cells[0] = block.cells[1] = 4, block.cells[2] = 2;
  SB_CHECK(sb_world_add_box(w, &block));
  sb_box_def piece = sb_default_box_def();
  piece.cells[0] = piece.cells[1] = piece.cells[2] = 1;
  piece.origin[0] = 0.015, piece.origin[1] = 0.015, piece.origin[2] = 0.025;
  SB_CHECK(sb_world_add_box(w, &piece));
  sb_counts c;
  SB_CHECK(sb_world_get_counts(w, &c));
  std::vector<double> x(size_t(3 * c.nodes)), v(size_t(3 * c.nodes), 0.0);
  SB_CHECK(sb_world_get_positions(w, x.data(), c.nodes));
  const int32_t block_nodes = 5 * 5 * 3;
  for (int32_t n = block_nodes; n < c.nodes; ++n) v[size_t(3 * n + 2)] = -0.5;  // down, 0.5 m/s
  SB_CHECK(sb_world_set_state(w, x.data(), v.data(), c.nodes));
  sb_stats s0;
  SB_CHECK(sb_world_get_stats(w, &s0));
  int64_t pushes = 0;
  for (int step = 0; step < 400; ++step) {
    SB_CHECK(sb_world_step(w, 1));
    pushes += w->fragments.last_pushes;
    assert_int_equal(penetrations(frame_of(w)), 0);
  }
  sb_stats s1;
  SB_CHECK(sb_world_get_stats(w, &s1));
  std::printf("  momentum z %.12e -> %.12e kg m/s, kinetic %.6e -> %.6e J, %lld projections\n",
              s0.momentum[2], s1.momentum[2], s0.kinetic_energy, s1.kinetic_energy,
              (long long)pushes);
  assert_true(pushes > 0);
  const double p0 = std::fabs(s0.momentum[2]);
  for (int k = 0; k < 3; ++k) assert_true(std::fabs(s1.momentum[k] - s0.momentum[k]) <= 1e-9 * p0);
  assert_true(s1.kinetic_energy <= s0.kinetic_energy * 1.001);
  // The block took the push: its centre of mass moves down.
  SB_CHECK(sb_world_get_velocities(w, v.data(), c.nodes));
  double vz = 0;
  for (int32_t n = 0; n < block_nodes; ++n) vz += v[size_t(3 * n + 2)];
  assert_true(vz < 0);
  sb_world_destroy(w);
}

// The paper's press with fragment contact: pieces break off under the sphere and are kept out
// of the body. Pieces can break off already overlapping (the two lips of a crack are one
// fragment, and nothing keeps them apart, until the crack runs through), and the sphere keeps
// crushing them into the body, so the press is not free of overlaps at every step as the drop
// is: it counts (node, tet) overlaps summed over the steps, and over the steps without a split,
// against the same press without fragment contact. Two runs give the same state bit for bit.
void paper_press_with_pieces(void**) {
  uint64_t h[3] = {0, 0, 0};
  int64_t overlaps[3] = {0, 0, 0}, pushes[3] = {0, 0, 0}, quiet_overlaps[3] = {0, 0, 0};
  for (int run = 0; run < 3; ++run) {
    sb_world_def def = sb_default_world_def();
    def.fragment_contact = run < 2;
    sb_world* w = sbt::paper_world(def);
    sbt::press_sphere_each(w, 250, [&] {
      pushes[run] += w->fragments.last_pushes;
      sb_step_events ev;
      SB_CHECK(sb_world_get_events(w, &ev));
      const int32_t o = penetrations(frame_of(w));
      overlaps[run] += o;
      if (ev.splits == 0) quiet_overlaps[run] += o;
    });
    sbt::check_topology(w);
    int32_t fragments = 0;
    SB_CHECK(sb_world_fragment_count(w, &fragments));
    std::printf(
        "  paper press, fragment contact %s: %d fragments, %lld projections, %lld "
        "overlaps over the steps\n",
        run < 2 ? "on" : "off", fragments, (long long)pushes[run], (long long)overlaps[run]);
    std::printf("    of which on steps without a split: %lld\n", (long long)quiet_overlaps[run]);
    assert_true(fragments > 1);
    h[run] = sbt::hash(w);
    sb_world_destroy(w);
  }
  assert_true(h[0] == h[1]);
  assert_true(pushes[0] > 0 && pushes[2] == 0);
  assert_true(overlaps[2] > 0);
  // Most of what is left appears on the steps that split (pieces breaking off overlapping).
  assert_true(overlaps[0] * 2 <= overlaps[2]);
  assert_true(quiet_overlaps[0] * 3 <= quiet_overlaps[2]);
}

// The paper block cut in two by sb_world_cut_plane off the mesh's lattice, at x = 0.0437 between
// the node layers at 0.04 and 0.05: free, no gravity, fragment contact on. Each half's copies of
// the cut tets span the whole slab between the layers (their material only the half's side), so
// each half's copies overlap the other half's material there.
constexpr double kCell = 0.01, kCutX = 0.0437;

sb_world* cut_block(bool thrown = false) {
  sb_world_def def = sb_default_world_def();
  if (thrown) {
    // Undamped, as tests/bench/cut_frames throws them: the paper's alpha (a drag on every node)
    // would stop them in a millisecond; implicit Euler is stable without it.
    def.damping_alpha = 0;
    def.integrator = SB_INTEGRATOR_IMPLICIT_EULER;
  }
  def.gravity[2] = 0;
  def.fragment_contact = 1;
  def.fracture = 0;  // two fragments throughout: a split would make more
  sb_world* w = sbt::paper_world(def, false);
  sbt::cut_in_two(w, kCutX);
  return w;
}

// At rest the two halves stay where they are: nothing of one is inside the other's material
// (a node in a copy's tet on the copy's empty side is not), so nothing is pushed apart. Every
// node is given a small random velocity (1 mm/s, each half's mean taken out) so that nodes leave
// the lattice and the copies' tets really hold nodes of the other half; each half's centre must
// stay where it was.
void cut_halves_stay_at_rest(void**) {
  sb_world* w = cut_block();
  Frame f = frame_of(w);
  const int32_t left = f.node_fragment[0];  // node 0 is at the origin
  const size_t nodes = f.node_fragment.size();
  std::vector<double> v(3 * nodes, 0.0), mean(6, 0.0);
  std::vector<double> count(2, 0.0);
  uint64_t seed = 12345;
  for (size_t n = 0; n < nodes; ++n) {
    const int side = f.node_fragment[n] == left ? 0 : 1;
    for (int d = 0; d < 3; ++d) {
      seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
      v[3 * n + size_t(d)] = 0.001 * (double(seed % 2001) / 1000 - 1);
      mean[size_t(3 * side + d)] += v[3 * n + size_t(d)];
    }
    count[size_t(side)] += 1;
  }
  for (size_t n = 0; n < nodes; ++n) {
    const int side = f.node_fragment[n] == left ? 0 : 1;
    for (int d = 0; d < 3; ++d)
      v[3 * n + size_t(d)] -= mean[size_t(3 * side + d)] / count[size_t(side)];
  }
  SB_CHECK(sb_world_set_state(w, f.x.data(), v.data(), int32_t(nodes)));
  auto centre_x = [&](const Frame& g, int side) {
    double sum = 0;
    for (size_t n = 0; n < nodes; ++n)
      if ((g.node_fragment[n] == left ? 0 : 1) == side) sum += g.x[3 * n];
    return sum / count[size_t(side)];
  };
  const double c0[2] = {centre_x(f, 0), centre_x(f, 1)};
  int64_t pushes = 0;
  double drift = 0;
  for (int step = 0; step < 300; ++step) {
    SB_CHECK(sb_world_step(w, 1));
    pushes += w->fragments.last_pushes;
    f = frame_of(w);
    for (int side = 0; side < 2; ++side)
      drift = std::max(drift, std::fabs(centre_x(f, side) - c0[side]));
  }
  std::printf("  cut block at rest, 300 steps: %lld projections, a half's centre moved %.3e m\n",
              (long long)pushes, drift);
  assert_true(drift < 0.01 * kCell);
  sb_world_destroy(w);
}

// Where each half's cut face is along x: the mean x of the corners of its cut surface's crack
// triangles facing along x (sb_world_get_cut_surface; the copies' clipped faces there face
// other ways or are not on the surface).
void cut_faces_x(const sb_world* w, const Frame& f, int32_t left, double out[2]) {
  int32_t count = 0;
  SB_CHECK(sb_world_get_cut_surface(w, nullptr, nullptr, nullptr, 0, &count));
  std::vector<double> pos(size_t(9 * count));
  std::vector<uint8_t> crack(static_cast<size_t>(count));
  std::vector<int32_t> tets(static_cast<size_t>(count));
  SB_CHECK(sb_world_get_cut_surface(w, pos.data(), crack.data(), tets.data(), count, &count));
  double sum[2] = {0, 0}, n[2] = {0, 0};
  for (int32_t i = 0; i < count; ++i) {
    const double* p = &pos[size_t(9 * i)];
    double u[3], v[3];
    for (int d = 0; d < 3; ++d) u[d] = p[3 + d] - p[d], v[d] = p[6 + d] - p[d];
    const double c[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                         u[0] * v[1] - u[1] * v[0]};
    const double len = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    if (!crack[size_t(i)] || !(std::fabs(c[0]) > 0.9 * len)) continue;
    const int side = f.tet_fragment[size_t(tets[size_t(i)])] == left ? 0 : 1;
    sum[side] += (p[0] + p[3] + p[6]) / 3, n[side] += 1;
  }
  for (int k = 0; k < 2; ++k) out[k] = n[k] > 0 ? sum[k] / n[k] : NAN;
}

// The cut halves thrown at each other (0.05 m/s each along x, undamped) meet at the cut plane:
// their cut faces, together there at the start, neither pass through each other nor are held
// apart while in contact by more than a fifth of a cell (a step's relative travel is a tenth),
// and the halves bounce off each other (the left one moving back at the end).
void cut_halves_meet_at_the_plane(void**) {
  sb_world* w = cut_block(true);
  Frame f = frame_of(w);
  const int32_t left = f.node_fragment[0];  // node 0 is at the origin
  const size_t nodes = f.node_fragment.size();
  double faces[2];
  cut_faces_x(w, f, left, faces);
  assert_true(std::fabs(faces[0] - kCutX) < 1e-9 && std::fabs(faces[1] - kCutX) < 1e-9);
  std::vector<double> v(3 * nodes, 0.0);
  double left_mass = 0;
  for (size_t n = 0; n < nodes; ++n) v[3 * n] = f.node_fragment[n] == left ? 0.05 : -0.05;
  SB_CHECK(sb_world_set_state(w, f.x.data(), v.data(), int32_t(nodes)));
  double deepest = 0, pressed_apart = 0;  // the gap's extremes, the second while in contact
  int64_t pushes = 0;
  for (int step = 0; step < 100; ++step) {
    SB_CHECK(sb_world_step(w, 1));
    pushes += w->fragments.last_pushes;
    f = frame_of(w);
    cut_faces_x(w, f, left, faces);
    const double gap = faces[1] - faces[0];  // < 0: passed through each other
    deepest = std::min(deepest, gap);
    if (w->fragments.last_pushes > 0) pressed_apart = std::max(pressed_apart, gap);
  }
  SB_CHECK(sb_world_get_velocities(w, v.data(), int32_t(nodes)));
  double left_momentum = 0;
  for (size_t n = 0; n < nodes; ++n)
    if (f.node_fragment[n] == left) left_momentum += w->mass[n] * v[3 * n], left_mass += w->mass[n];
  std::printf(
      "  cut halves thrown together: cut faces at most %.5f m through each other, %.5f m apart "
      "while in contact, %lld projections, the left half at %.4f m/s after\n",
      -deepest, pressed_apart, (long long)pushes, left_momentum / left_mass);
  assert_true(pushes > 0);
  assert_true(deepest > -0.2 * kCell);
  assert_true(pressed_apart < 0.2 * kCell);
  assert_true(left_momentum < 0);
  sb_world_destroy(w);
}

// Two single-tet bodies overlapping in a world with no room for tets beyond them (max_tets 2):
// a tet hashed into several cells can sit in one bucket more often than the narrow phase's list
// has room for; it is passed over, never written past the list (AddressSanitizer saw the write).
void crowded_bucket_stays_in_bounds(void**) {
  sb_world_def def = sb_default_world_def();
  def.gravity[2] = 0, def.fragment_contact = 1, def.fracture = 0, def.max_tets = 2;
  sb_world* w = nullptr;
  SB_CHECK(sb_world_create(&def, &w));
  const double h = 0.01;
  const double o[3] = {0.17063298724408149, -0.42531889804321432, -0.092509332778495379};
  const double d[3] = {0.0016522269217925292, 0.0011368080199948489, 0.0018679561848137906};
  double p[12] = {0, 0, 0, h, 0, 0, 0, h, 0, 0, 0, h};
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 3; ++k) p[3 * i + k] += o[k];
  const int32_t tet[4] = {0, 1, 2, 3};
  SB_CHECK(sb_world_add_mesh(w, p, 4, tet, 1));
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 3; ++k) p[3 * i + k] += d[k];
  SB_CHECK(sb_world_add_mesh(w, p, 4, tet, 1));
  for (int k = 0; k < 20; ++k) SB_CHECK(sb_world_step(w, 1));
  sb_stats st;
  SB_CHECK(sb_world_get_stats(w, &st));
  assert_true(std::isfinite(st.kinetic_energy));
  sb_world_destroy(w);
}

void bad_value_is_refused(void**) {
  sb_world* w = sbt::paper_world();
  sb_world_def def = sb_default_world_def();
  def.fragment_contact = 2;
  assert_int_equal(sb_world_set_def(w, &def), SB_ERR_RANGE);
  assert_non_null(std::strstr(sb_last_error(), "fragment_contact"));
  sb_world_def now;
  SB_CHECK(sb_world_get_def(w, &now));
  assert_int_equal(now.fragment_contact, 0);
  sb_world* w2 = nullptr;
  assert_int_equal(sb_world_create(&def, &w2), SB_ERR_RANGE);
  assert_null(w2);
  sb_world_destroy(w);
}

// The library's own narrow-phase test against the test's barycentric one on a unit tet.
void point_in_tet_matches(void**) {
  sb_world* w = nullptr;
  sb_world_def def = sb_default_world_def();
  SB_CHECK(sb_world_create(&def, &w));
  const double pos[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  const int32_t tet[4] = {0, 1, 2, 3};
  SB_CHECK(sb_world_add_mesh(w, pos, 4, tet, 1));
  const double inside[3] = {0.2, 0.2, 0.2}, outside[3] = {0.5, 0.5, 0.5}, face[3] = {0.3, 0.3, 0};
  assert_true(sb::point_in_tet(w->topo, w->pos(), 0, inside, 1e-12));
  assert_false(sb::point_in_tet(w->topo, w->pos(), 0, outside, 1e-12));
  assert_false(sb::point_in_tet(w->topo, w->pos(), 0, face, 1e-12));
  sb_world_destroy(w);
}

}  // namespace

int main() {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(piece_rests_on_the_block),
      cmocka_unit_test(without_it_the_piece_falls_through),
      cmocka_unit_test(collision_keeps_momentum),
      cmocka_unit_test(paper_press_with_pieces),
      cmocka_unit_test(cut_halves_stay_at_rest),
      cmocka_unit_test(cut_halves_meet_at_the_plane),
      cmocka_unit_test(crowded_bucket_stays_in_bounds),
      cmocka_unit_test(bad_value_is_refused),
      cmocka_unit_test(point_in_tet_matches),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
