#pragma once
/// \file gamepad_master.h
/// A gamepad as the master device, through SDL2's game controller API (any controller SDL maps: Xbox,
/// PlayStation, generic): the left stick moves the handle in the image plane (right / down), the right
/// stick's vertical axis along the optical axis (push: away from the camera), and the right shoulder button
/// is the dead-man switch (held: teleoperation on).

#include "teleop/master_device.h"

#include <string>

struct _SDL_GameController;

namespace clearview {

class GamepadMaster : public MasterDevice {
 public:
  struct Config {
    int index = 0;                   ///< SDL joystick index
    double max_displacement = 0.02;  ///< m of handle displacement at full stick deflection
    double deadzone = 0.08;          ///< fraction of the stick's range read as centred
  };
  /// Opens the controller. Throws std::runtime_error naming the index and the number of controllers found.
  explicit GamepadMaster(const Config& config);
  ~GamepadMaster() override;
  GamepadMaster(const GamepadMaster&) = delete;
  GamepadMaster& operator=(const GamepadMaster&) = delete;

  std::string name() const override { return name_; }
  /// Reads the sticks and the button (call from one thread, the control loop's).
  MasterReading read(double t, const SlaveView& slave) override;

 private:
  double axis(int sdl_axis) const;

  Config config_;
  _SDL_GameController* controller_ = nullptr;
  std::string name_;
};

}  // namespace clearview
