#include "teleop/master_factory.h"

#include "core/number_parsing.h"
#include "teleop/falcon_emulator.h"
#include "teleop/falcon_master.h"
#include "teleop/falcon_usb.h"
#include "teleop/gamepad_master.h"
#include "teleop/keyboard_master.h"
#include "teleop/spacemouse_master.h"

#include <algorithm>
#include <cmath>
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

int deviceIndex(const std::string& spec, const std::string& kind, const std::string& argument) {
  if (argument.empty()) return 0;
  long index = -1;
  if (!parseCount(argument, index) || index > 1000)
    throw bad(spec, "expected " + kind + " or " + kind + ":N (N = 0, 1, ...)");
  return static_cast<int>(index);
}

/// The emulated operator of --falcon-emulator: homes the device, then holds the dead-man and moves the grip
/// 1.5 cm right, up, in, left and out of the centre, 2 s each, so that a run shows the tool following.
void emulatedOperator(double t, Eigen::Vector3d& hand, uint8_t& buttons) {
  static const Eigen::Vector3d kCentre(0, 0, 0.11);
  static const Eigen::Vector3d kMoves[] = {
      {0.015, 0, 0}, {0, 0.015, 0}, {0, 0, -0.015}, {-0.015, 0, 0}, {0, 0, 0.015}};
  buttons = t > 0.5 ? falcon::kButtonCentre : 0;
  const int k = static_cast<int>(std::max(0.0, t - 0.5) / 2.0) % 5;
  const double phase = std::min(1.0, std::fmod(std::max(0.0, t - 0.5), 2.0) / 0.5);  // 0.5 s to get there
  hand = kCentre + (t > 0.5 ? phase : 0.0) * kMoves[k];
}

std::unique_ptr<MasterDevice> createFalcon(int index, const MasterOptions& o) {
  FalconMaster::Config c;
  c.haptics.max_force = o.falcon_max_force;
  c.haptics.spring = o.falcon_spring;
  c.haptics.cue_gain = o.falcon_cue_gain;
  std::vector<uint8_t> firmware;
  if (!o.falcon_firmware.empty()) firmware = falcon::readFirmwareFile(o.falcon_firmware);
  if (o.falcon_emulator) {
    auto emulator = std::make_unique<FalconEmulator>(FalconEmulator::Config());
    emulator->setScript(emulatedOperator);
    // The emulator echoes any blob: without the user's file it gets a dummy one (nothing of Novint's).
    if (firmware.empty()) firmware.assign(1000, 0x5a);
    return std::make_unique<FalconMaster>(std::move(emulator), firmware, c);
  }
  return std::make_unique<FalconMaster>(std::make_unique<FalconUsbTransport>(index), firmware, c);
}

}  // namespace

void checkMasterDeviceName(const std::string& spec) {
  std::string argument;
  if (!spec.empty() && spec.back() == ':') throw bad(spec, "nothing after ':'");
  if (spec == "scripted" || spec == "keyboard") return;
  if (argumentOf(spec, "gamepad", argument)) {
    deviceIndex(spec, "gamepad", argument);
    return;
  }
  if (argumentOf(spec, "falcon", argument)) {
    deviceIndex(spec, "falcon", argument);
    return;
  }
  if (argumentOf(spec, "spacemouse", argument)) return;
  throw bad(spec, std::string("expected ") + kMasterDeviceNames);
}

std::unique_ptr<MasterDevice> createMasterDevice(const std::string& spec, const MasterOptions& options) {
  checkMasterDeviceName(spec);
  std::string argument;
  if (spec == "scripted") return nullptr;
  if (spec == "keyboard") return std::make_unique<KeyboardMaster>();
  if (argumentOf(spec, "gamepad", argument)) {
    GamepadMaster::Config c;
    c.index = deviceIndex(spec, "gamepad", argument);
    return std::make_unique<GamepadMaster>(c);
  }
  if (argumentOf(spec, "falcon", argument))
    return createFalcon(deviceIndex(spec, "falcon", argument), options);
  argumentOf(spec, "spacemouse", argument);
  SpaceMouseMaster::Config c;
  if (!argument.empty()) c.socket = argument;
  return std::make_unique<SpaceMouseMaster>(c);
}

}  // namespace clearview
