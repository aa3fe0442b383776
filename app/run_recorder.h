#pragma once
/// \file run_recorder.h
/// The record of a run: the simulated world's ground truth each tick (occlusion, field of view, margins,
/// goal reached), the figures of summary.json that accumulate over the ticks, and log.csv.

#include "app/scenario.h"
#include "app/sim_runner.h"
#include "robots/robot.h"
#include "servo/controller.h"
#include "servo/occlusion_geometry.h"

#include <Eigen/Core>

#include <fstream>
#include <string>
#include <vector>

namespace clearview::app {

/// What the loop hands the recorder about one tick.
struct TickRecord {
  long k = 0;
  double t = 0;
  const RobotState* robot = nullptr;
  const MasterCommand* command = nullptr;
  const ControlOutput* out = nullptr;
  const Observation* observation = nullptr;  ///< what the controller saw
  const ServoContext* qp_context = nullptr;  ///< the QP controller's features (logged), null for IBVS
  std::string failure_cause;                 ///< why the QP fell back, when it did
};

class RunRecorder {
 public:
  /// Opens log.csv in `out_dir` when `files` (otherwise rows go nowhere); throws naming the file.
  RunRecorder(const Scenario& scenario, const std::string& out_dir, bool files, long ticks,
              SimSummary& summary);

  /// Ground truth and summary figures of one tick (the model at the tick's robot state), and its log row
  /// every log.decimation ticks.
  void tick(const DualArmModel& model, const TickRecord& r);
  /// The tool's TCP in the image (px) and its velocity in the camera frame (m/s), of the last tick.
  const Eigen::Vector2d& toolPixel() const { return tool_uv_; }
  const Eigen::Vector3d& tcpVelocityInCamera() const { return tcp_c_; }

  /// Keeps what was logged, on the way out of a failed run.
  void flush() { log_.flush(); }
  /// Closes the log, checking it (throws std::runtime_error naming the file), and completes the summary's
  /// per-tick figures (tracking, solve times).
  void finish();

 private:
  void logRow(const TickRecord& r, bool occluded, double true_margin);

  const Scenario& sc_;
  SimSummary& sum_;
  bool files_;
  long ticks_;
  std::ofstream log_;  ///< left closed (writes are no-ops) when the run keeps no files
  std::string log_file_;
  long log_header_bytes_ = 0;
  OccluderProjection truth_;
  bool all_in_view_once_ = false;  ///< the tool and the goal have both been in view (start-of-run exits end)
  double tracking_sq_ = 0;
  long tracking_n_ = 0;
  std::vector<double> solve_times_;
  Eigen::Vector2d tool_uv_ = Eigen::Vector2d::Zero();
  Eigen::Vector3d tcp_c_ = Eigen::Vector3d::Zero();
};

}  // namespace clearview::app
