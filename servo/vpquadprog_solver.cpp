#include "servo/vpquadprog_solver.h"

#include "core/quiet_stdout.h"

#include <visp3/core/vpQuadProg.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <numeric>
#include <sstream>
#include <vector>

namespace clearview {
namespace {

constexpr int kMaxSolves = 3;        ///< first solve plus re-solves from the returned active set
constexpr double kActiveTol = 1e-7;  ///< |C x - d| below this (relative) counts as active
constexpr double kMultiplierTol = 1e-7;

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

/// The rows C x <= d as vpQuadProg may see them. ViSP 3.5's vpMatrix::qrPivot (GSL branch, Debian's build)
/// overflows its output for a rank-deficient input, and solveByProjection reaches it whenever the active rows
/// are linearly dependent: a zero row, a repeated or scaled row, an inequality pair that is an equality
/// (docs/decisions.md, "vpQuadProg's rows preconditioned, and the solver refused in the loop"). So every row
/// is normalised; zero rows are dropped (or the QP is infeasible); parallel rows are merged into the
/// tightest; an anti-parallel pair that pins C x to one value becomes one equality (A x = b) instead of two
/// inequalities. Three or more dependent rows in general position are not caught here.
struct Preconditioned {
  std::vector<int> rows;      ///< kept inequality rows: index into the caller's C
  std::vector<int> eq_upper;  ///< equalities: the row whose C x <= d they keep (index into C)
  std::vector<int> eq_lower;  ///< and its anti-parallel partner
  std::vector<double> norm;   ///< of every caller's row
  bool infeasible = false;
};

Preconditioned precondition(const vpMatrix& C, const vpColVector& d) {
  constexpr double kZero = 1e-12, kSame = 1e-10, kTol = 1e-9;
  const int m = static_cast<int>(C.getRows()), n = static_cast<int>(C.getCols());
  Preconditioned out;
  out.norm.assign(m, 0.0);
  auto unit = [&](int k, int j) { return C[k][j] / out.norm[k]; };
  auto compare = [&](int a, int b) {  // +1 parallel, -1 anti-parallel, 0 neither
    double same = 0, opposite = 0;
    for (int j = 0; j < n; ++j) {
      same = std::max(same, std::abs(unit(a, j) - unit(b, j)));
      opposite = std::max(opposite, std::abs(unit(a, j) + unit(b, j)));
    }
    return same < kSame ? 1 : opposite < kSame ? -1 : 0;
  };
  for (int k = 0; k < m && !out.infeasible; ++k) {
    double sq = 0;
    for (int j = 0; j < n; ++j)
      sq += C[k][j] * C[k][j];
    out.norm[k] = std::sqrt(sq);
    const double dk = d[k] / std::max(out.norm[k], kZero);
    if (out.norm[k] < kZero) {  // 0 <= d: always true, or never
      out.infeasible = d[k] < -kTol;
      continue;
    }
    bool merged = false;
    for (size_t e = 0; e < out.eq_upper.size() && !merged; ++e) {  // against an equality C_e x = d_e
      const int u = out.eq_upper[e];
      const int how = compare(k, u);
      if (how == 0) continue;
      const double de = d[u] / out.norm[u];
      out.infeasible = how > 0 ? dk < de - kTol : -dk > de + kTol;
      merged = true;
    }
    for (size_t i = 0; i < out.rows.size() && !merged && !out.infeasible; ++i) {
      const int j = out.rows[i];
      const int how = compare(k, j);
      if (how == 0) continue;
      const double dj = d[j] / out.norm[j];
      merged = true;
      if (how > 0) {
        if (dk < dj) out.rows[i] = k;  // the tighter of two parallel rows
      } else if (dk + dj < -kTol) {
        out.infeasible = true;  // C_j x <= dj and C_j x >= -dk with -dk > dj
      } else if (dk + dj <= kTol) {
        out.eq_upper.push_back(j);  // C_j x = dj
        out.eq_lower.push_back(k);
        out.rows.erase(out.rows.begin() + static_cast<long>(i));
      } else {
        merged = false;  // a slab: both rows stay (they cannot be active together)
      }
    }
    if (!merged && !out.infeasible) out.rows.push_back(k);
  }
  return out;
}

/// min x'Hx/2 + c'x  ==  min ||L^T x - r||^2 / 2 + const with H = L L^T and r = -L^{-1} c: vpQuadProg's
/// Q = L^T and r. False when H is not positive definite or c is not finite.
bool leastSquaresForm(const QpProblem& p, vpMatrix& Q, vpColVector& rv) {
  Eigen::LLT<QpMatrix> llt(p.H);
  if (llt.info() != Eigen::Success || !p.c.allFinite()) return false;
  const QpMatrix Lt = llt.matrixU();
  const QpVector r = llt.matrixL().solve(-p.c);
  for (int i = 0; i < kDof; ++i) {
    rv[i] = r[i];
    for (int j = 0; j < kDof; ++j)
      Q[i][j] = Lt(i, j);
  }
  return true;
}

/// C x <= d in a fixed order: rows of E (finite g), then finite upper bounds, then finite lower bounds
/// (their sources in `all`).
void inequalities(const QpProblem& p, std::vector<RowSource>& all, vpMatrix& C, vpColVector& d) {
  all.clear();
  for (int i = 0; i < p.rows(); ++i)
    if (std::isfinite(p.g[i])) all.push_back({RowSource::row, i});
  for (int j = 0; j < kDof; ++j)
    if (std::isfinite(p.upper[j])) all.push_back({RowSource::upper, j});
  for (int j = 0; j < kDof; ++j)
    if (std::isfinite(p.lower[j])) all.push_back({RowSource::lower, j});
  const int rows = static_cast<int>(all.size());
  C.resize(rows, kDof);
  d.resize(rows);
  for (int k = 0; k < rows; ++k) {
    const RowSource& s = all[k];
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
}

/// The rows `which` of C x <= d, each divided by its norm.
void normalised(const vpMatrix& C, const vpColVector& d, const std::vector<int>& which,
                const std::vector<double>& norm, vpMatrix& Cr, vpColVector& dr) {
  const int m = static_cast<int>(which.size());
  Cr.resize(m, kDof);
  dr.resize(m);
  for (int i = 0; i < m; ++i) {
    const int k = which[i];
    for (int j = 0; j < kDof; ++j)
      Cr[i][j] = C[k][j] / norm[k];
    dr[i] = d[k] / norm[k];
  }
}

/// The rows of Cr x <= dr active at x (act), and the multipliers from stationarity H x + c + Cr_A^T mu +
/// A^T nu = 0 (least squares): mu >= 0 on the active inequality rows, nu free on the equalities. False
/// when a multiplier of an inequality is negative (x is no optimum).
bool multipliers(const QpProblem& p, const QpVector& xe, const vpMatrix& Cr, const vpColVector& dr,
                 const vpMatrix& A, std::vector<int>& act, Eigen::VectorXd& mu) {
  const int m = static_cast<int>(Cr.getRows()), neq = static_cast<int>(A.getRows());
  act.clear();
  for (int k = 0; k < m; ++k) {
    double ck = 0;
    for (int j = 0; j < kDof; ++j)
      ck += Cr[k][j] * xe[j];
    if (std::abs(ck - dr[k]) <= kActiveTol * std::max(1.0, std::abs(dr[k]))) act.push_back(k);
  }
  const QpVector grad = p.H * xe + p.c;
  const int na = static_cast<int>(act.size());
  Eigen::MatrixXd CA(kDof, na + neq);
  for (int a = 0; a < na; ++a)
    for (int j = 0; j < kDof; ++j)
      CA(j, a) = Cr[act[a]][j];
  for (int e = 0; e < neq; ++e)
    for (int j = 0; j < kDof; ++j)
      CA(j, na + e) = A[e][j];
  mu = na + neq == 0 ? Eigen::VectorXd() : Eigen::VectorXd(CA.colPivHouseholderQr().solve(-grad));
  const double scale = std::max(1.0, grad.cwiseAbs().maxCoeff());
  return na == 0 || mu.head(na).minCoeff() >= -kMultiplierTol * scale;
}

/// Back to the caller's rows: a normalised row's multiplier divided by the row's norm; an equality's goes
/// to whichever of its two rows it pushes against.
void assignMultipliers(const std::vector<RowSource>& all, const Preconditioned& pre,
                       const std::vector<int>& act, const Eigen::VectorXd& mu, QpSolution& out) {
  const int neq = static_cast<int>(pre.eq_upper.size());
  auto assign = [&](int k, double value) {
    const RowSource& s = all[k];
    if (s.kind == RowSource::row)
      out.lambda[s.index] = value;
    else if (s.kind == RowSource::upper)
      out.mu_upper[s.index] = value;
    else
      out.mu_lower[s.index] = value;
  };
  for (size_t a = 0; a < act.size(); ++a)
    assign(pre.rows[act[a]], mu[a] / pre.norm[pre.rows[act[a]]]);
  for (int e = 0; e < neq; ++e) {
    const double nu = mu[act.size() + e];
    if (nu >= 0)
      assign(pre.eq_upper[e], nu / pre.norm[pre.eq_upper[e]]);
    else
      assign(pre.eq_lower[e], -nu / pre.norm[pre.eq_lower[e]]);
  }
}

}  // namespace

struct VpQuadProgSolver::Impl {
  InspectableQuadProg qp;
  std::uint64_t structure = 0;
  std::vector<RowSource> all_sources;                ///< every finite row and bound, in C's order
  std::vector<RowSource> sources, previous_sources;  ///< what vpQuadProg saw: kept rows, then equalities
  long resolves = 0;

  /// vpQuadProg silently reuses its stored active set for any problem with the same row count: reset it
  /// unless the rows it sees (pre's, from all_sources) mean the same constraints as last time, and when
  /// its rows of Cr are dependent.
  void matchActiveSet(const Preconditioned& pre, std::uint64_t structure_id, const vpMatrix& Cr) {
    sources.clear();
    for (int k : pre.rows)
      sources.push_back(all_sources[k]);
    for (int k : pre.eq_upper)
      sources.push_back(all_sources[k]);
    if (structure_id == 0 || structure_id != structure || sources != previous_sources) qp.resetActiveSet();
    structure = structure_id;
    previous_sources = sources;
    if (!independentRows(Cr, qp.activeSet())) qp.resetActiveSet();
  }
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
  prepareMultipliers(out, p);
  out.mu_lower.setZero();
  out.mu_upper.setZero();
  out.iterations = 0;
  vpMatrix Q(kDof, kDof), C;
  vpColVector rv(kDof), d, x(kDof);
  if (!leastSquaresForm(p, Q, rv)) {
    out.status = QpStatus::numerical_error;
    return;
  }
  std::vector<RowSource>& all = im.all_sources;
  inequalities(p, all, C, d);

  // What vpQuadProg sees: normalised rows, no zero, parallel or equality-pair rows (see precondition()).
  const Preconditioned pre = precondition(C, d);
  if (pre.infeasible) {
    out.status = QpStatus::infeasible;
    im.qp.resetActiveSet();
    return;
  }
  const int neq = static_cast<int>(pre.eq_upper.size());
  vpMatrix Cr, A;
  vpColVector dr, b;
  normalised(C, d, pre.rows, pre.norm, Cr, dr);
  normalised(C, d, pre.eq_upper, pre.norm, A, b);
  std::vector<unsigned int> equalities(neq);
  std::iota(equalities.begin(), equalities.end(), 0u);
  if (!independentRows(A, equalities)) {
    out.status = QpStatus::numerical_error;  // dependent equalities: qrPivot would overflow on them
    im.qp.resetActiveSet();
    return;
  }

  im.matchActiveSet(pre, p.structure_id, Cr);

  QpVector xe = QpVector::Zero();
  bool multipliers_ok = false;
  Eigen::VectorXd mu;
  std::vector<int> act;
  for (int attempt = 0; attempt < kMaxSolves && !multipliers_ok; ++attempt) {
    bool feasible = false;
    try {
      QuietStdout quiet;  // vpQuadProg prints diagnostics on its own
      feasible = neq == 0 ? im.qp.solveQPi(Q, rv, Cr, dr, x, false, 1e-9)
                          : im.qp.solveQP(Q, rv, A, b, Cr, dr, x, 1e-9);
    } catch (const vpException&) {
      out.status = QpStatus::numerical_error;
      im.qp.resetActiveSet();
      return;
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
    multipliers_ok = multipliers(p, xe, Cr, dr, A, act, mu);
  }
  out.x = xe;
  out.cost = p.cost(xe);
  if (!multipliers_ok) {
    out.status = QpStatus::numerical_error;  // still a negative multiplier: not an optimum
    im.qp.resetActiveSet();
    return;
  }
  assignMultipliers(all, pre, act, mu, out);
  out.status = QpStatus::optimal;
}

}  // namespace clearview
