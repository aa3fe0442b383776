#pragma once
/// \file master_tracking_task.h
/// The teleoperated TCP follows the master's velocity reference, expressed in the camera frame (paper eq. 4,
/// differentiated to the acceleration level), while its orientation is held.

#include "robots/dual_arm_model.h"
#include "servo/task.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include <string>
#include <utility>

namespace clearview {

/// Rows (6): the tool arm's TCP acceleration \f$ J_t \ddot q_t + \dot J_t \dot q_t \f$ equal to
/// \f[ a^* = \dot v^*_b + k_v (v^*_b - v_t), \quad v^*_b = {}^bR_c v^*_c, \quad
///     \dot v^*_b = \omega_c \times v^*_b + {}^bR_c \dot v^*_c \f]
/// (eq. 4's \f$ \dot x_t = k_p(x^*-x) + \dot x^* \f$ differentiated: a velocity tracking law; the reference
/// moves with the camera), and \f$ \dot\omega^* = -k_p\, \theta u(R_t R_{ref}^T) - k_d\, \omega_t \f$ holding
/// the orientation captured by holdOrientation().
class MasterTrackingTask final : public Task {
 public:
  struct Gains {
    double kv = 20.0;                                   ///< velocity tracking, 1/s
    TaskGains orientation = TaskGains::critical(10.0);  ///< orientation hold
  };

  MasterTrackingTask(const DualArmModel* model, Gains gains);

  /// The master's TCP velocity reference in the camera frame (m/s) and its rate (m/s^2).
  void setReference(const Eigen::Vector3d& c_velocity,
                    const Eigen::Vector3d& c_acceleration = Eigen::Vector3d::Zero()) {
    c_velocity_ = c_velocity;
    c_acceleration_ = c_acceleration;
  }
  const Eigen::Vector3d& reference() const { return c_velocity_; }
  /// Captures the TCP's current orientation as the one to hold.
  void holdOrientation() { bRref_ = model_->bMtcp(ArmRole::tool).linear(); }
  const Eigen::Matrix3d& heldOrientation() const { return bRref_; }
  /// Holds a given orientation (base frame), e.g. one captured before.
  void holdOrientation(const Eigen::Matrix3d& bR) { bRref_ = bR; }
  /// The orientation rows' share of the task's weight, in [0, 1] (their rows are scaled by its root).
  void setOrientationWeight(double w) { orientation_scale_ = std::sqrt(std::clamp(w, 0.0, 1.0)); }

  int dimension() const override { return 6; }
  void compute(TaskRows& rows) const override;

 private:
  const DualArmModel* model_;
  Gains gains_;
  Eigen::Vector3d c_velocity_ = Eigen::Vector3d::Zero(), c_acceleration_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d bRref_ = Eigen::Matrix3d::Identity();
  double orientation_scale_ = 1.0;
};

/// Joint-velocity damping, \f$ \ddot q^* = -k \dot q \f$, over all 14 joints (resolves redundancy in S_S)
/// or over the joints first .. first + count - 1 of the QP layout (e.g. the camera arm, to hold it).
class JointDampingTask final : public Task {
 public:
  JointDampingTask(std::string name, const DualArmModel* model, double k, int first = 0, int count = kDof)
      : Task(std::move(name)), model_(model), k_(k), first_(first), count_(count) {}
  int dimension() const override { return count_; }
  void compute(TaskRows& rows) const override;

 private:
  const DualArmModel* model_;
  double k_;
  int first_, count_;
};

}  // namespace clearview
