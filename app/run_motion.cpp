#include "app/run_motion.h"

#include "app/output_tick.h"

#include <nlohmann/json.hpp>

#include <algorithm>

namespace clearview::app {

void MotionObserver::tick(OutputTick& row) {
  constexpr ArmRole kArms[2] = {ArmRole::camera, ArmRole::tool};
  for (int arm = 0; arm < 2; ++arm)
    joint_speed_max_[arm] =
        std::max(joint_speed_max_[arm], armSegment(row.qd, kArms[arm]).cwiseAbs().maxCoeff());
  if (!first_) {
    tcp_speed_max_ = std::max(tcp_speed_max_, (row.tcp_b - tcp_last_).norm() / dt_);
    camera_speed_max_ = std::max(camera_speed_max_, (row.camera_b - camera_last_).norm() / dt_);
    for (int arm = 0; arm < 2; ++arm)
      joint_acceleration_max_[arm] =
          std::max(joint_acceleration_max_[arm],
                   armSegment(JointVector(row.qd - qd_last_), kArms[arm]).cwiseAbs().maxCoeff() / dt_);
  }
  reference_gap_max_ = std::max(reference_gap_max_, row.out.reference_gap);
  if (row.out.reference_reseeded) ++reference_reseeds_;
  first_ = false;
  tcp_last_ = row.tcp_b;
  camera_last_ = row.camera_b;
  qd_last_ = row.qd;
}

void MotionObserver::summarize(nlohmann::json& section) const {
  section["tcp_speed_max_m_s"] = tcp_speed_max_;
  section["camera_speed_max_m_s"] = camera_speed_max_;
  section["joint_speed_max_rad_s"] = {{"camera_arm", joint_speed_max_[0]}, {"tool_arm", joint_speed_max_[1]}};
  section["joint_acceleration_max_rad_s2"] = {{"camera_arm", joint_acceleration_max_[0]},
                                              {"tool_arm", joint_acceleration_max_[1]}};
  section["reference_gap_max_rad"] = reference_gap_max_;
  section["reference_reseeds"] = reference_reseeds_;
}

}  // namespace clearview::app
