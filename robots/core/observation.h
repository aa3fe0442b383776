#pragma once
/// \file observation.h
/// What the controller consumes each tick besides the robot state: image measurements (from tracking or the
/// simulator) and the master's command. Plain data, shared by tracking/ (which produces it)
/// and servo/ (which consumes it): servo/ never sees images, trackers or devices.

#include "core/camera_intrinsics.h"

#include <Eigen/Core>

#include <array>

namespace clearview {

/// Size limits of what an observation can carry (checked where scenes and models are loaded).
inline constexpr int kMaxGoalVertices = 8;
inline constexpr int kMaxOccluderVertices = 16;
/// An occluder's projection: its vertices plus the points where vertex-to-vertex segments cross the
/// camera's near plane (the controller's clipped hull has at most this many points).
inline constexpr int kMaxProjectedOccluderPoints = kMaxOccluderVertices + 64;

/// One measured image point: pixel position and depth in the camera frame. `valid` false means "not seen":
/// the rest is then meaningless and never used.
struct ObservedPoint {
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  double depth = 0.0;
  bool valid = false;
};

/// A camera-frame point as the controller sees it: invalid unless in front of the camera (`min_depth`).
inline ObservedPoint observe(const CameraIntrinsics& camera, const Eigen::Vector3d& c,
                             double min_depth = CameraIntrinsics::kMinDepth) {
  const CameraIntrinsics::Projection p = camera.project(c, min_depth);
  ObservedPoint o;
  if (!p.in_front) return o;
  o.uv = p.uv;
  o.depth = p.depth;
  o.valid = true;
  return o;
}

/// The latest measurements, stamped with the time of the image they come from. An object the tracker did
/// not find in that image keeps its last measurement, propagated, for a configurable hold time; after that
/// its points are invalid and it is reported lost, and the controller holds the camera.
struct Observation {
  double time = 0.0;
  double goal_time = 0.0, occluder_time = 0.0;  ///< capture time of the goal's / occluder's points
  bool goal_lost = false, occluder_lost = false;
  /// The tool's TCP as the camera measures it (a marker on the gripper), when tracked. The controller
  /// uses kinematics for the tool (eq. 2); this is for the record and for checking the calibration.
  ObservedPoint tool{};
  /// Goal polygon (e.g. the top face of the goal object), in order around it.
  std::array<ObservedPoint, kMaxGoalVertices> goal{};
  int goal_count = 0;
  /// Vertices of the convex occluder (any order).
  std::array<ObservedPoint, kMaxOccluderVertices> occluder{};
  int occluder_count = 0;
  /// The occluder's linear velocity in the base frame when known (eq. 11's object terms), else zero.
  Eigen::Vector3d occluder_velocity = Eigen::Vector3d::Zero();
};

/// The operator's command: the TCP velocity reference in the camera frame (paper Section V: the master's
/// position mapped to a TCP velocity expressed in F_c).
struct MasterCommand {
  Eigen::Vector3d velocity_c = Eigen::Vector3d::Zero();  ///< m/s
  bool enabled = false;  ///< dead-man switch: when false the reference is zero
};

}  // namespace clearview
