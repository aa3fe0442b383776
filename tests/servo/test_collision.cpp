// The 3D safety constraint (docs/collision.md): closest points against brute force, the rows' Jacobians
// and drifts against finite differences, the priority of its rows, and a closed loop that keeps the arms
// apart (and fails to without it).

#include "servo/active_set_solver.h"
#include "servo/collision_constraint.h"
#include "servo/collision_geometry.h"
#include "servo/joint_limit_constraint.h"
#include "servo/safe_qp_solve.h"
#include "servo/slide_around.h"
#include "servo_test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace clearview {
namespace {

Eigen::Vector3d randomPoint(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> sym(-1, 1);
  return scale * Eigen::Vector3d(sym(rng), sym(rng), sym(rng));
}

TEST(CollisionGeometry, SegmentSegmentMatchesDenseSampling) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector3d p0 = randomPoint(rng, 0.2), p1 = randomPoint(rng, 0.2), q0 = randomPoint(rng, 0.2),
                          q1 = trial % 10 == 0 ? q0 : randomPoint(rng, 0.2);  // some degenerate
    const ClosestPoints c = segmentSegment(p0, p1, q0, q1);
    // The points lie on their segments and give the distance.
    EXPECT_NEAR((c.a - c.b).norm(), c.distance, 1e-12);
    EXPECT_NEAR((c.a - p0).norm() + (c.a - p1).norm(), (p1 - p0).norm(), 1e-9);
    EXPECT_NEAR((c.b - q0).norm() + (c.b - q1).norm(), (q1 - q0).norm(), 1e-9);
    double best = INFINITY;
    for (int i = 0; i <= 400; ++i) {
      const Eigen::Vector3d a = p0 + (p1 - p0) * (i / 400.0);
      best = std::min(best, (a - (q0 + closestOnSegment(q0, q1, a) * (q1 - q0))).norm());
    }
    EXPECT_LE(c.distance, best + 1e-12) << trial;
    EXPECT_GE(c.distance, best - 2e-3 * 0.4) << trial;  // sampling at 1/400 of a <= 0.7 m segment
  }
}

/// The exact distance of point x to an oriented box (centre, rotation, half sizes).
double pointBoxDistance(const Eigen::Vector3d& x, const Eigen::Vector3d& c, const Eigen::Matrix3d& R,
                        const Eigen::Vector3d& half) {
  const Eigen::Vector3d l = R.transpose() * (x - c);
  return (l.cwiseAbs() - half).cwiseMax(0.0).norm();
}

TEST(CollisionGeometry, GjkSegmentToBoxMatchesExactDistanceAlongTheSegment) {
  std::mt19937 rng(5);
  int overlaps = 0, apart = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector3d c = randomPoint(rng, 0.05);
    const Eigen::Matrix3d R = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    const Eigen::Vector3d half = Eigen::Vector3d(0.01, 0.01, 0.01) + randomPoint(rng, 0.04).cwiseAbs();
    std::vector<Eigen::Vector3d> box;
    for (int k = 0; k < 8; ++k)
      box.push_back(c + R * Eigen::Vector3d((k & 1 ? 1 : -1) * half.x(), (k & 2 ? 1 : -1) * half.y(),
                                            (k & 4 ? 1 : -1) * half.z()));
    const Eigen::Vector3d s[2] = {randomPoint(rng, 0.15), randomPoint(rng, 0.15)};
    bool overlap = false;
    const ClosestPoints g = convexDistance(s, 2, box.data(), 8, &overlap);
    // Brute force: the distance is convex along the segment; sample it finely, then refine.
    double lo = 0, hi = 1;
    for (int it = 0; it < 200; ++it) {
      const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
      const double f1 = pointBoxDistance(s[0] + m1 * (s[1] - s[0]), c, R, half),
                   f2 = pointBoxDistance(s[0] + m2 * (s[1] - s[0]), c, R, half);
      (f1 < f2 ? hi : lo) = f1 < f2 ? m2 : m1;
    }
    double exact = pointBoxDistance(s[0] + lo * (s[1] - s[0]), c, R, half);
    for (int i = 0; i <= 200; ++i)  // ternary search finds a minimum of a convex function; zero runs too
      exact = std::min(exact, pointBoxDistance(s[0] + (i / 200.0) * (s[1] - s[0]), c, R, half));
    EXPECT_NEAR(g.distance, exact, 1e-7) << trial;
    EXPECT_EQ(overlap, exact == 0.0) << trial;
    if (!overlap) {
      // The witness on the box is on the box, the one on the segment on the segment.
      EXPECT_NEAR(pointBoxDistance(g.b, c, R, half), 0.0, 1e-7);
      EXPECT_NEAR(pointBoxDistance(g.a, c, R, half), g.distance, 1e-7);
      ++apart;
    } else {
      ++overlaps;
    }
  }
  EXPECT_GT(overlaps, 10);
  EXPECT_GT(apart, 100);
}

// Between two random boxes (every GJK simplex size, tetrahedra included), the distance is certified by
// its own witnesses: each lies on its box, they are the distance apart, and the plane through each
// across their direction leaves its whole box behind it (a separating slab as wide as the distance: no two
// points of the boxes are nearer). Overlapping pairs are reported as overlapping, at distance 0.
TEST(CollisionGeometry, GjkBoxToBoxDistanceIsCertifiedByASeparatingSlab) {
  std::mt19937 rng(11);
  auto randomBox = [&](Eigen::Vector3d& c, Eigen::Matrix3d& R, Eigen::Vector3d& half) {
    c = randomPoint(rng, 0.08);
    R = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    half = Eigen::Vector3d(0.005, 0.005, 0.005) + randomPoint(rng, 0.04).cwiseAbs();
    std::vector<Eigen::Vector3d> v;
    for (int k = 0; k < 8; ++k)
      v.push_back(c + R * Eigen::Vector3d((k & 1 ? 1 : -1) * half.x(), (k & 2 ? 1 : -1) * half.y(),
                                          (k & 4 ? 1 : -1) * half.z()));
    return v;
  };
  int apart = 0, overlaps = 0;
  for (int trial = 0; trial < 500; ++trial) {
    Eigen::Vector3d ca, ha, cb, hb;
    Eigen::Matrix3d Ra, Rb;
    const std::vector<Eigen::Vector3d> A = randomBox(ca, Ra, ha), B = randomBox(cb, Rb, hb);
    bool overlap = false;
    const ClosestPoints g = convexDistance(A.data(), 8, B.data(), 8, &overlap);
    if (overlap) {
      EXPECT_EQ(g.distance, 0.0) << trial;
      ++overlaps;
      continue;
    }
    ++apart;
    EXPECT_NEAR(pointBoxDistance(g.a, ca, Ra, ha), 0.0, 1e-9) << trial;
    EXPECT_NEAR(pointBoxDistance(g.b, cb, Rb, hb), 0.0, 1e-9) << trial;
    EXPECT_NEAR((g.a - g.b).norm(), g.distance, 1e-12) << trial;
    ASSERT_GT(g.distance, 0.0) << trial;
    const Eigen::Vector3d n = (g.a - g.b) / g.distance;  // from B to A
    for (const Eigen::Vector3d& p : A)
      EXPECT_GE(n.dot(p - g.a), -1e-9) << trial;
    for (const Eigen::Vector3d& p : B)
      EXPECT_LE(n.dot(p - g.b), 1e-9) << trial;
  }
  EXPECT_GT(apart, 100);
  EXPECT_GT(overlaps, 20);
}

class CollisionRows : public ::testing::Test {
 protected:
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  std::mt19937 rng{17};

  /// The shipped scenarios' start pose (q_camera, q_tool), at rest.
  void toStartPose() {
    JointVector q;
    q << 0.263, -0.230, 0.010, -0.035, -0.530, 1.420, 0.969, -1.148, -0.736, 1.295, -0.182, 1.150, 1.272,
        1.045;
    model.update(q, JointVector::Zero());
  }
  /// A box of these half sizes, axis-aligned, about `centre`.
  static CollisionObject alignedBox(const Eigen::Vector3d& centre, const Eigen::Vector3d& half) {
    CollisionObject o;
    for (int k = 0; k < 8; ++k)
      o.points[o.count++] =
          centre + Eigen::Vector3d(k & 1 ? half.x() : -half.x(), k & 2 ? half.y() : -half.y(),
                                   k & 4 ? half.z() : -half.z());
    o.seal();
    return o;
  }

  /// A box around a point of the tool arm's capsule `index`, 2-5 cm off it.
  CollisionObject boxNear(const PlacedCapsule& c) {
    std::uniform_real_distribution<double> unit(0, 1);
    const Eigen::Vector3d mid = 0.5 * (c.a + c.b);
    const Eigen::Vector3d dir = randomPoint(rng, 1.0).normalized();
    const Eigen::Vector3d centre = mid + dir * (c.radius + 0.02 + 0.03 * unit(rng) + 0.02);
    CollisionObject o;
    for (int k = 0; k < 8; ++k)
      o.points[o.count++] = centre + 0.02 * Eigen::Vector3d(k & 1 ? 1 : -1, k & 2 ? 1 : -1, k & 4 ? 1 : -1);
    o.seal();
    return o;
  }
};

/// Every row's E qd is the distance's rate, and E qdd + drift the second derivative of the distance along
/// the normal with the witness points held on their links (the row's model: docs/collision.md).
TEST_F(CollisionRows, JacobiansAndDriftsMatchFiniteDifferences) {
  CollisionConfig config;
  config.influence = 0.2;  // rows for most pairs
  config.table_height = -0.05;
  int checked = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const test::RandomState s = test::randomState(model, rng, 0.2);
    model.update(s.q, s.qd);
    CollisionConstraint constraint("collision", &model, config, 0.004);
    constraint.update();
    std::vector<CollisionObject> objects;
    const auto& caps = constraint.capsules();
    objects.push_back(boxNear(caps[std::uniform_int_distribution<size_t>(0, caps.size() - 1)(rng)]));
    constraint.setObjects(objects.data(), 1);
    QpProblem problem(constraint.maxRows());
    constraint.apply(problem);
    for (const CollisionPairState& pair : constraint.pairs()) {
      if (pair.row >= 0) {
        EXPECT_EQ(constraint.describeRow(pair.row), constraint.describe(pair));
      }
      if (pair.row < 0 || pair.distance < 1e-3) continue;
      const PlacedCapsule& a = caps[pair.first];
      // The second shape moves with its link, or not at all (the table, an object, the body).
      const PlacedCapsule* b =
          pair.kind == CollisionPairKind::arms && !caps[pair.second].onBody() ? &caps[pair.second] : nullptr;
      const Eigen::Vector3d la = model.bMj(a.role, a.link).inverse() * pair.pa;
      const Eigen::Vector3d lb =
          b ? Eigen::Vector3d(model.bMj(b->role, b->link).inverse() * pair.pb) : pair.pb;
      const Eigen::Vector3d n = pair.normal;
      double rate = 0, accel = 0;
      test::differentiate<double>(
          model, s, 1e-3,
          [&](double) {
            const Eigen::Vector3d pa = model.bMj(a.role, a.link) * la;
            const Eigen::Vector3d pb = b ? Eigen::Vector3d(model.bMj(b->role, b->link) * lb) : lb;
            return n.dot(pa - pb);
          },
          rate, accel);
      const double e_qd = problem.E.row(pair.row).dot(s.qd), e_qdd = problem.E.row(pair.row).dot(s.qdd);
      EXPECT_NEAR(pair.rate, rate, 1e-6 * (1 + std::abs(rate))) << constraint.describe(pair);
      EXPECT_NEAR(e_qd, rate, 1e-6 * (1 + std::abs(rate))) << constraint.describe(pair);
      EXPECT_NEAR(e_qdd + pair.drift, accel, 1e-4 * (1 + std::abs(accel))) << constraint.describe(pair);
      ++checked;
    }
  }
  EXPECT_GT(checked, 200);
}

/// The row is the damper: with E qdd = g the next tick's rate is the damper's bound.
TEST_F(CollisionRows, ARowAtEqualityGivesTheDampersRate) {
  CollisionConfig config;
  const double dt = 0.004;
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const test::RandomState s = test::randomState(model, rng, 0.05);
    model.update(s.q, s.qd);
    CollisionConstraint constraint("collision", &model, config, dt);
    constraint.update();
    // Near the tool arm's last capsule (the list ends with the body's).
    const auto& caps = constraint.capsules();
    const auto last_tool = std::find_if(caps.rbegin(), caps.rend(), [](const PlacedCapsule& c) {
      return !c.onBody() && c.role == ArmRole::tool;
    });
    std::vector<CollisionObject> objects{boxNear(*last_tool)};
    constraint.setObjects(objects.data(), 1);
    QpProblem problem(constraint.maxRows());
    constraint.apply(problem);
    for (const CollisionPairState& pair : constraint.pairs()) {
      if (pair.row < 0 || pair.distance <= pair.security + 1e-3) continue;
      const double next_rate = pair.rate + dt * (problem.g[pair.row] + pair.drift);
      const double span = config.influence - pair.security;
      const double bound = -config.damping * (pair.distance - pair.security) / span;
      if (pair.rate >= bound) {
        EXPECT_NEAR(next_rate, bound, 1e-9) << constraint.describe(pair);
      } else {  // entering too fast: automatic damping, the bound starts just below the pair's own rate
        EXPECT_NEAR(next_rate, pair.rate - config.damping_offset * (pair.distance - pair.security) / span,
                    1e-9)
            << constraint.describe(pair);
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 20);
}

/// A row never asks more than the joints can give: with acceleration bounds in the problem (the joint-limit
/// constraint comes first in every recipe), each row's g stays below the most E qdd can reach within them,
/// and a row whose damper asks less is the damper's, unchanged. Before, a pair driven fast by a joint that
/// cannot stop in a tick (the camera arm's wrist and gripper in S_O) asked more, and the QP was infeasible.
TEST_F(CollisionRows, ARowNeverAsksMoreThanTheJointBoundsGive) {
  CollisionConfig config;
  const double dt = 0.004;
  int clamped = 0, kept = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const test::RandomState s = test::randomState(model, rng, 3.0);  // fast joints
    model.update(s.q, s.qd);
    CollisionConstraint constraint("collision", &model, config, dt);
    constraint.update();
    QpProblem free(constraint.maxRows()), bounded(constraint.maxRows());
    const double a = std::uniform_real_distribution<double>(0.5, 10.0)(rng);  // rad/s^2
    bounded.lower.setConstant(-a);
    bounded.upper.setConstant(a);
    constraint.apply(free);
    CollisionConstraint again("collision", &model, config, dt);  // fresh damping state, same pairs
    again.update();
    again.apply(bounded);
    ASSERT_EQ(free.rows(), bounded.rows());
    for (int i = 0; i < bounded.rows(); ++i) {
      const double reachable = bounded.E.row(i).cwiseAbs().sum() * a;
      EXPECT_LT(bounded.g[i], reachable + 1e-12) << i;
      if (free.g[i] < 0.9 * reachable) {
        EXPECT_EQ(bounded.g[i], free.g[i]) << i;
        ++kept;
      } else {
        EXPECT_LT(bounded.g[i], free.g[i]);
        ++clamped;
      }
    }
  }
  EXPECT_GT(clamped, 10);
  EXPECT_GT(kept, 100);
}

/// Closed loop: the `driven` arm's TCP is driven at up to `speed` (m/s) into the other arm's wrist capsule
/// (chain link 5), which is held still, for 10 s; returns the arms' closest approach (m).
double closestApproach(DualArmModel& model, ArmRole driven, double speed, const CollisionConfig& config,
                       bool with_constraint) {
  const double dt = 0.004;
  const ArmRole held = driven == ArmRole::tool ? ArmRole::camera : ArmRole::tool;
  JointVector q, qd = JointVector::Zero();
  q << 0.263, -0.230, 0.010, -0.035, -0.530, 1.420, 0.969, -1.148, -0.736, 1.295, -0.182, 1.150, 1.272, 1.045;
  model.update(q, qd);
  CollisionConstraint collision("collision", &model, config, dt);
  JointLimitConstraint limits(&model, dt, 0.02);
  ActiveSetSolver solver;
  SafeQpSolve safe(solver, collision.maxRows());
  collision.update();
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  for (const PlacedCapsule& c : collision.capsules())
    if (!c.onBody() && c.role == held && c.link == 4) target = 0.5 * (c.a + c.b);
  const int d0 = offsetOf(driven), h0 = offsetOf(held);
  double closest = INFINITY;
  for (int k = 0; k < 2500; ++k) {
    model.update(q, qd);
    collision.update();
    QpProblem p(collision.maxRows());
    p.clearConstraints();
    // Driven: TCP acceleration towards the target (PD, saturated to `speed`); held: braked (weight 100).
    const ArmJacobian& J = model.tcpJacobian(driven);
    const Vector6d v = model.tcpVelocity(driven);
    const Eigen::Vector3d to = target - model.bMtcp(driven).translation();
    const Eigen::Vector3d v_ref = to.norm() > 1e-9
                                      ? Eigen::Vector3d(to.normalized() * std::min(speed, 2.0 * to.norm()))
                                      : Eigen::Vector3d::Zero();
    const Eigen::Vector3d a_ref = 10.0 * (v_ref - v.head<3>()) - model.tcpDrift(driven).head<3>();
    Eigen::Matrix<double, 3, kDof> A = Eigen::Matrix<double, 3, kDof>::Zero();
    A.middleCols<kArmDof>(d0) = J.topRows<3>();
    p.H = A.transpose() * A;
    p.c = -A.transpose() * a_ref;
    for (int i = h0; i < h0 + kArmDof; ++i) {
      p.H(i, i) += 100.0;
      p.c[i] += 100.0 * 5.0 * qd[i];
    }
    p.H += 1e-4 * QpMatrix::Identity();
    for (int i = d0; i < d0 + kArmDof; ++i)
      p.c[i] += 1e-4 * 2.0 * qd[i];
    limits.apply(p);
    if (with_constraint) collision.apply(p);
    const SafeQpResult r = safe.solve(p, qd, dt, {}, {0, p.rows()});
    qd += r.qdd * dt;
    q += qd * dt;
    collision.apply(p);  // the distances at this state
    closest = std::min(closest, collision.minArmDistance());
  }
  return closest;
}

/// The tool arm driven into the camera arm's wrist: with the constraint the capsules never come closer than
/// d_s, without it they run into each other.
TEST_F(CollisionRows, TheArmsStayApartWhenTheToolIsDrivenIntoTheCameraArm) {
  const CollisionConfig config;
  EXPECT_GE(closestApproach(model, ArmRole::tool, 0.1, config, true), config.security - 1e-3);
  EXPECT_LT(closestApproach(model, ArmRole::tool, 0.1, config, false), 0.005);
}

/// An arm pair closing fast gets its row from d_s + v^2 / a_b on (collision_arm_braking), so that stopping
/// it needs no more than a_b: two ticks of the camera arm closing on the tool arm at 0.6 m/s from 0.29 m
/// (beyond d_i): with the braking reach the closest pair has a row on the second tick, with the rows from
/// d_i alone it has none. (Before issue 27 this was a scenario's case, reach-through-box with seed 480531:
/// the arms ran 2.8 cm into each other; the whole body holds the arms apart there by other pairs now.)
TEST_F(CollisionRows, AFastSwingGetsItsRowsInTime) {
  const double dt = 0.004, speed = 0.6;
  const JointVector q0 = test::scenarioJoints();
  auto rowOfClosest = [&](const CollisionConfig& config, double* distance) {
    model.update(q0, JointVector::Zero());
    CollisionConstraint constraint("collision", &model, config, dt);
    constraint.update();
    QpProblem first(constraint.maxRows());
    constraint.apply(first);
    // The closest pair of the two arms' links from the elbows on, and its distance's gradient in the
    // camera arm's joints (central differences).
    int closest = -1;
    for (size_t k = 0; k < constraint.pairs().size(); ++k) {
      const CollisionPairState& p = constraint.pairs()[k];
      const PlacedCapsule &a = constraint.capsules()[p.first], &b = constraint.capsules()[p.second];
      if (p.kind != CollisionPairKind::arms || a.onBody() || b.onBody() || a.role == b.role || a.link < 2 ||
          b.link < 2)
        continue;
      if (closest < 0 || p.distance < constraint.pairs()[closest].distance) closest = static_cast<int>(k);
    }
    const CollisionPairState pair = constraint.pairs()[closest];
    auto distanceAt = [&](const JointVector& q) {
      model.update(q, JointVector::Zero());
      std::vector<PlacedCapsule> c;
      placeRobotCapsules(model, c);
      return segmentSegment(c[pair.first].a, c[pair.first].b, c[pair.second].a, c[pair.second].b).distance -
             c[pair.first].radius - c[pair.second].radius;
    };
    Eigen::Matrix<double, kArmDof, 1> g;
    for (int i = 0; i < kArmDof; ++i) {
      JointVector a = q0, b = q0;
      a[offsetOf(ArmRole::camera) + i] += 1e-6;
      b[offsetOf(ArmRole::camera) + i] -= 1e-6;
      g[i] = (distanceAt(a) - distanceAt(b)) / 2e-6;
    }
    // One tick later, closer by speed * dt.
    JointVector q1 = q0;
    q1.segment<kArmDof>(offsetOf(ArmRole::camera)) -= g * (speed * dt / g.squaredNorm());
    model.update(q1, JointVector::Zero());
    constraint.update();
    QpProblem second(constraint.maxRows());
    constraint.apply(second);
    *distance = constraint.pairs()[closest].distance;
    return constraint.pairs()[closest].row;
  };
  CollisionConfig config;
  double d = 0.0;
  EXPECT_GE(rowOfClosest(config, &d), 0) << d;
  EXPECT_GT(d, config.influence);  // beyond d_i: only the braking reach gives it a row
  EXPECT_LT(d, config.arm_reach_max);
  config.arm_braking = 0.0;
  EXPECT_LT(rowOfClosest(config, &d), 0) << d;
}

/// slideAround takes the shortest way out of the shadow of the box the tool arm is pushed into: moved across
/// the push in its direction, the capsules with a row (swept along the push) clear the boxes by their radius
/// plus d_s sooner than moved the other way. For a box on either side of the tool, and for two boxes whose
/// gap is narrower than the tool with d_s on each side: the way round the nearer box alone leads into the
/// other, and the two are one obstacle (the single-box rule fails these two scenes: the tool wedged in the
/// gap of cluttered-table). Across the push, no faster than it; nothing for a box beside the way.
TEST_F(CollisionRows, APushIsTurnedTheShortestWayAroundTheBoxes) {
  toStartPose();
  CollisionConfig config;
  CollisionConstraint constraint("collision", &model, config, 0.004);
  constraint.update();
  // The boxes stand 3 cm ahead (push +y) of the tool arm's front-most point.
  double y_front = -INFINITY, x_mid = 0, z_mid = 0;
  for (const PlacedCapsule& c : constraint.capsules()) {
    if (c.role != ArmRole::tool) continue;
    for (const Eigen::Vector3d& e : {c.a, c.b})
      if (e.y() + c.radius > y_front) {
        y_front = e.y() + c.radius;
        x_mid = e.x();
        z_mid = e.z();
      }
  }
  auto box = [&](double x_centre, double half_x) {  // tall: the ways around are to the sides
    return alignedBox(Eigen::Vector3d(x_centre, y_front + 0.03 + 0.02, z_mid),
                      Eigen::Vector3d(half_x, 0.02, 0.15));
  };
  const Eigen::Vector3d push(0, 0.05, 0);
  std::vector<int> touching;  // capsule indices with a row at the last slide()
  auto slide = [&](const std::vector<CollisionObject>& objects, SlideMemory* memory = nullptr) {
    constraint.setObjects(objects.data(), static_cast<int>(objects.size()));
    QpProblem problem(constraint.maxRows());
    constraint.apply(problem);
    touching.clear();
    for (const CollisionPairState& p : constraint.pairs())
      if (p.row >= 0 && p.kind == CollisionPairKind::object) touching.push_back(p.first);
    return slideAround(constraint, push, nullptr, memory);
  };
  auto clearingShift = [&](const std::vector<CollisionObject>& objects,
                           const Eigen::Vector3d& dir) -> double {
    const Eigen::Vector3d sweep = 0.3 * push.normalized();
    for (double s = 0.0; s <= 0.4; s += 0.001) {
      bool clear = true;
      for (int i : touching) {
        const PlacedCapsule& c = constraint.capsules()[i];
        const Eigen::Vector3d a = c.a + s * dir, b = c.b + s * dir;
        const Eigen::Vector3d swept[4] = {a, b, a + sweep, b + sweep};
        for (const CollisionObject& o : objects) {
          bool overlap = false;
          const ClosestPoints cp = convexDistance(swept, 4, o.points.data(), o.count, &overlap);
          clear = clear && !overlap && cp.distance >= c.radius + config.security - 1e-3;
        }
      }
      if (clear) return s;
    }
    return INFINITY;
  };
  const double gap = 0.02, half = 0.03, offset = gap / 2 + half;
  const std::vector<std::vector<CollisionObject>> scenes = {
      {box(x_mid + 0.01, half)},
      {box(x_mid - 0.01, half)},
      {box(x_mid + 0.005 + offset, half), box(x_mid + 0.005 - offset, half)},
      {box(x_mid - 0.005 + offset, half), box(x_mid - 0.005 - offset, half)}};
  for (size_t k = 0; k < scenes.size(); ++k) {
    const Eigen::Vector3d s = slide(scenes[k]);
    ASSERT_GT(s.norm(), 1e-3) << k;
    EXPECT_NEAR(s.y(), 0.0, 1e-9) << k;
    EXPECT_LE(s.norm(), push.norm() + 1e-12) << k;
    const double along = clearingShift(scenes[k], s.normalized()),
                 against = clearingShift(scenes[k], -s.normalized());
    EXPECT_TRUE(std::isfinite(along)) << k;
    EXPECT_LE(along, against + 1e-3) << k << ": " << along << " m this way, " << against << " m the other";
  }
  EXPECT_EQ(slide({box(x_mid + 0.5, half)}).norm(), 0.0);

  // Remembered: the first way is the shortest one, and it is remembered with the object it goes around.
  SlideMemory memory;
  for (size_t k = 0; k < scenes.size(); ++k) {
    memory = SlideMemory();
    const Eigen::Vector3d fresh = slide(scenes[k]), first = slide(scenes[k], &memory);
    EXPECT_NEAR((first - fresh).norm(), 0.0, 1e-12) << k;
    EXPECT_GE(memory.object, 0) << k;
    EXPECT_NEAR(memory.way.normalized().dot(first.normalized()), 1.0, 1e-9) << k;
  }
  // Nothing pushed into: forgotten.
  slide({box(x_mid + 0.5, half)}, &memory);
  EXPECT_EQ(memory.object, -1);
}

/// The box the tool is held at is the one gone around, not one farther off that the push heads for more
/// squarely: each pair's speed into its box counts as much as the slide blends it in (all of it at d_s,
/// nothing at d_i). By the speed alone the far box won, and its way round cancelled the operator's push
/// along the near box's face: cluttered case 76 (seed 1) stood held for 26 s and missed its goal.
TEST_F(CollisionRows, ThePushIsTurnedAroundTheBoxItIsHeldAt) {
  toStartPose();
  CollisionConfig config;
  CollisionConstraint constraint("collision", &model, config, 0.004);
  constraint.update();
  // The tool arm's front-most point along +y, on the capsule of this radius.
  Eigen::Vector3d front = Eigen::Vector3d::Constant(-INFINITY);
  double front_radius = 0.0;
  for (const PlacedCapsule& c : constraint.capsules()) {
    if (c.role != ArmRole::tool) continue;
    for (const Eigen::Vector3d& e : {c.a, c.b})
      if (e.y() + c.radius > front.y()) {
        front = e + Eigen::Vector3d(0, c.radius, 0);
        front_radius = c.radius;
      }
  }
  // A short wall 1.6 cm ahead of the front point, and a box 6 cm off that a push at 45 degrees heads for
  // squarely (its corner along the push from the capsule's axis end). Both tall: the ways round are to the
  // sides.
  const Eigen::Vector3d u = Eigen::Vector3d(1, 1, 0).normalized(), push = 0.05 * u;
  const Eigen::Vector3d axis_end = front - Eigen::Vector3d(0, front_radius, 0);
  const double half = 0.02;
  const std::vector<CollisionObject> objects = {
      alignedBox(front + Eigen::Vector3d(0.005, 0.016 + 0.005, 0), Eigen::Vector3d(0.025, 0.005, 0.15)),
      alignedBox(axis_end + (front_radius + 0.06) * u + Eigen::Vector3d(half, half, 0),
                 Eigen::Vector3d(half, half, 0.15))};
  constraint.setObjects(objects.data(), static_cast<int>(objects.size()));
  QpProblem problem(constraint.maxRows());
  constraint.apply(problem);
  // Per box: the nearest pair, the fastest push into it, and the most blocked speed (into it, blended).
  auto blend = [&](double d) {
    return std::clamp((config.influence - d) / (config.influence - config.security), 0.0, 1.0);
  };
  double nearest[2] = {INFINITY, INFINITY}, into[2] = {0, 0}, blocked[2] = {0, 0};
  for (int k = 0; k < constraint.toolContactPairs(); ++k) {  // the tool arm's pairs with the boxes
    const CollisionPairState& p = constraint.pairs()[k];
    if (p.row < 0 || p.kind != CollisionPairKind::object) continue;
    const double v = -push.dot(p.normal);
    nearest[p.second] = std::min(nearest[p.second], p.distance);
    into[p.second] = std::max(into[p.second], v);
    blocked[p.second] = std::max(blocked[p.second], v * blend(p.distance));
  }
  // The scene is what it says: held at the wall, the push into the far box faster.
  ASSERT_LT(nearest[0], config.security + 0.002);
  ASSERT_GT(nearest[1], 0.05);
  ASSERT_LT(nearest[1], config.influence);
  ASSERT_GT(into[1], into[0] + 0.01);
  SlideMemory memory;
  const Eigen::Vector3d s = slideAround(constraint, push, nullptr, &memory);
  EXPECT_EQ(memory.object, 0) << "the way goes round the box 6 cm off, not the wall the tool is held at";
  // At the wall's speed into it, all but blended in (the far box's would be under half of it).
  EXPECT_GT(s.norm(), 0.95 * into[0]) << blocked[1];
  EXPECT_NEAR(s.dot(push), 0.0, 1e-9);
}

/// Issue 27: with the tool a few centimetres above the table and a box standing on the table in its way,
/// the nearest way round the box was often under it, into the table (33 of 60 such scenes). The way is
/// never downwards now; against a wall on the table, wider and taller than any way round, there is no way:
/// the slide adds nothing and says so. (With the table left out of the rule, 3 of the 45 boxes are passed
/// under, into the table.)
TEST_F(CollisionRows, ThePushIsNeverTurnedIntoTheTable) {
  toStartPose();
  std::uniform_real_distribution<double> unit(0, 1);
  int turned = 0, walls = 0;
  for (int trial = 0; trial < 60; ++trial) {
    // The tool arm's lowest point 3-5 cm above the table.
    std::vector<PlacedCapsule> caps;
    placeCapsules(model, ArmRole::tool, caps);
    double lowest = INFINITY;
    for (const PlacedCapsule& c : caps)
      lowest = std::min(lowest, std::min(c.a.z(), c.b.z()) - c.radius);
    CollisionConfig config;
    config.table_height = lowest - 0.03 - 0.02 * unit(rng);
    CollisionConstraint constraint("collision", &model, config, 0.004);
    constraint.update();
    // A horizontal push in any direction, and a box on the table 2 cm ahead of the gripper's and the
    // fingers' front-most point (the arm's links above stand higher than the box).
    const double angle = 2 * M_PI * unit(rng);
    const Eigen::Vector3d u(std::cos(angle), std::sin(angle), 0.0), w = Eigen::Vector3d::UnitZ().cross(u);
    double front = -INFINITY;
    Eigen::Vector3d front_point = Eigen::Vector3d::Zero();
    for (const PlacedCapsule& c : constraint.capsules()) {
      if (c.onBody() || c.role != ArmRole::tool || c.link != kArmDof - 1) continue;
      for (const Eigen::Vector3d& e : {c.a, c.b})
        if (e.dot(u) + c.radius > front) {
          front = e.dot(u) + c.radius;
          front_point = e;
        }
    }
    const bool wall = trial % 4 == 3;
    // Wide and not much taller than the tool is above the table: the nearest edge of the box, as the
    // fingers see it along the push, is often its bottom one.
    const double half_width = wall ? 1.0 : 0.10 + 0.10 * unit(rng),
                 height = wall ? 1.5 : 0.15 + 0.06 * unit(rng);
    const Eigen::Vector3d base =
        front_point + u * (front - front_point.dot(u) + 0.02 + 0.02) + w * (0.02 * (2 * unit(rng) - 1));
    CollisionObject o;
    for (int k = 0; k < 8; ++k)
      o.points[o.count++] = Eigen::Vector3d(base.x(), base.y(), config.table_height) +
                            (k & 1 ? 0.02 : -0.02) * u + (k & 2 ? half_width : -half_width) * w +
                            Eigen::Vector3d(0, 0, k & 4 ? height : 0.0);
    o.seal();
    constraint.setObjects(&o, 1);
    QpProblem problem(constraint.maxRows());
    constraint.apply(problem);
    bool no_way = false;
    const Eigen::Vector3d s = slideAround(constraint, 0.05 * u, &no_way);
    if (wall) {
      EXPECT_TRUE(no_way) << trial;
      EXPECT_EQ(s.norm(), 0.0) << trial;
      ++walls;
      continue;
    }
    EXPECT_GE(s.z(), -1e-9) << trial << ": the way round leads down into the table";
    if (s.norm() > 1e-6) ++turned;
    EXPECT_FALSE(no_way && s.norm() > 0.0) << trial;
  }
  EXPECT_GT(turned, 30);  // the pushes do reach the boxes and are turned
  EXPECT_EQ(walls, 15);
}

TEST(SafeQpSolvePriority, SafetyRowsAreRelaxedOnlyAfterTheProtectedAndTheOthers) {
  // x in R^14, braking (qd = 0) is x = 0; bounds [-1.5, 5]. Each row: coefficients on x0..x3 and g.
  auto problem = [](const std::vector<std::pair<Eigen::Vector4d, double>>& rows) {
    QpProblem p(4);
    p.H = QpMatrix::Identity();
    p.c.setZero();
    p.lower.setConstant(-1.5);
    p.upper.setConstant(5);
    for (const auto& [e, g] : rows) {
      QpRow r = QpRow::Zero();
      r.head<4>() = e.transpose();
      p.appendRow(r, g);
    }
    return p;
  };
  ActiveSetSolver solver;
  SafeQpSolve safe(solver, 4);
  // 0 other x0 >= 1, 1 protected x0 + x2 <= -1, 2 safety x1 >= 1, 3 other x1 + x3 <= -1: infeasible in
  // the bounds; relaxing the two other rows to what braking gives is enough.
  const QpProblem a =
      problem({{{1, 0, 0, 0}, 1.0}, {{-1, 0, -1, 0}, 1.0}, {{0, 1, 0, 0}, 1.0}, {{0, -1, 0, -1}, 1.0}});
  SafeQpResult res = safe.solve(a, JointVector::Zero(), 0.004, {1, 1}, {2, 1});
  EXPECT_EQ(res.fallback, QpFallback::relaxed_lower);
  EXPECT_TRUE(safe.relaxed(a, 0));
  EXPECT_FALSE(safe.relaxed(a, 1));
  EXPECT_FALSE(safe.relaxed(a, 2));
  EXPECT_GE(res.qdd[1], 1.0 - 1e-9);
  EXPECT_LE(res.qdd[0] + res.qdd[2], -1.0 + 1e-9);
  // 0 other x0 >= 1, 1 protected x0 <= -1, 2 safety x1 >= 1: the protected row must give too, the safety
  // row does not.
  const QpProblem b = problem({{{1, 0, 0, 0}, 1.0}, {{-1, 0, 0, 0}, 1.0}, {{0, 1, 0, 0}, 1.0}});
  res = safe.solve(b, JointVector::Zero(), 0.004, {1, 1}, {2, 1});
  EXPECT_EQ(res.fallback, QpFallback::relaxed_protected);
  EXPECT_TRUE(safe.relaxed(b, 1));
  EXPECT_FALSE(safe.relaxed(b, 2));
  EXPECT_GE(res.qdd[1], 1.0 - 1e-9);
  // Without tiers (no protected, no safety rows) the same problem relaxes everything at once.
  res = safe.solve(b, JointVector::Zero(), 0.004);
  EXPECT_EQ(res.fallback, QpFallback::relaxed);
}

}  // namespace
}  // namespace clearview
