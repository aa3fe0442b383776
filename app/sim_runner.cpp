#include "app/sim_runner.h"

#include "app/camera_view.h"
#include "app/output_files.h"
#include "app/run_plots.h"
#include "app/velocity_plot.h"
#include "robots/simulated_dual_arm.h"
#include "servo/controller.h"
#include "servo/ibvs_controller.h"
#include "servo/image_point.h"
#include "teleop/scripted_master.h"
#include "tracking/camera_capture.h"
#include "tracking/vision_thread.h"

#include <visp3/core/vpImage.h>
#include <visp3/io/vpVideoWriter.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <thread>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

/// A camera frame's measurements, stamped with its capture time.
struct Frame {
  double time = 0;
  Observation observation;
};

ObservedPoint project(const DualArmModel& model, const CameraIntrinsics& cam, const Eigen::Vector3d& bP,
                      double noise_px, std::mt19937& rng) {
  ObservedPoint p = observe(cam, model.bMc().inverse() * bP, 0.02);  // nearer than 2 cm: not seen
  if (!p.valid) return p;
  std::normal_distribution<double> n(0.0, 1.0);
  if (noise_px > 0) p.uv += noise_px * Eigen::Vector2d(n(rng), n(rng));
  return p;
}

/// Moves the measured points by their image motion over dt (the camera's known motion through the
/// interaction matrix, and the occluder's known velocity): how the 250 Hz loop uses 20 Hz measurements.
void propagate(const DualArmModel& model, const CameraIntrinsics& cam, Observation& obs, double dt) {
  auto advance = [&](ObservedPoint& p, const Eigen::Vector3d& b_velocity) {
    if (!p.valid) return;
    const Eigen::Vector2d xy = cam.toNormalized(p.uv);
    const Eigen::Vector3d cP(xy.x() * p.depth, xy.y() * p.depth, p.depth);
    const PointMotion m = imagePointMotion(model, cam, cP, PointCarrier::world, b_velocity);
    const Vector6d& v = model.cameraVelocity();
    const Eigen::Vector3d Pdot =
        -v.head<3>() - v.tail<3>().cross(cP) + model.bMc().linear().transpose() * b_velocity;
    p.uv += m.rate * dt;
    p.depth += Pdot.z() * dt;
  };
  for (int i = 0; i < obs.goal_count; ++i)
    advance(obs.goal[i], Eigen::Vector3d::Zero());
  for (int i = 0; i < obs.occluder_count; ++i)
    advance(obs.occluder[i], obs.occluder_velocity);
}

/// The synthetic camera and the tracker: renders the world from the camera arm's camera, hands the image
/// to the tracker's thread, and turns its result into measurements. The tool marker (when the scene has
/// one) rides on the tool arm's TCP.
class RenderedVision {
 public:
  explicit RenderedVision(const Scenario& sc) : scene_(*sc.scene), camera_(sc.camera) {
    renderer_ = std::make_unique<SceneRenderer>(sc.camera, scene_.family, sc.renderer);
    goal_ = renderer_->addObject(sc.goal.scaledModel(), scene_.find(ObjectRole::goal)->tags);
    occluder_ = renderer_->addObject(sc.occluder.scaledModel(), scene_.find(ObjectRole::occluder)->tags);
    if (const SceneObject* marker = scene_.find(ObjectRole::tool)) {
      marker_ = renderer_->addObject(marker->model, marker->tags);
      tcpMmarker_ = marker->tcpMo;
      marker_object_ = static_cast<int>(marker - scene_.objects.data());
    }
    thread_ = std::make_unique<VisionThread>(std::make_unique<ObjectTracker>(scene_, camera_, sc.tracker),
                                             /*drop_when_busy=*/false);
  }

  void capture(double t, const DualArmModel& model, const Scenario& sc) {
    auto at = [](const Eigen::Vector3d& p) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation() = p;
      return T;
    };
    const Eigen::Isometry3d bMgoal = at(sc.goal.centreAt(t)), bMocc = at(sc.occluder.centreAt(t));
    const Eigen::Isometry3d bMmarker = model.bMtcp(ArmRole::tool) * tcpMmarker_;
    renderer_->setPose(goal_, bMgoal);
    renderer_->setPose(occluder_, bMocc);
    if (marker_ >= 0) renderer_->setPose(marker_, bMmarker);
    // What a perfect tracker could find in this image: the truth's own Expected.
    const Eigen::Isometry3d cMb = model.bMc().inverse();
    const SceneObject* goal = scene_.find(ObjectRole::goal);
    const SceneObject* occluder = scene_.find(ObjectRole::occluder);
    const SceneObject* marker = scene_.find(ObjectRole::tool);
    const PlacedSolid goal_at{&goal->model, cMb * bMgoal}, occluder_at{&occluder->model, cMb * bMocc};
    std::vector<PlacedSolid> in_front_of_goal{occluder_at}, in_front_of_occluder{goal_at};
    if (marker) {
      in_front_of_goal.push_back({&marker->model, cMb * bMmarker});
      in_front_of_occluder.push_back(in_front_of_goal.back());
    }
    Expected detectable;
    detectable.goal = tagsExpectedVisible(*goal, goal_at.cMo, camera_, in_front_of_goal);
    detectable.occluder = tagsExpectedVisible(*occluder, occluder_at.cMo, camera_, in_front_of_occluder);
    detectable_at_capture_.emplace_back(t, detectable);
    const auto t0 = std::chrono::steady_clock::now();
    renderer_->render(model.bMc(), image_);
    render_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    thread_->submit(t, image_);
    bMc_at_capture_.emplace_back(t, model.bMc());
  }

  /// The measurements of the frame captured at t (waits for the tracker: the simulation stays
  /// deterministic whatever the machine's speed).
  Observation result(double t) {
    const VisionResult r = thread_->waitFor(t);
    processing_ms.push_back(r.processing_ms);
    last_tags_ = r.tag_detections;
    while (!bMc_at_capture_.empty() && bMc_at_capture_.front().first < t)
      bMc_at_capture_.pop_front();
    if (bMc_at_capture_.empty())
      throw std::logic_error("RenderedVision::result: no camera pose recorded for the frame at " +
                             std::to_string(t) + " s");
    while (!detectable_at_capture_.empty() && detectable_at_capture_.front().first < t)
      detectable_at_capture_.pop_front();
    if (!detectable_at_capture_.empty()) detectable = detectable_at_capture_.front().second;
    const Eigen::Isometry3d bMc = bMc_at_capture_.front().second;
    for (size_t i = 0; i < r.estimates.size(); ++i)
      if (r.estimates[i].found) {
        last_bMo_[i] = {t, bMc * r.estimates[i].cMo};
        motion_[i].add(t, last_bMo_[i].second.translation());
      }
    Observation obs = toObservation(scene_, r.estimates, camera_, t);
    for (size_t i = 0; i < scene_.objects.size(); ++i)
      if (scene_.objects[i].role == ObjectRole::occluder) obs.occluder_velocity = motion_[i].velocity();
    return obs;
  }

  /// Should the tracker find the goal and the occluder now, where they are predicted from their last
  /// sighting and estimated velocity?
  /// Never seen: yes (the scenario puts them in view).
  /// An object's tags hidden behind another object where that one is believed to be (the tool marker
  /// where the robot puts it) are not expected either.
  Expected expected(const DualArmModel& model, double now) {
    Expected e;
    const Eigen::Isometry3d cMb = model.bMc().inverse();
    std::vector<PlacedSolid> believed(scene_.objects.size());
    for (size_t i = 0; i < scene_.objects.size(); ++i) {
      const auto it = last_bMo_.find(i);
      if (static_cast<int>(i) == marker_object_) {
        believed[i] = {&scene_.objects[i].model, cMb * model.bMtcp(ArmRole::tool) * tcpMmarker_};
      } else if (it != last_bMo_.end()) {
        // Moved on at its estimated velocity, for at most the estimator's window: beyond, the velocity
        // is as old as the sighting (measured: a static goal's last, partly hidden, sightings gave it 2
        // cm/s, and its belief drifted on until the camera was held for a goal believed in view).
        Eigen::Isometry3d bMo = it->second.second;
        bMo.translation() += motion_[i].velocity() * std::min(now - it->second.first, motion_[i].window());
        believed[i] = {&scene_.objects[i].model, cMb * bMo};
      }
    }
    std::vector<PlacedSolid> hiders;
    for (size_t i = 0; i < scene_.objects.size(); ++i) {
      if (!last_bMo_.count(i)) continue;
      hiders.clear();
      for (size_t j = 0; j < believed.size(); ++j)
        if (j != i && believed[j].model) hiders.push_back(believed[j]);
      const bool visible = tagsExpectedVisible(scene_.objects[i], believed[i].cMo, camera_, hiders);
      if (scene_.objects[i].role == ObjectRole::goal) e.goal = visible;
      if (scene_.objects[i].role == ObjectRole::occluder) e.occluder = visible;
    }
    return e;
  }

  const vpImage<unsigned char>& image() const { return image_; }
  Scene& scene() { return scene_; }
  const std::vector<TagDetection>& lastTags() const { return last_tags_; }

  std::vector<double> processing_ms, render_ms;
  /// Could the last result's image show a tag of the goal, of the occluder, wholly and unhidden (from the
  /// simulated world's truth)?
  Expected detectable;

 private:
  Scene scene_;
  CameraIntrinsics camera_;
  std::unique_ptr<SceneRenderer> renderer_;
  std::unique_ptr<VisionThread> thread_;
  int goal_ = -1, occluder_ = -1, marker_ = -1;
  int marker_object_ = -1;  ///< the tool marker's index in scene_.objects
  Eigen::Isometry3d tcpMmarker_ = Eigen::Isometry3d::Identity();
  vpImage<unsigned char> image_;
  std::deque<std::pair<double, Eigen::Isometry3d>> bMc_at_capture_;
  std::deque<std::pair<double, Expected>> detectable_at_capture_;
  std::map<size_t, std::pair<double, Eigen::Isometry3d>>
      last_bMo_;  ///< per object: when and where last found
  std::map<size_t, VelocityEstimator> motion_;
  std::vector<TagDetection> last_tags_;
};

/// A live camera (or a video file played as one) and the tracker, each in its own thread: the loop picks up
/// the newest result without waiting.
class LiveVision {
 public:
  LiveVision(const Scenario& sc, std::chrono::steady_clock::time_point epoch)
      : scene_(*sc.scene),
        camera_(sc.camera),
        thread_(std::make_unique<ObjectTracker>(scene_, camera_, sc.tracker), /*drop_when_busy=*/true),
        capture_(sc.vision_camera, sc.camera, thread_, epoch, sc.vision_rate_hz) {}

  std::optional<Observation> poll() {
    auto r = thread_.poll();
    if (!r) return std::nullopt;
    processing_ms.push_back(r->processing_ms);
    last_tags_ = r->tag_detections;
    return toObservation(scene_, r->estimates, camera_, r->capture_time);
  }
  long dropped() const { return thread_.dropped(); }
  Scene& scene() { return scene_; }
  const std::vector<TagDetection>& lastTags() const { return last_tags_; }

  std::vector<double> processing_ms;

 private:
  Scene scene_;
  CameraIntrinsics camera_;
  VisionThread thread_;
  CameraCapture capture_;
  std::vector<TagDetection> last_tags_;
};

/// A click in the live window on a tag makes that tag's object the goal (tracking/object_tracker.h).
void pickGoal(Scene& scene, const std::vector<TagDetection>& tags, const Eigen::Vector2d& click) {
  const int i = objectAtPixel(scene, tags, click);
  if (i < 0) {
    std::fprintf(stderr, "\nclearview: no tag at (%.0f, %.0f)\n", click.x(), click.y());
    return;
  }
  try {
    setGoal(scene, i);
    std::fprintf(stderr, "\nclearview: the goal is now '%s'\n",
                 scene.objects[static_cast<size_t>(i)].name.c_str());
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "\nclearview: %s\n", e.what());
  }
}

/// How far each delivered frame's goal vertices are from the simulated world's truth at delivery (px; not
/// for a real camera, whose world the scenario does not know), and how often the
/// goal and the occluder were found.
/// With rendered vision, also how often each could have been found (a tag wholly in view and unhidden).
struct VisionErrors {
  std::vector<double> goal_px;
  long frames = 0, goal_seen = 0, occluder_seen = 0;
  long goal_detectable = 0, occluder_detectable = 0;
  long goal_found_when_detectable = 0, occluder_found_when_detectable = 0;
};

void recordVisionFrame(const DualArmModel& model, const Scenario& sc, double t, const Observation& obs,
                       bool against_truth, VisionErrors& errors, const Expected* detectable = nullptr) {
  const auto goal = sc.goal.topFaceAt(t);
  const Eigen::Isometry3d cMb = model.bMc().inverse();
  ++errors.frames;
  double worst = 0;
  bool seen = false;
  for (int i = 0; i < obs.goal_count && i < static_cast<int>(goal.size()); ++i) {
    if (!obs.goal[i].valid) continue;
    seen = true;
    const CameraIntrinsics::Projection truth = sc.camera.project(cMb * goal[i], 0.0);
    if (against_truth && truth.in_front) worst = std::max(worst, (obs.goal[i].uv - truth.uv).norm());
  }
  if (seen) {
    if (against_truth) errors.goal_px.push_back(worst);
    ++errors.goal_seen;
  }
  bool occluder_seen = false;
  for (int i = 0; i < obs.occluder_count; ++i)
    occluder_seen = occluder_seen || obs.occluder[i].valid;
  if (occluder_seen) ++errors.occluder_seen;
  if (detectable) {
    errors.goal_detectable += detectable->goal;
    errors.goal_found_when_detectable += detectable->goal && seen;
    errors.occluder_detectable += detectable->occluder;
    errors.occluder_found_when_detectable += detectable->occluder && occluder_seen;
  }
}

/// Appends the camera view to the recording, opening it on the first frame (vpVideoWriter: a video file
/// through OpenCV, or an image sequence for a printf-style name).
template <class Pixel>
void record(std::unique_ptr<vpVideoWriter>& writer, const std::string& file, double rate,
            const vpImage<Pixel>& frame) {
  // vpVideoWriter takes non-const images but does not modify them.
  auto& image = const_cast<vpImage<Pixel>&>(frame);
  if (!writer) {
    writer = std::make_unique<vpVideoWriter>();
    writer->setFileName(file);
    writer->setFramerate(rate);
    if (fs::path(file).extension() == ".avi") writer->setCodec(cv::VideoWriter::fourcc('M', 'J', 'P', 'G'));
    writer->open(image);
  }
  writer->saveFrame(image);
}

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

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

}  // namespace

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

/// Closes a recording and checks that it was written: the file, or an image sequence's first and last
/// frames.
void closeRecording(std::unique_ptr<vpVideoWriter>& writer, const std::string& file, long frames) {
  if (!writer) return;
  writer->close();
  writer.reset();
  if (!isFramePattern(file)) {
    checkWritten(file);
    return;
  }
  checkWritten(frameFileName(file, 0));
  checkWritten(frameFileName(file, frames - 1));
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

  std::unique_ptr<Controller> qp;
  std::unique_ptr<IbvsController> ibvs;
  if (sc.controller.mode == ControllerMode::ibvs)
    ibvs = std::make_unique<IbvsController>(model, sc.camera, sc.controller);
  else
    qp = std::make_unique<Controller>(model, sc.camera, sc.controller);

  std::unique_ptr<MasterDevice> master;
  if (!sc.operator_replay.empty()) {
    master = std::make_unique<CsvReplayMaster>(sc.operator_replay);
  } else {
    ScriptedMaster::Config mc;
    mc.waypoints = sc.waypoints;
    mc.speed = sc.operator_speed;
    master = std::make_unique<ScriptedMaster>(mc, sc.mapping);
  }
  MasterMapping mapping(sc.mapping);
  MasterDevice& operator_device = opt.master ? *opt.master : *master;
  bool teleop_on = true;  ///< the live window's t key stops and restarts teleoperation

  std::mt19937 rng(sc.seed);
  std::deque<Frame> in_flight;  // captured, not yet delivered (latency)
  Observation current;          // the latest delivered frame, propagated to now
  bool have_observation = false;
  double next_frame = 0.0;
  const double latency = sc.vision_latency_ms * 1e-3;
  // The synthetic camera and the tracker in its thread (vision.source = rendered).
  std::unique_ptr<RenderedVision> rendered;
  if (sc.vision_source == "rendered") rendered = std::make_unique<RenderedVision>(sc);
  std::unique_ptr<LiveVision> live_camera;
  if (sc.vision_source == "camera") {
    if (!opt.realtime && !opt.robot)
      throw std::invalid_argument("vision.source = camera runs in real time only: use clearview run");
    live_camera = std::make_unique<LiveVision>(sc, wall0);
  }
  std::unique_ptr<vpVideoWriter> recorder, camera_recorder;
  long recorded_frames = 0, camera_frames = 0;
  if (!opt.record_camera.empty() && !rendered)
    throw std::invalid_argument(
        "--record-camera needs vision.source=rendered (there is no camera image otherwise)");

  std::ofstream log;  // left closed (writes are no-ops) when the run keeps no files
  const std::string log_file = (fs::path(opt.out_dir) / "log.csv").string();
  if (opt.files) {
    log.open(log_file);
    if (!log) throw std::runtime_error(log_file + ": cannot write the log");
  }
  log << "t,state";
  for (const char* arm : {"cam", "tool"})
    for (int i = 1; i <= kArmDof; ++i)
      log << ",q_" << arm << i;
  for (const char* arm : {"cam", "tool"})
    for (int i = 1; i <= kArmDof; ++i)
      log << ",qd_" << arm << i;
  log << ",tool_u,tool_v,goal_u,goal_v,goal_area,occluder_u,occluder_v,occluder_area,master_vx,master_vy,"
         "master_vz,"
         "tcp_vx,tcp_vy,tcp_vz,fov_margin,occlusion_margin,true_occlusion_margin,path_clearance,occluded,"
         "solve_us,"
         "build_us,"
         "qp_rows,"
         "solver_status,fallback,holding\n";
  const long log_header_bytes = opt.files ? static_cast<long>(log.tellp()) : 0;
  char line[512];

  SimSummary sum;
  sum.scenario = sc.name;
  sum.controller_mode = toString(sc.controller.mode);
  sum.occlusion_mode = toString(sc.controller.occlusion);
  sum.solver = sc.controller.solver;
  std::vector<double> solve_times;
  solve_times.reserve(ticks);
  VisionErrors vision_errors;
  double tracking_sq = 0;
  long tracking_n = 0;
  OccluderProjection truth;
  FsmStateId state = FsmStateId::setup;
  int last_percent = -1;
  CameraView view_window(sc.camera, opt.live);
  if (opt.live && !view_window.isLive())
    std::fprintf(stderr, "clearview sim: no display ($DISPLAY unset): running headless\n");
  if (view_window.isLive())
    std::fprintf(stderr, "clearview sim: live camera view open (q in the window stops)\n");
  const double view_period = 1.0 / sc.vision_rate_hz;
  std::unique_ptr<VelocityPlot> plot;
  if (view_window.isLive() && opt.live_plot) plot = std::make_unique<VelocityPlot>();
  double next_view = 0.0;
  bool all_in_view_once = false;  ///< the tool and the goal have both been in view (start-of-run exits end)

  long k = 0;
  long external_limit_ticks = 0;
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

      // Vision: capture at the vision rate, deliver after the latency, propagate in between.
      if (live_camera) {
        if (have_observation) propagate(model, sc.camera, current, dt);
        if (auto fresh = live_camera->poll()) {
          propagate(model, sc.camera, *fresh, t - fresh->time);
          recordVisionFrame(model, sc, t, *fresh, /*against_truth=*/false, vision_errors);
          mergeObservation(*fresh, sc.vision_lost_timeout_s, Expected(), current);
          have_observation = true;
        }
      } else if (t + 1e-12 >= next_frame) {
        Frame f;
        f.time = t;
        if (rendered) {
          rendered->capture(t, model, sc);
          if (!opt.record_camera.empty()) {
            record(camera_recorder, opt.record_camera, sc.vision_rate_hz, rendered->image());
            ++camera_frames;
          }
        } else {
          const auto goal = sc.goal.topFaceAt(t);
          f.observation.goal_count = static_cast<int>(goal.size());
          for (size_t i = 0; i < goal.size(); ++i)
            f.observation.goal[i] = project(model, sc.camera, goal[i], sc.vision_noise_px, rng);
          const auto occ = sc.occluder.verticesAt(t);
          f.observation.occluder_count = static_cast<int>(occ.size());
          for (size_t i = 0; i < occ.size(); ++i)
            f.observation.occluder[i] = project(model, sc.camera, occ[i], sc.vision_noise_px, rng);
          f.observation.occluder_velocity = sc.occluder.velocityAt(t);  // known motion (eq. 11)
        }
        f.observation.time = t;
        in_flight.push_back(f);
        next_frame += 1.0 / sc.vision_rate_hz;
      }
      if (have_observation && !live_camera) propagate(model, sc.camera, current, dt);
      while (!in_flight.empty() && in_flight.front().time + latency <= t + 1e-12) {
        Frame& f = in_flight.front();
        if (rendered) f.observation = rendered->result(f.time);
        propagate(model, sc.camera, f.observation, t - f.time);
        recordVisionFrame(model, sc, t, f.observation, /*against_truth=*/true, vision_errors,
                          rendered ? &rendered->detectable : nullptr);
        mergeObservation(f.observation, sc.vision_lost_timeout_s,
                         rendered ? rendered->expected(model, t) : Expected(), current);
        in_flight.pop_front();
        have_observation = true;
      }

      // The operator: teleoperation is enabled once the setup phase is over.
      SlaveView view;
      view.b_tcp = model.bMtcp(ArmRole::tool).translation();
      view.bRc = model.bMc().linear();
      MasterCommand command;
      const bool teleop = state != FsmStateId::setup && teleop_on;
      MasterReading reading = teleop ? operator_device.read(t, view) : MasterReading();
      command.velocity_c = mapping.map(reading, dt);
      command.enabled = teleop && reading.enabled;

      const ControlOutput out = qp ? qp->tick(t, rs, current, command) : ibvs->tick(t, rs, current, command);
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
      if (qp && opt.on_qp) opt.on_qp(k, qp->lastProblem());
      if (sum.states.empty() || sum.states.back() != letter(out.state))
        sum.states.push_back(letter(out.state));
      state = out.state;

      // Ground truth.
      const Eigen::Vector3d cam = model.bMc().translation(), tcp = view.b_tcp,
                            goal_top = sc.goal.topCentreAt(t);
      const bool occluded = sc.occluder.blocks(cam, tcp, t) || sc.occluder.blocks(cam, goal_top, t);
      if (occluded) ++sum.occluded_ticks;
      bool out_of_view = false;
      auto inView = [&](const Eigen::Vector3d& bP) {
        const CameraIntrinsics::Projection p = sc.camera.project(model.bMc().inverse() * bP, 0.0);
        return p.in_front && sc.camera.contains(p.uv);
      };
      out_of_view = !inView(tcp);
      for (const auto& g : sc.goal.topFaceAt(t))
        out_of_view = out_of_view || !inView(g);
      if (out_of_view) ++sum.fov_exit_ticks;
      if (!out_of_view) all_in_view_once = true;
      if (out_of_view && !all_in_view_once) ++sum.fov_exit_ticks_start;
      const auto corners = sc.occluder.verticesAt(t);
      truth.update(model, sc.camera, corners.data(), static_cast<int>(corners.size()));
      double true_margin = INFINITY;
      for (const Eigen::Vector3d& p : {tcp, goal_top}) {
        const CameraIntrinsics::Projection c = sc.camera.project(model.bMc().inverse() * p, truth.minDepth());
        if (!c.in_front || truth.hullSize() < 3) continue;
        double sd;
        truth.contains(c.uv, &sd);
        true_margin = std::min(true_margin, sd);
      }
      sum.min_occlusion_margin_px = std::min(sum.min_occlusion_margin_px, true_margin);
      if (!sum.goal_reached && (tcp - goal_top).norm() <= sc.goal_tolerance) {
        sum.goal_reached = true;
        sum.time_to_goal_s = t;
      }
      const Eigen::Vector3d tcp_c =
          model.bMc().linear().transpose() * model.tcpVelocity(ArmRole::tool).head<3>();
      if (command.enabled) {
        tracking_sq += (tcp_c - command.velocity_c).squaredNorm();
        ++tracking_n;
      }
      if (out.qp.fallback != QpFallback::none) {
        ++sum.qp_failures;
        ++sum.qp_failures_by_cause[qp ? qp->failureCause(out) : std::string(toString(out.qp.status))];
      }
      if (out.holding) ++sum.hold_ticks;
      if (current.goal_lost) ++sum.goal_lost_ticks;
      if (current.occluder_lost) ++sum.occluder_lost_ticks;
      solve_times.push_back(out.qp.solve_us);

      // Logged as is, even behind the camera (the column says where the projection falls).
      const Eigen::Vector3d ct = model.bMc().inverse() * tcp;
      const Eigen::Vector2d tool_uv = sc.camera.toPixel({ct.x() / ct.z(), ct.y() / ct.z()});
      if (k % sc.log_decimation == 0) {
        std::snprintf(line, sizeof line, "%.4f,%s", t, letter(out.state));
        log << line;
        for (int i = 0; i < kDof; ++i)
          log << ',' << rs.q[i];
        for (int i = 0; i < kDof; ++i)
          log << ',' << rs.qd[i];
        Eigen::Vector2d goal_uv(NAN, NAN), occ_uv(NAN, NAN);
        double goal_area = NAN, occ_area = NAN;
        if (qp) {
          const ServoContext& c = qp->context();
          if (c.goal_seen) {
            goal_uv = c.goal_centroid.value;
            goal_area = c.goal_area.value[0];
          }
          if (c.occluder_seen) {
            occ_uv = c.occluder.centroid().value;
            occ_area = c.occluder.area().value[0];
          }
        }
        std::snprintf(
            line, sizeof line,
            ",%.3f,%.3f,%.3f,%.3f,%.1f,%.3f,%.3f,%.1f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.3f,%.3f,%.3f,%.3f,%d,%"
            ".2f,%.2f,%d,%s,%s,%d\n",
            tool_uv.x(), tool_uv.y(), goal_uv.x(), goal_uv.y(), goal_area, occ_uv.x(), occ_uv.y(), occ_area,
            command.velocity_c.x(), command.velocity_c.y(), command.velocity_c.z(), tcp_c.x(), tcp_c.y(),
            tcp_c.z(), std::isfinite(out.fov_margin) ? out.fov_margin : -1.0,
            std::isfinite(out.occlusion_margin) ? out.occlusion_margin : -1.0,
            std::isfinite(true_margin) ? true_margin : -1.0,
            std::isfinite(out.path_clearance) ? out.path_clearance : NAN, occluded ? 1 : 0, out.qp.solve_us,
            out.build_us, out.qp_rows, toString(out.qp.status), toString(out.qp.fallback),
            out.holding ? 1 : 0);
        log << line;
        if (k == 0 && opt.files) {
          const std::string warning =
              logSizeWarning(log_file, static_cast<long>(log.tellp()) - log_header_bytes,
                             ticks / sc.log_decimation, sc.log_decimation);
          if (!warning.empty()) std::fprintf(stderr, "\nclearview: %s\n", warning.c_str());
        }
      }
      sum.inside_events = out.inside_events;

      // The camera view: live at the vision rate (paced to real time), and its last frame for the run
      // directory.
      const ServoContext& context = qp ? qp->context() : ibvs->context();
      const bool last_tick = k + 1 == ticks;
      view_window.track(context, tool_uv);
      if (((view_window.isLive() || !opt.record.empty()) && t + 1e-12 >= next_view) || last_tick) {
        if (rendered) view_window.setBackground(rendered->image());
        view_window.render(t, context, tool_uv, out);
        next_view += view_period;
        if (!opt.record.empty()) {
          record(recorder, opt.record, sc.vision_rate_hz, view_window.image());
          ++recorded_frames;
        }
        if (view_window.isLive()) {
          std::this_thread::sleep_until(wall0 +
                                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                            std::chrono::duration<double>(t)));
          bool quit = !view_window.show();
          for (const std::string& key : view_window.takeKeys()) {
            if (key == "t" || key == "T") {
              teleop_on = !teleop_on;
              std::fprintf(stderr, "\nclearview: teleoperation %s\n", teleop_on ? "on" : "off");
            } else if (key == "e" || key == "E") {
              sum.estop = true;
              quit = true;
              std::fprintf(stderr, "\nclearview: e-stop\n");
            } else if (opt.keyboard) {
              opt.keyboard->key(key);
            }
          }
          for (const Eigen::Vector2d& click : view_window.takeClicks()) {
            if (rendered) pickGoal(rendered->scene(), rendered->lastTags(), click);
            if (live_camera) pickGoal(live_camera->scene(), live_camera->lastTags(), click);
          }
          if (plot) plot->add(t, command.velocity_c, tcp_c);
          if (quit) {
            sum.interrupted = true;
            ++k;
            break;
          }
        }
      }

      if (opt.robot) {  // a real robot runs on its own clock: keep pace with it
        std::this_thread::sleep_until(wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                  std::chrono::duration<double>(t + dt)));
        if (!sum.robot_fault.empty()) {
          ++k;
          break;
        }
      } else {
        robot.step(dt);
        if (opt.realtime)
          std::this_thread::sleep_until(wall0 +
                                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                            std::chrono::duration<double>(t + dt)));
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
    log.flush();
    if (recorder) recorder->close();
    if (camera_recorder) camera_recorder->close();
    throw;
  }
  if (opt.progress) std::fprintf(stderr, "\n");
  if (opt.robot) bringToRest(*opt.robot, model, dt);  // the robot first, then the logs
  if (!opt.screenshot.empty()) sum.screenshot_std = view_window.screenshot(opt.screenshot);
  if (opt.files) {
    log.close();
    if (!log) throw std::runtime_error(log_file + ": the log could not be written in full");
  }
  closeRecording(recorder, opt.record, recorded_frames);
  closeRecording(camera_recorder, opt.record_camera, camera_frames);
  sum.vision_source = sc.vision_source;
  sum.vision_frames = vision_errors.frames;
  sum.goal_error_px_p50 = percentile(vision_errors.goal_px, 0.5);
  sum.goal_error_px_max = vision_errors.goal_px.empty()
                              ? 0.0
                              : *std::max_element(vision_errors.goal_px.begin(), vision_errors.goal_px.end());
  sum.goal_seen_frames = vision_errors.goal_seen;
  sum.occluder_seen_frames = vision_errors.occluder_seen;
  sum.goal_detectable_frames = vision_errors.goal_detectable;
  sum.occluder_detectable_frames = vision_errors.occluder_detectable;
  sum.goal_found_when_detectable = vision_errors.goal_found_when_detectable;
  sum.occluder_found_when_detectable = vision_errors.occluder_found_when_detectable;
  if (live_camera) {
    sum.vision_ms_p50 = percentile(live_camera->processing_ms, 0.5);
    sum.vision_ms_p99 = percentile(live_camera->processing_ms, 0.99);
  }
  if (rendered) {
    sum.vision_ms_p50 = percentile(rendered->processing_ms, 0.5);
    sum.vision_ms_p99 = percentile(rendered->processing_ms, 0.99);
    sum.render_ms_p50 = percentile(rendered->render_ms, 0.5);
  }

  sum.ticks = k;
  sum.sim_time_s = k * dt;
  if (opt.robot) sum.robot = "external";
  // From the robot that ran: the simulator's clamps, or the ticks an external robot was measured beyond.
  sum.joint_limit_violations = opt.robot ? external_limit_ticks
                                         : static_cast<long>(robot.faultCount(FaultKind::position_limit) +
                                                             robot.faultCount(FaultKind::velocity_limit) +
                                                             robot.faultCount(FaultKind::acceleration_limit));
  sum.master_tracking_rms = tracking_n ? std::sqrt(tracking_sq / tracking_n) : 0.0;
  sum.solve_p50_us = percentile(solve_times, 0.5);
  sum.solve_p99_us = percentile(solve_times, 0.99);
  sum.solve_max_us = solve_times.empty() ? 0 : *std::max_element(solve_times.begin(), solve_times.end());
  sum.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (opt.complete_summary) opt.complete_summary(sum);
  writeSummary(sum, (fs::path(opt.out_dir) / "summary.json").string());
  if (opt.files) view_window.save((fs::path(opt.out_dir) / "camera_view.png").string());
  if (opt.plots) renderPlots(opt.out_dir, sc);
  return sum;
}

}  // namespace clearview::app
