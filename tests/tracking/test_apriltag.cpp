// AprilTag poses on real recorded data (Debian's visp-images-data) against the data set's ground truth;
// the edge refinement against the synthetic camera's exact corners; the detector's threads.

#include "tracking/apriltag_detector.h"
#include "tracking/scene_renderer.h"
#include "tracking_test_support.h"

#include <visp3/core/vpImage.h>
#include <visp3/io/vpImageIo.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <random>
#include <vector>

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

/// The table-top scene's goal and occluder (3 cm tags) seen by the synthetic camera from 12 viewpoints
/// 30-45 cm away, and every tag's true corners in each frame.
struct RenderedTags {
  std::vector<vpImage<unsigned char>> frames;
  std::vector<std::map<int, std::array<Eigen::Vector2d, 4>>> truth;  // per frame, by tag id
  std::map<int, double> sizes;

  explicit RenderedTags(double noise_sigma) {
    const Scene scene = loadScene(test::kData + "/scenes/tabletop.json");
    sizes = test::tagSizes(scene);
    SceneRenderer::Config rc;
    rc.noise_sigma = noise_sigma;
    SceneRenderer renderer(test::webcam(), scene.family, rc);
    std::map<int, std::array<Eigen::Vector3d, 4>> world;
    for (const auto& [role, wMo] : {std::pair{ObjectRole::goal, test::at({0.40, 0.10, 0.02})},
                                    std::pair{ObjectRole::occluder, test::at({0.44, 0.19, 0.06}, 0.4)}}) {
      const SceneObject& o = *scene.find(role);
      renderer.setPose(renderer.addObject(o.model, o.tags), wMo);
      for (const SceneTag& t : o.tags) {
        auto c = t.corners();
        for (auto& p : c)
          p = wMo * p;
        world[t.id] = c;
      }
    }
    for (int i = 0; i < 12; ++i) {
      const double a = 0.5 * i;
      const Eigen::Isometry3d wMc = test::lookAt(
          {0.40 + 0.3 * std::cos(a), 0.10 + 0.3 * std::sin(a), 0.28 + 0.01 * i}, {0.42, 0.14, 0.04});
      frames.emplace_back();
      renderer.render(wMc, frames.back());
      auto& seen = truth.emplace_back();
      for (const auto& [id, c] : world)
        for (size_t k = 0; k < 4; ++k)
          seen[id][k] = test::webcam().project(wMc.inverse() * c[k], 0.0).uv;
    }
  }

  /// The median over the corners of the tags `detector` finds in every frame of their distance to the
  /// truth (px), and how many tags it found.
  std::pair<double, int> medianError(AprilTagDetector& detector) const {
    std::vector<double> errors;
    int tags = 0;
    for (size_t i = 0; i < frames.size(); ++i)
      for (const TagDetection& d : detector.detect(frames[i])) {
        ++tags;
        for (size_t k = 0; k < 4; ++k)
          errors.push_back((d.corners[k] - truth[i].at(d.id)[k]).norm());
      }
    if (errors.empty()) return {INFINITY, 0};
    std::nth_element(errors.begin(), errors.begin() + static_cast<long>(errors.size() / 2), errors.end());
    return {errors[errors.size() / 2], tags};
  }
};

TEST(AprilTag, RefinedEdgesBringTheDecimatedSearchsCornersToTheRenderedTruth) {
  for (double noise : {0.0, 3.0}) {
    const RenderedTags rendered(noise);
    AprilTagDetector full("36h11", 0.03, test::webcam(), rendered.sizes);
    AprilTagDetector decimated("36h11", 0.03, test::webcam(), rendered.sizes, 2.0);
    AprilTagDetector refined("36h11", 0.03, test::webcam(), rendered.sizes, 2.0);
    refined.setRefineEdges(true);
    const auto [e_full, n_full] = rendered.medianError(full);
    const auto [e_dec, n_dec] = rendered.medianError(decimated);
    const auto [e_ref, n_ref] = rendered.medianError(refined);
    std::printf(
        "image noise %.0f: median corner error %.3f px at decimation 1 (%d tags), %.3f px at 2 (%d), %.3f px "
        "at 2 refined (%d)\n",
        noise, e_full, n_full, e_dec, n_dec, e_ref, n_ref);
    ASSERT_GT(n_dec, 30) << "noise " << noise;
    EXPECT_EQ(n_ref, n_dec) << "the refinement drops no tag (one it cannot re-fit keeps its corners)";
    EXPECT_LT(e_ref, 0.75 * e_dec) << "noise " << noise;
    EXPECT_LE(e_ref, e_full + 0.02) << "noise " << noise << ": as close as decimation 1's";
  }
}

TEST(AprilTag, AVideoFindsATagEnteringTheViewWithinThreeFrames) {
  // The camera watches the goal, whose tags the video search follows in their regions; the occluder, with
  // its tags, then stands in view. Whatever frame of the search's cycle it comes at, its tags are found
  // within 3 frames.
  const Scene scene = loadScene(test::kData + "/scenes/tabletop.json");
  SceneRenderer renderer(test::webcam(), scene.family, SceneRenderer::Config());
  const SceneObject& g = *scene.find(ObjectRole::goal);
  const SceneObject& o = *scene.find(ObjectRole::occluder);
  renderer.setPose(renderer.addObject(g.model, g.tags), test::at({0.40, 0.10, 0.02}));
  const int occluder = renderer.addObject(o.model, o.tags);
  const Eigen::Isometry3d wMc = test::lookAt({0.42, -0.18, 0.32}, {0.42, 0.12, 0.04});
  vpImage<unsigned char> before, after;
  renderer.setPose(occluder, test::at({3.0, 3.0, 0.06}));  // far out of view
  renderer.render(wMc, before);
  renderer.setPose(occluder, test::at({0.44, 0.19, 0.06}, 0.3));
  renderer.render(wMc, after);
  const std::map<int, double> sizes = test::tagSizes(scene);
  AprilTagDetector whole("36h11", 0.03, test::webcam(), sizes);
  std::vector<int> goal_ids, new_ids;
  for (const TagDetection& d : whole.detect(before))
    goal_ids.push_back(d.id);
  for (const TagDetection& d : whole.detect(after))
    if (std::find(goal_ids.begin(), goal_ids.end(), d.id) == goal_ids.end()) new_ids.push_back(d.id);
  ASSERT_GE(goal_ids.size(), 2u) << "the video must follow tags before the new ones come";
  ASSERT_GE(new_ids.size(), 1u) << "the occluder's tags must be in view";
  int worst = 0;
  for (int phase = 0; phase < 12; ++phase) {
    AprilTagDetector video("36h11", 0.03, test::webcam(), sizes);
    video.roi_tracking = true;
    for (int k = 0; k < 12 + phase; ++k)
      ASSERT_EQ(video.detect(before).size(), goal_ids.size()) << "frame " << k;
    int frames = 0;
    for (bool all = false; !all && frames < 20;) {
      const std::vector<TagDetection> found = video.detect(after);
      ++frames;
      all = std::all_of(new_ids.begin(), new_ids.end(), [&](int id) {
        return std::any_of(found.begin(), found.end(), [&](const TagDetection& d) { return d.id == id; });
      });
    }
    worst = std::max(worst, frames);
  }
  std::printf("%zu new tags found after at most %d frames\n", new_ids.size(), worst);
  EXPECT_LE(worst, 3);
}

TEST(AprilTag, PredictedRegionsFindTheWholeImagesTagsAndCorners) {
  // A video in which the camera circles the table-top objects, faster than the tracker's own test, and
  // swings its view up and back. Against the whole-image search of the same frames, the predicted regions
  // (on the threshold tiles) give the very same corners for nearly every tag (measured: 99.5-99.8 %), and
  // lose about as many tags as the half-tag regions do (21 of about 1000 against 19-20), each found back
  // within 3 frames. The half-tag regions, off the tiles, move the corners of 11-15 % of the tags, by up to
  // 1 px.
  const Scene scene = loadScene(test::kData + "/scenes/tabletop.json");
  for (const double noise : {0.0, 3.0}) {
    SceneRenderer::Config rc;
    rc.noise_sigma = noise;
    SceneRenderer renderer(test::webcam(), scene.family, rc);
    for (const auto& [role, where] : std::vector<std::pair<ObjectRole, Eigen::Vector3d>>{
             {ObjectRole::goal, {0.40, 0.10, 0.02}}, {ObjectRole::occluder, {0.44, 0.19, 0.06}}}) {
      const SceneObject& o = *scene.find(role);
      renderer.setPose(renderer.addObject(o.model, o.tags), test::at(where));
    }
    const std::map<int, double> sizes = test::tagSizes(scene);
    auto detector = [&](bool video, bool predicted) {
      auto d = std::make_unique<AprilTagDetector>("36h11", 0.03, test::webcam(), sizes);
      d->roi_tracking = video;
      d->predicted_regions = predicted;
      return d;
    };
    struct Tally {
      int found = 0, identical = 0, lost = 0, longest_loss = 0;
      std::map<int, int> losing;  // tag id -> frames in a row the whole image found it and this did not
    };
    const auto whole = detector(false, false);
    const auto predicted = detector(true, true), halves = detector(true, false);
    Tally tp, th;
    const int frames = 120;
    for (int k = 0; k < frames; ++k) {
      const double a = 2.0 * M_PI * k / frames;
      const Eigen::Vector3d centre(0.42, 0.14, 0.04);
      const Eigen::Vector3d eye = centre + Eigen::Vector3d(0.3 * std::cos(a), 0.3 * std::sin(a), 0.3);
      const Eigen::Vector3d target = centre + Eigen::Vector3d(0, 0, 0.25 * std::max(0.0, std::sin(3 * a)));
      vpImage<unsigned char> I;
      renderer.render(test::lookAt(eye, target), I);
      const std::vector<TagDetection> w = whole->detect(I);
      for (auto [regions, t] : {std::make_pair(predicted.get(), &tp), std::make_pair(halves.get(), &th)}) {
        const std::vector<TagDetection> r = regions->detect(I);
        std::map<int, int> losing;
        for (const TagDetection& d : w) {
          const auto in =
              std::find_if(r.begin(), r.end(), [&](const TagDetection& o) { return o.id == d.id; });
          if (in == r.end()) {
            ++t->lost;
            losing[d.id] = t->losing[d.id] + 1;
            t->longest_loss = std::max(t->longest_loss, losing[d.id]);
            continue;
          }
          ++t->found;
          double moved = 0;
          for (size_t c = 0; c < 4; ++c)
            moved = std::max(moved, (in->corners[c] - d.corners[c]).norm());
          t->identical += moved < 1e-3;  // libapriltag keeps corners in floats: 3e-5 px at 640 px
        }
        t->losing = losing;
      }
    }
    for (const auto& [name, t] : {std::make_pair("predicted", &tp), std::make_pair("half-tag", &th)})
      std::printf(
          "noise %.0f, %s regions: %d tags found as in the whole image, %d of them with the same corners; "
          "%d lost, each found back within %d frames\n",
          noise, name, t->found, t->identical, t->lost, t->longest_loss + 1);
    EXPECT_GT(tp.found, 4 * frames) << "the video must show several tags in most frames";
    EXPECT_GE(tp.identical, 0.99 * tp.found) << "noise " << noise;
    EXPECT_LT(th.identical, 0.95 * th.found) << "noise " << noise << ": half-tag regions, off the tiles";
    EXPECT_LE(tp.lost, 1.25 * th.lost + 2) << "noise " << noise;
    EXPECT_LE(tp.longest_loss + 1, 3) << "noise " << noise;
  }
}

TEST(AprilTag, TheNoiseSpanIsTheUnclippedPartsNoise) {
  // 60 % of the image black, its noise cut at 0 (the synthetic camera's black beyond the table), the rest
  // grey with the same Gaussian noise: the span is the grey part's, as on an all-grey image (10). Counting
  // the clipped tiles gave 7, a contrast floor the grey part's noise passed, and frames that
  // took twice as long (bench track's rendered video).
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 3.0);
  auto pixel = [&](double level) {
    return static_cast<unsigned char>(std::clamp(std::lround(level + noise(rng)), 0L, 255L));
  };
  vpImage<unsigned char> grey(480, 640), mixed(480, 640);
  for (unsigned r = 0; r < 480; ++r)
    for (unsigned c = 0; c < 640; ++c) {
      grey[r][c] = pixel(120);
      mixed[r][c] = r < 288 ? pixel(0) : pixel(120);
    }
  const int all_grey = imageNoiseSpan(grey), with_black = imageNoiseSpan(mixed);
  std::printf("noise span: all grey %d, 60 %% clipped black %d\n", all_grey, with_black);
  EXPECT_GE(all_grey, 8);  // 16 samples of sigma 3 span about 3.5 sigma
  EXPECT_LE(all_grey, 13);
  EXPECT_NEAR(with_black, all_grey, 1);
}

TEST(AprilTag, TwoThreadsFindWhatOneFinds) {
  const std::string image_file = kImages + "/AprilTag/AprilTag.pgm";
  ASSERT_TRUE(std::filesystem::exists(image_file)) << image_file << " missing";
  vpImage<unsigned char> I;
  vpImageIo::read(I, image_file);
  CameraIntrinsics cam;
  cam.px = cam.py = 615.17;
  cam.u0 = 312.19;
  cam.v0 = 243.44;
  AprilTagDetector one("36h11", 0.053, cam), two("36h11", 0.053, cam);
  two.setThreads(2);
  EXPECT_THROW(two.setThreads(0), std::invalid_argument);
  const std::vector<TagDetection> a = one.detect(I), b = two.detect(I);
  ASSERT_EQ(a.size(), 12u);
  ASSERT_EQ(b.size(), a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].id, b[i].id);
    for (size_t k = 0; k < 4; ++k)
      EXPECT_LT((a[i].corners[k] - b[i].corners[k]).norm(), 1e-9) << "tag " << a[i].id;
  }
}

TEST(AprilTag, RejectsFamiliesViSP35CannotDetect) {
  EXPECT_THROW(AprilTagDetector("standard41h12", 0.05, CameraIntrinsics()), std::invalid_argument);
  EXPECT_THROW(AprilTagDetector("36h11", 0.0, CameraIntrinsics()), std::invalid_argument);
}

}  // namespace
}  // namespace clearview
