#pragma once
/// \file run_motion.h
/// How fast the robot moved: the peak speeds of the TCP and the camera (from their positions tick to tick)
/// and of each arm's joints, and the peak joint accelerations, for summary.json's "motion" section. What a
/// cell's safety review asks first (a collaborative YuMi is held to 1.5 m/s at the TCP, and the
/// operator's comfort to far less), and what a controller change must not raise unnoticed.

#include "app/run_observer.h"
#include "robots/joint_layout.h"

#include <array>

namespace clearview::app {

class MotionObserver final : public RunObserver {
 public:
  /// `dt`: the control period (s).
  explicit MotionObserver(double dt) : dt_(dt) {}

  void tick(OutputTick& row) override;
  std::string section() const override { return "motion"; }
  /// {"tcp_speed_max_m_s", "camera_speed_max_m_s", "joint_speed_max_rad_s": {"camera_arm", "tool_arm"},
  /// "joint_acceleration_max_rad_s2": {"camera_arm", "tool_arm"}, "reference_gap_max_rad",
  /// "reference_reseeds"}: the last two how far the joints trailed the controller's reference
  /// (ServoReference) and how often it was taken again from the feedback.
  void summarize(nlohmann::json& section) const override;

  double tcpSpeedMax() const { return tcp_speed_max_; }
  double cameraSpeedMax() const { return camera_speed_max_; }

 private:
  double dt_;
  bool first_ = true;
  Eigen::Vector3d tcp_last_ = Eigen::Vector3d::Zero(), camera_last_ = Eigen::Vector3d::Zero();
  JointVector qd_last_ = JointVector::Zero();
  double tcp_speed_max_ = 0.0, camera_speed_max_ = 0.0;
  std::array<double, 2> joint_speed_max_{}, joint_acceleration_max_{};  ///< camera arm, tool arm
  double reference_gap_max_ = 0.0;
  long reference_reseeds_ = 0;
};

}  // namespace clearview::app
