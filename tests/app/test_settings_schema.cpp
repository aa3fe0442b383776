// The scenario's settings schema: every key declared once, the documentation held to it, and its checks
// naming the file, key and value at fault.

#include "../common/test_data.h"
#include "app/command_settings.h"
#include "app/scenario.h"
#include "core/settings.h"
#include "core/settings_schema.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

/// The keys in the first column of docs/scenarios.md's "Scenario keys" table (`a`, `b` in one cell).
std::set<std::string> documentedKeys() {
  std::ifstream in(std::string(CLEARVIEW_SOURCE_DIR) + "/docs/scenarios.md");
  EXPECT_TRUE(in.good());
  std::set<std::string> keys;
  bool in_table = false;
  const std::regex key("`([a-z_.*]+)`");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("## ", 0) == 0) in_table = line == "## Scenario keys";
    if (!in_table || line.rfind("| `", 0) != 0) continue;
    const std::string first = line.substr(0, line.find('|', 1));
    for (auto it = std::sregex_iterator(first.begin(), first.end(), key); it != std::sregex_iterator(); ++it)
      keys.insert((*it)[1]);
  }
  return keys;
}

std::set<std::string> defaultControllerKeys() {
  Settings s;
  s.loadFile(test::dataFile("controller/default.ini"));
  const std::vector<std::string> keys = s.keys();
  return {keys.begin(), keys.end()};
}

TEST(ScenarioSchema, EveryKeyIsDocumentedOnceInScenariosMdOrTheControllerDefaults) {
  const std::set<std::string> docs = documentedKeys(), defaults = defaultControllerKeys();
  ASSERT_GT(docs.size(), 30u);
  ASSERT_GT(defaults.size(), 40u);
  std::set<std::string> schema;
  for (const KeySpec& k : scenarioSchema().keys())
    schema.insert(k.key);
  // [occluder2] .. [occluder8] have [occluder]'s keys, documented once for all.
  const std::regex numbered("^occluder[2-8]\\.");
  for (const std::string& key : schema) {
    const std::string documented_as = std::regex_replace(key, numbered, "occluder.");
    const bool in_docs = docs.count(documented_as) != 0, in_defaults = defaults.count(key) != 0;
    EXPECT_TRUE(in_docs != in_defaults)
        << key << ": documented in " << (in_docs ? "both docs/scenarios.md and default.ini" : "neither");
  }
  for (const std::string& key : docs) {
    if (key == "controller.*") continue;
    EXPECT_TRUE(schema.count(key)) << "docs/scenarios.md: `" << key << "` is no key";
  }
  for (const std::string& key : defaults)
    EXPECT_TRUE(schema.count(key)) << "default.ini: " << key << " is no key";
}

TEST(ScenarioSchema, TheControllerDefaultsAndTheShippedScenariosPassIt) {
  Settings defaults;
  defaults.loadFile(test::dataFile("controller/default.ini"));
  EXPECT_NO_THROW(scenarioSchema().checkValues(defaults));
  int scenarios = 0;
  for (const auto& entry : fs::directory_iterator(test::dataFile("scenarios"))) {
    if (entry.path().extension() != ".ini") continue;
    EXPECT_NO_THROW(scenarioSchema().check(scenarioSettings(entry.path().string(), {}))) << entry.path();
    ++scenarios;
  }
  EXPECT_GE(scenarios, 4);
}

std::string checkError(const std::vector<std::string>& overrides) {
  try {
    scenarioSchema().check(scenarioSettings(test::dataFile("scenarios/reach-clear.ini"), overrides));
  } catch (const SettingsError& e) {
    return e.what();
  }
  return "";
}

TEST(ScenarioSchema, RefusesWhatItDoesNotDeclareOrAllowNamingKeyAndValue) {
  EXPECT_NE(checkError({"duration=7200"}).find("--set: duration = '7200': must lie in [0.01, 3600]"),
            std::string::npos)
      << checkError({"duration=7200"});
  EXPECT_NE(checkError({"goal.sise=0.1 0.1 0.1"}).find("unknown key 'goal.sise'"), std::string::npos);
  EXPECT_NE(checkError({"controller.fov_margin=wide"}).find("controller.fov_margin = 'wide'"),
            std::string::npos);
  EXPECT_NE(checkError({"vision.source=stereo"}).find("expected one of truth | rendered | camera"),
            std::string::npos);
  // A key the run would not read (the truth source ignores the renderer's noise) is checked all the same.
  EXPECT_NE(checkError({"vision.image_noise=-1"}).find("vision.image_noise"), std::string::npos);
  EXPECT_NE(checkError({"robot.q_tool=0 0 0"}).find("robot.q_tool"), std::string::npos);
  EXPECT_EQ(checkError({"duration=12", "controller.fov_margin=25"}), "");
}

TEST(ScenarioSchema, TheVideoSearchsKeysReachTheTracker) {
  const std::string file = test::dataFile("scenarios/reach-behind-occluder.ini");
  const Scenario by_default = loadScenario(file, {});
  EXPECT_TRUE(by_default.tracker.roi_tracking);
  EXPECT_FALSE(by_default.tracker.predicted_regions);
  const Scenario predicted =
      loadScenario(file, {"vision.predicted_regions=on", "vision.full_search_every=5"});
  EXPECT_TRUE(predicted.tracker.predicted_regions);
  EXPECT_EQ(predicted.tracker.full_search_every, 5);
  EXPECT_THROW(loadScenario(file, {"vision.predicted_regions=maybe"}), SettingsError);
}

TEST(ScenarioSchema, NamesAMissingRequiredKeyWithWhatItTakes) {
  Settings s;
  s.set("duration=5");
  try {
    scenarioSchema().check(s);
    FAIL() << "no error";
  } catch (const SettingsError& e) {
    EXPECT_NE(std::string(e.what()).find("missing key 'seed' (whole number in [0, 4.29497e+09])"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace clearview::app

namespace clearview::app {
namespace {

namespace po = boost::program_options;

SettingsSchema portSchema() {
  KeySpec port;
  port.key = "egm.port";
  port.kind = KeyKind::integer;
  port.lo = 1;
  port.hi = 65535;
  port.default_value = "6511";
  port.doc = "a port";
  KeySpec host;
  host.key = "host";
  host.kind = KeyKind::text;
  host.default_value = "127.0.0.1";
  return SettingsSchema({port, host});
}

po::variables_map parseArgs(const SettingsSchema& schema, const std::vector<std::string>& args) {
  po::options_description options;
  options.add_options()("config", po::value<std::string>());
  addSchemaOptions(options, schema);
  po::variables_map vm;
  po::store(po::command_line_parser(args).options(options).run(), vm);
  po::notify(vm);
  return vm;
}

TEST(CommandSettings, DefaultsThenTheConfigFileThenTheCommandLine) {
  const SettingsSchema schema = portSchema();
  const fs::path dir = fs::temp_directory_path() / "clearview-command-settings";
  fs::create_directories(dir);
  const std::string config = (dir / "run.ini").string();
  std::ofstream(config) << "host = 10.0.0.2\n[egm]\nport = 7000\n";

  Settings s = commandSettings(schema, parseArgs(schema, {}));
  EXPECT_EQ(schema.integer(s, "egm.port"), 6511);
  EXPECT_EQ(s.where("host"), "default: host = '127.0.0.1'");
  s = commandSettings(schema, parseArgs(schema, {"--config", config}));
  EXPECT_EQ(schema.integer(s, "egm.port"), 7000);  // [egm] + port
  EXPECT_EQ(s.text("host"), "10.0.0.2");
  s = commandSettings(schema, parseArgs(schema, {"--config", config, "--egm.port", "7100"}));
  EXPECT_EQ(schema.integer(s, "egm.port"), 7100);
  EXPECT_EQ(s.where("egm.port"), "command line: egm.port = '7100'");

  std::ofstream(config) << "[egm]\nport = 70000\n";
  try {
    commandSettings(schema, parseArgs(schema, {"--config", config}));
    FAIL() << "no error";
  } catch (const SettingsError& e) {
    EXPECT_EQ(std::string(e.what()), config + ": egm.port = '70000': must lie in [1, 65535]");
  }
  std::ofstream(config) << "hots = 10.0.0.2\n";
  EXPECT_THROW(commandSettings(schema, parseArgs(schema, {"--config", config})), SettingsError);
}

}  // namespace
}  // namespace clearview::app
