#pragma once
/// \file stall.h
/// The one definition of an operator left waiting (issue 28), shared by the controller's release of its
/// image tasks (servo) and the run's figures (app/run_metrics.h).

#include <Eigen/Core>

namespace clearview {

inline constexpr double kStallMinCommand = 0.01;    ///< m/s: slower commands never stall
inline constexpr double kStallSlowFraction = 0.25;  ///< of the commanded speed, along the command

/// The operator commands at least kStallMinCommand and the TCP moves along the command at under
/// kStallSlowFraction of it (both velocities in one frame, m/s).
inline bool operatorStalled(const Eigen::Vector3d& command, const Eigen::Vector3d& tcp) {
  const double speed = command.norm();
  return speed >= kStallMinCommand && tcp.dot(command) / speed < kStallSlowFraction * speed;
}

}  // namespace clearview
