// The regression suite, `wheelsight suite`: every scene of a folder (each
// NAME.gltf with its NAME.traj.json; default scenes/suite) through every
// sensor, one RunJob per (scene, sensor) into DIR/jobs/<scene>__<sensor>/,
// then DIR/summary.json and DIR/summary.md with a row of key metrics per job.
//
// Batch scale: the job list is sorted (scene, then sensor, byte order) and
// shard i/N runs the jobs k (0-based) with k % N == i - 1. Each shard writes
// the same files for its own jobs, with "shard" in summary.json; `merge`
// (jobs/merge.h) combines shard folders into exactly what the unsharded run
// writes.
//
// Determinism: summary.json and summary.md hold no timing, no timestamps and
// no absolute paths (scenes by name), so the same inputs give the same bytes.
// Timing stays in each job's metrics.json / report.html / frames.jsonl.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jobs/random_suite.h"
#include "jobs/run_job.h"

namespace wheelsight::jobs {

inline constexpr const char* kSuiteFormat = "wheelsight-suite/1";

struct Shard {
  int index = 1;   // 1-based
  int count = 1;
  bool IsWhole() const { return count == 1; }
  bool Takes(int job) const { return job % count == index - 1; }
};
// Parses "i/N" (1 <= i <= N); throws InputError naming `where`.
Shard ParseShard(const std::string& text, const std::string& where = "--shard");
// The shard of an array job, from its environment (`getenv`, e.g. ::getenv):
//   Slurm job arrays: SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN (0 when
//     unset) + 1 of SLURM_ARRAY_TASK_COUNT;
//   Kubernetes Indexed Jobs: JOB_COMPLETION_INDEX (0-based) + 1 of
//     `shard_count` (--shard-count; 0 = not given), which must be given.
// Throws InputError naming "--shard auto" when neither is set or a value is
// not a whole number in range.
Shard ShardFromEnvironment(int shard_count, const std::function<const char*(const char*)>& getenv);
// --shard and --shard-count as the suite and study take them: "i/N", or
// "auto" (ShardFromEnvironment with ::getenv); --shard-count only with auto.
Shard ParseShardFlags(const std::string& shard, int shard_count);

struct SuiteScene {
  std::string name;               // file stem
  std::string scene_path, trajectory_path;
  std::optional<uint64_t> random_seed;  // a random-suite world (paths set when it is written)
};
// The scenes of a folder: every *.gltf / *.glb with its <stem>.traj.json,
// sorted by name. Throws InputError when the folder has none, or a scene
// has no trajectory.
std::vector<SuiteScene> ListSuiteScenes(const std::string& scenes_dir);

struct SuiteOptions {
  std::vector<std::string> sensors = {"kinect_v1", "bumblebee2"};
  std::string scenes_dir = "scenes/suite";
  // Only these scene names (empty = all of the folder).
  std::vector<std::string> scene_names;
  // Set: the random suite (jobs/random_suite.h) instead of scenes_dir; its
  // worlds are generated into DIR/scenes/.
  std::optional<RandomSuite> random;
  // Keep the jobs of DIR whose metrics.json exists (an interrupted or
  // preempted run goes on where it stopped); their rows are re-read.
  bool resume = false;
  int max_frames = -1;            // per job; -1 = whole trajectories
  // Sensor options of every job ("mode" and --set values).
  nlohmann::json sensor_options = nlohmann::json::object();
  // Detection options of every job (--set detect.<name>=value), over each
  // sensor's preset (RunOptions::detect_overrides).
  nlohmann::json detect_overrides = nlohmann::json::object();
  uint64_t seed = 0;
  Shard shard;
  bool write_reports = true;
  // Each job's sequence/: its streams and PNG compression, or not kept at all
  // (RunOptions::keep_sequence).
  std::set<std::string> streams = core::ParseStreams("all");
  int png_compression = core::kDefaultPngCompression;
  bool keep_sequences = true;
  eval::EvaluateOptions evaluate;
  ReportOptions report;
  // Called before each job of this shard (done = jobs finished so far).
  std::function<void(const std::string& job_id, int done, int total)> progress;
  // Per-stage progress inside the running job; optional.
  std::function<void(const std::string& stage, int done, int total)> job_progress;
  std::function<void(const std::string& notice)> notice;
};

struct SuiteJob {
  std::string id;                 // "<scene>__<sensor>"
  SuiteScene scene;
  std::string sensor;
};
// Every job of the suite, sorted, before sharding.
std::vector<SuiteJob> ListSuiteJobs(const SuiteOptions& options);

// The key metrics of a job's metrics.json (no timing): one summary row.
nlohmann::json SuiteRow(const std::string& id, const std::string& scene, const std::string& sensor,
                        const nlohmann::json& metrics);

// The suite's configuration as recorded in summary.json (what shards must share).
nlohmann::json SuiteConfig(const SuiteOptions& options, const std::vector<SuiteJob>& jobs);

// Writes DIR/summary.json and DIR/summary.md for `rows` (sorted by the caller
// in job order). `shard` null = the whole suite. A random suite's summary
// also gets its "random" block and DIR/summary.html.
void WriteSuiteSummary(const std::string& out_dir, const nlohmann::json& config, const nlohmann::json& rows,
                       const nlohmann::json& shard);
// The Markdown table of summary rows.
std::string SuiteSummaryMarkdown(const nlohmann::json& config, const nlohmann::json& rows, const nlohmann::json& shard);

struct SuiteResult {
  int jobs_total = 0;             // before sharding
  std::vector<std::string> job_ids;  // run by this shard
  nlohmann::json rows;            // summary rows of this shard's jobs
  std::string summary_json, summary_md;
};
SuiteResult RunSuite(const SuiteOptions& options, const std::string& out_dir);

// Reads a JSON path like "drop_off.tp_rate" out of a metrics object; null
// when absent. ValidMetricPath says whether the path exists in the metrics
// schema (eval::MetricsToJson of an empty run).
nlohmann::json MetricAt(const nlohmann::json& metrics, const std::string& path);
const nlohmann::json* FindMetric(const nlohmann::json& metrics, const std::string& path);  // nullptr when absent
bool ValidMetricPath(const std::string& path);

}  // namespace wheelsight::jobs
