#pragma once
/// \file controller.h
/// The shared-autonomy controller: one call per control tick, everything passed in, no clock of its own.

#include "robots/robot.h"
#include "servo/fsm.h"
#include "servo/latency_predictor.h"
#include "servo/qp_solver.h"
#include "servo/safe_qp_solve.h"

#include <array>
#include <memory>

namespace clearview {

/// What one tick produced, for the robot and for the log.
struct ControlOutput {
  JointCommand command;  ///< velocity q_dot + q_ddot dt, with the acceleration
  FsmStateId state = FsmStateId::setup;
  bool state_changed = false;
  SafeQpResult qp;
  double build_us = 0.0;
  int qp_rows = 0;
  bool occlusion_active = false;
  bool tool_fov_active = false;
  bool holding = false;          ///< an object is lost: the camera arm is being held (assembleCameraHold)
  double fov_margin = INFINITY;  ///< px, smallest over the FoV rows of this tick
  double occlusion_margin = INFINITY;  ///< px, smallest signed distance to the occluder boundary
  long inside_events = 0;              ///< entries of a protected point into the occluder polygon so far
  double path_clearance = INFINITY;    ///< px, pathClearance() of the tool -> goal segment (docs/fsm.md)
};

/// Runs the FSM (qp-fsm, qp-no-occlusion) on a QP per tick. Allocation-free after the first tick except for
/// the point lists handed to the constraints.
class Controller {
 public:
  Controller(const DualArmModel& model, const CameraIntrinsics& camera, const ControllerConfig& config);

  /// One tick at time t (s) from the robot state, the latest observation and the master's command.
  ControlOutput tick(double t, const RobotState& robot, const Observation& observation,
                     const MasterCommand& master);

  FsmStateId state() const { return current_->id(); }
  /// Why the last tick's QP fell back (out from the last tick): "<solver status>:<relaxed constraints>", e.g.
  /// "infeasible:fov+occlusion", with "/brake" when the relaxed QP failed too. Allocates: for the log only.
  std::string failureCause(const ControlOutput& out) const;
  const ServoContext& context() const { return context_; }
  const QpProblem& lastProblem() const { return context_.assembly.problem(); }

 private:
  const FsmState& stateObject(FsmStateId id) const;
  void enter(FsmStateId id, double t);
  /// Assembles `state`'s (or the camera hold's) QP, solves it into out and sets facts_ from the solution.
  void solveCurrent(const FsmState& state, const JointVector& qd, ControlOutput& out);
  void solveHold(const JointVector& qd, ControlOutput& out);
  void solveAssembled(const JointVector& qd, ControlOutput& out);

  ServoContext context_;
  LatencyPredictor predictor_;
  std::unique_ptr<QpSolver> solver_;
  SafeQpSolve safe_;
  SetupState setup_;
  ApproachState approach_;
  ConclusionState conclusion_;
  OcclusionAvoidanceState occlusion_;
  const FsmState* current_;
  double entered_at_ = 0.0;
  bool started_ = false;
  TickFacts facts_;
};

}  // namespace clearview
