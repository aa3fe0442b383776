#pragma once
/// \file ibvs_controller.h
/// The classic baseline of the paper's eqs. (3)-(4): velocity-level IBVS on the tool point with master
/// tracking in its null space, no inequality constraints.

#include "robots/robot.h"
#include "servo/controller.h"
#include "servo/latency_predictor.h"

namespace clearview {

/// \f[ \dot q = P_t^\dagger \dot p_t^* + N_t (J N_t)^\dagger (\dot x_t^* - J P_t^\dagger \dot p_t^*),\quad
///     \dot p_t^* = k_p (p_t^* - p_t) \f]
/// with \f$ P_t \f$ of eq. (2), J the tool arm's TCP Jacobian (linear velocity from the master, angular
/// velocity holding the orientation) and damped pseudo-inverses. The tool reference is S_S's quadrant rule.
/// Its joint velocity command is only made to respect the robot's limits (through the same joint-limit
/// bounds as the QP), so that the comparison is about occlusions, not about crashing into limits.
class IbvsController final : public ServoController {
 public:
  IbvsController(const DualArmModel& model, const CameraIntrinsics& camera, const ControllerConfig& config,
                 double gain = 1.5);
  ControlOutput tick(double t, const RobotState& robot, const Observation& observation,
                     const MasterCommand& master) override;
  const ServoContext& context() const { return context_; }

 private:
  ServoContext context_;
  LatencyPredictor predictor_;
  double gain_;
  bool started_ = false;
  Eigen::Vector2d reference_ = Eigen::Vector2d::Zero();
};

}  // namespace clearview
