#include "teleop/falcon_kinematics.h"

#include <Eigen/LU>

#include <cmath>

namespace clearview {
namespace {

// The mechanism's measurements (m), Stamper's names.
constexpr double a = 0.060;     // upper arm: motor axis to knee
constexpr double b = 0.1025;    // parallelogram's long side
constexpr double c = 0.01443;   // lower joint to the grip's centre, along u
constexpr double d = 0.01125;   // lower joint offset
constexpr double e = 0.01125;   // knee joint offset
constexpr double f = -0.025;    // lower joint to the grip's centre, along v
constexpr double r = 0.040;     // device origin to the leg's base, along u
constexpr double s = -0.02309;  // device origin to the leg's base, along v
constexpr double kPi = 3.14159265358979323846;
// The legs' directions about z: 90, -30 and -150 deg, each turned by 15 deg.
constexpr double kLegAngle[3] = {105.0 * kPi / 180.0, -15.0 * kPi / 180.0, -135.0 * kPi / 180.0};
// Degrees of leg angle per encoder count: (pi 14.25 mm / (320 x 4)) of drum travel per count, over the
// drum's pi 110 mm / 360 deg.
constexpr double kDegPerCount = (kPi * 0.01425 / (320.0 * 4.0)) / (kPi * 0.110 / 360.0);
constexpr double kAngleAtZero = 35.0;

/// The grip's point in leg i's frame.
Eigen::Vector3d legPoint(const Eigen::Vector3d& p, int i) {
  const double cp = std::cos(kLegAngle[i]), sp = std::sin(kLegAngle[i]);
  return {cp * p.x() + sp * p.y() - r, -sp * p.x() + cp * p.y() - s, p.z()};
}

/// sqrt(b^2 - (v + f)^2): the parallelogram's extent in the u-w plane; false beyond its reach along v.
bool lean(double v, double& extent) {
  const double q = b * b - (v + f) * (v + f);
  if (!(q > 0)) return false;
  extent = std::sqrt(q);
  return true;
}

}  // namespace

double FalconKinematics::encoderToAngle(int count) {
  return (kDegPerCount * count + kAngleAtZero) * kPi / 180.0;
}

long FalconKinematics::angleToEncoder(double theta) {
  return std::lround((theta * 180.0 / kPi - kAngleAtZero) / kDegPerCount);
}

Eigen::Vector3d FalconKinematics::constraints(const Eigen::Vector3d& p, const Eigen::Vector3d& theta) {
  Eigen::Vector3d g;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d l = legPoint(p, i);
    double extent = 0;
    if (!lean(l.y(), extent)) extent = 0;  // out of reach: the residual stays large and finite
    const double L = d + e + extent;
    g[i] =
        std::pow(l.x() + c - a * std::cos(theta[i]), 2) + std::pow(l.z() - a * std::sin(theta[i]), 2) - L * L;
  }
  return g;
}

bool FalconKinematics::inverse(const Eigen::Vector3d& p, Eigen::Vector3d& theta) {
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d l = legPoint(p, i);
    double extent = 0;
    if (!lean(l.y(), extent)) return false;
    const double L = d + e + extent;
    // g_i = 0 as (u + c) cos(theta) + w sin(theta) = K / (2a) = R cos(theta - alpha).
    const double U = l.x() + c, W = l.z();
    const double K = U * U + W * W + a * a - L * L;
    const double R = std::hypot(U, W);
    const double cosine = K / (2.0 * a * R);
    if (!(R > 0) || std::abs(cosine) > 1.0) return false;
    theta[i] = std::atan2(W, U) - std::acos(cosine);  // the elbow-out root (35 deg at (0, 0, 0.1345))
  }
  return true;
}

namespace {

/// dg/dp (rows: legs) and dg_i/dtheta_i at (p, theta); false beyond the parallelogram's reach.
bool partials(const Eigen::Vector3d& p, const Eigen::Vector3d& theta, Eigen::Matrix3d& G,
              Eigen::Vector3d& gt) {
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d l = legPoint(p, i);
    double extent = 0;
    if (!lean(l.y(), extent)) return false;
    const double L = d + e + extent;
    const double du = 2.0 * (l.x() + c - a * std::cos(theta[i]));
    const double dw = 2.0 * (l.z() - a * std::sin(theta[i]));
    const double dv = 2.0 * L * (l.y() + f) / extent;  // -2 L dL/dv
    const double cp = std::cos(kLegAngle[i]), sp = std::sin(kLegAngle[i]);
    G.row(i) << du * cp - dv * sp, du * sp + dv * cp, dw;
    gt[i] = du * a * std::sin(theta[i]) - dw * a * std::cos(theta[i]);
  }
  return true;
}

}  // namespace

bool FalconKinematics::forward(const Eigen::Vector3d& theta, const Eigen::Vector3d& seed,
                               Eigen::Vector3d& p) {
  p = seed;
  Eigen::Matrix3d G;
  Eigen::Vector3d gt;
  for (int iteration = 0; iteration < 30; ++iteration) {
    if (!partials(p, theta, G, gt)) p = Eigen::Vector3d(0, 0, 0.1345);  // left the reach: start again
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(G);
    if (!lu.isInvertible()) return false;
    Eigen::Vector3d step = lu.solve(constraints(p, theta));
    const double n = step.norm();
    if (n > 0.02) step *= 0.02 / n;  // at most 2 cm a step: Newton stays in the basin it started in
    p -= step;
    if (n < 1e-9) return true;
  }
  return false;
}

bool FalconKinematics::jacobian(const Eigen::Vector3d& p, const Eigen::Vector3d& theta, Eigen::Matrix3d& J) {
  Eigen::Matrix3d G;
  Eigen::Vector3d gt;
  if (!partials(p, theta, G, gt)) return false;
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(G);
  if (!lu.isInvertible()) return false;
  J = -lu.solve(Eigen::Matrix3d(gt.asDiagonal()));
  return true;
}

}  // namespace clearview
