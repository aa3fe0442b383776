#include "servo/joint_limit_constraint.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace clearview {
namespace {

/// The share of the acceleration limit that viability counts on for stopping. Braking at the full limit is
/// then strictly stronger than assumed, so a viable state stays viable with a margin that rounding cannot
/// eat (with a share of 1 viability is invariant only with equality).
constexpr double kViabilityDecelerationShare = 0.95;

/// The largest qdd with (qd + qdd dt)^2 <= 2 a (room - qd dt - qdd dt^2 / 2), room = distance to the limit
/// ahead (>= 0), or -inf when none exists (the joint cannot stop in time whatever it does).
double viabilityBound(double qd, double room, double a, double dt) {
  // dt^2 x^2 + (2 qd dt + a dt^2) x + qd^2 - 2 a (room - qd dt) <= 0
  const double A = dt * dt, B = 2.0 * qd * dt + a * dt * dt, C = qd * qd - 2.0 * a * (room - qd * dt);
  const double disc = B * B - 4.0 * A * C;
  if (disc < 0.0) return -std::numeric_limits<double>::infinity();
  return (-B + std::sqrt(disc)) / (2.0 * A);
}

}  // namespace

JointLimitConstraint::JointLimitConstraint(const DualArmModel* model, double dt, double margin)
    : Constraint("joint_limits"), model_(model), dt_(dt), margin_(margin) {
  if (!(dt > 0)) throw std::invalid_argument("joint limit constraint: dt must be positive");
}

void JointLimitConstraint::bounds(JointVector& lower, JointVector& upper) {
  const JointVector& q = model_->q();
  const JointVector& qd = model_->qd();
  const JointVector& qmin = model_->lowerLimits();
  const JointVector& qmax = model_->upperLimits();
  const JointVector& v = model_->velocityLimits();
  const JointVector& a = model_->accelerationLimits();
  const double dt = dt_;
  crossed_ = 0;
  for (int i = 0; i < kDof; ++i) {
    const double hi_pos = qmax[i] - margin_, lo_pos = qmin[i] + margin_;
    const double a_stop = kViabilityDecelerationShare * a[i];
    double ub = std::min({a[i], (v[i] - qd[i]) / dt, 2.0 * (hi_pos - q[i] - qd[i] * dt) / (dt * dt)});
    double lb = std::max({-a[i], (-v[i] - qd[i]) / dt, 2.0 * (lo_pos - q[i] - qd[i] * dt) / (dt * dt)});
    if (std::isfinite(hi_pos))
      ub = std::min(ub, viabilityBound(qd[i], std::max(0.0, hi_pos - q[i]), a_stop, dt));
    // The lower limit is the upper one of the mirrored joint (-q).
    if (std::isfinite(lo_pos))
      lb = std::max(lb, -viabilityBound(-qd[i], std::max(0.0, q[i] - lo_pos), a_stop, dt));
    if (lb > ub) {
      ++crossed_;
      const double brake = std::clamp(-qd[i] / dt, -a[i], a[i]);
      lb = ub = brake;
    }
    lower[i] = lb;
    upper[i] = ub;
  }
}

double JointLimitConstraint::apply(QpProblem& problem) {
  JointVector lb, ub;
  bounds(lb, ub);
  problem.lower = problem.lower.cwiseMax(lb);
  problem.upper = problem.upper.cwiseMin(ub);
  const JointVector& q = model_->q();
  return std::min((q - model_->lowerLimits()).minCoeff(), (model_->upperLimits() - q).minCoeff());
}

}  // namespace clearview
