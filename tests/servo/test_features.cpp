// Image features and their second-order kinematics against finite differences along simulated trajectories,
// and against ViSP's own feature classes.

#include "servo/camera_motion_features.h"
#include "servo/image_point.h"
#include "servo/link_occluders.h"
#include "servo/occlusion_geometry.h"
#include "servo/polygon_moments.h"
#include "servo_test_support.h"

#include <visp3/core/vpMomentObject.h>
#include <visp3/core/vpPoint.h>
#include <visp3/visual_features/vpFeaturePoint.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <vector>

namespace clearview {
namespace {

constexpr int kStates = 100;
constexpr double kH = 1e-3;         // s (five-point stencils)
constexpr double kRateTol = 1e-6;   // relative
constexpr double kAccelTol = 2e-5;  // relative (second differences lose more digits)

class Features : public ::testing::Test {
 protected:
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  CameraIntrinsics camera = test::testCamera();
  std::mt19937 rng{11};

  /// A base-frame point in front of the camera at the current state (Z in [0.3, 1.2] m, inside the FoV).
  Eigen::Vector3d pointInView() {
    std::uniform_real_distribution<double> unit(0, 1), sym(-1, 1);
    const double Z = 0.3 + 0.9 * unit(rng);
    const Eigen::Vector3d cP(0.35 * Z * sym(rng), 0.25 * Z * sym(rng), Z);
    return model.bMc() * cP;
  }

  Eigen::Vector2d pixelOf(const Eigen::Vector3d& bP) const {
    const Eigen::Vector3d cP = model.bMc().inverse() * bP;
    return camera.toPixel({cP.x() / cP.z(), cP.y() / cP.z()});
  }

  void expectMotion(const PointMotion& m, const Eigen::Vector2d& rate, const Eigen::Vector2d& acc,
                    const JointVector& qdd, const char* what) {
    EXPECT_LT(test::relativeError(m.rate, rate), kRateTol)
        << what << " rate " << m.rate.transpose() << " vs " << rate.transpose();
    EXPECT_LT(test::relativeError(m.acceleration(qdd), acc), kAccelTol)
        << what << " accel " << m.acceleration(qdd).transpose() << " vs " << acc.transpose();
  }
};

TEST_F(Features, InteractionMatrixEqualsVpFeaturePoint) {
  for (int n = 0; n < 50; ++n) {
    const double x = std::uniform_real_distribution<double>(-0.5, 0.5)(rng);
    const double y = std::uniform_real_distribution<double>(-0.4, 0.4)(rng);
    const double Z = std::uniform_real_distribution<double>(0.2, 2.0)(rng);
    vpFeaturePoint f;
    f.buildFrom(x, y, Z);
    const vpMatrix L = f.interaction();
    const Eigen::Matrix<double, 2, 6> ours = pointInteractionMatrix(x, y, Z);
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 6; ++j)
        EXPECT_NEAR(ours(i, j), L[i][j], 1e-14);
  }
}

TEST_F(Features, StaticPointMatchesFiniteDifferencesAndInteractionMatrix) {
  for (int n = 0; n < kStates; ++n) {
    const test::RandomState s = test::randomState(model, rng);
    model.update(s.q, s.qd);
    const Eigen::Vector3d bP = pointInView();
    const PointMotion m = imagePointMotionOfBasePoint(model, camera, bP, PointCarrier::world);
    // The camera block of J is L J_c^c in pixels; the tool block is zero.
    const Eigen::Vector3d cP = model.bMc().inverse() * bP;
    const Eigen::Matrix<double, 2, 6> L = pointInteractionMatrix(cP.x() / cP.z(), cP.y() / cP.z(), cP.z());
    const Eigen::Matrix<double, 2, kArmDof> expected =
        Eigen::Vector2d(camera.px, camera.py).asDiagonal() * L * model.cameraJacobian();
    EXPECT_LT((m.J.leftCols<kArmDof>() - expected).norm(), 1e-9 * expected.norm());
    EXPECT_EQ(m.J.rightCols<kArmDof>().norm(), 0.0);
    Eigen::Vector2d rate, acc;
    test::differentiate<Eigen::Vector2d>(
        model, s, kH, [&](double) { return pixelOf(bP); }, rate, acc);
    expectMotion(m, rate, acc, s.qdd, "static point");
  }
}

TEST_F(Features, MovingObjectPointMatchesFiniteDifferences) {
  for (int n = 0; n < kStates; ++n) {
    const test::RandomState s = test::randomState(model, rng);
    model.update(s.q, s.qd);
    const Eigen::Vector3d bP = pointInView();
    const Eigen::Vector3d v(0.1, -0.05, 0.08), a(0.3, 0.2, -0.1);
    const PointMotion m = imagePointMotionOfBasePoint(model, camera, bP, PointCarrier::world, v, a);
    Eigen::Vector2d rate, acc;
    test::differentiate<Eigen::Vector2d>(
        model, s, kH, [&](double t) { return pixelOf(bP + v * t + 0.5 * a * t * t); }, rate, acc);
    expectMotion(m, rate, acc, s.qdd, "moving point");
  }
}

// The first-order part alone (what carries a measurement between camera frames): the camera-frame velocity
// against finite differences, and the image rate the very number imagePointMotion() gives.
TEST_F(Features, CameraFrameVelocityAndImageRateAreImagePointMotionsFirstOrder) {
  for (int n = 0; n < kStates; ++n) {
    const test::RandomState s = test::randomState(model, rng);
    model.update(s.q, s.qd);
    const Eigen::Vector3d bP = pointInView(), v(0.1, -0.05, 0.08);
    const Eigen::Vector3d cP = model.bMc().inverse() * bP;
    const Eigen::Vector3d Pdot = cameraFrameVelocity(model, cP, v);
    Eigen::Vector3d rate, acc;
    test::differentiate<Eigen::Vector3d>(
        model, s, kH, [&](double t) { return Eigen::Vector3d(model.bMc().inverse() * (bP + v * t)); }, rate,
        acc);
    EXPECT_LT(test::relativeError(Pdot, rate), kRateTol) << Pdot.transpose() << " vs " << rate.transpose();
    const PointMotion m = imagePointMotion(model, camera, cP, PointCarrier::world, v);
    EXPECT_EQ(imageRate(camera, cP, Pdot), m.rate);
  }
}

TEST_F(Features, ToolPointCompensatesToolMotionLikeEquation2) {
  int tested = 0;
  while (tested < kStates) {
    const test::RandomState s = test::randomState(model, rng);
    model.update(s.q, s.qd);
    const Eigen::Vector3d cP = model.bMc().inverse() * model.bMtcp(ArmRole::tool).translation();
    if (cP.z() < 0.2) continue;  // the TCP must be in front of the camera to have an image
    ++tested;
    const PointMotion m = imagePointMotion(model, camera, cP, PointCarrier::tool);
    // Eq. 2: P_t,t = L [-R^c 0; 0 0] J_t.
    const Eigen::Matrix<double, 2, 6> L = pointInteractionMatrix(cP.x() / cP.z(), cP.y() / cP.z(), cP.z());
    const Eigen::Matrix3d cRb = model.bMc().linear().transpose();
    const Eigen::Matrix<double, 2, kArmDof> Ptt = Eigen::Vector2d(camera.px, camera.py).asDiagonal() *
                                                  L.leftCols<3>() * (-cRb) *
                                                  model.tcpJacobian(ArmRole::tool).topRows<3>();
    EXPECT_LT((m.J.rightCols<kArmDof>() - Ptt).norm(), 1e-9 * std::max(1.0, Ptt.norm()));
    Eigen::Vector2d rate, acc;
    test::differentiate<Eigen::Vector2d>(
        model, s, kH, [&](double) { return pixelOf(model.bMtcp(ArmRole::tool).translation()); }, rate, acc);
    expectMotion(m, rate, acc, s.qdd, "tool point");
  }
}

// Points of intermediate tool-arm links (the robot file's link boxes: forearm, wrist, gripper), whose
// Jacobians have zero columns beyond their link: image rate and acceleration against finite differences of
// the corners recomputed from the kinematics along the trajectory.
TEST_F(Features, ToolLinkPointsMatchFiniteDifferences) {
  const std::vector<LinkBox>& boxes = model.description().arm(model.sideOf(ArmRole::tool)).link_boxes;
  ASSERT_GE(boxes.size(), 3u);
  int tested = 0;
  while (tested < kStates) {
    const test::RandomState s = test::randomState(model, rng);
    model.update(s.q, s.qd);
    const LinkBox& box = boxes[static_cast<size_t>(tested) % boxes.size()];
    const int corner = tested % 8;
    const Eigen::Vector3d bP = linkBoxCorners(model, ArmRole::tool, box)[corner];
    const Eigen::Vector3d cP = model.bMc().inverse() * bP;
    if (cP.z() < 0.2) continue;
    ++tested;
    const CarriedPoint carried = toolLinkPoint(model, box.link, bP);
    // The link's own joints move it, the later ones do not.
    EXPECT_GT(carried.J.col(box.link).norm(), 0.0) << box.name;
    for (int j = box.link + 1; j < kArmDof; ++j)
      EXPECT_EQ(carried.J.col(j).norm(), 0.0) << box.name << " joint " << j;
    const PointMotion m = imagePointMotionCarried(model, camera, cP, carried);
    Eigen::Vector2d rate, acc;
    test::differentiate<Eigen::Vector2d>(
        model, s, kH, [&](double) { return pixelOf(linkBoxCorners(model, ArmRole::tool, box)[corner]); },
        rate, acc);
    expectMotion(m, rate, acc, s.qdd, box.name.c_str());
  }
}

/// The pixels OccluderProjection should give a box (base-frame corners) whose part lies behind the plane at
/// depth z_near: the corners in front, then the crossing of every segment from one in front to one behind,
/// in that order (written out here from the geometry, independently of the projection's code).
Eigen::VectorXd nearPlanePixels(const DualArmModel& model, const CameraIntrinsics& camera,
                                const std::array<Eigen::Vector3d, 8>& bV, double z_near) {
  const Eigen::Isometry3d cMb = model.bMc().inverse();
  std::array<Eigen::Vector3d, 8> c;
  for (int k = 0; k < 8; ++k)
    c[k] = cMb * bV[k];
  std::vector<Eigen::Vector2d> pixels;
  for (int i = 0; i < 8; ++i)
    if (c[i].z() >= z_near) pixels.push_back(camera.toPixel(c[i].head<2>() / c[i].z()));
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j)
      if (c[i].z() >= z_near && c[j].z() < z_near) {
        const Eigen::Vector3d C = c[i] + (c[i].z() - z_near) / (c[i].z() - c[j].z()) * (c[j] - c[i]);
        pixels.push_back(camera.toPixel(C.head<2>() / C.z()));
      }
  Eigen::VectorXd flat(2 * static_cast<int>(pixels.size()));
  for (size_t k = 0; k < pixels.size(); ++k)
    flat.segment<2>(2 * static_cast<int>(k)) = pixels[k];
  return flat;
}

/// A plane between the 4th and 5th nearest of the corners (camera frame), at least 5 cm from the camera
/// and 5 mm from either (so that which corners lie in front does not change over the stencil); NaN when the
/// corners leave no such gap.
double planeBetweenCorners(const DualArmModel& model, const std::array<Eigen::Vector3d, 8>& bV) {
  std::array<double, 8> depth;
  for (int k = 0; k < 8; ++k)
    depth[k] = (model.bMc().inverse() * bV[k]).z();
  std::sort(depth.begin(), depth.end());
  const double z = 0.5 * (depth[3] + depth[4]);
  return depth[4] - depth[3] > 0.01 && z > 0.05 ? z : std::numeric_limits<double>::quiet_NaN();
}

// Where part of an occluder lies behind the near plane (the camera arm beside the tool arm's wrist: within
// 5 cm of the camera, in reach-through-box), the crossings of its edges with the plane bound what is seen.
// They slide along their segments as the ends move: their rate and acceleration against finite
// differences of the crossings recomputed along the trajectory, for the tool arm's link boxes and for a
// moving object. (A crossing given its front end's motion, as before, misses by a factor of the depth
// ratio: the robust rows then let the wrist hide the TCP.)
TEST_F(Features, NearPlaneCrossingsOfLinkBoxesAndObjectsMatchFiniteDifferences) {
  // A crossing's parameter varies as 1/(depth gap of its segment's ends), down to 1 cm here: the stencil
  // needs a quarter of the usual step to resolve it (at kH its own error reaches 5e-6).
  constexpr double kCrossingH = kH / 4;
  const std::vector<LinkBox>& boxes = model.description().arm(model.sideOf(ArmRole::tool)).link_boxes;
  int links = 0, objects = 0, crossings = 0;
  for (int attempt = 0; attempt < 5000 && (links < kStates / 2 || objects < kStates / 2); ++attempt) {
    const test::RandomState s = test::randomState(model, rng);
    model.update(s.q, s.qd);
    OccluderProjection projection;
    Eigen::VectorXd pixels, rate, acc;
    const bool link = links < kStates / 2;
    if (link) {
      const LinkBox& box = boxes[static_cast<size_t>(attempt) % boxes.size()];
      const double z_near = planeBetweenCorners(model, linkBoxCorners(model, ArmRole::tool, box));
      if (!std::isfinite(z_near)) continue;
      updateLinkOccluder(model, camera, box, projection, z_near);
      pixels = nearPlanePixels(model, camera, linkBoxCorners(model, ArmRole::tool, box), z_near);
      test::differentiate<Eigen::VectorXd>(
          model, s, kCrossingH,
          [&](double) {
            return nearPlanePixels(model, camera, linkBoxCorners(model, ArmRole::tool, box), z_near);
          },
          rate, acc);
    } else {
      // A 6 x 8 x 10 cm box turned at random, moving at 0.2 m/s and accelerating at 1 m/s^2.
      const Eigen::Vector3d centre = pointInView();
      const Eigen::Matrix3d R = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
      std::array<Eigen::Vector3d, 8> bV;
      for (int k = 0; k < 8; ++k)
        bV[k] =
            centre + R * Eigen::Vector3d(k & 1 ? 0.03 : -0.03, k & 2 ? 0.04 : -0.04, k & 4 ? 0.05 : -0.05);
      std::normal_distribution<double> normal;
      const Eigen::Vector3d v = 0.2 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized(),
                            a = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
      const double z_near = planeBetweenCorners(model, bV);
      if (!std::isfinite(z_near)) continue;
      projection.update(model, camera, bV.data(), 8, v, a, z_near);
      pixels = nearPlanePixels(model, camera, bV, z_near);
      test::differentiate<Eigen::VectorXd>(
          model, s, kCrossingH,
          [&](double t) {
            std::array<Eigen::Vector3d, 8> moved;
            for (int k = 0; k < 8; ++k)
              moved[k] = bV[k] + v * t + 0.5 * a * t * t;
            return nearPlanePixels(model, camera, moved, z_near);
          },
          rate, acc);
    }
    ASSERT_EQ(2 * projection.pointCount(), pixels.size()) << "the projection's points are not the geometry's";
    // (Points tens of image widths off the view move at 1e5 px/s, where the stencil's own error exceeds
    // the tolerance; what they mean for the rows is decided by the points near the view.)
    if (pixels.cwiseAbs().maxCoeff() > 5000.0) continue;
    ++(link ? links : objects);
    for (int i = 0; i < projection.pointCount(); ++i) {
      const PointMotion& m = projection.point(i).motion;
      EXPECT_LT((m.value - pixels.segment<2>(2 * i)).norm(), 1e-9 * std::max(1.0, m.value.norm()));
      expectMotion(m, rate.segment<2>(2 * i), acc.segment<2>(2 * i), s.qdd,
                   i < 4 ? "corner in front" : "near-plane crossing");
    }
    crossings += projection.pointCount() - 4;
  }
  EXPECT_EQ(links, kStates / 2);
  EXPECT_EQ(objects, kStates / 2);
  std::printf("near-plane crossings checked: %d (%d link boxes, %d objects)\n", crossings, links, objects);
}

TEST_F(Features, PolygonAreaAndCentroidMatchFiniteDifferencesAndVpMomentObject) {
  int tested = 0;
  for (int n = 0; n < kStates; ++n) {
    const test::RandomState s = test::randomState(model, rng);
    model.update(s.q, s.qd);
    // A convex quadrilateral in front of the camera: a square of side 0.1 m, random orientation.
    const Eigen::Vector3d centre = pointInView();
    const Eigen::Matrix3d R = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    std::array<Eigen::Vector3d, 4> corners;
    for (int k = 0; k < 4; ++k)
      corners[k] = centre + R * Eigen::Vector3d((k == 1 || k == 2) ? 0.05 : -0.05, k >= 2 ? 0.05 : -0.05, 0);
    std::array<PointMotion, 4> v;
    for (int k = 0; k < 4; ++k)
      v[k] = imagePointMotionOfBasePoint(model, camera, corners[k], PointCarrier::world);
    const ScalarMotion area = polygonArea(v.data(), 4);
    const PointMotion com = polygonCentroid(v.data(), 4);
    if (area.value[0] < 50.0) continue;  // seen edge-on: too thin to be a useful test
    ++tested;

    // vpMomentObject on the normalized polygon (closed: first vertex repeated).
    std::vector<vpPoint> polygon;
    for (int k = 0; k <= 4; ++k) {
      const Eigen::Vector2d xy = camera.toNormalized(v[k % 4].value);
      vpPoint p;
      p.set_x(xy.x());
      p.set_y(xy.y());
      polygon.push_back(p);
    }
    vpMomentObject moments(1);
    moments.setType(vpMomentObject::DENSE_POLYGON);
    moments.fromVector(polygon);
    const double m00 = moments.get(0, 0), m10 = moments.get(1, 0), m01 = moments.get(0, 1);
    EXPECT_NEAR(area.value[0], std::abs(m00) * camera.px * camera.py, 1e-9 * area.value[0]);
    EXPECT_LT((com.value - camera.toPixel({m10 / m00, m01 / m00})).norm(), 1e-9);

    auto pixels = [&]() {
      std::array<Eigen::Vector2d, 4> p;
      for (int k = 0; k < 4; ++k)
        p[k] = pixelOf(corners[k]);
      return p;
    };
    auto shoelace = [](const std::array<Eigen::Vector2d, 4>& p) {
      double a = 0;
      for (int k = 0; k < 4; ++k)
        a += p[k].x() * p[(k + 1) % 4].y() - p[(k + 1) % 4].x() * p[k].y();
      return 0.5 * a;
    };
    Eigen::Matrix<double, 1, 1> arate, aacc;
    test::differentiate<Eigen::Matrix<double, 1, 1>>(
        model, s, kH, [&](double) { return Eigen::Matrix<double, 1, 1>(std::abs(shoelace(pixels()))); },
        arate, aacc);
    EXPECT_LT(test::relativeError(area.rate, arate), kRateTol);
    EXPECT_LT(test::relativeError(area.acceleration(s.qdd), aacc), kAccelTol);
    Eigen::Vector2d crate, cacc;
    test::differentiate<Eigen::Vector2d>(
        model, s, kH,
        [&](double) {
          const auto p = pixels();
          const double a = shoelace(p);
          Eigen::Vector2d c = Eigen::Vector2d::Zero();
          for (int k = 0; k < 4; ++k) {
            const auto& pa = p[k];
            const auto& pb = p[(k + 1) % 4];
            c += (pa + pb) * (pa.x() * pb.y() - pb.x() * pa.y());
          }
          return Eigen::Vector2d(c / (6 * a));
        },
        crate, cacc);
    expectMotion(com, crate, cacc, s.qdd, "centroid");
  }
  EXPECT_GT(tested, kStates / 2);
}

TEST_F(Features, DegeneratePolygonFallsBackToVertexMean) {
  model.update(JointVector::Zero(), JointVector::Zero());
  std::array<PointMotion, 3> v;
  const Eigen::Vector3d a = pointInView();
  for (int k = 0; k < 3; ++k)
    v[k] = imagePointMotionOfBasePoint(model, camera, a, PointCarrier::world);
  EXPECT_NEAR(polygonArea(v.data(), 3).value[0], 0.0, 1e-12);
  EXPECT_LT((polygonCentroid(v.data(), 3).value - v[0].value).norm(), 1e-9);
}

TEST_F(Features, CameraRollAndAxialVelocityMatchFiniteDifferences) {
  int tested = 0;
  while (tested < kStates) {
    const test::RandomState s = test::randomState(model, rng);
    model.update(s.q, s.qd);
    const Eigen::Vector3d g = model.bMc().linear().transpose().col(2);
    if (g.head<2>().norm() < 0.2) continue;  // roll is ill-defined looking straight up or down
    ++tested;
    const ScalarMotion roll = cameraRoll(model);
    Eigen::Matrix<double, 1, 1> rate, acc;
    const double phi0 = roll.value[0];
    test::differentiate<Eigen::Matrix<double, 1, 1>>(
        model, s, kH,
        [&](double) {
          const ScalarMotion r = cameraRoll(model);
          return Eigen::Matrix<double, 1, 1>(phi0 + std::remainder(r.value[0] - phi0, 2 * M_PI));
        },
        rate, acc);
    EXPECT_LT(test::relativeError(roll.rate, rate, 1e-2), kRateTol);
    EXPECT_LT(test::relativeError(roll.acceleration(s.qdd), acc, 1e-2), kAccelTol);

    const ScalarMotion vz = cameraAxialMotion(model);
    test::differentiate<Eigen::Matrix<double, 1, 1>>(
        model, s, kH, [&](double) { return Eigen::Matrix<double, 1, 1>(model.cameraVelocity()[2]); }, rate,
        acc);
    EXPECT_NEAR(vz.rate[0], model.cameraVelocity()[2], 1e-15);
    EXPECT_LT(test::relativeError(vz.acceleration(s.qdd), rate, 1e-2), kRateTol);
  }
}

}  // namespace
}  // namespace clearview
