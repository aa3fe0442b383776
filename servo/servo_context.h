#pragma once
/// \file servo_context.h
/// Everything one tick of the shared-autonomy controller works on: the model, the features computed from the
/// observation, the tasks and constraints bound to them, their references and the QP assembly. The FSM
/// states read and configure it; Controller owns it.

#include "core/camera_intrinsics.h"
#include "core/observation.h"
#include "robots/dual_arm_model.h"
#include "servo/controller_config.h"
#include "servo/fov_constraint.h"
#include "servo/joint_limit_constraint.h"
#include "servo/master_tracking_task.h"
#include "servo/occlusion_constraint.h"
#include "servo/qp_assembly.h"
#include "servo/regulation_task.h"
#include "servo/servo_controller.h"

#include <array>

namespace clearview {

struct ServoContext {
  ServoContext(const DualArmModel& robot, const CameraIntrinsics& intrinsics, const ControllerConfig& cfg);
  ServoContext(const ServoContext&) = delete;
  ServoContext& operator=(const ServoContext&) = delete;

  /// Recomputes the features from the model (already updated to the robot state) and the observation, and
  /// re-binds the constraints' point lists.
  void updateFeatures(const Observation& observation);

  /// Copies the features and the references of the regulation tasks out, for the view and the log.
  void snapshot(FeatureSnapshot& out) const;

  /// The image quadrant (0..3: bit 0 right, bit 1 bottom) a pixel lies in.
  int quadrantOf(const Eigen::Vector2d& uv) const;
  /// A point `offset` px inwards from the outer corner of quadrant q.
  Eigen::Vector2d quadrantReference(int q, const Eigen::Vector2d& offset) const;

  DualArmModel model;
  CameraIntrinsics camera;
  ControllerConfig config;
  double dt;

  // Features.
  PointMotion tool;  ///< the tool arm's TCP, from kinematics (carried by the tool arm: eq. 2)
  Eigen::Vector3d tool_c = Eigen::Vector3d::Zero();  ///< the TCP in the camera frame, m
  Eigen::Vector3d goal_c =
      Eigen::Vector3d::Zero();  ///< the goal centroid at the goal's mean depth, camera frame
  ScalarMotion tool_depth_motion;
  double tool_depth = 0.0;
  bool tool_projectable = false;  ///< in front of the camera
  std::array<PointMotion, kMaxGoalVertices> goal_vertices;
  std::array<ScalarMotion, kMaxGoalVertices> goal_vertex_depths;
  int goal_count = 0;
  double goal_depth = 0.0;  ///< mean depth of the goal vertices
  ScalarMotion goal_area;
  PointMotion goal_centroid;
  bool goal_seen = false;  ///< at least 3 goal vertices measured
  OccluderProjection occluder;
  bool occluder_seen = false;
  ScalarMotion roll, axial;

  // References.
  int tool_quadrant = 2;
  int occluder_quadrant = 1;
  double occluder_area_at_entry = INFINITY;  ///< a_o when S_O was entered, px^2
  bool occlusion_from_conclusion = false;    ///< S_O was entered from S_C (it returns there)

  // Tasks.
  RegulationTask<2> tool_task, goal_task, occluder_task, tool_damping, goal_damping;
  RegulationTask<1> goal_area_task, occluder_area_task, roll_task, axial_damping;
  MasterTrackingTask tracking;
  JointDampingTask joint_damping;
  JointDampingTask camera_hold;  ///< brakes the camera arm while an object is lost

  // Constraints.
  JointLimitConstraint limits;
  FovConstraint fov_all;   ///< tool and goal vertices
  FovConstraint fov_goal;  ///< goal vertices only (S_S)
  OcclusionConstraint occlusion;
  std::vector<ProtectedPoint> protected_points;  ///< this tick's, handed to `occlusion`
  bool occlusion_enabled = true;

  // Weights (relative weight / characteristic acceleration^2).
  double w_tool, w_goal, w_tool_rate, w_goal_rate, w_tracking, w_roll, w_area, w_occluder_centroid,
      w_occluder_area, w_axial, w_joint, w_camera_hold;

  QpAssembly assembly;
};

}  // namespace clearview
