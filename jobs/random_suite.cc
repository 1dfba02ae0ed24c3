#include "jobs/random_suite.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>

#include "core/check.h"
#include "core/file_io.h"
#include "core/statistics.h"
#include "eval/metrics.h"
#include "jobs/svg_plot.h"
#include "scenes/random_scene.h"

namespace wheelsight::jobs {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

const char* const kBlocks[] = {"ground", "camera", "drop_off", "stairs_up", "door_open", "obstacle", "obstacle_all"};

using eval::RoundFigure;
json Ratio(double num, double den) { return den > 0 ? json(RoundFigure(num / den)) : json(nullptr); }

double Num(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : 0.0;
}

json P95(std::vector<double> samples) {
  if (samples.empty()) return nullptr;
  return RoundFigure(core::Quantile(std::move(samples), 0.95));
}

std::vector<double> SamplesOf(const std::vector<const json*>& pools, const std::string& key) {
  std::vector<double> out;
  for (const json* p : pools) {
    const json& s = p->value("error_samples", json::object());
    if (!s.contains(key) || !s.at(key).is_array()) continue;
    for (const json& v : s.at(key)) out.push_back(v.get<double>());
  }
  return out;
}

// The larger of two nullable figures.
json MaxOf(const json& a, const json& b) {
  if (!a.is_number()) return b.is_number() ? b : json(nullptr);
  if (!b.is_number()) return a;
  return std::max(a.get<double>(), b.get<double>());
}

json MaxBins(const std::vector<const json*>& blocks) {
  json out = json::object();
  for (const json* b : blocks) {
    const json bins = b->value("distance_abs_error_m", json::object());  // a copy: items() must not outlive it
    for (const auto& [label, value] : bins.items()) {
      out[label] = MaxOf(out.value(label, json(nullptr)), value);
    }
  }
  return out;
}

json PoolHazard(const std::vector<const json*>& pools, const std::string& name) {
  std::vector<const json*> blocks;
  for (const json* p : pools) {
    if (p->contains(name)) blocks.push_back(&p->at(name));
  }
  double frames = 0, fwg = 0, tp = 0, fp = 0, det = 0, matched = 0;
  json by_distance = json::object();
  json width_max = nullptr;
  bool has_width = false;
  for (const json* b : blocks) {
    frames += Num(*b, "frames"), fwg += Num(*b, "frames_with_gt"), tp += Num(*b, "tp_frames"), fp += Num(*b, "fp_frames");
    det += Num(*b, "detections"), matched += Num(*b, "matched_detections");
    const json by = b->value("tp_by_distance", json::object());
    for (const auto& [label, v] : by.items()) {
      json& slot = by_distance[label];
      if (!slot.is_object()) slot = {{"frames_with_gt", 0}, {"tp_frames", 0}};
      slot["frames_with_gt"] = slot.value("frames_with_gt", 0) + v.value("frames_with_gt", 0);
      slot["tp_frames"] = slot.value("tp_frames", 0) + v.value("tp_frames", 0);
    }
    if (b->contains("width_abs_error_m")) {
      has_width = true;
      width_max = MaxOf(width_max, b->at("width_abs_error_m"));
    }
  }
  json j = {{"frames", static_cast<int64_t>(frames)},
            {"frames_with_gt", static_cast<int64_t>(fwg)},
            {"tp_frames", static_cast<int64_t>(tp)},
            {"fp_frames", static_cast<int64_t>(fp)},
            {"detections", static_cast<int64_t>(det)},
            {"matched_detections", static_cast<int64_t>(matched)},
            {"tp_rate", Ratio(tp, fwg)},
            {"fn_rate", fwg > 0 ? json(RoundFigure(1.0 - tp / fwg)) : json(nullptr)},
            {"fp_rate", Ratio(fp, frames)},
            {"distance_abs_error_m", MaxBins(blocks)},
            {"distance_abs_error_m_p95", P95(SamplesOf(pools, name + ".distance_abs_error_m"))},
            {"tp_by_distance", by_distance}};
  if (has_width) {
    j["width_abs_error_m"] = width_max;
    j["width_abs_error_m_p95"] = P95(SamplesOf(pools, name + ".width_abs_error_m"));
  }
  return j;
}

json PoolGround(const std::vector<const json*>& pools) {
  double tg = 0, tn = 0, tp = 0, fp = 0;
  for (const json* p : pools) {
    const json& g = p->value("ground", json::object());
    tg += Num(g, "true_ground_px"), tn += Num(g, "true_non_ground_px"), tp += Num(g, "tp_px"), fp += Num(g, "fp_px");
  }
  return {{"tp", Ratio(tp, tg)},
          {"fp", Ratio(fp, tn)},
          {"fn", tg > 0 ? json(RoundFigure(1.0 - tp / tg)) : json(nullptr)},
          {"true_ground_px", static_cast<int64_t>(tg)},
          {"true_non_ground_px", static_cast<int64_t>(tn)},
          {"tp_px", static_cast<int64_t>(tp)},
          {"fp_px", static_cast<int64_t>(fp)}};
}

json PoolCamera(const std::vector<const json*>& pools) {
  double fwg = 0, fwp = 0, roll_sum = 0;
  json h_max = nullptr, p_max = nullptr, r_max = nullptr;
  for (const json* p : pools) {
    const json& c = p->value("camera", json::object());
    fwg += Num(c, "frames_with_gt");
    fwp += Num(c, "frames_with_plane");
    roll_sum += Num(c, "roll_abs_error_deg") * Num(c, "frames_with_plane");
    h_max = MaxOf(h_max, c.value("height_max_abs_error_m", json(nullptr)));
    p_max = MaxOf(p_max, c.value("pitch_max_abs_error_deg", json(nullptr)));
    r_max = MaxOf(r_max, c.value("roll_max_abs_error_deg", json(nullptr)));
  }
  const std::vector<double> heights = SamplesOf(pools, "camera.height_abs_error_m");
  const std::vector<double> pitches = SamplesOf(pools, "camera.pitch_abs_error_deg");
  auto mean = [](const std::vector<double>& v) {
    if (v.empty()) return json(nullptr);
    double s = 0;
    for (double x : v) s += x;
    return json(RoundFigure(s / static_cast<double>(v.size())));
  };
  return {{"height_abs_error_m", mean(heights)},
          {"pitch_abs_error_deg", mean(pitches)},
          {"roll_abs_error_deg", Ratio(roll_sum, fwp)},
          {"height_max_abs_error_m", h_max},
          {"pitch_max_abs_error_deg", p_max},
          {"roll_max_abs_error_deg", r_max},
          {"frames_with_gt", static_cast<int64_t>(fwg)},
          {"frames_with_plane", static_cast<int64_t>(fwp)},
          {"height_abs_error_m_p95", P95(heights)},
          {"pitch_abs_error_deg_p95", P95(pitches)}};
}

// `name`: "obstacle" (the nearest in view against the visible truth) or
// "obstacle_all" (the nearest reported, remembered ones included, against
// the whole corridor's truth).
json PoolObstacle(const std::vector<const json*>& pools, const std::string& name) {
  std::vector<const json*> blocks;
  double frames = 0, fwg = 0, detected = 0, fa = 0;
  for (const json* p : pools) {
    if (!p->contains(name) || !p->at(name).is_object()) continue;
    const json& o = p->at(name);
    blocks.push_back(&o);
    frames += Num(o, "frames"), fwg += Num(o, "frames_with_gt"), detected += Num(o, "frames_detected");
    fa += Num(o, "false_alarm_frames");
  }
  return {{"frames", static_cast<int64_t>(frames)},
          {"frames_with_gt", static_cast<int64_t>(fwg)},
          {"frames_detected", static_cast<int64_t>(detected)},
          {"false_alarm_frames", static_cast<int64_t>(fa)},
          {"detected_rate", Ratio(detected, fwg)},
          {"false_alarm_rate", Ratio(fa, frames - fwg)},
          {"distance_abs_error_m", MaxBins(blocks)},
          {"distance_abs_error_m_p95", P95(SamplesOf(pools, name + ".distance_abs_error_m"))}};
}

// The failure list's metrics: path in a row's pool, and whether low is bad.
struct FailureMetric {
  const char* path;
  bool low_is_bad;
};
const FailureMetric kFailureMetrics[] = {
    {"ground.tp", true},
    {"ground.fp", false},
    {"camera.height_abs_error_m_p95", false},
    {"camera.pitch_abs_error_deg_p95", false},
    {"drop_off.tp_rate", true},
    {"drop_off.fp_rate", false},
    {"drop_off.distance_abs_error_m_p95", false},
    {"stairs_up.tp_rate", true},
    {"stairs_up.fp_rate", false},
    {"stairs_up.distance_abs_error_m_p95", false},
    {"door_open.tp_rate", true},
    {"door_open.fp_rate", false},
    {"door_open.width_abs_error_m_p95", false},
    {"obstacle.distance_abs_error_m_p95", false},
    {"obstacle.false_alarm_rate", false},
    {"obstacle_all.distance_abs_error_m_p95", false},
};
constexpr size_t kWorst = 20;

json PoolValue(const json& row, const std::string& path) {
  const size_t dot = path.find('.');
  const json& pool = row.value("pool", json::object());
  const std::string block = path.substr(0, dot), key = path.substr(dot + 1);
  if (!pool.contains(block) || !pool.at(block).contains(key)) return nullptr;
  return pool.at(block).at(key);
}

}  // namespace

std::string RandomSceneName(uint64_t seed) {
  char name[40];
  std::snprintf(name, sizeof(name), "random_%08llu", static_cast<unsigned long long>(seed));
  return name;
}

json WriteRandomScene(uint64_t seed, double fps, const std::string& scenes_dir) {
  scenes::RandomSceneOptions options;
  options.seed = seed;
  options.fps = fps;
  const scenes::RandomScene scene = scenes::BuildRandomScene(options);
  std::error_code ec;
  fs::create_directories(scenes_dir, ec);
  if (ec) core::ThrowInputError(scenes_dir, "cannot create the scene folder: " + ec.message());
  const fs::path base = fs::path(scenes_dir) / RandomSceneName(seed);
  scenes::WriteBuiltScene(scene.built, base.string() + ".gltf", base.string() + ".traj.json");
  core::WriteTextFileAtomic(base.string() + ".describe.json", scene.description.dump(2) + "\n");
  return scene.description;
}

json RandomRowExtras(const json& d, const json& metrics) {
  json params = {{"type", d.at("type")},
                 {"edge_angle_deg", d.at("drive").value("edge_angle_deg", 0.0)},
                 {"speed_mps", d.at("drive").value("speed_mps", 0.0)},
                 {"spin_deg", d.at("drive").value("spin_deg", 0.0)},
                 {"floor_family", d.at("floor").at("family")},
                 {"floor_contrast", d.at("floor").at("contrast")},
                 {"floor_repeat_m", d.at("floor").at("repeat_m")},
                 {"wall_family", d.at("walls").at("family")},
                 {"mount_height_m", d.at("mount").at("height_m")},
                 {"pitch_deg", d.at("mount").at("pitch_deg")},
                 {"roll_deg", d.at("mount").at("roll_deg")}};
  const json& hazard = d.value("hazard", json::object());
  const std::string kind = hazard.value("kind", "none");
  params["hazard"] = kind;
  if (kind == "drop_off") {
    params["drop_m"] = hazard.at("drop_m");
    params["beyond"] = hazard.at("beyond");
  } else if (kind == "stairs_up" || kind == "stairs_down") {
    params["steps"] = hazard.at("steps");
    params["rise_m"] = hazard.at("rise_m");
    params["run_m"] = hazard.at("run_m");
    params["stair_width_m"] = hazard.at("width_m");
    if (kind == "stairs_down") params["drop_m"] = RoundFigure(hazard.at("steps").get<double>() * hazard.at("rise_m").get<double>());
  } else if (kind == "door") {
    params["door_width_m"] = hazard.at("door_width_m");
    params["wall_thickness_m"] = hazard.at("wall_thickness_m");
  } else if (kind == "ramp") {
    params["slope_deg"] = hazard.at("slope_deg");
  }
  json pool = json::object();
  for (const char* block : kBlocks) pool[block] = metrics.value(block, json::object());
  pool["error_samples"] = metrics.value("error_samples", json::object());
  return {{"random", {{"seed", d.at("seed")}, {"type", d.at("type")}, {"params", params}}}, {"pool", pool}};
}

json PoolMetricBlocks(const std::vector<const json*>& pools) {
  return {{"scenes", pools.size()},
          {"ground", PoolGround(pools)},
          {"camera", PoolCamera(pools)},
          {"drop_off", PoolHazard(pools, "drop_off")},
          {"stairs_up", PoolHazard(pools, "stairs_up")},
          {"door_open", PoolHazard(pools, "door_open")},
          {"obstacle", PoolObstacle(pools, "obstacle")},
          {"obstacle_all", PoolObstacle(pools, "obstacle_all")}};
}

json RandomSummaryBlock(const json& config, const json& rows) {
  const json& random = config.at("random");
  json block = {{"seed_first", random.at("seed_first")}, {"count", random.at("count")}, {"fps", random.at("fps")}};
  // sensor -> type -> pools (std::map: sorted keys).
  std::map<std::string, std::map<std::string, std::vector<const json*>>> groups;
  for (const json& row : rows) {
    if (!row.contains("pool")) continue;
    const std::string sensor = row.at("sensor").get<std::string>();
    groups[sensor][row.at("random").at("type").get<std::string>()].push_back(&row.at("pool"));
    groups[sensor]["all"].push_back(&row.at("pool"));
  }
  json sensors = json::object();
  for (const auto& [sensor, types] : groups) {
    for (const auto& [type, pools] : types) sensors[sensor][type] = PoolMetricBlocks(pools);
  }
  block["sensors"] = sensors;
  json failures = json::array();
  for (const auto& [sensor, types] : groups) {
    (void)types;
    for (const FailureMetric& metric : kFailureMetrics) {
      std::vector<std::pair<double, const json*>> scored;
      for (const json& row : rows) {
        if (!row.contains("pool") || row.at("sensor") != sensor) continue;
        const json v = PoolValue(row, metric.path);
        if (v.is_number()) scored.emplace_back(v.get<double>(), &row);
      }
      std::stable_sort(scored.begin(), scored.end(), [&](const auto& a, const auto& b) {
        if (a.first != b.first) return metric.low_is_bad ? a.first < b.first : a.first > b.first;
        return a.second->at("random").at("seed").template get<uint64_t>() <
               b.second->at("random").at("seed").template get<uint64_t>();
      });
      json worst = json::array();
      for (size_t k = 0; k < scored.size() && k < kWorst; ++k) {
        const json& r = scored[k].second->at("random");
        worst.push_back({{"seed", r.at("seed")}, {"type", r.at("type")}, {"value", scored[k].first}, {"params", r.at("params")}});
      }
      failures.push_back({{"sensor", sensor}, {"metric", metric.path}, {"worst", worst}});
    }
  }
  block["failures"] = failures;
  return block;
}

namespace {

// TP rate of the scene's own hazard kind, summed over scenes falling in each x bin.
struct BinnedRate {
  std::vector<double> tp, total;
};

std::string HazardOfType(const std::string& type) {
  if (type == "dropoff" || type == "curb" || type == "stairs_down") return "drop_off";
  if (type == "stairs_up") return "stairs_up";
  if (type == "door") return "door_open";
  return "";
}

PlotSeries RateSeries(const std::string& label, const std::vector<double>& centres, const BinnedRate& b) {
  PlotSeries s;
  s.label = label;
  s.x = centres;
  for (size_t i = 0; i < centres.size(); ++i) s.y.push_back(b.total[i] > 0 ? b.tp[i] / b.total[i] : std::nan(""));
  return s;
}

}  // namespace

std::string RandomSummaryHtml(const json& config, const json& block, const json& rows) {
  std::vector<std::string> sensors;
  for (const auto& [sensor, types] : block.at("sensors").items()) {
    (void)types;
    sensors.push_back(sensor);
  }
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>wheelsight random suite</title>\n"
       << "<style>body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse}"
       << "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#f3f3f3}"
       << ".plots{display:flex;flex-wrap:wrap;gap:1em}</style></head><body>\n";
  html << "<h1>Random suite: seeds " << block.at("seed_first").dump() << " to "
       << (block.at("seed_first").get<uint64_t>() + block.at("count").get<uint64_t>() - 1) << "</h1>\n";
  html << "<p>Scene worlds from <code>wheelsight scene random</code> at " << block.at("fps").dump()
       << " fps; sensor options " << HtmlEscape(config.at("sensor_options").dump())
       << ". Rates are per frame, pooled over the scenes (docs/metrics.md).</p>\n";
  // The pooled table.
  html << "<table><tr><th>sensor</th><th>type</th><th>scenes</th><th>ground TP</th><th>ground FP</th>"
       << "<th>height p95 m</th><th>pitch p95 deg</th><th>drop-off TP</th><th>drop-off FP</th><th>drop-off dist p95 m</th>"
       << "<th>stairs TP</th><th>stairs FP</th><th>door TP</th><th>door FP</th><th>door width p95 m</th>"
       << "<th>obstacle dist p95 m</th></tr>\n";
  // A figure scaled and rounded; percentages (scale 100) get their sign, n/a stays bare.
  auto cell = [](const json& v, double scale, int digits) {
    if (!v.is_number()) return std::string("n/a");
    char buffer[32];
    std::snprintf(buffer, sizeof(buffer), "%.*f%s", digits, v.get<double>() * scale, scale == 100 ? "%" : "");
    return std::string(buffer);
  };
  for (const auto& [sensor, types] : block.at("sensors").items()) {
    for (const auto& [type, m] : types.items()) {
      html << "<tr><td>" << HtmlEscape(sensor) << "</td><td>" << HtmlEscape(type) << "</td><td>" << m.at("scenes").dump()
           << "</td><td>" << cell(m["ground"]["tp"], 100, 2) << "</td><td>" << cell(m["ground"]["fp"], 100, 2) << "</td><td>"
           << cell(m["camera"]["height_abs_error_m_p95"], 1, 3) << "</td><td>" << cell(m["camera"]["pitch_abs_error_deg_p95"], 1, 2)
           << "</td><td>" << cell(m["drop_off"]["tp_rate"], 100, 1) << "</td><td>" << cell(m["drop_off"]["fp_rate"], 100, 1)
           << "</td><td>" << cell(m["drop_off"]["distance_abs_error_m_p95"], 1, 3) << "</td><td>"
           << cell(m["stairs_up"]["tp_rate"], 100, 1) << "</td><td>" << cell(m["stairs_up"]["fp_rate"], 100, 1) << "</td><td>"
           << cell(m["door_open"]["tp_rate"], 100, 1) << "</td><td>" << cell(m["door_open"]["fp_rate"], 100, 1) << "</td><td>"
           << cell(m["door_open"]["width_abs_error_m_p95"], 1, 3) << "</td><td>"
           << cell(m["obstacle"]["distance_abs_error_m_p95"], 1, 3) << "</td></tr>\n";
    }
  }
  html << "</table>\n<div class=\"plots\">\n";

  // 1. TP rate against true distance, per hazard kind and sensor (all scenes).
  {
    std::vector<PlotSeries> series;
    for (const std::string& sensor : sensors) {
      for (const char* kind : {"drop_off", "stairs_up", "door_open"}) {
        const json& by = block.at("sensors").at(sensor).at("all").at(kind).at("tp_by_distance");
        PlotSeries s;
        s.label = sensor + " " + kind;
        for (const auto& [label, v] : by.items()) {
          const double lo = std::atof(label.c_str());
          const double n = v.value("frames_with_gt", 0), tp = v.value("tp_frames", 0);
          s.x.push_back(lo + 0.5);
          s.y.push_back(n > 0 ? tp / n : std::nan(""));
        }
        series.push_back(s);
      }
    }
    PlotOptions o;
    o.title = "TP rate against true distance";
    o.x_label = "true distance of the nearest visible hazard (m, bin centre)";
    o.y_label = "TP rate";
    o.y_min = 0.0, o.y_max = 1.0;
    o.id = "tp_distance";
    html << SvgLinePlot(series, o) << "\n";
  }
  // 2-5: per-scene parameters, binned.
  struct Dimension {
    const char* id;
    const char* title;
    const char* x_label;
    std::function<double(const json& params)> x;  // NaN = not applicable
    std::vector<double> edges;
    bool ground;  // ground TP (pixels) instead of the hazard TP
  };
  const std::vector<std::string>& families = scenes::TextureFamilies();
  auto family_index = [&](const json& p) {
    const auto it = std::find(families.begin(), families.end(), p.value("floor_family", std::string()));
    return it == families.end() ? std::nan("") : static_cast<double>(it - families.begin());
  };
  std::vector<double> family_edges;
  for (size_t i = 0; i <= families.size(); ++i) family_edges.push_back(static_cast<double>(i) - 0.5);
  std::string family_axis = "floor texture family:";
  for (size_t i = 0; i < families.size(); ++i) family_axis += " " + std::to_string(i) + " " + families[i];
  const std::vector<Dimension> dims = {
      {"edge_angle", "Hazard TP rate against edge angle", "edge angle to the drive (deg)",
       [](const json& p) { return p.value("edge_angle_deg", 0.0); }, {0, 10, 20, 30, 40.001}, false},
      {"drop_height", "Drop-off TP rate against drop height", "drop height (m)",
       [](const json& p) { return p.contains("drop_m") ? p.at("drop_m").get<double>() : std::nan(""); },
       {0.0, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 3.0}, false},
      {"family_hazard", "Hazard TP rate against floor texture family", family_axis.c_str(), family_index, family_edges, false},
      {"family_ground", "Ground TP (pixels) against floor texture family", family_axis.c_str(), family_index, family_edges, true},
      {"pitch", "Hazard TP rate against mount pitch", "mount pitch (deg)",
       [](const json& p) { return p.value("pitch_deg", 0.0); }, {-35, -30, -25, -20, -15, -10.0 + 1e-9}, false},
      {"pitch_ground", "Ground TP (pixels) against mount pitch", "mount pitch (deg)",
       [](const json& p) { return p.value("pitch_deg", 0.0); }, {-35, -30, -25, -20, -15, -10.0 + 1e-9}, true},
  };
  for (const Dimension& dim : dims) {
    std::vector<double> centres;
    for (size_t i = 0; i + 1 < dim.edges.size(); ++i) centres.push_back(0.5 * (dim.edges[i] + dim.edges[i + 1]));
    std::vector<PlotSeries> series;
    for (const std::string& sensor : sensors) {
      BinnedRate b{std::vector<double>(centres.size(), 0.0), std::vector<double>(centres.size(), 0.0)};
      for (const json& row : rows) {
        if (!row.contains("pool") || row.at("sensor") != sensor) continue;
        const json& params = row.at("random").at("params");
        const double x = dim.x(params);
        if (!std::isfinite(x)) continue;
        size_t bin = centres.size();
        for (size_t i = 0; i + 1 < dim.edges.size(); ++i) {
          if (x >= dim.edges[i] && x < dim.edges[i + 1]) bin = i;
        }
        if (bin == centres.size()) continue;
        const json& pool = row.at("pool");
        if (dim.ground) {
          b.tp[bin] += Num(pool.at("ground"), "tp_px");
          b.total[bin] += Num(pool.at("ground"), "true_ground_px");
        } else {
          const std::string kind = HazardOfType(row.at("random").at("type").get<std::string>());
          if (kind.empty()) continue;
          b.tp[bin] += Num(pool.at(kind), "tp_frames");
          b.total[bin] += Num(pool.at(kind), "frames_with_gt");
        }
      }
      series.push_back(RateSeries(sensor, centres, b));
    }
    PlotOptions o;
    o.title = dim.title;
    o.x_label = dim.x_label;
    o.y_label = dim.ground ? "ground TP" : "TP rate";
    o.y_min = dim.ground ? std::optional<double>() : std::optional<double>(0.0);
    o.y_max = 1.0;
    o.id = dim.id;
    html << SvgLinePlot(series, o) << "\n";
  }
  html << "</div>\n<h2>Worst scenes</h2>\n<p>Per metric and sensor, the five worst (summary.json lists twenty); "
          "rebuild one with <code>wheelsight scene random --seed S</code>.</p>\n<table><tr><th>sensor</th><th>metric</th>"
          "<th>seeds (type: value)</th></tr>\n";
  for (const json& f : block.at("failures")) {
    html << "<tr><td>" << HtmlEscape(f.at("sensor").get<std::string>()) << "</td><td>"
         << HtmlEscape(f.at("metric").get<std::string>()) << "</td><td style=\"text-align:left\">";
    for (size_t k = 0; k < f.at("worst").size() && k < 5; ++k) {
      const json& w = f.at("worst")[k];
      html << (k ? ", " : "") << w.at("seed").dump() << " (" << HtmlEscape(w.at("type").get<std::string>()) << ": "
           << FormatNumber(w.at("value").get<double>(), 3) << ")";
    }
    html << "</td></tr>\n";
  }
  html << "</table>\n</body></html>\n";
  return html.str();
}

}  // namespace wheelsight::jobs
