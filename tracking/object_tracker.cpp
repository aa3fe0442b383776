#include "tracking/object_tracker.h"

#include "tracking/model_tracker.h"
#include "tracking/pose_refinement.h"

#include <visp3/core/vpImage.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <stdexcept>

#include <unistd.h>

namespace clearview {
namespace {

namespace fs = std::filesystem;

std::map<int, double> tagSizes(const Scene& scene) {
  std::map<int, double> sizes;
  for (const SceneObject& o : scene.objects)
    for (const SceneTag& t : o.tags)
      sizes[t.id] = t.size;
  return sizes;
}

}  // namespace

ObjectTracker::ObjectTracker(const Scene& scene, const CameraIntrinsics& camera, const Config& config)
    : scene_(scene),
      camera_(camera),
      config_(config),
      detector_(scene.family, 0.05, camera, tagSizes(scene), config.quad_decimate) {
  model_trackers_.resize(scene_.objects.size());
  detector_.setQuadSigma(config.quad_sigma);
  detector_.setRefineEdges(config.refine_edges);
  detector_.setThreads(config.detector_threads);
  detector_.roi_tracking = config.roi_tracking;
  detector_.predicted_regions = config.predicted_regions;
  detector_.full_every = config.full_search_every;
  model_tracking_.assign(scene_.objects.size(), false);
  frames_without_tags_.assign(scene_.objects.size(), 0);
  if (!config_.model_tracking) return;
  // ViSP's tracker reads its model from a file: write each object's scaled model once.
  model_dir_ = (fs::temp_directory_path() / ("clearview-models-" + std::to_string(::getpid()))).string();
  fs::create_directories(model_dir_);
  ModelTracker::Config mc;
  mc.edges = config_.edges;
  mc.klt = config_.klt;
  mc.max_projection_error_deg = config_.max_projection_error_deg;
  for (size_t i = 0; i < scene_.objects.size(); ++i) {
    const std::string file = (fs::path(model_dir_) / (scene_.objects[i].name + ".cao")).string();
    writeCaoModel(scene_.objects[i].model, file);
    model_trackers_[i] = std::make_unique<ModelTracker>(file, camera_, mc);
  }
}

ObjectTracker::~ObjectTracker() {
  if (!model_dir_.empty()) {
    std::error_code ignored;
    fs::remove_all(model_dir_, ignored);
  }
}

std::vector<ObjectEstimate> ObjectTracker::track(const vpImage<unsigned char>& image) {
  if (static_cast<int>(image.getWidth()) != camera_.width ||
      static_cast<int>(image.getHeight()) != camera_.height)
    throw std::invalid_argument("an image of " + std::to_string(image.getWidth()) + "x" +
                                std::to_string(image.getHeight()) + " px for a camera calibrated at " +
                                std::to_string(camera_.width) + "x" + std::to_string(camera_.height));
  tags_ = detector_.detect(image);
  std::vector<ObjectEstimate> out;
  for (size_t i = 0; i < scene_.objects.size(); ++i) {
    const SceneObject& o = scene_.objects[i];
    ObjectEstimate e;
    e.name = o.name;
    e.role = o.role;
    // Every corner of every tag of this object found in the image.
    std::vector<Eigen::Vector3d> oP;
    std::vector<Eigen::Vector2d> uv;
    std::vector<Eigen::Isometry3d> candidates;
    for (const TagDetection& d : tags_)
      for (const SceneTag& t : o.tags)
        if (t.id == d.id) {
          const auto corners = t.corners();
          for (int k = 0; k < 4; ++k) {
            oP.push_back(corners[k]);
            uv.push_back(d.corners[k]);
          }
          candidates.push_back(d.cMo * t.oMt.inverse());
          ++e.tags_seen;
        }
    if (e.tags_seen > 0) {
      // Each tag's own pose starts a refinement over all corners; the best fit wins. Tags on different
      // faces of the object settle the planar ambiguity of any single one.
      double best = INFINITY;
      for (const Eigen::Isometry3d& start : candidates) {
        double rms = INFINITY;
        const Eigen::Isometry3d cMo = e.tags_seen == 1 ? start : refinePose(oP, uv, camera_, start, &rms);
        if (e.tags_seen == 1) rms = reprojectionError(oP, uv, camera_, cMo);
        if (rms < best) {
          best = rms;
          e.cMo = cMo;
        }
      }
      e.reprojection_error_px = best;
      e.found = best <= config_.max_reprojection_px;
      if (e.found) e.source = ObjectEstimate::Source::tags;
    }
    frames_without_tags_[i] = e.tags_seen > 0 ? 0 : frames_without_tags_[i] + 1;
    if (model_trackers_[i]) {
      ModelTracker& mt = *model_trackers_[i];
      // The model tracker's pose is kept only where it agrees with the tags (when they are seen): on small
      // tagged objects the tags' inner edges pull the moving edges away (measured on the rendered 4 cm
      // cube: 42 mm off one frame after the start, at a projection error of only 7 degrees).
      const bool tracked = model_tracking_[i] && mt.track(image);
      const bool agrees =
          !e.found || ((mt.pose().translation() - e.cMo.translation()).norm() <= config_.model_gate_m &&
                       Eigen::AngleAxisd(mt.pose().linear() * e.cMo.linear().transpose()).angle() <=
                           config_.model_gate_rad);
      // Without any of its tags in view, the model tracker bridges at most model_bridge_frames images:
      // KLT points latch onto whatever slides in front of the object (measured: the goal "tracked" on
      // behind the occluder for 25 frames).
      const bool bridged = e.tags_seen > 0 || frames_without_tags_[i] < config_.model_bridge_frames;
      if (tracked && agrees && bridged) {
        e.found = true;
        e.cMo = mt.pose();
        e.source = ObjectEstimate::Source::model;
        e.projection_error_deg = mt.projectionErrorDeg();
      } else if (e.found) {
        mt.init(image, e.cMo);  // (re)start from the tags
        model_tracking_[i] = true;
      } else {
        model_tracking_[i] = false;
      }
    }
    out.push_back(e);
  }
  return out;
}

void VelocityEstimator::add(double t, const Eigen::Vector3d& p) {
  samples_.emplace_back(t, p);
  while (!samples_.empty() && samples_.front().first < t - window_)
    samples_.erase(samples_.begin());
}

Eigen::Vector3d VelocityEstimator::velocity() const {
  if (samples_.size() < 3 || samples_.back().first - samples_.front().first < 0.5 * window_)
    return Eigen::Vector3d::Zero();
  double tm = 0;
  Eigen::Vector3d pm = Eigen::Vector3d::Zero();
  for (const auto& [t, p] : samples_) {
    tm += t;
    pm += p;
  }
  tm /= static_cast<double>(samples_.size());
  pm /= static_cast<double>(samples_.size());
  double stt = 0;
  Eigen::Vector3d stp = Eigen::Vector3d::Zero();
  for (const auto& [t, p] : samples_) {
    stt += (t - tm) * (t - tm);
    stp += (t - tm) * (p - pm);
  }
  const Eigen::Vector3d v = stp / stt;
  return v.norm() < min_speed_ ? Eigen::Vector3d::Zero() : v;
}

bool hidesPoint(const PlacedSolid& solid, const Eigen::Vector3d& cP, double slack) {
  const double length = cP.norm();
  if (!solid.model || length <= slack) return false;
  // x(s) = s cP for s in [0, s_max]; inside the solid where n . (x - p) <= 0 for every face.
  double lo = 0.0, hi = 1.0 - slack / length;
  const CaoModel& m = *solid.model;
  for (size_t f = 0; f < m.faces.size() && lo < hi; ++f) {
    const Eigen::Vector3d n = solid.cMo.linear() * m.normals[f];
    const double np = n.dot(solid.cMo * m.points[static_cast<size_t>(m.faces[f][0])]), nd = n.dot(cP);
    if (std::abs(nd) < 1e-12) {
      if (np < 0) return false;  // parallel to the face and outside it
    } else if (nd > 0) {
      hi = std::min(hi, np / nd);
    } else {
      lo = std::max(lo, np / nd);
    }
  }
  return lo < hi;
}

bool tagsExpectedVisible(const SceneObject& object, const Eigen::Isometry3d& cMo,
                         const CameraIntrinsics& camera, const std::vector<PlacedSolid>& hiders,
                         double margin_px, double min_side_px) {
  for (const SceneTag& t : object.tags) {
    const Eigen::Isometry3d cMt = cMo * t.oMt;
    const Eigen::Vector3d centre = cMt.translation();
    if (centre.z() <= 0) continue;
    // z is the tag's outward normal: it must point back towards the camera.
    if (cMt.linear().col(2).dot(centre.normalized()) > -std::cos(60.0 * M_PI / 180.0)) continue;
    bool inside = true;
    double side = INFINITY;
    std::array<Eigen::Vector2d, 4> uv;
    const auto corners = t.corners();
    for (int k = 0; k < 4 && inside; ++k) {
      const CameraIntrinsics::Projection p = camera.project(cMo * corners[k], 0.0);
      if (!p.in_front) {
        inside = false;
        break;
      }
      uv[k] = p.uv;
      inside = uv[k].x() >= margin_px && uv[k].y() >= margin_px && uv[k].x() < camera.width - margin_px &&
               uv[k].y() < camera.height - margin_px;
    }
    if (!inside) continue;
    // Nothing in front of the tag and the quiet ring around it: a 5x5 grid over the square 1.5 times the
    // tag's side (the white ring of the 36h11 family alone is 1.25; the detector loses a tag whose ring
    // another object touches, measured on the tool marker over the goal's top tag).
    const Eigen::Vector3d mid = 0.25 * (corners[0] + corners[1] + corners[2] + corners[3]);
    bool hidden = false;
    for (int i = 0; i < 5 && !hidden && !hiders.empty(); ++i)
      for (int j = 0; j < 5 && !hidden; ++j) {
        const double a = i / 4.0, b = j / 4.0;
        const Eigen::Vector3d p = (1 - a) * (1 - b) * corners[0] + a * (1 - b) * corners[1] +
                                  a * b * corners[2] + (1 - a) * b * corners[3];
        const Eigen::Vector3d c = cMo * (mid + 1.5 * (p - mid));
        hidden =
            std::any_of(hiders.begin(), hiders.end(), [&](const PlacedSolid& h) { return hidesPoint(h, c); });
      }
    if (hidden) continue;
    for (int k = 0; k < 4; ++k)
      side = std::min(side, (uv[k] - uv[(k + 1) % 4]).norm());
    if (side >= min_side_px) return true;
  }
  return false;
}

int objectAtPixel(const Scene& scene, const std::vector<TagDetection>& tags, const Eigen::Vector2d& uv) {
  for (const TagDetection& d : tags) {
    // Inside the quadrilateral: the same side of all four edges (either winding).
    int sign = 0;
    bool inside = true;
    for (int k = 0; k < 4 && inside; ++k) {
      const Eigen::Vector2d a = d.corners[k], b = d.corners[(k + 1) % 4];
      const double cross = (b - a).x() * (uv - a).y() - (b - a).y() * (uv - a).x();
      const int s = cross > 0 ? 1 : cross < 0 ? -1 : 0;
      if (s != 0 && sign != 0 && s != sign) inside = false;
      if (s != 0) sign = s;
    }
    if (!inside) continue;
    for (size_t i = 0; i < scene.objects.size(); ++i)
      for (const SceneTag& t : scene.objects[i].tags)
        if (t.id == d.id) return static_cast<int>(i);
  }
  return -1;
}

void setGoal(Scene& scene, int index) {
  if (index < 0 || static_cast<size_t>(index) >= scene.objects.size())
    throw std::invalid_argument("no scene object " + std::to_string(index));
  SceneObject& o = scene.objects[static_cast<size_t>(index)];
  if (o.role == ObjectRole::occluder || o.role == ObjectRole::tool)
    throw std::invalid_argument("'" + o.name + "' is the " + toString(o.role) + ", it cannot be the goal");
  for (SceneObject& other : scene.objects)
    if (other.role == ObjectRole::goal) other.role = ObjectRole::other;
  o.role = ObjectRole::goal;
}

namespace {

/// Every model point of a found object where its pose puts it (camera frame), and a bound on their position
/// error: the tags' reprojection error (at least a pixel) seen at the object's depth, times 3.
void placeSolid(const SceneObject& o, const ObjectEstimate& e, const CameraIntrinsics& camera,
                ObservedSolid& solid) {
  solid.count = std::min(static_cast<int>(o.model.points.size()), kMaxOccluderVertices);
  for (int k = 0; k < solid.count; ++k)
    solid.points_c[k] = e.cMo * o.model.points[static_cast<size_t>(k)];
  const double depth = std::max(e.cMo.translation().z(), 0.0);
  solid.uncertainty = 3.0 * std::max(e.reprojection_error_px, 1.0) * depth / std::min(camera.px, camera.py);
}

}  // namespace

Observation toObservation(const Scene& scene, const std::vector<ObjectEstimate>& estimates,
                          const CameraIntrinsics& camera, double time) {
  Observation obs;
  obs.time = obs.goal_time = time;
  for (size_t i = 0; i < estimates.size() && i < scene.objects.size(); ++i) {
    const SceneObject& o = scene.objects[i];
    const ObjectEstimate& e = estimates[i];
    switch (o.role) {
      case ObjectRole::goal: {
        const auto& face = o.model.faces[o.goal_face];
        obs.goal_count = std::min(static_cast<int>(face.size()), kMaxGoalVertices);
        for (int k = 0; k < obs.goal_count; ++k)
          obs.goal[k] = e.found ? observe(camera, e.cMo * o.model.points[face[k]]) : ObservedPoint();
        if (e.found) placeSolid(o, e, camera, obs.goal_solid);
        break;
      }
      case ObjectRole::occluder: {
        // The scene's k-th occluder is the observation's k-th (Scene refuses more than kMaxOccluders).
        if (obs.occluder_count == kMaxOccluders) break;
        ObservedOccluder& occ = obs.occluders[obs.occluder_count++];
        occ.time = time;
        occ.count = std::min(static_cast<int>(o.model.points.size()), kMaxOccluderVertices);
        for (int k = 0; k < occ.count; ++k)
          occ.vertices[k] = e.found ? observe(camera, e.cMo * o.model.points[k]) : ObservedPoint();
        if (e.found) placeSolid(o, e, camera, occ.solid);
        break;
      }
      case ObjectRole::tool:
        obs.tool = e.found ? observe(camera, (e.cMo * o.tcpMo.inverse()).translation()) : ObservedPoint();
        break;
      case ObjectRole::other:
        break;
    }
  }
  return obs;
}

}  // namespace clearview
