#pragma once
/// \file constraint.h
/// Constraints: each appends inequality rows \f$ E\ddot q \ge g \f$ to the tick's QP and/or tightens its
/// bounds, from the current state (bound at construction). The FSM chooses which are active.

#include "servo/qp_problem.h"

#include <string>
#include <string_view>

namespace clearview {

/// When the tick's QP is infeasible, SafeQpSolve relaxes the violated rows tier by tier: the ordinary ones
/// (joint limits, FoV) first, then the ones protecting the view (occlusion), the safety ones (collision)
/// last. At most one constraint of a tick takes each of the last two tiers (SafeQpSolve takes one range of
/// rows for each).
enum class RelaxTier { ordinary, protects_view, safety };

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
  /// The most rows apply() can append.
  virtual int maxRows() const = 0;
  virtual RelaxTier relaxTier() const { return RelaxTier::ordinary; }
  /// Adds this constraint to `problem` and returns its smallest margin in its own units (px, rad, ...):
  /// >= 0 while the protected quantity is inside its admissible set, +inf when it has nothing to protect.
  virtual double apply(QpProblem& problem) const = 0;
  /// The rows of one named part of the block, as apply() lays them out for the current inputs (e.g.
  /// FovConstraint's "tool"); empty when there is no such part.
  virtual RowRange rowsOf(std::string_view part) const {
    (void)part;
    return {};
  }

 private:
  std::string name_;
};

}  // namespace clearview
