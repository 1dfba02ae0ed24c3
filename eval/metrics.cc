#include "eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <unordered_map>

#include "core/check.h"
#include "core/file_io.h"
#include "core/sequence.h"
#include "core/statistics.h"
#include "detect/detections_io.h"

namespace wheelsight::eval {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr uint8_t kGroundLabel = 10;  // label of true-ground floor pixels (class ids are 0..9)

enum class HazardKind { kDropOff, kStairsUp, kDoorOpen, kNone };

// Scene hazard types onto the scored kinds; stairs going down are a drop-off.
HazardKind KindOfTruth(const std::string& type) {
  if (type == "drop_off" || type == "stairs_down") return HazardKind::kDropOff;
  if (type == "stairs_up") return HazardKind::kStairsUp;
  if (type == "door_open") return HazardKind::kDoorOpen;
  return HazardKind::kNone;
}

detect::Segment3 SegmentOf(const GtHazard& h) {
  detect::Segment3 s;
  s.a_in_floor = h.a_in_floor;
  s.b_in_floor = h.b_in_floor;
  return s;
}

double HorizontalLength(const detect::Segment3& s) {
  const Eigen::Vector3d d = s.b_in_floor - s.a_in_floor;
  return std::hypot(d.x(), d.z());
}

double WrapDeg(double deg) {
  double x = std::fmod(deg + 180.0, 360.0);
  if (x < 0) x += 360.0;
  return x - 180.0;
}

double RotationAngleRad(const Eigen::Matrix3d& r) {
  // Stable near zero, unlike acos((trace - 1) / 2).
  const Eigen::Quaterniond q(r);
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

// One scored detection: its segment, reported distance and (doors) width.
struct ScoredDetection {
  detect::Segment3 segment;
  double distance_m = 0.0;
  std::optional<double> width_m;
};

struct HazardAccumulator {
  HazardMetrics m;
  std::vector<double> widths;  // abs width errors of matched doors
};

struct CameraSums {
  double height = 0, pitch = 0, roll = 0;
  double height_max = 0, pitch_max = 0, roll_max = 0;
};

json Figure(const std::optional<double>& x) { return x ? json(RoundFigure(*x)) : json(nullptr); }

// The 95th percentile (core::Quantile, interpolated); unset when empty.
std::optional<double> P95(const std::vector<double>& values) {
  if (values.empty()) return std::nullopt;
  return core::Quantile(values, 0.95);
}

// The nearest-obstacle error samples cover true distances up to this (the
// contract's obstacle goal: within 0.1 m at 3 m).
constexpr double kObstacleErrorRangeM = 3.0;

json BinsJson(const DistanceBins& bins, const EvaluateOptions& options) {
  json j = json::object();
  for (int b = 0; b < static_cast<int>(bins.size()); ++b) j[DistanceBinLabel(b, options)] = Figure(bins[b]);
  return j;
}

json GroundJson(const GroundMetrics& g) {
  return {{"tp", Figure(g.tp)}, {"fp", Figure(g.fp)}, {"fn", Figure(g.fn)},
          {"true_ground_px", g.true_ground_px}, {"true_non_ground_px", g.true_non_ground_px},
          {"tp_px", g.tp_px}, {"fp_px", g.fp_px}};
}

json HazardJson(const HazardMetrics& h, const EvaluateOptions& options) {
  json j = {{"frames_with_gt", h.frames_with_gt}, {"tp_rate", Figure(h.tp_rate)},
            {"fn_rate", Figure(h.fn_rate)},       {"fp_rate", Figure(h.fp_rate)},
            {"distance_abs_error_m", BinsJson(h.distance_abs_error_m, options)},
            {"frames", h.frames}, {"tp_frames", h.tp_frames}, {"fp_frames", h.fp_frames},
            {"detections", h.detections}, {"matched_detections", h.matched_detections},
            {"distance_abs_error_m_p95", Figure(P95(h.distance_errors_m))}};
  json by_distance = json::object();
  for (size_t b = 0; b < h.bin_frames_with_gt.size(); ++b) {
    by_distance[DistanceBinLabel(static_cast<int>(b), options)] = {{"frames_with_gt", h.bin_frames_with_gt[b]},
                                                                   {"tp_frames", h.bin_tp_frames[b]}};
  }
  j["tp_by_distance"] = by_distance;
  if (h.has_width) {
    j["width_abs_error_m"] = Figure(h.width_abs_error_m);
    j["width_abs_error_m_p95"] = Figure(P95(h.width_errors_m));
  }
  return j;
}

// Errors rounded to 1e-6 m / deg for error_samples (what pooling needs).
json Samples(const std::vector<double>& values) {
  json j = json::array();
  for (double v : values) j.push_back(std::round(v * 1e6) / 1e6);
  return j;
}

GroundMetrics Rates(int64_t true_ground, int64_t true_non_ground, int64_t tp, int64_t fp) {
  GroundMetrics g;
  g.true_ground_px = true_ground;
  g.true_non_ground_px = true_non_ground;
  g.tp_px = tp;
  g.fp_px = fp;
  if (true_ground > 0) {
    g.tp = static_cast<double>(tp) / static_cast<double>(true_ground);
    g.fn = 1.0 - *g.tp;
  }
  if (true_non_ground > 0) g.fp = static_cast<double>(fp) / static_cast<double>(true_non_ground);
  return g;
}

}  // namespace

bool EvaluateOptions::Check(std::string* why) const {
  if (boundary_band_px < 0) return core::Fail(why, "boundary_band_px must be >= 0");
  if (!(hazard_visible_fraction >= 0 && hazard_visible_fraction <= 1)) return core::Fail(why, "hazard_visible_fraction must lie in [0, 1]");
  if (!(hazard_max_distance_m > 0)) return core::Fail(why, "hazard_max_distance_m must be > 0");
  if (!(match_midpoint_m > 0)) return core::Fail(why, "match_midpoint_m must be > 0");
  if (!(match_angle_deg > 0 && match_angle_deg <= 90)) return core::Fail(why, "match_angle_deg must lie in (0, 90]");
  if (!(rpe_delta_s > 0)) return core::Fail(why, "rpe_delta_s must be > 0");
  if (num_distance_bins < 1 || !(distance_bin_m > 0)) return core::Fail(why, "distance bins must be >= 1 of width > 0");
  if (!(out_of_view_margin_m >= 0)) return core::Fail(why, "out_of_view_margin_m must be >= 0");
  if (range_min_m && range_max_m && !(*range_max_m > *range_min_m)) return core::Fail(why, "range_max_m must exceed range_min_m");
  return true;
}

// ---- pieces -------------------------------------------------------------------

cv::Mat EvaluatedPixels(const GroundTruthFrame& truth, double range_min_m, double range_max_m, int band_px) {
  WS_CHECK(truth.depth_m.type() == CV_32FC1 && truth.class_id.type() == CV_8UC1 &&
           truth.ground_mask.type() == CV_8UC1, "truth images of the wrong type");
  WS_CHECK(truth.depth_m.size() == truth.class_id.size() && truth.depth_m.size() == truth.ground_mask.size());
  cv::Mat label = truth.class_id.clone();
  label.setTo(kGroundLabel, truth.ground_mask != 0);
  cv::Mat in_range = (truth.depth_m > 0) & (truth.depth_m >= range_min_m) & (truth.depth_m <= range_max_m);
  if (band_px <= 0) return in_range;
  // A pixel is interior when every label in the (2 band + 1)^2 window equals
  // its own; the image border is not a boundary (erode/dilate ignore it).
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * band_px + 1, 2 * band_px + 1));
  cv::Mat low, high;
  cv::erode(label, low, kernel);
  cv::dilate(label, high, kernel);
  return in_range & (low == high);
}

GroundCounts CountGround(const GroundTruthFrame& truth, const cv::Mat& sensor_depth_m, const cv::Mat& predicted_ground,
                         double range_min_m, double range_max_m, int band_px) {
  const cv::Mat evaluated = EvaluatedPixels(truth, range_min_m, range_max_m, band_px);
  cv::Mat predicted = predicted_ground.empty() ? cv::Mat::zeros(evaluated.size(), CV_8U) : (predicted_ground != 0);
  WS_CHECK(predicted.size() == evaluated.size(), "predicted ground mask size differs from the truth's");
  cv::Mat has_depth;
  if (sensor_depth_m.empty()) {
    has_depth = cv::Mat(evaluated.size(), CV_8U, cv::Scalar(255));
  } else {
    WS_CHECK(sensor_depth_m.type() == CV_32FC1 && sensor_depth_m.size() == evaluated.size());
    has_depth = (sensor_depth_m > 0) & (sensor_depth_m < std::numeric_limits<float>::infinity());
  }
  const cv::Mat true_ground = evaluated & (truth.ground_mask != 0);
  const cv::Mat true_non_ground = evaluated & (truth.ground_mask == 0);
  GroundCounts c;
  c.all_true_ground = cv::countNonZero(true_ground);
  c.all_true_non_ground = cv::countNonZero(true_non_ground);
  c.all_tp = cv::countNonZero(true_ground & predicted);
  c.all_fp = cv::countNonZero(true_non_ground & predicted);
  c.true_ground = cv::countNonZero(true_ground & has_depth);
  c.true_non_ground = cv::countNonZero(true_non_ground & has_depth);
  c.tp = cv::countNonZero(true_ground & has_depth & predicted);
  c.fp = cv::countNonZero(true_non_ground & has_depth & predicted);
  return c;
}

double MidpointDistanceM(const detect::Segment3& detected, const detect::Segment3& truth) {
  const Eigen::Vector3d mid3 = 0.5 * (detected.a_in_floor + detected.b_in_floor);
  const Eigen::Vector2d m(mid3.x(), mid3.z());
  const Eigen::Vector2d a(truth.a_in_floor.x(), truth.a_in_floor.z());
  const Eigen::Vector2d b(truth.b_in_floor.x(), truth.b_in_floor.z());
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((m - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (m - (a + t * ab)).norm();
}

double DirectionDifferenceDeg(const detect::Segment3& s1, const detect::Segment3& s2) {
  const Eigen::Vector3d d1 = s1.b_in_floor - s1.a_in_floor;
  const Eigen::Vector3d d2 = s2.b_in_floor - s2.a_in_floor;
  const Eigen::Vector2d u(d1.x(), d1.z()), v(d2.x(), d2.z());
  if (u.norm() < 1e-9 || v.norm() < 1e-9) return std::numeric_limits<double>::quiet_NaN();
  const double cross = u.x() * v.y() - u.y() * v.x();
  // Undirected lines: the acute angle.
  return std::atan2(std::abs(cross), std::abs(u.dot(v))) * kRadToDeg;
}

bool SegmentsMatch(const detect::Segment3& detected, const detect::Segment3& truth, const EvaluateOptions& options) {
  const double angle = DirectionDifferenceDeg(detected, truth);
  if (!(angle < options.match_angle_deg)) return false;  // NaN (degenerate) never matches
  return MidpointDistanceM(detected, truth) <= options.match_midpoint_m;
}

bool HazardVisible(const GtHazard& hazard, const EvaluateOptions& options) {
  return hazard.visible_fraction >= options.hazard_visible_fraction &&
         hazard.distance_m <= options.hazard_max_distance_m;
}

int DistanceBin(double true_distance_m, const EvaluateOptions& options) {
  if (!(true_distance_m >= 0)) return -1;
  const double top = options.num_distance_bins * options.distance_bin_m;
  if (true_distance_m > top) return -1;
  const int bin = static_cast<int>(std::floor(true_distance_m / options.distance_bin_m));
  return std::min(bin, options.num_distance_bins - 1);
}

std::string DistanceBinLabel(int bin, const EvaluateOptions& options) {
  auto fmt = [](double x) {
    char buffer[32];
    std::snprintf(buffer, sizeof(buffer), "%g", x);
    return std::string(buffer);
  };
  return fmt(bin * options.distance_bin_m) + "-" + fmt((bin + 1) * options.distance_bin_m);
}

namespace {
size_t ClosestIndex(const std::vector<StampedPose>& poses, double t) {
  auto it = std::lower_bound(poses.begin(), poses.end(), t,
                             [](const StampedPose& p, double x) { return p.timestamp_s < x; });
  if (it == poses.begin()) return 0;
  if (it == poses.end()) return poses.size() - 1;
  const size_t hi = static_cast<size_t>(it - poses.begin());
  return (t - poses[hi - 1].timestamp_s) <= (poses[hi].timestamp_s - t) ? hi - 1 : hi;
}
}  // namespace

void AppendRpeErrors(const std::vector<StampedPose>& estimated, const std::vector<StampedPose>& truth, double delta_s,
                     std::vector<double>* trans_m, std::vector<double>* rot_rad) {
  if (estimated.size() < 2 || truth.size() < 2) return;
  std::vector<double> intervals;
  for (size_t k = 1; k < truth.size(); ++k) intervals.push_back(truth[k].timestamp_s - truth[k - 1].timestamp_s);
  const double max_difference = 2.0 * core::Quantile(intervals, 0.5);
  const size_t last = estimated.size() - 1;
  for (size_t i = 0; i < estimated.size(); ++i) {
    const size_t j = ClosestIndex(estimated, estimated[i].timestamp_s + delta_s);
    if (j == last) continue;  // TUM evaluate_rpe.py: windows ending at the last pose are dropped
    const size_t gi = ClosestIndex(truth, estimated[i].timestamp_s);
    const size_t gj = ClosestIndex(truth, estimated[j].timestamp_s);
    if (std::abs(truth[gi].timestamp_s - estimated[i].timestamp_s) > max_difference ||
        std::abs(truth[gj].timestamp_s - estimated[j].timestamp_s) > max_difference) {
      continue;
    }
    // Sturm et al. 2012, eq. 1: E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j), Q truth, P estimate.
    const core::Rigid3d truth_rel = truth[gi].pose.inverse() * truth[gj].pose;
    const core::Rigid3d est_rel = estimated[i].pose.inverse() * estimated[j].pose;
    const core::Rigid3d error = truth_rel.inverse() * est_rel;
    trans_m->push_back(error.translation().norm());
    rot_rad->push_back(RotationAngleRad(error.rotation()));
  }
}

detect::Detections OracleDetections(const GroundTruthFrame* truth_or_null, double timestamp_s,
                                    const std::optional<StampedPose>& previous,
                                    const std::optional<core::Rigid3d>& world_from_cam,
                                    const EvaluateOptions& options) {
  detect::Detections d;
  d.timestamp_s = timestamp_s;
  if (previous && world_from_cam) {
    const core::Rigid3d prev_from_cam = previous->pose.inverse() * *world_from_cam;
    detect::EgoMotion e;
    e.translation_m = prev_from_cam.translation();
    const Eigen::Quaterniond q(prev_from_cam.rotation());
    e.rotation_xyzw = Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
    e.dt_s = timestamp_s - previous->timestamp_s;
    e.method = "oracle";
    d.ego_motion = e;
  }
  if (!truth_or_null) return d;
  const GroundTruthFrame& truth = *truth_or_null;
  detect::GroundPlane plane;
  plane.normal_in_cam = truth.floor_normal_in_cam;
  plane.offset_m = truth.floor_offset_m;
  plane.camera_height_m = truth.camera_height_m;
  plane.pitch_deg = truth.pitch_deg;
  plane.roll_deg = truth.roll_deg;
  plane.inliers = truth.ground_mask.empty() ? 0 : cv::countNonZero(truth.ground_mask);
  d.ground_plane = plane;
  if (!truth.ground_mask.empty()) d.ground_mask = (truth.ground_mask != 0);
  for (const GtHazard& h : truth.hazards) {
    if (!HazardVisible(h, options)) continue;
    const detect::Segment3 segment = SegmentOf(h);
    switch (KindOfTruth(h.type)) {
      case HazardKind::kDropOff: {
        detect::DropOff x;
        x.segment = segment;
        x.distance_m = h.distance_m;
        x.score = 1.0;
        x.source = "oracle";
        d.drop_offs.push_back(x);
        break;
      }
      case HazardKind::kStairsUp: {
        detect::StairsUp x;
        x.segment = segment;
        x.distance_m = h.distance_m;
        d.stairs_up.push_back(x);
        break;
      }
      case HazardKind::kDoorOpen: {
        detect::Door x;
        x.segment = segment;
        x.distance_m = h.distance_m;
        x.width_m = HorizontalLength(segment);
        d.doors.push_back(x);
        break;
      }
      case HazardKind::kNone:
        break;
    }
  }
  // In view: the visible truth; in all: the whole corridor's where the truth has it.
  d.nearest_obstacle_in_view_m = truth.nearest_obstacle_m;
  d.nearest_obstacle_m = truth.has_nearest_obstacle_all ? truth.nearest_obstacle_all_m : truth.nearest_obstacle_m;
  if (truth.nearest_obstacle_m && truth.nearest_obstacle_in_floor) {
    detect::Obstacle o;
    o.min_in_floor = o.max_in_floor = o.nearest_in_floor = *truth.nearest_obstacle_in_floor;
    o.distance_m = *truth.nearest_obstacle_m;
    o.in_corridor = true;
    d.obstacles.push_back(o);
  }
  if (truth.has_nearest_obstacle_all && truth.nearest_obstacle_all_m && truth.nearest_obstacle_all_in_floor &&
      truth.nearest_obstacle_all_m != truth.nearest_obstacle_m) {
    detect::Obstacle o;
    o.min_in_floor = o.max_in_floor = o.nearest_in_floor = *truth.nearest_obstacle_all_in_floor;
    o.distance_m = *truth.nearest_obstacle_all_m;
    o.in_corridor = true;
    o.in_view = false;
    d.obstacles.push_back(o);
  }
  return d;
}

// ---- the accumulator -------------------------------------------------------------

struct MetricsAccumulator::Impl {
  EvaluateOptions options;
  double range_min_m = 0, range_max_m = std::numeric_limits<double>::infinity();
  Metrics m;
  GroundCounts ground;
  CameraSums camera;
  HazardAccumulator hazards[3];
  std::map<std::string, std::vector<double>> timings;
  std::vector<StampedPose> truth_poses;
  std::vector<std::vector<StampedPose>> chains;
  bool chain_open = false;
  const detect::Detections nothing;  // a frame without a frames.jsonl line detects nothing

  void AddHazards(const FrameInput& frame, const detect::Detections& det) {
    std::vector<ScoredDetection> detected[3];
    for (const auto& x : det.drop_offs) detected[0].push_back({x.segment, x.distance_m, std::nullopt});
    for (const auto& x : det.stairs_up) detected[1].push_back({x.segment, x.distance_m, std::nullopt});
    // A partial door (one post out of the field) reports the width it saw, a
    // lower bound: it is found or not like any door, but has no width error.
    for (const auto& x : det.doors) {
      detected[2].push_back({x.segment, x.distance_m, x.partial ? std::nullopt : std::optional<double>(x.width_m)});
    }
    for (int k = 0; k < 3; ++k) {
      HazardAccumulator& acc = hazards[k];
      const HazardKind kind = static_cast<HazardKind>(k);
      std::vector<const GtHazard*> visible, annotated;
      for (const GtHazard& h : frame.truth->hazards) {
        if (KindOfTruth(h.type) != kind) continue;
        annotated.push_back(&h);
        if (HazardVisible(h, options)) visible.push_back(&h);
      }
      ++acc.m.frames;
      if (!visible.empty()) ++acc.m.frames_with_gt;
      int frame_bin = -1;
      if (!visible.empty()) {
        double nearest = std::numeric_limits<double>::infinity();
        for (const GtHazard* h : visible) nearest = std::min(nearest, h->distance_m);
        frame_bin = DistanceBin(nearest, options);
        if (frame_bin >= 0) ++acc.m.bin_frames_with_gt[static_cast<size_t>(frame_bin)];
      }
      bool tp_frame = false, fp_frame = false;
      for (const ScoredDetection& d : detected[k]) {
        ++acc.m.detections;
        // The visible hazard it matches best (nearest midpoint), if any.
        const GtHazard* best = nullptr;
        double best_distance = std::numeric_limits<double>::infinity();
        for (const GtHazard* h : visible) {
          const detect::Segment3 s = SegmentOf(*h);
          if (!SegmentsMatch(d.segment, s, options)) continue;
          const double dist = MidpointDistanceM(d.segment, s);
          if (dist < best_distance) best_distance = dist, best = h;
        }
        if (best) {
          tp_frame = true;
          ++acc.m.matched_detections;
          const int bin = DistanceBin(best->distance_m, options);
          const double error = std::abs(d.distance_m - best->distance_m);
          if (bin >= 0) {
            auto& slot = acc.m.distance_abs_error_m[bin];
            slot = slot ? std::max(*slot, error) : error;
          }
          acc.m.distance_errors_m.push_back(error);
          if (d.width_m) acc.widths.push_back(std::abs(*d.width_m - HorizontalLength(SegmentOf(*best))));
        }
        // False positive: matches no annotated hazard of its type (visible or not).
        bool matches_any = best != nullptr;
        for (const GtHazard* h : annotated) {
          if (matches_any) break;
          matches_any = SegmentsMatch(d.segment, SegmentOf(*h), options);
        }
        if (!matches_any) fp_frame = true;
      }
      if (tp_frame && !visible.empty()) {
        ++acc.m.tp_frames;
        if (frame_bin >= 0) ++acc.m.bin_tp_frames[static_cast<size_t>(frame_bin)];
      }
      if (fp_frame) ++acc.m.fp_frames;
    }
  }

  void Add(const FrameInput& frame) {
    ++m.frames;
    const detect::Detections& det = frame.detections ? *frame.detections : nothing;
    if (frame.detections) {
      ++m.frames_detected;
      for (const auto& [stage, ms] : det.timing_ms) timings[stage].push_back(ms);
      // Ego-motion chains: each line's motion is relative to the previous line.
      if (det.ego_motion && chain_open) {
        const detect::EgoMotion& e = *det.ego_motion;
        core::Rigid3d prev_from_cam = core::Rigid3d::Identity();
        prev_from_cam.linear() =
            Eigen::Quaterniond(e.rotation_xyzw[3], e.rotation_xyzw[0], e.rotation_xyzw[1], e.rotation_xyzw[2])
                .normalized()
                .toRotationMatrix();
        prev_from_cam.translation() = e.translation_m;
        chains.back().push_back({frame.timestamp_s, chains.back().back().pose * prev_from_cam});
      } else {
        chains.push_back({StampedPose{frame.timestamp_s, core::Rigid3d::Identity()}});
        chain_open = true;
      }
    }
    if (frame.world_from_cam) truth_poses.push_back({frame.timestamp_s, *frame.world_from_cam});
    if (!frame.truth) return;
    const GroundTruthFrame& truth = *frame.truth;
    ++m.frames_with_gt;

    // Ground.
    if (!truth.depth_m.empty()) {
      const GroundCounts c = frame.ground_counts ? *frame.ground_counts
                                                 : CountGround(truth, frame.sensor_depth_m, det.ground_mask,
                                                               range_min_m, range_max_m, options.boundary_band_px);
      ground.true_ground += c.true_ground;
      ground.true_non_ground += c.true_non_ground;
      ground.tp += c.tp;
      ground.fp += c.fp;
      ground.all_true_ground += c.all_true_ground;
      ground.all_true_non_ground += c.all_true_non_ground;
      ground.all_tp += c.all_tp;
      ground.all_fp += c.all_fp;
    }

    // Camera height, pitch and roll.
    ++m.camera.frames_with_gt;
    if (det.ground_plane) {
      ++m.camera.frames_with_plane;
      const double eh = std::abs(det.ground_plane->camera_height_m - truth.camera_height_m);
      const double ep = std::abs(WrapDeg(det.ground_plane->pitch_deg - truth.pitch_deg));
      const double er = std::abs(WrapDeg(det.ground_plane->roll_deg - truth.roll_deg));
      camera.height += eh, camera.pitch += ep, camera.roll += er;
      m.camera.height_errors_m.push_back(eh);
      m.camera.pitch_errors_deg.push_back(ep);
      camera.height_max = std::max(camera.height_max, eh);
      camera.pitch_max = std::max(camera.pitch_max, ep);
      camera.roll_max = std::max(camera.roll_max, er);
    }

    AddHazards(frame, det);

    // Nearest obstacle in the drive corridor: the visible truth against the
    // nearest in view; the whole corridor's against the nearest reported.
    AddNearest(truth.nearest_obstacle_m, det.nearest_obstacle_in_view_m, &m.obstacle);
    if (truth.has_nearest_obstacle_all) {
      AddNearest(truth.nearest_obstacle_all_m, det.nearest_obstacle_m, &m.obstacle_all);
      const bool out_of_view =
          truth.nearest_obstacle_all_m &&
          (!truth.nearest_obstacle_m ||
           *truth.nearest_obstacle_all_m < *truth.nearest_obstacle_m - options.out_of_view_margin_m);
      if (out_of_view) {
        ++m.obstacle_all.frames_out_of_view;
        if (det.nearest_obstacle_m) {
          ++m.obstacle_all.frames_out_of_view_detected;
          const double error = std::abs(*det.nearest_obstacle_m - *truth.nearest_obstacle_all_m);
          auto& worst = m.obstacle_all.out_of_view_max_abs_error_m;
          worst = worst ? std::max(*worst, error) : error;
        }
      }
    }
  }

  // One frame of an obstacle metric: a true nearest (null = none) against a reported one.
  void AddNearest(const std::optional<double>& truth_m, const std::optional<double>& reported_m,
                  ObstacleMetrics* o) const {
    ++o->frames;
    if (truth_m) {
      ++o->frames_with_gt;
      if (reported_m) {
        ++o->frames_detected;
        const int bin = DistanceBin(*truth_m, options);
        const double error = std::abs(*reported_m - *truth_m);
        if (bin >= 0) {
          auto& slot = o->distance_abs_error_m[bin];
          slot = slot ? std::max(*slot, error) : error;
        }
        if (*truth_m <= kObstacleErrorRangeM) o->distance_errors_m.push_back(error);
      }
    } else if (reported_m) {
      ++o->false_alarm_frames;
    }
  }

  Metrics Finish() const {
    Metrics out = m;
    out.ground = Rates(ground.true_ground, ground.true_non_ground, ground.tp, ground.fp);
    out.ground_all = Rates(ground.all_true_ground, ground.all_true_non_ground, ground.all_tp, ground.all_fp);
    if (out.camera.frames_with_plane > 0) {
      const double n = out.camera.frames_with_plane;
      out.camera.height_abs_error_m = camera.height / n;
      out.camera.pitch_abs_error_deg = camera.pitch / n;
      out.camera.roll_abs_error_deg = camera.roll / n;
      out.camera.height_max_abs_error_m = camera.height_max;
      out.camera.pitch_max_abs_error_deg = camera.pitch_max;
      out.camera.roll_max_abs_error_deg = camera.roll_max;
    }
    HazardMetrics* targets[3] = {&out.drop_off, &out.stairs_up, &out.door_open};
    for (int k = 0; k < 3; ++k) {
      HazardMetrics& h = *targets[k];
      h = hazards[k].m;
      if (h.frames_with_gt > 0) {
        h.tp_rate = static_cast<double>(h.tp_frames) / h.frames_with_gt;
        h.fn_rate = 1.0 - *h.tp_rate;
      }
      if (h.frames > 0) h.fp_rate = static_cast<double>(h.fp_frames) / h.frames;
      if (k == 2) {
        h.has_width = true;
        if (!hazards[k].widths.empty()) {
          h.width_abs_error_m = *std::max_element(hazards[k].widths.begin(), hazards[k].widths.end());
        }
        h.width_errors_m = hazards[k].widths;
      }
    }
    for (ObstacleMetrics* o : {&out.obstacle, &out.obstacle_all}) {
      if (o->frames_with_gt > 0) o->detected_rate = static_cast<double>(o->frames_detected) / o->frames_with_gt;
      const int without = o->frames - o->frames_with_gt;
      if (without > 0) o->false_alarm_rate = static_cast<double>(o->false_alarm_frames) / without;
    }

    std::vector<double> trans, rot;
    for (const auto& chain : chains) AppendRpeErrors(chain, truth_poses, options.rpe_delta_s, &trans, &rot);
    out.ego_motion.delta_s = options.rpe_delta_s;
    out.ego_motion.pairs = static_cast<int>(trans.size());
    if (!trans.empty()) {
      double st = 0, sr = 0;
      for (size_t i = 0; i < trans.size(); ++i) st += trans[i] * trans[i], sr += rot[i] * rot[i];
      out.ego_motion.rpe_trans_m = std::sqrt(st / trans.size());
      out.ego_motion.rpe_rot_deg = std::sqrt(sr / rot.size()) * kRadToDeg;
    }
    for (const auto& [stage, values] : timings) {
      TimingStat s;
      s.frames = static_cast<int>(values.size());
      s.median_ms = core::Quantile(values, 0.5);
      s.p95_ms = core::Quantile(values, 0.95);
      out.timing_ms[stage] = s;
    }
    return out;
  }
};

MetricsAccumulator::MetricsAccumulator(const EvaluateOptions& options, double range_min_m, double range_max_m)
    : impl_(std::make_shared<Impl>()) {
  std::string why;
  WS_CHECK(options.Check(&why), "EvaluateOptions: " << why);
  impl_->options = options;
  impl_->range_min_m = range_min_m;
  impl_->range_max_m = range_max_m;
  const DistanceBins empty(options.num_distance_bins);
  for (auto& h : impl_->hazards) {
    h.m.distance_abs_error_m = empty;
    h.m.bin_frames_with_gt.assign(static_cast<size_t>(options.num_distance_bins), 0);
    h.m.bin_tp_frames.assign(static_cast<size_t>(options.num_distance_bins), 0);
  }
  impl_->m.obstacle.distance_abs_error_m = empty;
  impl_->m.obstacle_all.distance_abs_error_m = empty;
}

void MetricsAccumulator::Add(const FrameInput& frame) { impl_->Add(frame); }
Metrics MetricsAccumulator::Finish() const { return impl_->Finish(); }

// ---- folders ------------------------------------------------------------------------

namespace {

std::optional<double> SensorParameter(const core::SequenceManifest& manifest, const char* key,
                                      const std::string& where) {
  const json& p = manifest.sensor_parameters;
  if (!p.is_object() || !p.contains(key) || p.at(key).is_null()) return std::nullopt;
  if (!p.at(key).is_number() || !std::isfinite(p.at(key).get<double>())) {
    core::ThrowInputError(where, std::string("sensor_parameters.") + key + ": expected a finite number");
  }
  return p.at(key).get<double>();
}

}  // namespace

cv::Mat SensorDepth(const core::Frame& frame) {
  if (!frame.depth_m.empty()) return frame.depth_m;
  if (!frame.disparity_px.empty()) {
    cv::Mat reading;
    frame.disparity_px.copyTo(reading);  // only "> 0" is used
    return reading;
  }
  return {};
}

std::pair<double, double> EvaluationRange(const core::SequenceManifest& manifest, const EvaluateOptions& options,
                                          const std::string& where) {
  const double range_min = options.range_min_m.value_or(SensorParameter(manifest, "range_min_m", where).value_or(0.0));
  const double range_max = options.range_max_m.value_or(
      SensorParameter(manifest, "range_max_m", where).value_or(std::numeric_limits<double>::infinity()));
  if (!(range_max > range_min)) core::ThrowInputError(where, "sensor range_max_m must exceed range_min_m");
  return {range_min, range_max};
}

Metrics Evaluate(const EvaluateInput& input, const EvaluateOptions& options) {
  std::string why;
  if (!options.Check(&why)) core::ThrowInputError("evaluate options", why);
  const core::SequenceReader sequence(input.sequence_dir);
  const auto [range_min, range_max] = EvaluationRange(
      sequence.manifest(), options, (fs::path(input.sequence_dir) / "sequence.json").string());

  std::optional<detect::DetectionsReader> detections;
  std::unordered_map<std::string, int> detection_of;
  if (!input.oracle) {
    detections.emplace(input.detections_dir);
    std::unordered_map<std::string, int> frame_of;
    for (int i = 0; i < sequence.size(); ++i) frame_of[core::FormatTimestamp(sequence.Timestamp(i))] = i;
    for (int k = 0; k < detections->size(); ++k) {
      const std::string ts = core::FormatTimestamp(detections->frame(k).timestamp_s);
      if (!frame_of.count(ts)) {
        core::ThrowInputError((fs::path(input.detections_dir) / "frames.jsonl").string() + ":" + std::to_string(k + 1),
                              "timestamp: " + ts + " is not a frame of " + input.sequence_dir);
      }
      detection_of[ts] = k;
    }
  }

  MetricsAccumulator accumulator(options, range_min, range_max);
  std::optional<StampedPose> previous_pose;
  for (int i = 0; i < sequence.size(); ++i) {
    const double t = sequence.Timestamp(i);
    const std::string ts = core::FormatTimestamp(t);
    FrameInput frame;
    frame.timestamp_s = t;
    frame.world_from_cam = sequence.GroundTruthPose(i);
    std::optional<GroundTruthFrame> truth;
    const std::string gt_dir = sequence.GroundTruthDir(i);
    if (!gt_dir.empty()) truth = ReadGroundTruthFrame(gt_dir);
    const core::Frame sensor_frame = sequence.ReadFrame(i);
    frame.sensor_depth_m = SensorDepth(sensor_frame);
    if (truth) {
      frame.truth = &*truth;
      if (!frame.sensor_depth_m.empty() && frame.sensor_depth_m.size() != truth->depth_m.size()) {
        core::ThrowInputError(gt_dir, "truth images differ in size from the sensor's depth grid");
      }
    }
    std::optional<detect::Detections> det;
    if (input.oracle) {
      det = OracleDetections(truth ? &*truth : nullptr, t, previous_pose, frame.world_from_cam, options);
      previous_pose.reset();
      if (frame.world_from_cam) previous_pose = StampedPose{t, *frame.world_from_cam};
    } else if (auto it = detection_of.find(ts); it != detection_of.end()) {
      det = detections->frame(it->second);
      det->ground_mask = detections->LoadGroundMask(it->second);
      if (truth && !det->ground_mask.empty() && det->ground_mask.size() != truth->depth_m.size()) {
        core::ThrowInputError((fs::path(input.detections_dir) / "ground" / (ts + ".png")).string(),
                              "ground mask size differs from the depth grid's");
      }
    }
    if (det) frame.detections = &*det;
    accumulator.Add(frame);
  }
  Metrics metrics = accumulator.Finish();
  metrics.oracle = input.oracle;
  metrics.sensor = sequence.manifest().sensor;
  return metrics;
}

double RoundFigure(double x) {
  const double r = std::round(x * 1e9) / 1e9;
  return r == 0.0 ? 0.0 : r;  // no "-0"
}

// ---- JSON ----------------------------------------------------------------------------------

json MetricsToJson(const Metrics& m, const EvaluateOptions& options) {
  json j;
  j["frames"] = m.frames;
  j["frames_with_gt"] = m.frames_with_gt;
  j["frames_detected"] = m.frames_detected;
  j["oracle"] = m.oracle;
  j["sensor"] = m.sensor;
  j["ground"] = GroundJson(m.ground);
  j["ground_all"] = GroundJson(m.ground_all);
  j["camera"] = {{"height_abs_error_m", Figure(m.camera.height_abs_error_m)},
                 {"pitch_abs_error_deg", Figure(m.camera.pitch_abs_error_deg)},
                 {"roll_abs_error_deg", Figure(m.camera.roll_abs_error_deg)},
                 {"height_max_abs_error_m", Figure(m.camera.height_max_abs_error_m)},
                 {"pitch_max_abs_error_deg", Figure(m.camera.pitch_max_abs_error_deg)},
                 {"roll_max_abs_error_deg", Figure(m.camera.roll_max_abs_error_deg)},
                 {"frames_with_gt", m.camera.frames_with_gt},
                 {"frames_with_plane", m.camera.frames_with_plane},
                 {"height_abs_error_m_p95", Figure(P95(m.camera.height_errors_m))},
                 {"pitch_abs_error_deg_p95", Figure(P95(m.camera.pitch_errors_deg))}};
  j["drop_off"] = HazardJson(m.drop_off, options);
  j["stairs_up"] = HazardJson(m.stairs_up, options);
  j["door_open"] = HazardJson(m.door_open, options);
  j["obstacle"] = {{"frames_with_gt", m.obstacle.frames_with_gt},
                   {"distance_abs_error_m", BinsJson(m.obstacle.distance_abs_error_m, options)},
                   {"frames", m.obstacle.frames},
                   {"frames_detected", m.obstacle.frames_detected},
                   {"detected_rate", Figure(m.obstacle.detected_rate)},
                   {"false_alarm_frames", m.obstacle.false_alarm_frames},
                   {"false_alarm_rate", Figure(m.obstacle.false_alarm_rate)},
                   {"distance_abs_error_m_p95", Figure(P95(m.obstacle.distance_errors_m))}};
  const ObstacleMetrics& all = m.obstacle_all;
  j["obstacle_all"] = {{"frames_with_gt", all.frames_with_gt},
                       {"distance_abs_error_m", BinsJson(all.distance_abs_error_m, options)},
                       {"frames", all.frames},
                       {"frames_detected", all.frames_detected},
                       {"detected_rate", Figure(all.detected_rate)},
                       {"false_alarm_frames", all.false_alarm_frames},
                       {"false_alarm_rate", Figure(all.false_alarm_rate)},
                       {"frames_out_of_view", all.frames_out_of_view},
                       {"frames_out_of_view_detected", all.frames_out_of_view_detected},
                       {"out_of_view_max_abs_error_m", Figure(all.out_of_view_max_abs_error_m)},
                       {"distance_abs_error_m_p95", Figure(P95(all.distance_errors_m))}};
  j["ego_motion"] = {{"rpe_trans_m", Figure(m.ego_motion.rpe_trans_m)},
                     {"rpe_rot_deg", Figure(m.ego_motion.rpe_rot_deg)},
                     {"delta_s", m.ego_motion.delta_s},
                     {"pairs", m.ego_motion.pairs}};
  json timing = json::object();
  for (const auto& [stage, s] : m.timing_ms) {
    timing[stage] = {{"median", RoundFigure(s.median_ms)}, {"p95", RoundFigure(s.p95_ms)}, {"frames", s.frames}};
  }
  j["timing_ms"] = std::move(timing);
  // Every error the p95 figures come from, so that suites can pool scenes
  // exactly (jobs/suite.h, the random block).
  j["error_samples"] = {{"camera.height_abs_error_m", Samples(m.camera.height_errors_m)},
                        {"camera.pitch_abs_error_deg", Samples(m.camera.pitch_errors_deg)},
                        {"drop_off.distance_abs_error_m", Samples(m.drop_off.distance_errors_m)},
                        {"stairs_up.distance_abs_error_m", Samples(m.stairs_up.distance_errors_m)},
                        {"door_open.distance_abs_error_m", Samples(m.door_open.distance_errors_m)},
                        {"door_open.width_abs_error_m", Samples(m.door_open.width_errors_m)},
                        {"obstacle.distance_abs_error_m", Samples(m.obstacle.distance_errors_m)},
                        {"obstacle_all.distance_abs_error_m", Samples(m.obstacle_all.distance_errors_m)}};
  return j;
}

void WriteMetricsJson(const std::string& path, const Metrics& metrics, const EvaluateOptions& options) {
  const fs::path parent = fs::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  core::WriteTextFileAtomic(path, MetricsToJson(metrics, options).dump(2) + "\n");
}

}  // namespace wheelsight::eval
