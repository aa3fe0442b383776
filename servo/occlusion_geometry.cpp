#include "servo/occlusion_geometry.h"

#include "servo/convex_hull.h"
#include "servo/image_point.h"
#include "servo/polygon_moments.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace clearview {
namespace {

/// Smoothing of |d'| where it vanishes (px/s): keeps the robust row differentiable.
constexpr double kRateSmoothing = 1e-3;
/// Below this distance (px) the direction from the point to the segment is undefined.
constexpr double kTinyDistance = 1e-9;
constexpr int kGridPoints = 9;
/// A point this close (px) to the hull boundary counts as on it (reprojection rounding).
constexpr double kBoundaryTolerance = 1e-6;
constexpr int kGoldenIterations = 30;

}  // namespace

DistanceTerm SegmentCriterion::distanceTerm(double n) const {
  // (n - rho_p)_+^2 - t_b rho_v (n + rho_p) is least at n* = rho_p + t_b rho_v / 2 and falls towards n*
  // from below: as it stood, a point nearer the edge than n* satisfied its row by coming nearer still. Below
  // n* the parabola is mirrored downwards (value and slope continuous at n*): it rises with n everywhere, and
  // it is below the bound, so the criterion stays a lower bound of eq. (17). Nominal (both bounds 0): n^2.
  const double reach = t_b * rho_v;
  if (n >= knee()) {
    const double shrunk = n - rho_p;
    return {shrunk * shrunk - reach * (n + rho_p), 2.0 * shrunk - reach};
  }
  const double below = knee() - n;
  return {-0.25 * reach * reach - 2.0 * reach * rho_p - below * below, 2.0 * below};
}

ParabolaCoefficients parabolaCoefficients(const Eigen::Vector2d& pa, const Eigen::Vector2d& pb,
                                          const Eigen::Vector2d& pt, const Eigen::Vector2d& va,
                                          const Eigen::Vector2d& vb, const Eigen::Vector2d& vt, double t_b) {
  ParabolaCoefficients c;
  const Eigen::Vector2d ab = pb - pa, ta = pa - pt, vab = vb - va, vta = va - vt;
  c.alpha = ab.dot(ab);
  c.beta = 2.0 * ta.dot(ab);
  c.gamma = ta.dot(ta);
  c.alpha_v = t_b * ab.dot(vab);
  c.beta_v = t_b * (ta.dot(vab) + ab.dot(vta));
  c.gamma_v = t_b * ta.dot(vta);
  return c;
}

double parabolaMinimiser(const ParabolaCoefficients& c, double lo, double hi) {
  const double A = c.alpha + c.alpha_v, B = c.beta + c.beta_v;
  if (A > 0.0) return std::clamp(-B / (2.0 * A), lo, hi);
  return c.value(lo) <= c.value(hi) ? lo : hi;
}

bool clipByDepth(const Eigen::Vector3d& Pa, const Eigen::Vector3d& Pb, double z, double& lo, double& hi) {
  const bool a_closer = Pa.z() < z, b_closer = Pb.z() < z;
  if (!a_closer && !b_closer) return false;
  lo = 0.0;
  hi = 1.0;
  if (a_closer && b_closer) return true;
  // The 3D point where the segment reaches depth z, and its image parameter.
  const double sigma = (z - Pa.z()) / (Pb.z() - Pa.z());
  const Eigen::Vector3d P = Pa + sigma * (Pb - Pa);
  const Eigen::Vector2d pa = Pa.head<2>() / Pa.z(), pb = Pb.head<2>() / Pb.z(), p = P.head<2>() / P.z();
  const double s = nearestOnSegment(p, pa, pb);
  if (a_closer)
    hi = s;
  else
    lo = s;
  return hi > lo || (hi == lo && (pb - pa).squaredNorm() == 0);
}

double SegmentCriterion::value(double s) const {
  const Eigen::Vector2d dv = d(s), dd = dRate(s);
  const double n = dv.norm();
  if (n < knee())
    return distanceTerm(n).value + t_b * dv.dot(dd) -
           t_b * rho_p * std::sqrt(dd.squaredNorm() + kRateSmoothing * kRateSmoothing);
  // From n* on, distanceTerm()'s value written out in the order the criterion always summed it, so that
  // rows from n* on are the same to the bit as before the mirror (runs compared with compare_runs.sh).
  const double shrunk = n - rho_p;
  return shrunk * shrunk + t_b * dv.dot(dd) -
         t_b * rho_p * std::sqrt(dd.squaredNorm() + kRateSmoothing * kRateSmoothing) -
         t_b * rho_v * (n + rho_p);
}

double SegmentCriterion::minimiser(double lo, double hi) const {
  if (rho_p == 0.0 && rho_v == 0.0)
    return parabolaMinimiser(
        parabolaCoefficients(a->value, b->value, t->value, a->rate, b->rate, t->rate, t_b), lo, hi);
  if (hi <= lo) return lo;
  // Coarse grid, then golden-section search in the best cell's neighbourhood.
  int best = 0;
  double best_value = std::numeric_limits<double>::infinity();
  for (int k = 0; k < kGridPoints; ++k) {
    const double v = value(lo + (hi - lo) * k / (kGridPoints - 1));
    if (v < best_value) {
      best_value = v;
      best = k;
    }
  }
  const double step = (hi - lo) / (kGridPoints - 1);
  double x0 = std::max(lo, lo + (best - 1) * step), x3 = std::min(hi, lo + (best + 1) * step);
  const double r = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = x3 - r * (x3 - x0), x2 = x0 + r * (x3 - x0);
  double f1 = value(x1), f2 = value(x2);
  for (int i = 0; i < kGoldenIterations; ++i) {
    if (f1 < f2) {
      x3 = x2;
      x2 = x1;
      f2 = f1;
      x1 = x3 - r * (x3 - x0);
      f1 = value(x1);
    } else {
      x0 = x1;
      x1 = x2;
      f1 = f2;
      x2 = x0 + r * (x3 - x0);
      f2 = value(x2);
    }
  }
  const double s = f1 < f2 ? x1 : x2;
  return value(s) <= best_value ? s : lo + best * step;
}

double SegmentCriterion::row(double s, double delta, Eigen::Matrix<double, 1, kDof>& E, double& g) const {
  const Eigen::Vector2d dv = d(s), dd = dRate(s);
  const Eigen::Matrix<double, 2, kDof> Jd = (a->J - t->J) + s * (b->J - a->J);
  const Eigen::Vector2d drift = (a->drift - t->drift) + s * (b->drift - a->drift);
  const double n = std::max(dv.norm(), kTinyDistance);
  const double rate_norm = std::sqrt(dd.squaredNorm() + kRateSmoothing * kRateSmoothing);
  // dF/dt = w^T d'' + rest, with d'' = Jd qdd + drift.
  const Eigen::Vector2d w = t_b * dv - t_b * rho_p * dd / rate_norm;
  const double n_rate = dv.dot(dd) / n;  // d|d|/dt
  double F, rest;
  if (n < knee()) {
    const DistanceTerm term = distanceTerm(n);
    F = term.value + t_b * dv.dot(dd) - t_b * rho_p * rate_norm;
    rest = term.slope * n_rate + t_b * dd.squaredNorm();
  } else {  // distanceTerm() written out, as in value()
    const double shrunk = n - rho_p;
    F = shrunk * shrunk + t_b * dv.dot(dd) - t_b * rho_p * rate_norm - t_b * rho_v * (n + rho_p);
    rest = 2.0 * shrunk * n_rate + t_b * dd.squaredNorm() - t_b * rho_v * n_rate;
  }
  E = w.transpose() * Jd;
  g = -delta * F - rest - w.dot(drift);
  return F;
}

void OccluderProjection::begin() {
  count_ = 0;
  min_depth_ = std::numeric_limits<double>::infinity();
  max_depth_ = -std::numeric_limits<double>::infinity();
}

void OccluderProjection::add(const DualArmModel& model, const CameraIntrinsics& camera,
                             const Eigen::Vector3d& cP, const Eigen::Vector3d& b_velocity,
                             const Eigen::Vector3d& b_acceleration) {
  if (count_ == kMaxProjectedOccluderPoints) return;
  Point& p = points_[count_];
  p.cP = cP;
  p.motion = imagePointMotion(model, camera, cP, PointCarrier::world, b_velocity, b_acceleration, &p.depth);
  pixels_[count_] = p.motion.value;
  min_depth_ = std::min(min_depth_, cP.z());
  max_depth_ = std::max(max_depth_, cP.z());
  ++count_;
}

void OccluderProjection::finish() {
  hull_size_ = convexHull(pixels_.data(), count_, hull_.data(), scratch_.data());
  box_min_ = Eigen::Vector2d::Constant(INFINITY);
  box_max_ = Eigen::Vector2d::Constant(-INFINITY);
  for (int i = 0; i < hull_size_; ++i) {
    box_min_ = box_min_.cwiseMin(pixels_[hull_[i]]);
    box_max_ = box_max_.cwiseMax(pixels_[hull_[i]]);
  }
  moments_ready_ = false;
}

void OccluderProjection::computeMoments() const {
  for (int i = 0; i < hull_size_; ++i)
    hull_motions_[i] = points_[hull_[i]].motion;
  area_ = hull_size_ >= 3 ? polygonArea(hull_motions_.data(), hull_size_) : ScalarMotion();
  centroid_ = hull_size_ >= 1 ? polygonCentroid(hull_motions_.data(), hull_size_) : PointMotion();
  moments_ready_ = true;
}

void OccluderProjection::update(const DualArmModel& model, const CameraIntrinsics& camera,
                                const Eigen::Vector3d* b_vertices, int count,
                                const Eigen::Vector3d& b_velocity, const Eigen::Vector3d& b_acceleration,
                                double z_near) {
  std::array<Eigen::Vector3d, kMaxOccluderVertices> cV;
  toCamera(model, b_vertices, count, cV);
  // The vertices' motions in space, once each, when some lie behind z_near (their crossings need them).
  std::array<SpaceMotion, kMaxOccluderVertices> space;
  for (int i = 0; i < count; ++i)
    if (cV[i].z() < z_near) {
      for (int k = 0; k < count; ++k)
        space[k] = cameraFrameMotion(model, cV[k], b_velocity, b_acceleration);
      break;
    }
  begin();
  forEachVisiblePoint(cV.data(), count, z_near, [&](const Eigen::Vector3d& P, int front, int back) {
    if (back < 0)
      add(model, camera, P, b_velocity, b_acceleration);
    else
      addCrossing(P, nearPlaneCrossingMotion(camera, cV[front], space[front], cV[back], space[back], z_near));
  });
  finish();
}

void OccluderProjection::toCamera(const DualArmModel& model, const Eigen::Vector3d* b_vertices, int count,
                                  std::array<Eigen::Vector3d, kMaxOccluderVertices>& cV) {
  if (count > kMaxOccluderVertices)
    throw std::length_error("occluder with " + std::to_string(count) + " vertices (at most " +
                            std::to_string(kMaxOccluderVertices) + ")");
  const Eigen::Isometry3d cMb = model.bMc().inverse();
  for (int i = 0; i < count; ++i)
    cV[i] = cMb * b_vertices[i];
}

void OccluderProjection::updatePositions(const DualArmModel& model, const CameraIntrinsics& camera,
                                         const Eigen::Vector3d* b_vertices, int count, double z_near) {
  std::array<Eigen::Vector3d, kMaxOccluderVertices> cV;
  toCamera(model, b_vertices, count, cV);
  begin();
  forEachVisiblePoint(cV.data(), count, z_near, [&](const Eigen::Vector3d& P, int, int) {
    if (count_ == kMaxProjectedOccluderPoints) return;
    Point& p = points_[count_];
    p.cP = P;
    p.motion = PointMotion();
    p.motion.value = camera.toPixel(P.head<2>() / P.z());
    p.depth = ScalarMotion();
    p.depth.value(0) = P.z();
    pixels_[count_++] = p.motion.value;
    min_depth_ = std::min(min_depth_, P.z());
    max_depth_ = std::max(max_depth_, P.z());
  });
  finish();
}

template <class Visit>
void OccluderProjection::forEachVisiblePoint(const Eigen::Vector3d* cV, int count, double z_near,
                                             Visit visit) {
  int in_front = 0;
  for (int i = 0; i < count; ++i)
    if (cV[i].z() >= z_near) {
      visit(cV[i], i, -1);
      ++in_front;
    }
  // Where part of the (convex) occluder is behind the near plane, the crossings of every front-to-back
  // vertex pair with the plane bound its visible part.
  if (in_front < count)
    for (int i = 0; i < count; ++i)
      for (int j = 0; j < count; ++j)
        if (cV[i].z() >= z_near && cV[j].z() < z_near) {
          const double sigma = (cV[i].z() - z_near) / (cV[i].z() - cV[j].z());
          visit(cV[i] + sigma * (cV[j] - cV[i]), i, j);
        }
}

void OccluderProjection::updateFromImage(const DualArmModel& model, const CameraIntrinsics& camera,
                                         const Eigen::Vector2d* uv, const double* depth, int count,
                                         const Eigen::Vector3d& b_velocity,
                                         const Eigen::Vector3d& b_acceleration, double z_near) {
  begin();
  for (int i = 0; i < count; ++i) {
    if (!(depth[i] >= z_near) || !uv[i].allFinite()) continue;
    const Eigen::Vector2d xy = camera.toNormalized(uv[i]);
    add(model, camera, Eigen::Vector3d(xy.x() * depth[i], xy.y() * depth[i], depth[i]), b_velocity,
        b_acceleration);
  }
  finish();
}

void OccluderProjection::addCrossing(const Eigen::Vector3d& cP, const PointMotion& motion) {
  ScalarMotion depth;
  depth.value(0) = cP.z();
  addWithMotion(cP, motion, depth);
}

void OccluderProjection::addWithMotion(const Eigen::Vector3d& cP, const PointMotion& motion,
                                       const ScalarMotion& depth) {
  if (count_ == kMaxProjectedOccluderPoints) return;
  points_[count_].cP = cP;
  points_[count_].motion = motion;
  points_[count_].depth = depth;
  pixels_[count_] = motion.value;
  min_depth_ = std::min(min_depth_, cP.z());
  max_depth_ = std::max(max_depth_, cP.z());
  ++count_;
}

void OccluderProjection::updateFromMotions(const CameraIntrinsics& camera, const Eigen::Vector3d* cP,
                                           const PointMotion* motions, const ScalarMotion* depths,
                                           const SpaceMotion* space, int count, double z_near) {
  if (count > kMaxOccluderVertices)
    throw std::length_error("occluder with " + std::to_string(count) + " vertices (at most " +
                            std::to_string(kMaxOccluderVertices) + ")");
  begin();
  forEachVisiblePoint(cP, count, z_near, [&](const Eigen::Vector3d& P, int front, int back) {
    if (back < 0) {
      addWithMotion(P, motions[front], depths[front]);
      return;
    }
    if (!space)
      throw std::logic_error(
          "OccluderProjection::updateFromMotions: a vertex behind the near plane and no "
          "space motions for its crossings");
    addCrossing(P, nearPlaneCrossingMotion(camera, cP[front], space[front], cP[back], space[back], z_near));
  });
  finish();
}

PointMotion nearPlaneCrossingMotion(const CameraIntrinsics& camera, const Eigen::Vector3d& a,
                                    const SpaceMotion& ma, const Eigen::Vector3d& b, const SpaceMotion& mb,
                                    double z_near) {
  // C = a + sigma (b - a) with C_z = z_near at all times: sigma w = a_z - z_near, w = a_z - b_z > 0.
  // Differentiating twice: sigma' = (a_z' - sigma w') / w and
  // sigma'' = ((1 - sigma) a_z'' + sigma b_z'' - 2 sigma' w') / w, so with M, D the blend of the ends'
  // (1 - sigma) a'' + sigma b'' = M qdd + D:
  // C'' = M qdd + D + Delta sigma'' + 2 sigma' Delta' (whose z part vanishes). The image point is
  // C_xy / z_near: linear in C.
  const Eigen::Vector3d delta = b - a, delta_rate = mb.velocity - ma.velocity;
  const double w = a.z() - b.z(), w_rate = -delta_rate.z();
  const double sigma = (a.z() - z_near) / w;
  const double sigma_rate = (ma.velocity.z() - sigma * w_rate) / w;
  const Eigen::Vector3d C = a + sigma * delta;
  const Eigen::Vector3d C_rate = ma.velocity + sigma * delta_rate + sigma_rate * delta;
  Eigen::Matrix<double, 3, kDof> J = ma.J + sigma * (mb.J - ma.J);
  Eigen::Vector3d drift = ma.drift + sigma * (mb.drift - ma.drift);
  const Eigen::Matrix<double, 1, kDof> sigma_J = J.row(2) / w;
  const double sigma_drift = (drift.z() - 2.0 * sigma_rate * w_rate) / w;
  J += delta * sigma_J;
  drift += delta * sigma_drift + 2.0 * sigma_rate * delta_rate;
  PointMotion m;
  m.value = camera.toPixel(C.head<2>() / z_near);
  const Eigen::Vector2d scale(camera.px / z_near, camera.py / z_near);
  m.rate = scale.cwiseProduct(C_rate.head<2>());
  m.J = scale.asDiagonal() * J.topRows<2>();
  m.drift = scale.cwiseProduct(drift.head<2>());
  return m;
}

double OccluderProjection::frontDepth(const Eigen::Vector2d& xy) const {
  // Moeller-Trumbore on every triangle of points; the ray is t d with d = (x, y, 1), so t is the depth.
  const Eigen::Vector3d d(xy.x(), xy.y(), 1.0);
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < count_; ++i)
    for (int j = i + 1; j < count_; ++j)
      for (int k = j + 1; k < count_; ++k) {
        const Eigen::Vector3d& a = points_[i].cP;
        const Eigen::Vector3d e1 = points_[j].cP - a, e2 = points_[k].cP - a;
        const Eigen::Vector3d p = d.cross(e2);
        const double det = e1.dot(p);
        if (std::abs(det) < 1e-12 * e1.norm() * e2.norm()) continue;  // degenerate or edge-on
        const Eigen::Vector3d s = -a;
        const double u = s.dot(p) / det;
        if (u < -1e-9 || u > 1 + 1e-9) continue;
        const Eigen::Vector3d q = s.cross(e1);
        const double v = d.dot(q) / det;
        if (v < -1e-9 || u + v > 1 + 1e-9) continue;
        const double t = e2.dot(q) / det;
        if (t > 0) best = std::min(best, t);
      }
  return best;
}

namespace {

/// Is p inside the counter-clockwise convex polygon of n vertices vertex(0..n-1), or on its boundary within
/// kBoundaryTolerance? Also the signed distance to the boundary (negative inside; +inf below 3 vertices).
template <class Vertex>
bool convexContains(int n, Vertex vertex, const Eigen::Vector2d& p, double* signed_distance) {
  if (n < 3) {
    if (signed_distance) *signed_distance = std::numeric_limits<double>::infinity();
    return false;
  }
  bool inside = true;
  double nearest = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = vertex(i);
    const Eigen::Vector2d& b = vertex((i + 1) % n);
    const Eigen::Vector2d e = b - a;
    // The interior is on the left: cross(e, p - a) >= 0.
    const double cross = e.x() * (p - a).y() - e.y() * (p - a).x();
    if (cross < -kBoundaryTolerance * e.norm()) inside = false;
    nearest = std::min(nearest, distanceToSegment(p, a, b));
  }
  if (signed_distance) *signed_distance = inside ? -nearest : nearest;
  return inside;
}

}  // namespace

bool OccluderProjection::contains(const Eigen::Vector2d& p, double* signed_distance) const {
  return convexContains(
      hull_size_, [this](int i) -> const Eigen::Vector2d& { return pixels_[hull_[i]]; }, p, signed_distance);
}

bool polygonContains(const PointMotion* const* v, int n, const Eigen::Vector2d& p, double* signed_distance) {
  return convexContains(
      n, [v](int i) -> const Eigen::Vector2d& { return v[i]->value; }, p, signed_distance);
}

namespace {

/// The image parameter of the crossing of segment a -> b with the plane at depth z, from the three depths
/// x = (a_z, b_z, z) with a_z < z < b_z: the crossing is the 3D point of depth z on the segment, and its
/// image point is p_a + s (p_b - p_a) with s = b_z (z - a_z) / (z (b_z - a_z)) exactly (perspective keeps
/// lines but not ratios). With its gradient and Hessian in x, so that the crossing's image motion can follow
/// the plane and the ends as they move.
struct CrossingParameter {
  double s = 0.0;
  Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
  Eigen::Matrix3d hessian = Eigen::Matrix3d::Zero();
};

CrossingParameter crossingParameter(double a, double b, double z) {
  // s = u v with u = b / (b - a), v = 1 - a / z.
  const double D = b - a, D2 = D * D, D3 = D2 * D;
  const double u = b / D, v = 1.0 - a / z;
  const Eigen::Vector3d gu(b / D2, -a / D2, 0.0), gv(-1.0 / z, 0.0, a / (z * z));
  Eigen::Matrix3d Hu = Eigen::Matrix3d::Zero(), Hv = Eigen::Matrix3d::Zero();
  Hu(0, 0) = 2.0 * b / D3;
  Hu(0, 1) = Hu(1, 0) = -(a + b) / D3;
  Hu(1, 1) = 2.0 * a / D3;
  Hv(0, 2) = Hv(2, 0) = 1.0 / (z * z);
  Hv(2, 2) = -2.0 * a / (z * z * z);
  CrossingParameter c;
  c.s = u * v;
  c.gradient = v * gu + u * gv;
  c.hessian = v * Hu + u * Hv + gu * gv.transpose() + gv * gu.transpose();
  return c;
}

}  // namespace

PointMotion cutCrossingMotion(const PointMotion& a, const ScalarMotion& a_depth, const PointMotion& b,
                              const ScalarMotion& b_depth, const ScalarMotion& z) {
  const CrossingParameter c = crossingParameter(a_depth.value(0), b_depth.value(0), z.value(0));
  const Eigen::Vector3d x_rate(a_depth.rate(0), b_depth.rate(0), z.rate(0));
  const double s_rate = c.gradient.dot(x_rate);
  const Eigen::Matrix<double, 1, kDof> s_J =
      c.gradient(0) * a_depth.J + c.gradient(1) * b_depth.J + c.gradient(2) * z.J;
  const double s_drift = c.gradient(0) * a_depth.drift(0) + c.gradient(1) * b_depth.drift(0) +
                         c.gradient(2) * z.drift(0) + x_rate.dot(c.hessian * x_rate);
  // p = p_a + s (p_b - p_a): p'' = p_a'' + s Delta'' + 2 s' Delta' + s'' Delta.
  const Eigen::Vector2d delta = b.value - a.value, delta_rate = b.rate - a.rate;
  PointMotion m;
  m.value = a.value + c.s * delta;
  m.rate = a.rate + c.s * delta_rate + s_rate * delta;
  m.J = a.J + c.s * (b.J - a.J) + delta * s_J;
  m.drift = a.drift + c.s * (b.drift - a.drift) + 2.0 * s_rate * delta_rate + s_drift * delta;
  return m;
}

bool OccluderCut::build(const OccluderProjection& occ, const ScalarMotion& z, bool exact_motion) {
  hull_size_ = 0;
  const int n = occ.pointCount();
  if (n > kMaxOccluderVertices) return false;
  const double depth = z.value(0);
  int count = 0;
  for (int i = 0; i < n; ++i) {
    const OccluderProjection::Point& a = occ.point(i);
    if (a.cP.z() >= depth) continue;
    motions_[count] = a.motion;
    pixels_[count++] = a.motion.value;
    for (int j = 0; j < n; ++j) {
      const OccluderProjection::Point& b = occ.point(j);
      if (b.cP.z() <= depth) continue;
      PointMotion& m = motions_[count];
      if (exact_motion) {
        m = cutCrossingMotion(a.motion, a.depth, b.motion, b.depth, z);
      } else {
        // Where a -> b reaches depth z, and its parameter on the image segment (perspective keeps lines).
        const double sigma = (depth - a.cP.z()) / (b.cP.z() - a.cP.z());
        const Eigen::Vector3d P = a.cP + sigma * (b.cP - a.cP);
        const double s =
            nearestOnSegment(P.head<2>() / P.z(), a.cP.head<2>() / a.cP.z(), b.cP.head<2>() / b.cP.z());
        m.value = a.motion.value + s * (b.motion.value - a.motion.value);
        m.rate = a.motion.rate + s * (b.motion.rate - a.motion.rate);
        m.J = a.motion.J + s * (b.motion.J - a.motion.J);
        m.drift = a.motion.drift + s * (b.motion.drift - a.motion.drift);
      }
      pixels_[count++] = m.value;
    }
  }
  if (count == 0) return false;
  hull_size_ = convexHull(pixels_.data(), count, hull_.data(), scratch_.data());
  return true;
}

}  // namespace clearview
