#pragma once
/// \file task.h
/// Tasks: each produces rows (A, b) of the cost \f$ \|A \ddot q - b\|^2_W \f$ from the current state. The
/// assembly weights them; a task knows nothing of weights, other tasks or the solver.

#include "robots/joint_layout.h"

#include <Eigen/Core>

#include <string>

namespace clearview {

inline constexpr int kMaxTaskRows = kDof;

using TaskMatrix = Eigen::Matrix<double, Eigen::Dynamic, kDof, Eigen::RowMajor, kMaxTaskRows, kDof>;
using TaskVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxTaskRows, 1>;

struct TaskRows {
  TaskMatrix A;
  TaskVector b;
  void resize(int rows) {
    A.resize(rows, kDof);
    b.resize(rows);
  }
};

/// Gains of second-order error dynamics \f$ \ddot e = -k_p e - k_d \dot e \f$.
struct TaskGains {
  double kp = 0.0;  ///< 1/s^2
  double kd = 0.0;  ///< 1/s
  /// Critically damped gains for a natural frequency w (rad/s): kp = w^2, kd = 2w.
  static TaskGains critical(double w) { return {w * w, 2.0 * w}; }
};

class Task {
 public:
  explicit Task(std::string name) : name_(std::move(name)) {}
  virtual ~Task() = default;
  const std::string& name() const { return name_; }
  /// Number of rows this task produces.
  virtual int dimension() const = 0;
  /// Writes the rows for the current state (bound at construction) into `rows`.
  virtual void compute(TaskRows& rows) const = 0;

 private:
  std::string name_;
};

}  // namespace clearview
