#pragma once
/// \file qp_assembly.h
/// Builds the tick's QP from weighted tasks and constraints:
/// \f$ H = \sum_i A_i^T W_i A_i + \epsilon I,\ c = -\sum_i A_i^T W_i b_i \f$, rows and bounds from the
/// constraints. It never allocates after construction.

#include "servo/constraint.h"
#include "servo/qp_problem.h"
#include "servo/task.h"

#include <array>
#include <string>

namespace clearview {

/// What the assembly measured, per constraint, for logs.
struct ConstraintReport {
  const Constraint* constraint = nullptr;
  ConstraintRole role = ConstraintRole::limits;
  int first_row = 0;
  int rows = 0;
  double margin = 0.0;
};

inline constexpr int kMaxConstraints = 16;

/// What constraints are added to, with the role each plays: the tick's QpAssembly, or at start-up a
/// RowCapacityCounter that sizes its storage (ServoConstraints::addTo, servo/servo_context.h, adds them to
/// either).
class ConstraintSink {
 public:
  virtual void addConstraint(Constraint& constraint, ConstraintRole role) = 0;

 protected:
  ~ConstraintSink() = default;
};

/// Sums the row capacities of the constraints added to it.
class RowCapacityCounter final : public ConstraintSink {
 public:
  void addConstraint(Constraint& constraint, ConstraintRole role) override {
    (void)role;
    rows_ += constraint.rowCapacity();
  }
  int rows() const { return rows_; }

 private:
  int rows_ = 0;
};

class QpAssembly final : public ConstraintSink {
 public:
  /// `regularisation`: \f$ \epsilon \f$ added to H's diagonal, making H positive definite whatever the tasks.
  /// `row_capacity`: the most inequality rows a problem will hold (its storage is allocated here once).
  explicit QpAssembly(double regularisation = 1e-6, int row_capacity = kDefaultQpRows)
      : regularisation_(regularisation), problem_(row_capacity) {}

  /// Starts a new problem: no task, no row, infinite bounds.
  void begin();
  /// Adds \f$ w \|A\ddot q - b\|^2 \f$.
  void addTask(const Task& task, double weight);
  /// Adds \f$ \|A\ddot q - b\|^2_{diag(w)} \f$ with one weight per row.
  void addTask(const Task& task, const TaskVector& weights);
  /// Appends the constraint's rows, in the role it plays in this QP (at most one constraint of
  /// ConstraintRole::protects_view and one of ConstraintRole::safety: std::logic_error otherwise).
  void addConstraint(Constraint& constraint, ConstraintRole role) override;
  /// Adds the regularisation and seals the problem (sets structure_id from the constraints and row counts).
  const QpProblem& finish();

  const QpProblem& problem() const { return problem_; }
  int constraintCount() const { return constraint_count_; }
  const ConstraintReport& report(int i) const { return reports_[i]; }
  /// The rows of the problem's constraint of `role` (empty without one; the first one for `limits` and
  /// `field_of_view`, of which there may be several).
  RowRange rowsOf(ConstraintRole role) const;
  /// Wall time of the last begin() .. finish(), microseconds.
  double buildMicroseconds() const { return build_us_; }

 private:
  double regularisation_;
  QpProblem problem_;
  TaskRows rows_;
  std::array<ConstraintReport, kMaxConstraints> reports_;
  int constraint_count_ = 0;
  std::uint64_t structure_hash_ = 0;
  long long start_ns_ = 0;
  double build_us_ = 0.0;
};

}  // namespace clearview
