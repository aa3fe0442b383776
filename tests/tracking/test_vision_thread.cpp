// The tracker's thread (lossless for the simulator, newest-wins for a live camera) and the merging of each
// frame into the observation the control loop uses (hold time, lost report).

#include "tracking/scene_renderer.h"
#include "tracking/vision_thread.h"
#include "tracking_test_support.h"

#include <visp3/core/vpImage.h>

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <random>
#include <thread>

namespace clearview {
namespace {

using test::at;
using test::kData;
using test::lookAt;
using test::webcam;

/// A rendered view of the tabletop scene's goal.
vpImage<unsigned char> goalImage(const Scene& scene) {
  SceneRenderer r(webcam(), scene.family);
  const SceneObject& g = *scene.find(ObjectRole::goal);
  r.setPose(r.addObject(g.model, g.tags), at({0.4, 0.1, 0.02}));
  vpImage<unsigned char> I;
  r.render(lookAt({0.2, 0.1, 0.3}, {0.4, 0.1, 0.02}), I);
  return I;
}

TEST(VisionThread, EveryFrameInOrderForTheSimulator) {
  const Scene scene = loadScene(kData + "/scenes/tabletop.json");
  const vpImage<unsigned char> I = goalImage(scene);
  VisionThread vision(std::make_unique<ObjectTracker>(scene, webcam(), ObjectTracker::Config()), false);
  for (int k = 0; k < 4; ++k)
    vision.submit(0.05 * k, I);
  for (int k = 0; k < 4; ++k) {
    const VisionResult r = vision.waitFor(0.05 * k);
    EXPECT_EQ(r.frame, k);
    EXPECT_DOUBLE_EQ(r.capture_time, 0.05 * k);
    EXPECT_GT(r.processing_ms, 0.0);
    ASSERT_EQ(r.estimates.size(), scene.objects.size());
    EXPECT_TRUE(r.estimates[0].found);  // the goal
  }
  EXPECT_EQ(vision.dropped(), 0);
  EXPECT_FALSE(vision.poll().has_value());
  EXPECT_THROW(vision.waitFor(7.0), std::logic_error);
}

TEST(VisionThread, WhatTheTrackerThrowsReachesTheCaller) {
  // An image of the wrong size makes the tracker throw in its thread: it used to end the process
  // (std::terminate); now waitFor and poll rethrow it, naming the thread and the cause.
  const Scene scene = loadScene(kData + "/scenes/tabletop.json");
  const vpImage<unsigned char> I = goalImage(scene), wrong(100, 100, 128);
  for (const bool live : {false, true}) {
    VisionThread vision(std::make_unique<ObjectTracker>(scene, webcam(), ObjectTracker::Config()), live);
    vision.submit(0.0, I);
    if (!live) {
      EXPECT_TRUE(vision.waitFor(0.0).estimates[0].found);
    }
    vision.submit(0.05, wrong);
    auto expectFailure = [&](const std::function<void()>& call) {
      try {
        call();
        ADD_FAILURE() << "no exception";
      } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("the tracker's thread: an image of 100x100 px"),
                  std::string::npos)
            << e.what();
      }
    };
    if (!live) {
      expectFailure([&] { vision.waitFor(0.05); });
    } else {  // poll does not block: it throws once the failure is in
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      bool thrown = false;
      while (!thrown && std::chrono::steady_clock::now() < deadline) {
        try {
          vision.poll();
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
        } catch (const std::runtime_error&) {
          thrown = true;
        }
      }
      EXPECT_TRUE(thrown);
    }
    expectFailure([&] { vision.poll(); });
  }  // and the thread is joined
}

TEST(VisionThread, ALiveCameraDropsWhatTheTrackerCannotKeepUpWith) {
  const Scene scene = loadScene(kData + "/scenes/tabletop.json");
  const vpImage<unsigned char> I = goalImage(scene);
  VisionThread vision(std::make_unique<ObjectTracker>(scene, webcam(), ObjectTracker::Config()), true);
  for (int k = 0; k < 10; ++k)  // far faster than one detection (~15 ms)
    vision.submit(0.001 * k, I);
  EXPECT_GE(vision.dropped(), 1);
  // The newest frame is processed; poll never blocks.
  double newest = -1;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (newest < 0.009 - 1e-12 && std::chrono::steady_clock::now() < deadline) {
    if (auto r = vision.poll()) newest = r->capture_time;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_DOUBLE_EQ(newest, 0.009);
}

/// A frame with the goal and two occluders, each found or not.
Observation frame(double t, bool goal, bool occluder, bool occluder2 = true) {
  Observation o;
  o.time = t;
  o.goal_count = 4;
  o.occluder_count = 2;
  for (int i = 0; i < 4; ++i) {
    o.goal[i].valid = goal;
    o.goal[i].uv = {100.0 + i + t, 100.0};
    o.goal[i].depth = 0.4;
  }
  for (int k = 0; k < 2; ++k) {
    o.occluders[k].count = 8;
    o.occluders[k].velocity = Eigen::Vector3d(0.01 * (k + 1), 0, 0);
    for (int i = 0; i < 8; ++i) {
      o.occluders[k].vertices[i].valid = k == 0 ? occluder : occluder2;
      o.occluders[k].vertices[i].uv = {200.0 + 100 * k + i + t, 100.0};
      o.occluders[k].vertices[i].depth = 0.3;
    }
  }
  return o;
}

TEST(MergeObservation, MissingObjectsAreHeldThenReportedLost) {
  Observation current;
  mergeObservation(frame(0.0, true, true), 0.5, Expected(), current);
  EXPECT_TRUE(current.goal[0].valid);
  EXPECT_FALSE(current.goal_lost);
  // The goal not found: its last measurement stays while younger than 0.5 s.
  mergeObservation(frame(0.3, false, true), 0.5, Expected(), current);
  EXPECT_TRUE(current.goal[0].valid);
  EXPECT_DOUBLE_EQ(current.goal[0].uv.x(), 100.0);  // the frame at t = 0
  EXPECT_DOUBLE_EQ(current.goal_time, 0.0);
  EXPECT_DOUBLE_EQ(current.occluders[0].vertices[0].uv.x(), 200.3);
  EXPECT_FALSE(current.goal_lost);
  // Older than 0.5 s: invalid and reported lost.
  mergeObservation(frame(0.55, false, true), 0.5, Expected(), current);
  EXPECT_FALSE(current.goal[0].valid);
  EXPECT_TRUE(current.goal_lost);
  EXPECT_FALSE(current.occluders[0].lost);
  // Found again.
  mergeObservation(frame(0.6, true, false), 0.5, Expected(), current);
  EXPECT_TRUE(current.goal[0].valid);
  EXPECT_FALSE(current.goal_lost);
  EXPECT_DOUBLE_EQ(current.goal_time, 0.6);
  EXPECT_TRUE(current.occluders[0].vertices[0].valid);  // held
}

TEST(MergeObservation, AnOccluderHeldUnseenStandsStillPastItsVelocitysHorizon) {
  // Occluder 0's velocity is an estimate good for 0.5 s, occluder 1's a known motion (no horizon). Held
  // unseen (not expected in view, so never lost), the first stands still once its points are older than
  // 0.5 s, the second moves on; found again, the first takes its new velocity.
  Expected hidden;
  hidden.occluders[0] = hidden.occluders[1] = false;
  Observation first = frame(0.0, true, true, true);
  first.occluders[0].velocity_horizon_s = 0.5;
  Observation current;
  mergeObservation(first, 0.2, hidden, current);
  mergeObservation(frame(0.3, true, false, false), 0.2, hidden, current);
  stopStaleVelocities(current, 0.45);
  EXPECT_DOUBLE_EQ(current.occluders[0].velocity.x(), 0.01);  // 0.45 s old: still carried
  stopStaleVelocities(current, 0.55);
  EXPECT_TRUE(current.occluders[0].vertices[0].valid);  // held, not lost
  EXPECT_FALSE(current.occluders[0].lost);
  EXPECT_EQ(current.occluders[0].velocity, Eigen::Vector3d::Zero());
  EXPECT_DOUBLE_EQ(current.occluders[1].velocity.x(), 0.02);
  Observation again = frame(0.6, true, true, true);
  again.occluders[0].velocity = Eigen::Vector3d(0.03, 0, 0);
  again.occluders[0].velocity_horizon_s = 0.5;
  mergeObservation(again, 0.2, hidden, current);
  stopStaleVelocities(current, 0.61);
  EXPECT_DOUBLE_EQ(current.occluders[0].velocity.x(), 0.03);
}

TEST(MergeObservation, EachOccluderIsHeldAndLostOnItsOwn) {
  Observation current;
  mergeObservation(frame(0.0, true, true, true), 0.5, Expected(), current);
  ASSERT_EQ(current.occluder_count, 2);
  // The second occluder is not found for longer than the timeout, the first is found all along.
  mergeObservation(frame(0.3, true, true, false), 0.5, Expected(), current);
  EXPECT_TRUE(current.occluders[1].vertices[0].valid);
  EXPECT_DOUBLE_EQ(current.occluders[1].vertices[0].uv.x(), 300.0);  // held from t = 0
  mergeObservation(frame(0.6, true, true, false), 0.5, Expected(), current);
  EXPECT_TRUE(current.occluders[1].lost);
  EXPECT_FALSE(current.occluders[1].vertices[0].valid);
  EXPECT_FALSE(current.occluders[0].lost);
  EXPECT_DOUBLE_EQ(current.occluders[0].vertices[0].uv.x(), 200.6);
  EXPECT_TRUE(current.anyOccluderLost());
  EXPECT_DOUBLE_EQ(current.occluders[0].velocity.x(), 0.01);
  EXPECT_DOUBLE_EQ(current.occluders[1].velocity.x(), 0.02);
  // The second back: nothing is lost.
  mergeObservation(frame(0.7, true, true, true), 0.5, Expected(), current);
  EXPECT_FALSE(current.anyOccluderLost());
}

TEST(MergeObservation, AnObjectTheTrackerCannotBeExpectedToFindIsKeptNotLost) {
  Observation current;
  mergeObservation(frame(0.0, true, true), 0.5, Expected(), current);
  // The camera turned away: the occluder's tags are out of view, so its absence is expected.
  Expected away;
  away.occluders[0] = false;
  mergeObservation(frame(1.0, true, false), 0.5, away, current);
  EXPECT_FALSE(current.occluders[0].lost) << "out of view is not lost";
  EXPECT_TRUE(current.occluders[0].vertices[0].valid);
  EXPECT_DOUBLE_EQ(current.occluders[0].vertices[0].uv.x(), 200.0);
  EXPECT_DOUBLE_EQ(current.occluders[0].time, 0.0);
  // Back in view and still not found: now it is lost.
  mergeObservation(frame(1.05, true, false), 0.5, Expected(), current);
  EXPECT_TRUE(current.occluders[0].lost);
  EXPECT_FALSE(current.occluders[0].vertices[0].valid);
}

TEST(TagsExpectedVisible, InViewFacingAndLargeEnough) {
  const Scene scene = loadScene(kData + "/scenes/tabletop.json");
  const SceneObject& goal = *scene.find(ObjectRole::goal);
  // The goal 40 cm in front of the camera, its top face towards it (object z towards the camera).
  Eigen::Isometry3d cMo = Eigen::Isometry3d::Identity();
  cMo.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  cMo.translation() << 0, 0, 0.4;
  EXPECT_TRUE(tagsExpectedVisible(goal, cMo, webcam()));
  cMo.translation() << 0.40, 0, 0.4;  // beyond the right border
  EXPECT_FALSE(tagsExpectedVisible(goal, cMo, webcam()));
  cMo.translation() << 0, 0, 3.0;  // 3 m away: its tags span under 12 px
  EXPECT_FALSE(tagsExpectedVisible(goal, cMo, webcam()));
  cMo.translation() << 0, 0, -0.4;  // behind the camera
  EXPECT_FALSE(tagsExpectedVisible(goal, cMo, webcam()));
}

TEST(TagsExpectedVisible, NotBehindAnotherObject) {
  // The issue-12 hold: the tool marker in front of the occluder's only wholly visible tag kept the camera
  // held for 14 s, waiting for a tag that could not be seen.
  const Scene scene = loadScene(kData + "/scenes/tabletop.json");
  const SceneObject& goal = *scene.find(ObjectRole::goal);
  const SceneObject& marker = *scene.find(ObjectRole::tool);
  Eigen::Isometry3d cMo = Eigen::Isometry3d::Identity();
  cMo.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  cMo.translation() << 0, 0, 0.4;
  PlacedSolid in_front{&marker.model, Eigen::Isometry3d::Identity()};
  in_front.cMo.translation() << 0.005, 0.0, 0.25;  // on the line of sight to the top tag's centre
  EXPECT_FALSE(tagsExpectedVisible(goal, cMo, webcam(), {in_front}));
  in_front.cMo.translation() << 0.0, 0.0, 0.6;  // behind the goal: hides nothing
  EXPECT_TRUE(tagsExpectedVisible(goal, cMo, webcam(), {in_front}));
  in_front.cMo.translation() << 0.08, 0.0, 0.25;  // beside the line of sight
  EXPECT_TRUE(tagsExpectedVisible(goal, cMo, webcam(), {in_front}));
}

TEST(HidesPoint, AgreesWithSamplingTheSegment) {
  // Against brute force: does any of 2000 points along the segment lie inside the solid (all face planes)?
  const Scene scene = loadScene(kData + "/scenes/tabletop.json");
  const CaoModel& box = scene.find(ObjectRole::occluder)->model;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int hits = 0, checked = 0;
  for (int trial = 0; trial < 400; ++trial) {
    PlacedSolid s{&box, Eigen::Isometry3d::Identity()};
    s.cMo.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    s.cMo.translation() << 0.05 * u(rng), 0.05 * u(rng), 0.3 + 0.1 * u(rng);
    const Eigen::Vector3d p(0.1 * u(rng), 0.1 * u(rng), 0.3 + 0.25 * u(rng));
    bool sampled = false, near_boundary = false;
    for (int k = 0; k <= 2000 && !sampled; ++k) {
      const Eigen::Vector3d x = (k / 2000.0) * (1.0 - 1e-3 / p.norm()) * p;
      double worst = -INFINITY;
      for (size_t f = 0; f < box.faces.size(); ++f) {
        const Eigen::Vector3d n = s.cMo.linear() * box.normals[f];
        worst = std::max(worst, n.dot(x - s.cMo * box.points[static_cast<size_t>(box.faces[f][0])]));
      }
      sampled = worst < 0;
      near_boundary = near_boundary || std::abs(worst) < 2e-4;
    }
    if (near_boundary && !sampled) continue;  // grazing: the sampling cannot decide
    EXPECT_EQ(hidesPoint(s, p), sampled) << "trial " << trial;
    hits += sampled;
    ++checked;
  }
  EXPECT_GT(checked, 350);
  EXPECT_GT(hits, 40);
  EXPECT_LT(hits, checked - 40);
}

}  // namespace
}  // namespace clearview
