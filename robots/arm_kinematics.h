#pragma once
/// \file arm_kinematics.h
/// Forward kinematics, geometric Jacobians and drift terms of one 7-joint revolute arm.

#include "robots/robot_description.h"

#include <Eigen/Geometry>

#include <array>

namespace clearview {

/// Frames and velocities of one arm at a joint state (q, qd), all in the robot base frame b.
struct ArmFrames {
  std::array<Eigen::Isometry3d, kArmDof> bMj;  ///< frame of joint i after its rotation (the frame of link i)
  Eigen::Matrix<double, 3, kArmDof> axis;      ///< z_i: joint axis in b
  Eigen::Matrix<double, 3, kArmDof> origin;    ///< p_i: joint frame origin in b
  Eigen::Matrix<double, 3, kArmDof> omega;     ///< angular velocity of link i in b
  Eigen::Matrix<double, 3, kArmDof> origin_velocity;  ///< linear velocity of p_i in b
  /// The accelerations at zero joint acceleration (the drift's parts): of p_i, and link i's angular one.
  Eigen::Matrix<double, 3, kArmDof> origin_bias, angular_bias;
};

/// A fixed frame on an arm's last link.
enum class ArmTip { tool0, tcp, camera };

/// Kinematics of one arm as described by an ArmDescription. All methods are allocation-free.
///
/// The geometric Jacobian at a point p maps joint velocities to the twist [v_p; omega] in b:
/// \f$ J_i = [z_i \times (p - p_i); z_i] \f$. The drift term is \f$ \dot{J}\dot{q} \f$, the twist's
/// acceleration when \f$ \ddot{q} = 0 \f$. compute() carries it down the chain once per state (the
/// recursive Newton-Euler's forward pass without the joint accelerations): link i's angular acceleration
/// \f$ \alpha_i = \alpha_{i-1} + \omega_{i-1} \times z_i \dot{q}_i \f$ and its origin's
/// \f$ a_i = a_{i-1} + \alpha_{i-1} \times d + \omega_{i-1} \times (\omega_{i-1} \times d) \f$,
/// \f$ d = p_i - p_{i-1} \f$; a point p of link L then has
/// \f$ [a_L + \alpha_L \times r + \omega_L \times (\omega_L \times r); \alpha_L] \f$, \f$ r = p - p_L \f$
/// (constant time per point; the sum over the joints, \f$ \sum_i \dot{q}_i [\dot{z}_i \times (p - p_i) +
/// z_i \times (\dot{p} - \dot{p}_i); \dot{z}_i] \f$, cost a loop per point, and the collision rows ask
/// for two points per row).
class ArmKinematics {
 public:
  explicit ArmKinematics(const ArmDescription& description);

  const ArmDescription& description() const { return description_; }
  bool hasCamera() const { return description_.lMc.has_value(); }

  /// Computes every joint frame and the link velocities at (q, qd).
  void compute(const ArmVector& q, const ArmVector& qd, ArmFrames& frames) const;

  /// Pose of a tip frame in b (throws std::logic_error for the camera of an arm without camera).
  Eigen::Isometry3d tipPose(const ArmFrames& frames, ArmTip tip) const;
  /// Fixed pose of a tip frame in the last joint's frame.
  const Eigen::Isometry3d& lastLinkToTip(ArmTip tip) const;

  /// Geometric Jacobian (base frame, linear rows first) of a point p (in b) rigidly attached to link `link`
  /// (chain index: the link moved by joint link; the last by default). Columns beyond `link` are zero.
  void jacobian(const ArmFrames& frames, const Eigen::Vector3d& p, ArmJacobian& J,
                int link = kArmDof - 1) const;
  /// \f$ \dot{J}\dot{q} \f$ of the same point (linear first), from the accelerations stored in `frames`.
  Vector6d drift(const ArmFrames& frames, const Eigen::Vector3d& p, int link = kArmDof - 1) const;

 private:
  ArmDescription description_;
};

}  // namespace clearview
