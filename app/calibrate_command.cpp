// clearview calibrate camera: the camera's intrinsics from images of a planar board (issue 33,
// docs/calibration.md).

#include "app/command_settings.h"
#include "app/commands.h"
#include "app/hand_eye_procedure.h"
#include "app/image_input.h"
#include "app/output_files.h"
#include "app/scenario.h"
#include "core/data_directory.h"
#include "core/number_parsing.h"
#include "robots/dual_arm_model.h"
#include "robots/robot_factory.h"
#include "tracking/camera_calibration.h"
#include "tracking/hand_eye.h"

#include <visp3/core/vpImage.h>
#include <boost/program_options.hpp>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

namespace clearview::app {
namespace {

namespace po = boost::program_options;
namespace fs = std::filesystem;

/// Frames of a printf-style pattern looked for from index 0 (or 1) on, and past a gap this long.
constexpr long kGapSearch = 100;
constexpr std::size_t kMaxImages = 1000;

po::options_description cameraOptions() {
  po::options_description options("clearview calibrate camera options");
  options.add_options()("help,h", "show this help")(
      "input", po::value<std::vector<std::string>>()->composing(),
      "an image, or a printf-style image pattern (grid36-%02d.pgm); repeatable")(
      "board", po::value<std::string>(),
      "KIND:COLSxROWS:SPACING: dots (a grid of dark dots), circles (OpenCV's asymmetric circle grid) or "
      "chessboard (its inner corners), spacing in m, e.g. dots:6x6:0.03")(
      "out", po::value<std::string>(),
      "write ViSP's camera XML here (both models; camera.calibration reads it)")(
      "camera-name", po::value<std::string>()->default_value("camera"), "the camera's name in the XML file");
  return options;
}

/// The image files of --input, in order (throws std::invalid_argument naming what is missing).
std::vector<std::string> inputFiles(const std::vector<std::string>& inputs) {
  std::vector<std::string> files;
  for (const std::string& input : inputs) {
    if (input.find('%') == std::string::npos) {
      if (!fs::is_regular_file(input)) throw std::invalid_argument("--input " + input + ": no such image");
      files.push_back(input);
      continue;
    }
    checkOutputName("--input", input);  // one %d conversion at most, as for every pattern
    long gap = 0;
    bool any = false;
    for (long i = 0; gap <= kGapSearch && files.size() <= kMaxImages; ++i) {
      const std::string name = frameFileName(input, i);
      if (fs::is_regular_file(name)) {
        files.push_back(name);
        any = true;
        gap = 0;
      } else if (any || i > 1) {
        ++gap;
      }
    }
    if (!any)
      throw std::invalid_argument("--input " + input + ": no image of this pattern exists (looked for " +
                                  frameFileName(input, 0) + " to " + frameFileName(input, kGapSearch) + ")");
  }
  if (files.size() > kMaxImages)
    throw std::invalid_argument("--input: more than " + std::to_string(kMaxImages) + " images");
  return files;
}

/// The board as found in the images: the views it was found whole in, which those are, which not.
struct BoardViews {
  std::vector<std::vector<Eigen::Vector2d>> views;
  std::vector<std::string> used, missed;
  int width = 0, height = 0;
};

/// Finds the board in every image (throws std::invalid_argument for an image of another size).
BoardViews findBoard(const std::vector<std::string>& files, const CalibrationBoard& board) {
  BoardViews f;
  for (const std::string& file : files) {
    vpImage<unsigned char> I;
    readImage(I, file);
    if (f.width == 0) {
      f.width = static_cast<int>(I.getWidth());
      f.height = static_cast<int>(I.getHeight());
    } else if (static_cast<int>(I.getWidth()) != f.width || static_cast<int>(I.getHeight()) != f.height) {
      throw std::invalid_argument(file + ": " + std::to_string(I.getWidth()) + " x " +
                                  std::to_string(I.getHeight()) + " px, the images before it " +
                                  std::to_string(f.width) + " x " + std::to_string(f.height) +
                                  ": one calibration is for one image size");
    }
    std::vector<Eigen::Vector2d> points;
    if (detectBoard(I, board, points)) {
      f.views.push_back(points);
      f.used.push_back(file);
    } else {
      f.missed.push_back(file);
      std::cout << file << ": the board (" << board.describe() << ") not found whole\n";
    }
  }
  return f;
}

int runCalibrateCamera(const std::vector<std::string>& args) {
  const po::options_description options = cameraOptions();
  po::variables_map vm;
  if (!readCommandLine(args, options, vm, "calibrate camera")) return kExitUsage;
  if (vm.count("help")) {
    std::cout << "usage: clearview calibrate camera --input PATTERN|IMAGE... --board KIND:COLSxROWS:SPACING "
                 "[--out camera.xml]\n"
                 "Finds the board in every image, calibrates the camera over all of them (ViSP's\n"
                 "vpCalibration: px, py, u0, v0, and ViSP's radial distortion kud, kdu) and prints the\n"
                 "reprojection RMS per image and over all. docs/calibration.md.\n\n"
              << options;
    return kExitOk;
  }
  std::vector<std::string> files;
  CalibrationBoard board;
  try {
    if (!vm.count("input")) throw std::invalid_argument("--input is needed (the board's images)");
    if (!vm.count("board")) throw std::invalid_argument("--board is needed, e.g. --board dots:6x6:0.03");
    board = CalibrationBoard::parse(vm["board"].as<std::string>());
    files = inputFiles(vm["input"].as<std::vector<std::string>>());
    if (vm.count("out")) checkOutputName("--out", vm["out"].as<std::string>());
  } catch (const std::exception& e) {
    std::cerr << "clearview calibrate camera: " << e.what() << "\n";
    return kExitUsage;
  }

  BoardViews found;
  try {
    found = findBoard(files, board);
  } catch (const std::exception& e) {
    std::cerr << "clearview calibrate camera: " << e.what() << "\n";
    return kExitUsage;
  }
  CameraCalibration c;
  try {
    c = calibrateCamera(found.views, board, found.width, found.height);
  } catch (const CalibrationError& e) {
    std::string names;
    for (const std::string& f : found.missed)
      names += (names.empty() ? "" : ", ") + f;
    std::cerr << "clearview calibrate camera: " << e.what()
              << (found.missed.empty() ? "" : "; the board was not found in " + names) << "\n";
    return kExitUsage;
  }
  for (size_t i = 0; i < found.used.size(); ++i)
    std::printf("%s: RMS %.3f px (with distortion %.3f px), board tilted %.1f deg\n", found.used[i].c_str(),
                c.view_rms_px[i], c.view_rms_distorted_px[i], c.view_tilt_deg[i]);
  std::printf(
      "%zu of %zu images used, %d x %d px\n"
      "without distortion: px %.2f  py %.2f  u0 %.2f  v0 %.2f  RMS %.3f px\n"
      "with distortion:    px %.2f  py %.2f  u0 %.2f  v0 %.2f  kud %.5f  kdu %.5f  RMS %.3f px\n",
      found.used.size(), files.size(), found.width, found.height, c.camera.px, c.camera.py, c.camera.u0,
      c.camera.v0, c.rms_px, c.camera_distorted.px, c.camera_distorted.py, c.camera_distorted.u0,
      c.camera_distorted.v0, c.kud, c.kdu, c.rms_distorted_px);
  if (vm.count("out")) {
    const std::string out = vm["out"].as<std::string>();
    try {
      writeCameraXml(out, vm["camera-name"].as<std::string>(), c);
      checkWritten(out);
    } catch (const std::exception& e) {
      std::cerr << "clearview calibrate camera: " << e.what() << "\n";
      return kExitFailure;
    }
    std::printf("wrote %s (camera '%s'; camera.calibration = %s reads its model without distortion)\n",
                out.c_str(), vm["camera-name"].as<std::string>().c_str(), out.c_str());
  }
  return kExitOk;
}

po::options_description handEyeOptions() {
  po::options_description options("clearview calibrate hand-eye options");
  options.add_options()("help,h", "show this help")(
      "robot", po::value<std::string>(),
      "sim: the simulated YuMi takes the poses; egm: an ABB YuMi over EGM (so far only clearview fake-egm, "
      "with --camera rendered)")(
      "camera", po::value<std::string>()->default_value("rendered"),
      "rendered: the simulated camera's images of the board at the robot's joint feedback")(
      "egm.host", po::value<std::string>()->default_value("127.0.0.1"),
      "egm: the robot controller's address")("egm.port_left", po::value<int>()->default_value(6511),
                                             "egm: UDP port of the left arm's channel")(
      "egm.port_right", po::value<int>()->default_value(6512), "egm: UDP port of the right arm's channel")(
      "egm.watchdog_ms", po::value<double>()->default_value(50.0),
      "egm: no accepted datagram for this long (8..1000 ms): fault, stop")(
      "pairs", po::value<std::string>(),
      "instead of --robot: a CSV of recorded pose pairs (--save-pairs writes one), solved offline")(
      "scenario", po::value<std::string>(),
      "scenario: robot model, camera, table (default reach-behind-occluder)")(
      "set", po::value<std::vector<std::string>>()->composing(), "override a scenario key: --set key=value")(
      "poses", po::value<int>()->default_value(16), "views of the board to take (3..100)")(
      "mount-error", po::value<std::string>(),
      "sim: \"dx dy dz rx ry rz\" (m, degrees about x, y, z of the optical frame): the simulated camera sits "
      "this far off the robot file's mount")("table-offset", po::value<double>()->default_value(0.0),
                                             "sim: m, the simulated table above the scenario's")(
      "image-noise", po::value<double>()->default_value(2.0),
      "sim: grey levels of noise on the rendered images")("save-pairs", po::value<std::string>(),
                                                          "write the pose pairs taken as CSV (for --pairs)")(
      "out", po::value<std::string>(),
      "write the mount file here (camera.mount = FILE in a scenario reads it)")("quiet",
                                                                                "no progress display");
  return options;
}

/// A transform from (tx ty tz) and a theta-u rotation (rad), and back.
Eigen::Isometry3d fromThetaU(const double* v) {
  const Eigen::Vector3d tu(v[3], v[4], v[5]);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (tu.norm() > 1e-15) T.linear() = Eigen::AngleAxisd(tu.norm(), tu.normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return T;
}
std::array<double, 6> toThetaU(const Eigen::Isometry3d& T) {
  const Eigen::AngleAxisd a(T.linear());
  const Eigen::Vector3d tu = a.angle() * a.axis();
  return {T.translation().x(), T.translation().y(), T.translation().z(), tu.x(), tu.y(), tu.z()};
}

constexpr const char* kPairsHeader =
    "bMe_tx,bMe_ty,bMe_tz,bMe_tux,bMe_tuy,bMe_tuz,cMo_tx,cMo_ty,cMo_tz,cMo_tux,cMo_tuy,cMo_tuz";

std::vector<HandEyePair> readPairs(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw SettingsError(file + ": cannot open the pose pairs");
  std::string line;
  if (!std::getline(in, line) || line.rfind(kPairsHeader, 0) != 0)
    throw SettingsError(file + ": line 1: expected the header " + std::string(kPairsHeader));
  std::vector<HandEyePair> pairs;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    std::istringstream row(line);
    double v[12];
    std::string cell;
    for (int i = 0; i < 12; ++i)
      if (!std::getline(row, cell, ',') || !parseFiniteNumber(cell, v[i]))
        throw SettingsError(file + ": line " + std::to_string(n) + ": expected 12 numbers (" + kPairsHeader +
                            "; m and theta-u rad)");
    pairs.push_back({fromThetaU(v), fromThetaU(v + 6)});
  }
  return pairs;
}

void writePairs(const std::string& file, const std::vector<HandEyePair>& pairs) {
  std::ofstream out(file);
  out.precision(10);
  out << kPairsHeader << "\n";
  for (const HandEyePair& p : pairs) {
    const auto a = toThetaU(p.bMe), b = toThetaU(p.cMo);
    for (int i = 0; i < 6; ++i)
      out << a[static_cast<size_t>(i)] << ",";
    for (int i = 0; i < 6; ++i)
      out << b[static_cast<size_t>(i)] << (i < 5 ? "," : "\n");
  }
  closeChecked(out, file);
}

void writeMountFile(const std::string& file, const HandEyeResult& r, double table_height, size_t poses) {
  std::ofstream out(file);
  const auto m = toThetaU(r.eMc);
  char line[512];
  const std::time_t now = std::time(nullptr);
  char date[32];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M", std::localtime(&now));
  std::snprintf(
      line, sizeof line,
      "# clearview calibrate hand-eye, %s: %zu poses, the board's place consistent to %.2f mm and %.3f "
      "degrees RMS.\n"
      "# camera.lMc: the camera's optical frame in the camera arm's last joint frame (m; theta-u "
      "rotation, rad).\n"
      "# table.height: the table's plane in the base frame (m), from the board lying on it.\n"
      "camera.lMc = \"%.6f %.6f %.6f %.7f %.7f %.7f\"\ntable.height = %.6f\n",
      date, poses, r.rms_mm, r.rms_deg, m[0], m[1], m[2], m[3], m[4], m[5], table_height);
  out << line;
  closeChecked(out, file);
}

/// The simulated procedure's options (throws std::invalid_argument naming the option at fault).
HandEyeSimOptions handEyeSimOptions(const po::variables_map& vm, bool simulated) {
  HandEyeSimOptions sim;
  if (simulated && vm["robot"].as<std::string>() != "sim" && vm["robot"].as<std::string>() != "egm")
    throw std::invalid_argument("--robot " + vm["robot"].as<std::string>() + ": expected sim or egm");
  if (vm["camera"].as<std::string>() != "rendered")
    throw std::invalid_argument("--camera " + vm["camera"].as<std::string>() +
                                ": only rendered so far (a live camera's board poses: record the pairs with "
                                "clearview track and solve them with --pairs)");
  if (!(vm["egm.watchdog_ms"].as<double>() >= 8 && vm["egm.watchdog_ms"].as<double>() <= 1000))
    throw std::invalid_argument("--egm.watchdog_ms: expected 8..1000");
  for (const char* port : {"egm.port_left", "egm.port_right"})
    if (vm[port].as<int>() < 1 || vm[port].as<int>() > 65535)
      throw std::invalid_argument(std::string("--") + port + " " + std::to_string(vm[port].as<int>()) +
                                  ": expected 1..65535");
  sim.poses = vm["poses"].as<int>();
  if (sim.poses < 3 || sim.poses > 100)
    throw std::invalid_argument("--poses " + std::to_string(sim.poses) + ": expected 3..100");
  if (vm.count("mount-error"))
    sim.mount_error = parseMountError("--mount-error '" + vm["mount-error"].as<std::string>() + "'",
                                      vm["mount-error"].as<std::string>());
  sim.table_offset = vm["table-offset"].as<double>();
  sim.image_noise = vm["image-noise"].as<double>();
  if (!(std::abs(sim.table_offset) <= 0.1) || !(sim.image_noise >= 0 && sim.image_noise <= 50))
    throw std::invalid_argument("--table-offset must be within 0.1 m, --image-noise 0..50 grey levels");
  sim.progress = !vm.count("quiet");
  return sim;
}

/// An EGM session on both arms, waited for up to 5 s.
std::unique_ptr<Robot> connectEgm(const po::variables_map& vm, const Scenario& sc) {
  RobotSetup setup;
  setup.q0 = sc.q0;
  setup.egm.robot_host = vm["egm.host"].as<std::string>();
  setup.egm.port_left = vm["egm.port_left"].as<int>();
  setup.egm.port_right = vm["egm.port_right"].as<int>();
  setup.egm.watchdog = vm["egm.watchdog_ms"].as<double>() * 1e-3;
  std::unique_ptr<Robot> egm = createRobot("egm", loadRobotModel(sc), setup);
  const auto t0 = std::chrono::steady_clock::now();
  while (!egm->connected()) {
    if (std::chrono::steady_clock::now() - t0 > std::chrono::seconds(5))
      throw std::runtime_error("no EGM session on both arms within 5 s from " + setup.egm.robot_host +
                               " (ports " + std::to_string(setup.egm.port_left) + ", " +
                               std::to_string(setup.egm.port_right) + ")");
    std::this_thread::sleep_for(std::chrono::milliseconds(4));
  }
  return egm;
}

/// The poses' residuals and the mount, the board's and the table's place (and the errors against the
/// simulated camera's, when it was simulated).
void printHandEye(const HandEyeResult& r, const std::vector<HandEyePair>& pairs, double table,
                  const HandEyeSimRun* simulated) {
  for (size_t i = 0; i < pairs.size(); ++i)
    std::printf("pose %zu: the board %.2f mm, %.3f deg from the mean\n", i + 1, r.residual_mm[i],
                r.residual_deg[i]);
  const auto m = toThetaU(r.eMc);
  std::printf(
      "%zu poses, the board's place consistent to %.2f mm and %.3f deg RMS, rotation axes %.0f deg apart\n"
      "eMc: t %.4f %.4f %.4f m, theta-u %.5f %.5f %.5f rad\n"
      "table height %.4f m\n",
      pairs.size(), r.rms_mm, r.rms_deg, r.axis_spread_deg, m[0], m[1], m[2], m[3], m[4], m[5], table);
  if (simulated) {
    const Eigen::Isometry3d d = simulated->true_eMc.inverse() * r.eMc;
    std::printf("against the simulated camera: %.3f mm, %.4f deg; table %.3f mm\n",
                1000 * d.translation().norm(), Eigen::AngleAxisd(d.linear()).angle() * 180 / M_PI,
                1000 * (table - simulated->true_table_height));
  }
}

/// Takes the poses with the simulated robot or over EGM and keeps their pairs (saved when asked); the exit
/// code when that failed (said on stderr).
std::optional<int> takePoses(const po::variables_map& vm, const Scenario& sc, HandEyeSimOptions& sim,
                             HandEyeSimRun& run, std::vector<HandEyePair>& pairs) {
  try {
    std::unique_ptr<Robot> egm;
    if (vm["robot"].as<std::string>() == "egm") {
      egm = connectEgm(vm, sc);
      sim.robot = egm.get();
    }
    run = runHandEyeSim(sc, sim);
  } catch (const std::exception& e) {
    std::cerr << "clearview calibrate hand-eye: " << e.what() << "\n";
    return kExitFailure;
  }
  pairs = run.pairs;
  for (const std::string& s : run.skipped)
    std::cout << s << "\n";
  if (vm.count("save-pairs")) {
    try {
      writePairs(vm["save-pairs"].as<std::string>(), pairs);
    } catch (const std::exception& e) {
      std::cerr << "clearview calibrate hand-eye: " << e.what() << "\n";
      return kExitFailure;
    }
  }
  return std::nullopt;
}

int runCalibrateHandEye(const std::vector<std::string>& args) {
  const po::options_description options = handEyeOptions();
  po::variables_map vm;
  if (!readCommandLine(args, options, vm, "calibrate hand-eye")) return kExitUsage;
  if (vm.count("help")) {
    std::cout << "usage: clearview calibrate hand-eye --robot sim [--poses N] [--out mount.ini]\n"
                 "       clearview calibrate hand-eye --pairs pairs.csv [--out mount.ini]\n"
                 "Moves the camera arm through views of the calibration board on the table\n"
                 "(data/scenes/calibration-board.json), records the joint feedback and the board's pose in\n"
                 "each, and solves for the camera's mount on the arm and the board's (the table's) place.\n"
                 "docs/calibration.md.\n\n"
              << options;
    return kExitOk;
  }
  Scenario sc;
  HandEyeSimOptions sim;
  std::vector<HandEyePair> pairs;
  HandEyeSimRun run;
  const bool simulated = vm.count("robot") > 0;
  try {
    if (simulated == (vm.count("pairs") > 0))
      throw std::invalid_argument("give --robot sim (take the poses) or --pairs FILE (solve recorded ones)");
    sim = handEyeSimOptions(vm, simulated);
    if (vm.count("out")) checkOutputName("--out", vm["out"].as<std::string>());
    if (vm.count("save-pairs")) checkOutputName("--save-pairs", vm["save-pairs"].as<std::string>());
    const std::string scenario =
        vm.count("scenario")
            ? vm["scenario"].as<std::string>()
            : (fs::path(dataDirectory()) / "scenarios" / "reach-behind-occluder.ini").string();
    const std::vector<std::string> sets =
        vm.count("set") ? vm["set"].as<std::vector<std::string>>() : std::vector<std::string>();
    rejectRepeatedSets(sets);
    sc = loadScenario(scenario, sets);
    if (!simulated) pairs = readPairs(vm["pairs"].as<std::string>());
  } catch (const std::exception& e) {
    std::cerr << "clearview calibrate hand-eye: " << e.what() << "\n";
    return kExitUsage;
  }
  if (simulated)
    if (const std::optional<int> exit_code = takePoses(vm, sc, sim, run, pairs)) return *exit_code;
  HandEyeResult r;
  try {
    r = solveHandEye(pairs);
  } catch (const CalibrationError& e) {
    std::cerr << "clearview calibrate hand-eye: " << e.what() << "\n";
    return kExitUsage;
  }
  // The board's frame is at its middle (the tags on its top give it): the table is half its thickness lower.
  const double table = r.bMo.translation().z() - calibrationBoardThickness() / 2;
  printHandEye(r, pairs, table, simulated ? &run : nullptr);
  if (vm.count("out")) {
    try {
      writeMountFile(vm["out"].as<std::string>(), r, table, pairs.size());
    } catch (const std::exception& e) {
      std::cerr << "clearview calibrate hand-eye: " << e.what() << "\n";
      return kExitFailure;
    }
    std::printf("wrote %s (camera.mount = %s in a scenario uses it)\n", vm["out"].as<std::string>().c_str(),
                vm["out"].as<std::string>().c_str());
  }
  return kExitOk;
}

}  // namespace

int runCalibrateCommand(const std::vector<std::string>& args) {
  const std::string usage =
      "usage: clearview calibrate camera --input PATTERN --board KIND:COLSxROWS:SPACING [--out camera.xml]\n"
      "       clearview calibrate hand-eye --robot sim|--pairs FILE [--poses N] [--out mount.ini]\n";
  if (args.empty() || args.front() == "--help" || args.front() == "-h") {
    (args.empty() ? std::cerr : std::cout) << usage;
    return args.empty() ? kExitUsage : kExitOk;
  }
  if (args.front() == "camera") return runCalibrateCamera({args.begin() + 1, args.end()});
  if (args.front() == "hand-eye") return runCalibrateHandEye({args.begin() + 1, args.end()});
  std::cerr << "clearview calibrate: unknown target '" << args.front() << "' (camera, hand-eye)\n" << usage;
  return kExitUsage;
}

}  // namespace clearview::app
