#pragma once
/// \file sim_runner.h
/// Runs a scenario: the simulated YuMi, the world's objects, the vision measurements and the operator in a
/// loop with the controller, and writes the run directory (log.csv, summary.json, plots).

#include "app/run_summary.h"
#include "app/scenario.h"

#include "robots/robot.h"
#include "servo/qp_problem.h"
#include "teleop/keyboard_master.h"

#include <atomic>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace clearview::app {

struct SimOptions {
  std::string out_dir;    ///< created if missing
  bool progress = true;   ///< print progress to stderr
  bool plots = true;      ///< render the PNG plots (gnuplot)
  bool files = true;      ///< write log.csv and camera_view.png (a sweep keeps only summary.json)
  bool live = false;      ///< show the camera view in a window (when $DISPLAY is set), at real-time pace
  bool realtime = false;  ///< keep real-time pace even without a window
  /// Ramp a simulated robot to rest at the end, as a real one always is (clearview run: the simulated robot
  /// is the stand-in on which people rehearse).
  bool rest_at_end = false;
  /// Write the camera view (with overlays) as a video or image sequence at the vision rate.
  std::string record;
  /// Write the synthetic camera's raw images likewise (vision.source=rendered).
  std::string record_camera;
  /// Write the run as an MCAP file (RunMcap, docs/viewing.md).
  std::string mcap;
  const std::atomic<bool>* stop = nullptr;  ///< set (e.g. by Ctrl-C) to end the run early, outputs kept
  /// A robot instead of the scenario's simulated one (createRobot()). A SimulatedDualArm is stepped by the
  /// loop like the scenario's. Any other robot is real (e.g. EgmRobot): its state is read and commands sent
  /// every tick, at real-time pace; a robot fault ends the run. At the end, or on Ctrl-C, it is brought to
  /// rest within its acceleration limits before the logs are closed. summary.json's "link" holds its
  /// linkCounters().
  Robot* robot = nullptr;
  /// The operator's device instead of the scenario's scripted one (e.g. the keyboard).
  MasterDevice* master = nullptr;
  /// Receives the keys pressed in the live window (q quits, e is the e-stop, t stops and restarts
  /// teleoperation: those are handled here).
  KeyboardMaster* keyboard = nullptr;
  bool live_plot = false;  ///< with a live window: also plot master vs TCP velocity (vpPlot)
  std::string screenshot;  ///< with a live window: grab it into this PNG at the end
  /// Called with every tick's QP (qp-fsm and qp-no-occlusion), e.g. to record a benchmark set.
  std::function<void(long tick, const QpProblem& problem)> on_qp;
  /// Called with every tick's controller inputs (e.g. to replay them in a benchmark).
  std::function<void(double t, const RobotState& robot, const Observation& observation,
                     const MasterCommand& command)>
      on_controller_input;
};

/// Log size policy: a run whose log.csv would pass this size says so at its start.
inline constexpr double kLogWarnBytes = 2e9;

/// The warning for a log of `rows` rows of about `row_bytes` each, written every `decimation` ticks, with the
/// decimation that keeps it under kLogWarnBytes; empty when it stays under.
std::string logSizeWarning(const std::string& file, long row_bytes, long rows, int decimation);

RunSummary runSimulation(const Scenario& scenario, const SimOptions& options);

}  // namespace clearview::app
