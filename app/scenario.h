#pragma once
/// \file scenario.h
/// A simulation scenario (data/scenarios/*.ini, every key documented in docs/scenarios.md) and the
/// controller parameters it carries (data/controller/default.ini, overridable from the scenario).

#include "core/camera_intrinsics.h"
#include "core/settings.h"
#include "robots/joint_layout.h"
#include "servo/controller_config.h"
#include "servo/controller_keys.h"
#include "teleop/master_device.h"
#include "tracking/cao_model.h"
#include "tracking/object_tracker.h"
#include "tracking/scene.h"
#include "tracking/scene_renderer.h"

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace clearview {
class SettingsSchema;
}  // namespace clearview

namespace clearview {
class DualArmModel;
}

namespace clearview::app {

/// A convex object of the world: a .cao model (data/objects/) scaled by `size` and centred at `position` in
/// the robot base frame, optionally moving at constant velocity over a time window.
struct SimBox {
  std::string name;                                    ///< the scenario section: goal, occluder, occluder2..
  std::shared_ptr<const CaoModel> model;               ///< unit-size geometry
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< centre at t = 0, m
  Eigen::Vector3d size = Eigen::Vector3d::Constant(0.05);
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  ///< m/s, between move_start and move_stop
  double move_start = 0.0, move_stop = 0.0;            ///< s

  Eigen::Vector3d centreAt(double t) const;
  /// The model scaled by `size` (object frame at the centre, metres).
  CaoModel scaledModel() const;
  Eigen::Vector3d velocityAt(double t) const;
  /// Every vertex, in the base frame (into `out`, which keeps its storage: no allocation once it is sized).
  std::vector<Eigen::Vector3d> verticesAt(double t) const;
  void verticesAt(double t, std::vector<Eigen::Vector3d>& out) const;
  /// The top face (the face whose outward normal points most upwards), its vertices in order around it.
  std::vector<Eigen::Vector3d> topFaceAt(double t) const;
  void topFaceAt(double t, std::vector<Eigen::Vector3d>& out) const;
  Eigen::Vector3d topCentreAt(double t) const;
  /// Does the segment a -> b pass through the solid (clipped against every face plane)? The segment's end b
  /// (a protected point itself) touching the solid does not count.
  bool blocks(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t) const;
  /// Does the segment a -> b come within `clearance` (m) of the solid at time t (every face plane moved out
  /// by the clearance: a slightly larger region than the exact offset solid near edges and corners)?
  bool passesWithin(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t, double clearance) const;
  /// Do the two solids at time t come closer than `clearance` (m) along any face normal of either (exact for
  /// axis-aligned boxes, as SimBox's are, when clearance is 0; face normals only, a conservative
  /// separating-axis test otherwise)?
  bool overlaps(const SimBox& other, double t, double clearance) const;
  /// overlaps() on vertices the caller already placed (a's and b's verticesAt the same time).
  static bool overlap(const SimBox& a, const std::vector<Eigen::Vector3d>& a_vertices, const SimBox& b,
                      const std::vector<Eigen::Vector3d>& b_vertices, double clearance);

 private:
  Eigen::Vector3d toBase(const Eigen::Vector3d& v, double t) const {
    return centreAt(t) + size.cwiseProduct(v);
  }
  int topFace() const;
  bool clip(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t, double clearance, double& s0,
            double& s1) const;
};

/// Where a run's measurements come from (vision.source): `truth` (the objects' vertices projected, with pixel
/// noise), `rendered` (the synthetic camera's images through the AprilTag tracker, in its own thread) or
/// `camera` (a live camera, vision.camera, and the tracker; clearview run only).
enum class VisionSourceKind { truth, rendered, camera };
/// "truth", "rendered", "camera": vision.source's values.
const char* toString(VisionSourceKind kind);
/// The kind named by vision.source's value; std::invalid_argument for another.
VisionSourceKind visionSourceKind(const std::string& name);

struct Scenario {
  std::string name;  ///< file stem
  std::string file;
  double duration = 30.0;
  unsigned seed = 1;
  int log_decimation = 1;  ///< log.csv keeps every Nth control tick
  double vision_rate_hz = 20.0;
  double vision_noise_px = 0.0;
  double vision_latency_ms = 0.0;
  /// vision.propagation = exact: a late frame and the held measurement are moved by the camera's motion
  /// since their capture (CameraPoseHistory); false (first-order, the default): by its velocity of now times
  /// their age (docs/occlusion-constraint.md, "A late frame, moved by the camera's motion since its
  /// capture").
  bool vision_exact_propagation = false;
  ControllerConfig controller;
  SimBox goal;
  /// The occluding objects ([occluder], then [occluder2] .. [occluder8] that are present), in the order of
  /// the observation's occluders (and of the scene's objects with role occluder).
  std::vector<SimBox> occluders;
  double goal_tolerance = 0.02;
  std::vector<Eigen::Vector3d> waypoints;
  double operator_speed = 0.04;
  /// An intermediate waypoint the TCP comes no closer to for this long is given up (ScriptedMaster).
  double operator_give_up_s = INFINITY;
  std::optional<double> operator_held_reach;  ///< m, ScriptedMaster::Config::held_reach when set
  std::string operator_replay;                ///< CSV of master positions instead of waypoints, if set
  MasterMapping::Config mapping;
  std::string robot_model;
  JointVector q0 = JointVector::Zero();  ///< camera arm, then tool arm
  int robot_latency_ticks = 0;
  double robot_lag_s = 0.0;  ///< the simulated servo's first-order lag (robot.lag_ms)
  std::string camera_file, camera_name;
  /// camera.mount: a file of `clearview calibrate hand-eye` (docs/calibration.md), empty: none. Its
  /// camera.lMc replaces the robot file's camera mount (loadRobotModel()), its table.height the table's.
  std::string camera_mount_file;
  std::optional<Eigen::Isometry3d> camera_lMc;
  /// camera.mount_error: the simulated camera's mount against the robot file's (its lMc times this), so that
  /// a calibration has a known answer; the controller is not told (simulated runs only).
  std::optional<Eigen::Isometry3d> camera_mount_error;
  /// world.table_offset (m): the simulated world's table, and the objects on it (goal, occluders: their
  /// positions here include it), this far above the stated table, which the controller keeps believing
  /// (simulated runs only). world_table_height: the world's table, what the referee judges contacts by
  /// (loadScenario sets it; unset, the controller's table is the world's).
  double world_table_offset = 0.0;
  std::optional<double> world_table_height;
  CameraIntrinsics camera;

  /// Where the measurements come from (vision.source; app/vision_source.h).
  VisionSourceKind vision_source = VisionSourceKind::truth;
  std::string vision_camera;           ///< device index, /dev/videoN or a video file
  std::string scene_file;              ///< vision.scene
  std::shared_ptr<const Scene> scene;  ///< loaded for "rendered"
  double vision_lost_timeout_s = 0.5;  ///< an object unseen longer is reported lost (camera held)
  ObjectTracker::Config tracker;
  SceneRenderer::Config renderer;
};

/// The scenario section of occluder k (0-based): "occluder", "occluder2", ... "occluder8".
/// The scenario's robot model: its robot file, with the camera's mount from camera.mount when given.
DualArmModel loadRobotModel(const Scenario& scenario);
/// "dx dy dz rx ry rz" (m; degrees about x, then y, then z of the optical frame), each within 0.1 m and 30
/// degrees, as a transform (throws SettingsError("<what>: ...")).
Eigen::Isometry3d parseMountError(const std::string& what, const std::string& text);
/// The simulated world's robot: the robot file's, its camera off by camera.mount_error when given.
DualArmModel loadWorldModel(const Scenario& scenario);

/// A scenario whose world is impossible: solid objects that start inside each other or whose motion takes
/// one through another. The message names the file, both sections and the time.
class WorldError : public SettingsError {
 public:
  using SettingsError::SettingsError;
};

/// Throws WorldError unless the scenario's boxes stay apart from t = 0 to the end of their motion (sampled
/// every 10 ms). loadScenario() calls it.
void checkWorld(const Scenario& scenario, const std::string& file);

/// Plausible worlds (docs/scenarios.md): every object's position within kWorkspaceBound of the base, its
/// sides at most that, its speed at most kMaxObjectSpeed, not wholly under the table nor moving down into it
/// (kTableSlack); every waypoint within the bound, on or above the table and within the tool arm's reach
/// (its links laid end to end from its first joint); the image references inside the FoV limits. Throws
/// SettingsError naming the key and value.
constexpr double kWorkspaceBound = 2.0;  ///< m
constexpr double kMaxObjectSpeed = 1.0;  ///< m/s
constexpr double kTableSlack = 0.005;    ///< m
void checkPlausible(const Settings& s, const Scenario& scenario);

/// Every key a scenario may set (its own and the controller's `controller.*`), declared once
/// (settings_schema.h): loadScenario() checks the layered settings against it.
const SettingsSchema& scenarioSchema();

/// The layered settings of a scenario before they are checked: data/controller/default.ini (or the file its
/// `controller.defaults` names), then `file`, then the overrides.
Settings scenarioSettings(const std::string& file, const std::vector<std::string>& overrides);

/// Reads data/controller/default.ini, then `file`, then the `--set` overrides (later ones win), and checks
/// every value. Throws SettingsError naming the file, key and value at fault.
Scenario loadScenario(const std::string& file, const std::vector<std::string>& overrides);

}  // namespace clearview::app
