#include "app/bench_tick.h"
#include "app/commands.h"
#include "app/scenario.h"
#include "app/sim_runner.h"
#include "core/data_directory.h"
#include "core/statistics.h"
#include "robots/robot_description.h"
#include "servo/qp_solver.h"
#include "tracking/apriltag_detector.h"
#include "tracking/scene.h"
#include "tracking/scene_renderer.h"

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
    const SimSummary s = runSimulation(sc, opt);
    f.rtf.push_back(s.sim_time_s / s.wall_time_s);
    f.render_ms_p50 = std::max(f.render_ms_p50, s.render_ms_p50);
    f.vision_ms_p50 = std::max(f.vision_ms_p50, s.vision_ms_p50);
    f.success = f.success && s.success();
    f.collision_ticks += s.collision_ticks;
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
      {"truth_default", "reach-behind-occluder, truth vision", "reach-behind-occluder", {}, 3, 50},
      {"truth_cluttered",
       "cluttered-table (8 boxes, collision on), truth vision",
       "cluttered-table",
       {},
       3,
       100},
      {"rendered_visp",
       "reach-behind-occluder, rendered by vpImageSimulator",
       "reach-behind-occluder",
       {"vision.source=rendered", "vision.renderer=visp"},
       1,
       0},
      {"rendered",
       "reach-behind-occluder, rendered (scan-line)",
       "reach-behind-occluder",
       {"vision.source=rendered"},
       3,
       10},
      {"rendered_noise_visp",
       "the same, image noise 3, vpImageSimulator",
       "reach-behind-occluder",
       {"vision.source=rendered", "vision.image_noise=3", "vision.renderer=visp"},
       1,
       0},
      {"rendered_noise",
       "the same, image noise 3, scan-line",
       "reach-behind-occluder",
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

/// The detector on the synthetic camera's frames of the table-top scene (20 viewpoints around the goal and
/// the occluder, 30-45 cm away), clean and with image noise and blur, side by side: time per frame, tags
/// found, and the corners' error against the rendered truth.
void benchNoisyFrames(bool json, nlohmann::json& j) {
  const Scene scene = loadScene((fs::path(dataDirectory()) / "scenes" / "tabletop.json").string());
  const CameraIntrinsics cam = loadCameraCalibration(
      (fs::path(dataDirectory()) / "cameras" / "webcam-640x480.xml").string(), "webcam");
  std::map<int, double> sizes;
  std::map<int, std::array<Eigen::Vector3d, 4>> world_corners;
  auto at = [](const Eigen::Vector3d& p) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = p;
    return T;
  };
  const std::map<ObjectRole, Eigen::Isometry3d> poses = {{ObjectRole::goal, at({0.40, 0.10, 0.02})},
                                                         {ObjectRole::occluder, at({0.44, 0.19, 0.06})}};
  for (const auto& [role, wMo] : poses)
    for (const SceneTag& t : scene.find(role)->tags) {
      sizes[t.id] = t.size;
      auto c = t.corners();
      for (auto& p : c)
        p = wMo * p;
      world_corners[t.id] = c;
    }
  if (!json) std::printf("Rendered table-top frames (synthetic camera, 640x480, 20 viewpoints, 3 passes):\n");
  double clean_p50 = 0;
  for (const auto& [noise, blur] :
       std::vector<std::pair<double, double>>{{0, 0}, {3, 0}, {3, 0.7}, {8, 1.5}}) {
    SceneRenderer::Config rc;
    rc.noise_sigma = noise;
    rc.blur_sigma_px = blur;
    SceneRenderer renderer(cam, scene.family, rc);
    for (const auto& [role, wMo] : poses) {
      const SceneObject& o = *scene.find(role);
      renderer.setPose(renderer.addObject(o.model, o.tags), wMo);
    }
    std::vector<vpImage<unsigned char>> frames(20);
    std::vector<Eigen::Isometry3d> wMc(frames.size());
    for (size_t i = 0; i < frames.size(); ++i) {
      const double a = 0.3 * static_cast<double>(i);
      const Eigen::Vector3d eye(0.40 + 0.3 * std::cos(a), 0.10 + 0.3 * std::sin(a), 0.30 + 0.005 * i);
      const Eigen::Vector3d z = (Eigen::Vector3d(0.42, 0.14, 0.04) - eye).normalized();
      const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
      wMc[i].setIdentity();
      wMc[i].linear() << x, z.cross(x), z;
      wMc[i].translation() = eye;
      renderer.render(wMc[i], frames[i]);
    }
    AprilTagDetector detector(scene.family, 0.03, cam, sizes);
    std::vector<double> ms;
    long tags = 0, corners = 0;
    double squared = 0;
    for (int pass = 0; pass < 3; ++pass)
      for (size_t i = 0; i < frames.size(); ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        const std::vector<TagDetection> found = detector.detect(frames[i]);
        ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        if (pass > 0) continue;
        tags += static_cast<long>(found.size());
        for (const TagDetection& d : found) {
          const auto it = world_corners.find(d.id);
          if (it == world_corners.end()) continue;
          for (int k = 0; k < 4; ++k) {
            const CameraIntrinsics::Projection p =
                cam.project(wMc[i].inverse() * it->second[static_cast<size_t>(k)], 0.0);
            squared += (d.corners[static_cast<size_t>(k)] - p.uv).squaredNorm();
            ++corners;
          }
        }
      }
    const Figures f = figures(ms, 0);
    if (clean_p50 == 0) clean_p50 = f.p50;
    const double rms = corners ? std::sqrt(squared / static_cast<double>(corners)) : 0.0;
    const double per_frame = static_cast<double>(tags) / static_cast<double>(frames.size());
    char key[64];
    std::snprintf(key, sizeof key, "rendered_noise_%.0f_blur_%.1f", noise, blur);
    j[key] = {{"p50_ms", f.p50},
              {"p99_ms", f.p99},
              {"max_ms", f.max},
              {"tags_per_frame", per_frame},
              {"corner_rms_px", rms}};
    if (!json)
      std::printf(
          "  noise sigma %.0f, blur %.1f px: p50 %5.2f ms, p99 %5.2f ms, max %5.2f ms, p50 ratio to clean "
          "%.2f; "
          "%.1f tags per frame, corners %.2f px RMS from the truth; 20 Hz (p99 <= 50 ms): %s\n",
          noise, blur, f.p50, f.p99, f.max, f.p50 / clean_p50, per_frame, rms,
          f.p99 <= 50.0 ? "met" : "MISSED");
  }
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
  benchNoisyFrames(json, j);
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
