// The scorer: every metric of the contract (run-and-metrics.md, "metrics.json"
// and "Metric definitions"), computed from a sequence's exact truth and a
// detections folder. docs/metrics.md states each definition and every choice
// the contract leaves open.
#pragma once

#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/frame.h"
#include "core/pose.h"
#include "core/sequence.h"
#include "detect/detections.h"
#include "eval/ground_truth_reader.h"

namespace wheelsight::eval {

struct EvaluateOptions {
  // Band excluded around ground-truth label boundaries, pixels on each side (contract: 2).
  int boundary_band_px = 2;
  // A hazard is visible when >= this share of its segment is in view, unoccluded (contract: 30%).
  double hazard_visible_fraction = 0.30;
  // ... and its nearest point is within this horizontal distance (contract: 4 m).
  double hazard_max_distance_m = 4.0;
  // Matching: detection midpoint within this horizontal distance of the true segment (contract: 0.30 m).
  double match_midpoint_m = 0.30;
  // ... and directions differing by less than this (contract: 20 degrees).
  double match_angle_deg = 20.0;
  // Ego-motion RPE window (contract: 1 s).
  double rpe_delta_s = 1.0;
  // Distance-error bins: num_bins bins of bin_width_m from 0 ("0-1" .. "4-5").
  int num_distance_bins = 5;
  double distance_bin_m = 1.0;
  // obstacle_all: the true nearest is out of view when it is nearer than the
  // visible truth's by more than this (the two differ by the pixel sampling,
  // millimetres, when it is in view).
  double out_of_view_margin_m = 0.05;
  // Sensor working range (z-depth) for the evaluated pixels. When unset, the
  // sequence's sensor_parameters range_min_m / range_max_m, else [0, inf).
  std::optional<double> range_min_m, range_max_m;
  bool Check(std::string* why) const;
};

// ---- results ----------------------------------------------------------------

struct GroundMetrics {
  std::optional<double> tp, fp, fn;          // null when no true ground / non-ground pixel was evaluated
  int64_t true_ground_px = 0, true_non_ground_px = 0;
  int64_t tp_px = 0, fp_px = 0;              // predicted ground on true ground / on true non-ground
};

struct CameraMetrics {
  // Mean absolute errors over frames with truth and a detected plane (null when none).
  std::optional<double> height_abs_error_m, pitch_abs_error_deg, roll_abs_error_deg;
  // Largest absolute errors over the same frames (an addition to the contract).
  std::optional<double> height_max_abs_error_m, pitch_max_abs_error_deg, roll_max_abs_error_deg;
  int frames_with_gt = 0, frames_with_plane = 0;
  // Every frame's absolute errors (frames with a plane), for quantiles and pooling.
  std::vector<double> height_errors_m, pitch_errors_deg;
};

using DistanceBins = std::vector<std::optional<double>>;  // largest abs error per bin, null = empty

struct HazardMetrics {
  int frames = 0;                  // frames with ground truth (the fp_rate denominator)
  int frames_with_gt = 0;          // frames with >= 1 visible hazard of the type
  int tp_frames = 0, fp_frames = 0;
  std::optional<double> tp_rate, fn_rate, fp_rate;
  DistanceBins distance_abs_error_m;
  bool has_width = false;          // door_open only
  std::optional<double> width_abs_error_m;   // largest abs width error of matched doors
  int detections = 0, matched_detections = 0;
  // Absolute distance error of every matched detection (its hazard is
  // visible, so within hazard_max_distance_m) and, doors, width error.
  std::vector<double> distance_errors_m, width_errors_m;
  // Frames with a visible hazard and TP frames, binned by the nearest
  // visible hazard's true distance (the distance bins).
  std::vector<int> bin_frames_with_gt, bin_tp_frames;
};

struct ObstacleMetrics {
  int frames = 0;                  // frames with ground truth
  int frames_with_gt = 0;          // frames with a true obstacle in the drive corridor
  int frames_detected = 0;         // ... of those, frames where the detector reported one
  int false_alarm_frames = 0;      // frames with no true corridor obstacle but one reported
  std::optional<double> detected_rate, false_alarm_rate;
  DistanceBins distance_abs_error_m;
  // Absolute error of every frame whose true nearest obstacle is within 3 m.
  std::vector<double> distance_errors_m;
  // obstacle_all only: frames whose true nearest is out of view (nearer than
  // the visible truth by more than EvaluateOptions::out_of_view_margin_m, or
  // no visible one), of those the frames with a reported nearest, and their
  // largest |reported - true| (null when none).
  int frames_out_of_view = 0, frames_out_of_view_detected = 0;
  std::optional<double> out_of_view_max_abs_error_m;
};

struct EgoMotionMetrics {
  std::optional<double> rpe_trans_m, rpe_rot_deg;  // RMSE over the pairs; null when no pair
  double delta_s = 1.0;
  int pairs = 0;
};

struct TimingStat {
  double median_ms = 0.0, p95_ms = 0.0;
  int frames = 0;
};

struct Metrics {
  int frames = 0;                  // frames of the sequence
  int frames_with_gt = 0;          // of those, with gt/<ts>/
  int frames_detected = 0;         // of those, with a frames.jsonl line
  bool oracle = false;
  std::string sensor;
  GroundMetrics ground;            // thesis protocol: pixels without sensor depth excluded
  GroundMetrics ground_all;        // every evaluated pixel
  CameraMetrics camera;
  HazardMetrics drop_off, stairs_up, door_open;
  // obstacle: the contract's, the visible truth against the nearest in view
  // (Detections::nearest_obstacle_in_view_m). obstacle_all: the truth over
  // the whole corridor, in view or not (gt.json nearest_obstacle_all_m,
  // frames without it not counted) against nearest_obstacle_m, remembered
  // obstacles out of view included. docs/metrics.md.
  ObstacleMetrics obstacle, obstacle_all;
  EgoMotionMetrics ego_motion;
  std::map<std::string, TimingStat> timing_ms;
};

// ---- inputs -----------------------------------------------------------------

struct EvaluateInput {
  std::string sequence_dir;
  std::string detections_dir;      // ignored when oracle
  bool oracle = false;             // score detections built from the truth itself
};

// Reads the sequence (core::SequenceReader) and the detections folder and
// scores them. Throws InputError naming the file and field on bad input.
Metrics Evaluate(const EvaluateInput& input, const EvaluateOptions& options);

// One frame as the accumulator sees it (tests build these in memory).
struct GroundCounts {
  int64_t true_ground = 0, true_non_ground = 0, tp = 0, fp = 0;          // with sensor depth
  int64_t all_true_ground = 0, all_true_non_ground = 0, all_tp = 0, all_fp = 0;  // every evaluated pixel
};

struct FrameInput {
  double timestamp_s = 0.0;
  const GroundTruthFrame* truth = nullptr;         // null: no truth for this frame
  std::optional<core::Rigid3d> world_from_cam;     // true pose (groundtruth.txt)
  cv::Mat sensor_depth_m;                          // CV_32F, 0 = no reading; empty = all read
  const detect::Detections* detections = nullptr;  // null: no frames.jsonl line for the frame
  // CountGround of this frame when the caller computed it already (the main
  // job does, frames in parallel); unset = computed by Add.
  std::optional<GroundCounts> ground_counts;
};

// Streams frames (in time order) into the metrics, so a long sequence is
// never held in memory.
// The sensor's working range the evaluated pixels are restricted to:
// options.range_*_m, else the sequence's sensor_parameters range_min_m /
// range_max_m, else [0, inf). Throws InputError naming `where`.
std::pair<double, double> EvaluationRange(const core::SequenceManifest& manifest, const EvaluateOptions& options,
                                          const std::string& where);

// What FrameInput::sensor_depth_m takes from a frame: its depth, else its
// disparity (only "> 0" matters: where the sensor returned a reading).
cv::Mat SensorDepth(const core::Frame& frame);

class MetricsAccumulator {
 public:
  MetricsAccumulator(const EvaluateOptions& options, double range_min_m, double range_max_m);
  void Add(const FrameInput& frame);
  Metrics Finish() const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

// ---- the pieces, exposed for tests and the report -----------------------------

// Evaluated-pixel mask (CV_8U 255): truth depth in [range_min, range_max] and
// not within `band_px` of a label boundary (class ids, with the floor split
// into ground and non-ground floor).
cv::Mat EvaluatedPixels(const GroundTruthFrame& truth, double range_min_m, double range_max_m, int band_px);
GroundCounts CountGround(const GroundTruthFrame& truth, const cv::Mat& sensor_depth_m,
                         const cv::Mat& predicted_ground, double range_min_m, double range_max_m, int band_px);

// Horizontal (x, z) distance from the midpoint of `detected` to the segment `truth`.
double MidpointDistanceM(const detect::Segment3& detected, const detect::Segment3& truth);
// Acute angle between the segments' horizontal directions, degrees in [0, 90];
// NaN when either is degenerate (then nothing matches).
double DirectionDifferenceDeg(const detect::Segment3& a, const detect::Segment3& b);
bool SegmentsMatch(const detect::Segment3& detected, const detect::Segment3& truth, const EvaluateOptions& options);
bool HazardVisible(const GtHazard& hazard, const EvaluateOptions& options);
// Bin index of a true distance, -1 when beyond the last bin (the last bin's upper edge is included).
int DistanceBin(double true_distance_m, const EvaluateOptions& options);
std::string DistanceBinLabel(int bin, const EvaluateOptions& options);   // "0-1"

struct StampedPose {
  double timestamp_s = 0.0;
  core::Rigid3d pose = core::Rigid3d::Identity();   // world_from_cam (any fixed world)
};
// TUM benchmark RPE (evaluate_rpe.py, --fixed_delta, delta in seconds) of one
// estimated trajectory against the truth: for each estimated pose i, j is the
// pose closest in time to t_i + delta (pairs whose j is the last pose are
// skipped, as TUM's script does); each pose is associated with the truth pose
// closest in time, pairs farther than twice the truth's median interval are
// dropped. Appends the translation (m) and rotation (rad) error of each pair.
void AppendRpeErrors(const std::vector<StampedPose>& estimated, const std::vector<StampedPose>& truth,
                     double delta_s, std::vector<double>* trans_m, std::vector<double>* rot_rad);

// Detections built from the truth (the --oracle mode): ground mask, plane,
// visible hazards, nearest corridor obstacle (from `truth`, may be null) and
// the true relative motion from `previous` (when both poses are known).
detect::Detections OracleDetections(const GroundTruthFrame* truth, double timestamp_s,
                                    const std::optional<StampedPose>& previous,
                                    const std::optional<core::Rigid3d>& world_from_cam,
                                    const EvaluateOptions& options);

// A figure as metrics.json writes it: rounded to 1e-9, never "-0".
double RoundFigure(double x);

// metrics.json (contract fields plus the additions documented in docs/metrics.md);
// figures rounded to 1e-9 (RoundFigure).
nlohmann::json MetricsToJson(const Metrics& metrics, const EvaluateOptions& options);
// Writes via a temporary file and rename; throws InputError naming the file.
void WriteMetricsJson(const std::string& path, const Metrics& metrics, const EvaluateOptions& options);

}  // namespace wheelsight::eval
