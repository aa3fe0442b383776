#pragma once
/// \file sim_runner.h
/// Runs a scenario: the simulated YuMi, the world's objects, the vision measurements and the operator in a
/// loop with the controller, and writes the run directory (log.csv, summary.json, plots).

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

struct SimSummary;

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

/// The figures of summary.json.
struct SimSummary {
  std::string scenario;
  long ticks = 0;
  double sim_time_s = 0, wall_time_s = 0;
  long occluded_ticks = 0;  ///< the tool point or the goal's top centre hidden by an occluder (ground truth)
  /// The same by object (scenario section name): a tick hidden by two objects counts for both.
  std::map<std::string, long> occluded_ticks_by_object;
  /// Ticks the camera centre was within 5 cm of (or inside) a tool-arm link box: the arms collide there, and
  /// that link is not counted as an occluder on those ticks (collision safety is issue 16's).
  long camera_link_contact_ticks = 0;
  /// 3D safety, ground truth (docs/collision.md): the smallest distance between the two arms' capsules
  /// (those the controller keeps apart, CollisionConfig::arm_pairs_from_link), and of any capsule to an
  /// object or the table (m; the tool arm's last link against the goal excluded: it grasps there); the ticks
  /// with any penetration (capsule into capsule, object or table, or object into object), by pair; and the
  /// ticks the controller held the tool off a surface (ControlOutput::sliding).
  double min_arm_distance_m = INFINITY;
  double min_object_distance_m = INFINITY;
  /// The table the controller believes in (stated, or camera.mount's) minus the world's (world.table_offset),
  /// m.
  double table_height_error_m = 0.0;
  /// The smallest distance between capsules of one arm, or of an arm and the body (the same pairs as the
  /// constraint's, selfPairs), m.
  double min_self_distance_m = INFINITY;
  long collision_ticks = 0;
  std::map<std::string, long> collision_ticks_by_pair;
  long sliding_ticks = 0;
  /// The sliding ticks by what held the tool: the tool arm's capsule nearest to a surface then (truth).
  std::map<std::string, long> sliding_ticks_by_pair;
  long fov_exit_ticks = 0;  ///< the tool point or a goal vertex outside the image (or behind the camera)
  long fov_exit_ticks_start = 0;  ///< of those, the ones before both were first in view (the start of a run)
  double min_occlusion_margin_px = INFINITY;
  bool goal_reached = false;
  double time_to_goal_s = -1;
  /// Liveness (issue 28, docs/fsm.md): the longest time the operator commanded at least 1 cm/s while the TCP
  /// moved at under a quarter of that along the command (until the goal is reached; ticks the tool is held
  /// off a surface excused), when it began (-1: never), and all stalled time.
  double longest_stall_s = 0, longest_stall_start_s = -1, stall_time_s = 0;
  /// The longest unbroken stay in each state (by letter), s; and the state the run ended in.
  std::map<std::string, double> time_in_state_s;
  std::string final_state;
  long occlusion_yields =
      0;  ///< S_O gave way (no progress, or its time bound: ControlOutput::occlusion_yield)
  /// RMS (m/s) of the TCP velocity's part above 2 Hz (camera frame), and the same of the master's command.
  double tool_velocity_ripple = 0, master_velocity_ripple = 0;
  std::vector<std::string> states;  ///< visited states in order ("S", "A", "O", ...)
  double master_tracking_rms = 0;   ///< m/s
  /// Simulated robot: the times it clamped a command at a limit; an external one: the ticks its measured
  /// state was beyond a position or velocity limit.
  long joint_limit_violations = 0;
  long qp_failures = 0;  ///< ticks on which the QP's own answer could not be used
  /// Those ticks by cause: "<solver status>:<constraints relaxed>", e.g. "infeasible:fov+occlusion".
  std::map<std::string, long> qp_failures_by_cause;
  /// The ticks on which each row was relaxed, by the row's name (Controller::failureRows: the first 12 rows
  /// relaxed in a tick; the others, one count each, under "more rows"), e.g. "collision:
  /// tool_arm.wrist-occluder2", "occlusion: tool behind occluder2, edge 2 of 5".
  std::map<std::string, long> qp_relaxed_rows;
  long inside_events = 0;  ///< entries of a protected point into the measured occluder polygon
  double solve_p50_us = 0, solve_p99_us = 0, solve_max_us = 0;
  long hold_ticks = 0;  ///< ticks the controller held the camera (an object reported lost)
  std::string vision_source;
  long vision_frames = 0;  ///< delivered camera frames
  long goal_seen_frames = 0, occluder_seen_frames = 0;
  /// Rendered: frames showing a tag of the object wholly and unhidden (truth), and in how many of those
  /// the tracker found it.
  long goal_detectable_frames = 0, occluder_detectable_frames = 0;
  long goal_found_when_detectable = 0, occluder_found_when_detectable = 0;
  long goal_lost_ticks = 0, occluder_lost_ticks = 0;    ///< occluder: any of them
  double goal_error_px_p50 = 0, goal_error_px_max = 0;  ///< worst goal vertex per frame, against the truth
  /// Measured objects' positions in the base frame (the controller's camera mount) against the world's, m.
  double object_position_error_m_p50 = 0, object_position_error_m_max = 0;
  double vision_ms_p50 = 0, vision_ms_p99 = 0;  ///< the tracker per frame (rendered)
  double render_ms_p50 = 0;                     ///< the synthetic camera per frame
  bool interrupted = false;
  std::string robot = "simulated";
  /// The simulated world's figures exist (a simulated robot): what was hidden, touched, out of view, the
  /// goal reached (RunRecorder's truth). A real robot's run has none, and summary.json no such keys.
  bool world_truth = true;
  std::string robot_fault;  ///< the fault that ended the run, if any
  /// The run-time failure that ended the run (an output that could not be written, the vision thread's
  /// failure), empty if none; the run's command then exits 1.
  std::string failure;
  /// The fastest joint (rad/s) as the run's outputs close: 0 after a ramp to rest (real robots, clearview
  /// run), the last tick's speed in a simulation that just stops.
  double final_joint_speed = 0.0;
  /// The master device: its name ("scripted" for the scenario's operator), the fault that stopped it (the
  /// run goes on with the dead-man released) and its own figures (MasterDevice::counters).
  std::string master = "scripted";
  std::string master_fault;
  std::vector<std::pair<std::string, double>> master_counters;
  /// The robot link's counters by channel (EGM: by arm, see EgmChannelStats), summary.json's "link".
  std::map<std::string, std::map<std::string, long>> link;
  bool estop = false;             ///< the operator pressed the e-stop key
  double screenshot_std = -1;     ///< grey-level standard deviation of the screenshot (-1: none taken)
  long output_dropped_ticks = 0;  ///< ticks a paced run could not hand to its outputs (RunOutput)
  std::string controller_mode, occlusion_mode, solver;
  /// The sections of the run's other observers (RunObserver::section(), ::summarize()), each a JSON
  /// object's text by its summary.json key (e.g. "motion"); written, not read back (readSummary).
  std::map<std::string, std::string> sections;
  /// The run was started with a safety layer off on request (`--unsafe`, or in simulation the ablations
  /// controller.collision=off and controller.mode=ibvs): named in summary.json and in the view.
  bool unsafe = false;

  /// What a run must do to count as a success, everywhere a run is judged (summary.json, the console
  /// line, sweep.json's success_rate, the tests): the goal reached, neither the tool nor the goal ever
  /// hidden, nothing of the robot touching anything (collision_ticks 0) and no joint-limit violation.
  bool success() const {
    return goal_reached && occluded_ticks == 0 && collision_ticks == 0 && joint_limit_violations == 0;
  }
};

/// Log size policy: a run whose log.csv would pass this size says so at its start.
inline constexpr double kLogWarnBytes = 2e9;

/// The warning for a log of `rows` rows of about `row_bytes` each, written every `decimation` ticks, with the
/// decimation that keeps it under kLogWarnBytes; empty when it stays under.
std::string logSizeWarning(const std::string& file, long row_bytes, long rows, int decimation);

SimSummary runSimulation(const Scenario& scenario, const SimOptions& options);

/// Writes summary.json.
void writeSummary(const SimSummary& summary, const std::string& file);

/// Reads a summary.json back (what writeSummary wrote; a sweep's merge joins shards from them). Throws
/// std::runtime_error naming the file and the key that is missing or of the wrong type.
SimSummary readSummary(const std::string& file);

}  // namespace clearview::app
