// The 3D safety layer's body and world (docs/collision.md, issue 27): which of the robot's own capsule pairs
// it guards (and why the rest can be left out), and the objects it remembers whole.

#include "servo/collision_constraint.h"
#include "servo/collision_geometry.h"
#include "servo/controller_config.h"
#include "servo/servo_context.h"
#include "servo_test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace clearview {
namespace {

/// Joints drawn uniformly over the whole range of both arms (no margin: the pairs are proven for every
/// joint position the robot can reach).
JointVector anyJoints(const DualArmModel& model, std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(0, 1);
  JointVector q;
  for (int i = 0; i < kDof; ++i)
    q[i] = model.lowerLimits()[i] + unit(rng) * (model.upperLimits()[i] - model.lowerLimits()[i]);
  return q;
}

/// Every pair of the robot's own capsules that selfPairs() leaves out either cannot come within the
/// security distance anywhere in the joint ranges (sampled densely), or overlaps at every sample: the two
/// capsules share a joint (neighbouring links) or a mount (a shoulder on the body), and are one rigid
/// assembly there. A pair that sometimes touches and sometimes not must be guarded, and is.
TEST(CollisionPairs, TheLeftOutPairsCannotTouch) {
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  const CollisionConfig config;  // the defaults data/controller/default.ini gives
  std::set<std::pair<int, int>> guarded;
  for (const SelfPair& p : selfPairs(model, config))
    guarded.insert({p.first, p.second});
  std::vector<PlacedCapsule> c;
  placeRobotCapsules(model, c);
  const int n = static_cast<int>(c.size());
  ASSERT_GT(model.description().body_capsules.size(), 0u) << "the robot file gives the torso no shape";
  std::map<std::pair<int, int>, std::pair<double, double>> range;  // left-out pair -> (min, max) distance
  std::mt19937 rng(2027);
  constexpr int kSamples = 40000;
  for (int s = 0; s < kSamples; ++s) {
    model.update(anyJoints(model, rng), JointVector::Zero());
    c.clear();
    placeRobotCapsules(model, c);
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        if (guarded.count({i, j}) || (c[i].onBody() && c[j].onBody())) continue;
        const double d = segmentSegment(c[i].a, c[i].b, c[j].a, c[j].b).distance - c[i].radius - c[j].radius;
        auto [it, fresh] = range.insert({{i, j}, {d, d}});
        if (!fresh) {
          it->second.first = std::min(it->second.first, d);
          it->second.second = std::max(it->second.second, d);
        }
      }
  }
  // Sampling may miss the closest pose by a few millimetres: a left-out pair must stay this far apart.
  constexpr double kSamplingMargin = 0.005;
  int joined = 0, rigid = 0, apart = 0;
  for (const auto& [pair, r] : range) {
    const std::string name = capsuleName(model, c[pair.first]) + "-" + capsuleName(model, c[pair.second]);
    const bool fixed_together = r.second - r.first < 1e-9;  // one rigid body (the same link)
    const bool always_overlapping = r.second < 0.0;         // joined at a joint or a mount
    const bool never_touching = r.first > kSamplingMargin;
    EXPECT_TRUE(fixed_together || always_overlapping || never_touching)
        << name << " is left out but its distance ranges over [" << r.first << ", " << r.second << "] m";
    rigid += fixed_together;
    joined += always_overlapping && !fixed_together;
    apart += never_touching && !fixed_together && !always_overlapping;
  }
  // The rule leaves out neighbours (always joined), capsules on one link, the shoulders' mounts and the
  // upper arms against the body (they cannot reach it); it must guard plenty.
  EXPECT_GT(joined + rigid, 10);
  EXPECT_GT(joined, 2);
  EXPECT_GE(apart, 2);
  EXPECT_GT(guarded.size(), 100u);
  // Within one arm: the gripper against the forearm, and the camera against the camera arm's own forearm.
  auto has = [&](const std::string& a, const std::string& b) {
    for (const auto& [i, j] : guarded) {
      const std::string x = capsuleName(model, c[i]), y = capsuleName(model, c[j]);
      if ((x == a && y == b) || (x == b && y == a)) return true;
    }
    return false;
  };
  EXPECT_TRUE(has("tool_arm.fingers", "tool_arm.forearm"));
  EXPECT_TRUE(has("camera_arm.camera", "camera_arm.forearm"));
  EXPECT_TRUE(has("tool_arm.forearm", "body.torso"));
  EXPECT_TRUE(has("camera_arm.upper_arm", "tool_arm.upper_arm"));
}

/// The scenarios' start: no guarded pair within its security distance (a run does not start in contact).
TEST(CollisionPairs, TheStartingPoseIsClearOfEveryGuardedPair) {
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  model.update(test::scenarioJoints(), JointVector::Zero());
  const CollisionConfig config;
  std::vector<PlacedCapsule> c;
  placeRobotCapsules(model, c);
  for (const SelfPair& p : selfPairs(model, config)) {
    const double d = segmentSegment(c[p.first].a, c[p.first].b, c[p.second].a, c[p.second].b).distance -
                     c[p.first].radius - c[p.second].radius;
    EXPECT_GT(d, p.security) << capsuleName(model, c[p.first]) << "-" << capsuleName(model, c[p.second]);
  }
}

/// The whole box, remembered: with the top of a tall box behind the camera (its image points invalid) the
/// constraint's object is still the whole box, and once the box is lost it stays where it was placed.
/// With the hull of the points in view (the rule before issue 27) the top half is forgotten, and an arm
/// near the top is 4 cm "away" from a box it is inside.
TEST(CollisionWorld, TheConstraintKeepsTheWholeBoxWhenPartOfItLeavesTheView) {
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  model.update(test::scenarioJoints(), JointVector::Zero());
  const CameraIntrinsics camera = test::testCamera();
  ControllerConfig config;
  config.collision_config.enabled = true;
  ServoContext context(model, camera, config);
  // A tall box in front of the camera whose upper half lies behind the camera's image plane.
  const Eigen::Isometry3d bMc = context.model.bMc();
  const Eigen::Vector3d centre_c(0.0, 0.0, 0.01), half(0.03, 0.03, 0.12);
  std::vector<Eigen::Vector3d> box_b;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d corner_c =
        centre_c + Eigen::Vector3d(k & 1 ? half.x() : -half.x(), k & 2 ? half.y() : -half.y(),
                                   k & 4 ? half.z() : -half.z());
    box_b.push_back(bMc * corner_c);
  }
  Observation obs;
  obs.occluder_count = 1;
  ObservedOccluder& o = obs.occluders[0];
  o.count = 8;
  int valid = 0;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d p_c = bMc.inverse() * box_b[k];
    o.vertices[k] = observe(camera, p_c);  // the four with z < 0 are behind the camera: invalid
    valid += o.vertices[k].valid;
    o.solid.points_c[k] = p_c;
  }
  ASSERT_EQ(valid, 4);
  o.solid.count = 8;
  o.solid.uncertainty = 0.002;
  context.updateFeatures(obs);
  const CollisionObject& object = context.features.collision_objects[0];
  ASSERT_EQ(object.count, 8);
  for (int k = 0; k < 8; ++k)
    EXPECT_NEAR((object.points[k] - box_b[k]).norm(), 0.0, 1e-12) << k;
  EXPECT_DOUBLE_EQ(object.inflation, 0.002);
  // A capsule just above the box's far end (the part behind the camera) is 1 cm from it, not 13 cm.
  const Eigen::Vector3d top_b = bMc * Eigen::Vector3d(0.0, 0.0, centre_c.z() - half.z());
  const Eigen::Vector3d axis[2] = {top_b + bMc.linear() * Eigen::Vector3d(0.04, 0, 0),
                                   top_b + bMc.linear() * Eigen::Vector3d(0.04, 0, -0.05)};
  EXPECT_NEAR(convexDistance(axis, 2, object.points.data(), object.count).distance, 0.01, 1e-9);

  // Lost (no pose, no valid point): kept where it was placed.
  Observation lost = obs;
  lost.occluders[0].solid.count = 0;
  for (ObservedPoint& p : lost.occluders[0].vertices)
    p.valid = false;
  lost.occluders[0].lost = true;
  context.updateFeatures(lost);
  ASSERT_EQ(context.features.collision_objects[0].count, 8);
  for (int k = 0; k < 8; ++k)
    EXPECT_NEAR((context.features.collision_objects[0].points[k] - box_b[k]).norm(), 0.0, 1e-12) << k;
}

/// A box lost with an estimated velocity moves on at it for the velocity's horizon only, then stands: a
/// velocity estimated from noisy poses of a box at rest (rendered vision) is not zero, and carried on for
/// as long as the box stayed unseen it moved the believed box 2 cm into the tool's gripper (before this,
/// noisy-features with rendered vision, seed 14: 480 QP fallbacks, 65 with the horizon). A known motion
/// (no horizon) is carried on for as long as the box is unseen. The horizon runs from the points' capture,
/// the time the box was held unseen before it was lost included.
TEST(CollisionWorld, ALostBoxMovesOnAtItsEstimatedVelocityForItsHorizonOnly) {
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  model.update(test::scenarioJoints(), JointVector::Zero());
  ControllerConfig config;
  config.collision_config.enabled = true;
  const Eigen::Vector3d velocity(0.02, -0.01, 0.0);  // m/s, base frame
  for (const double horizon : {0.5, static_cast<double>(INFINITY)}) {
    ServoContext context(model, test::testCamera(), config);
    const Eigen::Isometry3d bMc = context.model.bMc();
    Observation obs;
    obs.occluder_count = 1;
    ObservedOccluder& o = obs.occluders[0];
    o.solid.count = 8;
    for (int k = 0; k < 8; ++k)
      o.solid.points_c[k] = Eigen::Vector3d(k & 1 ? 0.03 : -0.03, k & 2 ? 0.03 : -0.03, k & 4 ? 0.45 : 0.40);
    o.velocity = velocity;
    o.velocity_horizon_s = horizon;
    context.updateFeatures(obs);
    const Eigen::Vector3d placed = context.features.collision_objects[0].points[0];
    EXPECT_NEAR((placed - bMc * o.solid.points_c[0]).norm(), 0.0, 1e-12);
    // Held unseen for 0.3 s (the same capture: the vision thread moves held points itself), then lost: the
    // horizon runs from the capture, so 0.2 s of it are left.
    const int held = 75;
    for (int i = 0; i < held; ++i)
      context.updateFeatures(obs);
    Observation lost = obs;
    lost.occluders[0].solid.count = 0;
    lost.occluders[0].lost = true;
    const int ticks = 500;  // 2 s at the default period
    for (int i = 0; i < ticks; ++i)
      context.updateFeatures(lost);
    const double carried = std::min(horizon - held * context.features.dt, ticks * context.features.dt);
    EXPECT_NEAR((context.features.collision_objects[0].points[0] - (placed + velocity * carried)).norm(), 0.0,
                1e-9)
        << "horizon " << horizon;
  }
}

}  // namespace
}  // namespace clearview

namespace clearview {
namespace {

/// The release measured from the pairs' d_s reaches its floor collision_release_margin beyond them: a
/// margin as wide as the release's whole span would divide by zero, and is refused with the keys named.
TEST(CollisionRelease, AMarginAsWideAsTheReleaseSpanIsRefused) {
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  CollisionConfig config;
  config.enabled = true;
  config.release_margin = config.release_distance - config.security;
  try {
    CollisionConstraint c("collision", &model, config, 0.004);
    FAIL() << "accepted a margin of " << config.release_margin;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("collision_release_margin"), std::string::npos) << e.what();
  }
  config.release_margin = 0.01;
  EXPECT_NO_THROW(CollisionConstraint("collision", &model, config, 0.004));
  config.release_from_clearance = false;  // the ablation measures from collision_security, with no margin
  config.release_margin = 1.0;
  EXPECT_NO_THROW(CollisionConstraint("collision", &model, config, 0.004));
}

/// The image release (ServoContext::imageRelease) falls at once as the arms close and comes back no faster
/// than 1 / collision_release_recovery per second as they part: coming back at once, the image error
/// gathered meanwhile was corrected in a jerk that swung both arms into each other (before issue 27,
/// reach-through-box with seed 600570; that case no longer brings the arms together with the whole body).
TEST(CollisionRelease, TheImageTasksComeBackGentlyAsTheArmsPart) {
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  const JointVector near_q = test::scenarioJoints();
  JointVector far_q = near_q;
  far_q[0] -= 0.8;  // the camera arm's first joint swings it away from the tool arm
  auto releaseAfter = [&](double recovery, int ticks_apart) {
    ControllerConfig config;
    config.collision_config.release_distance = 0.35;  // the starting pose (0.29 m) is within it
    config.collision_config.release_recovery = recovery;
    model.update(near_q, JointVector::Zero());
    ServoContext context(model, test::testCamera(), config);
    auto tickAt = [&](const JointVector& q) {
      context.model.update(q, JointVector::Zero());
      context.constraints.collision.update();
      QpProblem problem(context.constraints.collision.maxRows());
      context.constraints.collision.apply(problem);
      context.updateFeatures(Observation());
      return context.imageRelease();
    };
    tickAt(near_q);
    const double near_release = tickAt(near_q);
    double r = near_release;
    for (int k = 0; k < ticks_apart; ++k)
      r = tickAt(far_q);
    return std::make_pair(near_release, r);
  };
  const auto [near_gentle, parted_gentle] = releaseAfter(2.0, 2);
  EXPECT_LT(near_gentle, 0.9);  // released near the other arm
  // Apart for two ticks of 4 ms: 2 x 0.004 / 2 s of recovery, not 1.
  EXPECT_NEAR(parted_gentle, near_gentle + 2 * 0.004 / 2.0, 1e-9);
  const auto [near_snap, parted_snap] = releaseAfter(0.0, 2);
  EXPECT_DOUBLE_EQ(parted_snap, 1.0);  // recovery 0: back at once
  EXPECT_DOUBLE_EQ(near_snap, near_gentle);
}

/// The image of a box whose top is nearer than the near plane (5 cm): its measured points there are not
/// used, and the hull of the rest (the far face) left a point the box hides 141 px "clear" of it
/// (scenarios' family scattered-boxes, seed 1, case 132: the goal hidden under a tall box for 18 s). The
/// projection must cover what the box's near part covers: from the solid, with its near-plane crossings.
TEST(OccluderImage, ABoxNearerThanTheNearPlaneStillCoversWhatItHides) {
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  model.update(test::scenarioJoints(), JointVector::Zero());
  const CameraIntrinsics camera = test::testCamera();
  ServoContext context(model, camera, ControllerConfig());
  // Under the camera: the top at 3 cm, the bottom at 17 cm, 6 cm square.
  const Eigen::Vector3d centre_c(0.0, 0.0, 0.10), half(0.03, 0.03, 0.07);
  Observation obs;
  obs.occluder_count = 1;
  ObservedOccluder& o = obs.occluders[0];
  o.count = 8;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d p_c =
        centre_c + Eigen::Vector3d(k & 1 ? half.x() : -half.x(), k & 2 ? half.y() : -half.y(),
                                   k & 4 ? half.z() : -half.z());
    o.vertices[k] = test::observePoint(camera, p_c);
    o.solid.points_c[k] = p_c;
  }
  o.solid.count = 8;
  context.updateFeatures(obs);
  // A point 40 cm away seen 250 px right of the centre: its line of sight passes x = 2 cm at z = 5 cm,
  // inside the box. The far face alone reaches 0.03 / 0.17 * 615 = 109 px.
  const Eigen::Vector2d hidden(camera.u0 + 250.0, camera.v0);
  ASSERT_TRUE(context.features.occluder_seen[0]);
  double signed_distance = 0.0;
  EXPECT_TRUE(context.features.occluders[0].contains(hidden, &signed_distance))
      << "the box's image misses a point it hides by " << signed_distance << " px";
  // And a point beyond the near part's image stays outside: the crossings are where the box is.
  EXPECT_FALSE(context.features.occluders[0].contains(Eigen::Vector2d(camera.u0 + 500.0, camera.v0)));
}

}  // namespace
}  // namespace clearview
