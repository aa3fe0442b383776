#include "servo/collision_constraint.h"

#include "servo/collision_geometry.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace clearview {
namespace {

/// Objects a tick can carry: the occluders and the goal.
constexpr int kMaxCollisionObjects = kMaxOccluders + 1;
/// minArmDistance() counts the two arms' links from this chain index on (the elbows'): nearer the body
/// they move little and stand close to each other by construction.
constexpr int kReleaseFromLink = 2;

}  // namespace

void CollisionObject::seal() {
  centre.setZero();
  for (int i = 0; i < count; ++i)
    centre += points[i];
  if (count > 0) centre /= count;
  radius = 0.0;
  box_min = box_max = count > 0 ? points[0] : Eigen::Vector3d::Zero();
  for (int i = 0; i < count; ++i) {
    radius = std::max(radius, (points[i] - centre).norm());
    box_min = box_min.cwiseMin(points[i]);
    box_max = box_max.cwiseMax(points[i]);
  }
}

void placeCapsules(const DualArmModel& model, ArmRole role, std::vector<PlacedCapsule>& out) {
  const ArmDescription& arm = model.description().arm(model.sideOf(role));
  for (size_t i = 0; i < arm.capsules.size(); ++i) {
    const CollisionCapsule& c = arm.capsules[i];
    const Eigen::Isometry3d& bMl = model.bMj(role, c.link);
    out.push_back({role, c.link, static_cast<int>(i), bMl * c.a, bMl * c.b, c.radius});
  }
}

void placeRobotCapsules(const DualArmModel& model, std::vector<PlacedCapsule>& out) {
  placeCapsules(model, ArmRole::camera, out);
  placeCapsules(model, ArmRole::tool, out);
  const std::vector<CollisionCapsule>& body = model.description().body_capsules;
  for (size_t i = 0; i < body.size(); ++i)
    out.push_back({ArmRole::camera, kBodyLink, static_cast<int>(i), body[i].a, body[i].b, body[i].radius});
}

std::string capsuleName(const DualArmModel& model, const PlacedCapsule& c) {
  if (c.onBody()) return "body." + model.description().body_capsules[static_cast<size_t>(c.index)].name;
  const ArmDescription& arm = model.description().arm(model.sideOf(c.role));
  return std::string(c.role == ArmRole::camera ? "camera_arm." : "tool_arm.") +
         arm.capsules[static_cast<size_t>(c.index)].name;
}

namespace {

/// The camera arm's capsule named "camera": the housing, which keeps camera_clearance from the tool arm and
/// camera_object_clearance from the objects.
bool isCameraHousing(const DualArmModel& model, const PlacedCapsule& x) {
  return !x.onBody() && x.role == ArmRole::camera &&
         model.description().arm(model.sideOf(ArmRole::camera)).capsules[static_cast<size_t>(x.index)].name ==
             "camera";
}

}  // namespace

std::vector<SelfPair> selfPairs(const DualArmModel& model, const CollisionConfig& config) {
  std::vector<PlacedCapsule> c;
  placeRobotCapsules(model, c);
  std::vector<SelfPair> pairs;
  const int n = static_cast<int>(c.size());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const PlacedCapsule &a = c[i], &b = c[j];
      bool guarded = false;
      if (a.onBody() && b.onBody())
        guarded = false;
      else if (a.onBody() || b.onBody())
        guarded = (a.onBody() ? b : a).link >= config.body_pairs_from_link;
      else if (a.role == b.role)
        guarded = std::abs(a.link - b.link) >= 2;
      else
        guarded = a.link >= config.arm_pairs_from_link && b.link >= config.arm_pairs_from_link;
      if (!guarded) continue;
      const bool two_arms = !a.onBody() && !b.onBody() && a.role != b.role;
      const double security = !two_arms ? config.self_security
                              : isCameraHousing(model, a) || isCameraHousing(model, b)
                                  ? std::max(config.camera_clearance, config.security)
                                  : config.security;
      pairs.push_back({i, j, security});
    }
  return pairs;
}

CollisionConstraint::CollisionConstraint(std::string name, const DualArmModel* model,
                                         const CollisionConfig& config, double dt)
    : Constraint(std::move(name)), model_(model), config_(config), dt_(dt) {
  if (!(config.security >= 0) || !(config.influence > config.security))
    throw std::invalid_argument(
        "collision constraint: the influence distance must exceed the security distance");
  if (!(config.camera_clearance >= 0) || !(config.influence > config.camera_clearance) ||
      !(config.camera_object_clearance >= 0) || !(config.influence > config.camera_object_clearance) ||
      !(config.self_security >= 0) || !(config.influence > config.self_security))
    throw std::invalid_argument(
        "collision constraint: the influence distance must exceed the camera's clearances (from the tool arm "
        "and from the objects) and the self security");
  if (!(config.damping > 0))
    throw std::invalid_argument("collision constraint: the damping must be positive");
  if (config.release_from_clearance &&
      !(config.release_margin >= 0 && config.release_margin < config.release_distance - config.security))
    throw std::invalid_argument(
        "collision constraint: collision_release_margin (" + std::to_string(config.release_margin) +
        " m) must lie in [0, collision_release_distance - collision_security) = [0, " +
        std::to_string(config.release_distance - config.security) + ")");
  capsules_.reserve(2 * kMaxArmCapsules + kMaxBodyCapsules);
  placeRobotCapsules(*model, capsules_);  // placed again by update(); here for the list
  const int n = static_cast<int>(capsules_.size());
  auto add = [&](CollisionPairKind kind, int first, int second, double security) {
    CollisionPairState p;
    p.kind = kind;
    p.first = first;
    p.second = second;
    p.security = security;
    pairs_.push_back(p);
  };
  // The tool arm against the world first: rowsOf("tool_contact"). The body stands on the table and no
  // object can be inside it (scenario loading): it has no pairs with either.
  for (ArmRole role : {ArmRole::tool, ArmRole::camera}) {
    for (int i = 0; i < n; ++i) {
      if (capsules_[i].onBody() || capsules_[i].role != role) continue;
      if (std::isfinite(config.table_height)) add(CollisionPairKind::table, i, 0, config.security);
      const double object_security = isCameraHousing(*model, capsules_[i])
                                         ? std::max(config.camera_object_clearance, config.security)
                                         : config.security;
      for (int k = 0; k < kMaxCollisionObjects; ++k)
        add(CollisionPairKind::object, i, k, object_security);
    }
    if (role == ArmRole::tool) tool_contact_pairs_ = static_cast<int>(pairs_.size());
  }
  for (const SelfPair& p : selfPairs(*model, config))
    add(CollisionPairKind::arms, p.first, p.second, p.security);
  xi_.assign(pairs_.size(), 0.0);
  span_.assign(pairs_.size(), 0.0);
}

double CollisionConstraint::armReach(size_t k, double d, double previous) {
  const double security = pairs_[k].security;
  if (span_[k] > 0.0) return security + span_[k];
  double span = config_.influence - security;
  if (config_.arm_braking > 0.0 && std::isfinite(previous) && previous > d) {
    const double v = (previous - d) / dt_;
    span = std::clamp(v * v / config_.arm_braking, span, std::max(span, config_.arm_reach_max - security));
  }
  if (d < security + span) span_[k] = span;  // entering
  return security + span;
}

void CollisionConstraint::setObjects(const CollisionObject* objects, int count) {
  objects_ = objects;
  object_count_ = std::min(count, kMaxCollisionObjects);
}

void CollisionConstraint::update() {
  capsules_.clear();  // keeps its capacity
  placeRobotCapsules(*model_, capsules_);
}

RowRange CollisionConstraint::rowsOf(std::string_view part) const {
  if (part == "tool_contact") return {0, tool_contact_rows_};
  return {};
}

double CollisionConstraint::apply(QpProblem& problem) {
  min_arm_ = min_arm_clearance_ = min_object_ = INFINITY;
  tool_contact_rows_ = 0;
  const int first_row = problem.rows();
  double smallest = INFINITY;
  for (size_t k = 0; k < pairs_.size(); ++k) {
    CollisionPairState& pair = pairs_[k];
    evaluate(problem, pair);
    if (pair.row >= 0) pair.row -= first_row;
    if (static_cast<int>(k) < tool_contact_pairs_ && pair.row >= 0) tool_contact_rows_ = pair.row + 1;
    if (!std::isfinite(pair.distance)) continue;  // no check this tick (evaluate() reset its damping)
    if (pair.kind == CollisionPairKind::arms) {
      const PlacedCapsule &a = capsules_[pair.first], &b = capsules_[pair.second];
      if (!a.onBody() && !b.onBody() && a.role != b.role) {
        // The two arms. The image release (ServoContext::imageRelease) reads this: only the links that
        // move with the camera and the tool count (the shoulders stand 4.5 cm apart for ever, and with
        // them in, the image tasks were released all the time and S_A stalled).
        if (a.link >= kReleaseFromLink && b.link >= kReleaseFromLink) {
          min_arm_ = std::min(min_arm_, pair.distance);
          min_arm_clearance_ = std::min(min_arm_clearance_, pair.distance - pair.security);
        }
      }
    } else
      min_object_ = std::min(min_object_, pair.distance);
    smallest = std::min(smallest, pair.distance - pair.security);
  }
  return smallest;
}

void CollisionConstraint::evaluate(QpProblem& problem, CollisionPairState& pair) {
  const double previous = pair.distance;
  pair.distance = INFINITY;
  pair.row = -1;
  const PlacedCapsule& a = capsules_[pair.first];
  const double reach = config_.influence;
  const size_t k = static_cast<size_t>(&pair - pairs_.data());
  auto leave = [&] {
    xi_[k] = 0.0;
    span_[k] = 0.0;
  };
  switch (pair.kind) {
    case CollisionPairKind::table: {
      // The lower end of the axis (the middle when level within a micrometre: the witness does not jump).
      const double za = a.a.z(), zb = a.b.z();
      const Eigen::Vector3d p = std::abs(za - zb) < 1e-6 ? 0.5 * (a.a + a.b) : (za < zb ? a.a : a.b);
      const double d = p.z() - a.radius - config_.table_height;
      pair.distance = std::max(d, 0.0);
      if (d >= reach) return leave();
      const Eigen::Vector3d on_table(p.x(), p.y(), config_.table_height);
      appendPair(problem, pair, p - a.radius * Eigen::Vector3d::UnitZ(), a, on_table, nullptr,
                 Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), d);
      return;
    }
    case CollisionPairKind::object: {
      if (pair.second >= object_count_) return leave();
      const CollisionObject& o = objects_[pair.second];
      if (o.count < 1) return leave();
      if (o.goal && a.role == ArmRole::tool && a.link == kArmDof - 1) return leave();  // grasping
      // Bounding-sphere and bounding-box culls before GJK (the gap between the axis's box and the object's
      // is no longer than the distance between them: a long box's sphere reaches far beyond its ends).
      const Eigen::Vector3d c = a.a + closestOnSegment(a.a, a.b, o.centre) * (a.b - a.a);
      const double margin = reach + o.inflation + a.radius;
      if ((c - o.centre).norm() - o.radius >= margin) return leave();
      const Eigen::Vector3d gap = (o.box_min - a.a.cwiseMax(a.b)).cwiseMax(a.a.cwiseMin(a.b) - o.box_max);
      if (gap.cwiseMax(0.0).norm() >= margin) return leave();
      const Eigen::Vector3d axis[2] = {a.a, a.b};
      bool overlap = false;
      const ClosestPoints cp = convexDistance(axis, 2, o.points.data(), o.count, &overlap);
      Eigen::Vector3d n;
      if (!overlap && cp.distance > 1e-9)
        n = (cp.a - cp.b) / cp.distance;
      else  // the axis inside the hull: push out from its centre (the constraint is violated already)
        n = (cp.a - o.centre).normalized();
      const double d = cp.distance - a.radius - o.inflation;
      pair.distance = std::max(d, 0.0);
      if (d >= reach) return leave();
      appendPair(problem, pair, cp.a - a.radius * n, a, cp.b + o.inflation * n, nullptr, o.velocity, n, d);
      return;
    }
    case CollisionPairKind::arms: {
      const PlacedCapsule& b = capsules_[pair.second];
      const ClosestPoints cp = segmentSegment(a.a, a.b, b.a, b.b);
      const double d = cp.distance - a.radius - b.radius;
      pair.distance = std::max(d, 0.0);
      if (d >= armReach(k, d, previous)) return leave();
      Eigen::Vector3d n;
      if (cp.distance > 1e-9)
        n = (cp.a - cp.b) / cp.distance;
      else  // crossing axes: apart along their common normal
        n = (a.b - a.a).cross(b.b - b.a).normalized();
      if (!n.allFinite()) n = Eigen::Vector3d::UnitZ();
      appendPair(problem, pair, cp.a - a.radius * n, a, cp.b + b.radius * n, &b, Eigen::Vector3d::Zero(), n,
                 d);
      return;
    }
  }
}

void CollisionConstraint::appendPair(QpProblem& problem, CollisionPairState& pair, const Eigen::Vector3d& pa,
                                     const PlacedCapsule& a, const Eigen::Vector3d& pb,
                                     const PlacedCapsule* b, const Eigen::Vector3d& b_velocity,
                                     const Eigen::Vector3d& n, double d) {
  // d's rate and acceleration along the normal n (from b to a), with the witness points held on their
  // bodies: d_dot = n^T (v_a - v_b), d_ddot = n^T (J_a qdd + a_a - J_b qdd - a_b) (the rotation of n and the
  // sliding of the witness points are second order near a face and neglected, as in Tasks).
  QpRow row = QpRow::Zero();
  double rate = 0.0, drift = 0.0;
  auto add = [&](const PlacedCapsule& body, const Eigen::Vector3d& p, double sign) {
    if (body.onBody()) return;  // the torso does not move
    const ArmKinematics& arm = model_->arm(body.role);
    const ArmFrames& frames = model_->frames(body.role);
    const ArmVector qd = model_->qd().segment<kArmDof>(offsetOf(body.role));
    ArmJacobian J;
    arm.jacobian(frames, p, J, body.link);
    const Eigen::Matrix<double, 1, kArmDof> nJ = n.transpose() * J.topRows<3>();
    row.segment<kArmDof>(offsetOf(body.role)) += sign * nJ;
    rate += sign * nJ.dot(qd);
    drift += sign * n.dot(arm.drift(frames, p, body.link).head<3>());
  };
  add(a, pa, 1.0);
  if (b) add(*b, pb, -1.0);
  rate -= n.dot(b_velocity);

  const size_t k = static_cast<size_t>(&pair - pairs_.data());
  const double span = span_[k] > 0.0 ? span_[k] : config_.influence - pair.security;
  if (xi_[k] <= 0.0) {
    // Entering: automatic damping when it approaches faster than the damper allows here (the bound then
    // starts at the pair's own rate less the offset's share). A pair already within d_s keeps xi: its bound
    // asks it apart at xi (d_s - d) / (d_i - d_s).
    xi_[k] = config_.damping;
    const double room = d - pair.security;
    if (room > 0.0 && -rate > config_.damping * room / span)
      xi_[k] = -rate * span / room + config_.damping_offset;
  }
  const double bound = -xi_[k] * (d - pair.security) / span;
  pair.row = problem.rows();
  pair.pa = pa;
  pair.pb = pb;
  pair.normal = n;
  pair.rate = rate;
  pair.drift = drift;
  // A row never asks more than the joints can give. The joint-limit constraint comes first in every recipe,
  // so the problem already holds the acceleration bounds, and the most E qdd can reach within them is
  // sum_i max(E_i l_i, E_i u_i). A damper asking more (a pair a fast joint drives in faster than it can stop
  // in one tick: the camera arm's wrist and gripper, always within d_i of each other, while S_O swings the
  // wrist at 3 rad/s) made the QP infeasible and SafeQpSolve relax the row to the braking acceleration;
  // asking for what the joints can give, less a margin, is the strongest braking there is and keeps the
  // row feasible with the bounds (the other rows and the tasks are still served).
  double g = (bound - rate) / dt_ - drift;
  double reachable = 0.0;
  for (int i = 0; i < kDof; ++i) {
    if (row[i] == 0.0) continue;
    const double lo = problem.lower[i], hi = problem.upper[i];
    if (!std::isfinite(lo) || !std::isfinite(hi)) {
      reachable = INFINITY;
      break;
    }
    reachable += std::max(row[i] * lo, row[i] * hi);
  }
  constexpr double kReachableMargin = 0.1;  // of what the bounds allow: the solver's tolerance and rounding
  if (std::isfinite(reachable)) g = std::min(g, reachable - kReachableMargin * std::abs(reachable));
  problem.appendRow(row, g);
}

std::string CollisionConstraint::describeRow(int row) const {
  for (const CollisionPairState& pair : pairs_)
    if (pair.row == row) return describe(pair);
  return Constraint::describeRow(row);
}

std::string CollisionConstraint::describe(const CollisionPairState& pair) const {
  auto name = [&](const PlacedCapsule& c) { return capsuleName(*model_, c); };
  std::string text = name(capsules_[pair.first]) + "-";
  switch (pair.kind) {
    case CollisionPairKind::arms:
      return text + name(capsules_[pair.second]);
    case CollisionPairKind::table:
      return text + "table";
    case CollisionPairKind::object:
      if (pair.second == object_count_ - 1) return text + "goal";
      return text + occluderSection(pair.second);
  }
  return text;
}

}  // namespace clearview
