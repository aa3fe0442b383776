#pragma once
/// \file safe_qp_solve.h
/// The controller's use of a QP solver: it never returns garbage.

#include "servo/qp_solver.h"

namespace clearview {

/// How the tick's acceleration was obtained.
enum class QpFallback {
  none,     ///< the QP's optimum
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

/// Solves the tick's QP and, when that fails, falls back in two steps:
/// 1. relax: the braking acceleration \f$ \ddot q_b = \mathrm{clamp}(-\dot q / dt, l, u) \f$ satisfies the
///    bounds (the joint-limit bounds contain it by construction); every row it violates gets
///    \f$ g_i \leftarrow E_i \ddot q_b \f$, which makes the relaxed QP feasible, and the QP is solved again:
///    the tasks are still served as well as the relaxed constraints allow;
/// 2. brake: if that fails as well, \f$ \ddot q_b \f$ itself.
/// Any result is checked to be finite and within the bounds.
class SafeQpSolve {
 public:
  explicit SafeQpSolve(QpSolver& solver) : solver_(solver) {}
  SafeQpResult solve(const QpProblem& problem, const JointVector& qd, double dt);
  /// After a solve that fell back: was row i relaxed?
  bool relaxed(const QpProblem& problem, int i) const { return relaxed_.g[i] != problem.g[i]; }

 private:
  QpSolver& solver_;
  QpProblem relaxed_;
  QpSolution solution_;
};

}  // namespace clearview
