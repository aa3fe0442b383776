#pragma once
/// \file joint_limit_constraint.h
/// Joint position, velocity and acceleration limits as acceleration bounds that keep the QP feasible.

#include "robots/dual_arm_model.h"
#include "servo/constraint.h"

namespace clearview {

/// Bounds on \f$ \ddot q \f$ for one control step dt, per joint, the intersection of
/// - the acceleration limits \f$ |\ddot q| \le a \f$;
/// - the velocity limits after the step, \f$ |\dot q + \ddot q\,dt| \le v \f$;
/// - the position limits after the step, \f$ q + \dot q dt + \tfrac12 \ddot q dt^2 \in [q_{min}, q_{max}]
/// \f$;
/// - viability (after Del Prete, "Joint position and velocity bounds in discrete-time acceleration/torque
///   control of robot manipulators", RA-L 2018): after the step the joint must still be able to stop before
///   its position limit with 95 % of the acceleration limit, \f$ \dot q_+^2 \le 2 (0.95 a)(q_{max} - q_+)
///   \f$ when moving towards it (the reserve keeps viability invariant under rounding). Substituting \f$ q_+,
///   \dot q_+ \f$ gives a quadratic inequality in \f$ \ddot q \f$ whose larger root is the bound.
/// From a viable state (one that can stop within its limits) the braking acceleration satisfies every bound,
/// so the bounds are consistent and the QP is feasible in its bounds. From a non-viable state (for example
/// started too fast next to a limit) the bounds would cross; they are then replaced, joint by joint, by the
/// strongest braking the acceleration limit allows (documented fallback; reported by crossedJoints()).
class JointLimitConstraint final : public Constraint {
 public:
  /// `margin`: rad kept inside each position limit.
  JointLimitConstraint(const DualArmModel* model, double dt, double margin = 0.0);

  int maxRows() const override { return 0; }
  int rowCapacity() const override { return 0; }
  /// Tightens the bounds; the margin returned is the smallest distance (rad) to a position limit.
  double apply(QpProblem& problem) override;

  /// The bounds for the current state (what apply() intersects with the problem's).
  void bounds(JointVector& lower, JointVector& upper);
  /// Joints whose bounds crossed at the last bounds() call (non-viable state).
  int crossedJoints() const { return crossed_; }
  void setDt(double dt) { dt_ = dt; }

 private:
  const DualArmModel* model_;
  double dt_;
  double margin_;
  int crossed_ = 0;
};

}  // namespace clearview
