#pragma once
/// \file feature_motion.h
/// The second-order kinematics of an image-space quantity y (a point, an area, an angle...) in terms of the
/// 14 joint velocities and accelerations, the one currency of every task and constraint:
/// \f[ \dot y = J \dot q + \dot y_{ext}, \qquad \ddot y = J \ddot q + d \f]
/// where \f$ \dot y_{ext} \f$ is motion not caused by the robot (a moving object), included in `rate`.

#include "robots/joint_layout.h"

#include <Eigen/Core>

namespace clearview {

template <int R>
struct FeatureMotion {
  Eigen::Matrix<double, R, 1> value = Eigen::Matrix<double, R, 1>::Zero();  ///< y
  Eigen::Matrix<double, R, 1> rate = Eigen::Matrix<double, R, 1>::Zero();   ///< dy/dt
  Eigen::Matrix<double, R, kDof> J = Eigen::Matrix<double, R, kDof>::Zero();
  Eigen::Matrix<double, R, 1> drift = Eigen::Matrix<double, R, 1>::Zero();  ///< d2y/dt2 at zero joint accel.

  /// The predicted second derivative for a given joint acceleration.
  Eigen::Matrix<double, R, 1> acceleration(const JointVector& qdd) const { return J * qdd + drift; }
};

using ScalarMotion = FeatureMotion<1>;
using PointMotion = FeatureMotion<2>;

}  // namespace clearview
