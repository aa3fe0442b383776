#include "app/command_settings.h"
#include "app/commands.h"
#include "app/interrupt.h"
#include "app/output_files.h"
#include "app/sim_runner.h"
#include "core/data_directory.h"
#include "core/settings.h"
#include "robots/robot_description.h"

#include <boost/program_options.hpp>

#include <atomic>
#include <ctime>
#include <filesystem>
#include <iostream>

namespace clearview::app {
namespace {

namespace po = boost::program_options;
namespace fs = std::filesystem;

std::string timestamp() {
  const std::time_t now = std::time(nullptr);
  char text[32];
  std::strftime(text, sizeof text, "%Y%m%d-%H%M%S", std::localtime(&now));
  return text;
}

/// The run's options from the command line (its output files unchecked: runSimCommand checks them).
SimOptions simOptions(const po::variables_map& vm, const Scenario& scenario) {
  SimOptions opt;
  opt.out_dir = vm.count("out") ? vm["out"].as<std::string>()
                                : (fs::path("runs") / (scenario.name + "-" + timestamp())).string();
  opt.progress = !vm.count("quiet");
  opt.plots = !vm.count("no-plots");
  opt.stop = &stopOnInterrupt();
  opt.live = !vm.count("headless");
  if (vm.count("record")) opt.record = vm["record"].as<std::string>();
  if (vm.count("record-camera")) opt.record_camera = vm["record-camera"].as<std::string>();
  if (vm.count("mcap"))
    opt.mcap = vm["mcap"].as<std::string>().empty() ? (fs::path(opt.out_dir) / "run.mcap").string()
                                                    : vm["mcap"].as<std::string>();
  return opt;
}

/// The console's account of a run: the verdict, the states and the figures that judge it, then where its
/// files are.
void printResult(const RunSummary& s, const SimOptions& opt) {
  const TruthFigures& truth = s.truth.value();  // `sim` runs the simulated robot: its world is there
  std::cout << (s.success() ? "success" : "FAILED") << (s.run.unsafe ? " (UNSAFE: a safety layer off)" : "")
            << ": states ";
  for (const auto& st : s.control.states)
    std::cout << st;
  std::cout << "  goal " << (truth.goal_reached ? "reached" : "not reached");
  if (truth.goal_reached) std::cout << " at " << truth.time_to_goal_s << " s";
  std::cout << "  occluded ticks " << truth.occluded_ticks << "  collision ticks " << truth.collision_ticks
            << "  fov exits " << truth.fov_exit_ticks << "  limit violations " << s.run.joint_limit_violations
            << "  qp failures " << s.control.qp_failures << "\n";
  if (truth.collision_ticks > 0) {
    std::cout << "collisions:";
    for (const auto& [pair, ticks] : truth.collision_ticks_by_pair)
      if (ticks > 0) std::cout << " " << pair << " " << ticks << " ticks";
    std::cout << "\n";
  }
  if (s.vision.source == toString(VisionSourceKind::rendered))
    std::cout << "vision: " << s.vision.frames << " frames, goal found in " << s.vision.goal_seen_frames
              << " (" << s.vision.goal_found_when_detectable << " of the " << s.vision.goal_detectable_frames
              << " showing one of its tags), occluder in " << s.vision.occluder_seen_frames << " ("
              << s.vision.occluder_found_when_detectable << " of " << s.vision.occluder_detectable_frames
              << "); goal vertex error p50 " << s.vision.goal_error_px_p50 << " px, max "
              << s.vision.goal_error_px_max << " px; tracker " << s.vision.tracker_ms_p50
              << " ms p50, render " << s.vision.render_ms_p50 << " ms; camera held " << s.control.hold_ticks
              << " ticks\n";
  std::cout << "solve p50 " << s.control.solve_p50_us << " us, p99 " << s.control.solve_p99_us
            << " us; real-time factor " << (s.run.wall_time_s > 0 ? s.run.sim_time_s / s.run.wall_time_s : 0)
            << (s.run.interrupted ? " (interrupted)" : "") << "\nresults in " << opt.out_dir
            << "/ (summary.json, log.csv, scene.png, camera_view.png"
            << (opt.plots ? ", image_trails.png, velocities.png, states.png" : "") << ")\n";
}

}  // namespace

int runSimCommand(const std::vector<std::string>& args) {
  const std::string default_scenario =
      (fs::path(dataDirectory()) / "scenarios" / "reach-behind-occluder.ini").string();
  po::options_description options("clearview sim options");
  options.add_options()("help,h", "show this help")(
      "scenario", po::value<std::string>()->default_value(default_scenario), "scenario file (INI)")(
      "out", po::value<std::string>(), "run directory (default: runs/<scenario>-<date>-<time>)")(
      "set", po::value<std::vector<std::string>>()->composing(), "override a scenario key: --set key=value")(
      "headless", "do not open a live view")("no-plots", "do not render the PNG plots")(
      "record", po::value<std::string>(),
      "write the camera view with its overlays as a video (.avi, .mp4, .mpeg) or an image sequence "
      "(e.g. view%04d.png)")(
      "record-camera", po::value<std::string>(),
      "write the synthetic camera's raw images likewise (with vision.source=rendered), e.g. to try "
      "clearview track on them")(
      "mcap", po::value<std::string>()->implicit_value(""),
      "write the run as an MCAP file for Foxglove, Rerun or PlotJuggler (docs/viewing.md): FILE.mcap, or "
      "run.mcap in the run directory when no FILE is given")("quiet", "no progress display");
  po::variables_map vm;
  if (!readCommandLine(args, options, vm, "sim")) return kExitUsage;
  if (vm.count("help")) {
    std::cout
        << "usage: clearview sim [--scenario FILE] [--headless] [--out DIR] [--record FILE] [--set "
           "key=value]...\n"
           "Runs the shared-autonomy controller on the simulated YuMi through a scenario and writes\n"
           "log.csv, summary.json and PNG plots into the run directory. Scenario keys: docs/scenarios.md.\n\n"
        << options;
    return kExitOk;
  }
  Scenario scenario;
  try {
    const std::vector<std::string> sets =
        vm.count("set") ? vm["set"].as<std::vector<std::string>>() : std::vector<std::string>();
    rejectRepeatedSets(sets);
    scenario = loadScenario(vm["scenario"].as<std::string>(), sets);
    if (scenario.vision_source == VisionSourceKind::camera)
      throw std::invalid_argument(
          "vision.source = camera: a real camera runs in real time, with clearview run");
  } catch (const std::exception& e) {
    std::cerr << "clearview sim: " << e.what() << "\n";
    return kExitUsage;
  }
  const SimOptions opt = simOptions(vm, scenario);
  try {
    if (vm.count("mcap") && !vm["mcap"].as<std::string>().empty())
      checkMcapOutputName("--mcap '" + opt.mcap + "'", opt.mcap, opt.out_dir);
    if (!opt.record.empty()) checkImageOutputName("--record", opt.record, false);
    if (!opt.record_camera.empty()) checkImageOutputName("--record-camera", opt.record_camera, false);
    if (!opt.record_camera.empty() && scenario.vision_source != VisionSourceKind::rendered)
      throw SettingsError("--record-camera '" + opt.record_camera +
                          "' needs vision.source = rendered (it is " + toString(scenario.vision_source) +
                          ": there is no camera image to record)");
  } catch (const std::exception& e) {
    std::cerr << "clearview sim: " << e.what() << "\n";
    return kExitUsage;
  }
  try {
    std::cerr << "clearview sim: scenario " << scenario.file << " (" << toString(scenario.controller.mode)
              << ", " << toString(scenario.controller.occlusion) << " occlusion constraint, "
              << scenario.controller.solver << ")\n";
    const RunSummary s = runSimulation(scenario, opt);
    printResult(s, opt);
    if (!opt.mcap.empty()) std::cout << "MCAP: " << opt.mcap << " (docs/viewing.md)\n";
    return s.run.interrupted ? kExitFailure : kExitOk;
  } catch (const std::exception& e) {
    std::cerr << "clearview sim: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace clearview::app
