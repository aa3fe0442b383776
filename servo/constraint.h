#pragma once
/// \file constraint.h
/// Constraints: each appends inequality rows \f$ E\ddot q \ge g \f$ to the tick's QP and/or tightens its
/// bounds, from the current state (bound at construction). The FSM chooses which are active.

#include "servo/qp_problem.h"

#include <string>
#include <string_view>

namespace clearview {

/// What a constraint is for in the tick's QP, declared where it is added (QpAssembly::addConstraint), as
/// tsid declares a task's priority. SafeQpSolve relaxes an infeasible QP by it (the rows of `limits` and
/// `field_of_view` first, then those of `protects_view`, those of `safety` last) and Controller reads the
/// FSM's facts from the rows of each role. A tick's QP holds at most one constraint of `protects_view` and
/// one of `safety`.
enum class ConstraintRole {
  limits,         ///< the joints' position and velocity limits
  field_of_view,  ///< keeps image points inside the image and in front of the camera
  protects_view,  ///< keeps the protected points from being hidden (the occlusion rows: S_O's trigger)
  safety,         ///< keeps the robot off itself, the table and the objects (the tool slides on its rows)
};

const char* toString(ConstraintRole role);

/// Rows [first, first + count) of a constraint's block, counted from the block's first row in the QP.
struct RowRange {
  int first = 0;
  int count = 0;
};

class Constraint {
 public:
  explicit Constraint(std::string name) : name_(std::move(name)) {}
  virtual ~Constraint() = default;
  const std::string& name() const { return name_; }
  /// The most rows apply() can append for the current inputs.
  virtual int maxRows() const = 0;
  /// The most rows apply() appends in any tick, fixed when the constraint is made: the controller's QP
  /// storage is sized from it once (ServoConstraints::rowCapacity: over the constraints addTo() adds).
  virtual int rowCapacity() const = 0;
  /// Adds this constraint to `problem` and returns its smallest margin in its own units (px, rad, ...):
  /// >= 0 while the protected quantity is inside its admissible set, +inf when it has nothing to protect.
  virtual double apply(QpProblem& problem) = 0;
  /// The rows of one named part of the block, as apply() lays them out for the current inputs (e.g.
  /// FovConstraint's "tool"); empty when there is no such part.
  virtual RowRange rowsOf(std::string_view part) const {
    (void)part;
    return {};
  }
  /// What row `row` of the block (counted from its first row) guards, as apply() laid it out last, for
  /// messages: e.g. "tool behind occluder 2, edge 3" or "tool_arm.wrist-occluder1". Allocates.
  virtual std::string describeRow(int row) const { return name_ + " row " + std::to_string(row); }

 private:
  std::string name_;
};

}  // namespace clearview
