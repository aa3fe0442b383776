// An object reported lost by the tracker: the controller brakes the camera arm to rest while the tool arm
// keeps following the master, and resumes the FSM when vision returns. The operator's release brakes it too
// (release_camera_hold).

#include "servo/active_set_solver.h"
#include "servo/controller.h"
#include "servo/fsm.h"
#include "servo/safe_qp_solve.h"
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

/// How far S_A's joint accelerations of the camera arm lie from the hold's braking (rad/s^2: the camera_hold
/// task's residual, qdd_c + camera_hold_gain qd_c), with the operator's release at `release` (1: none) and
/// ControllerConfig::release_camera_hold at `hold`, the camera arm moving at 0.2 rad/s a joint.
double brakingResidual(double hold, double release) {
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  const CameraIntrinsics cam = test::testCamera();
  ControllerConfig config;
  config.release_camera_hold = hold;
  ServoContext c(model, cam, config);
  JointVector qd = JointVector::Zero();
  qd.head<kArmDof>().setConstant(0.2);
  c.model.update(test::scenarioJoints(), qd);
  Observation obs;
  obs.goal_count = 4;
  for (int i = 0; i < 4; ++i)
    obs.goal[i] = test::observePoint(
        cam, {0.05 + (i == 1 || i == 2 ? 0.02 : -0.02), -0.02 + (i >= 2 ? 0.02 : -0.02), 0.45});
  c.updateFeatures(obs);
  const ApproachState approach;
  approach.start(c);
  c.memory.release.operator_release = release;
  c.assembly.begin();
  approach.assemble(c);
  const QpProblem& problem = c.assembly.finish();
  ActiveSetSolver solver;
  SafeQpSolve safe(solver, problem.capacity());
  const SafeQpResult r = safe.solve(problem, qd, c.dt);
  EXPECT_EQ(r.fallback, QpFallback::none);
  return (r.qdd + config.camera_hold_gain * qd).head<kArmDof>().norm();
}

// While the operator's release holds the image tasks back, release_camera_hold brakes the camera arm (the
// camera_hold task weighed by it times the release's depth, fsm.cpp addReleaseHold): the camera arm's
// accelerations come nearer the braking ones, the more so the larger the hold; without a release, or with
// the hold at 0 (the default), the hold adds nothing. (The release also weighs the image tasks down, so
// the comparisons are at one release.) Before, only a whole run showed it (the cluttered family's case 109,
// whose unbraked swing no longer happens: Liveness.TheSwingingReleaseCaseReachesTheGoalUntouchedBraked).
TEST(ControllerHold, AReleasedCameraArmIsBraked) {
  for (const double release : {0.0, 0.5}) {
    const double without = brakingResidual(0.0, release), with = brakingResidual(0.01, release),
                 more = brakingResidual(0.02, release);
    std::printf("release %.1f: braking residual %.4f rad/s^2 without the hold, %.4f at 0.01, %.4f at 0.02\n",
                release, without, with, more);
    EXPECT_LT(with, 0.9 * without) << release;
    EXPECT_LT(more, with) << release;
  }
  EXPECT_NEAR(brakingResidual(0.01, 1.0), brakingResidual(0.0, 1.0), 1e-12);  // no release: nothing added
}

}  // namespace
}  // namespace clearview
