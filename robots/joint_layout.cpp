#include "robots/joint_layout.h"

#include <stdexcept>

namespace clearview {

const char* toString(ArmRole role) {
  return role == ArmRole::camera ? "camera" : "tool";
}

const char* toString(ArmSide side) {
  return side == ArmSide::left ? "left" : "right";
}

ArmSide parseArmSide(const std::string& text) {
  if (text == "left") return ArmSide::left;
  if (text == "right") return ArmSide::right;
  throw std::invalid_argument("'" + text + "' is not an arm side (expected left or right)");
}

}  // namespace clearview
