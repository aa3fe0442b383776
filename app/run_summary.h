#pragma once
/// \file run_summary.h
/// summary.json as parts, each written by one owner and by no one else:
/// - RunFigures: the run loop's (what ran, how long, how it ended, the robot's link, the master);
/// - TruthFigures: the simulated world's referee's (RunRecorder): what was hidden, touched, out of view,
///   reached. Only a simulated robot's run has them; a real robot's summary has none of their keys;
/// - ControlFigures: the controller's statistics (ControllerStats): states, stalls, ripple, failures, solve
///   times;
/// - VisionFigures: the vision's (RunVision), summary.json's "vision".
/// RunLoop composes the parts into a RunSummary at the end of a run (and the other observers' sections,
/// RunObserver::summarize). Each part's keys are written and read in one place (run_summary.cpp).

#include <nlohmann/json_fwd.hpp>

#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace clearview::app {

/// The run itself (RunLoop).
struct RunFigures {
  std::string scenario;
  long ticks = 0;
  double sim_time_s = 0, wall_time_s = 0;
  bool interrupted = false;
  std::string robot = "simulated";  ///< "external" for a real robot
  std::string robot_fault;          ///< the fault that ended the run, if any
  /// The run-time failure that ended the run (an output that could not be written, the vision thread's
  /// failure), empty if none; the run's command then exits 1.
  std::string failure;
  /// The fastest joint (rad/s) as the run's outputs close: 0 after a ramp to rest (real robots, clearview
  /// run), the last tick's speed in a simulation that just stops.
  double final_joint_speed = 0.0;
  /// A simulated robot: the times it clamped a command at a limit; an external one: the ticks its measured
  /// state was beyond a position or velocity limit.
  long joint_limit_violations = 0;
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
  /// The run was started with a safety layer off on request (`--unsafe`, or in simulation the ablations
  /// controller.collision=off and controller.mode=ibvs): named in summary.json and in the view.
  bool unsafe = false;
};

/// The simulated world's ground truth (RunRecorder, docs/collision.md).
struct TruthFigures {
  long occluded_ticks = 0;  ///< the tool point or the goal's top centre hidden by an occluder
  /// The same by object (scenario section name): a tick hidden by two objects counts for both.
  std::map<std::string, long> occluded_ticks_by_object;
  /// Ticks the camera centre was within 5 cm of (or inside) a tool-arm link box: the arms are near contact
  /// there, and that link is not counted as an occluder on those ticks.
  long camera_link_contact_ticks = 0;
  /// The camera's largest linear speed (m/s) and when (s): S_A closes the camera in on the goal several
  /// times as fast as the tool (docs/fsm.md, "The roll near the vertical").
  double max_camera_speed_mps = 0.0, max_camera_speed_at_s = -1.0;
  /// The smallest distance between the two arms' capsules (those the controller keeps apart,
  /// CollisionConfig::arm_pairs_from_link), and of any capsule to an object or the table (m; the tool arm's
  /// last link against the goal excluded: it grasps there).
  double min_arm_distance_m = INFINITY;
  double min_object_distance_m = INFINITY;
  /// The smallest distance between capsules of one arm, or of an arm and the body (the same pairs as the
  /// constraint's, selfPairs), m.
  double min_self_distance_m = INFINITY;
  /// The table the controller believes in (stated, or camera.mount's) minus the world's (world.table_offset),
  /// m.
  double table_height_error_m = 0.0;
  /// The ticks with any penetration (capsule into capsule, object or table, or object into object), and the
  /// same by pair.
  long collision_ticks = 0;
  std::map<std::string, long> collision_ticks_by_pair;
  /// The ticks the controller held the tool off a surface (ControlOutput::sliding), and the same by what
  /// held it: the tool arm's capsule nearest to a surface then.
  long sliding_ticks = 0;
  std::map<std::string, long> sliding_ticks_by_pair;
  long fov_exit_ticks = 0;  ///< the tool point or a goal vertex outside the image (or behind the camera)
  long fov_exit_ticks_start = 0;  ///< of those, the ones before both were first in view (the start of a run)
  double min_occlusion_margin_px = INFINITY;
  bool goal_reached = false;
  double time_to_goal_s = -1;
};

/// The controller's and the operator's figures (ControllerStats), from the ticks alone.
struct ControlFigures {
  std::vector<std::string> states;  ///< visited states in order ("S", "A", "O", ...)
  std::string final_state;          ///< the state the run ended in
  /// The longest unbroken stay in each state (by letter), s.
  std::map<std::string, double> time_in_state_s;
  long occlusion_yields =
      0;  ///< S_O gave way (no progress, or its time bound: ControlOutput::occlusion_yield)
  /// Liveness (docs/fsm.md): the longest time the operator commanded at least 1 cm/s while the TCP moved at
  /// under a quarter of that along the command (until the goal is reached; ticks the tool is held off a
  /// surface excused), when it began (-1: never), and all stalled time.
  double longest_stall_s = 0, longest_stall_start_s = -1, stall_time_s = 0;
  /// RMS (m/s) of the TCP velocity's part above 2 Hz (camera frame), and the same of the master's command.
  double tool_velocity_ripple = 0, master_velocity_ripple = 0;
  double master_tracking_rms = 0;  ///< m/s
  long qp_failures = 0;            ///< ticks on which the QP's own answer could not be used
  /// Those ticks by cause: "<solver status>:<constraints relaxed>", e.g. "infeasible:fov+occlusion".
  std::map<std::string, long> qp_failures_by_cause;
  /// The ticks on which each row was relaxed, by the row's name (Controller::failureRows: the first 12 rows
  /// relaxed in a tick; the others, one count each, under "more rows"), e.g. "collision:
  /// tool_arm.wrist-occluder2", "occlusion: tool behind occluder2, edge 2 of 5".
  std::map<std::string, long> qp_relaxed_rows;
  long inside_events = 0;  ///< entries of a protected point into the measured occluder polygon
  double solve_p50_us = 0, solve_p99_us = 0, solve_max_us = 0;
  long hold_ticks = 0;  ///< ticks the controller held the camera (an object reported lost)
};

/// The vision's figures (RunVision), summary.json's "vision".
struct VisionFigures {
  std::string source;
  long frames = 0;  ///< delivered camera frames
  long goal_seen_frames = 0, occluder_seen_frames = 0;
  /// Rendered: frames showing a tag of the object wholly and unhidden (truth), and in how many of those
  /// the tracker found it.
  long goal_detectable_frames = 0, occluder_detectable_frames = 0;
  long goal_found_when_detectable = 0, occluder_found_when_detectable = 0;
  long goal_lost_ticks = 0, occluder_lost_ticks = 0;    ///< occluder: any of them
  double goal_error_px_p50 = 0, goal_error_px_max = 0;  ///< worst goal vertex per frame, against the truth
  /// Measured objects' positions in the base frame (the controller's camera mount) against the world's, m.
  double object_position_error_m_p50 = 0, object_position_error_m_max = 0;
  double tracker_ms_p50 = 0, tracker_ms_p99 = 0;  ///< the tracker per frame (rendered)
  double render_ms_p50 = 0;                       ///< the synthetic camera per frame
};

/// The figures of summary.json: its parts, composed once the run is over.
struct RunSummary {
  RunFigures run;
  std::optional<TruthFigures> truth;  ///< a simulated robot's run only
  ControlFigures control;
  VisionFigures vision;
  /// The sections of the run's other observers (RunObserver::section(), ::summarize()), each a JSON
  /// object's text by its summary.json key (e.g. "motion"); written, not read back (readSummary).
  std::map<std::string, std::string> sections;

  /// What a run must do to count as a success, everywhere a run is judged (summary.json, the console
  /// line, sweep.json's success_rate, the tests): the goal reached, neither the tool nor the goal ever
  /// hidden, nothing of the robot touching anything (collision_ticks 0) and no joint-limit violation. A
  /// run without the world's truth (a real robot) is no success: nothing says it was.
  bool success() const {
    return truth && truth->goal_reached && truth->occluded_ticks == 0 && truth->collision_ticks == 0 &&
           run.joint_limit_violations == 0;
  }
};

/// Writes summary.json.
void writeSummary(const RunSummary& summary, const std::string& file);

/// Reads a summary.json back (what writeSummary wrote; a sweep's merge joins shards from them). Throws
/// std::runtime_error naming the file and the key that is missing or of the wrong type.
RunSummary readSummary(const std::string& file);

}  // namespace clearview::app
