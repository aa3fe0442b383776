// ARCHITECTURE.md: the 250 Hz tick allocates nothing after the first tick. Counted with a global operator new
// hook in this test program while the full controller (FSM, features, QP, solver) runs.

#include "../common/counting_new.h"
#include "servo/controller.h"
#include "servo_test_support.h"

#include <gtest/gtest.h>

namespace clearview {
namespace {

/// With the 3D collision constraint off (the default) and on (its rows, the image release, the slide of the
/// command around the boxes).
class ControllerAllocations : public ::testing::TestWithParam<bool> {};

TEST_P(ControllerAllocations, TickAllocatesNothingAfterWarmUp) {
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  ControllerConfig config;
  config.command_latency_ticks = 3;
  config.collision_config.enabled = GetParam();
  Controller controller(model, test::testCamera(), config);
  const JointVector q = test::scenarioJoints();
  model.update(q, JointVector::Zero());
  // A goal square and an occluder box in view.
  Observation obs;
  const CameraIntrinsics cam = test::testCamera();
  auto observe = [&](const Eigen::Vector3d& c) { return test::observePoint(cam, c); };
  obs.goal_count = 4;
  for (int i = 0; i < 4; ++i)
    obs.goal[i] = observe({0.05 + (i == 1 || i == 2 ? 0.02 : -0.02), -0.02 + (i >= 2 ? 0.02 : -0.02), 0.45});
  // Two occluder boxes: the second further off to the side.
  obs.occluder_count = 2;
  for (int k = 0; k < 2; ++k) {
    obs.occluders[k].count = 8;
    for (int i = 0; i < 8; ++i)
      obs.occluders[k].vertices[i] = observe({-0.03 - 0.08 * k + (i & 1 ? 0.02 : -0.02),
                                              0.02 + (i & 2 ? 0.03 : -0.03), 0.35 + (i & 4 ? 0.03 : 0)});
  }
  MasterCommand master;
  master.enabled = true;
  master.velocity_c << 0.02, 0.0, 0.0;
  RobotState state;
  state.q = q;
  for (int k = 0; k < 50; ++k)
    controller.tick(k * 0.004, state, obs, master);
  const long before = test::heapAllocations();
  ASSERT_GT(before, 0) << "the operator new hook counts nothing: the test would prove nothing";
  long collision_rows = 0;
  for (int k = 50; k < 300; ++k) {
    const ControlOutput out = controller.tick(k * 0.004, state, obs, master);
    collision_rows += out.collision_rows;
    state.qd = out.command.velocity;
    state.q += state.qd * 0.004;
  }
  EXPECT_EQ(test::heapAllocations() - before, 0) << "heap allocations in 250 ticks";
  if (GetParam()) {
    EXPECT_GT(collision_rows, 0) << "the constraint made no rows: its code paths ran empty";
  }
}

INSTANTIATE_TEST_SUITE_P(Collision, ControllerAllocations, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& p) { return p.param ? "on" : "off"; });

}  // namespace
}  // namespace clearview
