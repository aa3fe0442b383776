#pragma once
/// \file active_set_solver.h
/// A dense dual active-set QP solver (Goldfarb & Idnani, Math. Programming 27, 1983) sized for the
/// controller.
///
/// Written here because no small dense active-set QP solver is packaged in Debian 12 (qpOASES, eiquadprog,
/// quadprog, OSQP, ProxQP, DAQP are not), Ipopt is two orders of magnitude too slow for 250 Hz, and ViSP's
/// vpQuadProg has no iteration cap and occasionally stops at a non-optimal point.

#include "servo/qp_solver.h"

#include <array>
#include <vector>

namespace clearview {

struct ActiveSetOptions {
  int max_iterations = 500;       ///< active-set changes before giving up (status iteration_limit)
  double feasibility_tol = 1e-9;  ///< a row counts as violated below -tol * max(1, |g|)
};

/// The dual method starts from the unconstrained minimum \f$ x = -H^{-1}c \f$ and adds violated constraints
/// one at a time, dropping those whose multiplier would turn negative, so that every iterate is dual feasible
/// and the cost grows monotonically; it stops when x is primal feasible (optimal) or when a violated
/// constraint cannot be satisfied by any step (infeasible). The factorisation \f$ J = L^{-T}Q \f$,
/// \f$ Q^T N_A = [R; 0] \f$ is updated with Givens rotations.
///
/// Warm start: when structure_id repeats, the rows active at the previous solution are added first (the
/// method may add any violated constraint next, so this changes the path, never the answer), which usually
/// reaches the new active set in as many steps as it has members. Bounds are handled as implicit rows.
/// No heap allocation once it has solved a problem of the largest row count it is given.
class ActiveSetSolver final : public QpSolver {
 public:
  explicit ActiveSetSolver(const ActiveSetOptions& options = ActiveSetOptions()) : options_(options) {}
  const char* name() const override { return "active-set"; }
  void solve(const QpProblem& problem, QpSolution& solution) override;
  void reset() override { warm_count_ = 0; }

 private:
  // Constraint numbering: [0, m) rows of E, [m, m+n) lower bounds, [m+n, m+2n) upper bounds.
  ActiveSetOptions options_;
  std::uint64_t warm_structure_ = 0;
  int warm_rows_ = -1;
  int warm_count_ = 0;
  std::array<int, kDof> warm_set_{};
  std::vector<char> is_active_;  ///< per constraint number, sized to the largest problem seen
};

}  // namespace clearview
