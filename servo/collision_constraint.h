#pragma once
/// \file collision_constraint.h
/// 3D safety (docs/collision.md): the arms' capsules (robot model file, key `collision`) kept apart from
/// each other, from the table plane and from the measured objects, by velocity dampers at the acceleration
/// level (Faverjon and Tournassoud 1987, in the form of jrl-umi3218/Tasks' DistanceConstr):
/// \f[ \dot d + \ddot d\,\Delta t \ \ge\ -\xi\,\frac{d - d_s}{d_i - d_s} \f]
/// for every pair closer than the influence distance \f$ d_i \f$, with \f$ d \f$ the distance between the
/// shapes, \f$ d_s \f$ the security distance and \f$ \xi \f$ the damping (raised automatically for a pair
/// that enters \f$ d_i \f$ faster than the damper allows).

#include "core/observation.h"
#include "robots/dual_arm_model.h"
#include "servo/constraint.h"

#include <array>
#include <cmath>
#include <string>
#include <vector>

namespace clearview {

struct CollisionConfig {
  /// On by default (data/controller/default.ini, key `collision`); off is an ablation (refused on a real
  /// robot without --unsafe).
  bool enabled = true;
  double influence = 0.08;       ///< d_i, m: pairs farther apart get no row
  double security = 0.015;       ///< d_s, m: the distance a pair never comes below
  double damping = 0.1;          ///< xi, m/s: the approach speed the damper allows at d_i
  double damping_offset = 0.01;  ///< m/s added to the automatic damping of a pair that enters too fast
  double table_height = 0.0;     ///< z of the table plane in the base frame, m (NaN: no table)
  /// The two arms' capsules on chain links from this index on (0-based) are kept apart; those nearer the
  /// body are next to each other by construction (the shoulders).
  int arm_pairs_from_link = 0;
  /// The operator's push into an object is turned around it (slideAround()); off: the tool only slides
  /// along the surface as far as the command's own tangential part takes it.
  bool slide_around = true;
  /// The way round the slide took last tick stays taken while it leads clear within this factor of the
  /// shortest way's length (slideAround()'s memory); 0: the shortest way is chosen afresh every tick.
  double slide_keep = 1.3;
  /// The way round is also kept clear of the camera arm where it stands that tick (off by default: the
  /// camera arm moves and gives way, and judged where it stood the way was taken and dropped in turn as it
  /// moved; on is the ablation of docs/collision.md).
  bool slide_camera = false;
  /// The object the slide goes around: the one the push is blocked by most (its speed into the object times
  /// the slide's blend at the pair's distance), or, as before (`fastest`, an ablation), the one the push
  /// goes into fastest wherever it stands within d_i (docs/collision.md, "Which object is gone around").
  bool slide_fastest = false;
  /// The factor on the tool's image tasks with the arms at d_s, or release_margin beyond their pair's d_s
  /// (release_from_clearance; ServoContext::imageRelease()).
  double image_release = 0.0;
  double release_distance = 0.2;  ///< m: the arms' distance below which the release begins
  double release_recovery = 2.0;  ///< s for the release factor to come back from 0 to 1 (0: at once)
  /// The release is measured from each pair's own d_s (the camera's housing: camera_clearance), so that it
  /// reaches image_release where the camera arm is held; false (`distance`, an ablation): from `security`
  /// for every pair, as before 2026-12-25, which left the tool's image task 13.5 % of its weight with the
  /// camera held at its clearance, enough to push the tool arm away while the operator held still.
  bool release_from_clearance = true;
  /// With release_from_clearance: the release reaches image_release this far (m) beyond the pair's d_s (0:
  /// at the row). 0.01 kept the camera off its row after the goal in two found cases, but in the families
  /// the camera, released earlier, stood near the tool arm more: its lens within 5 cm of a link box in
  /// 119 runs of around-occluder's 850 (seeds 1-3) against 14 (docs/collision.md).
  double release_margin = 0.0;
  /// The arms close in faster than the damper can stop them within d_i when the camera arm swings (after
  /// S_O it swings back at up to 5 rad/s, closing on the tool arm at about 0.3 m/s): an arm pair
  /// approaching at v gets its row from
  /// \f$ d_s + \max(d_i - d_s,\ v^2 / a_b) \f$ on, so that stopping needs no more than this deceleration
  /// a_b (m/s^2), up to arm_reach_max (m). v is the distance's change since the last tick.
  double arm_braking = 1.0;
  double arm_reach_max = 0.3;
  /// The camera's housing (the camera arm's capsule named "camera") is kept this far (m) from the tool arm
  /// instead of `security`: a link nearer than 5 cm to the lens blinds the camera and is, for the
  /// ground truth, in contact with it (camera_link_contact_ticks); the lens sits 1.5 cm inside the housing.
  double camera_clearance = 0.04;
  /// The camera's housing is kept this far (m) from the measured objects instead of `security` (at least
  /// `security`): the occlusion rows see an object only beyond the outline's near plane (5 cm in front of
  /// the lens), so a box nearer than that to the lens could hide a point they hold clear (the lens guard,
  /// docs/fsm.md; scattered-boxes seed 1 case 191: the camera 3 cm above a box's top, the goal hidden by its
  /// edge for 54 ticks with the rows' margin at 76 px). 0.015 (`security`): as before 2026-12-25.
  double camera_object_clearance = 0.04;
  /// Pairs within one arm, and an arm against the body, keep this distance (m) instead of `security`: both
  /// sides are placed by the joint encoders alone (no measurement, no other arm's latency), and the capsules
  /// already round the casing up.
  double self_security = 0.005;
  /// The body's capsules (the torso) are kept off the arms' capsules on chain links from this index on
  /// (0-based): the shoulders are mounted on the body.
  int body_pairs_from_link = 2;  // chain index: joint 3's link
};

/// A measured object as the constraint sees it: the convex hull of its points (base frame), grown by its
/// pose's uncertainty, and its velocity.
struct CollisionObject {
  std::array<Eigen::Vector3d, kMaxOccluderVertices> points;
  int count = 0;
  double inflation = 0.0;                            ///< m added all round (ObservedSolid::uncertainty)
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< mean of the points
  double radius = 0.0;                               ///< bounding sphere about centre
  Eigen::Vector3d box_min = Eigen::Vector3d::Zero(), box_max = Eigen::Vector3d::Zero();  ///< axis-aligned box
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  /// While no pose comes, how much longer (s) `velocity` carries the object on (ObservedOccluder::
  /// velocity_horizon_s, counted from the capture of the points it was last placed from, captured_s).
  double velocity_left_s = INFINITY;
  double captured_s = NAN;  ///< ObservedOccluder::time of the points last placed
  bool goal = false;        ///< the goal: the tool arm's last link may touch it (grasping)
  /// Sets centre, radius and the box from the points.
  void seal();
};

/// A capsule of one arm or of the robot's body, placed in the base frame.
struct PlacedCapsule {
  ArmRole role = ArmRole::camera;  ///< meaningless for the body's
  int link = 0;                    ///< chain index, kBodyLink for the body's
  int index = 0;                   ///< in the arm's (the body's) description
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();
  double radius = 0.0;
  bool onBody() const { return link == kBodyLink; }
};

/// The capsules of an arm at the model's state, in the base frame (appended to `out`).
void placeCapsules(const DualArmModel& model, ArmRole role, std::vector<PlacedCapsule>& out);
/// The whole robot's capsules in the constraint's order: the camera arm's, the tool arm's, the body's.
void placeRobotCapsules(const DualArmModel& model, std::vector<PlacedCapsule>& out);
/// A capsule's name for messages: "camera_arm.wrist", "tool_arm.fingers", "body.torso".
std::string capsuleName(const DualArmModel& model, const PlacedCapsule& c);

/// A pair of the robot's own capsules (indexes into placeRobotCapsules' list) that can touch, and the
/// distance it keeps.
struct SelfPair {
  int first = 0, second = 0;
  double security = 0.0;
};
/// Every pair of the robot's own capsules the constraint guards and the ground truth checks (the same list
/// for both): the two arms' capsules against each other (from link `arm_pairs_from_link` on), the capsules
/// of one arm on links at least two joints apart (neighbours share a joint and overlap there by
/// construction), the body's against the arms' from link `body_pairs_from_link` on (the shoulders are
/// mounted on it). `CollisionPairs.TheLeftOutPairsCannotTouch` sweeps the joint ranges for the rest.
std::vector<SelfPair> selfPairs(const DualArmModel& model, const CollisionConfig& config);

/// What kind of pair a row or a distance belongs to: two capsules of the robot (either may be the body's),
/// a capsule and the table, a capsule and an object.
enum class CollisionPairKind { arms, table, object };

/// One pair's state at the last apply(): distance between the shapes (m, 0 when they overlap), which row.
struct CollisionPairState {
  CollisionPairKind kind = CollisionPairKind::arms;
  int first = 0;   ///< capsule index in capsules()
  int second = 0;  ///< capsule index (arms), object index (object), unused (table)
  double distance = INFINITY;
  int row = -1;           ///< in the constraint's block, -1 without a row
  double security = 0.0;  ///< d_s of this pair: CollisionConfig::security, camera_clearance or self_security
  /// With a row: the witness points (on the first shape's surface, on the second's) and the normal from
  /// the second to the first, base frame.
  Eigen::Vector3d pa = Eigen::Vector3d::Zero(), pb = Eigen::Vector3d::Zero(),
                  normal = Eigen::Vector3d::UnitZ();
  /// With a row: \f$ \dot d \f$ and the drift of \f$ \ddot d \f$ (its value at zero joint acceleration)
  /// with the witness points held on their bodies, m/s and m/s^2.
  double rate = 0.0, drift = 0.0;
};

class CollisionConstraint final : public Constraint {
 public:
  CollisionConstraint(std::string name, const DualArmModel* model, const CollisionConfig& config, double dt);

  /// This tick's objects (kept by pointer: the caller's storage must live through apply()).
  void setObjects(const CollisionObject* objects, int count);
  /// Places the capsules at the model's current state: call after the model was updated, before apply().
  void update();

  int maxRows() const override { return static_cast<int>(pairs_.size()); }
  int rowCapacity() const override { return maxRows(); }  ///< the pairs are fixed when it is made
  /// Appends one row per pair within the influence distance: the tool arm's rows against objects and the
  /// table first (rowsOf("tool_contact")), then the others. Returns the smallest d - d_s (m).
  double apply(QpProblem& problem) override;
  RowRange rowsOf(std::string_view part) const override;
  /// The pair of the row (describe()), e.g. "tool_arm.wrist-occluder2".
  std::string describeRow(int row) const override;

  /// A pair's name for messages and summaries, e.g. "camera_arm.wrist-tool_arm.fingers", "tool_arm.fingers-
  /// occluder2", "camera_arm.camera-table" (object k < its count - 1: occluder k; the last: goal). Allocates.
  std::string describe(const CollisionPairState& pair) const;

  const CollisionConfig& config() const { return config_; }
  const std::vector<PlacedCapsule>& capsules() const { return capsules_; }
  const std::vector<CollisionPairState>& pairs() const { return pairs_; }
  /// The first pairs(): the tool arm's against the objects and the table (their rows are the tool's
  /// contacts, slideAround() reads them).
  int toolContactPairs() const { return tool_contact_pairs_; }
  /// This tick's objects (setObjects()).
  const CollisionObject* objects() const { return objects_; }
  int objectCount() const { return object_count_; }
  /// At the last apply(): the smallest distance between the arms (their links from the elbows on), and
  /// between any capsule and an object or the table (m; +inf when nothing was within reach of the check).
  double minArmDistance() const { return min_arm_; }
  /// The same pairs' smallest distance beyond their own d_s (the camera's housing keeps camera_clearance,
  /// not security): how much room the arms have left (m; +inf as above).
  double minArmClearance() const { return min_arm_clearance_; }
  double minObjectDistance() const { return min_object_; }

 private:
  void appendPair(QpProblem& problem, CollisionPairState& pair, const Eigen::Vector3d& pa,
                  const PlacedCapsule& a, const Eigen::Vector3d& pb, const PlacedCapsule* b,
                  const Eigen::Vector3d& b_velocity, const Eigen::Vector3d& normal, double d);
  /// Evaluates one pair: its distance, and its row when within the influence distance.
  void evaluate(QpProblem& problem, CollisionPairState& pair);

  const DualArmModel* model_;
  CollisionConfig config_;
  double dt_;
  std::vector<PlacedCapsule> capsules_;
  std::vector<CollisionPairState> pairs_;  ///< tool contacts first
  int tool_contact_pairs_ = 0;
  std::vector<double> xi_;  ///< per pair: its damping (automatic while within d_i), 0 outside
  /// Per pair: d_i - d_s, or more for an arm pair that entered fast (from its entry on), 0 outside.
  std::vector<double> span_;
  /// The reach (m) of arm pair k at distance d, `previous` the distance at the last tick (entering sets its
  /// span).
  double armReach(size_t k, double d, double previous);
  const CollisionObject* objects_ = nullptr;
  int object_count_ = 0;
  int tool_contact_rows_ = 0;
  double min_arm_ = INFINITY, min_arm_clearance_ = INFINITY, min_object_ = INFINITY;
};

}  // namespace clearview
