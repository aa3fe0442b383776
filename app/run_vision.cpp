#include "app/run_vision.h"

#include "app/scenario.h"
#include "app/sim_runner.h"
#include "core/data_directory.h"
#include "core/statistics.h"
#include "robots/dual_arm_model.h"
#include "servo/image_point.h"
#include "tracking/camera_capture.h"
#include "tracking/vision_thread.h"

#include <visp3/core/vpImage.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <future>
#include <map>
#include <optional>
#include <random>
#include <stdexcept>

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
    const Eigen::Vector3d Pdot = cameraFrameVelocity(model, cP, b_velocity);
    p.uv += imageRate(cam, cP, Pdot) * dt;
    p.depth += Pdot.z() * dt;
    // A held point the camera has come up to (or passed) is no longer a measurement.
    if (!(p.depth > 0.02) || !p.uv.allFinite()) p.valid = false;
  };
  // The whole solid moves as the camera does (a point behind the camera too: the solid is not an image).
  const Vector6d& v = model.cameraVelocity();
  const Eigen::Matrix3d cRb = model.bMc().linear().transpose();
  auto advanceSolid = [&](ObservedSolid& s, const Eigen::Vector3d& b_velocity) {
    for (int i = 0; i < s.count; ++i) {
      Eigen::Vector3d& cP = s.points_c[i];
      cP += (-v.head<3>() - v.tail<3>().cross(cP) + cRb * b_velocity) * dt;
    }
  };
  for (int i = 0; i < obs.goal_count; ++i)
    advance(obs.goal[i], Eigen::Vector3d::Zero());
  advanceSolid(obs.goal_solid, Eigen::Vector3d::Zero());
  for (int k = 0; k < obs.occluder_count; ++k) {
    for (int i = 0; i < obs.occluders[k].count; ++i)
      advance(obs.occluders[k].vertices[i], obs.occluders[k].velocity);
    advanceSolid(obs.occluders[k].solid, obs.occluders[k].velocity);
  }
}

/// Truth vision's pose estimate of a box: its true vertices (camera frame) moved by the mean error of its
/// noisy measured points (what a translation fit to them gives; the scenarios' boxes do not rotate), with
/// three standard errors of that mean as the bound. A box whose points are all invalid (behind the camera)
/// is placed exactly: its last measurement's error is not known here, and the bound covers the noise.
void truthSolid(const DualArmModel& model, const CameraIntrinsics& cam,
                const std::vector<Eigen::Vector3d>& bP, const ObservedPoint* measured, int measured_count,
                const std::vector<Eigen::Vector3d>& bP_measured, double noise_px, ObservedSolid& solid) {
  const Eigen::Isometry3d cMb = model.bMc().inverse();
  Eigen::Vector3d error = Eigen::Vector3d::Zero();
  double depth = 0.0;
  int n = 0;
  for (int i = 0; i < measured_count; ++i) {
    const ObservedPoint& p = measured[i];
    if (!p.valid) continue;
    const Eigen::Vector2d xy = cam.toNormalized(p.uv);
    error += Eigen::Vector3d(xy.x() * p.depth, xy.y() * p.depth, p.depth) - cMb * bP_measured[i];
    depth += p.depth;
    ++n;
  }
  if (n > 0) {
    error /= n;
    depth /= n;
  }
  solid.count = std::min(static_cast<int>(bP.size()), kMaxOccluderVertices);
  for (int i = 0; i < solid.count; ++i)
    solid.points_c[i] = cMb * bP[i] + error;
  solid.uncertainty =
      n > 0 ? 3.0 * noise_px * depth / std::min(cam.px, cam.py) / std::sqrt(static_cast<double>(n)) : 0.0;
}

/// Truth vision: an object is expected to be measured while a vertex of it projects into the image from in
/// front of the camera; one wholly out of view keeps its last points (propagated) and is not lost.
Expected truthExpected(const DualArmModel& model, const Scenario& sc, double t) {
  const Eigen::Isometry3d cMb = model.bMc().inverse();
  auto inView = [&](const std::vector<Eigen::Vector3d>& vertices) {
    for (const Eigen::Vector3d& v : vertices) {
      const CameraIntrinsics::Projection p = sc.camera.project(cMb * v, 0.02);
      if (p.in_front && sc.camera.contains(p.uv)) return true;
    }
    return false;
  };
  Expected e;
  e.goal = inView(sc.goal.topFaceAt(t));
  for (size_t k = 0; k < sc.occluders.size(); ++k)
    e.occluders[k] = inView(sc.occluders[k].verticesAt(t));
  return e;
}

/// The synthetic camera and the tracker: renders the world from the camera arm's camera, hands the image
/// to the tracker's thread, and turns its result into measurements. The tool marker (when the scene has
/// one) rides on the tool arm's TCP.
class RenderedVision {
 public:
  explicit RenderedVision(const Scenario& sc) : scene_(*sc.scene), camera_(sc.camera) {
    // The tracker is built (the detector's decoding tables, about 0.1 s) while the faces' textures are.
    std::future<std::unique_ptr<ObjectTracker>> tracker = std::async(
        std::launch::async, [&] { return std::make_unique<ObjectTracker>(scene_, camera_, sc.tracker); });
    renderer_ = std::make_unique<SceneRenderer>(sc.camera, scene_.family, sc.renderer);
    goal_ = renderer_->addObject(sc.goal.scaledModel(), scene_.find(ObjectRole::goal)->tags);
    const std::vector<const SceneObject*> occluders = scene_.occluders();  // loadScenario matched them
    for (size_t k = 0; k < sc.occluders.size(); ++k)
      occluders_.push_back(renderer_->addObject(sc.occluders[k].scaledModel(), occluders[k]->tags));
    // The tool arm's link boxes, drawn with the scene (untagged plastic): the tracker faces the robot
    // hiding the objects, as a real camera would.
    const DualArmModel model = loadRobotModel(sc);
    const CaoModel unit = loadCaoModel((fs::path(dataDirectory()) / "objects" / "box.cao").string());
    for (const LinkBox& box : model.description().arm(model.sideOf(ArmRole::tool)).link_boxes) {
      CaoModel m = unit;
      for (Eigen::Vector3d& p : m.points)
        p = (2.0 * box.half).cwiseProduct(p);
      link_boxes_.push_back(box);
      link_models_.push_back(std::move(m));
    }
    for (const CaoModel& m : link_models_)
      links_.push_back(renderer_->addObject(m, {}));
    if (const SceneObject* marker = scene_.find(ObjectRole::tool)) {
      marker_ = renderer_->addObject(marker->model, marker->tags);
      tcpMmarker_ = marker->tcpMo;
      marker_object_ = static_cast<int>(marker - scene_.objects.data());
    }
    thread_ = std::make_unique<VisionThread>(tracker.get(), /*drop_when_busy=*/false);
  }

  /// Renders what the world's camera sees (`world`: the simulated camera's true mount); the frame's camera
  /// pose is kept as the controller's model has it (`belief`), which the estimates are placed with.
  void capture(double t, const DualArmModel& world, const DualArmModel& belief, const Scenario& sc) {
    const DualArmModel& model = world;
    auto at = [](const Eigen::Vector3d& p) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation() = p;
      return T;
    };
    const Eigen::Isometry3d bMgoal = at(sc.goal.centreAt(t));
    const Eigen::Isometry3d bMmarker = model.bMtcp(ArmRole::tool) * tcpMmarker_;
    renderer_->setPose(goal_, bMgoal);
    for (size_t k = 0; k < occluders_.size(); ++k)
      renderer_->setPose(occluders_[k], at(sc.occluders[k].centreAt(t)));
    if (marker_ >= 0) renderer_->setPose(marker_, bMmarker);
    for (size_t j = 0; j < links_.size(); ++j)
      renderer_->setPose(links_[j], linkPose(model, j));
    // What a perfect tracker could find in this image: the truth's own Expected. solids[0] is the goal,
    // then the occluders, then the marker and the arm's boxes.
    const Eigen::Isometry3d cMb = model.bMc().inverse();
    const SceneObject* goal = scene_.find(ObjectRole::goal);
    const std::vector<const SceneObject*> occluders = scene_.occluders();
    const SceneObject* marker = scene_.find(ObjectRole::tool);
    std::vector<PlacedSolid> solids{{&goal->model, cMb * bMgoal}};
    for (size_t k = 0; k < occluders.size(); ++k)
      solids.push_back({&occluders[k]->model, cMb * at(sc.occluders[k].centreAt(t))});
    if (marker) solids.push_back({&marker->model, cMb * bMmarker});
    for (size_t j = 0; j < links_.size(); ++j)
      solids.push_back({&link_models_[j], cMb * linkPose(model, j)});
    auto othersThan = [&](size_t i) {
      std::vector<PlacedSolid> others;
      for (size_t j = 0; j < solids.size(); ++j)
        if (j != i) others.push_back(solids[j]);
      return others;
    };
    Expected detectable;
    detectable.goal = tagsExpectedVisible(*goal, solids[0].cMo, camera_, othersThan(0));
    for (size_t k = 0; k < occluders.size(); ++k)
      detectable.occluders[k] =
          tagsExpectedVisible(*occluders[k], solids[k + 1].cMo, camera_, othersThan(k + 1));
    detectable_at_capture_.emplace_back(t, detectable);
    const auto t0 = std::chrono::steady_clock::now();
    renderer_->render(model.bMc(), image_);
    render_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    thread_->submit(t, image_);
    bMc_at_capture_.emplace_back(t, belief.bMc());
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
    int k = 0;
    for (size_t i = 0; i < scene_.objects.size(); ++i)
      if (scene_.objects[i].role == ObjectRole::occluder) obs.occluders[k++].velocity = motion_[i].velocity();
    return obs;
  }

  /// Should the tracker find the goal and the occluder now, where they are predicted from their last
  /// sighting and estimated velocity?
  /// Never seen: yes (the scenario puts them in view).
  /// An object's tags hidden behind another object where that one is believed to be (the tool marker
  /// where the robot puts it) are not expected either.
  Expected expected(const DualArmModel& model, double now) {
    Expected e;
    int occluder = 0;  // the scene's k-th occluder is the observation's k-th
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
    // The tool arm's links are where the robot puts them.
    for (size_t j = 0; j < links_.size(); ++j)
      believed.push_back({&link_models_[j], cMb * linkPose(model, j)});
    std::vector<PlacedSolid> hiders;
    for (size_t i = 0; i < scene_.objects.size(); ++i) {
      const bool is_occluder = scene_.objects[i].role == ObjectRole::occluder;
      const int k = is_occluder ? occluder++ : -1;
      if (!last_bMo_.count(i)) continue;
      hiders.clear();
      for (size_t j = 0; j < believed.size(); ++j)
        if (j != i && believed[j].model) hiders.push_back(believed[j]);
      const bool visible = tagsExpectedVisible(scene_.objects[i], believed[i].cMo, camera_, hiders);
      if (scene_.objects[i].role == ObjectRole::goal) e.goal = visible;
      if (is_occluder) e.occluders[k] = visible;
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
  /// The pose of tool-arm link box j (its centre, the link's axes) in the base frame.
  Eigen::Isometry3d linkPose(const DualArmModel& model, size_t j) const {
    Eigen::Isometry3d T = model.bMj(ArmRole::tool, link_boxes_[j].link);
    T.translate(link_boxes_[j].centre);
    return T;
  }

  int goal_ = -1, marker_ = -1;
  std::vector<LinkBox> link_boxes_;
  std::vector<CaoModel> link_models_;  ///< the boxes at their size, centred
  std::vector<int> links_;             ///< their renderer objects
  std::vector<int> occluders_;         ///< renderer objects, in the scenario's order
  int marker_object_ = -1;             ///< the tool marker's index in scene_.objects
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
  /// Per delivered frame and measured object: its position in the base frame as the controller's model
  /// puts it (the believed camera mount) against the world's (m).
  std::vector<double> object_position_m;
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
  // Occluders: a frame counts as seen when any is; detectable and found per (frame, occluder).
  bool any_occluder_seen = false;
  for (int k = 0; k < obs.occluder_count; ++k) {
    bool occluder_seen = false;
    for (int i = 0; i < obs.occluders[k].count; ++i)
      occluder_seen = occluder_seen || obs.occluders[k].vertices[i].valid;
    any_occluder_seen = any_occluder_seen || occluder_seen;
    if (detectable) {
      errors.occluder_detectable += detectable->occluders[k];
      errors.occluder_found_when_detectable += detectable->occluders[k] && occluder_seen;
    }
  }
  if (any_occluder_seen) ++errors.occluder_seen;
  if (detectable) {
    errors.goal_detectable += detectable->goal;
    errors.goal_found_when_detectable += detectable->goal && seen;
  }
}

}  // namespace

struct RunVision::Impl {
  const Scenario& sc;
  std::mt19937 rng;
  std::deque<Frame> in_flight;  ///< captured, not yet delivered (latency)
  Observation current;          ///< the latest delivered frame, propagated to now
  bool have_observation = false;
  double next_frame = 0.0;
  double latency;
  std::unique_ptr<RenderedVision> rendered;
  std::unique_ptr<LiveVision> live;
  VisionErrors errors;
  bool new_image = false;  ///< the last step captured one

  explicit Impl(const Scenario& scenario)
      : sc(scenario), rng(scenario.seed), latency(scenario.vision_latency_ms * 1e-3) {}

  void capture(double t, const DualArmModel& model, const DualArmModel& belief) {
    Frame f;
    f.time = t;
    if (rendered) {
      rendered->capture(t, model, belief, sc);
      new_image = true;
    } else {
      const auto goal = sc.goal.topFaceAt(t);
      f.observation.goal_count = static_cast<int>(goal.size());
      for (size_t i = 0; i < goal.size(); ++i)
        f.observation.goal[i] = project(model, sc.camera, goal[i], sc.vision_noise_px, rng);
      truthSolid(model, sc.camera, sc.goal.verticesAt(t), f.observation.goal.data(), f.observation.goal_count,
                 goal, sc.vision_noise_px, f.observation.goal_solid);
      f.observation.occluder_count = static_cast<int>(sc.occluders.size());
      for (size_t k = 0; k < sc.occluders.size(); ++k) {
        ObservedOccluder& o = f.observation.occluders[k];
        const auto occ = sc.occluders[k].verticesAt(t);
        o.count = static_cast<int>(occ.size());
        for (size_t i = 0; i < occ.size(); ++i)
          o.vertices[i] = project(model, sc.camera, occ[i], sc.vision_noise_px, rng);
        truthSolid(model, sc.camera, occ, o.vertices.data(), o.count, occ, sc.vision_noise_px, o.solid);
        o.velocity = sc.occluders[k].velocityAt(t);  // known motion (eq. 11)
        o.time = t;
      }
    }
    f.observation.time = t;
    in_flight.push_back(f);
    next_frame += 1.0 / sc.vision_rate_hz;
  }
};

RunVision::RunVision(const Scenario& sc, bool realtime, std::chrono::steady_clock::time_point wall0)
    : impl_(std::make_unique<Impl>(sc)) {
  if (sc.vision_source == "rendered") impl_->rendered = std::make_unique<RenderedVision>(sc);
  if (sc.vision_source == "camera") {
    if (!realtime)
      throw std::invalid_argument("vision.source = camera runs in real time only: use clearview run");
    impl_->live = std::make_unique<LiveVision>(sc, wall0);
  }
}

RunVision::~RunVision() = default;

void RunVision::step(double t, double dt, const DualArmModel& world, const DualArmModel& belief) {
  Impl& v = *impl_;
  const DualArmModel& model = belief;  // the measurement side: propagation, the tracker's expectations
  const Scenario& sc = v.sc;
  v.new_image = false;
  if (v.live) {
    if (v.have_observation) propagate(model, sc.camera, v.current, dt);
    if (auto fresh = v.live->poll()) {
      propagate(model, sc.camera, *fresh, t - fresh->time);
      recordVisionFrame(model, sc, t, *fresh, /*against_truth=*/false, v.errors);
      mergeObservation(*fresh, sc.vision_lost_timeout_s, Expected(), v.current);
      v.have_observation = true;
    }
    return;
  }
  if (t + 1e-12 >= v.next_frame) v.capture(t, world, belief);
  if (v.have_observation) propagate(model, sc.camera, v.current, dt);
  while (!v.in_flight.empty() && v.in_flight.front().time + v.latency <= t + 1e-12) {
    Frame& f = v.in_flight.front();
    if (v.rendered) f.observation = v.rendered->result(f.time);
    propagate(model, sc.camera, f.observation, t - f.time);
    recordVisionFrame(world, sc, t, f.observation, /*against_truth=*/true, v.errors,
                      v.rendered ? &v.rendered->detectable : nullptr);
    mergeObservation(f.observation, sc.vision_lost_timeout_s,
                     v.rendered ? v.rendered->expected(belief, t) : truthExpected(world, sc, t), v.current);
    for (int k = 0; k < v.current.occluder_count && k < static_cast<int>(sc.occluders.size()); ++k) {
      const ObservedOccluder& o = v.current.occluders[static_cast<size_t>(k)];
      if (o.lost || o.solid.count == 0) continue;
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (int i = 0; i < o.solid.count; ++i)
        centroid += o.solid.points_c[static_cast<size_t>(i)];
      centroid /= o.solid.count;
      v.errors.object_position_m.push_back(
          (belief.bMc() * centroid - sc.occluders[static_cast<size_t>(k)].centreAt(t)).norm());
    }
    v.in_flight.pop_front();
    v.have_observation = true;
  }
}

const Observation& RunVision::current() const {
  return impl_->current;
}

const vpImage<unsigned char>* RunVision::image() const {
  return impl_->rendered ? &impl_->rendered->image() : nullptr;
}

void RunVision::pick(const Eigen::Vector2d& click) {
  if (impl_->rendered) pickGoal(impl_->rendered->scene(), impl_->rendered->lastTags(), click);
  if (impl_->live) pickGoal(impl_->live->scene(), impl_->live->lastTags(), click);
}

bool RunVision::newImage() const {
  return impl_->new_image;
}

void RunVision::summarize(SimSummary& sum) const {
  const Impl& v = *impl_;
  const VisionErrors& e = v.errors;
  sum.vision_source = v.sc.vision_source;
  sum.vision_frames = e.frames;
  sum.goal_error_px_p50 = quantile(e.goal_px, 0.5);
  sum.goal_error_px_max = e.goal_px.empty() ? 0.0 : *std::max_element(e.goal_px.begin(), e.goal_px.end());
  sum.object_position_error_m_p50 = quantile(e.object_position_m, 0.5);
  sum.object_position_error_m_max =
      e.object_position_m.empty() ? 0.0
                                  : *std::max_element(e.object_position_m.begin(), e.object_position_m.end());
  sum.goal_seen_frames = e.goal_seen;
  sum.occluder_seen_frames = e.occluder_seen;
  sum.goal_detectable_frames = e.goal_detectable;
  sum.occluder_detectable_frames = e.occluder_detectable;
  sum.goal_found_when_detectable = e.goal_found_when_detectable;
  sum.occluder_found_when_detectable = e.occluder_found_when_detectable;
  if (v.live) {
    sum.vision_ms_p50 = quantile(v.live->processing_ms, 0.5);
    sum.vision_ms_p99 = quantile(v.live->processing_ms, 0.99);
  }
  if (v.rendered) {
    sum.vision_ms_p50 = quantile(v.rendered->processing_ms, 0.5);
    sum.vision_ms_p99 = quantile(v.rendered->processing_ms, 0.99);
    sum.render_ms_p50 = quantile(v.rendered->render_ms, 0.5);
  }
}

}  // namespace clearview::app
