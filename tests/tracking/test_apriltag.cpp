// AprilTag poses on real recorded data (Debian's visp-images-data) against the data set's ground truth.

#include "tracking/apriltag_detector.h"

#include <visp3/core/vpImage.h>
#include <visp3/io/vpImageIo.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>

namespace clearview {
namespace {

const std::string kImages = CLEARVIEW_VISP_IMAGES;

TEST(AprilTag, PosesOnTheRecordedSheetMatchGroundTruth) {
  const std::string image_file = kImages + "/AprilTag/AprilTag.pgm";
  ASSERT_TRUE(std::filesystem::exists(image_file))
      << image_file << " missing: setup.sh installs visp-images-data";
  vpImage<unsigned char> I;
  vpImageIo::read(I, image_file);
  CameraIntrinsics cam;
  cam.px = 615.1674805;
  cam.py = 615.1675415;
  cam.u0 = 312.1889954;
  cam.v0 = 243.4373779;
  AprilTagDetector detector("36h11", 0.053, cam);
  const std::vector<TagDetection> tags = detector.detect(I);
  const auto gt = loadTagGroundTruth(kImages + "/AprilTag/ground_truth_pose.txt");
  ASSERT_GE(gt.size(), 8u);
  int matched = 0;
  double worst_t = 0, worst_r = 0;
  for (const auto& [id, g] : gt) {
    const auto it = std::find_if(tags.begin(), tags.end(), [&](const TagDetection& d) { return d.id == id; });
    ASSERT_NE(it, tags.end()) << "tag " << id << " not detected";
    const double dt = (it->cMo.translation() - g.translation()).norm();
    const double dr = Eigen::AngleAxisd(it->cMo.linear() * g.linear().transpose()).angle();
    EXPECT_LE(dt, 0.005) << "tag " << id;
    EXPECT_LE(dr, 0.005) << "tag " << id;
    EXPECT_LT(it->reprojection_error_px, 1.0) << "tag " << id;
    worst_t = std::max(worst_t, dt);
    worst_r = std::max(worst_r, dr);
    ++matched;
  }
  std::printf("%d tags against ground truth: worst position error %.2f mm, worst rotation error %.4f rad\n",
              matched, 1e3 * worst_t, worst_r);
}

TEST(AprilTag, RejectsFamiliesViSP35CannotDetect) {
  EXPECT_THROW(AprilTagDetector("standard41h12", 0.05, CameraIntrinsics()), std::invalid_argument);
  EXPECT_THROW(AprilTagDetector("36h11", 0.0, CameraIntrinsics()), std::invalid_argument);
}

}  // namespace
}  // namespace clearview
