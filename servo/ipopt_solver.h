#pragma once
/// \file ipopt_solver.h
/// Ipopt (interior point) on the tick's QP: exact constant Hessian, warm start, silent. A reference and a
/// baseline for the benchmarks, far too slow for the 250 Hz loop.

#include "servo/qp_solver.h"

#include <memory>

namespace clearview {

class IpoptSolver final : public QpSolver {
 public:
  IpoptSolver();
  ~IpoptSolver() override;
  const char* name() const override { return "ipopt"; }
  void solve(const QpProblem& problem, QpSolution& solution) override;
  void reset() override;

 private:
  struct Impl;  // keeps Ipopt's headers out of ours
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearview
