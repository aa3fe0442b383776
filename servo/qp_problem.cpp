#include "servo/qp_problem.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace clearview {

QpProblem::QpProblem(int capacity) {
  if (capacity < 0) throw std::invalid_argument("QP row capacity " + std::to_string(capacity));
  E = QpRows::Zero(capacity, kDof);
  g = Eigen::VectorXd::Zero(capacity);
}

void QpProblem::resizeRows(int rows) {
  if (rows < 0 || rows > capacity())
    throw std::length_error("QP with " + std::to_string(rows) + " inequality rows (capacity " +
                            std::to_string(capacity()) + ")");
  rows_ = rows;
}

void QpProblem::appendRow(const QpRow& row, double g_i) {
  if (rows_ == capacity())
    throw std::length_error("QP inequality rows exceed the capacity of " + std::to_string(capacity()) +
                            ": a constraint appended more rows than its rowCapacity()");
  E.row(rows_) = row;
  g[rows_] = g_i;
  ++rows_;
}

void QpProblem::clearConstraints() {
  rows_ = 0;
  lower.setConstant(-INFINITY);
  upper.setConstant(INFINITY);
}

double QpProblem::maxViolation(const QpVector& x) const {
  double worst = 0.0;
  for (int i = 0; i < rows(); ++i)
    worst = std::max(worst, g[i] - E.row(i).dot(x));
  worst = std::max(worst, (lower - x).maxCoeff());
  worst = std::max(worst, (x - upper).maxCoeff());
  return worst;
}

const char* toString(QpStatus status) {
  switch (status) {
    case QpStatus::optimal:
      return "optimal";
    case QpStatus::infeasible:
      return "infeasible";
    case QpStatus::iteration_limit:
      return "iteration_limit";
    case QpStatus::numerical_error:
      return "numerical_error";
  }
  return "unknown";
}

double KktResiduals::max() const {
  return std::max({stationarity, primal, dual, complementarity});
}

void prepareMultipliers(QpSolution& s, const QpProblem& p) {
  if (s.lambda.size() != p.capacity())
    s.lambda.setZero(p.capacity());
  else
    s.lambda.setZero();  // rows of an earlier, longer problem too
}

KktResiduals kktResiduals(const QpProblem& p, const QpSolution& s) {
  KktResiduals r;
  QpVector grad = p.H * s.x + p.c - s.mu_lower + s.mu_upper;
  for (int i = 0; i < p.rows(); ++i) {
    grad -= s.lambda[i] * p.E.row(i).transpose();
    const double slack = p.E.row(i).dot(s.x) - p.g[i];
    r.primal = std::max(r.primal, -slack);
    r.dual = std::max(r.dual, -s.lambda[i]);
    if (std::isfinite(slack)) r.complementarity = std::max(r.complementarity, std::abs(s.lambda[i] * slack));
  }
  for (int j = 0; j < kDof; ++j) {
    const double sl = s.x[j] - p.lower[j], su = p.upper[j] - s.x[j];
    r.primal = std::max({r.primal, -sl, -su});
    r.dual = std::max({r.dual, -s.mu_lower[j], -s.mu_upper[j]});
    if (std::isfinite(sl)) r.complementarity = std::max(r.complementarity, std::abs(s.mu_lower[j] * sl));
    if (std::isfinite(su)) r.complementarity = std::max(r.complementarity, std::abs(s.mu_upper[j] * su));
  }
  r.stationarity = grad.cwiseAbs().maxCoeff();
  return r;
}

}  // namespace clearview
