#include "servo/image_point.h"

#include <Eigen/Geometry>

namespace clearview {
Eigen::Matrix<double, 2, 6> pointInteractionMatrix(double x, double y, double Z) {
  Eigen::Matrix<double, 2, 6> L;
  L << -1.0 / Z, 0.0, x / Z, x * y, -(1.0 + x * x), y,  //
      0.0, -1.0 / Z, y / Z, 1.0 + y * y, -x * y, -x;
  return L;
}

namespace {

/// The image motion of a camera-frame point P whose own motion in the base frame is the velocity bv and
/// the acceleration Mt qdd_t + a0 (Mt: 3 x 7, the tool arm's columns; zero for world points).
PointMotion pointMotion(const DualArmModel& model, const CameraIntrinsics& camera, const Eigen::Vector3d& P,
                        const Eigen::Matrix<double, 3, kArmDof>& bMt, const Eigen::Vector3d& bv,
                        const Eigen::Vector3d& a0, ScalarMotion* depth) {
  const Eigen::Matrix3d cRb = model.bMc().linear().transpose();
  const Vector6d& vc = model.cameraVelocity();
  const Eigen::Vector3d v = vc.head<3>(), w = vc.tail<3>();
  const ArmJacobian& Jc = model.cameraJacobian();
  const Vector6d& dc = model.cameraDrift();

  const Eigen::Vector3d c_own = cRb * bv;
  const Eigen::Vector3d Pdot = -v - w.cross(P) + c_own;

  // P'' = M qdd + D.
  Eigen::Matrix<double, 3, kDof> M;
  M.leftCols<kArmDof>() = -Jc.topRows<3>() + skew(P) * Jc.bottomRows<3>();
  M.rightCols<kArmDof>() = cRb * bMt;
  const Eigen::Vector3d D = -dc.head<3>() + P.cross(dc.tail<3>()) - w.cross(Pdot) + cRb * a0 - w.cross(c_own);

  const double Z = P.z(), x = P.x() / Z, y = P.y() / Z;
  const double xd = (Pdot.x() - x * Pdot.z()) / Z, yd = (Pdot.y() - y * Pdot.z()) / Z;
  Eigen::Matrix<double, 2, 3> proj;
  proj << 1.0 / Z, 0.0, -x / Z, 0.0, 1.0 / Z, -y / Z;
  const Eigen::Vector2d scale(camera.px, camera.py);

  if (depth) {
    depth->value[0] = Z;
    depth->rate[0] = Pdot.z();
    depth->J = M.row(2);
    depth->drift[0] = D.z();
  }
  PointMotion m;
  m.value = camera.toPixel({x, y});
  m.rate = scale.cwiseProduct(Eigen::Vector2d(xd, yd));
  m.J = scale.asDiagonal() * (proj * M);
  m.drift = scale.cwiseProduct(proj * D - 2.0 * Pdot.z() / Z * Eigen::Vector2d(xd, yd));
  return m;
}

}  // namespace

PointMotion imagePointMotion(const DualArmModel& model, const CameraIntrinsics& camera,
                             const Eigen::Vector3d& P, PointCarrier carrier,
                             const Eigen::Vector3d& b_velocity, const Eigen::Vector3d& b_acceleration,
                             ScalarMotion* depth) {
  if (carrier == PointCarrier::tool)
    return pointMotion(model, camera, P, model.tcpJacobian(ArmRole::tool).topRows<3>(),
                       model.tcpVelocity(ArmRole::tool).head<3>(), model.tcpDrift(ArmRole::tool).head<3>(),
                       depth);
  return pointMotion(model, camera, P, Eigen::Matrix<double, 3, kArmDof>::Zero(), b_velocity, b_acceleration,
                     depth);
}

PointMotion imagePointMotionCarried(const DualArmModel& model, const CameraIntrinsics& camera,
                                    const Eigen::Vector3d& cP, const CarriedPoint& carried,
                                    ScalarMotion* depth) {
  return pointMotion(model, camera, cP, carried.J, carried.velocity, carried.drift, depth);
}

PointMotion imagePointMotionOfBasePoint(const DualArmModel& model, const CameraIntrinsics& camera,
                                        const Eigen::Vector3d& bP, PointCarrier carrier,
                                        const Eigen::Vector3d& b_velocity,
                                        const Eigen::Vector3d& b_acceleration) {
  return imagePointMotion(model, camera, model.bMc().inverse() * bP, carrier, b_velocity, b_acceleration);
}

}  // namespace clearview
