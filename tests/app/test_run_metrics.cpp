// The liveness figures of summary.json (app/run_metrics.h): stalls, stays in a state, velocity ripple; the
// controller's statistics that use them (app/controller_stats.h); and the motion observer's peak speeds
// (app/run_motion.h).

#include "app/controller_stats.h"
#include "app/output_tick.h"
#include "app/run_metrics.h"
#include "app/run_motion.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>

namespace clearview::app {
namespace {

constexpr double kDt = 0.004;

TEST(StallMeter, TheLongestStallIsTheLongestUnbrokenRunOfSlowTicksAlongTheCommand) {
  StallMeter m;
  const Eigen::Vector3d command(0.04, 0, 0);
  long k = 0;
  auto run = [&](double seconds, const Eigen::Vector3d& tcp, bool excused = false, bool enabled = true) {
    for (long n = std::lround(seconds / kDt); n > 0; --n, ++k)
      m.add(k * kDt, kDt, enabled, command, tcp, excused);
  };
  run(1.0, {0.04, 0, 0});               // following
  run(0.5, {0.005, 0.03, 0});           // fast, but across the command: stalled
  run(0.2, {0.011, 0, 0});              // over a quarter: not stalled
  run(1.2, {0.0, 0, 0});                // stalled, from 1.7 s
  run(0.8, {0.0, 0, 0}, true);          // held off a surface: not counted, not ended
  run(0.3, {0.0, 0, 0});                // the same stall goes on
  run(5.0, {0.0, 0, 0}, false, false);  // the dead-man released: no command, no stall
  EXPECT_NEAR(m.longest(), 1.5, 1e-9);
  EXPECT_NEAR(m.longestStart(), 1.7, 1e-9);
  EXPECT_NEAR(m.total(), 2.0, 1e-9);
  EXPECT_FALSE(m.stalled());
}

TEST(StallMeter, ASlowCommandIsNoStall) {
  StallMeter m;
  for (int k = 0; k < 1000; ++k)
    m.add(k * kDt, kDt, true, Eigen::Vector3d(0.009, 0, 0), Eigen::Vector3d::Zero(), false);
  EXPECT_EQ(m.longest(), 0.0);
  EXPECT_EQ(m.longestStart(), -1.0);
}

TEST(DwellMeter, TheLongestStayIsKeptPerState) {
  DwellMeter d;
  auto stay = [&](int state, double seconds) {
    for (long n = std::lround(seconds / kDt); n > 0; --n)
      d.add(state, kDt);
  };
  stay(0, 1.0);
  stay(1, 2.0);
  stay(3, 0.5);
  stay(1, 3.0);
  stay(3, 0.25);
  EXPECT_NEAR(d.longest(0), 1.0, 1e-9);
  EXPECT_NEAR(d.longest(1), 3.0, 1e-9);
  EXPECT_NEAR(d.longest(3), 0.5, 1e-9);
  EXPECT_EQ(d.longest(2), 0.0);
  EXPECT_EQ(d.last(), 3);
}

/// RMS of the high-passed norm of a sine of amplitude a along x at f Hz (plus a constant).
double highPassedSine(double f, double a) {
  HighPassRms h(2.0, 1.0 / kDt);
  for (int k = 0; k < 5000; ++k)
    h.add(Eigen::Vector3d(0.03 + a * std::sin(2 * M_PI * f * k * kDt), 0.01, 0));
  return h.rms();
}

TEST(HighPassRms, PassesTheRippleAndStopsTheOperatorsMotion) {
  const double a = 0.004;
  // Well above the 2 Hz cut-off: through at the RMS of the sine, a / sqrt(2).
  EXPECT_NEAR(highPassedSine(10.0, a), a / std::sqrt(2.0), 0.03 * a);
  // At the cut-off a second-order Butterworth passes 1 / sqrt(2) of it.
  EXPECT_NEAR(highPassedSine(2.0, a), 0.5 * a, 0.03 * a);
  // A decade below it: (f / f_c)^2 / sqrt(1 + (f / f_c)^4), 1 % of it.
  EXPECT_NEAR(highPassedSine(0.2, a), 0.01 * a / std::sqrt(2.0), 0.001 * a);
  // A constant velocity leaves nothing but what is left of the start's step after the settling second.
  EXPECT_LT(highPassedSine(1.0, 0.0), 1e-6);
}

// Peak speeds from positions tick to tick, peak joint speeds and accelerations per arm, into the "motion"
// section: the TCP along x at 0.1 m/s, then a 0.3 m/s burst of 0.2 s; the camera at 0.05 m/s; the camera
// arm's joint 3 ramping to 0.6 rad/s over 1 s, the tool arm's joint 7 at -0.25 rad/s.
TEST(MotionObserver, PeakSpeedsAndAccelerationsArePerArmAndFromTheMotionAlone) {
  MotionObserver m(kDt);
  OutputTick row;
  Eigen::Vector3d tcp(0.4, 0.2, 0.1), camera(0.5, 0.0, 0.4);
  for (long k = 0; k < 750; ++k) {
    const double t = k * kDt;
    const double tcp_speed = t >= 1.0 && t < 1.2 ? 0.3 : 0.1;
    row.k = k;
    row.tcp_b = tcp;
    row.camera_b = camera;
    row.qd.setZero();
    row.qd[2] = 0.6 * std::min(t, 1.0);
    row.qd[kArmDof + 6] = -0.25;
    m.tick(row);
    tcp.x() += tcp_speed * kDt;
    camera.z() -= 0.05 * kDt;
  }
  EXPECT_NEAR(m.tcpSpeedMax(), 0.3, 1e-9);
  EXPECT_NEAR(m.cameraSpeedMax(), 0.05, 1e-9);
  nlohmann::json section = nlohmann::json::object();
  m.summarize(section);
  EXPECT_EQ(m.section(), "motion");
  EXPECT_NEAR(section["tcp_speed_max_m_s"].get<double>(), 0.3, 1e-9);
  EXPECT_NEAR(section["joint_speed_max_rad_s"]["camera_arm"].get<double>(), 0.6, 1e-9);
  EXPECT_NEAR(section["joint_speed_max_rad_s"]["tool_arm"].get<double>(), 0.25, 1e-9);
  EXPECT_NEAR(section["joint_acceleration_max_rad_s2"]["camera_arm"].get<double>(), 0.6, 1e-6);
  EXPECT_NEAR(section["joint_acceleration_max_rad_s2"]["tool_arm"].get<double>(), 0.0, 1e-12);
}

TEST(ControllerStats, StallsEndWithTheGoalAndAToolHeldAtTheSecurityDistanceIsExcused) {
  constexpr double kSecurity = 0.015;
  ControllerStats stats(1.0 / kDt, kSecurity, 1000);
  OutputTick row;
  row.command_enabled = true;
  row.master_velocity_c << 0.02, 0.0, 0.0;  // the operator asks for 2 cm/s, the TCP stands still
  auto run = [&](double from, double to, FsmStateId state, double tool_distance, bool reached) {
    for (double t = from; t < to - 1e-9; t += kDt) {
      row.t = t;
      row.out.state = state;
      row.true_tool_distance = tool_distance;
      row.goal_reached = reached;
      stats.tick(row);
    }
  };
  run(0.0, 0.5, FsmStateId::approach, INFINITY, false);             // stalled 0.5 s
  run(0.5, 1.5, FsmStateId::occlusion, kSecurity + 0.0005, false);  // held at d_s: excused, not ended
  EXPECT_FALSE(row.stalled);
  run(1.5, 1.8, FsmStateId::approach, 0.05, false);  // stalled again, 0.3 s
  EXPECT_TRUE(row.stalled);
  run(1.8, 3.0, FsmStateId::conclusion, 0.05, true);  // the goal reached: no more stalls
  EXPECT_FALSE(row.stalled);
  const ControlFigures f = stats.figures();
  EXPECT_NEAR(f.longest_stall_s, 0.8, 2 * kDt);  // 1.8 s had the held second counted
  EXPECT_NEAR(f.longest_stall_start_s, 0.0, 1e-12);
  EXPECT_NEAR(f.stall_time_s, 0.8, 2 * kDt);
  EXPECT_EQ(f.states, (std::vector<std::string>{"A", "O", "A", "C"}));
  EXPECT_EQ(f.final_state, "C");
  EXPECT_NEAR(f.time_in_state_s.at("C"), 1.2, 2 * kDt);
  EXPECT_NEAR(f.time_in_state_s.at("A"), 0.5, 2 * kDt);
  EXPECT_NEAR(f.master_tracking_rms, 0.02, 1e-12);
}

}  // namespace
}  // namespace clearview::app
