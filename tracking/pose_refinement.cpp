#include "tracking/pose_refinement.h"

#include <Eigen/Cholesky>

#include <cmath>
#include <stdexcept>

namespace clearview {
namespace {

/// Residuals (px, predicted - measured) and their Jacobian with respect to a perturbation of the points in
/// the camera frame, X' = X + rho + phi x X (delta = [rho; phi]). False if a point is not in front.
bool linearise(const std::vector<Eigen::Vector3d>& object, const std::vector<Eigen::Vector2d>& pixels,
               const CameraIntrinsics& cam, const Eigen::Isometry3d& cMo, Eigen::VectorXd& r,
               Eigen::Matrix<double, Eigen::Dynamic, 6>& J) {
  const long n = static_cast<long>(object.size());
  r.resize(2 * n);
  J.resize(2 * n, 6);
  for (long k = 0; k < n; ++k) {
    const Eigen::Vector3d X = cMo * object[k];
    if (X.z() <= 1e-6) return false;
    const double iz = 1.0 / X.z();
    r.segment<2>(2 * k) = cam.toPixel({X.x() * iz, X.y() * iz}) - pixels[k];
    Eigen::Matrix<double, 2, 3> dp;  // d pixel / d X
    dp << cam.px * iz, 0, -cam.px * X.x() * iz * iz, 0, cam.py * iz, -cam.py * X.y() * iz * iz;
    Eigen::Matrix3d skew;
    skew << 0, -X.z(), X.y(), X.z(), 0, -X.x(), -X.y(), X.x(), 0;
    J.block<2, 3>(2 * k, 0) = dp;
    J.block<2, 3>(2 * k, 3) = -dp * skew;  // d(phi x X)/d phi = -[X]x
  }
  return true;
}

Eigen::Isometry3d perturbed(const Eigen::Isometry3d& cMo, const Eigen::Matrix<double, 6, 1>& delta) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d phi = delta.tail<3>();
  if (phi.norm() > 0) T.linear() = Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix();
  T.translation() = delta.head<3>();
  return T * cMo;
}

}  // namespace

double reprojectionError(const std::vector<Eigen::Vector3d>& object,
                         const std::vector<Eigen::Vector2d>& pixels, const CameraIntrinsics& camera,
                         const Eigen::Isometry3d& cMo) {
  double sum = 0;
  for (size_t k = 0; k < object.size(); ++k) {
    const CameraIntrinsics::Projection p = camera.project(cMo * object[k], 1e-6);
    if (!p.in_front) return 1e6;
    sum += (p.uv - pixels[k]).squaredNorm();
  }
  return object.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(object.size()));
}

// Levenberg-Marquardt on the reprojection error in pixels, written here rather than calling vpPose's
// VIRTUAL_VS: that took about 145 us per 4-point refinement on this machine (two per tag, 24 per frame of
// 12 tags: 3.5 ms), this about a tenth (bench track; cross-checked against vpPose in the tests).
Eigen::Isometry3d refinePose(const std::vector<Eigen::Vector3d>& object,
                             const std::vector<Eigen::Vector2d>& pixels, const CameraIntrinsics& camera,
                             const Eigen::Isometry3d& initial, double* rms_px) {
  if (object.size() != pixels.size() || object.size() < 4)
    throw std::invalid_argument("refinePose: needs at least 4 matching 2D-3D points");
  Eigen::Isometry3d cMo = initial;
  Eigen::VectorXd r, r_try;
  Eigen::Matrix<double, Eigen::Dynamic, 6> J, J_try;
  if (!linearise(object, pixels, camera, cMo, r, J)) {
    if (rms_px) *rms_px = INFINITY;
    return cMo;
  }
  double cost = r.squaredNorm(), mu = 1e-3;
  for (int it = 0; it < 50; ++it) {
    const Eigen::Matrix<double, 6, 6> H = J.transpose() * J;
    const Eigen::Matrix<double, 6, 1> g = J.transpose() * r;
    Eigen::Matrix<double, 6, 6> A = H;
    A.diagonal() += mu * H.diagonal().cwiseMax(1e-9);
    const Eigen::Matrix<double, 6, 1> delta = A.ldlt().solve(-g);
    const Eigen::Isometry3d next = perturbed(cMo, delta);
    if (linearise(object, pixels, camera, next, r_try, J_try) && r_try.squaredNorm() < cost) {
      const double gain = cost - r_try.squaredNorm();
      cMo = next;
      r.swap(r_try);
      J.swap(J_try);
      cost = r.squaredNorm();
      mu = std::max(1e-9, mu * 0.3);
      if (delta.norm() < 1e-10 || gain < 1e-14 * (1.0 + cost)) break;
    } else {
      mu *= 10;
      if (mu > 1e8) break;
    }
  }
  if (rms_px) *rms_px = std::sqrt(cost / static_cast<double>(object.size()));
  return cMo;
}

}  // namespace clearview
