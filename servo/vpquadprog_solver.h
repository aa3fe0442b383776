#pragma once
/// \file vpquadprog_solver.h
/// ViSP's vpQuadProg (active set on the least-squares form) on the tick's QP, with its known 3.5 defects
/// handled: rows preconditioned so that no linearly dependent ones reach it (its qrPivot overflows the heap
/// on them: normalised, zero rows dropped, parallel rows merged, equality pairs passed as equalities), a
/// multiplier check with re-solve, a fixed row order with the stored active set reset whenever the rows
/// change meaning, and its diagnostics kept off stdout.

#include "servo/qp_solver.h"

#include <memory>

namespace clearview {

class VpQuadProgSolver final : public QpSolver {
 public:
  VpQuadProgSolver();
  ~VpQuadProgSolver() override;
  const char* name() const override { return "vpquadprog"; }
  void solve(const QpProblem& problem, QpSolution& solution) override;
  void reset() override;

  /// Solves that needed a second solve because the first answer had a negative multiplier.
  long resolves() const;

 private:
  struct Impl;  // keeps ViSP's headers out of ours
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearview
