#include "app/run_summary.h"

#include <nlohmann/json.hpp>

#include <fstream>
#include <stdexcept>

namespace clearview::app {
namespace {

nlohmann::json finiteOrNull(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json textOrNull(const std::string& v) {
  return v.empty() ? nlohmann::json(nullptr) : nlohmann::json(v);
}

/// The simulated world's ground truth (RunRecorder): what was hidden, touched, out of view, reached.
void writeFigures(const TruthFigures& s, nlohmann::json& j) {
  j["occluded_ticks"] = s.occluded_ticks;
  j["occluded_ticks_by_object"] = s.occluded_ticks_by_object;
  j["camera_link_contact_ticks"] = s.camera_link_contact_ticks;
  j["max_camera_speed_mps"] = s.max_camera_speed_mps;
  j["max_camera_speed_at_s"] = s.max_camera_speed_at_s;
  j["min_arm_distance_m"] = finiteOrNull(s.min_arm_distance_m);
  j["min_object_distance_m"] = finiteOrNull(s.min_object_distance_m);
  j["min_self_distance_m"] = finiteOrNull(s.min_self_distance_m);
  j["table_height_error_m"] = s.table_height_error_m;
  j["collision_ticks"] = s.collision_ticks;
  j["collision_ticks_by_pair"] = s.collision_ticks_by_pair;
  j["sliding_ticks"] = s.sliding_ticks;
  j["sliding_ticks_by_pair"] = s.sliding_ticks_by_pair;
  j["fov_exit_ticks"] = s.fov_exit_ticks;
  j["fov_exit_ticks_start"] = s.fov_exit_ticks_start;
  j["min_occlusion_margin_px"] = finiteOrNull(s.min_occlusion_margin_px);
  j["goal_reached"] = s.goal_reached;
  j["time_to_goal_s"] = s.goal_reached ? nlohmann::json(s.time_to_goal_s) : nlohmann::json(nullptr);
}

/// The controller's and the operator's figures: states, stalls, ripple, tracking, failures, solve times.
void writeFigures(const ControlFigures& s, nlohmann::json& j) {
  j["states"] = s.states;
  j["final_state"] = s.final_state;
  j["occlusion_yields"] = s.occlusion_yields;
  j["longest_stall_s"] = s.longest_stall_s;
  j["longest_stall_start_s"] =
      s.longest_stall_start_s >= 0 ? nlohmann::json(s.longest_stall_start_s) : nlohmann::json(nullptr);
  j["stall_time_s"] = s.stall_time_s;
  j["time_in_state_s"] = s.time_in_state_s;
  j["tool_velocity_ripple"] = s.tool_velocity_ripple;
  j["master_velocity_ripple"] = s.master_velocity_ripple;
  j["master_tracking_rms"] = s.master_tracking_rms;
  j["qp_failures"] = s.qp_failures;
  j["qp_failures_by_cause"] = s.qp_failures_by_cause;
  j["qp_relaxed_rows"] = s.qp_relaxed_rows;
  j["inside_events"] = s.inside_events;
  j["solve_us"] = {{"p50", s.solve_p50_us}, {"p99", s.solve_p99_us}, {"max", s.solve_max_us}};
  j["hold_ticks"] = s.hold_ticks;
}

nlohmann::json visionJson(const VisionFigures& s) {
  return {{"source", s.source},
          {"frames", s.frames},
          {"goal_seen_frames", s.goal_seen_frames},
          {"occluder_seen_frames", s.occluder_seen_frames},
          {"goal_detectable_frames", s.goal_detectable_frames},
          {"goal_found_when_detectable", s.goal_found_when_detectable},
          {"occluder_detectable_frames", s.occluder_detectable_frames},
          {"occluder_found_when_detectable", s.occluder_found_when_detectable},
          {"goal_lost_ticks", s.goal_lost_ticks},
          {"occluder_lost_ticks", s.occluder_lost_ticks},
          {"goal_error_px", {{"p50", s.goal_error_px_p50}, {"max", s.goal_error_px_max}}},
          {"object_position_error_m",
           {{"p50", s.object_position_error_m_p50}, {"max", s.object_position_error_m_max}}},
          {"tracker_ms", {{"p50", s.tracker_ms_p50}, {"p99", s.tracker_ms_p99}}},
          {"render_ms_p50", s.render_ms_p50}};
}

/// The run itself: what ran, how long, how it ended, the robot's link and the master.
void writeFigures(const RunFigures& s, nlohmann::json& j) {
  j["scenario"] = s.scenario;
  j["ticks"] = s.ticks;
  j["sim_time_s"] = s.sim_time_s;
  j["wall_time_s"] = s.wall_time_s;
  j["joint_limit_violations"] = s.joint_limit_violations;
  j["unsafe"] = s.unsafe;
  j["real_time_factor"] = s.wall_time_s > 0 ? s.sim_time_s / s.wall_time_s : 0.0;
  j["interrupted"] = s.interrupted;
  j["robot"] = s.robot;
  j["estop"] = s.estop;
  j["output_dropped_ticks"] = s.output_dropped_ticks;
  j["robot_fault"] = textOrNull(s.robot_fault);
  j["final_joint_speed"] = s.final_joint_speed;
  j["failure"] = textOrNull(s.failure);
  if (!s.link.empty()) j["link"] = s.link;
  j["master"] = s.master;
  j["master_fault"] = textOrNull(s.master_fault);
  if (!s.master_counters.empty()) {
    nlohmann::json counters = nlohmann::json::object();
    for (const auto& [name, value] : s.master_counters)
      counters[name] = value;
    j["master_counters"] = counters;
  }
  j["controller"] = {{"mode", s.controller_mode}, {"occlusion", s.occlusion_mode}, {"solver", s.solver}};
}

/// Reads summary.json's keys and says which one it was at when one is missing or of the wrong type. A null
/// number is one writeSummary had no value for: the field's "none" (infinite, or -1 for times).
struct SummaryReader {
  const nlohmann::json& j;
  std::string at;

  double number(const nlohmann::json& o, const char* key, double none) {
    at = key;
    const nlohmann::json& v = o.at(key);
    return v.is_null() ? none : v.get<double>();
  }
  std::string text(const nlohmann::json& o, const char* key) {
    at = key;
    const nlohmann::json& v = o.at(key);
    return v.is_null() ? std::string() : v.get<std::string>();
  }
  template <class T>
  void get(const char* key, T& field) {
    at = key;
    j.at(key).get_to(field);
  }
};

void readFigures(SummaryReader& r, TruthFigures& s) {
  r.get("occluded_ticks", s.occluded_ticks);
  r.get("occluded_ticks_by_object", s.occluded_ticks_by_object);
  r.get("camera_link_contact_ticks", s.camera_link_contact_ticks);
  r.get("max_camera_speed_mps", s.max_camera_speed_mps);
  r.get("max_camera_speed_at_s", s.max_camera_speed_at_s);
  s.min_arm_distance_m = r.number(r.j, "min_arm_distance_m", INFINITY);
  s.min_object_distance_m = r.number(r.j, "min_object_distance_m", INFINITY);
  s.min_self_distance_m = r.number(r.j, "min_self_distance_m", INFINITY);
  s.table_height_error_m = r.number(r.j, "table_height_error_m", 0.0);
  r.get("collision_ticks", s.collision_ticks);
  r.get("collision_ticks_by_pair", s.collision_ticks_by_pair);
  r.get("sliding_ticks", s.sliding_ticks);
  r.get("sliding_ticks_by_pair", s.sliding_ticks_by_pair);
  r.get("fov_exit_ticks", s.fov_exit_ticks);
  r.get("fov_exit_ticks_start", s.fov_exit_ticks_start);
  s.min_occlusion_margin_px = r.number(r.j, "min_occlusion_margin_px", INFINITY);
  r.get("goal_reached", s.goal_reached);
  s.time_to_goal_s = r.number(r.j, "time_to_goal_s", -1);
}

void readFigures(SummaryReader& r, ControlFigures& s) {
  r.get("states", s.states);
  r.get("final_state", s.final_state);
  r.get("occlusion_yields", s.occlusion_yields);
  r.get("longest_stall_s", s.longest_stall_s);
  s.longest_stall_start_s = r.number(r.j, "longest_stall_start_s", -1);
  r.get("stall_time_s", s.stall_time_s);
  r.get("time_in_state_s", s.time_in_state_s);
  r.get("tool_velocity_ripple", s.tool_velocity_ripple);
  r.get("master_velocity_ripple", s.master_velocity_ripple);
  r.get("master_tracking_rms", s.master_tracking_rms);
  r.get("qp_failures", s.qp_failures);
  r.get("qp_failures_by_cause", s.qp_failures_by_cause);
  r.get("qp_relaxed_rows", s.qp_relaxed_rows);
  r.get("inside_events", s.inside_events);
  r.at = "solve_us";
  const nlohmann::json& solve = r.j.at("solve_us");
  s.solve_p50_us = solve.at("p50").get<double>();
  s.solve_p99_us = solve.at("p99").get<double>();
  s.solve_max_us = solve.at("max").get<double>();
  r.get("hold_ticks", s.hold_ticks);
}

void readFigures(SummaryReader& r, VisionFigures& s) {
  r.at = "vision";
  const nlohmann::json& v = r.j.at("vision");
  s.source = r.text(v, "source");
  v.at("frames").get_to(s.frames);
  v.at("goal_seen_frames").get_to(s.goal_seen_frames);
  v.at("occluder_seen_frames").get_to(s.occluder_seen_frames);
  v.at("goal_detectable_frames").get_to(s.goal_detectable_frames);
  v.at("goal_found_when_detectable").get_to(s.goal_found_when_detectable);
  v.at("occluder_detectable_frames").get_to(s.occluder_detectable_frames);
  v.at("occluder_found_when_detectable").get_to(s.occluder_found_when_detectable);
  v.at("goal_lost_ticks").get_to(s.goal_lost_ticks);
  v.at("occluder_lost_ticks").get_to(s.occluder_lost_ticks);
  s.goal_error_px_p50 = v.at("goal_error_px").at("p50").get<double>();
  s.goal_error_px_max = v.at("goal_error_px").at("max").get<double>();
  s.object_position_error_m_p50 = v.at("object_position_error_m").at("p50").get<double>();
  s.object_position_error_m_max = v.at("object_position_error_m").at("max").get<double>();
  s.tracker_ms_p50 = v.at("tracker_ms").at("p50").get<double>();
  s.tracker_ms_p99 = v.at("tracker_ms").at("p99").get<double>();
  s.render_ms_p50 = v.at("render_ms_p50").get<double>();
}

void readFigures(SummaryReader& r, RunFigures& s) {
  r.get("scenario", s.scenario);
  r.get("ticks", s.ticks);
  r.get("sim_time_s", s.sim_time_s);
  r.get("wall_time_s", s.wall_time_s);
  r.get("unsafe", s.unsafe);
  r.get("joint_limit_violations", s.joint_limit_violations);
  r.get("interrupted", s.interrupted);
  r.get("robot", s.robot);
  r.get("estop", s.estop);
  r.get("output_dropped_ticks", s.output_dropped_ticks);
  s.robot_fault = r.text(r.j, "robot_fault");
  r.get("final_joint_speed", s.final_joint_speed);
  s.failure = r.text(r.j, "failure");
  if (r.j.contains("link")) r.get("link", s.link);
  r.get("master", s.master);
  s.master_fault = r.text(r.j, "master_fault");
  if (r.j.contains("master_counters")) {
    r.at = "master_counters";
    for (const auto& [name, value] : r.j.at("master_counters").items())
      s.master_counters.emplace_back(name, value.get<double>());
  }
  r.at = "controller";
  const nlohmann::json& c = r.j.at("controller");
  s.controller_mode = r.text(c, "mode");
  s.occlusion_mode = r.text(c, "occlusion");
  s.solver = r.text(c, "solver");
}

}  // namespace

void writeSummary(const RunSummary& s, const std::string& file) {
  nlohmann::json j;
  writeFigures(s.run, j);
  // RunSummary::success(): reached, never hidden, untouched, within limits (a real robot's run: unknown)
  j["success"] = s.truth ? nlohmann::json(s.success()) : nlohmann::json(nullptr);
  if (s.truth) writeFigures(*s.truth, j);
  writeFigures(s.control, j);
  j["vision"] = visionJson(s.vision);
  for (const auto& [key, text] : s.sections)
    j[key] = nlohmann::json::parse(text);
  std::ofstream out(file);
  out << j.dump(2) << "\n";
  out.close();
  if (!out) throw std::runtime_error(file + ": the summary could not be written");
}

RunSummary readSummary(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file + ": cannot open the run's summary");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file + ": not a summary (" + std::string(e.what()) + ")");
  }
  SummaryReader r{j, {}};
  try {
    RunSummary s;
    readFigures(r, s.run);
    if (j.contains("occluded_ticks")) readFigures(r, s.truth.emplace());  // a simulated robot's run
    readFigures(r, s.control);
    readFigures(r, s.vision);
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file + ": key '" + r.at + "': " + e.what());
  }
}

}  // namespace clearview::app
