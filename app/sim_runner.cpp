#include "app/sim_runner.h"

#include "app/camera_view.h"
#include "app/controller_stats.h"
#include "app/output_files.h"
#include "app/run_motion.h"
#include "app/run_output.h"
#include "app/run_plots.h"
#include "app/run_recorder.h"
#include "app/run_vision.h"
#include "robots/robot_factory.h"
#include "robots/simulated_dual_arm.h"
#include "servo/servo_controller.h"
#include "teleop/scripted_master.h"

#include <visp3/core/vpImage.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

#include <unistd.h>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

/// Ramps the robot's velocity command to zero within the acceleration limits, then holds zero until its
/// measured velocity is (nearly) zero or 2 s have passed: a real robot on the wall clock, a simulated one
/// (`simulated`, the same robot) stepped tick by tick.
void bringToRest(Robot& robot, const DualArmModel& model, double dt, SimulatedDualArm* simulated = nullptr) {
  JointCommand cmd;
  cmd.velocity = robot.state().qd;
  const auto start = std::chrono::steady_clock::now();
  const long max_ticks = static_cast<long>(std::ceil(2.0 / dt));
  for (long k = 0;; ++k) {
    for (int j = 0; j < kDof; ++j) {
      const double dv = model.accelerationLimits()[j] * dt;
      cmd.velocity[j] -= std::clamp(cmd.velocity[j], -dv, dv);
    }
    robot.send(cmd);
    if (simulated)
      simulated->step(dt);
    else
      std::this_thread::sleep_until(start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                std::chrono::duration<double>((k + 1) * dt)));
    if ((cmd.velocity.cwiseAbs().maxCoeff() == 0 && robot.state().qd.cwiseAbs().maxCoeff() < 1e-3) ||
        (simulated ? k + 1 >= max_ticks : std::chrono::steady_clock::now() - start > std::chrono::seconds(2)))
      break;
  }
}

/// Whether a measured state lies beyond the model's position limits or (by more than 5 %, measurement
/// noise) its velocity limits.
bool beyondLimits(const DualArmModel& model, const RobotState& s) {
  return (s.q.array() < model.lowerLimits().array() - 1e-6).any() ||
         (s.q.array() > model.upperLimits().array() + 1e-6).any() ||
         (s.qd.array().abs() > 1.05 * model.velocityLimits().array()).any();
}

}  // namespace

std::string logSizeWarning(const std::string& file, long row_bytes, long rows, int decimation) {
  const double bytes = static_cast<double>(row_bytes) * static_cast<double>(rows);
  if (bytes <= kLogWarnBytes) return "";
  const long keep = static_cast<long>(std::ceil(bytes * decimation / kLogWarnBytes));
  char text[512];
  std::snprintf(text, sizeof text,
                "%s will take about %.1f GB (%ld rows of about %ld bytes); --set log.decimation=%ld keeps it "
                "under %.0f GB",
                file.c_str(), bytes / 1e9, rows, row_bytes, keep, kLogWarnBytes / 1e9);
  return text;
}

namespace {

std::unique_ptr<MasterDevice> scenarioOperator(const Scenario& sc) {
  if (!sc.operator_replay.empty()) return std::make_unique<CsvReplayMaster>(sc.operator_replay);
  ScriptedMaster::Config mc;
  mc.waypoints = sc.waypoints;
  mc.speed = sc.operator_speed;
  mc.give_up_time = sc.operator_give_up_s;
  if (sc.operator_held_reach) mc.held_reach = *sc.operator_held_reach;
  return std::make_unique<ScriptedMaster>(mc, sc.mapping);
}

void sleepUntil(std::chrono::steady_clock::time_point wall0, double t) {
  std::this_thread::sleep_until(wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                            std::chrono::duration<double>(t)));
}

/// The outputs of a run; `paced`: the loop keeps real-time pace (a real robot, --realtime); `simulated`: the
/// scenario's boxes are the world's.
RunOutputConfig outputConfig(const Scenario& sc, const SimOptions& opt, long ticks, bool paced,
                             bool simulated) {
  RunOutputConfig c;
  if (opt.files) c.log_file = (fs::path(opt.out_dir) / "log.csv").string();
  c.ticks = ticks;
  c.log_decimation = sc.log_decimation;
  c.fov_margin_px = sc.controller.fov_margin;
  c.vision_rate_hz = sc.vision_rate_hz;
  c.live = opt.live;
  c.live_plot = opt.live_plot;
  c.record = opt.record;
  c.record_camera = opt.record_camera;
  c.save_view = opt.files;
  c.paced = paced;
  // A loop at real-time pace needs the ring's slack to ride out the outputs' hiccups (a slow disk write);
  // one as fast as it can only waits for room when the ring is full, whatever its size, and a large ring
  // costs it page faults (docs/decisions.md, "A headless run's output ring of 64 ticks"). Headless is also
  // `sim` asked for its window where there is no display.
  if (!paced && !CameraView::opensWindow(opt.live)) c.capacity = 64;
  c.mcap.file = opt.mcap;
  if (opt.files) c.scene_picture = (fs::path(opt.out_dir) / "scene.png").string();
  c.mcap.scenario = &sc;
  c.mcap.world_truth = simulated;
  c.mcap.vision_rate_hz = sc.vision_rate_hz;
  c.mcap.images = sc.vision_source != VisionSourceKind::truth;
  if (const std::string why = unsafeReason(sc.controller); !why.empty())
    c.warning = "UNSAFE: " + why.substr(0, why.find(':'));
  return c;
}

/// One run: the robot (simulated or real), the controller, the operator, the vision and the outputs, a
/// tick at a time.
class RunLoop {
 public:
  RunLoop(const Scenario& sc, const SimOptions& opt, std::chrono::steady_clock::time_point wall0)
      : sc_(sc),
        opt_(opt),
        wall0_(wall0),
        dt_(1.0 / sc.controller.control_rate_hz),
        ticks_(static_cast<long>(std::llround(sc.duration / dt_))),
        model_(loadRobotModel(sc)),
        world_model_(loadWorldModel(sc)),
        owned_robot_(opt.robot ? nullptr : createRobot("sim", model_, simulatedSetup(sc))),
        robot_(opt.robot ? *opt.robot : *owned_robot_),
        simulated_(dynamic_cast<SimulatedDualArm*>(&robot_)),
        controller_(createController(model_, sc.camera, sc.controller)),
        scripted_(scenarioOperator(sc)),
        operator_(opt.master ? *opt.master : *scripted_),
        mapping_(sc.mapping),
        vision_(sc, realtime(), wall0) {
    if (!opt.record_camera.empty() && !vision_.image())
      throw std::invalid_argument(
          "--record-camera needs vision.source=rendered (there is no camera image otherwise)");
    run_.scenario = sc.name;
    run_.controller_mode = toString(sc.controller.mode);
    run_.unsafe = unsafeSafetyLayers(sc.controller);
    run_.occlusion_mode = toString(sc.controller.occlusion);
    run_.solver = sc.controller.solver;
    if (!simulated_) run_.robot = "external";
    // The observers, in the order they see a tick: the referee first (it fills in the truth the others
    // read), and only with a simulated robot: the scenario's boxes describe no real cell. A new one is one
    // line here.
    if (simulated_) recorder_ = std::make_unique<RunRecorder>(sc, world_model_);
    observers_ = {recorder_.get(), &stats_, &motion_};
    observers_.erase(std::remove(observers_.begin(), observers_.end(), nullptr), observers_.end());
    RunOutputConfig output = outputConfig(sc, opt, ticks_, realtime(), simulated_);
    output.observe = [this](OutputTick& row) {
      for (RunObserver* o : observers_)
        o->tick(row);
    };
    output_ = std::make_unique<RunOutput>(sc.camera, output);
  }

  long ticks() const { return ticks_; }
  /// The run's summary, complete after finish() or abandon().
  const RunSummary& summary() const { return summary_; }
  /// Stopped from outside (Ctrl-C) before tick k.
  void interrupt() { run_.interrupted = true; }

  /// Tick k; false when the run ends after it (the operator quit, a robot fault).
  bool tick(long k);
  /// Brings a real robot to rest (before the logs close), and a simulated one when asked to
  /// (SimOptions::rest_at_end).
  void bringRobotToRest() {
    if (!simulated_)
      bringToRest(robot_, model_, dt_);
    else if (opt_.rest_at_end)
      bringToRest(robot_, model_, dt_, simulated_);
  }
  /// After the last tick k - 1: closes the outputs and completes the summary.
  void finish(long k);
  /// On the way out of a run failed at tick k: the robot to rest, then what was logged is kept and the
  /// summary written with the cause. Never throws (what cannot be written is said on stderr).
  void abandon(long k, const std::string& cause) {
    loop_end_ = std::chrono::steady_clock::now();
    bringRobotToRest();
    output_->abandon();
    run_.failure = cause;
    try {
      completeSummary(k);
      writeSummary(summary_, (fs::path(opt_.out_dir) / "summary.json").string());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "clearview: after the failure, %s\n", e.what());
    }
  }

 private:
  /// The summary after tick k - 1: the loop's figures, then each observer's and the vision's.
  void completeSummary(long k);
  /// The run keeps real-time pace: asked to, or a real robot (which runs on its own clock).
  bool realtime() const { return opt_.realtime || !simulated_; }
  static RobotSetup simulatedSetup(const Scenario& sc) {
    RobotSetup setup;
    setup.q0 = sc.q0;
    setup.simulated.latency_ticks = sc.robot_latency_ticks;
    setup.simulated.lag_s = sc.robot_lag_s;
    return setup;
  }
  MasterCommand readOperator(double t);
  /// The TCP's figures of the tick, from the robot as the simulated world has it (world_model_).
  void tcpFigures(OutputTick& row) const;
  /// The haptic cue for the master (its velocity reference against the TCP's) and its faults.
  void tellOperator(const MasterCommand& command, const ControlOutput& out);
  /// The live window's keys and clicks; false when the operator quit.
  bool handleEvents();
  void printProgress(long k, double t, FsmStateId state);

  const Scenario& sc_;
  const SimOptions& opt_;
  std::chrono::steady_clock::time_point wall0_;
  std::chrono::steady_clock::time_point loop_end_ = std::chrono::steady_clock::now();  ///< the last tick done
  double dt_;
  long ticks_;
  DualArmModel model_;        ///< the controller's: the robot file, or camera.mount's camera
  DualArmModel world_model_;  ///< the simulated world's: the robot file's camera off by camera.mount_error
  std::unique_ptr<Robot> owned_robot_;  ///< the simulated YuMi, unless the options bring a robot
  Robot& robot_;
  SimulatedDualArm* simulated_;  ///< the robot, when it is simulated: the loop steps it
  std::unique_ptr<ServoController> controller_;
  std::unique_ptr<MasterDevice> scripted_;
  MasterDevice& operator_;
  MasterMapping mapping_;
  RunVision vision_;
  RunFigures run_;  ///< the loop's own figures
  RunSummary summary_;
  std::unique_ptr<RunRecorder> recorder_;  ///< the referee: a simulated robot's run only
  ControllerStats stats_{sc_.controller.control_rate_hz, sc_.controller.collision_config.security, ticks_};
  MotionObserver motion_{dt_};
  std::vector<RunObserver*> observers_;  ///< recorder_ first, then the others
  std::unique_ptr<RunOutput> output_;    ///< after the observers: its thread stops first
  OutputTick row_;
  FsmStateId state_ = FsmStateId::setup;
  bool teleop_on_ = true;  ///< the live window's t key stops and restarts teleoperation
  long external_limit_ticks_ = 0;
  int last_percent_ = -1;
  const bool tty_ = isatty(fileno(stderr)) != 0;  ///< stderr is a terminal: progress redraws in place
};

MasterCommand RunLoop::readOperator(double t) {
  // Teleoperation is enabled once the setup phase is over.
  SlaveView slave;
  slave.b_tcp = model_.bMtcp(ArmRole::tool).translation();
  slave.bRc = model_.bMc().linear();
  const bool teleop = state_ != FsmStateId::setup && teleop_on_;
  const MasterReading reading = teleop ? operator_.read(t, slave) : MasterReading();
  MasterCommand command;
  command.velocity_c = mapping_.map(reading, dt_);
  command.enabled = teleop && reading.enabled;
  return command;
}

void RunLoop::tellOperator(const MasterCommand& command, const ControlOutput& out) {
  HapticCue cue;
  if (command.enabled) {
    const Eigen::Vector3d tcp_c =
        model_.bMc().linear().transpose() * model_.tcpVelocity(ArmRole::tool).head<3>();
    cue.velocity_error = mapping_.config().cRm.transpose() * (command.velocity_c - tcp_c);
    cue.held = out.sliding || out.holding;
  }
  operator_.feedback(cue);
  if (run_.master_fault.empty()) {
    run_.master_fault = operator_.fault();
    if (!run_.master_fault.empty())
      std::fprintf(stderr, "\nclearview: master fault: %s (teleoperation stopped)\n",
                   run_.master_fault.c_str());
  }
}

void RunLoop::tcpFigures(OutputTick& row) const {
  const Eigen::Isometry3d& bMc = world_model_.bMc();
  const Eigen::Vector3d tcp = world_model_.bMtcp(ArmRole::tool).translation();
  row.tcp_velocity_c = bMc.linear().transpose() * world_model_.tcpVelocity(ArmRole::tool).head<3>();
  // As is, even behind the camera (log.csv's tool_u, tool_v say where the projection falls).
  const Eigen::Vector3d ct = bMc.inverse() * tcp;
  row.tool_uv = sc_.camera.toPixel({ct.x() / ct.z(), ct.y() / ct.z()});
  row.tcp_b = tcp;
  row.camera_b = bMc.translation();
}

bool RunLoop::handleEvents() {
  ViewEvent e;
  bool go_on = true;
  while (output_->takeEvent(e)) {
    const std::string key = e.key;
    if (e.kind == ViewEvent::Kind::quit) {
      go_on = false;
    } else if (e.kind == ViewEvent::Kind::click) {
      vision_.pick(e.click);
    } else if (key == "t" || key == "T") {
      teleop_on_ = !teleop_on_;
      std::fprintf(stderr, "\nclearview: teleoperation %s\n", teleop_on_ ? "on" : "off");
    } else if (key == "e" || key == "E") {
      run_.estop = true;
      go_on = false;
      std::fprintf(stderr, "\nclearview: e-stop\n");
    } else if (opt_.keyboard) {
      opt_.keyboard->key(key);
    }
  }
  return go_on;
}

void RunLoop::printProgress(long k, double t, FsmStateId state) {
  if (!opt_.progress) return;
  const int percent = static_cast<int>(100 * (k + 1) / ticks_);
  if (percent / 10 != last_percent_ / 10) {
    // On a terminal the line redraws in place; into a file or a pipe, one line every tenth.
    std::fprintf(stderr, "%ssim %s: %3d%%  t = %5.1f s  state %s%s", tty_ ? "\r" : "", sc_.name.c_str(),
                 percent, t, letter(state), tty_ ? "" : "\n");
    std::fflush(stderr);
  }
  last_percent_ = percent;
}

bool RunLoop::tick(long k) {
  const double t = k * dt_;
  const RobotState rs = robot_.state();
  model_.update(rs.q, rs.qd);
  if (!simulated_ && beyondLimits(model_, rs)) ++external_limit_ticks_;
  world_model_.update(rs.q, rs.qd);
  vision_.step(t, dt_, world_model_, model_);

  const MasterCommand command = readOperator(t);
  if (opt_.on_controller_input) opt_.on_controller_input(t, rs, vision_.current(), command);
  const ControlOutput out = controller_->tick(t, rs, vision_.current(), command);
  robot_.send(out.command);
  tellOperator(command, out);
  if (!simulated_) {  // a real robot's fault ends the run (the simulator's clamps are counted at the end)
    const std::vector<Fault> faults = robot_.takeFaults();
    if (!faults.empty()) {
      run_.robot_fault = faults.front().describe();
      std::fprintf(stderr, "\nclearview: robot fault: %s\n", run_.robot_fault.c_str());
    }
  }
  if (opt_.on_qp && controller_->lastProblem()) opt_.on_qp(k, *controller_->lastProblem());
  state_ = out.state;

  // The loop's side of the tick; the referee (RunRecorder, the outputs' observer) adds the truth.
  tcpFigures(row_);
  row_.k = k;
  row_.t = t;
  row_.q = rs.q;
  row_.qd = rs.qd;
  row_.master_velocity_c = command.velocity_c;
  row_.command_enabled = command.enabled;
  row_.goal_lost = vision_.current().goal_lost;
  row_.occluder_lost = vision_.current().anyOccluderLost();
  row_.failure_cause[0] = row_.failure_rows[0] = '\0';
  if (out.qp.fallback != QpFallback::none) {
    std::snprintf(row_.failure_cause, sizeof row_.failure_cause, "%s",
                  controller_->failureCause(out).c_str());
    std::snprintf(row_.failure_rows, sizeof row_.failure_rows, "%s", controller_->failureRows(out).c_str());
  }
  row_.out = out;
  row_.logged = k % sc_.log_decimation == 0;
  if (!opt_.mcap.empty() || (opt_.files && !simulated_)) {  // drawn: the MCAP's scene, a real robot's picture
    const Observation& seen = vision_.current();
    row_.measured_count = seen.occluder_count;
    for (int i = 0; i < seen.occluder_count; ++i)
      row_.measured[static_cast<size_t>(i)] = seen.occluders[static_cast<size_t>(i)].solid;
  }
  row_.last = k + 1 == ticks_;
  output_->push(row_, vision_.newImage() && output_->wantsImages() ? vision_.image() : nullptr);
  if (!handleEvents()) {
    run_.interrupted = true;
    return false;
  }

  if (simulated_) simulated_->step(dt_);
  if (!simulated_ || output_->paced()) sleepUntil(wall0_, t + dt_);  // a real robot runs on its own clock
  printProgress(k, t, out.state);
  return run_.robot_fault.empty();
}

void RunLoop::finish(long k) {
  loop_end_ = std::chrono::steady_clock::now();  // the run's pace: the outputs' closing is not part of it
  if (opt_.progress && tty_) std::fprintf(stderr, "\n");
  bringRobotToRest();  // the robot first, then the logs
  output_->finish();
  CameraView& view = output_->view();
  if (!opt_.screenshot.empty()) run_.screenshot_std = view.screenshot(opt_.screenshot);
  completeSummary(k);
  writeSummary(summary_, (fs::path(opt_.out_dir) / "summary.json").string());
  if (opt_.files) view.save((fs::path(opt_.out_dir) / "camera_view.png").string());
  if (opt_.plots) renderPlots(opt_.out_dir, sc_);
}

void RunLoop::completeSummary(long k) {
  run_.final_joint_speed = robot_.state().qd.cwiseAbs().maxCoeff();
  run_.ticks = k;
  run_.sim_time_s = k * dt_;
  run_.output_dropped_ticks = output_->droppedTicks();
  // From the robot that ran: the simulator's clamps, or the ticks an external robot was measured beyond.
  run_.joint_limit_violations = simulated_
                                    ? static_cast<long>(simulated_->faultCount(FaultKind::position_limit) +
                                                        simulated_->faultCount(FaultKind::velocity_limit) +
                                                        simulated_->faultCount(FaultKind::acceleration_limit))
                                    : external_limit_ticks_;
  run_.link = robot_.linkCounters();
  if (opt_.master) run_.master = operator_.name();
  run_.master_counters = operator_.counters();
  run_.wall_time_s = std::chrono::duration<double>(loop_end_ - wall0_).count();

  summary_.run = run_;
  if (recorder_) summary_.truth = recorder_->figures();
  summary_.control = stats_.figures();
  summary_.vision = vision_.figures();
  for (const RunObserver* o : observers_) {
    if (o->section().empty()) continue;
    nlohmann::json section = nlohmann::json::object();
    o->summarize(section);
    summary_.sections[o->section()] = section.dump();
  }
}

}  // namespace

RunSummary runSimulation(const Scenario& sc, const SimOptions& opt) {
  checkWritableDirectory(opt.out_dir);  // summary.json always, the rest with opt.files
  RunLoop run(sc, opt, std::chrono::steady_clock::now());
  long k = 0;
  try {
    for (; k < run.ticks(); ++k) {
      if (opt.stop && opt.stop->load()) {
        run.interrupt();
        break;
      }
      if (!run.tick(k)) {
        ++k;
        break;
      }
    }
    run.finish(k);  // an output's failure may surface only here, as its thread is joined
  } catch (const std::exception& e) {
    // Whatever stopped the loop (a vision thread's failure handed over, an output's, a driver's, a bug):
    // the robot is brought to rest first, then what was logged is kept, then the failure goes on.
    if (opt.progress && isatty(fileno(stderr))) std::fprintf(stderr, "\n");
    run.abandon(k, e.what());
    throw;
  } catch (...) {
    if (opt.progress && isatty(fileno(stderr))) std::fprintf(stderr, "\n");
    run.abandon(k, "an unknown exception");
    throw;
  }
  return run.summary();
}

}  // namespace clearview::app
