#include "tracking/model_tracker.h"

#include "core/quiet_stdout.h"

#include "tracking/visp_conversions.h"

#include <visp3/core/vpImage.h>
#include <visp3/mbt/vpMbGenericTracker.h>

#include <iostream>
#include <sstream>
#include <stdexcept>

namespace clearview {
namespace {}  // namespace

struct ModelTracker::Impl {
  vpMbGenericTracker tracker;
  explicit Impl(int type) : tracker(1, type) {}
};

ModelTracker::ModelTracker(const std::string& cao_model, const CameraIntrinsics& camera, const Config& config,
                           const std::string& settings_xml)
    : config_(config) {
  if (!config.edges && !config.klt)
    throw std::invalid_argument("model tracker: enable moving edges, KLT points or both");
  const int type = (config.edges ? vpMbGenericTracker::EDGE_TRACKER : 0) |
                   (config.klt ? vpMbGenericTracker::KLT_TRACKER : 0);
  impl_ = std::make_unique<Impl>(type);
  QuietStdout quiet;  // ViSP's tracker prints its progress on std::cout
  try {
    if (!settings_xml.empty()) impl_->tracker.loadConfigFile(settings_xml, false);
    vpCameraParameters cam;
    cam.initPersProjWithoutDistortion(camera.px, camera.py, camera.u0, camera.v0);
    impl_->tracker.setCameraParameters(cam);
    impl_->tracker.loadModel(cao_model);
  } catch (const vpException& e) {
    throw std::runtime_error(cao_model + ": the model-based tracker rejected it: " + e.getStringMessage());
  }
  impl_->tracker.setProjectionErrorComputation(true);
}

ModelTracker::~ModelTracker() = default;

void ModelTracker::init(const vpImage<unsigned char>& image, const Eigen::Isometry3d& cMo) {
  QuietStdout quiet;  // ViSP's tracker prints its progress on std::cout
  impl_->tracker.initFromPose(image, toVisp(cMo));
  cMo_ = cMo;
  projection_error_ = 0.0;
}

bool ModelTracker::track(const vpImage<unsigned char>& image) {
  try {
    impl_->tracker.track(image);
  } catch (const vpException&) {
    return false;  // lost: ViSP throws when too few features remain
  }
  vpHomogeneousMatrix cMo;
  impl_->tracker.getPose(cMo);
  cMo_ = toEigen(cMo);
  // ViSP computes the projection error along the model's edges from the image gradient; with KLT points
  // alone it reads 90 degrees whatever the fit, so only the moving-edge modes are judged by it (a KLT
  // tracking that loses its points throws above).
  projection_error_ = impl_->tracker.getProjectionError();
  return !config_.edges || projection_error_ <= config_.max_projection_error_deg;
}

}  // namespace clearview
