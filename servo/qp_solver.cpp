#include "servo/qp_solver.h"

#include "servo/active_set_solver.h"
#include "servo/ipopt_solver.h"
#include "servo/vpquadprog_solver.h"

#include <stdexcept>

namespace clearview {

const std::vector<std::string>& qpSolverNames() {
  static const std::vector<std::string> names = {"active-set", "ipopt", "vpquadprog"};
  return names;
}

std::unique_ptr<QpSolver> createQpSolver(const std::string& name) {
  if (name == "active-set") return std::make_unique<ActiveSetSolver>();
  if (name == "ipopt") return std::make_unique<IpoptSolver>();
  if (name == "vpquadprog") return std::make_unique<VpQuadProgSolver>();
  throw std::invalid_argument("unknown QP solver '" + name + "' (expected active-set, ipopt or vpquadprog)");
}

}  // namespace clearview
