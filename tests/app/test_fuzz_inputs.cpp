// Issue 29: the readers of every input file (scenario settings, scene JSON, camera XML, robot model INI and
// URDF) fed seeded, mutated copies of the shipped files. Each copy must load or be refused with one of the
// input errors the commands turn into exit 2 (a message naming the file); a crash fails the test program, a
// hang its ctest timeout, any other exception (std::out_of_range from a parser, nlohmann's own, a logic
// error) fails the check.
#include "app/camera_calibration.h"
#include "app/scenario.h"
#include "core/settings.h"
#include "robots/robot_description.h"
#include "tracking/cao_model.h"
#include "tracking/scene.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <typeinfo>
#include <vector>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

std::string readText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void writeText(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
}

/// One to three edits of `text`: a byte changed, a span deleted, a token inserted, a number replaced by a
/// hostile one, a line repeated, the end cut off.
std::string mutate(const std::string& text, std::mt19937& rng) {
  static const std::vector<std::string> tokens = {"1e308",
                                                  "-1e308",
                                                  "nan",
                                                  "inf",
                                                  "0x1e",
                                                  "-0",
                                                  "\"",
                                                  "[",
                                                  "{",
                                                  "]",
                                                  "}",
                                                  "\n",
                                                  "=",
                                                  ";",
                                                  ",",
                                                  "#",
                                                  "999999999999999999999",
                                                  "-1",
                                                  "0",
                                                  "1e-300",
                                                  " ",
                                                  std::string(1, '\0'),
                                                  "<",
                                                  ">",
                                                  "</px>",
                                                  "%s",
                                                  std::string(300, '9'),
                                                  "[[[[[[[[[[",
                                                  "\xff\xfe"};
  std::string s = text;
  auto pick = [&](size_t n) { return std::uniform_int_distribution<size_t>(0, n == 0 ? 0 : n - 1)(rng); };
  const int edits = 1 + static_cast<int>(pick(3));
  for (int e = 0; e < edits && !s.empty(); ++e) {
    const size_t at = pick(s.size());
    switch (pick(6)) {
      case 0:
        s[at] = static_cast<char>(pick(256));
        break;
      case 1:
        s.erase(at, 1 + pick(20));
        break;
      case 2:
        s.insert(at, tokens[pick(tokens.size())]);
        break;
      case 3: {  // the number at or after `at`
        const size_t begin = s.find_first_of("0123456789", at);
        if (begin == std::string::npos) break;
        const size_t end = s.find_first_not_of("0123456789.e-", begin);
        s.replace(begin, (end == std::string::npos ? s.size() : end) - begin, tokens[pick(tokens.size())]);
        break;
      }
      case 4: {
        const size_t begin = s.rfind('\n', at), end = s.find('\n', at);
        const size_t b = begin == std::string::npos ? 0 : begin + 1;
        const size_t n = (end == std::string::npos ? s.size() : end) - b;
        s.insert(b, s.substr(b, n) + "\n");
        break;
      }
      default:
        s.resize(at);
    }
  }
  return s;
}

/// What a reader may throw for bad input: the errors the commands report with exit 2.
bool isInputError(const std::exception& e) {
  return dynamic_cast<const SettingsError*>(&e) || dynamic_cast<const SceneError*>(&e) ||
         dynamic_cast<const ModelFileError*>(&e) || dynamic_cast<const CaoModelError*>(&e);
}

class FuzzInputs : public ::testing::Test {
 protected:
  void SetUp() override {
    data_ = CLEARVIEW_TEST_DATA_DIR;
    root_ = fs::temp_directory_path() / ("clearview-fuzz-" + std::to_string(::getpid()));
    fs::remove_all(root_);
    for (const char* dir : {"scenarios", "scenes", "robots"})
      fs::create_directories(root_ / dir);
    // The shipped folders the mutated files refer to (../cameras/..., ../objects/...).
    for (const char* dir : {"cameras", "objects", "controller"})
      fs::create_directory_symlink(data_ / dir, root_ / dir);
  }
  void TearDown() override { fs::remove_all(root_); }

  /// Runs `load` on `count` mutations of `original` written to `target`; counts those refused (their
  /// message naming the file, or `or_names`: the file that refers to it) and those loaded, fails on any
  /// other outcome.
  void fuzz(const fs::path& original, const fs::path& target, int count, unsigned seed,
            const std::function<void(const std::string&)>& load, const std::string& or_names = "") {
    const std::string text = readText(original);
    ASSERT_FALSE(text.empty()) << original;
    std::mt19937 rng(seed);
    int refused = 0, loaded = 0;
    for (int i = 0; i < count; ++i) {
      const std::string mutated = mutate(text, rng);
      writeText(target, mutated);
      try {
        load(target.string());
        ++loaded;
      } catch (const std::exception& e) {
        if (isInputError(e)) {
          ++refused;
          const std::string what = e.what();
          EXPECT_TRUE(what.find(target.filename().string()) != std::string::npos ||
                      (!or_names.empty() && what.find(or_names) != std::string::npos))
              << "the message does not name the file: " << what;
        } else {
          ADD_FAILURE() << original.filename() << " mutation " << i << " (seed " << seed
                        << "): " << typeid(e).name() << ": " << e.what();
          writeText(root_.parent_path() / ("clearview-fuzz-failure" + target.extension().string()), mutated);
        }
      }
    }
    std::printf("%s: %d mutations, %d refused, %d loaded\n", original.filename().c_str(), count, refused,
                loaded);
    EXPECT_GT(refused, count / 4) << "the mutations hardly ever break the file: they test little";
  }

  fs::path data_, root_;
};

TEST_F(FuzzInputs, ScenarioSettings) {
  fs::copy_file(data_ / "robots" / "yumi.ini", root_ / "robots" / "yumi.ini");
  fs::copy_file(data_ / "robots" / "yumi.urdf", root_ / "robots" / "yumi.urdf");
  fs::copy_file(data_ / "scenes" / "tabletop.json", root_ / "scenes" / "tabletop.json");
  fuzz(data_ / "scenarios" / "reach-behind-low-box.ini", root_ / "scenarios" / "fuzzed.ini", 600, 1,
       [](const std::string& f) { loadScenario(f, {}); });
}

TEST_F(FuzzInputs, SceneJson) {
  fuzz(data_ / "scenes" / "cluttered-table.json", root_ / "scenes" / "fuzzed.json", 800, 2,
       [](const std::string& f) { loadScene(f); });
}

TEST_F(FuzzInputs, CameraXml) {
  fuzz(data_ / "cameras" / "webcam-640x480.xml", root_ / "scenes" / "fuzzed.xml", 800, 3,
       [](const std::string& f) { loadCameraCalibration(f, "webcam"); });
}

TEST_F(FuzzInputs, RobotModelFile) {
  fs::copy_file(data_ / "robots" / "yumi.urdf", root_ / "robots" / "yumi.urdf");
  fuzz(data_ / "robots" / "yumi.ini", root_ / "robots" / "fuzzed.ini", 600, 4,
       [](const std::string& f) { loadRobotDescription(f); });
}

TEST_F(FuzzInputs, RobotUrdf) {
  std::string ini = readText(data_ / "robots" / "yumi.ini");
  const size_t at = ini.find("urdf = yumi.urdf");
  ASSERT_NE(at, std::string::npos);
  ini.replace(at, 16, "urdf = fuzzed.urdf");
  writeText(root_ / "robots" / "robot.ini", ini);
  const std::string model = (root_ / "robots" / "robot.ini").string();
  fuzz(
      data_ / "robots" / "yumi.urdf", root_ / "robots" / "fuzzed.urdf", 600, 5,
      [&](const std::string&) { loadRobotDescription(model); }, "robot.ini");
}

}  // namespace
}  // namespace clearview::app
