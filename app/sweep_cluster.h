#pragma once
/// \file sweep_cluster.h
/// Families past one machine (issue 34, docs/sweep.md): a sweep split into shards by case index, each shard's
/// manifest with the family's fingerprint, the merge of shards into the single run's report, and the Slurm
/// array job that runs the shards and the merge.

#include "app/sweep.h"

#include <string>
#include <utility>
#include <vector>

namespace clearview::app {

/// `--shard K/N`: the process runs the cases whose index is K modulo N (all modes of a case in one shard, so
/// that time_to_goal_ratio finds its qp-no-occlusion run). A plain sweep is shard 0/1.
struct SweepShard {
  int k = 0, n = 1;
  bool covers(int case_index) const { return case_index % n == k; }
  std::string label() const { return std::to_string(k) + "/" + std::to_string(n); }
};

/// Parses "K/N" (0 <= K < N <= kMaxShards) or "slurm/N", K then being the environment's
/// SLURM_ARRAY_TASK_ID (`slurm_task_id`, null when unset). Throws SettingsError naming the value.
inline constexpr int kMaxShards = 100000;
SweepShard parseShard(const std::string& text, const char* slurm_task_id);

/// What makes two shards parts of one family: every option that changes the cases or their runs, the
/// digest of every file they read, and the binary's. Ordered (name, value) entries, so that a mismatch can
/// be named.
using SweepFingerprint = std::vector<std::pair<std::string, std::string>>;

/// "crc32 <8 hex digits>, <size> bytes" of the file's contents; throws std::runtime_error naming the file
/// when it cannot be read.
std::string fileDigest(const std::string& path);

/// The running binary: its version and the digest of its file (/proc/self/exe).
std::string binaryDigest();

/// shard.json, written into `dir` at the start of a shard (complete = false) and again at its end: the
/// shard, the fingerprint, the modes, the variations and the shard's cases and runs (which runs were done;
/// their figures are in cases/<case>-<mode>/summary.json). A shard whose file still says complete = false
/// was cut short (Ctrl-C, or a killed job). Written to a temporary file and renamed into place.
void writeShardManifest(const std::string& dir, const SweepShard& shard, const SweepFingerprint& fingerprint,
                        int samples, const std::vector<std::string>& modes,
                        const std::vector<SweepVariation>& variations, const std::vector<SweepCase>& cases,
                        const std::vector<SweepRun>& runs, bool complete, bool interrupted);

/// `clearview sweep merge OUT DIR...`: joins shards into OUT's sweep.csv, sweep.json and success.png, as
/// the single run writes them. Refuses (exit 2, naming the folders) shards of different families,
/// duplicated or missing shards (listing the missing case indexes) and shards cut short.
int runSweepMerge(const std::vector<std::string>& args);

/// Slurm's default MaxArraySize (array indexes 0..1000).
inline constexpr int kMaxSlurmTasks = 1001;

/// A Slurm array job of `tasks` shards and a merge job: the scripts written into `out_dir` (sweep.sbatch,
/// merge.sbatch; each task's log in out_dir/logs/), the shards in out_dir/shard-<K>.
struct SlurmJob {
  std::string out_dir;      ///< absolute
  std::string working_dir;  ///< absolute: where relative paths of `sweep_arguments` start
  std::string binary;       ///< absolute path of clearview
  std::vector<std::string>
      sweep_arguments;  ///< the sweep's options, without --out, --jobs, --shard, --slurm*
  int tasks = 1;
  std::vector<std::string> sbatch_options;  ///< extra #SBATCH options (--slurm-options, split on spaces)
  bool plots = true;
};

/// Writes sweep.sbatch and merge.sbatch; returns their paths.
std::pair<std::string, std::string> writeSlurmScripts(const SlurmJob& job);

/// Submits the array and the merge (sbatch --dependency=afterok:<array>); returns the two job ids. Throws
/// std::runtime_error with sbatch's message when it fails.
std::pair<std::string, std::string> submitSlurmJobs(const std::string& array_script,
                                                    const std::string& merge_script);

/// `text` quoted for a POSIX shell.
std::string shellQuote(const std::string& text);

}  // namespace clearview::app
