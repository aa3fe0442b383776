#include "app/run_recorder.h"

#include "robots/dual_arm_model.h"
#include "servo/collision_geometry.h"

#include <algorithm>
#include <cmath>

namespace clearview::app {
namespace {

/// Does the segment a -> b (its end b excluded, as SimBox::blocks) pass through the link box? Slab test in
/// the box's frame.
bool linkBlocks(const DualArmModel& model, const LinkBox& box, const Eigen::Vector3d& a,
                const Eigen::Vector3d& b) {
  const Eigen::Isometry3d lMb = model.bMj(ArmRole::tool, box.link).inverse();
  const Eigen::Vector3d o = lMb * a - box.centre, d = lMb * b - box.centre - o;
  double lo = 0.0, hi = 1.0 - 1e-9;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-15) {
      if (std::abs(o[i]) > box.half[i]) return false;
      continue;
    }
    double s0 = (-box.half[i] - o[i]) / d[i], s1 = (box.half[i] - o[i]) / d[i];
    if (s0 > s1) std::swap(s0, s1);
    lo = std::max(lo, s0);
    hi = std::min(hi, s1);
    if (lo > hi) return false;
  }
  return true;
}

/// Distance (m) from point p (base frame) to the link box, 0 inside.
double distanceToLink(const DualArmModel& model, const LinkBox& box, const Eigen::Vector3d& p) {
  const Eigen::Vector3d l = model.bMj(ArmRole::tool, box.link).inverse() * p - box.centre;
  return (l.cwiseAbs() - box.half).cwiseMax(0.0).norm();
}

/// A link box this close to the camera centre (m) blinds the camera (camera_link_contact_ticks; the
/// collision constraint keeps the capsules camera_clearance apart, and the boxes' corners stand out of the
/// capsules). What the link hides is judged then too (docs/decisions.md, "Camera contact does not excuse
/// what the link hides").
constexpr double kCameraContact = 0.05;

}  // namespace

RunRecorder::RunRecorder(const Scenario& sc, const DualArmModel& world) : sc_(sc), model_(world) {
  const double believed = sc.controller.collision_config.table_height;
  fig_.table_height_error_m = believed - sc.world_table_height.value_or(believed);
  // Every object's counter exists from the start (summary.json lists the zeros; no insertion in the loop).
  for (const SimBox& o : sc.occluders)
    occluded_by_.push_back(&fig_.occluded_ticks_by_object[o.name]);
  const DualArmModel& model = world;
  tool_arm_ = model.description().arm(model.sideOf(ArmRole::tool));
  self_pairs_ = selfPairs(model, sc.controller.collision_config);
  capsules_.reserve(2 * kMaxArmCapsules + kMaxBodyCapsules);
  {
    // The name of every (capsule, surface) pair, made once: the loop counts into held_ticks_ by index.
    std::vector<PlacedCapsule> placed;
    placeRobotCapsules(model, placed);
    const size_t surfaces = sc.occluders.size() + 2;  // goal, occluders, table
    for (const PlacedCapsule& c : placed)
      for (size_t i = 0; i < surfaces; ++i)
        held_names_.push_back(capsuleName(model, c) + "-" +
                              (i == 0                     ? sc.goal.name
                               : i <= sc.occluders.size() ? sc.occluders[i - 1].name
                                                          : std::string("table")));
    held_ticks_.assign(held_names_.size(), 0);
  }
  for (const LinkBox& box : tool_arm_.link_boxes)
    occluded_by_link_.push_back(&fig_.occluded_ticks_by_object["tool_arm." + box.name]);
}

bool RunRecorder::collisionTruth(double& min_distance) {
  // The same body and the same pairs as the collision constraint (placeRobotCapsules, selfPairs), against
  // the true boxes: whatever the constraint guards or leaves out, a penetration here is counted.
  capsules_.clear();
  placeRobotCapsules(model_, capsules_);
  penetrations_ = 0;
  min_distance = surfaceTruth();
  selfTruth();
  objectTruth();
  fig_.min_object_distance_m = std::min(fig_.min_object_distance_m, min_distance);
  return penetrations_ > 0;
}

const SimBox& RunRecorder::box(size_t i) const {
  return i == 0 ? sc_.goal : sc_.occluders[i - 1];
}

void RunRecorder::penetrated(const std::string& pair) {
  ++fig_.collision_ticks_by_pair[pair];
  ++penetrations_;
}

void RunRecorder::placeBoxes(double t) {
  box_vertices_.resize(1 + sc_.occluders.size());
  box_min_.resize(box_vertices_.size());
  box_max_.resize(box_vertices_.size());
  for (size_t i = 0; i < box_vertices_.size(); ++i) {
    box(i).verticesAt(t, box_vertices_[i]);
    box_min_[i] = box_max_[i] = box_vertices_[i].front();
    for (const Eigen::Vector3d& p : box_vertices_[i]) {
      box_min_[i] = box_min_[i].cwiseMin(p);
      box_max_[i] = box_max_[i].cwiseMax(p);
    }
  }
}

double RunRecorder::surfaceTruth() {
  const DualArmModel& model = model_;
  const double table = sc_.world_table_height.value_or(sc_.controller.collision_config.table_height);
  double min_distance = INFINITY;
  const size_t surfaces = box_vertices_.size() + 1;
  nearest_tool_distance_ = INFINITY;
  nearest_pair_ = -1;
  // Ties go to the pair met first in capsule order, the table before the boxes (the order this loop had
  // before it was sorted), so that held_ticks_ names the same pair whatever the sort does.
  auto order = [&](size_t capsule, size_t surface) {
    return capsule * surfaces + (surface + 1 == surfaces ? 0 : surface + 1);
  };
  size_t nearest_order = 0;
  auto nearTool = [&](size_t capsule, size_t surface, double d) {
    if (capsules_[capsule].role != ArmRole::tool || capsules_[capsule].onBody()) return;
    const size_t o = order(capsule, surface);
    if (!(d < nearest_tool_distance_) && !(d == nearest_tool_distance_ && o < nearest_order)) return;
    nearest_tool_distance_ = d;
    nearest_order = o;
    nearest_pair_ = static_cast<int>(capsule * surfaces + surface);
  };
  // The table first, then the capsule-box pairs by their bounding boxes' gap, the smallest first: the gap
  // is no longer than the distance, so a pair whose gap cannot beat the figures kept so far (the smallest
  // distance, the tool's nearest), nor touch, needs no exact distance, and taken in this order few do
  // (docs/decisions.md, "The referee's pairs by their bounding boxes' gap").
  box_pairs_.clear();
  for (size_t ci = 0; ci < capsules_.size(); ++ci) {
    const PlacedCapsule& c = capsules_[ci];
    if (c.onBody()) continue;  // the body stands on the table; scenario loading keeps boxes out of it
    if (std::isfinite(table)) {
      const double d = std::min(c.a.z(), c.b.z()) - c.radius - table;
      min_distance = std::min(min_distance, d);
      nearTool(ci, surfaces - 1, d);
      if (d < 0) penetrated(capsuleName(model, c) + "-table");
    }
    const Eigen::Vector3d axis_min = c.a.cwiseMin(c.b), axis_max = c.a.cwiseMax(c.b);
    for (size_t i = 0; i < box_vertices_.size(); ++i) {
      if (i == 0 && c.role == ArmRole::tool && c.link == kArmDof - 1) continue;  // grasping the goal
      const double gap =
          (box_min_[i] - axis_max).cwiseMax(axis_min - box_max_[i]).cwiseMax(0.0).norm() - c.radius;
      box_pairs_.push_back({gap, ci, i});
    }
  }
  std::sort(box_pairs_.begin(), box_pairs_.end(),
            [](const BoxPair& a, const BoxPair& b) { return a.gap < b.gap; });
  for (const BoxPair& p : box_pairs_) {
    const PlacedCapsule& c = capsules_[p.capsule];
    const bool tool = c.role == ArmRole::tool;
    if (p.gap > 0 && p.gap >= min_distance && (!tool || p.gap >= nearest_tool_distance_)) continue;
    const Eigen::Vector3d axis[2] = {c.a, c.b};
    const std::vector<Eigen::Vector3d>& v = box_vertices_[p.box];
    const double d = convexDistance(axis, 2, v.data(), static_cast<int>(v.size())).distance - c.radius;
    min_distance = std::min(min_distance, d);
    nearTool(p.capsule, p.box, d);
    if (d < 0) penetrated(capsuleName(model, c) + "-" + box(p.box).name);
  }
  return min_distance;
}

void RunRecorder::selfTruth() {
  const DualArmModel& model = model_;
  for (const SelfPair& p : self_pairs_) {
    const PlacedCapsule &a = capsules_[static_cast<size_t>(p.first)],
                        &b = capsules_[static_cast<size_t>(p.second)];
    const bool arms = !a.onBody() && !b.onBody() && a.role != b.role;
    double& smallest = arms ? fig_.min_arm_distance_m : fig_.min_self_distance_m;
    // As for the boxes: a pair whose axes' bounding boxes are farther apart than the run's smallest
    // distance, and apart, can change nothing.
    const double bound = (a.a.cwiseMin(a.b) - b.a.cwiseMax(b.b))
                             .cwiseMax(b.a.cwiseMin(b.b) - a.a.cwiseMax(a.b))
                             .cwiseMax(0.0)
                             .norm() -
                         a.radius - b.radius;
    if (bound > 0 && bound >= smallest) continue;
    const double d = segmentSegment(a.a, a.b, b.a, b.b).distance - a.radius - b.radius;
    smallest = std::min(smallest, d);
    if (d < 0) penetrated(capsuleName(model, a) + "-" + capsuleName(model, b));
  }
}

void RunRecorder::objectTruth() {
  // The objects themselves: a moving one through another (scenario loading refuses such paths).
  for (size_t i = 0; i < box_vertices_.size(); ++i)
    for (size_t j = i + 1; j < box_vertices_.size(); ++j)
      if ((box_min_[i].array() <= box_max_[j].array()).all() &&
          (box_min_[j].array() <= box_max_[i].array()).all() &&  // their bounding boxes meet
          SimBox::overlap(box(i), box_vertices_[i], box(j), box_vertices_[j], 0.0))
        penetrated(box(i).name + "-" + box(j).name);
}

void RunRecorder::tick(OutputTick& row) {
  model_.update(row.q, row.qd);
  const double t = row.t;
  const Eigen::Vector3d cam = model_.bMc().translation(), tcp = model_.bMtcp(ArmRole::tool).translation();
  const Eigen::Vector3d goal_top = sc_.goal.topCentreAt(t);
  const double camera_speed = model_.cameraVelocity().head<3>().norm();
  if (camera_speed > fig_.max_camera_speed_mps) {
    fig_.max_camera_speed_mps = camera_speed;
    fig_.max_camera_speed_at_s = t;
  }
  placeBoxes(t);
  row.occluded = hiddenTruth(cam, tcp, goal_top, t);
  double min_distance = INFINITY;
  row.collision = collisionTruth(min_distance);
  row.true_min_distance = min_distance;
  row.true_tool_distance = nearest_tool_distance_;
  if (row.collision) ++fig_.collision_ticks;
  if (row.out.sliding) ++fig_.sliding_ticks;
  if (row.out.sliding && nearest_pair_ >= 0 && static_cast<size_t>(nearest_pair_) < held_ticks_.size())
    ++held_ticks_[static_cast<size_t>(nearest_pair_)];
  if (row.occluded) ++fig_.occluded_ticks;
  viewTruth(tcp, t);
  row.true_margin = occlusionMarginTruth(tcp, goal_top);
  fig_.min_occlusion_margin_px = std::min(fig_.min_occlusion_margin_px, row.true_margin);
  if (!fig_.goal_reached && (tcp - goal_top).norm() <= sc_.goal_tolerance) {
    fig_.goal_reached = true;
    fig_.time_to_goal_s = t;
  }
  row.goal_reached = fig_.goal_reached;
}

bool RunRecorder::hiddenTruth(const Eigen::Vector3d& cam, const Eigen::Vector3d& tcp,
                              const Eigen::Vector3d& goal_top, double t) {
  bool occluded = false;
  for (size_t i = 0; i < sc_.occluders.size(); ++i)
    if (sc_.occluders[i].blocks(cam, tcp, t) || sc_.occluders[i].blocks(cam, goal_top, t)) {
      ++*occluded_by_[i];
      occluded = true;
    }
  // The tool arm's own links: not the gripper's boxes against the TCP they carry, and none against the goal
  // while the TCP is within the grasp zone, where the gripper must cover it (the controller's rule).
  const bool grasping = (tcp - goal_top).norm() <= sc_.controller.grasp_zone;
  bool contact = false;
  for (size_t j = 0; j < tool_arm_.link_boxes.size(); ++j) {
    const LinkBox& box = tool_arm_.link_boxes[j];
    if (distanceToLink(model_, box, cam) < kCameraContact) contact = true;
    if ((!tool_arm_.carriesTcp(box) && linkBlocks(model_, box, cam, tcp)) ||
        (!grasping && linkBlocks(model_, box, cam, goal_top))) {
      ++*occluded_by_link_[j];
      occluded = true;
    }
  }
  if (contact) ++fig_.camera_link_contact_ticks;
  return occluded;
}

void RunRecorder::viewTruth(const Eigen::Vector3d& tcp, double t) {
  auto inView = [&](const Eigen::Vector3d& bP) {
    const CameraIntrinsics::Projection p = sc_.camera.project(model_.bMc().inverse() * bP, 0.0);
    return p.in_front && sc_.camera.contains(p.uv);
  };
  bool out_of_view = !inView(tcp);
  sc_.goal.topFaceAt(t, goal_face_);
  for (const auto& g : goal_face_)
    out_of_view = out_of_view || !inView(g);
  if (out_of_view) ++fig_.fov_exit_ticks;
  if (!out_of_view) all_in_view_once_ = true;
  if (out_of_view && !all_in_view_once_) ++fig_.fov_exit_ticks_start;
}

double RunRecorder::occlusionMarginTruth(const Eigen::Vector3d& tcp, const Eigen::Vector3d& goal_top) {
  double true_margin = INFINITY;
  for (size_t i = 1; i < box_vertices_.size(); ++i) {  // the occluders' vertices at t (placeBoxes)
    const std::vector<Eigen::Vector3d>& corners = box_vertices_[i];
    truth_.updatePositions(model_, sc_.camera, corners.data(), static_cast<int>(corners.size()));
    for (const Eigen::Vector3d& p : {tcp, goal_top}) {
      const CameraIntrinsics::Projection c =
          sc_.camera.project(model_.bMc().inverse() * p, truth_.minDepth());
      if (!c.in_front || truth_.hullSize() < 3) continue;
      double sd;
      truth_.contains(c.uv, &sd);
      true_margin = std::min(true_margin, sd);
    }
  }
  return true_margin;
}

TruthFigures RunRecorder::figures() const {
  TruthFigures f = fig_;
  for (size_t i = 0; i < held_ticks_.size(); ++i)
    if (held_ticks_[i] > 0) f.sliding_ticks_by_pair[held_names_[i]] = held_ticks_[i];
  return f;
}

}  // namespace clearview::app
