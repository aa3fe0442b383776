#pragma once
// Shared setup for the servo tests: the YuMi model, a camera, states in which points are in view, and the
// finite-difference machinery that simulates a constant joint acceleration around a state.

#include "core/camera_intrinsics.h"
#include "core/observation.h"
#include "robots/dual_arm_model.h"
#include "robots/robot.h"

#include "../common/test_data.h"

#include <functional>
#include <random>
#include <string>

namespace clearview::test {

inline CameraIntrinsics testCamera() {
  CameraIntrinsics c;
  c.px = 615.0;
  c.py = 612.0;
  c.u0 = 312.0;
  c.v0 = 243.0;
  return c;
}

/// A random state strictly inside the limits, with moderate velocities, and a random acceleration.
struct RandomState {
  JointVector q, qd, qdd;
};

inline RandomState randomState(const DualArmModel& model, std::mt19937& rng, double speed = 0.3) {
  std::uniform_real_distribution<double> unit(0, 1), sym(-1, 1);
  RandomState s;
  for (int i = 0; i < kDof; ++i) {
    const double lo = model.lowerLimits()[i], hi = model.upperLimits()[i], m = 0.1 * (hi - lo);
    s.q[i] = lo + m + unit(rng) * (hi - lo - 2 * m);
    s.qd[i] = speed * sym(rng) * model.velocityLimits()[i];
    s.qdd[i] = 0.5 * sym(rng) * model.accelerationLimits()[i];
  }
  return s;
}

/// Evaluates f at t = 0, +-h, +-2h along q(t) = q + qd t + qdd t^2 / 2 (the model updated at each t), and
/// returns its first and second derivatives at t = 0 by five-point central differences (error O(h^4)).
template <typename V>
void differentiate(DualArmModel& model, const RandomState& s, double h, const std::function<V(double)>& f,
                   V& rate, V& acceleration) {
  auto at = [&](double t) {
    model.update(s.q + s.qd * t + 0.5 * s.qdd * t * t, s.qd + s.qdd * t);
    return f(t);
  };
  const V fm2 = at(-2 * h), fm = at(-h), f0 = at(0.0), fp = at(h), fp2 = at(2 * h);
  rate = (8.0 * (fp - fm) - (fp2 - fm2)) / (12.0 * h);
  acceleration = (16.0 * (fp + fm) - (fp2 + fm2) - 30.0 * f0) / (12.0 * h * h);
  model.update(s.q, s.qd);
}

/// A command that applies joint acceleration qdd (the simulated robot integrates it exactly).
inline JointCommand accelerationCommand(const JointVector& qdd) {
  JointCommand c;
  c.acceleration = qdd;
  c.velocity = JointVector::Zero();
  c.has_acceleration = true;
  return c;
}

template <typename A, typename B>
double relativeError(const A& a, const B& b, double floor = 1.0) {
  return (a - b).norm() / std::max(b.norm(), floor);
}

/// The scenarios' starting joints (camera arm, then tool arm): the goal and the TCP area in front of the
/// camera.
inline JointVector scenarioJoints() {
  JointVector q;
  q.head<kArmDof>() << 0.263, -0.230, 0.010, -0.035, -0.530, 1.420, 0.969;
  q.tail<kArmDof>() << -1.148, -0.736, 1.295, -0.182, 1.150, 1.272, 1.045;
  return q;
}

/// The measurement of a point at `c` in the camera frame.
inline ObservedPoint observePoint(const CameraIntrinsics& cam, const Eigen::Vector3d& c) {
  ObservedPoint p;
  p.uv = cam.toPixel({c.x() / c.z(), c.y() / c.z()});
  p.depth = c.z();
  p.valid = true;
  return p;
}

}  // namespace clearview::test
