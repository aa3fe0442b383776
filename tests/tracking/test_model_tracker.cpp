// The model-based tracker on Debian's recorded cube sequence (visp-images-data mbt/cube: 218 frames of a
// textured 8.4 cm cube, hand-held camera): it must follow it to the end.

#include "tracking/model_tracker.h"
#include "tracking/visp_conversions.h"

#include <visp3/core/vpImage.h>
#include <visp3/core/vpPoseVector.h>
#include <visp3/io/vpImageIo.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

namespace clearview {
namespace {

const std::string kMbt = std::string(CLEARVIEW_VISP_IMAGES) + "/mbt";

TEST(ModelTracker, FollowsTheRecordedCubeSequenceToTheEnd) {
  ASSERT_TRUE(std::filesystem::exists(kMbt + "/cube/image0000.pgm")) << "setup.sh installs visp-images-data";
  CameraIntrinsics cam;  // mbt/cube.xml
  cam.px = 547.7367575;
  cam.py = 542.0744058;
  cam.u0 = 338.7036994;
  cam.v0 = 234.5083345;
  ModelTracker tracker(kMbt + "/cube.cao", cam, ModelTracker::Config(), kMbt + "/cube.xml");
  // Initial pose of frame 0, shipped with the data: tx ty tz thetaux thetauy thetauz.
  std::ifstream pos(kMbt + "/cube.0.pos");
  double v[6];
  for (double& x : v)
    pos >> x;
  ASSERT_TRUE(pos) << "cube.0.pos";
  const Eigen::Isometry3d cMo =
      toEigen(vpHomogeneousMatrix(vpPoseVector(v[0], v[1], v[2], v[3], v[4], v[5])));
  vpImage<unsigned char> I;
  vpImageIo::read(I, kMbt + "/cube/image0000.pgm");
  // The projection error must tell a wrong pose: started 3 cm off, the first frame fits worse (or is lost).
  {
    ModelTracker off(kMbt + "/cube.cao", cam, ModelTracker::Config(), kMbt + "/cube.xml");
    Eigen::Isometry3d wrong = cMo;
    wrong.translation().x() += 0.03;
    off.init(I, wrong);
    tracker.init(I, cMo);
    vpImage<unsigned char> I1;
    vpImageIo::read(I1, kMbt + "/cube/image0001.pgm");
    const bool off_ok = off.track(I1);
    ASSERT_TRUE(tracker.track(I1));
    std::printf("first frame projection error: from the shipped pose %.2f deg, from 3 cm off %.2f deg%s\n",
                tracker.projectionErrorDeg(), off.projectionErrorDeg(), off_ok ? "" : " (lost)");
    EXPECT_GT(off.projectionErrorDeg(), tracker.projectionErrorDeg() + 3.0);
  }
  tracker.init(I, cMo);
  int frames = 0;
  double worst = 0, sum = 0;
  std::string per_frame;
  char name[64];
  for (int k = 1;; ++k) {
    std::snprintf(name, sizeof name, "/cube/image%04d.pgm", k);
    if (!std::filesystem::exists(kMbt + name)) break;
    vpImageIo::read(I, kMbt + name);
    ASSERT_TRUE(tracker.track(I)) << "lost at frame " << k << ", projection error "
                                  << tracker.projectionErrorDeg();
    ++frames;
    worst = std::max(worst, tracker.projectionErrorDeg());
    sum += tracker.projectionErrorDeg();
    // The cube stays at a plausible distance (hand-held camera, 0.2 - 1 m).
    EXPECT_GT(tracker.pose().translation().z(), 0.2) << k;
    EXPECT_LT(tracker.pose().translation().z(), 1.0) << k;
    if (k % 20 == 0)
      per_frame += " " + std::to_string(k) + ":" + std::to_string(tracker.projectionErrorDeg()).substr(0, 5);
  }
  std::printf("tracked %d frames; projection error (deg) mean %.2f, worst %.2f; every 20th frame:%s\n",
              frames, sum / frames, worst, per_frame.c_str());
  EXPECT_GE(frames, 200);
}

}  // namespace
}  // namespace clearview
