#include "servo/collision_constraint.h"

#include "servo/collision_geometry.h"
#include "servo/convex_hull.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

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

std::vector<SelfPair> selfPairs(const DualArmModel& model, const CollisionConfig& config) {
  std::vector<PlacedCapsule> c;
  placeRobotCapsules(model, c);
  auto isCamera = [&](const PlacedCapsule& x) {
    return !x.onBody() && x.role == ArmRole::camera &&
           model.description()
                   .arm(model.sideOf(ArmRole::camera))
                   .capsules[static_cast<size_t>(x.index)]
                   .name == "camera";
  };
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
                              : isCamera(a) || isCamera(b)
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
      !(config.self_security >= 0) || !(config.influence > config.self_security))
    throw std::invalid_argument(
        "collision constraint: the influence distance must exceed the camera's clearance and the self "
        "security");
  if (!(config.damping > 0))
    throw std::invalid_argument("collision constraint: the damping must be positive");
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
      for (int k = 0; k < kMaxCollisionObjects; ++k)
        add(CollisionPairKind::object, i, k, config.security);
    }
    if (role == ArmRole::tool) tool_contact_pairs_ = static_cast<int>(pairs_.size());
  }
  for (const SelfPair& p : selfPairs(*model, config))
    add(CollisionPairKind::arms, p.first, p.second, p.security);
  xi_.assign(pairs_.size(), 0.0);
  span_.assign(pairs_.size(), 0.0);
}

double CollisionConstraint::armReach(size_t k, double d, double previous) const {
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
    if (pair.kind == CollisionPairKind::arms) {
      const PlacedCapsule &a = capsules_[pair.first], &b = capsules_[pair.second];
      if (!a.onBody() && !b.onBody() && a.role != b.role) {
        // The two arms. The image release (ServoContext::imageRelease) reads this: only the links that
        // move with the camera and the tool count (the shoulders stand 4.5 cm apart for ever, and with
        // them in, the image tasks were released all the time and S_A stalled).
        if (a.link >= kReleaseFromLink && b.link >= kReleaseFromLink)
          min_arm_ = std::min(min_arm_, pair.distance);
      }
    } else
      min_object_ = std::min(min_object_, pair.distance);
    smallest = std::min(smallest, pair.distance - pair.security);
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
                                     const Eigen::Vector3d& n, double d) const {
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
      return text +
             (pair.second == 0 ? std::string("occluder") : "occluder" + std::to_string(pair.second + 1));
  }
  return text;
}

namespace {

/// An object's shadow as a tool-arm capsule sees it along the push: the 2D hull (CCW) of the difference set
/// D = {object point - capsule axis point} in the plane across the push, and the clearance the capsule needs
/// from it (its radius plus d_s). The capsule overlaps the object along the push while the origin lies in D,
/// and comes within the clearance while it lies in D inflated by it.
struct Shadow {
  std::array<Eigen::Vector2d, 2 * kMaxOccluderVertices> p;
  int n = 0;
  double clearance = 0.0;
  int object = -1;
};
constexpr int kMaxShadows = 16;
/// The tool arm's capsules from this chain link on (the forearm's) move with the way round; those nearer
/// the shoulder barely do.
constexpr int kSlideCheckedFromLink = 3;
/// A way round longer than this (m, across the push) is no way: the slide assists locally and does not
/// send the tool across the table around a wall (the longest way the shipped scenes take is 0.19 m).
constexpr double kSlideReachMax = 0.3;

/// Signed distance from x to a CCW convex polygon (negative inside), and the nearest boundary point.
double signedDistance(const Shadow& s, const Eigen::Vector2d& x, Eigen::Vector2d* nearest_point = nullptr) {
  bool inside = true;
  double nearest = INFINITY;
  for (int i = 0; i < s.n; ++i) {
    const Eigen::Vector2d a = s.p[i], ab = s.p[(i + 1) % s.n] - a;
    const Eigen::Vector2d ax = x - a;
    if (ab.x() * ax.y() - ab.y() * ax.x() < 0.0) inside = false;  // x right of a CCW edge
    const double t = ab.squaredNorm() > 0 ? std::clamp(ax.dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
    const double d = (ax - t * ab).norm();
    if (d < nearest) {
      nearest = d;
      if (nearest_point) *nearest_point = a + t * ab;
    }
  }
  return inside ? -nearest : nearest;
}

}  // namespace

Eigen::Vector3d CollisionConstraint::slideAround(const Eigen::Vector3d& v, bool* no_way,
                                                 SlideMemory* memory) const {
  if (no_way) *no_way = false;
  SlideMemory forgotten;
  SlideMemory& kept = memory ? *memory : forgotten;
  const int kept_object = kept.object;
  kept.object = -1;  // set again below when a way is taken
  const double speed = v.norm();
  if (!(speed > 1e-6)) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d u = v / speed;
  // A basis of the plane across the commanded motion.
  const Eigen::Vector3d e1 = u.unitOrthogonal(), e2 = u.cross(e1);
  // The tool's contacts with objects (rows at the last apply()); the one the push goes into fastest is the
  // one to get around.
  std::array<int, kMaxShadows> contacts;
  int contact_count = 0, blocking_pair = -1;
  double blocked = 0.0;
  for (int k = 0; k < tool_contact_pairs_ && contact_count < kMaxShadows; ++k) {
    const CollisionPairState& pair = pairs_[k];
    if (pair.row < 0 || pair.kind != CollisionPairKind::object || pair.second >= object_count_) continue;
    contacts[contact_count++] = k;
    const double into = -v.dot(pair.normal);  // the commanded speed into the object
    if (into > blocked) {
      blocked = into;
      blocking_pair = k;
    }
  }
  if (blocking_pair < 0) return Eigen::Vector3d::Zero();
  const CollisionPairState& blocking = pairs_[blocking_pair];

  // Shadows are made only as far as they are needed (each is a hull; the slide runs every tick).
  auto makeShadow = [&](const CollisionPairState& pair, Shadow& s) {
    const CollisionObject& o = objects_[pair.second];
    const PlacedCapsule& c = capsules_[pair.first];
    std::array<Eigen::Vector2d, 2 * kMaxOccluderVertices> flat;
    std::array<int, 2 * kMaxOccluderVertices + 1> hull;
    std::array<int, 2 * kMaxOccluderVertices> scratch;
    int m = 0;
    for (int i = 0; i < o.count; ++i)
      for (const Eigen::Vector3d& end : {c.a, c.b})
        flat[m++] = Eigen::Vector2d((o.points[i] - end).dot(e1), (o.points[i] - end).dot(e2));
    s.n = convexHull(flat.data(), m, hull.data(), scratch.data());
    for (int i = 0; i < s.n; ++i)
      s.p[i] = flat[hull[i]];
    s.clearance = c.radius + config_.security + o.inflation;
    s.object = pair.second;
    return s.n >= 3;
  };
  std::array<Shadow, kMaxShadows> shadows;
  int count = 0;
  if (!makeShadow(blocking, shadows[count])) return Eigen::Vector3d::Zero();
  const Shadow& own = shadows[count++];

  // The way round the blocking object alone: from inside its shadow to the nearest boundary point, from
  // beside it straight away (the damper rows then hold the clearance along the surface).
  Eigen::Vector2d q = Eigen::Vector2d::Zero();
  const double sd = signedDistance(own, Eigen::Vector2d::Zero(), &q);
  Eigen::Vector2d dir = sd < 0 ? q : Eigen::Vector2d(-q);
  if (dir.norm() < 1e-6) {  // on the outline: along the normal's part across the motion
    const Eigen::Vector3d across = blocking.normal - blocking.normal.dot(u) * u;
    dir = Eigen::Vector2d(across.dot(e1), across.dot(e2));
    if (dir.norm() < 1e-9) return Eigen::Vector3d::Zero();
  }
  dir.normalize();

  // That way can lead straight into another object (two boxes closer than the gripper's width plus 2 d_s:
  // the tool wedged in the gap). Then the objects are one obstacle: the way is the shortest one out of
  // every shadow, each inflated by its capsule's clearance. Only then: taken always, the inflated shadows
  // of the upper links (the wrist's reaches 5 cm beyond the box on each side) offer two ways of about the
  // same length either side of a box, and the arm stalled between them (reach-behind-occluder).
  for (int i = 0; i < contact_count; ++i)
    if (pairs_[contacts[i]].second != blocking.second && makeShadow(pairs_[contacts[i]], shadows[count]))
      ++count;
  // The way must not lead into the table either: the tool arm's capsules beyond the elbow, moved by the
  // way's displacement, keep d_s from it (or stay no nearer than now where they already are nearer). The
  // camera arm is no obstacle of the way: it moves, and it gives way (the arms' dampers hold d_s between
  // them, the image release frees the camera's tasks). Judged where the camera arm stood that tick
  // (CollisionConfig::slide_camera, now an ablation), a way was taken and dropped as the camera moved, two
  // ways in turn, and the tool stood held off the box for 23 s (cluttered case 16); on the cluttered
  // family success went from 86.6 to 95.5 % without it, with no collision (docs/collision.md).
  auto bodyClear = [&](const Eigen::Vector2d& x) {
    const Eigen::Vector3d X = x.x() * e1 + x.y() * e2;
    for (const PlacedCapsule& c : capsules_) {
      if (c.onBody() || c.role != ArmRole::tool || c.link < kSlideCheckedFromLink) continue;
      if (std::isfinite(config_.table_height)) {
        const double now = std::min(c.a.z(), c.b.z()) - c.radius - config_.table_height;
        if (now + X.z() < std::min(config_.security, now) - 1e-9) return false;
      }
      if (!config_.slide_camera) continue;
      for (const PlacedCapsule& o : capsules_) {
        if (o.onBody() || o.role != ArmRole::camera) continue;
        const double r = c.radius + o.radius;
        const double now = segmentSegment(c.a, c.b, o.a, o.b).distance - r;
        if (now > config_.influence + X.norm()) continue;  // far: the way cannot reach it
        const double then = segmentSegment(c.a + X, c.b + X, o.a, o.b).distance - r;
        if (then < std::min(config_.security, now) - 1e-9) return false;
      }
    }
    return true;
  };
  auto clearOf = [&](const Eigen::Vector2d& x, int from) {
    for (int j = from; j < count; ++j)
      if (signedDistance(shadows[j], x) < shadows[j].clearance - 1e-9) return false;
    return true;
  };
  const int others = count;
  const double reach = std::abs(sd) + own.clearance;  // out of the blocking shadow, inflated
  constexpr int kSamples = 8;
  bool into_another = false;
  for (int i = 1; i <= kSamples && !into_another; ++i) {
    const Eigen::Vector2d x = dir * (reach * i / kSamples);
    into_another = (others > 1 && !clearOf(x, 1)) || !bodyClear(x);
  }
  auto noWay = [&] {
    // No way round clear of the table and the other objects within reach: the rows stop
    // the tool at d_s, and the operator is told (ControlOutput::no_way_round).
    if (no_way) *no_way = true;
    return Eigen::Vector3d::Zero();
  };
  if (!into_another && reach > kSlideReachMax) return noWay();
  if (into_another) {
    // The blocking object's other capsules too.
    for (int i = 0; i < contact_count; ++i) {
      const CollisionPairState& pair = pairs_[contacts[i]];
      if (pair.second == blocking.second && &pair != &blocking && makeShadow(pair, shadows[count])) ++count;
    }
    // Candidates: on an inflated edge (the origin's foot on the edge moved out by the clearance) and on an
    // inflated corner (the corner's circle towards the origin); the shortest one clear of every shadow.
    std::array<Eigen::Vector2d, 4 * kMaxOccluderVertices * kMaxShadows> candidates;
    int n = 0;
    if (clearOf(Eigen::Vector2d::Zero(), 0)) count = 0;  // the push itself passes them all: no candidates
    bool found = count == 0;
    for (int i = 0; i < count; ++i) {
      const Shadow& s = shadows[i];
      for (int e = 0; e < s.n; ++e) {
        const Eigen::Vector2d a = s.p[e], ab = s.p[(e + 1) % s.n] - a;
        if (ab.squaredNorm() <= 0) continue;
        const Eigen::Vector2d out = Eigen::Vector2d(ab.y(), -ab.x()).normalized();  // outward for CCW
        const Eigen::Vector2d a_out = a + s.clearance * out;
        const double t = std::clamp(-a_out.dot(ab) / ab.squaredNorm(), 0.0, 1.0);
        candidates[n++] = a_out + t * ab;
        candidates[n++] = a.norm() > 1e-12 ? Eigen::Vector2d(a - s.clearance * a / a.norm())
                                           : Eigen::Vector2d(a + s.clearance * out);
      }
    }
    std::sort(
        candidates.begin(), candidates.begin() + n,
        [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.squaredNorm() < b.squaredNorm(); });
    for (int i = 0; i < n && candidates[i].norm() <= kSlideReachMax; ++i)  // sorted: shortest first
      if (candidates[i].norm() > 1e-9 && clearOf(candidates[i], 0) && bodyClear(candidates[i])) {
        dir = candidates[i].normalized();
        found = true;
        break;
      }
    if (!found) return noWay();
  }
  // The way taken last tick, while it still leads clear not much farther than this one. Both lengths are
  // measured alike: marched out along the way until the tool's capsules clear every shadow built here (the
  // shortest way's own length is its foot's distance, which a slanted edge makes shorter than the march).
  if (kept_object == blocking.second && config_.slide_keep > 0) {
    const Eigen::Vector2d last(kept.way.dot(e1), kept.way.dot(e2));
    if (last.norm() > 0.5) {  // the push turned by under 60 degrees since
      constexpr double kStep = 0.002;
      // The first step out of every inflated shadow. A step inside one by p cannot be followed by a clear
      // one nearer than p (a signed distance changes no faster than the point moves): the steps within p
      // are skipped, with the same answer as stepping through all (the march took a tenth of the tick).
      auto marchOut = [&](const Eigen::Vector2d& d, double longest) -> double {
        for (int i = 1; i * kStep <= longest + 1e-12;) {
          const double t = i * kStep;
          double inside = 0.0;  // the deepest penetration of an inflated shadow
          for (int j = 0; j < count; ++j)
            inside = std::max(inside, shadows[j].clearance - 1e-9 - signedDistance(shadows[j], t * d));
          if (inside <= 0.0) return t;
          i += std::max(1, static_cast<int>(std::ceil(inside / kStep)) - 1);
        }
        return INFINITY;
      };
      const Eigen::Vector2d d = last.normalized();
      const double shortest = std::min(marchOut(dir, kSlideReachMax), kSlideReachMax);
      const double along = marchOut(d, std::min(kSlideReachMax, config_.slide_keep * shortest));
      bool clear = std::isfinite(along);
      for (int i = 1; i <= kSamples && clear; ++i)
        clear = bodyClear(d * (along * i / kSamples));
      if (clear) dir = d;
    }
  }
  kept.object = blocking.second;
  kept.way = dir.x() * e1 + dir.y() * e2;
  // Blended in over the influence distance: nothing at d_i, the whole blocked speed at d_s.
  const double w =
      std::clamp((config_.influence - blocking.distance) / (config_.influence - config_.security), 0.0, 1.0);
  return w * blocked * (dir.x() * e1 + dir.y() * e2);
}

}  // namespace clearview
