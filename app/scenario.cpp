#include "app/scenario.h"

#include "app/camera_calibration.h"
#include "core/data_directory.h"
#include "core/number_parsing.h"
#include "core/observation.h"
#include "core/settings.h"
#include "core/settings_schema.h"
#include "robots/dual_arm_model.h"
#include "robots/robot_description.h"
#include "servo/controller_keys.h"
#include "teleop/scripted_master.h"

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <iterator>
#include <sstream>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

/// The scenario's own keys (docs/scenarios.md).
std::vector<KeySpec> scenarioKeys() {
  const KeyKind path = KeyKind::path, text = KeyKind::text, vector3 = KeyKind::vector3;
  std::vector<KeySpec> keys = {
      numberKey("duration", 0.01, 3600).mandatory(),
      integerKey("seed", 0, 4294967295.0).mandatory(),
      integerKey("log.decimation", 1, 1000000),
      numberKey("control.rate_hz", 10, 10000).mandatory(),
      numberKey("vision.rate_hz", 0.1, 1000).mandatory(),
      numberKey("vision.noise_px", 0, 100).mandatory(),
      numberKey("vision.latency_ms", 0, 5000).mandatory(),
      choiceKey("vision.propagation", {"first-order", "exact"}),
      choiceKey("vision.source", {"truth", "rendered", "camera"}),
      declareKey("vision.scene", path),
      numberKey("vision.lost_timeout_s", 0, 60),
      choiceKey("vision.model_tracking", {"off", "klt", "edges", "edges+klt"}),
      numberKey("vision.quad_decimate", 1, 8),
      numberKey("vision.image_noise", 0, 100),
      numberKey("vision.blur_px", 0, 20),
      choiceKey("vision.renderer", {"scanline", "visp"}),
      numberKey("vision.quad_sigma", 0, 10),
      choiceKey("vision.roi_tracking", {"on", "off"}),
      choiceKey("vision.predicted_regions", {"on", "off"}),
      choiceKey("vision.refine_edges", {"on", "off"}),
      integerKey("vision.full_search_every", 1, 1000),
      integerKey("vision.detector_threads", 1, 8),
      declareKey("vision.camera", text),
      declareKey("controller.defaults", path),
      numberKey("goal.tolerance", 1e-4, 1).mandatory(),
      declareKey("operator.waypoints", KeyKind::points),  // unless operator.replay
      numberKey("operator.speed", 1e-4, 1.0).mandatory(),
      declareKey("operator.replay", path),
      numberKey("operator.gain", 1e-3, 1e3),
      numberKey("operator.deadband", 0, 0.1),
      numberKey("operator.give_up_s", 0.1, 3600),
      numberKey("operator.held_reach", 0, 0.1),
      numberKey("operator.max_speed", 1e-4, 2),
      numberKey("operator.max_acceleration", 1e-3, 100),
      declareKey("robot.model", path).mandatory(),
      numbersKey("robot.q_camera", kArmDof).mandatory(),
      numbersKey("robot.q_tool", kArmDof).mandatory(),
      integerKey("robot.latency_ticks", 0, 100)
          .help("control ticks between a command sent and its execution (default: the robot file's "
                "response.latency_ticks)"),
      numberKey("robot.lag_ms", 0, 500)
          .help("the simulated joint servo's first-order lag on the commanded velocity (ms; 0: ideal; "
                "default: the robot file's response.lag_ms)"),
      numberKey("world.table_offset", -0.05, 0.05)
          .help("simulated runs: the world's table, and every object on it, stands this far above the "
                "table the scenario states (m), and the controller is not told"),
      declareKey("camera.calibration", path).mandatory(),
      declareKey("camera.mount_error", text)
          .help("simulated runs: \"dx dy dz rx ry rz\" (m, degrees about the optical frame's x, y, z): the "
                "simulated "
                "camera sits this far off the robot file's mount, and the controller is not told"),
      declareKey("camera.mount", path)
          .help("a mount file of clearview calibrate hand-eye: the camera's calibrated mount and the table's "
                "height"),
      declareKey("camera.name", text).mandatory(),
  };
  // [goal] and [occluder] are required; [occluder2] .. [occluder8] are optional, but a section that is
  // there needs its position and size (readBox checks that).
  std::vector<std::string> boxes = {"goal"};
  for (int k = 0; k < kMaxOccluders; ++k)
    boxes.push_back(occluderSection(k));
  for (const std::string& box : boxes) {
    const bool required = box == "goal" || box == "occluder";
    KeySpec position = declareKey(box + ".position", vector3), size = declareKey(box + ".size", vector3);
    if (required) {
      position = std::move(position).mandatory();
      size = std::move(size).mandatory();
    }
    for (const KeySpec& k :
         {declareKey(box + ".model", path), position, size, declareKey(box + ".velocity", vector3),
          numberKey(box + ".move_start", 0, 1e6), numberKey(box + ".move_stop", 0, 1e6)})
      keys.push_back(k);
  }
  return keys;
}

/// Does the layered settings file have any key of the section?
bool hasSection(const Settings& s, const std::string& section) {
  for (const std::string& key : s.keys())
    if (key.rfind(section + ".", 0) == 0) return true;
  return false;
}

void readBox(const Settings& s, const std::string& prefix, SimBox& box) {
  const SettingsSchema& schema = scenarioSchema();
  for (const char* key : {".position", ".size"})
    if (!s.has(prefix + key))
      for (const std::string& set : s.keys())
        if (set.rfind(prefix + ".", 0) == 0)
          throw SettingsError(s.where(set) + ": [" + prefix + "] has no " + (key + 1) +
                              " (an object needs its position and size)");
  const std::string model = s.has(prefix + ".model")
                                ? s.path(prefix + ".model")
                                : (fs::path(dataDirectory()) / "objects" / "box.cao").string();
  try {
    box.model = std::make_shared<CaoModel>(loadCaoModel(model));
  } catch (const CaoModelError& e) {
    throw SettingsError(std::string(e.what()) +
                        (s.has(prefix + ".model") ? " (" + s.where(prefix + ".model") + ")" : ""));
  }
  box.position = s.vector3(prefix + ".position");
  box.size = s.vector3(prefix + ".size");
  for (int i = 0; i < 3; ++i)
    if (!(box.size[i] > 0)) throw SettingsError(s.where(prefix + ".size") + ": every size must be positive");
  if (s.has(prefix + ".velocity")) box.velocity = s.vector3(prefix + ".velocity");
  if (s.has(prefix + ".move_start")) box.move_start = schema.number(s, prefix + ".move_start");
  if (s.has(prefix + ".move_stop")) box.move_stop = schema.number(s, prefix + ".move_stop");
  if (box.move_stop < box.move_start)
    throw SettingsError(s.where(prefix + ".move_stop") + ": must not be before " + prefix + ".move_start");
}

/// The scenario's box and the scene's object of the same role must be the same solid: the renderer draws
/// the one with the other's tags, the tracker measures with the scene's.
void checkSameSolid(const Settings& s, const SimBox& box, const SceneObject* object, const char* role,
                    const std::string& scene_file) {
  // (vision.scene may be unset: the default scene is then the one at fault)
  const std::string where = s.has("vision.scene") ? s.where("vision.scene") : "vision.scene (default)";
  if (!object) throw SettingsError(where + ": " + scene_file + " has no object with role " + role);
  const CaoModel scaled = box.scaledModel();
  bool same = scaled.points.size() == object->model.points.size() && scaled.faces == object->model.faces;
  for (size_t i = 0; same && i < scaled.points.size(); ++i)
    same = (scaled.points[i] - object->model.points[i]).norm() < 1e-9;
  const std::string size_key = std::string(role) + ".size";
  if (!same)
    throw SettingsError(where + ": the " + std::string(role) + " '" + object->name + "' of " + scene_file +
                        " (" + object->model_file + " scaled by its scale) is not the scenario's " + role +
                        " (" + role + ".model scaled by " + (s.has(size_key) ? s.where(size_key) : size_key) +
                        "): make them the same solid");
}

}  // namespace

const char* toString(VisionSourceKind kind) {
  switch (kind) {
    case VisionSourceKind::truth:
      return "truth";
    case VisionSourceKind::rendered:
      return "rendered";
    case VisionSourceKind::camera:
      return "camera";
  }
  return "unknown";
}

VisionSourceKind visionSourceKind(const std::string& name) {
  for (VisionSourceKind k : {VisionSourceKind::truth, VisionSourceKind::rendered, VisionSourceKind::camera})
    if (name == toString(k)) return k;
  throw std::invalid_argument("unknown vision source '" + name + "' (truth, rendered or camera)");
}

namespace {

void readVision(const Settings& s, Scenario& sc) {
  const SettingsSchema& schema = scenarioSchema();
  if (s.has("vision.source")) sc.vision_source = visionSourceKind(schema.choice(s, "vision.source"));
  sc.vision_exact_propagation =
      s.has("vision.propagation") && schema.choice(s, "vision.propagation") == "exact";
  if (s.has("vision.camera")) sc.vision_camera = s.text("vision.camera");
  if (sc.vision_source == VisionSourceKind::camera && sc.vision_camera.empty())
    throw SettingsError(s.where("vision.source") +
                        ": camera needs vision.camera (a device index, /dev/videoN or a video file)");
  if (s.has("vision.lost_timeout_s")) sc.vision_lost_timeout_s = schema.number(s, "vision.lost_timeout_s");
  if (s.has("vision.quad_decimate")) sc.tracker.quad_decimate = schema.number(s, "vision.quad_decimate");
  if (s.has("vision.quad_sigma")) sc.tracker.quad_sigma = schema.number(s, "vision.quad_sigma");
  sc.tracker.roi_tracking = !s.has("vision.roi_tracking") || schema.choice(s, "vision.roi_tracking") == "on";
  sc.tracker.predicted_regions =
      s.has("vision.predicted_regions") && schema.choice(s, "vision.predicted_regions") == "on";
  if (s.has("vision.full_search_every"))
    sc.tracker.full_search_every = static_cast<int>(schema.integer(s, "vision.full_search_every"));
  sc.tracker.refine_edges = s.has("vision.refine_edges") && schema.choice(s, "vision.refine_edges") == "on";
  if (s.has("vision.detector_threads"))
    sc.tracker.detector_threads = static_cast<int>(schema.integer(s, "vision.detector_threads"));
  if (s.has("vision.model_tracking")) {
    const std::string m = schema.choice(s, "vision.model_tracking");
    sc.tracker.model_tracking = m != "off";
    sc.tracker.edges = m == "edges" || m == "edges+klt";
    sc.tracker.klt = m == "klt" || m == "edges+klt";
  }
  if (s.has("vision.image_noise")) sc.renderer.noise_sigma = schema.number(s, "vision.image_noise");
  if (s.has("vision.blur_px")) sc.renderer.blur_sigma_px = schema.number(s, "vision.blur_px");
  if (s.has("vision.renderer"))
    sc.renderer.engine = schema.choice(s, "vision.renderer") == "visp" ? SceneRenderer::Engine::visp
                                                                       : SceneRenderer::Engine::scanline;
  sc.renderer.seed = sc.seed;
  sc.scene_file = s.has("vision.scene") ? s.path("vision.scene")
                                        : (fs::path(dataDirectory()) / "scenes" / "tabletop.json").string();
  if (sc.vision_source == VisionSourceKind::truth) return;
  try {
    sc.scene = std::make_shared<Scene>(loadScene(sc.scene_file));
  } catch (const SceneError& e) {
    throw SettingsError(std::string(e.what()) +
                        (s.has("vision.scene") ? " (" + s.where("vision.scene") + ")" : ""));
  }
  checkSameSolid(s, sc.goal, sc.scene->find(ObjectRole::goal), "goal", sc.scene_file);
  const std::vector<const SceneObject*> occluders = sc.scene->occluders();
  if (occluders.size() != sc.occluders.size())
    throw SettingsError((s.has("vision.scene") ? s.where("vision.scene") : "vision.scene (default)") + ": " +
                        sc.scene_file + " has " + std::to_string(occluders.size()) +
                        " occluders, the scenario " + std::to_string(sc.occluders.size()) +
                        ": the renderer and the tracker need one scene object per occluder section");
  for (size_t k = 0; k < occluders.size(); ++k)
    checkSameSolid(s, sc.occluders[k], occluders[k], occluderSection(static_cast<int>(k)).c_str(),
                   sc.scene_file);
}

}  // namespace

const SettingsSchema& scenarioSchema() {
  static const SettingsSchema schema = [] {
    std::vector<KeySpec> keys = scenarioKeys();
    for (KeySpec& c : controllerKeySpecs())
      keys.push_back(std::move(c));
    return SettingsSchema(std::move(keys));
  }();
  return schema;
}

Settings scenarioSettings(const std::string& file, const std::vector<std::string>& overrides) {
  Settings s;
  const std::string defaults = (fs::path(dataDirectory()) / "controller" / "default.ini").string();
  s.loadFile(defaults);
  s.loadFile(file);
  for (const std::string& o : overrides)
    s.set(o);
  if (s.has("controller.defaults")) {  // a scenario may name another controller parameter file
    const std::string defaults_file = s.path("controller.defaults");
    std::error_code ec;
    if (!fs::is_regular_file(defaults_file, ec))
      throw SettingsError(s.where("controller.defaults") + ": " + defaults_file +
                          " is not a file (a controller parameter file such as data/controller/default.ini)");
    Settings own;
    own.loadFile(defaults_file);
    if (own.keys().empty())
      throw SettingsError(s.where("controller.defaults") + ": " + defaults_file +
                          " sets no key (the built-in defaults would run without a word)");
    Settings again;
    again.loadFile(defaults_file);
    again.loadFile(file);
    for (const std::string& o : overrides)
      again.set(o);
    s = again;
  }
  return s;
}

/// camera.mount: the mount file's camera.lMc ("tx ty tz tux tuy tuz": m, theta-u rad) and table.height (m).
namespace {
void readCameraMount(const Settings& s, Scenario& sc) {
  sc.camera_mount_file = s.path("camera.mount");
  const std::string& file = sc.camera_mount_file;
  if (!fs::is_regular_file(file)) throw SettingsError(s.where("camera.mount") + ": no such mount file");
  Settings m;
  m.loadFile(file);
  for (const std::string& key : m.keys())
    if (key != "camera.lMc" && key != "table.height")
      throw SettingsError(file + ": unknown key '" + key +
                          "' (a mount file holds camera.lMc and table.height)");
  if (!m.has("camera.lMc")) throw SettingsError(file + ": camera.lMc is missing");
  std::istringstream in(m.text("camera.lMc"));
  double v[6];
  std::string token;
  for (double& x : v)
    if (!(in >> token) || !parseFiniteNumber(token, x))
      throw SettingsError(m.where("camera.lMc") + ": expected six numbers \"tx ty tz tux tuy tuz\" (m, rad)");
  if ((in >> token) || Eigen::Vector3d(v[0], v[1], v[2]).norm() > 0.5 ||
      Eigen::Vector3d(v[3], v[4], v[5]).norm() > M_PI + 1e-9)
    throw SettingsError(m.where("camera.lMc") +
                        ": expected six numbers, the offset within 0.5 m and the rotation within pi");
  Eigen::Isometry3d lMc = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d tu(v[3], v[4], v[5]);
  if (tu.norm() > 0) lMc.linear() = Eigen::AngleAxisd(tu.norm(), tu.normalized()).toRotationMatrix();
  lMc.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  sc.camera_lMc = lMc;
  if (m.has("table.height")) {
    double h = 0;
    if (!parseFiniteNumber(m.text("table.height"), h) || std::abs(h) > kWorkspaceBound)
      throw SettingsError(m.where("table.height") + ": expected a height in m within the workspace");
    sc.controller.collision_config.table_height = h;
  }
}
}  // namespace

Eigen::Isometry3d parseMountError(const std::string& what, const std::string& text) {
  std::istringstream in(text);
  double v[6];
  std::string token;
  for (double& x : v)
    if (!(in >> token) || !parseFiniteNumber(token, x))
      throw SettingsError(what + ": expected six numbers \"dx dy dz rx ry rz\" (m, degrees)");
  if ((in >> token) || std::abs(v[0]) > 0.1 || std::abs(v[1]) > 0.1 || std::abs(v[2]) > 0.1 ||
      std::abs(v[3]) > 30 || std::abs(v[4]) > 30 || std::abs(v[5]) > 30)
    throw SettingsError(what + ": expected six numbers, at most 0.1 m and 30 degrees each");
  Eigen::Isometry3d e = Eigen::Isometry3d::Identity();
  e.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  e.linear() = (Eigen::AngleAxisd(v[3] * M_PI / 180, Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(v[4] * M_PI / 180, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(v[5] * M_PI / 180, Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  return e;
}

DualArmModel loadWorldModel(const Scenario& sc) {
  DualArmModel model = DualArmModel::load(sc.robot_model);
  if (!sc.camera_mount_error) return sc.camera_lMc ? loadRobotModel(sc) : model;
  RobotDescription d = model.description();
  ArmDescription& arm = d.arms[static_cast<int>(d.camera_side)];
  arm.lMc = *arm.lMc * *sc.camera_mount_error;
  return DualArmModel(d);
}

DualArmModel loadRobotModel(const Scenario& sc) {
  DualArmModel model = DualArmModel::load(sc.robot_model);
  if (!sc.camera_lMc) return model;
  RobotDescription d = model.description();
  d.arms[static_cast<int>(d.camera_side)].lMc = *sc.camera_lMc;
  return DualArmModel(d);
}

namespace {

/// loadScenario()'s parts, in the order their keys are checked: the controller's keys and their
/// consistency; the goal and the occluders; the operator; the robot (its model, start and response); the
/// camera and the vision.
void readController(const Settings& s, const SettingsSchema& schema, Scenario& sc) {
  readControllerConfig(s, schema, sc.controller);
}

void readObjects(const Settings& s, const SettingsSchema& schema, Scenario& sc) {
  sc.goal.name = "goal";
  readBox(s, "goal", sc.goal);
  sc.goal_tolerance = schema.number(s, "goal.tolerance");
  if (sc.goal.model->faces[0].size() > static_cast<size_t>(kMaxGoalVertices))
    throw SettingsError(sc.goal.model->file + ": at most " + std::to_string(kMaxGoalVertices) +
                        " vertices per goal face");
  sc.occluders.clear();
  for (int k = 0; k < kMaxOccluders; ++k) {
    const std::string section = occluderSection(k);
    if (k > 0 && !hasSection(s, section)) continue;
    SimBox& box = sc.occluders.emplace_back();
    box.name = section;
    readBox(s, section, box);
    if (box.model->points.size() > static_cast<size_t>(kMaxOccluderVertices))
      throw SettingsError(box.model->file + " (" + section + ".model): at most " +
                          std::to_string(kMaxOccluderVertices) + " occluder vertices");
  }
  // The controller's QP storage is sized from the scene's occluders at start-up.
  sc.controller.occluder_vertices.clear();
  for (const SimBox& box : sc.occluders)
    sc.controller.occluder_vertices.push_back(static_cast<int>(box.model->points.size()));
}

/// The simulated world's table: the stated one, or world.table_offset above it with the objects on it.
void readWorld(const Settings& s, const SettingsSchema& schema, Scenario& sc) {
  if (s.has("world.table_offset")) sc.world_table_offset = schema.number(s, "world.table_offset");
  sc.world_table_height = sc.controller.collision_config.table_height + sc.world_table_offset;
  sc.renderer.table_height = *sc.world_table_height;  // the rendered camera sees the world's table
  if (sc.world_table_offset == 0.0) return;
  sc.goal.position.z() += sc.world_table_offset;
  for (SimBox& box : sc.occluders)
    box.position.z() += sc.world_table_offset;
}

void readOperator(const Settings& s, const SettingsSchema& schema, Scenario& sc) {
  if (s.has("operator.replay") && !s.text("operator.replay").empty())
    sc.operator_replay = s.path("operator.replay");
  if (!sc.operator_replay.empty() && !fs::is_regular_file(sc.operator_replay))
    throw SettingsError(s.where("operator.replay") + ": " + sc.operator_replay +
                        ": no such master recording");
  if (!sc.operator_replay.empty()) {  // read once here: a malformed recording is bad input, not a failed run
    try {
      CsvReplayMaster check(sc.operator_replay);
    } catch (const std::exception& e) {
      throw SettingsError(s.where("operator.replay") + ": " + e.what());
    }
  }
  if (sc.operator_replay.empty()) sc.waypoints = s.points("operator.waypoints");
  sc.operator_speed = schema.number(s, "operator.speed");
  if (s.has("operator.give_up_s")) sc.operator_give_up_s = schema.number(s, "operator.give_up_s");
  if (s.has("operator.held_reach")) sc.operator_held_reach = schema.number(s, "operator.held_reach");
  if (s.has("operator.gain")) sc.mapping.gain = schema.number(s, "operator.gain");
  if (s.has("operator.deadband")) sc.mapping.deadband = schema.number(s, "operator.deadband");
  if (s.has("operator.max_speed")) sc.mapping.max_speed = schema.number(s, "operator.max_speed");
  if (s.has("operator.max_acceleration"))
    sc.mapping.max_acceleration = schema.number(s, "operator.max_acceleration");
}

void readRobot(const Settings& s, const SettingsSchema& schema, Scenario& sc) {
  sc.robot_model = s.path("robot.model");
  if (!fs::is_regular_file(sc.robot_model))
    throw SettingsError(s.where("robot.model") + ": " + sc.robot_model + ": no such robot model file");
  const auto qc = schema.numbers(s, "robot.q_camera"), qt = schema.numbers(s, "robot.q_tool");
  for (int i = 0; i < kArmDof; ++i) {
    sc.q0[i] = qc[i];
    sc.q0[kArmDof + i] = qt[i];
  }
  const DualArmModel model = loadRobotModel(sc);
  {  // the start inside the model's joint limits (the simulated arm would refuse it at run time)
    for (int i = 0; i < kDof; ++i)
      if (!(sc.q0[i] >= model.lowerLimits()[i] && sc.q0[i] <= model.upperLimits()[i])) {
        const char* key = i < kArmDof ? "robot.q_camera" : "robot.q_tool";
        std::ostringstream o;
        o << s.where(key) << ": joint " << i % kArmDof + 1 << " = " << sc.q0[i]
          << " rad is outside its limits [" << model.lowerLimits()[i] << ", " << model.upperLimits()[i]
          << "] of " << sc.robot_model;
        throw SettingsError(o.str());
      }
  }
  // The robot's response: the robot file's, unless the scenario states it.
  const RobotDescription::Response& response = model.description().response;
  sc.robot_latency_ticks = s.has("robot.latency_ticks")
                               ? static_cast<int>(schema.integer(s, "robot.latency_ticks"))
                               : response.latency_ticks;
  sc.robot_lag_s = s.has("robot.lag_ms") ? schema.number(s, "robot.lag_ms") * 1e-3 : response.lag_s;
  // The controller compensates the latency it is told of (on hardware: the measured EGM latency).
  sc.controller.command_latency_ticks = sc.robot_latency_ticks;
}

void readCamera(const Settings& s, Scenario& sc) {
  sc.camera_file = s.path("camera.calibration");
  sc.camera_name = s.text("camera.name");
  try {
    sc.camera = loadCameraCalibration(sc.camera_file, sc.camera_name);
  } catch (const SettingsError& e) {  // the calibration's own message, and the keys that led to it
    throw SettingsError(s.where("camera.calibration") + ", " + s.where("camera.name") + ": " + e.what());
  }
  if (s.has("camera.mount")) readCameraMount(s, sc);
  if (s.has("camera.mount_error"))
    sc.camera_mount_error = parseMountError(s.where("camera.mount_error"), s.text("camera.mount_error"));
  readVision(s, sc);
  if (sc.scene && sc.vision_source == VisionSourceKind::camera) {
    // A live camera measures the scene's occluders, whatever the scenario's sections say: size for those.
    sc.controller.occluder_vertices.clear();
    for (const SceneObject* o : sc.scene->occluders())
      sc.controller.occluder_vertices.push_back(
          std::min(static_cast<int>(o->model.points.size()), kMaxOccluderVertices));
  }
}

}  // namespace

Scenario loadScenario(const std::string& file, const std::vector<std::string>& overrides) {
  const Settings s = scenarioSettings(file, overrides);
  const SettingsSchema& schema = scenarioSchema();
  schema.check(s, file + " (or the controller defaults, or --set)");  // every key, before any is used

  Scenario sc;
  sc.file = file;
  sc.name = fs::path(file).stem().string();
  sc.duration = schema.number(s, "duration");
  sc.seed = static_cast<unsigned>(schema.integer(s, "seed"));
  if (s.has("log.decimation")) sc.log_decimation = static_cast<int>(schema.integer(s, "log.decimation"));
  sc.controller.control_rate_hz = schema.number(s, "control.rate_hz");
  sc.vision_rate_hz = schema.number(s, "vision.rate_hz");
  sc.vision_noise_px = schema.number(s, "vision.noise_px");
  sc.vision_latency_ms = schema.number(s, "vision.latency_ms");

  readController(s, schema, sc);
  readObjects(s, schema, sc);
  readWorld(s, schema, sc);
  readOperator(s, schema, sc);
  readRobot(s, schema, sc);
  readCamera(s, sc);
  checkPlausible(s, sc);
  checkWorld(sc, file);
  return sc;
}

void checkPlausible(const Settings& s, const Scenario& sc) {
  const double table = sc.controller.collision_config.table_height;
  auto fail = [&](const std::string& key, const std::string& why) {
    throw SettingsError(s.where(key) + ": " + why + " (docs/scenarios.md, \"Plausible worlds\")");
  };
  auto within = [](const Eigen::Vector3d& v, double bound) { return (v.array().abs() <= bound).all(); };
  std::vector<const SimBox*> boxes = {&sc.goal};
  for (const SimBox& o : sc.occluders)
    boxes.push_back(&o);
  for (const SimBox* b : boxes) {
    if (!within(b->position, kWorkspaceBound))
      fail(b->name + ".position",
           "every coordinate must lie within " + formatNumber(kWorkspaceBound) + " m of the robot's base");
    if (!within(b->size, kWorkspaceBound))
      fail(b->name + ".size", "every side must be at most " + formatNumber(kWorkspaceBound) + " m");
    if (b->velocity.norm() > kMaxObjectSpeed)
      fail(b->name + ".velocity", "objects move at most " + formatNumber(kMaxObjectSpeed) + " m/s");
    if (!std::isfinite(table)) continue;
    if (b->position.z() + 0.5 * b->size.z() <= table)
      fail(b->name + ".position", "the object lies wholly under the table (its top at z = " +
                                      formatNumber(b->position.z() + 0.5 * b->size.z()) +
                                      " m, the table at " + formatNumber(table) + " m)");
    const double end = std::min(b->move_stop, sc.duration);
    const double bottom_then = b->centreAt(end).z() - 0.5 * b->size.z(),
                 bottom_now = b->position.z() - 0.5 * b->size.z();
    if (b->velocity.z() < 0 && bottom_then < std::min(bottom_now, table) - kTableSlack)
      fail(b->name + ".velocity",
           "the object moves down into the table (its bottom at z = " + formatNumber(bottom_then) +
               " m at t = " + formatNumber(end) + " s, the table at " + formatNumber(table) + " m)");
  }
  if (!sc.waypoints.empty()) {
    // The farthest the tool arm's TCP can be from its first joint: every link's length laid end to end.
    const RobotDescription robot = loadRobotDescription(sc.robot_model);
    const ArmDescription& arm =
        robot.arm(robot.camera_side == ArmSide::left ? ArmSide::right : ArmSide::left);
    const Eigen::Vector3d shoulder = arm.joint_origins[0].translation();
    double reach = arm.lMtcp.translation().norm();
    for (int i = 1; i < kArmDof; ++i)
      reach += arm.joint_origins[i].translation().norm();
    for (size_t i = 0; i < sc.waypoints.size(); ++i) {
      const Eigen::Vector3d& w = sc.waypoints[i];
      const std::string which = "waypoint " + std::to_string(i + 1);
      if (!within(w, kWorkspaceBound))
        fail("operator.waypoints", which + ": every coordinate must lie within " +
                                       formatNumber(kWorkspaceBound) + " m of the robot's base");
      if (std::isfinite(table) && w.z() < table)
        fail("operator.waypoints", which + " lies under the table (z = " + formatNumber(w.z()) +
                                       " m, the table at " + formatNumber(table) + " m)");
      if ((w - shoulder).norm() > reach)
        fail("operator.waypoints", which + " is out of the tool arm's reach: " +
                                       formatNumber((w - shoulder).norm()) + " m from its first joint, its " +
                                       "links laid end to end reach " + formatNumber(reach) + " m");
    }
  }
  // The image references lie inside the field of view's limits (measured from the image's corners).
  const double margin = sc.controller.fov_margin;
  for (const char* key : {"controller.tool_reference_offset", "controller.goal_reference_offset"}) {
    const Eigen::Vector2d o = s.vector2(key);
    if (!(o.x() >= margin && o.x() <= sc.camera.width - margin && o.y() >= margin &&
          o.y() <= sc.camera.height - margin))
      fail(key, "the reference must lie inside the field of view's limits: " + formatNumber(margin) + ".." +
                    formatNumber(sc.camera.width - margin) + " x " + formatNumber(margin) + ".." +
                    formatNumber(sc.camera.height - margin) + " px from the image's corner");
  }
}

void checkWorld(const Scenario& sc, const std::string& file) {
  std::vector<const SimBox*> boxes = {&sc.goal};
  for (const SimBox& o : sc.occluders)
    boxes.push_back(&o);
  double last_motion = 0.0;
  for (const SimBox* b : boxes)
    if (b->velocity.norm() > 0) last_motion = std::max(last_motion, std::min(b->move_stop, sc.duration));
  // Boxes move a few cm/s: a 10 ms step moves them well under a millimetre, far less than any box's size.
  const double step = 0.01;
  for (double t = 0.0;; t = std::min(t + step, last_motion)) {
    for (size_t i = 0; i < boxes.size(); ++i)
      for (size_t j = i + 1; j < boxes.size(); ++j)
        if (boxes[i]->overlaps(*boxes[j], t, 0.0)) {
          std::ostringstream o;
          o << file << ": [" << boxes[i]->name << "] and [" << boxes[j]->name << "] ";
          if (t == 0.0) {
            o << "interpenetrate at the start";
          } else {
            o << "pass through each other at t = " << t << " s (["
              << (boxes[i]->velocity.norm() > 0 ? boxes[i] : boxes[j])->name << "] moves)";
          }
          o << ": objects are solid (docs/collision.md)";
          throw WorldError(o.str());
        }
    if (t >= last_motion) break;
  }
}

}  // namespace clearview::app
