#include "servo/safe_qp_solve.h"

#include <chrono>

namespace clearview {
namespace {

constexpr double kBoundSlack = 1e-9;

bool usable(const QpProblem& p, const QpSolution& s) {
  return s.status == QpStatus::optimal && s.x.allFinite() &&
         (s.x - p.lower).minCoeff() >= -kBoundSlack * (1.0 + p.lower.cwiseAbs().maxCoeff()) &&
         (p.upper - s.x).minCoeff() >= -kBoundSlack * (1.0 + p.upper.cwiseAbs().maxCoeff());
}

}  // namespace

const char* toString(QpFallback f) {
  switch (f) {
    case QpFallback::none:
      return "none";
    case QpFallback::relaxed:
      return "relaxed";
    case QpFallback::brake:
      return "brake";
  }
  return "unknown";
}

SafeQpResult SafeQpSolve::solve(const QpProblem& problem, const JointVector& qd, double dt) {
  SafeQpResult r;
  const auto t0 = std::chrono::steady_clock::now();
  solver_.solve(problem, solution_);
  r.status = solution_.status;
  if (usable(problem, solution_)) {
    r.qdd = solution_.x;
  } else {
    // The braking acceleration, inside the bounds (if the bounds cross, the lower one wins).
    const JointVector brake = (-qd / dt).cwiseMin(problem.upper).cwiseMax(problem.lower);
    relaxed_ = problem;
    for (int i = 0; i < problem.rows(); ++i) {
      const double at_brake = problem.E.row(i).dot(brake);
      if (at_brake < problem.g[i]) {
        relaxed_.g[i] = at_brake;
        ++r.relaxed_rows;
      }
    }
    relaxed_.structure_id = 0;  // different data: no warm start from or into it
    solver_.solve(relaxed_, solution_);
    if (usable(relaxed_, solution_)) {
      r.qdd = solution_.x;
      r.fallback = QpFallback::relaxed;
    } else {
      r.qdd = brake.allFinite() ? brake : JointVector::Zero();
      r.fallback = QpFallback::brake;
    }
  }
  r.solve_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace clearview
