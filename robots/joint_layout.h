#pragma once
/// \file joint_layout.h
/// The joint-space layout used everywhere in clearview, defined once.
///
/// A dual-arm joint vector \f$ q \in R^{14} \f$ stacks the camera arm's 7 joints first, then the tool
/// (teleoperated) arm's 7 joints, each in kinematic chain order. Which physical arm (left/right) plays which
/// role is configuration (see RobotDescription); only the model loader and hardware drivers speak left/right.

#include <Eigen/Core>

#include <string>

namespace clearview {

inline constexpr int kArmDof = 7;         ///< joints per arm
inline constexpr int kDof = 2 * kArmDof;  ///< joints of the dual arm (QP variables)

using ArmVector = Eigen::Matrix<double, kArmDof, 1>;
using JointVector = Eigen::Matrix<double, kDof, 1>;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using ArmJacobian = Eigen::Matrix<double, 6, kArmDof>;  ///< rows: linear velocity (3), angular velocity (3)

/// The role an arm plays in the shared-autonomy task.
enum class ArmRole { camera = 0, tool = 1 };

/// The physical side of an arm, as the robot vendor names it.
enum class ArmSide { left = 0, right = 1 };

/// Offset of an arm's first joint in a JointVector: camera arm at 0, tool arm at kArmDof.
constexpr int offsetOf(ArmRole role) {
  return role == ArmRole::camera ? 0 : kArmDof;
}

/// The 7-joint segment of one arm inside a dual-arm vector (a writable view).
inline auto armSegment(JointVector& v, ArmRole role) {
  return v.segment<kArmDof>(offsetOf(role));
}
inline auto armSegment(const JointVector& v, ArmRole role) {
  return v.segment<kArmDof>(offsetOf(role));
}

const char* toString(ArmRole role);
const char* toString(ArmSide side);
/// Parses "left" or "right"; throws std::invalid_argument naming the value otherwise.
ArmSide parseArmSide(const std::string& text);
inline ArmSide otherSide(ArmSide side) {
  return side == ArmSide::left ? ArmSide::right : ArmSide::left;
}

}  // namespace clearview
