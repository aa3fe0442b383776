// The liveness figures of summary.json (app/run_metrics.h): stalls, stays in a state, velocity ripple.

#include "app/run_metrics.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace clearview::app
