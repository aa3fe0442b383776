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

/// cluttered-table with four more boxes around the table (eight in all), every tick's inputs of its first
/// 24 s (setup, approach, two S_O visits, conclusion).
std::vector<RecordedTick> recordClutteredRun(Scenario& sc) {
  sc = loadScenario((fs::path(dataDirectory()) / "scenarios" / "cluttered-table.ini").string(),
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

struct Series {
  std::vector<double> build_us, solve_us, total_us, rows;
};

nlohmann::json percentiles(const std::vector<double>& v) {
  return {{"p50", quantile(v, 0.5)}, {"p99", quantile(v, 0.99)}, {"max", quantile(v, 1.0)}};
}

}  // namespace

int benchTick(bool json) {
  Scenario sc;
  const std::vector<RecordedTick> ticks = recordClutteredRun(sc);
  const DualArmModel model = DualArmModel::load(sc.robot_model);
  // One controller per occluder count, each fed every recorded tick in turn (side by side, so that the
  // machine's load falls on all alike); a controller sees the first N of the run's occluders.
  const std::vector<int> counts = {1, 2, 4, 8};
  std::vector<std::unique_ptr<ServoController>> controllers;
  for (int n : counts) {
    ControllerConfig cfg = sc.controller;
    cfg.occluder_vertices.resize(static_cast<size_t>(n));
    controllers.push_back(createController(model, sc.camera, cfg));
  }
  std::vector<Series> series(counts.size());
  for (Series& s : series) {
    s.build_us.reserve(ticks.size());
    s.solve_us.reserve(ticks.size());
    s.total_us.reserve(ticks.size());
    s.rows.reserve(ticks.size());
  }
  for (const RecordedTick& k : ticks)
    for (size_t i = 0; i < counts.size(); ++i) {
      Observation o = k.observation;
      o.occluder_count = std::min(o.occluder_count, counts[i]);
      const ControlOutput out = controllers[i]->tick(k.t, k.robot, o, k.command);
      series[i].build_us.push_back(out.build_us);
      series[i].solve_us.push_back(out.qp.solve_us);
      series[i].total_us.push_back(out.build_us + out.qp.solve_us);
      series[i].rows.push_back(out.qp_rows);
    }

  nlohmann::json j;
  for (size_t i = 0; i < counts.size(); ++i) {
    const Series& s = series[i];
    j["occluders"][std::to_string(counts[i])] = {{"rows_p50", quantile(s.rows, 0.5)},
                                                 {"rows_max", quantile(s.rows, 1.0)},
                                                 {"build_us", percentiles(s.build_us)},
                                                 {"solve_us", percentiles(s.solve_us)},
                                                 {"build_plus_solve_us", percentiles(s.total_us)}};
  }
  const double p50_ratio = quantile(series.back().total_us, 0.5) / quantile(series.front().total_us, 0.5);
  const double p99_ratio = quantile(series.back().total_us, 0.99) / quantile(series.front().total_us, 0.99);
  j["ratio_8_to_1"] = {{"build_plus_solve_p50", p50_ratio}, {"build_plus_solve_p99", p99_ratio}};
  j["ticks"] = ticks.size();
  if (json) {
    std::cout << j.dump(2) << "\n";
    return kExitOk;
  }
  std::printf(
      "%zu controller ticks recorded from cluttered-table with eight boxes (qp-fsm, robust), replayed by\n"
      "controllers that see the first 1, 2, 4 and 8 of them (each also the tool arm's link boxes), tick by\n"
      "tick side by side:\n\n",
      ticks.size());
  std::printf("%-10s %9s %9s %12s %12s %12s %12s %14s %14s\n", "occluders", "rows p50", "rows max",
              "build p50", "build p99", "solve p50", "solve p99", "build+solve", "build+solve");
  std::printf("%-10s %9s %9s %12s %12s %12s %12s %14s %14s\n", "", "", "", "(us)", "(us)", "(us)", "(us)",
              "p50 (us)", "p99 (us)");
  for (size_t i = 0; i < counts.size(); ++i) {
    const Series& s = series[i];
    std::printf("%-10d %9.0f %9.0f %12.2f %12.2f %12.2f %12.2f %14.2f %14.2f\n", counts[i],
                quantile(s.rows, 0.5), quantile(s.rows, 1.0), quantile(s.build_us, 0.5),
                quantile(s.build_us, 0.99), quantile(s.solve_us, 0.5), quantile(s.solve_us, 0.99),
                quantile(s.total_us, 0.5), quantile(s.total_us, 0.99));
  }
  const double p99_8 = quantile(series.back().total_us, 0.99);
  std::printf("\n8 occluders against 1: build+solve %.2fx at the median, %.2fx at p99\n", p50_ratio,
              p99_ratio);
  std::printf("target: 8 occluders build+solve p99 <= 100 us (%.1f us: %s)\n", p99_8,
              p99_8 <= 100 ? "met" : "MISSED");
  return kExitOk;
}

}  // namespace clearview::app
