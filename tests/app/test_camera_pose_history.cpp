// CameraPoseHistory: the poses a late measurement is moved by (app/run_vision.cpp).
#include "app/camera_pose_history.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace clearview::app {
namespace {

Eigen::Isometry3d pose(double angle, const Eigen::Vector3d& p) {
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  m.translation() = p;
  return m;
}

TEST(CameraPoseHistory, ATicksPoseIsItsOwnAndBetweenTicksTheMotionIsInterpolated) {
  CameraPoseHistory h(8);
  for (int k = 0; k < 5; ++k)
    h.push(0.004 * k, pose(0.1 * k, Eigen::Vector3d(0.01 * k, 0, 0.5)));
  EXPECT_TRUE(h.at(0.008).isApprox(pose(0.2, Eigen::Vector3d(0.02, 0, 0.5)), 1e-12));
  // A quarter of the way from tick 2 to tick 3: a quarter of the rotation about the same axis, and of the
  // way.
  const Eigen::Isometry3d m = h.at(0.009);
  EXPECT_TRUE(m.isApprox(pose(0.225, Eigen::Vector3d(0.0225, 0, 0.5)), 1e-9)) << m.matrix();
  // Before the oldest and after the newest: those.
  EXPECT_TRUE(h.at(-1.0).isApprox(pose(0.0, Eigen::Vector3d(0, 0, 0.5)), 1e-12));
  EXPECT_TRUE(h.at(1.0).isApprox(pose(0.4, Eigen::Vector3d(0.04, 0, 0.5)), 1e-12));
}

TEST(CameraPoseHistory, AFullRingDropsTheOldestAndKeepsTheOrder) {
  CameraPoseHistory h(3);
  for (int k = 0; k < 10; ++k)
    h.push(k, pose(0.05 * k, Eigen::Vector3d(k, 0, 0)));
  EXPECT_EQ(h.size(), 3);
  EXPECT_TRUE(h.at(0.0).isApprox(pose(0.35, Eigen::Vector3d(7, 0, 0)), 1e-12));  // the oldest kept
  EXPECT_TRUE(h.at(8.5).isApprox(pose(0.425, Eigen::Vector3d(8.5, 0, 0)), 1e-9));
  EXPECT_TRUE(h.at(9.0).isApprox(pose(0.45, Eigen::Vector3d(9, 0, 0)), 1e-12));
  EXPECT_THROW(h.push(9.0, pose(0, Eigen::Vector3d::Zero())), std::logic_error);
}

}  // namespace
}  // namespace clearview::app
