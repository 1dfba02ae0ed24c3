#include "jobs/study.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "core/check.h"
#include "core/file_io.h"
#include "detect/presets.h"
#include "jobs/svg_plot.h"
#include "sensors/sensor.h"

namespace wheelsight::jobs {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// A swept "detect.<name>" is a detection option; any other name a sensor parameter.
bool IsDetectOption(const std::string& param) { return param.rfind("detect.", 0) == 0; }

bool ParseDouble(const std::string& s, double* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(*out);
}

// Round-trip-exact spelling of a parameter value for CSV and labels.
std::string Number(double v) {
  if (v == 0.0) return "0";
  char buffer[40];
  for (int digits = 6; digits <= 17; ++digits) {
    std::snprintf(buffer, sizeof(buffer), "%.*g", digits, v);
    if (std::strtod(buffer, nullptr) == v) break;
  }
  return buffer;
}

std::string CsvCell(const json& v) {
  if (v.is_null()) return "";
  if (v.is_boolean()) return v.get<bool>() ? "1" : "0";
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number()) return Number(v.get<double>());
  std::string s = v.is_string() ? v.get<std::string>() : v.dump();
  if (s.find_first_of(",\"\n") != std::string::npos) {
    std::string q = "\"";
    for (const char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  }
  return s;
}

}  // namespace

std::vector<double> Sweep::Values() const {
  std::vector<double> values;
  for (int i = 0; i < steps; ++i) {
    // Both ends exact; interior points linear.
    values.push_back(i == 0 ? from : (i == steps - 1 ? to : from + (to - from) * i / (steps - 1)));
  }
  return values;
}

Sweep ParseSweep(const std::string& text, const std::string& where) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    core::ThrowInputError(where, "expected PARAM=FROM:TO:STEPS, got '" + text + "'");
  }
  Sweep sweep;
  sweep.param = text.substr(0, eq);
  std::vector<std::string> parts;
  std::string rest = text.substr(eq + 1), part;
  std::stringstream ss(rest);
  while (std::getline(ss, part, ':')) parts.push_back(part);
  if (parts.size() != 3 || rest.back() == ':') {
    core::ThrowInputError(where, "expected PARAM=FROM:TO:STEPS, got '" + text + "'");
  }
  double steps = 0;
  if (!ParseDouble(parts[0], &sweep.from)) core::ThrowInputError(where, "FROM is not a number in '" + text + "'");
  if (!ParseDouble(parts[1], &sweep.to)) core::ThrowInputError(where, "TO is not a number in '" + text + "'");
  if (!ParseDouble(parts[2], &steps) || steps != std::floor(steps) || steps < 1 || steps > 1000) {
    core::ThrowInputError(where, "STEPS must be a whole number in [1, 1000] in '" + text + "'");
  }
  sweep.steps = static_cast<int>(steps);
  if (sweep.steps == 1 && sweep.to != sweep.from) {
    core::ThrowInputError(where, "STEPS 1 needs FROM == TO in '" + text + "'");
  }
  return sweep;
}

std::vector<StudyJob> ListStudyJobs(const StudyOptions& options) {
  if (options.sweeps.empty()) core::ThrowInputError("--sweep", "at least one sweep is required");
  if (options.metrics.empty()) core::ThrowInputError("--metric", "at least one metric is required");
  std::set<std::string> params;
  for (const Sweep& s : options.sweeps) {
    if (!params.insert(s.param).second) core::ThrowInputError("--sweep " + s.param, "swept twice");
    if (options.suite.sensor_options.contains(s.param) || options.suite.detect_overrides.contains(s.param)) {
      core::ThrowInputError("--sweep " + s.param, "also given with --set; give it one way");
    }
  }
  std::set<std::string> metrics;
  for (const std::string& m : options.metrics) {
    if (!ValidMetricPath(m)) {
      core::ThrowInputError("--metric " + m, "not a number in metrics.json (e.g. drop_off.tp_rate, ground.fp; "
                                             "see docs/metrics.md)");
    }
    if (!metrics.insert(m).second) core::ThrowInputError("--metric " + m, "given twice");
  }
  // Grid points: the last sweep varies fastest.
  std::vector<std::vector<double>> grid = {{}};
  for (const Sweep& s : options.sweeps) {
    std::vector<std::vector<double>> next;
    for (const auto& point : grid) {
      for (const double v : s.Values()) {
        next.push_back(point);
        next.back().push_back(v);
      }
    }
    grid = std::move(next);
  }
  if (grid.size() > 100000) core::ThrowInputError("--sweep", "more than 100000 grid points");
  // Sensor-major: (sensor, scene, grid index); the suite's (scene, sensor) list re-sorted.
  std::vector<SuiteJob> suite_jobs = ListSuiteJobs(options.suite);
  std::stable_sort(suite_jobs.begin(), suite_jobs.end(), [](const SuiteJob& a, const SuiteJob& b) {
    return a.sensor != b.sensor ? a.sensor < b.sensor : a.scene.name < b.scene.name;
  });
  std::vector<StudyJob> jobs;
  for (const SuiteJob& sj : suite_jobs) {
    for (size_t g = 0; g < grid.size(); ++g) {
      char index[24];  // a size_t in decimal always fits
      std::snprintf(index, sizeof(index), "%03zu", g);
      jobs.push_back({sj.id + "__" + index, sj.scene, sj.sensor, static_cast<int>(g), grid[g]});
    }
  }
  return jobs;
}

json StudyConfig(const StudyOptions& options, const std::vector<StudyJob>& jobs) {
  json sweeps = json::array();
  for (const Sweep& s : options.sweeps) {
    sweeps.push_back({{"param", s.param}, {"from", s.from}, {"to", s.to}, {"steps", s.steps}});
  }
  json ids = json::array();
  std::set<std::string> scene_set, sensor_set;
  for (const StudyJob& job : jobs) {
    ids.push_back(job.id);
    scene_set.insert(job.scene.name);
    sensor_set.insert(job.sensor);
  }
  return {{"sweeps", sweeps},
          {"metrics", options.metrics},
          {"sensors", std::vector<std::string>(sensor_set.begin(), sensor_set.end())},
          {"scenes", std::vector<std::string>(scene_set.begin(), scene_set.end())},
          {"frames", options.suite.max_frames},
          {"sensor_options", options.suite.sensor_options},
          {"detect_options", options.suite.detect_overrides},
          {"seed", options.suite.seed},
          {"jobs", ids}};
}

std::string StudyCsv(const json& config, const json& rows) {
  std::ostringstream out;
  out << "sensor,scene";
  for (const json& s : config.at("sweeps")) out << "," << CsvCell(s.at("param"));
  for (const json& m : config.at("metrics")) out << "," << CsvCell(m);
  out << "\n";
  for (const json& row : rows) {
    out << CsvCell(row.at("sensor")) << "," << CsvCell(row.at("scene"));
    for (const json& v : row.at("values")) out << "," << CsvCell(v);
    for (const json& m : config.at("metrics")) out << "," << CsvCell(row.at("metrics").at(m.get<std::string>()));
    out << "\n";
  }
  return out.str();
}

std::string StudyHtml(const json& config, const json& rows) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>wheelsight study</title>\n"
       "<style>body{font-family:sans-serif;margin:1.5em;color:#222}svg{margin:0 12px 12px 0}"
       "table{border-collapse:collapse;font-size:13px}th,td{border:1px solid #ccc;padding:3px 8px}</style>\n"
       "</head>\n<body>\n<h1>wheelsight study</h1>\n<table><tbody>\n";
  h << "<tr><th>sensors</th><td>" << HtmlEscape(config.at("sensors").dump()) << "</td></tr>\n";
  h << "<tr><th>scenes</th><td>" << HtmlEscape(config.at("scenes").dump()) << "</td></tr>\n";
  h << "<tr><th>sweeps</th><td>" << HtmlEscape(config.at("sweeps").dump()) << "</td></tr>\n";
  h << "<tr><th>frames per job</th><td>" << config.at("frames").dump() << "</td></tr>\n";
  h << "<tr><th>sensor options</th><td>" << HtmlEscape(config.at("sensor_options").dump()) << "</td></tr>\n";
  h << "<tr><th>seed</th><td>" << config.at("seed").dump() << "</td></tr>\n";
  h << "<tr><th>jobs</th><td>" << rows.size() << " of " << config.at("jobs").size() << "</td></tr>\n";
  h << "</tbody></table>\n";
  const json& sweeps = config.at("sweeps");
  int plot_id = 0;
  for (const json& metric_json : config.at("metrics")) {
    const std::string metric = metric_json.get<std::string>();
    h << "<h2>" << HtmlEscape(metric) << "</h2>\n";
    for (size_t p = 0; p < sweeps.size(); ++p) {
      // One line per (sensor, scene, values of the other sweeps), in first-seen (job) order.
      std::vector<std::string> order;
      std::map<std::string, PlotSeries> lines;
      for (const json& row : rows) {
        std::string label = row.at("sensor").get<std::string>() + " / " + row.at("scene").get<std::string>();
        for (size_t q = 0; q < sweeps.size(); ++q) {
          if (q == p) continue;
          label += ", " + sweeps[q].at("param").get<std::string>() + "=" + Number(row.at("values")[q].get<double>());
        }
        if (!lines.count(label)) {
          order.push_back(label);
          lines[label].label = label;
        }
        const json& v = row.at("metrics").at(metric);
        lines[label].x.push_back(row.at("values")[p].get<double>());
        lines[label].y.push_back(v.is_number() ? v.get<double>() : std::nan(""));
      }
      std::vector<PlotSeries> series;
      for (const std::string& label : order) {
        PlotSeries s = lines[label];
        // Sort by the parameter so the line runs left to right.
        std::vector<size_t> idx(s.x.size());
        for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
        std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return s.x[a] < s.x[b]; });
        PlotSeries sorted = s;
        for (size_t i = 0; i < idx.size(); ++i) sorted.x[i] = s.x[idx[i]], sorted.y[i] = s.y[idx[i]];
        series.push_back(sorted);
      }
      PlotOptions po;
      po.id = "study-" + std::to_string(plot_id++);
      po.title = metric + " against " + sweeps[p].at("param").get<std::string>();
      po.x_label = sweeps[p].at("param").get<std::string>();
      po.y_label = metric;
      const bool rate = metric.size() > 5 && (metric.find("_rate") != std::string::npos ||
                                              metric.rfind(".tp") == metric.size() - 3 ||
                                              metric.rfind(".fp") == metric.size() - 3 ||
                                              metric.rfind(".fn") == metric.size() - 3);
      if (rate) po.y_min = 0.0;
      po.height_px = 340 + 16 * static_cast<int>((series.size() + 1) / 2);
      h << SvgLinePlot(series, po);
    }
  }
  h << "<p style=\"color:#555;font-size:13px\">Data: study.csv. Empty cells / gaps: the metric does not apply "
       "(null in metrics.json).</p>\n</body>\n</html>\n";
  return h.str();
}

void WriteStudyOutputs(const std::string& out_dir, const json& config, const json& rows, const json& shard) {
  json study = {{"format", kStudyFormat}, {"kind", "study"}, {"config", config},
                {"jobs_total", config.at("jobs").size()}, {"rows", rows}};
  if (!shard.is_null()) study["shard"] = shard;
  const fs::path out(out_dir);
  core::WriteTextFileAtomic((out / "study.csv").string(), StudyCsv(config, rows));
  core::WriteTextFileAtomic((out / "study.html").string(), StudyHtml(config, rows));
  core::WriteTextFileAtomic((out / "study.json").string(), study.dump(2) + "\n");  // last: marks a complete folder
}

StudyResult RunStudy(const StudyOptions& options, const std::string& out_dir) {
  if (out_dir.empty()) core::ThrowInputError("--out", "an output folder is required");
  const std::vector<StudyJob> jobs = ListStudyJobs(options);
  const json config = StudyConfig(options, jobs);
  // Every (sensor, grid point) is made once before any job: an unknown or
  // out-of-range parameter is refused by the sensor, naming it.
  std::set<std::pair<std::string, int>> checked;
  for (const StudyJob& job : jobs) {
    if (!checked.insert({job.sensor, job.grid_index}).second) continue;
    json sensor_options = options.suite.sensor_options, detect_overrides = options.suite.detect_overrides;
    for (size_t s = 0; s < options.sweeps.size(); ++s) {
      (IsDetectOption(options.sweeps[s].param) ? detect_overrides : sensor_options)[options.sweeps[s].param] =
          job.values[s];
    }
    const auto sensor = sensors::MakeSensor(job.sensor, sensor_options);
    detect::ResolveOptions(sensor->DescribeDepth(), detect_overrides);
  }
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) core::ThrowInputError(out_dir, "cannot create the output folder: " + ec.message());
  for (const char* name : {"study.json", "study.csv", "study.html"}) fs::remove(fs::path(out_dir) / name, ec);

  std::vector<const StudyJob*> mine;
  for (size_t k = 0; k < jobs.size(); ++k) {
    if (options.suite.shard.Takes(static_cast<int>(k))) mine.push_back(&jobs[k]);
  }
  StudyResult result;
  result.jobs_total = static_cast<int>(jobs.size());
  result.rows = json::array();
  for (size_t n = 0; n < mine.size(); ++n) {
    const StudyJob& job = *mine[n];
    if (options.suite.progress) options.suite.progress(job.id, static_cast<int>(n), static_cast<int>(mine.size()));
    RunOptions run;
    run.scene_path = job.scene.scene_path;
    run.trajectory_path = job.scene.trajectory_path;
    run.sensor = job.sensor;
    run.sensor_options = options.suite.sensor_options;
    run.detect_overrides = options.suite.detect_overrides;
    json values = json::array();
    for (size_t s = 0; s < options.sweeps.size(); ++s) {
      (IsDetectOption(options.sweeps[s].param) ? run.detect_overrides : run.sensor_options)[options.sweeps[s].param] =
          job.values[s];
      values.push_back(job.values[s]);
    }
    run.seed = options.suite.seed;
    run.max_frames = options.suite.max_frames;
    run.out_dir = (fs::path(out_dir) / "jobs" / job.id).string();
    run.write_report = false;
    run.evaluate = options.suite.evaluate;
    run.progress = options.suite.job_progress;
    run.notice = options.suite.notice;
    RunJob(run);
    const json metrics = json::parse(core::ReadTextFile((fs::path(run.out_dir) / "metrics.json").string()));
    json picked = json::object();
    for (const std::string& m : options.metrics) picked[m] = MetricAt(metrics, m);
    result.rows.push_back({{"id", job.id}, {"sensor", job.sensor}, {"scene", job.scene.name},
                           {"values", values}, {"metrics", picked}});
  }
  if (options.suite.progress) {
    options.suite.progress("", static_cast<int>(mine.size()), static_cast<int>(mine.size()));
  }
  const json shard = options.suite.shard.IsWhole()
                         ? json(nullptr)
                         : json{{"index", options.suite.shard.index}, {"count", options.suite.shard.count}};
  WriteStudyOutputs(out_dir, config, result.rows, shard);
  result.csv_path = (fs::path(out_dir) / "study.csv").string();
  result.html_path = (fs::path(out_dir) / "study.html").string();
  return result;
}

}  // namespace wheelsight::jobs
