#include "app/sim_runner.h"

#include "app/camera_view.h"
#include "app/output_files.h"
#include "app/recording.h"
#include "app/run_plots.h"
#include "app/run_recorder.h"
#include "app/run_vision.h"
#include "app/velocity_plot.h"
#include "robots/simulated_dual_arm.h"
#include "servo/controller.h"
#include "servo/ibvs_controller.h"
#include "teleop/scripted_master.h"

#include <visp3/core/vpImage.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

/// Ramps a real robot's velocity command to zero within the acceleration limits, then holds zero until its
/// measured velocity is (nearly) zero or 2 s have passed.
void bringToRest(Robot& robot, const DualArmModel& model, double dt) {
  JointCommand cmd;
  cmd.velocity = robot.state().qd;
  const auto start = std::chrono::steady_clock::now();
  for (long k = 0;; ++k) {
    for (int j = 0; j < kDof; ++j) {
      const double dv = model.accelerationLimits()[j] * dt;
      cmd.velocity[j] -= std::clamp(cmd.velocity[j], -dv, dv);
    }
    robot.send(cmd);
    std::this_thread::sleep_until(start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                              std::chrono::duration<double>((k + 1) * dt)));
    if ((cmd.velocity.cwiseAbs().maxCoeff() == 0 && robot.state().qd.cwiseAbs().maxCoeff() < 1e-3) ||
        std::chrono::steady_clock::now() - start > std::chrono::seconds(2))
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

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

void writeSummary(const SimSummary& s, const std::string& file) {
  nlohmann::json j;
  j["scenario"] = s.scenario;
  j["ticks"] = s.ticks;
  j["sim_time_s"] = s.sim_time_s;
  j["wall_time_s"] = s.wall_time_s;
  j["occluded_ticks"] = s.occluded_ticks;
  j["fov_exit_ticks"] = s.fov_exit_ticks;
  j["fov_exit_ticks_start"] = s.fov_exit_ticks_start;
  j["min_occlusion_margin_px"] = std::isfinite(s.min_occlusion_margin_px)
                                     ? nlohmann::json(s.min_occlusion_margin_px)
                                     : nlohmann::json(nullptr);
  j["goal_reached"] = s.goal_reached;
  j["time_to_goal_s"] = s.goal_reached ? nlohmann::json(s.time_to_goal_s) : nlohmann::json(nullptr);
  j["states"] = s.states;
  j["master_tracking_rms"] = s.master_tracking_rms;
  j["joint_limit_violations"] = s.joint_limit_violations;
  j["qp_failures"] = s.qp_failures;
  j["qp_failures_by_cause"] = s.qp_failures_by_cause;
  j["inside_events"] = s.inside_events;
  j["solve_us"] = {{"p50", s.solve_p50_us}, {"p99", s.solve_p99_us}, {"max", s.solve_max_us}};
  j["real_time_factor"] = s.wall_time_s > 0 ? s.sim_time_s / s.wall_time_s : 0.0;
  j["hold_ticks"] = s.hold_ticks;
  j["vision"] = {{"source", s.vision_source},
                 {"frames", s.vision_frames},
                 {"goal_seen_frames", s.goal_seen_frames},
                 {"occluder_seen_frames", s.occluder_seen_frames},
                 {"goal_detectable_frames", s.goal_detectable_frames},
                 {"goal_found_when_detectable", s.goal_found_when_detectable},
                 {"occluder_detectable_frames", s.occluder_detectable_frames},
                 {"occluder_found_when_detectable", s.occluder_found_when_detectable},
                 {"goal_lost_ticks", s.goal_lost_ticks},
                 {"occluder_lost_ticks", s.occluder_lost_ticks},
                 {"goal_error_px", {{"p50", s.goal_error_px_p50}, {"max", s.goal_error_px_max}}},
                 {"tracker_ms", {{"p50", s.vision_ms_p50}, {"p99", s.vision_ms_p99}}},
                 {"render_ms_p50", s.render_ms_p50}};
  j["interrupted"] = s.interrupted;
  j["robot"] = s.robot;
  j["estop"] = s.estop;
  j["robot_fault"] = s.robot_fault.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.robot_fault);
  if (!s.link.empty()) j["link"] = s.link;
  j["controller"] = {{"mode", s.controller_mode}, {"occlusion", s.occlusion_mode}, {"solver", s.solver}};
  std::ofstream out(file);
  out << j.dump(2) << "\n";
  out.close();
  if (!out) throw std::runtime_error(file + ": the summary could not be written");
}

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

/// The controller of the scenario's mode behind one call: the QP controller (qp-fsm, qp-no-occlusion) or
/// the IBVS baseline.
class AnyController {
 public:
  AnyController(const DualArmModel& model, const Scenario& sc) {
    if (sc.controller.mode == ControllerMode::ibvs)
      ibvs_ = std::make_unique<IbvsController>(model, sc.camera, sc.controller);
    else
      qp_ = std::make_unique<Controller>(model, sc.camera, sc.controller);
  }
  ControlOutput tick(double t, const RobotState& rs, const Observation& obs, const MasterCommand& command) {
    return qp_ ? qp_->tick(t, rs, obs, command) : ibvs_->tick(t, rs, obs, command);
  }
  const ServoContext& context() const { return qp_ ? qp_->context() : ibvs_->context(); }
  /// The QP controller's context (what the log shows of the features), null for IBVS.
  const ServoContext* qpContext() const { return qp_ ? &qp_->context() : nullptr; }
  std::string failureCause(const ControlOutput& out) const {
    return qp_ ? qp_->failureCause(out) : std::string(toString(out.qp.status));
  }
  const QpProblem* lastProblem() const { return qp_ ? &qp_->lastProblem() : nullptr; }

 private:
  std::unique_ptr<Controller> qp_;
  std::unique_ptr<IbvsController> ibvs_;
};

std::unique_ptr<MasterDevice> scenarioOperator(const Scenario& sc) {
  if (!sc.operator_replay.empty()) return std::make_unique<CsvReplayMaster>(sc.operator_replay);
  ScriptedMaster::Config mc;
  mc.waypoints = sc.waypoints;
  mc.speed = sc.operator_speed;
  return std::make_unique<ScriptedMaster>(mc, sc.mapping);
}

/// The camera view: drawn at the vision rate when live or recorded (and on the last tick, for the run
/// directory); live, it paces the run to real time and takes the operator's keys and clicks.
class RunView {
 public:
  RunView(const Scenario& sc, const SimOptions& opt, std::chrono::steady_clock::time_point wall0)
      : opt_(opt),
        wall0_(wall0),
        window_(sc.camera, opt.live),
        period_(1.0 / sc.vision_rate_hz),
        recording_(opt.record, sc.vision_rate_hz) {
    if (opt.live && !window_.isLive())
      std::fprintf(stderr, "clearview sim: no display ($DISPLAY unset): running headless\n");
    if (window_.isLive())
      std::fprintf(stderr, "clearview sim: live camera view open (q in the window stops)\n");
    if (window_.isLive() && opt.live_plot) plot_ = std::make_unique<VelocityPlot>();
  }

  bool teleopOn() const { return teleop_on_; }

  /// One tick; false when the operator quit (q, e-stop, window closed).
  bool update(double t, bool last_tick, const ServoContext& context, const ControlOutput& out,
              const Eigen::Vector2d& tool_uv, RunVision& vision, const MasterCommand& command,
              const Eigen::Vector3d& tcp_c, SimSummary& sum) {
    window_.track(context, tool_uv);
    if (!(((window_.isLive() || recording_.active()) && t + 1e-12 >= next_) || last_tick)) return true;
    if (const vpImage<unsigned char>* image = vision.image()) window_.setBackground(*image);
    window_.render(t, context, tool_uv, out);
    next_ += period_;
    recording_.add(window_.image());
    if (!window_.isLive()) return true;
    std::this_thread::sleep_until(wall0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                               std::chrono::duration<double>(t)));
    bool quit = !window_.show();
    for (const std::string& key : window_.takeKeys()) {
      if (key == "t" || key == "T") {
        teleop_on_ = !teleop_on_;
        std::fprintf(stderr, "\nclearview: teleoperation %s\n", teleop_on_ ? "on" : "off");
      } else if (key == "e" || key == "E") {
        sum.estop = true;
        quit = true;
        std::fprintf(stderr, "\nclearview: e-stop\n");
      } else if (opt_.keyboard) {
        opt_.keyboard->key(key);
      }
    }
    for (const Eigen::Vector2d& click : window_.takeClicks())
      vision.pick(click);
    if (plot_) plot_->add(t, command.velocity_c, tcp_c);
    return !quit;
  }

  void closeRecording() { recording_.close(); }
  void abandonRecording() { recording_.abandon(); }
  CameraView& window() { return window_; }

 private:
  const SimOptions& opt_;
  std::chrono::steady_clock::time_point wall0_;
  CameraView window_;
  double period_, next_ = 0.0;
  Recording recording_;
  std::unique_ptr<VelocityPlot> plot_;
  bool teleop_on_ = true;  ///< the live window's t key stops and restarts teleoperation
};

void sleepUntil(std::chrono::steady_clock::time_point wall0, double t) {
  std::this_thread::sleep_until(wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                            std::chrono::duration<double>(t)));
}

}  // namespace

SimSummary runSimulation(const Scenario& sc, const SimOptions& opt) {
  checkWritableDirectory(opt.out_dir);  // summary.json always, the rest with opt.files
  const auto wall0 = std::chrono::steady_clock::now();
  const double dt = 1.0 / sc.controller.control_rate_hz;
  const long ticks = static_cast<long>(std::llround(sc.duration / dt));

  DualArmModel model = DualArmModel::load(sc.robot_model);
  SimulatedDualArmConfig robot_config;
  robot_config.latency_ticks = sc.robot_latency_ticks;
  SimulatedDualArm robot(model, sc.q0, robot_config);
  AnyController controller(model, sc);
  const std::unique_ptr<MasterDevice> scripted = scenarioOperator(sc);
  MasterDevice& operator_device = opt.master ? *opt.master : *scripted;
  MasterMapping mapping(sc.mapping);
  RunVision vision(sc, opt.realtime || opt.robot, wall0, opt.record_camera);

  SimSummary sum;
  sum.scenario = sc.name;
  sum.controller_mode = toString(sc.controller.mode);
  sum.occlusion_mode = toString(sc.controller.occlusion);
  sum.solver = sc.controller.solver;
  RunRecorder recorder(sc, opt.out_dir, opt.files, ticks, sum);
  RunView view(sc, opt, wall0);
  FsmStateId state = FsmStateId::setup;
  int last_percent = -1;
  long k = 0, external_limit_ticks = 0;
  try {
    for (; k < ticks; ++k) {
      if (opt.stop && opt.stop->load()) {
        sum.interrupted = true;
        break;
      }
      const double t = k * dt;
      const RobotState rs = opt.robot ? opt.robot->state() : robot.state();
      model.update(rs.q, rs.qd);
      if (opt.robot && beyondLimits(model, rs)) ++external_limit_ticks;
      vision.step(t, dt, model);

      // The operator: teleoperation is enabled once the setup phase is over.
      SlaveView slave;
      slave.b_tcp = model.bMtcp(ArmRole::tool).translation();
      slave.bRc = model.bMc().linear();
      const bool teleop = state != FsmStateId::setup && view.teleopOn();
      const MasterReading reading = teleop ? operator_device.read(t, slave) : MasterReading();
      MasterCommand command;
      command.velocity_c = mapping.map(reading, dt);
      command.enabled = teleop && reading.enabled;

      const ControlOutput out = controller.tick(t, rs, vision.current(), command);
      if (opt.robot) {
        opt.robot->send(out.command);
        const std::vector<Fault> faults = opt.robot->takeFaults();
        if (!faults.empty()) {
          sum.robot_fault = faults.front().describe();
          std::fprintf(stderr, "\nclearview: robot fault: %s\n", sum.robot_fault.c_str());
        }
      } else {
        robot.send(out.command);
      }
      if (opt.on_qp && controller.lastProblem()) opt.on_qp(k, *controller.lastProblem());
      state = out.state;

      TickRecord record;
      record.k = k;
      record.t = t;
      record.robot = &rs;
      record.command = &command;
      record.out = &out;
      record.observation = &vision.current();
      record.qp_context = controller.qpContext();
      if (out.qp.fallback != QpFallback::none) record.failure_cause = controller.failureCause(out);
      recorder.tick(model, record);
      if (!view.update(t, k + 1 == ticks, controller.context(), out, recorder.toolPixel(), vision, command,
                       recorder.tcpVelocityInCamera(), sum)) {
        sum.interrupted = true;
        ++k;
        break;
      }

      if (opt.robot) {  // a real robot runs on its own clock: keep pace with it
        sleepUntil(wall0, t + dt);
        if (!sum.robot_fault.empty()) {
          ++k;
          break;
        }
      } else {
        robot.step(dt);
        if (opt.realtime) sleepUntil(wall0, t + dt);
      }
      if (opt.progress) {
        const int percent = static_cast<int>(100 * (k + 1) / ticks);
        if (percent / 10 != last_percent / 10) {
          std::fprintf(stderr, "\rsim %s: %3d%%  t = %5.1f s  state %s", sc.name.c_str(), percent, t,
                       letter(out.state));
          std::fflush(stderr);
        }
        last_percent = percent;
      }
    }
  } catch (...) {
    // Whatever stopped the loop (a vision thread's failure handed over, a driver's, a bug): the robot is
    // brought to rest first, then what was logged is kept, then the failure goes on to the command.
    if (opt.progress) std::fprintf(stderr, "\n");
    if (opt.robot) bringToRest(*opt.robot, model, dt);
    recorder.flush();
    view.abandonRecording();
    throw;
  }
  if (opt.progress) std::fprintf(stderr, "\n");
  if (opt.robot) bringToRest(*opt.robot, model, dt);  // the robot first, then the logs
  if (!opt.screenshot.empty()) sum.screenshot_std = view.window().screenshot(opt.screenshot);
  recorder.finish();
  view.closeRecording();
  vision.closeRecording();
  vision.summarize(sum);
  sum.ticks = k;
  sum.sim_time_s = k * dt;
  if (opt.robot) sum.robot = "external";
  // From the robot that ran: the simulator's clamps, or the ticks an external robot was measured beyond.
  sum.joint_limit_violations = opt.robot ? external_limit_ticks
                                         : static_cast<long>(robot.faultCount(FaultKind::position_limit) +
                                                             robot.faultCount(FaultKind::velocity_limit) +
                                                             robot.faultCount(FaultKind::acceleration_limit));
  sum.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (opt.complete_summary) opt.complete_summary(sum);
  writeSummary(sum, (fs::path(opt.out_dir) / "summary.json").string());
  if (opt.files) view.window().save((fs::path(opt.out_dir) / "camera_view.png").string());
  if (opt.plots) renderPlots(opt.out_dir, sc);
  return sum;
}

}  // namespace clearview::app
