// The occlusion constraint (paper Section III): geometry, degenerate cases, rows against finite differences
// and against eqs. (13)-(15), soundness of the robust bound, and a closed-loop micro-scenario.

#include "robots/simulated_dual_arm.h"
#include "servo/active_set_solver.h"
#include "servo/convex_hull.h"
#include "servo/image_point.h"
#include "servo/joint_limit_constraint.h"
#include "servo/link_occluders.h"
#include "servo/master_tracking_task.h"
#include "servo/occlusion_constraint.h"
#include "servo/qp_assembly.h"
#include "servo/regulation_task.h"
#include "servo/safe_qp_solve.h"
#include "servo_test_support.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <map>
#include <tuple>

namespace clearview {
namespace {

constexpr double kDt = 1.0 / 250.0;

/// Does the segment o + s d, s in [0, 1) (its end excluded), meet the box |x| <= half (slab test, box frame)?
bool segmentMeetsBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& half) {
  double lo = 0, hi = 1 - 1e-9;
  for (int i = 0; i < 3; ++i) {
    double s0 = (-half[i] - o[i]) / d[i], s1 = (half[i] - o[i]) / d[i];
    if (s0 > s1) std::swap(s0, s1);
    lo = std::max(lo, s0);
    hi = std::min(hi, s1);
  }
  return lo <= hi;
}

PointMotion still(double u, double v) {
  PointMotion m;
  m.value << u, v;
  return m;
}

TEST(OcclusionGeometry, ParabolaCoefficientsExpandCriterion7) {
  const Eigen::Vector2d pa(10, 20), pb(50, -5), pt(30, 40), va(3, -1), vb(-2, 4), vt(1, 1);
  const double tb = 0.3;
  const ParabolaCoefficients c = parabolaCoefficients(pa, pb, pt, va, vb, vt, tb);
  for (double s : {0.0, 0.25, 0.6, 1.0}) {
    const Eigen::Vector2d ps = pa + s * (pb - pa), vs = va + s * (vb - va);
    const double direct = (pt - ps).squaredNorm() - tb * (pt - ps).dot(vs - vt);
    EXPECT_NEAR(c.value(s), direct, 1e-9);
  }
}

TEST(OcclusionGeometry, MinimiserFollowsTheSelectionRule) {
  ParabolaCoefficients convex;
  convex.alpha = 1;
  convex.beta = -1;  // vertex at 0.5
  EXPECT_DOUBLE_EQ(parabolaMinimiser(convex, 0, 1), 0.5);
  EXPECT_DOUBLE_EQ(parabolaMinimiser(convex, 0.7, 1), 0.7);  // clamped to the interval
  convex.beta = 3;                                           // vertex at -1.5
  EXPECT_DOUBLE_EQ(parabolaMinimiser(convex, 0, 1), 0.0);
  ParabolaCoefficients concave;
  concave.alpha = 1;
  concave.alpha_v = -3;  // alpha + alpha' < 0: minimum at an end
  concave.beta = 0.5;
  EXPECT_DOUBLE_EQ(parabolaMinimiser(concave, 0, 1), 1.0);
  ParabolaCoefficients linear;  // alpha + alpha' = 0 (p_a, p_b meet within t_b)
  linear.alpha = 2;
  linear.alpha_v = -2;
  linear.beta = -1;
  EXPECT_DOUBLE_EQ(parabolaMinimiser(linear, 0, 1), 1.0);
  linear.beta = 1;
  EXPECT_DOUBLE_EQ(parabolaMinimiser(linear, 0, 1), 0.0);
}

TEST(OcclusionGeometry, ConvexHullDropsInteriorCollinearAndDuplicatePoints) {
  const std::array<Eigen::Vector2d, 9> p = {
      Eigen::Vector2d(0, 0), {4, 0}, {4, 4}, {0, 4}, {2, 2}, {2, 0}, {4, 4}, {1, 3}, {0, 2}};
  std::array<int, 10> hull;
  std::array<int, 9> scratch;
  const int n = convexHull(p.data(), 9, hull.data(), scratch.data());
  ASSERT_EQ(n, 4);
  double area2 = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a = p[hull[i]], b = p[hull[(i + 1) % n]];
    area2 += a.x() * b.y() - b.x() * a.y();
  }
  EXPECT_DOUBLE_EQ(area2, 32.0);  // counter-clockwise (positive), area 16
  const std::array<Eigen::Vector2d, 3> same = {Eigen::Vector2d(1, 1), {1, 1}, {1, 1}};
  EXPECT_EQ(convexHull(same.data(), 3, hull.data(), scratch.data()), 1);
}

TEST(OcclusionGeometry, DepthClippingKeepsTheCloserPart) {
  double lo, hi;
  EXPECT_TRUE(clipByDepth({0, 0, 0.5}, {0.1, 0, 0.5}, 0.8, lo, hi));
  EXPECT_EQ(lo, 0.0);
  EXPECT_EQ(hi, 1.0);
  EXPECT_FALSE(clipByDepth({0, 0, 0.9}, {0.1, 0, 1.0}, 0.8, lo, hi));
  // Depth 0.5 -> 1.0 along the segment; the protected point at 0.75: the 3D midpoint (0.05, 0, 0.75).
  ASSERT_TRUE(clipByDepth({0, 0, 0.5}, {0.1, 0, 1.0}, 0.75, lo, hi));
  EXPECT_EQ(lo, 0.0);
  // Image of the 3D midpoint: x = 0.05/0.75 = 0.0667 on an image segment from 0 to 0.1: s = 2/3, not 1/2.
  EXPECT_NEAR(hi, 2.0 / 3.0, 1e-12);
  ASSERT_TRUE(clipByDepth({0.1, 0, 1.0}, {0, 0, 0.5}, 0.75, lo, hi));
  EXPECT_NEAR(lo, 1.0 / 3.0, 1e-12);
  EXPECT_EQ(hi, 1.0);
}

TEST(OcclusionGeometry, CoincidentSegmentEndsGiveThePointDistance) {
  const PointMotion a = still(10, 10), t = still(13, 14);
  SegmentCriterion c{&a, &a, &t, 0.3, 0.0, 0.0};
  const double s = c.minimiser(0, 1);
  EXPECT_NEAR(c.value(s), 25.0, 1e-12);
  Eigen::Matrix<double, 1, kDof> E;
  double g;
  EXPECT_NEAR(c.row(s, 5.0, E, g), 25.0, 1e-12);
  EXPECT_TRUE(E.allFinite() && std::isfinite(g));
}

/// A segment (a, b) and a point t at random image positions (within 100 px) with random rates (50 px/s).
std::array<PointMotion, 3> randomMovingSegment(std::mt19937& rng) {
  std::uniform_real_distribution<double> sym(-1, 1);
  std::array<PointMotion, 3> m;
  for (PointMotion& p : m) {
    p = still(100 * sym(rng), 100 * sym(rng));
    p.rate << 50 * sym(rng), 50 * sym(rng);
  }
  return m;
}

class Occlusion : public ::testing::Test {
 protected:
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  CameraIntrinsics camera = test::testCamera();
  std::mt19937 rng{31};

  /// A camera pose from which the scene below is in view.
  JointVector viewingConfiguration() const {
    JointVector q = JointVector::Zero();
    q.head<kArmDof>() << 0.0, -1.0, 0.0, 0.5, 0.0, 0.7, 0.0;
    q.tail<kArmDof>() << 0.0, -1.2, 0.0, 0.4, 0.0, 0.6, 0.0;
    return q;
  }

  /// Eight corners of a box centred at c (camera frame, at the current pose), half sizes h, in base frame.
  std::array<Eigen::Vector3d, 8> boxInView(const Eigen::Vector3d& c, const Eigen::Vector3d& h) const {
    std::array<Eigen::Vector3d, 8> v;
    for (int k = 0; k < 8; ++k)
      v[k] = model.bMc() *
             (c + Eigen::Vector3d(k & 1 ? h.x() : -h.x(), k & 2 ? h.y() : -h.y(), k & 4 ? h.z() : -h.z()));
    return v;
  }
};

TEST_F(Occlusion, PointOnAnEdgeOrInsideGetsAFiniteExitRowAndIsReported) {
  model.update(viewingConfiguration(), JointVector::Zero());
  const auto box = boxInView({0.0, 0.0, 0.5}, {0.05, 0.05, 0.05});
  OccluderProjection occ;
  occ.update(model, camera, box.data(), 8);
  ASSERT_GE(occ.hullSize(), 4);
  OcclusionConstraint c("occ", OcclusionConfig(), 1, 4, 64);
  c.setOccluders({{&occ, 0, kObjectOccluder}});
  // Behind the box, exactly at the image of a hull vertex (on the boundary), then at its centre.
  for (const Eigen::Vector2d& where : {occ.hullPoint(0).motion.value, occ.centroid().value}) {
    const Eigen::Vector2d xy = camera.toNormalized(where);
    const Eigen::Vector3d bP = model.bMc() * Eigen::Vector3d(xy.x() * 0.9, xy.y() * 0.9, 0.9);
    const PointMotion pm = imagePointMotionOfBasePoint(model, camera, bP, PointCarrier::world);
    c.setProtectedPoints({{&pm, 0.9, Eigen::Vector3d(xy.x() * 0.9, xy.y() * 0.9, 0.9), "point"}});
    QpProblem p;
    const double margin = c.apply(p);
    EXPECT_EQ(c.state(0), OcclusionState::inside);
    EXPECT_LE(margin, 1e-6);
    ASSERT_EQ(p.rows(), 1);
    EXPECT_TRUE(p.E.row(0).allFinite() && std::isfinite(p.g[0]));
    EXPECT_GT(p.E.row(0).norm(), 0.0);
    EXPECT_EQ(c.describeRow(0), "point inside occluder: exit row");
  }
  EXPECT_EQ(c.insideEvents(), 1);  // one entry into the state (it stayed inside)
  // In front of the whole box: no rows, state clear.
  const PointMotion front = imagePointMotionOfBasePoint(
      model, camera, model.bMc() * Eigen::Vector3d(0, 0, 0.3), PointCarrier::world);
  c.setProtectedPoints({{&front, 0.3, Eigen::Vector3d(0, 0, 0.3), "front"}});
  QpProblem p;
  c.apply(p);
  EXPECT_EQ(p.rows(), 0);
  EXPECT_EQ(c.state(0), OcclusionState::clear);
}

TEST_F(Occlusion, VertexBehindTheCameraIsClippedAtTheNearPlane) {
  model.update(viewingConfiguration(), JointVector::Zero());
  // A long box reaching from 0.4 m in front of the camera to 0.2 m behind it.
  const auto box = boxInView({0.1, 0.0, 0.1}, {0.03, 0.03, 0.3});
  OccluderProjection occ;
  occ.update(model, camera, box.data(), 8, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.05);
  ASSERT_GE(occ.hullSize(), 3);
  EXPECT_GE(occ.minDepth(), 0.05 - 1e-12);
  for (int i = 0; i < occ.hullSize(); ++i)
    EXPECT_TRUE(occ.hullPoint(i).motion.value.allFinite());
}

// Along simulated trajectories: the velocity-level row (12) reproduces criterion (7) at s-bar and equals the
// paper's eqs. (13)-(15); the acceleration row (16) predicts dF/dt at fixed s-bar (E, E-dot and g-dot) and,
// for the nominal parabola whose minimiser is unique, also the derivative of min_s F (envelope theorem).
struct EdgeRow {
  double F = 0, g = 0, s = 0;
  Eigen::Matrix<double, 1, kDof> E;
};

TEST_F(Occlusion, RowsMatchEquations13To15AndFiniteDifferences) {
  int rows_checked = 0, envelope_checked = 0;
  for (int n = 0; n < 60; ++n) {
    test::RandomState s = test::randomState(model, rng, 0.1);
    s.q = viewingConfiguration() + 0.05 * JointVector::Random();
    const bool robust = n % 2 == 1;
    model.update(s.q, s.qd);
    const auto box = boxInView({0.02, 0.01, 0.5}, {0.04, 0.03, 0.04});
    const Eigen::Vector3d tool_c = model.bMc().inverse() * model.bMtcp(ArmRole::tool).translation();
    const bool use_tool = tool_c.z() > 0.6;  // the tool behind the box: E_t != 0 (eq. 14)
    const Eigen::Vector3d bP = model.bMc() * Eigen::Vector3d(0.15, -0.05, 0.8);
    OcclusionConfig config;
    config.robust = robust;

    // Rows keyed by the edge's vertex ids; with `fixed`, evaluated at the given s instead of the minimiser.
    auto evaluate = [&](const std::map<int, EdgeRow>* fixed, bool check_paper) {
      std::map<int, EdgeRow> rows;
      OccluderProjection occ;
      occ.update(model, camera, box.data(), 8);
      const Eigen::Vector3d cT =
          model.bMc().inverse() * (use_tool ? Eigen::Vector3d(model.bMtcp(ArmRole::tool).translation()) : bP);
      const PointMotion pm =
          imagePointMotion(model, camera, cT, use_tool ? PointCarrier::tool : PointCarrier::world);
      SegmentCriterion crit{
          nullptr, nullptr, &pm, config.t_b, robust ? config.rho_p : 0.0, robust ? config.rho_v : 0.0};
      for (int i = 0; i < occ.hullSize(); ++i) {
        const auto& a = occ.hullPoint(i);
        const auto& b = occ.hullPoint((i + 1) % occ.hullSize());
        double lo, hi;
        if (!clipByDepth(a.cP, b.cP, cT.z(), lo, hi)) continue;
        const int key = occ.hullIndex(i) * 100 + occ.hullIndex((i + 1) % occ.hullSize());
        crit.a = &a.motion;
        crit.b = &b.motion;
        EdgeRow r;
        if (fixed) {
          if (!fixed->count(key)) continue;
          r.s = fixed->at(key).s;
        } else {
          r.s = crit.minimiser(lo, hi);
        }
        r.F = crit.row(r.s, config.delta, r.E, r.g);
        rows[key] = r;
        if (!check_paper || robust) continue;
        // Eqs. (13)-(15) literally, with P = [P_c P_t] the point Jacobians.
        const auto& Pa = a.motion.J;
        const auto& Pb = b.motion.J;
        const auto& Pt = pm.J;
        const Eigen::Vector2d ba = b.motion.value - a.motion.value, at = a.motion.value - pm.value;
        const double tb = config.t_b, sb = r.s;
        const Eigen::Matrix<double, 1, kArmDof> Ec =
            tb * (ba.transpose() * (Pb - Pa).leftCols<kArmDof>() * sb * sb +
                  (ba.transpose() * (Pa - Pt).leftCols<kArmDof>() +
                   at.transpose() * (Pb - Pa).leftCols<kArmDof>()) *
                      sb +
                  at.transpose() * (Pa - Pt).leftCols<kArmDof>());
        const Eigen::Matrix<double, 1, kArmDof> Et =
            -tb * (ba.transpose() * sb + at.transpose()) * Pt.rightCols<kArmDof>();
        const double g15 = -(ba.squaredNorm() * sb * sb + 2 * at.dot(ba) * sb + at.squaredNorm());
        Eigen::Matrix<double, 1, kDof> Evel;
        Evel << Ec, Et;
        const Eigen::Vector2d d = crit.d(sb);
        const Eigen::Matrix<double, 2, kDof> Jd = (Pa - Pt) + sb * (Pb - Pa);
        EXPECT_LT((Evel - tb * d.transpose() * Jd).norm(), 1e-9 * std::max(1.0, Evel.norm()));
        // The velocity-level row of eq. (12): E qd - g = criterion (7) at s-bar.
        EXPECT_NEAR(Evel.dot(model.qd()) - g15, r.F, 1e-6 * std::max(1.0, std::abs(r.F)));
        if (use_tool) {
          EXPECT_GT(Et.norm(), 0.0);
        }
      }
      return rows;
    };
    const std::map<int, EdgeRow> rows0 = evaluate(nullptr, true);
    const double h = 1e-3;
    const double ts[5] = {-2 * h, -h, 0, h, 2 * h};
    std::array<std::map<int, EdgeRow>, 5> at_fixed, at_min;
    for (int k = 0; k < 5; ++k) {
      model.update(s.q + s.qd * ts[k] + 0.5 * s.qdd * ts[k] * ts[k], s.qd + s.qdd * ts[k]);
      at_fixed[k] = evaluate(&rows0, false);
      at_min[k] = evaluate(nullptr, false);
    }
    model.update(s.q, s.qd);
    auto derivative = [&](const std::array<std::map<int, EdgeRow>, 5>& f, int key, double& out) {
      for (int k = 0; k < 5; ++k)
        if (!f[k].count(key)) return false;  // the edge appeared or vanished within the stencil
      out = (8 * (f[3].at(key).F - f[1].at(key).F) - (f[4].at(key).F - f[0].at(key).F)) / (12 * h);
      return true;
    };
    for (const auto& [key, r] : rows0) {
      const double predicted = r.E.dot(s.qdd) - r.g - config.delta * r.F;
      double rate;
      if (derivative(at_fixed, key, rate)) {
        EXPECT_NEAR(predicted, rate, 1e-5 * std::max(1.0, std::abs(rate)))
            << (robust ? "robust" : "nominal") << " edge " << key << " s " << r.s;
        ++rows_checked;
      }
      if (!robust && derivative(at_min, key, rate)) {
        EXPECT_NEAR(predicted, rate, 1e-4 * std::max(1.0, std::abs(rate)))
            << "envelope, edge " << key << " s " << r.s;
        ++envelope_checked;
      }
    }
  }
  std::printf("occlusion rows checked against finite differences: %d at fixed s, %d through the minimum\n",
              rows_checked, envelope_checked);
  EXPECT_GT(rows_checked, 100);
  EXPECT_GT(envelope_checked, 50);
}

// Soundness of eq. (17): wherever the robust criterion at its minimiser is >= 0, criterion (7) holds for
// every perturbation inside the bounds and every s of the segment.
TEST_F(Occlusion, RobustCriterionIsALowerBoundForEveryPerturbationInTheBounds) {
  std::uniform_real_distribution<double> unit(0, 1), sym(-1, 1);
  int samples = 0, nonnegative = 0;
  for (int n = 0; n < 400; ++n) {
    const auto [a, b, t] = randomMovingSegment(rng);
    SegmentCriterion robust{&a, &b, &t, 0.3, 1 + 4 * unit(rng), 10 + 40 * unit(rng)};
    const double Fr = robust.value(robust.minimiser(0, 1));
    if (Fr < 0) continue;
    ++nonnegative;
    for (int k = 0; k < 200; ++k, ++samples) {
      const double s = unit(rng);
      const double rp = robust.rho_p * std::sqrt(unit(rng)), ap = 2 * M_PI * unit(rng);
      const double rv = robust.rho_v * std::sqrt(unit(rng)), av = 2 * M_PI * unit(rng);
      const Eigen::Vector2d e = robust.d(s) + rp * Eigen::Vector2d(std::cos(ap), std::sin(ap));
      const Eigen::Vector2d ed = robust.dRate(s) + rv * Eigen::Vector2d(std::cos(av), std::sin(av));
      ASSERT_GE(e.squaredNorm() + 0.3 * e.dot(ed), -1e-9) << "sample " << n << "," << k;
    }
  }
  std::printf("robust bound checked on %d perturbed samples from %d segments with F_r >= 0\n", samples,
              nonnegative);
  EXPECT_GT(nonnegative, 100);
}

// Eq. (17) against its exact worst case, not samples: for fixed s and position error D (|D| <= rho_p), the
// inner minimum over the velocity error V (|V| <= rho_v) of e^T(d' + V), e = d + D, is e^T d' - rho_v |e|
// (V = -rho_v e/|e|); the outer minimum over D is found by a grid on the disc refined by coordinate search.
// F_r must lie below that minimum for every s (it is a bound).
TEST_F(Occlusion, RobustCriterionBoundsTheExactWorstCase) {
  std::uniform_real_distribution<double> unit(0, 1), sym(-1, 1);
  const double t_b = 0.3;
  double worst_gap = 0;
  int checked = 0;
  for (int n = 0; n < 60; ++n) {
    const auto [a, b, t] = randomMovingSegment(rng);
    const SegmentCriterion robust{&a, &b, &t, t_b, 1 + 4 * unit(rng), 10 + 40 * unit(rng)};
    for (int k = 0; k <= 20; ++k, ++checked) {
      const double s = k / 20.0;
      const Eigen::Vector2d d = robust.d(s), dd = robust.dRate(s);
      auto inner = [&](const Eigen::Vector2d& D) {
        const Eigen::Vector2d e = d + D;
        return e.squaredNorm() + t_b * (e.dot(dd) - robust.rho_v * e.norm());
      };
      Eigen::Vector2d best = Eigen::Vector2d::Zero();
      double exact = inner(best);
      for (int ir = 1; ir <= 10; ++ir)
        for (int ia = 0; ia < 72; ++ia) {
          const double r = robust.rho_p * ir / 10.0, ang = 2 * M_PI * ia / 72.0;
          const Eigen::Vector2d D(r * std::cos(ang), r * std::sin(ang));
          if (inner(D) < exact) {
            exact = inner(D);
            best = D;
          }
        }
      for (double step = robust.rho_p / 20; step > 1e-7; step /= 2)
        for (bool improved = true; improved;) {
          improved = false;
          for (const Eigen::Vector2d& dir : {Eigen::Vector2d(1, 0), Eigen::Vector2d(-1, 0),
                                             Eigen::Vector2d(0, 1), Eigen::Vector2d(0, -1)}) {
            Eigen::Vector2d D = best + step * dir;
            if (D.norm() > robust.rho_p) D *= robust.rho_p / D.norm();
            if (inner(D) < exact - 1e-12) {
              exact = inner(D);
              best = D;
              improved = true;
            }
          }
        }
      const double bound = robust.value(s);
      ASSERT_LE(bound, exact + 1e-9) << "segment " << n << " s " << s;
      // Relative to the criterion's own scale (|d|^2 and the t_b |d| |d'| term), as exact may cross zero.
      const double scale = d.squaredNorm() + t_b * d.norm() * (dd.norm() + robust.rho_v) + 1.0;
      worst_gap = std::max(worst_gap, (exact - bound) / scale);
    }
  }
  std::printf("robust bound against the exact worst case on %d (segment, s): worst relative gap %.3f\n",
              checked, worst_gap);
  EXPECT_GT(checked, 1000);
  // How conservative the bound is (the worst D and V taken apart) is reported, not asserted.
}

// "Hidden" is decided by the solid, not the nearest vertex (issue: a point 1 cm in front of the front face of
// a 5 x 5 x 12 cm box, seen from 45 degrees above, projects inside the outline and is deeper than the
// nearest vertex, yet is visible). OccluderProjection::hides() (a ray cast without faces) against the slab
// test of the line of sight through the box.
TEST_F(Occlusion, HiddenMeansTheSolidLiesOnTheLineOfSight) {
  // Camera frame: the box's centre 0.6 m ahead, its long axis tilted 45 degrees towards the camera.
  const double c45 = std::cos(M_PI / 4), s45 = std::sin(M_PI / 4);
  Eigen::Matrix3d R;  // box axes in the camera frame: x sideways, y "up" tilted, z towards the back
  R << 1, 0, 0, 0, c45, s45, 0, -s45, c45;
  const Eigen::Vector3d centre(0, 0, 0.6), half(0.025, 0.06, 0.025);
  std::array<Eigen::Vector3d, 8> cV, bV;
  for (int k = 0; k < 8; ++k) {
    cV[k] = centre + R * Eigen::Vector3d(k & 1 ? half.x() : -half.x(), k & 2 ? half.y() : -half.y(),
                                         k & 4 ? half.z() : -half.z());
    bV[k] = model.bMc() * cV[k];
  }
  OccluderProjection occ;
  occ.update(model, camera, bV.data(), 8);
  auto inside = [&](const Eigen::Vector3d& P) {
    const Eigen::Vector3d l = R.transpose() * (P - centre);
    return std::abs(l.x()) <= half.x() && std::abs(l.y()) <= half.y() && std::abs(l.z()) <= half.z();
  };
  auto marched = [&](const Eigen::Vector3d& P) {  // slab test of the segment camera -> P, box frame
    const Eigen::Vector3d o = R.transpose() * -centre, d = R.transpose() * P;
    double lo = 0, hi = 1 - 1e-9;
    for (int i = 0; i < 3; ++i) {
      if (std::abs(d[i]) < 1e-15) {
        if (std::abs(o[i]) > half[i]) return false;
        continue;
      }
      double s0 = (-half[i] - o[i]) / d[i], s1 = (half[i] - o[i]) / d[i];
      if (s0 > s1) std::swap(s0, s1);
      lo = std::max(lo, s0);
      hi = std::min(hi, s1);
    }
    return lo <= hi;
  };
  // The point: 1 cm in front of the front face's middle (towards the camera along the face normal).
  const Eigen::Vector3d front_normal = R * Eigen::Vector3d(0, 0, -1);
  const Eigen::Vector3d in_front = centre + R * Eigen::Vector3d(0, 0, -half.z()) + 0.01 * front_normal;
  ASSERT_TRUE(occ.contains(camera.toPixel(in_front.head<2>() / in_front.z())));
  EXPECT_GT(in_front.z(), occ.minDepth()) << "deeper than the nearest vertex";
  EXPECT_FALSE(occ.hides(in_front));
  EXPECT_TRUE(occ.hides(centre + R * Eigen::Vector3d(0, 0, half.z() + 0.01)));  // 1 cm behind the back face
  std::uniform_real_distribution<double> sym(-1, 1);
  int hidden = 0, n = 0;
  for (; n < 3000; ++n) {
    const Eigen::Vector3d P = centre + Eigen::Vector3d(0.08 * sym(rng), 0.08 * sym(rng), 0.1 * sym(rng));
    if (inside(P)) continue;
    const bool truth = marched(P);
    hidden += truth;
    ASSERT_EQ(occ.hides(P), truth) << "point " << P.transpose();
  }
  EXPECT_GT(hidden, 300);
  EXPECT_LT(hidden, n - 300);
}

// The outline of the occluder's part closer than a point (OccluderCut) is exact: a point is inside the cut
// outline at its own depth exactly when the solid lies on its line of sight. The paper's depth rule (clip
// the whole outline's edges) is not: with the point inside the occluder's depth range, part of the hidden
// region is bounded by the cut face alone, and points there are farther from every clipped edge than the
// occlusion margin suggests (the cluttered-table failures).
TEST_F(Occlusion, TheCutOutlineIsExactlyWhereAPointIsHidden) {
  // A box turned 30 degrees about two axes, seen from close by.
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  const Eigen::Vector3d centre(0.01, -0.02, 0.25), half(0.03, 0.05, 0.04);
  std::array<Eigen::Vector3d, 8> bV;
  for (int k = 0; k < 8; ++k)
    bV[k] = model.bMc() *
            (centre + R * Eigen::Vector3d(k & 1 ? half.x() : -half.x(), k & 2 ? half.y() : -half.y(),
                                          k & 4 ? half.z() : -half.z()));
  OccluderProjection occ;
  occ.update(model, camera, bV.data(), 8);
  auto solid = [&](const Eigen::Vector3d& P) {
    const Eigen::Vector3d l = R.transpose() * (P - centre);
    return (l.cwiseAbs() - half).maxCoeff() <= 0;
  };
  auto blocked = [&](const Eigen::Vector3d& P) {  // the segment camera -> P, in the box's frame
    return segmentMeetsBox(R.transpose() * -centre, R.transpose() * P, half);
  };
  OccluderCut cut, exact_cut;
  std::array<const PointMotion*, kMaxProjectedOccluderPoints + 1> outline{};
  std::uniform_real_distribution<double> sym(-1, 1);
  int hidden = 0, checked = 0, clipped_rule_blind = 0;
  for (int n = 0; n < 4000; ++n) {
    const Eigen::Vector3d P = centre + Eigen::Vector3d(0.07 * sym(rng), 0.07 * sym(rng), 0.06 * sym(rng));
    if (solid(P) || P.z() <= occ.minDepth() || P.z() >= occ.maxDepth()) continue;
    const Eigen::Vector2d p = camera.toPixel(P.head<2>() / P.z());
    // Rounding at the outline itself: leave a 1e-3 px band.
    ScalarMotion depth;
    depth.value(0) = P.z();
    ASSERT_TRUE(cut.build(occ, depth, false));
    // The exact crossing motion (occlusion_cut_motion = exact) places the same outline (its crossings
    // computed another way: a vertex all but on the hull may be in one and not the other).
    ASSERT_TRUE(exact_cut.build(occ, depth, true));
    for (int i = 0; i < exact_cut.hullSize(); ++i)
      outline[i] = &exact_cut.hullMotion(i);
    double sd_exact;
    const bool inside_exact = polygonContains(outline.data(), exact_cut.hullSize(), p, &sd_exact);
    for (int i = 0; i < cut.hullSize(); ++i)
      outline[i] = &cut.hullMotion(i);
    double sd;
    const bool inside = polygonContains(outline.data(), cut.hullSize(), p, &sd);
    if (std::abs(sd) < 1e-3) continue;
    const bool truth = blocked(P);
    ++checked;
    hidden += truth;
    ASSERT_EQ(inside, truth) << "point " << P.transpose() << " at " << sd << " px from the cut outline";
    if (std::abs(sd_exact) >= 1e-3) {
      ASSERT_EQ(inside_exact, truth) << "point " << P.transpose() << " (exact crossing motion)";
    }
    // The depth rule's margin: distance to the closer parts of the whole outline's edges.
    double clipped = INFINITY;
    for (int i = 0; i < occ.hullSize(); ++i) {
      const auto& a = occ.hullPoint(i);
      const auto& b = occ.hullPoint((i + 1) % occ.hullSize());
      double lo, hi;
      if (clipByDepth(a.cP, b.cP, P.z(), lo, hi))
        clipped = std::min(clipped, distanceToSegment(p, a.motion.value, b.motion.value, lo, hi));
    }
    clipped_rule_blind += truth && !occ.contains(p) ? 0 : (truth && clipped > 20.0);
  }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(hidden, 200);
  EXPECT_LT(hidden, checked - 200);
  EXPECT_GT(clipped_rule_blind, 10) << "hidden points more than 20 px from every clipped edge";
}

// The cut's crossings move as the crossing does: where a segment between two of the box's vertices reaches
// the protected point's depth, the crossing slides along the segment as the camera and the point move.
// cutCrossingMotion against finite differences of the exact crossing along simulated trajectories, close to
// the camera (where the slide is fast); the crossing held at a fixed image parameter, as the cut's points
// moved before, is far off there.
TEST_F(Occlusion, CutCrossingsMoveAsTheCrossingDoes) {
  const auto box = [&] { return boxInView({0.02, 0.01, 0.12}, {0.03, 0.03, 0.05}); };
  int checked = 0;
  double worst = 0, worst_fixed = 0;
  for (int n = 0; n < 40; ++n) {
    test::RandomState s = test::randomState(model, rng, 0.3);
    s.q = viewingConfiguration() + 0.05 * JointVector::Random();
    model.update(s.q, s.qd);
    const std::array<Eigen::Vector3d, 8> bV = box();
    const Eigen::Vector3d bP = model.bMc() * Eigen::Vector3d(0.01, 0.0, 0.12);  // the plane's point
    // The exact crossing of vertices i -> j with the plane through bP, at the model's state.
    auto exact = [&](int i, int j) {
      const Eigen::Isometry3d cMb = model.bMc().inverse();
      const Eigen::Vector3d a = cMb * bV[i], b = cMb * bV[j];
      const double z = (cMb * bP).z(), sigma = (z - a.z()) / (b.z() - a.z());
      const Eigen::Vector3d C = a + sigma * (b - a);
      return Eigen::Vector2d(camera.toPixel(C.head<2>() / C.z()));
    };
    auto motionAt = [&](int i, int j) {
      const Eigen::Isometry3d cMb = model.bMc().inverse();
      ScalarMotion da, db, dz;
      const PointMotion a = imagePointMotion(model, camera, cMb * bV[i], PointCarrier::world,
                                             Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), &da);
      const PointMotion b = imagePointMotion(model, camera, cMb * bV[j], PointCarrier::world,
                                             Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), &db);
      imagePointMotion(model, camera, cMb * bP, PointCarrier::world, Eigen::Vector3d::Zero(),
                       Eigen::Vector3d::Zero(), &dz);
      return std::make_tuple(cutCrossingMotion(a, da, b, db, dz), a, b);
    };
    const Eigen::Isometry3d cMb = model.bMc().inverse();
    const double z = (cMb * bP).z();
    const double h = 1e-4;
    const double ts[5] = {-2 * h, -h, 0, h, 2 * h};
    for (int i = 0; i < 8; ++i)
      for (int j = 0; j < 8; ++j) {
        if (!((cMb * bV[i]).z() < z - 1e-3 && (cMb * bV[j]).z() > z + 1e-3)) continue;
        model.update(s.q, s.qd);
        const auto [m, a, b] = motionAt(i, j);
        ASSERT_LT((m.value - exact(i, j)).norm(), 1e-9);
        std::array<Eigen::Vector2d, 5> value, rate;
        for (int k = 0; k < 5; ++k) {
          model.update(s.q + s.qd * ts[k] + 0.5 * s.qdd * ts[k] * ts[k], s.qd + s.qdd * ts[k]);
          value[k] = exact(i, j);
          rate[k] = std::get<0>(motionAt(i, j)).rate;
        }
        auto fd = [&](const std::array<Eigen::Vector2d, 5>& f) {
          return Eigen::Vector2d((8 * (f[3] - f[1]) - (f[4] - f[0])) / (12 * h));
        };
        const Eigen::Vector2d v = fd(value), acc = fd(rate);
        EXPECT_LT((m.rate - v).norm(), 1e-5 * std::max(1.0, v.norm())) << "pair " << i << "-" << j;
        EXPECT_LT((m.J * s.qdd + m.drift - acc).norm(), 1e-4 * std::max(1.0, acc.norm()))
            << "pair " << i << "-" << j;
        worst = std::max(worst, (m.rate - v).norm() / std::max(1.0, v.norm()));
        const double s_fixed = nearestOnSegment(m.value, a.value, b.value);
        const Eigen::Vector2d fixed = a.rate + s_fixed * (b.rate - a.rate);
        worst_fixed = std::max(worst_fixed, (fixed - v).norm() / std::max(1.0, v.norm()));
        ++checked;
      }
  }
  model.update(viewingConfiguration(), JointVector::Zero());
  std::printf("cut crossings checked: %d; worst relative rate error %.2g (held at a fixed parameter: %.2g)\n",
              checked, worst, worst_fixed);
  EXPECT_GT(checked, 100);
  EXPECT_GT(worst_fixed, 0.1);
}

// The robust criterion rises with the distance to the edge everywhere. As derived first, its distance
// term (|d| - rho_p)_+^2 - t_b rho_v (|d| + rho_p) was least at n* = rho_p + t_b rho_v / 2 and fell towards
// n* from below: a point within n* of an edge satisfied its row by coming nearer (the tool arm's wrist ran
// over the TCP so). Below n* the term is mirrored downwards, continuous with its slope, and stays below the
// derived bound (so the soundness tests above still hold).
TEST(OcclusionGeometry, TheRobustDistanceTermRisesWithTheDistance) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int k = 0; k < 200; ++k) {
    SegmentCriterion crit;
    crit.t_b = 0.1 + 0.5 * unit(rng);
    crit.rho_p = k % 10 == 0 ? 0.0 : 5 * unit(rng);
    crit.rho_v = k % 7 == 0 ? 0.0 : 40 * unit(rng);
    double previous = -INFINITY;
    for (double n = 0; n < 60; n += 0.05) {
      const DistanceTerm t = crit.distanceTerm(n);
      const double shrunk = std::max(n - crit.rho_p, 0.0);
      const double derived = shrunk * shrunk - crit.t_b * crit.rho_v * (n + crit.rho_p);
      EXPECT_LE(t.value, derived + 1e-9) << "n " << n;
      EXPECT_GE(t.slope, 0.0) << "n " << n;
      EXPECT_GT(t.value, previous) << "n " << n;
      const double e = 1e-6;
      EXPECT_NEAR(t.slope, (crit.distanceTerm(n + e).value - crit.distanceTerm(n - e).value) / (2 * e), 1e-5);
      if (n >= crit.rho_p + 0.5 * crit.t_b * crit.rho_v) {
        EXPECT_NEAR(t.value, derived, 1e-9);
      }
      previous = t.value;
    }
  }
}

// The row below n* predicts the criterion's rate: points within n* of a segment, moving with random
// Jacobians and drifts, F_r at fixed s along the motion against the row's E qdd + rest (as the test above
// does on the robot, where points this near an edge seldom occur).
TEST(OcclusionGeometry, TheRowBelowTheKneePredictsTheCriterionsRate) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> unit(0, 1), sym(-1, 1);
  int checked = 0;
  for (int k = 0; k < 200; ++k) {
    std::array<PointMotion, 3> m;
    for (PointMotion& p : m) {
      p.value << 100 * sym(rng), 100 * sym(rng);
      p.rate << 30 * sym(rng), 30 * sym(rng);
      p.J = Eigen::Matrix<double, 2, kDof>::Random() * 50;
      p.drift << 100 * sym(rng), 100 * sym(rng);
    }
    // The protected point within n* of the segment's middle.
    const Eigen::Vector2d mid = 0.5 * (m[0].value + m[1].value),
                          along = (m[1].value - m[0].value).normalized();
    const double t_b = 0.3, rho_p = 1 + 3 * unit(rng), rho_v = 10 + 30 * unit(rng), delta = 8;
    const double knee = rho_p + 0.5 * t_b * rho_v;
    m[2].value = mid + knee * unit(rng) * Eigen::Vector2d(-along.y(), along.x());
    const JointVector qdd = JointVector::Random();
    auto at = [&](double tau) {
      std::array<PointMotion, 3> q = m;
      for (int i = 0; i < 3; ++i) {
        const Eigen::Vector2d acc = m[i].J * qdd + m[i].drift;
        q[i].value = m[i].value + m[i].rate * tau + 0.5 * acc * tau * tau;
        q[i].rate = m[i].rate + acc * tau;
      }
      return q;
    };
    const SegmentCriterion crit{&m[0], &m[1], &m[2], t_b, rho_p, rho_v};
    const double s = 0.5;
    if (!(crit.d(s).norm() < knee)) continue;
    Eigen::Matrix<double, 1, kDof> E;
    double g;
    const double F = crit.row(s, delta, E, g);
    const double predicted = E.dot(qdd) - g - delta * F;
    const double h = 1e-5;
    const auto plus = at(h), minus = at(-h);
    const SegmentCriterion cp{&plus[0], &plus[1], &plus[2], t_b, rho_p, rho_v};
    const SegmentCriterion cm{&minus[0], &minus[1], &minus[2], t_b, rho_p, rho_v};
    const double rate = (cp.value(s) - cm.value(s)) / (2 * h);
    EXPECT_NEAR(predicted, rate, 1e-4 * std::max(1.0, std::abs(rate))) << "case " << k;
    EXPECT_NEAR(F, crit.value(s), 1e-9);
    ++checked;
  }
  EXPECT_GT(checked, 150);
}

/// The criterion the constraint evaluates for point pm with this config (its edge still to set).
SegmentCriterion criterionOf(const PointMotion& pm, const OcclusionConfig& config) {
  return {nullptr,
          nullptr,
          &pm,
          config.t_b,
          config.robust ? config.rho_p : 0.0,
          config.robust ? config.rho_v : 0.0};
}

// Pruning (OcclusionConfig::prune_margin) drops only edges along which the criterion stays positive, and
// row counts follow what is near the point, not how many occluders there are.
TEST_F(Occlusion, FarEdgesArePrunedAndOnlyThose) {
  int pruned_total = 0;
  for (int n = 0; n < 40; ++n) {
    test::RandomState s = test::randomState(model, rng, 0.1);
    s.q = viewingConfiguration() + 0.05 * JointVector::Random();
    model.update(s.q, s.qd);
    // Eight boxes spread across the view, one of them near the protected point's line of sight.
    std::array<OccluderProjection, 8> occ;
    std::vector<OccluderRef> refs;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d c(-0.2 + 0.057 * k, (k % 2 ? 0.08 : -0.08) + (k == 3 ? 0.06 : 0.0), 0.5);
      const auto box = boxInView(c, {0.02, 0.02, 0.02});
      occ[k].update(model, camera, box.data(), 8, Eigen::Vector3d(0.01 * k, 0, 0));
      refs.push_back({&occ[k], k, kObjectOccluder});
    }
    const Eigen::Vector3d cT(-0.2 + 0.057 * 3 + 0.04, 0.0, 0.8);
    const PointMotion pm = imagePointMotion(model, camera, cT, PointCarrier::world);
    OcclusionConfig pruning;
    pruning.robust = n % 2 == 0;
    OcclusionConfig all = pruning;
    all.prune_margin = 0;
    OcclusionConstraint with("occ", pruning, 8, 4, 64), without("occ", all, 8, 4, 64);
    for (OcclusionConstraint* c : {&with, &without}) {
      c->setOccluders(refs);
      c->setProtectedPoints({{&pm, cT.z(), cT, "point", 0u}});
    }
    QpProblem p_with(400), p_without(400);
    const double m_with = with.apply(p_with), m_without = without.apply(p_without);
    EXPECT_DOUBLE_EQ(m_with, m_without) << "pruning does not change the margin";
    EXPECT_EQ(p_with.rows() + with.prunedEdges(), p_without.rows());
    pruned_total += with.prunedEdges();
    // Rows laid out occluder by occluder, each block within the whole.
    int sum = 0;
    for (int k = 0; k < 8; ++k) {
      const RowRange r = without.rowsOfOccluder(k);
      EXPECT_EQ(r.first, sum);
      // Unpruned and outside every box, occluder k's rows are the edges of its outline in order.
      for (int e = 0; e < r.count; ++e)
        EXPECT_EQ(without.describeRow(r.first + e),
                  "point behind occluder" + (k == 0 ? std::string() : std::to_string(k + 1)) + ", edge " +
                      std::to_string(e) + " of " + std::to_string(r.count));
      sum += r.count;
      EXPECT_GE(without.marginOf(k), m_without);
    }
    EXPECT_EQ(sum, p_without.rows());
    // The far boxes' edges are all pruned: what is left is (at most) the near box's.
    EXPECT_LE(p_with.rows(),
              with.rowsOfOccluder(3).count + with.rowsOfOccluder(2).count + with.rowsOfOccluder(4).count);
    EXPECT_LT(p_with.rows(), p_without.rows() / 2);
    // Every pruned edge has F_r > 0 all along it (the documented bound), checked on a fine grid.
    SegmentCriterion crit = criterionOf(pm, pruning);
    for (int k = 0; k < 8; ++k)
      for (int i = 0; i < occ[k].hullSize(); ++i) {
        crit.a = &occ[k].hullPoint(i).motion;
        crit.b = &occ[k].hullPoint((i + 1) % occ[k].hullSize()).motion;
        const double distance = distanceToSegment(pm.value, crit.a->value, crit.b->value);
        const double rate = std::max(crit.dRate(0).norm(), crit.dRate(1).norm());
        if (distance - crit.rho_p - pruning.t_b * (rate + crit.rho_v) <= pruning.prune_margin) continue;
        for (int g = 0; g <= 100; ++g)
          ASSERT_GT(crit.value(g / 100.0), 0.0) << "a pruned edge of box " << k;
      }
  }
  EXPECT_GT(pruned_total, 40 * 20);
}

/// No pruning, rows beside the minimiser at 0.06 of the edge.
OcclusionConfig sideRowsConfig() {
  OcclusionConfig config;
  config.prune_margin = 0;
  config.side_row_spacing = 0.06;
  return config;
}

/// The rows of one point (camera frame cT, image motion pm) behind one occluder.
void guardOnePoint(OcclusionConstraint& c, const OccluderProjection& occ, const PointMotion& pm,
                   const Eigen::Vector3d& cT, QpProblem& p) {
  c.setOccluders({{&occ, 0, kObjectOccluder}});
  c.setProtectedPoints({{&pm, cT.z(), cT, "point", 0u}});
  c.apply(p);
}

// The robust form writes, for every guarded edge, the criterion's row at its minimiser and at the minimiser
// -/+ side_row_spacing (those inside the edge), in that order; the nominal form (a parabola in s, whose
// minimum the envelope theorem follows) only the first.
TEST_F(Occlusion, SideRowsAreTheCriterionsRowsBesideTheMinimiser) {
  int sides = 0, clipped = 0;
  for (int n = 0; n < 40; ++n) {
    test::RandomState s = test::randomState(model, rng, 0.1);
    s.q = viewingConfiguration() + 0.05 * JointVector::Random();
    model.update(s.q, s.qd);
    OccluderProjection occ;
    const auto box = boxInView(Eigen::Vector3d(-0.03, 0.02, 0.5), {0.02, 0.02, 0.02});
    occ.update(model, camera, box.data(), 8, Eigen::Vector3d(0.01, 0, 0));
    const Eigen::Vector3d cT(0.0, 0.0, 0.8);
    const PointMotion pm = imagePointMotion(model, camera, cT, PointCarrier::world);
    OcclusionConfig config = sideRowsConfig();
    config.robust = n % 2 == 0;
    OcclusionConstraint c("occ", config, 1, 1, 16);
    QpProblem p(c.rowCapacity());
    guardOnePoint(c, occ, pm, cT, p);
    if (c.state(0, 0) != OcclusionState::guarded) continue;
    SegmentCriterion crit = criterionOf(pm, config);
    int row = 0;
    for (int i = 0; i < occ.hullSize(); ++i) {
      crit.a = &occ.hullPoint(i).motion;
      crit.b = &occ.hullPoint((i + 1) % occ.hullSize()).motion;
      const double s_min = crit.minimiser(0, 1);
      std::vector<double> at = {s_min};
      if (config.robust)
        for (double side : {s_min - config.side_row_spacing, s_min + config.side_row_spacing}) {
          if (side >= 0 && side <= 1)
            at.push_back(side);
          else
            ++clipped;
        }
      for (double sv : at) {
        Eigen::Matrix<double, 1, kDof> E;
        double g;
        crit.row(sv, config.delta, E, g);
        ASSERT_LT(row, p.rows());
        EXPECT_TRUE(p.E.row(row).isApprox(E, 1e-12)) << "edge " << i << " s " << sv;
        EXPECT_NEAR(p.g[row], g, 1e-9 * (1 + std::abs(g)));
        EXPECT_EQ(c.describeRow(row), "point behind occluder, edge " + std::to_string(i) + " of " +
                                          std::to_string(occ.hullSize()));
        ++row;
      }
      sides += static_cast<int>(at.size()) - 1;
    }
    EXPECT_EQ(row, p.rows());
  }
  EXPECT_GT(sides, 100);
  EXPECT_GT(clipped, 0);
  // An outline cut by the near plane (a box from 4 to 8 cm deep beside the lens) keeps one row per edge:
  // its crossings' motion is approximate.
  model.update(viewingConfiguration(), JointVector::Zero());
  const auto near_box = boxInView(Eigen::Vector3d(0.04, 0.0, 0.06), {0.015, 0.015, 0.02});
  OccluderProjection cut;
  cut.update(model, camera, near_box.data(), 8);
  ASSERT_TRUE(cut.cutByNearPlane());
  const Eigen::Vector3d cT(0.0, 0.0, 0.8);
  const PointMotion pm = imagePointMotion(model, camera, cT, PointCarrier::world);
  OcclusionConstraint c("occ", sideRowsConfig(), 1, 1, 32);
  QpProblem p(c.rowCapacity());
  guardOnePoint(c, cut, pm, cT, p);
  ASSERT_EQ(c.state(0, 0), OcclusionState::guarded);
  EXPECT_GT(p.rows(), 0);
  EXPECT_LE(p.rows(), cut.hullSize());
}

/// Closed loop, camera arm only (E_t = 0), as in the paper's scenario: a point 0.9 m away moves sideways
/// (known velocity) so that it passes behind a box 0.45 m away, while the camera keeps the point's image
/// where it started. Camera rotations move both images alike; only a translation (parallax) can keep the line
/// of sight clear. Returns the ticks at which the point was hidden (ground truth: behind the box and inside
/// its true image polygon). `noise_px` perturbs the measured point and box vertices every tick (uniform in a
/// disc of that radius).
int runMicroScenario(DualArmModel& model, const CameraIntrinsics& camera, const JointVector& q0,
                     bool constrained, bool robust, double noise_px, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  auto noise = [&]() {
    const double r = noise_px * std::sqrt(unit(rng)), a = 2 * M_PI * unit(rng);
    return Eigen::Vector2d(r * std::cos(a), r * std::sin(a));
  };
  model.update(q0, JointVector::Zero());
  const Eigen::Vector3d start = model.bMc() * Eigen::Vector3d(-0.10, 0.0, 0.9);
  const Eigen::Vector3d velocity = model.bMc().linear() * Eigen::Vector3d(0.06, 0.0, 0.0);  // m/s
  std::array<Eigen::Vector3d, 8> box;
  for (int k = 0; k < 8; ++k)
    box[k] = model.bMc() * Eigen::Vector3d(0.02 + (k & 1 ? 0.03 : -0.03), k & 2 ? 0.06 : -0.06,
                                           0.45 + (k & 4 ? 0.03 : -0.03));

  SimulatedDualArm sim(model, q0);
  PointMotion point;
  RegulationTask<2> hold("hold", &point, TaskGains::critical(4.0));
  {
    const Eigen::Vector3d c0 = model.bMc().inverse() * start;
    hold.setReference(camera.toPixel({c0.x() / c0.z(), c0.y() / c0.z()}));
  }
  JointDampingTask damping("joint_damping", &model, 5.0);
  JointLimitConstraint limits(&model, kDt);
  OccluderProjection measured, truth;
  OcclusionConfig config;
  config.robust = robust;
  config.rho_p = 2.5 * noise_px + 0.5;
  config.rho_v = 20.0;
  OcclusionConstraint occlusion("occlusion", config, 1, 4, 64);
  occlusion.setOccluders({{&measured, 0, kObjectOccluder}});
  ActiveSetSolver solver;
  SafeQpSolve safe(solver);
  QpAssembly assembly;
  int hidden = 0;
  for (int k = 0; k < 750; ++k) {
    const RobotState st = sim.state();
    model.update(st.q, st.qd);
    const Eigen::Vector3d target = start + velocity * st.time;
    truth.update(model, camera, box.data(), 8);
    const Eigen::Vector3d cT = model.bMc().inverse() * target;
    if (cT.z() > truth.maxDepth() && truth.contains(camera.toPixel({cT.x() / cT.z(), cT.y() / cT.z()})))
      ++hidden;
    // Measurements: true image points plus noise, with true depths.
    std::array<Eigen::Vector2d, 8> uv;
    std::array<double, 8> depth;
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d c = model.bMc().inverse() * box[i];
      uv[i] = camera.toPixel({c.x() / c.z(), c.y() / c.z()}) + noise();
      depth[i] = c.z();
    }
    measured.updateFromImage(model, camera, uv.data(), depth.data(), 8);
    const Eigen::Vector2d xyT =
        camera.toNormalized(camera.toPixel({cT.x() / cT.z(), cT.y() / cT.z()}) + noise());
    point = imagePointMotion(model, camera, Eigen::Vector3d(xyT.x() * cT.z(), xyT.y() * cT.z(), cT.z()),
                             PointCarrier::world, velocity);
    occlusion.setProtectedPoints(
        {{&point, cT.z(), Eigen::Vector3d(xyT.x() * cT.z(), xyT.y() * cT.z(), cT.z()), "point"}});
    assembly.begin();
    assembly.addTask(hold, 1.0);
    assembly.addTask(damping, 1e-3);
    assembly.addConstraint(limits, ConstraintRole::limits);
    if (constrained) assembly.addConstraint(occlusion, ConstraintRole::protects_view);
    const SafeQpResult r = safe.solve(assembly.finish(), st.qd, kDt);
    JointVector qdd = r.qdd;
    qdd.tail<kArmDof>().setZero();  // camera arm only
    sim.send(test::accelerationCommand(qdd));
    sim.step(kDt);
  }
  return hidden;
}

/// Drives the tool arm's joint velocities to a reference (the operator, in joint space): A = [0 I], b =
/// k (qd_ref - qd_t).
class ToolJointVelocityTask final : public Task {
 public:
  ToolJointVelocityTask(const DualArmModel* model, const ArmVector* reference, double gain)
      : Task("tool_joint_velocity"), model_(model), reference_(reference), gain_(gain) {}
  int dimension() const override { return kArmDof; }
  void compute(TaskRows& rows) const override {
    rows.resize(kArmDof);
    rows.A.setZero();
    rows.A.rightCols<kArmDof>().setIdentity();
    rows.b = gain_ * (*reference_ - model_->qd().tail<kArmDof>());
  }

 private:
  const DualArmModel* model_;
  const ArmVector* reference_;
  double gain_;
};

/// Closed loop with the tool arm as the occluder: the operator swings the tool arm (its shoulder joint) so
/// that its forearm sweeps across the line of sight to a static point 20 cm behind it, while the camera
/// keeps the point's image where it was. The occlusion rows of the forearm's box carry the tool arm's
/// columns (the segment moves with it); the QP may hold the tool arm back or move the camera. Returns the
/// ticks the point was hidden (ground truth: the segment camera -> point through a link box), and the
/// tool arm's shoulder travel (rad) in `travel`.
int runLinkMicroScenario(DualArmModel& model, const CameraIntrinsics& camera, const JointVector& q0,
                         bool constrained, double& travel) {
  model.update(q0, JointVector::Zero());
  const std::vector<LinkBox>& boxes = model.description().arm(model.sideOf(ArmRole::tool)).link_boxes;
  const LinkBox& forearm = boxes.at(0);
  ArmVector reference = ArmVector::Zero();
  reference[0] = 0.25;  // rad/s, the shoulder
  // Where the forearm's image goes: its centroid's image velocity with the tool arm at the reference speed.
  JointVector qd = JointVector::Zero();
  qd.tail<kArmDof>() = reference;
  model.update(q0, qd);
  OccluderProjection link;
  updateLinkOccluder(model, camera, forearm, link);
  EXPECT_GE(link.hullSize(), 3) << "the forearm is not in view: the scenario shows nothing";
  const Eigen::Vector2d c = link.centroid().value, v = link.centroid().rate;
  double radius = 0;
  for (int i = 0; i < link.hullSize(); ++i)
    radius = std::max(radius, (link.hullPoint(i).motion.value - c).norm());
  const Eigen::Vector2d p = c + (radius + 40.0) * v.normalized();
  const double Z = link.maxDepth() + 0.2;
  const Eigen::Vector2d xy = camera.toNormalized(p);
  const Eigen::Vector3d target = model.bMc() * Eigen::Vector3d(xy.x() * Z, xy.y() * Z, Z);
  model.update(q0, JointVector::Zero());

  SimulatedDualArm sim(model, q0);
  PointMotion point;
  RegulationTask<2> hold("hold", &point, TaskGains::critical(4.0));
  hold.setReference(p);
  ToolJointVelocityTask tool_arm(&model, &reference, 10.0);
  JointDampingTask damping("joint_damping", &model, 5.0);
  JointLimitConstraint limits(&model, kDt);
  OcclusionConfig config;
  OcclusionConstraint occlusion("occlusion", config, 1, 4, 64);
  occlusion.setOccluders({{&link, 0, kArmLinkOccluder}});
  ActiveSetSolver solver;
  SafeQpSolve safe(solver);
  QpAssembly assembly;
  int hidden = 0;
  for (int k = 0; k < 750; ++k) {
    const RobotState st = sim.state();
    model.update(st.q, st.qd);
    // Ground truth: the segment camera -> target through any link box (slab test in the box's frame).
    for (const LinkBox& box : boxes) {
      const Eigen::Isometry3d lMb = model.bMj(ArmRole::tool, box.link).inverse();
      const Eigen::Vector3d o = lMb * model.bMc().translation() - box.centre,
                            d = lMb * target - box.centre - o;
      if (segmentMeetsBox(o, d, box.half)) {
        ++hidden;
        break;
      }
    }
    updateLinkOccluder(model, camera, forearm, link);
    const Eigen::Vector3d cT = model.bMc().inverse() * target;
    point = imagePointMotion(model, camera, cT, PointCarrier::world);
    occlusion.setProtectedPoints({{&point, cT.z(), cT, "point", 0u}});
    assembly.begin();
    assembly.addTask(hold, 1.0);
    assembly.addTask(tool_arm, 1.0);
    assembly.addTask(damping, 1e-3);
    assembly.addConstraint(limits, ConstraintRole::limits);
    if (constrained) assembly.addConstraint(occlusion, ConstraintRole::protects_view);
    const SafeQpResult r = safe.solve(assembly.finish(), st.qd, kDt);
    sim.send(test::accelerationCommand(r.qdd));
    sim.step(kDt);
  }
  travel = sim.state().q[kArmDof] - q0[kArmDof];
  return hidden;
}

TEST_F(Occlusion, TheToolArmsOwnForearmDoesNotHideAPoint) {
  const JointVector q0 = viewingConfiguration();
  double free_travel = 0, constrained_travel = 0;
  const int free = runLinkMicroScenario(model, camera, q0, false, free_travel);
  const int constrained = runLinkMicroScenario(model, camera, q0, true, constrained_travel);
  std::printf(
      "hidden ticks by the forearm: unconstrained %d, constrained %d; shoulder travel %.3f / %.3f rad\n",
      free, constrained, free_travel, constrained_travel);
  EXPECT_GT(free, 50) << "the forearm never crossed the line of sight: the test shows nothing";
  EXPECT_EQ(constrained, 0);
}

TEST_F(Occlusion, ClosedLoopMicroScenario) {
  const JointVector q0 = viewingConfiguration();
  const int free = runMicroScenario(model, camera, q0, false, false, 0.0, 1);
  const int nominal = runMicroScenario(model, camera, q0, true, false, 0.0, 1);
  const int robust = runMicroScenario(model, camera, q0, true, true, 0.0, 1);
  std::printf("hidden ticks without noise: unconstrained %d, nominal %d, robust %d\n", free, nominal, robust);
  EXPECT_GT(free, 0);
  // The nominal form only guarantees F(t) >= F(0) exp(-delta t): pushed against an edge the point converges
  // onto it with zero margin and the discrete-time step carries it across (the paper's Section III-B). The
  // robust form keeps a margin: never hidden.
  EXPECT_EQ(robust, 0);

  int nominal_failures = 0;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    const int n = runMicroScenario(model, camera, q0, true, false, 1.5, seed);
    const int r = runMicroScenario(model, camera, q0, true, true, 1.5, seed);
    std::printf("noise 1.5 px, seed %u: hidden ticks nominal %d, robust %d\n", seed, n, r);
    if (n > 0) {
      ++nominal_failures;
      EXPECT_EQ(r, 0) << "seed " << seed;
    }
  }
  std::printf("runs where the nominal constraint failed: %d of 10\n", nominal_failures);
  EXPECT_GT(nominal_failures, 0) << "the noise never defeated the nominal constraint: the test shows nothing";
}

}  // namespace
}  // namespace clearview
