#include "app/sweep.h"

#include "app/output_files.h"
#include "core/number_parsing.h"
#include "core/settings.h"
#include "core/statistics.h"
#include "robots/dual_arm_model.h"
#include "servo/collision_constraint.h"
#include "servo/collision_geometry.h"
#include "teleop/scripted_master.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

double parseBound(const std::string& spec, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v))
    throw SettingsError("--vary '" + spec + "': '" + text + "' is not a number");
  return v;
}

long visits(const RunSummary& s, const char* state) {
  return std::count(s.control.states.begin(), s.control.states.end(), std::string(state));
}

long transitions(const RunSummary& s) {
  return s.control.states.empty() ? 0 : static_cast<long>(s.control.states.size()) - 1;
}

std::string causes(const RunSummary& s) {
  std::string out;
  for (const auto& [cause, n] : s.control.qp_failures_by_cause)
    out += (out.empty() ? "" : ";") + cause + ":" + std::to_string(n);
  return out;
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char ch : s)
    out += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return out + "\"";
}

}  // namespace

std::string SweepVariation::label() const {
  std::string l = key;
  if (component >= 0) l += std::string(".") + "xyz"[component];
  if (op == Op::add) l += "+";
  if (op == Op::scale) l += "*";
  return l;
}

SweepVariation parseVariation(const std::string& spec) {
  SweepVariation v;
  v.spec = spec;
  const size_t eq = spec.find('=');
  if (eq == std::string::npos || eq == 0)
    throw SettingsError("--vary '" + spec + "': expected KEY=LO:HI, KEY+=LO:HI or KEY*=LO:HI");
  std::string key = spec.substr(0, eq);
  const std::string range = spec.substr(eq + 1);
  if (key.back() == '+' || key.back() == '*') {
    v.op = key.back() == '+' ? SweepVariation::Op::add : SweepVariation::Op::scale;
    key.pop_back();
  }
  const size_t colon = range.find(':');
  if (colon == std::string::npos)
    throw SettingsError("--vary '" + spec + "': the range '" + range + "' is not LO:HI");
  v.lo = parseBound(spec, range.substr(0, colon));
  v.hi = parseBound(spec, range.substr(colon + 1));
  if (v.lo > v.hi)
    throw SettingsError("--vary '" + spec + "': LO " + formatNumber(v.lo) + " is above HI " +
                        formatNumber(v.hi));
  if (key.size() > 2 && key[key.size() - 2] == '.' &&
      std::string("xyz").find(key.back()) != std::string::npos) {
    v.component = static_cast<int>(std::string("xyz").find(key.back()));
    key.resize(key.size() - 2);
  }
  if (key.empty()) throw SettingsError("--vary '" + spec + "': no key");
  v.key = key;
  return v;
}

namespace {

using Rng = std::mt19937_64;

/// --vary extra_boxes=LO:HI: that many boxes more, each on the table where it stands clear of the others
/// (their overrides into extra_boxes, after the others').
void drawExtraBoxes(const SweepVariation& v, const Settings& base, Rng& rng, SweepCase& c,
                    std::vector<std::string>& extra_boxes) {
  const int lo = static_cast<int>(std::ceil(v.lo)), hi = static_cast<int>(std::floor(v.hi));
  if (lo < 0 || hi < lo || hi > kMaxOccluders)
    throw SettingsError("--vary '" + v.spec + "': the count must be whole numbers in [0, " +
                        std::to_string(kMaxOccluders) + "]");
  const int n = std::uniform_int_distribution<int>(lo, hi)(rng);
  c.drawn.push_back(n);
  // The first free sections: occluder2, occluder3, ... (the scene's own boxes keep theirs).
  int k = 2, made = 0;
  auto u = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  using R = ExtraBoxRanges;
  // Footprints (x, y, half sides) already on the table: the goal and the scene's boxes, then the new
  // ones. A new box is redrawn (up to kTries times) while it would stand within kGap of one of them:
  // boxes are solid, and a case is not thrown away for a draw the table would not allow.
  std::vector<Eigen::Vector4d> footprints;
  auto addFootprint = [&](const std::string& b) {
    if (!base.has(b + ".position") || !base.has(b + ".size")) return;
    const std::vector<double> p = base.numberList(b + ".position"), sz = base.numberList(b + ".size");
    if (p.size() == 3 && sz.size() == 3) footprints.emplace_back(p[0], p[1], 0.5 * sz[0], 0.5 * sz[1]);
  };
  addFootprint("goal");
  addFootprint("occluder");
  constexpr int kTries = 50;
  constexpr double kGap = 0.01;  // m
  for (; made < n; ++k) {
    const std::string box = "occluder" + std::to_string(k);
    if (k > kMaxOccluders)
      throw SettingsError("--vary '" + v.spec + "': " + c.scenario_file +
                          " leaves too few box sections free");
    if (base.has(box + ".position")) {
      addFootprint(box);
      continue;
    }
    double x = 0, y = 0, sx = 0, sy = 0, h = 0;
    for (int attempt = 0; attempt < kTries; ++attempt) {
      x = u(R::x_lo, R::x_hi);
      y = u(R::y_lo, R::y_hi);
      sx = u(R::side_lo, R::side_hi);
      sy = u(R::side_lo, R::side_hi);
      h = u(R::height_lo, R::height_hi);
      bool clear = true;
      for (const Eigen::Vector4d& f : footprints)
        clear = clear && (std::abs(x - f[0]) >= 0.5 * sx + f[2] + kGap ||
                          std::abs(y - f[1]) >= 0.5 * sy + f[3] + kGap);
      if (clear) break;
    }
    footprints.emplace_back(x, y, 0.5 * sx, 0.5 * sy);
    c.extra_boxes.push_back(box);
    extra_boxes.push_back(box + ".position=" + formatNumber(x) + " " + formatNumber(y) + " " +
                          formatNumber(0.5 * h));
    extra_boxes.push_back(box + ".size=" + formatNumber(sx) + " " + formatNumber(sy) + " " + formatNumber(h));
    ++made;
  }
}

/// --vary BOX.height: the box's size.z, its bottom kept where it is (a box standing on the table stays on
/// it).
void drawHeight(const SweepVariation& v, const std::string& height, const Settings& base, Rng& rng,
                SweepCase& c, std::map<std::string, std::vector<double>>& values) {
  const std::string box = v.key.substr(0, v.key.size() - height.size());
  for (const char* part : {".size", ".position"}) {
    if (!base.has(box + part))
      throw SettingsError("--vary '" + v.spec + "': " + c.scenario_file + " has no key '" + box + part + "'");
    if (!values.count(box + part)) values[box + part] = base.numberList(box + part);
  }
  std::vector<double>&size = values[box + ".size"], &position = values[box + ".position"];
  if (size.size() != 3 || position.size() != 3 || v.component >= 0)
    throw SettingsError("--vary '" + v.spec + "': " + box + ".size and .position must be three numbers");
  const double r = std::uniform_real_distribution<double>(v.lo, v.hi)(rng);
  c.drawn.push_back(r);
  const double bottom = position[2] - 0.5 * size[2];
  size[2] = v.op == SweepVariation::Op::set ? r : v.op == SweepVariation::Op::add ? size[2] + r : size[2] * r;
  position[2] = bottom + 0.5 * size[2];
}

/// --vary KEY: a number, or a component of three, set, moved or scaled.
void drawValue(const SweepVariation& v, const Settings& base, Rng& rng, SweepCase& c,
               std::map<std::string, std::vector<double>>& values) {
  if (!base.has(v.key))
    throw SettingsError("--vary '" + v.spec + "': " + c.scenario_file + " has no key '" + v.key + "'");
  if (!values.count(v.key)) values[v.key] = base.numberList(v.key);
  std::vector<double>& value = values[v.key];
  if (v.component >= 0 && value.size() != 3)
    throw SettingsError("--vary '" + v.spec + "': " + base.where(v.key) + " is not three numbers");
  if (v.component < 0 && value.size() != 1 && v.op != SweepVariation::Op::scale)
    throw SettingsError("--vary '" + v.spec + "': " + base.where(v.key) +
                        " has several numbers: name a component (.x, .y, .z) or scale it (*=)");
  const double r = std::uniform_real_distribution<double>(v.lo, v.hi)(rng);
  c.drawn.push_back(r);
  for (size_t i = 0; i < value.size(); ++i) {
    if (v.component >= 0 && static_cast<int>(i) != v.component) continue;
    value[i] = v.op == SweepVariation::Op::set   ? r
               : v.op == SweepVariation::Op::add ? value[i] + r
                                                 : value[i] * r;
  }
}

}  // namespace

SweepCase makeSweepCase(int index, const std::vector<std::string>& scenarios,
                        const std::vector<SweepVariation>& variations, unsigned long seed,
                        const std::vector<std::string>& sets) {
  SweepCase c;
  c.index = index;
  c.scenario_file = scenarios.at(index % scenarios.size());
  c.overrides = sets;
  const Settings base = scenarioSettings(c.scenario_file, sets);
  std::seed_seq seq{static_cast<unsigned long>(seed), static_cast<unsigned long>(index)};
  std::mt19937_64 rng(seq);
  // Later variations of the same key build on earlier ones (e.g. .x then .y of one position).
  std::map<std::string, std::vector<double>> values;
  bool seed_varied = false;
  std::vector<std::string> extra_boxes;  ///< overrides of the boxes extra_boxes adds, after the others
  for (const SweepVariation& v : variations) {
    if (v.key == "extra_boxes") {
      drawExtraBoxes(v, base, rng, c, extra_boxes);
      continue;
    }
    const std::string height = ".height";
    if (v.key.size() > height.size() &&
        v.key.compare(v.key.size() - height.size(), height.size(), height) == 0) {
      drawHeight(v, height, base, rng, c, values);
      continue;
    }
    drawValue(v, base, rng, c, values);
    if (v.key == "seed") seed_varied = true;
  }
  for (const auto& [key, value] : values) {
    std::string text;
    for (double x : value)
      text += (text.empty() ? "" : " ") + formatNumber(key == "seed" ? std::round(x) : x);
    c.overrides.push_back(key + "=" + text);
  }
  c.overrides.insert(c.overrides.end(), extra_boxes.begin(), extra_boxes.end());
  if (!seed_varied)
    c.overrides.push_back("seed=" + std::to_string(std::uniform_int_distribution<unsigned>(1, 999999)(rng)));
  return c;
}

namespace {

/// The hand (the tool arm's capsules carried by its last link: gripper and fingers) moved rigidly, at its
/// start orientation (master tracking holds it), so that the TCP is at p: its smallest clearance from any
/// box at time t, less the collision constraint's d_s (negative: the constraint holds the hand off there).
double handClearance(const Scenario& sc, const std::vector<PlacedCapsule>& capsules,
                     const Eigen::Vector3d& tcp, const Eigen::Vector3d& p, double t, std::string* nearest) {
  double worst = INFINITY;
  for (const SimBox& box : sc.occluders) {
    const std::vector<Eigen::Vector3d> v = box.verticesAt(t);
    for (const PlacedCapsule& c : capsules) {
      if (c.role != ArmRole::tool || c.onBody() || c.link != kArmDof - 1) continue;
      const Eigen::Vector3d axis[2] = {c.a + (p - tcp), c.b + (p - tcp)};
      const double d = convexDistance(axis, 2, v.data(), static_cast<int>(v.size())).distance - c.radius -
                       sc.controller.collision_config.security;
      if (d < worst) {
        worst = d;
        if (nearest) *nearest = box.name;
      }
    }
  }
  return worst;
}

/// m: the hand's orientation is the start's here, not the one the run holds there (it turns a little on the
/// way); only a hand this far inside d_s is judged out of reach.
constexpr double kHandSlack = 0.005;

/// Where the operator's hand cannot go (the collision constraint on, as by default): the goal, when no TCP
/// position above its top centre within the goal's tolerance keeps the hand d_s clear of every box (a box
/// standing closer to the goal than the gripper's radius and d_s: no run can reach it untouched); and an
/// intermediate waypoint the operator never gives up (operator.give_up_s unset), when the hand cannot come
/// within the operator's reach tolerance of it. Checked with the boxes where they start and where they stop.
/// The links above the hand depend on the arm's posture and are judged by the runs themselves.

std::string handCannotReach(const Scenario& sc, const std::vector<PlacedCapsule>& capsules,
                            const Eigen::Vector3d& tcp) {
  if (!sc.controller.collision_config.enabled || sc.waypoints.empty()) return "";
  double last_motion = 0.0;
  for (const SimBox& box : sc.occluders)
    last_motion = std::max(last_motion, box.move_stop);
  std::string nearest;
  for (double t : {0.0, last_motion}) {
    const Eigen::Vector3d top = sc.goal.topCentreAt(t);
    constexpr int kSteps = 10;
    double best = -INFINITY;
    std::string at_best;
    for (int k = 0; k <= kSteps; ++k) {
      const Eigen::Vector3d p = top + Eigen::Vector3d(0, 0, sc.goal_tolerance * k / kSteps);
      std::string who;
      const double d = handClearance(sc, capsules, tcp, p, t, &who);
      if (d > best) {
        best = d;
        at_best = who;
      }
    }
    if (best < -kHandSlack) return "the hand cannot reach the goal clear of " + at_best;
    if (std::isfinite(sc.operator_give_up_s)) continue;
    const double reach_tolerance = ScriptedMaster::Config().reach_tolerance;
    for (size_t i = 0; i + 1 < sc.waypoints.size(); ++i)
      if (handClearance(sc, capsules, tcp, sc.waypoints[i], t, &nearest) < -reach_tolerance - kHandSlack)
        return "the hand cannot reach waypoint " + std::to_string(i + 1) + " clear of " + nearest;
  }
  return "";
}

}  // namespace

std::string physicallyImpossible(const Scenario& sc, double clearance, OperatorPath path_rule,
                                 const std::map<std::string, double>& own_clearance) {
  auto clearanceOf = [&](const SimBox& box) {
    const auto it = own_clearance.find(box.name);
    return it == own_clearance.end() ? clearance : std::max(clearance, it->second);
  };
  DualArmModel model = loadRobotModel(sc);
  model.update(sc.q0, JointVector::Zero());
  const Eigen::Vector3d tcp = model.bMtcp(ArmRole::tool).translation(), cam = model.bMc().translation();
  // "the occluder" alone, then by section: "occluder2", ...
  auto label = [&](size_t k) { return k == 0 ? std::string("the occluder") : sc.occluders[k].name; };
  for (const SimBox& occluder : sc.occluders)
    if (occluder.blocks(cam, tcp, 0.0) || occluder.blocks(cam, sc.goal.topCentreAt(0.0), 0.0))
      return "hidden at the start";
  // The robot's body in a box at the start (a box drawn where an arm stands): no run can start untouched.
  std::vector<PlacedCapsule> capsules;
  placeRobotCapsules(model, capsules);
  for (const SimBox& occluder : sc.occluders) {
    const std::vector<Eigen::Vector3d> v = occluder.verticesAt(0.0);
    for (const PlacedCapsule& c : capsules) {
      const Eigen::Vector3d axis[2] = {c.a, c.b};
      if (convexDistance(axis, 2, v.data(), static_cast<int>(v.size())).distance < c.radius)
        return capsuleName(model, c) + " inside " + occluder.name + " at the start";
    }
  }
  std::vector<Eigen::Vector3d> path{tcp};
  path.insert(path.end(), sc.waypoints.begin(), sc.waypoints.end());
  bool crosses = false;
  for (size_t k = 0; k < sc.occluders.size(); ++k)
    for (double t : {0.0, sc.occluders[k].move_stop})
      for (size_t i = 0; i + 1 < path.size(); ++i)
        if (sc.occluders[k].passesWithin(path[i], path[i + 1], t, clearanceOf(sc.occluders[k]))) {
          if (path_rule == OperatorPath::clear) return "operator path through " + label(k);
          crosses = true;
        }
  if (path_rule == OperatorPath::crossing && !crosses) return "operator path clear of every object";
  if (const std::string hand = handCannotReach(sc, capsules, tcp); !hand.empty()) return hand;
  const double step = 0.02;  // s: the boxes move a few cm/s, well under the clearance in one step
  double last_motion = 0.0;
  for (const SimBox& occluder : sc.occluders)
    last_motion = std::max(last_motion, occluder.move_stop);
  for (double t = 0.0; t <= sc.duration + 1e-9; t += step) {
    for (size_t k = 0; k < sc.occluders.size(); ++k) {
      if (sc.occluders[k].overlaps(sc.goal, t, clearanceOf(sc.occluders[k])))
        return (k == 0 ? std::string("occluder") : sc.occluders[k].name) + " through the goal";
      for (size_t j = k + 1; j < sc.occluders.size(); ++j)
        if (sc.occluders[k].overlaps(sc.occluders[j], t, 0.0))
          return sc.occluders[k].name + " through " + sc.occluders[j].name;
    }
    if (t > last_motion) break;
  }
  return "";
}

std::string caseImpossible(const SweepCase& c, const SweepValidity& rules) {
  std::map<std::string, double> own;
  if (rules.extra_clearance > rules.clearance)
    for (const std::string& box : c.extra_boxes)
      own[box] = rules.extra_clearance;
  return physicallyImpossible(loadScenario(c.scenario_file, c.overrides), rules.clearance, rules.path, own);
}

bool sweepSuccess(const RunSummary& s) {
  return s.success();
}

std::string reproduceCommand(const SweepCase& c, const std::string& mode) {
  std::string cmd = "clearview sim --headless --scenario " + c.scenario_file;
  for (const std::string& o : c.overrides) {
    const bool space = o.find(' ') != std::string::npos;
    cmd += " --set " + (space ? "'" + o + "'" : o);
  }
  return cmd + " --set controller.mode=" + mode;
}

namespace {

/// The run's time to the goal over the same case's qp-no-occlusion time (issue 28), NaN when either did not
/// reach the goal or the sweep did not run that mode.
double timeToGoalRatio(const SweepRun& r,
                       const std::map<std::pair<int, std::string>, const SweepRun*>& by_case) {
  const auto it = by_case.find({r.case_index, "qp-no-occlusion"});
  if (it == by_case.end() || !it->second->done || !r.done) return NAN;
  const RunSummary &s = r.summary, &base = it->second->summary;
  if (!s.truth->goal_reached || !base.truth->goal_reached || !(base.truth->time_to_goal_s > 0)) return NAN;
  return s.truth->time_to_goal_s / base.truth->time_to_goal_s;
}

std::map<std::pair<int, std::string>, const SweepRun*> runsByCase(const std::vector<SweepRun>& runs) {
  std::map<std::pair<int, std::string>, const SweepRun*> by_case;
  for (const SweepRun& r : runs)
    by_case[{r.case_index, r.mode}] = &r;
  return by_case;
}

/// sweep.csv: a row per case and mode, with the drawn values and the run's figures.
void writeSweepCsv(const std::string& dir, const std::vector<SweepCase>& cases,
                   const std::vector<SweepVariation>& variations, const std::vector<std::string>& modes,
                   const std::vector<SweepRun>& runs) {
  const std::string csv_file = (fs::path(dir) / "sweep.csv").string();
  std::ofstream csv(csv_file);
  csv << "case,scenario,mode,valid,invalid_reason";
  for (const SweepVariation& v : variations)
    csv << "," << v.label();
  csv << ",done,success,goal_reached,time_to_goal_s,occluded_ticks,fov_exit_ticks,fov_exit_ticks_start,"
         "qp_failures,qp_failures_by_cause,transitions,o_visits,states,inside_events,min_occlusion_margin_px,"
         "joint_limit_violations,collision_ticks,camera_link_contact_ticks,sliding_ticks,min_arm_distance_m,"
         "min_object_distance_m,max_camera_speed_mps,"
         "longest_stall_s,final_state,time_in_o_s,time_to_goal_ratio,tool_velocity_ripple,wall_time_s,"
         "command\n";
  const auto by_case = runsByCase(runs);
  for (const SweepCase& c : cases)
    for (const std::string& mode : modes) {
      csv << c.index << "," << fs::path(c.scenario_file).stem().string() << "," << mode << ","
          << (c.invalid.empty() ? 1 : 0) << "," << quoted(c.invalid);
      for (double d : c.drawn)
        csv << "," << formatNumber(d);
      const auto it = by_case.find({c.index, mode});
      if (it == by_case.end() || !it->second->done) {
        csv << ",0,,,,,,,,,,,,,,,,,,,,,,,,,,," << quoted(reproduceCommand(c, mode)) << "\n";
        continue;
      }
      const RunSummary& s = it->second->summary;
      const double ratio = timeToGoalRatio(*it->second, by_case);
      std::string states;
      for (const std::string& st : s.control.states)
        states += st;
      csv << ",1," << (sweepSuccess(s) ? 1 : 0) << "," << (s.truth->goal_reached ? 1 : 0) << ","
          << (s.truth->goal_reached ? formatNumber(s.truth->time_to_goal_s) : "") << ","
          << s.truth->occluded_ticks << "," << s.truth->fov_exit_ticks << "," << s.truth->fov_exit_ticks_start
          << "," << s.control.qp_failures << "," << quoted(causes(s)) << "," << transitions(s) << ","
          << visits(s, "O") << "," << states << "," << s.control.inside_events << ","
          << (std::isfinite(s.truth->min_occlusion_margin_px) ? formatNumber(s.truth->min_occlusion_margin_px)
                                                              : "")
          << "," << s.run.joint_limit_violations << "," << s.truth->collision_ticks << ","
          << s.truth->camera_link_contact_ticks << "," << s.truth->sliding_ticks << ","
          << (std::isfinite(s.truth->min_arm_distance_m) ? formatNumber(s.truth->min_arm_distance_m) : "")
          << ","
          << (std::isfinite(s.truth->min_object_distance_m) ? formatNumber(s.truth->min_object_distance_m)
                                                            : "")
          << "," << formatNumber(s.truth->max_camera_speed_mps) << ","
          << formatNumber(s.control.longest_stall_s) << "," << s.control.final_state << ","
          << formatNumber(s.control.time_in_state_s.count("O") ? s.control.time_in_state_s.at("O") : 0.0)
          << "," << (std::isfinite(ratio) ? formatNumber(ratio) : "") << ","
          << formatNumber(s.control.tool_velocity_ripple) << "," << formatNumber(s.run.wall_time_s) << ","
          << quoted(reproduceCommand(c, mode)) << "\n";
    }
  closeChecked(csv, csv_file);
}

/// p50, p99 and max of per-run figures (0 for none).
nlohmann::json spread(const std::vector<double>& v) {
  return {{"p50", quantile(v, 0.5)},
          {"p99", quantile(v, 0.99)},
          {"max", v.empty() ? 0.0 : *std::max_element(v.begin(), v.end())}};
}

/// sweep.json's figures of one mode; `hard` are the cases where IBVS was occluded.
nlohmann::json modeFigures(const std::string& mode, const std::vector<SweepRun>& runs,
                           const std::set<int>& hard) {
  long n = 0, success = 0, reached = 0, occluded = 0, qp_failing = 0, chattering = 0, start_exits = 0,
       late_exits = 0, n_hard = 0, success_hard = 0, colliding = 0, camera_contact = 0, sliding = 0,
       ending_in_o = 0;
  std::vector<double> o_visits, o_visited, trans, stalls, ratios, camera_speeds;
  const auto by_case = runsByCase(runs);
  std::map<std::string, long> by_cause;
  for (const SweepRun& r : runs) {
    if (!r.done || r.mode != mode) continue;
    const RunSummary& s = r.summary;
    ++n;
    success += sweepSuccess(s);
    reached += s.truth->goal_reached;
    occluded += s.truth->occluded_ticks > 0;
    colliding += s.truth->collision_ticks > 0;
    camera_contact += s.truth->camera_link_contact_ticks > 0;
    sliding += s.truth->sliding_ticks > 0;
    qp_failing += s.control.qp_failures > 0;
    chattering += transitions(s) > 10;
    start_exits += s.truth->fov_exit_ticks_start > 0;
    late_exits += s.truth->fov_exit_ticks > s.truth->fov_exit_ticks_start;
    o_visits.push_back(static_cast<double>(visits(s, "O")));
    if (visits(s, "O") > 0) o_visited.push_back(static_cast<double>(visits(s, "O")));
    trans.push_back(static_cast<double>(transitions(s)));
    stalls.push_back(s.control.longest_stall_s);
    camera_speeds.push_back(s.truth->max_camera_speed_mps);
    ending_in_o += s.control.final_state == "O";
    if (const double ratio = timeToGoalRatio(r, by_case); std::isfinite(ratio)) ratios.push_back(ratio);
    for (const auto& [cause, k] : s.control.qp_failures_by_cause)
      by_cause[cause] += k;
    if (hard.count(r.case_index)) {
      ++n_hard;
      success_hard += sweepSuccess(s);
    }
  }
  auto rate = [](long k, long total) { return total ? static_cast<double>(k) / total : 0.0; };
  return {{"runs", n},
          {"success_rate", rate(success, n)},
          {"goal_reached_rate", rate(reached, n)},
          {"occluded_runs", occluded},
          {"collision_runs", colliding},
          {"camera_contact_runs", camera_contact},
          {"sliding_runs", sliding},
          {"qp_failure_runs", qp_failing},
          {"zero_qp_failure_rate", rate(n - qp_failing, n)},
          {"median_o_visits", quantile(o_visits, 0.5)},
          {"median_o_visits_when_visited", quantile(o_visited, 0.5)},
          {"p99_transitions", quantile(trans, 0.99)},
          {"max_transitions", trans.empty() ? 0.0 : *std::max_element(trans.begin(), trans.end())},
          {"runs_over_10_transitions", chattering},
          {"runs_ending_in_o", ending_in_o},
          {"longest_stall_s", spread(stalls)},
          {"max_camera_speed_mps", spread(camera_speeds)},
          {"time_to_goal_ratio",
           {{"cases", ratios.size()}, {"p50", quantile(ratios, 0.5)}, {"p90", quantile(ratios, 0.9)}}},
          {"runs_with_fov_exit_at_start", start_exits},
          {"runs_with_later_fov_exit", late_exits},
          {"qp_failures_by_cause", by_cause},
          {"cases_where_ibvs_occluded", n_hard},
          {"success_rate_where_ibvs_occluded", rate(success_hard, n_hard)}};
}

/// sweep.json; returns its per-mode table.
nlohmann::json writeSweepJson(const std::string& dir, const std::vector<SweepCase>& cases,
                              const std::vector<SweepVariation>& variations,
                              const std::vector<std::string>& modes, const std::vector<SweepRun>& runs) {
  nlohmann::json j;
  long valid = 0;
  std::map<std::string, long> invalid;
  for (const SweepCase& c : cases)
    c.invalid.empty() ? ++valid : ++invalid[c.invalid];
  j["cases"] = cases.size();
  j["valid_cases"] = valid;
  j["invalid_cases"] = invalid;
  std::vector<std::string> specs;
  for (const SweepVariation& v : variations)
    specs.push_back(v.spec);
  j["variations"] = specs;
  std::set<int> ibvs_occluded;
  for (const SweepRun& r : runs)
    if (r.done && r.mode == "ibvs" && r.summary.truth->occluded_ticks > 0) ibvs_occluded.insert(r.case_index);
  nlohmann::json table;
  for (const std::string& mode : modes)
    table[mode] = modeFigures(mode, runs, ibvs_occluded);
  j["modes"] = table;
  const std::string json_file = (fs::path(dir) / "sweep.json").string();
  std::ofstream json_out(json_file);
  json_out << j.dump(2) << "\n";
  closeChecked(json_out, json_file);
  return table;
}

/// success.png: success rate against each varied key, in bins of equal width (gnuplot).
void writeSuccessPlot(const std::string& dir, const std::vector<SweepCase>& cases,
                      const std::vector<SweepVariation>& variations, const std::vector<std::string>& modes,
                      const std::vector<SweepRun>& runs) {
  constexpr int kBins = 6;
  std::map<int, const SweepCase*> by_index;  // a shard holds every Nth case only
  for (const SweepCase& c : cases)
    by_index[c.index] = &c;
  const std::string dat_file = (fs::path(dir) / "success_by_key.dat").string();
  std::ofstream dat(dat_file);
  for (size_t vi = 0; vi < variations.size(); ++vi) {
    const SweepVariation& v = variations[vi];
    dat << "# " << v.label() << "\n";
    for (int b = 0; b < kBins; ++b) {
      const double lo = v.lo + (v.hi - v.lo) * b / kBins, hi = v.lo + (v.hi - v.lo) * (b + 1) / kBins;
      dat << formatNumber(0.5 * (lo + hi));
      for (const std::string& mode : modes) {
        long n = 0, k = 0;
        for (const SweepRun& r : runs) {
          if (!r.done || r.mode != mode) continue;
          const double x = by_index.at(r.case_index)->drawn[vi];
          if (x < lo || (x >= hi && b + 1 < kBins) || x > hi) continue;
          ++n;
          k += sweepSuccess(r.summary);
        }
        dat << " " << (n ? formatNumber(100.0 * k / n) : "NaN");
      }
      dat << "\n";
    }
    dat << "\n\n";
  }
  closeChecked(dat, dat_file);
  const int columns = std::min<int>(3, static_cast<int>(variations.size()));
  const int rows = (static_cast<int>(variations.size()) + columns - 1) / columns;
  const std::string gp_file = (fs::path(dir) / "sweep.gp").string();
  std::ofstream gp(gp_file);
  gp << "# gnuplot script of clearview sweep; run: gnuplot sweep.gp\n"
        "set terminal pngcairo size "
     << 380 * columns << "," << 300 * rows + 40
     << " font ',9'\n"
        "set output 'success.png'\n"
        "set multiplot layout "
     << rows << "," << columns
     << " title 'Success rate (goal reached, never hidden, untouched) against each varied key'\n"
        "set termoption noenhanced\n"
        "set yrange [0:105]; set ylabel 'success (%)'; set key bottom left; set grid\n"
        "set xtics font ',7'; set format x '%g'\n";
  for (size_t vi = 0; vi < variations.size(); ++vi) {
    gp << "set xlabel '" << variations[vi].label() << "'\nplot ";
    for (size_t m = 0; m < modes.size(); ++m)
      gp << (m ? ", " : "") << "'success_by_key.dat' index " << vi << " using 1:" << m + 2
         << " with linespoints lw 2 title '" << modes[m] << "'";
    gp << "\n";
  }
  gp << "unset multiplot\n";
  closeChecked(gp, gp_file);
  const std::string cmd = "cd '" + dir + "' && gnuplot sweep.gp > sweep_plot.log 2>&1";
  if (std::system(cmd.c_str()) != 0)
    std::fprintf(stderr, "warning: gnuplot could not render success.png (see %s/sweep_plot.log)\n",
                 dir.c_str());
}

}  // namespace

std::string writeSweepReport(const std::string& dir, const std::vector<SweepCase>& cases,
                             const std::vector<SweepVariation>& variations,
                             const std::vector<std::string>& modes, const std::vector<SweepRun>& runs,
                             bool plots) {
  checkWritableDirectory(dir);
  writeSweepCsv(dir, cases, variations, modes, runs);
  const nlohmann::json table = writeSweepJson(dir, cases, variations, modes, runs);
  if (plots && !variations.empty()) writeSuccessPlot(dir, cases, variations, modes, runs);
  return table.dump(2);
}

}  // namespace clearview::app
