#include "eval/thesis_tables.h"

#include <cstdio>
#include <set>
#include <sstream>

namespace wheelsight::eval {
namespace {

std::string Percent(const std::optional<double>& fraction) {
  if (!fraction) return "n/a";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.2f%%", 100.0 * *fraction);
  return buffer;
}

std::string Fixed(const std::optional<double>& value, int digits, const char* unit) {
  if (!value) return "n/a";
  char buffer[48];
  std::snprintf(buffer, sizeof(buffer), "%.*f%s", digits, *value, unit);
  return buffer;
}

std::string Ms(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.3g", value);
  return buffer;
}

std::string Or(const std::string& s) { return s.empty() ? "—" : s; }

const HazardMetrics& HazardOf(const Metrics& m, const std::string& name) {
  if (name == "drop_off") return m.drop_off;
  if (name == "stairs_up") return m.stairs_up;
  return m.door_open;
}

}  // namespace

std::vector<SeedFigure> SeedGroundFigures() {
  return {
      {"5.4", "structured light", "Morphology operations", "99%", "0.5%", ""},
      {"5.4", "structured light", "Manduchi et al.'s algorithm", "98.3%", "0.2%", ""},
      {"5.4", "stereo", "Watershed based ground classification", "98.58%", "0.79%", ""},
  };
}

std::vector<SeedFigure> SeedHazardFigures(const std::string& hazard) {
  if (hazard == "drop_off") {
    return {{"5.5", "stereo", "Stereo and proposed straight line detector based", "100%", "6%", "0%"},
            {"5.5", "structured light", "Depth discontinuity based", "90.1%", "14%", "9.9%"},
            {"5.5", "stereo", "Murarka et al.'s stereo and motion based [19]", "100%", "7%", "0%"}};
  }
  if (hazard == "stairs_up") {
    return {{"5.6", "stereo", "Stereo and proposed straight line detector based", "100%", "> 30%", "0%"}};
  }
  if (hazard == "door_open") {
    return {{"5.7", "structured light", "Open door detection", "69%", "6%", "31%"}};
  }
  return {};
}

std::vector<SeedTiming> SeedTimings() {
  return {
      {"5.8", "Disparity interpolation/smoothing/noise-reduction", 52, "disparity_cleanup"},
      {"5.8", "RANSAC ground plane detection", 7, "ground_plane"},
      {"5.8", "Watershed segmentation", 170, "ground_classification"},
      {"5.8", "Standard deviation ridge straight line detection", 179, "lines"},
      {"5.8", "Drop-off detection", 2.5, "drop_off"},
      {"5.8", "Stairs up detection", 2.6, "stairs_up"},
      {"5.8", "Optical flow points selection", 225, "ego_motion"},
      {"5.8", "Optical flow points tracking and motion calculation", 54, "ego_motion"},
      {"5.9", "RANSAC ground plane detection", 45, "ground_plane"},
      {"5.9", "Ground pixel classification", 38, "ground_classification"},
      {"5.9", "Reference frame calculation", 26, "floor_frame"},
      {"5.9", "Obstacle detection", 180, "obstacles"},
      {"5.9", "Drop-off detection", 54, "drop_off"},
      {"5.9", "Open-door detection", 79, "doors"},
  };
}

std::string ThesisTablesMarkdown(const Metrics& m, const EvaluateOptions& options) {
  std::ostringstream out;
  const std::string who = m.oracle ? "wheelsight oracle (truth scored against itself)"
                                   : "wheelsight, " + (m.sensor.empty() ? std::string("this run") : m.sensor);
  out << "### Ground classification (seed Tables 5.3-5.4)\n\n"
      << "| Source | Algorithm | TP | FP | FN |\n|---|---|---|---|---|\n"
      << "| " << who << " | thesis protocol (no-depth pixels excluded) | " << Percent(m.ground.tp) << " | "
      << Percent(m.ground.fp) << " | " << Percent(m.ground.fn) << " |\n"
      << "| " << who << " | ground_all (no-depth pixels counted) | " << Percent(m.ground_all.tp) << " | "
      << Percent(m.ground_all.fp) << " | " << Percent(m.ground_all.fn) << " |\n";
  for (const SeedFigure& f : SeedGroundFigures()) {
    out << "| seed " << f.sensor << " (Table " << f.table << ") | " << f.algorithm << " | " << f.tp << " | " << f.fp
        << " | " << Or(f.fn) << " |\n";
  }
  out << "\nSeed Table 5.3 (stereo, watershed, five images): average TP 98.58%, FP 0.79%.\n\n";

  const char* names[3] = {"drop_off", "stairs_up", "door_open"};
  const char* titles[3] = {"Drop-offs (seed Table 5.5)", "Stairs up (seed Table 5.6)", "Open doors (seed Table 5.7)"};
  for (int k = 0; k < 3; ++k) {
    const HazardMetrics& h = HazardOf(m, names[k]);
    out << "### " << titles[k] << "\n\n| Source | Algorithm | frames with hazard | TP | FP | FN |\n"
        << "|---|---|---|---|---|---|\n"
        << "| " << who << " | per-frame matching (0.30 m, 20 deg) | " << h.frames_with_gt << " | " << Percent(h.tp_rate)
        << " | " << Percent(h.fp_rate) << " | " << Percent(h.fn_rate) << " |\n";
    for (const SeedFigure& f : SeedHazardFigures(names[k])) {
      out << "| seed " << f.sensor << " (Table " << f.table << ") | " << f.algorithm << " | — | " << f.tp << " | "
          << f.fp << " | " << Or(f.fn) << " |\n";
    }
    out << "\n";
  }

  out << "### Distance errors (largest absolute error per true-distance bin; seed section 5.6.5)\n\n| Feature |";
  for (int b = 0; b < options.num_distance_bins; ++b) out << " " << DistanceBinLabel(b, options) << " m |";
  out << "\n|---|";
  for (int b = 0; b < options.num_distance_bins; ++b) out << "---|";
  out << "\n";
  auto bins_row = [&](const std::string& name, const DistanceBins& bins) {
    out << "| " << name << " |";
    for (const auto& v : bins) out << " " << Fixed(v, 3, " m") << " |";
    out << "\n";
  };
  bins_row("drop-off", m.drop_off.distance_abs_error_m);
  bins_row("stairs up", m.stairs_up.distance_abs_error_m);
  bins_row("open door", m.door_open.distance_abs_error_m);
  bins_row("nearest obstacle (corridor)", m.obstacle.distance_abs_error_m);
  out << "\nSeed: drop-off error within 0.25 m up to 4 m and stairs up within 0.3 m up to 3 m (stereo); "
         "obstacles within 0.1 m up to 3 m (Kinect). Open-door width error: "
      << Fixed(m.door_open.width_abs_error_m, 3, " m") << ".\n\n";

  out << "### Camera frame and ego-motion\n\n| Figure | value |\n|---|---|\n"
      << "| camera height, mean abs error | " << Fixed(m.camera.height_abs_error_m, 4, " m") << " |\n"
      << "| pitch, mean abs error | " << Fixed(m.camera.pitch_abs_error_deg, 3, " deg") << " |\n"
      << "| roll, mean abs error | " << Fixed(m.camera.roll_abs_error_deg, 3, " deg") << " |\n"
      << "| frames with a plane / with truth | " << m.camera.frames_with_plane << " / " << m.camera.frames_with_gt
      << " |\n"
      << "| ego-motion RPE translation (" << m.ego_motion.delta_s << " s windows) | "
      << Fixed(m.ego_motion.rpe_trans_m, 4, " m") << " |\n"
      << "| ego-motion RPE rotation | " << Fixed(m.ego_motion.rpe_rot_deg, 3, " deg") << " |\n\n";

  out << "### Timings (seed Tables 5.8 stereo 320x240 and 5.9 structured light 640x480, averages)\n\n"
      << "| Stage | median ms | p95 ms | frames | seed Table 5.8 ms | seed Table 5.9 ms |\n"
      << "|---|---|---|---|---|---|\n";
  const std::vector<SeedTiming> seed = SeedTimings();
  auto seed_cell = [&](const std::string& stage, const std::string& table) {
    if (stage == "total") return std::string(table == "5.8" ? "692 (sum of its rows)" : "422 (sum of its rows)");
    double total = 0;
    std::string steps;
    for (const SeedTiming& s : seed) {
      if (s.stage != stage || s.table != table) continue;
      total += s.ms;
      steps += (steps.empty() ? "" : " + ") + s.step;
    }
    return steps.empty() ? std::string("—") : Ms(total) + " (" + steps + ")";
  };
  std::set<std::string> shown;
  for (const auto& [stage, s] : m.timing_ms) {
    shown.insert(stage);
    out << "| " << stage << " | " << Ms(s.median_ms) << " | " << Ms(s.p95_ms) << " | " << s.frames << " | "
        << seed_cell(stage, "5.8") << " | " << seed_cell(stage, "5.9") << " |\n";
  }
  for (const SeedTiming& s : seed) {
    if (shown.count(s.stage)) continue;
    shown.insert(s.stage);
    out << "| " << s.stage << " (not run) | n/a | n/a | 0 | " << seed_cell(s.stage, "5.8") << " | "
        << seed_cell(s.stage, "5.9") << " |\n";
  }
  if (!m.timing_ms.count("total")) {
    out << "| total (not reported) | n/a | n/a | 0 | " << seed_cell("total", "5.8") << " | " << seed_cell("total", "5.9")
        << " |\n";
  }
  return out.str();
}

}  // namespace wheelsight::eval
