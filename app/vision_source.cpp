#include "app/vision_source.h"

#include "app/run_summary.h"
#include "app/scenario.h"
#include "app/sim_runner.h"
#include "core/data_directory.h"
#include "core/statistics.h"
#include "robots/dual_arm_model.h"
#include "tracking/camera_capture.h"

#include <visp3/core/vpImage.h>

#include <cstdio>
#include <deque>
#include <filesystem>
#include <future>
#include <map>
#include <random>
#include <stdexcept>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

ObservedPoint project(const DualArmModel& model, const CameraIntrinsics& cam, const Eigen::Vector3d& bP,
                      double noise_px, std::mt19937& rng) {
  ObservedPoint p = observe(cam, model.bMc().inverse() * bP, 0.02);  // nearer than 2 cm: not seen
  if (!p.valid) return p;
  std::normal_distribution<double> n(0.0, 1.0);
  if (noise_px > 0) p.uv += noise_px * Eigen::Vector2d(n(rng), n(rng));
  return p;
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

/// Truth vision: the simulated world's objects projected into the camera, with pixel noise; their solids
/// from the true vertices moved by the noise's mean (truthSolid).
class TruthVision final : public VisionSource {
 public:
  explicit TruthVision(const Scenario& sc) : sc_(sc), rng_(sc.seed) {}

  bool simulated() const override { return true; }
  void capture(double t, const DualArmModel& world, const DualArmModel& belief, Observation& frame) override {
    (void)belief;
    const Scenario& sc = sc_;
    const auto goal = sc.goal.topFaceAt(t);
    frame.goal_count = static_cast<int>(goal.size());
    for (size_t i = 0; i < goal.size(); ++i)
      frame.goal[i] = project(world, sc.camera, goal[i], sc.vision_noise_px, rng_);
    truthSolid(world, sc.camera, sc.goal.verticesAt(t), frame.goal.data(), frame.goal_count, goal,
               sc.vision_noise_px, frame.goal_solid);
    frame.occluder_count = static_cast<int>(sc.occluders.size());
    for (size_t k = 0; k < sc.occluders.size(); ++k) {
      ObservedOccluder& o = frame.occluders[k];
      const auto occ = sc.occluders[k].verticesAt(t);
      o.count = static_cast<int>(occ.size());
      for (size_t i = 0; i < occ.size(); ++i)
        o.vertices[i] = project(world, sc.camera, occ[i], sc.vision_noise_px, rng_);
      truthSolid(world, sc.camera, occ, o.vertices.data(), o.count, occ, sc.vision_noise_px, o.solid);
      o.velocity = sc.occluders[k].velocityAt(t);  // known motion (eq. 11)
      o.time = t;
    }
  }
  Expected expected(const DualArmModel& world, const DualArmModel& belief, double t) override {
    (void)belief;
    return truthExpected(world, sc_, t);
  }

 private:
  const Scenario& sc_;
  std::mt19937 rng_;
};

/// The synthetic camera and the tracker: renders the world from the camera arm's camera, hands the image
/// to the tracker's thread, and turns its result into measurements. The tool marker (when the scene has
/// one) rides on the tool arm's TCP.
class RenderedVision final : public VisionSource {
 public:
  explicit RenderedVision(const Scenario& sc) : sc_(sc), scene_(*sc.scene), camera_(sc.camera) {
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
  bool simulated() const override { return true; }

  void capture(double t, const DualArmModel& world, const DualArmModel& belief, Observation& frame) override {
    (void)frame;  // measured when the tracker's result is delivered
    const Scenario& sc = sc_;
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
    render_ms_.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    thread_->submit(t, image_);
    bMc_at_capture_.emplace_back(t, belief.bMc());
  }

  /// The measurements of the frame captured at t (waits for the tracker: the simulation stays
  /// deterministic whatever the machine's speed).
  void deliver(double t, Observation& frame) override {
    const VisionResult r = thread_->waitFor(t);
    processing_ms_.push_back(r.processing_ms);
    last_tags_ = r.tag_detections;
    while (!bMc_at_capture_.empty() && bMc_at_capture_.front().first < t)
      bMc_at_capture_.pop_front();
    if (bMc_at_capture_.empty())
      throw std::logic_error("RenderedVision::deliver: no camera pose recorded for the frame at " +
                             std::to_string(t) + " s");
    while (!detectable_at_capture_.empty() && detectable_at_capture_.front().first < t)
      detectable_at_capture_.pop_front();
    if (!detectable_at_capture_.empty()) detectable_ = detectable_at_capture_.front().second;
    const Eigen::Isometry3d bMc = bMc_at_capture_.front().second;
    for (size_t i = 0; i < r.estimates.size(); ++i)
      if (r.estimates[i].found) {
        last_bMo_[i] = {t, bMc * r.estimates[i].cMo};
        motion_[i].add(t, last_bMo_[i].second.translation());
      }
    Observation obs = toObservation(scene_, r.estimates, camera_, t);
    int k = 0;
    for (size_t i = 0; i < scene_.objects.size(); ++i)
      if (scene_.objects[i].role == ObjectRole::occluder) {
        obs.occluders[k].velocity = motion_[i].velocity();
        obs.occluders[k++].velocity_horizon_s = motion_[i].window();
      }
    frame = obs;
  }

  /// Should the tracker find the goal and the occluder now, where they are predicted from their last
  /// sighting and estimated velocity?
  /// Never seen: yes (the scenario puts them in view).
  /// An object's tags hidden behind another object where that one is believed to be (the tool marker
  /// where the robot puts it) are not expected either.
  Expected expected(const DualArmModel& world, const DualArmModel& model, double now) override {
    (void)world;  // what the tracker believes, not the world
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
        // is as old as the sighting (docs/decisions.md, "A believed object's drift bounded by the
        // estimator's window").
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

  const Expected* detectable() const override { return &detectable_; }
  const vpImage<unsigned char>* image() const override { return &image_; }
  void pick(const Eigen::Vector2d& click) override { pickGoal(scene_, last_tags_, click); }
  void summarizeTimings(VisionFigures& sum) const override {
    sum.tracker_ms_p50 = quantile(processing_ms_, 0.5);
    sum.tracker_ms_p99 = quantile(processing_ms_, 0.99);
    sum.render_ms_p50 = quantile(render_ms_, 0.5);
  }

 private:
  const Scenario& sc_;
  std::vector<double> processing_ms_, render_ms_;
  /// Could the last result's image show a tag of the goal, of the occluder, wholly and unhidden (from the
  /// simulated world's truth)?
  Expected detectable_;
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
class LiveVision final : public VisionSource {
 public:
  LiveVision(const Scenario& sc, std::chrono::steady_clock::time_point epoch)
      : scene_(*sc.scene),
        camera_(sc.camera),
        thread_(std::make_unique<ObjectTracker>(scene_, camera_, sc.tracker), /*drop_when_busy=*/true),
        capture_(sc.vision_camera, sc.camera, thread_, epoch, sc.vision_rate_hz) {}

  bool simulated() const override { return false; }
  Expected expected(const DualArmModel& world, const DualArmModel& belief, double t) override {
    (void)world, (void)belief, (void)t;
    return Expected();  // the live path merges every frame as found or not (RunVision::step)
  }
  std::optional<Observation> poll() override {
    auto r = thread_.poll();
    if (!r) return std::nullopt;
    processing_ms_.push_back(r->processing_ms);
    last_tags_ = r->tag_detections;
    return toObservation(scene_, r->estimates, camera_, r->capture_time);
  }
  void pick(const Eigen::Vector2d& click) override { pickGoal(scene_, last_tags_, click); }
  void summarizeTimings(VisionFigures& sum) const override {
    sum.tracker_ms_p50 = quantile(processing_ms_, 0.5);
    sum.tracker_ms_p99 = quantile(processing_ms_, 0.99);
  }

 private:
  std::vector<double> processing_ms_;
  Scene scene_;
  CameraIntrinsics camera_;
  VisionThread thread_;
  CameraCapture capture_;
  std::vector<TagDetection> last_tags_;
};

}  // namespace

std::unique_ptr<VisionSource> makeVisionSource(const Scenario& sc, bool realtime,
                                               std::chrono::steady_clock::time_point wall0) {
  switch (sc.vision_source) {
    case VisionSourceKind::truth:
      return std::make_unique<TruthVision>(sc);
    case VisionSourceKind::rendered:
      return std::make_unique<RenderedVision>(sc);
    case VisionSourceKind::camera:
      if (!realtime)
        throw std::invalid_argument("vision.source = camera runs in real time only: use clearview run");
      return std::make_unique<LiveVision>(sc, wall0);
  }
  throw std::logic_error("makeVisionSource: unknown vision source");
}

}  // namespace clearview::app
