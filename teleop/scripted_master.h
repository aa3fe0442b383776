#pragma once
/// \file scripted_master.h
/// Simulated operators: one that steers the TCP through waypoints as a person watching the camera image
/// would, and one that replays recorded master positions.

#include "teleop/master_device.h"

#include <cmath>
#include <vector>

namespace clearview {

/// Steers the TCP towards the next waypoint (base frame) at `speed`, slowing down within `slow_radius`, and
/// moves on when within `reach_tolerance`. It acts through the device: the handle position it reports is the
/// one that, through `mapping`'s gain, asks for that velocity in the camera frame (so the camera's motion is
/// felt as by a real operator who steers by the image). After the last waypoint it lets go (handle centred).
class ScriptedMaster final : public MasterDevice {
 public:
  struct Config {
    std::vector<Eigen::Vector3d> waypoints;
    double speed = 0.04;  ///< m/s
    double slow_radius = 0.02;
    double reach_tolerance = 0.004;
    double start_time = 0.0;  ///< s: the operator starts when teleoperation is enabled and this has passed
    /// An intermediate waypoint the TCP has come no `give_up_progress` (m) closer to for `give_up_time`
    /// (s) is given up, as a person gives up a point the robot holds the tool away from (a surface, the
    /// other arm): the operator steers on to the next one. The last waypoint is never given up.
    double give_up_time = INFINITY;  ///< s (scenario key operator.give_up_s; never by default)
    double give_up_progress = 0.005;
    /// An intermediate waypoint counts as reached when the TCP has been within `held_reach` (m) of it for
    /// `held_time` (s) while the controller holds the tool back (HapticCue::held: a slide along a surface,
    /// the camera held), as a person moves on from a point the view says the robot will not come closer
    /// to. 0: only reach_tolerance counts. The last waypoint (the goal) needs reach_tolerance. 1.5 cm: at
    /// 1 cm the tool held at d_s beside a box 10-11 mm from waypoint 1 kept the operator steering there to
    /// the end of the run (around-occluder cases 58 and 338).
    double held_reach = 0.015;
    double held_time = 0.5;
  };
  ScriptedMaster(const Config& config, const MasterMapping::Config& mapping);

  std::string name() const override { return "scripted"; }
  MasterReading read(double t, const SlaveView& slave) override;
  void feedback(const HapticCue& cue) override { held_ = cue.held; }
  /// Index of the waypoint being approached (== waypoint count when done).
  size_t currentWaypoint() const { return next_; }

 private:
  Config config_;
  MasterMapping::Config mapping_;
  size_t next_ = 0;
  double best_distance_ = INFINITY;    ///< to waypoint next_ so far, m
  double progress_time_ = -INFINITY;   ///< when it last improved by give_up_progress, s
  bool held_ = false;                  ///< the controller's last answer held the tool back
  double held_near_since_ = INFINITY;  ///< since when held within held_reach of waypoint next_, s
};

/// Replays master handle positions from a CSV file with a header line and rows "t,x,y,z[,enabled]" (s, m):
/// positions linearly interpolated, the enable button held from the previous sample; after the last sample
/// the handle is let go. Throws std::runtime_error naming the file and line for malformed input.
class CsvReplayMaster final : public MasterDevice {
 public:
  explicit CsvReplayMaster(const std::string& file);
  std::string name() const override { return "replay"; }
  MasterReading read(double t, const SlaveView& slave) override;

 private:
  struct Sample {
    double t;
    Eigen::Vector3d x;
    bool enabled;
  };
  std::vector<Sample> samples_;
};

}  // namespace clearview
