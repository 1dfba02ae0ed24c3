#include "eval/report.h"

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
#include "core/image_io.h"
#include "core/sequence.h"
#include "detect/depth_geometry.h"
#include "detect/detections_io.h"
#include "detect/floor_frame.h"
#include "detect/pipeline.h"
#include "eval/ego_motion_diagnosis.h"
#include "eval/ground_truth_reader.h"
#include "eval/svg_plot.h"
#include "eval/thesis_tables.h"

namespace wheelsight::eval {
namespace fs = std::filesystem;
using json = nlohmann::json;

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
void DrawFloorSegment(cv::Mat* image, const core::PinholeCamera& camera, const detect::FloorFrame& floor,
                      const detect::Segment3& segment, const cv::Scalar& colour, int thickness) {
  const int pieces = 32;
  const double sx = image->cols / static_cast<double>(camera.width);
  const double sy = image->rows / static_cast<double>(camera.height);
  auto at = [&](int i) {
    const double t = static_cast<double>(i) / pieces;
    return floor.ToCam(segment.a_in_floor + t * (segment.b_in_floor - segment.a_in_floor));
  };
  for (int i = 0; i < pieces; ++i) {
    const Eigen::Vector3d p = at(i), q = at(i + 1);
    if (p.z() < 0.05 || q.z() < 0.05) continue;
    const Eigen::Vector2d a = camera.Project(p), b = camera.Project(q);
    if (!std::isfinite(a.x()) || !std::isfinite(b.x())) continue;
    if (std::abs(a.x()) > 1e5 || std::abs(a.y()) > 1e5 || std::abs(b.x()) > 1e5 || std::abs(b.y()) > 1e5) continue;
    cv::line(*image, cv::Point2d(a.x() * sx, a.y() * sy), cv::Point2d(b.x() * sx, b.y() * sy), colour, thickness,
             cv::LINE_AA);
  }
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

std::string TimelineSvg(const std::vector<HazardFrameStatus>& frames, const std::string& id) {
  const int width = 760, label_w = 120, row_h = 16, rows = 4, top = 6;
  const int height = top + rows * (row_h + 4) + 24;
  const double pw = width - label_w - 10;
  const int n = static_cast<int>(frames.size());
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"timeline\" id=\"" << HtmlEscape(id) << "\" width=\"" << width
    << "\" height=\"" << height << "\" viewBox=\"0 0 " << width << " " << height
    << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  const char* labels[rows] = {"truth visible", "matched (TP)", "missed (FN)", "false detection"};
  const char* colours[rows] = {"#888888", "#009E73", "#E69F00", "#D55E00"};
  for (int r = 0; r < rows; ++r) {
    const int y = top + r * (row_h + 4);
    s << "<text x=\"0\" y=\"" << y + 12 << "\">" << labels[r] << "</text>\n";
    s << "<rect x=\"" << label_w << "\" y=\"" << y << "\" width=\"" << FormatNumber(pw) << "\" height=\"" << row_h
      << "\" fill=\"#f4f4f4\"/>\n";
    for (int i = 0; i < n; ++i) {
      const HazardFrameStatus& f = frames[i];
      const bool on = r == 0 ? f.visible : r == 1 ? (f.visible && f.matched) : r == 2 ? (f.visible && !f.matched)
                                                                                    : f.false_detection;
      if (!on) continue;
      // Runs of consecutive frames become one rectangle.
      int j = i;
      while (j + 1 < n) {
        const HazardFrameStatus& g = frames[j + 1];
        const bool next = r == 0 ? g.visible : r == 1 ? (g.visible && g.matched)
                                           : r == 2 ? (g.visible && !g.matched) : g.false_detection;
        if (!next) break;
        ++j;
      }
      s << "<rect x=\"" << FormatNumber(label_w + pw * i / n) << "\" y=\"" << y << "\" width=\""
        << FormatNumber(pw * (j - i + 1) / n) << "\" height=\"" << row_h << "\" fill=\"" << colours[r] << "\"/>\n";
      i = j;
    }
  }
  const int axis_y = top + rows * (row_h + 4) + 12;
  if (n > 0) {
    s << "<text x=\"" << label_w << "\" y=\"" << axis_y << "\">t = " << FormatNumber(frames.front().timestamp_s, 4)
      << " s</text>\n";
    s << "<text x=\"" << width - 10 << "\" y=\"" << axis_y << "\" text-anchor=\"end\">t = "
      << FormatNumber(frames.back().timestamp_s, 4) << " s (" << n << " frames)</text>\n";
  }
  s << "</svg>\n";
  return s.str();
}

std::string InlineMarkdown(const std::string& text) { return HtmlEscape(text); }

void WriteTextAtomic(const std::string& path, const std::string& text) {
  const fs::path parent = fs::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) core::ThrowInputError(path, "cannot open for writing");
    out << text;
    out.flush();
    if (!out) core::ThrowInputError(path, "write failed");
  }
  fs::rename(tmp, path, ec);
  if (ec) core::ThrowInputError(path, "cannot rename into place: " + ec.message());
}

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
    // hazard of its type it matches with the nearest midpoint (the scorer's rule).
    for (int k = 0; k < 3; ++k) {
      const std::vector<detect::Segment3> segments = DetectedSegments(det, kHazardTypes[k]);
      const std::vector<double> distances = DetectedDistances(det, kHazardTypes[k]);
      for (size_t d = 0; d < segments.size(); ++d) {
        const GtHazard* best = nullptr;
        double best_m = std::numeric_limits<double>::infinity();
        for (const GtHazard& h : truth->hazards) {
          if (ScoredType(h.type) != kHazardTypes[k] || !HazardVisible(h, options)) continue;
          detect::Segment3 s;
          s.a_in_floor = h.a_in_floor;
          s.b_in_floor = h.b_in_floor;
          if (!SegmentsMatch(segments[d], s, options)) continue;
          const double m = MidpointDistanceM(segments[d], s);
          if (m < best_m) best_m = m, best = &h;
        }
        if (best) data.distances.push_back({kHazardTypes[k], t, best->distance_m, distances[d]});
      }
    }
    if (truth->nearest_obstacle_m && det.nearest_obstacle_m) {
      data.distances.push_back({"obstacle", t, *truth->nearest_obstacle_m, *det.nearest_obstacle_m});
    }
  }
  return data;
}

std::string RenderReportHtml(const ReportInput& input, const ReportOptions& options) {
  std::string why;
  if (!options.Check(&why)) core::ThrowInputError("report options", why);
  WS_CHECK(input.metrics != nullptr, "ReportInput::metrics is required");
  const Metrics& metrics = *input.metrics;
  const core::SequenceReader sequence(input.sequence_dir);
  const detect::DetectionsReader detections(input.detections_dir);
  const ReportData data = CollectReportData(input.sequence_dir, input.detections_dir, input.evaluate);

  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" << HtmlEscape(input.title)
    << "</title>\n<style>\n"
       "body{font-family:sans-serif;margin:1.5em;color:#222;max-width:1400px}\n"
       "table{border-collapse:collapse;margin:0.5em 0 1em 0;font-size:13px}\n"
       "th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}\nth{background:#f0f0f0}\n"
       "figure{display:inline-block;margin:0 6px 6px 0;vertical-align:top}\n"
       "figcaption{font-size:11px;color:#555}\n.strip{margin-bottom:10px;border-bottom:1px solid #ddd}\n"
       ".plots svg{margin-right:12px}\n.note{color:#555;font-size:13px}\n"
       "</style>\n</head>\n<body>\n";
  h << "<h1>" << HtmlEscape(input.title) << "</h1>\n";

  // The run.
  h << "<h2>Run</h2>\n<table><tbody>\n";
  if (input.run_info.is_object()) {
    for (const auto& [key, value] : input.run_info.items()) {
      h << "<tr><th>" << HtmlEscape(key) << "</th><td>"
        << HtmlEscape(value.is_string() ? value.get<std::string>() : value.dump()) << "</td></tr>\n";
    }
  }
  h << "<tr><th>frames</th><td>" << metrics.frames << " (" << metrics.frames_with_gt << " with truth, "
    << metrics.frames_detected << " detected)</td></tr>\n";
  if (!input.run_info.is_object() || !input.run_info.contains("sensor")) {
    h << "<tr><th>sensor</th><td>" << HtmlEscape(sequence.manifest().sensor) << "</td></tr>\n";
  }
  h << "</tbody></table>\n";

  // Thesis-style tables with the seed's figures; the timing section is marked.
  const std::string markdown = ThesisTablesMarkdown(metrics, input.evaluate);
  const size_t timing = markdown.find("### Timings");
  h << "<h2>Results against the seed thesis</h2>\n";
  h << MarkdownToHtml(markdown.substr(0, timing));
  h << kReportTimingBegin << "\n";
  if (timing != std::string::npos) h << MarkdownToHtml(markdown.substr(timing));
  h << kReportTimingEnd << "\n";

  // Ego-motion: which estimator, and how much of the error is wrong depth.
  if (options.ego_motion_diagnosis && sequence.manifest().has_ground_truth) {
    bool any_motion = false;
    for (int k = 0; k < detections.size() && !any_motion; ++k) any_motion = detections.frame(k).ego_motion.has_value();
    if (any_motion) {
      h << "<h2>Ego-motion diagnosis</h2>\n";
      try {
        const EgoMotionDiagnosis diagnosis =
            DiagnoseEgoMotion(input.sequence_dir, input.detections_dir, EgoMotionDiagnosisOptions());
        h << MarkdownToHtml(EgoMotionDiagnosisMarkdown(diagnosis));
      } catch (const core::InputError& e) {
        h << "<p class=\"note\">Not available: " << HtmlEscape(e.what()) << "</p>\n";
      }
    }
  }

  // Figure 5.30: measured against true distance.
  h << "<h2>Distance to detected features (seed Figure 5.30)</h2>\n<div class=\"plots\">\n";
  {
    std::vector<PlotSeries> measured, error;
    const char* types[4] = {"drop_off", "stairs_up", "door_open", "obstacle"};
    const char* names[4] = {"drop-off", "stairs up", "open door", "nearest obstacle (corridor)"};
    for (int k = 0; k < 4; ++k) {
      PlotSeries m, e;
      m.label = e.label = names[k];
      m.lines = e.lines = false;
      m.color = e.color = PlotPalette()[k];
      for (const DistanceSample& s : data.distances) {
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
  }
  h << "</div>\n";

  // Timeline per hazard type.
  h << "<h2>Detections against truth over time</h2>\n";
  for (int k = 0; k < 3; ++k) {
    const auto it = data.timeline.find(kHazardTypes[k]);
    const std::vector<HazardFrameStatus> frames = it == data.timeline.end() ? std::vector<HazardFrameStatus>{} : it->second;
    int visible = 0, detected = 0;
    for (const auto& f : frames) visible += f.visible, detected += f.detections > 0;
    h << "<h3>" << kHazardTitles[k] << "</h3>\n";
    if (visible == 0 && detected == 0) {
      h << "<p class=\"note\">None visible in the truth and none detected.</p>\n";
      continue;
    }
    h << TimelineSvg(frames, std::string("timeline-") + kHazardTypes[k]);
  }

  // Per-frame strips.
  h << "<h2>Frames</h2>\n<p class=\"note\">Colour; depth (TURBO colour map, black = no reading); ground (green) "
       "and obstacles (red) as detected, detected hazard lines (drop-off magenta, stairs cyan, door blue) and the "
       "true hazard lines (thin yellow); the detections' top-down map.</p>\n";
  std::unordered_map<std::string, int> detection_of;
  for (int k = 0; k < detections.size(); ++k) {
    detection_of[core::FormatTimestamp(detections.frame(k).timestamp_s)] = k;
  }
  const double depth_max =
      options.depth_max_m > 0 ? options.depth_max_m : SensorRangeMax(sequence.manifest()).value_or(8.0);
  const double depth_scale_max = std::isfinite(depth_max) && depth_max > 0 ? std::min(depth_max, 20.0) : 8.0;
  for (const int i : SampleFrames(sequence.size(), options.strip_frames)) {
    const core::Frame frame = sequence.ReadFrame(i);
    const double t = sequence.Timestamp(i);
    const std::string ts = core::FormatTimestamp(t);
    h << "<div class=\"strip\"><h3>frame " << i << ", t = " << ts << " s</h3>\n";
    const cv::Mat depth = FrameDepth(frame);
    cv::Mat colour = To8BitBgr(!frame.color_bgr.empty() ? frame.color_bgr : frame.left);
    if (!colour.empty()) h << Figure(Img(Thumbnail(colour, options.thumbnail_width_px), "colour " + ts), "colour");
    if (!depth.empty()) {
      h << Figure(Img(Thumbnail(ColorMapDepth(depth, depth_scale_max), options.thumbnail_width_px), "depth " + ts),
                  "depth (0-" + FormatNumber(depth_scale_max, 3) + " m)");
      const detect::RayTable rays(frame.depth_camera);
      cv::Mat base = detect::ColorOnDepthGrid(frame, depth, rays);
      base = base.empty() ? To8BitBgr(ColorMapDepth(depth, depth_scale_max)) : To8BitBgr(base);
      const auto it = detection_of.find(ts);
      cv::Mat ground, obstacles;
      std::optional<detect::Detections> det;
      if (it != detection_of.end()) {
        det = detections.frame(it->second);
        ground = detections.LoadGroundMask(it->second);
        if (!ground.empty() && ground.size() != depth.size()) ground.release();
        if (det->ground_plane) {
          obstacles = ObstacleMask(depth, rays, detect::FloorFrame(*det->ground_plane), *det, ground);
        }
      }
      cv::Mat overlay = detect::RenderOverlay(base, ground, obstacles);
      cv::Mat thumb = Thumbnail(overlay, options.thumbnail_width_px);
      const std::string gt_dir = sequence.GroundTruthDir(i);
      if (!gt_dir.empty()) {
        const GroundTruthFrame truth = ReadGroundTruthFrame(gt_dir, false);
        detect::GroundPlane plane;
        plane.normal_in_cam = truth.floor_normal_in_cam;
        plane.offset_m = truth.floor_offset_m;
        plane.camera_height_m = truth.camera_height_m;
        const detect::FloorFrame floor(plane);
        for (const GtHazard& hz : truth.hazards) {
          const std::string type = ScoredType(hz.type);
          if (type != "drop_off" && type != "stairs_up" && type != "door_open") continue;
          detect::Segment3 s;
          s.a_in_floor = hz.a_in_floor;
          s.b_in_floor = hz.b_in_floor;
          DrawFloorSegment(&thumb, frame.depth_camera, floor, s, cv::Scalar(0, 230, 255), 1);
        }
      }
      if (det && det->ground_plane) {
        const detect::FloorFrame floor(*det->ground_plane);
        const cv::Scalar colours[3] = {cv::Scalar(255, 0, 255), cv::Scalar(255, 255, 0), cv::Scalar(255, 80, 0)};
        for (int k = 0; k < 3; ++k) {
          for (const auto& s : DetectedSegments(*det, kHazardTypes[k])) {
            DrawFloorSegment(&thumb, frame.depth_camera, floor, s, colours[k], 2);
          }
        }
      }
      h << Figure(Img(thumb, "overlay " + ts), det ? "ground / obstacles / hazards" : "no detections for this frame");
    }
    const fs::path top_down = fs::path(input.detections_dir) / "top_down" / (ts + ".png");
    if (fs::exists(top_down)) {
      const cv::Mat map = To8BitBgr(core::ReadImage(top_down.string()));
      h << Figure(Img(Thumbnail(map, options.thumbnail_width_px), "top-down " + ts), "top-down map");
    }
    h << "</div>\n";
  }
  h << "<p class=\"note\">Generated by wheelsight " << HtmlEscape(WHEELSIGHT_VERSION)
    << "; metric definitions: docs/metrics.md.</p>\n</body>\n</html>\n";
  return h.str();
}

void WriteReport(const ReportInput& input, const ReportOptions& options, const std::string& path) {
  WriteTextAtomic(path, RenderReportHtml(input, options));
}

}  // namespace wheelsight::eval
