#include "servo/image_point.h"

#include <Eigen/Geometry>

namespace clearview {
Eigen::Matrix<double, 2, 6> pointInteractionMatrix(double x, double y, double Z) {
  Eigen::Matrix<double, 2, 6> L;
  L << -1.0 / Z, 0.0, x / Z, x * y, -(1.0 + x * x), y,  //
      0.0, -1.0 / Z, y / Z, 1.0 + y * y, -x * y, -x;
  return L;
}

Eigen::Vector3d cameraFrameVelocity(const DualArmModel& model, const Eigen::Vector3d& P,
                                    const Eigen::Vector3d& b_velocity) {
  const Eigen::Matrix3d cRb = model.bMc().linear().transpose();
  const Vector6d& vc = model.cameraVelocity();
  const Eigen::Vector3d v = vc.head<3>(), w = vc.tail<3>();
  const Eigen::Vector3d c_own = cRb * b_velocity;
  return -v - w.cross(P) + c_own;
}

Eigen::Vector2d imageRate(const CameraIntrinsics& camera, const Eigen::Vector3d& P,
                          const Eigen::Vector3d& Pdot) {
  const double Z = P.z(), x = P.x() / Z, y = P.y() / Z;
  const double xd = (Pdot.x() - x * Pdot.z()) / Z, yd = (Pdot.y() - y * Pdot.z()) / Z;
  return {camera.px * xd, camera.py * yd};
}

namespace {

/// A camera-frame point P whose own motion in the base frame is the velocity bv and the acceleration
/// Mt qdd_t + a0: \f$ \dot P \f$ and the drift D of \f$ \ddot P = M \ddot q + D \f$,
/// M = [-Jc_v + [P]x Jc_w, cRb Mt].
void cameraFrameTerms(const DualArmModel& model, const Eigen::Vector3d& P, const Eigen::Vector3d& bv,
                      const Eigen::Vector3d& a0, Eigen::Vector3d& Pdot, Eigen::Vector3d& D) {
  const Eigen::Matrix3d cRb = model.bMc().linear().transpose();
  const Eigen::Vector3d w = model.cameraVelocity().tail<3>();
  const Vector6d& dc = model.cameraDrift();
  const Eigen::Vector3d c_own = cRb * bv;
  Pdot = cameraFrameVelocity(model, P, bv);
  D = -dc.head<3>() + P.cross(dc.tail<3>()) - w.cross(Pdot) + cRb * a0 - w.cross(c_own);
}

SpaceMotion spaceMotion(const DualArmModel& model, const Eigen::Vector3d& P,
                        const Eigen::Matrix<double, 3, kArmDof>* bMt, const Eigen::Vector3d& bv,
                        const Eigen::Vector3d& a0) {
  SpaceMotion m;
  cameraFrameTerms(model, P, bv, a0, m.velocity, m.drift);
  const ArmJacobian& Jc = model.cameraJacobian();
  m.J.leftCols<kArmDof>().noalias() = skew(P) * Jc.bottomRows<3>();
  m.J.leftCols<kArmDof>() -= Jc.topRows<3>();
  if (bMt) m.J.rightCols<kArmDof>().noalias() = model.bMc().linear().transpose() * *bMt;
  return m;
}

/// The image motion of a camera-frame point P whose own motion in the base frame is the velocity bv and
/// the acceleration Mt qdd_t + a0 (bMt: 3 x 7, the tool arm's columns; null for a world point, whose are
/// zero). With S = diag(px, py) and the projection's Jacobian proj, J = S proj M is formed as Q (-Jc_v) + (Q
/// [P]x) Jc_w and Q cRb Mt, Q = S proj (2 x 3): M (3 x 14) is never built, and the tool arm's columns not at
/// all for a world point (the occlusion rows ask for some 70 points per tick).
PointMotion pointMotion(const DualArmModel& model, const CameraIntrinsics& camera, const Eigen::Vector3d& P,
                        const Eigen::Matrix<double, 3, kArmDof>* bMt, const Eigen::Vector3d& bv,
                        const Eigen::Vector3d& a0, ScalarMotion* depth) {
  const Eigen::Matrix3d cRb = model.bMc().linear().transpose();
  const ArmJacobian& Jc = model.cameraJacobian();
  Eigen::Vector3d Pdot, D;
  cameraFrameTerms(model, P, bv, a0, Pdot, D);

  const double Z = P.z(), x = P.x() / Z, y = P.y() / Z;
  Eigen::Matrix<double, 2, 3> Q;
  Q << camera.px / Z, 0.0, -camera.px * x / Z, 0.0, camera.py / Z, -camera.py * y / Z;
  const Eigen::Matrix<double, 2, 3> QS = Q * skew(P);

  if (depth) {
    depth->value[0] = Z;
    depth->rate[0] = Pdot.z();
    depth->J.leftCols<kArmDof>() = -Jc.row(2) + skew(P).row(2) * Jc.bottomRows<3>();
    if (bMt)
      depth->J.rightCols<kArmDof>() = cRb.row(2) * *bMt;
    else
      depth->J.rightCols<kArmDof>().setZero();
    depth->drift[0] = D.z();
  }
  PointMotion m;
  m.value = camera.toPixel({x, y});
  m.rate = imageRate(camera, P, Pdot);
  m.J.leftCols<kArmDof>().noalias() = QS * Jc.bottomRows<3>();
  m.J.leftCols<kArmDof>().noalias() -= Q * Jc.topRows<3>();
  if (bMt)
    m.J.rightCols<kArmDof>().noalias() = (Q * cRb) * *bMt;
  else
    m.J.rightCols<kArmDof>().setZero();
  m.drift = Q * D - 2.0 * Pdot.z() / Z * m.rate;
  return m;
}

}  // namespace

PointMotion imagePointMotion(const DualArmModel& model, const CameraIntrinsics& camera,
                             const Eigen::Vector3d& P, PointCarrier carrier,
                             const Eigen::Vector3d& b_velocity, const Eigen::Vector3d& b_acceleration,
                             ScalarMotion* depth) {
  if (carrier == PointCarrier::tool) {
    const Eigen::Matrix<double, 3, kArmDof> Jt = model.tcpJacobian(ArmRole::tool).topRows<3>();
    return pointMotion(model, camera, P, &Jt, model.tcpVelocity(ArmRole::tool).head<3>(),
                       model.tcpDrift(ArmRole::tool).head<3>(), depth);
  }
  return pointMotion(model, camera, P, nullptr, b_velocity, b_acceleration, depth);
}

PointMotion imagePointMotionCarried(const DualArmModel& model, const CameraIntrinsics& camera,
                                    const Eigen::Vector3d& cP, const CarriedPoint& carried,
                                    ScalarMotion* depth) {
  return pointMotion(model, camera, cP, &carried.J, carried.velocity, carried.drift, depth);
}

SpaceMotion cameraFrameMotion(const DualArmModel& model, const Eigen::Vector3d& cP,
                              const Eigen::Vector3d& b_velocity, const Eigen::Vector3d& b_acceleration) {
  return spaceMotion(model, cP, nullptr, b_velocity, b_acceleration);
}

SpaceMotion cameraFrameMotion(const DualArmModel& model, const Eigen::Vector3d& cP,
                              const CarriedPoint& carried) {
  return spaceMotion(model, cP, &carried.J, carried.velocity, carried.drift);
}

PointMotion imagePointMotionOfBasePoint(const DualArmModel& model, const CameraIntrinsics& camera,
                                        const Eigen::Vector3d& bP, PointCarrier carrier,
                                        const Eigen::Vector3d& b_velocity,
                                        const Eigen::Vector3d& b_acceleration) {
  return imagePointMotion(model, camera, model.bMc().inverse() * bP, carrier, b_velocity, b_acceleration);
}

}  // namespace clearview
