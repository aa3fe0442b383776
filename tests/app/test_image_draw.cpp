// Clipped drawing (app/image_draw.h): no line reaches ViSP's drawLine with an end outside the image; and what
// the camera view writes for the operator.

#include "app/camera_view.h"
#include "app/image_draw.h"
#include "servo/servo_controller.h"

#include <gtest/gtest.h>

#include <random>

namespace clearview::app {
namespace {

TEST(ClipSegment, TheClippedPartIsInsideAndOnTheSegment) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> coord(-300, 900);
  const Eigen::Vector2d lo(2, 2), hi(637, 477);
  int clipped = 0, dropped = 0, whole = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const Eigen::Vector2d a(coord(rng), coord(rng)), b(coord(rng), coord(rng));
    Eigen::Vector2d p = a, q = b;
    const bool inside = clipSegment(p, q, lo, hi);
    // Brute force: does any of 2000 points along a-b lie inside?
    bool any = false;
    for (int k = 0; k <= 2000 && !any; ++k) {
      const Eigen::Vector2d x = a + (k / 2000.0) * (b - a);
      any = (x.array() >= lo.array()).all() && (x.array() <= hi.array()).all();
    }
    if (any) {
      ASSERT_TRUE(inside) << a.transpose() << " -> " << b.transpose();
    }
    if (!inside) {
      ++dropped;
      continue;
    }
    for (const Eigen::Vector2d& x : {p, q}) {
      ASSERT_TRUE(((x.array() >= lo.array() - 1e-9).all() && (x.array() <= hi.array() + 1e-9).all()))
          << x.transpose();
      // On the original segment: collinear and between its ends.
      const Eigen::Vector2d d = b - a, r = x - a;
      EXPECT_NEAR(d.x() * r.y() - d.y() * r.x(), 0.0, 1e-6 * (1 + d.squaredNorm()));
      EXPECT_GE(r.dot(d), -1e-9);
      EXPECT_LE(r.dot(d), d.squaredNorm() + 1e-9);
    }
    ((p - a).norm() < 1e-12 && (q - b).norm() < 1e-12 ? whole : clipped)++;
  }
  EXPECT_GT(clipped, 1000);
  EXPECT_GT(dropped, 1000);
  EXPECT_GT(whole, 100);
  Eigen::Vector2d p(NAN, 1), q(5, 5);
  EXPECT_FALSE(clipSegment(p, q, lo, hi));
}

// The line that made ViSP 3.5 write ahead of a 640 x 480 image: it lies outside, above the top-left
// corner, and is not handed to ViSP at all. A line through the image is drawn.
TEST(ClipSegment, TheLineThatCorruptedTheHeapIsLeftOut) {
  Eigen::Vector2d p(-2.1467594044269731, 0.84928879208624153), q(19.665428781027344, -2.7773938642959308);
  EXPECT_FALSE(clipSegment(p, q, Eigen::Vector2d(2, 2), Eigen::Vector2d(637, 477)));
  vpImage<vpRGBa> I(480, 640, vpRGBa(0, 0, 0));
  drawLine(I, Eigen::Vector2d(-2.1467594044269731, 0.84928879208624153),
           Eigen::Vector2d(19.665428781027344, -2.7773938642959308), vpColor::red, 1);
  drawLine(I, Eigen::Vector2d(-50, 240), Eigen::Vector2d(700, 240), vpColor::red, 1);
  int red = 0;
  for (unsigned i = 0; i < I.getSize(); ++i)
    red += I.bitmap[i].R == 255;
  EXPECT_GT(red, 600);  // the horizontal line across, clipped to the margin
  EXPECT_LT(red, 700);
  EXPECT_EQ(I[0][10].R, 0);  // nothing of the first line
}

// The camera view tells the operator when the tool is held off a surface (log.csv's `sliding`): a line of
// text under the state's, there only while sliding.
TEST(CameraView, SaysWhenTheToolIsHeldOffASurface) {
  CameraIntrinsics camera;
  camera.width = 640;
  camera.height = 480;
  camera.px = camera.py = 600;
  camera.u0 = 320;
  camera.v0 = 240;
  CameraView view(camera, 20, false);
  ControlOutput out;
  auto lit = [&] {  // bright pixels in the band of the third text line (rows 52-70)
    int n = 0;
    for (unsigned i = 52; i < 70; ++i)
      for (unsigned j = 8; j < 400; ++j)
        n += view.image()[i][j].R > 200 && view.image()[i][j].G > 150;
    return n;
  };
  view.render(1.0, Eigen::Vector2d(300, 200), out);
  const int quiet = lit();
  out.sliding = true;
  view.render(1.0, Eigen::Vector2d(300, 200), out);
  EXPECT_EQ(quiet, 0);
  EXPECT_GT(lit(), 200);
}

}  // namespace
}  // namespace clearview::app
