#include "app/bench_tick.h"

#include "app/commands.h"
#include "app/scenario.h"
#include "app/sim_runner.h"
#include "core/data_directory.h"
#include "core/statistics.h"
#include "robots/dual_arm_model.h"
#include "servo/servo_controller.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

/// The controller's inputs of one tick.
struct RecordedTick {
  double t = 0;
  RobotState robot;
  Observation observation;
  MasterCommand command;
};

/// cluttered-low-box (cluttered-table until 2026-12-25) with four more boxes around the table (eight in all),
/// every tick's inputs of its first 24 s (setup, approach, S_O visits, conclusion), run with the defaults
/// (the 3D collision constraint on).
std::vector<RecordedTick> recordClutteredRun(Scenario& sc) {
  sc = loadScenario((fs::path(dataDirectory()) / "scenarios" / "cluttered-low-box.ini").string(),
                    {"duration=24", "occluder5.position=0.30 0.12 0.03", "occluder5.size=0.03 0.03 0.06",
                     "occluder6.position=0.52 0.24 0.03", "occluder6.size=0.04 0.04 0.06",
                     "occluder7.position=0.34 0.30 0.04", "occluder7.size=0.04 0.04 0.08",
                     "occluder8.position=0.47 0.00 0.03", "occluder8.size=0.03 0.03 0.06"});
  std::vector<RecordedTick> ticks;
  ticks.reserve(static_cast<size_t>(sc.duration * sc.controller.control_rate_hz) + 1);
  SimOptions opt;
  opt.out_dir = (fs::temp_directory_path() / "clearview-bench-tick").string();
  opt.progress = false;
  opt.plots = false;
  opt.on_controller_input = [&](double t, const RobotState& r, const Observation& o, const MasterCommand& m) {
    ticks.push_back({t, r, o, m});
  };
  runSimulation(sc, opt);
  return ticks;
}

struct Variant {
  int occluders = 1;
  bool collision = false;
  std::string label() const { return std::to_string(occluders) + (collision ? " +c" : ""); }
};

struct Series {
  std::vector<double> build_us, solve_us, total_us, rows, collision_rows;
};

nlohmann::json percentiles(const std::vector<double>& v) {
  return {{"p50", quantile(v, 0.5)}, {"p99", quantile(v, 0.99)}, {"max", quantile(v, 1.0)}};
}

/// One controller per variant, each fed every recorded tick in turn (side by side, so that the machine's
/// load falls on all alike); a controller sees the first N of the run's occluders.
std::vector<Series> replay(const std::vector<RecordedTick>& ticks, const Scenario& sc,
                           const DualArmModel& model, const std::vector<Variant>& variants) {
  std::vector<std::unique_ptr<ServoController>> controllers;
  std::vector<Series> series(variants.size());
  for (size_t i = 0; i < variants.size(); ++i) {
    ControllerConfig cfg = sc.controller;
    cfg.occluder_vertices.resize(static_cast<size_t>(variants[i].occluders));
    cfg.collision_config.enabled = variants[i].collision;
    controllers.push_back(createController(model, sc.camera, cfg));
    for (std::vector<double>* v : {&series[i].build_us, &series[i].solve_us, &series[i].total_us,
                                   &series[i].rows, &series[i].collision_rows})
      v->reserve(ticks.size());
  }
  for (const RecordedTick& k : ticks)
    for (size_t i = 0; i < variants.size(); ++i) {
      Observation o = k.observation;
      o.occluder_count = std::min(o.occluder_count, variants[i].occluders);
      const ControlOutput out = controllers[i]->tick(k.t, k.robot, o, k.command);
      Series& s = series[i];
      s.build_us.push_back(out.build_us);
      s.solve_us.push_back(out.qp.solve_us);
      s.total_us.push_back(out.build_us + out.qp.solve_us);
      s.rows.push_back(out.qp_rows);
      s.collision_rows.push_back(out.collision_rows);
    }
  return series;
}

nlohmann::json toJson(const Series& s) {
  return {{"rows_p50", quantile(s.rows, 0.5)},
          {"rows_max", quantile(s.rows, 1.0)},
          {"collision_rows_max", quantile(s.collision_rows, 1.0)},
          {"build_us", percentiles(s.build_us)},
          {"solve_us", percentiles(s.solve_us)},
          {"build_plus_solve_us", percentiles(s.total_us)}};
}

void printTable(const std::vector<Variant>& variants, const std::vector<Series>& series) {
  std::printf("%-10s %9s %9s %12s %12s %12s %12s %14s %14s %14s\n", "occluders", "rows p50", "rows max",
              "build p50", "build p99", "solve p50", "solve p99", "build+solve", "build+solve",
              "build+solve");
  std::printf("%-10s %9s %9s %12s %12s %12s %12s %14s %14s %14s\n", "", "", "", "(us)", "(us)", "(us)",
              "(us)", "p50 (us)", "p99 (us)", "max (us)");
  for (size_t i = 0; i < variants.size(); ++i) {
    const Series& s = series[i];
    std::printf("%-10s %9.0f %9.0f %12.2f %12.2f %12.2f %12.2f %14.2f %14.2f %14.2f\n",
                variants[i].label().c_str(), quantile(s.rows, 0.5), quantile(s.rows, 1.0),
                quantile(s.build_us, 0.5), quantile(s.build_us, 0.99), quantile(s.solve_us, 0.5),
                quantile(s.solve_us, 0.99), quantile(s.total_us, 0.5), quantile(s.total_us, 0.99),
                quantile(s.total_us, 1.0));
  }
}

}  // namespace

int benchTick(bool json) {
  // One run with the defaults (the collision constraint on), replayed tick by tick by every variant: the
  // same inputs for all. A run made without the constraint would drive its rows into conflict at once
  // (the arms close, the tool at a box), which no run with it reaches.
  Scenario sc;
  const std::vector<RecordedTick> ticks = recordClutteredRun(sc);
  const DualArmModel model = loadRobotModel(sc);
  // 1. The occluder count, the defaults otherwise: 1, 2, 4 and 8 boxes.
  const std::vector<Variant> by_count = {{1, true}, {2, true}, {4, true}, {8, true}};
  const std::vector<Series> series = replay(ticks, sc, model, by_count);
  // 2. The collision constraint's cost (docs/collision.md): 8 boxes without it (the ablation) and with it.
  const std::vector<RecordedTick>& ticks_c = ticks;
  const std::vector<Variant> by_collision = {{8, false}, {8, true}};
  const std::vector<Series> series_c = replay(ticks_c, sc, model, by_collision);

  const Series& one = series.front();
  const Series& eight = series.back();
  const double p50_ratio = quantile(eight.total_us, 0.5) / quantile(one.total_us, 0.5);
  const double p99_ratio = quantile(eight.total_us, 0.99) / quantile(one.total_us, 0.99);
  const Series& off = series_c[0];
  const Series& on = series_c[1];
  const double added_p50 = quantile(on.build_us, 0.5) - quantile(off.build_us, 0.5);
  const double added_p99 = quantile(on.build_us, 0.99) - quantile(off.build_us, 0.99);
  if (json) {
    nlohmann::json j;
    for (size_t i = 0; i < by_count.size(); ++i)
      j["occluders"][std::to_string(by_count[i].occluders)] = toJson(series[i]);
    j["ratio_8_to_1"] = {{"build_plus_solve_p50", p50_ratio}, {"build_plus_solve_p99", p99_ratio}};
    j["ticks"] = ticks.size();
    j["collision"] = {{"ticks", ticks_c.size()},
                      {"off", toJson(off)},
                      {"on", toJson(on)},
                      {"added_build_us", {{"p50", added_p50}, {"p99", added_p99}}}};
    std::cout << j.dump(2) << "\n";
    return kExitOk;
  }
  std::printf(
      "%zu controller ticks recorded from cluttered-low-box with eight boxes (the defaults: qp-fsm, robust,\n"
      "collision constraint on), replayed by controllers that see the first 1, 2, 4 and 8 of them (each "
      "also\n"
      "the tool arm's link boxes; +c: the collision constraint on), tick by tick side by side:\n\n",
      ticks.size());
  printTable(by_count, series);
  std::printf("\n8 occluders against 1: build+solve %.2fx at the median, %.2fx at p99\n", p50_ratio,
              p99_ratio);
  std::printf(
      "\nthe same %zu ticks replayed with 8 boxes without the collision constraint (the ablation) and with "
      "it\n"
      "(+c, the default), side by side:\n\n",
      ticks_c.size());
  printTable(by_collision, series_c);
  std::printf(
      "\nthe collision constraint adds %.2f us of build time at the median, %.2f us at p99 (%.0f rows at "
      "most)\n",
      added_p50, added_p99, quantile(on.collision_rows, 1.0));
  const double p99_8 = quantile(eight.total_us, 0.99), max_8 = quantile(eight.total_us, 1.0);
  std::printf(
      "targets with the defaults, 8 occluders: build+solve p99 <= 50 us: %.1f us (%s); max <= 200 us: "
      "%.1f us (%s)\n",
      p99_8, p99_8 <= 50 ? "met" : "MISSED", max_8, max_8 <= 200 ? "met" : "MISSED");
  return kExitOk;
}

}  // namespace clearview::app
