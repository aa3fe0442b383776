#pragma once
/// \file fsm.h
/// The four-state machine of the paper's Section IV. Each state is an object that says which tasks and
/// constraints make up its QP (assemble) and when to leave (transition); Controller runs them.

#include "servo/servo_context.h"

#include <optional>

namespace clearview {

enum class FsmStateId { setup, approach, conclusion, occlusion };

/// "S", "A", "C", "O" as in the paper's S_S, S_A, S_C, S_O.
const char* letter(FsmStateId id);
const char* toString(FsmStateId id);

/// Facts about the last tick that transitions need, besides the context.
struct TickFacts {
  bool occlusion_active = false;  ///< an occlusion row held with equality at the last solution
  bool tool_fov_active = false;   ///< a FoV row of the tool point held with equality
  double time_in_state = 0.0;     ///< s
};

class FsmState {
 public:
  virtual ~FsmState() = default;
  virtual FsmStateId id() const = 0;
  /// Called when the state is entered (references chosen here).
  virtual void start(ServoContext& context) const = 0;
  /// Adds this state's tasks and constraints to context.assembly (between begin() and finish()).
  virtual void assemble(ServoContext& context) const = 0;
  /// The state to go to, if any.
  virtual std::optional<FsmStateId> transition(const ServoContext& context, const TickFacts& facts) const = 0;
};

/// S_S: tool point to the nearest quadrant reference, goal centroid to the opposite one; goal FoV and joint
/// limits; joint velocities minimised. The tool arm holds still (no operator input yet).
class SetupState final : public FsmState {
 public:
  FsmStateId id() const override { return FsmStateId::setup; }
  void start(ServoContext& c) const override;
  void assemble(ServoContext& c) const override;
  /// -> S_A when ||e_t|| <= e_thr and ||e_g,com|| <= e_thr.
  std::optional<FsmStateId> transition(const ServoContext& c, const TickFacts& f) const override;
};

/// S_A: S_S's regulation plus master tracking and the camera roll; tool FoV and occlusion constraints.
class ApproachState final : public FsmState {
 public:
  FsmStateId id() const override { return FsmStateId::approach; }
  void start(ServoContext& c) const override;
  void assemble(ServoContext& c) const override;
  /// -> S_O when the occlusion constraint is active; -> S_C when ||e_t|| <= e_thr and a_g >= a_g,thr.
  std::optional<FsmStateId> transition(const ServoContext& c, const TickFacts& f) const override;
};

/// S_C: goal centroid and area a_g*, master tracking, roll; the tool is free in the image.
class ConclusionState final : public FsmState {
 public:
  FsmStateId id() const override { return FsmStateId::conclusion; }
  void start(ServoContext& c) const override;
  void assemble(ServoContext& c) const override;
  /// -> S_O when the occlusion constraint is active; -> S_S when the tool's FoV constraint is active.
  std::optional<FsmStateId> transition(const ServoContext& c, const TickFacts& f) const override;
};

/// S_O: minimise the tool and goal image velocities, the occluder's area and the camera's axial velocity,
/// move the occluder's centroid to a free quadrant; master tracking on; no roll regulation.
class OcclusionAvoidanceState final : public FsmState {
 public:
  FsmStateId id() const override { return FsmStateId::occlusion; }
  void start(ServoContext& c) const override;
  void assemble(ServoContext& c) const override;
  /// After the dwell time, when a straight image path from p_t to p_g,com exists, a_o < a_o,thr and the
  /// occlusion constraint is not active: -> S_A if a_g < a_g,thr, else -> S_C.
  std::optional<FsmStateId> transition(const ServoContext& c, const TickFacts& f) const override;
};

/// While the tracker reports an object lost (not in the paper): the camera arm brakes to rest, the tool
/// arm follows the master; joint limits, the field of view of what is still seen and, when the occluder is
/// known, the occlusion constraint stay in force. The FSM keeps its state and resumes when vision returns.
void assembleCameraHold(ServoContext& c);

}  // namespace clearview
