// Sweeps past one machine: shards, their manifests, their merge and the Slurm scripts (docs/sweep.md).

#include "app/sweep_cluster.h"

#include "app/commands.h"
#include "app/output_files.h"
#include "core/number_parsing.h"
#include "core/settings.h"

#include <boost/crc.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <stdexcept>

#include <sys/wait.h>

#ifndef CLEARVIEW_VERSION
#error "CLEARVIEW_VERSION is set by app/CMakeLists.txt"
#endif

namespace clearview::app {
namespace fs = std::filesystem;

namespace {

constexpr const char* kManifestFormat = "clearview sweep shard 1";
constexpr const char* kManifestFile = "shard.json";

}  // namespace

SweepShard parseShard(const std::string& text, const char* slurm_task_id) {
  const size_t slash = text.find('/');
  long k = -1, n = 0;
  const std::string k_text = text.substr(0, slash),
                    n_text = slash == std::string::npos ? "" : text.substr(slash + 1);
  if (slash == std::string::npos || !parseCount(n_text, n) || n < 1 || n > kMaxShards)
    throw SettingsError("--shard '" + text + "': expected K/N or slurm/N with N 1.." +
                        std::to_string(kMaxShards));
  if (k_text == "slurm") {
    if (!slurm_task_id)
      throw SettingsError("--shard '" + text +
                          "': SLURM_ARRAY_TASK_ID is not set (slurm/N is for a task of a Slurm array job)");
    if (!parseCount(slurm_task_id, k) || k >= n)
      throw SettingsError("--shard '" + text + "': SLURM_ARRAY_TASK_ID '" + slurm_task_id +
                          "' is not a task index 0.." + std::to_string(n - 1));
  } else if (!parseCount(k_text, k) || k >= n) {
    throw SettingsError("--shard '" + text + "': K '" + k_text + "' must be a whole number 0.." +
                        std::to_string(n - 1));
  }
  return {static_cast<int>(k), static_cast<int>(n)};
}

// CRC-32 (Boost.CRC) tells families apart; it guards against mistakes, not against an adversary, so no
// cryptographic hash (and no library for one) is needed.
std::string fileDigest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot be read for the family's fingerprint");
  boost::crc_32_type crc;
  std::array<char, 1 << 16> buffer;
  long long size = 0;
  while (in) {
    in.read(buffer.data(), buffer.size());
    crc.process_bytes(buffer.data(), static_cast<size_t>(in.gcount()));
    size += in.gcount();
  }
  if (in.bad()) throw std::runtime_error(path + ": read error while computing the family's fingerprint");
  char text[64];
  std::snprintf(text, sizeof text, "crc32 %08x, %lld bytes", crc.checksum(), size);
  return text;
}

std::string binaryDigest() {
  return std::string("clearview ") + CLEARVIEW_VERSION + ", " + fileDigest("/proc/self/exe");
}

void writeShardManifest(const std::string& dir, const SweepShard& shard, const SweepFingerprint& fingerprint,
                        int samples, const std::vector<std::string>& modes,
                        const std::vector<SweepVariation>& variations, const std::vector<SweepCase>& cases,
                        const std::vector<SweepRun>& runs, bool complete, bool interrupted) {
  nlohmann::ordered_json j;
  j["format"] = kManifestFormat;
  j["shard"] = {{"k", shard.k}, {"n", shard.n}};
  j["complete"] = complete;
  j["interrupted"] = interrupted;
  nlohmann::ordered_json fp = nlohmann::ordered_json::array();
  for (const auto& [name, value] : fingerprint)
    fp.push_back({name, value});
  j["fingerprint"] = fp;
  j["samples"] = samples;
  j["modes"] = modes;
  nlohmann::ordered_json specs = nlohmann::ordered_json::array();
  for (const SweepVariation& v : variations)
    specs.push_back(v.spec);
  j["variations"] = specs;
  nlohmann::ordered_json cs = nlohmann::ordered_json::array();
  for (const SweepCase& c : cases)
    cs.push_back({{"index", c.index},
                  {"scenario", c.scenario_file},
                  {"drawn", c.drawn},
                  {"overrides", c.overrides},
                  {"invalid", c.invalid}});
  j["cases"] = cs;
  nlohmann::ordered_json rs = nlohmann::ordered_json::array();
  for (const SweepRun& r : runs)
    rs.push_back({{"case", r.case_index}, {"mode", r.mode}, {"done", r.done}});
  j["runs"] = rs;
  const fs::path file = fs::path(dir) / kManifestFile, temporary = fs::path(dir) / "shard.json.partial";
  std::ofstream out(temporary);
  out << j.dump(1) << "\n";
  closeChecked(out, temporary.string());
  std::error_code ec;
  fs::rename(temporary, file, ec);
  if (ec) throw std::runtime_error(file.string() + ": cannot be written (" + ec.message() + ")");
}

namespace {

/// One shard as its folder holds it.
struct LoadedShard {
  std::string dir;
  SweepShard shard;
  SweepFingerprint fingerprint;
  int samples = 0;
  std::vector<std::string> modes, variation_specs;
  std::vector<SweepCase> cases;
  std::vector<SweepRun> runs;
};

/// A refusal of the merge (bad input, as a bad parseVariation): exit 2 with this message.
class MergeRefused : public SettingsError {
 public:
  using SettingsError::SettingsError;
};

LoadedShard loadShard(const std::string& dir) {
  const fs::path file = fs::path(dir) / kManifestFile;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw MergeRefused(dir + ": no such folder");
  std::ifstream in(file);
  if (!in)
    throw MergeRefused(dir + ": no " + kManifestFile +
                       " (not a sweep's output folder, or its shard was killed before it began)");
  LoadedShard s;
  s.dir = dir;
  std::string at = "the file";
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    at = "format";
    if (j.at("format").get<std::string>() != kManifestFormat)
      throw MergeRefused(file.string() + ": format '" + j.at("format").get<std::string>() + "', expected '" +
                         kManifestFormat + "'");
    at = "shard";
    s.shard.k = j.at("shard").at("k").get<int>();
    s.shard.n = j.at("shard").at("n").get<int>();
    at = "complete";
    if (!j.at("complete").get<bool>())
      throw MergeRefused(dir + ": shard " + s.shard.label() + " was cut short (" +
                         (j.at("interrupted").get<bool>() ? "interrupted" : "killed, or still running") +
                         "): run it again with --shard " + s.shard.label());
    at = "fingerprint";
    for (const nlohmann::json& e : j.at("fingerprint"))
      s.fingerprint.emplace_back(e.at(0).get<std::string>(), e.at(1).get<std::string>());
    at = "samples";
    s.samples = j.at("samples").get<int>();
    at = "modes";
    s.modes = j.at("modes").get<std::vector<std::string>>();
    at = "variations";
    s.variation_specs = j.at("variations").get<std::vector<std::string>>();
    at = "cases";
    for (const nlohmann::json& e : j.at("cases")) {
      SweepCase c;
      c.index = e.at("index").get<int>();
      c.scenario_file = e.at("scenario").get<std::string>();
      c.drawn = e.at("drawn").get<std::vector<double>>();
      c.overrides = e.at("overrides").get<std::vector<std::string>>();
      c.invalid = e.at("invalid").get<std::string>();
      if (!s.shard.covers(c.index) || c.index < 0 || c.index >= s.samples ||
          c.drawn.size() != s.variation_specs.size())
        throw MergeRefused(file.string() + ": case " + std::to_string(c.index) +
                           " does not belong to shard " + s.shard.label() + " of " +
                           std::to_string(s.samples) + " cases");
      s.cases.push_back(std::move(c));
    }
    at = "runs";
    for (const nlohmann::json& e : j.at("runs")) {
      SweepRun r;
      r.case_index = e.at("case").get<int>();
      r.mode = e.at("mode").get<std::string>();
      r.done = e.at("done").get<bool>();
      if (r.done) {
        const fs::path summary =
            fs::path(dir) / "cases" / (std::to_string(r.case_index) + "-" + r.mode) / "summary.json";
        try {
          r.summary = readSummary(summary.string());
        } catch (const std::exception& e) {
          throw MergeRefused(std::string(e.what()) + " (a run shard.json lists as done)");
        }
        if (!r.summary.truth)  // a sweep's tables are the simulated world's verdicts
          throw MergeRefused(summary.string() +
                             ": no ground truth (key 'occluded_ticks'): not a simulated run");
      }
      s.runs.push_back(std::move(r));
    }
  } catch (const nlohmann::json::exception& e) {
    throw MergeRefused(file.string() + ": key '" + at + "': " + e.what());
  }
  return s;
}

/// The entries in which two fingerprints differ, by name.
std::string fingerprintDifference(const SweepFingerprint& a, const SweepFingerprint& b) {
  std::map<std::string, std::string> ma(a.begin(), a.end()), mb(b.begin(), b.end());
  std::string out;
  std::set<std::string> names;
  for (const auto& [n, v] : ma)
    names.insert(n);
  for (const auto& [n, v] : mb)
    names.insert(n);
  int listed = 0;
  for (const std::string& n : names) {
    const auto ia = ma.find(n), ib = mb.find(n);
    if (ia != ma.end() && ib != mb.end() && ia->second == ib->second) continue;
    if (++listed > 4) {
      out += "; ...";
      break;
    }
    out += (out.empty() ? "" : "; ") + n + ": '" + (ia == ma.end() ? "(none)" : ia->second) + "' against '" +
           (ib == mb.end() ? "(none)" : ib->second) + "'";
  }
  return out;
}

/// "0, 3, 6 ... (40 cases)" for a refusal's message.
std::string caseList(const std::vector<int>& indexes) {
  std::string out;
  for (size_t i = 0; i < indexes.size() && i < 20; ++i)
    out += (i ? ", " : "") + std::to_string(indexes[i]);
  if (indexes.size() > 20) out += ", ... (" + std::to_string(indexes.size()) + " cases)";
  return out;
}

/// The shard folders (paths[1..]) loaded, each named once.
std::vector<LoadedShard> loadShards(const std::vector<std::string>& paths) {
  std::vector<LoadedShard> shards;
  std::set<std::string> seen;  // by canonical path: a folder named twice, however it is spelt
  for (size_t i = 1; i < paths.size(); ++i) {
    std::error_code ec;
    const fs::path canonical = fs::weakly_canonical(paths[i], ec);
    if (!seen.insert(ec ? paths[i] : canonical.string()).second)
      throw MergeRefused(paths[i] + " is named twice");
    shards.push_back(loadShard(paths[i]));
  }
  return shards;
}

/// Refuses shards of different families or splits, one shard twice, or a shard missing.
void checkShardsMatch(const std::vector<LoadedShard>& shards) {
  const LoadedShard& first = shards.front();
  std::map<int, const LoadedShard*> by_k;
  for (const LoadedShard& s : shards) {
    if (const std::string diff = fingerprintDifference(first.fingerprint, s.fingerprint); !diff.empty())
      throw MergeRefused(first.dir + " and " + s.dir + " are shards of different families (" + diff + ")");
    if (s.shard.n != first.shard.n)
      throw MergeRefused(first.dir + " is shard " + first.shard.label() + " and " + s.dir + " is shard " +
                         s.shard.label() + ": the family was split in two different ways");
    if (const auto [it, fresh] = by_k.emplace(s.shard.k, &s); !fresh)
      throw MergeRefused(it->second->dir + " and " + s.dir + " are both shard " + s.shard.label());
  }
  if (static_cast<int>(by_k.size()) != first.shard.n) {
    std::vector<int> missing_shards, missing_cases;
    for (int k = 0; k < first.shard.n; ++k)
      if (!by_k.count(k)) missing_shards.push_back(k);
    for (int i = 0; i < first.samples; ++i)
      if (!by_k.count(i % first.shard.n)) missing_cases.push_back(i);
    std::string which;
    for (int k : missing_shards)
      which += (which.empty() ? "" : ", ") + std::to_string(k) + "/" + std::to_string(first.shard.n);
    throw MergeRefused("missing shard" + std::string(missing_shards.size() > 1 ? "s " : " ") + which +
                       " (cases " + caseList(missing_cases) + "): run " +
                       (missing_shards.size() > 1 ? "each with its --shard" : "it with --shard " + which) +
                       " and merge again");
  }
}

/// The shards' cases and runs in the family's order (refused when a case is missing).
void joinShards(const std::vector<LoadedShard>& shards, std::vector<SweepCase>& cases,
                std::vector<SweepRun>& runs) {
  const LoadedShard& first = shards.front();
  for (const LoadedShard& s : shards) {
    cases.insert(cases.end(), s.cases.begin(), s.cases.end());
    runs.insert(runs.end(), s.runs.begin(), s.runs.end());
  }
  std::sort(cases.begin(), cases.end(),
            [](const SweepCase& a, const SweepCase& b) { return a.index < b.index; });
  std::vector<int> absent;
  for (int i = 0, at = 0; i < first.samples; ++i)
    if (at < static_cast<int>(cases.size()) && cases[at].index == i)
      ++at;
    else
      absent.push_back(i);
  if (!absent.empty() || static_cast<int>(cases.size()) != first.samples)
    throw MergeRefused("the shards hold " + std::to_string(cases.size()) + " of the family's " +
                       std::to_string(first.samples) + " cases (missing: " + caseList(absent) + ")");
  auto mode_rank = [&](const std::string& m) {
    return std::find(first.modes.begin(), first.modes.end(), m) - first.modes.begin();
  };
  std::sort(runs.begin(), runs.end(), [&](const SweepRun& a, const SweepRun& b) {
    return a.case_index != b.case_index ? a.case_index < b.case_index : mode_rank(a.mode) < mode_rank(b.mode);
  });
}

}  // namespace

int runSweepMerge(const std::vector<std::string>& args) {
  bool plots = true;
  std::vector<std::string> paths;
  for (const std::string& a : args) {
    if (a == "--help" || a == "-h") {
      std::cout
          << "usage: clearview sweep merge [--no-plots] OUT DIR...\n"
             "Joins the shards in the folders DIR (clearview sweep --shard K/N) into OUT's sweep.csv,\n"
             "sweep.json and success.png, as one run of the whole family writes them (docs/sweep.md).\n";
      return kExitOk;
    }
    if (a == "--no-plots") {
      plots = false;
    } else if (a.rfind("-", 0) == 0) {
      std::cerr << "clearview sweep merge: unknown option '" << a << "' (--no-plots, --help)\n";
      return kExitUsage;
    } else {
      paths.push_back(a);
    }
  }
  if (paths.size() < 2) {
    std::cerr << "clearview sweep merge: expected OUT and at least one shard folder (usage: clearview sweep "
                 "merge [--no-plots] OUT DIR...)\n";
    return kExitUsage;
  }
  const std::string out_dir = paths.front();
  std::vector<LoadedShard> shards;
  try {
    shards = loadShards(paths);
    checkShardsMatch(shards);
    const LoadedShard& first = shards.front();
    std::vector<SweepCase> cases;
    std::vector<SweepRun> runs;
    joinShards(shards, cases, runs);
    std::vector<SweepVariation> variations;
    for (const std::string& spec : first.variation_specs)
      variations.push_back(parseVariation(spec));
    const std::string table = writeSweepReport(out_dir, cases, variations, first.modes, runs, plots);
    std::cout << table << "\n";
    std::cerr << "clearview sweep merge: " << shards.size() << " shard" << (shards.size() > 1 ? "s" : "")
              << ", " << cases.size() << " cases, " << runs.size() << " runs; results in " << out_dir
              << "/ (sweep.csv, sweep.json" << (plots ? ", success.png" : "") << ")\n";
    return kExitOk;
  } catch (const SettingsError& e) {
    std::cerr << "clearview sweep merge: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "clearview sweep merge: " << e.what() << "\n";
    return kExitFailure;
  }
}

std::string shellQuote(const std::string& text) {
  std::string out = "'";
  for (char c : text)
    out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::pair<std::string, std::string> writeSlurmScripts(const SlurmJob& job) {
  checkWritableDirectory(job.out_dir);
  checkWritableDirectory((fs::path(job.out_dir) / "logs").string());
  const std::string array_file = (fs::path(job.out_dir) / "sweep.sbatch").string();
  const std::string merge_file = (fs::path(job.out_dir) / "merge.sbatch").string();
  const std::string out = shellQuote(job.out_dir);
  auto header = [&](std::ostream& s, const std::string& name, const std::string& log) {
    s << "#!/bin/bash\n"
         "# Written by clearview sweep --slurm "
      << job.tasks << " (docs/sweep.md).\n#SBATCH --job-name=" << name << "\n#SBATCH --output=" << log
      << "\n#SBATCH --chdir=" << job.working_dir << "\n";
    for (const std::string& o : job.sbatch_options)
      s << "#SBATCH " << o << "\n";
  };
  {
    std::ofstream s(array_file);
    header(s, "clearview-sweep", (fs::path(job.out_dir) / "logs" / "shard-%a.log").string());
    s << "#SBATCH --array=0-" << job.tasks - 1
      << "\n# One shard per task: the cases whose index is SLURM_ARRAY_TASK_ID modulo " << job.tasks
      << ", on the task's CPUs.\nset -euo pipefail\nexec " << shellQuote(job.binary) << " sweep";
    for (const std::string& a : job.sweep_arguments)
      s << " " << shellQuote(a);
    s << " --shard slurm/" << job.tasks << " --jobs \"${SLURM_CPUS_PER_TASK:-1}\" --no-plots --out " << out
      << "/shard-\"$SLURM_ARRAY_TASK_ID\"\n";
    closeChecked(s, array_file);
  }
  {
    std::ofstream s(merge_file);
    header(s, "clearview-sweep-merge", (fs::path(job.out_dir) / "logs" / "merge.log").string());
    s << "# Submitted with --dependency=afterok on the array: runs once every shard has succeeded.\n"
         "set -euo pipefail\nexec "
      << shellQuote(job.binary) << " sweep merge" << (job.plots ? "" : " --no-plots") << " " << out << " "
      << out << "/shard-{0.." << job.tasks - 1 << "}\n";
    closeChecked(s, merge_file);
  }
  fs::permissions(array_file, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  fs::permissions(merge_file, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  return {array_file, merge_file};
}

namespace {

/// Runs `command` (a shell command line) and returns its standard output; throws with its output when it
/// does not exit 0.
std::string runCapture(const std::string& command) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) throw std::runtime_error("cannot run '" + command + "'");
  std::string out;
  char buffer[4096];
  while (size_t n = std::fread(buffer, 1, sizeof buffer, pipe))
    out.append(buffer, n);
  const int status = pclose(pipe);
  if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    const int code = status != -1 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    throw std::runtime_error(
        "'" + command + "' failed (exit " + std::to_string(code) +
        "): " + (code == 127 ? "sbatch not found (Slurm's client: Debian's slurm-client)" : out));
  }
  return out;
}

/// sbatch --parsable prints "<id>" or "<id>;<cluster>".
std::string jobId(const std::string& parsable) {
  std::string id = parsable.substr(0, parsable.find_first_of(";\n"));
  long value = 0;
  if (!parseCount(id, value)) throw std::runtime_error("sbatch printed '" + parsable + "', not a job id");
  return id;
}

}  // namespace

std::pair<std::string, std::string> submitSlurmJobs(const std::string& array_script,
                                                    const std::string& merge_script) {
  const std::string array_id = jobId(runCapture("sbatch --parsable " + shellQuote(array_script)));
  const std::string merge_id = jobId(
      runCapture("sbatch --parsable --dependency=afterok:" + array_id + " " + shellQuote(merge_script)));
  return {array_id, merge_id};
}

}  // namespace clearview::app
