// Closest point of a triangle to a point, shared by the inversion guard (eq. 6) and fragment
// contact.
#pragma once

namespace sb {

// Closest point of triangle abc to p as barycentric weights w (all in [0, 1], summing to 1):
// Ericson, Real-Time Collision Detection (2005), sec. 5.1.5, by Voronoi regions.
inline void closest_on_triangle(const double* p, const double* a, const double* b, const double* c,
                                double w[3]) {
  const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const double ac[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  const double ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  auto dot = [](const double* u, const double* v) {
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
  };
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return void((w[0] = 1, w[1] = 0, w[2] = 0));
  const double bp[3] = {p[0] - b[0], p[1] - b[1], p[2] - b[2]};
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return void((w[0] = 0, w[1] = 1, w[2] = 0));
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return void((w[0] = 1 - v, w[1] = v, w[2] = 0));
  }
  const double cp[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return void((w[0] = 0, w[1] = 0, w[2] = 1));
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double u = d2 / (d2 - d6);
    return void((w[0] = 1 - u, w[1] = 0, w[2] = u));
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double u = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return void((w[0] = 0, w[1] = 1 - u, w[2] = u));
  }
  const double denom = va + vb + vc;
  if (!(denom > 0)) return void((w[0] = w[1] = w[2] = 1.0 / 3.0));  // collapsed triangle
  const double v = vb / denom, u = vc / denom;
  w[0] = 1 - v - u, w[1] = v, w[2] = u;
}

}  // namespace sb
