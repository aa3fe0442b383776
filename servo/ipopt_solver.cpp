#include "servo/ipopt_solver.h"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include <sstream>

namespace clearview {
namespace {

constexpr double kIpoptInfinity = 2e19;  // Ipopt's default nlp_upper_bound_inf is 1e19

double clampInfinity(double v) {
  return std::max(-kIpoptInfinity, std::min(kIpoptInfinity, v));
}

/// The QP as an Ipopt NLP: f = x'Hx/2 + c'x, g(x) = E x >= g, l <= x <= u.
class QpNlp : public Ipopt::TNLP {
 public:
  const QpProblem* problem = nullptr;
  QpSolution* solution = nullptr;
  bool warm = false;
  QpVector x0 = QpVector::Zero(), zl0 = QpVector::Zero(), zu0 = QpVector::Zero();
  QpRowValues lambda0;
  Ipopt::SolverReturn status = Ipopt::INTERNAL_ERROR;

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = kDof;
    m = problem->rows();
    nnz_jac = m * kDof;
    nnz_h = kDof * (kDof + 1) / 2;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m,
                       Ipopt::Number* gl, Ipopt::Number* gu) override {
    for (int j = 0; j < n; ++j) {
      xl[j] = clampInfinity(problem->lower[j]);
      xu[j] = clampInfinity(problem->upper[j]);
    }
    for (int i = 0; i < m; ++i) {
      gl[i] = clampInfinity(problem->g[i]);
      gu[i] = kIpoptInfinity;
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z, Ipopt::Number* zl,
                          Ipopt::Number* zu, Ipopt::Index m, bool init_lambda,
                          Ipopt::Number* lambda) override {
    if (init_x)
      for (int j = 0; j < n; ++j)
        x[j] = x0[j];
    if (init_z)
      for (int j = 0; j < n; ++j) {
        zl[j] = zl0[j];
        zu[j] = zu0[j];
      }
    if (init_lambda)
      for (int i = 0; i < m; ++i)
        lambda[i] = lambda0[i];
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = problem->cost(Eigen::Map<const QpVector>(x));
    return true;
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number* grad) override {
    Eigen::Map<QpVector> gradient(grad);
    gradient = problem->H * Eigen::Map<const QpVector>(x) + problem->c;
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Number* g) override {
    for (int i = 0; i < m; ++i)
      g[i] = problem->E.row(i).dot(Eigen::Map<const QpVector>(x));
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Index m, Ipopt::Index, Ipopt::Index* rows,
                  Ipopt::Index* cols, Ipopt::Number* values) override {
    int k = 0;
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < kDof; ++j, ++k) {
        if (values)
          values[k] = problem->E(i, j);
        else {
          rows[k] = i;
          cols[k] = j;
        }
      }
    return true;
  }
  bool eval_h(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Number obj_factor, Ipopt::Index,
              const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index* rows, Ipopt::Index* cols,
              Ipopt::Number* values) override {
    int k = 0;
    for (int i = 0; i < kDof; ++i)
      for (int j = 0; j <= i; ++j, ++k) {
        if (values)
          values[k] = obj_factor * problem->H(i, j);
        else {
          rows[k] = i;
          cols[k] = j;
        }
      }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn s, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number* zl, const Ipopt::Number* zu, Ipopt::Index m,
                         const Ipopt::Number*, const Ipopt::Number* lambda, Ipopt::Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    status = s;
    for (int j = 0; j < n; ++j) {
      solution->x[j] = x[j];
      solution->mu_lower[j] = zl[j];
      solution->mu_upper[j] = zu[j];
    }
    // Ipopt's Lagrangian is f + lambda^T g: for g >= g_l its multipliers are <= 0.
    for (int i = 0; i < m; ++i)
      solution->lambda[i] = -lambda[i];
  }
};

}  // namespace

struct IpoptSolver::Impl {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Ipopt::SmartPtr<QpNlp> nlp = new QpNlp;
  std::uint64_t structure = 0;
  int rows = -1;
  bool have_previous = false;
  QpSolution previous;  ///< the last optimal iterate, to warm-start from
};

IpoptSolver::IpoptSolver() : impl_(std::make_unique<Impl>()) {
  impl_->app = IpoptApplicationFactory();
  Ipopt::OptionsList& o = *impl_->app->Options();
  o.SetIntegerValue("print_level", 0);
  o.SetStringValue("sb", "yes");  // no banner
  o.SetStringValue("hessian_constant", "yes");
  o.SetStringValue("jac_c_constant", "yes");
  o.SetStringValue("jac_d_constant", "yes");
  o.SetNumericValue("tol", 1e-11);
  o.SetNumericValue("constr_viol_tol", 1e-9);
  o.SetNumericValue("acceptable_tol", 1e-9);     // an "acceptable" exit must still be accurate
  o.SetNumericValue("bound_relax_factor", 0.0);  // solve the given problem, not one with relaxed bounds
  o.SetIntegerValue("max_iter", 3000);
  std::istringstream no_options_file;  // do not read an ipopt.opt from the working directory
  impl_->app->Initialize(no_options_file);
}

IpoptSolver::~IpoptSolver() = default;

void IpoptSolver::reset() {
  impl_->have_previous = false;
}

void IpoptSolver::solve(const QpProblem& problem, QpSolution& out) {
  Impl& im = *impl_;
  QpNlp& nlp = *im.nlp;
  const bool warm = im.have_previous && problem.structure_id != 0 && problem.structure_id == im.structure &&
                    problem.rows() == im.rows;
  if (warm) {
    nlp.x0 = im.previous.x;
    nlp.zl0 = im.previous.mu_lower;
    nlp.zu0 = im.previous.mu_upper;
    nlp.lambda0 = -im.previous.lambda;
  } else {
    nlp.x0.setZero();
  }
  im.app->Options()->SetStringValue("warm_start_init_point", warm ? "yes" : "no");
  nlp.problem = &problem;
  nlp.solution = &out;
  prepareMultipliers(out, problem);
  const Ipopt::ApplicationReturnStatus rc = im.app->OptimizeTNLP(im.nlp);
  const Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = im.app->Statistics();
  out.iterations = Ipopt::IsValid(stats) ? stats->IterationCount() : 0;
  switch (rc) {
    case Ipopt::Solve_Succeeded:
    case Ipopt::Solved_To_Acceptable_Level:
      out.status = QpStatus::optimal;
      break;
    case Ipopt::Infeasible_Problem_Detected:
      out.status = QpStatus::infeasible;
      break;
    case Ipopt::Maximum_Iterations_Exceeded:
    case Ipopt::Maximum_CpuTime_Exceeded:
      out.status = QpStatus::iteration_limit;
      break;
    default:
      out.status = QpStatus::numerical_error;
  }
  // Never call a point optimal that violates the constraints beyond Ipopt's own tolerance.
  if (out.status == QpStatus::optimal && problem.maxViolation(out.x) > 1e-7)
    out.status = QpStatus::infeasible;
  out.cost = problem.cost(out.x);
  im.structure = problem.structure_id;
  im.rows = problem.rows();
  im.have_previous = out.status == QpStatus::optimal;
  if (im.have_previous) im.previous = out;
}

}  // namespace clearview
