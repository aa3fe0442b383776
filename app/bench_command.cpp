#include "app/commands.h"
#include "app/scenario.h"
#include "app/sim_runner.h"
#include "robots/robot_description.h"
#include "servo/qp_solver.h"
#include "tracking/apriltag_detector.h"

#include <visp3/core/vpImage.h>
#include <visp3/io/vpImageIo.h>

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

Figures figures(std::vector<double> v, int optimal) {
  std::sort(v.begin(), v.end());
  Figures f;
  f.p50 = v[v.size() / 2];
  f.p99 = v[std::min(v.size() - 1, static_cast<size_t>(0.99 * (v.size() - 1) + 0.5))];
  f.max = v.back();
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

/// The QPs of a representative controller run: reach-behind-occluder with qp-fsm and the robust constraint
/// (setup, approach, occlusion and conclusion phases), every tick of the first 12 s.
std::vector<QpProblem> recordQps(std::vector<int>& rows) {
  Scenario sc = loadScenario(scenarioPath("reach-behind-occluder"), {"duration=12"});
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
      "%zu QPs recorded from reach-behind-occluder (qp-fsm, robust occlusion constraint), 14 variables,\n"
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

int benchSim(bool json) {
  Scenario sc = loadScenario(scenarioPath("reach-behind-occluder"), {});
  std::vector<double> rtf;
  for (int i = 0; i < 3; ++i) {
    SimOptions opt;
    opt.out_dir = (fs::temp_directory_path() / "clearview-bench-sim").string();
    opt.progress = false;
    opt.plots = false;
    const SimSummary s = runSimulation(sc, opt);
    rtf.push_back(s.sim_time_s / s.wall_time_s);
  }
  std::sort(rtf.begin(), rtf.end());
  if (json) {
    std::cout << nlohmann::json(
                     {{"real_time_factor", {{"min", rtf[0]}, {"median", rtf[1]}, {"max", rtf[2]}}}})
                     .dump(2)
              << "\n";
  } else {
    std::printf(
        "headless reach-behind-occluder (%.0f s simulated, log.csv written, no plots), 3 runs:\n"
        "real-time factor min %.0f, median %.0f, max %.0f (target >= 50: %s)\n",
        sc.duration, rtf[0], rtf[1], rtf[2], rtf[1] >= 50 ? "met" : "MISSED");
  }
  return kExitOk;
}

/// AprilTag detection and pose on Debian's recorded 640x480 sheet of 12 tags, repeated.
int benchTrack(bool json) {
  const std::string image = "/usr/share/visp-images-data/ViSP-images/AprilTag/AprilTag.pgm";
  if (!fs::exists(image)) throw std::runtime_error(image + " missing: setup.sh installs visp-images-data");
  vpImage<unsigned char> I;
  vpImageIo::read(I, image);
  const CameraIntrinsics cam = loadCameraCalibration(
      (fs::path(dataDirectory()) / "cameras" / "visp-images-apriltag.xml").string(), "apriltag-sample");
  const std::map<int, Eigen::Isometry3d> truth =
      loadTagGroundTruth("/usr/share/visp-images-data/ViSP-images/AprilTag/ground_truth_pose.txt");
  double whole_p50 = 0;  // the first configuration's median: the reference of the ratios
  auto reference_p50 = [&](double p50) {
    if (whole_p50 == 0) whole_p50 = p50;
    return whole_p50;
  };
  if (!json)
    std::printf(
        "AprilTag 36h11 detection + pose on Debian's recorded 640x480 sheet (visp-images-data), 200 frames "
        "each:\n");
  nlohmann::json j;
  // Side by side in one run: every frame searched whole, and a video's frames searched around the last
  // frame's tags (a whole-image pass every 10 frames), each at quad decimation 1 and 2.
  for (const bool roi : {false, true})
    for (double decimate : {1.0, 2.0}) {
      AprilTagDetector detector("36h11", 0.053, cam, {}, decimate);
      detector.roi_tracking = roi;
      std::vector<double> ms;
      std::vector<TagDetection> tags;
      for (int i = 0; i < 200; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        tags = detector.detect(I);
        ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      }
      const Figures f = figures(ms, 0);
      // Accuracy of the last frame against the data set's ground truth.
      double worst_t = 0, worst_r = 0;
      size_t matched = 0;
      for (const TagDetection& d : tags) {
        const auto g = truth.find(d.id);
        if (g == truth.end()) continue;
        ++matched;
        worst_t = std::max(worst_t, (d.cMo.translation() - g->second.translation()).norm());
        worst_r =
            std::max(worst_r, Eigen::AngleAxisd(d.cMo.linear() * g->second.linear().transpose()).angle());
      }
      const std::string key = std::string(roi ? "video_regions" : "whole_image") + "_decimate_" +
                              std::to_string(static_cast<int>(decimate));
      j[key] = {{"p50_ms", f.p50},     {"p99_ms", f.p99},           {"max_ms", f.max},
                {"tags", tags.size()}, {"worst_mm", 1e3 * worst_t}, {"worst_rad", worst_r}};
      if (!json)
        std::printf(
            "  %-25s decimation %.0f: p50 %5.2f ms, p99 %5.2f ms, max %5.2f ms, p50 ratio %.2f; %zu tags, "
            "worst "
            "%.2f mm, %.4f rad against ground truth (%zu matched); median <= 5 ms: %s\n",
            roi ? "around the last tags," : "whole image every frame,", decimate, f.p50, f.p99, f.max,
            f.p50 / reference_p50(f.p50), tags.size(), 1e3 * worst_t, worst_r, matched,
            f.p50 <= 5.0 ? "met" : "MISSED");
    }
  if (json) std::cout << j.dump(2) << "\n";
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
  } catch (const std::exception& e) {
    std::cerr << "clearview bench: " << e.what() << "\n";
    return kExitFailure;
  }
  std::cerr
      << "usage: clearview bench qp|sim [--json]\n"
         "  qp   the three QP solvers on the QPs of a recorded controller run (median, p99, max, ratios)\n"
         "  sim  the real-time factor of the headless reach-behind-occluder simulation\n"
         "  track  AprilTag detection + pose on a recorded 640x480 frame (median, p99, max)\n";
  return kExitUsage;
}

}  // namespace clearview::app
