#pragma once
/// \file servo_controller.h
/// The one interface of the controllers a run can use (the paper's QP controller with its FSM, the IBVS
/// baseline), what one tick of any of them produces, and the factory that picks one by the configuration.

#include "core/camera_intrinsics.h"
#include "core/observation.h"
#include "robots/robot.h"
#include "robots/robot_description.h"
#include "servo/controller_config.h"
#include "servo/safe_qp_solve.h"

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <string>

namespace clearview {

class DualArmModel;

enum class FsmStateId { setup, approach, conclusion, occlusion };

/// Links of the tool arm the controller treats as occluders (the robot model file's `occluders`).
inline constexpr int kMaxLinkOccluders = kMaxLinkBoxes;
/// Occluder ids: the scene's objects 0 .. kMaxOccluders-1, then the tool arm's links.
inline constexpr int kMaxOccluderIds = kMaxOccluders + kMaxLinkOccluders;

/// "S", "A", "C", "O" as in the paper's S_S, S_A, S_C, S_O.
const char* letter(FsmStateId id);
const char* toString(FsmStateId id);

/// The image features of one tick as the controller computed them (after latency prediction), and the
/// references it regulated them to: what the camera view draws and log.csv records. Copied out of the
/// controller, fixed size: it can be handed to another thread without allocating.
struct FeatureSnapshot {
  bool goal_seen = false;  ///< at least 3 goal vertices measured
  int goal_count = 0;
  std::array<Eigen::Vector2d, kMaxGoalVertices> goal{};
  Eigen::Vector2d goal_centroid = Eigen::Vector2d::Constant(NAN);
  double goal_area = NAN;  ///< px^2
  /// Every occluder's projected convex hull (objects in the observation's order, then the tool arm's
  /// links); an empty hull when it is not seen.
  /// Only the first `size` points are meaningful, and only those are copied: a snapshot goes into every
  /// tick's output (docs/decisions.md, "A snapshot copies only the outline's used points").
  struct Outline {
    int size = 0;
    std::array<Eigen::Vector2d, kMaxProjectedOccluderPoints> hull;  // not zeroed: see above
    Outline() {}  // user-provided, not "= default": value-initialisation would zero the hull first
    Outline(const Outline& o) : size(o.size) { std::copy_n(o.hull.begin(), o.size, hull.begin()); }
    Outline& operator=(const Outline& o) {
      size = o.size;
      std::copy_n(o.hull.begin(), o.size, hull.begin());
      return *this;
    }
  };
  std::array<Outline, kMaxOccluderIds> occluders{};
  int occluder_count = 0;
  /// The occluder S_O regulates (the last one chosen; the first before any): its id, centroid and area.
  int occluder = 0;
  bool occluder_seen = false;
  Eigen::Vector2d occluder_centroid = Eigen::Vector2d::Constant(NAN);
  double occluder_area = NAN;  ///< px^2
  Eigen::Vector2d tool_reference = Eigen::Vector2d::Constant(NAN);
  Eigen::Vector2d goal_reference = Eigen::Vector2d::Constant(NAN);
  Eigen::Vector2d occluder_reference = Eigen::Vector2d::Constant(NAN);
  /// The camera's roll (rad, cameraRoll: the base's up axis seen in the image) and the roll task's
  /// reference, and how far the optical axis stands from the vertical (rad; the roll is undefined at 0).
  double roll = NAN, roll_reference = NAN, axis_from_vertical = NAN;
};

/// What one tick produced, for the robot, the operator's view and the log.
struct ControlOutput {
  JointCommand command;  ///< velocity q_dot + q_ddot dt, with the acceleration
  FsmStateId state = FsmStateId::setup;
  bool state_changed = false;
  SafeQpResult qp;
  double build_us = 0.0;  ///< the QP's assembly and the slide of the command around objects, us
  int qp_rows = 0;
  bool occlusion_active = false;
  bool tool_fov_active = false;
  bool holding = false;          ///< an object is lost: the camera arm is being held (assembleCameraHold)
  double fov_margin = INFINITY;  ///< px, smallest over the FoV rows of this tick
  double occlusion_margin = INFINITY;  ///< px, smallest signed distance to the occluder boundary
  long inside_events = 0;              ///< entries of a protected point into the occluder polygon so far
  double path_clearance = INFINITY;    ///< px, pathClearance() of the tool -> goal segment (docs/fsm.md)
  /// The collision constraint (docs/collision.md): rows this tick, the smallest distances it measured (m,
  /// +inf beyond its influence distance) and whether a row of the tool arm against an object or the table
  /// holds with equality (the tool is held off a surface and slides along it: the operator is told).
  int collision_rows = 0;
  double min_arm_distance = INFINITY;
  double min_object_distance = INFINITY;
  bool sliding = false;
  /// The operator pushes the tool into an object with no way round it clear of the table, the other
  /// objects and the camera arm (CollisionConstraint::slideAround): the tool stops at d_s.
  bool no_way_round = false;
  /// The slide's turn of the operator's push this tick (slideAround): the speed it added along the way
  /// round (m/s, 0: none) and the object it goes around (its index in the collision world, -1: none).
  double slide_speed = 0.0;
  int slide_object = -1;
  /// Liveness (docs/fsm.md): S_O gave way this tick (no progress, or its time bound), and the operator's
  /// release of the image tasks (1: none; ServoContext::imageRelease).
  bool occlusion_yield = false;
  double operator_release = 1.0;
  /// The robot's servo lag as measured (s; 0: an ideal servo, or the compensation off).
  double servo_lag_s = 0.0;
  /// ServoReference: this tick's gap between the joint feedback and the nearest reference it may trail (rad,
  /// the largest joint's), and whether it took the reference again from the feedback.
  double reference_gap = 0.0;
  bool reference_reseeded = false;
  FeatureSnapshot features;
};

/// A controller of the run loop: one call per control tick, everything passed in, no clock of its own.
class ServoController {
 public:
  virtual ~ServoController() = default;
  /// One tick at time t (s) from the robot state, the latest observation and the master's command.
  virtual ControlOutput tick(double t, const RobotState& robot, const Observation& observation,
                             const MasterCommand& master) = 0;
  /// Why the last tick's QP fell back (out from the last tick), e.g. "infeasible:fov+occlusion".
  /// Allocates: for the log only.
  virtual std::string failureCause(const ControlOutput& out) const { return toString(out.qp.status); }
  /// Which rows the fallback of the last tick relaxed, as their constraints describe them
  /// (Constraint::describeRow) after the constraint's name, "; "-separated, at most `max_rows` (then "; +N
  /// more"), e.g. "collision: tool_arm.wrist-occluder2". Empty when nothing was relaxed. Allocates: for the
  /// log only.
  virtual std::string failureRows(const ControlOutput& out, int max_rows = 12) const {
    (void)out;
    (void)max_rows;
    return {};
  }
  /// The last tick's QP; null for a controller that solves none.
  virtual const QpProblem* lastProblem() const { return nullptr; }
};

/// The controller of config.mode: Controller for qp-fsm and qp-no-occlusion, IbvsController for ibvs.
std::unique_ptr<ServoController> createController(const DualArmModel& model, const CameraIntrinsics& camera,
                                                  const ControllerConfig& config);

}  // namespace clearview
