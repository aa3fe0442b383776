#pragma once
/// \file falcon_kinematics.h
/// The Novint Falcon's delta mechanism: encoder counts <-> leg angles, inverse kinematics in closed form,
/// forward kinematics by Newton iteration, and the Jacobian for forces (tau = J^T F).
///
/// Geometry (R. E. Stamper's delta, with the Falcon's measurements as libnifalcon documents them; written
/// here from the geometry, not from libnifalcon's code): each leg i has its own frame (u, v, w), the device
/// frame turned by phi_i about z and shifted by (r, s) in (u, v). Its motor turns the upper arm (length a)
/// by theta_i in the u-w plane; the parallelogram of length b leans along v, so the handle's point in the
/// leg frame satisfies one equation per leg,
/// \f[ g_i = (u + c - a\cos\theta_i)^2 + (w - a\sin\theta_i)^2 - \big(d + e + \sqrt{b^2 - (v + f)^2}\big)^2
///     = 0. \f]
/// Inverse kinematics solves g_i for theta_i (one root: the elbow out); forward kinematics solves the three
/// g_i for the point by Newton's method with the analytic dg/dp; and the Jacobian follows by implicit
/// differentiation, \f$ \partial p / \partial\theta = -(\partial g/\partial p)^{-1}\,\mathrm{diag}(\partial
/// g_i/\partial\theta_i) \f$.
///
/// Device frame: x to the right and y up as the operator faces the device, z out of the device towards the
/// operator (metres; the grip pulled out is larger z). All three encoders at 0 put the grip at
/// (0, 0, 0.1345) m.

#include <Eigen/Core>

#include <cstdint>

namespace clearview {

class FalconKinematics {
 public:
  /// Leg angle (rad) for an encoder count: the encoder wheel's 320 slots x 4 (quadrature) on a 14.25 mm
  /// shaft driving a 110 mm drum, 35 deg at count 0.
  static double encoderToAngle(int count);
  /// The nearest encoder count for a leg angle (rad), not clamped to int16.
  static long angleToEncoder(double theta);

  /// Leg angles (rad) that put the grip at p (device frame, m); false outside the mechanism's reach.
  static bool inverse(const Eigen::Vector3d& p, Eigen::Vector3d& theta);
  /// The grip's position for the leg angles, by Newton's method from `seed` (the last position); false
  /// when it does not converge to 1e-9 m within its iterations (p keeps the last estimate).
  static bool forward(const Eigen::Vector3d& theta, const Eigen::Vector3d& seed, Eigen::Vector3d& p);
  /// dp/dtheta (m/rad) at a consistent (p, theta); false at a singular configuration.
  static bool jacobian(const Eigen::Vector3d& p, const Eigen::Vector3d& theta, Eigen::Matrix3d& J);
  /// The constraint values g_i(p, theta) (m^2), zero where p and theta agree.
  static Eigen::Vector3d constraints(const Eigen::Vector3d& p, const Eigen::Vector3d& theta);
};

}  // namespace clearview
