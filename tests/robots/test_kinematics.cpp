// Forward kinematics against the reference sheet; every Jacobian and drift term against finite differences.

#include "robots/dual_arm_model.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <random>

namespace clearview {
namespace {

constexpr int kConfigurations = 120;
constexpr double kRelTol = 1e-6;
constexpr double kStep = 1e-6;  // central-difference step (rad or s)

/// Relative error ||a - b|| / max(||b||, floor): the floor keeps near-zero references meaningful.
template <typename A, typename B>
double relativeError(const A& a, const B& b, double floor = 1e-3) {
  return (a - b).norm() / std::max(b.norm(), floor);
}

/// Angular velocity w such that R1 = exp(2h [w]x) R0 approximately, in the frame of R0's columns (base).
Eigen::Vector3d angularDifference(const Eigen::Matrix3d& R1, const Eigen::Matrix3d& R0, double dt) {
  const Eigen::AngleAxisd aa(R1 * R0.transpose());
  return aa.axis() * aa.angle() / dt;
}

class YumiKinematics : public ::testing::Test {
 protected:
  RobotDescription description = loadRobotDescription(test::yumiModelFile());
};

void expectPose(const Eigen::Isometry3d& M, const Eigen::Vector3d& p, const Eigen::Quaterniond& q_ref) {
  EXPECT_LT((M.translation() - p).norm(), 1e-6) << M.translation().transpose();
  Eigen::Quaterniond q(M.linear());
  if (q.coeffs().dot(q_ref.coeffs()) < 0) q.coeffs() *= -1;  // q and -q are the same rotation
  EXPECT_LT((q.coeffs() - q_ref.coeffs()).norm(), 1e-6) << q.coeffs().transpose();
}

TEST_F(YumiKinematics, Tool0AtZeroMatchesReferenceSheet) {
  ArmFrames f;
  const ArmKinematics right(description.arm(ArmSide::right)), left(description.arm(ArmSide::left));
  right.compute(ArmVector::Zero(), ArmVector::Zero(), f);
  expectPose(right.tipPose(f, ArmTip::tool0), {0.567626, 0.005034, 0.415334},
             Eigen::Quaterniond(0.297670, 0.067200, 0.874381, 0.377273));
  left.compute(ArmVector::Zero(), ArmVector::Zero(), f);
  expectPose(left.tipPose(f, ArmTip::tool0), {0.567761, -0.004137, 0.414338},
             Eigen::Quaterniond(0.297479, -0.067744, 0.875157, -0.375523));
}

TEST_F(YumiKinematics, TcpAndCameraAreFixedOffsetsFromTool0) {
  const ArmKinematics right(description.arm(ArmSide::right));
  std::mt19937 rng(3);
  ArmFrames f;
  right.compute(test::randomArmConfiguration(description.arm(ArmSide::right), rng), ArmVector::Zero(), f);
  const Eigen::Isometry3d bMe = right.tipPose(f, ArmTip::tool0);
  const Eigen::Isometry3d eMtcp = bMe.inverse() * right.tipPose(f, ArmTip::tcp);
  const Eigen::Isometry3d eMc = bMe.inverse() * right.tipPose(f, ArmTip::camera);
  EXPECT_LT((eMtcp.translation() - Eigen::Vector3d(0, 0, 0.13)).norm(), 1e-12);
  EXPECT_LT((eMc.translation() - Eigen::Vector3d(0.045, 0, 0.030)).norm(), 1e-12);
  EXPECT_LT((eMc.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

// Every column of the geometric Jacobian against central differences of the forward kinematics, for tool0,
// TCP and camera of both arms.
TEST_F(YumiKinematics, JacobiansMatchFiniteDifferences) {
  std::mt19937 rng(1);
  double worst = 0;
  for (ArmSide side : {ArmSide::left, ArmSide::right}) {
    const ArmKinematics kin(description.arm(side));
    for (int n = 0; n < kConfigurations; ++n) {
      const ArmVector q = test::randomArmConfiguration(kin.description(), rng);
      ArmFrames f, fp, fm;
      kin.compute(q, ArmVector::Zero(), f);
      for (ArmTip tip : {ArmTip::tool0, ArmTip::tcp, ArmTip::camera}) {
        if (tip == ArmTip::camera && !kin.hasCamera()) continue;
        const Eigen::Isometry3d M = kin.tipPose(f, tip);
        ArmJacobian J;
        kin.jacobian(f, M.translation(), J);
        ArmJacobian Jfd;
        for (int i = 0; i < kArmDof; ++i) {
          ArmVector dq = ArmVector::Zero();
          dq[i] = kStep;
          kin.compute(q + dq, ArmVector::Zero(), fp);
          kin.compute(q - dq, ArmVector::Zero(), fm);
          const Eigen::Isometry3d Mp = kin.tipPose(fp, tip), Mm = kin.tipPose(fm, tip);
          Jfd.block<3, 1>(0, i) = (Mp.translation() - Mm.translation()) / (2 * kStep);
          Jfd.block<3, 1>(3, i) = angularDifference(Mp.linear(), Mm.linear(), 2 * kStep);
        }
        const double err = relativeError(J, Jfd);
        worst = std::max(worst, err);
        ASSERT_LT(err, kRelTol) << toString(side) << " tip " << static_cast<int>(tip) << " q "
                                << q.transpose();
      }
    }
  }
  RecordProperty("worst_relative_error", std::to_string(worst));
}

// Jdot*qdot against the central difference of J(q(t)) qdot along q(t) = q + t qdot (qddot = 0).
TEST_F(YumiKinematics, DriftTermsMatchFiniteDifferences) {
  std::mt19937 rng(2);
  for (ArmSide side : {ArmSide::left, ArmSide::right}) {
    const ArmKinematics kin(description.arm(side));
    for (int n = 0; n < kConfigurations; ++n) {
      const ArmVector q = test::randomArmConfiguration(kin.description(), rng);
      const ArmVector qd = test::randomArmVelocity(kin.description(), rng);
      ArmFrames f, fp, fm;
      kin.compute(q, qd, f);
      kin.compute(q + kStep * qd, qd, fp);
      kin.compute(q - kStep * qd, qd, fm);
      for (ArmTip tip : {ArmTip::tool0, ArmTip::tcp}) {
        const Vector6d drift = kin.drift(f, kin.tipPose(f, tip).translation());
        ArmJacobian Jp, Jm;
        kin.jacobian(fp, kin.tipPose(fp, tip).translation(), Jp);
        kin.jacobian(fm, kin.tipPose(fm, tip).translation(), Jm);
        const Vector6d drift_fd = (Jp - Jm) * qd / (2 * kStep);
        ASSERT_LT(relativeError(drift, drift_fd), kRelTol) << toString(side) << " q " << q.transpose();
      }
      // A point fixed on every link (the collision rows' witness points), moved with its link.
      for (int link = 0; link < kArmDof; ++link) {
        const Eigen::Vector3d offset(0.03, -0.02, 0.05);
        const Eigen::Vector3d p = f.bMj[link] * offset, pp = fp.bMj[link] * offset,
                              pm = fm.bMj[link] * offset;
        ArmJacobian Jp, Jm;
        kin.jacobian(fp, pp, Jp, link);
        kin.jacobian(fm, pm, Jm, link);
        const Vector6d drift_fd = (Jp - Jm) * qd / (2 * kStep);
        ASSERT_LT(relativeError(kin.drift(f, p, link), drift_fd), kRelTol)
            << toString(side) << " link " << link << " q " << q.transpose();
      }
    }
  }
}

// J_c^c against finite differences of the camera pose expressed in the camera frame: cMc(q + h e_i).
TEST_F(YumiKinematics, CameraJacobianMatchesFiniteDifferencesInCameraFrame) {
  DualArmModel model(description);
  std::mt19937 rng(4);
  const ArmKinematics& cam = model.arm(ArmRole::camera);
  for (int n = 0; n < kConfigurations; ++n) {
    JointVector q = JointVector::Zero();
    armSegment(q, ArmRole::camera) = test::randomArmConfiguration(cam.description(), rng);
    armSegment(q, ArmRole::tool) = test::randomArmConfiguration(model.arm(ArmRole::tool).description(), rng);
    model.update(q, JointVector::Zero());
    const ArmJacobian J = model.cameraJacobian();
    const Eigen::Isometry3d cMb = model.bMc().inverse();
    ArmJacobian Jfd;
    for (int i = 0; i < kArmDof; ++i) {
      JointVector dq = JointVector::Zero();
      dq[offsetOf(ArmRole::camera) + i] = kStep;
      model.update(q + dq, JointVector::Zero());
      const Eigen::Isometry3d cMcp = cMb * model.bMc();
      model.update(q - dq, JointVector::Zero());
      const Eigen::Isometry3d cMcm = cMb * model.bMc();
      Jfd.block<3, 1>(0, i) = (cMcp.translation() - cMcm.translation()) / (2 * kStep);
      Jfd.block<3, 1>(3, i) = angularDifference(cMcp.linear(), cMcm.linear(), 2 * kStep);
    }
    ASSERT_LT(relativeError(J, Jfd), kRelTol) << q.transpose();
  }
}

// The camera twist's drift in the camera frame against d/dt (J_c^c(q(t)) qdot) along q(t) = q + t qdot, and
// the tool arm's TCP Jacobian/drift through the dual-arm model.
TEST_F(YumiKinematics, CameraAndTcpDriftThroughDualArmModelMatchFiniteDifferences) {
  DualArmModel model(description);
  std::mt19937 rng(5);
  for (int n = 0; n < kConfigurations; ++n) {
    JointVector q, qd;
    for (ArmRole role : {ArmRole::camera, ArmRole::tool}) {
      armSegment(q, role) = test::randomArmConfiguration(model.arm(role).description(), rng);
      armSegment(qd, role) = test::randomArmVelocity(model.arm(role).description(), rng);
    }
    model.update(q, qd);
    const Vector6d cam_drift = model.cameraDrift(), tcp_drift = model.tcpDrift(ArmRole::tool);
    const ArmVector qdc = armSegment(qd, ArmRole::camera), qdt = armSegment(qd, ArmRole::tool);
    EXPECT_LT(relativeError(model.cameraVelocity(), Vector6d(model.cameraJacobian() * qdc)), 1e-12);
    model.update(q + kStep * qd, qd);
    const Vector6d vcp = model.cameraJacobian() * qdc, vtp = model.tcpJacobian(ArmRole::tool) * qdt;
    model.update(q - kStep * qd, qd);
    const Vector6d vcm = model.cameraJacobian() * qdc, vtm = model.tcpJacobian(ArmRole::tool) * qdt;
    ASSERT_LT(relativeError(cam_drift, Vector6d((vcp - vcm) / (2 * kStep))), kRelTol) << q.transpose();
    ASSERT_LT(relativeError(tcp_drift, Vector6d((vtp - vtm) / (2 * kStep))), kRelTol) << q.transpose();
  }
}

TEST_F(YumiKinematics, LayoutPutsCameraArmFirst) {
  DualArmModel model(description);
  EXPECT_EQ(model.sideOf(ArmRole::camera), ArmSide::right);
  EXPECT_EQ(model.sideOf(ArmRole::tool), ArmSide::left);
  // Moving only the first 7 entries moves only the camera arm.
  JointVector q = JointVector::Zero();
  model.update(q, JointVector::Zero());
  const Eigen::Isometry3d tool_tcp = model.bMtcp(ArmRole::tool), cam = model.bMc();
  q[0] = 0.3;
  model.update(q, JointVector::Zero());
  EXPECT_LT((model.bMtcp(ArmRole::tool).matrix() - tool_tcp.matrix()).norm(), 1e-15);
  EXPECT_GT((model.bMc().matrix() - cam.matrix()).norm(), 1e-3);
}

}  // namespace
}  // namespace clearview
