// Obstacles and the top-down map (seed thesis 4.3.3): ground removal,
// region growing on depth closeness into obstacles with contours, 3D boxes
// and footprints, a metric occupancy grid in the floor frame, the nearest
// obstacle in the drive corridor, and the inverse-perspective top-down view
// (a homography from four ground points). Overhanging parts (a table top)
// are marked at their footprint, which a floor-only approach misses.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "detect/depth_geometry.h"
#include "detect/detections.h"
#include "detect/floor_frame.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

struct ObstacleOptions {
  // Occupancy grid in the floor frame: 2 cm cells, 5 m ahead, 2.5 m to each side.
  double cell_size_m = 0.02;
  double grid_ahead_m = 5.0;
  double grid_half_width_m = 2.5;
  // Obstacle points: above floor + 0.02 m and below 1.5 m (the scoring contract).
  double min_height_m = 0.02;
  double max_height_m = 1.5;
  // The drive corridor: |x| <= 0.40 m, 0 < z <= 5 m (the scoring contract).
  double corridor_half_width_m = 0.40;
  double corridor_ahead_m = 5.0;
  // Region growing runs on every n-th pixel (O(pixels / n^2)).
  int stride_px = 2;
  // Neighbours join a region when their depths differ by less than
  // tolerance_m + tolerance_per_m * z (depth closeness, seed 4.3.3; the
  // relative term follows the Kinect's quantisation step growing with z).
  double region_tolerance_m = 0.04;
  double region_tolerance_per_m = 0.03;
  // Regions smaller than this many grid pixels are noise ("contours with small area are removed").
  int min_region_pixels = 12;
  // Regions smaller than min_region_pixels * (1 + min_region_growth_per_m * d)
  // at their median distance d are noise. 0 keeps the fixed minimum (the Kinect,
  // whose stray blobs shrink with range like real objects). Stereo: mismatch
  // blobs keep their pixel size with range while an object's image shrinks
  // as 1/d^2, so a fixed minimum lets far blobs through.
  double min_region_growth_per_m = 0.0;
  // An obstacle's distance is its k-th nearest point (robust to k-1 stray pixels).
  // In the corridor: the k-th smallest z (ahead along the floor), as the
  // scoring contract's truth; outside: the k-th smallest horizontal distance.
  int nearest_rank = 3;
  // A grid cell is occupied with at least this many points.
  int min_points_per_cell = 1;
  // Image contours of the obstacles (cv::findContours on each region).
  bool contours = true;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, ObstacleOptions* options, core::OptionRegistry* registry);

struct ObstacleResult {
  std::vector<Obstacle> obstacles;
  std::optional<double> nearest_in_corridor_m;
  // Per obstacle (same order): footprint polygon in the floor plane (x, z;
  // convex hull of its points) and image contour (depth-grid pixels).
  std::vector<std::vector<cv::Point2f>> footprints;
  std::vector<std::vector<cv::Point>> contours;
  cv::Mat occupancy;      // CV_8U grid, 255 = occupied; row 0 = farthest, column 0 = leftmost
  cv::Mat obstacle_mask;  // CV_8U on the depth grid, 255 = pixel of a kept obstacle
  // CV_32S on the region-growing grid (every stride_px-th depth pixel): index
  // into `obstacles`, -1 = none.
  cv::Mat labels;
  int stride_px = 1;
};

// `points_in_floor`: CV_32FC3 from ComputeFloorPoints; `ground_mask`: CV_8U, 255 = ground.
ObstacleResult DetectObstacles(const cv::Mat& depth_m, const cv::Mat& points_in_floor,
                               const cv::Mat& ground_mask, const ObstacleOptions& options);

namespace internal {
// DetectObstacles' region growing: 4-connected flood fill over the non-zero
// pixels of `candidate` (CV_8U, continuous), joining neighbours whose depths
// (grid_depth, row-major on the same grid) differ by at most
// tolerance_m + tolerance_per_m * the nearer one. Regions are numbered in
// raster order of their first pixel; *labels (CV_32S) holds each pixel's
// region, -1 = none. Returns each region's pixel count.
std::vector<int> GrowRegions(const cv::Mat& candidate, const std::vector<float>& grid_depth, float tolerance_m,
                             float tolerance_per_m, cv::Mat* labels);
}  // namespace internal

// Temporal consistency of the obstacles across frames, moved by the ego-motion
// (Detections::ego_motion, prev_cam_from_cam):
// - confirmation: a region's points are re-projected into the last
//   depth images of the last `confirm_history_s`; a point agrees with a frame when
//   that frame measured it within the tolerance (3x3 neighbourhood); the
//   point agrees when at least half of the frames that measured its
//   direction agree. A region is kept when at least `confirm_min_fraction`
//   of its checked points agree; a region no earlier frame saw is dropped.
//   On a frame without history (the first one, a source without ego-motion)
//   the regions are reported unconfirmed, or dropped with
//   `confirm_drop_without_history` (stereo: one frame of latency after the
//   ego-motion is lost). Its disagreeing points take no part in its distance.
//   Hysteresis (`confirm_by_memory`): a region the confirmation drops is kept
//   when at least `confirm_min_fraction` of its measured points re-measure
//   remembered (earlier confirmed) obstacle points. Stereo mismatch blobs (wrong matches on far, weakly
//   textured walls, then spread by hole filling) appear and vanish from frame
//   to frame at near-constant disparity, so under motion they disagree with
//   the prediction; a real object agrees.
// - memory: obstacle points of earlier frames stay where the sensor returns
//   no depth now (the Kinect's invalid right band and bottom rows, closer
//   than its minimum range; the stereo pair's left band) while they project
//   inside the image, for at most `memory_max_age_s`. A pixel measured
//   now (3x3) means the sensor sees that direction: the point goes. Where
//   the stereo cleanup only interpolated a depth (ObstacleTemporalInput::
//   measured), the point stays `memory_interpolated_max_age_s`. Only
//   measured points are remembered.
struct ObstacleTemporalOptions {
  bool confirm = true;
  bool confirm_drop_without_history = false;
  // Window of earlier depth images (s; frames of the source's nominal rate, 5 at 30 Hz).
  double confirm_history_s = 0.17;
  double confirm_tolerance_m = 0.03;       // depth agreement: tol_m + tol_per_m2 * z^2
  double confirm_tolerance_per_m2 = 0.01;  // ~Kinect quantisation at 1/8 px (Khoshelham & Elberink 2012)
  // Stereo (disparity_scale = f B > 0): agreement in disparity instead, |d_pred - d| <= tol_px.
  // Measured on clutter (bumblebee2, physical): true obstacle points 0.1 px median, 0.3-0.6 px p90.
  double confirm_tolerance_px = 0.8;
  double confirm_min_fraction = 0.5;
  int confirm_min_points = 8;              // fewer checked points: not decided by that frame
  // Persistence: a point agrees with an earlier frame only where that frame
  // also had an obstacle candidate (3x3; before its own confirmation). Floor
  // noise blobs just above the height band (Kinect quantisation at 3-4 m)
  // measure the right depth but come and go from frame to frame (their effect
  // on the suite: docs/detect.md, "Obstacles: nearest in the drive corridor").
  bool confirm_persistence = true;
  bool memory = true;
  double memory_max_age_s = 1.5;           // a remembered point's longest unseen time
  int memory_stride_px = 4;                // memory keeps every n-th obstacle pixel
  // A remembered point up to this far outside the image still counts as in
  // view: the border pixel sees the same surface (rounding at the border).
  int memory_view_margin_px = 2;
  // Over a pixel whose depth the stereo cleanup interpolated (hole filling:
  // no measurement for or against the point; an untextured table edge between
  // a mismatched table top and the floor) a remembered point stays this long
  // (the confirmation window; the edge goes unmeasured for 1-2 frames in a
  // row while the chair stands 1 m before the table, docs/detect.md).
  double memory_interpolated_max_age_s = 0.17;
  // Hysteresis: a region the confirmation drops stays when its measured points
  // re-measure remembered obstacle points (keeping a confirmed obstacle is
  // easier than confirming a new one). The history is hole-filled depth: on
  // the clutter table's front face (untextured, measured in some frames) it
  // holds the mismatched table top's disparity interpolated down, which
  // outvoted the edge's own measurements.
  bool confirm_by_memory = true;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, ObstacleTemporalOptions* options, core::OptionRegistry* registry);

struct ObstacleTemporalInput {
  cv::Mat depth_m;                          // CV_32F, the depth the obstacle stage used
  cv::Mat points_in_floor;                  // CV_32FC3, the obstacle stage's input
  const RayTable* rays = nullptr;           // of the depth camera
  const FloorFrame* floor = nullptr;        // this frame's floor
  std::optional<core::Rigid3d> prev_cam_from_cam;  // ego-motion since the previous processed frame
  double disparity_scale = 0.0;             // f B for stereo, 0 otherwise
  // CV_8U on the depth grid, 255 = the sensor measured this pixel (stereo:
  // DisparityCleanupResult::measured, before hole filling); empty = every
  // pixel with depth was measured (the Kinect).
  cv::Mat measured;
  double frame_rate_hz = 30.0;              // the source's nominal rate (core::DepthModel)
};

// Keeps the history; one per pipeline. Process() edits the obstacle result
// of the current frame in place (dropped regions, remembered obstacles
// appended with pixels = number of remembered points, nearest, occupancy).
class ObstacleTracker {
 public:
  explicit ObstacleTracker(ObstacleTemporalOptions options = {}) : options_(options) {}
  void Reset();
  void Process(const ObstacleTemporalInput& input, const ObstacleOptions& obstacle_options, ObstacleResult* result);
  int remembered_points() const { return static_cast<int>(memory_.size()); }

 private:
  struct HistoryFrame {
    cv::Mat depth_m;
    // CV_8U, non-zero where the 3x3 neighbourhood has a reading (depth > 0) /
    // an obstacle candidate (the obstacle stage's mask before confirmation,
    // for persistence; empty without).
    cv::Mat valid_near;
    cv::Mat candidates_near;
    core::Rigid3d cam_from_current = core::Rigid3d::Identity();
  };
  struct MemoryPoint {
    Eigen::Vector3f in_cam;
    int age = 0;
    int64_t source = 0;  // the obstacle it was seen on (one remembered obstacle per source)
  };
  // Process's steps.
  // Moves the history and the memory into this frame's camera (resets both without ego-motion).
  void MoveIntoThisFrame(const ObstacleTemporalInput& input);
  // Per label-grid pixel of a region: 0 = no earlier frame saw it, 1 = agrees, 2 = disagrees.
  cv::Mat ConfirmationVerdicts(const ObstacleTemporalInput& input, const cv::Mat& labels, int stride_px) const;
  // Clears keep[i] for the regions the history does not confirm; marks their disagreeing points.
  void Confirm(const ObstacleTemporalInput& input, const ObstacleResult& result, std::vector<char>* keep,
               cv::Mat* disagree) const;
  // The remembered points' depth on the camera's grid (nearest, each spread over its stride), 0 = none.
  cv::Mat RememberedDepth(const core::PinholeCamera& camera) const;
  // Sets keep[i] again for dropped regions that re-measure the memory; clears those points' disagreement.
  void KeepByMemory(const ObstacleTemporalInput& input, const cv::Mat& measured_depth, const ObstacleResult& result,
                    std::vector<char>* keep, cv::Mat* disagree) const;
  // The remembered points in view that the sensor does not measure now, ordered by source.
  std::vector<MemoryPoint> MemoryToKeep(const ObstacleTemporalInput& input, const cv::Mat& measured_depth) const;
  // Appends one obstacle per source of `kept_memory` to *out, its points counted in *counts.
  static void AddRememberedObstacles(const std::vector<MemoryPoint>& kept_memory, const FloorFrame& floor,
                                     const ObstacleOptions& obstacle_options, bool with_contours, ObstacleResult* out,
                                     cv::Mat* counts);
  // Adds the measured, agreeing points of `out`'s obstacles (every memory_stride_px) to the memory.
  void Remember(const ObstacleTemporalInput& input, const cv::Mat& measured_depth, const ObstacleResult& out,
                const cv::Mat& disagree);
  // Puts this frame's depth (and candidates, for persistence) first in the history.
  void PushHistory(const ObstacleTemporalInput& input, const cv::Mat& candidates_now);

  ObstacleTemporalOptions options_;
  // The time windows in frames at the current input's rate (set by Process).
  int confirm_history_frames_ = 1, memory_max_age_frames_ = 0, memory_interpolated_max_age_frames_ = 0;
  std::vector<HistoryFrame> history_;  // most recent first
  std::vector<MemoryPoint> memory_;
  int64_t next_source_ = 0;
};

struct TopDownOptions {
  // Map extent and resolution (one map pixel per cell, like the occupancy grid).
  double cell_size_m = 0.02;
  double ahead_m = 5.0;
  double half_width_m = 2.5;
  // The four ground points of the homography: x = +-homography_half_width_m at
  // z = homography_near_m and homography_far_m (seed 4.3.3 steps 1-4).
  double homography_half_width_m = 1.0;
  double homography_near_m = 1.0;
  double homography_far_m = 3.0;
  // Overlays: occupied cells in red, the drive corridor outline in yellow.
  bool draw_occupancy = true;
  bool draw_corridor = true;
  double corridor_half_width_m = 0.40;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, TopDownOptions* options, core::OptionRegistry* registry);

// The homography mapping image pixels (of `image_camera`, whose pose is
// image_cam_from_depth_cam relative to the depth camera) to top-down map pixels.
cv::Matx33d TopDownHomography(const FloorFrame& floor, const core::PinholeCamera& image_camera,
                              const core::Rigid3d& image_cam_from_depth_cam, const TopDownOptions& options);

// Inverse-perspective top-down view of `image` (CV_8UC3 or CV_8U; every pixel
// assumed on the floor, so anything above it appears stretched) with the
// occupancy grid drawn over it. Row 0 = farthest, like the occupancy grid.
cv::Mat RenderTopDown(const cv::Mat& image, const core::PinholeCamera& image_camera,
                      const core::Rigid3d& image_cam_from_depth_cam, const FloorFrame& floor,
                      const cv::Mat& occupancy, const TopDownOptions& options);

}  // namespace wheelsight::detect
