// Loading model files: limits read back, role configuration, and errors that name the file and the fault.

#include "robots/dual_arm_model.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace clearview {
namespace {

namespace fs = std::filesystem;

constexpr double kDeg = M_PI / 180.0;

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test setup: '" << from << "' not found";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

/// A scratch folder holding an edited copy of the shipped model files.
class ModelFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("clearview_model_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir);
    const std::string data = fs::path(test::yumiModelFile()).parent_path().string();
    ini = readFile(data + "/yumi.ini");
    urdf = readFile(data + "/yumi.urdf");
  }
  void TearDown() override { fs::remove_all(dir); }

  /// Writes the (edited) files and returns the INI path.
  std::string write() {
    std::ofstream(dir / "yumi.ini") << ini;
    std::ofstream(dir / "yumi.urdf") << urdf;
    return (dir / "yumi.ini").string();
  }

  /// Loads and returns the error message; fails the test when loading succeeds.
  std::string loadError() {
    const std::string file = write();
    try {
      loadRobotDescription(file);
    } catch (const ModelFileError& e) {
      return e.what();
    }
    ADD_FAILURE() << "loading succeeded";
    return "";
  }

  fs::path dir;
  std::string ini, urdf;
};

TEST(RobotDescription, LimitsReadBackFromShippedModel) {
  const RobotDescription d = loadRobotDescription(test::yumiModelFile());
  EXPECT_EQ(d.name, "abb_yumi_irb14000");
  EXPECT_EQ(d.base_link, "yumi_body");
  EXPECT_EQ(d.camera_side, ArmSide::right);
  // Chain order = ABB axes 1 2 7 3 4 5 6, limits of the reference sheet.
  const double lower_deg[] = {-168.5, -143.5, -168.5, -123.5, -290, -88, -229};
  const double upper_deg[] = {168.5, 43.5, 168.5, 80, 290, 138, 229};
  const double speed_deg[] = {180, 180, 180, 180, 400, 400, 400};
  const char* names[] = {"1", "2", "7", "3", "4", "5", "6"};
  for (ArmSide side : {ArmSide::left, ArmSide::right}) {
    const ArmDescription& arm = d.arm(side);
    for (int i = 0; i < kArmDof; ++i) {
      EXPECT_NEAR(arm.lower[i], lower_deg[i] * kDeg, 1e-8) << i;
      EXPECT_NEAR(arm.upper[i], upper_deg[i] * kDeg, 1e-8) << i;
      EXPECT_NEAR(arm.velocity[i], speed_deg[i] * kDeg, 1e-8) << i;
      EXPECT_DOUBLE_EQ(arm.acceleration[i], i < 4 ? 5.0 : 8.0) << i;
      EXPECT_EQ(arm.joint_names[i],
                std::string("yumi_joint_") + names[i] + (side == ArmSide::left ? "_l" : "_r"));
    }
  }
  EXPECT_TRUE(d.arm(ArmSide::right).lMc.has_value());
  EXPECT_FALSE(d.arm(ArmSide::left).lMc.has_value());

  // The dual-arm model exposes the same limits in the QP layout (camera = right arm first).
  const DualArmModel model(d);
  EXPECT_EQ(armSegment(model.upperLimits(), ArmRole::camera), d.arm(ArmSide::right).upper);
  EXPECT_EQ(armSegment(model.accelerationLimits(), ArmRole::tool), d.arm(ArmSide::left).acceleration);
}

TEST_F(ModelFiles, CameraArmIsConfiguration) {
  ini = replaced(ini, "camera_arm = right", "camera_arm = left");
  ini = replaced(ini, "camera_link =\n", "camera_link = yumi_tcp_l\n");
  const DualArmModel model = DualArmModel::load(write());
  EXPECT_EQ(model.sideOf(ArmRole::camera), ArmSide::left);
  EXPECT_EQ(model.sideOf(ArmRole::tool), ArmSide::right);
  EXPECT_EQ(model.arm(ArmRole::camera).description().side, ArmSide::left);
}

TEST_F(ModelFiles, MissingFileIsNamed) {
  const std::string missing = (dir / "nope.ini").string();
  try {
    loadRobotDescription(missing);
    FAIL() << "no error";
  } catch (const ModelFileError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
}

TEST_F(ModelFiles, MissingUrdfIsNamed) {
  ini = replaced(ini, "urdf = yumi.urdf", "urdf = other.urdf");
  const std::string msg = loadError();
  EXPECT_NE(msg.find("other.urdf"), std::string::npos) << msg;
  EXPECT_NE(msg.find("no such URDF file"), std::string::npos) << msg;
}

TEST_F(ModelFiles, MalformedUrdfNamesTheFile) {
  urdf = urdf.substr(0, urdf.size() / 2);  // truncated XML
  const std::string msg = loadError();
  EXPECT_NE(msg.find("yumi.urdf"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not a valid URDF"), std::string::npos) << msg;
}

TEST_F(ModelFiles, MissingKeyIsNamed) {
  ini = replaced(ini, "base_link = yumi_body\n", "");
  const std::string msg = loadError();
  EXPECT_NE(msg.find("yumi.ini"), std::string::npos) << msg;
  EXPECT_NE(msg.find("base_link"), std::string::npos) << msg;
}

TEST_F(ModelFiles, UnknownKeyIsNamed) {
  ini += "\n[right]\ntool_link = yumi_tool0_r\n";
  const std::string msg = loadError();
  EXPECT_NE(msg.find("right.tool_link"), std::string::npos) << msg;
}

// [response]: the shipped YuMi's 3 ticks and no lag; absent, an ideal servo; out of range, named.
TEST_F(ModelFiles, TheServoResponseIsReadAndItsFaultsNamed) {
  const RobotDescription shipped = loadRobotDescription(write());
  EXPECT_EQ(shipped.response.latency_ticks, 3);
  EXPECT_EQ(shipped.response.lag_s, 0.0);
  const std::string original = ini;
  ini = replaced(ini, "lag_ms = 0", "lag_ms = 25");
  EXPECT_DOUBLE_EQ(loadRobotDescription(write()).response.lag_s, 0.025);
  ini = replaced(replaced(original, "latency_ticks = 3\n", ""), "lag_ms = 0\n", "");
  const RobotDescription ideal = loadRobotDescription(write());
  EXPECT_EQ(ideal.response.latency_ticks, 0);
  EXPECT_EQ(ideal.response.lag_s, 0.0);
  ini = replaced(original, "lag_ms = 0", "lag_ms = -3");
  std::string msg = loadError();
  EXPECT_NE(msg.find("yumi.ini"), std::string::npos) << msg;
  EXPECT_NE(msg.find("response.lag_ms = '-3'"), std::string::npos) << msg;
  ini = replaced(original, "latency_ticks = 3", "latency_ticks = 2.5");
  msg = loadError();
  EXPECT_NE(msg.find("response.latency_ticks = '2.5'"), std::string::npos) << msg;
}

TEST_F(ModelFiles, BadCameraArmValueIsNamed) {
  ini = replaced(ini, "camera_arm = right", "camera_arm = middle");
  const std::string msg = loadError();
  EXPECT_NE(msg.find("camera_arm"), std::string::npos) << msg;
  EXPECT_NE(msg.find("middle"), std::string::npos) << msg;
}

TEST_F(ModelFiles, CameraArmWithoutCameraLinkIsRejected) {
  ini = replaced(ini, "camera_arm = right", "camera_arm = left");
  const std::string msg = loadError();
  EXPECT_NE(msg.find("[left] camera_link is empty"), std::string::npos) << msg;
}

TEST_F(ModelFiles, WrongAccelerationCountIsNamed) {
  ini = replaced(ini, "acceleration_limits = 5 5 5 5 8 8 8\n# optional: boxes",
                 "acceleration_limits = 5 5 5\n# optional: boxes");
  const std::string msg = loadError();
  EXPECT_NE(msg.find("left.acceleration_limits"), std::string::npos) << msg;
  EXPECT_NE(msg.find("left.acceleration_limits = '5 5 5': expected 7 numbers, got 3"), std::string::npos)
      << msg;
}

TEST_F(ModelFiles, NonNumericOrNonPositiveAccelerationIsNamed) {
  ini = replaced(ini, "acceleration_limits = 5 5 5 5 8 8 8\n# optional: boxes",
                 "acceleration_limits = 5 5 x 5 8 8 8\n# optional: boxes");
  EXPECT_NE(loadError().find("'x' is not a number"), std::string::npos);
  SetUp();
  ini = replaced(ini, "acceleration_limits = 5 5 5 5 8 8 8\n# optional: boxes",
                 "acceleration_limits = 5 5 0 5 8 8 8\n# optional: boxes");
  EXPECT_NE(loadError().find("every limit must be in (0, 1000] rad/s^2"), std::string::npos);
  SetUp();  // no arm's (1e308 was taken)
  ini = replaced(ini, "acceleration_limits = 5 5 5 5 8 8 8\n# optional: boxes",
                 "acceleration_limits = 5 5 1e308 5 8 8 8\n# optional: boxes");
  EXPECT_NE(loadError().find("every limit must be in (0, 1000] rad/s^2"), std::string::npos);
}

TEST_F(ModelFiles, LinkBoxesAreReadAndTheirFaultsNamed) {
  const RobotDescription d = loadRobotDescription(test::yumiModelFile());
  const std::vector<LinkBox>& boxes = d.arm(ArmSide::left).link_boxes;
  ASSERT_EQ(boxes.size(), 4u);
  EXPECT_EQ(boxes[0].name, "forearm");
  EXPECT_EQ(boxes[0].link, 3);  // chain joint 4
  EXPECT_TRUE(d.arm(ArmSide::left).carriesTcp(boxes[2]));
  EXPECT_FALSE(d.arm(ArmSide::left).carriesTcp(boxes[1]));
  const std::string line = "occluders = \"forearm 4 0.02 0.085 0 0.035 0.08 0.035;";
  const std::pair<const char*, const char*> faults[] = {
      {"occluders = \"forearm 9 0.02 0.085 0 0.035 0.08 0.035;", "LINK '9' must be a chain joint 1..7"},
      {"occluders = \"forearm 4 0.02 0.085 0 0.035 0.08;", "expected NAME LINK cx cy cz hx hy hz"},
      {"occluders = \"forearm 4 0.02 0.085 0 0.035 0 0.035;", "every half size must be in (0, 1] m"},
      {"occluders = \"forearm 4 0.02 0.085 0 0.035 10 0.035;", "every half size must be in (0, 1] m"},
      {"occluders = \"forearm 4 0.02 0.085 0 0.035 y 0.035;", "'y' is no number"},
      {"occluders = \"wrist 4 0.02 0.085 0 0.035 0.08 0.035;", "two shapes are named 'wrist'"}};
  for (const auto& [bad, why] : faults) {
    SetUp();
    ini = replaced(ini, line, bad);
    const std::string msg = loadError();
    EXPECT_NE(msg.find("left.occluders"), std::string::npos) << msg;
    EXPECT_NE(msg.find(why), std::string::npos) << msg;
  }
}

TEST_F(ModelFiles, ChainWithWrongJointCountIsRejected) {
  ini = replaced(ini, "tool0_link = yumi_tool0_r", "tool0_link = yumi_link_5_r");
  const std::string msg = loadError();
  EXPECT_NE(msg.find("right.tool0_link"), std::string::npos) << msg;
  EXPECT_NE(msg.find("5 actuated joints, expected 7"), std::string::npos) << msg;
}

TEST_F(ModelFiles, UnknownLinkIsNamed) {
  ini = replaced(ini, "tcp_link = yumi_tcp_r", "tcp_link = yumi_fingertip_r");
  const std::string msg = loadError();
  EXPECT_NE(msg.find("right.tcp_link = 'yumi_fingertip_r': no such link"), std::string::npos) << msg;
}

TEST_F(ModelFiles, InvertedJointLimitsAreNamed) {
  urdf =
      replaced(urdf, "lower=\"-2.504547477\" upper=\"0.759218225\"", "lower=\"0.9\" upper=\"0.759218225\"");
  const std::string msg = loadError();
  EXPECT_NE(msg.find("yumi_joint_2_r"), std::string::npos) << msg;
  EXPECT_NE(msg.find("is not below upper limit"), std::string::npos) << msg;
}

}  // namespace
}  // namespace clearview
