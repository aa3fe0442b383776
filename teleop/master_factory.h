#pragma once
/// \file master_factory.h
/// The operator's device by name, as `--master` spells it.

#include "teleop/master_device.h"

#include <memory>
#include <string>

namespace clearview {

/// The names createMasterDevice() takes, for help texts and error messages.
inline constexpr const char* kMasterDeviceNames =
    "scripted, keyboard, gamepad[:N], spacemouse[:SOCKET] or falcon[:N]";

/// What some devices need beyond their name.
struct MasterOptions {
  std::string falcon_firmware;    ///< the user's copy of Novint's firmware (needed when it is not running)
  bool falcon_emulator = false;   ///< falcon: the in-process emulator instead of USB (tests)
  double falcon_max_force = 4.0;  ///< N
  double falcon_spring = 60.0;    ///< N/m
  double falcon_cue_gain = 40.0;  ///< N per m/s
};

/// Checks a device name without opening the device: throws std::invalid_argument("master = <spec>: ...").
void checkMasterDeviceName(const std::string& spec);

/// Opens the device `spec` names: "keyboard" (driven by the live window's keys), "gamepad" or "gamepad:N"
/// (SDL2 game controller N), "spacemouse" or "spacemouse:SOCKET" (spacenavd), "falcon" or "falcon:N" (Novint
/// Falcon N on USB, or the emulator). "scripted" gives null: the scenario's own operator. Throws
/// std::invalid_argument for a bad name or option, std::runtime_error when the device cannot be opened.
std::unique_ptr<MasterDevice> createMasterDevice(const std::string& spec, const MasterOptions& options = {});

}  // namespace clearview
