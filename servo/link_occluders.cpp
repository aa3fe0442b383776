#include "servo/link_occluders.h"

namespace clearview {
std::array<Eigen::Vector3d, 8> linkBoxCorners(const DualArmModel& model, ArmRole role, const LinkBox& box) {
  const Eigen::Isometry3d& bMl = model.bMj(role, box.link);
  std::array<Eigen::Vector3d, 8> corners;
  for (int k = 0; k < 8; ++k)
    corners[k] = bMl * (box.centre + Eigen::Vector3d(k & 1 ? box.half.x() : -box.half.x(),
                                                     k & 2 ? box.half.y() : -box.half.y(),
                                                     k & 4 ? box.half.z() : -box.half.z()));
  return corners;
}

CarriedPoint toolLinkPoint(const DualArmModel& model, int link, const Eigen::Vector3d& bP) {
  const ArmFrames& f = model.frames(ArmRole::tool);
  const ArmKinematics& arm = model.arm(ArmRole::tool);
  const Eigen::Vector3d o = f.origin.col(link);
  ArmJacobian Jo;
  arm.jacobian(f, o, Jo, link);
  const Vector6d drift_o = arm.drift(f, o, link);
  const Eigen::Vector3d r = bP - o, w = f.omega.col(link);
  CarriedPoint c;
  c.J = Jo.topRows<3>() - skew(r) * Jo.bottomRows<3>();
  c.velocity = f.origin_velocity.col(link) + w.cross(r);
  c.drift = drift_o.head<3>() + drift_o.tail<3>().cross(r) + w.cross(w.cross(r));
  return c;
}

void updateLinkOccluder(const DualArmModel& model, const CameraIntrinsics& camera, const LinkBox& box,
                        OccluderProjection& out) {
  const std::array<Eigen::Vector3d, 8> corners = linkBoxCorners(model, ArmRole::tool, box);
  const Eigen::Isometry3d cMb = model.bMc().inverse();
  std::array<Eigen::Vector3d, 8> cP;
  std::array<PointMotion, 8> motions;
  for (int k = 0; k < 8; ++k) {
    cP[k] = cMb * corners[k];
    if (cP[k].z() > 1e-6)  // (those behind the near plane are not projected: updateFromMotions)
      motions[k] = imagePointMotionCarried(model, camera, cP[k], toolLinkPoint(model, box.link, corners[k]));
  }
  out.updateFromMotions(camera, cP.data(), motions.data(), 8);
}

}  // namespace clearview
