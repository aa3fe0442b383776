#pragma once
/// \file master_factory.h
/// The operator's device by name, as `--master` spells it.

#include "teleop/master_device.h"

#include <memory>
#include <string>

namespace clearview {

/// The names createMasterDevice() takes, for help texts and error messages.
inline constexpr const char* kMasterDeviceNames = "scripted, keyboard, gamepad[:N] or spacemouse[:SOCKET]";

/// Checks a device name without opening the device: throws std::invalid_argument("master = <spec>: ...").
void checkMasterDeviceName(const std::string& spec);

/// Opens the device `spec` names: "keyboard" (driven by the live window's keys), "gamepad" or "gamepad:N"
/// (SDL2 game controller N), "spacemouse" or "spacemouse:SOCKET" (spacenavd). "scripted" gives null: the
/// scenario's own operator. Throws std::invalid_argument for a bad name, std::runtime_error when the device
/// cannot be opened.
std::unique_ptr<MasterDevice> createMasterDevice(const std::string& spec);

}  // namespace clearview
