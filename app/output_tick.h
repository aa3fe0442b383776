#pragma once
/// \file output_tick.h
/// One control tick as the run's outputs see it (log.csv, the camera view, the recordings): copied by the
/// control loop into RunOutput's ring, read by its thread. Fixed size, no pointers into the loop's state.

#include "core/observation.h"
#include "robots/joint_layout.h"
#include "servo/servo_controller.h"

#include <Eigen/Core>

#include <cmath>

namespace clearview::app {

struct OutputTick {
  long k = 0;
  double t = 0;
  bool last = false;       ///< the run's last tick (drawn for camera_view.png)
  bool logged = false;     ///< gets a log.csv row (every log.decimation ticks)
  bool has_image = false;  ///< a camera image went along with this tick (set by RunOutput::push)
  JointVector q = JointVector::Zero(), qd = JointVector::Zero();  ///< the robot's state
  Eigen::Vector3d master_velocity_c = Eigen::Vector3d::Zero();    ///< the operator's command, m/s
  /// The TCP's velocity (camera frame), m/s; it, tool_uv, tcp_b and camera_b from the robot as the
  /// simulated world has it (its camera where the world puts it: loadWorldModel).
  Eigen::Vector3d tcp_velocity_c = Eigen::Vector3d::Zero();
  Eigen::Vector2d tool_uv = Eigen::Vector2d::Zero();   ///< the true TCP in the image (even behind the camera)
  Eigen::Vector3d tcp_b = Eigen::Vector3d::Zero();     ///< the TCP's position, base frame, m
  Eigen::Vector3d camera_b = Eigen::Vector3d::Zero();  ///< the camera's position, base frame, m
  bool occluded = false;                ///< ground truth: the tool or the goal hidden by the occluder
  double true_margin = INFINITY;        ///< ground truth: signed distance to the occluder's hull, px
  bool collision = false;               ///< ground truth: a penetration (RunRecorder, docs/collision.md)
  double true_min_distance = INFINITY;  ///< ground truth: any capsule to an object or the table, m
  /// Ground truth: the tool arm's capsule nearest to an object or the table, its distance, m.
  double true_tool_distance = INFINITY;
  bool goal_reached = false;  ///< ground truth: the goal reached at this tick or before
  bool stalled = false;       ///< the operator left waiting this tick (ControllerStats)
  // The loop's side of the tick that the observers read besides q, qd, out, the command and the TCP's.
  bool command_enabled = false;  ///< the operator's dead-man held
  bool goal_lost = false;        ///< the observation had lost the goal (the controller holds)
  bool occluder_lost = false;    ///< ... or an object
  char failure_cause[160] = {};  ///< why the QP fell back, when it did (Controller::failureCause)
  char failure_rows[1024] = {};  ///< the rows it relaxed (Controller::failureRows), "; "-separated
  /// The objects' whole solids as the controller measured them (camera frame), for the MCAP's scene and a
  /// real robot's scene.png; filled only for those (measured_count 0 otherwise).
  std::array<ObservedSolid, kMaxOccluders> measured{};
  int measured_count = 0;
  ControlOutput out;
};

}  // namespace clearview::app
