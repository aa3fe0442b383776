#include "servo/servo_context.h"

#include <algorithm>

#include "servo/camera_motion_features.h"
#include "servo/image_point.h"
#include "servo/link_occluders.h"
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

ServoTasks::ServoTasks(const ServoFeatures& f, const DualArmModel* model, const ControllerConfig& cfg)
    : tool("tool_point", &f.tool, cfg.point_gains),
      goal("goal_centroid", &f.goal_centroid, cfg.point_gains),
      occluder("occluder_centroid", &f.selected_centroid, cfg.occluder_centroid_gains),
      tool_damping("tool_point_rate", &f.tool, dampingOnly(cfg.damping_gain)),
      goal_damping("goal_centroid_rate", &f.goal_centroid, dampingOnly(cfg.damping_gain)),
      tool_view("tool_view", &f.tool, cfg.point_gains),
      goal_area("goal_area", &f.goal_area, cfg.area_gains),
      occluder_area("occluder_area", &f.selected_area, cfg.area_gains),
      roll("camera_roll", &f.roll, cfg.roll_gains, true),
      axial_damping("camera_axial_velocity", &f.axial, dampingOnly(cfg.damping_gain)),
      tracking(model, trackingGains(cfg)),
      joint_damping("joint_damping", model, cfg.joint_damping_gain),
      camera_hold("camera_hold", model, cfg.camera_hold_gain, offsetOf(ArmRole::camera), kArmDof) {
  tool_view.setCameraArmOnly(true);
  goal_area.setReference(Eigen::Matrix<double, 1, 1>(cfg.goal_area_reference));
  occluder_area.setReference(Eigen::Matrix<double, 1, 1>(0.0));
}

TaskWeights::TaskWeights(const ControllerConfig& cfg)
    : tool(weight(cfg.weight_tool, cfg.point_acceleration_scale)),
      goal(weight(cfg.weight_goal, cfg.point_acceleration_scale)),
      tool_rate(weight(cfg.weight_tool_rate, cfg.point_acceleration_scale)),
      goal_rate(weight(cfg.weight_goal_rate, cfg.point_acceleration_scale)),
      tracking(weight(cfg.weight_tracking, cfg.tcp_acceleration_scale)),
      roll(weight(cfg.weight_roll, cfg.roll_acceleration_scale)),
      area(weight(cfg.weight_area, cfg.area_acceleration_scale)),
      occluder_centroid(weight(cfg.weight_occluder_centroid, cfg.point_acceleration_scale)),
      occluder_area(weight(cfg.weight_occluder_area, cfg.area_acceleration_scale)),
      axial(weight(cfg.weight_axial, cfg.axial_acceleration_scale)),
      joint(cfg.weight_joint_damping),
      camera_hold(cfg.weight_camera_hold) {}

namespace {

/// The protected points of a tick (bind): the tool and the goal's centroid.
constexpr int kProtectedPoints = 2;

/// The most projected points of all the occluders' hulls together in one tick: each of the scene's
/// objects and each of the tool arm's link boxes (8 vertices) at its largest hull.
int maxHullPoints(const ControllerConfig& cfg, const DualArmModel& model) {
  constexpr int kLinkVertices = 8;
  const int links = static_cast<int>(model.description().arm(model.sideOf(ArmRole::tool)).link_boxes.size());
  int points = links * maxProjectedPoints(kLinkVertices);
  for (int v : cfg.occluder_vertices)
    points += maxProjectedPoints(v);
  return points;
}

}  // namespace

ServoConstraints::ServoConstraints(const ServoFeatures&, const DualArmModel* model,
                                   const CameraIntrinsics* camera, const ControllerConfig& cfg)
    : limits(model, 1.0 / cfg.control_rate_hz, cfg.joint_margin),
      fov_all("fov", 1 + kMaxGoalVertices, camera, cfg.fov_margin, cfg.fov_lambda, cfg.min_depth),
      fov_goal("fov_goal", kMaxGoalVertices, camera, cfg.fov_margin, cfg.fov_lambda, cfg.min_depth),
      occlusion("occlusion", cfg.occlusion_config, kMaxOccluderIds, kProtectedPoints,
                maxHullPoints(cfg, *model)),
      occlusion_enabled(cfg.mode == ControllerMode::qp_fsm && cfg.occlusion != OcclusionMode::off),
      collision("collision", model, cfg.collision_config, 1.0 / cfg.control_rate_hz),
      collision_enabled(cfg.collision_config.enabled) {
  OcclusionConfig oc = cfg.occlusion_config;
  oc.robust = cfg.occlusion == OcclusionMode::robust;
  occlusion.setConfig(oc);
  protected_points.reserve(4);
  occluders.reserve(kMaxOccluderIds);
  const ArmDescription& tool_arm = model->description().arm(model->sideOf(ArmRole::tool));
  for (size_t j = 0; j < tool_arm.link_boxes.size() && j < link_groups.size(); ++j)
    link_groups[j] = tool_arm.carriesTcp(tool_arm.link_boxes[j]) ? kTcpLinkOccluder : kArmLinkOccluder;
}

void ServoConstraints::addTo(ConstraintSink& sink, bool with_tool_fov, bool with_occlusion) {
  sink.addConstraint(limits, ConstraintRole::limits);
  sink.addConstraint(with_tool_fov ? fov_all : fov_goal, ConstraintRole::field_of_view);
  if (occlusion_enabled && with_occlusion) sink.addConstraint(occlusion, ConstraintRole::protects_view);
  if (collision_enabled) sink.addConstraint(collision, ConstraintRole::safety);
}

int ServoConstraints::rowCapacity() {
  int rows = 0;
  for (bool with_tool_fov : {false, true}) {
    RowCapacityCounter counter;
    addTo(counter, with_tool_fov, true);
    rows = std::max(rows, counter.rows());
  }
  return rows;
}

void ServoConstraints::bind(const ServoFeatures& f) {
  // The FSM reads the activity of fov_all's rows named "tool".
  static constexpr std::array<const char*, kMaxGoalVertices> kGoalVertexNames = {
      "goal0", "goal1", "goal2", "goal3", "goal4", "goal5", "goal6", "goal7"};
  fov_goal.clearPoints();
  fov_all.clearPoints();
  if (f.tool_projectable) fov_all.addPoint(&f.tool, &f.tool_depth_motion, "tool");
  for (int i = 0; i < f.goal_count; ++i) {
    fov_goal.addPoint(&f.goal_vertices[i], &f.goal_vertex_depths[i], kGoalVertexNames[i]);
    fov_all.addPoint(&f.goal_vertices[i], &f.goal_vertex_depths[i], kGoalVertexNames[i]);
  }
  protected_points.clear();  // keeps its capacity: no allocation in the loop
  // The gripper cannot hide the TCP it carries.
  if (f.tool_projectable)
    protected_points.push_back(
        {&f.tool, f.tool_depth, f.tool_c, "tool", kTcpLinkOccluder, &f.tool_depth_motion});
  // Within the grasp zone the gripper must come over the goal: the links do not count against it there.
  if (f.goal_seen)
    protected_points.push_back({&f.goal_centroid, f.goal_depth, f.goal_c, "goal",
                                f.in_grasp_zone ? unsigned{kTcpLinkOccluder | kArmLinkOccluder} : 0u,
                                &f.goal_depth_motion});
  occlusion.setProtectedPoints(protected_points);
  occluders.clear();
  for (int id = 0; id < f.object_count; ++id)
    if (f.occluder_seen[id]) occluders.push_back({&f.occluders[id], id, kObjectOccluder});
  for (int j = 0; j < f.link_count; ++j) {
    const int id = kMaxOccluders + j;
    if (f.occluder_seen[id]) occluders.push_back({&f.occluders[id], id, link_groups[j]});
  }
  occlusion.setOccluders(occluders);
  collision.setObjects(f.collision_objects.data(), f.collision_object_count);
  collision.update();
}

ServoContext::ServoContext(const DualArmModel& robot, const CameraIntrinsics& intrinsics,
                           const ControllerConfig& cfg)
    : model(robot),
      camera(intrinsics),
      config(cfg),
      dt(1.0 / cfg.control_rate_hz),
      tasks(features, &model, cfg),
      constraints(features, &model, &camera, cfg),
      weights(cfg),
      assembly(cfg.regularisation, constraints.rowCapacity()) {
  features.grasp_zone = cfg.grasp_zone - cfg.grasp_zone_margin;
  features.table_height = cfg.collision_config.table_height;
  features.dt = dt;
  features.link_occluders = cfg.link_occluders;
}

int ServoContext::quadrantOf(const Eigen::Vector2d& uv) const {
  return (uv.x() >= 0.5 * camera.width ? 1 : 0) | (uv.y() >= 0.5 * camera.height ? 2 : 0);
}

Eigen::Vector2d ServoContext::quadrantReference(int q, const Eigen::Vector2d& offset) const {
  const double u = (q & 1) ? camera.width - offset.x() : offset.x();
  const double v = (q & 2) ? camera.height - offset.y() : offset.y();
  return {u, v};
}

namespace {

/// The release factor for the arms with `clearance` (m) left beyond their pair's d_s: image_release from
/// `margin` on, 1 from release_distance - security on, linear between.
double releaseAt(const CollisionConfig& cc, double clearance, double margin) {
  const double span = cc.release_distance - cc.security;
  if (!cc.enabled || !(clearance < span)) return 1.0;
  const double s = std::clamp((clearance - margin) / (span - margin), 0.0, 1.0);
  return cc.image_release + (1.0 - cc.image_release) * s;
}

}  // namespace

void ServoContext::selectOccluder(int id) {
  memory.occlusion.occluder = id;
  features.select(id);
}

void ServoContext::updateFeatures(const Observation& observation) {
  const CollisionConfig& cc = config.collision_config;
  const double target = cc.release_from_clearance
                            ? releaseAt(cc, constraints.collision.minArmClearance(), cc.release_margin)
                            : releaseAt(cc, constraints.collision.minArmDistance() - cc.security, 0.0);
  const double rise = cc.release_recovery > 0.0 ? dt / cc.release_recovery : 1.0;
  memory.release.image_release = std::min(target, memory.release.image_release + rise);
  features.update(model, camera, observation);
  features.select(memory.occlusion.occluder);
  constraints.bind(features);
}

void ServoFeatures::select(int id) {
  selected_seen = occluder_seen[id];
  selected_centroid = occluders[id].centroid();
  selected_area = occluders[id].area();
}

void ServoFeatures::update(const DualArmModel& model, const CameraIntrinsics& camera,
                           const Observation& obs) {
  updatePoints(model, camera, obs);
  updateOccluders(model, camera, obs);
  in_grasp_zone = goal_seen && tool_projectable && (tool_c - goal_c).norm() <= grasp_zone;
  updateSolids(model, camera, obs);
  roll = cameraRoll(model);
  axial = cameraAxialMotion(model);
}

void ServoFeatures::updatePoints(const DualArmModel& model, const CameraIntrinsics& camera,
                                 const Observation& obs) {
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
    if (!p.valid || !(p.depth > 0.05) || !p.uv.allFinite()) continue;
    const Eigen::Vector2d xy = camera.toNormalized(p.uv);
    goal_vertices[goal_count] = imagePointMotion(
        model, camera, Eigen::Vector3d(xy.x() * p.depth, xy.y() * p.depth, p.depth), PointCarrier::world,
        Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), &goal_vertex_depths[goal_count]);
    ++goal_count;
    goal_depth += p.depth;
  }
  goal_seen = goal_count >= 3;
  goal_depth_motion = ScalarMotion();
  if (goal_count > 0) {
    goal_depth /= goal_count;
    for (int i = 0; i < goal_count; ++i) {
      goal_depth_motion.rate += goal_vertex_depths[i].rate;
      goal_depth_motion.J += goal_vertex_depths[i].J;
      goal_depth_motion.drift += goal_vertex_depths[i].drift;
    }
    const double share = 1.0 / goal_count;
    goal_depth_motion.rate *= share;
    goal_depth_motion.J *= share;
    goal_depth_motion.drift *= share;
  }
  goal_depth_motion.value(0) = goal_depth;
  if (goal_seen) {
    goal_area = polygonArea(goal_vertices.data(), goal_count);
    goal_centroid = polygonCentroid(goal_vertices.data(), goal_count);
    const Eigen::Vector2d xy = camera.toNormalized(goal_centroid.value);
    goal_c = Eigen::Vector3d(xy.x() * goal_depth, xy.y() * goal_depth, goal_depth);
  }
}

void ServoFeatures::updateOccluders(const DualArmModel& model, const CameraIntrinsics& camera,
                                    const Observation& obs) {
  object_count = obs.occluder_count;
  for (int k = 0; k < kMaxOccluderIds; ++k) {
    occluder_seen[k] = false;
    if (k >= object_count) continue;
    const ObservedOccluder& o = obs.occluders[k];
    std::array<Eigen::Vector2d, kMaxOccluderVertices> uv;
    std::array<double, kMaxOccluderVertices> depth;
    int n = 0;
    for (int i = 0; i < o.count; ++i)
      if (o.vertices[i].valid) {
        uv[n] = o.vertices[i].uv;
        depth[n++] = o.vertices[i].depth;
      }
    // Part of the object nearer than the near plane: its measured points there are left out, and the hull
    // of the others would be its far part alone. The whole solid, where the object has one, gives the hull
    // with its near-plane crossings instead, as the tool arm's links do (docs/decisions.md, "A near
    // object's outline from its whole solid").
    bool near = false;
    for (int i = 0; i < o.solid.count && !near; ++i)
      near = !(o.solid.points_c[static_cast<size_t>(i)].z() >= kOccluderNearPlane);
    if (near) {
      std::array<Eigen::Vector3d, kMaxOccluderVertices> b;
      const Eigen::Isometry3d& bMc = model.bMc();
      for (int i = 0; i < o.solid.count; ++i)
        b[static_cast<size_t>(i)] = bMc * o.solid.points_c[static_cast<size_t>(i)];
      occluders[k].update(model, camera, b.data(), o.solid.count, o.velocity, Eigen::Vector3d::Zero(),
                          kOccluderNearPlane);
    } else {
      occluders[k].updateFromImage(model, camera, uv.data(), depth.data(), n, o.velocity,
                                   Eigen::Vector3d::Zero(), kOccluderNearPlane);
    }
    occluder_seen[k] = occluders[k].hullSize() >= 3;
  }
  const std::vector<LinkBox>& boxes = model.description().arm(model.sideOf(ArmRole::tool)).link_boxes;
  link_count = link_occluders ? std::min(static_cast<int>(boxes.size()), kMaxLinkOccluders) : 0;
  for (int j = 0; j < link_count; ++j) {
    OccluderProjection& p = occluders[kMaxOccluders + j];
    updateLinkOccluder(model, camera, boxes[j], p);
    occluder_seen[kMaxOccluders + j] = p.hullSize() >= 3;
  }
}

void ServoFeatures::updateSolids(const DualArmModel& model, const CameraIntrinsics& camera,
                                 const Observation& obs) {
  // The objects in 3D, base frame: each object's whole solid where its pose puts it (the same measurement,
  // the same latency compensation), kept while no pose comes (docs/collision.md).
  const Eigen::Isometry3d& bMc = model.bMc();
  collision_object_count = 0;
  auto place = [&](const ObservedSolid& solid, CollisionObject& c) {
    c.count = 0;
    for (int i = 0; i < solid.count; ++i)
      if (solid.points_c[i].allFinite()) c.points[c.count++] = bMc * solid.points_c[i];
    c.inflation = std::isfinite(solid.uncertainty) ? std::max(solid.uncertainty, 0.0) : 0.0;
  };
  for (int k = 0; k < object_count; ++k) {
    const ObservedOccluder& o = obs.occluders[k];
    CollisionObject& c = collision_objects[collision_object_count++];
    c.goal = false;
    if (o.solid.count > 0) {
      place(o.solid, c);
      c.velocity = o.velocity;
      // The horizon runs from the points' capture: held unseen (the same capture), it runs on, so that a box
      // lost after being held carries its velocity only for what is left of it.
      if (o.time != c.captured_s) {
        c.captured_s = o.time;
        c.velocity_left_s = o.velocity_horizon_s;
      } else {
        c.velocity_left_s = std::max(0.0, c.velocity_left_s - dt);
      }
    } else {
      // No pose now (never found, or lost): the object stays where it was last placed, moving at its last
      // known velocity for as long as that velocity may be carried, so that an arm does not run into what
      // the camera no longer sees. (Never placed: no shape; docs/collision.md says what the robot may do
      // near space it has not seen.)
      const double carried = std::clamp(c.velocity_left_s, 0.0, dt);
      c.velocity_left_s -= carried;
      for (int i = 0; i < c.count; ++i)
        c.points[i] += c.velocity * carried;
    }
    c.seal();
  }
  {
    CollisionObject& c = collision_objects[collision_object_count++];
    c.goal = true;
    c.velocity.setZero();
    if (obs.goal_solid.count > 0) {
      place(obs.goal_solid, c);
    } else if (goal_seen) {
      // A goal measured without a pose (hand-built observations): its polygon dropped onto the table.
      c.count = 0;
      c.inflation = 0.0;
      for (int i = 0; i < obs.goal_count && c.count < kMaxOccluderVertices; ++i) {
        const ObservedPoint& p = obs.goal[i];
        if (p.valid && p.depth > 0.05 && p.uv.allFinite()) {
          const Eigen::Vector2d xy = camera.toNormalized(p.uv);
          c.points[c.count++] = bMc * Eigen::Vector3d(xy.x() * p.depth, xy.y() * p.depth, p.depth);
        }
      }
      const int top = c.count;
      if (std::isfinite(table_height))
        for (int i = 0; i < top && c.count < kMaxOccluderVertices; ++i)
          c.points[c.count++] = Eigen::Vector3d(c.points[i].x(), c.points[i].y(), table_height);
    }  // else as last placed (the goal stands still)
    c.seal();
  }
}

void ServoContext::snapshot(FeatureSnapshot& s) const {
  const ServoFeatures& f = features;
  s.goal_seen = f.goal_seen;
  s.goal_count = f.goal_count;
  for (int i = 0; i < f.goal_count; ++i)
    s.goal[i] = f.goal_vertices[i].value;
  s.goal_centroid = f.goal_seen ? f.goal_centroid.value : Eigen::Vector2d::Constant(NAN);
  s.goal_area = f.goal_seen ? f.goal_area.value[0] : NAN;
  s.occluder_count = f.object_count;
  for (int id = 0; id < kMaxOccluderIds; ++id) {
    const OccluderProjection& o = f.occluders[id];
    const bool shown = f.occluder_seen[id] &&
                       (id < f.object_count || (id >= kMaxOccluders && id < kMaxOccluders + f.link_count));
    s.occluders[id].size = shown ? o.hullSize() : 0;
    for (int i = 0; i < s.occluders[id].size; ++i)
      s.occluders[id].hull[i] = o.hullPoint(i).motion.value;
  }
  s.occluder = memory.occlusion.occluder;
  s.occluder_seen = f.selected_seen;
  s.occluder_centroid = f.selected_seen ? f.selected_centroid.value : Eigen::Vector2d::Constant(NAN);
  s.occluder_area = f.selected_seen ? f.selected_area.value[0] : NAN;
  s.tool_reference = tasks.tool.reference();
  s.goal_reference = tasks.goal.reference();
  s.occluder_reference = tasks.occluder.reference();
  s.roll = f.roll.value[0];
  s.roll_reference = tasks.roll.reference()[0];
  s.axis_from_vertical = opticalAxisFromVertical(model);
}

ServoTickState::ServoTickState(const ServoContext& c)
    : memory(c.memory), tasks(c.tasks), constraints(c.constraints) {}

void ServoTickState::saveFrom(const ServoContext& c) {
  memory = c.memory;
  tasks = c.tasks;
  constraints = c.constraints;
}

void ServoTickState::restoreInto(ServoContext& c) const {
  c.memory = memory;
  c.tasks = tasks;
  c.constraints = constraints;
}

}  // namespace clearview
