// `clearview run`: the shared-autonomy controller on a robot in real time, the simulated YuMi or an ABB
// YuMi over EGM; and `clearview fake-egm`, a stand-in robot controller speaking EGM on this machine, so that
// `clearview run --robot egm` can be exercised without a robot.

#include "app/command_settings.h"
#include "app/commands.h"
#include "app/interrupt.h"
#include "app/output_files.h"
#include "app/scenario.h"
#include "app/sim_runner.h"
#include "core/data_directory.h"
#include "core/settings.h"
#include "core/settings_schema.h"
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

/// clearview run's own keys (the command line's --KEY VALUE and the lines of a --config file), each declared
/// once with its kind, range, default and help.
const SettingsSchema& runSchema() {
  static const SettingsSchema schema({
      choiceKey("robot", {"sim", "egm"}).defaultsTo("sim").help(kRobotNames),
      declareKey("scenario", KeyKind::path)
          .defaultsTo(defaultScenario())
          .help("scenario: the world, the operator and the controller's parameters"),
      declareKey("out", KeyKind::path).help("run directory (default: runs/run-<scenario>)"),
      declareKey("egm.host", KeyKind::text)
          .defaultsTo("127.0.0.1")
          .help("the robot controller's IPv4 address (also --egm-host)"),
      declareKey("egm.bind", KeyKind::text).defaultsTo("0.0.0.0").help("the address to listen on"),
      integerKey("egm.port_left", 1, 65535).defaultsTo("6511").help("UDP port of the left arm's EGM channel"),
      integerKey("egm.port_right", 1, 65535)
          .defaultsTo("6512")
          .help("UDP port of the right arm's EGM channel"),
      integerKey("egm.robot_port_left", 0, 65535)
          .defaultsTo("0")
          .help("the left arm's UDP source port on the robot (its UDPUC Local Port Number); 0: any, a new "
                "session from another port is taken only after the old one fell silent"),
      integerKey("egm.robot_port_right", 0, 65535).defaultsTo("0").help("the same for the right arm"),
      numberKey("egm.watchdog_ms", 8, 1000)
          .defaultsTo("50")
          .help("no accepted datagram for this long: fault, stop"),
      numberKey("egm.connect_s", 1e-3, 600)
          .defaultsTo("5")
          .help("wait this long for both arms' first datagrams"),
      declareKey("master", KeyKind::text)
          .defaultsTo("scripted")
          .help(
              "scripted (the scenario's operator), keyboard (in the live window: d/a, s/w, f/r nudge the "
              "handle, c recentres, space toggles the dead-man) or gamepad[:N] (SDL2 game controller N, "
              "default 0: left stick in the image plane, right stick along the optical axis, right shoulder "
              "button held = dead-man) or spacemouse[:SOCKET] (3Dconnexion SpaceMouse through spacenavd, "
              "default socket /var/run/spnav.sock: the cap's translation moves the tool, button 0 held = "
              "dead-man) or falcon[:N] (Novint Falcon N on USB, default 0: the grip's displacement from the "
              "centre moves the tool, the grip's centre button held = dead-man; needs falcon.firmware unless "
              "its firmware already runs)"),
      declareKey("falcon.firmware", KeyKind::path)
          .help("your copy of Novint's Falcon firmware (Novint SDK or nVent; not shipped with clearview), "
                "loaded when the Falcon's firmware is not running"),
      numberKey("falcon.max_force", 0, 8).defaultsTo("4").help("N, the largest force the Falcon applies"),
      numberKey("falcon.spring", 0, 500).defaultsTo("60").help("N/m, the spring to the workspace centre"),
      numberKey("falcon.cue_gain", 0, 200)
          .defaultsTo("40")
          .help("N per m/s of the master's velocity reference the TCP does not follow (the haptic cue)"),
      declareKey("screenshot", KeyKind::path).help("grab the live window into this PNG at the end"),
      declareKey("mcap", KeyKind::path)
          .help("write the run as an MCAP file for Foxglove, Rerun or PlotJuggler (docs/viewing.md); on the "
                "robot only what was measured is drawn, not the scenario's boxes"),
  });
  return schema;
}

po::options_description runOptions() {
  po::options_description options(
      "clearview run options (the KEY options also as KEY = VALUE lines of a "
      "--config file; the command line wins)");
  options.add_options()("help,h", "show this help")("config", po::value<std::string>(),
                                                    "configuration file (INI)")(
      "set", po::value<std::vector<std::string>>()->composing(), "override a scenario key: --set key=value")(
      "egm-host", po::value<std::string>(), "the same as --egm.host")("headless", "no live view")(
      "quiet", "no progress display")(
      "unsafe",
      "allow, on the robot, a controller with a safety layer off (controller.collision=off or "
      "controller.mode=ibvs); the view and summary.json then say so")(
      "falcon-emulator",
      "for tests: --master falcon talks to an in-process emulated Falcon (a "
      "scripted hand moves its grip) instead of the USB device");
  addSchemaOptions(options, runSchema());
  return options;
}

/// What `run` was asked for, checked.
struct RunRequest {
  Scenario scenario;
  std::string robot_kind, master, out, screenshot, mcap;
  MasterOptions master_options;
  EgmConfig egm;
  double connect_s = 0;
};

/// Throws SettingsError or std::invalid_argument naming the key and value at fault.
RunRequest readRunRequest(const po::variables_map& vm) {
  po::variables_map with_alias = vm;  // --egm-host is --egm.host
  if (vm.count("egm-host") && !vm.count("egm.host")) with_alias.insert({"egm.host", vm["egm-host"]});
  const Settings s = commandSettings(runSchema(), with_alias);
  const SettingsSchema& schema = runSchema();
  RunRequest r;
  r.robot_kind = schema.choice(s, "robot");
  const std::vector<std::string> sets =
      vm.count("set") ? vm["set"].as<std::vector<std::string>>() : std::vector<std::string>();
  rejectRepeatedSets(sets);
  r.scenario = loadScenario(s.path("scenario"), sets);
  // A real robot runs with every safety layer on; an ablation is refused unless asked for by name.
  const std::string unsafe = unsafeReason(r.scenario.controller);
  if (!unsafe.empty() && r.robot_kind == "egm" && !vm.count("unsafe"))
    throw std::invalid_argument(r.scenario.file + ": " + unsafe +
                                "; refused on the robot (--robot egm) unless --unsafe is given");
  if (r.robot_kind == "egm" && r.scenario.camera_mount_error)
    throw std::invalid_argument(
        r.scenario.file +
        ": camera.mount_error moves the simulated camera; a real robot's camera sits where "
        "it sits (calibrate it: clearview calibrate hand-eye, camera.mount)");
  if (r.robot_kind == "egm" && r.scenario.world_table_offset != 0.0)
    throw std::invalid_argument(r.scenario.file +
                                ": world.table_offset moves the simulated table; a real cell's table stands "
                                "where it stands (measure it: clearview calibrate hand-eye, camera.mount)");
  if (s.has("out")) r.out = s.path("out");
  if (s.has("screenshot")) r.screenshot = s.path("screenshot");
  if (s.has("mcap")) {
    r.mcap = s.path("mcap");
    checkMcapOutputName(s.where("mcap"), r.mcap, r.out);
  }
  EgmConfig& egm = r.egm;
  egm.robot_host = s.text("egm.host");
  egm.bind_host = s.text("egm.bind");
  for (const char* key : {"egm.host", "egm.bind"}) {
    in_addr address{};
    if (inet_pton(AF_INET, s.text(key).c_str(), &address) != 1)
      throw SettingsError(s.where(key) + ": expected an IPv4 address (a.b.c.d)");
  }
  egm.port_left = static_cast<int>(schema.integer(s, "egm.port_left"));
  egm.port_right = static_cast<int>(schema.integer(s, "egm.port_right"));
  egm.robot_port_left = static_cast<int>(schema.integer(s, "egm.robot_port_left"));
  egm.robot_port_right = static_cast<int>(schema.integer(s, "egm.robot_port_right"));
  egm.watchdog = schema.number(s, "egm.watchdog_ms") * 1e-3;
  r.master = s.text("master");
  checkMasterDeviceName(r.master);
  MasterOptions& m = r.master_options;
  if (s.has("falcon.firmware")) m.falcon_firmware = s.path("falcon.firmware");
  m.falcon_emulator = vm.count("falcon-emulator") > 0;
  m.falcon_max_force = schema.number(s, "falcon.max_force");
  m.falcon_spring = schema.number(s, "falcon.spring");
  m.falcon_cue_gain = schema.number(s, "falcon.cue_gain");
  if (r.master == "keyboard" && (vm.count("headless") || !std::getenv("DISPLAY")))
    throw std::invalid_argument("master = keyboard needs the live window (a display, no --headless)");
  r.connect_s = schema.number(s, "egm.connect_s");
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

void printRunResult(const RunRequest& r, const SimOptions& opt, const RunSummary& s) {
  std::cout
      << "robot " << r.robot_kind << ": " << s.run.ticks
      << " ticks"
      // The simulated world's ground truth describes no real cell: printed for the simulated robot only.
      << (s.truth ? std::string(", goal ") + (s.truth->goal_reached ? "reached" : "not reached") +
                        ", occluded ticks " + std::to_string(s.truth->occluded_ticks) + ", collision ticks " +
                        std::to_string(s.truth->collision_ticks)
                  : std::string())
      << (s.run.unsafe ? ", UNSAFE (--unsafe)" : "")
      << (s.run.robot_fault.empty() ? "" : ", robot fault: " + s.run.robot_fault)
      << (s.run.estop         ? " (e-stop)"
          : s.run.interrupted ? " (interrupted)"
                              : "")
      << "\nresults in " << opt.out_dir << "/\n";
  if (!opt.screenshot.empty())
    std::cout << "screenshot " << opt.screenshot << ": grey-level std " << s.run.screenshot_std
              << (s.run.screenshot_std < 0 ? " (no live window)" : "") << "\n";
  for (const auto& [channel, counters] : s.run.link) {  // "egm_left" -> "EGM left"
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
  if (!readCommandLine(args, options, vm, "run", false)) return kExitUsage;
  if (vm.count("help")) {
    std::cout
        << "usage: clearview run [--robot sim|egm] [--config FILE] [--scenario FILE] [--egm.host IP]\n"
           "       [--master scripted|keyboard|gamepad[:N]|spacemouse[:SOCKET]|falcon[:N]] ...\n"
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
    master = createMasterDevice(request.master,
                                request.master_options);  // a device that cannot be opened is bad input too
  } catch (const std::exception& e) {
    std::cerr << "clearview run: " << e.what() << "\n";
    return kExitUsage;
  }
  if (master && request.master != "keyboard") std::cerr << "clearview run: master " << master->name() << "\n";
  SimOptions opt;
  opt.out_dir =
      !request.out.empty() ? request.out : (fs::path("runs") / ("run-" + request.scenario.name)).string();
  opt.progress = !vm.count("quiet");
  opt.live = !vm.count("headless");
  opt.realtime = true;
  opt.rest_at_end = true;
  opt.live_plot = opt.live;
  opt.stop = &g_stop;
  opt.master = master.get();
  opt.keyboard = dynamic_cast<KeyboardMaster*>(master.get());
  opt.screenshot = request.screenshot;
  opt.mcap = request.mcap;
  try {
    RobotSetup setup;
    setup.q0 = request.scenario.q0;
    setup.simulated.latency_ticks = request.scenario.robot_latency_ticks;
    setup.egm = request.egm;
    const std::unique_ptr<Robot> robot =
        createRobot(request.robot_kind, loadRobotModel(request.scenario), setup);
    if (!waitForEgm(*robot, request, g_stop)) return kExitFailure;
    opt.robot = robot.get();
    const RunSummary s = runSimulation(request.scenario, opt);
    printRunResult(request, opt, s);
    // The exit-code rule (README): 1 for a run interrupted or failed at run time.
    return s.run.robot_fault.empty() && !s.run.interrupted && s.run.failure.empty() ? kExitOk : kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "clearview run: " << e.what() << "\n";
    return kExitFailure;
  }
}

/// clearview fake-egm's keys.
const SettingsSchema& fakeEgmSchema() {
  const double big = 1e6;
  static const SettingsSchema schema({
      declareKey("scenario", KeyKind::path)
          .defaultsTo(defaultScenario())
          .help("the robot model and initial joints come from this scenario"),
      declareKey("driver", KeyKind::text)
          .defaultsTo("127.0.0.1")
          .help("the EGM server's (clearview's) IPv4 address"),
      integerKey("egm.port_left", 1, 65535).defaultsTo("6511").help("UDP port of the left arm's channel"),
      integerKey("egm.port_right", 1, 65535).defaultsTo("6512").help("UDP port of the right arm's channel"),
      numberKey("duration", 0.01, big).defaultsTo("30").help("s, then stop"),
      numberKey("until-idle", 0, big).help("stop this many s after the last reference once references came"),
      numberKey("loss", 0, 1).defaultsTo("0").help("probability of losing a datagram, either way"),
      numberKey("delay_ms", 0, big).defaultsTo("0").help("added to every datagram"),
      numberKey("lag_ms", 0, 500)
          .help("the joints follow EGM's control law through a first-order lag of this time constant (a real "
                "controller's servo; 0: at once; default: the scenario's robot.lag_ms, or its robot file's "
                "response.lag_ms)"),
      numberKey("jitter_ms", 0, big).defaultsTo("0").help("uniform 0..jitter on top"),
      numberKey("stamp_jitter_ms", 0, big)
          .defaultsTo("0")
          .help("the robot's time stamps off by uniform -j..j ms (its samples are on time)"),
      declareKey("attack", KeyKind::text)
          .defaultsTo("none")
          .help(
              "from the robot's address, on both arms: jump (one sample with axis 1 at +90 deg), huge-jump "
              "(at 1e30 deg), jumps (every sample), steal (one datagram with sequence number 0 from another "
              "port), seqno-jump (one with sequence number 0xFFFFFFF0), flood (7.5 kHz of in-session "
              "datagrams for 0.25 s)"),
      numberKey("attack-at", 0, big).defaultsTo("3").help("s after the start, when it begins"),
  });
  return schema;
}

int runFakeEgmCommand(const std::vector<std::string>& args) {
  po::options_description options(
      "clearview fake-egm options (also as KEY = VALUE lines of a --config file)");
  options.add_options()("help,h", "show this help")("config", po::value<std::string>(),
                                                    "configuration file (INI)");
  addSchemaOptions(options, fakeEgmSchema());
  po::variables_map vm;
  if (!readCommandLine(args, options, vm, "fake-egm", false)) return kExitUsage;
  if (vm.count("help")) {
    std::cout << "usage: clearview fake-egm [--scenario FILE] [--driver IP] [--duration S] [--loss P] ...\n"
                 "A stand-in ABB robot controller: streams EGM states of both YuMi arms at 250 Hz to\n"
                 "clearview run --robot egm and follows its references.\n\n"
              << options;
    return kExitOk;
  }
  try {
    const Settings s = commandSettings(fakeEgmSchema(), vm);
    const SettingsSchema& schema = fakeEgmSchema();
    const Scenario sc = loadScenario(s.path("scenario"), {});
    const DualArmModel model = loadRobotModel(sc);
    FakeEgmController::Config fc;
    fc.driver_host = s.text("driver");
    fc.port_left = static_cast<int>(schema.integer(s, "egm.port_left"));
    fc.port_right = static_cast<int>(schema.integer(s, "egm.port_right"));
    fc.faults.loss = schema.number(s, "loss");
    fc.faults.delay_ms = schema.number(s, "delay_ms");
    fc.lag_s = s.has("lag_ms") ? schema.number(s, "lag_ms") * 1e-3 : sc.robot_lag_s;
    fc.faults.jitter_ms = schema.number(s, "jitter_ms");
    fc.faults.stamp_jitter_ms = schema.number(s, "stamp_jitter_ms");
    fc.faults.attack = parseEgmAttack(s.text("attack"));
    fc.faults.attack_at = schema.number(s, "attack-at");
    fc.setRobot(model, sc.q0);
    const std::atomic<bool>& g_stop = stopOnInterrupt();
    FakeEgmController robot(fc);
    const double duration = schema.number(s, "duration");
    const double idle = s.has("until-idle") ? schema.number(s, "until-idle") : -1;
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
