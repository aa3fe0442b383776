#pragma once
/// \file robot.h
/// The interface every dual-arm robot implements: the simulator and the ABB EGM driver.

#include "robots/joint_layout.h"

#include <map>
#include <string>
#include <vector>

namespace clearview {

/// A timestamped joint state of both arms, in the QP layout (camera arm, then tool arm; chain order; rad,
/// rad/s).
struct RobotState {
  double time = 0.0;  ///< s, on the clock of whoever produced the state
  JointVector q = JointVector::Zero();
  JointVector qd = JointVector::Zero();
};

/// A joint command for both arms: a velocity reference, optionally with the acceleration that produced it.
struct JointCommand {
  JointVector velocity = JointVector::Zero();      ///< rad/s
  JointVector acceleration = JointVector::Zero();  ///< rad/s^2, meaningful when has_acceleration
  bool has_acceleration = false;
};

enum class FaultKind {
  position_limit,      ///< a joint reached a position limit (it was stopped there)
  velocity_limit,      ///< a joint would have exceeded its velocity limit (clamped)
  acceleration_limit,  ///< the command asked for more than the acceleration limit (clamped)
  invalid_command,     ///< the command held NaN or infinity (ignored; the robot brakes)
  communication,       ///< the link to the robot failed (driver-specific detail in the message)
};

const char* toString(FaultKind kind);

/// One fault event. `joint` is the chain index (0..6) within `role`'s arm, or -1 when no joint is concerned.
struct Fault {
  double time = 0.0;
  FaultKind kind = FaultKind::communication;
  ArmRole role = ArmRole::camera;
  int joint = -1;
  double value = 0.0;  ///< the offending value (rad, rad/s or rad/s^2)
  double limit = 0.0;  ///< the limit it broke
  std::string detail;  ///< optional free text

  /// A one-line human-readable description.
  std::string describe() const;
};

/// A dual-arm robot. Implementations never block in state() or send().
class Robot {
 public:
  virtual ~Robot() = default;
  /// The latest joint state.
  virtual RobotState state() const = 0;
  /// Sends a command; it takes effect at the robot's next control step (plus any latency).
  virtual void send(const JointCommand& command) = 0;
  /// The faults since the last call.
  virtual std::vector<Fault> takeFaults() = 0;
  /// The link to the robot is up and its state can be trusted (a simulated robot: always).
  virtual bool connected() const { return true; }
  /// The link's counters by channel and name (summary.json's "link"); none for a simulated robot.
  virtual std::map<std::string, std::map<std::string, long>> linkCounters() const { return {}; }
};

}  // namespace clearview
