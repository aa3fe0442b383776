// Sweeps past one machine (app/sweep_cluster.h): the summary a merge reads back, --shard's parsing, the
// quoting of the Slurm scripts' arguments.

#include "app/sim_runner.h"
#include "app/sweep_cluster.h"
#include "core/settings.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

std::string readText(const std::string& file) {
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

/// Every field writeSummary writes, each with its own value (no two alike, none the default).
SimSummary everyFieldSet() {
  SimSummary s;
  double x = 0.5;
  auto next = [&x] { return x += 1.0 / 7.0; };  // values that take all of a double's digits
  long n = 3;
  s.scenario = "reach-behind-occluder";
  s.ticks = ++n;
  s.sim_time_s = next();
  s.wall_time_s = next();
  s.occluded_ticks = ++n;
  s.occluded_ticks_by_object = {{"occluder", ++n}, {"occluder2", ++n}};
  s.camera_link_contact_ticks = ++n;
  s.min_arm_distance_m = next();
  s.min_object_distance_m = next();
  s.min_self_distance_m = next();
  s.collision_ticks = ++n;
  s.collision_ticks_by_pair = {{"tool.wrist-occluder", ++n}};
  s.sliding_ticks = ++n;
  s.sliding_ticks_by_pair = {{"tool.fingers-occluder2", ++n}};
  s.fov_exit_ticks = ++n;
  s.fov_exit_ticks_start = ++n;
  s.min_occlusion_margin_px = next();
  s.goal_reached = true;
  s.time_to_goal_s = next();
  s.longest_stall_s = next();
  s.longest_stall_start_s = next();
  s.stall_time_s = next();
  s.time_in_state_s = {{"A", next()}, {"O", next()}};
  s.final_state = "C";
  s.occlusion_yields = ++n;
  s.tool_velocity_ripple = next();
  s.master_velocity_ripple = next();
  s.states = {"S", "A", "O", "A", "C"};
  s.master_tracking_rms = next();
  s.joint_limit_violations = ++n;
  s.qp_failures = ++n;
  s.qp_failures_by_cause = {{"infeasible:fov+occlusion", ++n}};
  s.inside_events = ++n;
  s.solve_p50_us = next();
  s.solve_p99_us = next();
  s.solve_max_us = next();
  s.hold_ticks = ++n;
  s.vision_source = "rendered";
  s.vision_frames = ++n;
  s.goal_seen_frames = ++n;
  s.occluder_seen_frames = ++n;
  s.goal_detectable_frames = ++n;
  s.occluder_detectable_frames = ++n;
  s.goal_found_when_detectable = ++n;
  s.occluder_found_when_detectable = ++n;
  s.goal_lost_ticks = ++n;
  s.occluder_lost_ticks = ++n;
  s.goal_error_px_p50 = next();
  s.goal_error_px_max = next();
  s.vision_ms_p50 = next();
  s.vision_ms_p99 = next();
  s.render_ms_p50 = next();
  s.interrupted = true;
  s.robot = "external";
  s.robot_fault = "left arm: watchdog";
  s.failure = "log.csv: disk full";
  s.final_joint_speed = next();
  s.master = "falcon";
  s.master_fault = "usb: gone";
  s.master_counters = {{"packets", next()}, {"resets", next()}};
  s.link = {{"left", {{"received", ++n}, {"late", ++n}}}};
  s.estop = true;
  s.output_dropped_ticks = ++n;
  s.controller_mode = "qp-fsm";
  s.occlusion_mode = "robust";
  s.solver = "active-set";
  s.unsafe = true;
  return s;
}

TEST(SweepMerge, ASummaryReadBackIsWrittenAgainByteForByte) {
  const fs::path dir = fs::temp_directory_path() / ("clearview-summary-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  for (bool unset : {false, true}) {
    SimSummary s = everyFieldSet();
    if (unset) {  // the values writeSummary writes as null
      s.min_arm_distance_m = s.min_object_distance_m = s.min_self_distance_m = INFINITY;
      s.min_occlusion_margin_px = INFINITY;
      s.goal_reached = false;
      s.time_to_goal_s = -1;
      s.longest_stall_start_s = -1;
      s.robot_fault = s.failure = s.master_fault = "";
      s.master_counters.clear();
      s.link.clear();
    }
    const std::string first = (dir / "first.json").string(), again = (dir / "again.json").string();
    writeSummary(s, first);
    const SimSummary back = readSummary(first);
    writeSummary(back, again);
    EXPECT_EQ(readText(first), readText(again)) << (unset ? "with the unset values" : "every field set");
    EXPECT_EQ(back.time_to_goal_s, s.time_to_goal_s);  // to the last bit: sweep.csv prints it
    EXPECT_EQ(back.min_arm_distance_m, s.min_arm_distance_m);
    EXPECT_EQ(back.success(), s.success());
  }
  fs::remove_all(dir);
}

TEST(SweepMerge, ABrokenSummaryIsNamedWithItsKey) {
  const fs::path file =
      fs::temp_directory_path() / ("clearview-broken-" + std::to_string(::getpid()) + ".json");
  std::ofstream(file) << "{\"scenario\": \"x\", \"ticks\": \"many\"}";
  try {
    readSummary(file.string());
    FAIL() << "a summary with a text for ticks was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(file.string() + ": key 'ticks'"), std::string::npos) << e.what();
  }
  std::ofstream(file) << "{\"scenario\": ";
  EXPECT_THROW(readSummary(file.string()), std::runtime_error);
  fs::remove(file);
  EXPECT_THROW(readSummary(file.string()), std::runtime_error);
}

TEST(SweepShard, KModuloNOrTheSlurmTask) {
  const SweepShard s = parseShard("2/5", nullptr);
  EXPECT_EQ(s.k, 2);
  EXPECT_EQ(s.n, 5);
  EXPECT_TRUE(s.covers(7));
  EXPECT_FALSE(s.covers(8));
  EXPECT_EQ(parseShard("slurm/8", "3").k, 3);
  EXPECT_EQ(parseShard("0/1", nullptr).label(), "0/1");
  for (const char* bad : {"5/5", "-1/5", "1/0", "1", "/3", "1/3x", "0x1/3", "1/100001", " 1/3"})
    EXPECT_THROW(parseShard(bad, nullptr), SettingsError) << bad;
  EXPECT_THROW(parseShard("slurm/8", nullptr), SettingsError);
  EXPECT_THROW(parseShard("slurm/8", "8"), SettingsError);
  EXPECT_THROW(parseShard("slurm/8", ""), SettingsError);
}

TEST(SweepShard, ShellQuotingKeepsEveryCharacter) {
  for (const std::string word :
       {"plain", "two words", "it's", "'", "$HOME `id` \\ \"x\"", "occluder.size*=0.8:1.3"}) {
    FILE* pipe = popen(("printf '%s' " + shellQuote(word)).c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    char buffer[256] = {};
    const size_t n = std::fread(buffer, 1, sizeof buffer - 1, pipe);
    pclose(pipe);
    EXPECT_EQ(std::string(buffer, n), word);
  }
}

TEST(SweepShard, AFileDigestTellsContentsApart) {
  const fs::path file = fs::temp_directory_path() / ("clearview-digest-" + std::to_string(::getpid()));
  std::ofstream(file) << "duration = 30\n";
  const std::string a = fileDigest(file.string());
  std::ofstream(file) << "duration = 31\n";
  const std::string b = fileDigest(file.string());
  EXPECT_NE(a, b);
  EXPECT_NE(a.find(", 14 bytes"), std::string::npos) << a;
  fs::remove(file);
  EXPECT_THROW(fileDigest(file.string()), std::runtime_error);
  EXPECT_NE(binaryDigest().find("clearview "), std::string::npos);
}

}  // namespace
}  // namespace clearview::app
