#pragma once
/// \file observation.h
/// What the controller consumes each tick besides the robot state: image measurements (from tracking or the
/// simulator) and the master's command. Plain data, shared by tracking/ (which produces it)
/// and servo/ (which consumes it): servo/ never sees images, trackers or devices.

#include "core/camera_intrinsics.h"

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <string>

namespace clearview {

/// Size limits of what an observation can carry (checked where scenes and models are loaded).
inline constexpr int kMaxGoalVertices = 8;
inline constexpr int kMaxOccluderVertices = 16;
/// Occluding objects of a scene (scenario sections [occluder], [occluder2] .. [occluder8]).
inline constexpr int kMaxOccluders = 8;
/// Scene object k's scenario section, as every message and summary names it: "occluder", "occluder2", ...
inline std::string occluderSection(int k) {
  return k == 0 ? std::string("occluder") : "occluder" + std::to_string(k + 1);
}
/// An occluder's projection: its vertices plus the points where vertex-to-vertex segments cross the
/// camera's near plane (the controller's clipped hull has at most this many points).
inline constexpr int kMaxProjectedOccluderPoints = kMaxOccluderVertices + 64;
/// The most projected points of a convex occluder with `vertices` vertices: the vertices in front of the
/// near plane plus one crossing per (front, behind) pair, at most v + floor(v/2) ceil(v/2).
inline constexpr int maxProjectedPoints(int vertices) {
  return vertices + (vertices / 2) * ((vertices + 1) / 2);
}
static_assert(maxProjectedPoints(kMaxOccluderVertices) == kMaxProjectedOccluderPoints);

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

/// An object's whole geometry where its pose estimate puts it: every vertex of its model (the scene file's
/// or the scenario's box), camera frame, m, whatever part of it the image shows or the camera has passed.
/// The 3D safety layer guards this (docs/collision.md), never the hull of the points in view: a box does not
/// shrink because its top went out of the image or behind the camera.
struct ObservedSolid {
  std::array<Eigen::Vector3d, kMaxOccluderVertices> points_c{};
  int count = 0;  ///< 0: no pose (never found, or lost)
  /// A bound on the position error of every point (m): the pose's uncertainty, which the safety layer adds
  /// to the object's size.
  double uncertainty = 0.0;
};

/// One convex occluding object as measured: its vertices, when they were captured, whether it is lost,
/// and its known motion.
struct ObservedOccluder {
  std::array<ObservedPoint, kMaxOccluderVertices> vertices{};  ///< any order
  int count = 0;
  ObservedSolid solid;  ///< the whole object (its vertices as above, each valid or not, and any others)
  double time = 0.0;    ///< capture time of the points
  bool lost = false;
  /// The object's linear velocity in the base frame when known (eq. 11's object terms), else zero.
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  /// How long past the points' capture the velocity may carry the object on while it is not seen (s):
  /// unbounded for a known motion; an estimate's window for an estimated one (an estimate from noisy
  /// poses of a box at rest is not zero, and carried on for seconds it moved the believed box into the
  /// tool's gripper: docs/decisions.md).
  double velocity_horizon_s = INFINITY;
};

/// The latest measurements, stamped with the time of the image they come from. An object the tracker did
/// not find in that image keeps its last measurement, propagated, for a configurable hold time; after that
/// its points are invalid and it is reported lost, and the controller holds the camera.
struct Observation {
  double time = 0.0;
  double goal_time = 0.0;  ///< capture time of the goal's points
  bool goal_lost = false;
  /// The tool's TCP as the camera measures it (a marker on the gripper), when tracked. The controller
  /// uses kinematics for the tool (eq. 2); this is for the record and for checking the calibration.
  ObservedPoint tool{};
  /// Goal polygon (e.g. the top face of the goal object), in order around it.
  std::array<ObservedPoint, kMaxGoalVertices> goal{};
  int goal_count = 0;
  ObservedSolid goal_solid;  ///< the whole goal object (not only its polygon)
  /// The scene's occluding objects, in the scene's order (the same index from tick to tick).
  std::array<ObservedOccluder, kMaxOccluders> occluders{};
  int occluder_count = 0;

  bool anyOccluderLost() const {
    for (int i = 0; i < occluder_count; ++i)
      if (occluders[i].lost) return true;
    return false;
  }
};

/// The operator's command: the TCP velocity reference in the camera frame (paper Section V: the master's
/// position mapped to a TCP velocity expressed in F_c).
struct MasterCommand {
  Eigen::Vector3d velocity_c = Eigen::Vector3d::Zero();  ///< m/s
  bool enabled = false;  ///< dead-man switch: when false the reference is zero
};

}  // namespace clearview
