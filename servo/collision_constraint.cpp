#include "servo/collision_constraint.h"

#include "servo/collision_geometry.h"
#include "servo/convex_hull.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace clearview {
namespace {

/// Objects a tick can carry: the occluders and the goal.
constexpr int kMaxCollisionObjects = kMaxOccluders + 1;

}  // namespace

void CollisionObject::seal() {
  centre.setZero();
  for (int i = 0; i < count; ++i)
    centre += points[i];
  if (count > 0) centre /= count;
  radius = 0.0;
  for (int i = 0; i < count; ++i)
    radius = std::max(radius, (points[i] - centre).norm());
}

void placeCapsules(const DualArmModel& model, ArmRole role, std::vector<PlacedCapsule>& out) {
  const ArmDescription& arm = model.description().arm(model.sideOf(role));
  for (size_t i = 0; i < arm.capsules.size(); ++i) {
    const CollisionCapsule& c = arm.capsules[i];
    const Eigen::Isometry3d& bMl = model.bMj(role, c.link);
    out.push_back({role, c.link, static_cast<int>(i), bMl * c.a, bMl * c.b, c.radius});
  }
}

CollisionConstraint::CollisionConstraint(std::string name, const DualArmModel* model,
                                         const CollisionConfig& config, double dt)
    : Constraint(std::move(name)), model_(model), config_(config), dt_(dt) {
  if (!(config.security >= 0) || !(config.influence > config.security))
    throw std::invalid_argument(
        "collision constraint: the influence distance must exceed the security distance");
  if (!(config.damping > 0))
    throw std::invalid_argument("collision constraint: the damping must be positive");
  capsules_.reserve(2 * kMaxArmCapsules);
  for (ArmRole role : {ArmRole::camera, ArmRole::tool}) {  // placed by update(), here only listed
    const ArmDescription& arm = model->description().arm(model->sideOf(role));
    for (size_t i = 0; i < arm.capsules.size(); ++i)
      capsules_.push_back({role, arm.capsules[i].link, static_cast<int>(i), Eigen::Vector3d::Zero(),
                           Eigen::Vector3d::Zero(), arm.capsules[i].radius});
  }
  const int n = static_cast<int>(capsules_.size());
  auto add = [&](CollisionPairKind kind, int first, int second) { pairs_.push_back({kind, first, second}); };
  // The tool arm against the world first: rowsOf("tool_contact").
  for (int i = 0; i < n; ++i) {
    if (capsules_[i].role != ArmRole::tool) continue;
    if (std::isfinite(config.table_height)) add(CollisionPairKind::table, i, 0);
    for (int k = 0; k < kMaxCollisionObjects; ++k)
      add(CollisionPairKind::object, i, k);
  }
  tool_contact_pairs_ = static_cast<int>(pairs_.size());
  for (int i = 0; i < n; ++i) {
    if (capsules_[i].role != ArmRole::camera) continue;
    if (std::isfinite(config.table_height)) add(CollisionPairKind::table, i, 0);
    for (int k = 0; k < kMaxCollisionObjects; ++k)
      add(CollisionPairKind::object, i, k);
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (capsules_[i].role == ArmRole::camera && capsules_[j].role == ArmRole::tool &&
          capsules_[i].link >= config.arm_pairs_from_link && capsules_[j].link >= config.arm_pairs_from_link)
        add(CollisionPairKind::arms, i, j);
  xi_.assign(pairs_.size(), 0.0);
  span_.assign(pairs_.size(), 0.0);
}

double CollisionConstraint::armReach(size_t k, double d, double previous) const {
  if (span_[k] > 0.0) return config_.security + span_[k];
  double span = config_.influence - config_.security;
  if (config_.arm_braking > 0.0 && std::isfinite(previous) && previous > d) {
    const double v = (previous - d) / dt_;
    span = std::clamp(v * v / config_.arm_braking, span,
                      std::max(span, config_.arm_reach_max - config_.security));
  }
  if (d < config_.security + span) span_[k] = span;  // entering
  return config_.security + span;
}

void CollisionConstraint::setObjects(const CollisionObject* objects, int count) {
  objects_ = objects;
  object_count_ = std::min(count, kMaxCollisionObjects);
}

void CollisionConstraint::update() {
  capsules_.clear();  // keeps its capacity
  placeCapsules(*model_, ArmRole::camera, capsules_);
  placeCapsules(*model_, ArmRole::tool, capsules_);
}

RowRange CollisionConstraint::rowsOf(std::string_view part) const {
  if (part == "tool_contact") return {0, tool_contact_rows_};
  return {};
}

double CollisionConstraint::apply(QpProblem& problem) const {
  min_arm_ = min_object_ = INFINITY;
  tool_contact_rows_ = 0;
  const int first_row = problem.rows();
  double smallest = INFINITY;
  for (size_t k = 0; k < pairs_.size(); ++k) {
    CollisionPairState& pair = pairs_[k];
    evaluate(problem, pair);
    if (pair.row >= 0) pair.row -= first_row;
    if (static_cast<int>(k) < tool_contact_pairs_ && pair.row >= 0) tool_contact_rows_ = pair.row + 1;
    if (!std::isfinite(pair.distance)) continue;  // no check this tick (evaluate() reset its damping)
    if (pair.kind == CollisionPairKind::arms)
      min_arm_ = std::min(min_arm_, pair.distance);
    else
      min_object_ = std::min(min_object_, pair.distance);
    smallest = std::min(smallest, pair.distance - config_.security);
  }
  return smallest;
}

void CollisionConstraint::evaluate(QpProblem& problem, CollisionPairState& pair) const {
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
      // Bounding-sphere cull before GJK.
      const Eigen::Vector3d c = a.a + closestOnSegment(a.a, a.b, o.centre) * (a.b - a.a);
      if ((c - o.centre).norm() - o.radius - a.radius >= reach) return leave();
      const Eigen::Vector3d axis[2] = {a.a, a.b};
      bool overlap = false;
      const ClosestPoints cp = convexDistance(axis, 2, o.points.data(), o.count, &overlap);
      Eigen::Vector3d n;
      if (!overlap && cp.distance > 1e-9)
        n = (cp.a - cp.b) / cp.distance;
      else  // the axis inside the hull: push out from its centre (the constraint is violated already)
        n = (cp.a - o.centre).normalized();
      const double d = cp.distance - a.radius;
      pair.distance = std::max(d, 0.0);
      if (d >= reach) return leave();
      appendPair(problem, pair, cp.a - a.radius * n, a, cp.b, nullptr, o.velocity, n, d);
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
                                     const Eigen::Vector3d& n, double d) const {
  // d's rate and acceleration along the normal n (from b to a), with the witness points held on their
  // bodies: d_dot = n^T (v_a - v_b), d_ddot = n^T (J_a qdd + a_a - J_b qdd - a_b) (the rotation of n and the
  // sliding of the witness points are second order near a face and neglected, as in Tasks).
  QpRow row = QpRow::Zero();
  double rate = 0.0, drift = 0.0;
  auto add = [&](const PlacedCapsule& body, const Eigen::Vector3d& p, double sign) {
    const ArmKinematics& arm = model_->arm(body.role);
    const ArmFrames& frames = model_->frames(body.role);
    const ArmVector qd = model_->qd().segment<kArmDof>(offsetOf(body.role));
    ArmJacobian J;
    arm.jacobian(frames, p, J, body.link);
    const Eigen::Matrix<double, 1, kArmDof> nJ = n.transpose() * J.topRows<3>();
    row.segment<kArmDof>(offsetOf(body.role)) += sign * nJ;
    rate += sign * nJ.dot(qd);
    drift += sign * n.dot(arm.drift(frames, qd, p, body.link).head<3>());
  };
  add(a, pa, 1.0);
  if (b) add(*b, pb, -1.0);
  rate -= n.dot(b_velocity);

  const size_t k = static_cast<size_t>(&pair - pairs_.data());
  const double span = span_[k] > 0.0 ? span_[k] : config_.influence - config_.security;
  if (xi_[k] <= 0.0) {
    // Entering: automatic damping when it approaches faster than the damper allows here (the bound then
    // starts at the pair's own rate less the offset's share). A pair already within d_s keeps xi: its bound
    // asks it apart at xi (d_s - d) / (d_i - d_s).
    xi_[k] = config_.damping;
    const double room = d - config_.security;
    if (room > 0.0 && -rate > config_.damping * room / span)
      xi_[k] = -rate * span / room + config_.damping_offset;
  }
  const double bound = -xi_[k] * (d - config_.security) / span;
  pair.row = problem.rows();
  pair.pa = pa;
  pair.pb = pb;
  pair.normal = n;
  pair.rate = rate;
  pair.drift = drift;
  problem.appendRow(row, (bound - rate) / dt_ - drift);
}

std::string CollisionConstraint::describe(const CollisionPairState& pair) const {
  auto name = [&](const PlacedCapsule& c) {
    const ArmDescription& arm = model_->description().arm(model_->sideOf(c.role));
    return std::string(c.role == ArmRole::camera ? "camera_arm." : "tool_arm.") + arm.capsules[c.index].name;
  };
  std::string text = name(capsules_[pair.first]) + "-";
  switch (pair.kind) {
    case CollisionPairKind::arms:
      return text + name(capsules_[pair.second]);
    case CollisionPairKind::table:
      return text + "table";
    case CollisionPairKind::object:
      if (pair.second == object_count_ - 1) return text + "goal";
      return text +
             (pair.second == 0 ? std::string("occluder") : "occluder" + std::to_string(pair.second + 1));
  }
  return text;
}

Eigen::Vector3d CollisionConstraint::slideAround(const Eigen::Vector3d& v) const {
  const double speed = v.norm();
  if (!(speed > 1e-6)) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d u = v / speed;
  // A basis of the plane across the commanded motion.
  const Eigen::Vector3d e1 = u.unitOrthogonal(), e2 = u.cross(e1);
  Eigen::Vector3d best = Eigen::Vector3d::Zero();
  double best_blocked = 0.0;
  for (int k = 0; k < tool_contact_pairs_; ++k) {
    const CollisionPairState& pair = pairs_[k];
    if (pair.row < 0 || pair.kind != CollisionPairKind::object || pair.second >= object_count_) continue;
    const double blocked = -v.dot(pair.normal);  // the commanded speed into the object
    if (blocked <= best_blocked) continue;
    const CollisionObject& o = objects_[pair.second];
    const PlacedCapsule& c = capsules_[pair.first];
    // The object and the capsule seen along the motion: they overlap there while the origin lies in the
    // difference set D = {object point - capsule point}; the shortest way out of the object's shadow is
    // to D's nearest boundary point (from inside), and straight away from D (from beside it).
    std::array<Eigen::Vector2d, 2 * kMaxOccluderVertices> flat;
    std::array<int, 2 * kMaxOccluderVertices + 1> hull;
    std::array<int, 2 * kMaxOccluderVertices> scratch;
    int m = 0;
    for (int i = 0; i < o.count; ++i)
      for (const Eigen::Vector3d& end : {c.a, c.b})
        flat[m++] = Eigen::Vector2d((o.points[i] - end).dot(e1), (o.points[i] - end).dot(e2));
    const int h = convexHull(flat.data(), m, hull.data(), scratch.data());
    if (h < 3) continue;
    bool inside = true;
    double nearest = INFINITY;
    Eigen::Vector2d q = Eigen::Vector2d::Zero();
    for (int i = 0; i < h; ++i) {
      const Eigen::Vector2d a = flat[hull[i]], ab = flat[hull[(i + 1) % h]] - a;
      if (ab.x() * (-a.y()) - ab.y() * (-a.x()) < 0.0) inside = false;  // the origin right of a CCW edge
      const double s = ab.squaredNorm() > 0 ? std::clamp(-a.dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
      const Eigen::Vector2d point = a + s * ab;
      if (point.norm() < nearest) {
        nearest = point.norm();
        q = point;
      }
    }
    Eigen::Vector2d dir = inside ? q : Eigen::Vector2d(-q);
    if (dir.norm() < 1e-6) {  // on the outline: along the normal's part across the motion
      const Eigen::Vector3d across = pair.normal - pair.normal.dot(u) * u;
      dir = Eigen::Vector2d(across.dot(e1), across.dot(e2));
      if (dir.norm() < 1e-9) continue;
    }
    dir.normalize();
    // Blended in over the influence distance: nothing at d_i, the whole blocked speed at d_s.
    const double w =
        std::clamp((config_.influence - pair.distance) / (config_.influence - config_.security), 0.0, 1.0);
    best_blocked = blocked;
    best = w * blocked * (dir.x() * e1 + dir.y() * e2);
  }
  return best;
}

}  // namespace clearview
