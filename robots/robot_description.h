#pragma once
/// \file robot_description.h
/// A dual-arm robot description loaded from a model file: an INI file (Boost.Program_options syntax) that
/// names a URDF (read with urdfdom) for kinematics and position/velocity limits, and adds what URDF cannot
/// hold: acceleration limits, the tool0/TCP/camera frames and which arm carries the camera.
/// data/robots/yumi.ini documents every key.

#include "robots/joint_layout.h"

#include <Eigen/Geometry>

#include <array>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace clearview {

/// A model file that cannot be used; the message names the file, the key or element and what is wrong.
class ModelFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One arm: a chain of kArmDof revolute joints from the base link, and fixed frames on its last link.
/// The most link shapes an arm's description may give (the controller's link occluders).
inline constexpr int kMaxLinkBoxes = 4;

/// A box rigidly attached to one link of an arm: the link's shape where it may hide things from the camera
/// (the tool arm's links are occluders, from kinematics).
struct LinkBox {
  std::string name;
  int link = 0;  ///< chain index 0..6: the frame of the link moved by chain joint link + 1 (ArmFrames::bMj)
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< in that frame, m
  Eigen::Vector3d half = Eigen::Vector3d::Zero();    ///< half sizes along that frame's axes, m
};

/// The most collision capsules an arm's description may give, and the body's.
inline constexpr int kMaxArmCapsules = 12;
inline constexpr int kMaxBodyCapsules = 4;
/// CollisionCapsule::link of a capsule fixed to the robot's body (the base frame), not to an arm's link.
inline constexpr int kBodyLink = -1;

/// A capsule rigidly attached to one link (the 3D safety constraint's geometry, docs/collision.md): the
/// points within `radius` of the segment a-b.
struct CollisionCapsule {
  std::string name;
  int link = 0;  ///< chain index 0..6, as LinkBox::link; kBodyLink for the body's (base frame)
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();  ///< in that link's frame, m
  double radius = 0.0;                                                       ///< m
};

struct ArmDescription {
  ArmSide side = ArmSide::left;
  std::array<std::string, kArmDof> joint_names;
  /// Pose of joint i's frame at q_i = 0 in the previous joint's (moving) frame; for i = 0 in the base frame.
  /// Fixed joints between actuated ones are folded in.
  std::array<Eigen::Isometry3d, kArmDof> joint_origins;
  std::array<Eigen::Vector3d, kArmDof> joint_axes;  ///< unit rotation axis in the joint's own frame
  ArmVector lower, upper;                           ///< position limits, rad
  ArmVector velocity;                               ///< velocity limits, rad/s (symmetric)
  ArmVector acceleration;                           ///< acceleration limits, rad/s^2 (symmetric)
  std::string tool0_link, tcp_link, camera_link;    ///< camera_link empty when the arm has no camera
  Eigen::Isometry3d lMtool0 = Eigen::Isometry3d::Identity();  ///< tool0 in the last joint's frame
  Eigen::Isometry3d lMtcp = Eigen::Isometry3d::Identity();    ///< TCP in the last joint's frame
  std::optional<Eigen::Isometry3d> lMc;    ///< camera optical frame in the last joint's frame
  std::vector<LinkBox> link_boxes;         ///< optional key `occluders`
  std::vector<CollisionCapsule> capsules;  ///< optional key `collision`
  /// Which boxes carry the TCP (those on the last link): they cannot hide it.
  bool carriesTcp(const LinkBox& box) const { return box.link == kArmDof - 1; }
};

/// The whole robot as read from a model file.
struct RobotDescription {
  std::string name;        ///< URDF robot name
  std::string model_file;  ///< the INI file it was read from
  std::string urdf_file;   ///< the URDF it names (resolved path)
  std::string base_link;
  ArmSide camera_side = ArmSide::right;  ///< the other arm is teleoperated
  std::array<ArmDescription, 2> arms;    ///< indexed by ArmSide
  /// The body's collision shapes (the torso), base frame: optional key `body_collision`.
  std::vector<CollisionCapsule> body_capsules;
  /// How the robot's joint servo answers a velocity reference ([response], optional; docs/calibration.md):
  /// the control ticks between a command sent and its execution, and the first-order lag of the joints on
  /// the commanded velocity (s). The simulated robot answers so, and the controller is told the latency; a
  /// scenario's robot.latency_ticks and robot.lag_ms override them. Absent: an ideal servo.
  struct Response {
    int latency_ticks = 0;
    double lag_s = 0.0;
  } response;

  const ArmDescription& arm(ArmSide side) const { return arms[static_cast<int>(side)]; }
};

/// Reads a model file (see data/robots/yumi.ini); throws ModelFileError naming the file and the fault.
RobotDescription loadRobotDescription(const std::string& model_file);

/// The model file shipped with clearview (the YuMi), under the data directory.
std::string defaultRobotModelFile();

}  // namespace clearview
