#pragma once
/// \file latency_predictor.h
/// Command latency compensation: a command computed now is executed `latency` ticks later (the ABB path has
/// 10-20 ms), in a state that the commands still in flight will have moved. The controller therefore solves
/// its QP for the predicted state at execution time (a Smith-predictor arrangement), so that its joint-limit,
/// field-of-view and occlusion guarantees hold for the state they will act on.

#include "core/camera_intrinsics.h"
#include "core/observation.h"
#include "robots/dual_arm_model.h"
#include "robots/robot.h"

#include <vector>

namespace clearview {

class LatencyPredictor {
 public:
  explicit LatencyPredictor(int latency_ticks) : pending_(latency_ticks, JointVector::Zero()) {}
  int latency() const { return static_cast<int>(pending_.size()); }

  /// The state after the in-flight accelerations, each held for dt (exact integration).
  RobotState predict(const RobotState& measured, double dt) const;
  /// Records the acceleration just sent; returns the one the robot executes now (the oldest in flight, then
  /// dropped; at latency 0 the one just sent).
  JointVector sent(const JointVector& qdd);

  /// Re-expresses image measurements taken in the camera frame `bMc_now` in the camera frame `bMc_then`.
  static Observation moveObservation(const Observation& obs, const CameraIntrinsics& camera,
                                     const Eigen::Isometry3d& bMc_now, const Eigen::Isometry3d& bMc_then,
                                     double horizon);

 private:
  std::vector<JointVector> pending_;  // oldest first
  size_t head_ = 0;
};

}  // namespace clearview
