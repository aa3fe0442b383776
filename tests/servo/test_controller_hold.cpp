// An object reported lost by the tracker: the controller brakes the camera arm to rest while the tool arm
// keeps following the master, and resumes the FSM when vision returns.

#include "servo/controller.h"
#include "servo_test_support.h"

#include <gtest/gtest.h>

namespace clearview {
namespace {

TEST(ControllerHold, ALostObjectBrakesTheCameraArmAndKeepsTeleoperation) {
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  ControllerConfig config;
  Controller controller(model, test::testCamera(), config);
  const JointVector q = test::scenarioJoints();
  const CameraIntrinsics cam = test::testCamera();
  Observation obs;
  auto observe = [&](const Eigen::Vector3d& c) { return test::observePoint(cam, c); };
  obs.goal_count = 4;
  for (int i = 0; i < 4; ++i)
    obs.goal[i] = observe({0.05 + (i == 1 || i == 2 ? 0.02 : -0.02), -0.02 + (i >= 2 ? 0.02 : -0.02), 0.45});
  MasterCommand master;
  master.enabled = true;
  master.velocity_c << 0.02, 0.0, 0.0;
  RobotState state;
  state.q = q;
  const double dt = 0.004;
  auto run = [&](int from, int to) {
    ControlOutput out;
    for (int k = from; k < to; ++k) {
      out = controller.tick(k * dt, state, obs, master);
      state.qd = out.command.velocity;
      state.q += state.qd * dt;
    }
    return out;
  };
  // S_S moves the camera arm towards its references.
  ControlOutput out = run(0, 100);
  EXPECT_FALSE(out.holding);
  const double moving = state.qd.head<kArmDof>().norm();
  ASSERT_GT(moving, 0.02) << "the camera arm should be moving before the goal is lost";
  const FsmStateId before = out.state;

  // The goal is lost: its points are invalid and it is reported.
  for (int i = 0; i < 4; ++i)
    obs.goal[i].valid = false;
  obs.goal_lost = true;
  out = run(100, 350);  // 1 s
  EXPECT_TRUE(out.holding);
  EXPECT_EQ(out.state, before) << "the FSM must keep its state while holding";
  EXPECT_LT(state.qd.head<kArmDof>().norm(), 0.01 * moving) << "the camera arm is not at rest";
  // The tool arm still follows the master: its TCP velocity in the camera frame is the reference.
  model.update(state.q, state.qd);
  const Eigen::Vector3d tcp_c = model.bMc().linear().transpose() * model.tcpVelocity(ArmRole::tool).head<3>();
  EXPECT_LT((tcp_c - master.velocity_c).norm(), 0.002) << tcp_c.transpose();

  // Vision returns: the hold ends.
  for (int i = 0; i < 4; ++i)
    obs.goal[i].valid = true;
  obs.goal_lost = false;
  out = run(350, 360);
  EXPECT_FALSE(out.holding);
}

}  // namespace
}  // namespace clearview
