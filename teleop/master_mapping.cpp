#include "teleop/master_device.h"

namespace clearview {

Eigen::Vector3d MasterMapping::map(const MasterReading& reading, double dt) {
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  if (reading.enabled) {
    const double r = reading.position.norm();
    if (r > config_.deadband) {
      // Continuous at the deadband's edge: only the displacement beyond it counts.
      target = config_.gain * (r - config_.deadband) / r * (config_.cRm * reading.position);
      const double speed = target.norm();
      if (speed > config_.max_speed) target *= config_.max_speed / speed;
    }
  }
  const Eigen::Vector3d step = target - last_;
  const double max_step = config_.max_acceleration * dt;
  last_ += step.norm() > max_step ? Eigen::Vector3d(step * (max_step / step.norm())) : step;
  return last_;
}

}  // namespace clearview
