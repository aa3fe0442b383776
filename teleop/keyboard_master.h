#pragma once
/// \file keyboard_master.h
/// The keyboard as a master device, for the GUI window. A window system reports key presses, not how long a
/// key is held, so each press nudges a virtual handle by one step: d/a move it right/left, s/w down/up (as
/// the image), f/r away from / towards the camera; c recentres it (the TCP stops); space toggles the
/// dead-man (teleoperation on/off). Through MasterMapping the handle's displacement is a TCP velocity in
/// the camera frame, as for a real master.

#include "teleop/master_device.h"

#include <mutex>
#include <string>

namespace clearview {

class KeyboardMaster : public MasterDevice {
 public:
  /// `step`: handle displacement per key press, m (with the default mapping gain 5, 5 mm = 2.5 cm/s).
  explicit KeyboardMaster(double step = 0.005, double max_displacement = 0.02);

  std::string name() const override { return "keyboard"; }
  MasterReading read(double t, const SlaveView& slave) override;

  /// Handles one key (as vpDisplay reports it); returns false for keys it does not use.
  bool key(const std::string& key);

 private:
  double step_, max_;
  mutable std::mutex mutex_;
  MasterReading reading_;
};

}  // namespace clearview
