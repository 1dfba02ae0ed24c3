// The seed thesis's result tables (Tables 5.3-5.9 of
// ../shared/seed/000_2c393eda276ffd19.txt) with this run's figures side by
// side, as Markdown. `evaluate` prints them; the report embeds them.
#pragma once

#include <string>
#include <vector>

#include "eval/metrics.h"

namespace wheelsight::eval {

// One published figure of the seed (percent or milliseconds as printed there).
struct SeedFigure {
  std::string table;       // "5.4"
  std::string sensor;      // "stereo", "structured light"
  std::string algorithm;
  std::string tp, fp, fn;  // as printed ("98.58%", "> 30%", "" = not published)
};

// The seed's ground (Table 5.4) and hazard (Tables 5.5-5.7) figures.
std::vector<SeedFigure> SeedGroundFigures();
std::vector<SeedFigure> SeedHazardFigures(const std::string& hazard);  // "drop_off", "stairs_up", "door_open"

struct SeedTiming {
  std::string table;       // "5.8" (stereo, 320x240) or "5.9" (structured light, 640x480)
  std::string step;        // the seed's row
  double ms = 0.0;         // the seed's average time
  std::string stage;       // our stage name it corresponds to ("" = none)
};
std::vector<SeedTiming> SeedTimings();

// Markdown: ground (thesis protocol and ground_all) against Tables 5.3/5.4,
// hazards against 5.5-5.7, distance errors against section 5.6.5, camera and
// ego-motion, and per-stage timings against 5.8/5.9.
std::string ThesisTablesMarkdown(const Metrics& metrics, const EvaluateOptions& options = {});

}  // namespace wheelsight::eval
