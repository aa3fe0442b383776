#pragma once
/// \file robot_factory.h
/// The robot by name, as `clearview run --robot` spells it.

#include "robots/egm_robot.h"
#include "robots/robot.h"
#include "robots/simulated_dual_arm.h"

#include <memory>
#include <string>

namespace clearview {

/// The names createRobot() takes, for help texts and error messages.
inline constexpr const char* kRobotNames = "sim (the simulated YuMi) or egm (an ABB YuMi over EGM)";

/// Checks a robot name: throws std::invalid_argument("robot = <name>: expected sim or egm").
void checkRobotName(const std::string& name);

/// What each kind of robot is made from.
struct RobotSetup {
  JointVector q0 = JointVector::Zero();  ///< sim: the start
  SimulatedDualArmConfig simulated;      ///< sim
  EgmConfig egm;                         ///< egm: addresses, ports, watchdog
};

/// "sim": a SimulatedDualArm at setup.q0; "egm": an EgmRobot listening on setup.egm's ports (connected()
/// once both arms' sessions are up). Throws std::invalid_argument for another name, std::runtime_error
/// when the robot's link cannot be opened (a port in use).
std::unique_ptr<Robot> createRobot(const std::string& name, const DualArmModel& model,
                                   const RobotSetup& setup);

}  // namespace clearview
