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
    case QpFallback::relaxed_lower:
      return "relaxed_lower";
    case QpFallback::relaxed_protected:
      return "relaxed_protected";
    case QpFallback::relaxed:
      return "relaxed";
    case QpFallback::brake:
      return "brake";
  }
  return "unknown";
}

SafeQpResult SafeQpSolve::solve(const QpProblem& problem, const JointVector& qd, double dt,
                                RowRange protects_view, RowRange safety) {
  const int protected_first = protects_view.first, protected_count = protects_view.count;
  const int safety_first = safety.first, safety_count = safety.count;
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
    relaxed_.structure_id = 0;  // different data: no warm start from or into it
    // Relaxes to the braking value every violated row up to priority `level` (0 the others, 1 the
    // protected ones too, 2 every row); false if none was.
    auto relax = [&](int level) {
      bool any = false;
      for (int i = 0; i < problem.rows(); ++i) {
        const int priority = i >= safety_first && i < safety_first + safety_count            ? 2
                             : i >= protected_first && i < protected_first + protected_count ? 1
                                                                                             : 0;
        const double at_brake = problem.E.row(i).dot(brake);
        if (priority <= level && at_brake < relaxed_.g[i]) {
          relaxed_.g[i] = at_brake;
          ++r.relaxed_rows;
          any = true;
        }
      }
      return any;
    };
    auto solveRelaxed = [&](QpFallback fallback) {
      solver_.solve(relaxed_, solution_);
      if (!usable(relaxed_, solution_)) return false;
      r.qdd = solution_.x;
      r.fallback = fallback;
      return true;
    };
    const bool tiers = protected_count > 0 || safety_count > 0;
    bool ok = tiers && relax(0) && solveRelaxed(QpFallback::relaxed_lower);
    if (!ok && safety_count > 0) ok = relax(1) && solveRelaxed(QpFallback::relaxed_protected);
    if (!ok) {
      relax(2);
      ok = solveRelaxed(QpFallback::relaxed);
    }
    if (!ok) {
      r.qdd = brake.allFinite() ? brake : JointVector::Zero();
      r.fallback = QpFallback::brake;
    }
  }
  r.solve_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace clearview
