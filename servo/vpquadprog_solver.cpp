#include "servo/vpquadprog_solver.h"

#include <visp3/core/vpQuadProg.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include <iostream>
#include <sstream>
#include <vector>

namespace clearview {
namespace {

constexpr int kMaxSolves = 3;        ///< first solve plus re-solves from the returned active set
constexpr double kActiveTol = 1e-7;  ///< |C x - d| below this (relative) counts as active
constexpr double kMultiplierTol = 1e-7;

/// Routes std::cout to nowhere while alive: vpQuadProg prints diagnostics on its own.
class SilenceStdout {
 public:
  SilenceStdout() : saved_(std::cout.rdbuf(sink_.rdbuf())) {}
  ~SilenceStdout() { std::cout.rdbuf(saved_); }

 private:
  std::ostringstream sink_;
  std::streambuf* saved_;
};

/// Where row k of vpQuadProg's C x <= d comes from.
struct RowSource {
  enum Kind { row, upper, lower } kind;
  int index;
  bool operator==(const RowSource& o) const { return kind == o.kind && index == o.index; }
};

/// vpQuadProg with read access to the active set it will warm-start from.
class InspectableQuadProg : public vpQuadProg {
 public:
  const std::vector<unsigned int>& activeSet() const { return active; }
};

/// True when the rows `set` of C are linearly independent (vpQuadProg 3.5 crashes in solveByProjection when
/// it warm-starts from dependent rows).
bool independentRows(const vpMatrix& C, const std::vector<unsigned int>& set) {
  if (set.empty()) return true;
  if (set.size() > static_cast<size_t>(kDof)) return false;
  Eigen::MatrixXd A(set.size(), kDof);
  for (size_t a = 0; a < set.size(); ++a) {
    if (set[a] >= C.getRows()) return false;
    for (int j = 0; j < kDof; ++j)
      A(a, j) = C[set[a]][j];
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A.transpose());
  qr.setThreshold(1e-9);
  return qr.rank() == static_cast<Eigen::Index>(set.size());
}

}  // namespace

struct VpQuadProgSolver::Impl {
  InspectableQuadProg qp;
  std::uint64_t structure = 0;
  std::vector<RowSource> sources, previous_sources;
  long resolves = 0;
};

VpQuadProgSolver::VpQuadProgSolver() : impl_(std::make_unique<Impl>()) {}
VpQuadProgSolver::~VpQuadProgSolver() = default;
void VpQuadProgSolver::reset() {
  impl_->qp.resetActiveSet();
  impl_->previous_sources.clear();
}
long VpQuadProgSolver::resolves() const {
  return impl_->resolves;
}

void VpQuadProgSolver::solve(const QpProblem& p, QpSolution& out) {
  Impl& im = *impl_;
  out.lambda.setZero(p.rows());
  out.mu_lower.setZero();
  out.mu_upper.setZero();
  out.iterations = 0;
  Eigen::LLT<QpMatrix> llt(p.H);
  if (llt.info() != Eigen::Success || !p.c.allFinite()) {
    out.status = QpStatus::numerical_error;
    return;
  }
  // min x'Hx/2 + c'x  ==  min ||L^T x - r||^2 / 2 + const with H = L L^T and r = -L^{-1} c.
  const QpMatrix Lt = llt.matrixU();
  const QpVector r = llt.matrixL().solve(-p.c);

  // C x <= d in a fixed order: rows of E (finite g), then finite upper bounds, then finite lower bounds.
  im.sources.clear();
  for (int i = 0; i < p.rows(); ++i)
    if (std::isfinite(p.g[i])) im.sources.push_back({RowSource::row, i});
  for (int j = 0; j < kDof; ++j)
    if (std::isfinite(p.upper[j])) im.sources.push_back({RowSource::upper, j});
  for (int j = 0; j < kDof; ++j)
    if (std::isfinite(p.lower[j])) im.sources.push_back({RowSource::lower, j});
  // vpQuadProg silently reuses its stored active set for any problem with the same row count: reset it
  // unless the rows mean the same constraints as last time.
  if (p.structure_id == 0 || p.structure_id != im.structure || im.sources != im.previous_sources)
    im.qp.resetActiveSet();
  im.structure = p.structure_id;
  im.previous_sources = im.sources;

  const int rows = static_cast<int>(im.sources.size());
  vpMatrix Q(kDof, kDof), C(rows, kDof);
  vpColVector rv(kDof), d(rows), x(kDof);
  for (int i = 0; i < kDof; ++i) {
    rv[i] = r[i];
    for (int j = 0; j < kDof; ++j)
      Q[i][j] = Lt(i, j);
  }
  for (int k = 0; k < rows; ++k) {
    const RowSource& s = im.sources[k];
    for (int j = 0; j < kDof; ++j)
      C[k][j] = 0.0;
    if (s.kind == RowSource::row) {
      for (int j = 0; j < kDof; ++j)
        C[k][j] = -p.E(s.index, j);
      d[k] = -p.g[s.index];
    } else if (s.kind == RowSource::upper) {
      C[k][s.index] = 1.0;
      d[k] = p.upper[s.index];
    } else {
      C[k][s.index] = -1.0;
      d[k] = -p.lower[s.index];
    }
  }

  if (!independentRows(C, im.qp.activeSet())) im.qp.resetActiveSet();

  QpVector xe = QpVector::Zero();
  bool multipliers_ok = false;
  Eigen::VectorXd mu;
  std::vector<int> act;
  for (int attempt = 0; attempt < kMaxSolves && !multipliers_ok; ++attempt) {
    bool feasible = false;
    {
      SilenceStdout quiet;
      try {
        feasible = im.qp.solveQPi(Q, rv, C, d, x, false, 1e-9);
      } catch (const vpException&) {
        out.status = QpStatus::numerical_error;
        im.qp.resetActiveSet();
        return;
      }
    }
    ++out.iterations;
    if (attempt > 0) ++im.resolves;
    for (int j = 0; j < kDof; ++j)
      xe[j] = x[j];
    if (!feasible || !xe.allFinite() || p.maxViolation(xe) > 1e-6) {
      out.x = xe;
      out.status = QpStatus::infeasible;
      // Its active set after a failure may hold dependent rows, from which vpQuadProg 3.5 crashes (in
      // solveByProjection) on the next call: only an optimal answer is worth warm-starting from.
      im.qp.resetActiveSet();
      return;
    }
    // Multipliers of the active rows from stationarity H x + c + C_A^T mu = 0, in the least-squares sense.
    act.clear();
    for (int k = 0; k < rows; ++k) {
      double ck = 0;
      for (int j = 0; j < kDof; ++j)
        ck += C[k][j] * xe[j];
      if (std::abs(ck - d[k]) <= kActiveTol * std::max(1.0, std::abs(d[k]))) act.push_back(k);
    }
    const QpVector grad = p.H * xe + p.c;
    Eigen::MatrixXd CA(kDof, act.size());
    for (size_t a = 0; a < act.size(); ++a)
      for (int j = 0; j < kDof; ++j)
        CA(j, a) = C[act[a]][j];
    mu = act.empty() ? Eigen::VectorXd() : Eigen::VectorXd(CA.colPivHouseholderQr().solve(-grad));
    const double scale = std::max(1.0, grad.cwiseAbs().maxCoeff());
    multipliers_ok = act.empty() || mu.minCoeff() >= -kMultiplierTol * scale;
  }
  out.x = xe;
  out.cost = p.cost(xe);
  if (!multipliers_ok) {
    out.status = QpStatus::numerical_error;  // still a negative multiplier: not an optimum
    im.qp.resetActiveSet();
    return;
  }
  for (size_t a = 0; a < act.size(); ++a) {
    const RowSource& s = im.sources[act[a]];
    if (s.kind == RowSource::row)
      out.lambda[s.index] = mu[a];
    else if (s.kind == RowSource::upper)
      out.mu_upper[s.index] = mu[a];
    else
      out.mu_lower[s.index] = mu[a];
  }
  out.status = QpStatus::optimal;
}

}  // namespace clearview
