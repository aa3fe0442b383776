#pragma once
/// \file servo_reference.h
/// The state the robot has been told to be in: the QP's accelerations integrated from the controller's own
/// reference, not from the joint feedback. The controller solves each tick's QP from it (moved on by the
/// commands in flight, as LatencyPredictor moves the feedback) and sends its velocity + qdd dt, so that
/// successive commands differ by exactly the QP's qdd dt: a servo that follows its velocity reference through
/// a lag (any real one) then never needs more than the bounds the QP kept (a first-order filter of a signal
/// of bounded slope has the same bound on its slope) and ends where the reference ends. Solved from the
/// feedback instead, a lagged servo's velocity is behind the one the controller assumed, each command jumps
/// by the gap, and the servo is asked accelerations past its limits (docs/calibration.md).
///
/// The reference kept here is the one the feedback should show now: the commands up to `latency` ticks ago,
/// integrated as the simulated ideal servo integrates them, so that on such a servo it is the feedback to the
/// last bit and nothing changes. A lagged servo trails it: its feedback is where the reference was a little
/// earlier. When the feedback is farther than a tolerance from every reference of a window of ticks, the
/// robot is not following (a clamp, a fault, an arm held), and the reference is taken again from the
/// feedback.

#include "robots/robot.h"
#include "servo/latency_predictor.h"

#include <vector>

namespace clearview {

class ServoReference {
 public:
  /// `tolerance`: rad, the largest gap between a joint's feedback and the reference before a re-seed;
  /// `window_ticks`: how far back the feedback may trail the reference (a servo's lag).
  ServoReference(double tolerance, int window_ticks);

  /// The state this tick's command will be executed in: the reference moved on by `predictor`'s commands
  /// in flight (call once per tick, before executed()).
  RobotState state(const RobotState& measured, const LatencyPredictor& predictor, double dt);
  /// The acceleration the robot executes this tick (LatencyPredictor::sent's) moves the reference on, held
  /// for dt.
  void executed(const JointVector& qdd, double dt);

  /// Whether this tick's state() took the reference again from the feedback (the first tick aside).
  bool reseeded() const { return reseeded_; }
  /// This tick's gap (rad): the largest joint difference between the feedback and the nearest of the
  /// references it may trail.
  double gap() const { return gap_; }

 private:
  double tolerance_;
  bool have_ = false;
  bool reseeded_ = false;
  double gap_ = 0.0;
  RobotState at_feedback_;           ///< the reference the feedback should show now
  std::vector<JointVector> past_q_;  ///< at_feedback_'s q of the last window + 1 ticks, a ring
  size_t past_next_ = 0;             ///< the ring slot of this tick's
};

}  // namespace clearview
