#include "servo/camera_motion_features.h"

#include <algorithm>
#include <cmath>

namespace clearview {

ScalarMotion cameraRoll(const DualArmModel& model) {
  const Eigen::Matrix3d cRb = model.bMc().linear().transpose();
  const Eigen::Vector3d g = cRb.col(2);  // base z axis in the camera frame
  const Eigen::Vector3d w = model.cameraVelocity().tail<3>();
  const Eigen::Vector3d gd = g.cross(w);  // d/dt (cRb z) = -w x g
  // g'' = gd x w + g x w',  w' = Jw qdd_c + dw
  Eigen::Matrix3d G;
  G << 0, -g.z(), g.y(), g.z(), 0, -g.x(), -g.y(), g.x(), 0;
  const Eigen::Matrix<double, 3, kArmDof> Jg = G * model.cameraJacobian().bottomRows<3>();
  const Eigen::Vector3d dg = gd.cross(w) + g.cross(model.cameraDrift().tail<3>());

  const double a = g.x(), b = -g.y(), ad = gd.x(), bd = -gd.y();
  const double D = a * a + b * b;
  ScalarMotion m;
  m.value[0] = std::atan2(a, b);
  if (D < 1e-12) return m;  // looking along the up axis: roll undefined
  const double N = b * ad - a * bd, Dd = 2.0 * (a * ad + b * bd);
  m.rate[0] = N / D;
  m.J.leftCols<kArmDof>() = (b * Jg.row(0) + a * Jg.row(1)) / D;
  m.drift[0] = (b * dg.x() + a * dg.y()) / D - N * Dd / (D * D);
  return m;
}

double opticalAxisFromVertical(const DualArmModel& model) {
  return std::acos(std::min(1.0, std::abs(model.bMc().linear()(2, 2))));
}

ScalarMotion cameraAxialMotion(const DualArmModel& model) {
  ScalarMotion m;
  m.rate[0] = model.cameraVelocity()[2];
  m.J.leftCols<kArmDof>() = model.cameraJacobian().row(2);
  m.drift[0] = model.cameraDrift()[2];
  return m;
}

}  // namespace clearview
