#pragma once
/// \file object_tracker.h
/// Poses of the scene's AprilTag-marked objects in one image: every tag of an object found in the image
/// contributes its four corners to one pose (virtual visual servoing from the best single-tag solution),
/// optionally followed by ViSP's model-based tracker (edges, KLT), which falls back to the tags when it
/// fails or its projection error grows. Also turns the poses into the controller's Observation.

#include "core/camera_intrinsics.h"
#include "core/observation.h"
#include "tracking/apriltag_detector.h"
#include "tracking/scene.h"

#include <Eigen/Geometry>

#include <memory>
#include <string>
#include <vector>

template <class Type>
class vpImage;

namespace clearview {

class ModelTracker;

struct ObjectEstimate {
  std::string name;
  ObjectRole role = ObjectRole::other;
  bool found = false;
  Eigen::Isometry3d cMo = Eigen::Isometry3d::Identity();
  double reprojection_error_px = 0.0;  ///< RMS over the corners of the tags used (tags), 0 for the model
  int tags_seen = 0;
  enum class Source { none, tags, model } source = Source::none;
  double projection_error_deg = 0.0;  ///< the model tracker's, when it gave the pose
};

class ObjectTracker {
 public:
  struct Config {
    double quad_decimate = 1.0;  ///< AprilTag quad decimation (speed against accuracy)
    double quad_sigma = 0.0;     ///< AprilTag blur before the quad search, px (noisy images)
    bool refine_edges = false;   ///< AprilTagDetector::setRefineEdges
    int detector_threads = 1;    ///< AprilTagDetector::setThreads
    /// The images are a video: search for tags around the last frame's (AprilTagDetector::roi_tracking).
    bool roi_tracking = false;
    bool predicted_regions = false;  ///< ... placed and laid as AprilTagDetector::predicted_regions says
    int full_search_every = 3;       ///< ... with a whole-image pass every this many frames (full_every)
    /// An object whose tags fit their pose worse than this (px RMS) is not found (a wrong or mixed-up tag).
    double max_reprojection_px = 3.0;
    bool model_tracking = false;  ///< follow each object with vpMbGenericTracker between tag detections
    bool edges = false;           ///< ... with moving edges (pulled off by the tags' own edges, see .cpp)
    bool klt = true;              ///< ... with KLT points (the tags' texture tracks well)
    double max_projection_error_deg = 35.0;
    /// Where the tags are seen too, the model tracker's pose is used only within this distance and angle of
    /// theirs; beyond, it restarts from the tags.
    double model_gate_m = 0.006, model_gate_rad = 0.1;
    /// Images in a row the model tracker may carry an object none of whose tags is found (0.5 s at 20 Hz).
    int model_bridge_frames = 10;
  };
  ObjectTracker(const Scene& scene, const CameraIntrinsics& camera, const Config& config);
  ~ObjectTracker();

  /// One estimate per scene object, in the scene's order. Throws std::invalid_argument for an image that is
  /// not of the camera's size.
  std::vector<ObjectEstimate> track(const vpImage<unsigned char>& image);
  const std::vector<TagDetection>& lastTags() const { return tags_; }
  const Scene& scene() const { return scene_; }

 private:
  Scene scene_;
  CameraIntrinsics camera_;
  Config config_;
  AprilTagDetector detector_;
  std::vector<std::unique_ptr<ModelTracker>> model_trackers_;  ///< per object when model tracking
  std::vector<bool> model_tracking_;                           ///< per object: the model tracker holds it
  std::vector<int> frames_without_tags_;                       ///< per object
  std::vector<TagDetection> tags_;
  std::string model_dir_;  ///< scaled .cao copies for ViSP's tracker
};

/// An object's linear velocity in the world frame from its recent positions: the least-squares slope over
/// the last `window` seconds, reported once they span at least half the window; speeds under `min_speed`
/// read as zero (pose noise, not motion).
class VelocityEstimator {
 public:
  explicit VelocityEstimator(double window = 0.5, double min_speed = 0.005)
      : window_(window), min_speed_(min_speed) {}
  void add(double t, const Eigen::Vector3d& p);
  Eigen::Vector3d velocity() const;
  double window() const { return window_; }

 private:
  double window_, min_speed_;
  std::vector<std::pair<double, Eigen::Vector3d>> samples_;
};

/// A convex solid where it is believed to be: a model and its pose in the camera frame.
struct PlacedSolid {
  const CaoModel* model = nullptr;
  Eigen::Isometry3d cMo = Eigen::Isometry3d::Identity();
};

/// Would the tracker find this object at cMo: does one of its tags lie wholly inside the image (with a
/// margin of `margin_px`), face the camera within 60 degrees, span at least `min_side_px`, and have no
/// part of it or of its quiet ring behind one of the `hiders` (the other objects where they are believed to
/// be)? A tag hidden behind an object the tracker does not know of is what a missing detection then
/// reveals.
bool tagsExpectedVisible(const SceneObject& object, const Eigen::Isometry3d& cMo,
                         const CameraIntrinsics& camera, const std::vector<PlacedSolid>& hiders = {},
                         double margin_px = 4.0, double min_side_px = 12.0);

/// Does the convex solid cut the segment from the camera centre to cP (camera frame), short of cP by
/// `slack` (m)? Clips the segment against every face's plane (Cyrus-Beck).
bool hidesPoint(const PlacedSolid& solid, const Eigen::Vector3d& cP, double slack = 1e-3);

/// The scene object one of whose tags, as detected, contains the image point `uv` (px), or -1: how the
/// operator picks the goal by clicking its tag.
int objectAtPixel(const Scene& scene, const std::vector<TagDetection>& tags, const Eigen::Vector2d& uv);

/// Makes object `index` the goal; the previous goal becomes an "other" object. Throws std::invalid_argument
/// for the occluder or the tool marker (they cannot be the goal) and for an index out of range.
void setGoal(Scene& scene, int index);

/// The measurements the controller needs from the estimates of one image captured at `time`: the goal's
/// polygon (its goal face), the occluder's vertices and the tool's TCP (through its marker), each point
/// with depth. What was not found stays invalid (never made up).
Observation toObservation(const Scene& scene, const std::vector<ObjectEstimate>& estimates,
                          const CameraIntrinsics& camera, double time);

}  // namespace clearview
