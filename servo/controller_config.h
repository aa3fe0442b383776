#pragma once
/// \file controller_config.h
/// Every parameter of the shared-autonomy controller, with the paper's Section V values where it gives them.
/// data/controller/default.ini documents the same keys; loadScenario() reads them (app/scenario.cpp, its
/// controllerKeys() table).

#include "servo/collision_constraint.h"
#include "servo/occlusion_constraint.h"
#include "servo/task.h"

#include <string>
#include <vector>

namespace clearview {

enum class ControllerMode { qp_fsm, qp_no_occlusion, ibvs };
enum class OcclusionMode { robust, nominal, off };
/// Where S_O sends the occluder's image centroid: the paper's free quadrant (its image corner), or away from
/// the tool -> goal image segment to the image border (docs/fsm.md).
enum class OccluderReference { quadrant, away_from_path };

const char* toString(ControllerMode mode);
const char* toString(OcclusionMode mode);

struct ControllerConfig {
  ControllerMode mode = ControllerMode::qp_fsm;
  OcclusionMode occlusion = OcclusionMode::robust;
  std::string solver = "active-set";
  double control_rate_hz = 250.0;
  /// Ticks between sending a command and its execution by the robot; the controller solves for the state
  /// predicted at execution time (LatencyPredictor). 0: none.
  int command_latency_ticks = 0;
  /// The robot's servo lag measured from the joint feedback and compensated (ServoLagEstimator); off: the
  /// robot is taken for an ideal servo.
  bool servo_lag_compensation = false;
  /// Solve from the controller's own reference (ServoReference: the commands integrated, re-seeded from the
  /// feedback when the robot is farther than reference_tolerance from every reference it may trail) or from
  /// the feedback moved on by the commands in flight (feedback: a lagged servo is then asked accelerations
  /// past its limits).
  enum class ServoState { reference, feedback } servo_state = ServoState::reference;
  double reference_tolerance = 0.1;  ///< rad

  // Section V.
  Eigen::Vector2d tool_reference_offset{80.0, 60.0};    ///< px from the FoV limits of the tool's quadrant
  Eigen::Vector2d goal_reference_offset{400.0, 300.0};  ///< px from the same limits (the opposite quadrant)
  double goal_area_reference = 16500.0;                 ///< a_g*, px^2
  double goal_area_threshold = 14025.0;                 ///< a_g,thr, px^2
  double occluder_area_threshold = 62500.0;             ///< a_o,thr, px^2
  double error_threshold = 5.0;                         ///< e_thr, px
  /// S_A and S_C start their tool and goal references where the projections are and move them to S_S's
  /// references at this image speed, px/s, times the image release (not in the paper; docs/fsm.md). 0: the
  /// references jump there at once.
  double reference_rate = 30.0;

  // Gains of the second-order tasks (kp = w^2, kd = 2w).
  TaskGains point_gains = TaskGains::critical(3.0);  ///< tool point and goal centroid
  TaskGains area_gains = TaskGains::critical(2.0);   ///< goal area (S_C), occluder area (S_O)
  TaskGains roll_gains = TaskGains::critical(3.0);
  TaskGains occluder_centroid_gains = TaskGains::critical(1.5);
  double damping_gain = 5.0;        ///< S_O's velocity minimisation, 1/s
  double joint_damping_gain = 2.0;  ///< redundancy resolution, 1/s
  double camera_hold_gain = 5.0;    ///< braking of the camera arm while an object is lost, 1/s
  double tracking_gain = 15.0;      ///< master tracking kv, 1/s
  TaskGains orientation_gains = TaskGains::critical(8.0);

  // Task weights at the acceleration level: each residual is normalised by a characteristic acceleration
  // (weight = relative / scale^2). A re-tuning, not the paper's normalisations converted: default.ini gives
  // the exact conversion and why these values were kept.
  double point_acceleration_scale = 200.0;   ///< px/s^2
  double tcp_acceleration_scale = 0.2;       ///< m/s^2 (and rad/s^2 for the orientation rows)
  double area_acceleration_scale = 20000.0;  ///< px^2/s^2
  double roll_acceleration_scale = 2.0;      ///< rad/s^2
  double axial_acceleration_scale = 0.05;    ///< m/s^2
  /// S_S, S_A, S_C: the image regulation dominates master tracking, so that in S_A "the TCP projection never
  /// moves" (paper IV-B) and its error can reach e_thr.
  double weight_tool = 20.0, weight_goal = 20.0, weight_tracking = 1.0, weight_roll = 0.5, weight_area = 1.0;
  /// S_O: the paper's relative factors on the characteristic accelerations (a re-tuning, see default.ini).
  double weight_tool_rate = 1.0, weight_goal_rate = 1.0;
  double weight_occluder_centroid = 0.8, weight_occluder_area = 1.0, weight_axial = 0.1;  ///< S_O
  /// The roll (cameraRoll) is undefined with the optical axis vertical, and flips by pi as the axis passes
  /// through it. Within roll_undefined_within (rad from the vertical) the roll task has no weight, beyond
  /// roll_defined_beyond its full weight, a smoothstep between; wherever the weight is not full, the task's
  /// reference follows the roll, so the camera is not swung back by the flip once through (docs/fsm.md).
  double roll_undefined_within = 0.05, roll_defined_beyond = 0.17;
  double weight_joint_damping = 1e-3;
  double weight_camera_hold = 100.0;  ///< camera-arm braking while an object is lost ((rad/s^2)^-2)
  /// Camera-arm braking while the operator's release holds the image tasks back (S_A, S_C, S_O), as a factor
  /// on weight_camera_hold times the release's depth (1 - ReleaseMemory::operator_release): released, the
  /// camera holds still unless a constraint moves it, instead of being left to the roll task and the rows.
  double release_camera_hold = 0.0;
  /// While the operator's release holds the image tasks back and the tool's FoV row held the tool at the
  /// image's border on the last tick, a task on the tool's image point through the camera arm's joints alone
  /// moves it release_tool_view_px inward (towards the principal point), weighted weight_tool times this
  /// factor times the release's depth: the camera makes room for the tool instead of the FoV row holding the
  /// tool against the operator (0: off).
  double release_tool_view = 1.0;
  double release_tool_view_px = 60.0;
  double regularisation = 1e-6;

  // Constraints.
  double fov_margin = 20.0;    ///< px
  double fov_lambda = 6.0;     ///< 1/s
  double min_depth = 0.15;     ///< m: protected points stay at least this far in front of the camera
  double joint_margin = 0.02;  ///< rad
  OcclusionConfig occlusion_config;
  /// 3D safety: the arms apart, off the table and the objects (docs/collision.md). In every QP mode.
  CollisionConfig collision_config;
  /// The vertex count of each occluding object of the scene, in the observation's order: the QP's row
  /// storage is sized from it at start-up (ServoConstraints::rowCapacity). The default fits any scene.
  std::vector<int> occluder_vertices = std::vector<int>(kMaxOccluders, kMaxOccluderVertices);
  // FSM transitions on geometric facts with hysteresis (docs/fsm.md; not in the paper).
  /// t_SA->SO, t_SC->SO: an occlusion row holds with equality while the occlusion margin (image distance of a
  /// protected point to the depth-clipped occluder boundary) is below this, px; or a point is hidden.
  double occlusion_enter_margin = 40.0;
  /// t_SO->SA/SC: the 3D segment tool -> goal, seen from the camera, clears the occluder by at least this
  /// (image distance of its points that lie behind the occluder's nearest vertex), px.
  double occlusion_exit_clearance = 60.0;
  /// t_SO->SA/SC: the occluder's image area is at most this fraction of its area when S_O was entered.
  double occluder_area_exit_ratio = 1.0;
  OccluderReference occluder_reference = OccluderReference::away_from_path;
  /// Within this distance (m) of the goal centroid the TCP is in the grasp zone: the gripper must cover the
  /// goal there, so the goal is not protected against the tool arm's links (the objects still count).
  double grasp_zone = 0.06;
  /// The controller lets the links over the goal only this far (m) inside grasp_zone by its own estimate
  /// of the TCP and the goal, so that an estimate a few millimetres off, or a TCP standing on the zone's
  /// edge, does not let the gripper cover the goal where it is still outside the zone (the ground truth
  /// judges at grasp_zone).
  double grasp_zone_margin = 0.005;
  /// Whether the tool arm's link boxes (robot model file) count as occluders; off: the paper's controller,
  /// blind to its own arm (an ablation; the ground truth still counts them).
  bool link_occluders = true;
  /// Least time in S_O before leaving it, s.
  double occlusion_min_dwell = 0.1;
  /// S_S guards the tool and the goal against every occluder too (not in the paper, whose S_S has only the
  /// goal's FoV rows and the joint limits): the camera's setup motion can carry a box over a point seen at
  /// the start (docs/fsm.md). Off: the paper's S_S.
  bool occlusion_in_setup = true;
  // Liveness (docs/fsm.md, not in the paper): no state holds the operator's tool back for long.
  /// S_O yields to S_A/S_C (the occlusion constraint still guarding) after this long in it, s; or when the
  /// regulated occluder's path clearance and margin have not improved by occlusion_progress_px for
  /// occlusion_progress_window s. After a yield S_O is not re-entered for occlusion_yield_cooldown s
  /// unless a point is hidden.
  /// Off by default: alone it cost success; with stall_release_sliding and release_camera_hold no run of
  /// the shipped families ends in S_O, each variant at a cost elsewhere (docs/fsm.md).
  bool occlusion_yield = false;
  double occlusion_max_s = 4.0;
  double occlusion_progress_window = 1.5;
  double occlusion_progress_px = 5.0;
  double occlusion_yield_cooldown = 3.0;
  /// S_O hands over to S_C once the tool's estimated position is within this distance of the goal's (m),
  /// nothing hidden: no path is left for S_O to clear. While the tool stays within 1.5 times it, S_O is
  /// re-entered only for a hidden point (the occlusion rows keep guarding). 0: off.
  double occlusion_arrival = 0.02;
  /// S_S hands over to S_A (the operator is listened to) after this long, s, even with the image errors
  /// above e_thr.
  double setup_max_s = 3.0;
  /// The operator is stalled when commanding at least 1 cm/s while the TCP moves along the command at
  /// under a quarter of it (the tool not held off a surface). After stall_window s of that, the image tasks
  /// that pin the tool and the goal (S_A, S_C, S_O) fade out within stall_release_time s, so that master
  /// tracking wins over them; they come back within stall_release_recovery s once the tool follows.
  double stall_window = 0.3;
  double stall_release_time = 0.5;
  double stall_release_recovery = 2.0;
  /// The tool held off a surface (a tool-contact row active) and going nowhere (its displacement over the
  /// last 0.5 s under a quarter of the commanded speed's way) for stall_window s: the master tracking's
  /// orientation hold fades within stall_release_time s to this share of its weight, its reference
  /// following the TCP, so that the hand may turn off an edge it rests on; it comes back within
  /// stall_release_recovery s once the tool moves.
  /// 1: never released. Too low a floor lets the weakly damped hand turn into the camera arm
  /// (docs/decisions.md, "The orientation release floor at 0.5").
  double orientation_release_floor = 0.5;
  /// When the stall is also judged while the tool arm is held off a surface with a way round it (the slide's
  /// direction is then the command judged): never (such ticks neither count nor end a stall; after S_O
  /// yields, S_A's image tasks then pinned a tool sliding round a box for the rest of the run), always,
  /// only in the state S_O yielded to, until it is left, or on the command's part that moves along every
  /// surface holding the tool (tangent: the surfaces do not stop that part, so a tool that does not follow
  /// it is pinned by something else, an image task; docs/fsm.md).
  enum class SlidingStall { excused, judged, after_yield, tangent };
  SlidingStall stall_release_sliding = SlidingStall::tangent;
  /// What the operator's release judges a stall against while no surface holds the tool: the operator's
  /// command (as the summary's longest_stall_s does) or the tracking's reference (the command plus the
  /// slide's way round; the rule before 2026-12-25).
  enum class StallJudgedOn { command, reference };
  StallJudgedOn stall_judged_on = StallJudgedOn::command;
  /// t_SC->SS: the tool's FoV row holds with equality and the tool is within this of the FoV limit, px.
  double setup_return_margin = 5.0;
  /// A row counts as active (holds with equality) when its slack is below this (relative), for the FSM.
  double active_tolerance = 1e-6;
};

}  // namespace clearview
