// The synthetic camera's scan-line engine against ViSP's vpImageSimulator (the reference, kept for this
// test and for `bench sim`), pixel by pixel on random views of the table-top scene; what the reference
// leaves out (each face's last row and column, a face reaching behind the camera); and the tabulated image
// noise's distribution.

#include "tracking/apriltag_detector.h"
#include "tracking/cao_model.h"
#include "tracking/scene.h"
#include "tracking/scene_renderer.h"
#include "tracking_test_support.h"

#include <visp3/core/vpImage.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

namespace clearview {
namespace {

using test::at;
using test::kData;
using test::lookAt;
using test::tagSizes;
using test::webcam;

/// The table-top scene's goal, occluder and tool marker, and three untagged boxes of a tool arm's link
/// sizes, placed at random on the table (the same for every engine given the seed).
struct World {
  Scene scene = loadScene(kData + "/scenes/tabletop.json");
  std::vector<std::pair<CaoModel, std::vector<SceneTag>>> objects;
  std::vector<Eigen::Isometry3d> poses;

  explicit World(unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> x(0.30, 0.55), y(-0.05, 0.30), yaw(-3.14, 3.14);
    for (const SceneObject& o : scene.objects) {
      objects.emplace_back(o.model, o.tags);
      double half = 0;  // standing on the table; the tool marker held above it
      for (const Eigen::Vector3d& p : o.model.points)
        half = std::max(half, p.z());
      poses.push_back(at({x(rng), y(rng), half + (o.role == ObjectRole::tool ? 0.12 : 0.0)}, yaw(rng)));
    }
    const CaoModel unit = loadCaoModel(kData + "/objects/box.cao");
    for (const Eigen::Vector3d& size : {Eigen::Vector3d(0.08, 0.05, 0.05), Eigen::Vector3d(0.04, 0.04, 0.12),
                                        Eigen::Vector3d(0.03, 0.06, 0.02)}) {
      CaoModel m = unit;
      for (Eigen::Vector3d& p : m.points)
        p = size.cwiseProduct(p);
      objects.emplace_back(m, std::vector<SceneTag>{});
      Eigen::Isometry3d T = at({x(rng), y(rng), 0.08}, yaw(rng));
      T.rotate(Eigen::AngleAxisd(yaw(rng) / 3, Eigen::Vector3d::UnitX()));
      poses.push_back(T);
    }
  }

  std::unique_ptr<SceneRenderer> renderer(SceneRenderer::Engine engine, bool visp_region = false) const {
    SceneRenderer::Config c;
    c.engine = engine;
    c.visp_region = visp_region;
    auto r = std::make_unique<SceneRenderer>(webcam(), scene.family, c);
    for (size_t i = 0; i < objects.size(); ++i)
      r->setPose(r->addObject(objects[i].first, objects[i].second), poses[i]);
    return r;
  }
};

/// Pixel and tag figures of one engine's images against the reference's.
struct Agreement {
  long pixels = 0, differing = 0, far_off = 0, views = 0, tags = 0, matched = 0;
  double worst_corner = 0;
  double differingFraction() const { return double(differing) / double(pixels); }
  double farOffFraction() const { return double(far_off) / double(pixels); }
};

/// 24 random views (4 random worlds, 6 views each) rendered by the scan-line engine (with or without the
/// reference's region) and by vpImageSimulator, compared pixel by pixel (but the image's last row and
/// column, which the reference never draws) and by the tags detected in each.
Agreement compareWithReference(bool visp_region) {
  Agreement g;
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const World world(seed);
    const std::unique_ptr<SceneRenderer> scanline =
        world.renderer(SceneRenderer::Engine::scanline, visp_region);
    const std::unique_ptr<SceneRenderer> visp = world.renderer(SceneRenderer::Engine::visp);
    AprilTagDetector detector(world.scene.family, 0.03, webcam(), tagSizes(world.scene));
    std::mt19937 rng(100 + seed);
    std::uniform_real_distribution<double> angle(-3.14, 3.14), range(0.25, 0.6), height(0.15, 0.5);
    for (int v = 0; v < 6; ++v) {
      const double a = angle(rng), r = range(rng);
      const Eigen::Vector3d target(0.42, 0.12, 0.03);
      const Eigen::Isometry3d wMc =
          lookAt(target + Eigen::Vector3d(r * std::cos(a), r * std::sin(a), height(rng)), target);
      vpImage<unsigned char> A, B;
      scanline->render(wMc, A);
      visp->render(wMc, B);
      EXPECT_EQ(A.getSize(), B.getSize());
      ++g.views;
      for (unsigned i = 0; i + 1 < A.getHeight(); ++i)
        for (unsigned j = 0; j + 1 < A.getWidth(); ++j) {
          const int d = std::abs(A[i][j] - B[i][j]);
          ++g.pixels;
          g.differing += d > 0;
          g.far_off += d > 2;
        }
      const std::vector<TagDetection> ta = detector.detect(A), tb = detector.detect(B);
      g.tags += static_cast<long>(std::max(ta.size(), tb.size()));
      for (const TagDetection& x : ta)
        for (const TagDetection& y : tb)
          if (x.id == y.id) {
            ++g.matched;
            for (size_t k = 0; k < 4; ++k)
              g.worst_corner = std::max(g.worst_corner, (x.corners[k] - y.corners[k]).norm());
          }
    }
  }
  std::printf(
      "%s: %ld views, %.4f %% of the pixels differ, %.4f %% by more than 2 grey levels; %ld of %ld "
      "tags found in both, their corners within %.3f px\n",
      visp_region ? "within the reference's region" : "the default", g.views, 100.0 * g.differingFraction(),
      100.0 * g.farOffFraction(), g.matched, g.tags, g.worst_corner);
  return g;
}

TEST(SceneRenderer, TheScanLineEngineDrawsWhatVispDraws) {
  // Within the region the reference visits, the same picture: the same ray-plane intersection and the same
  // fixed-point bilinear sampling, but for rounding (a grey level now and then, a pixel exactly on an
  // outline).
  const Agreement same = compareWithReference(true);
  EXPECT_LT(same.differingFraction(), 1e-4) << same.differing << " of " << same.pixels;
  EXPECT_LT(same.farOffFraction(), 2e-5) << same.far_off << " of " << same.pixels;
  EXPECT_GT(same.tags, 2 * same.views);
  EXPECT_EQ(same.matched, same.tags);
  EXPECT_LT(same.worst_corner, 0.01);
  // The default draws every pixel a face covers; the reference leaves out each face's last row and column
  // (its loops stop at floor(bottom) and floor(right)), which shows the table through a face's lower and
  // right edge and, on small far tags whose white ring is a pixel wide, moves or loses a corner.
  const Agreement outline = compareWithReference(false);
  EXPECT_GT(outline.differing, 10 * std::max(1L, same.differing));
  EXPECT_LT(outline.differingFraction(), 0.002) << outline.differing << " of " << outline.pixels;
  EXPECT_GE(double(outline.matched), 0.95 * double(outline.tags));
  EXPECT_LT(outline.worst_corner, 1.0);
}

TEST(SceneRenderer, AFaceReachingBehindTheCameraIsDrawnWhereItIsInFront) {
  // A flat box on the table reaching from behind the camera to beyond what it looks at: its top face
  // crosses the camera plane. The reference skips such a face (ViSP 3.5 crashes on some); the scan-line
  // engine draws the part in front.
  const CaoModel unit = loadCaoModel(kData + "/objects/box.cao");
  CaoModel slab = unit;
  for (Eigen::Vector3d& p : slab.points)
    p = Eigen::Vector3d(0.9, 0.6, 0.02).cwiseProduct(p);
  const Eigen::Isometry3d wMc = lookAt({0.0, 0.0, 0.15}, {0.3, 0.0, 0.0});
  vpImage<unsigned char> image[2];
  for (SceneRenderer::Engine engine : {SceneRenderer::Engine::scanline, SceneRenderer::Engine::visp}) {
    SceneRenderer::Config c;
    c.engine = engine;
    SceneRenderer r(webcam(), "36h11", c);
    r.setPose(r.addObject(slab, {}), at({0.15, 0.0, 0.01}));
    r.render(wMc, image[engine == SceneRenderer::Engine::visp]);
  }
  // The slab's top: plastic lit from (0.3, 0.2, 1), 150 (0.55 + 0.45 n.l) = 146; the table is 112-120
  // (its grid lines sampled bilinearly).
  const double lambert = Eigen::Vector3d(0.3, 0.2, 1.0).normalized().z();
  const int slab_grey = static_cast<int>(std::lround(150.0 * (0.55 + 0.45 * lambert)));
  int slab_pixels = 0, table_pixels = 0;
  for (unsigned i = 240; i < 479; i += 20)
    for (unsigned j = 20; j < 639; j += 40) {
      slab_pixels += std::abs(image[0][i][j] - slab_grey) <= 1;
      table_pixels += image[1][i][j] >= 112 && image[1][i][j] <= 120;
    }
  EXPECT_EQ(slab_pixels, 12 * 16);   // the lower half is the slab's top, whole
  EXPECT_EQ(table_pixels, 12 * 16);  // the reference shows the table through it
}

TEST(SceneRenderer, OneOrTwoThreadsDrawTheSamePicture) {
  // The rows are split between the threads and the noise drawn from one stream per image half, whatever
  // the number of threads: the same seed gives the same image, blurred and noisy too.
  const World world(7);
  vpImage<unsigned char> image[2];
  for (int threads : {1, 2}) {
    SceneRenderer::Config c;
    c.threads = threads;
    c.noise_sigma = 3.0;
    c.blur_sigma_px = 0.7;
    SceneRenderer r(webcam(), world.scene.family, c);
    for (size_t i = 0; i < world.objects.size(); ++i)
      r.setPose(r.addObject(world.objects[i].first, world.objects[i].second), world.poses[i]);
    r.render(lookAt({0.2, -0.1, 0.4}, {0.42, 0.12, 0.03}), image[threads - 1]);
  }
  ASSERT_EQ(image[0].getSize(), image[1].getSize());
  long differing = 0, textured = 0;
  for (unsigned i = 0; i < image[0].getSize(); ++i) {
    differing += image[0].bitmap[i] != image[1].bitmap[i];
    textured += image[0].bitmap[i] != 0;
  }
  EXPECT_EQ(differing, 0);
  EXPECT_GT(textured, static_cast<long>(image[0].getSize() / 2));  // the table and the boxes were drawn
}

TEST(SceneRenderer, TheImageNoiseIsGaussianWithTheGivenSigma) {
  // A far view of the bare table (grey 120, its grid lines 112), with and without noise: the differences'
  // mean, standard deviation and tails against N(0, 3) rounded, for both engines' noise.
  for (SceneRenderer::Engine engine : {SceneRenderer::Engine::scanline, SceneRenderer::Engine::visp}) {
    SceneRenderer::Config clean, noisy;
    clean.engine = noisy.engine = engine;
    noisy.noise_sigma = 3.0;
    SceneRenderer a(webcam(), "36h11", clean), b(webcam(), "36h11", noisy);
    const Eigen::Isometry3d wMc = lookAt({0.3, 0.0, 0.6}, {0.35, 0.0, 0.0});
    vpImage<unsigned char> A, B;
    a.render(wMc, A);
    double sum = 0, squares = 0, beyond = 0, n = 0;
    for (int frame = 0; frame < 3; ++frame) {
      b.render(wMc, B);
      for (unsigned i = 0; i + 1 < A.getHeight(); ++i)
        for (unsigned j = 0; j + 1 < A.getWidth(); ++j) {
          const double d = double(B[i][j]) - double(A[i][j]);
          sum += d;
          squares += d * d;
          beyond += std::abs(d) >= 7;  // |N(0, 3)| rounded to 7 or more: P(|z| > 6.5 / 3) = 0.0303
          ++n;
        }
    }
    const double mean = sum / n, sd = std::sqrt(squares / n - mean * mean);
    EXPECT_NEAR(mean, 0.0, 0.02);
    EXPECT_NEAR(sd, std::sqrt(9.0 + 1.0 / 12.0), 0.03);  // the rounding adds 1/12
    EXPECT_NEAR(beyond / n, 0.0303, 0.002);
  }
}

}  // namespace
}  // namespace clearview
