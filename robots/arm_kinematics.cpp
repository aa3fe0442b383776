#include "robots/arm_kinematics.h"

#include <stdexcept>

namespace clearview {

ArmKinematics::ArmKinematics(const ArmDescription& description) : description_(description) {}

void ArmKinematics::compute(const ArmVector& q, const ArmVector& qd, ArmFrames& f) const {
  Eigen::Isometry3d bMprev = Eigen::Isometry3d::Identity();
  Eigen::Vector3d omega_prev = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_prev = Eigen::Vector3d::Zero();
  Eigen::Vector3d pdot_prev = Eigen::Vector3d::Zero();
  Eigen::Vector3d alpha_prev = Eigen::Vector3d::Zero(), a_prev = Eigen::Vector3d::Zero();
  for (int i = 0; i < kArmDof; ++i) {
    const Eigen::Isometry3d bMorigin = bMprev * description_.joint_origins[i];
    const Eigen::Vector3d p = bMorigin.translation();
    const Eigen::Vector3d z = bMorigin.linear() * description_.joint_axes[i];
    // The joint origin is fixed on the previous link: it moves with that link's twist.
    const Eigen::Vector3d pdot = pdot_prev + omega_prev.cross(p - p_prev);
    f.bMj[i] = bMorigin * Eigen::AngleAxisd(q[i], description_.joint_axes[i]);
    f.axis.col(i) = z;
    f.origin.col(i) = p;
    f.origin_velocity.col(i) = pdot;
    f.omega.col(i) = omega_prev + z * qd[i];
    // The origin is fixed on the previous link; the axis turns with it.
    const Eigen::Vector3d d = p - p_prev;
    f.origin_bias.col(i) = a_prev + alpha_prev.cross(d) + omega_prev.cross(omega_prev.cross(d));
    f.angular_bias.col(i) = alpha_prev + omega_prev.cross(z) * qd[i];
    alpha_prev = f.angular_bias.col(i);
    a_prev = f.origin_bias.col(i);
    bMprev = f.bMj[i];
    omega_prev = f.omega.col(i);
    p_prev = p;
    pdot_prev = pdot;
  }
}

const Eigen::Isometry3d& ArmKinematics::lastLinkToTip(ArmTip tip) const {
  switch (tip) {
    case ArmTip::tool0:
      return description_.lMtool0;
    case ArmTip::tcp:
      return description_.lMtcp;
    case ArmTip::camera:
      if (!description_.lMc)
        throw std::logic_error(std::string("the ") + toString(description_.side) +
                               " arm has no camera frame");
      return *description_.lMc;
  }
  throw std::logic_error("unknown arm tip");
}

Eigen::Isometry3d ArmKinematics::tipPose(const ArmFrames& frames, ArmTip tip) const {
  return frames.bMj[kArmDof - 1] * lastLinkToTip(tip);
}

void ArmKinematics::jacobian(const ArmFrames& f, const Eigen::Vector3d& p, ArmJacobian& J, int link) const {
  J.setZero();
  for (int i = 0; i <= link; ++i) {
    const Eigen::Vector3d z = f.axis.col(i);
    J.block<3, 1>(0, i) = z.cross(p - f.origin.col(i));
    J.block<3, 1>(3, i) = z;
  }
}

Vector6d ArmKinematics::drift(const ArmFrames& f, const Eigen::Vector3d& p, int link) const {
  const Eigen::Vector3d r = p - f.origin.col(link), w = f.omega.col(link), alpha = f.angular_bias.col(link);
  Vector6d d;
  d << f.origin_bias.col(link) + alpha.cross(r) + w.cross(w.cross(r)), alpha;
  return d;
}

}  // namespace clearview
