#include "servo/controller.h"

#include "core/stall.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace clearview {
namespace {

/// s: how far the joint feedback may trail the controller's reference before the robot counts as not
/// following it (ServoReference): a servo's lag. EGM cells answer within 25 ms
/// (docs/calibration.md); the robot-response family draws lags of up to 40 ms.
constexpr double kReferenceWindow = 0.1;

/// One tick of a release that fades while a stall lasts and recovers once it ends: after stall_window s
/// of stall (`stall_s` counts it) `release` falls towards `floor` within stall_release_time s, and it
/// climbs back to 1 within stall_release_recovery s of ticks without one.
void stepRelease(bool stalled, double dt, const ControllerConfig& config, double floor, double& stall_s,
                 double& release) {
  stall_s = stalled ? stall_s + dt : 0.0;
  if (stall_s >= config.stall_window)
    release = std::max(floor, release - dt / config.stall_release_time);
  else if (!stalled)
    release = std::min(1.0, release + dt / config.stall_release_recovery);
}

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
      reference_(config.reference_tolerance,
                 static_cast<int>(std::ceil(kReferenceWindow * config.control_rate_hz))),
      lag_(config.command_latency_ticks),
      solver_(createQpSolver(config.solver)),
      safe_(*solver_, context_.assembly.problem().capacity()),
      current_(&setup_),
      before_probe_(context_) {}

void Controller::solveCurrent(const FsmState& state, const JointVector& qd, ControlOutput& out) {
  context_.assembly.begin();
  state.assemble(context_);
  solveAssembled(qd, out);
}

void Controller::solveHold(const JointVector& qd, ControlOutput& out) {
  context_.assembly.begin();
  assembleCameraHold(context_);
  solveAssembled(qd, out);
}

void Controller::solveAssembled(const JointVector& qd, ControlOutput& out) {
  ServoContext& c = context_;
  const QpProblem& problem = c.assembly.finish();
  out.build_us = c.assembly.buildMicroseconds();
  // Degrade by role (SafeQpSolve): the rows protecting the view are relaxed after the others, the safety
  // ones last.
  out.qp = safe_.solve(problem, qd, c.dt, c.assembly.rowsOf(ConstraintRole::protects_view),
                       c.assembly.rowsOf(ConstraintRole::safety));
  out.qp_rows = problem.rows();

  // Which constraints hold with equality: the FSM's t_SA->SO, t_SC->SO and t_SC->SS.
  const double time_in_state = facts_.time_in_state;
  facts_ = TickFacts();
  facts_.time_in_state = time_in_state;
  // What the rows of each role tell (a refused exit probe's solve wrote them too).
  out.occlusion_margin = out.fov_margin = INFINITY;
  out.collision_rows = 0;
  out.min_arm_distance = out.min_object_distance = INFINITY;
  out.sliding = false;
  held_count_ = 0;
  for (int i = 0; i < c.assembly.constraintCount(); ++i) {
    const ConstraintReport& r = c.assembly.report(i);
    switch (r.role) {
      case ConstraintRole::limits:
        break;
      case ConstraintRole::field_of_view:
        readFieldOfView(problem, r, out);
        break;
      case ConstraintRole::protects_view:
        // S_O is entered for the scene's objects only: the tool arm's links follow the operator's tool,
        // S_O's recipe (send the occluder's image away) has nothing to act on there, and their rows keep
        // guarding the tool and the goal in every state (docs/decisions.md, "S_O is entered for the
        // scene's objects only").
        facts_.occlusion_trigger =
            occlusionTrigger(problem, r, out.qp.qdd, facts_.occlusion_active, facts_.occlusion_margin);
        out.occlusion_margin = r.margin;
        break;
      case ConstraintRole::safety:
        readSafety(problem, r, out);
        break;
    }
  }
  c.memory.release.tool_at_fov = facts_.tool_fov_active;
}

void Controller::readFieldOfView(const QpProblem& problem, const ConstraintReport& r, ControlOutput& out) {
  out.fov_margin = r.margin;
  if (const RowRange tool = r.constraint->rowsOf("tool"); tool.count > 0)
    facts_.tool_fov_active =
        anyActive(problem, r, out.qp.qdd, context_.config.active_tolerance, tool.first, tool.count);
}

void Controller::readSafety(const QpProblem& problem, const ConstraintReport& r, ControlOutput& out) {
  const ServoContext& c = context_;
  const CollisionConstraint& collision = c.constraints.collision;  // the one constraint of this role
  out.collision_rows = r.rows;
  out.min_arm_distance = collision.minArmDistance();
  out.min_object_distance = collision.minObjectDistance();
  const RowRange tool = collision.rowsOf("tool_contact");
  if (tool.count == 0) return;
  out.sliding = anyActive(problem, r, out.qp.qdd, c.config.active_tolerance, tool.first, tool.count);
  if (!out.sliding) return;
  for (const CollisionPairState& pair : collision.pairs()) {
    if (pair.row < tool.first || pair.row >= tool.first + tool.count) continue;
    if (held_count_ < static_cast<int>(held_normals_.size()) &&
        anyActive(problem, r, out.qp.qdd, c.config.active_tolerance, pair.row, 1))
      held_normals_[held_count_++] = pair.normal;
  }
}

int Controller::occlusionTrigger(const QpProblem& problem, const ConstraintReport& r, const JointVector& qdd,
                                 bool& active, double& margin) const {
  const OcclusionConstraint& occlusion = context_.constraints.occlusion;
  int trigger = -1, nearest = -1;
  double trigger_margin = INFINITY, nearest_margin = INFINITY;
  active = false;
  for (const OccluderRef& o : context_.constraints.occluders) {
    if (o.group != kObjectOccluder) continue;
    const double m = occlusion.marginOf(o.id);
    if (m < nearest_margin) {
      nearest_margin = m;
      nearest = o.id;
    }
    const RowRange rows = occlusion.rowsOfOccluder(o.id);
    if (rows.count > 0 &&
        anyActive(problem, r, qdd, context_.config.active_tolerance, rows.first, rows.count)) {
      active = true;
      if (m < trigger_margin) {
        trigger_margin = m;
        trigger = o.id;
      }
    }
  }
  margin = nearest_margin;
  return trigger >= 0 ? trigger : nearest;
}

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

void Controller::updateOperatorRelease(const Eigen::Vector3d& reference_c, bool excused) {
  ServoContext& c = context_;
  ReleaseMemory& m = c.memory.release;
  const Eigen::Vector3d tcp_c =
      c.model.bMc().linear().transpose() * c.model.tcpVelocity(ArmRole::tool).head<3>();
  // The stall of the summary's longest_stall_s (app/run_metrics.h), seen from inside: the command at least
  // 1 cm/s, the TCP along it at under a quarter; a tool held off a surface is not released (the surface,
  // not the image tasks, holds it there) unless stall_release_sliding asks for the slide's way round to be
  // judged too.
  stepRelease(!excused && operatorStalled(reference_c, tcp_c), c.dt, c.config, 0.0, m.stall_s,
              m.operator_release);
}

void Controller::updateOrientationRelease(const MasterCommand& master) {
  ServoContext& c = context_;
  // Held and going nowhere: over the last kTrailTicks the TCP moved less than a quarter of the commanded
  // speed's way in any direction (a tool sliding round a box moves, along its way rather than along the
  // command, and keeps its orientation; one pinned at an edge jitters in place at up to 5 cm/s).
  const Eigen::Vector3d tcp = c.model.bMtcp(ArmRole::tool).translation();
  const bool full = trail_count_ == kTrailTicks;  // the slot about to be overwritten is kTrailTicks old
  const Eigen::Vector3d before = full ? tcp_trail_[trail_next_] : tcp;
  tcp_trail_[trail_next_] = tcp;
  trail_next_ = (trail_next_ + 1) % kTrailTicks;
  trail_count_ = std::min(trail_count_ + 1, kTrailTicks);
  const double commanded = master.velocity_c.norm(), span = kTrailTicks * c.dt;
  const bool held_stall = master.enabled && was_sliding_ && full && commanded >= kStallMinCommand &&
                          (tcp - before).norm() < kStallSlowFraction * commanded * span;
  stepRelease(held_stall, c.dt, c.config, c.config.orientation_release_floor, held_stall_s_,
              orientation_release_);
  if (orientation_release_ < 1.0) c.tasks.tracking.holdOrientation();  // the hand may turn: not back
  c.tasks.tracking.setOrientationWeight(orientation_release_);
}

Eigen::Vector3d Controller::alongHeldSurfaces(const Eigen::Vector3d& v_c, const Eigen::Matrix3d& bRc) const {
  // Gram-Schmidt over the normals v pushes into: what is left of v moves along every one of them.
  std::array<Eigen::Vector3d, 3> basis;
  int n = 0;
  Eigen::Vector3d v = bRc * v_c;
  for (int i = 0; i < held_count_ && n < 3; ++i) {
    if (v.dot(held_normals_[i]) >= 0.0) continue;  // moving off it: not held by it
    Eigen::Vector3d u = held_normals_[i];
    for (int j = 0; j < n; ++j)
      u -= u.dot(basis[j]) * basis[j];
    if (u.norm() < 1e-6) continue;
    basis[n++] = u.normalized();
  }
  for (int j = 0; j < n; ++j)
    v -= v.dot(basis[j]) * basis[j];
  return bRc.transpose() * v;
}

bool Controller::slidingStallJudged() const {
  switch (context_.config.stall_release_sliding) {
    case ControllerConfig::SlidingStall::excused:
      return false;
    case ControllerConfig::SlidingStall::judged:
      return true;
    case ControllerConfig::SlidingStall::tangent:
      return false;  // judged along the surfaces, see tick()
    case ControllerConfig::SlidingStall::after_yield:
      return context_.memory.occlusion.yielded;
  }
  return false;
}

void Controller::enter(FsmStateId id, double t) {
  context_.memory.occlusion.yielded = false;  // (set again below by a yield)
  context_.memory.occlusion.arrived = false;  // (and by an arrival)
  if (id == FsmStateId::occlusion) {
    context_.memory.occlusion.improved_at = t;
    context_.memory.occlusion.from_conclusion = started_ && current_->id() == FsmStateId::conclusion;
    if (facts_.occlusion_trigger >= 0) context_.selectOccluder(facts_.occlusion_trigger);
  }
  current_ = &stateObject(id);
  entered_at_ = t;
  current_->start(context_);
}

ControlOutput Controller::tick(double t, const RobotState& robot, const Observation& observation,
                               const MasterCommand& master) {
  ServoContext& c = context_;
  ControlOutput out;
  // Solve for the state in which this tick's command will be executed: the controller's own reference
  // (ServoReference), or the feedback moved on by the commands in flight (LatencyPredictor).
  c.model.update(robot.q, robot.qd);
  if (context_.config.servo_lag_compensation) lag_.measured(robot.qd);
  const bool from_reference = c.config.servo_state == ControllerConfig::ServoState::reference;
  const RobotState predicted =
      from_reference ? reference_.state(robot, predictor_, c.dt) : predictor_.predict(robot, c.dt);
  if (from_reference) {
    out.reference_gap = reference_.gap();
    out.reference_reseeded = reference_.reseeded();
  }
  // Moved to the predicted camera, and the moving objects on by the latency (without a latency the
  // reference differs from the feedback when the servo lags).
  if (predictor_.latency() > 0 || predicted.q != robot.q) {
    const Eigen::Isometry3d bMc_now = c.model.bMc();
    c.model.update(predicted.q, predicted.qd);
    c.updateFeatures(LatencyPredictor::moveObservation(observation, c.camera, bMc_now, c.model.bMc(),
                                                       predictor_.latency() * c.dt));
  } else {
    if (predicted.qd != robot.qd) c.model.update(predicted.q, predicted.qd);
    c.updateFeatures(observation);
  }
  const double slide_us = shapeReference(master, out);

  out.holding = observation.goal_lost || observation.anyOccluderLost();
  bool solved = false;
  double probe_us = 0.0;  ///< a rejected S_O exit's solve, counted in the tick's solve time
  if (!started_) {
    enter(FsmStateId::setup, t);
    started_ = true;
  } else if (out.holding) {
    entered_at_ += c.dt;  // the time spent holding does not count as time in the state
  } else {
    solved = step(t, predicted.qd, out, probe_us);
  }
  if (!solved) {
    if (out.holding)
      solveHold(predicted.qd, out);
    else
      solveCurrent(*current_, predicted.qd, out);
    out.qp.solve_us += probe_us;
  }
  out.build_us += slide_us;
  finishOutput(predicted.qd, out);
  return out;
}

double Controller::shapeReference(const MasterCommand& master, ControlOutput& out) {
  ServoContext& c = context_;
  Eigen::Vector3d reference_c = master.enabled ? master.velocity_c : Eigen::Vector3d::Zero();
  double slide_us = 0.0;  // counted in the tick's build time
  if (c.config.collision_config.enabled && c.config.collision_config.slide_around) {
    const auto start = std::chrono::steady_clock::now();
    const Eigen::Matrix3d bRc = c.model.bMc().linear();
    const Eigen::Vector3d slide =
        slideAround(c.constraints.collision, bRc * reference_c, &out.no_way_round, &slide_memory_);
    reference_c += bRc.transpose() * slide;
    out.slide_speed = slide.norm();
    out.slide_object = out.slide_speed > 0.0 ? slide_memory_.object : -1;
    slide_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
  }
  c.tasks.tracking.setReference(reference_c);
  if (c.config.orientation_release_floor < 1.0) updateOrientationRelease(master);
  // With the dead-man released nothing is commanded: no stall, and the release recovers.
  if (was_sliding_ && c.config.stall_release_sliding == ControllerConfig::SlidingStall::tangent &&
      !out.no_way_round) {
    // The tool held off a surface is free to move along it: the stall is judged on the command's part
    // that does not push into the surfaces holding it (an image task that pins the tool there shows).
    const Eigen::Matrix3d bRc = c.model.bMc().linear();
    updateOperatorRelease(master.enabled ? alongHeldSurfaces(reference_c, bRc) : Eigen::Vector3d::Zero(),
                          false);
  } else {
    // With no surface holding the tool, judged on the operator's own command, as the summary's stall is:
    // the slide's way round (added to the reference before any surface holds the tool) is the
    // controller's answer, not the operator's wish, and a tool that follows it while the operator pushes
    // elsewhere keeps the operator waiting (cluttered seed 3 case 5: the release recovered after 0.6 s
    // while the stall went on for 2.3 s). Held, the slide's direction is the command judged.
    const bool on_command =
        c.config.stall_judged_on == ControllerConfig::StallJudgedOn::command && !was_sliding_;
    const Eigen::Vector3d judged = on_command ? master.velocity_c : reference_c;
    updateOperatorRelease(master.enabled ? judged : Eigen::Vector3d::Zero(),
                          (was_sliding_ && !slidingStallJudged()) || out.no_way_round);
  }
  return slide_us;
}

bool Controller::step(double t, const JointVector& qd, ControlOutput& out, double& probe_us) {
  ServoContext& c = context_;
  facts_.time_in_state = t - entered_at_;
  facts_.t = t;
  if (current_->id() == FsmStateId::occlusion && c.config.occlusion_yield)
    OcclusionAvoidanceState::trackProgress(c, t);
  const FsmTransition* edge = firstTransition(current_->id(), c, facts_);
  if (!edge) return false;
  const FsmStateId next = edge->to(c);
  switch (edge->kind) {
    case FsmEdgeKind::probed:
      return probeExit(next, t, qd, out, probe_us);
    case FsmEdgeKind::yield:
      // Liveness: S_O gives way without the probe (that is the point); the occlusion rows keep guarding and
      // S_O waits out the cool-down unless a point is hidden.
      c.memory.occlusion.blocked_until = t + c.config.occlusion_yield_cooldown;
      enter(next, t);
      c.memory.occlusion.yielded = true;
      out.occlusion_yield = true;
      break;
    case FsmEdgeKind::arrival:
      enter(next, t);
      c.memory.occlusion.arrived = true;
      break;
    case FsmEdgeKind::plain:
      enter(next, t);
      break;
  }
  out.state_changed = true;
  return false;
}

bool Controller::probeExit(FsmStateId next, double t, const JointVector& qd, ControlOutput& out,
                           double& probe_us) {
  // Leave S_O only if the destination's own QP, solved now, shows no risk: otherwise S_O would be
  // re-entered on the next tick (the O -> A -> O chatter of a test made on S_O's damped QP). The trial
  // runs on the context itself, which is put back whole if the exit is refused.
  ServoContext& c = context_;
  before_probe_.saveFrom(c);
  const FsmState& destination = stateObject(next);
  destination.start(c);
  solveCurrent(destination, qd, out);
  if (out.qp.fallback == QpFallback::none && !occlusionRisk(c, facts_)) {
    current_ = &destination;
    entered_at_ = t;
    out.state_changed = true;
    return true;
  }
  probe_us = out.qp.solve_us;
  before_probe_.restoreInto(c);
  return false;
}

void Controller::finishOutput(const JointVector& qd, ControlOutput& out) {
  ServoContext& c = context_;
  out.operator_release = c.memory.release.operator_release;
  was_sliding_ = out.sliding;
  reference_.executed(predictor_.sent(out.qp.qdd), c.dt);
  out.occlusion_active = facts_.occlusion_active;
  out.tool_fov_active = facts_.tool_fov_active;
  out.inside_events = c.constraints.occlusion.insideEvents();
  out.path_clearance = pathClearance(c);
  out.state = current_->id();
  c.snapshot(out.features);
  out.command.acceleration = out.qp.qdd;
  // A lagged servo closes alpha of the gap per tick: the reference asks 1 / alpha of the change wanted.
  out.command.velocity = qd + out.qp.qdd * c.dt / lag_.alpha();
  out.command.has_acceleration = true;
  out.servo_lag_s = lag_.timeConstant(c.dt);
  if (context_.config.servo_lag_compensation) lag_.sent(out.command.velocity);
}

std::string Controller::failureCause(const ControlOutput& out) const {
  std::string cause = toString(out.qp.status);
  cause += ':';
  const QpProblem& p = context_.assembly.problem();
  bool any = false;
  for (int i = 0; i < context_.assembly.constraintCount(); ++i) {
    const ConstraintReport& r = context_.assembly.report(i);
    bool relaxed = false;
    for (int row = r.first_row; row < r.first_row + r.rows && !relaxed; ++row)
      relaxed = safe_.relaxed(p, row);
    if (!relaxed) continue;
    cause += (any ? "+" : "") + r.constraint->name();
    any = true;
  }
  if (!any) cause += "none";
  if (out.qp.fallback == QpFallback::brake) cause += "/brake";
  return cause;
}

std::string Controller::failureRows(const ControlOutput& out, int max_rows) const {
  std::string rows;
  if (out.qp.fallback == QpFallback::none) return rows;
  const QpProblem& p = context_.assembly.problem();
  int listed = 0, more = 0;
  for (int i = 0; i < context_.assembly.constraintCount(); ++i) {
    const ConstraintReport& r = context_.assembly.report(i);
    for (int row = r.first_row; row < r.first_row + r.rows; ++row) {
      if (!safe_.relaxed(p, row)) continue;
      if (listed == max_rows) {
        ++more;
        continue;
      }
      rows += (listed++ > 0 ? "; " : "") + r.constraint->name() + ": " +
              r.constraint->describeRow(row - r.first_row);
    }
  }
  if (more > 0) rows += "; +" + std::to_string(more) + " more";
  return rows;
}

}  // namespace clearview
