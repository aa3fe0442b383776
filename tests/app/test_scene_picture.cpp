// scene.png (issue 32): the picture is not blank, and the boxes are drawn where the picture's own view
// projects them (and the table shows there when the box is moved away).
#include "app/scenario.h"
#include "app/scene_picture.h"
#include "robots/dual_arm_model.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <set>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

Scenario defaultScenario() {
  return loadScenario(std::string(CLEARVIEW_TEST_DATA_DIR) + "/scenarios/reach-behind-low-box.ini", {});
}

/// A three-tick run at the scenario's start posture, drawn into a PNG and read back. `measured`: as on a
/// real robot, the boxes are drawn as the ticks' measured solids (here the world's boxes, exactly).
cv::Mat picture(const Scenario& sc, const std::string& name, bool measured = false) {
  DualArmModel model = DualArmModel::load(sc.robot_model);
  model.update(sc.q0, JointVector::Zero());
  ScenePicture p(sc, !measured, sc.camera);
  for (long k = 0; k < 3; ++k) {
    OutputTick t;
    t.k = k;
    t.t = 0.004 * k;
    t.q = sc.q0;
    t.tcp_b = model.bMtcp(ArmRole::tool).translation();
    if (measured) {
      t.measured_count = static_cast<int>(sc.occluders.size());
      for (size_t i = 0; i < sc.occluders.size(); ++i) {
        ObservedSolid& o = t.measured[i];
        for (const Eigen::Vector3d& v : sc.occluders[i].verticesAt(t.t))
          o.points_c[static_cast<size_t>(o.count++)] = model.bMc().inverse() * v;
      }
    }
    p.add(t);
  }
  const std::string file = (fs::temp_directory_path() / name).string();
  p.write(file);
  cv::Mat image = cv::imread(file, cv::IMREAD_COLOR);
  fs::remove(file);
  return image;
}

cv::Vec3b at(const cv::Mat& image, const Eigen::Vector2d& px) {
  return image.at<cv::Vec3b>(static_cast<int>(px.y()), static_cast<int>(px.x()));
}

TEST(ScenePicture, IsNotBlankAndHasThreePanels) {
  const cv::Mat image = picture(defaultScenario(), "clearview-scene-blank.png");
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 3 * kScenePanelWidth);
  EXPECT_EQ(image.rows, kScenePanelHeight + kSceneCaptionHeight);
  std::set<int> colours;
  long background = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b c = image.at<cv::Vec3b>(y, x);
      colours.insert(c[0] | c[1] << 8 | c[2] << 16);
      background += c == cv::Vec3b(248, 246, 246);
    }
  EXPECT_GT(colours.size(), 200u);                       // shaded faces, capsules, lines, text
  EXPECT_LT(background, 0.6 * image.cols * image.rows);  // the table and the robot fill the view
}

TEST(ScenePicture, TheBoxesAreWhereTheViewProjectsThem) {
  Scenario sc = defaultScenario();
  ASSERT_FALSE(sc.occluders.empty());
  const ScenePictureView view = scenePictureView();
  const Eigen::Vector3d top = sc.occluders[0].topCentreAt(0.0) - Eigen::Vector3d(0, 0, 0.002);
  const Eigen::Vector3d goal = sc.goal.topCentreAt(0.0) - Eigen::Vector3d(0, 0, 0.002);
  const cv::Mat with = picture(sc, "clearview-scene-with.png");
  for (int panel = 0; panel < 3; ++panel) {
    const Eigen::Vector2d box_px = view.pixel(top, panel), goal_px = view.pixel(goal, panel);
    ASSERT_TRUE(box_px.allFinite());
    const cv::Vec3b box = at(with, box_px), green = at(with, goal_px);  // BGR
    // The box's brown, shaded: red over green over blue.
    EXPECT_GT(box[2], box[1] + 20) << "panel " << panel << " at " << box_px.transpose();
    EXPECT_GT(box[1], box[0] + 20) << "panel " << panel;
    EXPECT_GT(green[1], green[2] + 40) << "panel " << panel << " at " << goal_px.transpose();
  }
  // On the table 2 cm in front of the box (towards the view): grey, not brown.
  const SimBox& b = sc.occluders[0];
  const Eigen::Vector3d front(b.position.x() + b.size.x() / 2 + 0.02, b.position.y(),
                              sc.controller.collision_config.table_height + 0.001);
  const cv::Vec3b beside = at(with, view.pixel(front, 0));
  EXPECT_LT(std::abs(int(beside[2]) - int(beside[0])), 20) << view.pixel(front, 0).transpose();
  // The box moved 25 cm away: the table's grey where it stood.
  sc.occluders[0].position.y() -= 0.25;
  const cv::Mat without = picture(sc, "clearview-scene-without.png");
  const cv::Vec3b table = at(without, view.pixel(top, 0));
  EXPECT_LT(std::abs(int(table[2]) - int(table[0])), 20) << "grey, not brown";
  EXPECT_GT(table[1], 150);
}

TEST(ScenePicture, ARealRobotDrawsTheBoxesAsMeasured) {
  const Scenario sc = defaultScenario();
  const Eigen::Vector3d top = sc.occluders[0].topCentreAt(0.0) - Eigen::Vector3d(0, 0, 0.002);
  const cv::Mat image = picture(sc, "clearview-scene-measured.png", true);
  const cv::Vec3b box = at(image, scenePictureView().pixel(top, 0));  // BGR: the measured boxes' blue
  EXPECT_GT(box[0], box[2] + 60) << scenePictureView().pixel(top, 0).transpose();
}

}  // namespace
}  // namespace clearview::app
