// End-to-end: the paper's experiments on the simulated YuMi, with their outcomes asserted from the run's
// summary (ground truth), for the controller and the baselines, and robustness variants.

#include "app/scenario.h"
#include "app/sim_runner.h"
#include "app/sweep.h"
#include "core/settings.h"
#include "robots/dual_arm_model.h"
#include "robots/robot_description.h"
#include "robots/simulated_dual_arm.h"

#include "../common/test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <unistd.h>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

std::string scenarioFile(const std::string& name) {
  return test::dataFile("scenarios/" + name + ".ini");
}

RunSummary run(const std::string& name, const std::vector<std::string>& sets, bool plots = false,
               std::string* out_dir = nullptr) {
  const Scenario sc = loadScenario(scenarioFile(name), sets);
  SimOptions opt;
  std::string tag = name;
  for (const auto& s : sets)
    tag += "_" + s;
  for (char& ch : tag)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  // A long tag is cut and told apart by its hash (file names have a length limit).
  const std::string dir_name =
      tag.size() <= 120 ? tag : tag.substr(0, 100) + "_" + std::to_string(std::hash<std::string>()(tag));
  opt.out_dir = (fs::temp_directory_path() / "clearview-e2e" / dir_name).string();
  opt.progress = false;
  opt.plots = plots;
  const RunSummary s = runSimulation(sc, opt);
  if (out_dir) *out_dir = opt.out_dir;
  std::string states;
  for (const auto& st : s.control.states)
    states += st;
  std::printf(
      "%-24s %-44s states %-16s goal %s at %6.2f s, occluded %4ld, fov exits %3ld, min margin %7.1f px, "
      "limits %ld, qp failures %ld, solve p50/p99 %.1f/%.1f us, RTF %.0f\n",
      name.c_str(), tag.substr(name.size(), 44).c_str(), states.c_str(),
      s.truth->goal_reached ? "reached" : "MISSED", s.truth->time_to_goal_s, s.truth->occluded_ticks,
      s.truth->fov_exit_ticks, s.truth->min_occlusion_margin_px, s.run.joint_limit_violations,
      s.control.qp_failures, s.control.solve_p50_us, s.control.solve_p99_us,
      s.run.sim_time_s / s.run.wall_time_s);
  return s;
}

bool visited(const RunSummary& s, const std::string& state) {
  return std::find(s.control.states.begin(), s.control.states.end(), state) != s.control.states.end();
}

std::string sequence(const RunSummary& s) {
  std::string out;
  for (const auto& st : s.control.states)
    out += st;
  return out;
}

/// RunSummary::success() (reached, never hidden, untouched, within the limits), each part checked apart for
/// the message, and no QP fallback.
void expectSafeSuccess(const RunSummary& s) {
  EXPECT_TRUE(s.truth->goal_reached);
  EXPECT_EQ(s.truth->occluded_ticks, 0);
  EXPECT_EQ(s.run.joint_limit_violations, 0);
  EXPECT_EQ(s.truth->collision_ticks, 0);
  EXPECT_EQ(s.truth->camera_link_contact_ticks, 0);
  EXPECT_TRUE(s.success());
  EXPECT_EQ(s.control.qp_failures, 0);
}

/// A liveness test's ablation: `scenario` with `scene` and the ablated `keys` holds the tool off a surface
/// for more than `sliding` of its ticks and misses the goal, touching nothing. Returns its summary.
RunSummary expectHeldOffWith(const char* scenario, std::vector<std::string> scene,
                             std::initializer_list<const char*> keys, long sliding) {
  scene.insert(scene.end(), keys.begin(), keys.end());
  const RunSummary s = run(scenario, scene);
  EXPECT_FALSE(s.truth->goal_reached);
  EXPECT_GT(s.truth->sliding_ticks, sliding);
  EXPECT_EQ(s.truth->collision_ticks, 0);
  return s;
}

/// `sets` with one more.
std::vector<std::string> plus(std::vector<std::string> sets, const std::string& set) {
  sets.push_back(set);
  return sets;
}

/// `sets` with the controller as it was before 2026-12-25: the roll task held everywhere but at the vertical
/// itself, the paper's S_S (no occlusion rows), the operator's stall judged on the tracking's reference and
/// the camera's housing kept only d_s from the objects. The cases a test pins were found so, and with
/// today's defaults (docs/fsm.md: "The roll near the vertical", "S_S guards the view too", "The stall is
/// judged on the operator's command"; docs/collision.md: the lens guard) most of them no longer show what
/// they were found for.
std::vector<std::string> rollHeld(std::vector<std::string> sets) {
  sets.push_back("controller.roll_undefined_within=0");
  sets.push_back("controller.roll_defined_beyond=1e-9");
  sets.push_back("controller.occlusion_in_setup=off");
  sets.push_back("controller.stall_judged_on=reference");
  sets.push_back("controller.collision_camera_object_clearance=0.015");
  return sets;
}

/// The paper's experiments as published: its controller had no 3D safety and its operator passes the box
/// closer than the fingers and d_s allow (the shipped scenes moved that waypoint, issue 27). These sets
/// restore both, so that the occlusion constraint's own behaviour (S_O visits, hidden baselines, the nominal
/// constraint's slip) can still be shown; collisions are then expected and not judged.
std::vector<std::string> paper(std::vector<std::string> sets,
                               const char* waypoints = "0.40 0.23 0.05; 0.40 0.10 0.045") {
  sets.insert(sets.begin(), {"controller.collision=off", std::string("operator.waypoints=") + waypoints});
  return sets;
}
constexpr const char* kClutteredPaperPath = "0.40 0.23 0.05; 0.385 0.16 0.05; 0.40 0.10 0.045";

/// The paper's controller's success (no 3D safety): reached, never hidden, within the limits, no QP fallback.
void expectPaperSuccess(const RunSummary& s) {
  EXPECT_TRUE(s.truth->goal_reached);
  EXPECT_EQ(s.truth->occluded_ticks, 0);
  EXPECT_EQ(s.run.joint_limit_violations, 0);
  EXPECT_EQ(s.control.qp_failures, 0);
}

/// The shipped default run (the README's main job): a safe success.
TEST(ReachBehindOccluder, TheDefaultRunIsASafeSuccess) {
  std::string dir;
  const RunSummary s = run("reach-behind-low-box", {}, true, &dir);
  expectSafeSuccess(s);
  EXPECT_GE(s.truth->min_arm_distance_m, 0.01);
  // The run directory holds what the README promises.
  const std::pair<const char*, std::uintmax_t> files[] = {
      {"log.csv", 1000000},      {"summary.json", 300}, {"image_trails.png", 10000},
      {"velocities.png", 10000}, {"states.png", 10000}, {"camera_view.png", 5000}};
  for (const auto& [f, least] : files) {
    const fs::path path = fs::path(dir) / f;
    EXPECT_GT(fs::exists(path) ? fs::file_size(path) : 0, least) << path;
  }
  // The motion observer's section: the TCP at about the operator's 4 cm/s, the camera well under 1 m/s.
  std::ifstream in(fs::path(dir) / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(in);
  ASSERT_TRUE(summary.contains("motion")) << "no motion section";
  const nlohmann::json& motion = summary["motion"];
  EXPECT_GT(motion["tcp_speed_max_m_s"].get<double>(), 0.035);
  EXPECT_LT(motion["tcp_speed_max_m_s"].get<double>(), 0.08);
  EXPECT_GT(motion["camera_speed_max_m_s"].get<double>(), 0.0);
  EXPECT_LT(motion["camera_speed_max_m_s"].get<double>(), 1.0);
}

TEST(ReachBehindOccluder, QpFsmReachesTheGoalUnoccludedThroughSO) {
  std::string dir;
  const RunSummary s = run("reach-behind-low-box", paper({}), true, &dir);
  expectPaperSuccess(s);
  // The paper's Fig. 4: a visit to S_O, then the approach resumes and concludes. Since the constraint guards
  // the outline of the box's part in front of the tool (OccluderCut) instead of the depth-clipped outline,
  // the margin is the true one (the clipped rule reported up to 150 px more on the way back to the tool's
  // quadrant), and the tool's return past the box makes a second, short visit (0.3 s).
  EXPECT_TRUE(sequence(s) == "SAOAC" || sequence(s) == "SAOC" || sequence(s) == "SAOAOC") << sequence(s);
  EXPECT_LE(std::count(s.control.states.begin(), s.control.states.end(), "O"), 2) << sequence(s);
}

TEST(ReachBehindOccluder, BaselinesGetOccluded) {
  EXPECT_GT(run("reach-behind-low-box", paper({"controller.mode=ibvs"})).truth->occluded_ticks, 0);
  EXPECT_GT(run("reach-behind-low-box", paper({"controller.mode=qp-no-occlusion"})).truth->occluded_ticks, 0);
}

/// The shipped default (issue 27 item 5, issue 28): on reach-behind-occluder's 18.5 cm box, with no option
/// set, qp-fsm runs the paper's S A O A C, untouched and never hidden, within 1.3 times the time of
/// qp-no-occlusion, which (the collision rows on, untouched too) lets the box hide the tool, as ibvs does;
/// the same with 1 px of noise (noisy-features).
TEST(ReachBehindOccluder, TheDefaultRunAvoidsTheOcclusionTheBaselinesSuffer) {
  for (const char* scene : {"reach-behind-occluder", "noisy-features"}) {
    const RunSummary fsm = run(scene, {});
    expectSafeSuccess(fsm);
    EXPECT_EQ(sequence(fsm), "SAOAC") << scene;
    EXPECT_LT(fsm.control.longest_stall_s, 1.0) << scene;
    const RunSummary base = run(scene, {"controller.mode=qp-no-occlusion"});
    EXPECT_TRUE(base.truth->goal_reached) << scene;
    EXPECT_GT(base.truth->occluded_ticks, 0) << scene;
    EXPECT_EQ(base.truth->collision_ticks, 0) << scene;
    EXPECT_LE(fsm.truth->time_to_goal_s, 1.3 * base.truth->time_to_goal_s) << scene;
    EXPECT_GT(run(scene, {"controller.mode=ibvs"}).truth->occluded_ticks, 0) << scene;
  }
}

TEST(MovingOccluder, RobustConstraintKeepsTheToolVisible) {
  const RunSummary s = run("moving-low-box", paper({}, "0.40 0.25 0.10; 0.40 0.10 0.045"));
  expectPaperSuccess(s);
  // The paper's Fig. 6: the box pushed in during the approach or the conclusion makes one S_O visit.
  EXPECT_EQ(std::count(s.control.states.begin(), s.control.states.end(), "O"), 1) << sequence(s);
  EXPECT_EQ(s.control.states.back(), "C") << sequence(s);
  // The box's motion really would hide the tool from the unprotected controller.
  EXPECT_GT(
      run("moving-low-box", paper({"controller.mode=qp-no-occlusion"}, "0.40 0.25 0.10; 0.40 0.10 0.045"))
          .truth->occluded_ticks,
      0);
  // With the defaults (the collision constraint on) the same scene is a safe success.
  expectSafeSuccess(run("moving-low-box", {}));
}

/// Issue 27 item 5: the shipped moving-occluder with no option set. Its tall box, pushed during the first
/// 3 s (3 cm at 1 cm/s), hides the tool from both unprotected baselines (ibvs early, qp-no-occlusion during
/// the approach, its collision rows on and untouched); qp-fsm visits S_O once, is never hidden, touches
/// nothing and takes at most 1.3 times qp-no-occlusion's time (measured: S A O A C, 11.46 s against 10.13 s,
/// qp-no-occlusion 189 ticks hidden, ibvs 168; the paper's smaller box, moving-low-box, no longer hides the
/// tool from anything once the fingers keep d_s from it).
TEST(MovingOccluder, TheDefaultRunAvoidsTheOcclusionTheBaselinesSuffer) {
  const RunSummary fsm = run("moving-occluder", {});
  expectSafeSuccess(fsm);
  EXPECT_EQ(std::count(fsm.control.states.begin(), fsm.control.states.end(), "O"), 1) << sequence(fsm);
  EXPECT_EQ(fsm.control.states.back(), "C") << sequence(fsm);
  EXPECT_LT(fsm.control.longest_stall_s, 1.0);
  const RunSummary base = run("moving-occluder", {"controller.mode=qp-no-occlusion"});
  EXPECT_TRUE(base.truth->goal_reached);
  EXPECT_GT(base.truth->occluded_ticks, 0);
  EXPECT_EQ(base.truth->collision_ticks, 0);
  EXPECT_LE(fsm.truth->time_to_goal_s, 1.3 * base.truth->time_to_goal_s);
  EXPECT_GT(run("moving-occluder", {"controller.mode=ibvs"}).truth->occluded_ticks, 0);
  // Without the push (the box at rest where it starts) qp-no-occlusion is not hidden: the motion matters.
  EXPECT_EQ(run("moving-occluder", {"controller.mode=qp-no-occlusion", "occluder.velocity=0 0 0"})
                .truth->occluded_ticks,
            0);
}

// The constraint alone at the occluder's boundary: with S_O entered only once a point is hidden
// (occlusion_enter_margin = 0), the tool presses against the box's outline on its way behind it. The nominal
// constraint (eq. 16) converges onto the edge and the discrete step carries the point across (the paper's
// Section III-B warning); the robust one (eq. 17) keeps it out, even without noise. What presses the tool
// onto the outline here is the camera holding its roll through the vertical (the roll task held everywhere,
// as before 2026-12-25): with the roll faded there (the default, docs/fsm.md "The roll near the vertical")
// the camera makes room and neither constraint is reached (S A C, 21.6 px of margin at the closest).
TEST(ReachBehindOccluder, AtTheBoundaryTheNominalConstraintSlipsAndTheRobustOneHolds) {
  for (const char* noise : {"vision.noise_px=0", "vision.noise_px=1"}) {
    const std::vector<std::string> pressed = rollHeld({"controller.occlusion_enter_margin=0", noise});
    const RunSummary nominal =
        run("reach-behind-low-box", paper(plus(pressed, "controller.occlusion=nominal")));
    EXPECT_GT(nominal.truth->occluded_ticks, 0) << noise;
    EXPECT_GT(nominal.control.inside_events, 0) << noise;
    const RunSummary robust = run("reach-behind-low-box", paper(pressed));
    expectPaperSuccess(robust);
    EXPECT_EQ(robust.control.inside_events, 0) << noise;
  }
}

TEST(NoisyFeatures, RobustConstraintUnderOnePixelNoise) {
  for (const char* seed : {"seed=1", "seed=2", "seed=3"})
    expectSafeSuccess(run("noisy-features", {seed}));
  const RunSummary nominal = run("noisy-features", {"controller.occlusion=nominal"});
  std::printf("nominal constraint under 1 px noise: %ld occluded ticks, %ld entries inside the polygon\n",
              nominal.truth->occluded_ticks, nominal.control.inside_events);
  EXPECT_EQ(nominal.run.joint_limit_violations, 0);
}

TEST(ReachClear, NoOcclusionRiskNoOcclusionState) {
  const RunSummary s = run("reach-clear", {});
  expectSafeSuccess(s);
  EXPECT_EQ(sequence(s), "SAC");
}

// The two cases of issue 11, each reproduced by one command there. The first chattered (172 transitions,
// the goal never reached): S_O was left on S_O's own damped QP and re-entered on the next tick. Its scene is
// physically impossible (the operator's path runs through the box: `clearview sweep` would not run it), so
// the tool is hidden while it is inside the box; what must hold is a calm FSM and the goal reached.
TEST(Regression, ChatteringCaseOfIssue11IsCalm) {
  // Issue 11's controller and path (the paper's: no 3D safety).
  const std::vector<std::string> sets =
      paper({"occluder.position=0.44330 0.22520 0.05904", "occluder.size=0.04920 0.04920 0.11808",
             "operator.speed=0.03828", "vision.noise_px=0.87", "vision.latency_ms=85.4", "vision.rate_hz=26",
             "seed=352857"});
  EXPECT_EQ(physicallyImpossible(loadScenario(scenarioFile("reach-behind-low-box"), sets), 0.0),
            "operator path through the occluder");
  const RunSummary s = run("reach-behind-low-box", sets);
  EXPECT_TRUE(s.truth->goal_reached);
  EXPECT_EQ(s.control.qp_failures, 0);
  EXPECT_LE(s.control.states.size(), 7u) << sequence(s);
}

// The second stayed clear of the box yet had 2551 ticks of QP fallback.
TEST(Regression, ClearPathCaseOfIssue11HasNoQpFailure) {
  const RunSummary s =
      run("moving-low-box",
          paper({"occluder.position=0.48830 0.05840 0.07884", "occluder.size=0.06570 0.06570 0.15768",
                 "operator.speed=0.04464", "vision.noise_px=2.87", "vision.latency_ms=7.3",
                 "vision.rate_hz=24", "seed=37764", "occluder.velocity=-0.01174 0.03522 0",
                 "occluder.move_start=4", "occluder.move_stop=7"},
                "0.40 0.25 0.10; 0.40 0.10 0.045"));
  expectPaperSuccess(s);
  EXPECT_TRUE(s.control.qp_failures_by_cause.empty());
}

TEST(LogPolicy, ARunWhoseLogWouldPassTwoGigabytesIsAnnounced) {
  // One hour at 250 Hz (900000 rows of about 480 bytes: 0.43 GB) stays quiet; ten hours' worth, or one
  // hour at 2.5 kHz, is announced with the decimation that keeps it under 2 GB.
  EXPECT_EQ(logSizeWarning("log.csv", 480, 900000, 1), "");
  const std::string w = logSizeWarning("runs/x/log.csv", 480, 9000000, 1);
  EXPECT_NE(w.find("runs/x/log.csv will take about 4.3 GB"), std::string::npos) << w;
  EXPECT_NE(w.find("--set log.decimation=3 keeps it under 2 GB"), std::string::npos) << w;
  // Already decimated by 2: rows are counted after decimation, the advice is the total decimation.
  const std::string w2 = logSizeWarning("log.csv", 480, 4500000, 2);
  EXPECT_NE(w2.find("--set log.decimation=3"), std::string::npos) << w2;
}

/// A robot driven by the loop as a real one is (opt.robot), simulated one tick per command, keeping what
/// it was sent.
class RecordingRobot : public Robot {
 public:
  RecordingRobot(const DualArmModel& model, const JointVector& q0) : sim_(model, q0) {}
  RobotState state() const override { return sim_.state(); }
  void send(const JointCommand& c) override {
    sent.push_back(c);
    sim_.send(c);
    sim_.step(1.0 / 250);
  }
  std::vector<Fault> takeFaults() override { return sim_.takeFaults(); }
  std::vector<JointCommand> sent;

 private:
  SimulatedDualArm sim_;
};

TEST(Failures, AVisionThreadsExceptionStopsTheRunWithTheRobotAtRest) {
  // A camera whose frames change size (an image sequence played as a camera: 640x480 for the first frames,
  // then 320x240) makes its capture thread throw; that used to end the process with the robot moving.
  // Now the loop gets it, brings the robot to rest, keeps its log and passes the failure on.
  const fs::path dir = fs::temp_directory_path() / "clearview-camera-failure";
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (int i = 0; i < 40; ++i) {
    const int w = i < 20 ? 640 : 320, h = i < 20 ? 480 : 240;
    char name[32];
    std::snprintf(name, sizeof name, "f%02d.pgm", i);
    std::ofstream(dir / name, std::ios::binary) << "P5\n"
                                                << w << " " << h << "\n255\n"
                                                << std::string(static_cast<size_t>(w) * h, '\x60');
  }
  const Scenario sc = loadScenario(
      scenarioFile("reach-clear"),
      {"vision.source=camera", "vision.camera=" + (dir / "f%02d.pgm").string(), "vision.lost_timeout_s=60"});
  const DualArmModel model = DualArmModel::load(sc.robot_model);
  RecordingRobot robot(model, sc.q0);
  SimOptions opt;
  opt.out_dir = (dir / "run").string();
  opt.progress = false;
  opt.plots = false;
  opt.live = false;
  opt.robot = &robot;
  try {
    runSimulation(sc, opt);
    ADD_FAILURE() << "the run ended without the camera's failure";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("the camera's thread"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("is 320x240, the calibration is for 640x480"), std::string::npos)
        << e.what();
  }
  ASSERT_FALSE(robot.sent.empty());
  double moving = 0;
  for (const JointCommand& c : robot.sent)
    moving = std::max(moving, c.velocity.cwiseAbs().maxCoeff());
  EXPECT_GT(moving, 1e-3) << "the robot should have been moving when the camera failed";
  EXPECT_LT(robot.sent.back().velocity.cwiseAbs().maxCoeff(), 1e-9) << "the last command is not rest";
  EXPECT_LT(robot.state().qd.cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_TRUE(fs::file_size(fs::path(opt.out_dir) / "log.csv") > 0) << "the log was not kept";
}

// The same outcomes with vision.source=rendered: the synthetic camera's images through the AprilTag
// tracker (in its thread) instead of projected ground truth. 25 s suffice: the goal is reached by 21 s.
RunSummary runRendered(const std::string& name, std::vector<std::string> sets,
                       std::string* out_dir = nullptr) {
  sets.insert(sets.begin(), {"vision.source=rendered", "duration=25"});
  const RunSummary s = run(name, sets, false, out_dir);
  std::printf(
      "  vision: %ld frames, goal found in %ld, occluder in %ld, goal vertex error p50 %.2f px (max %.2f), "
      "camera held %ld ticks, tracker p50 %.1f ms; found when detectable: goal %ld/%ld, occluder %ld/%ld\n",
      s.vision.frames, s.vision.goal_seen_frames, s.vision.occluder_seen_frames, s.vision.goal_error_px_p50,
      s.vision.goal_error_px_max, s.control.hold_ticks, s.vision.tracker_ms_p50,
      s.vision.goal_found_when_detectable, s.vision.goal_detectable_frames,
      s.vision.occluder_found_when_detectable, s.vision.occluder_detectable_frames);
  EXPECT_EQ(s.vision.source, "rendered");
  EXPECT_GT(s.vision.frames, 250);
  return s;
}

/// A run's log.csv, as text cells.
struct LogTable {
  explicit LogTable(const std::string& dir) {
    std::ifstream in(fs::path(dir) / "log.csv");
    std::string line, cell;
    std::getline(in, line);
    for (std::stringstream h(line); std::getline(h, cell, ',');)
      header.push_back(cell);
    while (std::getline(in, line)) {
      rows.emplace_back();
      for (std::stringstream r(line); std::getline(r, cell, ',');)
        rows.back().push_back(cell);
    }
  }
  long column(const std::string& name) const {
    const auto c = std::find(header.begin(), header.end(), name) - header.begin();
    EXPECT_LT(c, static_cast<long>(header.size())) << name;
    return c;
  }
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

/// Ticks in [from, until) (s) of log.csv in `dir` at which `column` reads `value` (as text; "nan" also
/// matches "-nan").
long ticksBetween(const std::string& dir, double from, double until, const std::string& column,
                  const std::string& value) {
  const LogTable log(dir);
  const long col = log.column(column);
  long n = 0;
  for (const auto& cells : log.rows) {
    const double t = std::stod(cells[0]);
    if (t >= until) break;
    n += t >= from && (cells[col] == value || cells[col] == "-" + value);
  }
  return n;
}

// vision.propagation = exact: a frame delivered 100 ms after its capture is moved by the camera's motion
// between the two (the believed camera's poses, tick by tick), and with no pixel noise it lands where the
// world is, to rounding. The default, first-order (the camera's velocity at delivery times the latency),
// puts the goal up to 7.3 px and an object 7.6 mm off, the camera arm's accelerations changing from tick to
// tick in S_O.
TEST(Vision, ALateFrameIsMovedByTheCamerasMotionSinceItsCapture) {
  const std::vector<std::string> late = {"vision.noise_px=0", "vision.latency_ms=100", "vision.rate_hz=10"};
  const std::vector<std::string> exact = plus(late, "vision.propagation=exact");
  const RunSummary s = run("reach-behind-occluder", exact);
  EXPECT_GT(s.vision.frames, 100);
  EXPECT_LT(s.vision.goal_error_px_max, 1e-6);
  EXPECT_LT(s.vision.object_position_error_m_max, 1e-9);
  EXPECT_EQ(s.control.states, (std::vector<std::string>{"S", "A", "O", "A", "C"}));
  const RunSummary first_order = run("reach-behind-occluder", late);
  EXPECT_GT(first_order.vision.goal_error_px_max, 1.0);
  EXPECT_GT(first_order.vision.object_position_error_m_max, 1e-3);
}

TEST(RenderedVision, ReachBehindOccluder) {
  std::string dir;
  const RunSummary s = runRendered("reach-behind-low-box", {}, &dir);
  expectSafeSuccess(s);  // the defaults (the shipped path passes the box with room: no S_O visit now)
  // From the first frame until the gripper reaches the goal (and then covers its tags) the protected goal is
  // found in every frame and the camera is never held.
  EXPECT_EQ(ticksBetween(dir, 0.0, s.truth->time_to_goal_s, "holding", "1"), 0);
  EXPECT_EQ(ticksBetween(dir, 0.2, s.truth->time_to_goal_s, "goal_u", "nan"), 0);
  EXPECT_LT(s.vision.goal_error_px_p50, 3.0);
  // Unprotected, the tool disappears behind the box (the paper's controller on the paper's path).
  const RunSummary unprotected =
      runRendered("reach-behind-low-box", paper({"controller.mode=qp-no-occlusion"}));
  EXPECT_GT(unprotected.truth->occluded_ticks, 0);
}

TEST(RenderedVision, MovingOccluder) {
  const RunSummary s = runRendered("moving-occluder", {});
  expectSafeSuccess(s);
  // Found whenever one of its tags is wholly in view and unhidden, and the camera never held: late in the
  // run the tool marker stands in front of the occluder's last tag in view (a real loss, expected).
  EXPECT_GE(s.vision.occluder_found_when_detectable, 0.99 * s.vision.occluder_detectable_frames);
  EXPECT_GE(s.vision.goal_found_when_detectable, 0.99 * s.vision.goal_detectable_frames);
  EXPECT_GT(s.vision.occluder_detectable_frames, 100);
  EXPECT_EQ(s.control.hold_ticks, 0);
  // The renderer's tag edges are where the scene puts them (no texel-grid bias).
  EXPECT_LT(s.vision.goal_error_px_p50, 0.5);
}

TEST(RenderedVision, NoisyBlurredImages) {
  const RunSummary s =
      runRendered("noisy-features", {"vision.image_noise=3", "vision.blur_px=0.7", "vision.quad_sigma=0.8"});
  expectSafeSuccess(s);
  EXPECT_LT(s.vision.goal_error_px_p50, 3.0);
}

TEST(RenderedVision, ClutteredTable) {
  std::string dir;
  const RunSummary s = runRendered("cluttered-table", {}, &dir);
  expectSafeSuccess(s);
  // The camera is held (an object reported lost) on at most 10 % of the ticks before the goal is reached.
  // Measured: 387 ticks (1.5 s of 16 s, 9.7 %, in S_C as the tool goes down to the goal; 13 ticks before
  // the slide kept its way round, the tool then reaching the goal on another path), and in an earlier build
  // 1504 ticks from 19 s on. Each time the pushed box (occluder4): with the camera 20 cm from the boxes
  // the tracker's poses of it, at rest since 9 s, give it 2 cm/s, its believed pose drifts 2 cm, it is
  // believed in view where the arm hides its tags, and it is reported lost (the camera held, safely; the
  // tool goes on): a limit of the velocity estimate, not of the occlusion rows.
  EXPECT_LE(ticksBetween(dir, 0.0, s.truth->time_to_goal_s, "holding", "1"),
            0.10 * s.truth->time_to_goal_s * 250);
  // Four occluders found whenever a tag of theirs is wholly in view and unhidden (per frame and occluder).
  EXPECT_GT(s.vision.occluder_detectable_frames, 500);
  EXPECT_GE(s.vision.occluder_found_when_detectable, 0.99 * s.vision.occluder_detectable_frames);
  EXPECT_GT(runRendered("cluttered-low-box", paper({"controller.mode=qp-no-occlusion"}, kClutteredPaperPath))
                .truth->occluded_ticks,
            0);
}

TEST(RenderedVision, ToolArmCrossing) {
  // The arm's boxes are drawn: the tracker sees the gripper come over the goal.
  std::string dir;
  const RunSummary s = runRendered("tool-arm-crossing", {}, &dir);
  expectSafeSuccess(s);
  // The camera held (an object reported lost) on at most 1 % of the ticks before the goal, as in
  // ClutteredTable. Measured: 0 ticks with S_A's references jumping, 12 (48 ms) with them shaped.
  EXPECT_LE(ticksBetween(dir, 0.0, s.truth->time_to_goal_s, "holding", "1"),
            0.01 * s.truth->time_to_goal_s * 250);
  EXPECT_GT(runRendered("tool-arm-crossing", {"controller.mode=ibvs"})
                .truth->occluded_ticks_by_object.at("tool_arm.gripper"),
            100);
}

TEST(RenderedVision, ReachClear) {
  const RunSummary s = runRendered("reach-clear", {});
  expectSafeSuccess(s);
  EXPECT_FALSE(visited(s, "O"));
  EXPECT_TRUE(visited(s, "C"));
}

/// The first `n` cases of a family that `clearview sweep` would run (drawn as it draws them, seed 1, set
/// aside by `rules`: by default its clearance of 0.01 m): the physically impossible ones and those whose
/// boxes pass through each other (the scenario refuses them) are skipped. Fails the test when 100 draws do
/// not give n.
std::vector<SweepCase> firstValidCases(const std::vector<std::string>& scenarios,
                                       const std::vector<SweepVariation>& variations, int n,
                                       const SweepValidity& rules = {}) {
  std::vector<SweepCase> cases;
  for (int i = 0; static_cast<int>(cases.size()) < n; ++i) {
    if (i >= 100) {
      ADD_FAILURE() << "too few valid cases: " << cases.size() << " of " << n;
      break;
    }
    SweepCase c = makeSweepCase(i, scenarios, variations, 1);
    try {
      if (!caseImpossible(c, rules).empty()) continue;
    } catch (const WorldError&) {
      continue;
    }
    cases.push_back(std::move(c));
  }
  return cases;
}

// The outcome must not hinge on one hand-tuned geometry: the first cases of the shipped family, drawn as
// `clearview sweep --config data/sweeps/around-occluder.ini` draws them (same variations, order and seed).
// Every valid one must succeed without chatter or QP fallback; among them are cases that hide the tool or
// the goal from the unprotected controller.
TEST(Family, FirstCasesOfTheShippedSweepSucceed) {
  const std::vector<std::string> scenarios = {scenarioFile("reach-behind-low-box"),
                                              scenarioFile("moving-low-box")};
  const std::vector<std::string> specs = {"occluder.position.x+=-0.03:0.03",
                                          "occluder.position.y+=-0.03:0.03",
                                          "occluder.size*=0.8:1.3",
                                          "occluder.velocity.x+=-0.01:0.01",
                                          "occluder.velocity.y+=-0.005:0.005",
                                          "operator.speed*=0.5:1.6",
                                          "vision.noise_px=0:3",
                                          "vision.latency_ms=0:100",
                                          "vision.rate_hz=10:30"};
  std::vector<SweepVariation> variations;
  for (const auto& v : specs)
    variations.push_back(parseVariation(v));
  int success = 0, unprotected_hidden = 0, qp_failing = 0;
  for (const SweepCase& c : firstValidCases(scenarios, variations, 12)) {
    const std::string name = fs::path(c.scenario_file).stem().string();
    const RunSummary s = run(name, c.overrides);
    // Every case untouched, never hidden, no QP fallback; the goal reached in all but the stalls below.
    EXPECT_EQ(s.truth->collision_ticks, 0) << reproduceCommand(c, "qp-fsm");
    EXPECT_EQ(s.truth->occluded_ticks, 0) << reproduceCommand(c, "qp-fsm");
    if (s.control.qp_failures > 0) {
      ++qp_failing;
      std::printf("  QP fallbacks (%ld ticks): %s\n", s.control.qp_failures,
                  reproduceCommand(c, "qp-fsm").c_str());
    }
    success += s.success();
    if (!s.success()) std::printf("  failed: %s\n", reproduceCommand(c, "qp-fsm").c_str());
    EXPECT_LE(s.control.states.size(), 7u) << sequence(s) << " " << reproduceCommand(c, "qp-fsm");
    // The scene does pose the risk: the paper's unprotected controller on the paper's path is hidden.
    std::vector<std::string> o = c.overrides;
    o.push_back("controller.mode=qp-no-occlusion");
    unprotected_hidden +=
        run(name, name == "moving-low-box" ? paper(o, "0.40 0.25 0.10; 0.40 0.10 0.045") : paper(o))
            .truth->occluded_ticks > 0;
  }
  EXPECT_GE(unprotected_hidden, 1);
  // One case (occluder 0.438 0.181, seed 377799) reaches the goal only with the operator's release (issue 28)
  // and had 72 ticks of QP fallback on the way: collision rows asking more than the joints' acceleration
  // bounds give (CollisionRows.ARowNeverAsksMoreThanTheJointBoundsGive). None may fall back.
  EXPECT_EQ(qp_failing, 0);
  // Measured with the defaults (issue 27): 10 of 12; the two others stall in S_A/S_O short of the goal
  // with the operator pushing (issue 28's liveness). Issue 27's target is all of them.
  EXPECT_GE(success, 10) << "of 12";
}

// The `vary = ...` lines of a shipped sweep configuration (data/sweeps/), in order.
std::vector<SweepVariation> sweepVariations(const std::string& name) {
  std::ifstream in(test::dataFile("sweeps/" + name + ".ini"));
  EXPECT_TRUE(in.good()) << name;
  std::vector<SweepVariation> variations;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("vary = ", 0) == 0) variations.push_back(parseVariation(line.substr(7)));
  return variations;
}

/// The sweep file's clearance and extra-clearance (the clear operator path).
SweepValidity sweepValidity(const std::string& name) {
  std::ifstream in(test::dataFile("sweeps/" + name + ".ini"));
  EXPECT_TRUE(in.good()) << name;
  SweepValidity rules;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("clearance = ", 0) == 0) rules.clearance = std::stod(line.substr(12));
    if (line.rfind("extra-clearance = ", 0) == 0) rules.extra_clearance = std::stod(line.substr(18));
  }
  return rules;
}

// Several occluders: four boxes, one pushed across the table, the path between two of them.
TEST(ClutteredTable, QpFsmReachesTheGoalUnoccludedPastFourBoxes) {
  expectSafeSuccess(run("cluttered-table", {}));  // the defaults
  expectSafeSuccess(run("cluttered-low-box", {}));
  const RunSummary s = run("cluttered-low-box", paper({}, kClutteredPaperPath));
  expectPaperSuccess(s);
  EXPECT_TRUE(visited(s, "O")) << sequence(s);
  EXPECT_EQ(s.control.states.back(), "C") << sequence(s);
  ASSERT_EQ(s.truth->occluded_ticks_by_object.size(), 4u + 4u);  // four boxes, four link boxes
  for (const auto& [object, ticks] : s.truth->occluded_ticks_by_object)
    EXPECT_EQ(ticks, 0) << object;
}

TEST(ClutteredTable, BaselinesGetOccluded) {
  for (const char* mode : {"controller.mode=ibvs", "controller.mode=qp-no-occlusion"}) {
    const RunSummary s = run("cluttered-low-box", paper({mode}, kClutteredPaperPath));
    EXPECT_GT(s.truth->occluded_ticks, 0) << mode;
    EXPECT_GT(s.truth->occluded_ticks_by_object.at("occluder"), 0) << mode;
  }
}

/// Issue 27 item 5: the shipped cluttered-table with no option set. Its 18.5 cm box hides the tool from
/// both unprotected baselines (qp-no-occlusion with its collision rows on, untouched); qp-fsm visits S_O,
/// is never hidden by any box or link and touches nothing (measured: S A O A C at 14.7 s, qp-no-occlusion
/// 16.8 s with 53 ticks hidden, ibvs 163). The paper's 12 cm box there (cluttered-low-box) hides nothing
/// once the fingers keep d_s from it.
TEST(ClutteredTable, TheDefaultRunAvoidsTheOcclusionTheBaselinesSuffer) {
  const RunSummary fsm = run("cluttered-table", {});
  expectSafeSuccess(fsm);
  EXPECT_TRUE(visited(fsm, "O")) << sequence(fsm);
  EXPECT_EQ(fsm.control.states.back(), "C") << sequence(fsm);
  EXPECT_LT(fsm.control.longest_stall_s, 1.0);
  for (const auto& [object, ticks] : fsm.truth->occluded_ticks_by_object)
    EXPECT_EQ(ticks, 0) << object;
  const RunSummary base = run("cluttered-table", {"controller.mode=qp-no-occlusion"});
  EXPECT_TRUE(base.truth->goal_reached);
  EXPECT_EQ(base.truth->collision_ticks, 0);
  EXPECT_GT(base.truth->occluded_ticks_by_object.at("occluder"), 0);
  EXPECT_LE(fsm.truth->time_to_goal_s, 1.3 * base.truth->time_to_goal_s);
  EXPECT_GT(run("cluttered-table", {"controller.mode=ibvs"}).truth->occluded_ticks_by_object.at("occluder"),
            0);
  EXPECT_EQ(run("cluttered-low-box", {"controller.mode=qp-no-occlusion"}).truth->occluded_ticks, 0);
}

/// Past the paper (whose S_S has only the goal's FoV rows and the joint limits): S_S guards the tool and the
/// goal against every occluder too. Found around the re-laid cluttered-table (the family cluttered.ini's
/// variations, --seed 1 case 178): the tool starts 7 px from the tall box's outline, and the camera's setup
/// motion carried the box over it for 1.3 s (332 ticks, 300 of them in S_S; each of that family's four
/// hidden runs was hidden so, from S_S on). With the rows in S_S the same scene is a safe success.
TEST(ClutteredTable, TheSetupMotionDoesNotCarryABoxOverTheTool) {
  const std::vector<std::string> scene = {"occluder.position=0.462688 0.21647 0.0925",
                                          "occluder.size=0.0509729 0.0458756 0.1886",
                                          "occluder2.position=0.315269 0.202813 0.04",
                                          "occluder2.size=0.0462032 0.0693047 0.0924063",
                                          "occluder3.position=0.466836 0.102444 0.035",
                                          "occluder3.size=0.0351193 0.0351193 0.081945",
                                          "occluder4.position=0.28 0.0338208 0.05",
                                          "occluder4.size=0.0492011 0.0492011 0.0984021",
                                          "occluder4.velocity=0.0241824 0 0",
                                          "operator.speed=0.0359205",
                                          "vision.latency_ms=39.0198",
                                          "vision.noise_px=1.22065",
                                          "seed=994024"};
  std::string dir;
  const RunSummary paper_setup =
      run("cluttered-table", plus(scene, "controller.occlusion_in_setup=off"), false, &dir);
  EXPECT_GT(paper_setup.truth->occluded_ticks_by_object.at("occluder"), 100);
  // The box comes over the tool in S_S (the approach's rows then push it off within 0.13 s).
  const LogTable log(dir);
  const long state = log.column("state"), occluded = log.column("occluded");
  std::string first_hidden_in;
  long hidden_in_setup = 0;
  for (const auto& cells : log.rows) {
    if (cells[occluded] != "1") continue;
    if (first_hidden_in.empty()) first_hidden_in = cells[state];
    hidden_in_setup += cells[state] == "S";
  }
  EXPECT_EQ(first_hidden_in, "S");
  EXPECT_GT(hidden_in_setup, 250);
  const RunSummary s = run("cluttered-table", scene);
  expectSafeSuccess(s);
}

// S_O regulates the occluder that triggered it, whichever section it is: with the tall box as the scene's
// third occluder (id 2) instead of its first, every S_O tick regulates id 2 (log.csv's occluder_id).
TEST(ClutteredTable, SORegulatesTheOccluderThatTriggeredIt) {
  std::string dir;
  const RunSummary s = run("cluttered-low-box",
                           paper({"occluder.position=0.47 0.11 0.035", "occluder.size=0.03 0.03 0.07",
                                  "occluder3.position=0.44 0.19 0.06", "occluder3.size=0.05 0.05 0.12"},
                                 kClutteredPaperPath),
                           false, &dir);
  expectPaperSuccess(s);
  // State and occluder_id of every logged tick.
  std::ifstream in(fs::path(dir) / "log.csv");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');)
      header.push_back(cell);
  }
  const auto column = [&](const std::string& name) {
    return static_cast<size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const size_t state = column("state"), id = column("occluder_id");
  ASSERT_LT(id, header.size());
  long in_so = 0, other_id = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');)
      cells.push_back(cell);
    if (cells[state] != "O") continue;
    ++in_so;
    other_id += cells[id] != "2";
  }
  EXPECT_GT(in_so, 250);
  EXPECT_EQ(other_id, 0) << "S_O ticks regulating another occluder than id 2";
  EXPECT_EQ(s.truth->occluded_ticks_by_object.at("occluder3"), 0);
}

// The tool arm as the occluder: the gripper comes in on the camera's side of the goal. The IBVS baseline,
// which moves the camera without regard to the arm, has the gripper hide the goal; qp-fsm, which guards the
// goal against the arm's link boxes, does not. (The QP controller without the occlusion constraint happens
// to keep its camera clear of the arm here too: its image references put the tool and the goal in opposite
// quadrants, with the arm trailing away from the goal; Occlusion.TheToolArmsOwnForearmDoesNotHideAPoint is
// the closed-loop check of the link rows.)
TEST(ToolArmCrossing, QpFsmKeepsTheGripperOffTheGoal) {
  const RunSummary s = run("tool-arm-crossing", {});
  expectSafeSuccess(s);
  for (const char* link : {"tool_arm.forearm", "tool_arm.wrist", "tool_arm.gripper", "tool_arm.fingers"})
    EXPECT_EQ(s.truth->occluded_ticks_by_object.at(link), 0) << link;
  const RunSummary ibvs = run("tool-arm-crossing", {"controller.mode=ibvs"});
  EXPECT_GT(ibvs.truth->occluded_ticks_by_object.at("tool_arm.gripper"), 100);
}

// The family of data/sweeps/cluttered.ini: its first 20 valid cases, drawn as `clearview sweep` draws them.
// qp-fsm (robust) must succeed in at least 95 % of them; the unprotected controller is hidden in some.
TEST(Family, ClutteredVariantsSucceed) {
  const std::vector<std::string> scenarios = {scenarioFile("cluttered-low-box")};
  const std::vector<SweepVariation> variations = sweepVariations("cluttered");
  ASSERT_EQ(variations.size(), 15u);
  int success = 0, touched = 0, hidden = 0, unprotected_hidden = 0;
  for (const SweepCase& c : firstValidCases(scenarios, variations, 20)) {
    const RunSummary s = run("cluttered-low-box", c.overrides);
    success += sweepSuccess(s);
    touched += s.truth->collision_ticks > 0;
    hidden += s.truth->occluded_ticks > 0;
    if (!sweepSuccess(s)) std::printf("  failed: %s\n", reproduceCommand(c, "qp-fsm").c_str());
    std::vector<std::string> o = c.overrides;
    o.push_back("controller.mode=qp-no-occlusion");
    unprotected_hidden += run("cluttered-low-box", paper(o, kClutteredPaperPath)).truth->occluded_ticks > 0;
  }
  EXPECT_EQ(touched, 0);
  // Measured with the defaults: 13 of 20 at issue 27, one with the goal hidden for 22 s; 14 of 20 and none
  // hidden with issue 28's release and the collision rows' cut; 16 of 20 with the slide's way kept
  // (collision_slide_keep). The others stall short of the goal, the tool held off the boxes. One of those
  // is hidden for 0.9 s at the end of the run: held off a box, the tool drifts out of the grasp zone with
  // the gripper over the goal, and the goal is hidden from the tick the TCP is 6 cm from it (the controller's
  // noisy, delayed measure of that distance switches the link rows on 0.3 s later). Issue 27's target is
  // 98 %, never hidden.
  std::printf("cluttered variants: %d of 20 succeed, %d hidden, %d touched\n", success, hidden, touched);
  EXPECT_GE(success, 16) << "of 20";
  EXPECT_LE(hidden, 1);
  EXPECT_GE(unprotected_hidden, 5);
}

TEST(Sweep, VariationsParseWithTheirOperatorAndComponent) {
  const SweepVariation v = parseVariation("occluder.position.x+=-0.03:0.03");
  EXPECT_EQ(v.key, "occluder.position");
  EXPECT_EQ(v.component, 0);
  EXPECT_EQ(v.op, SweepVariation::Op::add);
  EXPECT_DOUBLE_EQ(v.lo, -0.03);
  EXPECT_DOUBLE_EQ(v.hi, 0.03);
  EXPECT_EQ(v.label(), "occluder.position.x+");
  EXPECT_EQ(parseVariation("occluder.size*=0.8:1.3").op, SweepVariation::Op::scale);
  EXPECT_EQ(parseVariation("vision.noise_px=0:3").op, SweepVariation::Op::set);
  EXPECT_THROW(parseVariation("vision.noise_px"), SettingsError);
  EXPECT_THROW(parseVariation("vision.noise_px=3"), SettingsError);
  EXPECT_THROW(parseVariation("vision.noise_px=2:1"), SettingsError);
}

/// The numbers of the last `key=...` among the overrides (the one that wins, as later ones do).
std::vector<double> overrideValues(const SweepCase& c, const std::string& key) {
  for (auto it = c.overrides.rbegin(); it != c.overrides.rend(); ++it)
    if (const std::string& o = *it; o.rfind(key + "=", 0) == 0) {
      std::vector<double> v;
      std::istringstream in(o.substr(key.size() + 1));
      for (double x; in >> x;)
        v.push_back(x);
      return v;
    }
  ADD_FAILURE() << "no override of " << key;
  return {};
}

TEST(Sweep, CasesAreDrawnInTheirRangesAndRebuiltFromTheirIndexAlone) {
  const std::vector<std::string> scenarios = {scenarioFile("reach-behind-low-box")};
  const std::vector<SweepVariation> vars = {parseVariation("occluder.position.x+=-0.03:0.03"),
                                            parseVariation("occluder.size*=2:2"),
                                            parseVariation("vision.noise_px=1:3")};
  for (int i = 0; i < 50; ++i) {
    const SweepCase c = makeSweepCase(i, scenarios, vars, 7);
    const auto p = overrideValues(c, "occluder.position"), size = overrideValues(c, "occluder.size"),
               noise = overrideValues(c, "vision.noise_px");
    ASSERT_EQ(p.size(), 3u);
    EXPECT_GE(p[0], 0.44 - 0.03 - 1e-9);
    EXPECT_LE(p[0], 0.44 + 0.03 + 1e-9);
    EXPECT_DOUBLE_EQ(p[1], 0.19);  // other components untouched
    ASSERT_EQ(size.size(), 3u);
    EXPECT_NEAR(size[0], 0.10, 1e-9);
    EXPECT_NEAR(size[2], 0.24, 1e-9);  // one factor for every component
    ASSERT_EQ(noise.size(), 1u);
    EXPECT_TRUE(noise[0] >= 1 && noise[0] <= 3) << noise[0];
    EXPECT_EQ(c.overrides, makeSweepCase(i, scenarios, vars, 7).overrides);  // index alone rebuilds it
    if (i > 0) {
      EXPECT_NE(c.overrides, makeSweepCase(i - 1, scenarios, vars, 7).overrides);
    }
  }
  EXPECT_THROW(makeSweepCase(0, scenarios, {parseVariation("occluder.colour=0:1")}, 1), SettingsError);
  // An offset applies to a value set for every case, which comes first among the overrides.
  const SweepCase moved = makeSweepCase(3, scenarios, {parseVariation("occluder.position.x+=0.01:0.01")}, 7,
                                        {"occluder.position=0.50 0.19 0.06"});
  EXPECT_EQ(moved.overrides.front(), "occluder.position=0.50 0.19 0.06");
  EXPECT_NEAR(overrideValues(moved, "occluder.position")[0], 0.51, 1e-9);
  // BOX.height: size.z drawn, the bottom kept on the table (reach-behind-low-box's box: 0.12 tall at 0.06).
  const SweepCase tall = makeSweepCase(0, scenarios, {parseVariation("occluder.height=0.2:0.3")}, 7);
  const std::vector<double> size = overrideValues(tall, "occluder.size"),
                            position = overrideValues(tall, "occluder.position");
  ASSERT_EQ(size.size(), 3u);
  ASSERT_EQ(position.size(), 3u);
  EXPECT_GE(size[2], 0.2);
  EXPECT_LE(size[2], 0.3);
  EXPECT_NEAR(position[2], 0.5 * size[2], 1e-6);  // overrides are written to 6 digits
  EXPECT_NEAR(size[0], 0.05, 1e-6);               // the other sizes as they were
  EXPECT_THROW(makeSweepCase(0, scenarios, {parseVariation("goal.height.x=0.1:0.2")}, 7), SettingsError);
}

TEST(Sweep, PhysicallyImpossibleScenesAreNamed) {
  for (const char* name : {"reach-behind-occluder", "reach-behind-low-box", "moving-occluder",
                           "moving-low-box", "noisy-features", "reach-clear"})
    EXPECT_EQ(physicallyImpossible(loadScenario(scenarioFile(name), {}), 0.01), "") << name;
  // The first waypoint inside the box.
  EXPECT_EQ(
      physicallyImpossible(
          loadScenario(scenarioFile("reach-behind-low-box"), {"occluder.position=0.40 0.23 0.06"}), 0.01),
      "operator path through the occluder");
  // The moving box driven through the goal, at rest well away from the operator's path before and after:
  // solid objects, so the scenario itself is refused (WorldError), naming both and the time.
  try {
    loadScenario(scenarioFile("moving-low-box"),
                 {"occluder.position=0.50 0.10 0.06", "occluder.velocity=-0.2 0 0", "occluder.move_start=1",
                  "occluder.move_stop=2"});
    ADD_FAILURE() << "a box driven through the goal was accepted";
  } catch (const WorldError& e) {
    EXPECT_NE(std::string(e.what()).find("[goal] and [occluder] pass through each other at t = 1.28 s"),
              std::string::npos)
        << e.what();
  }
  try {
    loadScenario(scenarioFile("reach-behind-low-box"), {"occluder.position=0.40 0.12 0.06"});
    ADD_FAILURE() << "a box inside the goal was accepted";
  } catch (const WorldError& e) {
    EXPECT_NE(std::string(e.what()).find("[goal] and [occluder] interpenetrate at the start"),
              std::string::npos)
        << e.what();
  }
  // A box where the tool arm's fingers stand at the start.
  EXPECT_EQ(physicallyImpossible(
                loadScenario(scenarioFile("reach-behind-low-box"), {"occluder.position=0.5268 0.2473 0.0896",
                                                                    "occluder.size=0.0591 0.0549 0.1792"}),
                0.0),
            "tool_arm.fingers inside occluder at the start");
  // With the collision constraint on, the hand cannot come within the goal's tolerance of a goal with a box
  // 1.2 cm from it (the gripper's radius and d_s are 4.3 cm), nor within reach of the paper's first waypoint
  // (1.5 cm from the shipped box) unless the operator gives that waypoint up.
  EXPECT_EQ(physicallyImpossible(
                loadScenario(scenarioFile("reach-behind-low-box"),
                             {"occluder.position=0.452 0.10 0.06", "occluder.size=0.04 0.04 0.12"}),
                0.01),
            "the hand cannot reach the goal clear of occluder");
  const std::string paper_path = "operator.waypoints=0.40 0.23 0.05; 0.40 0.10 0.045";
  EXPECT_EQ(physicallyImpossible(loadScenario(scenarioFile("reach-behind-low-box"), {paper_path}), 0.01),
            "the hand cannot reach waypoint 1 clear of occluder");
  EXPECT_EQ(
      physicallyImpossible(
          loadScenario(scenarioFile("reach-behind-low-box"), {paper_path, "operator.give_up_s=3"}), 0.01),
      "");
  EXPECT_EQ(
      physicallyImpossible(
          loadScenario(scenarioFile("reach-behind-low-box"), {paper_path, "controller.collision=off"}), 0.01),
      "");
  // The path through a box: set aside by the clear rule, required by the crossing rule.
  const Scenario through = loadScenario(scenarioFile("reach-through-box"), {});
  EXPECT_EQ(physicallyImpossible(through, 0.005, OperatorPath::crossing), "");
  EXPECT_EQ(physicallyImpossible(through, 0.005, OperatorPath::clear), "operator path through the occluder");
  EXPECT_EQ(
      physicallyImpossible(loadScenario(scenarioFile("reach-clear"), {}), 0.005, OperatorPath::crossing),
      "operator path clear of every object");
  // Between the camera and the goal from the start.
  EXPECT_EQ(
      physicallyImpossible(loadScenario(scenarioFile("reach-clear"),
                                        {"occluder.position=0.43 0.07 0.25", "occluder.size=0.04 0.04 0.04"}),
                           0.0),
      "hidden at the start");
}

// extra_boxes names the boxes it draws, and extra-clearance holds them (not the scene's own box) further from
// the operator's path and the goal, as issue 28's family asks (3 cm; data/sweeps/scattered-boxes.ini).
TEST(Sweep, ExtraBoxesKeepTheirOwnClearanceFromThePathAndTheGoal) {
  const std::vector<std::string> scenarios = {scenarioFile("reach-behind-low-box")};
  const SweepCase drawn = makeSweepCase(0, scenarios, {parseVariation("extra_boxes=3:3")}, 7);
  EXPECT_EQ(drawn.extra_boxes, (std::vector<std::string>{"occluder2", "occluder3", "occluder4"}));
  EXPECT_EQ(overrideValues(drawn, "occluder4.size").size(), 3u);
  // A box 2 cm beside the goal (whose side is at x = 0.38).
  SweepCase beside;
  beside.scenario_file = scenarioFile("reach-behind-low-box");
  beside.overrides = {"occluder2.position=0.34 0.10 0.04", "occluder2.size=0.04 0.04 0.08"};
  beside.extra_boxes = {"occluder2"};
  EXPECT_EQ(caseImpossible(beside, {0.01, -1.0}), "");
  EXPECT_EQ(caseImpossible(beside, {0.01, 0.015}), "");
  EXPECT_EQ(caseImpossible(beside, {0.01, 0.03}), "occluder2 through the goal");
  // The scene's own box, 2.5 cm from the path, keeps the family's clearance.
  beside.overrides.clear();
  beside.extra_boxes.clear();
  EXPECT_EQ(caseImpossible(beside, {0.01, 0.03}), "");
  EXPECT_EQ(caseImpossible(beside, {0.03, 0.03}), "operator path through the occluder");
}

// The world's line-of-sight test (a convex polyhedron from the .cao model) against the analytic one for a
// box.
TEST(Scenario, ObjectLineOfSightMatchesTheBoxSlabTest) {
  const Scenario sc = loadScenario(scenarioFile("reach-clear"), {});
  const SimBox& box = sc.occluders.at(0);
  const Eigen::Vector3d lo = box.position - 0.5 * box.size, hi = box.position + 0.5 * box.size;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  int blocked = 0;
  for (int n = 0; n < 2000; ++n) {
    const Eigen::Vector3d a = box.position + Eigen::Vector3d(u(rng), u(rng), u(rng)) * 2;
    const Eigen::Vector3d b = box.position + Eigen::Vector3d(u(rng), u(rng), u(rng)) * 2;
    // Slab test on the segment a -> b (excluding its end b).
    double s0 = 0, s1 = 1;
    bool hit = true;
    for (int i = 0; i < 3 && hit; ++i) {
      const double d = b[i] - a[i];
      if (std::abs(d) < 1e-15) {
        hit = a[i] >= lo[i] && a[i] <= hi[i];
        continue;
      }
      double t0 = (lo[i] - a[i]) / d, t1 = (hi[i] - a[i]) / d;
      if (t0 > t1) std::swap(t0, t1);
      s0 = std::max(s0, t0);
      s1 = std::min(s1, t1);
      hit = s0 <= s1;
    }
    hit = hit && s0 < 1.0 - 1e-9;
    EXPECT_EQ(box.blocks(a, b, 0.0), hit) << n;
    blocked += hit;
  }
  EXPECT_GT(blocked, 200);
  EXPECT_LT(blocked, 1800);
}

TEST(Scenario, BadValuesNameFileKeyAndValue) {
  try {
    loadScenario(scenarioFile("reach-clear"), {"occluder.model=/nonexistent/box.cao"});
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/box.cao: cannot open"), std::string::npos) << e.what();
  }
  try {
    loadScenario(scenarioFile("reach-clear"), {"operator.speed=fast"});
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("--set: operator.speed = 'fast': 'fast' is not a number"),
              std::string::npos)
        << e.what();
  }
  try {
    loadScenario(scenarioFile("reach-clear"), {"controller.mode=pid"});
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "controller.mode = 'pid': expected one of qp-fsm | qp-no-occlusion | ibvs"),
              std::string::npos)
        << e.what();
  }
  try {
    loadScenario(scenarioFile("reach-clear"),
                 {"controller.grasp_zone=0.04", "controller.grasp_zone_margin=0.05"});
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(
        std::string(e.what()).find(
            "controller.grasp_zone_margin = '0.05': 0.05 m is more than controller.grasp_zone (0.04 m)"),
        std::string::npos)
        << e.what();
  }
  try {
    loadScenario(scenarioFile("reach-clear"),
                 {"controller.roll_undefined_within=0.2", "controller.roll_defined_beyond=0.1"});
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("controller.roll_defined_beyond = '0.1': 0.1 rad must be more than "
                                         "controller.roll_undefined_within (0.2 rad)"),
              std::string::npos)
        << e.what();
  }
  try {
    loadScenario(scenarioFile("reach-clear"), {"controller.collision_camera_object_clearance=0.2"});
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(
        std::string(e.what()).find("controller.collision_camera_object_clearance = '0.2': 0.2 m must be "
                                   "less than controller.collision_influence (0.08 m)"),
        std::string::npos)
        << e.what();
  }
  try {
    loadScenario(scenarioFile("reach-clear"), {"occluder.colour=red"});
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'occluder.colour'"), std::string::npos) << e.what();
  }
  try {
    loadScenario(scenarioFile("reach-clear"), {"goal.size=0.04 0 0.04"});
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("goal.size = '0.04 0 0.04': every size must be positive"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(loadScenario("/nonexistent/scenario.ini", {}), std::exception);
}

}  // namespace
}  // namespace clearview::app

namespace clearview::app {
namespace {

// --- 3D safety (issue 16, docs/collision.md) ---------------------------------------------------------------

/// Issue 16's repro as a shipped scenario: the box on the operator's path. With the constraint the tool is
/// held off it and taken around it to the goal; without, it is driven into the box.
TEST(ReachThroughBox, TheToolIsHeldOffTheBoxAndStillReachesTheGoal) {
  const RunSummary on = run("reach-through-box", {});
  EXPECT_TRUE(on.truth->goal_reached);
  EXPECT_EQ(on.truth->occluded_ticks, 0);
  EXPECT_EQ(on.truth->collision_ticks, 0) << on.truth->collision_ticks_by_pair.size();
  EXPECT_GT(on.truth->sliding_ticks, 100);  // the operator was held off the box (and told)
  EXPECT_GE(on.truth->min_object_distance_m, CollisionConfig().security - 2e-3);
  const RunSummary off = run("reach-through-box", {"controller.collision=off"});
  EXPECT_GT(off.truth->collision_ticks, 1000);
  ASSERT_TRUE(off.truth->collision_ticks_by_pair.count("tool_arm.fingers-occluder"));
  EXPECT_GT(off.truth->collision_ticks_by_pair.at("tool_arm.fingers-occluder"), 1000);
  EXPECT_EQ(off.truth->sliding_ticks, 0);
}

/// Two cases of data/sweeps/through-objects.ini found before issue 27, with S_A's references jumping
/// (reference_rate=0) as when they were found: a fast camera swing into the tool arm (seed 480531: the
/// arms ran 2.8 cm into each other before the braking reach) and the arms parting with the image tasks
/// coming back at once (seed 600570: 1.5 cm into each other before the release's recovery). With the whole
/// body guarded neither brings the arms together any more (the mechanisms are pinned by
/// CollisionRows.AFastSwingGetsItsRowsInTime and CollisionRelease.TheImageTasksComeBackGentlyAsTheArmsPart);
/// here both stay untouched and the arms d_s apart.
TEST(ReachThroughBox, TheSwingAndThePartingCasesStayUntouched) {
  const std::vector<std::vector<std::string>> cases = {
      {"operator.give_up_s=3", "controller.reference_rate=0", "occluder.position=0.408971 0.17748 0.06",
       "occluder.size=0.0557849 0.0557849 0.133884", "operator.speed=0.0287344", "vision.latency_ms=35.6574",
       "vision.noise_px=0.904683", "seed=480531"},
      {"operator.give_up_s=3", "controller.reference_rate=0", "occluder.position=0.396065 0.1999 0.06",
       "occluder.size=0.0413023 0.0413023 0.0991256", "operator.speed=0.0395568", "vision.latency_ms=55.2336",
       "vision.noise_px=1.89141", "seed=600570"}};
  for (const auto& sets : cases) {
    const RunSummary s = run("reach-through-box", sets);
    EXPECT_EQ(s.truth->collision_ticks, 0) << sets.back();
    EXPECT_GE(s.truth->min_arm_distance_m, CollisionConfig().security - 2e-3) << sets.back();
  }
}

/// The largest roll error (|roll - reference|, wrapped) over the S_A and S_C ticks of log.csv in `dir` where
/// the roll is defined (the optical axis at least `defined_beyond` from the vertical), and the smallest
/// angle of the axis from the vertical in those states.
std::pair<double, double> rollErrorAndAxisFromVertical(const std::string& dir, double defined_beyond) {
  const LogTable log(dir);
  const long state = log.column("state"), roll = log.column("camera_roll"),
             ref = log.column("roll_reference"), axis = log.column("axis_from_vertical");
  double worst = 0.0, nearest = M_PI;
  for (const auto& cells : log.rows) {
    if (cells[state] != "A" && cells[state] != "C") continue;
    const double a = std::stod(cells[axis]);
    nearest = std::min(nearest, a);
    if (a > defined_beyond)
      worst =
          std::max(worst, std::abs(std::remainder(std::stod(cells[roll]) - std::stod(cells[ref]), 2 * M_PI)));
  }
  return {worst, nearest};
}

/// data/sweeps/through-objects.ini, seed 1, case 118 (docs/fsm.md, "The roll near the vertical"): back in S_A
/// after S_O the camera arm tilts its optical axis through the vertical, where the roll (the base's up axis
/// seen in the image) is undefined and flips by pi. Held to its reference through the flip, the roll task
/// swung the camera arm back by that half turn at 4 rad/s, and its wrist roll hit the torso (51 ticks).
/// Faded near the vertical and re-seated there, the roll stays within 0.2 rad of the reference it comes out
/// with and nothing touches.
TEST(ReachThroughBox, TheCameraKeepsTheRollItComesOutOfTheVerticalWith) {
  const std::vector<std::string> scene = {"operator.give_up_s=3",
                                          "occluder.position=0.427015 0.198265 0.06",
                                          "occluder.size=0.0519957 0.0519957 0.12479",
                                          "operator.speed=0.0543554",
                                          "vision.latency_ms=10.0584",
                                          "vision.noise_px=0.0224632",
                                          "seed=965997"};
  const double beyond = ControllerConfig().roll_defined_beyond;
  std::string dir;
  const RunSummary s = run("reach-through-box", scene, false, &dir);
  EXPECT_TRUE(s.success());  // reached, never hidden, untouched, within the limits
  EXPECT_EQ(s.truth->camera_link_contact_ticks, 0);
  // One tick relaxes the protected rows (the goal's FoV and occlusion rows, 12.49 s): the camera arm still
  // passes the vertical at up to 2.9 rad/s, closing in on the goal 5 times as fast as the tool as S_A holds
  // both image points (docs/fsm.md, open work).
  EXPECT_LE(s.control.qp_failures, 1);
  // summary.json's largest camera speed is that pass, as the camera's positions in log.csv give it: central
  // differences over 4 ticks (16 ms), the log's 0.1 mm rounding then worth about 2 % of the speed.
  {
    const LogTable log(dir);
    const long t = log.column("t"), x = log.column("camera_x");
    double fastest = 0.0, at = -1.0;
    for (size_t i = 2; i + 2 < log.rows.size(); ++i) {
      Eigen::Vector3d step;
      for (int k = 0; k < 3; ++k)
        step[k] = std::stod(log.rows[i + 2][x + k]) - std::stod(log.rows[i - 2][x + k]);
      const double v = step.norm() / (std::stod(log.rows[i + 2][t]) - std::stod(log.rows[i - 2][t]));
      if (v > fastest) std::tie(fastest, at) = std::make_pair(v, std::stod(log.rows[i][t]));
    }
    EXPECT_NEAR(s.truth->max_camera_speed_mps, fastest, 0.05 * fastest);
    EXPECT_NEAR(s.truth->max_camera_speed_at_s, at, 0.1);
    EXPECT_GT(s.truth->max_camera_speed_mps, 0.3);  // S_A closing in (docs/fsm.md): open work
  }
  const auto [error, nearest] = rollErrorAndAxisFromVertical(dir, beyond);
  EXPECT_LT(nearest, ControllerConfig().roll_undefined_within) << "the case no longer passes the vertical";
  EXPECT_LT(error, 0.2);
  // The controller before 2026-12-25 (rollHeld: the roll held everywhere but at the vertical itself): the
  // half-turn swing and the collision come back. (With the roll held alone and the day's other changes,
  // the swing comes back but the arms no longer touch: 113 ticks of QP fallback.)
  const RunSummary held = run("reach-through-box", rollHeld(scene), false, &dir);
  EXPECT_GT(held.truth->collision_ticks, 0);
  EXPECT_GT(rollErrorAndAxisFromVertical(dir, beyond).first, 2.5);
}

/// Case 8 of data/sweeps/through-objects.ini (seed 1): at the goal the camera stood beside the tool arm,
/// its wrist partly within 5 cm of the lens. The crossings of the wrist's box with the near plane were given
/// the motion of their segments' front corners, the robust rows were written for an outline that moved
/// otherwise, and the wrist hid the TCP for 765 ticks. With their own motion (nearPlaneCrossingMotion,
/// Features.NearPlaneCrossingsOfLinkBoxesAndObjectsMatchFiniteDifferences) nothing is hidden.
TEST(ReachThroughBox, TheWristBesideTheLensDoesNotHideTheTool) {
  const RunSummary s =
      run("reach-through-box", {"operator.give_up_s=3", "occluder.position=0.410997 0.179782 0.06",
                                "occluder.size=0.0411579 0.0411579 0.0987789", "operator.speed=0.0366282",
                                "vision.latency_ms=58.483", "vision.noise_px=1.64683", "seed=851884"});
  EXPECT_EQ(s.truth->occluded_ticks_by_object.at("tool_arm.wrist"), 0);
  EXPECT_EQ(s.truth->occluded_ticks, 0);
  EXPECT_EQ(s.truth->collision_ticks, 0);
  EXPECT_TRUE(s.success());
  // (Not camera_link_contact_ticks: the wrist's box comes within the referee's 5 cm of the lens here,
  // before this change and after, while the capsules keep camera_clearance; see docs/collision.md.)
}

/// Case 20 of data/sweeps/through-objects.ini (seed 1) with the camera kept 6 cm from the tool arm
/// (collision_camera_clearance=0.06, where it was found): after the goal, the TCP stood on the grasp
/// zone's edge (6.00 cm from the goal). By the controller's estimate it was inside, the links were let over
/// the goal, and by the truth it was outside: the wrist hid the goal for 282 ticks. The controller lets
/// the links over the goal only grasp_zone_margin (5 mm) inside the zone: nothing hidden, the run the
/// same up to there (the goal reached at the same time).
TEST(ReachThroughBox, TheLinksComeOverTheGoalOnlyWellInsideTheGraspZone) {
  // The stall excused while the tool slides and the operator moving on from waypoints held within 1 cm, as
  // when the case was found. With the stall judged along the surfaces (the default) the release comes at
  // 7.4 s, the released camera arm swings at its joints' speed limits into the 6 cm clearance's rows (80
  // ticks of QP fallback) and the wrist hides the goal for 120 ticks: a released camera arm that keeps its
  // pace is open work (issue 28). With the operator's 1.5 cm the wrist no longer comes over the goal.
  // And the image release measured from collision_security, as then: measured from the 6 cm clearance, the
  // camera arm, stopped 3 cm inside it, is parted from the tool arm by moving the tool arm (the image tasks
  // released hold it no more), 6 cm off the goal at up to 9 cm/s with the operator still (docs/collision.md).
  const std::vector<std::string> scene_found = {"controller.collision_camera_clearance=0.06",
                                                "controller.collision_release_from=distance",
                                                "controller.stall_release_sliding=off",
                                                "operator.held_reach=0.01",
                                                "operator.give_up_s=3",
                                                "occluder.position=0.427857 0.175966 0.06",
                                                "occluder.size=0.0493555 0.0493555 0.118453",
                                                "operator.speed=0.0555495",
                                                "vision.latency_ms=23.4303",
                                                "vision.noise_px=0.576247",
                                                "seed=469708"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  const RunSummary s = run("reach-through-box", scene);
  expectSafeSuccess(s);
  const std::vector<std::string> edge = plus(scene, "controller.grasp_zone_margin=0");
  const RunSummary on_the_edge = run("reach-through-box", edge);
  EXPECT_GT(on_the_edge.truth->occluded_ticks_by_object.at("tool_arm.wrist"), 100);
  EXPECT_NEAR(on_the_edge.truth->time_to_goal_s, s.truth->time_to_goal_s, 1e-9);
  EXPECT_TRUE(run("reach-through-box", scene_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// The fastest the TCP moved against the operator's command while the operator pushed (m/s, negative:
/// against; camera frame, log.csv's master_v and tcp_v).
double worstAgainstTheOperator(const std::string& dir) {
  const LogTable log(dir);
  const long m0 = log.column("master_vx"), t0 = log.column("tcp_vx");
  double worst = 0.0;
  for (const auto& cells : log.rows) {
    Eigen::Vector3d m, v;
    for (int i = 0; i < 3; ++i) {
      m[i] = std::stod(cells[m0 + i]);
      v[i] = std::stod(cells[t0 + i]);
    }
    if (m.norm() > 0.01) worst = std::min(worst, v.dot(m.normalized()));
  }
  return worst;
}

/// Case 14 of data/sweeps/through-objects.ini (seed 1), where this was found: back in S_A after S_O, the
/// tool's projection lay 200 px from S_S's reference; with the reference jumping there, the tool task (20
/// times the master tracking) drove the tool arm against the operator at 0.13 m/s and swung the camera down
/// 25 cm, the arms pressed together and the goal was not reached (786 ticks hidden). With the references
/// shaped (reference_rate, docs/fsm.md) the tool follows the operator and the goal is reached unhidden.
/// Since the near-plane crossings move as they should (nearPlaneCrossingMotion) case 14's ablation reaches
/// the goal; case 38 shows the same pull (0.18 m/s against the operator, the goal not reached).
TEST(ReachThroughBox, BackFromSOTheImageReferencesDoNotPullTheToolAgainstTheOperator) {
  const std::vector<std::string> back_found = {"operator.give_up_s=3",
                                               "occluder.position=0.423944 0.192865 0.06",
                                               "occluder.size=0.0529017 0.0529017 0.126964",
                                               "operator.speed=0.0512319",
                                               "vision.latency_ms=22.4627",
                                               "vision.noise_px=0.782804",
                                               "seed=656409"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> back = rollHeld(back_found);
  std::string dir;
  const RunSummary shaped = run("reach-through-box", back, false, &dir);
  EXPECT_TRUE(shaped.truth->goal_reached);
  EXPECT_EQ(shaped.truth->occluded_ticks, 0);
  EXPECT_EQ(shaped.truth->collision_ticks, 0);
  EXPECT_GT(worstAgainstTheOperator(dir), -0.03);
  std::vector<std::string> jump = plus(back, "controller.reference_rate=0");
  // The slide's way chosen afresh each tick, as then: with the way kept, the tool gets round the box before
  // the jump's pull and the ablation alone no longer shows it.
  jump.push_back("controller.collision_slide_keep=0");
  jump.push_back("controller.collision_slide_camera=on");  // and the way judged against the camera arm
  // and the stall excused while the tool slides: judged along the surfaces the tool slides on (the
  // default), the operator's release lets the tool go and the ablation no longer shows the pull.
  jump.push_back("controller.stall_release_sliding=off");
  // And the image release measured from collision_security, as then: released to 0 at the camera's
  // clearance, the jump's pull no longer holds the tool from the goal.
  jump.push_back("controller.collision_release_from=distance");
  const RunSummary jumped = run("reach-through-box", jump, false, &dir);
  EXPECT_FALSE(jumped.truth->goal_reached);
  EXPECT_LT(worstAgainstTheOperator(dir), -0.1);
  EXPECT_TRUE(run("reach-through-box", back_found).success())
      << "with the roll faded near the vertical (the default)";
}

TEST(ArmsClose, TheArmsStayApartAndTheGoalIsReached) {
  const RunSummary s = run("arms-close", {});
  EXPECT_TRUE(s.truth->goal_reached);
  EXPECT_EQ(s.truth->occluded_ticks, 0);
  EXPECT_EQ(s.truth->collision_ticks, 0);
  EXPECT_GE(s.truth->min_arm_distance_m, CollisionConfig().security - 2e-3);
}

/// Issue 27's tall box between the camera and the operator's path (the issue's reproduction, with the
/// scenario's original waypoints): the camera passes the box's top, which leaves the image and goes behind
/// the camera. The constraint keeps the whole box (its pose's solid), so nothing touches it, and wherever
/// the true distance is under 5 cm the constraint's own distance (log.csv) is within 5 mm of it. With the
/// hull of the points in view the wrist went 1.8 cm into the box while the constraint read 3.85 cm.
TEST(Collision, ATallBoxBetweenTheCameraAndThePathIsRememberedWhole) {
  std::string dir;
  const RunSummary s =
      run("reach-behind-low-box",
          {"occluder.position=0.44697 0.19656 0.11974", "occluder.size=0.03995 0.03429 0.23948",
           "operator.speed=0.0547", "vision.noise_px=1.66", "vision.latency_ms=56", "seed=416850",
           "operator.give_up_s=3", "operator.waypoints=0.40 0.23 0.05; 0.40 0.10 0.045"},
          false, &dir);
  EXPECT_EQ(s.truth->collision_ticks, 0);
  const LogTable log(dir);
  const long truth = log.column("true_min_distance"), own = log.column("min_object_distance");
  long near = 0;
  double worst = 0.0;
  for (const auto& cells : log.rows) {
    const double t = std::stod(cells[truth]), c = std::stod(cells[own]);
    if (!(t < 0.05)) continue;
    ++near;
    ASSERT_GE(c, 0.0) << "t = " << cells[0] << ": no constraint distance where the true one is " << t;
    worst = std::max(worst, std::abs(c - t));
  }
  EXPECT_GT(near, 1000);  // the run does pass close to the box
  EXPECT_LT(worst, 0.005);
}

/// The lens guard (collision_camera_object_clearance): the occlusion rows see an object only beyond the
/// outline's near plane, 5 cm in front of the lens. data/sweeps/scattered-boxes.ini seed 1 case 191 (with the
/// stall judged on the operator's command): after the goal the camera stood 3 cm above a 17 cm box beside
/// it, and the box's top edge, nearer than the near plane, hid the goal for 54 ticks while the rows' margin
/// read 76 px. With the camera's housing kept 4 cm from the objects the run is a safe success.
TEST(Collision, TheCameraKeepsObjectsBeyondTheOutlinesNearPlane) {
  const std::vector<std::string> scene = {"operator.speed=0.0543585",
                                          "vision.latency_ms=33.8514",
                                          "vision.noise_px=1.06979",
                                          "occluder2.position=0.545434 -0.0491518 0.0794451",
                                          "occluder2.size=0.0510873 0.0578095 0.15889",
                                          "occluder3.position=0.379297 0.0278831 0.0834467",
                                          "occluder3.size=0.0511383 0.0305362 0.166893",
                                          "occluder4.position=0.269588 0.0768784 0.0311222",
                                          "occluder4.size=0.0451045 0.0506819 0.0622443",
                                          "occluder5.position=0.525003 0.342486 0.0762992",
                                          "occluder5.size=0.0528715 0.0382379 0.152598",
                                          "seed=670022"};
  const RunSummary unguarded =
      run("reach-behind-low-box", plus(scene, "controller.collision_camera_object_clearance=0.015"));
  EXPECT_GT(unguarded.truth->occluded_ticks_by_object.at("occluder3"), 20);
  EXPECT_EQ(unguarded.truth->collision_ticks, 0);
  const RunSummary s = run("reach-behind-low-box", scene);
  expectSafeSuccess(s);
}

/// Issue 27's criterion: every shipped scenario with no option set, in qp-fsm and qp-no-occlusion: nothing
/// of the robot touches anything, the camera is never within 5 cm of a tool-arm link box, the arms stay at
/// least 1 cm apart; qp-fsm reaches the goal unhidden in each.
TEST(Collision, EveryShippedScenarioWithTheDefaultsIsUntouched) {
  for (const char* name : {"reach-behind-occluder", "reach-behind-low-box", "moving-occluder",
                           "moving-low-box", "noisy-features", "reach-clear", "tool-arm-crossing",
                           "reach-through-box", "arms-close", "cluttered-table", "cluttered-low-box"})
    for (const char* mode : {"controller.mode=qp-fsm", "controller.mode=qp-no-occlusion"}) {
      const RunSummary s = run(name, {mode});
      EXPECT_EQ(s.truth->collision_ticks, 0) << name << " " << mode;
      EXPECT_EQ(s.truth->camera_link_contact_ticks, 0) << name << " " << mode;
      EXPECT_GE(s.truth->min_arm_distance_m, 0.01) << name << " " << mode;
      if (std::string(mode) == "controller.mode=qp-fsm") {
        EXPECT_TRUE(s.truth->goal_reached) << name;
        EXPECT_EQ(s.truth->occluded_ticks, 0) << name;
      }
    }
}

}  // namespace
}  // namespace clearview::app

namespace clearview::app {
namespace {

/// Issue 28: tool-arm-crossing's operator commanded 4 cm/s for 12 s while the tool moved at 1-4 mm/s (the
/// tool at the FoV's depth limit, S_A pinning its projection at 20 times master tracking's weight). With
/// the operator's release the pinned image tasks give way after stall_window; without it (a stall window
/// longer than the run) the old stall comes back, which shows the figure can fail.
TEST(Liveness, TheToolArmCrossingOperatorIsNotLeftWaiting) {
  const RunSummary s = run("tool-arm-crossing", {});
  expectSafeSuccess(s);
  EXPECT_LE(s.control.longest_stall_s, 1.0);
  const RunSummary unreleased = run("tool-arm-crossing", {"controller.stall_window=60"});
  EXPECT_GT(unreleased.control.longest_stall_s, 5.0);
}

/// S_O gives way when it cannot make progress (controller.occlusion_yield=on; off by default, docs/fsm.md):
/// with an exit clearance no path can reach, S_O held the operator's tool for the rest of the run. Yielding,
/// it hands back within its bound, the occlusion constraint keeps everything in view, and the goal is
/// reached.
TEST(Liveness, SOYieldsWhenItsExitCannotBeReached) {
  const RunSummary s =
      run("reach-through-box", {"controller.occlusion_yield=on", "controller.occlusion_exit_clearance=5000"});
  expectSafeSuccess(s);
  EXPECT_GE(s.control.occlusion_yields, 1);
  EXPECT_LE(s.control.time_in_state_s.at("O"), 4.0 + 0.01);  // occlusion_max_s
  EXPECT_NE(s.control.final_state, "O");
}

/// Why S_O's yield is off by default (docs/fsm.md): a case of the cluttered family
/// (data/sweeps/cluttered.ini, seed 1, case 24). S_O cannot reach its exit (a box stands beside the goal);
/// yielding, it hands back to S_A, whose image tasks then pin the tool while it slides round a box: held off
/// a surface, the stall is excused and the operator's release never comes, so the goal is never reached.
/// Judging the stall while sliding in the state S_O yielded to (stall_release_sliding=after-yield) releases
/// the tool, which goes round and reaches the goal untouched.
TEST(Liveness, AYieldedApproachHoldsTheSlidingToolUnlessTheStallIsJudged) {
  const std::vector<std::string> scene_found = {
      "occluder.position=0.429674 0.200058 0.06", "occluder.size=0.0571712 0.0571712 0.137211",
      "occluder2.position=0.328437 0.197829 0.04", "occluder2.size=0.0418617 0.0627925 0.0837234",
      "occluder3.position=0.461945 0.129837 0.035", "occluder3.size=0.0376404 0.0376404 0.0878277",
      "occluder4.position=0.28 0.0333544 0.05", "occluder4.size=0.0596155 0.0596155 0.119231",
      "occluder4.velocity=0.0284793 0 0", "operator.speed=0.0533151", "vision.latency_ms=36.2932",
      "vision.noise_px=0.325978", "seed=541621", "controller.occlusion_yield=on",
      // The hand's orientation held as when the case was found:
      // released, after the yield 47 ticks of QP fallback.
      "controller.orientation_release_floor=1"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  // The slide going round the object pushed into fastest, as when the case was found (the one blocking the
  // push most frees it too).
  // And the image release measured from collision_security, as then: released to 0 at the camera's
  // clearance, the image tasks no longer hold the tool and the ablation reaches the goal.
  const std::vector<std::string> excused = plus(plus(plus(scene, "controller.stall_release_sliding=off"),
                                                     "controller.collision_slide_blocking=fastest"),
                                                "controller.collision_release_from=distance");
  const RunSummary held = run("cluttered-low-box", excused);
  EXPECT_GE(held.control.occlusion_yields, 1);
  EXPECT_FALSE(held.truth->goal_reached);
  EXPECT_GT(held.truth->sliding_ticks, 5000);  // of 7500: held off the boxes for most of the run
  // Judged in the state S_O yielded to: released, the tool goes round and the goal is reached untouched.
  const std::vector<std::string> after_yield = plus(scene, "controller.stall_release_sliding=after-yield");
  const RunSummary s = run("cluttered-low-box", after_yield);
  expectSafeSuccess(s);
  EXPECT_GE(s.control.occlusion_yields, 1);
  EXPECT_NE(s.control.final_state, "O");
  // Judged in every state: the goal is reached too. (Before the near-plane crossings moved as they should,
  // the tool passed within the camera housing's clearance here, 238 ticks, one reason why that is not the
  // default, docs/fsm.md; now it does not.)
  std::vector<std::string> judged = plus(scene, "controller.stall_release_sliding=on");
  judged.push_back("controller.release_camera_hold=0");
  const RunSummary always = run("cluttered-low-box", judged);
  EXPECT_TRUE(always.truth->goal_reached);
  EXPECT_EQ(always.truth->collision_ticks, 0);
  EXPECT_TRUE(run("cluttered-low-box", scene_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// data/sweeps/around-occluder.ini, seed 1, case 100: the tool reaches 6 mm from waypoint 1, its fingers held
/// at d_s from the box; the scripted operator that asked for its 4 mm reach tolerance steered there to the
/// end of the run (the family's main failure), the one that moves on from a waypoint the tool is held within
/// 1 cm of reaches the goal untouched.
TEST(Liveness, TheOperatorMovesOnFromAWaypointTheToolIsHeldNear) {
  const std::vector<std::string> scene = {"occluder.position=0.439334 0.209957 0.06",
                                          "occluder.size=0.0447397 0.0447397 0.107375",
                                          "operator.speed=0.0527857",
                                          "vision.latency_ms=15.466",
                                          "vision.noise_px=1.26459",
                                          "vision.rate_hz=21.6794",
                                          "seed=831441"};
  expectHeldOffWith("reach-behind-low-box", scene, {"operator.held_reach=0"}, 5000);
  const RunSummary s = run("reach-behind-low-box", scene);
  expectSafeSuccess(s);
  EXPECT_LT(s.truth->time_to_goal_s, 12.0);
}

/// data/sweeps/cluttered.ini, seed 1, case 2: the tool, held off two boxes at once, is free to move along
/// both (the operator's -y), but S_A's image task holds its image point where the camera arm, its joint 2
/// near its limit, can no longer follow it. Excused as "held off a surface", the stall never released the
/// image tasks and the tool stood still from 13 s to the end. Judged on the command's part along the
/// surfaces that hold the tool (stall_release_sliding=tangent, the default), the release comes, the tool
/// slides on and the goal is reached untouched and unhidden.
TEST(Liveness, AToolHeldOffTwoBoxesIsReleasedWhereTheyLetItMove) {
  const std::vector<std::string> scene_found = {"occluder.position=0.430165 0.171896 0.06",
                                                "occluder.size=0.0529215 0.0529215 0.127012",
                                                "occluder2.position=0.329927 0.172785 0.04",
                                                "occluder2.size=0.0453544 0.0680316 0.0907088",
                                                "occluder3.position=0.452886 0.0914693 0.035",
                                                "occluder3.size=0.030648 0.030648 0.071512",
                                                "occluder4.position=0.28 0.029647 0.05",
                                                "occluder4.size=0.0563287 0.0563287 0.112657",
                                                "occluder4.velocity=0.0231845 0 0",
                                                "operator.speed=0.0594261",
                                                "vision.latency_ms=71.3529",
                                                "vision.noise_px=0.97207",
                                                "seed=74746"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  // Excused, the hand's orientation held, and the slide going round the object pushed into fastest, as when
  // the case was found (the hand released, or the slide round the object blocking most, frees it too).
  expectHeldOffWith("cluttered-low-box", scene,
                    {"controller.stall_release_sliding=off", "controller.orientation_release_floor=1",
                     "controller.collision_slide_blocking=fastest"},
                    4000);
  expectSafeSuccess(run("cluttered-low-box", scene));
  EXPECT_TRUE(run("cluttered-low-box", scene_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// The case that showed why release_camera_hold (docs/fsm.md): a case of the cluttered family (seed 1, case
/// 109) with S_O's yield and the stall judged while sliding. Released, the camera arm was left to the roll
/// task and the rows: it swung at up to 4 rad/s, the FoV and arm-arm rows became infeasible together, and
/// the camera arm's gripper went 9 mm into the tool arm's wrist. Run with the operator it was found with
/// (operator.held_reach=0, who never moves on from a waypoint the tool is held near). Since the near-plane
/// crossings move as they should (nearPlaneCrossingMotion) the unbraked arm no longer collides, here or
/// anywhere in the family so configured (seeds 1 and 2, 317 valid cases, 0 runs with a collision): the
/// brake stays, and what is left to pin is that the case, braked, reaches the goal untouched.
TEST(Liveness, TheSwingingReleaseCaseReachesTheGoalUntouchedBraked) {
  const std::vector<std::string> scene = {"occluder.position=0.437333 0.200945 0.06",
                                          "occluder.size=0.0577715 0.0577715 0.138651",
                                          "occluder2.position=0.339186 0.191533 0.04",
                                          "occluder2.size=0.0427591 0.0641386 0.0855181",
                                          "occluder3.position=0.483765 0.129695 0.035",
                                          "occluder3.size=0.0338655 0.0338655 0.0790195",
                                          "occluder4.position=0.28 0.02596 0.05",
                                          "occluder4.size=0.0466106 0.0466106 0.0932213",
                                          "occluder4.velocity=0.0210876 0 0",
                                          "operator.speed=0.045653",
                                          "vision.latency_ms=36.2516",
                                          "vision.noise_px=1.91893",
                                          "seed=969816",
                                          "controller.occlusion_yield=on",
                                          "controller.stall_release_sliding=on",
                                          "operator.held_reach=0"};
  const std::vector<std::string> braked = plus(scene, "controller.release_camera_hold=0.01");
  const RunSummary s = run("cluttered-low-box", braked);
  EXPECT_TRUE(s.success());  // reached, never hidden, untouched, within the limits
  EXPECT_EQ(s.control.qp_failures, 0);
  EXPECT_NE(s.control.final_state, "O");
  // Not camera_link_contact_ticks: since the image release is measured from the camera's clearance
  // (2026-12-25), released to 0 there, the camera parks on its row beside the wrist: 322 ticks with the lens
  // within 5 cm of the wrist's box (0 before; docs/collision.md, "The camera gives way").
  EXPECT_LT(s.truth->camera_link_contact_ticks, 500);
  expectSafeSuccess(run("cluttered-low-box", plus(braked, "controller.collision_release_from=distance")));
}

/// A case of the cluttered family (data/sweeps/cluttered.ini, seed 1, case 3): the tool pushed into the
/// tall box at its corner, where the ways round either side are about as long. Chosen afresh each tick
/// (collision_slide_keep=0), the way flipped between them with the blocking capsule (gripper, fingers) and
/// the tool stood held off the box for the rest of the run; kept, it goes round and the goal is reached.
TEST(Slide, TheWayRoundIsKeptWhileTheToolGoesRound) {
  const std::vector<std::string> scene_found = {"occluder.position=0.427204 0.194086 0.06",
                                                "occluder.size=0.042526 0.042526 0.102062",
                                                "occluder2.position=0.311075 0.180018 0.04",
                                                "occluder2.size=0.0344955 0.0517433 0.068991",
                                                "occluder3.position=0.47965 0.116488 0.035",
                                                "occluder3.size=0.0313707 0.0313707 0.0731983",
                                                "occluder4.position=0.28 0.0276216 0.05",
                                                "occluder4.size=0.0418741 0.0418741 0.0837482",
                                                "occluder4.velocity=0.0262317 0 0",
                                                "operator.speed=0.0548269",
                                                "vision.latency_ms=55.8309",
                                                "vision.noise_px=0.374218",
                                                "seed=555847"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  const RunSummary kept = run("cluttered-low-box", scene);
  expectSafeSuccess(kept);
  // The way chosen afresh, judged against the camera arm too, as then (without that check this case gets
  // round the box even chosen afresh), and the hand's orientation held (released, the hand turns and the
  // tool gets round): held off the box for most of the run.
  expectHeldOffWith("cluttered-low-box", scene,
                    {"controller.collision_slide_keep=0", "controller.collision_slide_camera=on",
                     "controller.orientation_release_floor=1"},
                    5000);
  EXPECT_TRUE(run("cluttered-low-box", scene_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// Case 16 of the cluttered family (seed 1), where this was found: the tool pushed into the tall box's
/// corner, with a way round either side. Kept clear of the camera arm where it stood
/// (collision_slide_camera=on), the short way was dropped each time the camera arm, hovering 3 cm from the
/// tool arm's wrist, came near it and taken again when it moved off: the two ways in turn, the tool held off
/// the box from 6 s to the end. The camera arm moves and gives way; with the way judged against the table
/// and the objects only, the goal is reached. Since the near-plane crossings move as they should
/// (nearPlaneCrossingMotion) case 16 gets round either way; case 57 is held off the box as case 16 was (of
/// the family's 157 valid cases, 20 are held so with the camera arm judged and reach the goal without).
TEST(Slide, TheCameraArmDoesNotTurnTheWayRoundToAndFro) {
  const std::vector<std::string> scene_found = {"occluder.position=0.446342 0.188358 0.06",
                                                "occluder.size=0.0562946 0.0562946 0.135107",
                                                "occluder2.position=0.34816 0.177616 0.04",
                                                "occluder2.size=0.0453532 0.0680299 0.0907065",
                                                "occluder3.position=0.489977 0.122703 0.035",
                                                "occluder3.size=0.035663 0.035663 0.0832138",
                                                "occluder4.position=0.28 0.0241796 0.05",
                                                "occluder4.size=0.0529574 0.0529574 0.105915",
                                                "occluder4.velocity=0.025013 0 0",
                                                "operator.speed=0.0538929",
                                                "vision.latency_ms=47.6218",
                                                "vision.noise_px=1.54763",
                                                "seed=111495"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  const RunSummary free_way = run("cluttered-low-box", scene);
  expectSafeSuccess(free_way);
  // The way judged against the camera arm, the stall excused while the tool slides, and the way round the
  // object pushed into fastest, as then (judged along the surfaces, the default, the release lets the tool
  // go round even with the camera arm judged).
  expectHeldOffWith("cluttered-low-box", scene,
                    {"controller.collision_slide_camera=on", "controller.stall_release_sliding=off",
                     "controller.collision_slide_blocking=fastest"},
                    5000);
  EXPECT_TRUE(run("cluttered-low-box", scene_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// data/sweeps/cluttered.ini, seed 1, case 76: the fingers held at d_s behind the second box, the push (the
/// operator steering back to the path, +x, and into the box, -y) was turned round the tall box 5 cm off,
/// which it headed for faster: that way (-x) cancelled the operator's +x along the near box's face, the
/// tool stood still to the image's border, and S_O held it there for 26 s. Turned round the box that
/// blocks the push most (its speed into it blended in by distance, the default), the tool goes round the
/// near box and the goal is reached untouched and unhidden
/// (CollisionRows.ThePushIsTurnedAroundTheBoxItIsHeldAt checks the rule on its own).
TEST(Slide, ThePushIsTurnedAroundTheBoxTheToolIsHeldAt) {
  const std::vector<std::string> scene_found = {"occluder.position=0.427525 0.19207 0.06",
                                                "occluder.size=0.0591236 0.0591236 0.141897",
                                                "occluder2.position=0.348857 0.201648 0.04",
                                                "occluder2.size=0.0414207 0.062131 0.0828413",
                                                "occluder3.position=0.450562 0.108704 0.035",
                                                "occluder3.size=0.0265646 0.0265646 0.0619841",
                                                "occluder4.position=0.28 0.0213994 0.05",
                                                "occluder4.size=0.0516959 0.0516959 0.103392",
                                                "occluder4.velocity=0.0262353 0 0",
                                                "operator.speed=0.0584567",
                                                "vision.latency_ms=62.1605",
                                                "vision.noise_px=1.07926",
                                                "seed=397515"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  // Ticks from `from` to `until` (s) at which log.csv has the slide going round object `object` (the scene's
  // occluders in order: 0 the tall box, 1 the second box).
  auto slidingRound = [](const std::string& dir, double from, double until, const std::string& object) {
    const LogTable log(dir);
    const long speed = log.column("slide_speed"), round = log.column("slide_object");
    long n = 0;
    for (const auto& cells : log.rows) {
      const double t = std::stod(cells[0]);
      n += t >= from && t < until && std::stod(cells[speed]) > 0.0 && cells[round] == object;
    }
    return n;
  };
  std::string held_dir, dir;
  const RunSummary held =
      run("cluttered-low-box", plus(scene, "controller.collision_slide_blocking=fastest"), false, &held_dir);
  EXPECT_FALSE(held.truth->goal_reached);
  EXPECT_GT(held.truth->sliding_ticks, 5000);
  EXPECT_EQ(held.truth->collision_ticks, 0);
  EXPECT_EQ(held.control.final_state, "O");
  EXPECT_GT(slidingRound(held_dir, 10.0, 30.0, "0"), 4000);  // round the far box to the end
  EXPECT_EQ(slidingRound(held_dir, 10.0, 30.0, "1"), 0);
  const RunSummary s = run("cluttered-low-box", scene, false, &dir);
  EXPECT_TRUE(s.success());  // reached, never hidden, untouched, within the limits
  EXPECT_EQ(s.truth->collision_ticks, 0);
  EXPECT_EQ(s.truth->occluded_ticks, 0);
  EXPECT_LT(s.control.longest_stall_s, 1.0);
  // Held at the second box from 5 s on, the push goes round it.
  EXPECT_GT(slidingRound(dir, 5.0, 10.0, "1"), 10 * slidingRound(dir, 5.0, 10.0, "0"));
  EXPECT_TRUE(run("cluttered-low-box", scene_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// The farthest the TCP moves (m) in log.csv of `dir` after the last tick at which the operator commands
/// anything, and that tick's time (s; -1 when the operator never stops).
std::pair<double, double> driftAfterTheOperatorStops(const std::string& dir) {
  const LogTable log(dir);
  const long mx = log.column("master_vx"), tx = log.column("tcp_x");
  long last = -1;
  for (size_t i = 0; i < log.rows.size(); ++i)
    for (long k = 0; k < 3; ++k)
      if (std::stod(log.rows[i][mx + k]) != 0.0) last = static_cast<long>(i);
  if (last < 0 || last + 1 == static_cast<long>(log.rows.size())) return {0.0, -1.0};
  auto tcp = [&](size_t i) {
    return Eigen::Vector3d(std::stod(log.rows[i][tx]), std::stod(log.rows[i][tx + 1]),
                           std::stod(log.rows[i][tx + 2]));
  };
  const Eigen::Vector3d at_stop = tcp(static_cast<size_t>(last));
  double farthest = 0.0;
  for (size_t i = static_cast<size_t>(last); i < log.rows.size(); ++i)
    farthest = std::max(farthest, (tcp(i) - at_stop).norm());
  return {farthest, std::stod(log.rows[static_cast<size_t>(last)][0])};
}

/// data/sweeps/through-objects.ini, seed 2, case 122: the goal reached, the operator holds still from
/// 12.5 s on, and the camera arm rests at its housing's clearance (4 cm) from the tool arm's wrist. The
/// image release, measured from collision_security (1.5 cm) for every pair, left the tool's image task
/// 13.5 % of its weight there: the camera could not move the tool's projection, so the task moved the tool
/// arm, 6 cm away from the goal over 16 s with no command, until the wrist hid the goal (304 ticks).
/// Measured from each pair's own d_s (the default), the release is 0 where the camera is held and the tool
/// stays where the operator left it (1 mm).
TEST(Liveness, TheToolStaysWhereTheOperatorLeftItWithTheCameraHeldAtItsClearance) {
  const std::vector<std::string> scene_found = {"occluder.position=0.39298 0.182204 0.06",
                                                "occluder.size=0.0441707 0.0441707 0.10601",
                                                "operator.speed=0.048931",
                                                "vision.latency_ms=28.6252",
                                                "vision.noise_px=1.29536",
                                                "seed=327833"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  std::string pushed_dir;
  const RunSummary pushed =
      run("reach-through-box", plus(scene, "controller.collision_release_from=distance"), false, &pushed_dir);
  EXPECT_TRUE(pushed.truth->goal_reached);
  EXPECT_GT(pushed.truth->occluded_ticks_by_object.at("tool_arm.wrist"), 100);
  const auto [pushed_drift, pushed_stop] = driftAfterTheOperatorStops(pushed_dir);
  EXPECT_GT(pushed_stop, 0.0);
  EXPECT_GT(pushed_drift, 0.03);
  std::string dir;
  const RunSummary s = run("reach-through-box", scene, false, &dir);
  EXPECT_TRUE(s.success());  // reached, never hidden, untouched, within the limits
  const auto [drift, stop] = driftAfterTheOperatorStops(dir);
  EXPECT_GT(stop, 0.0);
  EXPECT_LT(stop, 25.0);  // the operator still for at least 5 s of the 30
  EXPECT_LT(drift, 0.005);
  EXPECT_TRUE(run("reach-through-box", scene_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// docs/fsm.md, "Open: the tool arm's wrist hides the TCP beside a tall box": the default scene with a 22 cm
/// box, the camera pressed to its clearance from the wrist. With the image release measured from
/// collision_security the tool's image tasks kept 13.5 % of their weight there and the wrist hid the TCP
/// (244 ticks); measured from the clearance, nothing is hidden and the lens stays clear of the links.
TEST(Liveness, TheCameraHeldAtTheWristNoLongerLetsItOverTheTool) {
  const std::vector<std::string> scene_found = {"occluder.position=0.473456 0.191395 0.0925",
                                                "occluder.size=0.0597311 0.053758 0.221005",
                                                "occluder.velocity=-0.00947544 -0.000476584 0",
                                                "operator.speed=0.0461488",
                                                "vision.latency_ms=1.12858",
                                                "vision.noise_px=1.44159",
                                                "vision.rate_hz=10.7597",
                                                "seed=377799"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  const RunSummary before =
      run("reach-behind-occluder", plus(scene, "controller.collision_release_from=distance"));
  EXPECT_GT(before.truth->occluded_ticks_by_object.at("tool_arm.wrist"), 100);
  expectSafeSuccess(run("reach-behind-occluder", scene));
  EXPECT_TRUE(run("reach-behind-occluder", scene_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// Case 91 of the cluttered family (seed 1): with the stall excused while the tool slides (as when it was
/// found) the tool ends wedged between the boxes and the camera's clearance, the fingers at d_s from the box
/// for 18 s. The contact row's activity flickers at rest there (active on 61 % of the ticks); counting the
/// gaps, longest_stall_s said the operator waited 7.45 s while the tool was held off a surface. The tool at
/// d_s is held off it (docs/fsm.md). With the stall judged along the surfaces (the default) the image tasks
/// that pinned it there are released and the goal is reached untouched.
TEST(Liveness, TheToolHeldAtDsIsNoStall) {
  const std::vector<std::string> scene_found = {"occluder.position=0.428124 0.17525 0.06",
                                                "occluder.size=0.048963 0.048963 0.117511",
                                                "occluder2.position=0.327326 0.204239 0.04",
                                                "occluder2.size=0.0396319 0.0594479 0.0792638",
                                                "occluder3.position=0.48073 0.0980702 0.035",
                                                "occluder3.size=0.0328835 0.0328835 0.0767282",
                                                "occluder4.position=0.28 0.0317123 0.05",
                                                "occluder4.size=0.0461252 0.0461252 0.0922504",
                                                "occluder4.velocity=0.0253596 0 0",
                                                "operator.speed=0.056381",
                                                "vision.latency_ms=46.4829",
                                                "vision.noise_px=0.827718",
                                                "seed=74863"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  // With the slide going round the object pushed into fastest, as when the case was found (round the one
  // blocking the push most, it is not wedged).
  const std::vector<std::string> excused = plus(plus(scene, "controller.stall_release_sliding=off"),
                                                "controller.collision_slide_blocking=fastest");
  const RunSummary s = run("cluttered-low-box", excused);
  EXPECT_FALSE(s.truth->goal_reached);  // wedged (docs/collision.md)
  EXPECT_GT(s.truth->sliding_ticks, 2500);
  EXPECT_LT(s.control.longest_stall_s, 1.5);
  EXPECT_EQ(s.truth->collision_ticks, 0);
  expectSafeSuccess(run("cluttered-low-box", scene));
  EXPECT_TRUE(run("cluttered-low-box", scene_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// data/sweeps/around-occluder.ini, seed 1, case 58: the fingers held at d_s beside the box keep the TCP
/// 11 mm from waypoint 1; the operator that moved on from a waypoint held within 1 cm kept steering there,
/// and S_O regulated the box to the end of the run. Within 1.5 cm (the default) it moves on and the goal is
/// reached untouched and unhidden.
TEST(Liveness, TheOperatorMovesOnFromAWaypointHeldJustOverACentimetreAway) {
  const std::vector<std::string> scene_found = {"occluder.position=0.465111 0.208764 0.06",
                                                "occluder.size=0.0618938 0.0618938 0.148545",
                                                "occluder.velocity=0.00410765 0.000794266 0",
                                                "operator.speed=0.0411582",
                                                "vision.latency_ms=26.0702",
                                                "vision.noise_px=0.497965",
                                                "vision.rate_hz=12.6833",
                                                "seed=137969"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  // Within 1 cm, and the hand's orientation held (the hand turning frees it too).
  expectHeldOffWith("reach-behind-low-box", scene,
                    {"operator.held_reach=0.01", "controller.orientation_release_floor=1"}, 5000);
  const RunSummary s = run("reach-behind-low-box", scene);
  EXPECT_TRUE(s.success());  // reached, never hidden, untouched, within the limits
  EXPECT_EQ(s.control.qp_failures, 0);
  // Not camera_link_contact_ticks: since the image release is measured from the camera's clearance
  // (2026-12-25) the camera, released to 0 there, parks on its row after the goal, the lens within 5 cm of
  // the wrist's box (4319 ticks; 0 before). Its floor 1 cm short of the row keeps it off (0 ticks), at a
  // cost in the families (docs/collision.md, "The camera gives way").
  EXPECT_GT(s.truth->camera_link_contact_ticks, 0);
  expectSafeSuccess(run("reach-behind-low-box", plus(scene, "controller.collision_release_margin=0.01")));
  // With the roll faded near the vertical (the default) the camera no longer parks there: the lens stays
  // 5 cm clear of every link box.
  const RunSummary faded = run("reach-behind-low-box", scene_found);
  expectSafeSuccess(faded);
}

/// data/sweeps/around-occluder.ini, seed 2, case 296: the gripper comes to rest on the box's edge with the
/// TCP 2.1 cm above the goal's top, 1.4 mm beyond its tolerance; the orientation the master tracking holds
/// keeps the hand there to the end of the run (S_C, goal not reached). Held and going nowhere, the hold
/// fades to half its weight and follows the hand (orientation_release_floor): the hand turns off the edge
/// and the goal is reached untouched and unhidden.
TEST(Liveness, AHandRestingOnAnEdgeNearTheGoalMayTurnOffIt) {
  const std::vector<std::string> scene = {"occluder.position=0.454674 0.165927 0.06",
                                          "occluder.size=0.0588837 0.0588837 0.141321",
                                          "occluder.velocity=0.00293155 -0.00275619 0",
                                          "operator.speed=0.054042",
                                          "vision.latency_ms=37.4201",
                                          "vision.noise_px=0.665435",
                                          "vision.rate_hz=20.2237",
                                          "seed=729802"};
  expectHeldOffWith("reach-behind-low-box", scene, {"controller.orientation_release_floor=1"}, 4000);
  const RunSummary s = run("reach-behind-low-box", scene);
  expectSafeSuccess(s);
  EXPECT_LT(s.truth->time_to_goal_s, 15.0);
}

/// data/sweeps/scattered-boxes.ini, seed 1, case 128: released (the operator pushing at 1.2 cm/s towards a
/// waypoint 5 mm away), the tool stood at the image's corner for 5.3 s in S_O, held there by its FoV row
/// while no image task moved the camera for it, and the goal was not reached. With the camera arm making room
/// for it (release_tool_view, the default) the goal is reached untouched and unhidden, the operator never
/// waiting a second. On the way the camera passes within 5 cm of the tool arm's link boxes (the lens
/// column of the families' table: reported, the capsules kept d_s apart, what the links hide judged).
TEST(Liveness, TheCameraMakesRoomForAToolHeldAtTheImagesBorder) {
  const std::vector<std::string> scene_found = {"operator.speed=0.049593",
                                                "vision.latency_ms=36.1371",
                                                "vision.noise_px=0.709129",
                                                "occluder2.position=0.47381 0.328915 0.0722151",
                                                "occluder2.size=0.0530663 0.033176 0.14443",
                                                "occluder3.position=0.524555 0.0359029 0.0511795",
                                                "occluder3.size=0.0466278 0.0492579 0.102359",
                                                "occluder4.position=0.546718 0.129297 0.099992",
                                                "occluder4.size=0.0405605 0.0623669 0.199984",
                                                "seed=821162"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  // With the slide going round the object pushed into fastest, as when the case was found (round the one
  // blocking the push most, the tool is not held at the border either).
  // And the image release measured from collision_security, as then (released to 0 at the camera's
  // clearance, the tool is not held at the border either).
  const std::vector<std::string> off =
      plus(plus(plus(scene, "controller.release_tool_view=0"), "controller.collision_slide_blocking=fastest"),
           "controller.collision_release_from=distance");
  const RunSummary held = run("reach-behind-low-box", off);
  EXPECT_FALSE(held.truth->goal_reached);
  EXPECT_GT(held.control.longest_stall_s, 5.0);
  EXPECT_EQ(held.truth->collision_ticks, 0);
  const RunSummary s = run("reach-behind-low-box", scene);
  EXPECT_TRUE(s.success());  // reached, never hidden, untouched, within the limits
  EXPECT_EQ(s.truth->collision_ticks, 0);
  EXPECT_EQ(s.truth->occluded_ticks, 0);
  EXPECT_EQ(s.control.qp_failures, 0);
  EXPECT_LT(s.control.longest_stall_s, 1.0);
  EXPECT_TRUE(run("reach-behind-low-box", scene_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// data/sweeps/cluttered.ini, seed 3, case 5: going round the small box beside the goal, the slide added its
/// way round to the tracking's reference before any surface held the tool, and the tool followed that at
/// 1.9 cm/s while the operator pushed at 4.6 cm/s elsewhere. The operator's release, judging the stall
/// against that reference, saw none and recovered after 0.6 s while the operator waited 2.3 s
/// (stall_judged_on = reference, the rule before). Judged against the operator's own command, as
/// summary.json's longest_stall_s is, the release holds and the wait is under 1 s.
TEST(Liveness, TheReleaseJudgesTheStallOnTheOperatorsCommand) {
  const std::vector<std::string> scene = {"occluder.position=0.457369 0.205417 0.06",
                                          "occluder.size=0.0516525 0.0516525 0.123966",
                                          "occluder2.position=0.349418 0.197284 0.04",
                                          "occluder2.size=0.0468684 0.0703026 0.0937368",
                                          "occluder3.position=0.45205 0.110327 0.035",
                                          "occluder3.size=0.0377845 0.0377845 0.0881639",
                                          "occluder4.position=0.28 0.0310864 0.05",
                                          "occluder4.size=0.0550994 0.0550994 0.110199",
                                          "occluder4.velocity=0.0246576 0 0",
                                          "operator.speed=0.0460491",
                                          "vision.latency_ms=29.5267",
                                          "vision.noise_px=1.17725",
                                          "seed=366338"};
  const RunSummary before = run("cluttered-low-box", plus(scene, "controller.stall_judged_on=reference"));
  EXPECT_GT(before.control.longest_stall_s, 2.0);
  const RunSummary s = run("cluttered-low-box", scene);
  expectSafeSuccess(s);
  EXPECT_LT(s.control.longest_stall_s, 1.0);
}

/// data/sweeps/cluttered.ini, seed 1, case 112: S_O was entered on the way in with the goal 1.7 cm beside the
/// main box; at the goal the path's image clearance from the box stayed 17-30 px, short of the exit's
/// 60 px, and the run reached the goal in S_O at 18.1 s and ended there, 25 s in S_O. S_O now hands over to
/// S_C once the tool is at the goal (occlusion_arrival): the run ends in S_C, reached, untouched, unhidden.
TEST(Liveness, SOHandsOverToSCAtTheGoal) {
  const std::vector<std::string> scene_found = {"occluder.position=0.439613 0.207708 0.06",
                                                "occluder.size=0.0549561 0.0549561 0.131895",
                                                "occluder2.position=0.335318 0.183711 0.04",
                                                "occluder2.size=0.0460177 0.0690265 0.0920354",
                                                "occluder3.position=0.481306 0.111092 0.035",
                                                "occluder3.size=0.0249368 0.0249368 0.0581859",
                                                "occluder4.position=0.28 0.0358056 0.05",
                                                "occluder4.size=0.0469644 0.0469644 0.0939288",
                                                "occluder4.velocity=0.025447 0 0",
                                                "operator.speed=0.0276662",
                                                "vision.latency_ms=39.4041",
                                                "vision.noise_px=0.73559",
                                                "seed=395473"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> scene = rollHeld(scene_found);
  // With the image release measured from collision_security, as when it was found (measured from the
  // camera's clearance, the camera regulating the box in S_O no longer pins the tool: S_O ends after 15.7 s).
  const std::vector<std::string> off =
      plus(plus(scene, "controller.occlusion_arrival=0"), "controller.collision_release_from=distance");
  const RunSummary held = run("cluttered-low-box", off);
  EXPECT_TRUE(held.truth->goal_reached);
  EXPECT_EQ(held.control.final_state, "O");
  EXPECT_GT(held.control.time_in_state_s.at("O"), 20.0);
  const RunSummary s = run("cluttered-low-box", scene);
  expectSafeSuccess(s);
  EXPECT_EQ(s.control.final_state, "C");
  EXPECT_EQ(s.control.states, (std::vector<std::string>{"S", "A", "O", "C"}));
  EXPECT_LT(s.control.time_in_state_s.at("O"), 20.0);
  EXPECT_TRUE(run("cluttered-low-box", scene_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// S_S listens to the operator after setup_max_s even when its image errors never reach e_thr.
TEST(Liveness, SSHandsOverAfterItsBound) {
  const RunSummary s = run("reach-clear", {"controller.error_threshold=0.01"});
  EXPECT_NEAR(s.control.time_in_state_s.at("S"), 3.0, 0.01);  // setup_max_s
  expectSafeSuccess(s);
}

/// data/sweeps/around-tall-box.ini, seed 1, case 56: the camera behind the tool arm, the gripper's outline
/// slides over the goal's image. With the minimiser's row alone (the default) the robust criterion's minimum
/// along the gripper's edge falls while that row holds (the minimiser moving from tick to tick), and the
/// gripper hides the goal for 230 ticks; with the rows beside it (controller.occlusion_side_rows, off by
/// default: docs/occlusion-constraint.md) nothing is hidden. Late frames moved exactly, as it was measured,
/// and the image release measured from collision_security, as then: measured from the camera's clearance
/// (the default since), the camera no longer pushes the tool arm, the gripper stays off the goal with one
/// row too, and the run succeeds.
TEST(Occlusion, RowsBesideTheMinimiserKeepTheGripperOffTheGoal) {
  const std::vector<std::string> sets_found = {"occluder.position=0.463492 0.188859 0.0925",
                                               "occluder.size=0.0451865 0.0406678 0.16719",
                                               "operator.speed=0.0485102",
                                               "vision.latency_ms=37.1877",
                                               "vision.noise_px=0.0660535",
                                               "vision.rate_hz=28.859",
                                               "seed=567797",
                                               "vision.propagation=exact"};
  // Run as found, the roll held through the vertical (docs/fsm.md, "The roll near the vertical").
  const std::vector<std::string> sets = rollHeld(sets_found);
  const std::vector<std::string> then = plus(sets, "controller.collision_release_from=distance");
  const RunSummary one_row = run("reach-behind-occluder", then);
  EXPECT_GT(one_row.truth->occluded_ticks_by_object.at("tool_arm.gripper"), 100);
  const std::vector<std::string> sides = plus(then, "controller.occlusion_side_rows=0.06");
  expectSafeSuccess(run("reach-behind-occluder", sides));
  expectSafeSuccess(run("reach-behind-occluder", sets));
  EXPECT_TRUE(run("reach-behind-occluder", sets_found).success())
      << "with the roll faded near the vertical (the default)";
}

/// Issue 27's family of a tall box anywhere between the camera and the operator's path
/// (data/sweeps/tall-boxes.ini), drawn and set aside as `clearview sweep` does. Its first 12 valid cases with
/// the defaults: the box is at least 15 cm tall, nothing touches anything, nothing is hidden and every one
/// succeeds (seed 1: 113 of 113, README "Families").
TEST(Family, TallBoxesSucceed) {
  const std::vector<std::string> scenarios = {scenarioFile("reach-behind-low-box")};
  const std::vector<SweepVariation> variations = sweepVariations("tall-boxes");
  ASSERT_EQ(variations.size(), 8u);
  int success = 0;
  for (const SweepCase& c : firstValidCases(scenarios, variations, 12, sweepValidity("tall-boxes"))) {
    const Scenario sc = loadScenario(c.scenario_file, c.overrides);
    ASSERT_EQ(sc.occluders.size(), 1u);
    EXPECT_GE(sc.occluders[0].size.z(), 0.15);
    const RunSummary s = run("reach-behind-low-box", c.overrides);
    EXPECT_EQ(s.truth->collision_ticks, 0) << reproduceCommand(c, "qp-fsm");
    EXPECT_EQ(s.truth->occluded_ticks, 0) << reproduceCommand(c, "qp-fsm");
    success += s.success();
    if (!s.success()) std::printf("  failed: %s\n", reproduceCommand(c, "qp-fsm").c_str());
  }
  EXPECT_EQ(success, 12) << "of 12";
}

/// The re-laid cluttered-table's family (data/sweeps/cluttered-tall.ini: its four boxes moved and resized as
/// cluttered.ini does, the first the 18.5 cm one), where the unprotected baseline is hidden in about half of
/// the cases. Its first 16 valid cases with the defaults: nothing touched, nothing hidden, all reached
/// (measured: 16 of 16; qp-no-occlusion, its collision rows on, hidden in 5 of them). With the paper's S_S
/// (occlusion_in_setup = off) this family lost 4 of 127 runs at seed 1 to a box carried over the tool in S_S.
TEST(Family, TheReLaidClutteredTableSucceeds) {
  const std::vector<std::string> scenarios = {scenarioFile("cluttered-table")};
  const std::vector<SweepVariation> variations = sweepVariations("cluttered-tall");
  ASSERT_EQ(variations.size(), 15u);
  int success = 0, touched = 0, hidden = 0, unprotected_hidden = 0;
  for (const SweepCase& c : firstValidCases(scenarios, variations, 16, sweepValidity("cluttered-tall"))) {
    const RunSummary s = run("cluttered-table", c.overrides);
    success += s.success();
    touched += s.truth->collision_ticks > 0;
    hidden += s.truth->occluded_ticks > 0;
    if (!s.success()) std::printf("  failed: %s\n", reproduceCommand(c, "qp-fsm").c_str());
    unprotected_hidden +=
        run("cluttered-table", plus(c.overrides, "controller.mode=qp-no-occlusion")).truth->occluded_ticks >
        0;
  }
  std::printf(
      "re-laid cluttered table: %d of 16 succeed, %d hidden, %d touched; qp-no-occlusion hidden in %d\n",
      success, hidden, touched, unprotected_hidden);
  EXPECT_EQ(touched, 0);
  EXPECT_EQ(hidden, 0);
  EXPECT_GE(success, 15) << "of 16";
  EXPECT_GE(unprotected_hidden, 3);
}

/// Issue 28's family of boxes anywhere (data/sweeps/scattered-boxes.ini): 2 to 5 extra boxes dropped on the
/// table's working area, drawn and set aside as `clearview sweep` does (app/sweep.h ExtraBoxRanges). Its
/// first 12 valid cases with the defaults: nothing touches anything, nothing is hidden, and at least the
/// measured number succeed.
TEST(Family, ScatteredBoxesSucceed) {
  const std::vector<std::string> scenarios = {scenarioFile("reach-behind-low-box")};
  const std::vector<SweepVariation> variations = sweepVariations("scattered-boxes");
  ASSERT_EQ(variations.size(), 4u);
  ASSERT_EQ(variations[0].key, "extra_boxes");
  int success = 0, touched = 0, hidden = 0, boxes = 0;
  for (const SweepCase& c : firstValidCases(scenarios, variations, 12, sweepValidity("scattered-boxes"))) {
    const Scenario sc = loadScenario(c.scenario_file, c.overrides);
    EXPECT_GE(sc.occluders.size(), 3u);  // the scene's box and at least 2 more
    EXPECT_LE(sc.occluders.size(), 6u);
    boxes += static_cast<int>(sc.occluders.size()) - 1;
    const RunSummary s = run("reach-behind-low-box", c.overrides);
    success += s.success();
    touched += s.truth->collision_ticks > 0;
    hidden += s.truth->occluded_ticks > 0;
    if (!s.success()) std::printf("  failed: %s\n", reproduceCommand(c, "qp-fsm").c_str());
  }
  std::printf("scattered boxes: %d of 12 succeed (%d extra boxes), %d hidden, %d touched\n", success, boxes,
              hidden, touched);
  EXPECT_EQ(touched, 0);
  EXPECT_EQ(hidden, 0);
  // Measured with the defaults and the issue's 3 cm between an extra box and the path or the goal: 12 of 12
  // (one case may turn on rounding: the family's rate is the sweep's, README "Families"). With 1 cm
  // (scattered-boxes-close.ini) the hand is held in a channel beside the goal in some.
  EXPECT_GE(success, 11) << "of 12";
}

}  // namespace
}  // namespace clearview::app

namespace clearview::app {
namespace {

// Issue 33: the robot's response is the robot file's ([response]) unless the scenario states it.
TEST(RobotResponse, ComesFromTheRobotFileUnlessTheScenarioStatesIt) {
  const fs::path dir = fs::temp_directory_path() / ("clearview_response_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path data = fs::path(scenarioFile("reach-behind-low-box")).parent_path().parent_path();
  auto read = [](const fs::path& f) {
    std::ifstream in(f);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  };
  auto replace = [](std::string text, const std::string& from, const std::string& to) {
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return at == std::string::npos ? text : text.replace(at, from.size(), to);
  };
  std::string robot = read(data / "robots" / "yumi.ini");
  robot = replace(robot, "urdf = yumi.urdf", "urdf = " + (data / "robots" / "yumi.urdf").string());
  robot = replace(replace(robot, "latency_ticks = 3", "latency_ticks = 5"), "lag_ms = 0", "lag_ms = 20");
  std::ofstream(dir / "robot.ini") << robot;
  std::string scenario = read(data / "scenarios" / "reach-behind-low-box.ini");
  scenario = replace(scenario, "model = ../robots/yumi.ini", "model = " + (dir / "robot.ini").string());
  scenario = replace(scenario, "latency_ticks = 3\n", "");
  for (size_t at; (at = scenario.find("= ../")) != std::string::npos;)
    scenario.replace(at, 5, "= " + data.string() + "/");
  std::ofstream(dir / "scenario.ini") << scenario;

  const Scenario from_robot = loadScenario((dir / "scenario.ini").string(), {});
  EXPECT_EQ(from_robot.robot_latency_ticks, 5);
  EXPECT_EQ(from_robot.controller.command_latency_ticks, 5);
  EXPECT_DOUBLE_EQ(from_robot.robot_lag_s, 0.020);
  const Scenario stated =
      loadScenario((dir / "scenario.ini").string(), {"robot.latency_ticks=2", "robot.lag_ms=7"});
  EXPECT_EQ(stated.robot_latency_ticks, 2);
  EXPECT_EQ(stated.controller.command_latency_ticks, 2);
  EXPECT_DOUBLE_EQ(stated.robot_lag_s, 0.007);
  fs::remove_all(dir);
}

// Issue 33: a robot that answers like a real one, 12 ms of delay and a 30 ms servo lag, costs the default
// scenario no more than the lag itself (the controller solves from its own reference, ServoReference),
// unhidden and untouched; solved from the feedback it cost 15 %.
TEST(RobotResponse, TheDefaultScenarioCopesWithDelayAndLag) {
  const RunSummary ideal = run("reach-behind-low-box", {"robot.latency_ticks=0", "robot.lag_ms=0"});
  const RunSummary real = run("reach-behind-low-box", {"robot.latency_ticks=3", "robot.lag_ms=30"});
  ASSERT_TRUE(ideal.truth->goal_reached && real.truth->goal_reached);
  EXPECT_LE(real.truth->time_to_goal_s, 1.02 * ideal.truth->time_to_goal_s);
  EXPECT_EQ(real.run.joint_limit_violations, 0);
  EXPECT_EQ(real.truth->occluded_ticks, 0);
  EXPECT_EQ(real.truth->collision_ticks, 0);
  EXPECT_TRUE(real.success());
  // With the lag measured from the joint feedback and compensated, the ideal servo's time again.
  const RunSummary compensated = run("reach-behind-low-box", {"robot.latency_ticks=3", "robot.lag_ms=30",
                                                              "controller.servo_lag_compensation=on"});
  ASSERT_TRUE(compensated.truth->goal_reached);
  EXPECT_LE(compensated.truth->time_to_goal_s, 1.02 * ideal.truth->time_to_goal_s);
  EXPECT_TRUE(compensated.success());
}

// The robot-response family (the cluttered table behind 12 ms of delay and a 0-40 ms servo lag the
// controller is not told of): the defaults live on it as on an ideal servo. Solved from the feedback, 51.6 %
// of the family's 157 succeeded, the failures the simulated robot clamping accelerations past its limits.
TEST(Family, RobotResponseVariantsSucceed) {
  const std::vector<std::string> scenarios = {scenarioFile("cluttered-low-box")};
  const std::vector<SweepVariation> variations = sweepVariations("robot-response");
  ASSERT_EQ(variations.size(), 16u);
  ASSERT_EQ(variations.back().key, "robot.lag_ms");
  int success = 0, clamped = 0, touched = 0, hidden = 0;
  for (const SweepCase& c : firstValidCases(scenarios, variations, 20)) {
    const RunSummary s = run("cluttered-low-box", c.overrides);
    success += sweepSuccess(s);
    clamped += s.run.joint_limit_violations > 0;
    touched += s.truth->collision_ticks > 0;
    hidden += s.truth->occluded_ticks > 0;
    if (!sweepSuccess(s)) std::printf("  failed: %s\n", reproduceCommand(c, "qp-fsm").c_str());
  }
  std::printf("robot-response variants: %d of 20 succeed, %d clamped, %d hidden, %d touched\n", success,
              clamped, hidden, touched);
  EXPECT_EQ(clamped, 0);
  EXPECT_EQ(touched, 0);
  EXPECT_EQ(hidden, 0);
  // Measured: 20 of 20 (the family's 157: 98.1 %, the three failures the scenes that fail at no lag).
  EXPECT_GE(success, 19) << "of 20";
}

}  // namespace
}  // namespace clearview::app
