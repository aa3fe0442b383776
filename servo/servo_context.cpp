#include "servo/servo_context.h"

#include "servo/camera_motion_features.h"
#include "servo/image_point.h"
#include "servo/polygon_moments.h"

namespace clearview {
namespace {

double weight(double relative, double scale) {
  return relative / (scale * scale);
}

MasterTrackingTask::Gains trackingGains(const ControllerConfig& c) {
  MasterTrackingTask::Gains g;
  g.kv = c.tracking_gain;
  g.orientation = c.orientation_gains;
  return g;
}

TaskGains dampingOnly(double kd) {
  return {0.0, kd};
}

}  // namespace

ServoContext::ServoContext(const DualArmModel& robot, const CameraIntrinsics& intrinsics,
                           const ControllerConfig& cfg)
    : model(robot),
      camera(intrinsics),
      config(cfg),
      dt(1.0 / cfg.control_rate_hz),
      tool_task("tool_point", &tool, cfg.point_gains),
      goal_task("goal_centroid", &goal_centroid, cfg.point_gains),
      occluder_task("occluder_centroid", &occluder.centroid(), cfg.occluder_centroid_gains),
      tool_damping("tool_point_rate", &tool, dampingOnly(cfg.damping_gain)),
      goal_damping("goal_centroid_rate", &goal_centroid, dampingOnly(cfg.damping_gain)),
      goal_area_task("goal_area", &goal_area, cfg.area_gains),
      occluder_area_task("occluder_area", &occluder.area(), cfg.area_gains),
      roll_task("camera_roll", &roll, cfg.roll_gains, true),
      axial_damping("camera_axial_velocity", &axial, dampingOnly(cfg.damping_gain)),
      tracking(&model, trackingGains(cfg)),
      joint_damping("joint_damping", &model, cfg.joint_damping_gain),
      camera_hold("camera_hold", &model, cfg.camera_hold_gain, offsetOf(ArmRole::camera), kArmDof),
      limits(&model, 1.0 / cfg.control_rate_hz, cfg.joint_margin),
      fov_all("fov", &camera, cfg.fov_margin, cfg.fov_lambda, cfg.min_depth),
      fov_goal("fov_goal", &camera, cfg.fov_margin, cfg.fov_lambda, cfg.min_depth),
      occlusion("occlusion", &occluder, cfg.occlusion_config),
      occlusion_enabled(cfg.mode == ControllerMode::qp_fsm && cfg.occlusion != OcclusionMode::off),
      w_tool(weight(cfg.weight_tool, cfg.point_acceleration_scale)),
      w_goal(weight(cfg.weight_goal, cfg.point_acceleration_scale)),
      w_tool_rate(weight(cfg.weight_tool_rate, cfg.point_acceleration_scale)),
      w_goal_rate(weight(cfg.weight_goal_rate, cfg.point_acceleration_scale)),
      w_tracking(weight(cfg.weight_tracking, cfg.tcp_acceleration_scale)),
      w_roll(weight(cfg.weight_roll, cfg.roll_acceleration_scale)),
      w_area(weight(cfg.weight_area, cfg.area_acceleration_scale)),
      w_occluder_centroid(weight(cfg.weight_occluder_centroid, cfg.point_acceleration_scale)),
      w_occluder_area(weight(cfg.weight_occluder_area, cfg.area_acceleration_scale)),
      w_axial(weight(cfg.weight_axial, cfg.axial_acceleration_scale)),
      w_joint(cfg.weight_joint_damping),
      w_camera_hold(cfg.weight_camera_hold),
      assembly(cfg.regularisation) {
  OcclusionConfig oc = cfg.occlusion_config;
  oc.robust = cfg.occlusion == OcclusionMode::robust;
  occlusion.setConfig(oc);
  goal_area_task.setReference(Eigen::Matrix<double, 1, 1>(cfg.goal_area_reference));
  occluder_area_task.setReference(Eigen::Matrix<double, 1, 1>(0.0));
  protected_points.reserve(4);
}

int ServoContext::quadrantOf(const Eigen::Vector2d& uv) const {
  return (uv.x() >= 0.5 * camera.width ? 1 : 0) | (uv.y() >= 0.5 * camera.height ? 2 : 0);
}

Eigen::Vector2d ServoContext::quadrantReference(int q, const Eigen::Vector2d& offset) const {
  const double u = (q & 1) ? camera.width - offset.x() : offset.x();
  const double v = (q & 2) ? camera.height - offset.y() : offset.y();
  return {u, v};
}

void ServoContext::updateFeatures(const Observation& obs) {
  const Eigen::Isometry3d cMb = model.bMc().inverse();
  const Eigen::Vector3d cT = cMb * model.bMtcp(ArmRole::tool).translation();
  tool_depth = cT.z();
  tool_c = cT;
  tool_projectable = tool_depth > 0.05;
  if (tool_projectable)
    tool = imagePointMotion(model, camera, cT, PointCarrier::tool, Eigen::Vector3d::Zero(),
                            Eigen::Vector3d::Zero(), &tool_depth_motion);

  goal_count = 0;
  goal_depth = 0.0;
  for (int i = 0; i < obs.goal_count; ++i) {
    const ObservedPoint& p = obs.goal[i];
    if (!p.valid || p.depth <= 0.05) continue;
    const Eigen::Vector2d xy = camera.toNormalized(p.uv);
    goal_vertices[goal_count] = imagePointMotion(
        model, camera, Eigen::Vector3d(xy.x() * p.depth, xy.y() * p.depth, p.depth), PointCarrier::world,
        Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), &goal_vertex_depths[goal_count]);
    ++goal_count;
    goal_depth += p.depth;
  }
  goal_seen = goal_count >= 3;
  if (goal_count > 0) goal_depth /= goal_count;
  if (goal_seen) {
    goal_area = polygonArea(goal_vertices.data(), goal_count);
    goal_centroid = polygonCentroid(goal_vertices.data(), goal_count);
    const Eigen::Vector2d xy = camera.toNormalized(goal_centroid.value);
    goal_c = Eigen::Vector3d(xy.x() * goal_depth, xy.y() * goal_depth, goal_depth);
  }

  std::array<Eigen::Vector2d, kMaxOccluderVertices> uv;
  std::array<double, kMaxOccluderVertices> depth;
  int n = 0;
  for (int i = 0; i < obs.occluder_count; ++i)
    if (obs.occluder[i].valid) {
      uv[n] = obs.occluder[i].uv;
      depth[n++] = obs.occluder[i].depth;
    }
  occluder.updateFromImage(model, camera, uv.data(), depth.data(), n, obs.occluder_velocity);
  occluder_seen = occluder.hullSize() >= 3;

  roll = cameraRoll(model);
  axial = cameraAxialMotion(model);

  // The FSM reads the activity of fov_all's rows named "tool".
  static constexpr std::array<const char*, kMaxGoalVertices> kGoalVertexNames = {
      "goal0", "goal1", "goal2", "goal3", "goal4", "goal5", "goal6", "goal7"};
  fov_goal.clearPoints();
  fov_all.clearPoints();
  if (tool_projectable) fov_all.addPoint(&tool, &tool_depth_motion, "tool");
  for (int i = 0; i < goal_count; ++i) {
    fov_goal.addPoint(&goal_vertices[i], &goal_vertex_depths[i], kGoalVertexNames[i]);
    fov_all.addPoint(&goal_vertices[i], &goal_vertex_depths[i], kGoalVertexNames[i]);
  }

  protected_points.clear();  // keeps its capacity: no allocation in the loop
  if (tool_projectable) protected_points.push_back({&tool, tool_depth, tool_c, "tool"});
  if (goal_seen) protected_points.push_back({&goal_centroid, goal_depth, goal_c, "goal"});
  occlusion.setProtectedPoints(protected_points);
}

void ServoContext::snapshot(FeatureSnapshot& s) const {
  s.goal_seen = goal_seen;
  s.goal_count = goal_count;
  for (int i = 0; i < goal_count; ++i)
    s.goal[i] = goal_vertices[i].value;
  s.goal_centroid = goal_seen ? goal_centroid.value : Eigen::Vector2d::Constant(NAN);
  s.goal_area = goal_seen ? goal_area.value[0] : NAN;
  s.occluder_seen = occluder_seen;
  s.occluder_hull_size = occluder.hullSize();
  for (int i = 0; i < occluder.hullSize(); ++i)
    s.occluder_hull[i] = occluder.hullPoint(i).motion.value;
  s.occluder_centroid = occluder_seen ? occluder.centroid().value : Eigen::Vector2d::Constant(NAN);
  s.occluder_area = occluder_seen ? occluder.area().value[0] : NAN;
  s.tool_reference = tool_task.reference();
  s.goal_reference = goal_task.reference();
  s.occluder_reference = occluder_task.reference();
}

}  // namespace clearview
