#pragma once
/// \file controller.h
/// The shared-autonomy controller: one call per control tick, everything passed in, no clock of its own.

#include "robots/robot.h"
#include "servo/fsm.h"
#include "servo/latency_predictor.h"
#include "servo/qp_solver.h"
#include "servo/safe_qp_solve.h"
#include "servo/servo_controller.h"
#include "servo/servo_lag.h"
#include "servo/servo_reference.h"
#include "servo/slide_around.h"

#include <array>
#include <memory>

namespace clearview {

/// Runs the FSM (qp-fsm, qp-no-occlusion) on a QP per tick. Allocation-free after the first tick except for
/// the point lists handed to the constraints.
class Controller final : public ServoController {
 public:
  Controller(const DualArmModel& model, const CameraIntrinsics& camera, const ControllerConfig& config);

  /// One tick at time t (s) from the robot state, the latest observation and the master's command.
  ControlOutput tick(double t, const RobotState& robot, const Observation& observation,
                     const MasterCommand& master) override;

  FsmStateId state() const { return current_->id(); }
  /// Why the last tick's QP fell back (out from the last tick): "<solver status>:<relaxed constraints>", e.g.
  /// "infeasible:fov+occlusion", with "/brake" when the relaxed QP failed too. Allocates: for the log only.
  std::string failureCause(const ControlOutput& out) const override;
  std::string failureRows(const ControlOutput& out, int max_rows = 12) const override;
  const ServoContext& context() const { return context_; }
  const QpProblem* lastProblem() const override { return &context_.assembly.problem(); }

 private:
  const FsmState& stateObject(FsmStateId id) const;
  void enter(FsmStateId id, double t);
  /// Assembles `state`'s (or the camera hold's) QP, solves it into out and sets facts_ from the solution.
  void solveCurrent(const FsmState& state, const JointVector& qd, ControlOutput& out);
  void solveHold(const JointVector& qd, ControlOutput& out);
  void solveAssembled(const JointVector& qd, ControlOutput& out);
  /// The master tracking's reference from the operator's command (with the slide's way round) and the
  /// operator's release; returns the slide's time (us).
  double shapeReference(const MasterCommand& master, ControlOutput& out);
  /// The FSM's step at t: S_O's yield, or the current state's transition (S_O's exit probed). True when
  /// the probe's solve is the tick's (out holds it).
  bool step(double t, const JointVector& qd, ControlOutput& out, double& probe_us);
  /// Leaving S_O for `next` only if next's own QP, solved now, shows no risk; else the context's tick state
  /// is put back (ServoTickState) and probe_us is the rejected solve's time. True when the exit was taken
  /// (out holds its solve).
  bool probeExit(FsmStateId next, double t, const JointVector& qd, ControlOutput& out, double& probe_us);
  /// The tick's output after the solve: the FSM's figures, the snapshot, the command for the predicted
  /// velocity qd.
  void finishOutput(const JointVector& qd, ControlOutput& out);
  /// ReleaseMemory::operator_release from this tick's master reference (camera frame, m/s) and the TCP's
  /// velocity at the predicted state; `excused`: the tool is held off a surface (not released for that).
  void updateOperatorRelease(const Eigen::Vector3d& reference_c, bool excused);
  /// The master tracking's orientation weight and reference while the held tool goes nowhere
  /// (ControllerConfig::orientation_release_floor).
  void updateOrientationRelease(const MasterCommand& master);
  /// Whether this tick judges a stall while the tool slides (ControllerConfig::stall_release_sliding).
  bool slidingStallJudged() const;
  /// The camera-frame command `v_c` without its parts that push into the surfaces holding the tool
  /// (held_normals_); `bRc` the camera's orientation in the base frame.
  Eigen::Vector3d alongHeldSurfaces(const Eigen::Vector3d& v_c, const Eigen::Matrix3d& bRc) const;
  /// From the solved rows of the field of view: its margin and whether the tool's rows hold (S_C's abort).
  void readFieldOfView(const QpProblem& problem, const ConstraintReport& r, ControlOutput& out);
  /// From the solved safety rows: the distances, whether the tool slides and the normals holding it.
  void readSafety(const QpProblem& problem, const ConstraintReport& r, ControlOutput& out);
  /// TickFacts::occlusion_trigger from the solved problem's occlusion block `r`, over the scene's objects
  /// (not the tool arm's links); also whether one of their rows is active and their smallest margin.
  int occlusionTrigger(const QpProblem& problem, const ConstraintReport& r, const JointVector& qdd,
                       bool& active, double& margin) const;

  ServoContext context_;
  LatencyPredictor predictor_;
  ServoReference reference_;
  ServoLagEstimator lag_;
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
  ServoTickState before_probe_;  ///< the context's tick state before an S_O exit probe (probeExit)
  SlideMemory slide_memory_;     ///< the way round the slide took last tick
  bool was_sliding_ = false;     ///< the last tick's ControlOutput::sliding
  double held_stall_s_ = 0.0;    ///< how long the held tool has gone nowhere, s (orientation_release_floor)
  /// The TCP's positions of the last kTrailTicks ticks (base frame), a ring: 0.5 s at 250 Hz.
  static constexpr int kTrailTicks = 125;
  std::array<Eigen::Vector3d, kTrailTicks> tcp_trail_;
  int trail_next_ = 0, trail_count_ = 0;
  double orientation_release_ = 1.0;  ///< the tracking's orientation weight share (orientation_release_floor)
  /// The last tick's tool contacts that held with equality (objects and the table): their normals, base
  /// frame, pointing out of the surface (SlidingStall::tangent judges the command's part along them).
  std::array<Eigen::Vector3d, 8> held_normals_;
  int held_count_ = 0;
};

}  // namespace clearview
