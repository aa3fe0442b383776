#include "servo/polygon_moments.h"

#include <cmath>

namespace clearview {
namespace {

/// Below this |signed area| (px^2) a polygon is treated as degenerate.
constexpr double kDegenerateArea = 1e-9;

/// The cross term c_i = u_i v_j - u_j v_i of edge (i, j) with its kinematics.
ScalarMotion cross(const PointMotion& a, const PointMotion& b) {
  const double ua = a.value.x(), va = a.value.y(), ub = b.value.x(), vb = b.value.y();
  const double dua = a.rate.x(), dva = a.rate.y(), dub = b.rate.x(), dvb = b.rate.y();
  ScalarMotion c;
  c.value[0] = ua * vb - ub * va;
  c.rate[0] = dua * vb + ua * dvb - dub * va - ub * dva;
  c.J = vb * a.J.row(0) + ua * b.J.row(1) - va * b.J.row(0) - ub * a.J.row(1);
  c.drift[0] = vb * a.drift.x() + ua * b.drift.y() - va * b.drift.x() - ub * a.drift.y() +
               2.0 * (dua * dvb - dub * dva);
  return c;
}

ScalarMotion signedArea(const PointMotion* v, int n) {
  ScalarMotion A;
  for (int i = 0; i < n; ++i) {
    const ScalarMotion c = cross(v[i], v[(i + 1) % n]);
    A.value += 0.5 * c.value;
    A.rate += 0.5 * c.rate;
    A.J += 0.5 * c.J;
    A.drift += 0.5 * c.drift;
  }
  return A;
}

PointMotion vertexMean(const PointMotion* v, int n) {
  PointMotion m;
  for (int i = 0; i < n; ++i) {
    m.value += v[i].value / n;
    m.rate += v[i].rate / n;
    m.J += v[i].J / n;
    m.drift += v[i].drift / n;
  }
  return m;
}

}  // namespace

ScalarMotion polygonArea(const PointMotion* vertices, int count) {
  ScalarMotion A = signedArea(vertices, count);
  if (A.value[0] < 0) {
    A.value = -A.value;
    A.rate = -A.rate;
    A.J = -A.J;
    A.drift = -A.drift;
  }
  return A;
}

PointMotion polygonCentroid(const PointMotion* v, int n) {
  const ScalarMotion A = signedArea(v, n);
  if (n < 3 || std::abs(A.value[0]) < kDegenerateArea) return vertexMean(v, n);
  // S = 1/6 sum (p_i + p_j) c_i, then C = S / A.
  PointMotion S;
  for (int i = 0; i < n; ++i) {
    const PointMotion& a = v[i];
    const PointMotion& b = v[(i + 1) % n];
    const ScalarMotion c = cross(a, b);
    const Eigen::Vector2d s = a.value + b.value, sd = a.rate + b.rate;
    S.value += s * c.value[0] / 6.0;
    S.rate += (sd * c.value[0] + s * c.rate[0]) / 6.0;
    S.J += ((a.J + b.J) * c.value[0] + s * c.J) / 6.0;
    S.drift += ((a.drift + b.drift) * c.value[0] + 2.0 * sd * c.rate[0] + s * c.drift[0]) / 6.0;
  }
  const double a0 = A.value[0], ad = A.rate[0];
  PointMotion C;
  C.value = S.value / a0;
  C.rate = (S.rate - C.value * ad) / a0;
  C.J = (S.J - C.value * A.J) / a0;
  C.drift = (S.drift - 2.0 * C.rate * ad - C.value * A.drift[0]) / a0;
  return C;
}

}  // namespace clearview
