// ARCHITECTURE.md: the 250 Hz tick allocates nothing after the first tick. RunRecorder (the ground truth,
// every tick of a simulated run) and ControllerStats (the controller's figures, every tick of any run)
// counted with a global operator new hook in this test program, on a scene with five boxes, the collision
// truth on and the arms moving.

#include "app/controller_stats.h"
#include "app/output_tick.h"
#include "app/run_recorder.h"
#include "app/scenario.h"
#include "robots/dual_arm_model.h"

#include "../common/counting_new.h"
#include "../common/test_data.h"

#include <gtest/gtest.h>

#include <cmath>

namespace clearview::app {
namespace {

TEST(RunRecorder, TickAllocatesNothingAfterWarmUp) {
  const Scenario sc =
      loadScenario(test::dataFile("scenarios/cluttered-table.ini"), {"controller.collision=on"});
  const DualArmModel model = DualArmModel::load(sc.robot_model);
  const long ticks = 300;
  RunRecorder recorder(sc, model);
  ControllerStats stats(sc.controller.control_rate_hz, sc.controller.collision_config.security, ticks);
  OutputTick row;
  auto tick = [&](long k) {
    row.k = k;
    row.t = k * 0.004;
    row.q = sc.q0;
    row.q.array() += 0.2 * std::sin(2.0 * row.t);  // both arms sweep
    row.qd.setConstant(0.4 * std::cos(2.0 * row.t));
    row.command_enabled = true;
    row.master_velocity_c << 0.02, 0.0, 0.0;
    recorder.tick(row);
    stats.tick(row);
  };
  for (long k = 0; k < 50; ++k)
    tick(k);
  const long before = test::heapAllocations();
  ASSERT_GT(before, 0) << "the operator new hook counts nothing: the test would prove nothing";
  for (long k = 50; k < ticks; ++k)
    tick(k);
  EXPECT_EQ(test::heapAllocations() - before, 0) << "heap allocations in 250 ticks";
  EXPECT_LT(recorder.figures().min_object_distance_m, 0.2) << "the collision truth measured nothing near";
  EXPECT_GT(stats.figures().stall_time_s, 0.0) << "the stalls measured nothing (the TCP's velocity is 0)";
}

}  // namespace
}  // namespace clearview::app
