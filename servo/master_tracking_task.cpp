#include "servo/master_tracking_task.h"

namespace clearview {

MasterTrackingTask::MasterTrackingTask(const DualArmModel* model, Gains gains)
    : Task("master_tracking"), model_(model), gains_(gains) {
  holdOrientation();
}

void MasterTrackingTask::compute(TaskRows& rows) const {
  rows.resize(6);
  const Eigen::Matrix3d bRc = model_->bMc().linear();
  const Eigen::Vector3d w_c = bRc * model_->cameraVelocity().tail<3>();  // camera angular velocity in b
  const Eigen::Vector3d v_ref = bRc * c_velocity_;
  const Eigen::Vector3d a_ref = w_c.cross(v_ref) + bRc * c_acceleration_;
  const Vector6d& twist = model_->tcpVelocity(ArmRole::tool);
  const Vector6d& drift = model_->tcpDrift(ArmRole::tool);

  const Eigen::AngleAxisd err(model_->bMtcp(ArmRole::tool).linear() * bRref_.transpose());
  const Eigen::Vector3d theta_u = err.angle() * err.axis();

  Vector6d desired;
  desired.head<3>() = a_ref + gains_.kv * (v_ref - twist.head<3>());
  desired.tail<3>() = -gains_.orientation.kp * theta_u - gains_.orientation.kd * twist.tail<3>();
  rows.A.setZero();
  rows.A.block<6, kArmDof>(0, offsetOf(ArmRole::tool)) = model_->tcpJacobian(ArmRole::tool);
  rows.b = desired - drift;
  rows.A.bottomRows<3>() *= orientation_scale_;
  rows.b.tail<3>() *= orientation_scale_;
}

void JointDampingTask::compute(TaskRows& rows) const {
  rows.resize(count_);
  rows.A.setZero();
  rows.A.block(0, first_, count_, count_).setIdentity();
  rows.b = -k_ * model_->qd().segment(first_, count_);
}

}  // namespace clearview
