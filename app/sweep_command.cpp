// clearview sweep: runs a randomised family of scenes with several controllers, in parallel, and writes the
// report (docs/sweep.md).

#include "app/command_settings.h"
#include "app/commands.h"
#include "app/interrupt.h"
#include "app/output_files.h"
#include "app/sweep.h"
#include "app/sweep_cluster.h"
#include "core/data_directory.h"
#include "core/number_parsing.h"
#include "core/settings.h"
#include "robots/robot_description.h"

#include <boost/program_options.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include <unistd.h>

namespace clearview::app {
namespace {

namespace po = boost::program_options;
namespace fs = std::filesystem;

std::vector<std::string> splitList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

void printProgress(long done, long total, double elapsed_s) {
  // On a terminal the bar redraws in place; into a file or pipe, one line every tenth.
  static long last_tenth = -1;
  const bool tty = isatty(fileno(stderr));
  const long tenth = total ? 10 * done / total : 10;
  if (!tty && tenth == last_tenth) return;
  last_tenth = tenth;
  constexpr int kWidth = 30;
  const int filled = total ? static_cast<int>(kWidth * done / total) : kWidth;
  const double eta = done ? elapsed_s * (total - done) / done : 0.0;
  std::fprintf(stderr, "%ssweep [%s%s] %ld/%ld runs  %.0f s elapsed, about %.0f s left %s", tty ? "\r" : "",
               std::string(filled, '#').c_str(), std::string(kWidth - filled, '.').c_str(), done, total,
               elapsed_s, eta, tty ? "" : "\n");
  std::fflush(stderr);
}

po::options_description sweepOptions() {
  po::options_description options("clearview sweep options");
  options.add_options()("help,h", "show this help")(
      "config", po::value<std::string>(),
      "sweep file (INI): any option below as key = value; scenario paths are relative to the file")(
      "scenario", po::value<std::vector<std::string>>()->composing(), "scenario file (repeatable)")(
      "samples", po::value<int>(), "number of cases (scenarios taken in turn; default 200)")(
      "seed", po::value<std::string>(), "seed of the family, 0 or more (default 1)")(
      "vary", po::value<std::vector<std::string>>()->composing(),
      "KEY=LO:HI (a value), KEY+=LO:HI (an offset), KEY*=LO:HI (a factor); KEY.x/.y/.z names a component")(
      "set", po::value<std::vector<std::string>>()->composing(), "key=value applied to every case")(
      "modes", po::value<std::string>(),
      "controller modes, comma-separated (default qp-fsm,ibvs,qp-no-occlusion)")(
      "jobs,j", po::value<int>(), "parallel runs (default: the number of cores)")(
      "operator-path", po::value<std::string>(),
      "clear (default): a case whose operator path comes within the clearance of an occluder is invalid; "
      "crossing: one whose path does not is; any: neither")(
      "clearance", po::value<double>(),
      "m: a case whose operator path or goal comes this close to the occluder is invalid (default 0.01)")(
      "extra-clearance", po::value<double>(),
      "m: the same for the boxes extra_boxes draws, when larger (default: the clearance)")(
      "out", po::value<std::string>(), "output folder (default runs/sweep-<first scenario>)")(
      "no-plots", "do not render success.png")("quiet", "no progress bar")(
      "dry-run", "draw and classify the cases, write sweep.csv and sweep.json, run nothing")(
      "shard", po::value<std::string>(),
      "K/N: run only the cases whose index is K modulo N (slurm/N: K from SLURM_ARRAY_TASK_ID); join the "
      "shards with clearview sweep merge")(
      "slurm", po::value<int>(),
      "N: write a Slurm array job of N shards and its merge job into --out (sweep.sbatch, merge.sbatch), "
      "run nothing")("slurm-options", po::value<std::string>(),
                     "with --slurm: extra sbatch options, e.g. \"--partition=short --time=30\"")(
      "submit", "with --slurm: submit both jobs with sbatch")(
      "mcap-case", po::value<std::vector<int>>()->composing(),
      "N: case N's runs also write cases/N-<mode>/run.mcap, to look at in Foxglove, Rerun or PlotJuggler "
      "(docs/viewing.md; repeatable)");
  return options;
}

/// Runs the work on `jobs` threads, with a progress bar unless `quiet`, until done or `stop`; returns the
/// first run's failure ("" for none).
std::string runAll(const std::vector<std::pair<int, Scenario>>& work, std::vector<SweepRun>& runs,
                   const std::string& out_dir, int jobs, const std::atomic<bool>& stop, bool progress,
                   const std::set<int>& mcap_cases) {
  std::atomic<size_t> next{0};
  std::atomic<long> finished{0};
  std::mutex report_mutex;
  std::string first_error;
  const auto start = std::chrono::steady_clock::now();
  auto worker = [&]() {
    for (size_t w; !stop.load() && (w = next.fetch_add(1)) < work.size();) {
      const auto& [run_index, scenario] = work[w];
      SweepRun& r = runs[run_index];
      SimOptions opt;
      opt.out_dir = (fs::path(out_dir) / "cases" / (std::to_string(r.case_index) + "-" + r.mode)).string();
      opt.progress = false;
      opt.plots = false;
      opt.files = false;
      if (mcap_cases.count(r.case_index)) opt.mcap = (fs::path(opt.out_dir) / "run.mcap").string();
      opt.stop = &stop;
      try {
        r.summary = runSimulation(scenario, opt);
        r.done = !r.summary.run.interrupted;
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(report_mutex);
        if (first_error.empty()) first_error = opt.out_dir + ": " + e.what();
      }
      ++finished;
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < jobs; ++i)
    pool.emplace_back(worker);
  while (finished.load() < static_cast<long>(work.size()) && !stop.load()) {
    if (progress)
      printProgress(finished.load(), static_cast<long>(work.size()),
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  for (std::thread& t : pool)
    t.join();
  if (progress) {
    printProgress(finished.load(), static_cast<long>(work.size()),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    if (isatty(fileno(stderr))) std::fprintf(stderr, "\n");
  }
  return first_error;
}

/// A sweep's cases and runs, every run's scenario loaded.
struct SweepFamily {
  std::vector<SweepVariation> variations;
  std::vector<SweepCase> cases;
  std::vector<std::pair<int, Scenario>> work;  ///< (index into runs, scenario)
  std::vector<SweepRun> runs;
};

/// Draws the cases, sets the physically impossible ones aside and loads a scenario per valid case and
/// mode (throws naming the key or file at fault).
SweepFamily loadFamily(const po::variables_map& vm, const std::vector<std::string>& scenarios, int samples,
                       unsigned long seed, const std::vector<std::string>& modes, SweepValidity rules,
                       const std::vector<std::string>& sets, const SweepShard& shard) {
  SweepFamily f;
  const std::string path_text = vm.count("operator-path") ? vm["operator-path"].as<std::string>() : "clear";
  if (path_text != "clear" && path_text != "crossing" && path_text != "any")
    throw SettingsError("operator-path = '" + path_text + "': expected clear, crossing or any");
  rules.path = path_text == "crossing" ? OperatorPath::crossing
               : path_text == "any"    ? OperatorPath::any
                                       : OperatorPath::clear;
  if (vm.count("vary"))
    for (const std::string& v : vm["vary"].as<std::vector<std::string>>())
      f.variations.push_back(parseVariation(v));
  // A case is drawn from (seed, index) alone: a shard draws only its own.
  for (int i = shard.k; i < samples; i += shard.n) {
    SweepCase c = makeSweepCase(i, scenarios, f.variations, seed, sets);
    try {
      c.invalid = caseImpossible(c, rules);
    } catch (const WorldError& e) {
      // Objects through each other: an impossible case, not a failure of the sweep's file. The reason
      // names the sections (the file is the same for every case).
      const std::string what = e.what();
      const size_t at = what.find(": [");
      c.invalid = at == std::string::npos ? what : what.substr(at + 2);
    } catch (const SettingsError& e) {
      // A drawn value is applied as an override: say which --vary drew it, not "--set".
      const std::string what = e.what(), prefix = "--set: ";
      const size_t eq = what.find(" = ");
      if (what.rfind(prefix, 0) != 0 || eq == std::string::npos) throw;
      const std::string key = what.substr(prefix.size(), eq - prefix.size());
      for (const std::string& set : sets)
        if (set.rfind(key + "=", 0) == 0) throw;  // the user's own --set
      for (const SweepVariation& v : f.variations) {
        const std::string box = v.key.substr(0, v.key.find('.')) + ".";
        const bool drew = key == v.key || (v.key == "extra_boxes" && key.rfind("occluder", 0) == 0) ||
                          (v.key.size() > 7 && v.key.compare(v.key.size() - 7, 7, ".height") == 0 &&
                           key.rfind(box, 0) == 0);
        if (drew)
          throw SettingsError("--vary '" + v.spec + "' drew, in case " + std::to_string(i) + ", " +
                              what.substr(prefix.size()));
      }
      throw;
    }
    if (c.invalid.empty())
      for (const std::string& mode : modes) {
        std::vector<std::string> o = c.overrides;
        o.push_back("controller.mode=" + mode);
        SweepRun r;
        r.case_index = i;
        r.mode = mode;
        f.runs.push_back(r);
        f.work.emplace_back(static_cast<int>(f.runs.size()) - 1, loadScenario(c.scenario_file, o));
      }
    f.cases.push_back(std::move(c));
  }
  return f;
}

/// The family's fingerprint (sweep_cluster.h): the options that shape its cases and runs, the digests of
/// the files they read (the sweep file, the controller defaults, each scenario and what it names) and the
/// binary's. Paths enter by their file names only: shards run from other folders are still one family.
SweepFingerprint familyFingerprint(const po::variables_map& vm, const std::vector<std::string>& scenarios,
                                   int samples, unsigned long seed, const std::vector<std::string>& modes,
                                   const SweepValidity& rules, const std::vector<std::string>& sets) {
  SweepFingerprint fp;
  auto file = [&](const std::string& name, const std::string& path) {
    fp.emplace_back(name, fs::path(path).filename().string() + ": " + fileDigest(path));
  };
  fp.emplace_back("binary", binaryDigest());
  if (vm.count("config")) file("sweep file", vm["config"].as<std::string>());
  fp.emplace_back("samples", std::to_string(samples));
  fp.emplace_back("seed", std::to_string(seed));
  std::string mode_list;
  for (const std::string& m : modes)
    mode_list += (mode_list.empty() ? "" : ",") + m;
  fp.emplace_back("modes", mode_list);
  fp.emplace_back("operator-path",
                  vm.count("operator-path") ? vm["operator-path"].as<std::string>() : "clear");
  char number[32];
  std::snprintf(number, sizeof number, "%.17g", rules.clearance);
  fp.emplace_back("clearance", number);
  std::snprintf(number, sizeof number, "%.17g", std::max(rules.clearance, rules.extra_clearance));
  fp.emplace_back("extra-clearance", number);
  fp.emplace_back("dry-run", vm.count("dry-run") ? "yes" : "no");
  if (vm.count("vary")) {
    const auto& vary = vm["vary"].as<std::vector<std::string>>();
    for (size_t i = 0; i < vary.size(); ++i)
      fp.emplace_back("vary " + std::to_string(i + 1), vary[i]);
  }
  for (size_t i = 0; i < sets.size(); ++i)
    fp.emplace_back("set " + std::to_string(i + 1), sets[i]);
  file("controller defaults", (fs::path(dataDirectory()) / "controller" / "default.ini").string());
  for (size_t i = 0; i < scenarios.size(); ++i) {
    const std::string name = "scenario " + std::to_string(i + 1);
    file(name, scenarios[i]);
    const Settings settings = scenarioSettings(scenarios[i], sets);
    if (settings.has("controller.defaults"))
      file(name + " controller.defaults", settings.path("controller.defaults"));
    const Scenario sc = loadScenario(scenarios[i], sets);
    file(name + " robot.model", sc.robot_model);
    file(name + " robot URDF", loadRobotDescription(sc.robot_model).urdf_file);
    file(name + " camera.calibration", sc.camera_file);
    if (sc.vision_source != VisionSourceKind::truth) file(name + " vision.scene", sc.scene_file);
    if (!sc.operator_replay.empty()) file(name + " operator.replay", sc.operator_replay);
  }
  return fp;
}

/// Parses the command line and the sweep file it names into vm (and the file's folder); a usage error or
/// --help gives the exit code to return.
std::optional<int> parseSweepArguments(const std::vector<std::string>& args, po::variables_map& vm,
                                       std::string& config_dir) {
  po::options_description options = sweepOptions();
  try {
    po::store(parseCommandLine(args, options), vm);
    if (vm.count("config")) {
      const std::string file = vm["config"].as<std::string>();
      std::ifstream in(file);
      if (!in) {
        std::cerr << "clearview sweep: " << file << ": cannot open the sweep file\n";
        return kExitUsage;
      }
      try {
        po::store(po::parse_config_file(in, options), vm);
      } catch (const po::error& e) {
        std::cerr << "clearview sweep: " << file << ": " << e.what() << "\n";
        return kExitUsage;
      }
      config_dir = fs::path(file).parent_path().string();
    }
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "clearview sweep: " << e.what() << "\n" << options;
    return kExitUsage;
  }
  if (vm.count("help")) {
    std::cout
        << "usage: clearview sweep [--config FILE] [--scenario FILE]... [--samples N] [--seed S]\n"
           "                       [--vary KEY=LO:HI]... [--modes M,M] [--jobs J] [--out DIR]\n"
           "                       [--shard K/N | --slurm N [--slurm-options \"...\"] [--submit]]\n"
           "       clearview sweep merge [--no-plots] OUT DIR...\n"
           "Runs a randomised family of scenes around the scenarios with each controller mode and writes\n"
           "sweep.csv, sweep.json and success.png (docs/sweep.md). Ctrl-C writes what is done.\n\n"
        << options;
    return kExitOk;
  }
  return std::nullopt;
}

/// Cases one process draws and loads before it runs them (about 3 ms and 15 kB each): a minute and a few
/// hundred MB; a larger family is run in shards.
constexpr int kMaxCasesPerProcess = 20000;

/// The options of this command line for the shards of a Slurm job: all but those the job sets itself.
std::vector<std::string> shardArguments(const std::vector<std::string>& args) {
  const po::options_description options = sweepOptions();
  std::vector<std::string> kept;
  for (const po::option& o : parseCommandLine(args, options).options) {
    static const std::set<std::string> kJobOwn = {"out",           "jobs",   "shard",    "slurm",
                                                  "slurm-options", "submit", "no-plots", "quiet"};
    if (kJobOwn.count(o.string_key)) continue;
    kept.insert(kept.end(), o.original_tokens.begin(), o.original_tokens.end());
  }
  return kept;
}

/// --slurm N: the array job and its merge written into out_dir (and submitted with --submit).
int writeSlurmJob(const std::vector<std::string>& args, const po::variables_map& vm,
                  const std::string& out_dir, int samples) {
  SlurmJob job;
  job.tasks = vm["slurm"].as<int>();
  if (job.tasks < 1 || job.tasks > std::min(samples, kMaxSlurmTasks)) {
    std::cerr << "clearview sweep: --slurm " << job.tasks << ": expected 1.."
              << std::min(samples, kMaxSlurmTasks) << " tasks (no more than the " << samples
              << " cases, nor than Slurm's default MaxArraySize)\n";
    return kExitUsage;
  }
  if ((samples + job.tasks - 1) / job.tasks > kMaxCasesPerProcess) {
    std::cerr << "clearview sweep: --slurm " << job.tasks << " gives each task up to "
              << (samples + job.tasks - 1) / job.tasks << " of the " << samples << " cases, more than "
              << kMaxCasesPerProcess << ": use more tasks\n";
    return kExitUsage;
  }
  if (vm.count("shard") || vm.count("dry-run")) {
    std::cerr << "clearview sweep: --slurm writes the shards' job itself: not with --shard or --dry-run\n";
    return kExitUsage;
  }
  std::error_code ec;
  job.out_dir = fs::absolute(out_dir, ec).lexically_normal().string();
  job.working_dir = fs::current_path(ec).string();
  job.binary = fs::read_symlink("/proc/self/exe", ec).string();
  job.sweep_arguments = shardArguments(args);
  job.plots = !vm.count("no-plots");
  if (vm.count("slurm-options")) {
    std::stringstream in(vm["slurm-options"].as<std::string>());
    for (std::string o; in >> o;) {
      if (o.rfind("-", 0) != 0) {
        std::cerr << "clearview sweep: --slurm-options: '" << o
                  << "' is not an sbatch option (write --name=value, one word each)\n";
        return kExitUsage;
      }
      job.sbatch_options.push_back(o);
    }
  }
  try {
    const auto [array_script, merge_script] = writeSlurmScripts(job);
    std::cerr << "clearview sweep: wrote " << array_script << " (" << job.tasks << " shards) and "
              << merge_script << "\n";
    if (!vm.count("submit")) {
      std::cerr << "submit them with: cd " << shellQuote(job.out_dir)
                << " && sbatch --dependency=afterok:$(sbatch --parsable sweep.sbatch) merge.sbatch\n";
      return kExitOk;
    }
    const auto [array_id, merge_id] = submitSlurmJobs(array_script, merge_script);
    std::cout << array_id << " " << merge_id << "\n";
    std::cerr << "clearview sweep: submitted array job " << array_id << " (" << job.tasks
              << " tasks, logs in " << job.out_dir << "/logs/) and merge job " << merge_id
              << "; the merged report will be in " << job.out_dir << "/\n";
    return kExitOk;
  } catch (const std::exception& e) {
    std::cerr << "clearview sweep: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace

namespace {

/// What `clearview sweep` is asked to do, from its options (and the sweep file's).
struct SweepRequest {
  std::vector<std::string> scenarios, modes, sets;
  int samples = 200, jobs = 1;
  unsigned long seed = 1;
  SweepValidity validity;
  SweepShard shard;
  bool job_only = false;  ///< --slurm: write the shards' job, draw nothing
  std::string out_dir;
};

/// Every mode known and named once (else says which is not).
bool modesAreKnownAndDistinct(const std::vector<std::string>& modes) {
  for (size_t i = 0; i < modes.size(); ++i) {
    const std::string& m = modes[i];
    if (m != "qp-fsm" && m != "ibvs" && m != "qp-no-occlusion") {
      std::cerr << "clearview sweep: --modes: unknown mode '" << m << "' (qp-fsm, ibvs, qp-no-occlusion)\n";
      return false;
    }
    if (std::find(modes.begin(), modes.begin() + i, m) != modes.begin() + i) {
      std::cerr << "clearview sweep: --modes: '" << m << "' is named twice (every case would run twice)\n";
      return false;
    }
  }
  return true;
}

/// The request checked, or the exit code (its message said) when an option is out of its range.
std::optional<int> readSweepRequest(const po::variables_map& vm, const std::string& config_dir,
                                    SweepRequest& r) {
  if (vm.count("scenario"))
    for (std::string s : vm["scenario"].as<std::vector<std::string>>()) {
      // A path from the sweep file is relative to it; from the command line, to the working directory.
      if (!config_dir.empty() && fs::path(s).is_relative() && !fs::exists(s))
        s = (fs::path(config_dir) / s).string();
      r.scenarios.push_back(fs::path(s).lexically_normal().string());
    }
  if (r.scenarios.empty())
    r.scenarios.push_back((fs::path(dataDirectory()) / "scenarios" / "reach-behind-occluder.ini").string());
  r.samples = vm.count("samples") ? vm["samples"].as<int>() : 200;
  long seed_value = 1;
  if (vm.count("seed") && !parseCount(vm["seed"].as<std::string>(), seed_value)) {
    std::cerr << "clearview sweep: --seed '" << vm["seed"].as<std::string>()
              << "': expected a whole number, 0 or more\n";
    return kExitUsage;
  }
  r.seed = static_cast<unsigned long>(seed_value);
  r.modes = splitList(vm.count("modes") ? vm["modes"].as<std::string>() : "qp-fsm,ibvs,qp-no-occlusion");
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  r.jobs = vm.count("jobs") ? vm["jobs"].as<int>() : cores;
  r.validity.clearance = vm.count("clearance") ? vm["clearance"].as<double>() : 0.01;
  r.validity.extra_clearance =
      vm.count("extra-clearance") ? vm["extra-clearance"].as<double>() : r.validity.clearance;
  r.sets = vm.count("set") ? vm["set"].as<std::vector<std::string>>() : std::vector<std::string>();
  try {
    if (vm.count("shard"))
      r.shard = parseShard(vm["shard"].as<std::string>(), std::getenv("SLURM_ARRAY_TASK_ID"));
  } catch (const std::exception& e) {
    std::cerr << "clearview sweep: " << e.what() << "\n";
    return kExitUsage;
  }
  // The bounds keep a process's drawing to kMaxCasesPerProcess, and the threads to what a machine runs.
  constexpr int kMaxSamples = 1000000, kMaxJobs = 256;
  r.job_only = vm.count("slurm") > 0;  // writes the shards' job: this process draws nothing
  if (r.samples < 1 || r.samples > kMaxSamples || r.jobs < 1 || r.jobs > kMaxJobs || r.modes.empty() ||
      !(r.validity.clearance >= 0) || !(r.validity.extra_clearance >= 0)) {
    std::cerr << "clearview sweep: --samples must be 1.." << kMaxSamples << " (got " << r.samples
              << "), --jobs 1.." << kMaxJobs << " (got " << r.jobs
              << "), --modes not empty, --clearance >= 0 (got " << r.validity.clearance
              << "), --extra-clearance >= 0 (got " << r.validity.extra_clearance << ")\n";
    return kExitUsage;
  }
  if (!r.job_only && (r.samples - r.shard.k + r.shard.n - 1) / r.shard.n > kMaxCasesPerProcess) {
    std::cerr << "clearview sweep: --samples " << r.samples << " gives "
              << (r.samples - r.shard.k + r.shard.n - 1) / r.shard.n << " cases to this process, more than "
              << kMaxCasesPerProcess << ": split the family with --shard K/N (or --slurm N)\n";
    return kExitUsage;
  }
  if (vm.count("mcap-case"))
    for (int c : vm["mcap-case"].as<std::vector<int>>())
      if (c < 0 || c >= r.samples) {
        std::cerr << "clearview sweep: --mcap-case " << c << ": expected a case index 0.." << r.samples - 1
                  << "\n";
        return kExitUsage;
      }
  if (r.shard.k >= r.samples) {
    std::cerr << "clearview sweep: --shard " << r.shard.label() << " has no case of the " << r.samples
              << " (use N no larger than --samples)\n";
    return kExitUsage;
  }
  if (!modesAreKnownAndDistinct(r.modes)) return kExitUsage;
  try {
    rejectRepeatedSets(r.sets);
  } catch (const std::exception& e) {
    std::cerr << "clearview sweep: " << e.what() << "\n";
    return kExitUsage;
  }
  r.out_dir = vm.count("out")
                  ? vm["out"].as<std::string>()
                  : (fs::path("runs") / ("sweep-" + fs::path(r.scenarios.front()).stem().string())).string();

  return std::nullopt;
}

/// The cases --mcap-case asks to record (each said when it is not run here).
std::set<int> mcapCases(const po::variables_map& vm, const std::vector<SweepCase>& cases,
                        const SweepShard& shard) {
  std::set<int> mcap_cases;
  if (vm.count("mcap-case"))
    for (int c : vm["mcap-case"].as<std::vector<int>>()) {
      const auto it =
          std::find_if(cases.begin(), cases.end(), [c](const SweepCase& x) { return x.index == c; });
      if (it == cases.end())
        std::cerr << "clearview sweep: --mcap-case " << c << ": not a case of "
                  << (shard.n > 1 ? "this shard" : "the family") << ", no MCAP file\n";
      else if (!it->invalid.empty())
        std::cerr << "clearview sweep: --mcap-case " << c << ": not run (" << it->invalid
                  << "), no MCAP file\n";
      mcap_cases.insert(c);
    }
  return mcap_cases;
}

}  // namespace

int runSweepCommand(const std::vector<std::string>& args) {
  if (!args.empty() && args.front() == "merge") return runSweepMerge({args.begin() + 1, args.end()});
  po::variables_map vm;
  std::string config_dir;
  if (const std::optional<int> exit_code = parseSweepArguments(args, vm, config_dir)) return *exit_code;

  SweepRequest r;
  if (const std::optional<int> exit_code = readSweepRequest(vm, config_dir, r)) return *exit_code;

  // Ctrl-C from here on ends the sweep with the report of what was done (exit 1), also while the family
  // is still being drawn (a large one takes a while; the signal killed the process then).
  const std::atomic<bool>& stop = stopOnInterrupt();
  // The family, and every run's scenario, loaded here: loading is not thread-safe (the camera XML parser
  // redirects std::cout) and a bad key should stop the sweep before anything runs.
  SweepFamily family;
  SweepFingerprint fingerprint;
  try {
    fingerprint = familyFingerprint(vm, r.scenarios, r.samples, r.seed, r.modes, r.validity, r.sets);
    // --slurm checks the family on its first case before writing the job; the tasks draw the rest.
    family = loadFamily(vm, r.scenarios, r.samples, r.seed, r.modes, r.validity, r.sets,
                        r.job_only ? SweepShard{0, r.samples} : r.shard);
  } catch (const std::exception& e) {
    std::cerr << "clearview sweep: " << e.what() << "\n";
    return kExitUsage;
  }
  if (r.job_only) return writeSlurmJob(args, vm, r.out_dir, r.samples);
  std::vector<SweepVariation>& variations = family.variations;
  std::vector<SweepCase>& cases = family.cases;
  std::vector<std::pair<int, Scenario>>& work = family.work;
  std::vector<SweepRun>& runs = family.runs;
  try {  // before hours of runs, not after; a shard says it has begun (a killed one is then told apart)
    checkWritableDirectory(r.out_dir);
    writeShardManifest(r.out_dir, r.shard, fingerprint, r.samples, r.modes, variations, cases, runs, false,
                       false);
  } catch (const std::exception& e) {
    std::cerr << "clearview sweep: " << e.what() << "\n";
    return kExitFailure;
  }
  const long valid =
      std::count_if(cases.begin(), cases.end(), [](const SweepCase& c) { return c.invalid.empty(); });
  const long drawn = static_cast<long>(cases.size());
  std::cerr << "clearview sweep: " << (r.shard.n > 1 ? "shard " + r.shard.label() + ", " : "") << drawn
            << " cases (" << valid << " valid, " << drawn - valid << " physically impossible, not run) x "
            << r.modes.size() << " modes = " << work.size() << " runs on " << r.jobs << " jobs; results in "
            << r.out_dir << "/\n";

  const std::set<int> mcap_cases = mcapCases(vm, cases, r.shard);
  if (vm.count("dry-run")) work.clear();
  const std::string first_error = runAll(work, runs, r.out_dir, r.jobs, stop, !vm.count("quiet"), mcap_cases);
  if (!first_error.empty()) std::cerr << "clearview sweep: a run failed: " << first_error << "\n";
  const bool interrupted = stop.load();
  std::string table;
  try {
    table = writeSweepReport(r.out_dir, cases, variations, r.modes, runs, !vm.count("no-plots"));
    writeShardManifest(r.out_dir, r.shard, fingerprint, r.samples, r.modes, variations, cases, runs,
                       !interrupted, interrupted);
  } catch (const std::exception& e) {
    std::cerr << "clearview sweep: " << e.what() << "\n";
    return kExitFailure;
  }
  if (!vm.count("dry-run")) std::cout << table << "\n";
  std::cerr << "clearview sweep: " << (interrupted ? "interrupted; what was done is in " : "results in ")
            << r.out_dir << "/ (sweep.csv, sweep.json" << (vm.count("no-plots") ? "" : ", success.png")
            << ")\n";
  return interrupted || !first_error.empty() ? kExitFailure : kExitOk;
}

}  // namespace clearview::app
