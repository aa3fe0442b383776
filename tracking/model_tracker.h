#pragma once
/// \file model_tracker.h
/// Model-based tracking of one object (ViSP's vpMbGenericTracker: moving edges, optionally KLT points) from a
/// .cao model, initialised from a pose (an AprilTag's, or a given one), with ViSP's projection error as the
/// measure of how well the model fits the image.

#include "core/camera_intrinsics.h"

#include <Eigen/Geometry>

#include <memory>
#include <string>

template <class Type>
class vpImage;

namespace clearview {

class ModelTracker {
 public:
  struct Config {
    bool edges = true;  ///< moving edges along the model's visible edges
    bool klt = false;   ///< KLT points on the visible faces (at least one of the two)
    /// A tracking whose projection error (degrees, 0..90) exceeds this is reported as lost.
    double max_projection_error_deg = 35.0;
  };
  /// `settings_xml`: vpMbGenericTracker's XML settings (moving-edge and KLT parameters, camera), optional.
  ModelTracker(const std::string& cao_model, const CameraIntrinsics& camera, const Config& config,
               const std::string& settings_xml = "");
  ~ModelTracker();

  /// Starts from the object pose cMo in this image.
  void init(const vpImage<unsigned char>& image, const Eigen::Isometry3d& cMo);
  /// Tracks into the next image. Returns false when tracking failed or the projection error exceeds the
  /// limit (the caller then falls back to detection and init()).
  bool track(const vpImage<unsigned char>& image);

  const Eigen::Isometry3d& pose() const { return cMo_; }
  double projectionErrorDeg() const { return projection_error_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Config config_;
  Eigen::Isometry3d cMo_ = Eigen::Isometry3d::Identity();
  double projection_error_ = 0.0;
};

}  // namespace clearview
