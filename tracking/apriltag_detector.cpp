#include "tracking/apriltag_detector.h"

#include "tracking/visp_conversions.h"

#include <visp3/core/vpImage.h>
#include <visp3/core/vpPoint.h>
#include <visp3/detection/vpDetectorAprilTag.h>

#include <cmath>
#include <stdexcept>

namespace clearview {
namespace {

vpDetectorAprilTag::vpAprilTagFamily parseFamily(const std::string& f) {
  if (f == "36h11") return vpDetectorAprilTag::TAG_36h11;
  if (f == "25h9") return vpDetectorAprilTag::TAG_25h9;
  if (f == "16h5") return vpDetectorAprilTag::TAG_16h5;
  if (f == "circle21h7") return vpDetectorAprilTag::TAG_CIRCLE21h7;
  throw std::invalid_argument("tag family '" + f +
                              "' is not one ViSP 3.5 detects (36h11, 25h9, 16h5, circle21h7)");
}

}  // namespace

struct AprilTagDetector::Impl {
  vpDetectorAprilTag detector;
  vpCameraParameters cam;
  CameraIntrinsics intrinsics;
  double default_size;
  std::map<int, double> sizes;
  std::map<int, Eigen::Isometry3d> previous;  ///< last pose per tag id

  double sizeOf(int id) const {
    const auto it = sizes.find(id);
    return it == sizes.end() ? default_size : it->second;
  }
  /// RMS reprojection error (px) of the tag's corners under cMo.
  double error(const Eigen::Isometry3d& cMo, const std::vector<vpPoint>& object,
               const std::array<Eigen::Vector2d, 4>& corners) const {
    double sum = 0;
    for (size_t k = 0; k < 4; ++k) {
      const Eigen::Vector3d c =
          cMo * Eigen::Vector3d(object[k].get_oX(), object[k].get_oY(), object[k].get_oZ());
      sum += (intrinsics.toPixel({c.x() / c.z(), c.y() / c.z()}) - corners[k]).squaredNorm();
    }
    return std::sqrt(sum / 4);
  }
};

AprilTagDetector::AprilTagDetector(const std::string& family, double default_size,
                                   const CameraIntrinsics& camera, std::map<int, double> sizes,
                                   double quad_decimate)
    : impl_(std::make_unique<Impl>()) {
  if (!(default_size > 0)) throw std::invalid_argument("tag size must be positive");
  if (!(quad_decimate >= 1.0)) throw std::invalid_argument("quad decimation must be >= 1");
  impl_->detector.setAprilTagFamily(parseFamily(family));
  impl_->detector.setAprilTagPoseEstimationMethod(vpDetectorAprilTag::HOMOGRAPHY_VIRTUAL_VS);
  impl_->detector.setAprilTagQuadDecimate(static_cast<float>(quad_decimate));
  impl_->detector.setAprilTagNbThreads(1);  // a second thread only adds overhead on 2 cores (measured)
  impl_->cam.initPersProjWithoutDistortion(camera.px, camera.py, camera.u0, camera.v0);
  impl_->intrinsics = camera;
  impl_->default_size = default_size;
  impl_->sizes = std::move(sizes);
}

AprilTagDetector::~AprilTagDetector() = default;

std::vector<TagDetection> AprilTagDetector::detect(const vpImage<unsigned char>& image) {
  Impl& im = *impl_;
  std::vector<TagDetection> out;
  if (!im.detector.detect(image)) return out;
  const std::vector<int> ids = im.detector.getTagsId();
  const std::vector<std::vector<vpImagePoint>> corners = im.detector.getTagsCorners();
  std::map<int, double> size_map;
  for (int id : ids)
    size_map[id] = im.sizeOf(id);
  const std::vector<std::vector<vpPoint>> object = im.detector.getTagsPoints3D(ids, size_map);
  for (size_t i = 0; i < ids.size(); ++i) {
    TagDetection d;
    d.id = ids[i];
    for (int k = 0; k < 4; ++k)
      d.corners[k] = {corners[i][k].get_u(), corners[i][k].get_v()};
    vpHomogeneousMatrix cMo1, cMo2;
    if (!im.detector.getPose(i, im.sizeOf(d.id), im.cam, cMo1, &cMo2)) continue;
    const Eigen::Isometry3d a = toEigen(cMo1), b = toEigen(cMo2);
    const double ea = im.error(a, object[i], d.corners), eb = im.error(b, object[i], d.corners);
    bool pick_a = ea <= eb;
    const double ratio = std::max(ea, eb) / std::max(std::min(ea, eb), 1e-9);
    if (ratio < ambiguity_ratio && im.previous.count(d.id)) {
      const Eigen::Matrix3d& R = im.previous[d.id].linear();
      const double da = Eigen::AngleAxisd(a.linear() * R.transpose()).angle();
      const double db = Eigen::AngleAxisd(b.linear() * R.transpose()).angle();
      pick_a = da <= db;
      d.ambiguous = true;
    }
    d.cMo = pick_a ? a : b;
    d.reprojection_error_px = pick_a ? ea : eb;
    im.previous[d.id] = d.cMo;
    out.push_back(d);
  }
  return out;
}

}  // namespace clearview
