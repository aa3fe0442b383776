#include "servo/active_set_solver.h"

#include <Eigen/Cholesky>

#include <cmath>
#include <limits>

namespace clearview {
namespace {

using Mat = QpMatrix;
using Vec = QpVector;

constexpr double kInf = std::numeric_limits<double>::infinity();
/// |z| / |d| below this: the violated row is a combination of the active ones (for 14 unknowns in double).
constexpr double kDependenceTolerance = 1e-10;
constexpr int n = kDof;

/// A view of constraint k of the problem in the form n_k^T x >= b_k.
struct Constraints {
  const QpProblem& p;
  int m;

  double bound(int k) const {
    if (k < m) return p.g[k];
    if (k < m + n) return p.lower[k - m];
    return -p.upper[k - m - n];
  }
  /// Slack n_k^T x - b_k (negative when violated).
  double slack(int k, const Vec& x) const {
    if (k < m) return p.E.row(k).dot(x) - p.g[k];
    if (k < m + n) return x[k - m] - p.lower[k - m];
    return p.upper[k - m - n] - x[k - m - n];
  }
  /// d = J^T n_k.
  void project(int k, const Mat& J, Vec& d) const {
    if (k < m)
      d.noalias() = J.transpose() * p.E.row(k).transpose();
    else if (k < m + n)
      d = J.row(k - m).transpose();
    else
      d = -J.row(k - m - n).transpose();
  }
  double dotNormal(int k, const Vec& z) const {
    if (k < m) return p.E.row(k).dot(z);
    if (k < m + n) return z[k - m];
    return -z[k - m - n];
  }
};

/// Rotation (c, s) with c*a + s*b = hypot(a, b) and -s*a + c*b = 0.
inline bool givens(double a, double b, double& c, double& s, double& h) {
  h = std::hypot(a, b);
  if (h == 0.0) return false;
  c = a / h;
  s = b / h;
  return true;
}

/// Replaces columns (i, j) of J by (c J_i + s J_j, -s J_i + c J_j).
inline void rotateColumns(Mat& J, int i, int j, double c, double s) {
  for (int k = 0; k < n; ++k) {
    const double a = J(k, i), b = J(k, j);
    J(k, i) = c * a + s * b;
    J(k, j) = -s * a + c * b;
  }
}

}  // namespace

void ActiveSetSolver::solve(const QpProblem& problem, QpSolution& out) {
  const int m = problem.rows();
  const int total = m + 2 * n;
  const Constraints con{problem, m};
  prepareMultipliers(out, problem);
  out.mu_lower.setZero();
  out.mu_upper.setZero();
  out.iterations = 0;

  if (!problem.H.allFinite() || !problem.c.allFinite() || !problem.E.topRows(m).allFinite() ||
      problem.g.head(m).hasNaN() || problem.lower.hasNaN() || problem.upper.hasNaN()) {
    out.status = QpStatus::numerical_error;
    return;
  }
  Eigen::LLT<Mat> llt(problem.H);
  if (llt.info() != Eigen::Success) {
    out.status = QpStatus::numerical_error;
    return;
  }
  // J = L^{-T}: then J^T H J = I, and columns of J beyond the active count span the free directions.
  Mat J = llt.matrixU().solve(Mat::Identity());
  Mat R = Mat::Zero();
  Vec x = llt.solve(-problem.c);

  std::array<int, n> active{};  // constraint numbers of the active set, in R's column order
  std::array<double, n> u{};    // their multipliers
  int q = 0;
  // Sized to the problem's capacity, not its rows in use: a tick with more rows than any before (a collision
  // pair coming within reach) allocates nothing.
  if (static_cast<int>(is_active_.size()) < problem.capacity() + 2 * n)
    is_active_.resize(problem.capacity() + 2 * n);
  std::fill(is_active_.begin(), is_active_.begin() + total, char{0});
  char* is_active = is_active_.data();

  const bool warm = problem.structure_id != 0 && problem.structure_id == warm_structure_ && m == warm_rows_;
  const int warm_count = warm ? warm_count_ : 0;

  Vec d, z;
  Eigen::Matrix<double, n, 1> r;
  auto tolerance = [&](int k) {
    const double b = con.bound(k);
    return options_.feasibility_tol * (std::isfinite(b) ? std::max(1.0, std::abs(b)) : 1.0);
  };

  auto dropAt = [&](int pos) {
    is_active[active[pos]] = false;
    for (int i = pos; i < q - 1; ++i) {
      active[i] = active[i + 1];
      u[i] = u[i + 1];
      R.col(i) = R.col(i + 1);
    }
    --q;
    R.col(q).setZero();
    // R is now upper Hessenberg from column pos: restore the triangle with rotations of rows (j, j+1).
    for (int j = pos; j < q; ++j) {
      double c, s, h;
      if (!givens(R(j, j), R(j + 1, j), c, s, h)) continue;
      R(j, j) = h;
      R(j + 1, j) = 0.0;
      for (int k = j + 1; k < q; ++k) {
        const double a = R(j, k), b = R(j + 1, k);
        R(j, k) = c * a + s * b;
        R(j + 1, k) = -s * a + c * b;
      }
      rotateColumns(J, j, j + 1, c, s);
    }
  };

  int iterations = 0;
  while (true) {
    // Step 1: pick a violated constraint; first the previous tick's active ones, then the most violated.
    int p = -1;
    double worst = 0.0;
    for (int w = 0; w < warm_count && p < 0; ++w) {
      const int k = warm_set_[w];
      if (is_active[k]) continue;
      if (con.slack(k, x) < -tolerance(k)) p = k;
    }
    if (p < 0) {
      for (int k = 0; k < total; ++k) {
        if (is_active[k]) continue;
        const double s = con.slack(k, x);
        if (s < -tolerance(k) && s < worst) {
          worst = s;
          p = k;
        }
      }
    }
    if (p < 0) break;  // primal feasible: optimal

    // Step 2: move towards satisfying p, keeping the active ones satisfied and their multipliers >= 0.
    double u_plus = 0.0;
    while (true) {
      if (++iterations > options_.max_iterations) {
        out.status = QpStatus::iteration_limit;
        out.x = x;
        out.iterations = iterations;
        return;
      }
      con.project(p, J, d);
      z.noalias() = J.rightCols(n - q) * d.tail(n - q);  // primal direction
      if (q > 0)
        r.head(q) = R.topLeftCorner(q, q).triangularView<Eigen::Upper>().solve(d.head(q));  // dual direction
      // Partial step: the largest one that keeps every active multiplier >= 0.
      double t1 = kInf;
      int drop = -1;
      for (int i = 0; i < q; ++i)
        if (r[i] > 0.0 && u[i] / r[i] < t1) {
          t1 = u[i] / r[i];
          drop = i;
        }
      // Full step: the one that satisfies p with equality. p is dependent on the active set when the part
      // of d = J^T n_p outside the active span vanishes relative to d itself (|z| = |d_tail|, J orthogonal):
      // then only a partial (dual) step exists. One relative test here, not an absolute threshold on z that
      // a well-scaled row can fail and a large one pass, which would leave R singular below.
      const bool dependent = d.tail(n - q).norm() <= kDependenceTolerance * d.norm();
      const double zn = con.dotNormal(p, z);
      const double t2 = dependent || zn == 0.0 ? kInf : -con.slack(p, x) / zn;
      const double t = std::min(t1, t2);
      if (!std::isfinite(t)) {  // no step can satisfy p: the problem is infeasible
        out.status = QpStatus::infeasible;
        out.x = x;
        out.iterations = iterations;
        return;
      }
      if (std::isfinite(t2)) x += t * z;
      for (int i = 0; i < q; ++i)
        u[i] -= t * r[i];
      u_plus += t;
      if (t == t2) {
        // Add p: rotate d so that only its first q+1 entries remain, which become R's new column.
        for (int j = n - 1; j > q; --j) {
          double c, s, h;
          if (!givens(d[j - 1], d[j], c, s, h)) continue;
          d[j - 1] = h;
          d[j] = 0.0;
          rotateColumns(J, j - 1, j, c, s);
        }
        if (!(std::abs(d[q]) > 0.0)) {
          out.status = QpStatus::numerical_error;  // cannot happen after the dependence test; kept as a guard
          out.x = x;
          out.iterations = iterations;
          return;
        }
        R.col(q).head(q + 1) = d.head(q + 1);
        active[q] = p;
        u[q] = u_plus;
        is_active[p] = true;
        ++q;
        break;
      }
      dropAt(drop);
    }
  }

  out.status = QpStatus::optimal;
  out.x = x;
  out.iterations = iterations;
  out.cost = problem.cost(x);
  for (int i = 0; i < q; ++i) {
    const int k = active[i];
    if (k < m)
      out.lambda[k] = u[i];
    else if (k < m + n)
      out.mu_lower[k - m] = u[i];
    else
      out.mu_upper[k - m - n] = u[i];
  }
  warm_structure_ = problem.structure_id;
  warm_rows_ = m;
  warm_count_ = q;
  for (int i = 0; i < q; ++i)
    warm_set_[i] = active[i];
}

}  // namespace clearview
