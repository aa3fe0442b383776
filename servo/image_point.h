#pragma once
/// \file image_point.h
/// Image points (in pixels) with their second-order kinematics, for static points, points carried by the tool
/// arm's TCP (paper eq. 2) and points of objects moving with a known velocity.

#include "core/camera_intrinsics.h"
#include "robots/dual_arm_model.h"
#include "servo/feature_motion.h"

namespace clearview {

/// The cross-product matrix: skew(a) b = a x b.
inline Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d S;
  S << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return S;
}

/// Interaction matrix of a normalized image point (x, y) at depth Z, \f$ \dot{[x\ y]} = L v_c^c \f$:
/// \f[ L = \begin{bmatrix} -1/Z & 0 & x/Z & xy & -(1+x^2) & y \\ 0 & -1/Z & y/Z & 1+y^2 & -xy & -x
/// \end{bmatrix} \f]
/// the same as vpFeaturePoint::interaction() (checked in the tests), computed here without allocating.
Eigen::Matrix<double, 2, 6> pointInteractionMatrix(double x, double y, double Z);

/// How a 3D point moves, besides the camera's own motion.
enum class PointCarrier {
  world,  ///< static in the base frame, or moving with a given velocity/acceleration (object points)
  tool,   ///< the tool arm's TCP (paper eq. 2: its motion is compensated through the tool Jacobian)
};

/// The pixel point of a 3D point given in the camera frame (cP, with Z > 0), with its rate, its Jacobian
/// \f$ P = [P_{c} \; P_{t}] \f$ (eq. 2; \f$ P_{t} = 0 \f$ for world points) and drift. For world points,
/// `b_velocity` / `b_acceleration` are the point's known motion in the base frame (eq. 11's object terms).
///
/// Derivation: in the camera frame \f$ \dot P = -v - \omega \times P + {}^cR_b \dot p_b \f$, hence
/// \f$ \ddot P = -\dot v - \dot\omega \times P - \omega \times \dot P + {}^cR_b \ddot p_b
/// - \omega \times {}^cR_b \dot p_b \f$, and \f$ \ddot x = (\ddot X - x \ddot Z - 2 \dot x \dot Z)/Z \f$.
///
/// When `depth` is given it receives the point's depth Z in the camera frame with its kinematics (the Z row
/// of the same derivation), for the minimum-depth part of the visibility constraint.
PointMotion imagePointMotion(const DualArmModel& model, const CameraIntrinsics& camera,
                             const Eigen::Vector3d& cP, PointCarrier carrier,
                             const Eigen::Vector3d& b_velocity = Eigen::Vector3d::Zero(),
                             const Eigen::Vector3d& b_acceleration = Eigen::Vector3d::Zero(),
                             ScalarMotion* depth = nullptr);

/// The camera-frame velocity \f$ \dot P = -v - \omega \times P + {}^cR_b \dot p_b \f$ of a point P (camera
/// frame) moving at `b_velocity` in the base frame, and the rate (px/s) of its image point given that
/// velocity: the first-order part of imagePointMotion(), for what needs no Jacobian (a measurement carried
/// from one camera frame to the next tick).
Eigen::Vector3d cameraFrameVelocity(const DualArmModel& model, const Eigen::Vector3d& P,
                                    const Eigen::Vector3d& b_velocity);
Eigen::Vector2d imageRate(const CameraIntrinsics& camera, const Eigen::Vector3d& P,
                          const Eigen::Vector3d& Pdot);

/// A point moved by the tool arm (a point of one of its links): the linear rows of its geometric Jacobian
/// in the base frame (the tool arm's columns), its velocity and its acceleration at zero joint acceleration.
struct CarriedPoint {
  Eigen::Matrix<double, 3, kArmDof> J = Eigen::Matrix<double, 3, kArmDof>::Zero();
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d drift = Eigen::Vector3d::Zero();
};

/// imagePointMotion() for a point of a tool-arm link (cP in the camera frame).
PointMotion imagePointMotionCarried(const DualArmModel& model, const CameraIntrinsics& camera,
                                    const Eigen::Vector3d& cP, const CarriedPoint& carried,
                                    ScalarMotion* depth = nullptr);

/// A point's motion in the camera frame: its velocity, and its acceleration \f$ \ddot P = J \ddot q + drift
/// \f$ (the 3D quantities imagePointMotion() projects; for points behind or on the camera's plane, which have
/// no image: the near-plane crossings of OccluderProjection).
struct SpaceMotion {
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, kDof> J = Eigen::Matrix<double, 3, kDof>::Zero();
  Eigen::Vector3d drift = Eigen::Vector3d::Zero();
};

/// The camera-frame motion of a world point (static, or moving with the given base-frame velocity and
/// acceleration) or of a tool-arm point (`carried`), cP in the camera frame (any depth).
SpaceMotion cameraFrameMotion(const DualArmModel& model, const Eigen::Vector3d& cP,
                              const Eigen::Vector3d& b_velocity, const Eigen::Vector3d& b_acceleration);
SpaceMotion cameraFrameMotion(const DualArmModel& model, const Eigen::Vector3d& cP,
                              const CarriedPoint& carried);

/// The same for a point given in the base frame (bP), at the model's current camera pose.
PointMotion imagePointMotionOfBasePoint(const DualArmModel& model, const CameraIntrinsics& camera,
                                        const Eigen::Vector3d& bP, PointCarrier carrier,
                                        const Eigen::Vector3d& b_velocity = Eigen::Vector3d::Zero(),
                                        const Eigen::Vector3d& b_acceleration = Eigen::Vector3d::Zero());

}  // namespace clearview
