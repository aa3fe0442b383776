#pragma once
/// \file fsm.h
/// The four-state machine of the paper's Section IV. Each state is an object that says which tasks and
/// constraints make up its QP (assemble); when to leave is data, a table of edges with their guards
/// (fsmTransitions(), docs/fsm.md's table of transitions); Controller runs them.

#include "servo/servo_context.h"
#include "servo/servo_controller.h"

#include <cmath>
#include <optional>
#include <vector>

namespace clearview {

/// Facts about the last tick that transitions need, besides the context.
struct TickFacts {
  bool occlusion_active = false;  ///< an occlusion row of an object held with equality at the last solution
  bool tool_fov_active = false;   ///< a FoV row of the tool point held with equality
  /// px, the occlusion margin of the objects (negative: a point hidden); the links' rows do not enter S_O.
  double occlusion_margin = INFINITY;
  /// The occluder at risk: among those with an active row, the one with the smallest margin; else the one
  /// with the smallest margin (-1 when none guarded anything). S_O regulates it.
  int occlusion_trigger = -1;
  double time_in_state = 0.0;  ///< s
  double t = 0.0;              ///< this tick's time, s
};

/// The entry test of S_O from S_A and S_C: an occlusion row active near the occluder, or a point hidden.
bool occlusionRisk(const ServoContext& c, const TickFacts& f);

/// Smallest image distance (px) from any occluder's hull to the points of the 3D segment tool -> goal
/// centroid that lie behind that occluder's nearest vertex; negative when one of them is hidden (ray cast
/// against the solid); +inf when the segment lies wholly in front of every occluder or there is none. The
/// links that carry the TCP are left out (the path starts inside the gripper's outline).
double pathClearance(const ServoContext& c);
/// The same against one occluder. The result is exact where it is below `bound`; otherwise it is some value
/// at or above it (samples farther from the hull's box than what was found are skipped).
double pathClearance(const ServoContext& c, const OccluderProjection& occluder, double bound = INFINITY);

/// How Controller takes an edge.
enum class FsmEdgeKind {
  plain,   ///< at once
  probed,  ///< S_O's exit: only if the destination's QP, solved on that tick, shows no occlusionRisk()
  yield,  ///< S_O gives way: at once, and S_O is not re-entered within its cool-down unless a point is hidden
  /// S_O hands over at the goal: at once, and while the tool stays there S_O is re-entered only for a hidden
  /// point (OcclusionMemory::arrived)
  arrival,
};

/// One edge of the FSM: from a state, the guard that takes it (a pure test of the context and the tick's
/// facts), where it leads. Named as in docs/fsm.md's table of transitions (a test checks the two agree).
struct FsmTransition {
  const char* name;
  FsmStateId from;
  FsmEdgeKind kind;
  bool (*guard)(const ServoContext& c, const TickFacts& f);
  FsmStateId (*to)(const ServoContext& c);
};

/// Every edge, in the order a state's edges are tried: the first whose guard holds is taken.
const std::vector<FsmTransition>& fsmTransitions();
/// The first edge out of `from` whose guard holds, or null; `with_yield`: S_O's yield edge counts too.
const FsmTransition* firstTransition(FsmStateId from, const ServoContext& c, const TickFacts& f,
                                     bool with_yield = true);

class FsmState {
 public:
  virtual ~FsmState() = default;
  virtual FsmStateId id() const = 0;
  /// Called when the state is entered (references chosen here).
  virtual void start(ServoContext& context) const = 0;
  /// Adds this state's tasks and constraints to context.assembly (between begin() and finish()).
  virtual void assemble(ServoContext& context) const = 0;
  /// Where the state's first edge whose guard holds leads (S_O's yield aside: yields()), if any.
  std::optional<FsmStateId> transition(const ServoContext& context, const TickFacts& facts) const;
};

/// S_S: tool point to the nearest quadrant reference, goal centroid to the opposite one; goal FoV and joint
/// limits; joint velocities minimised. The tool arm holds still (no operator input yet).
class SetupState final : public FsmState {
 public:
  FsmStateId id() const override { return FsmStateId::setup; }
  void start(ServoContext& c) const override;
  void assemble(ServoContext& c) const override;
  /// Edge setup_done: -> S_A when ||e_t|| <= e_thr and ||e_g,com|| <= e_thr, or after setup_max_s with
  /// both seen.
  static bool done(const ServoContext& c, const TickFacts& f);
};

/// S_A: S_S's regulation plus master tracking and the camera roll; tool FoV and occlusion constraints.
class ApproachState final : public FsmState {
 public:
  FsmStateId id() const override { return FsmStateId::approach; }
  void start(ServoContext& c) const override;
  void assemble(ServoContext& c) const override;
  /// Edge approach_occlusion: -> S_O on occlusionRisk() (not within occlusion_blocked_until of a yield
  /// unless a point is hidden); edge approach_done: -> S_C when ||e_t|| <= e_thr and a_g >= a_g,thr.
  static bool done(const ServoContext& c, const TickFacts& f);
};

/// S_C: goal centroid and area a_g*, master tracking, roll; the tool is free in the image.
class ConclusionState final : public FsmState {
 public:
  FsmStateId id() const override { return FsmStateId::conclusion; }
  void start(ServoContext& c) const override;
  void assemble(ServoContext& c) const override;
  /// Edge conclusion_occlusion: -> S_O as from S_A; edge conclusion_abort: -> S_S when the tool's FoV row
  /// is active within setup_return_margin of the FoV limit while the operator commands the tool away from
  /// the goal (the paper's abort).
  static bool aborts(const ServoContext& c, const TickFacts& f);
};

/// S_O: minimise the tool and goal image velocities, the occluder's area and the camera's axial velocity,
/// move the occluder's centroid to a free quadrant; master tracking on; no roll regulation.
class OcclusionAvoidanceState final : public FsmState {
 public:
  FsmStateId id() const override { return FsmStateId::occlusion; }
  void start(ServoContext& c) const override;
  void assemble(ServoContext& c) const override;
  /// Edge occlusion_exit (probed), the candidate exit: after the dwell time, when the path clears the
  /// regulated occluder by occlusion_exit_clearance and is hidden by no other (pathClearance per occluder
  /// >= 0), and the occluder's area is at most occluder_area_exit_ratio of its area at entry. Controller
  /// then solves the destination's QP and leaves only if that shows no occlusionRisk().
  static bool exits(const ServoContext& c, const TickFacts& f);
  /// Edge occlusion_yield, liveness (ControllerConfig::occlusion_yield, off by default): S_O gives way,
  /// whatever the exit test says, after occlusion_max_s in it or when its regulated occluder's path
  /// clearance and margin have not improved by occlusion_progress_px for occlusion_progress_window
  /// (OcclusionMemory::improved_at).
  static bool yields(const ServoContext& c, const TickFacts& f);
  /// Edge occlusion_arrived (ControllerConfig::occlusion_arrival): after the dwell, the tool's estimated
  /// position within occlusion_arrival of the goal's, nothing hidden and no object's outline cut by the
  /// near plane (kOccluderNearPlane): -> S_C.
  static bool arrives(const ServoContext& c, const TickFacts& f);
  /// Where S_O's exit and yield lead: S_C if S_O interrupted S_C, otherwise S_A if a_g < a_g,thr, else S_C.
  static FsmStateId yieldTo(const ServoContext& c);
  /// Records this tick's progress of the regulated occluder (called before the transition test).
  static void trackProgress(ServoContext& c, double t);
};

/// While the tracker reports an object lost (not in the paper): the camera arm brakes to rest, the tool
/// arm follows the master; joint limits, the field of view of what is still seen and, when the occluder is
/// known, the occlusion constraint stay in force. The FSM keeps its state and resumes when vision returns.
void assembleCameraHold(ServoContext& c);

}  // namespace clearview
