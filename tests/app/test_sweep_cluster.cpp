// Sweeps past one machine (app/sweep_cluster.h): the summary a merge reads back (and refuses without the
// world's truth), --shard's parsing, the quoting of the Slurm scripts' arguments.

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
RunSummary everyFieldSet() {
  RunSummary s;
  s.truth.emplace();  // a simulated robot's run
  double x = 0.5;
  auto next = [&x] { return x += 1.0 / 7.0; };  // values that take all of a double's digits
  long n = 3;
  s.run.scenario = "reach-behind-low-box";
  s.run.ticks = ++n;
  s.run.sim_time_s = next();
  s.run.wall_time_s = next();
  s.truth->occluded_ticks = ++n;
  s.truth->occluded_ticks_by_object = {{"occluder", ++n}, {"occluder2", ++n}};
  s.truth->camera_link_contact_ticks = ++n;
  s.truth->max_camera_speed_mps = next();
  s.truth->max_camera_speed_at_s = next();
  s.truth->min_arm_distance_m = next();
  s.truth->min_object_distance_m = next();
  s.truth->min_self_distance_m = next();
  s.truth->collision_ticks = ++n;
  s.truth->collision_ticks_by_pair = {{"tool.wrist-occluder", ++n}};
  s.truth->sliding_ticks = ++n;
  s.truth->sliding_ticks_by_pair = {{"tool.fingers-occluder2", ++n}};
  s.truth->fov_exit_ticks = ++n;
  s.truth->fov_exit_ticks_start = ++n;
  s.truth->min_occlusion_margin_px = next();
  s.truth->goal_reached = true;
  s.truth->time_to_goal_s = next();
  s.control.longest_stall_s = next();
  s.control.longest_stall_start_s = next();
  s.control.stall_time_s = next();
  s.control.time_in_state_s = {{"A", next()}, {"O", next()}};
  s.control.final_state = "C";
  s.control.occlusion_yields = ++n;
  s.control.tool_velocity_ripple = next();
  s.control.master_velocity_ripple = next();
  s.control.states = {"S", "A", "O", "A", "C"};
  s.control.master_tracking_rms = next();
  s.run.joint_limit_violations = ++n;
  s.control.qp_failures = ++n;
  s.control.qp_failures_by_cause = {{"infeasible:fov+occlusion", ++n}};
  s.control.inside_events = ++n;
  s.control.solve_p50_us = next();
  s.control.solve_p99_us = next();
  s.control.solve_max_us = next();
  s.control.hold_ticks = ++n;
  s.vision.source = "rendered";
  s.vision.frames = ++n;
  s.vision.goal_seen_frames = ++n;
  s.vision.occluder_seen_frames = ++n;
  s.vision.goal_detectable_frames = ++n;
  s.vision.occluder_detectable_frames = ++n;
  s.vision.goal_found_when_detectable = ++n;
  s.vision.occluder_found_when_detectable = ++n;
  s.vision.goal_lost_ticks = ++n;
  s.vision.occluder_lost_ticks = ++n;
  s.vision.goal_error_px_p50 = next();
  s.vision.goal_error_px_max = next();
  s.vision.tracker_ms_p50 = next();
  s.vision.tracker_ms_p99 = next();
  s.vision.render_ms_p50 = next();
  s.run.interrupted = true;
  s.run.robot = "external";
  s.run.robot_fault = "left arm: watchdog";
  s.run.failure = "log.csv: disk full";
  s.run.final_joint_speed = next();
  s.run.master = "falcon";
  s.run.master_fault = "usb: gone";
  s.run.master_counters = {{"packets", next()}, {"resets", next()}};
  s.run.link = {{"left", {{"received", ++n}, {"late", ++n}}}};
  s.run.estop = true;
  s.run.output_dropped_ticks = ++n;
  s.run.controller_mode = "qp-fsm";
  s.run.occlusion_mode = "robust";
  s.run.solver = "active-set";
  s.run.unsafe = true;
  return s;
}

TEST(SweepMerge, ASummaryReadBackIsWrittenAgainByteForByte) {
  const fs::path dir = fs::temp_directory_path() / ("clearview-summary-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  for (bool unset : {false, true}) {
    RunSummary s = everyFieldSet();
    if (unset) {  // the values writeSummary writes as null
      s.truth->min_arm_distance_m = s.truth->min_object_distance_m = s.truth->min_self_distance_m = INFINITY;
      s.truth->min_occlusion_margin_px = INFINITY;
      s.truth->goal_reached = false;
      s.truth->time_to_goal_s = -1;
      s.control.longest_stall_start_s = -1;
      s.run.robot_fault = s.run.failure = s.run.master_fault = "";
      s.run.master_counters.clear();
      s.run.link.clear();
    }
    const std::string first = (dir / "first.json").string(), again = (dir / "again.json").string();
    writeSummary(s, first);
    const RunSummary back = readSummary(first);
    writeSummary(back, again);
    EXPECT_EQ(readText(first), readText(again)) << (unset ? "with the unset values" : "every field set");
    EXPECT_EQ(back.truth->time_to_goal_s, s.truth->time_to_goal_s);  // to the last bit: sweep.csv prints it
    EXPECT_EQ(back.truth->min_arm_distance_m, s.truth->min_arm_distance_m);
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

TEST(SweepMerge, ARunWithoutTheWorldsTruthIsRefused) {
  // A sweep's tables are the simulated world's verdicts: a summary without them (a real robot's run,
  // RunSummary::truth empty) listed as a done run of a shard makes the merge refuse the shard, naming it.
  const fs::path dir = fs::temp_directory_path() / ("clearview-shard-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "cases" / "0-qp-fsm");
  SweepCase c;
  c.index = 0;
  c.scenario_file = "reach-behind-low-box.ini";
  SweepRun r;
  r.case_index = 0;
  r.mode = "qp-fsm";
  r.done = true;
  RunSummary s = everyFieldSet();
  s.truth.reset();
  const std::string summary = (dir / "cases" / "0-qp-fsm" / "summary.json").string();
  writeSummary(s, summary);
  writeShardManifest(dir.string(), SweepShard{}, {}, 1, {"qp-fsm"}, {}, {c}, {r}, true, false);
  testing::internal::CaptureStderr();
  const int code = runSweepMerge({"--no-plots", (dir / "merged").string(), dir.string()});
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find(summary + ": no ground truth"), std::string::npos) << err;
  // The same shard with the truth is merged.
  s.truth.emplace();
  writeSummary(s, summary);
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  const int ok = runSweepMerge({"--no-plots", (dir / "merged").string(), dir.string()});
  testing::internal::GetCapturedStdout();
  const std::string err2 = testing::internal::GetCapturedStderr();
  EXPECT_EQ(ok, 0) << err2;
  fs::remove_all(dir);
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
