#pragma once
/// \file servo_context.h
/// Everything one tick of the shared-autonomy controller works on, in parts: the model, the features
/// computed from the observation, what the FSM's states remember, the tasks and the constraints bound to
/// the features, their weights, and the QP assembly. The FSM states read and configure it; Controller (and
/// the IBVS baseline) own it. The view and the log do not read it: they get a FeatureSnapshot.

#include "core/camera_intrinsics.h"
#include "core/observation.h"
#include "robots/dual_arm_model.h"
#include "servo/collision_constraint.h"
#include "servo/controller_config.h"
#include "servo/fov_constraint.h"
#include "servo/joint_limit_constraint.h"
#include "servo/master_tracking_task.h"
#include "servo/occlusion_constraint.h"
#include "servo/qp_assembly.h"
#include "servo/regulation_task.h"
#include "servo/servo_controller.h"

#include <array>
#include <cmath>
#include <vector>

namespace clearview {

/// The image features of one tick, from the model (already at the tick's robot state) and the
/// observation: what the tasks regulate and the constraints protect.
struct ServoFeatures {
  void update(const DualArmModel& model, const CameraIntrinsics& camera, const Observation& observation);
  /// The parts of update(): the tool's and the goal's image points; the objects' and the tool arm's links'
  /// projections; the objects' solids in the base frame (the collision constraint's world).
  void updatePoints(const DualArmModel& model, const CameraIntrinsics& camera,
                    const Observation& observation);
  void updateOccluders(const DualArmModel& model, const CameraIntrinsics& camera,
                       const Observation& observation);
  void updateSolids(const DualArmModel& model, const CameraIntrinsics& camera,
                    const Observation& observation);

  double grasp_zone = 0.055;   ///< m (ControllerConfig::grasp_zone less grasp_zone_margin)
  bool link_occluders = true;  ///< ControllerConfig::link_occluders

  PointMotion tool;  ///< the tool arm's TCP, from kinematics (carried by the tool arm: eq. 2)
  Eigen::Vector3d tool_c = Eigen::Vector3d::Zero();  ///< the TCP in the camera frame, m
  ScalarMotion tool_depth_motion;
  double tool_depth = 0.0;
  bool tool_projectable = false;  ///< in front of the camera
  std::array<PointMotion, kMaxGoalVertices> goal_vertices;
  std::array<ScalarMotion, kMaxGoalVertices> goal_vertex_depths;
  int goal_count = 0;
  double goal_depth = 0.0;         ///< mean depth of the goal vertices
  ScalarMotion goal_depth_motion;  ///< goal_depth with its kinematics (the mean of goal_vertex_depths')
  ScalarMotion goal_area;
  PointMotion goal_centroid;
  /// The goal centroid at the goal's mean depth, camera frame, m.
  Eigen::Vector3d goal_c = Eigen::Vector3d::Zero();
  bool goal_seen = false;  ///< at least 3 goal vertices measured
  /// The occluders by id: objects (the observation's order), then the tool arm's links.
  std::array<OccluderProjection, kMaxOccluderIds> occluders;
  std::array<bool, kMaxOccluderIds> occluder_seen{};  ///< a hull of at least 3 points
  int object_count = 0;                               ///< ids [0, object_count) are objects
  int link_count = 0;  ///< ids [kMaxOccluders, kMaxOccluders + link_count) are the tool arm's link boxes
  /// The TCP within `grasp_zone` of the goal centroid (ControllerConfig::grasp_zone less its margin): the
  /// gripper may cover the goal there, and the goal is not protected against the tool arm's links.
  bool in_grasp_zone = false;
  /// The occluder S_O regulates (OcclusionMemory::occluder), copied: what its centroid and area tasks see.
  PointMotion selected_centroid;
  ScalarMotion selected_area;
  bool selected_seen = false;
  ScalarMotion roll, axial;
  /// The objects in 3D for the collision constraint: the occluders (their measured vertices), then the goal
  /// (its measured polygon and that polygon dropped onto the table: objects stand on the table).
  std::array<CollisionObject, kMaxOccluders + 1> collision_objects;
  int collision_object_count = 0;
  double table_height = 0.0;  ///< CollisionConfig::table_height
  double dt = 0.004;          ///< the control period, s (an unseen object's last velocity moves it)

  /// Copies occluder `id`'s centroid and area into selected_* (an object: the links do not enter S_O).
  void select(int id);
};

/// What S_S chooses when entered (the quadrants and the image targets of the tool and the goal); S_A and S_C
/// keep it and walk their tasks' references towards the targets at ControllerConfig::reference_rate
/// (servo/fsm.cpp, shapeReference).
struct SetupMemory {
  int tool_quadrant = 2;
  Eigen::Vector2d tool_target = Eigen::Vector2d::Zero(), goal_target = Eigen::Vector2d::Zero();
};

/// What S_O chooses when entered, what it tracks while in it, and what its yield leaves behind.
struct OcclusionMemory {
  int occluder = 0;  ///< the occluder id S_O regulates: the one that triggered it
  int occluder_quadrant = 1;
  double area_at_entry = INFINITY;  ///< a_o when S_O was entered, px^2
  bool from_conclusion = false;     ///< S_O was entered from S_C (it returns there)
  /// S_O's progress (OcclusionAvoidanceState::yields): the best path clearance and margin of the regulated
  /// occluder since entry (px) and when either last improved by occlusion_progress_px (s).
  double best_clearance = -INFINITY, best_margin = -INFINITY;
  double improved_at = 0.0;
  /// After S_O yielded: it is not re-entered before this time (s) unless a point is hidden.
  double blocked_until = -INFINITY;
  /// S_O yielded and the state it handed back to has not been left since (stall_release_sliding after-yield).
  bool yielded = false;
  /// S_C was entered by S_O's arrival edge (the tool at the goal) and has not been left since.
  bool arrived = false;
};

/// The release of the image tasks (ServoContext::imageRelease), written by the context and the controller
/// every tick, read by every state.
struct ReleaseMemory {
  double image_release = 1.0;  ///< the arms' part of imageRelease() (updateFeatures)
  /// The operator's part of imageRelease(): 1, falling to 0 while the operator is stalled
  /// (Controller::updateOperatorRelease, ControllerConfig::stall_window).
  double operator_release = 1.0;
  double stall_s = 0.0;      ///< how long the operator has been stalled, s
  bool tool_at_fov = false;  ///< the tool's FoV row held with equality on the last tick
};

/// What the FSM remembers between ticks, by owner: each state writes its own part when entered (and S_O
/// while in it); the release is the controller's.
struct FsmMemory {
  SetupMemory setup;
  OcclusionMemory occlusion;
  ReleaseMemory release;
};

/// The tasks, each bound at construction to the feature (or the model) it regulates.
struct ServoTasks {
  ServoTasks(const ServoFeatures& features, const DualArmModel* model, const ControllerConfig& config);

  RegulationTask<2> tool, goal, occluder;            ///< image points to their references
  RegulationTask<2> tool_damping, goal_damping;      ///< S_O: their image rates to zero
  RegulationTask<2> tool_view;                       ///< the tool point inward, camera arm alone
  RegulationTask<1> goal_area, occluder_area, roll;  ///< area and roll references
  RegulationTask<1> axial_damping;                   ///< S_O: the camera's axial velocity to zero
  MasterTrackingTask tracking;                       ///< the TCP follows the master
  JointDampingTask joint_damping;                    ///< redundancy resolution
  JointDampingTask camera_hold;                      ///< brakes the camera arm while an object is lost
};

/// Each task's QP weight: relative weight / characteristic acceleration^2 (data/controller/default.ini).
struct TaskWeights {
  explicit TaskWeights(const ControllerConfig& config);
  double tool, goal, tool_rate, goal_rate, tracking, roll, area, occluder_centroid, occluder_area, axial,
      joint, camera_hold;
};

/// The constraints, bound to the model, the camera and the features; bind() hands them this tick's points.
struct ServoConstraints {
  ServoConstraints(const ServoFeatures& features, const DualArmModel* model, const CameraIntrinsics* camera,
                   const ControllerConfig& config);
  /// Re-binds the FoV points (named "tool", "goal0".. for rowsOf()), the occluders seen and the occlusion's
  /// protected points to the features of this tick (keeps the storage: no allocation once the lists have
  /// grown).
  void bind(const ServoFeatures& features);
  /// The one place the constraints are registered, each with its role (ConstraintRole: how an infeasible
  /// QP relaxes it, and the only thing Controller and SafeQpSolve read): into the tick's QP (the states'
  /// assemble()) or, at start-up, into a RowCapacityCounter (rowCapacity()). `with_tool_fov`: the tool's
  /// FoV rows and the occlusion rows (not in S_S, where only the goal is kept in view).
  /// The joint limits, the FoV rows (the tool's too with `with_tool_fov`), the occlusion rows with
  /// `with_occlusion` and the collision rows, each where its mode enables it.
  void addTo(ConstraintSink& sink, bool with_tool_fov, bool with_occlusion);
  /// The most inequality rows one tick's QP can hold: the most that addTo() adds, by the constraints'
  /// rowCapacity().
  int rowCapacity();

  JointLimitConstraint limits;
  FovConstraint fov_all;   ///< tool and goal vertices
  FovConstraint fov_goal;  ///< goal vertices only (S_S)
  OcclusionConstraint occlusion;
  bool occlusion_enabled = true;
  CollisionConstraint collision;
  bool collision_enabled = true;
  std::vector<ProtectedPoint> protected_points;  ///< this tick's, handed to `occlusion`
  std::vector<OccluderRef> occluders;            ///< this tick's (seen), handed to `occlusion`
  /// The OccluderGroup of each tool-arm link box (the gripper's carry the TCP).
  std::array<unsigned, kMaxLinkOccluders> link_groups{};
};

struct ServoContext;

/// What a tick writes in the context besides the model and the features (which every tick rebuilds from its
/// inputs): the FSM's memory, the tasks (their references) and the constraints (their per-tick data and
/// what they carry from tick to tick). A value: Controller's S_O exit probe copies it whole before trying
/// the exit and puts it back whole when the exit is refused, so the trial leaves nothing behind whatever a
/// state or a constraint keeps. Copying reuses the storage of the last copy (no allocation once grown).
struct ServoTickState {
  explicit ServoTickState(const ServoContext& c);
  void saveFrom(const ServoContext& c);
  void restoreInto(ServoContext& c) const;

  FsmMemory memory;
  ServoTasks tasks;
  ServoConstraints constraints;
};

struct ServoContext {
  ServoContext(const DualArmModel& robot, const CameraIntrinsics& intrinsics, const ControllerConfig& cfg);
  ServoContext(const ServoContext&) = delete;
  ServoContext& operator=(const ServoContext&) = delete;

  /// Recomputes the features from the model (already updated to the robot state) and the observation, and
  /// re-binds the constraints to them.
  void updateFeatures(const Observation& observation);
  /// Copies the features and the references of the regulation tasks out, for the view and the log.
  void snapshot(FeatureSnapshot& out) const;

  /// The image quadrant (0..3: bit 0 right, bit 1 bottom) a pixel lies in.
  int quadrantOf(const Eigen::Vector2d& uv) const;
  /// A point `offset` px inwards from the outer corner of quadrant q.
  Eigen::Vector2d quadrantReference(int q, const Eigen::Vector2d& offset) const;
  /// Makes occluder `id` the one S_O regulates (memory and the selected features).
  void selectOccluder(int id);
  /// The factor on the tool's image tasks (S_S, S_A: its point; S_O: its rate) while the camera arm is
  /// held off the tool arm: 1 with the arms at least d_i apart at the last tick, falling linearly to
  /// CollisionConfig::image_release at d_s. The paper's S_A pins the tool's projection and moves the
  /// camera; with the camera stopped by the tool arm the pinned projection would stop the tool as well.
  /// Released, the operator moves the tool in the image, the FoV and occlusion rows still guarding it
  /// (docs/collision.md). The factor falls at once but comes back at most 1 /
  /// CollisionConfig::release_recovery per second: the image error gathered while released is then
  /// corrected gently (docs/decisions.md, "The image release and its gentle return"). Set once per tick by
  /// updateFeatures() from the arms' distance at the last tick.
  /// Times the operator's release (ReleaseMemory::operator_release): with the operator's tool stalled
  /// against a row (e.g. the tool at the FoV's depth limit, S_A pinning its projection at weight 20 against
  /// the master tracking's 1) the pinned image tasks give way to the operator; the constraints still guard
  /// everything.
  double imageRelease() const { return memory.release.image_release * memory.release.operator_release; }

  DualArmModel model;
  CameraIntrinsics camera;
  ControllerConfig config;
  double dt;

  ServoFeatures features;
  FsmMemory memory;
  ServoTasks tasks;
  ServoConstraints constraints;
  TaskWeights weights;
  QpAssembly assembly;
};

}  // namespace clearview
