#include "servo/slide_around.h"

#include "servo/collision_geometry.h"
#include "servo/convex_hull.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace clearview {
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
/// Points along a way at which it is checked clear.
constexpr int kSamples = 8;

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

/// One tick's search for the way round: the push's frame (u along it, e1 and e2 across), the tool's
/// contacts, the one that blocks the push most, and the shadows built so far.
class WaySearch {
 public:
  enum class Result { nothing, no_way, found };

  WaySearch(const CollisionConstraint& collision, const Eigen::Vector3d& v, const Eigen::Vector3d& u)
      : collision_(collision),
        config_(collision.config()),
        pairs_(collision.pairs()),
        capsules_(collision.capsules()),
        v_(v),
        u_(u),
        e1_(u.unitOrthogonal()),
        e2_(u.cross(e1_)) {}

  /// The tool's contacts with objects (rows at the last apply()); false when none blocks the push.
  bool findBlocking();
  /// The way round (dir, across the push) of the blocking object, or out of every shadow when that one
  /// leads into another object or the table.
  Result wayRound(Eigen::Vector2d& dir);
  /// The way taken last tick (base frame) instead of dir, while it still leads clear not much farther.
  void keepLastWay(const Eigen::Vector3d& last_way, Eigen::Vector2d& dir) const;

  int blockingObject() const { return pairs_[blocking_pair_].second; }
  /// The way's direction in the base frame.
  Eigen::Vector3d base(const Eigen::Vector2d& dir) const { return dir.x() * e1_ + dir.y() * e2_; }
  /// The velocity along the way: the blocked speed, blended in over the influence distance (nothing at
  /// d_i, all of it at d_s).
  Eigen::Vector3d blended(const Eigen::Vector2d& dir) const;
  /// The share of a pair's blocked speed the slide takes over at this distance: 0 at d_i, 1 at d_s.
  double blendWeight(double distance) const {
    return std::clamp((config_.influence - distance) / (config_.influence - config_.security), 0.0, 1.0);
  }

 private:
  bool makeShadow(const CollisionPairState& pair, Shadow& s) const;
  bool bodyClear(const Eigen::Vector2d& x) const;
  bool clearOf(const Eigen::Vector2d& x, int from) const;
  /// The shortest way out of every shadow, each inflated by its clearance, clear of the table too.
  bool wayOutOfAll(Eigen::Vector2d& dir);
  /// The first step out of every inflated shadow along d, up to `longest` (m; +inf: none).
  double marchOut(const Eigen::Vector2d& d, double longest) const;

  const CollisionConstraint& collision_;
  const CollisionConfig& config_;
  const std::vector<CollisionPairState>& pairs_;
  const std::vector<PlacedCapsule>& capsules_;
  const Eigen::Vector3d v_, u_, e1_, e2_;
  std::array<int, kMaxShadows> contacts_{};
  int contact_count_ = 0, blocking_pair_ = -1;
  double blocked_ = 0.0;  ///< the blocking pair's speed into its object
  std::array<Shadow, kMaxShadows> shadows_;
  int count_ = 0;
};

bool WaySearch::findBlocking() {
  // The object the push is blocked by most is the one to get around: each pair's speed into it, blended as
  // the slide blends it in (nothing at d_i, all of it at d_s). By the speed alone, a box 5 cm off that the
  // push heads for squarely won over the box the fingers were held at, and the way round the far one
  // cancelled the operator's push along the near one's face (cluttered case 76, held for 26 s). Of that
  // object's pairs, the one pushed into fastest gives the shadow, as it does with one object.
  int object = -1;
  double most = 0.0;
  for (int k = 0; k < collision_.toolContactPairs() && contact_count_ < kMaxShadows; ++k) {
    const CollisionPairState& pair = pairs_[k];
    if (pair.row < 0 || pair.kind != CollisionPairKind::object || pair.second >= collision_.objectCount())
      continue;
    contacts_[contact_count_++] = k;
    const double blocked = -v_.dot(pair.normal) * (config_.slide_fastest ? 1.0 : blendWeight(pair.distance));
    if (blocked > most) {
      most = blocked;
      object = pair.second;
    }
  }
  if (object < 0) return false;
  for (int i = 0; i < contact_count_; ++i) {
    const CollisionPairState& pair = pairs_[contacts_[i]];
    const double into = -v_.dot(pair.normal);  // the commanded speed into the object
    if (pair.second == object && into > blocked_) {
      blocked_ = into;
      blocking_pair_ = contacts_[i];
    }
  }
  return blocking_pair_ >= 0;
}

// Shadows are made only as far as they are needed (each is a hull; the slide runs every tick).
bool WaySearch::makeShadow(const CollisionPairState& pair, Shadow& s) const {
  const CollisionObject& o = collision_.objects()[pair.second];
  const PlacedCapsule& c = capsules_[pair.first];
  std::array<Eigen::Vector2d, 2 * kMaxOccluderVertices> flat;
  std::array<int, 2 * kMaxOccluderVertices + 1> hull;
  std::array<int, 2 * kMaxOccluderVertices> scratch;
  int m = 0;
  for (int i = 0; i < o.count; ++i)
    for (const Eigen::Vector3d& end : {c.a, c.b})
      flat[m++] = Eigen::Vector2d((o.points[i] - end).dot(e1_), (o.points[i] - end).dot(e2_));
  s.n = convexHull(flat.data(), m, hull.data(), scratch.data());
  for (int i = 0; i < s.n; ++i)
    s.p[i] = flat[hull[i]];
  s.clearance = c.radius + config_.security + o.inflation;
  s.object = pair.second;
  return s.n >= 3;
}

// The way must not lead into the table either: the tool arm's capsules beyond the elbow, moved by the
// way's displacement, keep d_s from it (or stay no nearer than now where they already are nearer). The
// camera arm is no obstacle of the way: it moves, and it gives way (the arms' dampers hold d_s between
// them, the image release frees the camera's tasks). CollisionConfig::slide_camera, an ablation, judges
// the way where the camera arm stands (docs/decisions.md, "The way round is judged without the camera
// arm").
bool WaySearch::bodyClear(const Eigen::Vector2d& x) const {
  const Eigen::Vector3d X = x.x() * e1_ + x.y() * e2_;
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
}

bool WaySearch::clearOf(const Eigen::Vector2d& x, int from) const {
  for (int j = from; j < count_; ++j)
    if (signedDistance(shadows_[j], x) < shadows_[j].clearance - 1e-9) return false;
  return true;
}

WaySearch::Result WaySearch::wayRound(Eigen::Vector2d& dir) {
  const CollisionPairState& blocking = pairs_[blocking_pair_];
  if (!makeShadow(blocking, shadows_[count_])) return Result::nothing;
  const Shadow& own = shadows_[count_++];

  // The way round the blocking object alone: from inside its shadow to the nearest boundary point, from
  // beside it straight away (the damper rows then hold the clearance along the surface).
  Eigen::Vector2d q = Eigen::Vector2d::Zero();
  const double sd = signedDistance(own, Eigen::Vector2d::Zero(), &q);
  dir = sd < 0 ? q : Eigen::Vector2d(-q);
  if (dir.norm() < 1e-6) {  // on the outline: along the normal's part across the motion
    const Eigen::Vector3d across = blocking.normal - blocking.normal.dot(u_) * u_;
    dir = Eigen::Vector2d(across.dot(e1_), across.dot(e2_));
    if (dir.norm() < 1e-9) return Result::nothing;
  }
  dir.normalize();

  // That way can lead straight into another object (two boxes closer than the gripper's width plus 2 d_s:
  // the tool wedged in the gap). Then the objects are one obstacle: the way is the shortest one out of
  // every shadow, each inflated by its capsule's clearance. Only then: taken always, the inflated shadows
  // of the upper links (the wrist's reaches 5 cm beyond the box on each side) offer two ways of about the
  // same length either side of a box, and the arm stalled between them (reach-behind-low-box).
  for (int i = 0; i < contact_count_; ++i) {
    const CollisionPairState& pair = pairs_[contacts_[i]];
    if (pair.second != blocking.second && makeShadow(pair, shadows_[count_])) ++count_;
  }
  const int others = count_;
  const double reach = std::abs(sd) + own.clearance;  // out of the blocking shadow, inflated
  bool into_another = false;
  for (int i = 1; i <= kSamples && !into_another; ++i) {
    const Eigen::Vector2d x = dir * (reach * i / kSamples);
    into_another = (others > 1 && !clearOf(x, 1)) || !bodyClear(x);
  }
  // No way round clear of the table and the other objects within reach: the rows stop the tool at d_s,
  // and the operator is told (ControlOutput::no_way_round).
  if (!into_another && reach > kSlideReachMax) return Result::no_way;
  if (into_another && !wayOutOfAll(dir)) return Result::no_way;
  return Result::found;
}

bool WaySearch::wayOutOfAll(Eigen::Vector2d& dir) {
  const CollisionPairState& blocking = pairs_[blocking_pair_];
  // The blocking object's other capsules too.
  for (int i = 0; i < contact_count_; ++i) {
    const CollisionPairState& pair = pairs_[contacts_[i]];
    if (pair.second == blocking.second && &pair != &blocking && makeShadow(pair, shadows_[count_])) ++count_;
  }
  // Candidates: on an inflated edge (the origin's foot on the edge moved out by the clearance) and on an
  // inflated corner (the corner's circle towards the origin); the shortest one clear of every shadow.
  std::array<Eigen::Vector2d, 4 * kMaxOccluderVertices * kMaxShadows> candidates;
  int n = 0;
  if (clearOf(Eigen::Vector2d::Zero(), 0)) count_ = 0;  // the push itself passes them all: no candidates
  bool found = count_ == 0;
  for (int i = 0; i < count_; ++i) {
    const Shadow& s = shadows_[i];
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
  for (int i = 0; i < n && candidates[i].norm() <= kSlideReachMax; ++i)  // shortest first
    if (candidates[i].norm() > 1e-9 && clearOf(candidates[i], 0) && bodyClear(candidates[i])) {
      dir = candidates[i].normalized();
      return true;
    }
  return found;
}

// The first step out of every inflated shadow. A step inside one by p cannot be followed by a clear one
// nearer than p (a signed distance changes no faster than the point moves): the steps within p are
// skipped, with the same answer as stepping through all (the march took a tenth of the tick).
double WaySearch::marchOut(const Eigen::Vector2d& d, double longest) const {
  constexpr double kStep = 0.002;
  for (int i = 1; i * kStep <= longest + 1e-12;) {
    const double t = i * kStep;
    double inside = 0.0;  // the deepest penetration of an inflated shadow
    for (int j = 0; j < count_; ++j)
      inside = std::max(inside, shadows_[j].clearance - 1e-9 - signedDistance(shadows_[j], t * d));
    if (inside <= 0.0) return t;
    i += std::max(1, static_cast<int>(std::ceil(inside / kStep)) - 1);
  }
  return INFINITY;
}

// The way taken last tick, while it still leads clear not much farther than this one. Both lengths are
// measured alike: marched out along the way until the tool's capsules clear every shadow built here (the
// shortest way's own length is its foot's distance, which a slanted edge makes shorter than the march).
void WaySearch::keepLastWay(const Eigen::Vector3d& last_way, Eigen::Vector2d& dir) const {
  const Eigen::Vector2d last(last_way.dot(e1_), last_way.dot(e2_));
  if (!(last.norm() > 0.5)) return;  // the push turned by 60 degrees or more since
  const Eigen::Vector2d d = last.normalized();
  const double shortest = std::min(marchOut(dir, kSlideReachMax), kSlideReachMax);
  const double along = marchOut(d, std::min(kSlideReachMax, config_.slide_keep * shortest));
  bool clear = std::isfinite(along);
  for (int i = 1; i <= kSamples && clear; ++i)
    clear = bodyClear(d * (along * i / kSamples));
  if (clear) dir = d;
}

Eigen::Vector3d WaySearch::blended(const Eigen::Vector2d& dir) const {
  return blendWeight(pairs_[blocking_pair_].distance) * blocked_ * (dir.x() * e1_ + dir.y() * e2_);
}

}  // namespace

Eigen::Vector3d slideAround(const CollisionConstraint& collision, const Eigen::Vector3d& v, bool* no_way,
                            SlideMemory* memory) {
  if (no_way) *no_way = false;
  SlideMemory forgotten;
  SlideMemory& kept = memory ? *memory : forgotten;
  const int kept_object = kept.object;
  kept.object = -1;  // set again below when a way is taken
  const double speed = v.norm();
  if (!(speed > 1e-6)) return Eigen::Vector3d::Zero();
  WaySearch search(collision, v, v / speed);
  if (!search.findBlocking()) return Eigen::Vector3d::Zero();
  Eigen::Vector2d dir;
  switch (search.wayRound(dir)) {
    case WaySearch::Result::nothing:
      return Eigen::Vector3d::Zero();
    case WaySearch::Result::no_way:
      if (no_way) *no_way = true;
      return Eigen::Vector3d::Zero();
    case WaySearch::Result::found:
      break;
  }
  if (kept_object == search.blockingObject() && collision.config().slide_keep > 0)
    search.keepLastWay(kept.way, dir);
  kept.object = search.blockingObject();
  kept.way = search.base(dir);
  return search.blended(dir);
}

}  // namespace clearview
