#pragma once
/// \file qp_problem.h
/// The QP solved at every control tick, in one canonical form, with storage sized once so that filling it in
/// the 250 Hz loop never allocates.

#include "robots/joint_layout.h"

#include <Eigen/Core>

#include <cstdint>

namespace clearview {

/// The row capacity of a QpProblem built without one (tests, tools). The controller sizes its problem at
/// start-up from the scene (ServoConstraints::rowCapacity: its constraints' rowCapacity()).
inline constexpr int kDefaultQpRows = 160;

using QpMatrix = Eigen::Matrix<double, kDof, kDof>;
using QpVector = JointVector;
/// Inequality rows, stored row-major at the problem's capacity (allocated once); rows() of them are in use.
using QpRows = Eigen::Matrix<double, Eigen::Dynamic, kDof, Eigen::RowMajor>;
using QpRowValues = Eigen::VectorXd;
using QpRow = Eigen::Matrix<double, 1, kDof>;

/// \f[ \min_x \tfrac12 x^T H x + c^T x \quad \text{s.t.} \quad E x \ge g,\quad l \le x \le u \f]
/// with x the 14 joint accelerations (camera arm, then tool arm). H must be symmetric positive definite.
/// Infinite bounds (and E rows with g = -inf) are allowed and never active.
struct QpProblem {
  /// Storage for `capacity` inequality rows, allocated here once: filling the problem never allocates, and
  /// copying it into a problem of the same capacity does not either.
  explicit QpProblem(int capacity = kDefaultQpRows);

  QpMatrix H = QpMatrix::Identity();
  QpVector c = QpVector::Zero();
  QpRows E;  ///< capacity() rows; rows [0, rows()) are in use
  Eigen::VectorXd g;
  QpVector lower = QpVector::Constant(-INFINITY);
  QpVector upper = QpVector::Constant(INFINITY);
  /// Identifies the meaning of the rows of E: equal ids mean "row i is the same constraint as last tick", so
  /// that a solver may warm-start from the previous active set. Assembly sets it; 0 means "unknown".
  std::uint64_t structure_id = 0;

 private:
  int rows_ = 0;

 public:
  int rows() const { return rows_; }
  int capacity() const { return static_cast<int>(g.size()); }
  /// Sets the number of inequality rows in use (at most capacity(); throws std::length_error beyond).
  void resizeRows(int rows);
  /// Appends the row E_i x >= g_i (throws std::length_error when full).
  void appendRow(const QpRow& row, double g_i);
  /// Appends the second-order barrier of a quantity h(q) that must stay >= 0, whose second derivative is
  /// J qdd + drift: J qdd + drift + 2 lambda hdot + lambda^2 h >= 0 (h can approach zero no faster than
  /// a critically damped system of rate lambda; the FoV and occlusion constraints' one row form).
  void appendBarrierRow(const QpRow& J, double drift, double hdot, double h, double lambda) {
    appendRow(J, -drift - 2.0 * lambda * hdot - lambda * lambda * h);
  }
  /// Removes every row and sets infinite bounds (H, c untouched).
  void clearConstraints();
  double cost(const QpVector& x) const { return 0.5 * x.dot(H * x) + c.dot(x); }
  /// Largest constraint violation of x (0 when feasible): max over rows of g - Ex and over bounds.
  double maxViolation(const QpVector& x) const;
};

enum class QpStatus {
  optimal,          ///< x is optimal to the solver's tolerances
  infeasible,       ///< no x satisfies the constraints
  iteration_limit,  ///< stopped at the iteration cap; x is not to be used
  numerical_error,  ///< bad data (H not positive definite, NaN) or a numerical breakdown
};

const char* toString(QpStatus status);

/// A solver's answer: x and the multipliers of the rows and bounds (all >= 0 at an optimum):
/// \f$ H x + c = E^T \lambda + \mu_l - \mu_u \f$.
struct QpSolution {
  QpStatus status = QpStatus::numerical_error;
  QpVector x = QpVector::Zero();
  /// One per row of E: rows() of them, or more (those beyond rows() are zero; solvers keep the vector at
  /// the problem's capacity so that a change in the row count does not reallocate it).
  QpRowValues lambda;
  QpVector mu_lower = QpVector::Zero();  ///< lower bounds
  QpVector mu_upper = QpVector::Zero();  ///< upper bounds
  int iterations = 0;
  double cost = 0.0;
};

/// KKT residuals of a solution: each is 0 at an exact optimum.
struct KktResiduals {
  double stationarity = 0;     ///< max |H x + c - E^T lambda - mu_l + mu_u|
  double primal = 0;           ///< max constraint violation
  double dual = 0;             ///< max negative multiplier
  double complementarity = 0;  ///< max |multiplier * slack|
  double max() const;
};

/// Sets solution.lambda to zero over the problem's rows, sized to its capacity (allocates only when that
/// capacity changes): every solver's first step.
void prepareMultipliers(QpSolution& solution, const QpProblem& problem);

KktResiduals kktResiduals(const QpProblem& problem, const QpSolution& solution);

}  // namespace clearview
