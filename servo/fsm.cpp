#include "servo/fsm.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "servo/camera_motion_features.h"

namespace clearview {
namespace {

/// While the operator's release holds the image tasks back (ReleaseMemory::operator_release below 1) the
/// camera arm brakes, in proportion to the release (ControllerConfig::release_camera_hold). Not for the
/// release near the other arm (ReleaseMemory::image_release), where the camera must move off the tool arm
/// (docs/decisions.md, "The camera hold only for the operator's release").
///
/// And while the tool's FoV row held the tool at the image's border on the last tick, the camera arm alone
/// moves the tool's projection inward (ControllerConfig::release_tool_view): released, no image task moves
/// the camera for the tool any more, and the FoV row, a hard constraint, held the tool against the operator
/// instead (docs/fsm.md, "The camera makes room at the image's border").
void addReleaseHold(ServoContext& c) {
  const double depth = 1.0 - c.memory.release.operator_release;
  if (c.config.release_camera_hold > 0 && depth > 0)
    c.assembly.addTask(c.tasks.camera_hold, c.weights.camera_hold * c.config.release_camera_hold * depth);
  if (c.config.release_tool_view > 0 && depth > 0 && c.memory.release.tool_at_fov &&
      c.features.tool_projectable) {
    const Eigen::Vector2d p = c.features.tool.value;
    const Eigen::Vector2d to_centre = Eigen::Vector2d(c.camera.u0, c.camera.v0) - p;
    // (A tool held by the FoV's depth row may project anywhere, the principal point included.)
    if (to_centre.norm() > 1.0) {
      c.tasks.tool_view.setReference(p + c.config.release_tool_view_px * to_centre.normalized());
      c.assembly.addTask(c.tasks.tool_view, c.weights.tool * c.config.release_tool_view * depth);
    }
  }
}

void addCommonConstraints(ServoContext& c, bool with_tool_fov) {
  c.constraints.addTo(c.assembly, with_tool_fov, with_tool_fov || c.config.occlusion_in_setup);
}

/// How much of the roll task's weight stands: 0 with the optical axis within roll_undefined_within of the
/// vertical, 1 beyond roll_defined_beyond, a smoothstep between.
double rollDefinedness(const ServoContext& c) {
  const double from_vertical = opticalAxisFromVertical(c.model);
  const double lo = c.config.roll_undefined_within, hi = c.config.roll_defined_beyond;
  const double x = std::clamp((from_vertical - lo) / (hi - lo), 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

/// What S_A and S_C add after their image tasks: the master tracking, the roll held, the joints damped, the
/// camera arm braked while released, and the constraints with the tool's FoV rows.
void addOperatorAndPosture(ServoContext& c) {
  c.assembly.addTask(c.tasks.tracking, c.weights.tracking);
  // Near the vertical the roll is ill-defined: its Jacobian grows as 1/sin of the axis's angle from the
  // vertical, and passing through it flips the roll by pi. Held there, the roll task swung the camera arm
  // at 4 rad/s back by that half turn (through-objects seed 1 case 118, docs/fsm.md); faded and re-seated,
  // the camera holds the roll it comes out with.
  const double defined = rollDefinedness(c);
  if (defined < 1.0) c.tasks.roll.setReference(c.features.roll.value);
  if (defined > 0.0) c.assembly.addTask(c.tasks.roll, c.weights.roll * defined);
  c.assembly.addTask(c.tasks.joint_damping, c.weights.joint);
  addReleaseHold(c);
  addCommonConstraints(c, true);
}

/// S_A and S_C start the tool's and the goal's references where the projections are now: after S_O (or a
/// release of the image tasks, docs/collision.md) they can lie far from S_S's references, and the image
/// tasks, weighted 20 times the master tracking, would snap them back in a jerk of both arms
/// (docs/decisions.md, "The references restart where the projections are").
void restartReferences(ServoContext& c, bool tool) {
  if (!(c.config.reference_rate > 0.0)) return;
  if (tool && c.features.tool_projectable) c.tasks.tool.setReference(c.features.tool.value);
  if (c.features.goal_seen) c.tasks.goal.setReference(c.features.goal_centroid.value);
}

/// Moves a point task's reference towards `target` by reference_rate * dt, times the image release (near
/// the other arm the camera cannot follow, and the reference waits), with that rate as the reference's
/// feed-forward while it moves.
void shapeReference(const ServoContext& c, RegulationTask<2>& task, const Eigen::Vector2d& target) {
  if (!(c.config.reference_rate > 0.0)) {
    task.setReference(target);
    return;
  }
  const double rate = c.config.reference_rate * c.imageRelease();
  const Eigen::Vector2d gap = target - task.reference();
  const double step = rate * c.dt;
  if (gap.norm() <= step) {
    task.setReference(target);
    return;
  }
  const Eigen::Vector2d direction = gap / gap.norm();
  task.setReference(task.reference() + step * direction, rate * direction);
}

}  // namespace

bool occlusionRisk(const ServoContext& c, const TickFacts& f) {
  return f.occlusion_margin < 0.0 ||
         (f.occlusion_active && f.occlusion_margin < c.config.occlusion_enter_margin);
}

namespace {

/// The tool's estimated position within `radius` of the goal's, both seen, and no object's outline cut by
/// the projections' near plane. Such an outline leaves out the part within kOccluderNearPlane of the lens,
/// and its margin proves nothing: in tall-boxes case 94 (seed 2) the lens stood 3.5 cm above a tall box,
/// whose top edge hid the goal for 17 s with both margins (the controller's and the truth's) at 26-40 px.
bool toolArrived(const ServoContext& c, double radius) {
  if (!c.features.tool_projectable || !c.features.goal_seen ||
      (c.features.tool_c - c.features.goal_c).norm() > radius)
    return false;
  for (const OccluderRef& o : c.constraints.occluders)
    if (o.group == kObjectOccluder && o.projection->hullSize() > 0 && o.projection->cutByNearPlane())
      return false;
  return true;
}

/// The entry test of S_O from S_A and S_C: occlusionRisk(), except within the cool-down after S_O yielded,
/// where only a hidden point re-enters it (the occlusion rows keep guarding meanwhile).
bool entersOcclusion(const ServoContext& c, const TickFacts& f) {
  if (f.t < c.memory.occlusion.blocked_until) return f.occlusion_margin < 0.0;
  if (c.memory.occlusion.arrived && toolArrived(c, 1.5 * c.config.occlusion_arrival))
    return f.occlusion_margin < 0.0;
  return occlusionRisk(c, f);
}

/// While the operator's release is below 1 the tool and the goal may leave their references: the
/// references follow their projections (and walk back to S_S's at reference_rate once released no more),
/// so that the error gathered while released is not snapped back.
void followWhileReleased(ServoContext& c, bool tool) {
  if (c.memory.release.operator_release >= 1.0) return;
  if (tool && c.features.tool_projectable) c.tasks.tool.setReference(c.features.tool.value);
  if (c.features.goal_seen) c.tasks.goal.setReference(c.features.goal_centroid.value);
}

}  // namespace

double pathClearance(const ServoContext& c) {
  if (!c.features.tool_projectable || !c.features.goal_seen) return INFINITY;
  double clearance = INFINITY;
  for (const OccluderRef& o : c.constraints.occluders) {
    if (o.group == kTcpLinkOccluder) continue;
    clearance = std::min(clearance, pathClearance(c, *o.projection, clearance));
    if (clearance < 0) break;
  }
  return clearance;
}

double pathClearance(const ServoContext& c, const OccluderProjection& occ, double bound) {
  if (occ.hullSize() < 3) return INFINITY;
  constexpr int kSamples = 32;  // a 0.3 m path: about 1 cm apart
  double clearance = bound;
  for (int k = 0; k <= kSamples; ++k) {
    const Eigen::Vector3d P =
        c.features.tool_c + (c.features.goal_c - c.features.tool_c) * (static_cast<double>(k) / kSamples);
    if (P.z() <= occ.minDepth()) continue;  // in front of the whole occluder
    const Eigen::Vector2d uv = c.camera.toPixel(P.head<2>() / P.z());
    if (occ.boxDistance(uv) > clearance) continue;  // farther from the hull than that; not inside it
    double sd;
    if (occ.contains(uv, &sd)) {
      if (occ.hides(P)) return sd;  // hidden: negative
      continue;                     // inside the outline but in front of the solid
    }
    clearance = std::min(clearance, sd);
  }
  return clearance;
}

const char* letter(FsmStateId id) {
  switch (id) {
    case FsmStateId::setup:
      return "S";
    case FsmStateId::approach:
      return "A";
    case FsmStateId::conclusion:
      return "C";
    case FsmStateId::occlusion:
      return "O";
  }
  return "?";
}

const char* toString(FsmStateId id) {
  switch (id) {
    case FsmStateId::setup:
      return "setup";
    case FsmStateId::approach:
      return "approach";
    case FsmStateId::conclusion:
      return "conclusion";
    case FsmStateId::occlusion:
      return "occlusion";
  }
  return "unknown";
}

// --- S_S -------------------------------------------------------------------------------------------------

void SetupState::start(ServoContext& c) const {
  // The tool takes the quadrant nearest to where it is seen, the goal the opposite one.
  c.memory.setup.tool_quadrant = c.features.tool_projectable ? c.quadrantOf(c.features.tool.value) : 2;
  c.memory.setup.tool_target =
      c.quadrantReference(c.memory.setup.tool_quadrant, c.config.tool_reference_offset);
  c.memory.setup.goal_target =
      c.quadrantReference(c.memory.setup.tool_quadrant, c.config.goal_reference_offset);
  c.tasks.tool.setReference(c.memory.setup.tool_target);
  c.tasks.goal.setReference(c.memory.setup.goal_target);
  c.tasks.tracking.holdOrientation();
}

void SetupState::assemble(ServoContext& c) const {
  if (c.features.tool_projectable) c.assembly.addTask(c.tasks.tool, c.weights.tool * c.imageRelease());
  if (c.features.goal_seen) c.assembly.addTask(c.tasks.goal, c.weights.goal * c.imageRelease());
  c.tasks.tracking.setReference(Eigen::Vector3d::Zero());  // no operator input in S_S: the tool arm holds
  c.assembly.addTask(c.tasks.tracking, c.weights.tracking);
  c.assembly.addTask(c.tasks.joint_damping, c.weights.joint);
  addCommonConstraints(c, false);
}

bool SetupState::done(const ServoContext& c, const TickFacts& f) {
  const double thr = c.config.error_threshold;
  if (!c.features.tool_projectable || !c.features.goal_seen) return false;
  // The paper's test, or the bound: the operator is not kept waiting for the last pixels (S_A starts its
  // references where the projections are and walks them on).
  return (c.tasks.tool.error().norm() <= thr && c.tasks.goal.error().norm() <= thr) ||
         f.time_in_state >= c.config.setup_max_s;
}

// --- S_A -------------------------------------------------------------------------------------------------

void ApproachState::start(ServoContext& c) const {
  c.tasks.roll.setReference(c.features.roll.value);  // hold the roll the camera has now
  c.tasks.tracking.holdOrientation();
  restartReferences(c, true);
}

void ApproachState::assemble(ServoContext& c) const {
  followWhileReleased(c, true);
  shapeReference(c, c.tasks.tool, c.memory.setup.tool_target);
  shapeReference(c, c.tasks.goal, c.memory.setup.goal_target);
  if (c.features.tool_projectable) c.assembly.addTask(c.tasks.tool, c.weights.tool * c.imageRelease());
  if (c.features.goal_seen) c.assembly.addTask(c.tasks.goal, c.weights.goal * c.imageRelease());
  addOperatorAndPosture(c);
}

bool ApproachState::done(const ServoContext& c, const TickFacts& f) {
  (void)f;
  // The error to the task's own reference, which may still be on its way to S_S's: S_C releases the tool,
  // and waiting for the tool to reach its quadrant after S_O cost 10 s on reach-behind-low-box.
  return c.features.goal_seen && c.tasks.tool.error().norm() <= c.config.error_threshold &&
         c.features.goal_area.value[0] >= c.config.goal_area_threshold;
}

// --- S_C -------------------------------------------------------------------------------------------------

void ConclusionState::start(ServoContext& c) const {
  // S_C is entered from S_A or S_O and keeps S_A's roll and goal target; the tool is released.
  restartReferences(c, false);
}

void ConclusionState::assemble(ServoContext& c) const {
  followWhileReleased(c, false);
  shapeReference(c, c.tasks.goal, c.memory.setup.goal_target);
  if (c.features.goal_seen) {
    c.assembly.addTask(c.tasks.goal, c.weights.goal * c.imageRelease());
    c.assembly.addTask(c.tasks.goal_area, c.weights.area * c.imageRelease());
  }
  addOperatorAndPosture(c);
}

bool ConclusionState::aborts(const ServoContext& c, const TickFacts& f) {
  // The paper's abort: the user leaves the FoV moving away from the goal. Touching the FoV limit on the
  // way to the goal is not an abort: the FoV row and the camera handle it.
  if (f.tool_fov_active && c.features.tool_projectable) {
    const Eigen::Vector2d& p = c.features.tool.value;
    const double border = std::min({p.x(), p.y(), c.camera.width - p.x(), c.camera.height - p.y()});
    const bool away = !c.features.goal_seen ||
                      (c.features.tool_c - c.features.goal_c).dot(c.tasks.tracking.reference()) > 0.0;
    if (border - c.config.fov_margin < c.config.setup_return_margin && away) return true;
  }
  return false;
}

// --- S_O -------------------------------------------------------------------------------------------------

namespace {

/// The point where the ray from o along the unit direction n leaves the image; o itself when it does not
/// (o outside the image, or n zero).
Eigen::Vector2d toBorder(const ServoContext& c, const Eigen::Vector2d& o, const Eigen::Vector2d& n) {
  double reach = INFINITY;
  for (int axis = 0; axis < 2; ++axis) {
    const double extent = axis == 0 ? c.camera.width : c.camera.height;
    if (n[axis] > 1e-12) reach = std::min(reach, (extent - o[axis]) / n[axis]);
    if (n[axis] < -1e-12) reach = std::min(reach, -o[axis] / n[axis]);
  }
  return std::isfinite(reach) && reach > 0 ? Eigen::Vector2d(o + reach * n) : o;
}

/// Radius (px) of the smallest disc about the hull's centroid that holds the hull.
double hullRadius(const OccluderProjection& p) {
  double r = 0;
  for (int i = 0; i < p.hullSize(); ++i)
    r = std::max(r, (p.hullPoint(i).motion.value - p.centroid().value).norm());
  return r;
}

/// How much a candidate reference for the selected occluder's centroid would pile it onto the other
/// occluders' projections (px): the sum over the others seen of the overlap of their enclosing discs with
/// the selected one's disc moved to the reference.
double clutterAt(const ServoContext& c, const Eigen::Vector2d& reference) {
  const int selected = c.memory.occlusion.occluder;
  const double r = hullRadius(c.features.occluders[selected]);
  double overlap = 0;
  for (const OccluderRef& o : c.constraints.occluders) {
    if (o.id == selected) continue;
    const double d = (o.projection->centroid().value - reference).norm();
    overlap += std::max(0.0, r + hullRadius(*o.projection) - d);
  }
  return overlap;
}

}  // namespace

void OcclusionAvoidanceState::start(ServoContext& c) const {
  // S_O regulates the occluder that triggered it (Controller::enter selected it).
  const Eigen::Vector2d o = c.features.selected_centroid.value;
  // The occluder's centroid goes to the free quadrant (neither the tool's nor the goal's) nearest to it,
  // towards that quadrant's image corner: out of the way, and out of the FoV if the camera can.
  const int tool_q = c.memory.setup.tool_quadrant, goal_q = 3 - c.memory.setup.tool_quadrant;
  std::array<Eigen::Vector2d, 3> candidates;
  int count = 0;
  int best = -1;
  double best_distance = INFINITY;
  for (int q = 0; q < 4; ++q) {
    if (q == tool_q || q == goal_q) continue;
    const Eigen::Vector2d corner = c.quadrantReference(q, Eigen::Vector2d::Zero());
    candidates[count++] = corner;
    const double d = (o - corner).norm();
    if (d < best_distance) {
      best_distance = d;
      best = q;
    }
  }
  c.memory.occlusion.occluder_quadrant = best;
  c.memory.occlusion.best_clearance = -INFINITY;
  c.memory.occlusion.best_margin = -INFINITY;
  c.memory.occlusion.area_at_entry = c.features.selected_seen ? c.features.selected_area.value[0] : INFINITY;
  Eigen::Vector2d reference = c.quadrantReference(best, Eigen::Vector2d::Zero());
  if (c.config.occluder_reference == OccluderReference::away_from_path && c.features.tool_projectable &&
      c.features.goal_seen && (c.features.goal_centroid.value - c.features.tool.value).norm() > 1.0) {
    // Away from the image segment tool -> goal, on the side where the occluder already is, to the image
    // border: the occluder's projection leaves the path the operator is on (the corner of a "free" quadrant
    // can lie beyond the tool, and the tool and goal drift after it).
    const Eigen::Vector2d from = c.features.tool.value, to = c.features.goal_centroid.value;
    const Eigen::Vector2d u = (to - from).normalized();
    Eigen::Vector2d n(-u.y(), u.x());
    const double side = n.dot(o - from);
    if (std::abs(side) > 1e-9)
      n *= side > 0 ? 1.0 : -1.0;
    else
      n *= n.dot(Eigen::Vector2d(0.5 * c.camera.width, 0.5 * c.camera.height) - o) > 0 ? -1.0 : 1.0;
    if (const Eigen::Vector2d border = toBorder(c, o, n); border != o) {
      reference = border;
      candidates[count++] = border;
    }
  }
  // With other occluders in view the free region is not convex (their projections cut it), and it is not
  // computed: the candidates above (the free quadrants' corners and, away from the path, the border on the
  // occluder's side) are scored by the travel plus how far the occluder would come to overlap the others
  // there, and the lowest wins. Hiding is prevented by the occlusion rows of every occluder whatever the
  // choice; the score only keeps S_O from piling one occluder onto another in the operator's way.
  if (c.constraints.occluders.size() > 1 && c.features.selected_seen) {
    double best_score = INFINITY;
    for (int i = 0; i < count; ++i) {
      const double score = (candidates[i] - o).norm() + 2.0 * clutterAt(c, candidates[i]);
      if (score < best_score) {
        best_score = score;
        reference = candidates[i];
      }
    }
  }
  c.tasks.occluder.setReference(reference);
}

void OcclusionAvoidanceState::assemble(ServoContext& c) const {
  if (c.features.tool_projectable)
    c.assembly.addTask(c.tasks.tool_damping, c.weights.tool_rate * c.imageRelease());
  if (c.features.goal_seen) c.assembly.addTask(c.tasks.goal_damping, c.weights.goal_rate * c.imageRelease());
  c.assembly.addTask(c.tasks.tracking, c.weights.tracking);
  if (c.features.selected_seen) {
    c.assembly.addTask(c.tasks.occluder, c.weights.occluder_centroid);
    c.assembly.addTask(c.tasks.occluder_area, c.weights.occluder_area);
  }
  c.assembly.addTask(c.tasks.axial_damping, c.weights.axial);
  c.assembly.addTask(c.tasks.joint_damping, c.weights.joint);
  addReleaseHold(c);
  addCommonConstraints(c, true);
}

bool OcclusionAvoidanceState::exits(const ServoContext& c, const TickFacts& f) {
  if (f.time_in_state < c.config.occlusion_min_dwell) return false;
  if (c.features.selected_seen && c.features.selected_area.value[0] >
                                      c.config.occluder_area_exit_ratio * c.memory.occlusion.area_at_entry)
    return false;
  // The path must clear the occluder S_O regulates by the exit clearance, and be hidden by no other. Asking
  // the full clearance of every occluder would keep S_O for good next to a box that stands by the goal (a
  // cluttered table); the others' rows keep guarding the tool and the goal in S_A and S_C, and the probe
  // solve (Controller) refuses an exit that would re-enter S_O at once.
  for (const OccluderRef& o : c.constraints.occluders) {
    if (o.group == kTcpLinkOccluder) continue;
    const double needed = o.id == c.memory.occlusion.occluder ? c.config.occlusion_exit_clearance : 0.0;
    if (c.features.tool_projectable && c.features.goal_seen &&
        pathClearance(c, *o.projection, needed) < needed)
      return false;
  }
  return true;
}

FsmStateId OcclusionAvoidanceState::yieldTo(const ServoContext& c) {
  // S_O interrupted S_C: resume it (its area task restores a_g). Going to S_A instead would regulate the tool
  // back to its quadrant and repeat the approach past the occluder (C O A C O ... on the sweep family).
  if (c.memory.occlusion.from_conclusion) return FsmStateId::conclusion;
  return c.features.goal_seen && c.features.goal_area.value[0] >= c.config.goal_area_threshold
             ? FsmStateId::conclusion
             : FsmStateId::approach;
}

bool OcclusionAvoidanceState::arrives(const ServoContext& c, const TickFacts& f) {
  // At the goal no path is left to clear: with the goal beside a box the exit's path clearance can never
  // be met (cluttered case 112 stayed 12 s in S_O at the goal, 17-30 px from the box). The occlusion rows
  // keep guarding the tool and the goal in S_C.
  return c.config.occlusion_arrival > 0 && f.time_in_state >= c.config.occlusion_min_dwell &&
         f.occlusion_margin >= 0.0 && toolArrived(c, c.config.occlusion_arrival);
}

bool OcclusionAvoidanceState::yields(const ServoContext& c, const TickFacts& f) {
  if (!c.config.occlusion_yield || f.time_in_state < c.config.occlusion_min_dwell) return false;
  return f.time_in_state >= c.config.occlusion_max_s ||
         f.t - c.memory.occlusion.improved_at >= c.config.occlusion_progress_window;
}

void OcclusionAvoidanceState::trackProgress(ServoContext& c, double t) {
  const int id = c.memory.occlusion.occluder;
  double clearance = INFINITY;
  if (c.features.tool_projectable && c.features.goal_seen && c.features.occluder_seen[id])
    clearance = std::min(pathClearance(c, c.features.occluders[id]), 1e4);  // +inf: wholly clear
  const double margin = std::min(c.constraints.occlusion.marginOf(id), 1e4);
  OcclusionMemory& m = c.memory.occlusion;
  const double step = c.config.occlusion_progress_px;
  bool improved = false;
  if (std::isfinite(clearance) && clearance >= m.best_clearance + step) {
    m.best_clearance = clearance;
    improved = true;
  }
  if (std::isfinite(margin) && margin >= m.best_margin + step) {
    m.best_margin = margin;
    improved = true;
  }
  if (improved) m.improved_at = t;
}

// --- The edges ---------------------------------------------------------------------------------------------

namespace {

template <FsmStateId id>
FsmStateId to(const ServoContext&) {
  return id;
}

// docs/fsm.md's table of transitions, row by row. A state's edges in the order they are tried.
const std::vector<FsmTransition> kTransitions = {
    {"setup_done", FsmStateId::setup, FsmEdgeKind::plain, &SetupState::done, &to<FsmStateId::approach>},
    {"approach_occlusion", FsmStateId::approach, FsmEdgeKind::plain, &entersOcclusion,
     &to<FsmStateId::occlusion>},
    {"approach_done", FsmStateId::approach, FsmEdgeKind::plain, &ApproachState::done,
     &to<FsmStateId::conclusion>},
    {"conclusion_occlusion", FsmStateId::conclusion, FsmEdgeKind::plain, &entersOcclusion,
     &to<FsmStateId::occlusion>},
    {"conclusion_abort", FsmStateId::conclusion, FsmEdgeKind::plain, &ConclusionState::aborts,
     &to<FsmStateId::setup>},
    // The yield is tried first: it gives way whatever the exit test says.
    {"occlusion_yield", FsmStateId::occlusion, FsmEdgeKind::yield, &OcclusionAvoidanceState::yields,
     &OcclusionAvoidanceState::yieldTo},
    {"occlusion_arrived", FsmStateId::occlusion, FsmEdgeKind::arrival, &OcclusionAvoidanceState::arrives,
     &to<FsmStateId::conclusion>},
    {"occlusion_exit", FsmStateId::occlusion, FsmEdgeKind::probed, &OcclusionAvoidanceState::exits,
     &OcclusionAvoidanceState::yieldTo},
};

}  // namespace

const std::vector<FsmTransition>& fsmTransitions() {
  return kTransitions;
}

const FsmTransition* firstTransition(FsmStateId from, const ServoContext& c, const TickFacts& f,
                                     bool with_yield) {
  for (const FsmTransition& e : kTransitions)
    if (e.from == from && (with_yield || e.kind != FsmEdgeKind::yield) && e.guard(c, f)) return &e;
  return nullptr;
}

std::optional<FsmStateId> FsmState::transition(const ServoContext& c, const TickFacts& f) const {
  if (const FsmTransition* e = firstTransition(id(), c, f, /*with_yield=*/false)) return e->to(c);
  return std::nullopt;
}

}  // namespace clearview

namespace clearview {

void assembleCameraHold(ServoContext& c) {
  c.assembly.addTask(c.tasks.camera_hold, c.weights.camera_hold);
  c.assembly.addTask(c.tasks.tracking, c.weights.tracking);
  c.assembly.addTask(c.tasks.joint_damping, c.weights.joint);
  addCommonConstraints(c, true);
}

}  // namespace clearview
