#include "jobs/report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <unordered_map>

#include "core/check.h"
#include "core/file_io.h"
#include "core/image_io.h"
#include "core/sequence.h"
#include "detect/depth_geometry.h"
#include "detect/detections_io.h"
#include "detect/floor_frame.h"
#include "detect/pipeline.h"
#include "eval/ego_motion_diagnosis.h"
#include "eval/ground_truth_reader.h"
#include "eval/thesis_tables.h"
#include "jobs/svg_plot.h"

namespace wheelsight::jobs {
namespace fs = std::filesystem;
using json = nlohmann::json;
using eval::DiagnoseEgoMotion;
using eval::EgoMotionDiagnosis;
using eval::EgoMotionDiagnosisMarkdown;
using eval::EgoMotionDiagnosisOptions;
using eval::EvaluateOptions;
using eval::FrameInput;
using eval::GroundTruthFrame;
using eval::GtHazard;
using eval::HazardMetrics;
using eval::HazardVisible;
using eval::Metrics;
using eval::MetricsAccumulator;
using eval::MidpointDistanceM;
using eval::ReadGroundTruthFrame;
using eval::SegmentsMatch;
using eval::ThesisTablesMarkdown;

namespace {

const char* kHazardTypes[3] = {"drop_off", "stairs_up", "door_open"};
const char* kHazardTitles[3] = {"Drop-offs", "Stairs up", "Open doors"};

// Scene hazard types onto the scored types (the scorer counts stairs going down as a drop-off).
std::string ScoredType(const std::string& truth_type) {
  if (truth_type == "stairs_down") return "drop_off";
  return truth_type;
}

std::vector<detect::Segment3> DetectedSegments(const detect::Detections& d, const std::string& type) {
  std::vector<detect::Segment3> out;
  if (type == "drop_off") for (const auto& x : d.drop_offs) out.push_back(x.segment);
  if (type == "stairs_up") for (const auto& x : d.stairs_up) out.push_back(x.segment);
  if (type == "door_open") for (const auto& x : d.doors) out.push_back(x.segment);
  return out;
}

std::vector<double> DetectedDistances(const detect::Detections& d, const std::string& type) {
  std::vector<double> out;
  if (type == "drop_off") for (const auto& x : d.drop_offs) out.push_back(x.distance_m);
  if (type == "stairs_up") for (const auto& x : d.stairs_up) out.push_back(x.distance_m);
  if (type == "door_open") for (const auto& x : d.doors) out.push_back(x.distance_m);
  return out;
}

const HazardMetrics& HazardOf(const Metrics& m, int k) {
  return k == 0 ? m.drop_off : (k == 1 ? m.stairs_up : m.door_open);
}

std::optional<double> SensorRangeMax(const core::SequenceManifest& manifest) {
  const json& p = manifest.sensor_parameters;
  if (p.is_object() && p.contains("range_max_m") && p["range_max_m"].is_number()) return p["range_max_m"].get<double>();
  return std::nullopt;
}

std::optional<double> SensorRangeMin(const core::SequenceManifest& manifest) {
  const json& p = manifest.sensor_parameters;
  if (p.is_object() && p.contains("range_min_m") && p["range_min_m"].is_number()) return p["range_min_m"].get<double>();
  return std::nullopt;
}

cv::Mat Thumbnail(const cv::Mat& image, int width_px) {
  if (image.empty() || image.cols <= width_px) return image;
  cv::Mat out;
  const int height = std::max(1, static_cast<int>(std::lround(image.rows * static_cast<double>(width_px) / image.cols)));
  cv::resize(image, out, cv::Size(width_px, height), 0, 0, cv::INTER_AREA);
  return out;
}

cv::Mat To8BitBgr(const cv::Mat& image) {
  if (image.empty()) return image;
  cv::Mat m = image;
  if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 256.0);
  else if (m.depth() != CV_8U) {
    double lo = 0, hi = 1;
    cv::minMaxLoc(m, &lo, &hi);
    m.convertTo(m, CV_8U, hi > lo ? 255.0 / (hi - lo) : 1.0, hi > lo ? -lo * 255.0 / (hi - lo) : 0.0);
  }
  if (m.channels() == 1) cv::cvtColor(m, m, cv::COLOR_GRAY2BGR);
  return m;
}

// Depth the frame carries, or f B / d from its disparity (stereo).
cv::Mat FrameDepth(const core::Frame& frame) {
  if (!frame.depth_m.empty()) return frame.depth_m;
  if (!frame.disparity_px.empty() && frame.baseline_m > 0.0) {
    cv::Mat depth(frame.disparity_px.size(), CV_32F, cv::Scalar(0));
    const double fb = frame.depth_camera.fx * frame.baseline_m;
    for (int v = 0; v < depth.rows; ++v) {
      const float* d = frame.disparity_px.ptr<float>(v);
      float* z = depth.ptr<float>(v);
      for (int u = 0; u < depth.cols; ++u) z[u] = d[u] > 0.0f ? static_cast<float>(fb / d[u]) : 0.0f;
    }
    return depth;
  }
  return {};
}

// Draws a floor-frame segment into the image through `floor` (clipped to z > 5 cm in front).
// With `dashed`, every other piece is left out. Returns whether any piece was drawn.
bool DrawFloorSegment(cv::Mat* image, const core::PinholeCamera& camera, const detect::FloorFrame& floor,
                      const detect::Segment3& segment, const cv::Scalar& colour, int thickness, bool dashed = false) {
  const int pieces = 32;
  const double sx = image->cols / static_cast<double>(camera.width);
  const double sy = image->rows / static_cast<double>(camera.height);
  auto at = [&](int i) {
    const double t = static_cast<double>(i) / pieces;
    return floor.ToCam(segment.a_in_floor + t * (segment.b_in_floor - segment.a_in_floor));
  };
  bool drawn = false;
  const cv::Rect inside(0, 0, image->cols, image->rows);
  for (int i = 0; i < pieces; ++i) {
    if (dashed && i % 2 == 1) continue;
    const Eigen::Vector3d p = at(i), q = at(i + 1);
    if (p.z() < 0.05 || q.z() < 0.05) continue;
    const Eigen::Vector2d a = camera.Project(p), b = camera.Project(q);
    if (!std::isfinite(a.x()) || !std::isfinite(b.x())) continue;
    if (std::abs(a.x()) > 1e5 || std::abs(a.y()) > 1e5 || std::abs(b.x()) > 1e5 || std::abs(b.y()) > 1e5) continue;
    cv::Point pa(static_cast<int>(std::lround(a.x() * sx)), static_cast<int>(std::lround(a.y() * sy)));
    cv::Point pb(static_cast<int>(std::lround(b.x() * sx)), static_cast<int>(std::lround(b.y() * sy)));
    if (!cv::clipLine(inside, pa, pb)) continue;
    cv::line(*image, pa, pb, colour, thickness, cv::LINE_AA);
    drawn = true;
  }
  return drawn;
}

// Pixels whose floor-frame point lies inside a detected obstacle box (2 cm margin), not ground.
cv::Mat ObstacleMask(const cv::Mat& depth_m, const detect::RayTable& rays, const detect::FloorFrame& floor,
                     const detect::Detections& det, const cv::Mat& ground_mask) {
  cv::Mat mask(depth_m.size(), CV_8U, cv::Scalar(0));
  if (det.obstacles.empty()) return mask;
  detect::FloorPointsOptions points_options;
  points_options.min_depth_m = 0.01;
  points_options.max_depth_m = 1e6;
  const cv::Mat points = detect::ComputeFloorPoints(depth_m, rays, floor, points_options);
  const double margin = 0.02;
  for (int v = 0; v < points.rows; ++v) {
    const cv::Vec3f* p = points.ptr<cv::Vec3f>(v);
    uint8_t* m = mask.ptr<uint8_t>(v);
    const uint8_t* g = ground_mask.empty() ? nullptr : ground_mask.ptr<uint8_t>(v);
    for (int u = 0; u < points.cols; ++u) {
      if (!std::isfinite(p[u][0]) || (g && g[u])) continue;
      for (const detect::Obstacle& o : det.obstacles) {
        if (p[u][0] >= o.min_in_floor.x() - margin && p[u][0] <= o.max_in_floor.x() + margin &&
            p[u][1] >= o.min_in_floor.y() - margin && p[u][1] <= o.max_in_floor.y() + margin &&
            p[u][2] >= o.min_in_floor.z() - margin && p[u][2] <= o.max_in_floor.z() + margin) {
          m[u] = 255;
          break;
        }
      }
    }
  }
  return mask;
}

std::string Img(const cv::Mat& image, const std::string& alt) {
  return "<img src=\"" + PngDataUri(image) + "\" alt=\"" + HtmlEscape(alt) + "\" width=\"" +
         std::to_string(image.cols) + "\" height=\"" + std::to_string(image.rows) + "\">";
}

std::string Figure(const std::string& body, const std::string& caption) {
  return "<figure>" + body + "<figcaption>" + HtmlEscape(caption) + "</figcaption></figure>";
}

// Which timeline row a frame is on: 0 truth visible, 1 matched, 2 missed, 3 false detection.
bool OnRow(const HazardFrameStatus& f, int row) {
  switch (row) {
    case 0: return f.visible;
    case 1: return f.visible && f.matched;
    case 2: return f.visible && !f.matched;
    default: return f.false_detection;
  }
}

// One row per status, one cell per frame index (x = frame index); the counts
// ride along as data-* attributes so a reader (or a test) needs no pixel work.
std::string TimelineSvg(const std::vector<HazardFrameStatus>& frames, const std::string& id) {
  const int width = 760, label_w = 150, row_h = 16, rows = 4, top = 6;
  const int height = top + rows * (row_h + 4) + 30;
  const double pw = width - label_w - 10;
  const int n = static_cast<int>(frames.size());
  const HazardTimelineCounts c = CountTimeline(frames);
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"timeline\" id=\"" << HtmlEscape(id) << "\" data-frames=\""
    << c.frames << "\" data-visible=\"" << c.visible << "\" data-matched=\"" << c.matched << "\" data-missed=\""
    << c.missed << "\" data-false=\"" << c.false_detection << "\" width=\"" << width << "\" height=\"" << height
    << "\" viewBox=\"0 0 " << width << " " << height << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  const char* labels[rows] = {"truth visible", "detected, matched (TP)", "missed (FN)", "detected, unmatched (FP)"};
  const char* classes[rows] = {"visible", "matched", "missed", "false"};
  const char* colours[rows] = {"#888888", "#009E73", "#E69F00", "#D55E00"};
  const double cell = n > 0 ? pw / n : pw;
  for (int r = 0; r < rows; ++r) {
    const int y = top + r * (row_h + 4);
    s << "<text x=\"0\" y=\"" << y + 12 << "\">" << labels[r] << "</text>\n";
    s << "<rect x=\"" << label_w << "\" y=\"" << y << "\" width=\"" << FormatNumber(pw) << "\" height=\"" << row_h
      << "\" fill=\"#f4f4f4\"/>\n";
    for (int i = 0; i < n; ++i) {
      if (!OnRow(frames[i], r)) continue;
      s << "<rect class=\"" << classes[r] << "\" x=\"" << FormatNumber(label_w + cell * i) << "\" y=\"" << y
        << "\" width=\"" << FormatNumber(std::max(cell, 0.5)) << "\" height=\"" << row_h << "\" fill=\""
        << colours[r] << "\"/>\n";
    }
  }
  const int axis_y = top + rows * (row_h + 4);
  if (n > 0) {
    for (const double tick : NiceTicks(0.0, std::max(1.0, n - 1.0), 8)) {
      if (tick < 0 || tick > n - 1 || tick != std::floor(tick)) continue;  // frame indices are integers
      const double x = label_w + cell * (tick + 0.5);
      s << "<line x1=\"" << FormatNumber(x) << "\" y1=\"" << axis_y << "\" x2=\"" << FormatNumber(x) << "\" y2=\""
        << axis_y + 4 << "\" stroke=\"#444\"/>\n";
      s << "<text x=\"" << FormatNumber(x) << "\" y=\"" << axis_y + 15 << "\" text-anchor=\"middle\">"
        << FormatNumber(tick) << "</text>\n";
    }
    s << "<text x=\"0\" y=\"" << axis_y + 15 << "\">frame index</text>\n";
    s << "<text x=\"" << width - 10 << "\" y=\"" << axis_y + 27 << "\" text-anchor=\"end\">t = "
      << FormatNumber(frames.front().timestamp_s, 4) << " .. " << FormatNumber(frames.back().timestamp_s, 4) << " s ("
      << n << " frames)</text>\n";
  }
  s << "</svg>\n";
  return s.str();
}

// True distance of the nearest visible hazard, the nearest detection and the
// nearest matched detection, against the frame index (NaN = none: a gap).
std::string DistanceTimeSvg(const std::vector<HazardFrameStatus>& frames, const std::string& id,
                            const std::string& title) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  PlotSeries truth{"true (nearest visible)", {}, {}, true, true, false, "#444444"};
  PlotSeries detected{"detected (nearest)", {}, {}, false, true, false, "#D55E00"};
  PlotSeries matched{"detected, matched", {}, {}, false, true, false, "#009E73"};
  for (size_t i = 0; i < frames.size(); ++i) {
    const HazardFrameStatus& f = frames[i];
    for (PlotSeries* p : {&truth, &detected, &matched}) p->x.push_back(static_cast<double>(i));
    truth.y.push_back(f.true_distance_m.value_or(nan));
    detected.y.push_back(f.detected_distance_m.value_or(nan));
    matched.y.push_back(f.matched_distance_m.value_or(nan));
  }
  PlotOptions po;
  po.id = id;
  po.title = title;
  po.x_label = "frame index";
  po.y_label = "horizontal distance (m)";
  po.width_px = 760;
  po.height_px = 260;
  po.x_min = 0.0;
  po.x_max = std::max(1.0, static_cast<double>(frames.size()) - 1.0);
  po.y_min = 0.0;
  return SvgLinePlot({truth, detected, matched}, po);
}

// Colour per hazard type in the overlays (BGR): drop-off magenta, stairs cyan, door blue.
cv::Scalar HazardColour(int k) {
  const cv::Scalar colours[3] = {cv::Scalar(255, 0, 255), cv::Scalar(255, 255, 0), cv::Scalar(255, 80, 0)};
  return colours[k];
}

std::string InlineMarkdown(const std::string& text) { return HtmlEscape(text); }

}  // namespace

bool ReportOptions::Check(std::string* why) const {
  if (strip_frames < 0 || strip_frames > 200) {
    if (why) *why = "strip_frames must be in [0, 200]";
    return false;
  }
  if (thumbnail_width_px < 16 || thumbnail_width_px > 4096) {
    if (why) *why = "thumbnail_width_px must be in [16, 4096]";
    return false;
  }
  if (!std::isfinite(depth_max_m)) {
    if (why) *why = "depth_max_m must be finite";
    return false;
  }
  return true;
}

HazardTimelineCounts CountTimeline(const std::vector<HazardFrameStatus>& frames) {
  HazardTimelineCounts c;
  c.frames = static_cast<int>(frames.size());
  for (const HazardFrameStatus& f : frames) {
    c.visible += OnRow(f, 0);
    c.matched += OnRow(f, 1);
    c.missed += OnRow(f, 2);
    c.false_detection += OnRow(f, 3);
  }
  return c;
}

std::string Base64Encode(const std::string& bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (static_cast<uint8_t>(bytes[i]) << 16) | (static_cast<uint8_t>(bytes[i + 1]) << 8) |
                       static_cast<uint8_t>(bytes[i + 2]);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const uint32_t v = static_cast<uint8_t>(bytes[i]) << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const uint32_t v = (static_cast<uint8_t>(bytes[i]) << 16) | (static_cast<uint8_t>(bytes[i + 1]) << 8);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

std::string PngDataUri(const cv::Mat& image) {
  WS_CHECK(!image.empty() && image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3),
           "PngDataUri needs an 8-bit grey or BGR image");
  std::vector<uchar> png;
  WS_CHECK(cv::imencode(".png", image, png), "PNG encoding failed");
  return "data:image/png;base64," + Base64Encode(std::string(png.begin(), png.end()));
}

std::vector<int> SampleFrames(int count, int wanted) {
  std::vector<int> out;
  if (count <= 0 || wanted <= 0) return out;
  if (wanted >= count) {
    for (int i = 0; i < count; ++i) out.push_back(i);
    return out;
  }
  if (wanted == 1) return {0};
  for (int k = 0; k < wanted; ++k) {
    const int i = static_cast<int>(std::lround(static_cast<double>(k) * (count - 1) / (wanted - 1)));
    if (out.empty() || i > out.back()) out.push_back(i);
  }
  return out;
}

cv::Mat ColorMapDepth(const cv::Mat& depth_m, double max_m) {
  WS_CHECK(depth_m.type() == CV_32F, "depth must be CV_32F");
  WS_CHECK(max_m > 0.0, "max_m must be positive");
  cv::Mat scaled(depth_m.size(), CV_8U);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* z = depth_m.ptr<float>(v);
    uint8_t* s = scaled.ptr<uint8_t>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      s[u] = static_cast<uint8_t>(std::clamp(std::lround(255.0 * z[u] / max_m), 0L, 255L));
    }
  }
  cv::Mat colour;
  cv::applyColorMap(scaled, colour, cv::COLORMAP_TURBO);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* z = depth_m.ptr<float>(v);
    cv::Vec3b* c = colour.ptr<cv::Vec3b>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      if (!(z[u] > 0.0f) || !std::isfinite(z[u])) c[u] = cv::Vec3b(0, 0, 0);
    }
  }
  return colour;
}

std::string MarkdownToHtml(const std::string& markdown) {
  std::istringstream in(markdown);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  auto cells = [](const std::string& line) {
    std::vector<std::string> out;
    std::string s = line;
    if (!s.empty() && s.front() == '|') s.erase(0, 1);
    if (!s.empty() && s.back() == '|') s.pop_back();
    std::string cell;
    for (const char c : s) {
      if (c == '|') {
        out.push_back(cell);
        cell.clear();
      } else {
        cell += c;
      }
    }
    out.push_back(cell);
    for (auto& x : out) {
      const size_t a = x.find_first_not_of(' '), b = x.find_last_not_of(' ');
      x = a == std::string::npos ? "" : x.substr(a, b - a + 1);
    }
    return out;
  };
  std::ostringstream out;
  std::string paragraph;
  auto flush = [&]() {
    if (!paragraph.empty()) out << "<p>" << InlineMarkdown(paragraph) << "</p>\n";
    paragraph.clear();
  };
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    if (line.empty()) {
      flush();
      continue;
    }
    int level = 0;
    while (level < static_cast<int>(line.size()) && line[level] == '#') ++level;
    if (level > 0 && level <= 6 && level < static_cast<int>(line.size()) && line[level] == ' ') {
      flush();
      out << "<h" << level << ">" << InlineMarkdown(line.substr(level + 1)) << "</h" << level << ">\n";
      continue;
    }
    if (line.front() == '|') {
      flush();
      out << "<table>\n";
      const std::vector<std::string> header = cells(line);
      size_t j = i + 1;
      const bool has_rule = j < lines.size() && lines[j].rfind("|-", 0) == 0;
      if (has_rule) {
        out << "<thead><tr>";
        for (const auto& c : header) out << "<th>" << InlineMarkdown(c) << "</th>";
        out << "</tr></thead>\n";
        ++j;
      } else {
        j = i;
      }
      out << "<tbody>\n";
      for (; j < lines.size() && !lines[j].empty() && lines[j].front() == '|'; ++j) {
        out << "<tr>";
        for (const auto& c : cells(lines[j])) out << "<td>" << InlineMarkdown(c) << "</td>";
        out << "</tr>\n";
      }
      out << "</tbody></table>\n";
      i = j - 1;
      continue;
    }
    paragraph += (paragraph.empty() ? "" : " ") + line;
  }
  flush();
  return out.str();
}

ReportData CollectReportData(const std::string& sequence_dir, const std::string& detections_dir,
                             const EvaluateOptions& options) {
  const core::SequenceReader sequence(sequence_dir);
  const detect::DetectionsReader detections(detections_dir);
  std::unordered_map<std::string, int> detection_of;
  for (int k = 0; k < detections.size(); ++k) {
    detection_of[core::FormatTimestamp(detections.frame(k).timestamp_s)] = k;
  }
  const double range_min = options.range_min_m.value_or(SensorRangeMin(sequence.manifest()).value_or(0.0));
  const double range_max = options.range_max_m.value_or(
      SensorRangeMax(sequence.manifest()).value_or(std::numeric_limits<double>::infinity()));
  const detect::Detections nothing;
  ReportData data;
  for (int i = 0; i < sequence.size(); ++i) {
    const double t = sequence.Timestamp(i);
    const auto it = detection_of.find(core::FormatTimestamp(t));
    const detect::Detections& det = it == detection_of.end() ? nothing : detections.frame(it->second);
    const std::string gt_dir = sequence.GroundTruthDir(i);
    std::optional<GroundTruthFrame> truth;
    if (!gt_dir.empty()) truth = ReadGroundTruthFrame(gt_dir, /*load_images=*/false);

    // The frame's status per hazard type, by the scorer itself: a one-frame accumulator.
    std::optional<Metrics> frame_metrics;
    if (truth) {
      MetricsAccumulator accumulator(options, range_min, range_max);
      FrameInput input;
      input.timestamp_s = t;
      input.truth = &*truth;
      input.detections = &det;
      accumulator.Add(input);
      frame_metrics = accumulator.Finish();
    }
    for (int k = 0; k < 3; ++k) {
      HazardFrameStatus status;
      status.timestamp_s = t;
      status.has_truth = truth.has_value();
      status.detections = static_cast<int>(DetectedSegments(det, kHazardTypes[k]).size());
      if (frame_metrics) {
        const HazardMetrics& h = HazardOf(*frame_metrics, k);
        status.visible = h.frames_with_gt > 0;
        status.matched = h.tp_frames > 0;
        status.false_detection = h.fp_frames > 0;
      }
      data.timeline[kHazardTypes[k]].push_back(status);
    }
    if (!truth) continue;
    // Distances of matched detections: each detection against the visible
    // hazard of its type it matches with the nearest midpoint (the scorer's
    // rule); a detection matching no annotated hazard of its type (visible or
    // not) is a false one (the scorer's rule too).
    for (int k = 0; k < 3; ++k) {
      HazardFrameStatus& status = data.timeline[kHazardTypes[k]].back();
      for (const GtHazard& h : truth->hazards) {
        if (ScoredType(h.type) != kHazardTypes[k] || !HazardVisible(h, options)) continue;
        if (!status.true_distance_m || h.distance_m < *status.true_distance_m) status.true_distance_m = h.distance_m;
      }
      const std::vector<detect::Segment3> segments = DetectedSegments(det, kHazardTypes[k]);
      const std::vector<double> distances = DetectedDistances(det, kHazardTypes[k]);
      for (size_t d = 0; d < segments.size(); ++d) {
        if (!status.detected_distance_m || distances[d] < *status.detected_distance_m) {
          status.detected_distance_m = distances[d];
        }
        const GtHazard* best = nullptr;
        double best_m = std::numeric_limits<double>::infinity();
        bool matches_any = false;
        for (const GtHazard& h : truth->hazards) {
          if (ScoredType(h.type) != kHazardTypes[k]) continue;
          detect::Segment3 s;
          s.a_in_floor = h.a_in_floor;
          s.b_in_floor = h.b_in_floor;
          if (!SegmentsMatch(segments[d], s, options)) continue;
          matches_any = true;
          if (!HazardVisible(h, options)) continue;
          const double m = MidpointDistanceM(segments[d], s);
          if (m < best_m) best_m = m, best = &h;
        }
        if (best) {
          data.distances.push_back({kHazardTypes[k], t, best->distance_m, distances[d]});
          ++status.matched_detections;
          if (!status.matched_distance_m || distances[d] < *status.matched_distance_m) {
            status.matched_distance_m = distances[d];
          }
        }
        if (!matches_any) ++status.unmatched_detections;
      }
    }
    // The pair the obstacle metric scores: the visible truth against the nearest in view (docs/metrics.md).
    if (truth->nearest_obstacle_m && det.nearest_obstacle_in_view_m) {
      data.distances.push_back({"obstacle", t, *truth->nearest_obstacle_m, *det.nearest_obstacle_in_view_m});
    }
  }
  return data;
}

std::string RenderRunSection(const json& run_info, const Metrics& metrics, const std::string& sequence_sensor) {
  std::ostringstream h;
  h << "<h2>Run</h2>\n<table><tbody>\n";
  if (run_info.is_object()) {
    for (const auto& [key, value] : run_info.items()) {
      h << "<tr><th>" << HtmlEscape(key) << "</th><td>"
        << HtmlEscape(value.is_string() ? value.get<std::string>() : value.dump()) << "</td></tr>\n";
    }
  }
  h << "<tr><th>frames</th><td>" << metrics.frames << " (" << metrics.frames_with_gt << " with truth, "
    << metrics.frames_detected << " detected)</td></tr>\n";
  if (!run_info.is_object() || !run_info.contains("sensor")) {
    h << "<tr><th>sensor</th><td>" << HtmlEscape(sequence_sensor) << "</td></tr>\n";
  }
  h << "</tbody></table>\n";
  return h.str();
}

std::string RenderThesisSection(const std::string& thesis_markdown) {
  const size_t timing = thesis_markdown.find("### Timings");
  std::ostringstream h;
  h << "<h2>Results against the seed thesis</h2>\n";
  h << MarkdownToHtml(thesis_markdown.substr(0, timing));
  h << kReportTimingBegin << "\n";
  if (timing != std::string::npos) h << MarkdownToHtml(thesis_markdown.substr(timing));
  h << kReportTimingEnd << "\n";
  return h.str();
}

std::string RenderTimelineCounts(const std::map<std::string, std::vector<HazardFrameStatus>>& timeline) {
  std::ostringstream h;
  h << "<table id=\"timeline-counts\"><thead><tr><th>hazard</th><th>frames</th><th>truth visible</th>"
       "<th>matched (TP)</th><th>missed (FN)</th><th>unmatched detection (FP)</th></tr></thead><tbody>\n";
  for (int k = 0; k < 3; ++k) {
    const auto it = timeline.find(kHazardTypes[k]);
    const HazardTimelineCounts c = CountTimeline(it == timeline.end() ? std::vector<HazardFrameStatus>{} : it->second);
    h << "<tr id=\"timeline-counts-" << kHazardTypes[k] << "\"><td>" << kHazardTitles[k] << "</td><td>" << c.frames
      << "</td><td>" << c.visible << "</td><td>" << c.matched << "</td><td>" << c.missed << "</td><td>"
      << c.false_detection << "</td></tr>\n";
  }
  h << "</tbody></table>\n";
  return h.str();
}

namespace {

// The page from <!DOCTYPE> to its <h1>: the inline style sheet and the title.
std::string RenderPageHead(const std::string& title) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" << HtmlEscape(title)
    << "</title>\n<style>\n"
       "body{font-family:sans-serif;margin:1.5em;color:#222;max-width:1400px}\n"
       "table{border-collapse:collapse;margin:0.5em 0 1em 0;font-size:13px}\n"
       "th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}\nth{background:#f0f0f0}\n"
       "figure{display:inline-block;margin:0 6px 6px 0;vertical-align:top}\n"
       "figcaption{font-size:11px;color:#555}\n.strip{margin-bottom:10px;border-bottom:1px solid #ddd}\n"
       ".plots svg{margin-right:12px}\n.note{color:#555;font-size:13px}\n"
       "</style>\n</head>\n<body>\n";
  h << "<h1>" << HtmlEscape(title) << "</h1>\n";
  return h.str();
}

// Which estimator, and how much of the ego-motion error is wrong depth
// (eval::DiagnoseEgoMotion), or a note why not; "" when the option is off,
// the sequence has no truth or no frame has an ego-motion estimate.
std::string RenderEgoMotionSection(const ReportInput& input, const ReportOptions& options,
                                   const core::SequenceReader& sequence, const detect::DetectionsReader& detections) {
  if (!options.ego_motion_diagnosis || !sequence.manifest().has_ground_truth) return "";
  bool any_motion = false;
  for (int k = 0; k < detections.size() && !any_motion; ++k) any_motion = detections.frame(k).ego_motion.has_value();
  if (!any_motion) return "";
  std::ostringstream h;
  h << "<h2>Ego-motion diagnosis</h2>\n";
  try {
    const EgoMotionDiagnosis diagnosis =
        input.ego_motion_diagnosis
            ? *input.ego_motion_diagnosis
            : DiagnoseEgoMotion(input.sequence_dir, input.detections_dir, EgoMotionDiagnosisOptions());
    h << MarkdownToHtml(EgoMotionDiagnosisMarkdown(diagnosis));
  } catch (const core::InputError& e) {
    h << "<p class=\"note\">Not available: " << HtmlEscape(e.what()) << "</p>\n";
  }
  return h.str();
}

// The seed's Figure 5.30 from the matched detections: measured against true
// distance per type, and the absolute error with the seed's published bounds.
std::string RenderDistanceSection(const std::vector<DistanceSample>& distances) {
  std::ostringstream h;
  h << "<h2>Distance to detected features (seed Figure 5.30)</h2>\n<div class=\"plots\">\n";
  std::vector<PlotSeries> measured, error;
  const char* types[4] = {"drop_off", "stairs_up", "door_open", "obstacle"};
  const char* names[4] = {"drop-off", "stairs up", "open door", "nearest obstacle (corridor)"};
  for (int k = 0; k < 4; ++k) {
    PlotSeries m, e;
    m.label = e.label = names[k];
    m.lines = e.lines = false;
    m.color = e.color = PlotPalette()[k];
    for (const DistanceSample& s : distances) {
      if (s.type != types[k]) continue;
      m.x.push_back(s.true_m);
      m.y.push_back(s.measured_m);
      e.x.push_back(s.true_m);
      e.y.push_back(std::abs(s.measured_m - s.true_m));
    }
    if (m.x.empty()) continue;
    measured.push_back(m);
    error.push_back(e);
  }
  // The seed's published bounds (section 5.6.5).
  PlotSeries drop_bound{"seed bound, drop-off (stereo, <= 4 m)", {0.0, 4.0}, {0.25, 0.25}, true, false, true,
                        PlotPalette()[0]};
  PlotSeries stairs_bound{"seed bound, stairs up (stereo, <= 3 m)", {0.0, 3.0}, {0.3, 0.3}, true, false, true,
                          PlotPalette()[1]};
  PlotSeries obstacle_bound{"seed bound, obstacle (Kinect, <= 3 m)", {0.0, 3.0}, {0.1, 0.1}, true, false, true,
                            PlotPalette()[3]};
  error.push_back(drop_bound);
  error.push_back(stairs_bound);
  error.push_back(obstacle_bound);
  if (measured.empty()) {
    h << "<p class=\"note\">No matched detection in this run: nothing to plot.</p>\n";
  } else {
    PlotOptions po;
    po.id = "distance-measured";
    po.title = "Measured against true distance";
    po.x_label = "true distance (m)";
    po.y_label = "measured distance (m)";
    po.identity_line = true;
    po.x_min = po.y_min = 0.0;
    h << SvgLinePlot(measured, po);
  }
  PlotOptions pe;
  pe.id = "distance-error";
  pe.title = "Absolute distance error against true distance";
  pe.x_label = "true distance (m)";
  pe.y_label = "absolute error (m)";
  pe.x_min = pe.y_min = 0.0;
  h << SvgLinePlot(error, pe);
  h << "</div>\n";
  return h.str();
}

// Per hazard type the status per frame index, then the distance over time:
// the counts table, and per type its timeline and distance plot (or a note
// when it is neither visible nor detected).
std::string RenderTimelineSection(const std::map<std::string, std::vector<HazardFrameStatus>>& timeline) {
  std::ostringstream h;
  h << "<h2>Detections against truth over time</h2>\n<p class=\"note\">One cell per frame index; by the scorer's "
       "rules (a detection is matched when it matches a visible hazard of its type, unmatched (FP) when it matches no "
       "annotated hazard of its type). The distance plot shows the nearest visible true hazard against the nearest "
       "detection and the nearest matched one (gaps = none).</p>\n";
  h << RenderTimelineCounts(timeline);
  for (int k = 0; k < 3; ++k) {
    const auto it = timeline.find(kHazardTypes[k]);
    const std::vector<HazardFrameStatus> frames = it == timeline.end() ? std::vector<HazardFrameStatus>{} : it->second;
    int visible = 0, detected = 0;
    for (const auto& f : frames) visible += f.visible, detected += f.detections > 0;
    h << "<h3>" << kHazardTitles[k] << "</h3>\n";
    if (visible == 0 && detected == 0) {
      h << "<p class=\"note\">None visible in the truth and none detected.</p>\n";
      continue;
    }
    h << TimelineSvg(frames, std::string("timeline-") + kHazardTypes[k]);
    h << "<div class=\"plots\">"
      << DistanceTimeSvg(frames, std::string("distance-time-") + kHazardTypes[k],
                         std::string(kHazardTitles[k]) + ": distance over time")
      << "</div>\n";
  }
  return h.str();
}

// What the frame strips share: the inputs, the detections by timestamp and
// the depth colour map's range.
struct StripContext {
  const ReportInput& input;
  const ReportOptions& options;
  const core::SequenceReader& sequence;
  const detect::DetectionsReader& detections;
  std::unordered_map<std::string, int> detection_of;  // FormatTimestamp -> detections frame
  double depth_scale_max = 8.0;                       // m
};

// Segments drawn into the hazard overlay, per hazard type (kHazardTypes order).
struct HazardsDrawn {
  int detected[3] = {0, 0, 0};
  int truth[3] = {0, 0, 0};
};

// The frame's detected hazard segments through the detected floor frame:
// thin on the ground/obstacle overlay, thick on the hazard overlay (counted).
void DrawDetectedHazards(const detect::Detections& det, const core::PinholeCamera& camera, cv::Mat* overlay,
                         cv::Mat* hazards, HazardsDrawn* drawn) {
  if (!det.ground_plane) return;
  const detect::FloorFrame floor(*det.ground_plane);
  for (int k = 0; k < 3; ++k) {
    for (const auto& s : DetectedSegments(det, kHazardTypes[k])) {
      DrawFloorSegment(overlay, camera, floor, s, HazardColour(k), 2);
      drawn->detected[k] += DrawFloorSegment(hazards, camera, floor, s, HazardColour(k), 3);
    }
  }
}

// The frame's visible true hazard segments through the true floor frame:
// thin yellow on the ground/obstacle overlay, dashed in the type's colour
// with a black edge on the hazard overlay (counted).
void DrawTrueHazards(const GroundTruthFrame& truth, const core::PinholeCamera& camera, const EvaluateOptions& evaluate,
                     cv::Mat* overlay, cv::Mat* hazards, HazardsDrawn* drawn) {
  detect::GroundPlane plane;
  plane.normal_in_cam = truth.floor_normal_in_cam;
  plane.offset_m = truth.floor_offset_m;
  plane.camera_height_m = truth.camera_height_m;
  const detect::FloorFrame floor(plane);
  for (const GtHazard& hz : truth.hazards) {
    const std::string type = ScoredType(hz.type);
    const int k = type == "drop_off" ? 0 : type == "stairs_up" ? 1 : type == "door_open" ? 2 : -1;
    if (k < 0 || !HazardVisible(hz, evaluate)) continue;
    detect::Segment3 s;
    s.a_in_floor = hz.a_in_floor;
    s.b_in_floor = hz.b_in_floor;
    DrawFloorSegment(overlay, camera, floor, s, cv::Scalar(0, 230, 255), 1);
    DrawFloorSegment(hazards, camera, floor, s, cv::Scalar(0, 0, 0), 5, true);
    drawn->truth[k] += DrawFloorSegment(hazards, camera, floor, s, HazardColour(k), 2, true);
  }
}

// The hazard overlay's figure: the counts per type as data-* attributes and in the caption.
std::string HazardOverlayFigure(const cv::Mat& hazards, const std::string& ts, const HazardsDrawn& drawn) {
  std::ostringstream attributes, caption;
  caption << "hazards: detected solid, truth dashed with black edges (";
  for (int k = 0; k < 3; ++k) {
    attributes << " data-detected-" << kHazardTypes[k] << "=\"" << drawn.detected[k] << "\" data-true-"
               << kHazardTypes[k] << "=\"" << drawn.truth[k] << "\"";
    caption << (k ? "; " : "") << kHazardTitles[k] << " " << drawn.detected[k] << "/" << drawn.truth[k];
  }
  caption << ")";
  return "<figure class=\"hazard-overlay\"" + attributes.str() + ">" + Img(hazards, "hazards " + ts) +
         "<figcaption>" + HtmlEscape(caption.str()) + "</figcaption></figure>";
}

// The figures of frame i that need depth: the colour-mapped depth, the
// ground (green) / obstacles (red) overlay with the hazard lines, and the
// hazard overlay.
std::string RenderDepthFigures(int i, const core::Frame& frame, const cv::Mat& depth, const std::string& ts,
                               const StripContext& c) {
  const int width_px = c.options.thumbnail_width_px;
  std::ostringstream h;
  h << Figure(Img(Thumbnail(ColorMapDepth(depth, c.depth_scale_max), width_px), "depth " + ts),
              "depth (0-" + FormatNumber(c.depth_scale_max, 3) + " m)");
  const detect::RayTable rays(frame.depth_camera);
  cv::Mat base = detect::ColorOnDepthGrid(frame, depth, rays);
  base = base.empty() ? To8BitBgr(ColorMapDepth(depth, c.depth_scale_max)) : To8BitBgr(base);
  // The frame's detections, ground mask and obstacle pixels, when it has detections.
  const auto it = c.detection_of.find(ts);
  cv::Mat ground, obstacles;
  std::optional<detect::Detections> det;
  if (it != c.detection_of.end()) {
    det = c.detections.frame(it->second);
    ground = c.detections.LoadGroundMask(it->second);
    if (!ground.empty() && ground.size() != depth.size()) ground.release();
    if (det->ground_plane) obstacles = ObstacleMask(depth, rays, detect::FloorFrame(*det->ground_plane), *det, ground);
  }
  cv::Mat thumb = Thumbnail(detect::RenderOverlay(base, ground, obstacles), width_px);
  // The hazard overlay: the plain image, detected segments solid and thick,
  // the visible true ones dashed on top (type colour with a black edge, so a
  // matched pair shows both).
  cv::Mat hazards = Thumbnail(base, width_px).clone();
  HazardsDrawn drawn;
  if (det) DrawDetectedHazards(*det, frame.depth_camera, &thumb, &hazards, &drawn);
  const std::string gt_dir = c.sequence.GroundTruthDir(i);
  if (!gt_dir.empty()) {
    DrawTrueHazards(ReadGroundTruthFrame(gt_dir, false), frame.depth_camera, c.input.evaluate, &thumb, &hazards,
                    &drawn);
  }
  h << Figure(Img(thumb, "overlay " + ts), det ? "ground / obstacles / hazards" : "no detections for this frame");
  h << HazardOverlayFigure(hazards, ts, drawn);
  return h.str();
}

// Frame i's strip: colour, the depth figures (when it has depth) and the
// detections' top-down map (when the folder has one).
std::string RenderFrameStrip(int i, const StripContext& c) {
  const core::Frame frame = c.sequence.ReadFrame(i);
  const std::string ts = core::FormatTimestamp(c.sequence.Timestamp(i));
  std::ostringstream h;
  h << "<div class=\"strip\"><h3>frame " << i << ", t = " << ts << " s</h3>\n";
  const cv::Mat depth = FrameDepth(frame);
  const cv::Mat colour = To8BitBgr(!frame.color_bgr.empty() ? frame.color_bgr : frame.left);
  if (!colour.empty()) h << Figure(Img(Thumbnail(colour, c.options.thumbnail_width_px), "colour " + ts), "colour");
  if (!depth.empty()) h << RenderDepthFigures(i, frame, depth, ts, c);
  const fs::path top_down = fs::path(c.input.detections_dir) / "top_down" / (ts + ".png");
  if (fs::exists(top_down)) {
    const cv::Mat map = To8BitBgr(core::ReadImage(top_down.string()));
    h << Figure(Img(Thumbnail(map, c.options.thumbnail_width_px), "top-down " + ts), "top-down map");
  }
  h << "</div>\n";
  return h.str();
}

// The strips of options.strip_frames frames spread over the sequence, after a note on what they show.
std::string RenderFramesSection(const ReportInput& input, const ReportOptions& options,
                                const core::SequenceReader& sequence, const detect::DetectionsReader& detections) {
  std::ostringstream h;
  h << "<h2>Frames</h2>\n<p class=\"note\">Colour; depth (TURBO colour map, black = no reading); ground (green) "
       "and obstacles (red) as detected, detected hazard lines (drop-off magenta, stairs cyan, door blue) and the "
       "visible true hazard lines (thin yellow); the hazard overlay (detected segments solid and thick through the "
       "detected floor frame, visible true ones dashed with black edges through the true floor frame; drop-off magenta, stairs cyan, "
       "door blue; the caption gives detected/true segments in view); the detections' top-down map.</p>\n";
  StripContext context{input, options, sequence, detections, {}, 8.0};
  for (int k = 0; k < detections.size(); ++k) {
    context.detection_of[core::FormatTimestamp(detections.frame(k).timestamp_s)] = k;
  }
  const double depth_max =
      options.depth_max_m > 0 ? options.depth_max_m : SensorRangeMax(sequence.manifest()).value_or(8.0);
  context.depth_scale_max = std::isfinite(depth_max) && depth_max > 0 ? std::min(depth_max, 20.0) : 8.0;
  for (const int i : SampleFrames(sequence.size(), options.strip_frames)) h << RenderFrameStrip(i, context);
  return h.str();
}

}  // namespace

std::string RenderReportHtml(const ReportInput& input, const ReportOptions& options) {
  std::string why;
  if (!options.Check(&why)) core::ThrowInputError("report options", why);
  WS_CHECK(input.metrics != nullptr, "ReportInput::metrics is required");
  const core::SequenceReader sequence(input.sequence_dir);
  const detect::DetectionsReader detections(input.detections_dir);
  const ReportData data = CollectReportData(input.sequence_dir, input.detections_dir, input.evaluate);

  std::string page = RenderPageHead(input.title);
  page += RenderRunSection(input.run_info, *input.metrics, sequence.manifest().sensor);
  page += RenderThesisSection(ThesisTablesMarkdown(*input.metrics, input.evaluate));
  page += RenderEgoMotionSection(input, options, sequence, detections);
  page += RenderDistanceSection(data.distances);
  page += RenderTimelineSection(data.timeline);
  page += RenderFramesSection(input, options, sequence, detections);
  page += "<p class=\"note\">Generated by wheelsight " + HtmlEscape(WHEELSIGHT_VERSION) +
          "; metric definitions: docs/metrics.md.</p>\n</body>\n</html>\n";
  return page;
}

void WriteReport(const ReportInput& input, const ReportOptions& options, const std::string& path) {
  core::WriteTextFileAtomic(path, RenderReportHtml(input, options));
}

}  // namespace wheelsight::jobs
