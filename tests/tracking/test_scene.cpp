// The scene file (data/scenes/, docs/scenes.md) and the synthetic camera: rendered tags are detected where
// the scene puts them, and an occluder really hides what is behind it.

#include "tracking/apriltag_detector.h"
#include "tracking/scene.h"
#include "tracking/scene_renderer.h"
#include "tracking_test_support.h"

#include <visp3/core/vpImage.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

namespace clearview {
namespace {

using test::at;
using test::kData;
using test::lookAt;
using test::tagSizes;
using test::webcam;

namespace fs = std::filesystem;

TEST(Scene, TabletopSceneLoads) {
  const Scene s = loadScene(kData + "/scenes/tabletop.json");
  EXPECT_EQ(s.family, "36h11");
  ASSERT_NE(s.find(ObjectRole::goal), nullptr);
  ASSERT_NE(s.find(ObjectRole::occluder), nullptr);
  ASSERT_NE(s.find(ObjectRole::tool), nullptr);
  const SceneObject& goal = *s.find(ObjectRole::goal);
  EXPECT_EQ(goal.tags.size(), 5u);
  EXPECT_NEAR(goal.model.points[6].z(), 0.02, 1e-12);  // scaled to metres
  // The goal polygon defaults to the top face; the top tag lies on it, centred, z into the face.
  EXPECT_GT(goal.model.normals[goal.goal_face].z(), 0.99);
  EXPECT_EQ(goal.tags[0].face, goal.goal_face);
  EXPECT_NEAR(goal.tags[0].oMt.translation().z(), 0.02, 1e-12);
  EXPECT_NEAR(goal.tags[0].oMt.linear().col(2).z(), 1.0, 1e-12);
  for (const Eigen::Vector3d& c : goal.tags[0].corners())
    EXPECT_NEAR(std::max(std::abs(c.x()), std::abs(c.y())), 0.015, 1e-12);
}

/// Writes `text` as a scene next to the data folder's objects and expects loadScene to fail with `what`.
void expectSceneError(const std::string& text, const std::string& what) {
  const fs::path dir = fs::temp_directory_path() / "clearview-scene-test";
  fs::create_directories(dir);
  const fs::path file = dir / "bad.json";
  std::ofstream(file) << text;
  try {
    loadScene(file.string());
    ADD_FAILURE() << "accepted: " << text;
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
  }
}

TEST(Scene, BadFilesAreRejectedNamingKeyAndValue) {
  const std::string model = "\"" + kData + "/objects/box.cao\"";
  const std::string head = "{\"objects\": [{\"name\": \"g\", \"role\": \"goal\", \"model\": " + model;
  expectSceneError("{", "not valid JSON");
  expectSceneError("{\"objects\": []}", "objects = []: expected a non-empty array");
  expectSceneError("{\"family\": \"36h10\", \"objects\": []}", "family = \"36h10\"");
  expectSceneError(head + ", \"colour\": 1, \"tags\": [{\"id\": 0, \"size\": 0.3, \"face\": 1}]}]}",
                   "objects[0].colour: unknown key");
  expectSceneError(head + ", \"tags\": [{\"id\": 0, \"size\": -0.3, \"face\": 1}]}]}",
                   "objects[0].tags[0].size = -0.3: must be positive");
  expectSceneError(head + ", \"tags\": [{\"id\": 0, \"size\": 0.3, \"face\": 6}]}]}",
                   "objects[0].tags[0].face = 6: expected a face index of the model, 0..5");
  expectSceneError(head +
                       ", \"tags\": [{\"id\": 0, \"size\": 0.3, \"face\": 1}, {\"id\": 0, \"size\": 0.3, "
                       "\"face\": 2}]}]}",
                   "objects[0].tags[1].id = 0: this tag id is used twice");
  // Larger than the unit face, or floating off it.
  expectSceneError(head + ", \"tags\": [{\"id\": 0, \"size\": 1.2, \"face\": 1}]}]}",
                   "objects[0].tags[0]: the tag does not lie flat inside a face");
  expectSceneError(head +
                       ", \"tags\": [{\"id\": 0, \"size\": 0.3, \"pose\": [0, 0, 0.6, 3.14159265358979, 0, "
                       "0]}]}]}",
                   "objects[0].tags[0]: the tag does not lie flat inside a face");
  expectSceneError(head + ", \"scale\": [1, 0, 1], \"tags\": [{\"id\": 0, \"size\": 0.3, \"face\": 1}]}]}",
                   "objects[0].scale = [1,0,1]: every scale must be positive");
  expectSceneError("{\"objects\": [{\"name\": \"g\", \"role\": \"tool\", \"model\": " + model +
                       ", \"tags\": [{\"id\": 0, \"size\": 0.3, \"face\": 1}]}]}",
                   "objects[0].mount: a tool marker needs its pose");
  expectSceneError(
      "{\"objects\": [{\"name\": \"g\", \"role\": \"goal\", \"model\": \"nowhere.cao\", \"tags\": "
      "[]}]}",
      "objects[0].model = \"nowhere.cao\"");
}

/// The tabletop scene's goal and occluder placed as in reach-behind-low-box.
struct RenderedWorld {
  Scene scene = loadScene(kData + "/scenes/tabletop.json");
  SceneRenderer renderer{webcam(), "36h11"};
  Eigen::Isometry3d wMgoal = at({0.40, 0.10, 0.02}), wMocc = at({0.44, 0.19, 0.06});
  RenderedWorld() {
    const SceneObject& g = *scene.find(ObjectRole::goal);
    const SceneObject& o = *scene.find(ObjectRole::occluder);
    renderer.setPose(renderer.addObject(g.model, g.tags), wMgoal);
    renderer.setPose(renderer.addObject(o.model, o.tags), wMocc);
  }
};

TEST(SceneRenderer, RenderedTagsAreDetectedWhereTheSceneGluedThem) {
  RenderedWorld w;
  const Scene& s = w.scene;
  AprilTagDetector detector("36h11", 0.03, webcam(), tagSizes(s));
  std::map<int, Eigen::Isometry3d> wMt;
  for (const SceneTag& t : s.find(ObjectRole::goal)->tags)
    wMt[t.id] = w.wMgoal * t.oMt;
  for (const SceneTag& t : s.find(ObjectRole::occluder)->tags)
    wMt[t.id] = w.wMocc * t.oMt;
  // Several viewpoints around the objects, 35 to 55 cm away.
  const std::vector<Eigen::Vector3d> eyes = {
      {0.05, 0.10, 0.40}, {0.10, -0.15, 0.35}, {0.15, 0.40, 0.40}, {0.40, -0.20, 0.30}};
  int checked = 0;
  double worst_t = 0, worst_r = 0, worst_along = 0;
  for (const Eigen::Vector3d& eye : eyes) {
    const Eigen::Isometry3d wMc = lookAt(eye, {0.42, 0.14, 0.04});
    vpImage<unsigned char> I;
    w.renderer.render(wMc, I);
    const auto tags = detector.detect(I);
    EXPECT_GE(tags.size(), 3u) << "viewpoint " << eye.transpose();
    for (const TagDetection& d : tags) {
      ASSERT_TRUE(wMt.count(d.id)) << "tag " << d.id << " is not in the scene";
      const Eigen::Isometry3d truth = wMc.inverse() * wMt[d.id];
      const double dr = Eigen::AngleAxisd(d.cMo.linear() * truth.linear().transpose()).angle();
      // A single 30-pixel tag fixes its direction well and its distance only to about its corner error over
      // its size (0.3 px / 30 px = 1 %): judge the two apart.
      const Eigen::Vector3d ray = truth.translation().normalized();
      const Eigen::Vector3d err = d.cMo.translation() - truth.translation();
      const double lateral = (err - err.dot(ray) * ray).norm(), along = std::abs(err.dot(ray));
      EXPECT_LT(lateral, 0.0015) << "tag " << d.id << " from " << eye.transpose();
      EXPECT_LT(along, 0.03 * truth.translation().norm()) << "tag " << d.id << " from " << eye.transpose();
      // Grazing views of a small tag are the planar ambiguity's worst case: judge those by position only.
      const double incidence = std::acos(std::abs(truth.linear().col(2).dot(ray)));
      if (incidence < 1.2) {
        EXPECT_LT(dr, 0.06) << "tag " << d.id << " from " << eye.transpose();
        worst_r = std::max(worst_r, dr);
      }
      worst_t = std::max(worst_t, lateral);
      worst_along = std::max(worst_along, along / truth.translation().norm());
      ++checked;
    }
  }
  EXPECT_GE(checked, 12);
  std::printf(
      "rendered tags: %d poses, worst lateral %.2f mm, along the ray %.1f %% of the distance, %.4f rad\n",
      checked, 1e3 * worst_t, 100 * worst_along, worst_r);
}

TEST(SceneRenderer, SmallFarTagsKeepTheirOrientationThroughThePlanarAmbiguity) {
  // The goal's 3 cm top tag seen from 1 m at 35 degrees: about 16 px, where the two planar solutions fit
  // the corners almost equally. The camera circles slowly; the pose must never flip to the mirror solution.
  const Scene s = loadScene(kData + "/scenes/tabletop.json");
  const SceneObject& g = *s.find(ObjectRole::goal);
  SceneRenderer renderer(webcam(), "36h11");
  const Eigen::Isometry3d wMo = at({0.40, 0.10, 0.02});
  renderer.setPose(renderer.addObject(g.model, g.tags), wMo);
  AprilTagDetector detector("36h11", 0.03, webcam(), tagSizes(s));
  int seen = 0, ambiguous = 0;
  double worst = 0;
  for (int k = 0; k < 30; ++k) {
    const double a = 0.02 * k;
    const Eigen::Vector3d eye = Eigen::Vector3d(0.40, 0.10, 0.04) +
                                1.0 * Eigen::Vector3d(-std::cos(a) * 0.82, std::sin(a) * 0.82, 0.57);
    const Eigen::Isometry3d wMc = lookAt(eye, {0.40, 0.10, 0.04});
    vpImage<unsigned char> I;
    renderer.render(wMc, I);
    for (const TagDetection& d : detector.detect(I)) {
      if (d.id != 0) continue;  // the top tag
      ++seen;
      ambiguous += d.ambiguous ? 1 : 0;
      const Eigen::Isometry3d truth = wMc.inverse() * wMo * g.tags[0].oMt;
      worst = std::max(worst, Eigen::AngleAxisd(d.cMo.linear() * truth.linear().transpose()).angle());
    }
  }
  std::printf("far tag: seen in %d of 30 frames, %d ambiguous, worst rotation error %.3f rad\n", seen,
              ambiguous, worst);
  EXPECT_GE(seen, 25);
  EXPECT_GT(ambiguous, 0) << "the test should exercise the ambiguous case";
  EXPECT_LT(worst, 0.25) << "a flip to the mirror solution is about 1.2 rad here";
}

TEST(SceneRenderer, TheOccluderHidesTheGoalBehindIt) {
  RenderedWorld w;
  AprilTagDetector detector("36h11", 0.03, webcam(), tagSizes(w.scene));
  // From beyond the occluder, on the line through both centres: the goal is behind it.
  const Eigen::Vector3d goal = w.wMgoal.translation(), occ = w.wMocc.translation();
  const Eigen::Vector3d eye = occ + 0.35 * (occ - goal).normalized() + Eigen::Vector3d(0, 0, 0.05);
  vpImage<unsigned char> I;
  w.renderer.render(lookAt(eye, goal), I);
  const auto tags = detector.detect(I);
  bool occluder_seen = false;
  for (const TagDetection& d : tags) {
    EXPECT_GE(d.id, 10) << "goal tag " << d.id << " seen through the occluder";
    occluder_seen = occluder_seen || d.id >= 10;
  }
  EXPECT_TRUE(occluder_seen);
  // Without the occluder, from the same place, the goal's tags are seen.
  SceneRenderer alone(webcam(), "36h11");
  const SceneObject& g = *w.scene.find(ObjectRole::goal);
  alone.setPose(alone.addObject(g.model, g.tags), w.wMgoal);
  alone.render(lookAt(eye, goal), I);
  EXPECT_FALSE(detector.detect(I).empty());
}

TEST(SceneRenderer, BlurAndNoiseChangeTheImageButNotItsSize) {
  const Scene s = loadScene(kData + "/scenes/tabletop.json");
  SceneRenderer::Config cfg;
  cfg.blur_sigma_px = 1.0;
  cfg.noise_sigma = 4.0;
  SceneRenderer sharp(webcam(), "36h11"), soft(webcam(), "36h11", cfg);
  const SceneObject& g = *s.find(ObjectRole::goal);
  sharp.setPose(sharp.addObject(g.model, g.tags), at({0.4, 0.1, 0.02}));
  soft.setPose(soft.addObject(g.model, g.tags), at({0.4, 0.1, 0.02}));
  vpImage<unsigned char> a, b;
  const Eigen::Isometry3d wMc = lookAt({0.1, 0.1, 0.4}, {0.4, 0.1, 0.02});
  sharp.render(wMc, a);
  soft.render(wMc, b);
  ASSERT_EQ(b.getWidth(), 640u);
  ASSERT_EQ(b.getHeight(), 480u);
  double diff = 0;
  for (unsigned i = 0; i < a.getSize(); ++i)
    diff += std::abs(static_cast<int>(a.bitmap[i]) - static_cast<int>(b.bitmap[i]));
  EXPECT_GT(diff / a.getSize(), 2.0);
  // Still detectable.
  AprilTagDetector detector("36h11", 0.03, webcam(), tagSizes(s));
  EXPECT_FALSE(detector.detect(b).empty());
}

}  // namespace
}  // namespace clearview
