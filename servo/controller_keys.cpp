#include "servo/controller_keys.h"

#include "core/number_parsing.h"

#include <cmath>
#include <functional>
#include <string>

namespace clearview {
namespace {

/// Every key is read as "controller." + its name (a scenario's section; data/controller/default.ini).
const std::string kPrefix = "controller.";

/// How a controller key's value goes into the config.
using ConfigSetter =
    std::function<void(const SettingsSchema&, const Settings&, const std::string&, ControllerConfig&)>;

struct ControllerKey {
  KeySpec spec;  ///< its key without the "controller." prefix
  ConfigSetter set;
};

// The setters of the controller's keys, by the kind of field they set.
ConfigSetter number(double ControllerConfig::*field) {
  return [=](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
    c.*field = sc.number(s, k);
  };
}
ConfigSetter vector2(Eigen::Vector2d ControllerConfig::*field) {
  return [=](const SettingsSchema&, const Settings& s, const std::string& k, ControllerConfig& c) {
    c.*field = s.vector2(k);
  };
}
ConfigSetter gains(TaskGains ControllerConfig::*field) {
  return [=](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
    c.*field = TaskGains::critical(sc.number(s, k));
  };
}
ConfigSetter onOff(bool ControllerConfig::*field) {
  return [=](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
    c.*field = sc.choice(s, k) == "on";
  };
}
ConfigSetter occlusion(double OcclusionConfig::*field) {
  return [=](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
    c.occlusion_config.*field = sc.number(s, k);
  };
}
ConfigSetter collision(double CollisionConfig::*field) {
  return [=](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
    c.collision_config.*field = sc.number(s, k);
  };
}
ConfigSetter collisionOnOff(bool CollisionConfig::*field) {
  return [=](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
    c.collision_config.*field = sc.choice(s, k) == "on";
  };
}
KeySpec vector2Key(const char* key) {
  return declareKey(key, KeyKind::vector2);
}
constexpr auto range = numberKey;
constexpr double big = 1e9;

/// Section V's tasks: their references, gains, scales and weights; the FoV and the joint limits.
std::vector<ControllerKey> taskKeys() {
  using C = ControllerConfig;
  return {
      {vector2Key("tool_reference_offset"), vector2(&C::tool_reference_offset)},
      {vector2Key("goal_reference_offset"), vector2(&C::goal_reference_offset)},
      {range("goal_area_reference", 1, big), number(&C::goal_area_reference)},
      {range("goal_area_threshold", 1, big), number(&C::goal_area_threshold)},
      {range("occluder_area_threshold", 1, big), number(&C::occluder_area_threshold)},
      {range("error_threshold", 0.01, 1000), number(&C::error_threshold)},
      {range("reference_rate", 0, 100000), number(&C::reference_rate)},
      {range("point_frequency", 0.01, 100), gains(&C::point_gains)},
      {range("area_frequency", 0.01, 100), gains(&C::area_gains)},
      {range("roll_frequency", 0.01, 100), gains(&C::roll_gains)},
      {range("occluder_centroid_frequency", 0.01, 100), gains(&C::occluder_centroid_gains)},
      {range("orientation_frequency", 0.01, 100), gains(&C::orientation_gains)},
      {range("damping_gain", 0, 1000), number(&C::damping_gain)},
      {range("joint_damping_gain", 0, 1000), number(&C::joint_damping_gain)},
      {range("camera_hold_gain", 0, 1000), number(&C::camera_hold_gain)},
      {range("tracking_gain", 0, 1000), number(&C::tracking_gain)},
      {range("point_acceleration_scale", 1e-6, big), number(&C::point_acceleration_scale)},
      {range("tcp_acceleration_scale", 1e-6, big), number(&C::tcp_acceleration_scale)},
      {range("area_acceleration_scale", 1e-6, big), number(&C::area_acceleration_scale)},
      {range("roll_acceleration_scale", 1e-6, big), number(&C::roll_acceleration_scale)},
      {range("axial_acceleration_scale", 1e-6, big), number(&C::axial_acceleration_scale)},
      {range("weight_tool", 0, big), number(&C::weight_tool)},
      {range("weight_goal", 0, big), number(&C::weight_goal)},
      {range("weight_tool_rate", 0, big), number(&C::weight_tool_rate)},
      {range("weight_goal_rate", 0, big), number(&C::weight_goal_rate)},
      {range("weight_tracking", 0, big), number(&C::weight_tracking)},
      {range("weight_roll", 0, big), number(&C::weight_roll)},
      {range("roll_undefined_within", 0, 1.5), number(&C::roll_undefined_within)},
      {range("roll_defined_beyond", 0, 1.5), number(&C::roll_defined_beyond)},
      {range("weight_area", 0, big), number(&C::weight_area)},
      {range("weight_occluder_centroid", 0, big), number(&C::weight_occluder_centroid)},
      {range("weight_occluder_area", 0, big), number(&C::weight_occluder_area)},
      {range("weight_axial", 0, big), number(&C::weight_axial)},
      {range("weight_joint_damping", 0, big), number(&C::weight_joint_damping)},
      {range("weight_camera_hold", 0, big), number(&C::weight_camera_hold)},
      {range("regularisation", 1e-12, 1), number(&C::regularisation)},
      {range("fov_margin", 0, 200), number(&C::fov_margin)},
      {range("fov_lambda", 0.01, 1000), number(&C::fov_lambda)},
      {range("min_depth", 0, 10), number(&C::min_depth)},
      {range("joint_margin", 0, 0.5), number(&C::joint_margin)},
  };
}

/// The FSM: its dwell, liveness (yield, stall release) and hysteresis; the servo's state and lag.
std::vector<ControllerKey> fsmKeys() {
  using C = ControllerConfig;
  const KeySpec reference = choiceKey("occluder_reference", {"quadrant", "away-from-path"});
  return {
      {range("occlusion_min_dwell", 0, 60), number(&C::occlusion_min_dwell)},
      {choiceKey("occlusion_in_setup", {"on", "off"}), onOff(&C::occlusion_in_setup)},
      {choiceKey("stall_judged_on", {"command", "reference"}),
       [](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
         c.stall_judged_on =
             sc.choice(s, k) == "reference" ? C::StallJudgedOn::reference : C::StallJudgedOn::command;
       }},
      {choiceKey("servo_lag_compensation", {"on", "off"}), onOff(&C::servo_lag_compensation)},
      {choiceKey("servo_state", {"reference", "feedback"}),
       [](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
         c.servo_state = sc.choice(s, k) == "feedback" ? C::ServoState::feedback : C::ServoState::reference;
       }},
      {range("reference_tolerance", 1e-4, 3.2), number(&C::reference_tolerance)},
      {choiceKey("occlusion_yield", {"on", "off"}), onOff(&C::occlusion_yield)},
      {range("occlusion_max_s", 0.01, 3600), number(&C::occlusion_max_s)},
      {range("occlusion_progress_window", 0.01, 3600), number(&C::occlusion_progress_window)},
      {range("occlusion_progress_px", 0, 10000), number(&C::occlusion_progress_px)},
      {range("occlusion_yield_cooldown", 0, 3600), number(&C::occlusion_yield_cooldown)},
      {range("occlusion_arrival", 0, 1), number(&C::occlusion_arrival)},
      {range("setup_max_s", 0.01, 3600), number(&C::setup_max_s)},
      {range("stall_window", 0, 60), number(&C::stall_window)},
      {range("stall_release_time", 1e-3, 60), number(&C::stall_release_time)},
      {range("stall_release_recovery", 1e-3, 60), number(&C::stall_release_recovery)},
      {range("orientation_release_floor", 0, 1), number(&C::orientation_release_floor)},
      {range("release_camera_hold", 0, 1e6), number(&C::release_camera_hold)},
      {range("release_tool_view", 0, 1e6), number(&C::release_tool_view)},
      {range("release_tool_view_px", 0, 1000), number(&C::release_tool_view_px)},
      {choiceKey("stall_release_sliding", {"off", "on", "after-yield", "tangent"}),
       [](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
         const std::string v = sc.choice(s, k);
         c.stall_release_sliding = v == "on"            ? C::SlidingStall::judged
                                   : v == "after-yield" ? C::SlidingStall::after_yield
                                   : v == "tangent"     ? C::SlidingStall::tangent
                                                        : C::SlidingStall::excused;
       }},
      {range("occlusion_enter_margin", 0, 10000), number(&C::occlusion_enter_margin)},
      {range("occlusion_exit_clearance", 0, 10000), number(&C::occlusion_exit_clearance)},
      {range("occluder_area_exit_ratio", 0.01, 100), number(&C::occluder_area_exit_ratio)},
      {range("setup_return_margin", 0, 10000), number(&C::setup_return_margin)},
      {reference,
       [](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
         c.occluder_reference =
             sc.choice(s, k) == "quadrant" ? OccluderReference::quadrant : OccluderReference::away_from_path;
       }},
      {range("active_tolerance", 0, 1), number(&C::active_tolerance)},
  };
}

/// The occlusion constraint, the grasp zone, the tool arm's links, and 3D safety.
std::vector<ControllerKey> safetyKeys() {
  using C = ControllerConfig;
  using O = OcclusionConfig;
  return {
      {range("occlusion_braking_time", 1e-3, 10), occlusion(&O::t_b)},
      {range("occlusion_rate", 1e-3, 1000), occlusion(&O::delta)},
      {range("occlusion_position_bound", 0, 100), occlusion(&O::rho_p)},
      {range("occlusion_velocity_bound", 0, 10000), occlusion(&O::rho_v)},
      {range("occlusion_exit_rate", 0.01, 1000), occlusion(&O::exit_lambda)},
      {choiceKey("occlusion_cut_motion", {"fixed", "exact"}),
       [](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
         c.occlusion_config.exact_cut_motion = sc.choice(s, k) == "exact";
       }},
      {range("occlusion_prune_margin", 0, 10000), occlusion(&O::prune_margin)},
      {range("occlusion_side_rows", 0, 0.5), occlusion(&O::side_row_spacing)},
      {range("grasp_zone", 0, 1), number(&C::grasp_zone)},
      {range("grasp_zone_margin", 0, 1), number(&C::grasp_zone_margin)},
      {choiceKey("link_occluders", {"on", "off"}), onOff(&C::link_occluders)},
      {choiceKey("collision", {"on", "off"}), collisionOnOff(&CollisionConfig::enabled)},
      {range("collision_influence", 0.001, 1), collision(&CollisionConfig::influence)},
      {range("collision_security", 0, 0.5), collision(&CollisionConfig::security)},
      {range("collision_damping", 1e-4, 10), collision(&CollisionConfig::damping)},
      {range("collision_damping_offset", 0, 10), collision(&CollisionConfig::damping_offset)},
      {range("table_height", -10, 10), collision(&CollisionConfig::table_height)},
      {range("collision_image_release", 0, 1), collision(&CollisionConfig::image_release)},
      {range("collision_release_distance", 0.001, 1), collision(&CollisionConfig::release_distance)},
      {range("collision_release_recovery", 0, 60), collision(&CollisionConfig::release_recovery)},
      {choiceKey("collision_release_from", {"clearance", "distance"}),
       [](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
         c.collision_config.release_from_clearance = sc.choice(s, k) == "clearance";
       }},
      {range("collision_release_margin", 0, 0.5), collision(&CollisionConfig::release_margin)},
      {range("collision_arm_braking", 0, 100), collision(&CollisionConfig::arm_braking)},
      {range("collision_arm_reach_max", 0.001, 2), collision(&CollisionConfig::arm_reach_max)},
      {choiceKey("collision_slide_around", {"on", "off"}), collisionOnOff(&CollisionConfig::slide_around)},
      {range("collision_slide_keep", 0, 10), collision(&CollisionConfig::slide_keep)},
      {choiceKey("collision_slide_camera", {"on", "off"}), collisionOnOff(&CollisionConfig::slide_camera)},
      {choiceKey("collision_slide_blocking", {"most-blocked", "fastest"}),
       [](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
         c.collision_config.slide_fastest = sc.choice(s, k) == "fastest";
       }},
      {integerKey("collision_arm_pairs_from_link", 1, kArmDof),
       [](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
         c.collision_config.arm_pairs_from_link = static_cast<int>(sc.integer(s, k)) - 1;
       }},
      {integerKey("collision_body_pairs_from_link", 1, kArmDof),
       [](const SettingsSchema& sc, const Settings& s, const std::string& k, ControllerConfig& c) {
         c.collision_config.body_pairs_from_link = static_cast<int>(sc.integer(s, k)) - 1;
       }},
      {range("collision_camera_clearance", 0, 0.5), collision(&CollisionConfig::camera_clearance)},
      {range("collision_camera_object_clearance", 0, 0.5),
       collision(&CollisionConfig::camera_object_clearance)},
      {range("collision_self_security", 0, 0.5), collision(&CollisionConfig::self_security)},
  };
}

/// The controller's parameters (documented in data/controller/default.ini).
std::vector<ControllerKey> controllerKeys() {
  std::vector<ControllerKey> keys = taskKeys();
  for (const std::vector<ControllerKey>& more : {fsmKeys(), safetyKeys()})
    keys.insert(keys.end(), more.begin(), more.end());
  return keys;
}

}  // namespace

std::vector<KeySpec> controllerKeySpecs() {
  std::vector<KeySpec> keys = {
      choiceKey("controller.mode", {"qp-fsm", "qp-no-occlusion", "ibvs"}).mandatory(),
      choiceKey("controller.occlusion", {"robust", "nominal", "off"}).mandatory(),
      choiceKey("controller.solver", {"active-set", "ipopt", "vpquadprog"}).mandatory(),
  };
  for (ControllerKey& c : controllerKeys()) {
    c.spec.key = kPrefix + c.spec.key;
    keys.push_back(c.spec);
  }
  return keys;
}

void readControllerConfig(const Settings& s, const SettingsSchema& schema, ControllerConfig& config) {
  const std::string mode = schema.choice(s, "controller.mode");
  config.mode = mode == "qp-fsm" ? ControllerMode::qp_fsm
                : mode == "ibvs" ? ControllerMode::ibvs
                                 : ControllerMode::qp_no_occlusion;
  const std::string occlusion = schema.choice(s, "controller.occlusion");
  config.occlusion = occlusion == "robust"    ? OcclusionMode::robust
                     : occlusion == "nominal" ? OcclusionMode::nominal
                                              : OcclusionMode::off;
  config.solver = schema.choice(s, "controller.solver");
  // Preconditioned rows keep it from most crashes, not all: three or more dependent rows in general position
  // still reach ViSP 3.5's qrPivot heap overflow (docs/decisions.md). A controller that can take the
  // process down is refused; `clearview bench qp` still compares it.
  if (config.solver == "vpquadprog")
    throw SettingsError(
        s.where("controller.solver") +
        ": vpquadprog is refused for a control loop: ViSP 3.5's vpQuadProg can crash the process "
        "on linearly dependent constraint rows (vpMatrix::qrPivot heap overflow); use active-set "
        "or ipopt (clearview bench qp compares all three)");
  for (const ControllerKey& c : controllerKeys()) {
    const std::string key = kPrefix + c.spec.key;
    if (s.has(key)) c.set(schema, s, key, config);
  }

  {  // pruning keeps F_r > 0 on the pruned edges only with a margin of at least 2 rho_p (OcclusionConstraint)
    const OcclusionConfig& oc = config.occlusion_config;
    if (oc.prune_margin > 0 && oc.prune_margin < 2 * oc.rho_p)
      throw SettingsError(
          s.where("controller.occlusion_prune_margin") + ": must be 0 (no pruning) or at least " +
          "2 x controller.occlusion_position_bound = " + std::to_string(2 * oc.rho_p) + " px");
  }
  if (!(config.roll_defined_beyond > config.roll_undefined_within))
    throw SettingsError(s.where("controller.roll_defined_beyond") + ": " +
                        formatNumber(config.roll_defined_beyond) +
                        " rad must be more than controller.roll_undefined_within (" +
                        formatNumber(config.roll_undefined_within) + " rad)");
  {  // a pair's security distance must lie inside its influence distance, or the damper has no room
    const CollisionConfig& cc = config.collision_config;
    for (const auto& [key, value] : {std::pair<const char*, double>{"collision_security", cc.security},
                                     {"collision_camera_clearance", cc.camera_clearance},
                                     {"collision_camera_object_clearance", cc.camera_object_clearance},
                                     {"collision_self_security", cc.self_security}})
      if (!(value < cc.influence))
        throw SettingsError(s.where(std::string("controller.") + key) + ": " + formatNumber(value) +
                            " m must be less than controller.collision_influence (" +
                            formatNumber(cc.influence) + " m)");
  }
  if (config.grasp_zone_margin > config.grasp_zone)
    throw SettingsError(s.where("controller.grasp_zone_margin") + ": " +
                        formatNumber(config.grasp_zone_margin) + " m is more than controller.grasp_zone (" +
                        formatNumber(config.grasp_zone) + " m): the gripper could never come over the goal");
}

std::string unsafeReason(const ControllerConfig& controller) {
  if (controller.mode == ControllerMode::ibvs)
    return "controller.mode = ibvs: the IBVS baseline has no constraints at all (no joint limits, no field "
           "of view, no occlusion, no collision)";
  if (!controller.collision_config.enabled)
    return "controller.collision = off: nothing keeps the arms apart, off the table and off the objects";
  return {};
}

}  // namespace clearview
