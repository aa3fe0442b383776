#pragma once
/// \file constraint.h
/// Constraints: each appends inequality rows \f$ E\ddot q \ge g \f$ to the tick's QP and/or tightens its
/// bounds, from the current state (bound at construction). The FSM chooses which are active.

#include "servo/qp_problem.h"

#include <string>

namespace clearview {

class Constraint {
 public:
  explicit Constraint(std::string name) : name_(std::move(name)) {}
  virtual ~Constraint() = default;
  const std::string& name() const { return name_; }
  /// The most rows apply() can append.
  virtual int maxRows() const = 0;
  /// Adds this constraint to `problem` and returns its smallest margin in its own units (px, rad, ...):
  /// >= 0 while the protected quantity is inside its admissible set, +inf when it has nothing to protect.
  virtual double apply(QpProblem& problem) const = 0;

 private:
  std::string name_;
};

}  // namespace clearview
