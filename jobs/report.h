// report.html: one self-contained page per run that opens offline. Images
// are inlined as base64 PNG data URIs and plots are generated inline SVG (no
// scripts, no fonts or styles from the network). Content:
//   - the run (scene, sensor, seed, frames);
//   - the thesis-style tables with the seed's published figures side by side
//     (eval::ThesisTablesMarkdown, rendered to HTML);
//   - measured against true distance per hazard type and the corridor
//     obstacle, matched detections only (the seed's Figure 5.30), and the
//     absolute error against true distance;
//   - per-frame strips for a sample of frames: colour, depth colour-mapped,
//     ground (green) / obstacles (red) overlay with the hazard lines
//     (detected: solid; truth: thin yellow), the top-down map when the
//     detections folder has one;
//   - the ego-motion diagnosis (estimators x depth sources, RPE; depth
//     error at the tracked points; time to contact), when enabled;
//   - a timeline per hazard type: truth visible, matched, missed, false
//     detections, one cell per frame index (SVG, counts as data-* attributes
//     and a table), and the distance over time (true nearest visible hazard
//     against the nearest detection and the matched one);
//   - per sampled frame a hazard overlay: detected drop-off / stairs / door
//     segments (solid, thick, through the detected floor frame) and the true
//     ones (dashed, same colour per type, through the true floor frame),
//     projected with the sequence's depth camera.
// Timings appear only in the thesis timing table (the only part of the page
// that differs between two runs of the same inputs; it sits between the
// markers kReportTimingBegin and kReportTimingEnd).
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "eval/ego_motion_diagnosis.h"
#include "eval/metrics.h"

namespace wheelsight::jobs {

inline constexpr const char* kReportTimingBegin = "<!-- timing:begin -->";
inline constexpr const char* kReportTimingEnd = "<!-- timing:end -->";

struct ReportOptions {
  // Frames shown as strips, evenly spread over the sequence (first and last included).
  int strip_frames = 6;
  // Width of each strip image (px); aspect kept. 320 = half a 640-wide frame.
  int thumbnail_width_px = 320;
  // Depth colour map range (m); <= 0 = the sensor's range_max_m (else 8 m).
  double depth_max_m = 0.0;
  // The ego-motion diagnosis section (eval/ego_motion_diagnosis.h): re-runs
  // the estimators with sensor and exact depth; needs the truth.
  bool ego_motion_diagnosis = true;
  bool Check(std::string* why) const;
};

struct ReportInput {
  std::string sequence_dir;
  std::string detections_dir;
  const eval::Metrics* metrics = nullptr;  // required
  eval::EvaluateOptions evaluate;          // the options the metrics were computed with
  std::string title = "wheelsight run";
  // Shown as the run's description (key -> value), e.g. scene, sensor, seed.
  nlohmann::json run_info = nlohmann::json::object();
  // The ego-motion diagnosis when the caller computed it already (the
  // pipelined run, eval::EgoMotionDiagnoser, with default options); else
  // the report computes it from the folders.
  std::optional<eval::EgoMotionDiagnosis> ego_motion_diagnosis;
};

// Per-frame state of one hazard type, for the timeline.
struct HazardFrameStatus {
  double timestamp_s = 0.0;
  bool has_truth = false;    // the frame has gt/
  bool visible = false;      // >= 1 visible hazard of the type (the scorer's HazardVisible)
  bool matched = false;      // a detection matched a visible hazard (SegmentsMatch)
  bool false_detection = false;  // a detection matching no hazard of its type
  int detections = 0;
  int matched_detections = 0;    // detections matching a visible hazard of the type
  int unmatched_detections = 0;  // detections matching none (each one a false detection)
  // Nearest visible true hazard of the type (its horizontal distance), when any.
  std::optional<double> true_distance_m;
  // Nearest detection of the type, and the nearest one that matched, when any.
  std::optional<double> detected_distance_m;
  std::optional<double> matched_distance_m;
};

// Frame counts of one hazard type's timeline (what the report's timeline shows).
struct HazardTimelineCounts {
  int frames = 0;
  int visible = 0;          // truth visible
  int matched = 0;          // truth visible and matched
  int missed = 0;           // truth visible, not matched
  int false_detection = 0;  // >= 1 detection matching no hazard
};
HazardTimelineCounts CountTimeline(const std::vector<HazardFrameStatus>& frames);

// One matched detection: true and measured distance.
struct DistanceSample {
  std::string type;          // "drop_off", "stairs_up", "door_open", "obstacle"
  double timestamp_s = 0.0;
  double true_m = 0.0;
  double measured_m = 0.0;
};

struct ReportData {
  // By hazard type ("drop_off", "stairs_up", "door_open"), one entry per frame.
  std::map<std::string, std::vector<HazardFrameStatus>> timeline;
  std::vector<DistanceSample> distances;
};

// Reads the sequence's truth (gt.json only) and the detections and computes
// the timeline and the distance samples with the scorer's own rules.
ReportData CollectReportData(const std::string& sequence_dir, const std::string& detections_dir,
                             const eval::EvaluateOptions& options);

// The whole page. Throws core::InputError naming the file on unreadable input.
std::string RenderReportHtml(const ReportInput& input, const ReportOptions& options);
// Renders and writes it atomically (temporary file + rename).
void WriteReport(const ReportInput& input, const ReportOptions& options, const std::string& path);

// ---- pieces, exposed for tests --------------------------------------------------
std::string Base64Encode(const std::string& bytes);
// "data:image/png;base64,..." of an 8-bit (1 or 3 channel) image.
std::string PngDataUri(const cv::Mat& image);
// Headings (#..###), pipe tables and paragraphs of Markdown as HTML (enough
// for ThesisTablesMarkdown's output; text is escaped).
std::string MarkdownToHtml(const std::string& markdown);
// `wanted` indices evenly spread over [0, count), first and last included, increasing, unique.
std::vector<int> SampleFrames(int count, int wanted);
// Depth (CV_32F m, 0 = none) as a colour image: TURBO-like map over (0, max_m], black where none.
cv::Mat ColorMapDepth(const cv::Mat& depth_m, double max_m);
// The page's sections that RenderReportHtml assembles, given their data:
// the run's table: run_info's entries (strings as they are, other values as
// JSON), the frame counts, and `sequence_sensor` unless run_info names the sensor.
std::string RenderRunSection(const nlohmann::json& run_info, const eval::Metrics& metrics,
                             const std::string& sequence_sensor);
// The thesis-style tables (eval::ThesisTablesMarkdown) as HTML, the part from
// "### Timings" on between kReportTimingBegin and kReportTimingEnd (the
// markers are there, adjacent, when the Markdown has no timings).
std::string RenderThesisSection(const std::string& thesis_markdown);
// The timeline's counts table (CountTimeline per hazard type; zeros for a
// type the timeline lacks), one row per type.
std::string RenderTimelineCounts(const std::map<std::string, std::vector<HazardFrameStatus>>& timeline);

}  // namespace wheelsight::jobs
