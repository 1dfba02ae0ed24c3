// Line quality against exact truth (docs/hazards.md): the true boundary
// image of a frame from its ground truth (depth, normal and class
// discontinuities, on the depth grid), and for a set of detected image segments
//   precision = share of the detected segment length within tolerance_px of a
//               true boundary pixel,
//   recall    = share of true boundary pixels within tolerance_px of a
//               detected segment.
// Normals come from the exact depth through the camera (cross product of the
// neighbouring 3D points). Also the sequence-level measurement used for the
// table in docs/hazards.md: both line detectors on every n-th frame.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "detect/line_detector.h"
#include "eval/ground_truth_reader.h"

namespace wheelsight::eval {

struct TrueBoundaryOptions {
  // Depth discontinuity between 4-neighbours: |dz| > depth_jump_m + depth_jump_per_m * z.
  double depth_jump_m = 0.05;
  double depth_jump_per_m = 0.03;
  // Normal discontinuity: normals (from neighbours normal_probe_px away) differ by more than this.
  double normal_angle_deg = 30.0;
  int normal_probe_px = 2;
  // Class-id changes between 4-neighbours.
  bool class_changes = true;
  bool Check(std::string* why) const;
};

// CV_8U, 255 = true boundary pixel. `truth.depth_m` (0 = nothing hit) and,
// when class_changes, `truth.class_id` must be on `camera`'s grid.
cv::Mat TrueBoundaryImage(const GroundTruthFrame& truth, const core::PinholeCamera& camera,
                          const TrueBoundaryOptions& options);

struct LineQuality {
  double detected_length_px = 0.0;
  double matched_length_px = 0.0;    // within tolerance of the boundary
  int64_t boundary_px = 0;
  int64_t recalled_px = 0;           // boundary pixels within tolerance of a segment
  int segments = 0;
  double Precision() const { return detected_length_px > 0 ? matched_length_px / detected_length_px : 0.0; }
  double Recall() const { return boundary_px > 0 ? static_cast<double>(recalled_px) / boundary_px : 0.0; }
  void Add(const LineQuality& other);
};

// Contract: precision within 2 px.
LineQuality ScoreLines(const std::vector<detect::LineSegment2>& segments, const cv::Mat& boundary,
                       double tolerance_px = 2.0);

struct LineQualityRunOptions {
  int stride = 10;                   // every n-th frame of the sequence
  double tolerance_px = 2.0;
  TrueBoundaryOptions boundary;
  detect::RidgeLineOptions ridge;
  detect::CannyLineOptions canny;
};

struct LineQualityRun {
  std::string sequence, sensor;
  int frames = 0;
  LineQuality ridge, canny;
};

// Both detectors on the colour image on the depth grid (stereo: the left
// image; Kinect: the colour resampled through the depth) of every stride-th
// frame with truth. Throws core::InputError naming the sequence when it has no truth.
LineQualityRun MeasureLineQuality(const std::string& sequence_dir, const LineQualityRunOptions& options);

}  // namespace wheelsight::eval
