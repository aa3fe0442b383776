#include "robots/dual_arm_model.h"

namespace clearview {

DualArmModel::DualArmModel(const RobotDescription& description)
    : description_(description),
      camera_side_(description.camera_side),
      arms_{ArmKinematics(description.arm(description.camera_side)),
            ArmKinematics(description.arm(otherSide(description.camera_side)))} {
  for (ArmRole role : {ArmRole::camera, ArmRole::tool}) {
    const ArmDescription& d = arm(role).description();
    armSegment(lower_, role) = d.lower;
    armSegment(upper_, role) = d.upper;
    armSegment(velocity_, role) = d.velocity;
    armSegment(acceleration_, role) = d.acceleration;
  }
  update(JointVector::Zero(), JointVector::Zero());
}

DualArmModel DualArmModel::load(const std::string& model_file) {
  return DualArmModel(loadRobotDescription(model_file));
}

void DualArmModel::update(const JointVector& q, const JointVector& qd) {
  q_ = q;
  qd_ = qd;
  for (ArmRole role : {ArmRole::camera, ArmRole::tool}) {
    const int r = static_cast<int>(role);
    const ArmKinematics& kin = arms_[r];
    const ArmVector qa = armSegment(q, role), qda = armSegment(qd, role);
    kin.compute(qa, qda, frames_[r]);
    bMe_[r] = kin.tipPose(frames_[r], ArmTip::tool0);
    bMtcp_[r] = kin.tipPose(frames_[r], ArmTip::tcp);
    kin.jacobian(frames_[r], bMtcp_[r].translation(), tcp_jacobian_[r]);
    tcp_drift_[r] = kin.drift(frames_[r], bMtcp_[r].translation());
    tcp_velocity_[r] = tcp_jacobian_[r] * qda;
  }

  // Camera: Jacobian at the optical centre in b, then rotated into the camera frame.
  const ArmKinematics& cam = arms_[static_cast<int>(ArmRole::camera)];
  const ArmFrames& cf = frames_[static_cast<int>(ArmRole::camera)];
  const ArmVector qdc = armSegment(qd, ArmRole::camera);
  bMc_ = cam.tipPose(cf, ArmTip::camera);
  ArmJacobian bJc;
  cam.jacobian(cf, bMc_.translation(), bJc);
  const Vector6d b_drift = cam.drift(cf, bMc_.translation());
  const Vector6d b_twist = bJc * qdc;
  const Eigen::Matrix3d cRb = bMc_.linear().transpose();
  camera_jacobian_.topRows<3>() = cRb * bJc.topRows<3>();
  camera_jacobian_.bottomRows<3>() = cRb * bJc.bottomRows<3>();
  camera_velocity_ << cRb * b_twist.head<3>(), cRb * b_twist.tail<3>();
  // d/dt (cRb v) = cRb (a - omega x v): the frame in which v is expressed rotates with the camera.
  camera_drift_ << cRb * (b_drift.head<3>() - b_twist.tail<3>().cross(b_twist.head<3>())),
      cRb * b_drift.tail<3>();
}

}  // namespace clearview
