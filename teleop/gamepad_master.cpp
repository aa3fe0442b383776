#include "teleop/gamepad_master.h"

#include <SDL.h>

#include <cmath>
#include <stdexcept>

namespace clearview {

GamepadMaster::GamepadMaster(const Config& config) : config_(config) {
  if (SDL_InitSubSystem(SDL_INIT_GAMECONTROLLER) != 0)
    throw std::runtime_error(std::string("gamepad: SDL cannot start its game controller support: ") +
                             SDL_GetError());
  const int count = SDL_NumJoysticks();
  if (config.index < 0 || config.index >= count || !SDL_IsGameController(config.index)) {
    SDL_QuitSubSystem(SDL_INIT_GAMECONTROLLER);
    throw std::runtime_error("gamepad " + std::to_string(config.index) +
                             ": not a game controller SDL knows (" + std::to_string(count) +
                             " joystick(s) found)");
  }
  controller_ = SDL_GameControllerOpen(config.index);
  if (!controller_) {
    SDL_QuitSubSystem(SDL_INIT_GAMECONTROLLER);
    throw std::runtime_error("gamepad " + std::to_string(config.index) + ": " + SDL_GetError());
  }
  const char* n = SDL_GameControllerName(controller_);
  name_ = std::string("gamepad (") + (n ? n : "unnamed") + ")";
}

GamepadMaster::~GamepadMaster() {
  SDL_GameControllerClose(controller_);
  SDL_QuitSubSystem(SDL_INIT_GAMECONTROLLER);
}

double GamepadMaster::axis(int sdl_axis) const {
  const double v =
      SDL_GameControllerGetAxis(controller_, static_cast<SDL_GameControllerAxis>(sdl_axis)) / 32767.0;
  const double d = config_.deadzone;
  if (std::abs(v) <= d) return 0.0;
  return std::copysign(std::min(1.0, (std::abs(v) - d) / (1.0 - d)), v);  // rescaled beyond the deadzone
}

MasterReading GamepadMaster::read(double, const SlaveView&) {
  SDL_GameControllerUpdate();
  MasterReading r;
  r.position.x() = config_.max_displacement * axis(SDL_CONTROLLER_AXIS_LEFTX);
  r.position.y() = config_.max_displacement * axis(SDL_CONTROLLER_AXIS_LEFTY);    // stick down: image down
  r.position.z() = -config_.max_displacement * axis(SDL_CONTROLLER_AXIS_RIGHTY);  // stick pushed: away
  r.enabled = SDL_GameControllerGetButton(controller_, SDL_CONTROLLER_BUTTON_RIGHTSHOULDER) != 0;
  return r;
}

}  // namespace clearview
