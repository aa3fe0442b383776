#include "tracking/apriltag_detector.h"

#include "tracking/pose_refinement.h"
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

void AprilTagDetector::setQuadSigma(double sigma) {
  if (!(sigma >= 0.0)) throw std::invalid_argument("quad sigma must be >= 0");
  impl_->detector.setAprilTagQuadSigma(static_cast<float>(sigma));
}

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
    // The apriltag library puts pixel centres at half-integers, ViSP's camera model at integers: without
    // this shift every corner is half a pixel off (measured on rendered tags: +0.5 px in u and v, which on
    // a 30-pixel tag is a 1.7 % depth error).
    std::vector<Eigen::Vector3d> oP(4);
    std::vector<Eigen::Vector2d> uv(4);
    for (int k = 0; k < 4; ++k) {
      d.corners[k] = {corners[i][k].get_u() - 0.5, corners[i][k].get_v() - 0.5};
      uv[k] = d.corners[k];
      oP[k] = {object[i][k].get_oX(), object[i][k].get_oY(), object[i][k].get_oZ()};
    }
    // ViSP's two planar solutions, each refined on the shifted corners.
    vpHomogeneousMatrix cMo1, cMo2;
    if (!im.detector.getPose(i, im.sizeOf(d.id), im.cam, cMo1, &cMo2)) continue;
    // A tag seen head-on has no second solution: ViSP then returns a non-finite one (seen in the
    // simulator: tags dropped as unfit). Such a solution, or a refinement that diverges, never wins.
    auto finite = [](const Eigen::Isometry3d& T) { return T.matrix().allFinite(); };
    auto refine = [&](const vpHomogeneousMatrix& start, double& err) {
      Eigen::Isometry3d T = toEigen(start);
      err = INFINITY;
      if (!finite(T)) return T;
      T = refinePose(oP, uv, im.intrinsics, T, &err);
      if (!finite(T) || !std::isfinite(err)) err = INFINITY;
      return T;
    };
    double ea = INFINITY, eb = INFINITY;
    const Eigen::Isometry3d a = refine(cMo1, ea);
    const Eigen::Isometry3d b = refine(cMo2, eb);
    if (!std::isfinite(ea) && !std::isfinite(eb)) continue;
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
