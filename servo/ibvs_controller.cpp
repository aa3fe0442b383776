#include "servo/ibvs_controller.h"

#include <Eigen/SVD>

#include <chrono>

namespace clearview {
namespace {

constexpr double kDamping = 1e-3;  ///< damped least squares: pinv = A^T (A A^T + k^2 I)^-1

template <int R>
Eigen::Matrix<double, kDof, R> dampedPinv(const Eigen::Matrix<double, R, kDof>& A) {
  const Eigen::Matrix<double, R, R> AAt =
      A * A.transpose() + kDamping * kDamping * Eigen::Matrix<double, R, R>::Identity();
  return A.transpose() * AAt.ldlt().solve(Eigen::Matrix<double, R, R>::Identity());
}

}  // namespace

IbvsController::IbvsController(const DualArmModel& model, const CameraIntrinsics& camera,
                               const ControllerConfig& config, double gain)
    : context_(model, camera, config), predictor_(config.command_latency_ticks), gain_(gain) {}

ControlOutput IbvsController::tick(double, const RobotState& robot, const Observation& observation,
                                   const MasterCommand& master) {
  const auto t0 = std::chrono::steady_clock::now();
  ServoContext& c = context_;
  c.model.update(robot.q, robot.qd);
  const Eigen::Isometry3d bMc_now = c.model.bMc();
  const RobotState predicted = predictor_.predict(robot, c.dt);
  c.model.update(predicted.q, predicted.qd);
  c.updateFeatures(LatencyPredictor::moveObservation(observation, c.camera, bMc_now, c.model.bMc(),
                                                     predictor_.latency() * c.dt));
  if (!started_) {
    c.memory.setup.tool_quadrant = c.features.tool_projectable ? c.quadrantOf(c.features.tool.value) : 2;
    reference_ = c.quadrantReference(c.memory.setup.tool_quadrant, c.config.tool_reference_offset);
    c.tasks.tracking.holdOrientation();
    started_ = true;
  }
  // Secondary task: the TCP twist (linear from the master in the camera frame, angular holding orientation).
  Eigen::Matrix<double, 6, kDof> J = Eigen::Matrix<double, 6, kDof>::Zero();
  J.block<6, kArmDof>(0, offsetOf(ArmRole::tool)) = c.model.tcpJacobian(ArmRole::tool);
  Vector6d x_dot;
  const Eigen::AngleAxisd err(c.model.bMtcp(ArmRole::tool).linear() *
                              c.tasks.tracking.heldOrientation().transpose());
  x_dot << c.model.bMc().linear() * (master.enabled ? master.velocity_c : Eigen::Vector3d::Zero()),
      // Velocity level: omega = -w theta_u, w the orientation task's natural frequency (kd = 2 w).
      -0.5 * c.config.orientation_gains.kd * err.angle() * err.axis();

  JointVector qd;
  if (c.features.tool_projectable) {
    const Eigen::Matrix<double, 2, kDof>& P = c.features.tool.J;
    const Eigen::Vector2d p_dot = gain_ * (reference_ - c.features.tool.value);
    const Eigen::Matrix<double, kDof, 2> Pp = dampedPinv<2>(P);
    const QpMatrix N = QpMatrix::Identity() - Pp * P;
    const Eigen::Matrix<double, 6, kDof> JN = J * N;
    qd = Pp * p_dot + N * dampedPinv<6>(JN) * (x_dot - J * Pp * p_dot);
  } else {
    qd = dampedPinv<6>(J) * x_dot;
  }

  // Respect the robot's limits: the acceleration that reaches qd, inside the joint-limit bounds.
  JointVector lb, ub;
  c.constraints.limits.bounds(lb, ub);
  const JointVector qdd = ((qd - predicted.qd) / c.dt).cwiseMax(lb).cwiseMin(ub);
  predictor_.sent(qdd);

  ControlOutput out;
  out.state = FsmStateId::approach;
  out.command.acceleration = qdd;
  out.command.velocity = predicted.qd + qdd * c.dt;
  out.command.has_acceleration = true;
  out.qp.qdd = qdd;
  out.qp.status = QpStatus::optimal;
  c.snapshot(out.features);
  out.features.tool_reference = reference_;
  out.features.goal_reference = out.features.occluder_reference = Eigen::Vector2d::Constant(NAN);
  out.qp.solve_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace clearview
