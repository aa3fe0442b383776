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

namespace {

/// A tool-arm link's origin: its Jacobian (linear rows), velocity and drift, and the link's angular
/// velocity and acceleration at zero joint acceleration. Computed once per link: every point of it moves
/// by the rigid-body transfer from there (toolLinkPoint).
struct LinkOrigin {
  Eigen::Vector3d o, velocity, w, drift, alpha;
  Eigen::Matrix<double, 3, kArmDof> Jv, Jw;
};

LinkOrigin linkOrigin(const DualArmModel& model, int link) {
  const ArmFrames& f = model.frames(ArmRole::tool);
  const ArmKinematics& arm = model.arm(ArmRole::tool);
  LinkOrigin l;
  l.o = f.origin.col(link);
  ArmJacobian Jo;
  arm.jacobian(f, l.o, Jo, link);
  const Vector6d drift_o = arm.drift(f, l.o, link);
  l.Jv = Jo.topRows<3>();
  l.Jw = Jo.bottomRows<3>();
  l.velocity = f.origin_velocity.col(link);
  l.w = f.omega.col(link);
  l.drift = drift_o.head<3>();
  l.alpha = drift_o.tail<3>();
  return l;
}

CarriedPoint carried(const LinkOrigin& l, const Eigen::Vector3d& bP) {
  const Eigen::Vector3d r = bP - l.o;
  CarriedPoint c;
  c.J = l.Jv - skew(r) * l.Jw;
  c.velocity = l.velocity + l.w.cross(r);
  c.drift = l.drift + l.alpha.cross(r) + l.w.cross(l.w.cross(r));
  return c;
}

}  // namespace

CarriedPoint toolLinkPoint(const DualArmModel& model, int link, const Eigen::Vector3d& bP) {
  return carried(linkOrigin(model, link), bP);
}

void updateLinkOccluder(const DualArmModel& model, const CameraIntrinsics& camera, const LinkBox& box,
                        OccluderProjection& out, double z_near) {
  const std::array<Eigen::Vector3d, 8> corners = linkBoxCorners(model, ArmRole::tool, box);
  const Eigen::Isometry3d cMb = model.bMc().inverse();
  std::array<Eigen::Vector3d, 8> cP;
  std::array<PointMotion, 8> motions;
  std::array<ScalarMotion, 8> depths;
  int front = 0;
  for (int k = 0; k < 8; ++k) {
    cP[k] = cMb * corners[k];
    if (cP[k].z() >= z_near) ++front;
  }
  // All behind the near plane: nothing of the link is seen and no crossing moves (4 in 10 of a cluttered
  // run's calls with a corner behind have all eight there).
  if (front == 0) {
    out.updateFromMotions(camera, cP.data(), motions.data(), depths.data(), nullptr, 8, z_near);
    return;
  }
  const LinkOrigin origin = linkOrigin(model, box.link);
  for (int k = 0; k < 8; ++k)
    if (cP[k].z() >= z_near)
      motions[k] = imagePointMotionCarried(model, camera, cP[k], carried(origin, corners[k]), &depths[k]);
  if (front == 8) {
    out.updateFromMotions(camera, cP.data(), motions.data(), depths.data(), nullptr, 8, z_near);
    return;
  }
  // The link within z_near of the camera (it happens: the camera arm beside the tool arm's wrist): its
  // near-plane crossings move with both ends of their segments.
  std::array<SpaceMotion, 8> space;
  for (int k = 0; k < 8; ++k)
    space[k] = cameraFrameMotion(model, cP[k], carried(origin, corners[k]));
  out.updateFromMotions(camera, cP.data(), motions.data(), depths.data(), space.data(), 8, z_near);
}

}  // namespace clearview
