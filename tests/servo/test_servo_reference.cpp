// The state the controller solves from (servo/servo_reference.h): on an ideal servo it is the robot's own
// state to the last bit; on a servo that follows through a lag, commands built on it stay within the
// acceleration limits where commands built on the feedback do not; a robot that stops following is taken
// again from its feedback.
#include "servo/servo_reference.h"

#include "../common/test_data.h"
#include "robots/dual_arm_model.h"
#include "robots/simulated_dual_arm.h"

#include <gtest/gtest.h>

#include <cmath>

namespace clearview {
namespace {

constexpr double kDt = 0.004;
constexpr int kLatency = 3;

/// Accelerations at `share` of the limits, their sign turning every `half_period` ticks (as a QP at its
/// bounds does), each joint at its own phase.
JointVector bangBang(const DualArmModel& model, int k, double share, int half_period) {
  JointVector qdd;
  for (int i = 0; i < kDof; ++i)
    qdd[i] = share * model.accelerationLimits()[i] * (((k + 7 * i) / half_period) % 2 == 0 ? 1.0 : -1.0);
  return qdd;
}

JointVector midRange(const DualArmModel& model) {
  return 0.5 * (model.lowerLimits() + model.upperLimits());
}

/// One tick as the controller ends it (Controller::finishOutput): the command for the state solved from,
/// velocity qd + qdd dt with the acceleration, sent; the predictor and the reference told; the robot stepped.
void sendAndStep(SimulatedDualArm& robot, LatencyPredictor& predictor, ServoReference& reference,
                 const JointVector& qd, const JointVector& qdd) {
  JointCommand command;
  command.acceleration = qdd;
  command.velocity = qd + qdd * kDt;
  command.has_acceleration = true;
  robot.send(command);
  reference.executed(predictor.sent(qdd), kDt);
  robot.step(kDt);
}

TEST(ServoReference, OnAnIdealServoItIsTheRobotsStateToTheLastBit) {
  const DualArmModel model = DualArmModel::load(test::yumiModelFile());
  SimulatedDualArmConfig config;
  config.latency_ticks = kLatency;
  SimulatedDualArm robot(model, midRange(model), config);
  ServoReference reference(0.1, 25);
  LatencyPredictor predictor(kLatency);
  for (int k = 0; k < 600; ++k) {
    const RobotState measured = robot.state();
    const RobotState s = reference.state(measured, predictor, kDt);
    EXPECT_EQ(reference.gap(), 0.0) << "tick " << k;
    EXPECT_FALSE(reference.reseeded()) << "tick " << k;
    // The very state the feedback moved on by the commands in flight gives: nothing changes on such a servo.
    const RobotState from_feedback = predictor.predict(measured, kDt);
    EXPECT_EQ(s.q, from_feedback.q) << "tick " << k;
    EXPECT_EQ(s.qd, from_feedback.qd) << "tick " << k;
    const JointVector qdd = bangBang(model, k, 0.5, 40);
    sendAndStep(robot, predictor, reference, s.qd, qdd);
  }
  EXPECT_GT(robot.state().qd.cwiseAbs().maxCoeff(), 0.1);  // it moved
  for (FaultKind kind : {FaultKind::position_limit, FaultKind::velocity_limit, FaultKind::acceleration_limit,
                         FaultKind::invalid_command})
    EXPECT_EQ(robot.faultCount(kind), 0u) << toString(kind);
}

/// A servo that follows its velocity reference through a lag of `lag_s`, commanded at the acceleration
/// limits; the state the commands are built on is the reference's (`from_reference`) or the feedback moved on
/// by the commands in flight. Returns the acceleration clamps and, through `end_gap`, the largest joint gap
/// between the robot and the reference at the end of a rest, through `reseeds` the reference's re-seeds.
size_t laggedServoClamps(double lag_s, bool from_reference, double* end_gap, int* reseeds = nullptr) {
  const DualArmModel model = DualArmModel::load(test::yumiModelFile());
  SimulatedDualArmConfig config;
  config.latency_ticks = kLatency;
  config.lag_s = lag_s;
  SimulatedDualArm robot(model, midRange(model), config);
  // A tolerance under the lag's trail (0.06 s at 0.6 rad/s): the window, not the tolerance, lets it trail.
  ServoReference reference(0.01, 25);
  LatencyPredictor predictor(kLatency);
  if (reseeds) *reseeds = 0;
  constexpr int kMoving = 400, kTicks = 700;  // then at rest for 1.2 s, 40 lag time constants
  RobotState last;
  for (int k = 0; k < kTicks; ++k) {
    const RobotState measured = robot.state();
    last = from_reference ? reference.state(measured, predictor, kDt) : predictor.predict(measured, kDt);
    if (reseeds && reference.reseeded()) ++*reseeds;
    // From kMoving on the reference brakes to rest as fast as the bounds allow, then stays there.
    JointVector qdd = k < kMoving ? bangBang(model, k, 1.0, 20) : JointVector(-last.qd / kDt);
    qdd = qdd.cwiseMax(-model.accelerationLimits()).cwiseMin(model.accelerationLimits());
    sendAndStep(robot, predictor, reference, last.qd, qdd);
  }
  *end_gap = (robot.state().q - last.q).cwiseAbs().maxCoeff();
  return robot.faultCount(FaultKind::acceleration_limit);
}

TEST(ServoReference, ALaggedServoFollowsItsCommandsWithinTheLimitsAndEndsWhereTheyEnd) {
  for (double lag : {0.002, 0.005, 0.030, 0.060}) {
    double gap = 0.0;
    int reseeds = 0;
    EXPECT_EQ(laggedServoClamps(lag, true, &gap, &reseeds), 0u) << "lag " << lag;
    EXPECT_LT(gap, 1e-6) << "lag " << lag;
    EXPECT_EQ(reseeds, 0) << "lag " << lag;
  }
  // Built on the feedback moved on by the commands in flight, a servo with a short lag is asked for more
  // than its limits: the command's velocity is the feedback's plus the latency's worth of accelerations,
  // of which the servo closes most in one tick.
  double gap = 0.0;
  EXPECT_GT(laggedServoClamps(0.005, false, &gap), 100u);
}

TEST(ServoReference, ARobotThatStopsFollowingIsTakenAgainFromTheFeedback) {
  const DualArmModel model = DualArmModel::load(test::yumiModelFile());
  ServoReference reference(0.05, 25);
  LatencyPredictor predictor(kLatency);
  RobotState held;  // the robot does not move, whatever it is sent
  held.q = midRange(model);
  JointVector qdd = JointVector::Zero();
  qdd[0] = 2.0;
  bool reseeded = false;
  int k = 0;
  for (; k < 200 && !reseeded; ++k) {
    const RobotState s = reference.state(held, predictor, kDt);
    reseeded = reference.reseeded();
    if (reseeded) {
      const RobotState from_feedback = predictor.predict(held, kDt);
      EXPECT_EQ(s.q, from_feedback.q);
      EXPECT_EQ(s.qd, from_feedback.qd);
      EXPECT_GT(reference.gap(), 0.05);
    } else {
      EXPECT_LE(reference.gap(), 0.05);
    }
    reference.executed(predictor.sent(qdd), kDt);
  }
  EXPECT_TRUE(reseeded);
  // 0.05 rad at 2 rad/s^2 from rest: sqrt(2 * 0.05 / 2) = 0.22 s of reference, 56 ticks, and then it is
  // still near the references of the window, 28 ticks (the latency and 25) before.
  EXPECT_NEAR(k, 56 + 28, 2);
}

}  // namespace
}  // namespace clearview
