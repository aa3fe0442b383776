// clearview: occlusion-free visual servoing for shared-autonomy teleoperation of a dual-arm robot.

#include "app/commands.h"

#include <exception>
#include <iostream>
#include <string>
#include <vector>

namespace {

void printUsage(std::ostream& out) {
  out << "usage: clearview <command> [options]\n"
         "\n"
         "commands:\n"
         "  sim     run the shared-autonomy controller on the simulated YuMi (the main job)\n"
         "  run     run it in real time on a robot: the simulated YuMi, or an ABB YuMi over EGM\n"
         "  fake-egm  a stand-in ABB robot controller speaking EGM, for `run --robot egm` without a robot\n"
         "  sweep   run a randomised family of scenes with several controllers and report the rates\n"
         "  model   print a robot model summary and the tool0/TCP/camera poses at a joint vector\n"
         "  track   detect AprilTags and estimate their poses in an image, image sequence or video\n"
         "  calibrate  `calibrate camera`: intrinsics from board images; `calibrate hand-eye`: the camera's\n"
         "            mount on the arm and the table's height\n"
         "  bench   benchmarks: `bench qp` (QP solvers), `bench sim` (simulation real-time factor)\n"
         "\n"
         "`clearview <command> --help` describes a command's options.\n";
}

}  // namespace

int main(int argc, char** argv) {
  using namespace clearview::app;
  if (argc < 2) {
    printUsage(std::cerr);
    return kExitUsage;
  }
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  if (command == "-h" || command == "--help" || command == "help") {
    printUsage(std::cout);
    return kExitOk;
  }
  // Each command reports its own errors; this is the last word for what escapes them (the data directory
  // looked up before a command's own parsing, for one): a message and exit 2, never an abort.
  try {
    if (command == "model") return runModelCommand(args);
    if (command == "sim") return runSimCommand(args);
    if (command == "bench") return runBenchCommand(args);
    if (command == "track") return runTrackCommand(args);
    if (command == "run") return runRunCommand(args);
    if (command == "fake-egm") return runFakeEgmCommand(args);
    if (command == "sweep") return runSweepCommand(args);
    if (command == "calibrate") return runCalibrateCommand(args);
  } catch (const std::exception& e) {
    std::cerr << "clearview " << command << ": " << e.what() << "\n";
    return kExitUsage;
  }
  std::cerr << "clearview: unknown command '" << command << "'\n\n";
  printUsage(std::cerr);
  return kExitUsage;
}
