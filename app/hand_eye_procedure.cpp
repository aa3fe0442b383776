#include "app/hand_eye_procedure.h"

#include "app/scenario.h"
#include "core/data_directory.h"
#include "robots/dual_arm_model.h"
#include "robots/robot_factory.h"
#include "robots/simulated_dual_arm.h"
#include "servo/collision_constraint.h"
#include "servo/collision_geometry.h"
#include "tracking/object_tracker.h"
#include "tracking/scene.h"
#include "tracking/scene_renderer.h"

#include <visp3/core/vpImage.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include <unistd.h>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

constexpr double kDt = 1.0 / 250.0;       ///< the control rate the motions are followed at
constexpr double kArmClearance = 0.03;    ///< m between the camera arm and the tool arm along every motion
constexpr double kTableClearance = 0.03;  ///< m between the camera arm's outer links and the table

double rad(double deg) {
  return deg * M_PI / 180.0;
}

/// The camera pose that looks at `target` from `eye` (z along the view), its x axis the nearest to
/// `x_ref` (the camera's at the start: no needless half-turn), then turned by `roll` about the view.
Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                         const Eigen::Vector3d& x_ref, double roll) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = x_ref - x_ref.dot(z) * z;
  if (x.norm() < 1e-6) x = z.unitOrthogonal();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R << x, y, z;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = eye;
  return T;
}

/// The camera arm's joints that put the (model's) camera at `target`, from `q` (damped least squares inside
/// the joint limits); false when it does not get within 0.5 mm and 0.05 degrees.
bool solveCameraIk(DualArmModel& model, JointVector& q, const Eigen::Isometry3d& target) {
  const JointVector lo = model.lowerLimits(), hi = model.upperLimits();
  constexpr double kMargin = 0.05, kLambda = 0.05;
  for (int it = 0; it < 400; ++it) {
    model.update(q, JointVector::Zero());
    const Eigen::Isometry3d& bMc = model.bMc();
    Vector6d e;
    e.head<3>() = target.translation() - bMc.translation();
    const Eigen::AngleAxisd w(target.linear() * bMc.linear().transpose());
    e.tail<3>() = w.angle() * w.axis();
    if (e.head<3>().norm() < 5e-4 && w.angle() < rad(0.05)) return true;
    ArmJacobian J = model.cameraJacobian();  // in the camera frame: turned into the base frame
    J.topRows<3>() = bMc.linear() * J.topRows<3>();
    J.bottomRows<3>() = bMc.linear() * J.bottomRows<3>();
    const Eigen::Matrix<double, kArmDof, 1> dq =
        J.transpose() *
        (J * J.transpose() + kLambda * kLambda * Eigen::Matrix<double, 6, 6>::Identity()).ldlt().solve(e);
    const double scale = std::min(1.0, 0.1 / std::max(1e-12, dq.cwiseAbs().maxCoeff()));
    for (int i = 0; i < kArmDof; ++i)
      q[i] = std::clamp(q[i] + scale * dq[i], lo[i] + kMargin, hi[i] - kMargin);
  }
  return false;
}

/// Why the robot at its model's state is not clear ("" when it is): the camera arm against the tool arm, and
/// the camera arm's links from the elbow on against the table.
std::string clearance(const DualArmModel& model, double table_height) {
  std::vector<PlacedCapsule> caps;
  placeRobotCapsules(model, caps);
  for (const PlacedCapsule& a : caps) {
    if (a.onBody() || a.role != ArmRole::camera) continue;
    if (a.link >= 3 && std::min(a.a.z(), a.b.z()) - a.radius < table_height + kTableClearance)
      return capsuleName(model, a) + " near the table";
    for (const PlacedCapsule& b : caps) {
      if (b.onBody() || b.role != ArmRole::tool) continue;
      const Eigen::Vector3d sa[2] = {a.a, a.b}, sb[2] = {b.a, b.b};
      if (convexDistance(sa, 2, sb, 2).distance - a.radius - b.radius < kArmClearance)
        return capsuleName(model, a) + " near " + capsuleName(model, b);
    }
  }
  return "";
}

}  // namespace

std::string calibrationBoardFile() {
  return (fs::path(dataDirectory()) / "scenes" / "calibration-board.json").string();
}

namespace {
double thickness(const SceneObject& board) {
  double lo = INFINITY, hi = -INFINITY;
  for (const Eigen::Vector3d& p : board.model.points) {
    lo = std::min(lo, p.z());
    hi = std::max(hi, p.z());
  }
  return hi - lo;
}
}  // namespace

double calibrationBoardThickness() {
  return thickness(loadScene(calibrationBoardFile()).objects.front());
}

namespace {

/// Steps the robot a control period: the simulated one at once, a robot of its own clock (EGM) in real
/// time, its faults ending the procedure.
struct Stepper {
  Robot* robot;
  SimulatedDualArm* sim;
  std::chrono::steady_clock::time_point next_tick = std::chrono::steady_clock::now();

  void advance() {
    if (sim) {
      sim->step(kDt);
      return;
    }
    next_tick += std::chrono::microseconds(static_cast<long>(kDt * 1e6));
    std::this_thread::sleep_until(next_tick);
    const std::vector<Fault> faults = robot->takeFaults();
    if (!faults.empty()) throw std::runtime_error("robot fault: " + faults.front().describe());
  }
};

/// View k of `poses`: a cap above the board round the camera's start (`heading` from the board's centre), at
/// two distances and three elevations, turned about the optical axis by up to 25 degrees, so that the
/// motions turn about many axes.
Eigen::Isometry3d viewTarget(int k, int poses, const Eigen::Vector3d& centre, double heading,
                             const Eigen::Vector3d& x_start) {
  const double azimuth = heading + rad(-70.0 + 140.0 * k / std::max(1, poses - 1));
  const double elevation = rad(k % 3 == 0 ? 55.0 : k % 3 == 1 ? 67.0 : 79.0);
  const double distance = k % 2 == 0 ? 0.30 : 0.38;
  const double roll = rad(k % 4 == 0 ? -25.0 : k % 4 == 1 ? 10.0 : k % 4 == 2 ? 25.0 : -10.0);
  const Eigen::Vector3d eye =
      centre + distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                          std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  return lookAt(eye, centre, x_start, roll);
}

/// From start to q at the control rate: a quintic in joint space within half the velocity and acceleration
/// limits (its peaks: 1.875 and 5.774 times dq / T and dq / T^2), then held 0.3 s.
void followQuintic(const DualArmModel& model, const JointVector& start, const JointVector& q,
                   Stepper& stepper) {
  const JointVector dq = q - start;
  double duration = 0.5;
  for (int i = 0; i < kDof; ++i)
    duration = std::max({duration, 1.875 * std::abs(dq[i]) / (0.5 * model.velocityLimits()[i]),
                         std::sqrt(5.774 * std::abs(dq[i]) / (0.5 * model.accelerationLimits()[i]))});
  const long ticks = static_cast<long>(std::ceil(duration / kDt)), settle = static_cast<long>(0.3 / kDt);
  for (long t = 0; t <= ticks + settle; ++t) {
    const double tau = std::min(1.0, t * kDt / duration);
    const double s = tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);
    const double ds = t <= ticks ? 30 * tau * tau * (1 - tau) * (1 - tau) / duration : 0.0;
    JointCommand cmd;
    cmd.velocity = dq * ds + 10.0 * (start + dq * s - stepper.robot->state().q);
    stepper.robot->send(cmd);
    stepper.advance();
  }
}

/// What of the tool arm or the table the joint-space motion from start to q comes too near (empty: none),
/// checked at 30 points along it (the model left at the last).
std::string wayBlocked(DualArmModel& model, const JointVector& start, const JointVector& q, double table) {
  std::string blocked;
  for (int s = 1; s <= 30 && blocked.empty(); ++s) {
    model.update(start + (q - start) * (s / 30.0), JointVector::Zero());
    blocked = clearance(model, table);
  }
  return blocked;
}

/// The board on the table in front of the camera arm, turned a little (nothing about it is known).
Eigen::Isometry3d boardPlace(double table_height, double board_thickness) {
  Eigen::Isometry3d bMo = Eigen::Isometry3d::Identity();
  bMo.linear() = Eigen::AngleAxisd(rad(8.0), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  bMo.translation() = Eigen::Vector3d(0.42, -0.04, table_height + board_thickness / 2);
  return bMo;
}

/// The robot as simulated: the model with its camera mount off by `error` (true_eMc: the mount it has).
DualArmModel withMountError(const DualArmModel& model, const Eigen::Isometry3d& error,
                            Eigen::Isometry3d& true_eMc) {
  RobotDescription description = model.description();
  ArmDescription& camera_arm = description.arms[static_cast<int>(description.camera_side)];
  true_eMc = *camera_arm.lMc * error;
  camera_arm.lMc = true_eMc;
  return DualArmModel(description);
}

/// Pose k taken: one line redrawn on a terminal, a line per pose into a file.
void reportPose(int k, int poses, bool tty) {
  std::fprintf(stderr, "%scalibrate hand-eye: pose %d of %d taken%s", tty ? "\r" : "", k + 1, poses,
               tty ? "" : "\n");
  std::fflush(stderr);
}

}  // namespace

HandEyeSimRun runHandEyeSim(const Scenario& sc, const HandEyeSimOptions& opt) {
  HandEyeSimRun run;
  const Scene scene = loadScene(calibrationBoardFile());
  const SceneObject& board = scene.objects.front();
  // The robot as its file says (what the calibration knows), and as simulated (its camera off by the error).
  DualArmModel model = loadRobotModel(sc);
  DualArmModel world = withMountError(model, opt.mount_error, run.true_eMc);

  const double stated = sc.controller.collision_config.table_height;
  const double table_believed = std::isfinite(stated) ? stated : 0.0;  // what the planner knows of the table
  run.true_table_height = table_believed + opt.table_offset;
  run.board_thickness = thickness(board);
  run.true_bMo = boardPlace(run.true_table_height, run.board_thickness);

  SceneRenderer::Config rc = sc.renderer;
  rc.table = true;
  rc.table_height = run.true_table_height;
  rc.noise_sigma = opt.image_noise;
  SceneRenderer renderer(sc.camera, scene.family, rc);
  renderer.setPose(renderer.addObject(board.model, board.tags), run.true_bMo);
  ObjectTracker::Config tc;
  tc.roi_tracking = false;
  tc.model_tracking = false;
  ObjectTracker tracker(scene, sc.camera, tc);

  RobotSetup setup;
  setup.q0 = sc.q0;
  const std::unique_ptr<Robot> owned = opt.robot ? nullptr : createRobot("sim", model, setup);
  Robot* robot = opt.robot ? opt.robot : owned.get();

  Stepper stepper{robot, dynamic_cast<SimulatedDualArm*>(robot)};
  // The views round the camera's start (viewTarget).
  const Eigen::Vector3d centre = run.true_bMo.translation();
  model.update(robot->state().q, JointVector::Zero());
  const Eigen::Vector3d from_start = model.bMc().translation() - centre;
  const double heading = std::atan2(from_start.y(), from_start.x());
  const Eigen::Vector3d x_start = model.bMc().linear().col(0);
  vpImage<unsigned char> image;
  const bool tty = isatty(fileno(stderr));
  for (int k = 0; k < opt.poses; ++k) {
    const Eigen::Isometry3d target = viewTarget(k, opt.poses, centre, heading, x_start);
    const std::string label = "pose " + std::to_string(k + 1);
    JointVector q = robot->state().q;
    const JointVector start = q;
    if (!solveCameraIk(model, q, target)) {
      run.skipped.push_back(label + ": out of the camera arm's reach within its joint limits");
      continue;
    }
    const std::string blocked = wayBlocked(model, start, q, table_believed);
    if (!blocked.empty()) {
      run.skipped.push_back(label + ": the way there brings the " + blocked);
      continue;
    }
    followQuintic(model, start, q, stepper);
    const JointVector measured = robot->state().q;
    model.update(measured, JointVector::Zero());
    world.update(measured, JointVector::Zero());
    renderer.render(world.bMc(), image);
    const std::vector<ObjectEstimate> found = tracker.track(image);
    if (found.empty() || !found.front().found || found.front().tags_seen < 4) {
      run.skipped.push_back(label + ": the board not found in the image");
      continue;
    }
    HandEyePair p;
    p.bMe = model.bMj(ArmRole::camera, kArmDof - 1);  // the frame the robot file's camera mount is given in
    p.cMo = found.front().cMo;
    run.pairs.push_back(p);
    if (opt.progress) reportPose(k, opt.poses, tty);
  }
  if (opt.progress && tty) std::fprintf(stderr, "\n");
  // At rest where it stands (a real robot's controller keeps the last reference).
  for (int k = 0; k < 50; ++k) {
    JointCommand hold;
    robot->send(hold);
    stepper.advance();
  }
  return run;
}

}  // namespace clearview::app
