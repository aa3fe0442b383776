#include "teleop/keyboard_master.h"

#include <algorithm>

namespace clearview {

KeyboardMaster::KeyboardMaster(double step, double max_displacement) : step_(step), max_(max_displacement) {}

MasterReading KeyboardMaster::read(double, const SlaveView&) {
  std::lock_guard<std::mutex> lock(mutex_);
  return reading_;
}

bool KeyboardMaster::key(const std::string& k) {
  std::lock_guard<std::mutex> lock(mutex_);
  Eigen::Vector3d& p = reading_.position;
  auto nudge = [&](int axis, double sign) { p[axis] = std::clamp(p[axis] + sign * step_, -max_, max_); };
  if (k == "d")
    nudge(0, +1);
  else if (k == "a")
    nudge(0, -1);
  else if (k == "s")
    nudge(1, +1);  // camera y points down in the image
  else if (k == "w")
    nudge(1, -1);
  else if (k == "f")
    nudge(2, +1);  // camera z: the optical axis, away from the camera
  else if (k == "r")
    nudge(2, -1);
  else if (k == "c")
    p.setZero();
  else if (k == " ")
    reading_.enabled = !reading_.enabled;
  else
    return false;
  return true;
}

}  // namespace clearview
