#pragma once
/// \file dual_arm_model.h
/// The dual-arm model the controller uses every tick: both arms' kinematics in the QP layout (camera arm,
/// then tool arm), with the camera and TCP quantities that the image tasks and constraints need.

#include "robots/arm_kinematics.h"

#include <array>

namespace clearview {

/// Frames, Jacobians and drift terms of both arms at one joint state. update() is allocation-free.
///
/// Names follow ViSP's frame letters: b = robot base, c = camera optical frame, t = TCP of the tool arm,
/// e = tool0 (flange). The camera Jacobian \f$ J_c^c \f$ maps the camera arm's joint velocities to the camera
/// twist expressed in the camera frame, \f$ v_c^c = [{}^cR_b v_c;\ {}^cR_b \omega_c] = J_c^c \dot{q}_c \f$;
/// its drift is \f$ \dot{J}_c^c \dot{q}_c = [{}^cR_b(a_c - \omega_c \times v_c);\ {}^cR_b \dot\omega_c]\f$
/// evaluated at \f$ \ddot{q}_c = 0 \f$, so that \f$ \dot{v}_c^c = J_c^c \ddot{q}_c + \dot{J}_c^c\dot{q}_c
/// \f$.
class DualArmModel {
 public:
  explicit DualArmModel(const RobotDescription& description);
  /// Loads a model file (see loadRobotDescription).
  static DualArmModel load(const std::string& model_file);

  const RobotDescription& description() const { return description_; }
  ArmSide sideOf(ArmRole role) const {
    return role == ArmRole::camera ? camera_side_ : otherSide(camera_side_);
  }
  ArmRole roleOf(ArmSide side) const { return side == camera_side_ ? ArmRole::camera : ArmRole::tool; }
  const ArmKinematics& arm(ArmRole role) const { return arms_[static_cast<int>(role)]; }

  /// Limits in the QP layout.
  const JointVector& lowerLimits() const { return lower_; }
  const JointVector& upperLimits() const { return upper_; }
  const JointVector& velocityLimits() const { return velocity_; }
  const JointVector& accelerationLimits() const { return acceleration_; }

  /// Recomputes everything below at (q, qd), both in the QP layout.
  void update(const JointVector& q, const JointVector& qd);

  const JointVector& q() const { return q_; }
  const JointVector& qd() const { return qd_; }
  const ArmFrames& frames(ArmRole role) const { return frames_[static_cast<int>(role)]; }
  /// Frame of chain joint i (0-based) of an arm, in b.
  const Eigen::Isometry3d& bMj(ArmRole role, int i) const { return frames(role).bMj[i]; }
  const Eigen::Isometry3d& bMe(ArmRole role) const { return bMe_[static_cast<int>(role)]; }
  const Eigen::Isometry3d& bMtcp(ArmRole role) const { return bMtcp_[static_cast<int>(role)]; }
  const Eigen::Isometry3d& bMc() const { return bMc_; }

  /// Geometric Jacobian of an arm's TCP in b (linear rows first), and its drift \f$ \dot{J}\dot{q} \f$.
  const ArmJacobian& tcpJacobian(ArmRole role) const { return tcp_jacobian_[static_cast<int>(role)]; }
  const Vector6d& tcpDrift(ArmRole role) const { return tcp_drift_[static_cast<int>(role)]; }
  /// TCP twist [v; omega] in b.
  const Vector6d& tcpVelocity(ArmRole role) const { return tcp_velocity_[static_cast<int>(role)]; }

  /// \f$ J_c^c \f$, its drift, and the camera twist \f$ v_c^c \f$ (all in the camera frame).
  const ArmJacobian& cameraJacobian() const { return camera_jacobian_; }
  const Vector6d& cameraDrift() const { return camera_drift_; }
  const Vector6d& cameraVelocity() const { return camera_velocity_; }

 private:
  RobotDescription description_;
  ArmSide camera_side_;
  std::array<ArmKinematics, 2> arms_;  // indexed by ArmRole
  JointVector lower_, upper_, velocity_, acceleration_;

  JointVector q_ = JointVector::Zero(), qd_ = JointVector::Zero();
  std::array<ArmFrames, 2> frames_;
  std::array<Eigen::Isometry3d, 2> bMe_, bMtcp_;
  Eigen::Isometry3d bMc_ = Eigen::Isometry3d::Identity();
  std::array<ArmJacobian, 2> tcp_jacobian_;
  std::array<Vector6d, 2> tcp_drift_, tcp_velocity_;
  ArmJacobian camera_jacobian_;
  Vector6d camera_drift_, camera_velocity_;
};

}  // namespace clearview
