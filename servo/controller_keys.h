#pragma once
/// \file controller_keys.h
/// The controller's keys ("controller." + a field of ControllerConfig, documented in
/// data/controller/default.ini): declared once with their kinds and ranges, read into a ControllerConfig
/// with messages that name the file, the key and the value at fault.

#include "core/settings.h"
#include "core/settings_schema.h"
#include "servo/controller_config.h"

#include <string>
#include <vector>

namespace clearview {

/// Every controller key, "controller.mode" to "controller.collision_self_security", for a SettingsSchema.
std::vector<KeySpec> controllerKeySpecs();

/// Sets `config` from the controller keys `s` has (a key not set keeps config's value), checked against
/// `schema` (which holds controllerKeySpecs()); throws SettingsError for a value out of its range or
/// inconsistent with another (a pruning margin under twice the position bound, a grasp margin over the
/// grasp zone) and for controller.solver = vpquadprog (it can crash a control loop).
void readControllerConfig(const Settings& s, const SettingsSchema& schema, ControllerConfig& config);

/// Why a controller configuration is not safe on a robot, or empty when it is: the collision constraint
/// off (`controller.collision=off`), or the IBVS baseline (`controller.mode=ibvs`: no constraints at all).
/// Simulation runs such ablations and says so; `clearview run --robot egm` refuses them without --unsafe.
std::string unsafeReason(const ControllerConfig& controller);
inline bool unsafeSafetyLayers(const ControllerConfig& controller) {
  return !unsafeReason(controller).empty();
}

}  // namespace clearview
