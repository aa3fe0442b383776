#include "servo/collision_geometry.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>

namespace clearview {

double closestOnSegment(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& x) {
  const Eigen::Vector3d d = p1 - p0;
  const double dd = d.squaredNorm();
  if (dd <= 0.0) return 0.0;
  return std::clamp((x - p0).dot(d) / dd, 0.0, 1.0);
}

ClosestPoints segmentSegment(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
                             const Eigen::Vector3d& q1) {
  // Minimise |p0 + s d1 - q0 - t d2|^2 over the unit square: the interior stationary point clamped to s,
  // then t for that s, then s again for the clamped t (the standard reduction, e.g. Ericson, Real-Time
  // Collision Detection, 5.1.9).
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kTiny = 1e-24;
  double s = 0.0, t = 0.0;
  if (a <= kTiny && e <= kTiny) {
    s = t = 0.0;
  } else if (a <= kTiny) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kTiny) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > kTiny * a * e ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  ClosestPoints out;
  out.a = p0 + s * d1;
  out.b = q0 + t * d2;
  out.distance = (out.a - out.b).norm();
  return out;
}

namespace {

/// A point of the Minkowski difference A - B with the points of A and B it comes from.
struct SupportPoint {
  Eigen::Vector3d w, a, b;
};

int support(const Eigen::Vector3d* p, int n, const Eigen::Vector3d& d) {
  int best = 0;
  double best_dot = p[0].dot(d);
  for (int i = 1; i < n; ++i) {
    const double v = p[i].dot(d);
    if (v > best_dot) {
      best_dot = v;
      best = i;
    }
  }
  return best;
}

/// The point of the simplex s[0..n) closest to the origin: its weights (zero outside the face it lies on)
/// and the reduced simplex (that face). Every subset is tried: the minimum-norm point of the hull is the
/// affine projection of the origin onto the face whose relative interior holds it (all weights > 0), and
/// every other subset with non-negative weights gives a point of the hull, no closer.
void closestOfSimplex(SupportPoint* s, int& n, Eigen::Vector3d& v, double* weights) {
  double best = std::numeric_limits<double>::infinity();
  int best_mask = 1;
  double best_w[4] = {1, 0, 0, 0};
  for (int mask = 1; mask < (1 << n); ++mask) {
    int idx[4], k = 0;
    for (int i = 0; i < n; ++i)
      if (mask & (1 << i)) idx[k++] = i;
    double w[4] = {0, 0, 0, 0};
    if (k == 1) {
      w[idx[0]] = 1.0;
    } else {
      // Minimise |w0 + D mu|^2: D^T D mu = -D^T w0, weights (1 - sum mu, mu).
      Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 3> D(3, k - 1);
      for (int j = 1; j < k; ++j)
        D.col(j - 1) = s[idx[j]].w - s[idx[0]].w;
      const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3> G = D.transpose() * D;
      const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1> rhs = -D.transpose() * s[idx[0]].w;
      const Eigen::FullPivLU<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>> lu(G);
      if (lu.rank() < k - 1) continue;  // degenerate face: its lower faces cover it
      const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1> mu = lu.solve(rhs);
      double sum = 0.0;
      bool ok = true;
      for (int j = 1; j < k; ++j) {
        if (!(mu[j - 1] >= 0.0)) ok = false;
        w[idx[j]] = mu[j - 1];
        sum += mu[j - 1];
      }
      w[idx[0]] = 1.0 - sum;
      if (!ok || w[idx[0]] < 0.0) continue;
    }
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int j = 0; j < k; ++j)
      p += w[idx[j]] * s[idx[j]].w;
    const double d2 = p.squaredNorm();
    if (d2 < best) {
      best = d2;
      best_mask = mask;
      std::copy(w, w + 4, best_w);
      v = p;
    }
  }
  int m = 0;
  for (int i = 0; i < n; ++i)
    if (best_mask & (1 << i)) {
      s[m] = s[i];
      weights[m] = best_w[i];
      ++m;
    }
  n = m;
}

}  // namespace

ClosestPoints convexDistance(const Eigen::Vector3d* a, int na, const Eigen::Vector3d* b, int nb,
                             bool* overlapping) {
  SupportPoint s[4];
  double weights[4] = {1, 0, 0, 0};
  int n = 1;
  s[0] = {a[0] - b[0], a[0], b[0]};
  Eigen::Vector3d v = s[0].w;
  bool overlap = false;
  constexpr int kMaxIterations = 64;
  constexpr double kRelativeTolerance = 1e-10;
  for (int it = 0; it < kMaxIterations; ++it) {
    const double vv = v.squaredNorm();
    if (vv <= 1e-24) {
      overlap = true;
      break;
    }
    const int ia = support(a, na, -v), ib = support(b, nb, v);
    const SupportPoint w{a[ia] - b[ib], a[ia], b[ib]};
    // No point of A - B lies beyond v's plane by more than the tolerance: v is the closest point.
    if (vv - v.dot(w.w) <= kRelativeTolerance * vv) break;
    bool known = false;
    for (int i = 0; i < n; ++i)
      if ((s[i].w - w.w).squaredNorm() <= 1e-24) known = true;
    if (known) break;
    s[n++] = w;
    closestOfSimplex(s, n, v, weights);
    if (n == 4) {  // the origin is inside the tetrahedron
      overlap = true;
      break;
    }
  }
  ClosestPoints out;
  for (int i = 0; i < n; ++i) {
    out.a += weights[i] * s[i].a;
    out.b += weights[i] * s[i].b;
  }
  if (overlap) {
    out.b = out.a;
    out.distance = 0.0;
  } else {
    out.distance = (out.a - out.b).norm();
  }
  if (overlapping) *overlapping = overlap;
  return out;
}

}  // namespace clearview
