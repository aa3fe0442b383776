#include "servo/controller.h"

#include <limits>

namespace clearview {
namespace {

/// Does any row of the report hold with equality at qdd?
bool anyActive(const QpProblem& p, const ConstraintReport& r, const JointVector& qdd, double tol,
               int first = 0, int count = -1) {
  const int begin = r.first_row + first;
  const int end = count < 0 ? r.first_row + r.rows : std::min(r.first_row + r.rows, begin + count);
  for (int i = begin; i < end; ++i)
    if (p.E.row(i).dot(qdd) - p.g[i] <= tol * (1.0 + std::abs(p.g[i]))) return true;
  return false;
}

}  // namespace

Controller::Controller(const DualArmModel& model, const CameraIntrinsics& camera,
                       const ControllerConfig& config)
    : context_(model, camera, config),
      predictor_(config.command_latency_ticks),
      solver_(createQpSolver(config.solver)),
      safe_(*solver_),
      current_(&setup_) {}

const FsmState& Controller::stateObject(FsmStateId id) const {
  switch (id) {
    case FsmStateId::setup:
      return setup_;
    case FsmStateId::approach:
      return approach_;
    case FsmStateId::conclusion:
      return conclusion_;
    case FsmStateId::occlusion:
      return occlusion_;
  }
  return setup_;
}

void Controller::enter(FsmStateId id, double t) {
  current_ = &stateObject(id);
  entered_at_ = t;
  current_->start(context_);
}

ControlOutput Controller::tick(double t, const RobotState& robot, const Observation& observation,
                               const MasterCommand& master) {
  ServoContext& c = context_;
  ControlOutput out;
  // Solve for the state in which this tick's command will be executed (see LatencyPredictor).
  c.model.update(robot.q, robot.qd);
  const RobotState predicted = predictor_.predict(robot, c.dt);
  if (predictor_.latency() > 0) {
    const Eigen::Isometry3d bMc_now = c.model.bMc();
    c.model.update(predicted.q, predicted.qd);
    c.updateFeatures(LatencyPredictor::moveObservation(observation, c.camera, bMc_now, c.model.bMc(),
                                                       predictor_.latency() * c.dt));
  } else {
    c.updateFeatures(observation);
  }
  c.tracking.setReference(master.enabled ? master.velocity_c : Eigen::Vector3d::Zero());

  out.holding = observation.goal_lost || observation.occluder_lost;
  if (!started_) {
    enter(FsmStateId::setup, t);
    started_ = true;
  } else if (out.holding) {
    entered_at_ += c.dt;  // the time spent holding does not count as time in the state
  } else {
    facts_.time_in_state = t - entered_at_;
    if (const auto next = current_->transition(c, facts_)) {
      enter(*next, t);
      out.state_changed = true;
    }
  }

  c.assembly.begin();
  if (out.holding)
    assembleCameraHold(c);
  else
    current_->assemble(c);
  const QpProblem& problem = c.assembly.finish();
  out.build_us = c.assembly.buildMicroseconds();
  out.qp = safe_.solve(problem, predicted.qd, c.dt);
  predictor_.sent(out.qp.qdd);
  out.qp_rows = problem.rows();

  // Which constraints hold with equality: the FSM's t_SA->SO, t_SC->SO and t_SC->SS.
  facts_ = TickFacts();
  for (int i = 0; i < c.assembly.constraintCount(); ++i) {
    const ConstraintReport& r = c.assembly.report(i);
    if (r.constraint == &c.occlusion) {
      facts_.occlusion_active = anyActive(problem, r, out.qp.qdd, c.config.active_tolerance);
      out.occlusion_margin = r.margin;
    } else if (r.constraint == &c.fov_all || r.constraint == &c.fov_goal) {
      out.fov_margin = r.margin;
      // The tool's rows come first in fov_all (4 rows).
      if (r.constraint == &c.fov_all && c.tool_projectable)
        facts_.tool_fov_active = anyActive(problem, r, out.qp.qdd, c.config.active_tolerance, 0, 4);
    }
  }
  out.occlusion_active = facts_.occlusion_active;
  out.tool_fov_active = facts_.tool_fov_active;
  out.inside_events = c.occlusion.insideEvents();
  out.state = current_->id();
  out.command.acceleration = out.qp.qdd;
  out.command.velocity = predicted.qd + out.qp.qdd * c.dt;
  out.command.has_acceleration = true;
  return out;
}

}  // namespace clearview
