#pragma once
/// \file safe_qp_solve.h
/// The controller's use of a QP solver: it never returns garbage.

#include "servo/constraint.h"
#include "servo/qp_solver.h"

namespace clearview {

/// How the tick's acceleration was obtained.
enum class QpFallback {
  none,               ///< the QP's optimum
  relaxed_lower,      ///< only rows outside the protected and safety ranges were relaxed (see SafeQpSolve)
  relaxed_protected,  ///< the protected rows too, not the safety rows
  relaxed,  ///< the QP was infeasible or failed: the violated rows were relaxed to what braking satisfies
  brake,    ///< the relaxed QP failed too: the braking acceleration itself
};

const char* toString(QpFallback fallback);

struct SafeQpResult {
  JointVector qdd = JointVector::Zero();
  QpStatus status = QpStatus::numerical_error;  ///< the first solve's status
  QpFallback fallback = QpFallback::none;
  int relaxed_rows = 0;
  double solve_us = 0.0;  ///< all solves of this tick
};

/// Solves the tick's QP and, when that fails, degrades by priority: the bounds (joint limits) are never
/// relaxed, the safety rows (the collision constraint) last, the protected rows (the occlusion constraint)
/// only when relaxing the others is not enough, the other rows (the field of view) first:
/// 1. relax the lower rows: the braking acceleration \f$ \ddot q_b = \mathrm{clamp}(-\dot q / dt, l, u) \f$
///    satisfies the bounds (the joint-limit bounds contain it by construction); every row outside the
///    protected and safety ranges that it violates gets \f$ g_i \leftarrow E_i \ddot q_b \f$ (no worse than
///    braking) and the QP is solved again with the protected and safety rows as they are;
/// 2. relax the protected rows as well, keeping the safety rows;
/// 3. relax every row \f$ \ddot q_b \f$ violates, which makes the QP feasible, and solve again: the tasks are
///    still served as well as the relaxed constraints allow;
/// 4. brake: if that fails as well, \f$ \ddot q_b \f$ itself.
/// Any result is checked to be finite and within the bounds.
class SafeQpSolve {
 public:
  /// `row_capacity`: that of the problems it will be given (its relaxed copy is allocated here).
  explicit SafeQpSolve(QpSolver& solver, int row_capacity = kDefaultQpRows)
      : solver_(solver), relaxed_(row_capacity) {}
  /// `protects_view` and `safety`: the rows of the constraints of those roles (ConstraintRole,
  /// QpAssembly::rowsOf); every other row is relaxed first.
  SafeQpResult solve(const QpProblem& problem, const JointVector& qd, double dt, RowRange protects_view = {},
                     RowRange safety = {});
  /// After a solve that fell back: was row i relaxed?
  bool relaxed(const QpProblem& problem, int i) const { return relaxed_.g[i] != problem.g[i]; }

 private:
  QpSolver& solver_;
  QpProblem relaxed_;
  QpSolution solution_;
};

}  // namespace clearview
