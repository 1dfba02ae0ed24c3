// Stairs going up (seed thesis 4.2.8, 5.4.7, 5.6.3).
//  - "lines": the seed's parallel-line algorithm on the ridge line
//    detector's segments: nearly horizontal segments, those with a large
//    depth change across them removed, those on the floor but not at its
//    edge removed (floor texture), starting lines at the edge of the ground;
//    then bottom to top with its three constraints, using the seed's own
//    suggested fix: each segment's endpoints are compared with the ADJACENT
//    accepted segment's, not only the starting line's.
//  - "geometric" (neither had it): surface normals on the floor-frame
//    points; horizontal non-floor surfaces form height levels (a histogram),
//    stairs are a chain of levels k * rise with rise in [min_rise_m,
//    max_rise_m], each tread lying beyond the previous one, with risers
//    (vertical surfaces) below them; the first riser's bottom line (RANSAC in
//    the floor's x, z) is the reported segment. Count, rise (least squares of
//    the levels), run (riser-to-riser offsets, else tread-to-tread).
// Default: geometric required, lines optional (the seed's lines alone gave
// > 30% false positives); StairsMethod selects either alone.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "detect/depth_geometry.h"
#include "detect/detections.h"
#include "detect/floor_frame.h"
#include "detect/hazard_geometry.h"
#include "detect/line_detector.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

enum class StairsMethod { kGeometric, kLines, kBoth };
const char* ToString(StairsMethod method);
StairsMethod StairsMethodFromString(const std::string& name, const std::string& where);

struct GeometricStairsOptions {
  // Normals from neighbours probe_px away, on every stride_px-th pixel.
  int stride_px = 2;
  int probe_px = 3;
  // Neighbours farther apart than max_neighbour_gap_m + neighbour_gap_per_m *
  // depth (3D) are across an edge: no normal. The depth term keeps treads
  // seen at grazing incidence far away (probe_px pixels span ~0.2 m of a
  // tread at 4 m from 0.9 m high).
  double max_neighbour_gap_m = 0.12;
  double neighbour_gap_per_m = 0.04;
  // Horizontal: normal within this of up; vertical: within this of level.
  double horizontal_max_tilt_deg = 12.0;
  double vertical_max_tilt_deg = 20.0;
  // Rise of a step: 0.10-0.22 m, about the span of building codes.
  double min_rise_m = 0.10;
  double max_rise_m = 0.22;
  // Level k must sit within this of k * rise.
  double level_tolerance_m = 0.035;
  // Histogram of tread heights: bin width and the samples a level needs.
  double level_bin_m = 0.01;
  int min_level_samples = 25;
  // Two steps at least (one step up is a curb, an obstacle): two treads or
  // two risers (each riser_tops k * rise, offset by a run from the last).
  int min_levels = 2;
  // Each tread's median offset beyond the first riser grows by at least this.
  double min_run_m = 0.12;
  double max_run_m = 0.60;
  // Riser line fit (floor x, z) of the vertical samples in the band from
  // 0.02 m to min_rise_m - 0.02 m (every first riser covers it): up to
  // max_riser_candidates lines, each tried in turn; a riser faces the camera
  // (its normal within max_riser_view_angle_deg of the line of sight: side
  // walls are seen at grazing incidence).
  double riser_inlier_m = 0.04;
  int min_riser_support = 15;
  double min_riser_length_m = 0.30;
  int max_riser_candidates = 3;
  int max_riser_points = 800;
  double max_riser_view_angle_deg = 65.0;
  // Samples of riser k: vertical samples whose normal is within this of the
  // riser line's normal (Kinect normals from probe_px = 3 at 3.4 m scatter
  // by ~40 deg; side walls at the riser's ends are at 90 deg).
  double riser_facing_max_deg = 60.0;
  // A riser ends at its top (a tread follows): vertical samples at its offset
  // up to 0.3 m above the largest rise may number at most this share of its own.
  double max_riser_overrun_fraction = 0.25;
  int ransac_iterations = 150;
  uint64_t seed = 11;
  // Only this close (horizontal) and this high.
  double max_distance_m = 6.0;
  double max_height_m = 1.6;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, GeometricStairsOptions* options, core::OptionRegistry* registry);

struct LineStairsOptions {
  double max_slope_deg = 15.0;
  // Bands above/below a segment (rows) for its depth and ground tests.
  int band_px = 6;
  int offset_px = 3;
  // "Large change in depth around them": removed when above - below exceeds this.
  double max_depth_jump_m = 0.45;
  // On the floor: share of ground pixels above and below; at the ground's
  // edge: ground below, not above.
  double ground_fraction = 0.6;
  // Adjacent segments: endpoints within max(endpoint_tolerance_px,
  // endpoint_tolerance_fraction * length) of the adjacent one's, vertical
  // gap at most max_vertical_gap_px, depth increasing by >= min_depth_step_m.
  double endpoint_tolerance_px = 25.0;
  double endpoint_tolerance_fraction = 0.25;
  double max_vertical_gap_px = 70.0;
  double min_depth_step_m = 0.05;
  // Lines in a staircase, the starting line included.
  int min_lines = 3;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, LineStairsOptions* options, core::OptionRegistry* registry);

struct StairsOptions {
  StairsMethod method = StairsMethod::kGeometric;
  GeometricStairsOptions geometric;
  LineStairsOptions lines;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, StairsOptions* options, core::OptionRegistry* registry);

struct StairsInput {
  cv::Mat depth_m;
  cv::Mat points_in_floor;     // CV_32FC3, NaN = none
  cv::Mat ground_mask;         // CV_8U
  const FloorFrame* floor = nullptr;
  std::vector<LineSegment2> ridge_lines;
};

struct StairsResult {
  std::vector<StairsUp> stairs;
  std::vector<StairsUp> geometric, lines;       // each method's candidates
  std::vector<double> levels_m;                 // tread levels found (geometric)
  std::vector<std::vector<LineSegment2>> line_groups;  // the lines method's accepted groups
};

StairsResult DetectStairsUp(const StairsInput& input, const StairsOptions& options);

namespace internal {
// The geometric method's tread levels: the longest chain L_1, L_2, ... of
// `levels` with L_1 in [min_rise_m, max_rise_m] and each next L_k the last
// level within level_tolerance_m of k * rise, rise refitted through the
// origin (least squares) after each level; the first of equally long chains.
std::vector<double> LongestLevelChain(const std::vector<double>& levels, const GeometricStairsOptions& options);
}  // namespace internal

}  // namespace wheelsight::detect
