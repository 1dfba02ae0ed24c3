// Sensor-noise studies, `wheelsight study`: sweep numeric sensor parameters
// or detection options over the suite and record chosen metrics.
//   --sweep PARAM=FROM:TO:STEPS   STEPS values from FROM to TO inclusive
//                                 (linear; STEPS = 1 gives FROM); several
//                                 sweeps form their Cartesian product
//   --metric NAME                 a JSON path into metrics.json ("drop_off.tp_rate", "ground.fp")
// Each parameter reaches the sensor by name through sensors::MakeSensor's
// options JSON (PARAM = value); a sensor that has no such parameter refuses
// it, naming it, before any job runs. A PARAM "detect.<name>" is a detection
// option (the option registry, `wheelsight options`) set over each sensor's
// preset, checked the same way.
//
// Jobs: sensors x scenes x grid points, sorted (sensor, scene, grid index),
// each a RunJob into DIR/jobs/<scene>__<sensor>__<grid index, 3 digits>/
// (no report.html: the study page is the report). Outputs:
//   DIR/study.json   configuration and one row per job (merge reads it)
//   DIR/study.csv    columns: sensor, scene, each param, each metric
//   DIR/study.html   inline-SVG line plots, metric against each swept
//                    parameter, one line per (sensor, scene[, other params])
// --shard i/N runs jobs k with k % N == i - 1; `merge` rebuilds the whole.
// No timing, timestamps or absolute paths in these files.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jobs/suite.h"

namespace wheelsight::jobs {

inline constexpr const char* kStudyFormat = "wheelsight-study/1";

struct Sweep {
  std::string param;
  double from = 0.0, to = 0.0;
  int steps = 1;
  std::vector<double> Values() const;
};
// Parses "PARAM=FROM:TO:STEPS"; throws InputError naming `where`.
Sweep ParseSweep(const std::string& text, const std::string& where = "--sweep");

struct StudyOptions {
  std::vector<Sweep> sweeps;                 // at least one, distinct params
  std::vector<std::string> metrics;          // at least one, valid metric paths
  SuiteOptions suite;                        // sensors, scenes, frames, seed, shard, sensor options
};

struct StudyJob {
  std::string id;                            // "<scene>__<sensor>__<grid index>"
  SuiteScene scene;
  std::string sensor;
  int grid_index = 0;
  std::vector<double> values;                // one per sweep
};
std::vector<StudyJob> ListStudyJobs(const StudyOptions& options);

nlohmann::json StudyConfig(const StudyOptions& options, const std::vector<StudyJob>& jobs);
// Writes study.json, study.csv and study.html for `rows` (job order).
void WriteStudyOutputs(const std::string& out_dir, const nlohmann::json& config, const nlohmann::json& rows,
                       const nlohmann::json& shard);
std::string StudyCsv(const nlohmann::json& config, const nlohmann::json& rows);
std::string StudyHtml(const nlohmann::json& config, const nlohmann::json& rows);

struct StudyResult {
  int jobs_total = 0;
  nlohmann::json rows;
  std::string csv_path, html_path;
};
StudyResult RunStudy(const StudyOptions& options, const std::string& out_dir);

}  // namespace wheelsight::jobs
