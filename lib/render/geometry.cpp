#include "geometry.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "contact/shapes.hpp"

namespace sbr {

namespace {

// Matplotlib's viridis sampled at 33 points (the map is CC0).
constexpr float kViridis[33][3] = {
    {0.2670f, 0.0049f, 0.3294f}, {0.2770f, 0.0503f, 0.3757f}, {0.2823f, 0.0950f, 0.4173f},
    {0.2829f, 0.1359f, 0.4534f}, {0.2788f, 0.1755f, 0.4834f}, {0.2706f, 0.2141f, 0.5071f},
    {0.2590f, 0.2515f, 0.5247f}, {0.2450f, 0.2877f, 0.5373f}, {0.2297f, 0.3224f, 0.5457f},
    {0.2143f, 0.3556f, 0.5512f}, {0.1994f, 0.3876f, 0.5546f}, {0.1856f, 0.4186f, 0.5568f},
    {0.1727f, 0.4488f, 0.5579f}, {0.1607f, 0.4785f, 0.5581f}, {0.1490f, 0.5081f, 0.5573f},
    {0.1378f, 0.5375f, 0.5549f}, {0.1276f, 0.5669f, 0.5506f}, {0.1206f, 0.5964f, 0.5436f},
    {0.1206f, 0.6258f, 0.5335f}, {0.1323f, 0.6550f, 0.5197f}, {0.1579f, 0.6838f, 0.5017f},
    {0.1966f, 0.7118f, 0.4792f}, {0.2461f, 0.7389f, 0.4520f}, {0.3041f, 0.7647f, 0.4199f},
    {0.3692f, 0.7889f, 0.3829f}, {0.4401f, 0.8111f, 0.3410f}, {0.5160f, 0.8312f, 0.2943f},
    {0.5958f, 0.8487f, 0.2433f}, {0.6785f, 0.8637f, 0.1895f}, {0.7624f, 0.8764f, 0.1371f},
    {0.8456f, 0.8873f, 0.0997f}, {0.9261f, 0.8973f, 0.1041f}, {0.9932f, 0.9062f, 0.1439f}};

// Muted, distinguishable on a light background, none close to the default crack orange.
constexpr float kPalette[7][3] = {
    {0.87f, 0.80f, 0.47f}, {0.53f, 0.80f, 0.67f}, {0.67f, 0.57f, 0.80f}, {0.55f, 0.83f, 0.90f},
    {0.73f, 0.75f, 0.45f}, {0.85f, 0.65f, 0.80f}, {0.70f, 0.70f, 0.72f}};

constexpr double kPi = 3.14159265358979323846;

void cross(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}
double dot(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

void rotate(const double q[4], const double v[3], double out[3]) {
  // v + 2 w (u x v) + 2 u x (u x v) for the unit quaternion (w, u).
  const double u[3] = {q[1], q[2], q[3]};
  double t[3], t2[3];
  cross(u, v, t);
  for (double& x : t) x *= 2;
  cross(u, t, t2);
  for (int k = 0; k < 3; ++k) out[k] = v[k] + q[0] * t[k] + t2[k];
}

// Builds a tool in its local frame through emit(local position, local normal), then poses it.
struct Poser {
  const ToolShape& t;
  double q[4];
  Mesh& out;
  const float* rgba;
  void tri(const double p[3][3], const double n[3][3]) {
    for (int k = 0; k < 3; ++k) {
      double wp[3], wn[3];
      rotate(q, p[k], wp);
      for (int d = 0; d < 3; ++d) wp[d] += t.pose.position[d];
      rotate(q, n[k], wn);
      out.add(wp, wn, rgba);
    }
  }
  void line(const double a[3], const double b[3]) {
    for (const double* p : {a, b}) {
      double wp[3];
      rotate(q, p, wp);
      for (int d = 0; d < 3; ++d) out.lines.push_back(float(wp[d] + t.pose.position[d]));
    }
  }
};

// A surface of revolution about local z from a profile of (r, z, normal r, normal z) points,
// tessellated with `segments` around; quads between profile rows, wound outward.
void revolve(Poser& p, const std::vector<std::array<double, 4>>& prof, int segments) {
  auto at = [&](size_t i, int s, double pos[3], double n[3]) {
    const double a = 2 * kPi * double(s) / segments, c = std::cos(a), sn = std::sin(a);
    pos[0] = prof[i][0] * c, pos[1] = prof[i][0] * sn, pos[2] = prof[i][1];
    n[0] = prof[i][2] * c, n[1] = prof[i][2] * sn, n[2] = prof[i][3];
  };
  for (size_t i = 0; i + 1 < prof.size(); ++i)
    for (int s = 0; s < segments; ++s) {
      double P[4][3], N[4][3];
      at(i, s, P[0], N[0]);
      at(i, s + 1, P[1], N[1]);
      at(i + 1, s + 1, P[2], N[2]);
      at(i + 1, s, P[3], N[3]);
      // Profile runs from -z to +z, so (i,s) (i,s+1) (i+1,s+1) is counter-clockwise outside.
      const double t1[3][3] = {
          {P[0][0], P[0][1], P[0][2]}, {P[1][0], P[1][1], P[1][2]}, {P[2][0], P[2][1], P[2][2]}};
      const double n1[3][3] = {
          {N[0][0], N[0][1], N[0][2]}, {N[1][0], N[1][1], N[1][2]}, {N[2][0], N[2][1], N[2][2]}};
      const double t2[3][3] = {
          {P[0][0], P[0][1], P[0][2]}, {P[2][0], P[2][1], P[2][2]}, {P[3][0], P[3][1], P[3][2]}};
      const double n2[3][3] = {
          {N[0][0], N[0][1], N[0][2]}, {N[2][0], N[2][1], N[2][2]}, {N[3][0], N[3][1], N[3][2]}};
      if (prof[i][0] > 0 || prof[i + 1][0] > 0) {
        if (prof[i][0] > 0 || prof[i + 1][0] <= 0) p.tri(t1, n1);
        if (prof[i + 1][0] > 0) p.tri(t2, n2);
      }
      // Wireframe: rings at every second profile row and meridians every fourth segment.
      if (i % 2 == 0 && prof[i][0] > 0) p.line(P[0], P[1]);
      if (s % 4 == 0) p.line(P[0], P[3]);
    }
  const size_t last = prof.size() - 1;
  if (prof[last][0] > 0)
    for (int s = 0; s < segments; ++s) {
      double a[3], b[3], n[3];
      at(last, s, a, n);
      at(last, s + 1, b, n);
      p.line(a, b);
    }
}

void hemisphere_rows(std::vector<std::array<double, 4>>& prof, double r, double z0, bool top,
                     int rows) {
  // From the pole up (bottom) or from the equator up to the pole (top).
  for (int i = 0; i <= rows; ++i) {
    const double a = top ? 0.5 * kPi * double(i) / rows : -0.5 * kPi + 0.5 * kPi * double(i) / rows;
    prof.push_back({r * std::cos(a), z0 + r * std::sin(a), std::cos(a), std::sin(a)});
  }
}

}  // namespace

void Mesh::add(const double p[3], const double n[3], const float c[4]) {
  for (int k = 0; k < 3; ++k) pos.push_back(float(p[k]));
  for (int k = 0; k < 3; ++k) nrm.push_back(float(n[k]));
  for (int k = 0; k < 4; ++k) col.push_back(c[k]);
}

void viridis(double t, float out[3]) {
  if (!(t > 0)) t = 0;  // NaN too
  if (t > 1) t = 1;
  const double x = t * 32;
  const int i = std::min(int(x), 31);
  const float f = float(x - i);
  for (int k = 0; k < 3; ++k) out[k] = kViridis[i][k] + f * (kViridis[i + 1][k] - kViridis[i][k]);
}

void fragment_colour(int32_t fragment, const double body[3], float out[3]) {
  if (fragment <= 0) {
    for (int k = 0; k < 3; ++k) out[k] = float(body[k]);
    return;
  }
  const float* c = kPalette[(fragment - 1) % 7];
  for (int k = 0; k < 3; ++k) out[k] = c[k];
}

void node_strain(const Snapshot& s, std::vector<float>& out) {
  const int32_t n = s.node_count();
  out.assign(size_t(n), 0.0f);
  std::vector<float> sum(size_t(n), 0.0f), count(size_t(n), 0.0f);
  const size_t springs = s.spring_rest.size();
  for (size_t i = 0; i < springs; ++i) {
    const int32_t a = s.spring_ends[2 * i], b = s.spring_ends[2 * i + 1];
    if (a < 0 || b < 0 || a >= n || b >= n || !(s.spring_rest[i] > 0)) continue;
    const double* pa = &s.positions[size_t(3 * a)];
    const double* pb = &s.positions[size_t(3 * b)];
    const double d[3] = {pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]};
    const float e = float(std::fabs(std::sqrt(dot(d, d)) / s.spring_rest[i] - 1));
    sum[size_t(a)] += e, sum[size_t(b)] += e;
    count[size_t(a)] += 1, count[size_t(b)] += 1;
  }
  for (int32_t i = 0; i < n; ++i)
    if (count[size_t(i)] > 0) out[size_t(i)] = sum[size_t(i)] / count[size_t(i)];
}

void build_body(const Snapshot& s, const sb_render_style& style, BodyScratch& b, Mesh& out) {
  const int32_t n = s.node_count(), tris = s.triangle_count();
  const int32_t* tri = s.triangles.data();
  auto valid = [&](int32_t i) {
    for (int k = 0; k < 3; ++k)
      if (tri[3 * i + k] < 0 || tri[3 * i + k] >= n) return false;
    return true;
  };
  b.face_normal.assign(size_t(3) * size_t(tris), 0.0);
  b.first.assign(size_t(n), -1);
  b.next.assign(size_t(3) * size_t(tris), -1);
  for (int32_t i = 0; i < tris; ++i) {
    if (!valid(i)) continue;
    const double* p0 = &s.positions[size_t(3 * tri[3 * i])];
    const double* p1 = &s.positions[size_t(3 * tri[3 * i + 1])];
    const double* p2 = &s.positions[size_t(3 * tri[3 * i + 2])];
    const double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
    const double e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
    cross(e1, e2, &b.face_normal[size_t(3 * i)]);
    for (int k = 0; k < 3; ++k) {
      const int32_t v = tri[3 * i + k];
      b.next[size_t(3 * i + k)] = b.first[size_t(v)];
      b.first[size_t(v)] = 3 * i + k;
    }
  }
  if (style.colour == SB_RENDER_COLOUR_STRAIN) node_strain(s, b.strain);
  // Normals of neighbours within 40 degrees are averaged: round where the surface bends, sharp
  // at the block's edges and where a crack face meets the outside.
  const double crease = std::cos(40.0 * kPi / 180.0);
  out.pos.reserve(size_t(9) * size_t(tris));
  out.nrm.reserve(size_t(9) * size_t(tris));
  out.col.reserve(size_t(12) * size_t(tris));
  for (int32_t i = 0; i < tris; ++i) {
    if (!valid(i)) continue;
    const double* fn = &b.face_normal[size_t(3 * i)];
    const double fl = std::sqrt(dot(fn, fn));
    if (!(fl > 0) || !std::isfinite(fl)) continue;  // degenerate: nothing to see, no NaN normals
    const bool crack = style.show_cracks && s.crack[size_t(i)];
    float c[4] = {float(style.body_colour[0]), float(style.body_colour[1]),
                  float(style.body_colour[2]), 1.0f};
    if (style.colour == SB_RENDER_COLOUR_FRAGMENT)
      fragment_colour(s.fragment[size_t(i)], style.body_colour, c);
    if (crack)
      for (int k = 0; k < 3; ++k) c[k] = float(style.crack_colour[k]);
    for (int k = 0; k < 3; ++k) {
      const int32_t v = tri[3 * i + k];
      double nn[3] = {fn[0] / fl, fn[1] / fl, fn[2] / fl};
      if (style.smooth_shading) {
        double acc[3] = {0, 0, 0};
        for (int32_t cc = b.first[size_t(v)]; cc >= 0; cc = b.next[size_t(cc)]) {
          const double* g = &b.face_normal[size_t(3 * (cc / 3))];
          const double gl = std::sqrt(dot(g, g));
          if (!(gl > 0) || !std::isfinite(gl)) continue;
          if (dot(g, nn) < crease * gl) continue;
          // Faces of the other kind (crack / outside) never blend, whatever their angle.
          if (s.crack[size_t(cc / 3)] != s.crack[size_t(i)]) continue;
          for (int d = 0; d < 3; ++d) acc[d] += g[d];
        }
        const double al = std::sqrt(dot(acc, acc));
        if (al > 0 && std::isfinite(al))
          for (int d = 0; d < 3; ++d) nn[d] = acc[d] / al;
      }
      if (style.colour == SB_RENDER_COLOUR_STRAIN && !crack)
        viridis(b.strain[size_t(v)] / style.strain_max, c);
      out.add(&s.positions[size_t(3 * v)], nn, c);
    }
  }
  // Cut copies: the triangles of their material's surface, one normal a triangle (their cut
  // faces are planar, their clipped boundary faces lie in their tet's faces).
  const int32_t cut_tris = s.cut_triangle_count();
  const int32_t tets = int32_t(s.tet_fragments.size());
  for (int32_t i = 0; i < cut_tris; ++i) {
    const double* p = &s.cut_positions[size_t(9 * i)];
    const double e1[3] = {p[3] - p[0], p[4] - p[1], p[5] - p[2]};
    const double e2[3] = {p[6] - p[0], p[7] - p[1], p[8] - p[2]};
    double fn[3];
    cross(e1, e2, fn);
    const double fl = std::sqrt(dot(fn, fn));
    if (!(fl > 0) || !std::isfinite(fl)) continue;  // as above: degenerate, nothing to see
    const double nn[3] = {fn[0] / fl, fn[1] / fl, fn[2] / fl};
    const int32_t t = s.cut_tets[size_t(i)];
    const bool known = t >= 0 && t < tets;
    const bool crack = style.show_cracks && s.cut_crack[size_t(i)];
    float c[4] = {float(style.body_colour[0]), float(style.body_colour[1]),
                  float(style.body_colour[2]), 1.0f};
    if (style.colour == SB_RENDER_COLOUR_FRAGMENT)
      fragment_colour(known ? s.tet_fragments[size_t(t)] : 0, style.body_colour, c);
    if (crack) {
      for (int k = 0; k < 3; ++k) c[k] = float(style.crack_colour[k]);
    } else if (style.colour == SB_RENDER_COLOUR_STRAIN) {
      // The copy's mean corner strain: its triangles' corners are not nodes.
      float sum = 0;
      if (known && s.tet_nodes.size() >= size_t(4) * size_t(t + 1))
        for (int k = 0; k < 4; ++k) {
          const int32_t v = s.tet_nodes[size_t(4 * t + k)];
          if (v >= 0 && v < n) sum += 0.25f * b.strain[size_t(v)];
        }
      viridis(sum / style.strain_max, c);
    }
    for (int k = 0; k < 3; ++k) out.add(p + 3 * k, nn, c);
  }
  if (!style.show_edges) return;
  // A closed surface has each edge twice, once each way: keep the a < b one. Edges of a surface
  // with holes (never from the core) would still be drawn from their only side.
  for (int32_t i = 0; i < tris; ++i) {
    if (!valid(i)) continue;
    for (int k = 0; k < 3; ++k) {
      const int32_t a = tri[3 * i + k], c = tri[3 * i + (k + 1) % 3];
      if (a > c) continue;
      for (const int32_t v : {a, c})
        for (int d = 0; d < 3; ++d) out.lines.push_back(float(s.positions[size_t(3 * v + d)]));
    }
  }
  // The cut triangles' corners are positions, not nodes: the same rule, with the corners
  // compared lexicographically (the corners two triangles share are the same numbers).
  auto before = [](const double* a, const double* c) {
    return std::lexicographical_compare(a, a + 3, c, c + 3);
  };
  for (int32_t i = 0; i < cut_tris; ++i) {
    const double* p = &s.cut_positions[size_t(9 * i)];
    for (int k = 0; k < 3; ++k) {
      const double *a = p + 3 * k, *c = p + 3 * ((k + 1) % 3);
      if (!before(a, c)) continue;
      for (const double* v : {a, c})
        for (int d = 0; d < 3; ++d) out.lines.push_back(float(v[d]));
    }
  }
}

double tool_bounding_radius(const ToolShape& t) {
  // The contact module's bound, so the camera frames what contact tests.
  sb::Shape shape;
  shape.kind = t.shape == SB_TOOL_BLADE ? SB_TOOL_BOX : t.shape;  // (a blade is a thin box)
  shape.radius = t.radius;
  shape.half_length = t.half_length;
  for (int k = 0; k < 3; ++k) shape.half[k] = t.half[k];
  return sb::shape_bounding_radius(shape);
}

void build_tool(const ToolShape& t, const float rgba[4], Mesh& out) {
  Poser p{
      t,
      {t.pose.orientation[0], t.pose.orientation[1], t.pose.orientation[2], t.pose.orientation[3]},
      out,
      rgba};
  const double ql =
      std::sqrt(p.q[0] * p.q[0] + p.q[1] * p.q[1] + p.q[2] * p.q[2] + p.q[3] * p.q[3]);
  if (!(ql > 0) || !std::isfinite(ql)) return;
  for (double& x : p.q) x /= ql;
  const double r = t.radius, h = t.half_length;
  std::vector<std::array<double, 4>> prof;
  switch (t.shape) {
    case SB_TOOL_SPHERE:
      hemisphere_rows(prof, r, 0, false, 16);
      prof.pop_back();  // the equator is the top half's first row
      hemisphere_rows(prof, r, 0, true, 16);
      revolve(p, prof, 64);
      break;
    case SB_TOOL_CYLINDER:
      prof = {{0, -h, 0, -1}, {r, -h, 0, -1}, {r, -h, 1, 0},
              {r, h, 1, 0},   {r, h, 0, 1},   {0, h, 0, 1}};
      revolve(p, prof, 64);
      break;
    case SB_TOOL_CAPSULE:
      hemisphere_rows(prof, r, -h, false, 12);
      hemisphere_rows(prof, r, h, true, 12);
      revolve(p, prof, 64);
      break;
    case SB_TOOL_BOX:
    case SB_TOOL_BLADE: {
      const double* e = t.half;
      for (int axis = 0; axis < 3; ++axis)
        for (int sign = -1; sign <= 1; sign += 2) {
          const int u = (axis + 1) % 3, v = (axis + 2) % 3;
          double c[4][3], n[3] = {0, 0, 0};
          n[axis] = sign;
          const double su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
          for (int k = 0; k < 4; ++k) {
            c[k][axis] = sign * e[axis];
            c[k][u] = su[k] * e[u] * sign;  // mirrored on the negative side to stay outward
            c[k][v] = sv[k] * e[v];
          }
          const double t1[3][3] = {{c[0][0], c[0][1], c[0][2]},
                                   {c[1][0], c[1][1], c[1][2]},
                                   {c[2][0], c[2][1], c[2][2]}};
          const double t2[3][3] = {{c[0][0], c[0][1], c[0][2]},
                                   {c[2][0], c[2][1], c[2][2]},
                                   {c[3][0], c[3][1], c[3][2]}};
          const double nn[3][3] = {{n[0], n[1], n[2]}, {n[0], n[1], n[2]}, {n[0], n[1], n[2]}};
          p.tri(t1, nn);
          p.tri(t2, nn);
          for (int k = 0; k < 4; ++k) p.line(c[k], c[(k + 1) % 4]);
        }
      break;
    }
    default:
      break;
  }
}

}  // namespace sbr
