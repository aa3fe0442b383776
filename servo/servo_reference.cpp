#include "servo/servo_reference.h"

#include <algorithm>
#include <cmath>

namespace clearview {

ServoReference::ServoReference(double tolerance, int window_ticks)
    : tolerance_(tolerance), past_q_(static_cast<size_t>(window_ticks) + 1, JointVector::Zero()) {}

RobotState ServoReference::state(const RobotState& measured, const LatencyPredictor& predictor, double dt) {
  reseeded_ = false;
  gap_ = 0.0;
  const size_t n = past_q_.size();
  if (have_) {
    past_q_[past_next_] = at_feedback_.q;
    // Slot past_next_ - j holds the reference of j ticks ago: the feedback is this tick's if the robot
    // follows at once, an older one if it lags.
    gap_ = INFINITY;
    for (size_t j = 0; j < n; ++j)
      gap_ = std::min(gap_, (measured.q - past_q_[(past_next_ + n - j) % n]).cwiseAbs().maxCoeff());
    reseeded_ = !(gap_ <= tolerance_);
  }
  if (!have_ || reseeded_) {
    at_feedback_ = measured;
    have_ = true;
    for (JointVector& q : past_q_)
      q = measured.q;
  }
  at_feedback_.time = measured.time;
  return predictor.predict(at_feedback_, dt);
}

void ServoReference::executed(const JointVector& qdd, double dt) {
  // The simulated ideal servo's integration (SimulatedDualArm::step), term for term: on such a servo the
  // reference is its state to the last bit.
  for (int i = 0; i < kDof; ++i) {
    const double qd_next = at_feedback_.qd[i] + qdd[i] * dt;
    at_feedback_.q[i] = at_feedback_.q[i] + 0.5 * (at_feedback_.qd[i] + qd_next) * dt;
    at_feedback_.qd[i] = qd_next;
  }
  past_next_ = (past_next_ + 1) % past_q_.size();
}

}  // namespace clearview
