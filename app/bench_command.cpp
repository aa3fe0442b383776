#include "app/bench_tick.h"
#include "app/bench_track.h"
#include "app/commands.h"
#include "app/scenario.h"
#include "app/sim_runner.h"
#include "core/data_directory.h"
#include "core/statistics.h"
#include "robots/robot_description.h"
#include "servo/qp_solver.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <stdexcept>

#include <sys/wait.h>
#include <unistd.h>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

struct Figures {
  double p50 = 0, p99 = 0, max = 0;
  int optimal = 0;
};

Figures figures(const std::vector<double>& v, int optimal) {
  Figures f;
  f.p50 = quantile(v, 0.5);
  f.p99 = quantile(v, 0.99);
  f.max = quantile(v, 1.0);
  f.optimal = optimal;
  return f;
}

/// Solves the QPs in tick order (so that the solver warm-starts as in the loop) in a child process, which
/// reports each solve time through a pipe. vpQuadProg 3.5 can crash (segfault in solveByProjection) on some
/// controller QPs: a crash costs that one QP, is counted, and a fresh child goes on from the next one.
/// Returns the number of crashes; `us` gets one time per solved QP.
int solveIsolated(const std::string& name, const std::vector<QpProblem>& qps, std::vector<double>& us,
                  int& optimal) {
  int crashes = 0;
  size_t next = 0;
  while (next < qps.size()) {
    int fds[2];
    if (pipe(fds) != 0) throw std::runtime_error("bench qp: pipe() failed");
    const pid_t pid = fork();
    if (pid < 0) throw std::runtime_error("bench qp: fork() failed");
    if (pid == 0) {
      close(fds[0]);
      auto solver = createQpSolver(name);
      QpSolution solution;
      QpProblem hot;  // in the loop the QP was just assembled: copy it into the cache first (not timed)
      for (size_t k = next; k < qps.size(); ++k) {
        hot = qps[k];
        const auto t0 = std::chrono::steady_clock::now();
        solver->solve(hot, solution);
        double record[2] = {
            std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count(),
            solution.status == QpStatus::optimal ? 1.0 : 0.0};
        if (write(fds[1], record, sizeof record) != sizeof record) _exit(3);
      }
      _exit(0);
    }
    close(fds[1]);
    double record[2];
    while (read(fds[0], record, sizeof record) == sizeof record) {
      us.push_back(record[0]);
      optimal += record[1] > 0.5;
      ++next;
    }
    close(fds[0]);
    int status = 0;
    waitpid(pid, &status, 0);
    if (!(WIFEXITED(status) && WEXITSTATUS(status) == 0)) {
      ++crashes;
      ++next;  // the QP it died on
    }
  }
  return crashes;
}

std::string scenarioPath(const std::string& name) {
  return (fs::path(dataDirectory()) / "scenarios" / (name + ".ini")).string();
}

/// The QPs of a representative controller run: reach-behind-low-box with qp-fsm and the robust constraint
/// (setup, approach, occlusion and conclusion phases), every tick of the first 12 s.
std::vector<QpProblem> recordQps(std::vector<int>& rows) {
  Scenario sc = loadScenario(scenarioPath("reach-behind-low-box"), {"duration=12"});
  std::vector<QpProblem> qps;
  qps.reserve(3000);
  SimOptions opt;
  opt.out_dir = (fs::temp_directory_path() / "clearview-bench-qp").string();
  opt.progress = false;
  opt.plots = false;
  opt.on_qp = [&](long, const QpProblem& p) {
    qps.push_back(p);
    rows.push_back(p.rows());
  };
  runSimulation(sc, opt);
  return qps;
}

int benchQp(bool json) {
  std::vector<int> rows;
  const std::vector<QpProblem> qps = recordQps(rows);
  std::map<std::string, Figures> results;
  std::map<std::string, int> crashes;
  for (const std::string& name : qpSolverNames()) {
    std::vector<double> us;
    int optimal = 0;
    crashes[name] = solveIsolated(name, qps, us, optimal);
    results[name] = figures(us, optimal);
    if (!json) std::fprintf(stderr, "bench qp: %s done\n", name.c_str());
  }
  const Figures& a = results["active-set"];
  if (json) {
    nlohmann::json j;
    for (const auto& [name, f] : results)
      j[name] = {{"p50_us", f.p50}, {"p99_us", f.p99}, {"max_us", f.max}};
    std::cout << j.dump(2) << "\n";
    return kExitOk;
  }
  const auto [rmin, rmax] = std::minmax_element(rows.begin(), rows.end());
  std::printf(
      "%zu QPs recorded from reach-behind-low-box (qp-fsm, robust occlusion constraint), 14 variables,\n"
      "28 bounds, %d to %d inequality rows; each solver solves them in tick order (warm start).\n\n",
      qps.size(), *rmin, *rmax);
  std::printf("%-12s %10s %10s %10s %9s %8s %14s\n", "solver", "p50 (us)", "p99 (us)", "max (us)", "optimal",
              "crashes", "p50 / active");
  for (const std::string& name : qpSolverNames()) {
    const Figures& f = results[name];
    std::printf("%-12s %10.1f %10.1f %10.1f %9d %8d %13.1fx\n", name.c_str(), f.p50, f.p99, f.max, f.optimal,
                crashes[name], f.p50 / a.p50);
  }
  std::printf(
      "\ntargets: active-set p50 <= 20 us (%s), p99 <= 100 us (%s), >= 100x faster than ipopt (%s) and\n"
      ">= 10x faster than vpquadprog at the median (%s)\n",
      a.p50 <= 20 ? "met" : "MISSED", a.p99 <= 100 ? "met" : "MISSED",
      results["ipopt"].p50 / a.p50 >= 100 ? "met" : "MISSED",
      results["vpquadprog"].p50 / a.p50 >= 10 ? "met" : "MISSED");
  return kExitOk;
}

/// One configuration of `bench sim`: a scenario with settings, run `runs` times headless.
struct SimCase {
  std::string key, label, scenario;
  std::vector<std::string> sets;
  int runs = 3;
  double target = 0;  ///< real-time factor at the median, 0: none
};

struct SimFigures {
  std::vector<double> rtf;
  double render_ms_p50 = 0, vision_ms_p50 = 0;
  bool success = true;
  long collision_ticks = 0;
};

SimFigures runSimCase(const SimCase& c) {
  Scenario sc = loadScenario(scenarioPath(c.scenario), c.sets);
  SimFigures f;
  for (int i = 0; i < c.runs; ++i) {
    SimOptions opt;
    opt.out_dir = (fs::temp_directory_path() / "clearview-bench-sim").string();
    opt.progress = false;
    opt.plots = false;
    const RunSummary s = runSimulation(sc, opt);
    f.rtf.push_back(s.run.sim_time_s / s.run.wall_time_s);
    f.render_ms_p50 = std::max(f.render_ms_p50, s.vision.render_ms_p50);
    f.vision_ms_p50 = std::max(f.vision_ms_p50, s.vision.tracker_ms_p50);
    f.success = f.success && s.success();
    f.collision_ticks += s.truth.value().collision_ticks;
  }
  std::sort(f.rtf.begin(), f.rtf.end());
  return f;
}

double median(const std::vector<double>& sorted) {
  return sorted[sorted.size() / 2];
}

/// The simulation's real-time factor, headless (log.csv written, no plots), on the truth vision and on
/// the synthetic camera; the rendered runs side by side with ViSP's vpImageSimulator (the renderer before
/// issue 31), so the ratio is measured in one run on one machine.
int benchSim(bool json) {
  const std::vector<SimCase> cases = {
      {"truth_default", "reach-behind-low-box, truth vision", "reach-behind-low-box", {}, 3, 50},
      {"truth_cluttered",
       "cluttered-low-box (8 boxes, collision on), truth vision",
       "cluttered-low-box",
       {},
       3,
       100},
      {"rendered_visp",
       "reach-behind-low-box, rendered by vpImageSimulator",
       "reach-behind-low-box",
       {"vision.source=rendered", "vision.renderer=visp"},
       1,
       0},
      {"rendered",
       "reach-behind-low-box, rendered (scan-line)",
       "reach-behind-low-box",
       {"vision.source=rendered"},
       3,
       10},
      {"rendered_noise_visp",
       "the same, image noise 3, vpImageSimulator",
       "reach-behind-low-box",
       {"vision.source=rendered", "vision.image_noise=3", "vision.renderer=visp"},
       1,
       0},
      {"rendered_noise",
       "the same, image noise 3, scan-line",
       "reach-behind-low-box",
       {"vision.source=rendered", "vision.image_noise=3"},
       3,
       6},
  };
  nlohmann::json j;
  std::map<std::string, SimFigures> done;
  if (!json)
    std::printf(
        "headless simulations (log.csv written, no plots), real-time factor over the runs:\n\n"
        "%-56s %4s %7s %7s %7s %10s %10s  %s\n",
        "case", "runs", "min", "median", "max", "render p50", "track p50", "target");
  for (const SimCase& c : cases) {
    const SimFigures f = runSimCase(c);
    done[c.key] = f;
    const double m = median(f.rtf);
    j[c.key] = {{"real_time_factor", {{"min", f.rtf.front()}, {"median", m}, {"max", f.rtf.back()}}},
                {"render_ms_p50", f.render_ms_p50},
                {"vision_ms_p50", f.vision_ms_p50},
                {"success", f.success},
                {"collision_ticks", f.collision_ticks}};
    if (c.target > 0) j[c.key]["target"] = c.target;
    if (!json) {
      char target[48] = "";
      if (c.target > 0)
        std::snprintf(target, sizeof target, ">= %.0fx: %s", c.target, m >= c.target ? "met" : "MISSED");
      std::printf("%-56s %4d %7.1f %7.1f %7.1f %7.2f ms %7.2f ms  %s%s\n", c.label.c_str(), c.runs,
                  f.rtf.front(), m, f.rtf.back(), f.render_ms_p50, f.vision_ms_p50, target,
                  f.success && f.collision_ticks == 0 ? "" : "  (not a success)");
    }
  }
  auto ratio = [&](const std::string& now, const std::string& before) {
    return median(done[now].rtf) / median(done[before].rtf);
  };
  j["rendered_speedup"] = ratio("rendered", "rendered_visp");
  j["rendered_noise_speedup"] = ratio("rendered_noise", "rendered_noise_visp");
  if (json) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf(
        "\nscan-line against vpImageSimulator, the whole run: %.2fx faster clean, %.2fx with image noise 3 "
        "(render per frame %.2fx and %.2fx)\n",
        ratio("rendered", "rendered_visp"), ratio("rendered_noise", "rendered_noise_visp"),
        done["rendered_visp"].render_ms_p50 / done["rendered"].render_ms_p50,
        done["rendered_noise_visp"].render_ms_p50 / done["rendered_noise"].render_ms_p50);
  }
  return kExitOk;
}

}  // namespace

int runBenchCommand(const std::vector<std::string>& args) {
  const bool json = std::find(args.begin(), args.end(), "--json") != args.end();
  const std::string what = args.empty() ? "" : args[0];
  try {
    if (what == "qp") return benchQp(json);
    if (what == "sim") return benchSim(json);
    if (what == "track") return benchTrack(json);
    if (what == "tick") return benchTick(json);
  } catch (const std::exception& e) {
    std::cerr << "clearview bench: " << e.what() << "\n";
    return kExitFailure;
  }
  std::cerr
      << "usage: clearview bench qp|sim|track|tick [--json]\n"
         "  qp   the three QP solvers on the QPs of a recorded controller run (median, p99, max, ratios)\n"
         "  sim  the headless simulation's real-time factor: truth vision, rendered (scan-line and ViSP side "
         "by side)\n"
         "  track  AprilTag detection + pose on a recorded 640x480 frame (median, p99, max)\n"
         "  tick  the controller's QP build and solve with 1, 2, 4 and 8 occluders (cluttered run)\n";
  return kExitUsage;
}

}  // namespace clearview::app
