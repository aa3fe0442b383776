#include "tracking/pose_refinement.h"

#include "tracking/visp_conversions.h"

#include <visp3/core/vpPoint.h>
#include <visp3/vision/vpPose.h>

#include <cmath>
#include <stdexcept>

namespace clearview {

double reprojectionError(const std::vector<Eigen::Vector3d>& object,
                         const std::vector<Eigen::Vector2d>& pixels, const CameraIntrinsics& camera,
                         const Eigen::Isometry3d& cMo) {
  double sum = 0;
  for (size_t k = 0; k < object.size(); ++k) {
    const Eigen::Vector3d c = cMo * object[k];
    if (c.z() <= 1e-6) return 1e6;
    sum += (camera.toPixel({c.x() / c.z(), c.y() / c.z()}) - pixels[k]).squaredNorm();
  }
  return object.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(object.size()));
}

Eigen::Isometry3d refinePose(const std::vector<Eigen::Vector3d>& object,
                             const std::vector<Eigen::Vector2d>& pixels, const CameraIntrinsics& camera,
                             const Eigen::Isometry3d& initial, double* rms_px) {
  if (object.size() != pixels.size() || object.size() < 4)
    throw std::invalid_argument("refinePose: needs at least 4 matching 2D-3D points");
  vpPose pose;
  for (size_t k = 0; k < object.size(); ++k) {
    vpPoint p(object[k].x(), object[k].y(), object[k].z());
    const Eigen::Vector2d xy = camera.toNormalized(pixels[k]);
    p.set_x(xy.x());
    p.set_y(xy.y());
    pose.addPoint(p);
  }
  vpHomogeneousMatrix cMo = toVisp(initial);
  pose.computePose(vpPose::VIRTUAL_VS, cMo);
  const Eigen::Isometry3d out = toEigen(cMo);
  if (rms_px) *rms_px = reprojectionError(object, pixels, camera, out);
  return out;
}

}  // namespace clearview
