#pragma once
// Shared by the tracking tests: the data folder, the 640x480 webcam of the scenarios, camera and object
// poses for the synthetic camera, and the scene's tag sizes.

#include "core/camera_intrinsics.h"
#include "tracking/scene.h"

#include "../common/test_data.h"

#include <Eigen/Geometry>

#include <map>
#include <string>

namespace clearview::test {

inline const std::string kData = dataDir();

inline CameraIntrinsics webcam() {
  CameraIntrinsics c;
  c.px = c.py = 554.3;
  c.u0 = 320;
  c.v0 = 240;
  return c;
}

/// A camera at `eye` looking at `target`, its x axis kept horizontal.
inline Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitY();
  x.normalize();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

/// An object at `p`, turned by `yaw` about the world's z axis.
inline Eigen::Isometry3d at(const Eigen::Vector3d& p, double yaw = 0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = p;
  return T;
}

inline std::map<int, double> tagSizes(const Scene& s) {
  std::map<int, double> sizes;
  for (const SceneObject& o : s.objects)
    for (const SceneTag& t : o.tags)
      sizes[t.id] = t.size;
  return sizes;
}

}  // namespace clearview::test
