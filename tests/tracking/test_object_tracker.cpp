// Object poses from several tags, the model-based tracker's follow-up and fallback, and the Observation the
// controller gets, on images of the synthetic camera whose ground truth is known exactly.

#include "tracking/object_tracker.h"
#include "tracking/scene_renderer.h"
#include "tracking_test_support.h"

#include <visp3/core/vpImage.h>

#include <gtest/gtest.h>

namespace clearview {
namespace {

using test::at;
using test::kData;
using test::lookAt;
using test::webcam;

struct World {
  Scene scene = loadScene(kData + "/scenes/tabletop.json");
  SceneRenderer renderer{webcam(), "36h11"};
  // The goal turned by 20 degrees: its tags are not square to the camera's axes.
  Eigen::Isometry3d wMgoal = at({0.40, 0.10, 0.02}, 0.35), wMocc = at({0.44, 0.19, 0.06});
  World() {
    const SceneObject& g = *scene.find(ObjectRole::goal);
    const SceneObject& o = *scene.find(ObjectRole::occluder);
    renderer.setPose(renderer.addObject(g.model, g.tags), wMgoal);
    renderer.setPose(renderer.addObject(o.model, o.tags), wMocc);
  }
  const ObjectEstimate& estimate(const std::vector<ObjectEstimate>& es, ObjectRole role) const {
    for (const ObjectEstimate& e : es)
      if (e.role == role) return e;
    throw std::runtime_error("no estimate");
  }
};

double angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle();
}

TEST(ObjectTracker, ObjectPosesFromSeveralTagsMatchTheRenderedTruth) {
  World w;
  ObjectTracker tracker(w.scene, webcam(), ObjectTracker::Config());
  const std::vector<Eigen::Vector3d> eyes = {{0.05, 0.10, 0.40}, {0.10, -0.15, 0.35}, {0.15, 0.40, 0.40}};
  double worst_t = 0, worst_r = 0, worst_px = 0;
  for (const Eigen::Vector3d& eye : eyes) {
    const Eigen::Isometry3d wMc = lookAt(eye, {0.42, 0.14, 0.04});
    vpImage<unsigned char> I;
    w.renderer.render(wMc, I);
    const auto es = tracker.track(I);
    for (ObjectRole role : {ObjectRole::goal, ObjectRole::occluder}) {
      const ObjectEstimate& e = w.estimate(es, role);
      ASSERT_TRUE(e.found) << toString(role) << " from " << eye.transpose();
      EXPECT_GE(e.tags_seen, 2) << toString(role) << " from " << eye.transpose();
      EXPECT_EQ(e.source, ObjectEstimate::Source::tags);
      const Eigen::Isometry3d truth = wMc.inverse() * (role == ObjectRole::goal ? w.wMgoal : w.wMocc);
      // Tags of 30-40 px fix the direction to a fraction of a pixel and the distance to about 1 %.
      const Eigen::Vector3d ray = truth.translation().normalized();
      const Eigen::Vector3d err = e.cMo.translation() - truth.translation();
      const double dt = (err - err.dot(ray) * ray).norm(), along = std::abs(err.dot(ray));
      const double dr = angle(e.cMo.linear(), truth.linear());
      EXPECT_LT(dt, 0.0015) << toString(role) << " from " << eye.transpose();
      EXPECT_LT(along, 0.02 * truth.translation().norm()) << toString(role) << " from " << eye.transpose();
      EXPECT_LT(dr, 0.02) << toString(role) << " from " << eye.transpose();
      worst_t = std::max(worst_t, dt);
      worst_r = std::max(worst_r, dr);
    }
    // The controller's measurements: goal polygon and occluder vertices within a pixel or two.
    const Observation obs = toObservation(w.scene, es, webcam(), 1.5);
    EXPECT_EQ(obs.goal_count, 4);
    EXPECT_EQ(obs.occluder_count, 1);
    EXPECT_EQ(obs.occluders[0].count, 8);
    EXPECT_DOUBLE_EQ(obs.time, 1.5);
    const SceneObject& g = *w.scene.find(ObjectRole::goal);
    for (int k = 0; k < obs.goal_count; ++k) {
      ASSERT_TRUE(obs.goal[k].valid);
      const Eigen::Vector3d c = wMc.inverse() * w.wMgoal * g.model.points[g.model.faces[g.goal_face][k]];
      const double px = (obs.goal[k].uv - webcam().toPixel({c.x() / c.z(), c.y() / c.z()})).norm();
      EXPECT_LT(px, 2.0);
      EXPECT_NEAR(obs.goal[k].depth, c.z(), 0.02 * c.z());
      worst_px = std::max(worst_px, px);
    }
    EXPECT_FALSE(obs.tool.valid) << "no tool marker in this world";
  }
  std::printf("object poses: worst lateral %.2f mm, %.4f rad; goal vertices worst %.2f px\n", 1e3 * worst_t,
              worst_r, worst_px);
}

TEST(ObjectTracker, NoisyImagesGiveTheObjectsOfCleanOnes) {
  // The detector's quad threshold follows the image's noise: up to sigma = 8 the same objects are found from
  // every viewpoint, their goal vertices within 1.5 px of the truth; with a 1.5 px blur on top, from nearly
  // every one (the farthest, most slanted view loses the goal's tags in 2 % of the noise's draws, with
  // either renderer: 4 and 3 of 200). Four draws of the noise per setting. (At apriltag's fixed default the
  // noisy frames took 10 times longer; `clearview bench track` shows the times.)
  const std::vector<Eigen::Vector3d> eyes = {
      {0.05, 0.10, 0.40}, {0.10, -0.15, 0.35}, {0.15, 0.40, 0.40}, {0.70, 0.10, 0.35}, {0.40, -0.20, 0.30}};
  for (const auto& [noise, blur] : std::vector<std::pair<double, double>>{{3, 0}, {8, 0}, {8, 1.5}}) {
    double worst_px = 0;
    int found = 0, views = 0;
    for (unsigned seed = 1; seed <= 4; ++seed) {
      SceneRenderer::Config rc;
      rc.noise_sigma = noise;
      rc.blur_sigma_px = blur;
      rc.seed = seed;
      World w;
      SceneRenderer renderer(webcam(), "36h11", rc);
      const SceneObject& g = *w.scene.find(ObjectRole::goal);
      const SceneObject& o = *w.scene.find(ObjectRole::occluder);
      renderer.setPose(renderer.addObject(g.model, g.tags), w.wMgoal);
      renderer.setPose(renderer.addObject(o.model, o.tags), w.wMocc);
      ObjectTracker tracker(w.scene, webcam(), ObjectTracker::Config());
      for (const Eigen::Vector3d& eye : eyes) {
        const Eigen::Isometry3d wMc = lookAt(eye, {0.42, 0.14, 0.04});
        vpImage<unsigned char> I;
        renderer.render(wMc, I);
        const auto es = tracker.track(I);
        views += 2;
        found += w.estimate(es, ObjectRole::goal).found;
        found += w.estimate(es, ObjectRole::occluder).found;
        const Observation obs = toObservation(w.scene, es, webcam(), 0.0);
        for (int k = 0; k < obs.goal_count && obs.goal[k].valid; ++k) {
          const Eigen::Vector3d c = wMc.inverse() * w.wMgoal * g.model.points[g.model.faces[g.goal_face][k]];
          worst_px =
              std::max(worst_px, (obs.goal[k].uv - webcam().toPixel({c.x() / c.z(), c.y() / c.z()})).norm());
        }
      }
    }
    std::printf("noise %.0f, blur %.1f: %d of %d objects found, goal vertices worst %.2f px\n", noise, blur,
                found, views, worst_px);
    if (blur > 0)
      EXPECT_GE(found, views - 2) << "noise " << noise << ", blur " << blur;
    else
      EXPECT_EQ(found, views) << "noise " << noise;
    EXPECT_LT(worst_px, 1.5) << "noise " << noise << ", blur " << blur;
  }
}

TEST(ObjectTracker, TheRegionSearchFindsWhatTheWholeImageSearchFinds) {
  // A video in which the camera circles the objects and swings away and back, so that they leave the
  // image and come back, while the occluder slides: the tracker that searches around the last frame's tags
  // must find every object the whole-image tracker finds in the same frame, except for an object coming
  // back into view, which its periodic whole-image pass must find within full_every (3) frames.
  for (const double noise : {0.0, 3.0}) {
    SceneRenderer::Config rc;
    rc.noise_sigma = noise;
    World w;
    SceneRenderer renderer(webcam(), "36h11", rc);
    const SceneObject& g = *w.scene.find(ObjectRole::goal);
    const SceneObject& o = *w.scene.find(ObjectRole::occluder);
    const int goal = renderer.addObject(g.model, g.tags), occluder = renderer.addObject(o.model, o.tags);
    renderer.setPose(goal, w.wMgoal);
    ObjectTracker::Config regions;
    regions.roi_tracking = true;
    ObjectTracker by_regions(w.scene, webcam(), regions), whole(w.scene, webcam(), ObjectTracker::Config());
    int found_whole[2] = {0, 0}, missed[2] = {0, 0}, returns[2] = {0, 0}, worst_return[2] = {0, 0};
    bool was_seen[2] = {false, false}, returning[2] = {false, false};
    int return_frames[2] = {0, 0};
    const int frames = 160;
    for (int k = 0; k < frames; ++k) {
      const double a = 2.0 * M_PI * k / frames;
      Eigen::Isometry3d wMocc = w.wMocc;
      wMocc.translation().x() += 0.06 * std::sin(3 * a);
      renderer.setPose(occluder, wMocc);
      const Eigen::Vector3d centre(0.42, 0.14, 0.04);
      const Eigen::Vector3d eye = centre + Eigen::Vector3d(0.3 * std::cos(a), 0.3 * std::sin(a), 0.3);
      const Eigen::Vector3d target = centre + Eigen::Vector3d(0, 0, 0.25 * std::max(0.0, std::sin(4 * a)));
      vpImage<unsigned char> I;
      renderer.render(lookAt(eye, target), I);
      const auto a_es = by_regions.track(I), b_es = whole.track(I);
      int i = 0;
      for (ObjectRole role : {ObjectRole::goal, ObjectRole::occluder}) {
        const bool in_regions = w.estimate(a_es, role).found, in_whole = w.estimate(b_es, role).found;
        found_whole[i] += in_whole;
        if (in_whole && !was_seen[i]) {  // back in view (for the whole-image search)
          returning[i] = true;
          return_frames[i] = 0;
          ++returns[i];
        }
        if (in_regions || !in_whole) returning[i] = false;
        if (returning[i]) worst_return[i] = std::max(worst_return[i], ++return_frames[i]);
        missed[i] += in_whole && !in_regions && !returning[i];
        was_seen[i] = in_whole;
        ++i;
      }
    }
    std::printf(
        "noise %.0f: whole image found the goal in %d of %d frames (%d returns), the occluder in %d "
        "(%d returns); the regions missed %d and %d of those, and found them back after at most %d "
        "and %d frames\n",
        noise, found_whole[0], frames, returns[0], found_whole[1], returns[1], missed[0], missed[1],
        worst_return[0], worst_return[1]);
    for (int i = 0; i < 2; ++i) {
      const char* name = i == 0 ? "goal" : "occluder";
      EXPECT_GT(found_whole[i], frames / 3) << name << ": the video must show each object often";
      EXPECT_GE(returns[i], 2) << name << ": ... and it must leave the image and come back";
      EXPECT_EQ(missed[i], 0) << name << ", noise " << noise;
      EXPECT_LE(worst_return[i], 3) << name << ", noise " << noise;
    }
  }
}

TEST(ObjectTracker, WhatIsHiddenIsMarkedNotSeen) {
  World w;
  ObjectTracker tracker(w.scene, webcam(), ObjectTracker::Config());
  // From beyond the occluder: the goal is behind it.
  const Eigen::Vector3d goal = w.wMgoal.translation(), occ = w.wMocc.translation();
  const Eigen::Vector3d eye = occ + 0.35 * (occ - goal).normalized() + Eigen::Vector3d(0, 0, 0.05);
  vpImage<unsigned char> I;
  w.renderer.render(lookAt(eye, goal), I);
  const auto es = tracker.track(I);
  EXPECT_FALSE(w.estimate(es, ObjectRole::goal).found);
  EXPECT_TRUE(w.estimate(es, ObjectRole::occluder).found);
  const Observation obs = toObservation(w.scene, es, webcam(), 0.0);
  for (int k = 0; k < obs.goal_count; ++k)
    EXPECT_FALSE(obs.goal[k].valid);
  ASSERT_EQ(obs.occluder_count, 1);
  ASSERT_EQ(obs.occluders[0].count, 8);
  for (int k = 0; k < obs.occluders[0].count; ++k)
    EXPECT_TRUE(obs.occluders[0].vertices[k].valid);
}

TEST(ObjectTracker, TheToolMarkerGivesTheTcp) {
  const Scene scene = loadScene(kData + "/scenes/tabletop.json");
  const SceneObject& m = *scene.find(ObjectRole::tool);
  SceneRenderer renderer(webcam(), "36h11");
  // A TCP pointing down at the table (its z axis downwards), the marker 9 cm up the gripper.
  Eigen::Isometry3d wMtcp = Eigen::Isometry3d::Identity();
  wMtcp.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  wMtcp.translation() << 0.38, 0.05, 0.06;
  renderer.setPose(renderer.addObject(m.model, m.tags), wMtcp * m.tcpMo);
  const Eigen::Isometry3d wMc = lookAt({0.05, 0.0, 0.40}, {0.38, 0.05, 0.10});
  vpImage<unsigned char> I;
  renderer.render(wMc, I);
  ObjectTracker tracker(scene, webcam(), ObjectTracker::Config());
  const Observation obs = toObservation(scene, tracker.track(I), webcam(), 0.0);
  ASSERT_TRUE(obs.tool.valid);
  const Eigen::Vector3d c = wMc.inverse() * wMtcp.translation();
  EXPECT_LT((obs.tool.uv - webcam().toPixel({c.x() / c.z(), c.y() / c.z()})).norm(), 3.0);
  EXPECT_NEAR(obs.tool.depth, c.z(), 0.01);
}

TEST(ObjectTracker, TheModelTrackerFollowsTheCameraAndFallsBackToTheTags) {
  World w;
  ObjectTracker::Config cfg;
  cfg.model_tracking = true;
  ObjectTracker tracker(w.scene, webcam(), cfg);
  int model_frames = 0;
  double worst = 0;
  vpImage<unsigned char> I;
  for (int k = 0; k < 20; ++k) {  // the camera slides 3 mm per frame (6 cm/s at 20 Hz)
    const Eigen::Isometry3d wMc = lookAt({0.05 + 0.003 * k, -0.10, 0.40}, {0.42, 0.14, 0.04});
    w.renderer.render(wMc, I);
    const ObjectEstimate goal = w.estimate(tracker.track(I), ObjectRole::goal);
    ASSERT_TRUE(goal.found) << "frame " << k;
    if (goal.source == ObjectEstimate::Source::model) ++model_frames;
    const Eigen::Isometry3d truth = wMc.inverse() * w.wMgoal;
    worst = std::max(worst, (goal.cMo.translation() - truth.translation()).norm());
  }
  // KLT holds the goal (its pose within the gate of the tags' 4-5 mm), else the tags take over again.
  EXPECT_GE(model_frames, 10) << "the KLT model tracker should hold the goal most of the time";
  EXPECT_LT(worst, 0.011);
  std::printf("model tracker: %d of 20 frames, worst position error %.2f mm\n", model_frames, 1e3 * worst);
  // The camera slides behind the occluder, 5 mm per frame, until the goal is hidden. The KLT points latch
  // onto the occluder's face and would carry a phantom goal on; without any of its tags the model tracker
  // bridges only model_bridge_frames (10) images, then the goal is not seen.
  const Eigen::Vector3d goal = w.wMgoal.translation(), occ = w.wMocc.translation();
  const Eigen::Vector3d hidden = occ + 0.35 * (occ - goal).normalized() + Eigen::Vector3d(0, 0, 0.05);
  const Eigen::Vector3d side = (occ - goal).cross(Eigen::Vector3d::UnitZ()).normalized();
  int last_found = -1;
  for (int k = 0; k <= 24; ++k) {
    w.renderer.render(lookAt(hidden + 0.005 * (24 - k) * side, goal), I);
    const ObjectEstimate e = w.estimate(tracker.track(I), ObjectRole::goal);
    if (e.found) last_found = k;
  }
  EXPECT_GE(last_found, 0) << "the goal should be followed into the slide";
  EXPECT_LT(last_found, 24) << "the goal is hidden behind the occluder at the end";
  std::printf("sliding behind the occluder: goal last reported in frame %d of 24\n", last_found);
}

TEST(ObjectTracker, ClickingATagPicksTheGoal) {
  // The tabletop scene plus a second cube the operator may choose as the goal instead.
  Scene scene = loadScene(kData + "/scenes/tabletop.json");
  SceneObject spare = *scene.find(ObjectRole::goal);
  spare.name = "spare";
  spare.role = ObjectRole::other;
  for (size_t k = 0; k < spare.tags.size(); ++k)
    spare.tags[k].id = 40 + static_cast<int>(k);
  scene.objects.push_back(spare);
  SceneRenderer renderer(webcam(), "36h11");
  const SceneObject& g = *scene.find(ObjectRole::goal);
  renderer.setPose(renderer.addObject(g.model, g.tags), at({0.40, 0.10, 0.02}));
  renderer.setPose(renderer.addObject(spare.model, spare.tags), at({0.36, 0.00, 0.02}));
  const Eigen::Isometry3d wMc = lookAt({0.10, 0.05, 0.40}, {0.38, 0.05, 0.02});
  vpImage<unsigned char> I;
  renderer.render(wMc, I);
  ObjectTracker tracker(scene, webcam(), ObjectTracker::Config());
  tracker.track(I);
  // A click on the spare cube's top tag (the projection of its top centre).
  const Eigen::Vector3d c = wMc.inverse() * Eigen::Vector3d(0.36, 0.00, 0.04);
  const Eigen::Vector2d click = webcam().toPixel({c.x() / c.z(), c.y() / c.z()});
  const int picked = objectAtPixel(scene, tracker.lastTags(), click);
  ASSERT_EQ(picked, 3);
  setGoal(scene, picked);
  EXPECT_EQ(scene.find(ObjectRole::goal)->name, "spare");
  EXPECT_EQ(scene.objects[0].role, ObjectRole::other);
  // The goal polygon now comes from the spare cube.
  const Observation obs = toObservation(scene, tracker.track(I), webcam(), 0.0);
  ASSERT_TRUE(obs.goal[0].valid);
  const Eigen::Vector2d centroid = 0.25 * (obs.goal[0].uv + obs.goal[1].uv + obs.goal[2].uv + obs.goal[3].uv);
  EXPECT_LT((centroid - click).norm(), 3.0);
  // Nowhere, or the occluder: nothing picked / refused.
  EXPECT_EQ(objectAtPixel(scene, tracker.lastTags(), {2, 2}), -1);
  EXPECT_THROW(setGoal(scene, 1), std::invalid_argument);
}

}  // namespace
}  // namespace clearview
