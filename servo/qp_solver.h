#pragma once
/// \file qp_solver.h
/// QP solvers behind one interface, chosen by name: "active-set" (ours), "ipopt", "vpquadprog".

#include "servo/qp_problem.h"

#include <memory>
#include <string>
#include <vector>

namespace clearview {

/// Solves QpProblem instances. A solver may keep state between calls to warm-start the next one when the
/// problem's structure_id is unchanged; reset() forgets it.
class QpSolver {
 public:
  virtual ~QpSolver() = default;
  virtual const char* name() const = 0;
  /// Solves `problem` into `solution`. Never reports optimal for an x that violates the constraints.
  virtual void solve(const QpProblem& problem, QpSolution& solution) = 0;
  virtual void reset() {}
};

/// Creates a solver by name; throws std::invalid_argument listing the valid names otherwise.
std::unique_ptr<QpSolver> createQpSolver(const std::string& name);
/// The valid names, in the order benchmarks print them.
const std::vector<std::string>& qpSolverNames();

}  // namespace clearview
