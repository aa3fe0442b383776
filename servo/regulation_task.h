#pragma once
/// \file regulation_task.h
/// The generic task on an image-space quantity: second-order error dynamics turned into rows.

#include "servo/feature_motion.h"
#include "servo/task.h"

namespace clearview {

/// Regulates a feature y (bound by pointer, refreshed by the caller every tick) to a reference:
/// \f[ \ddot y^* = \ddot y_{ref} - k_p (y - y_{ref}) - k_d (\dot y - \dot y_{ref}), \qquad
///     A = J,\quad b = \ddot y^* - d \f]
/// so that \f$ A\ddot q = b \f$ gives \f$ \ddot y = \ddot y^* \f$. With kp = 0 it is a damping task that
/// minimises \f$ \dot y \f$ (S_O's \f$ \dot p_t, \dot p_{g,com}, v_{c,z} \f$). For angles, set wrap_angle so
/// that the error is taken in (-pi, pi].
template <int R>
class RegulationTask final : public Task {
 public:
  using Vector = Eigen::Matrix<double, R, 1>;

  RegulationTask(std::string name, const FeatureMotion<R>* feature, TaskGains gains, bool wrap_angle = false)
      : Task(std::move(name)), feature_(feature), gains_(gains), wrap_angle_(wrap_angle) {}

  void setReference(const Vector& value, const Vector& rate = Vector::Zero(),
                    const Vector& acceleration = Vector::Zero()) {
    ref_ = value;
    ref_rate_ = rate;
    ref_acc_ = acceleration;
  }
  const Vector& reference() const { return ref_; }
  const Vector& referenceRate() const { return ref_rate_; }
  void setGains(TaskGains gains) { gains_ = gains; }
  /// The rows through the camera arm's joints alone (the tool arm's columns zero).
  void setCameraArmOnly(bool on) { camera_arm_only_ = on; }
  const TaskGains& gains() const { return gains_; }

  /// The error y - y_ref (wrapped for angles).
  Vector error() const {
    Vector e = feature_->value - ref_;
    if (wrap_angle_)
      for (int i = 0; i < R; ++i)
        e[i] = std::remainder(e[i], 2.0 * M_PI);
    return e;
  }

  int dimension() const override { return R; }
  void compute(TaskRows& rows) const override {
    rows.resize(R);
    const Vector desired = ref_acc_ - gains_.kp * error() - gains_.kd * (feature_->rate - ref_rate_);
    rows.A = feature_->J;
    if (camera_arm_only_) rows.A.rightCols(kArmDof).setZero();
    rows.b = desired - feature_->drift;
  }

 private:
  const FeatureMotion<R>* feature_;
  TaskGains gains_;
  bool wrap_angle_;
  bool camera_arm_only_ = false;
  Vector ref_ = Vector::Zero(), ref_rate_ = Vector::Zero(), ref_acc_ = Vector::Zero();
};

}  // namespace clearview
