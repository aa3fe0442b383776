#include "robots/robot_factory.h"

#include <stdexcept>

namespace clearview {

void checkRobotName(const std::string& name) {
  if (name != "sim" && name != "egm")
    throw std::invalid_argument("robot = " + name + ": expected " + kRobotNames);
}

std::unique_ptr<Robot> createRobot(const std::string& name, const DualArmModel& model,
                                   const RobotSetup& setup) {
  checkRobotName(name);
  if (name == "egm") return std::make_unique<EgmRobot>(model, setup.egm);
  return std::make_unique<SimulatedDualArm>(model, setup.q0, setup.simulated);
}

}  // namespace clearview
