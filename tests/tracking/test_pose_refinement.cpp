// The pose refinement (our Levenberg-Marquardt) against ViSP's vpPose VIRTUAL_VS on random problems, and
// the optimality of its answer: the reprojection cost does not decrease along any small perturbation.

#include "tracking/pose_refinement.h"
#include "tracking/visp_conversions.h"

#include <visp3/core/vpPoint.h>
#include <visp3/vision/vpPose.h>

#include <gtest/gtest.h>

#include <random>

namespace clearview {
namespace {

CameraIntrinsics camera() {
  CameraIntrinsics c;
  c.px = 600;
  c.py = 598;
  c.u0 = 322;
  c.v0 = 241;
  return c;
}

Eigen::Isometry3d randomPose(std::mt19937& rng, double depth) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d axis(u(rng), u(rng), u(rng));
  T.linear() = Eigen::AngleAxisd(0.6 * u(rng), axis.normalized()).toRotationMatrix() *
               Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();  // facing the camera
  T.translation() << 0.1 * u(rng), 0.1 * u(rng), depth;
  return T;
}

double cost(const std::vector<Eigen::Vector3d>& o, const std::vector<Eigen::Vector2d>& px,
            const Eigen::Isometry3d& cMo) {
  const double rms = reprojectionError(o, px, camera(), cMo);
  return rms * rms * static_cast<double>(o.size());
}

TEST(PoseRefinement, AgreesWithViSPsVirtualVisualServoingAndIsAMinimum) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> noise(0, 0.3);
  double worst_t = 0, worst_r = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Isometry3d truth = randomPose(rng, 0.3 + 0.5 * (u(rng) + 1));
    // Points of one tag (planar square) or of several faces of a box.
    std::vector<Eigen::Vector3d> object;
    if (trial % 2 == 0) {
      for (const auto& c :
           {Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, -1), Eigen::Vector2d(1, 1), Eigen::Vector2d(-1, 1)})
        object.emplace_back(0.015 * c.x(), 0.015 * c.y(), 0);
    } else {
      for (int k = 0; k < 12; ++k)
        object.emplace_back(0.03 * u(rng), 0.03 * u(rng), 0.03 * u(rng));
    }
    std::vector<Eigen::Vector2d> pixels;
    for (const Eigen::Vector3d& p : object) {
      const Eigen::Vector3d c = truth * p;
      pixels.push_back(camera().toPixel({c.x() / c.z(), c.y() / c.z()}) +
                       Eigen::Vector2d(noise(rng), noise(rng)));
    }
    // Start a few millimetres and degrees off.
    Eigen::Isometry3d start = truth;
    start.translation() += 0.003 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    start.linear() =
        Eigen::AngleAxisd(0.05, Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()) * start.linear();

    double rms = 0;
    const Eigen::Isometry3d ours = refinePose(object, pixels, camera(), start, &rms);
    EXPECT_NEAR(rms, reprojectionError(object, pixels, camera(), ours), 1e-9);

    vpPose pose;
    for (size_t k = 0; k < object.size(); ++k) {
      vpPoint p(object[k].x(), object[k].y(), object[k].z());
      const Eigen::Vector2d xy = camera().toNormalized(pixels[k]);
      p.set_x(xy.x());
      p.set_y(xy.y());
      pose.addPoint(p);
    }
    pose.setVvsEpsilon(1e-12);
    vpHomogeneousMatrix cMo = toVisp(start);
    pose.computePose(vpPose::VIRTUAL_VS, cMo);
    const Eigen::Isometry3d visp = toEigen(cMo);
    // ViSP minimises the error in normalised coordinates, we in pixels: with px ~ py the minima coincide
    // closely, not exactly.
    const double dt = (ours.translation() - visp.translation()).norm();
    const double dr = Eigen::AngleAxisd(ours.linear() * visp.linear().transpose()).angle();
    EXPECT_LT(dt, 2e-4) << "trial " << trial;
    EXPECT_LT(dr, 2e-3) << "trial " << trial;
    EXPECT_LE(cost(object, pixels, ours), cost(object, pixels, visp) * (1 + 1e-9) + 1e-12)
        << "trial " << trial;
    worst_t = std::max(worst_t, dt);
    worst_r = std::max(worst_r, dr);

    // A minimum: no perturbation of 1e-6 (m, rad) along any axis lowers the cost.
    const double c0 = cost(object, pixels, ours);
    for (int axis = 0; axis < 6; ++axis)
      for (double sign : {-1.0, 1.0}) {
        Eigen::Isometry3d moved = ours;
        if (axis < 3)
          moved.translation()[axis] += sign * 1e-6;
        else
          moved.linear() = Eigen::AngleAxisd(sign * 1e-6, Eigen::Vector3d::Unit(axis - 3)) * moved.linear();
        EXPECT_GE(cost(object, pixels, moved), c0 - 1e-9 * (1 + c0)) << "trial " << trial << " axis " << axis;
      }
  }
  std::printf("refinePose vs vpPose VIRTUAL_VS, 200 problems: worst %.2e m, %.2e rad apart\n", worst_t,
              worst_r);
}

TEST(PoseRefinement, RejectsTooFewPoints) {
  EXPECT_THROW(refinePose({{0, 0, 0}}, {{0, 0}}, camera(), Eigen::Isometry3d::Identity(), nullptr),
               std::invalid_argument);
}

}  // namespace
}  // namespace clearview
