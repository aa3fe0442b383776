// The shared plain types on their own (this program links clearview_core and nothing else of ours).

#include "core/camera_intrinsics.h"
#include "core/data_directory.h"
#include "core/number_parsing.h"
#include "core/observation.h"
#include "core/settings.h"
#include "core/settings_schema.h"
#include "core/statistics.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace clearview {
namespace {

TEST(CameraProjection, InFrontBehindAndAtTheMinimumDepth) {
  CameraIntrinsics cam;  // px = py = 600, u0 = 320, v0 = 240, 640 x 480
  const CameraIntrinsics::Projection p = cam.project({0.1, -0.05, 2.0});
  ASSERT_TRUE(p.in_front);
  EXPECT_NEAR(p.uv.x(), 320 + 600 * 0.05, 1e-12);
  EXPECT_NEAR(p.uv.y(), 240 - 600 * 0.025, 1e-12);
  EXPECT_EQ(p.depth, 2.0);
  EXPECT_TRUE(cam.contains(p.uv));
  EXPECT_FALSE(cam.project({0.1, 0.1, -1.0}).in_front);
  EXPECT_FALSE(cam.project({0.0, 0.0, 0.0}).in_front);
  EXPECT_FALSE(cam.project({0.0, 0.0, 0.01}, 0.02).in_front);  // nearer than asked
  EXPECT_TRUE(cam.project({0.0, 0.0, 0.03}, 0.02).in_front);
  EXPECT_FALSE(cam.project({0.0, 0.0, NAN}).in_front);
  EXPECT_FALSE(cam.contains({640.0, 10.0}));
  EXPECT_FALSE(cam.contains({-0.5, 10.0}));
  EXPECT_TRUE(cam.contains({639.9, 479.9}));
  // The pixel goes back to the normalised coordinates it came from.
  const Eigen::Vector2d xy = cam.toNormalized(p.uv);
  EXPECT_NEAR(xy.x(), 0.05, 1e-12);
  EXPECT_NEAR(xy.y(), -0.025, 1e-12);
}

TEST(CameraProjection, ObservedPointsAreValidOnlyInFront) {
  CameraIntrinsics cam;
  const ObservedPoint a = observe(cam, {0.0, 0.0, 1.0});
  EXPECT_TRUE(a.valid);
  EXPECT_EQ(a.uv, Eigen::Vector2d(320, 240));
  EXPECT_EQ(a.depth, 1.0);
  EXPECT_FALSE(observe(cam, {0.0, 0.0, -1.0}).valid);
  EXPECT_FALSE(observe(cam, {0.0, 0.0, 0.01}, 0.02).valid);
}

TEST(DataDirectory, TheEnvironmentOverridesWhatIsFoundNextToTheProgram) {
  unsetenv("CLEARVIEW_DATA");
  const std::string found = dataDirectory();  // build/tests/../data: the build tree's link
  EXPECT_TRUE(std::filesystem::is_regular_file(std::filesystem::path(found) / "robots" / "yumi.ini"))
      << found;
  setenv("CLEARVIEW_DATA", "/somewhere/else", 1);
  EXPECT_EQ(dataDirectory(), "/somewhere/else");
  unsetenv("CLEARVIEW_DATA");
  EXPECT_EQ(dataDirectory(), found);
}

TEST(NumberParsing, AcceptsWholeFiniteNumbersOnly) {
  double v = 7;
  EXPECT_TRUE(parseFiniteNumber("-1.5e-3", v));
  EXPECT_DOUBLE_EQ(v, -1.5e-3);
  for (const char* bad : {"", "1.5x", "x", "nan", "inf", "1 2", " "}) {
    v = 7;
    EXPECT_FALSE(parseFiniteNumber(bad, v)) << "'" << bad << "'";
    EXPECT_EQ(v, 7) << "value touched for '" << bad << "'";
  }
}

TEST(NumberParsing, CountsAreWholeNonNegativeIntegers) {
  long n = 7;
  EXPECT_TRUE(parseCount("0", n));
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(parseCount("123456", n));
  EXPECT_EQ(n, 123456);
  for (const char* bad : {"", "-1", "+1", "1.0", "1e3", " 1", "1 ", "0x10", "99999999999999999999999"}) {
    n = 7;
    EXPECT_FALSE(parseCount(bad, n)) << "'" << bad << "'";
    EXPECT_EQ(n, 7) << "value touched for '" << bad << "'";
  }
}

TEST(SettingsSchema, RefusesDeclaringAKeyTwiceAndReadingOneItDoesNotDeclare) {
  KeySpec a;
  a.key = "a";
  EXPECT_THROW(SettingsSchema({a, a}), std::logic_error);
  KeySpec whole;
  whole.key = "n";
  whole.kind = KeyKind::integer;  // without a finite range
  EXPECT_THROW(SettingsSchema({whole}), std::logic_error);
  const SettingsSchema schema({a});
  Settings s;
  s.set("b=1");
  EXPECT_THROW(schema.number(s, "b"), std::logic_error);
  EXPECT_THROW(schema.integer(s, "a"), std::logic_error);  // declared as a number
}

TEST(Settings, LaterSourcesWinAndMessagesNameTheSource) {
  Settings s;
  s.set("k", "1", "default");
  s.set("k=2");
  EXPECT_EQ(s.where("k"), "--set: k = '2'");
  s.set("k", "x", "command line");
  try {
    s.number("k");
    FAIL() << "no error";
  } catch (const SettingsError& e) {
    EXPECT_EQ(std::string(e.what()), "command line: k = 'x': 'x' is not a number");
  }
}

TEST(Quantile, IsTheNearestRankElement) {
  EXPECT_EQ(quantile({}, 0.5), 0.0);
  EXPECT_EQ(quantile({7}, 0.99), 7.0);
  EXPECT_EQ(quantile({4, 1, 3, 2}, 0.5), 2.0);  // rank ceil(2) = 2: the lower middle
  EXPECT_EQ(quantile({5, 1, 3}, 0.5), 3.0);     // rank ceil(1.5) = 2
  std::vector<double> hundred;
  for (int i = 100; i >= 1; --i)
    hundred.push_back(i);
  EXPECT_EQ(quantile(hundred, 0.99), 99.0);
  EXPECT_EQ(quantile(hundred, 1.0), 100.0);
  EXPECT_EQ(quantile(hundred, 0.01), 1.0);
  EXPECT_EQ(quantile(hundred, 0.0), 1.0);  // the smallest
}

TEST(Settings, AFileThatSetsAKeyTwiceIsRefusedNamingBothValues) {
  const std::filesystem::path file = std::filesystem::temp_directory_path() / "clearview-twice.ini";
  std::ofstream(file) << "duration = 10\nseed = 1\nduration = 12\n";
  Settings s;
  try {
    s.loadFile(file.string());
    FAIL() << "no error";
  } catch (const SettingsError& e) {
    EXPECT_EQ(std::string(e.what()),
              file.string() + ": duration is set twice in this file ('10', then '12')");
  }
  std::ofstream(file) << "duration = 10\n";  // and once in each of two files is an override
  Settings layered;
  layered.loadFile(file.string());
  std::ofstream(file) << "duration = 12\n";
  layered.loadFile(file.string());
  EXPECT_EQ(layered.text("duration"), "12");
}

}  // namespace
}  // namespace clearview
