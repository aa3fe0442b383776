#include "teleop/master_factory.h"

#include "core/number_parsing.h"
#include "teleop/gamepad_master.h"
#include "teleop/keyboard_master.h"
#include "teleop/spacemouse_master.h"

#include <stdexcept>

namespace clearview {
namespace {

/// The part after "<kind>:", or "" for the bare kind; false when `spec` is neither.
bool argumentOf(const std::string& spec, const std::string& kind, std::string& argument) {
  if (spec == kind) {
    argument.clear();
    return true;
  }
  if (spec.rfind(kind + ":", 0) != 0) return false;
  argument = spec.substr(kind.size() + 1);
  return true;
}

std::invalid_argument bad(const std::string& spec, const std::string& why) {
  return std::invalid_argument("master = " + spec + ": " + why);
}

int gamepadIndex(const std::string& spec, const std::string& argument) {
  if (argument.empty()) return 0;
  long index = -1;
  if (!parseCount(argument, index) || index > 1000)
    throw bad(spec, "expected gamepad or gamepad:N (N = 0, 1, ...)");
  return static_cast<int>(index);
}

}  // namespace

void checkMasterDeviceName(const std::string& spec) {
  std::string argument;
  if (!spec.empty() && spec.back() == ':') throw bad(spec, "nothing after ':'");
  if (spec == "scripted" || spec == "keyboard") return;
  if (argumentOf(spec, "gamepad", argument)) {
    gamepadIndex(spec, argument);
    return;
  }
  if (argumentOf(spec, "spacemouse", argument)) return;
  throw bad(spec, std::string("expected ") + kMasterDeviceNames);
}

std::unique_ptr<MasterDevice> createMasterDevice(const std::string& spec) {
  checkMasterDeviceName(spec);
  std::string argument;
  if (spec == "scripted") return nullptr;
  if (spec == "keyboard") return std::make_unique<KeyboardMaster>();
  if (argumentOf(spec, "gamepad", argument)) {
    GamepadMaster::Config c;
    c.index = gamepadIndex(spec, argument);
    return std::make_unique<GamepadMaster>(c);
  }
  argumentOf(spec, "spacemouse", argument);
  SpaceMouseMaster::Config c;
  if (!argument.empty()) c.socket = argument;
  return std::make_unique<SpaceMouseMaster>(c);
}

}  // namespace clearview
