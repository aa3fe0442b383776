// `clearview run`: the shared-autonomy controller on a robot in real time, the simulated YuMi or an ABB
// YuMi over EGM; and `clearview fake-egm`, a stand-in robot controller speaking EGM on this machine, so that
// `clearview run --robot egm` can be exercised without a robot.

#include "app/commands.h"
#include "app/interrupt.h"
#include "app/scenario.h"
#include "app/settings.h"
#include "app/sim_runner.h"
#include "core/data_directory.h"
#include "robots/egm_robot.h"
#include "robots/fake_egm_controller.h"
#include "robots/robot_factory.h"
#include "teleop/keyboard_master.h"
#include "teleop/master_factory.h"

#include <boost/program_options.hpp>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <thread>

#include <arpa/inet.h>

namespace clearview::app {
namespace {

namespace po = boost::program_options;
namespace fs = std::filesystem;

std::string defaultScenario() {
  return (fs::path(dataDirectory()) / "scenarios" / "reach-behind-occluder.ini").string();
}

/// Reads the command line, then the --config file (INI, the same keys; the command line wins).
bool parse(const std::vector<std::string>& args, po::options_description& options, po::variables_map& vm,
           const char* command) {
  try {
    po::store(po::command_line_parser(args).options(options).run(), vm);
    if (vm.count("config")) {
      const std::string file = vm["config"].as<std::string>();
      if (!fs::is_regular_file(file)) throw std::invalid_argument("--config " + file + ": no such file");
      po::store(po::parse_config_file<char>(file.c_str(), options), vm);
    }
    po::notify(vm);
  } catch (const std::exception& e) {
    std::cerr << "clearview " << command << ": " << e.what() << "\n";
    return false;
  }
  return true;
}

int checkedPort(const po::variables_map& vm, const char* key, int lowest = 1) {
  const int p = vm[key].as<int>();
  if (p < lowest || p > 65535)
    throw std::invalid_argument(std::string(key) + " = " + std::to_string(p) + ": not a UDP port (" +
                                std::to_string(lowest) + "..65535)");
  return p;
}

po::options_description runOptions() {
  po::options_description options("clearview run options (also as KEY = VALUE lines of a --config file)");
  options.add_options()("help,h", "show this help")("config", po::value<std::string>(),
                                                    "configuration file (INI)")(
      "robot", po::value<std::string>()->default_value("sim"), kRobotNames)(
      "scenario", po::value<std::string>()->default_value(defaultScenario()),
      "scenario: the world, the operator and the controller's parameters")(
      "set", po::value<std::vector<std::string>>()->composing(), "override a scenario key: --set key=value")(
      "out", po::value<std::string>(), "run directory (default: runs/run-<scenario>)")(
      "egm.host", po::value<std::string>()->default_value("127.0.0.1"),
      "the robot controller's IPv4 address")("egm-host", po::value<std::string>(), "the same as --egm.host")(
      "egm.bind", po::value<std::string>()->default_value("0.0.0.0"), "the address to listen on")(
      "egm.port_left", po::value<int>()->default_value(6511), "UDP port of the left arm's EGM channel")(
      "egm.port_right", po::value<int>()->default_value(6512), "UDP port of the right arm's EGM channel")(
      "egm.robot_port_left", po::value<int>()->default_value(0),
      "the left arm's UDP source port on the robot (its UDPUC Local Port Number); 0: any, a new session "
      "from another port is taken only after the old one fell silent")(
      "egm.robot_port_right", po::value<int>()->default_value(0), "the same for the right arm")(
      "egm.watchdog_ms", po::value<double>()->default_value(50),
      "no accepted datagram for this long: fault, stop")("egm.connect_s",
                                                         po::value<double>()->default_value(5),
                                                         "wait this long for both arms' first datagrams")(
      "master", po::value<std::string>()->default_value("scripted"),
      "scripted (the scenario's operator), keyboard (in the live window: d/a, s/w, f/r nudge the handle, c "
      "recentres, space toggles the dead-man) or gamepad[:N] (SDL2 game controller N, default 0: left stick "
      "in the image plane, right stick along the optical axis, right shoulder button held = dead-man) or "
      "spacemouse[:SOCKET] (3Dconnexion SpaceMouse through spacenavd, default socket /var/run/spnav.sock: "
      "the "
      "cap's translation moves the tool, button 0 held = dead-man)")(
      "screenshot", po::value<std::string>(), "grab the live window into this PNG at the end")(
      "headless", "no live view")("quiet", "no progress display");
  return options;
}

/// What `run` was asked for, checked.
struct RunRequest {
  Scenario scenario;
  std::string robot_kind, master;
  EgmConfig egm;
  double connect_s = 0;
};

/// Throws std::invalid_argument (or the scenario's SettingsError) naming the key and value at fault.
RunRequest readRunRequest(const po::variables_map& vm) {
  RunRequest r;
  r.robot_kind = vm["robot"].as<std::string>();
  checkRobotName(r.robot_kind);
  const std::vector<std::string> sets =
      vm.count("set") ? vm["set"].as<std::vector<std::string>>() : std::vector<std::string>();
  r.scenario = loadScenario(vm["scenario"].as<std::string>(), sets);
  EgmConfig& egm = r.egm;
  egm.robot_host = vm.count("egm-host") ? vm["egm-host"].as<std::string>() : vm["egm.host"].as<std::string>();
  egm.bind_host = vm["egm.bind"].as<std::string>();
  for (const auto& [key, host] : {std::pair<const char*, std::string>{"egm.host", egm.robot_host},
                                  std::pair<const char*, std::string>{"egm.bind", egm.bind_host}}) {
    in_addr address{};
    if (inet_pton(AF_INET, host.c_str(), &address) != 1)
      throw std::invalid_argument(std::string(key) + " = " + host + ": expected an IPv4 address (a.b.c.d)");
  }
  egm.port_left = checkedPort(vm, "egm.port_left");
  egm.port_right = checkedPort(vm, "egm.port_right");
  egm.robot_port_left = checkedPort(vm, "egm.robot_port_left", 0);
  egm.robot_port_right = checkedPort(vm, "egm.robot_port_right", 0);
  const double watchdog_ms = vm["egm.watchdog_ms"].as<double>();
  if (!(watchdog_ms >= 8 && watchdog_ms <= 1000))
    throw std::invalid_argument("egm.watchdog_ms = " + std::to_string(watchdog_ms) + ": expected 8..1000");
  egm.watchdog = watchdog_ms * 1e-3;
  r.master = vm["master"].as<std::string>();
  checkMasterDeviceName(r.master);
  if (r.master == "keyboard" && (vm.count("headless") || !std::getenv("DISPLAY")))
    throw std::invalid_argument("master = keyboard needs the live window (a display, no --headless)");
  r.connect_s = vm["egm.connect_s"].as<double>();
  if (!(r.connect_s > 0 && r.connect_s <= 600))
    throw std::invalid_argument("egm.connect_s = " + std::to_string(r.connect_s) + ": expected 0..600");
  return r;
}

/// Waits for both arms' EGM sessions; false (with the reason printed) when none came in time.
bool waitForEgm(const Robot& robot, const RunRequest& r, const std::atomic<bool>& stop) {
  if (robot.connected()) return true;  // the simulated robot
  std::cerr << "clearview run: waiting for EGM datagrams from " << r.egm.robot_host << " on ports "
            << r.egm.port_left << " (left) and " << r.egm.port_right << " (right)\n";
  const auto t0 = std::chrono::steady_clock::now();
  while (!robot.connected() && !stop) {
    if (std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(r.connect_s)) {
      std::cerr << "clearview run: no EGM session on both arms within " << r.connect_s
                << " s (is the robot's RAPID program running EGMRunJoint, and its UDPUC device pointing "
                   "here?)\n";
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(4));
  }
  return true;
}

void printRunResult(const RunRequest& r, const SimOptions& opt, const SimSummary& s) {
  std::cout << "robot " << r.robot_kind << ": " << s.ticks << " ticks, goal "
            << (s.goal_reached ? "reached" : "not reached") << ", occluded ticks " << s.occluded_ticks
            << (s.robot_fault.empty() ? "" : ", robot fault: " + s.robot_fault)
            << (s.estop         ? " (e-stop)"
                : s.interrupted ? " (interrupted)"
                                : "")
            << "\nresults in " << opt.out_dir << "/\n";
  if (!opt.screenshot.empty())
    std::cout << "screenshot " << opt.screenshot << ": grey-level std " << s.screenshot_std
              << (s.screenshot_std < 0 ? " (no live window)" : "") << "\n";
  for (const auto& [channel, counters] : s.link) {  // "egm_left" -> "EGM left"
    std::cout << (channel.rfind("egm_", 0) == 0 ? "EGM " + channel.substr(4) : channel) << ":";
    for (const auto& [name, count] : counters)
      std::cout << " " << name << " " << count;
    std::cout << "\n";
  }
}

}  // namespace

int runRunCommand(const std::vector<std::string>& args) {
  po::options_description options = runOptions();
  po::variables_map vm;
  if (!parse(args, options, vm, "run")) return kExitUsage;
  if (vm.count("help")) {
    std::cout
        << "usage: clearview run [--robot sim|egm] [--config FILE] [--scenario FILE] [--egm.host IP] ...\n"
           "Runs the controller in real time on the simulated YuMi or on a YuMi over ABB EGM (one UDP port\n"
           "per arm; the robot controller sends first). Ctrl-C brings the robot to rest, then closes the\n"
           "logs. Writes the same run directory as clearview sim.\n\n"
        << options;
    return kExitOk;
  }
  // From the start: a signal while the scenario loads or the robot connects stops the run as well.
  const std::atomic<bool>& g_stop = stopOnInterrupt();
  RunRequest request;
  std::unique_ptr<MasterDevice> master;
  try {
    request = readRunRequest(vm);
    master = createMasterDevice(request.master);  // a device that cannot be opened is bad input too
  } catch (const std::exception& e) {
    std::cerr << "clearview run: " << e.what() << "\n";
    return kExitUsage;
  }
  if (master && request.master != "keyboard") std::cerr << "clearview run: master " << master->name() << "\n";
  SimOptions opt;
  opt.out_dir = vm.count("out") ? vm["out"].as<std::string>()
                                : (fs::path("runs") / ("run-" + request.scenario.name)).string();
  opt.progress = !vm.count("quiet");
  opt.live = !vm.count("headless");
  opt.realtime = true;
  opt.live_plot = opt.live;
  opt.stop = &g_stop;
  opt.master = master.get();
  opt.keyboard = dynamic_cast<KeyboardMaster*>(master.get());
  if (vm.count("screenshot")) opt.screenshot = vm["screenshot"].as<std::string>();
  try {
    RobotSetup setup;
    setup.q0 = request.scenario.q0;
    setup.simulated.latency_ticks = request.scenario.robot_latency_ticks;
    setup.egm = request.egm;
    const std::unique_ptr<Robot> robot =
        createRobot(request.robot_kind, DualArmModel::load(request.scenario.robot_model), setup);
    if (!waitForEgm(*robot, request, g_stop)) return kExitFailure;
    opt.robot = robot.get();
    const SimSummary s = runSimulation(request.scenario, opt);
    printRunResult(request, opt, s);
    return s.robot_fault.empty() ? kExitOk : kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "clearview run: " << e.what() << "\n";
    return kExitFailure;
  }
}

int runFakeEgmCommand(const std::vector<std::string>& args) {
  po::options_description options("clearview fake-egm options");
  options.add_options()("help,h", "show this help")("config", po::value<std::string>(),
                                                    "configuration file (INI)")(
      "scenario", po::value<std::string>()->default_value(defaultScenario()),
      "the robot model and initial joints come from this scenario")(
      "driver", po::value<std::string>()->default_value("127.0.0.1"),
      "the EGM server's (clearview's) address")("egm.port_left", po::value<int>()->default_value(6511),
                                                "UDP port of the left arm's channel")(
      "egm.port_right", po::value<int>()->default_value(6512), "UDP port of the right arm's channel")(
      "duration", po::value<double>()->default_value(30), "s, then stop")(
      "until-idle", po::value<double>(), "stop this many s after the last reference once references came")(
      "loss", po::value<double>()->default_value(0), "probability of losing a datagram, either way")(
      "delay_ms", po::value<double>()->default_value(0), "added to every datagram")(
      "jitter_ms", po::value<double>()->default_value(0), "uniform 0..jitter on top")(
      "stamp_jitter_ms", po::value<double>()->default_value(0),
      "the robot's time stamps off by uniform -j..j ms (its samples are on time)")(
      "attack", po::value<std::string>()->default_value("none"),
      "from the robot's address, on both arms: jump (one sample with axis 1 at +90 deg), huge-jump (at "
      "1e30 deg), jumps (every sample), steal (one datagram with sequence number 0 from another port), "
      "seqno-jump (one with sequence number 0xFFFFFFF0), flood (7.5 kHz of in-session datagrams for "
      "0.25 s)")("attack-at", po::value<double>()->default_value(3), "s after the start, when it begins");
  po::variables_map vm;
  if (!parse(args, options, vm, "fake-egm")) return kExitUsage;
  if (vm.count("help")) {
    std::cout << "usage: clearview fake-egm [--scenario FILE] [--driver IP] [--duration S] [--loss P] ...\n"
                 "A stand-in ABB robot controller: streams EGM states of both YuMi arms at 250 Hz to\n"
                 "clearview run --robot egm and follows its references.\n\n"
              << options;
    return kExitOk;
  }
  try {
    const Scenario sc = loadScenario(vm["scenario"].as<std::string>(), {});
    const DualArmModel model = DualArmModel::load(sc.robot_model);
    FakeEgmController::Config fc;
    fc.driver_host = vm["driver"].as<std::string>();
    fc.port_left = checkedPort(vm, "egm.port_left");
    fc.port_right = checkedPort(vm, "egm.port_right");
    fc.faults.loss = vm["loss"].as<double>();
    fc.faults.delay_ms = vm["delay_ms"].as<double>();
    fc.faults.jitter_ms = vm["jitter_ms"].as<double>();
    fc.faults.stamp_jitter_ms = vm["stamp_jitter_ms"].as<double>();
    fc.faults.attack = parseEgmAttack(vm["attack"].as<std::string>());
    fc.faults.attack_at = vm["attack-at"].as<double>();
    if (!(fc.faults.loss >= 0 && fc.faults.loss <= 1))
      throw std::invalid_argument("loss = " + std::to_string(fc.faults.loss) + ": expected 0..1");
    for (const auto& [key, value] : {std::pair<const char*, double>{"delay_ms", fc.faults.delay_ms},
                                     {"jitter_ms", fc.faults.jitter_ms},
                                     {"stamp_jitter_ms", fc.faults.stamp_jitter_ms},
                                     {"attack-at", fc.faults.attack_at}})
      if (!(value >= 0 && value <= 1e6))
        throw std::invalid_argument(std::string(key) + " = " + std::to_string(value) + ": expected 0..1e6");
    fc.setRobot(model, sc.q0);
    const std::atomic<bool>& g_stop = stopOnInterrupt();
    FakeEgmController robot(fc);
    const double duration = vm["duration"].as<double>();
    const double idle = vm.count("until-idle") ? vm["until-idle"].as<double>() : -1;
    long last_count = 0;
    double last_change = 0;
    while (!g_stop && robot.time() < duration) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      const long count = robot.checks(ArmSide::left).references;
      if (count != last_count) {
        last_count = count;
        last_change = robot.time();
      } else if (idle > 0 && count > 0 && robot.time() - last_change > idle) {
        break;  // clearview stopped answering
      }
    }
    long bad = robot.repliesToOtherPort();
    for (ArmSide side : {ArmSide::left, ArmSide::right}) {
      const FakeEgmChecks c = robot.checks(side);
      bad += c.non_finite + c.beyond_limits + c.jumps + c.position_jumps;
      std::cout << "fake EGM " << toString(side) << ": " << robot.sent(side) << " states sent, "
                << c.references << " references, " << c.non_finite << " non-finite, " << c.beyond_limits
                << " beyond limits, " << c.jumps << " jumps, " << c.position_jumps << " position jumps\n";
    }
    std::cout << "fake EGM attack " << toString(fc.faults.attack) << ": " << robot.repliesToOtherPort()
              << " replies reached the stand-in's other port\n";
    return bad == 0 ? kExitOk : kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "clearview fake-egm: " << e.what() << "\n";
    return kExitUsage;
  }
}

}  // namespace clearview::app
