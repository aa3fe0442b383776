// Tasks against finite differences (the predicted error acceleration against the simulated one), the
// joint-limit bounds in closed loop, the field-of-view barrier in closed loop, assembly and fallback.

#include "robots/simulated_dual_arm.h"
#include "servo/active_set_solver.h"
#include "servo/camera_motion_features.h"
#include "servo/fov_constraint.h"
#include "servo/image_point.h"
#include "servo/joint_limit_constraint.h"
#include "servo/master_tracking_task.h"
#include "servo/occlusion_constraint.h"
#include "servo/qp_assembly.h"
#include "servo/regulation_task.h"
#include "servo/safe_qp_solve.h"
#include "servo/servo_context.h"
#include "servo_test_support.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace clearview {
namespace {

constexpr double kH = 1e-3;
constexpr double kDt = 1.0 / 250.0;

class Tasks : public ::testing::Test {
 protected:
  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  CameraIntrinsics camera = test::testCamera();
  std::mt19937 rng{21};

  /// The QP of joint damping under the joint limits at a random state, which is returned in s.
  QpProblem dampingUnderLimits(test::RandomState& s) {
    s = test::randomState(model, rng);
    model.update(s.q, s.qd);
    JointLimitConstraint limits(&model, kDt);
    QpAssembly assembly;
    JointDampingTask damping("joint_damping", &model, 1.0);
    assembly.begin();
    assembly.addTask(damping, 1.0);
    assembly.addConstraint(limits, ConstraintRole::limits);
    return assembly.finish();
  }
};

// For y = a point feature regulated with (kp, kd): A qdd - b must equal the simulated y'' minus the desired
// y''* = -kp (y - y*) - kd y'.
TEST_F(Tasks, RegulationTaskRowsPredictTheSimulatedErrorAcceleration) {
  PointMotion feature;
  RegulationTask<2> task("point", &feature, {25.0, 10.0});
  const Eigen::Vector2d ref(100.0, 80.0);
  task.setReference(ref);
  for (int n = 0; n < 50; ++n) {
    const test::RandomState s = test::randomState(model, rng);
    model.update(s.q, s.qd);
    const Eigen::Vector3d bP = model.bMc() * Eigen::Vector3d(0.05, -0.03, 0.6);
    feature = imagePointMotionOfBasePoint(model, camera, bP, PointCarrier::world);
    TaskRows rows;
    task.compute(rows);
    ASSERT_EQ(rows.A.rows(), 2);
    Eigen::Vector2d rate, acc;
    test::differentiate<Eigen::Vector2d>(
        model, s, kH,
        [&](double) {
          const Eigen::Vector3d cP = model.bMc().inverse() * bP;
          return camera.toPixel({cP.x() / cP.z(), cP.y() / cP.z()});
        },
        rate, acc);
    const Eigen::Vector2d desired = -25.0 * (feature.value - ref) - 10.0 * rate;
    const Eigen::Vector2d residual = rows.A * s.qdd - rows.b;
    EXPECT_LT((residual - (acc - desired)).norm(), 2e-5 * std::max(1.0, acc.norm())) << residual.transpose();
  }
}

TEST_F(Tasks, AngleRegulationWrapsTheError) {
  ScalarMotion roll;
  roll.value[0] = M_PI - 0.1;
  RegulationTask<1> task("roll", &roll, {1.0, 0.0}, true);
  task.setReference(Eigen::Matrix<double, 1, 1>(-M_PI + 0.1));
  EXPECT_NEAR(task.error()[0], -0.2, 1e-12);
}

// The TCP twist's simulated rate against A qdd - b + desired, with the desired acceleration re-derived here
// from finite differences of the moving reference bRc(t) v*_c.
TEST_F(Tasks, MasterTrackingRowsPredictTheSimulatedTcpAcceleration) {
  MasterTrackingTask::Gains gains;
  MasterTrackingTask task(&model, gains);
  const Eigen::Vector3d v_ref_c(0.03, -0.02, 0.05);
  for (int n = 0; n < 50; ++n) {
    const test::RandomState s = test::randomState(model, rng);
    model.update(s.q, s.qd);
    task.holdOrientation();
    // Hold an orientation slightly off the current one so that the orientation term is exercised.
    const Eigen::Matrix3d held = task.heldOrientation();
    model.update(s.q + 0.02 * JointVector::Ones(), s.qd);
    task.holdOrientation();
    model.update(s.q, s.qd);
    task.setReference(v_ref_c);
    TaskRows rows;
    task.compute(rows);
    Vector6d rate, acc;
    test::differentiate<Vector6d>(
        model, s, kH, [&](double) { return model.tcpVelocity(ArmRole::tool); }, rate, acc);
    Eigen::Vector3d ref_rate, ref_acc;
    test::differentiate<Eigen::Vector3d>(
        model, s, kH, [&](double) { return Eigen::Vector3d(model.bMc().linear() * v_ref_c); }, ref_rate,
        ref_acc);
    const Vector6d twist = model.tcpVelocity(ArmRole::tool);
    const Eigen::AngleAxisd err(model.bMtcp(ArmRole::tool).linear() * task.heldOrientation().transpose());
    Vector6d desired;
    desired.head<3>() = ref_rate + gains.kv * (model.bMc().linear() * v_ref_c - twist.head<3>());
    desired.tail<3>() =
        -gains.orientation.kp * err.angle() * err.axis() - gains.orientation.kd * twist.tail<3>();
    const Vector6d residual = rows.A * s.qdd - rows.b;
    EXPECT_LT((residual - (rate - desired)).norm(), 1e-6 * std::max(1.0, rate.norm()));
    (void)held;
  }
}

// The orientation weight share (Controller's release of the hand, orientation_release_floor) scales the
// orientation rows' cost by w and leaves the position rows as they are.
TEST_F(Tasks, MasterTrackingOrientationWeightScalesOnlyTheOrientationRows) {
  MasterTrackingTask task(&model, {});
  const test::RandomState s = test::randomState(model, rng);
  model.update(s.q + 0.02 * JointVector::Ones(), s.qd);
  task.holdOrientation();  // an orientation off the current one: the orientation rows have an error
  model.update(s.q, s.qd);
  task.setReference({0.02, -0.01, 0.03});
  TaskRows full, half;
  task.compute(full);
  task.setOrientationWeight(0.25);
  task.compute(half);
  const Eigen::Matrix<double, 6, 1> r_full = full.A * s.qdd - full.b, r_half = half.A * s.qdd - half.b;
  EXPECT_EQ((r_half.head<3>() - r_full.head<3>()).norm(), 0.0);
  EXPECT_GT(r_full.tail<3>().norm(), 1e-3);
  EXPECT_NEAR(r_half.tail<3>().squaredNorm(), 0.25 * r_full.tail<3>().squaredNorm(),
              1e-12 * r_full.tail<3>().squaredNorm());
  task.setOrientationWeight(7.0);  // clamped to 1
  TaskRows again;
  task.compute(again);
  EXPECT_EQ((again.A - full.A).norm() + (again.b - full.b).norm(), 0.0);
}

TEST_F(Tasks, JointDampingRows) {
  const test::RandomState s = test::randomState(model, rng);
  model.update(s.q, s.qd);
  JointDampingTask task("joint_damping", &model, 3.0);
  TaskRows rows;
  task.compute(rows);
  EXPECT_EQ((rows.A * s.qdd - rows.b - (s.qdd + 3.0 * s.qd)).norm(), 0.0);
}

TEST_F(Tasks, AssemblySumsWeightedTasks) {
  const test::RandomState s = test::randomState(model, rng);
  model.update(s.q, s.qd);
  JointDampingTask damping("joint_damping", &model, 2.0);
  MasterTrackingTask tracking(&model, {});
  tracking.setReference({0.01, 0.02, 0.03});
  QpAssembly assembly(1e-6);
  assembly.begin();
  assembly.addTask(damping, 0.5);
  TaskVector w(6);
  w << 1, 2, 3, 4, 5, 6;
  assembly.addTask(tracking, w);
  const QpProblem& p = assembly.finish();
  TaskRows a, b;
  damping.compute(a);
  tracking.compute(b);
  const QpMatrix H =
      0.5 * a.A.transpose() * a.A + b.A.transpose() * w.asDiagonal() * b.A + 1e-6 * QpMatrix::Identity();
  const QpVector c = -0.5 * a.A.transpose() * a.b - b.A.transpose() * w.asDiagonal() * b.b;
  EXPECT_LT((p.H - H).norm(), 1e-12 * H.norm());
  EXPECT_LT((p.c - c).norm(), 1e-12 * std::max(1.0, c.norm()));
  EXPECT_THROW(assembly.addTask(tracking, TaskVector::Ones(3)), std::invalid_argument);
}

/// A state from which every joint can stop within its limits: |qd| <= sqrt(2 a room) on the side it moves to.
test::RandomState viableState(const DualArmModel& model, std::mt19937& rng) {
  test::RandomState s = test::randomState(model, rng, 1.0);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int i = 0; i < kDof; ++i) {
    const double room = s.qd[i] > 0 ? model.upperLimits()[i] - s.q[i] : s.q[i] - model.lowerLimits()[i];
    const double vmax =
        std::min(model.velocityLimits()[i], std::sqrt(2 * 0.95 * model.accelerationLimits()[i] * room));
    s.qd[i] = std::copysign(unit(rng) * 0.95 * vmax, s.qd[i]);
  }
  return s;
}

// From viable states, any acceleration inside the bounds, applied tick after tick, never violates a
// position, velocity or acceleration limit: the bounds are consistent and keep the QP feasible.
TEST_F(Tasks, JointLimitBoundsKeepEveryLimitInClosedLoop) {
  JointLimitConstraint limits(&model, kDt);
  std::uniform_real_distribution<double> unit(0, 1);
  long ticks = 0;
  for (int run = 0; run < 40; ++run) {
    const test::RandomState s = viableState(model, rng);
    SimulatedDualArm sim(model, s.q);
    sim.resetState(s.q, s.qd);  // start mid-motion, up to 95 % of the speed that can still stop in time
    for (int k = 0; k < 400; ++k, ++ticks) {
      const RobotState st = sim.state();
      model.update(st.q, st.qd);
      JointVector lb, ub;
      limits.bounds(lb, ub);
      ASSERT_EQ(limits.crossedJoints(), 0) << "run " << run << " tick " << k;
      ASSERT_TRUE((lb.array() <= ub.array()).all());
      // Worst case: push hard towards a bound, choosing per joint the bound that points at the nearer limit.
      JointVector qdd;
      for (int i = 0; i < kDof; ++i) {
        const double u = unit(rng);
        qdd[i] = u < 0.4 ? ub[i] : u < 0.8 ? lb[i] : lb[i] + unit(rng) * (ub[i] - lb[i]);
      }
      sim.send(test::accelerationCommand(qdd));
      sim.step(kDt);
    }
    for (FaultKind kind :
         {FaultKind::position_limit, FaultKind::velocity_limit, FaultKind::acceleration_limit})
      EXPECT_EQ(sim.faultCount(kind), 0u) << "run " << run << " " << toString(kind);
  }
  EXPECT_EQ(ticks, 40 * 400);
}

TEST_F(Tasks, JointLimitBoundsFromANonViableStateBrake) {
  JointVector q = 0.5 * (model.lowerLimits() + model.upperLimits());
  JointVector qd = JointVector::Zero();
  q[2] = model.upperLimits()[2] - 0.001;
  qd[2] = model.velocityLimits()[2];  // full speed 1 mrad before the limit: cannot stop in time
  model.update(q, qd);
  JointLimitConstraint limits(&model, kDt);
  JointVector lb, ub;
  limits.bounds(lb, ub);
  EXPECT_EQ(limits.crossedJoints(), 1);
  EXPECT_DOUBLE_EQ(lb[2], -model.accelerationLimits()[2]);
  EXPECT_DOUBLE_EQ(ub[2], lb[2]);
}

// A point pulled towards the left border by a task: with the FoV constraint (margin 30 px) it stops inside
// the margin; without it, it leaves the image. Camera arm only; the tool arm is held.
TEST_F(Tasks, FovConstraintNamesTheRowsOfEachPoint) {
  PointMotion a, b;
  a.value = Eigen::Vector2d(100.0, 200.0);
  b.value = Eigen::Vector2d(300.0, 50.0);
  ScalarMotion depth;
  depth.value[0] = 0.4;
  FovConstraint fov("fov", 9, &camera, 30.0, 10.0, 0.05);
  fov.addPoint(&a, &depth, "tool");
  fov.addPoint(&b, nullptr, "goal0");
  QpProblem problem;
  fov.apply(problem);
  ASSERT_EQ(problem.rows(), 9);
  const RowRange tool = fov.rowsOf("tool"), tool_depth = fov.rowsOf("tool.depth"), goal = fov.rowsOf("goal0");
  EXPECT_EQ(tool.first, 0);
  EXPECT_EQ(tool.count, 4);
  EXPECT_EQ(tool_depth.first, 4);
  EXPECT_EQ(tool_depth.count, 1);
  EXPECT_EQ(goal.first, 5);
  EXPECT_EQ(goal.count, 4);
  EXPECT_EQ(fov.rowsOf("goal0.depth").count, 0);  // given without depth
  EXPECT_EQ(fov.rowsOf("goal1").count, 0);
  // The named rows are the ones apply() wrote: their margins are the point's own distances to the borders
  // (h = g's barrier value at zero rates, g = -lambda^2 h).
  const double lambda2 = 100.0;
  EXPECT_NEAR(-problem.g[tool.first], lambda2 * (a.value.x() - 30.0), 1e-9);
  EXPECT_NEAR(-problem.g[goal.first + 3], lambda2 * (camera.height - 30.0 - b.value.y()), 1e-9);
  EXPECT_NEAR(-problem.g[tool_depth.first], lambda2 * (0.4 - 0.05), 1e-9);
}

TEST_F(Tasks, FovConstraintKeepsAPointInsideTheImageInClosedLoop) {
  auto run = [&](bool constrained, double& min_u) {
    JointVector q = JointVector::Zero();
    q.head<kArmDof>() << 0.0, -1.0, 0.0, 0.5, 0.0, 0.7, 0.0;
    q.tail<kArmDof>() << 0.0, -1.2, 0.0, 0.4, 0.0, 0.6, 0.0;
    model.update(q, JointVector::Zero());
    const Eigen::Vector3d bP = model.bMc() * Eigen::Vector3d(0.0, 0.0, 0.5);  // image centre, 0.5 m away
    SimulatedDualArm sim(model, q);
    PointMotion point;
    RegulationTask<2> pull("pull", &point, TaskGains::critical(4.0));
    pull.setReference(Eigen::Vector2d(-200.0, camera.v0));
    JointDampingTask damping("joint_damping", &model, 5.0);
    FovConstraint fov("fov", 9, &camera, 30.0, 10.0);
    fov.addPoint(&point, nullptr, "point");
    JointLimitConstraint limits(&model, kDt);
    ActiveSetSolver solver;
    SafeQpSolve safe(solver);
    QpAssembly assembly;
    min_u = 1e9;
    for (int k = 0; k < 1000; ++k) {
      const RobotState st = sim.state();
      model.update(st.q, st.qd);
      point = imagePointMotionOfBasePoint(model, camera, bP, PointCarrier::world);
      min_u = std::min(min_u, point.value.x());
      assembly.begin();
      assembly.addTask(pull, 1.0);
      assembly.addTask(damping, 1e-3);
      assembly.addConstraint(limits, ConstraintRole::limits);
      if (constrained) assembly.addConstraint(fov, ConstraintRole::field_of_view);
      const SafeQpResult r = safe.solve(assembly.finish(), st.qd, kDt);
      EXPECT_EQ(r.fallback, QpFallback::none) << "tick " << k;
      JointVector qdd = r.qdd;
      qdd.tail<kArmDof>().setZero();  // the tool arm does not take part (its rows are free)
      sim.send(test::accelerationCommand(qdd));
      sim.step(kDt);
    }
    return sim.faultCount(FaultKind::position_limit) + sim.faultCount(FaultKind::velocity_limit);
  };
  double free_min = 0, constrained_min = 0;
  EXPECT_EQ(run(false, free_min), 0u);
  EXPECT_EQ(run(true, constrained_min), 0u);
  std::printf("leftmost u of the point: without FoV constraint %.1f px, with it %.1f px (margin 30 px)\n",
              free_min, constrained_min);
  EXPECT_LT(free_min, 0.0);
  EXPECT_GT(constrained_min, 30.0 - 0.5);
}

// Roles are declared where a constraint is added and read back by role; a second constraint of a role that
// SafeQpSolve takes one range for is refused; every row names what it guards.
TEST_F(Tasks, AssemblyKeepsRolesAndRowsNameWhatTheyGuard) {
  test::RandomState s = test::randomState(model, rng);
  model.update(s.q, s.qd);
  PointMotion tool, goal;
  ScalarMotion tool_depth;
  tool_depth.value[0] = 0.4;
  FovConstraint fov("fov_all", 9, &camera, 20.0, 10.0, 0.15), other("fov_goal", 9, &camera, 20.0, 10.0);
  fov.addPoint(&tool, &tool_depth, "tool");
  fov.addPoint(&goal, nullptr, "goal0");
  JointLimitConstraint limits(&model, kDt);
  QpAssembly assembly;
  assembly.begin();
  assembly.addConstraint(limits, ConstraintRole::limits);
  assembly.addConstraint(fov, ConstraintRole::field_of_view);
  assembly.addConstraint(other, ConstraintRole::protects_view);
  EXPECT_THROW(assembly.addConstraint(other, ConstraintRole::protects_view), std::logic_error);
  assembly.finish();
  ASSERT_EQ(assembly.constraintCount(), 3);
  EXPECT_EQ(assembly.report(1).role, ConstraintRole::field_of_view);
  EXPECT_EQ(assembly.rowsOf(ConstraintRole::field_of_view).first, 0);  // the limits are bounds: no rows
  EXPECT_EQ(assembly.rowsOf(ConstraintRole::field_of_view).count, 9);
  EXPECT_EQ(assembly.rowsOf(ConstraintRole::protects_view).first, 9);
  EXPECT_EQ(assembly.rowsOf(ConstraintRole::safety).count, 0);
  EXPECT_EQ(fov.describeRow(0), "tool: u >= 20 px");
  EXPECT_EQ(fov.describeRow(3), "tool: v <= " + std::to_string(static_cast<int>(camera.height - 20)) + " px");
  EXPECT_EQ(fov.describeRow(4), "tool: depth >= 0.15 m");
  EXPECT_EQ(fov.describeRow(6), "goal0: u <= " + std::to_string(static_cast<int>(camera.width - 20)) + " px");
  EXPECT_EQ(fov.describeRow(9), "fov_all row 9");  // past the block
}

TEST_F(Tasks, ConstraintsDeclareTheirRowCapacityAndTheControllersQpIsSizedFromIt) {
  // A constraint refuses inputs beyond the capacity it declared, and with all of them its rows fill it.
  FovConstraint fov("fov", 2, &camera, 20.0, 10.0, 0.15);
  PointMotion a, b;
  fov.addPoint(&a, nullptr, "a");
  fov.addPoint(&b, nullptr, "b");
  EXPECT_THROW(fov.addPoint(&a, nullptr, "c"), std::logic_error);
  EXPECT_EQ(fov.maxRows(), fov.rowCapacity());
  OcclusionConstraint occlusion("occlusion", OcclusionConfig(), 1, 2, 24);
  EXPECT_EQ(occlusion.rowCapacity(), 48);
  OcclusionConfig sides;
  sides.side_row_spacing = 0.06;
  occlusion.setConfig(sides);
  EXPECT_EQ(occlusion.rowCapacity(), 3 * 48);  // the minimiser's row and the two beside it, per edge
  EXPECT_THROW(occlusion.setProtectedPoints(std::vector<ProtectedPoint>(3)), std::logic_error);
  // The controller's QP holds the most that ServoConstraints::addTo registers in any state: the tool's
  // FoV rows, the occlusion's and the collision pairs'; without a layer, without its rows.
  for (bool collision : {true, false}) {
    for (OcclusionMode mode : {OcclusionMode::robust, OcclusionMode::off}) {
      ControllerConfig config;
      config.collision_config.enabled = collision;
      config.occlusion = mode;
      const ServoContext c(model, camera, config);
      const int expected = c.constraints.fov_all.rowCapacity() +
                           (mode == OcclusionMode::off ? 0 : c.constraints.occlusion.rowCapacity()) +
                           (collision ? c.constraints.collision.rowCapacity() : 0);
      EXPECT_EQ(c.assembly.problem().capacity(), expected) << "collision " << collision;
      EXPECT_GT(c.constraints.occlusion.rowCapacity(), 0);
      EXPECT_GT(c.constraints.collision.rowCapacity(), 0);
    }
  }
}

TEST_F(Tasks, SafeSolveRelaxesAnInfeasibleQpAndBrakesOnBadData) {
  test::RandomState s;
  QpProblem p = dampingUnderLimits(s);
  QpRow row = QpRow::Zero();
  row[0] = 1.0;
  p.appendRow(row, 1e3);   // qdd_0 >= 1000: beyond the bounds
  p.appendRow(-row, 1e3);  // and qdd_0 <= -1000
  ActiveSetSolver solver;
  SafeQpSolve safe(solver);
  const SafeQpResult r = safe.solve(p, s.qd, kDt);
  EXPECT_EQ(r.status, QpStatus::infeasible);
  EXPECT_EQ(r.fallback, QpFallback::relaxed);
  EXPECT_EQ(r.relaxed_rows, 2);
  EXPECT_TRUE(((r.qdd - p.lower).array() >= -1e-9).all() && ((p.upper - r.qdd).array() >= -1e-9).all());

  p.H(0, 0) = NAN;
  const SafeQpResult b = safe.solve(p, s.qd, kDt);
  EXPECT_EQ(b.fallback, QpFallback::brake);
  EXPECT_TRUE(b.qdd.allFinite());
  const JointVector brake = (-s.qd / kDt).cwiseMin(p.upper).cwiseMax(p.lower);
  EXPECT_LT((b.qdd - brake).norm(), 1e-12);
}

// Degrading by priority: a protected row (as the occlusion rows are) that conflicts with a lower one (as a
// FoV row) stays in force; only the lower row is relaxed, to what braking satisfies.
TEST_F(Tasks, SafeSolveRelaxesLowerRowsBeforeProtectedOnes) {
  test::RandomState s;
  QpProblem p = dampingUnderLimits(s);
  const JointVector brake = (-s.qd / kDt).cwiseMin(p.upper).cwiseMax(p.lower);
  const double range = p.upper[1] - p.lower[1], a = brake[1] - 0.1 * range;
  QpRow row = QpRow::Zero();
  row[1] = 1.0;
  const int protected_row = p.rows();
  p.appendRow(row, a);                    // protected: qdd_1 >= a (braking satisfies it)
  p.appendRow(-row, -(a - 0.1 * range));  // lower: qdd_1 <= a - 0.1 range, in conflict with it
  ActiveSetSolver solver;
  SafeQpSolve safe(solver);
  const SafeQpResult r = safe.solve(p, s.qd, kDt, {protected_row, 1});
  EXPECT_EQ(r.status, QpStatus::infeasible);
  ASSERT_EQ(r.fallback, QpFallback::relaxed_lower);
  EXPECT_EQ(r.relaxed_rows, 1);
  EXPECT_GE(r.qdd[1], a - 1e-9) << "the protected row holds";
  EXPECT_LE(r.qdd[1], brake[1] + 1e-9) << "the lower row is no worse than braking";
  EXPECT_TRUE(safe.relaxed(p, protected_row + 1));
  EXPECT_FALSE(safe.relaxed(p, protected_row));
  // Without a protected range every violated row is relaxed alike (the previous behaviour).
  EXPECT_EQ(safe.solve(p, s.qd, kDt).fallback, QpFallback::relaxed);
}

}  // namespace
}  // namespace clearview
