#include "jobs/suite.h"

#include <algorithm>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/check.h"
#include "core/file_io.h"
#include "detect/presets.h"
#include "sensors/sensor.h"

namespace wheelsight::jobs {
namespace fs = std::filesystem;
using json = nlohmann::json;
using eval::EvaluateOptions;
using eval::MetricsAccumulator;
using eval::MetricsToJson;

namespace {

// The key metrics of a suite row, as metrics.json paths (no timing).
const std::vector<std::string>& RowMetricPaths() {
  static const std::vector<std::string> paths = {
      "frames", "frames_with_gt", "frames_detected",
      "ground.tp", "ground.fp", "ground.fn", "ground_all.tp", "ground_all.fp",
      "camera.height_abs_error_m", "camera.pitch_abs_error_deg", "camera.roll_abs_error_deg",
      "drop_off.frames_with_gt", "drop_off.tp_rate", "drop_off.fp_rate",
      "stairs_up.frames_with_gt", "stairs_up.tp_rate", "stairs_up.fp_rate",
      "door_open.frames_with_gt", "door_open.tp_rate", "door_open.fp_rate", "door_open.width_abs_error_m",
      "obstacle.frames_with_gt", "obstacle.detected_rate", "obstacle.false_alarm_rate",
      "obstacle_all.frames_with_gt", "obstacle_all.detected_rate", "obstacle_all.false_alarm_rate",
      "obstacle_all.frames_out_of_view", "obstacle_all.frames_out_of_view_detected",
      "obstacle_all.out_of_view_max_abs_error_m",
      "ego_motion.rpe_trans_m", "ego_motion.rpe_rot_deg"};
  return paths;
}

std::string Percent(const json& v) {
  if (!v.is_number()) return "n/a";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.2f%%", 100.0 * v.get<double>());
  return buffer;
}

std::string Fixed(const json& v, int digits) {
  if (!v.is_number()) return "n/a";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v.get<double>());
  return buffer;
}

std::string Int(const json& v) { return v.is_number() ? std::to_string(v.get<long long>()) : "n/a"; }

// Largest absolute distance error of the bins up to `max_m` (null when all are empty).
json MaxBinError(const json& bins, double max_m) {
  json out = nullptr;
  if (!bins.is_object()) return out;
  for (const auto& [label, value] : bins.items()) {
    const size_t dash = label.find('-');
    if (dash == std::string::npos || !value.is_number()) continue;
    const double hi = std::atof(label.substr(dash + 1).c_str());
    if (hi > max_m + 1e-9) continue;
    if (out.is_null() || value.get<double>() > out.get<double>()) out = value.get<double>();
  }
  return out;
}

}  // namespace

Shard ParseShard(const std::string& text, const std::string& where) {
  const size_t slash = text.find('/');
  auto number = [&](const std::string& s) {
    if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos) {
      core::ThrowInputError(where, "expected i/N with whole numbers, got '" + text + "'");
    }
    return std::stoi(s);
  };
  if (slash == std::string::npos) core::ThrowInputError(where, "expected i/N (e.g. 2/8), got '" + text + "'");
  Shard shard;
  shard.index = number(text.substr(0, slash));
  shard.count = number(text.substr(slash + 1));
  if (shard.count < 1 || shard.index < 1 || shard.index > shard.count) {
    core::ThrowInputError(where, "needs 1 <= i <= N, got '" + text + "'");
  }
  return shard;
}

Shard ShardFromEnvironment(int shard_count, const std::function<const char*(const char*)>& getenv) {
  const std::string where = "--shard auto";
  auto number = [&](const char* name, const char* value) {
    const std::string s = value ? value : "";
    if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos) {
      core::ThrowInputError(where, std::string(name) + " is not a whole number: '" + s + "'");
    }
    return std::stoi(s);
  };
  Shard shard;
  if (const char* id = getenv("SLURM_ARRAY_TASK_ID")) {
    const char* count = getenv("SLURM_ARRAY_TASK_COUNT");
    if (!count) core::ThrowInputError(where, "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not");
    const char* min = getenv("SLURM_ARRAY_TASK_MIN");
    shard.index = number("SLURM_ARRAY_TASK_ID", id) - (min ? number("SLURM_ARRAY_TASK_MIN", min) : 0) + 1;
    shard.count = number("SLURM_ARRAY_TASK_COUNT", count);
    if (shard_count > 0 && shard_count != shard.count) {
      core::ThrowInputError("--shard-count", "is " + std::to_string(shard_count) + " but SLURM_ARRAY_TASK_COUNT is " +
                                                 std::to_string(shard.count));
    }
  } else if (const char* index = getenv("JOB_COMPLETION_INDEX")) {
    if (shard_count < 1) core::ThrowInputError(where, "JOB_COMPLETION_INDEX needs --shard-count N (the Job's completions)");
    shard.index = number("JOB_COMPLETION_INDEX", index) + 1;
    shard.count = shard_count;
  } else {
    core::ThrowInputError(where, "needs SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (a Slurm job array), or "
                                 "JOB_COMPLETION_INDEX with --shard-count N (a Kubernetes Indexed Job)");
  }
  if (shard.count < 1 || shard.index < 1 || shard.index > shard.count) {
    core::ThrowInputError(where, "gives shard " + std::to_string(shard.index) + " of " + std::to_string(shard.count) +
                                     ": needs 1 <= i <= N");
  }
  return shard;
}

Shard ParseShardFlags(const std::string& shard, int shard_count) {
  if (shard == "auto") return ShardFromEnvironment(shard_count, [](const char* name) { return std::getenv(name); });
  if (shard_count > 0) core::ThrowInputError("--shard-count", "is only for --shard auto");
  return shard.empty() ? Shard() : ParseShard(shard);
}

std::vector<SuiteScene> ListSuiteScenes(const std::string& scenes_dir) {
  std::error_code ec;
  if (!fs::is_directory(scenes_dir, ec)) core::ThrowInputError(scenes_dir, "scene folder not found");
  std::vector<SuiteScene> scenes;
  for (const auto& entry : fs::directory_iterator(scenes_dir)) {
    const fs::path p = entry.path();
    if (!entry.is_regular_file() || (p.extension() != ".gltf" && p.extension() != ".glb")) continue;
    SuiteScene scene;
    scene.name = p.stem().string();
    scene.scene_path = (fs::path(scenes_dir) / p.filename()).string();
    scene.trajectory_path = TrajectoryNextToScene(scene.scene_path);
    if (!fs::exists(scene.trajectory_path)) {
      core::ThrowInputError(scene.scene_path, "has no trajectory " + scene.trajectory_path);
    }
    scenes.push_back(scene);
  }
  std::sort(scenes.begin(), scenes.end(), [](const SuiteScene& a, const SuiteScene& b) { return a.name < b.name; });
  for (size_t i = 1; i < scenes.size(); ++i) {
    if (scenes[i].name == scenes[i - 1].name) {
      core::ThrowInputError(scenes_dir, "two scenes named '" + scenes[i].name + "' (.gltf and .glb)");
    }
  }
  if (scenes.empty()) core::ThrowInputError(scenes_dir, "no .gltf/.glb scene in the folder");
  return scenes;
}

std::vector<SuiteJob> ListSuiteJobs(const SuiteOptions& options) {
  if (options.sensors.empty()) core::ThrowInputError("--sensors", "no sensor given");
  std::vector<std::string> sensors = options.sensors;
  std::sort(sensors.begin(), sensors.end());
  for (size_t i = 1; i < sensors.size(); ++i) {
    if (sensors[i] == sensors[i - 1]) core::ThrowInputError("--sensors", "'" + sensors[i] + "' given twice");
  }
  std::vector<SuiteScene> scenes;
  if (options.random) {
    if (options.random->count < 1) core::ThrowInputError("--random", "needs at least one scene");
    if (!options.scene_names.empty()) core::ThrowInputError("--scene-names", "does not go with --random");
    if (options.random->first > UINT64_MAX - static_cast<uint64_t>(options.random->count)) {
      core::ThrowInputError("--random-first", "seed range overflows 64 bits");
    }
    for (int k = 0; k < options.random->count; ++k) {
      const uint64_t seed = options.random->first + static_cast<uint64_t>(k);
      scenes.push_back({RandomSceneName(seed), "", "", seed});
    }
    std::sort(scenes.begin(), scenes.end(), [](const SuiteScene& a, const SuiteScene& b) { return a.name < b.name; });
  } else {
    scenes = ListSuiteScenes(options.scenes_dir);
  }
  if (!options.scene_names.empty()) {
    std::vector<SuiteScene> chosen;
    for (const std::string& name : options.scene_names) {
      const auto it = std::find_if(scenes.begin(), scenes.end(), [&](const SuiteScene& s) { return s.name == name; });
      if (it == scenes.end()) core::ThrowInputError("--scene-names", "no scene '" + name + "' in " + options.scenes_dir);
      chosen.push_back(*it);
    }
    std::sort(chosen.begin(), chosen.end(), [](const SuiteScene& a, const SuiteScene& b) { return a.name < b.name; });
    chosen.erase(std::unique(chosen.begin(), chosen.end(),
                             [](const SuiteScene& a, const SuiteScene& b) { return a.name == b.name; }),
                 chosen.end());
    scenes = chosen;
  }
  std::vector<SuiteJob> jobs;
  for (const SuiteScene& scene : scenes) {
    for (const std::string& sensor : sensors) jobs.push_back({scene.name + "__" + sensor, scene, sensor});
  }
  return jobs;
}

const json* FindMetric(const json& metrics, const std::string& path) {
  const json* node = &metrics;
  size_t start = 0;
  while (true) {
    const size_t dot = path.find('.', start);
    const std::string key = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!node->is_object() || !node->contains(key)) return nullptr;
    node = &(*node)[key];
    if (dot == std::string::npos) return node;
    start = dot + 1;
  }
}

json MetricAt(const json& metrics, const std::string& path) {
  const json* node = FindMetric(metrics, path);
  return node ? *node : json(nullptr);
}

bool ValidMetricPath(const std::string& path) {
  if (path.empty()) return false;
  // Timing stages depend on the pipeline: any timing_ms.<stage>.median|p95|frames is accepted.
  if (path.rfind("timing_ms.", 0) == 0) {
    const size_t dot = path.rfind('.');
    const std::string leaf = path.substr(dot + 1);
    return dot > 10 && (leaf == "median" || leaf == "p95" || leaf == "frames");
  }
  const EvaluateOptions options;
  const MetricsAccumulator empty(options, 0.0, 10.0);
  const json schema = MetricsToJson(empty.Finish(), options);
  const json* node = FindMetric(schema, path);
  return node && (node->is_number() || node->is_null() || node->is_boolean());
}

json SuiteRow(const std::string& id, const std::string& scene, const std::string& sensor, const json& metrics) {
  json values = json::object();
  for (const std::string& path : RowMetricPaths()) values[path] = MetricAt(metrics, path);
  values["obstacle.distance_abs_error_m.max_within_3m"] =
      MaxBinError(MetricAt(metrics, "obstacle.distance_abs_error_m"), 3.0);
  values["obstacle_all.distance_abs_error_m.max_within_3m"] =
      MaxBinError(MetricAt(metrics, "obstacle_all.distance_abs_error_m"), 3.0);
  values["drop_off.distance_abs_error_m.max_within_4m"] =
      MaxBinError(MetricAt(metrics, "drop_off.distance_abs_error_m"), 4.0);
  return {{"id", id}, {"scene", scene}, {"sensor", sensor}, {"metrics", values}};
}

json SuiteConfig(const SuiteOptions& options, const std::vector<SuiteJob>& jobs) {
  json ids = json::array(), scenes = json::array(), sensors = json::array();
  std::set<std::string> scene_set, sensor_set;
  for (const SuiteJob& job : jobs) {
    ids.push_back(job.id);
    scene_set.insert(job.scene.name);
    sensor_set.insert(job.sensor);
  }
  for (const auto& s : scene_set) scenes.push_back(s);
  for (const auto& s : sensor_set) sensors.push_back(s);
  json streams = json::array();
  for (const std::string& s : options.streams) streams.push_back(s);  // a std::set: sorted
  json config = {{"sensors", sensors},
          {"scenes", scenes},
          {"frames", options.max_frames},
          {"sensor_options", options.sensor_options},
          {"detect_options", options.detect_overrides},
          {"seed", options.seed},
          {"reports", options.write_reports},
          {"sequences", options.keep_sequences},
          {"streams", streams},
          {"png_compression", options.png_compression},
          {"jobs", ids}};
  if (options.random) {
    config["random"] = {{"seed_first", options.random->first}, {"count", options.random->count}, {"fps", options.random->fps}};
  }
  return config;
}

std::string SuiteSummaryMarkdown(const json& config, const json& rows, const json& shard) {
  std::ostringstream out;
  out << "# wheelsight suite\n\n";
  out << "Scenes: " << config.at("scenes").size() << "; sensors: ";
  for (size_t i = 0; i < config.at("sensors").size(); ++i) {
    out << (i ? ", " : "") << config["sensors"][i].get<std::string>();
  }
  out << "; frames per job: " << (config.at("frames").get<int>() < 0 ? std::string("all") : config["frames"].dump())
      << "; sensor options: " << config.at("sensor_options").dump();
  if (config.contains("detect_options") && !config.at("detect_options").empty()) {
    out << "; detection options: " << config.at("detect_options").dump();
  }
  out << "; seed " << config.at("seed").dump() << ".\n";
  if (!shard.is_null()) {
    out << "Shard " << shard.at("index").get<int>() << "/" << shard.at("count").get<int>() << ": " << rows.size()
        << " of " << config.at("jobs").size() << " jobs.\n";
  }
  out << "\n| job | frames | ground TP | ground FP | height err m | pitch err deg | drop-off TP | drop-off FP | "
         "stairs TP | stairs FP | door TP | door FP | obstacle detected | obstacle err <= 3 m |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const json& row : rows) {
    const json& m = row.at("metrics");
    out << "| " << row.at("id").get<std::string>() << " | " << Int(m.at("frames")) << " | " << Percent(m.at("ground.tp"))
        << " | " << Percent(m.at("ground.fp")) << " | " << Fixed(m.at("camera.height_abs_error_m"), 4) << " | "
        << Fixed(m.at("camera.pitch_abs_error_deg"), 3) << " | " << Percent(m.at("drop_off.tp_rate")) << " | "
        << Percent(m.at("drop_off.fp_rate")) << " | " << Percent(m.at("stairs_up.tp_rate")) << " | "
        << Percent(m.at("stairs_up.fp_rate")) << " | " << Percent(m.at("door_open.tp_rate")) << " | "
        << Percent(m.at("door_open.fp_rate")) << " | " << Percent(m.at("obstacle.detected_rate")) << " | "
        << Fixed(m.at("obstacle.distance_abs_error_m.max_within_3m"), 3) << " |\n";
  }
  out << "\nRates are per frame (docs/metrics.md); n/a = the figure does not apply (no such hazard in view). "
         "Timings are in each job's metrics.json, not here (they differ run to run).\n";
  return out.str();
}

void WriteSuiteSummary(const std::string& out_dir, const json& config, const json& rows, const json& shard) {
  json summary = {{"format", kSuiteFormat}, {"kind", "suite"}, {"config", config},
                  {"jobs_total", config.at("jobs").size()}, {"rows", rows}};
  if (!shard.is_null()) summary["shard"] = shard;
  if (config.contains("random")) {
    summary["random"] = RandomSummaryBlock(config, rows);
    core::WriteTextFileAtomic((fs::path(out_dir) / "summary.html").string(),
                              RandomSummaryHtml(config, summary["random"], rows));
  }
  // summary.md first: summary.json is the marker of a complete folder.
  core::WriteTextFileAtomic((fs::path(out_dir) / "summary.md").string(), SuiteSummaryMarkdown(config, rows, shard));
  core::WriteTextFileAtomic((fs::path(out_dir) / "summary.json").string(), summary.dump(2) + "\n");
}

SuiteResult RunSuite(const SuiteOptions& options, const std::string& out_dir) {
  if (out_dir.empty()) core::ThrowInputError("--out", "an output folder is required");
  const std::vector<SuiteJob> jobs = ListSuiteJobs(options);
  // Every sensor and its options are checked before any job runs.
  const json config = SuiteConfig(options, jobs);
  for (const json& sensor : config.at("sensors")) {
    const auto made = sensors::MakeSensor(sensor.get<std::string>(), options.sensor_options);
    detect::ResolveOptions(made->DescribeDepth(), options.detect_overrides);
  }
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) core::ThrowInputError(out_dir, "cannot create the output folder: " + ec.message());
  fs::remove(fs::path(out_dir) / "summary.json", ec);
  fs::remove(fs::path(out_dir) / "summary.md", ec);
  fs::remove(fs::path(out_dir) / "summary.html", ec);
  const std::string random_scenes = (fs::path(out_dir) / "scenes").string();

  SuiteResult result;
  result.jobs_total = static_cast<int>(jobs.size());
  result.rows = json::array();
  std::set<std::string> written_scenes;
  std::vector<const SuiteJob*> mine;
  for (size_t k = 0; k < jobs.size(); ++k) {
    if (options.shard.Takes(static_cast<int>(k))) mine.push_back(&jobs[k]);
  }
  for (size_t n = 0; n < mine.size(); ++n) {
    const SuiteJob& job = *mine[n];
    if (options.progress) options.progress(job.id, static_cast<int>(n), static_cast<int>(mine.size()));
    RunOptions run;
    run.out_dir = (fs::path(out_dir) / "jobs" / job.id).string();
    const fs::path metrics_path = fs::path(run.out_dir) / "metrics.json";
    json description;
    SuiteScene scene = job.scene;
    if (scene.random_seed) {
      // The world of this job's seed: written once per shard (every sensor of
      // a scene uses the same files), and on a resumed run only when gone.
      const fs::path base = fs::path(random_scenes) / scene.name;
      scene.scene_path = base.string() + ".gltf";
      scene.trajectory_path = base.string() + ".traj.json";
      const std::string describe_path = base.string() + ".describe.json";
      if (!written_scenes.count(scene.name) &&
          !(options.resume && fs::exists(scene.scene_path) && fs::exists(scene.trajectory_path) && fs::exists(describe_path))) {
        WriteRandomScene(*scene.random_seed, options.random->fps, random_scenes);
      }
      written_scenes.insert(scene.name);
      description = json::parse(core::ReadTextFile(describe_path));
    }
    const bool reuse = options.resume && fs::exists(metrics_path);
    run.scene_path = scene.scene_path;
    run.trajectory_path = scene.trajectory_path;
    run.sensor = job.sensor;
    run.sensor_options = options.sensor_options;
    run.detect_overrides = options.detect_overrides;
    run.seed = options.seed;
    run.max_frames = options.max_frames;
    run.write_report = options.write_reports;
    run.streams = options.streams;
    run.png_compression = options.png_compression;
    run.keep_sequence = options.keep_sequences;
    run.evaluate = options.evaluate;
    run.report = options.report;
    run.progress = options.job_progress;
    run.notice = options.notice;
    if (!reuse) RunJob(run);
    // The row comes from the written metrics.json, exactly as merge reads it.
    const json metrics = json::parse(core::ReadTextFile(metrics_path.string()));
    json row = SuiteRow(job.id, job.scene.name, job.sensor, metrics);
    if (scene.random_seed) row.update(RandomRowExtras(description, metrics));
    result.rows.push_back(row);
    result.job_ids.push_back(job.id);
  }
  if (options.progress) options.progress("", static_cast<int>(mine.size()), static_cast<int>(mine.size()));
  const json shard = options.shard.IsWhole() ? json(nullptr)
                                             : json{{"index", options.shard.index}, {"count", options.shard.count}};
  WriteSuiteSummary(out_dir, config, result.rows, shard);
  result.summary_json = (fs::path(out_dir) / "summary.json").string();
  result.summary_md = (fs::path(out_dir) / "summary.md").string();
  return result;
}

}  // namespace wheelsight::jobs
