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
  // Walkable inclines are no obstacle (the scoring contract: a ramp or floor
  // surface whose normal is within the ramp's slope of up is walkable at any
  // height; a ramp rising 0.02 m above the floor is otherwise an obstacle
  // point, and the whole visible ramp, with the landing it leads to, the
  // nearest obstacle). A flood from the floor (ground pixels and points
  // within min_height_m of it) clears candidate pixels whose local surface
  // is a walkable plane: a least-squares fit h = a x + b z + c (floor frame)
  // over the incline_window_px x incline_window_px grid pixels around it,
  // with an RMS residual of at most incline_max_residual_m +
  // incline_residual_per_m2 z^2 (depth noise grows as z^2), a footprint
  // that is not a line (a wall seen edge-on), and a slope of at most
  // incline_max_slope_deg, plus incline_slope_sigmas standard errors of the
  // fitted slope (far, noisy readings) but never more than
  // incline_max_noisy_slope_deg. The flood crosses no height step larger
  // than incline_max_step_m between neighbouring grid pixels, so a table or
  // box top (level, but above the floor behind it) is never reached, and a
  // riser's face or a box's front stops it. Then regions of the remaining
  // candidates that are islands in the walkable floor at its own height
  // (no taller than incline_island_max_span_m, their border with depth
  // walkable except for incline_island_disagree_fraction of it, their
  // heights within incline_max_step_m of that border's) are cleared too:
  // patches where the far incline's readings fade (docs/detect.md,
  // "Ramps are no obstacle").
  bool incline_test = true;
  double incline_max_slope_deg = 12.0;
  double incline_slope_sigmas = 2.0;
  double incline_max_noisy_slope_deg = 25.0;
  int incline_window_px = 9;
  double incline_max_residual_m = 0.01;
  double incline_residual_per_m2 = 0.001;
  double incline_max_step_m = 0.04;
  double incline_island_disagree_fraction = 0.05;
  double incline_island_max_span_m = 0.15;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, ObstacleOptions* options, core::OptionRegistry* registry);

struct ObstacleResult {
  std::vector<Obstacle> obstacles;
  std::optional<double> nearest_in_corridor_m;
  // ObstacleTracker's additions (DetectObstacles: every obstacle is in view,
  // nearest_in_view_m = nearest_in_corridor_m): the nearest over the
  // obstacles in view, whether the nearest is a remembered one, and the
  // nearest remembered point behind the camera's floor point (-z).
  std::optional<double> nearest_in_view_m;
  bool nearest_remembered = false;
  std::optional<double> nearest_behind_m;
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
  // CV_8U on the region-growing grid: 255 = a candidate obstacle pixel
  // cleared as a walkable incline (ObstacleOptions::incline_test); empty when off.
  cv::Mat walkable_incline;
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
// - blind zone (`blind_zone`): a remembered point that leaves the view
//   (below the image, beside or behind the chair, behind the camera) stays,
//   moved by the ego-motion every frame like the rest of the memory, until
//   its direction is back in view and measured (3x3, as above: the frame
//   decides, and re-remembers it if it is still an obstacle), it is more
//   than `blind_zone_behind_m` behind or `blind_zone_radius_m` away from the
//   camera's floor point, or `blind_zone_max_age_s` passed since it was last
//   measured. Back in view without a measurement it has the in-view rules
//   above (the time counted from its return). Turning on the spot keeps
//   everything within the radius. At most `blind_zone_max_points` points
//   are out of view (the nearest kept); so the memory holds at most that
//   plus two frames' worth of strided obstacle pixels (the in-view memory
//   and this frame's), 2 (W / memory_stride_px) (H / memory_stride_px).
//   Out-of-view points are reported as obstacles ahead (in_view false,
//   grouped into 8-connected blobs of `blind_zone_cluster_m` cells) and in
//   the nearest in the corridor; behind the camera, in nearest_behind_m.
// Without ego-motion (lost, or a source without one) the history and the
// memory are reset: nothing can be moved into this frame.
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
  // Blind zone: remembered points out of view stay (see above).
  bool blind_zone = true;
  // Longest time (s) since a point was last measured; >= memory_max_age_s
  // (checked when blind_zone is on).
  // Generous: turning on the spot and backing out of a tight place take
  // 5-15 s; the ego-motion's drift bounds it (docs/detect.md).
  double blind_zone_max_age_s = 20.0;
  // A point enters the blind zone only after this frame and earlier ones,
  // spanning this long (s; frames at the source's rate, 3 at 30 Hz),
  // measured it where the ego-motion predicted it (the confirmation's
  // tolerance). A stereo mismatch blob keeps its disparity while the chair
  // moves, so its remembered points are never re-measured: once out of view
  // they would stay in the corridor as phantoms (corridor, bumblebee2: 20
  // frames at 0.8 -> 0.03 m without this).
  double blind_zone_min_track_s = 0.1;
  // Dropped when more than this behind the camera's floor point (m): the
  // chair's rear is mount forward_m + ~0.35 m behind it (0.65 m for the
  // suite's chair), so 2.5 m keeps a wall the chair turned away from and
  // reverses towards.
  double blind_zone_behind_m = 2.5;
  // Dropped when farther than this from the camera's floor point (m, horizontal).
  double blind_zone_radius_m = 3.0;
  // Cap on the points out of view; beyond it the farthest go first.
  int blind_zone_max_points = 30000;
  // Out-of-view points are reported as one obstacle per 8-connected blob of
  // cells this size in the floor plane (m): gaps narrower than this are not
  // passable for a wheelchair anyway.
  double blind_zone_cluster_m = 0.10;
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
  // The remembered points as of the last Process, in `floor` (the frame's
  // floor frame); with in_view false only those out of the image then.
  std::vector<Eigen::Vector3d> RememberedPointsInFloor(const FloorFrame& floor, bool out_of_view_only) const;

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
    int age = 0;                 // frames since it was measured
    int unmeasured_in_view = 0;  // frames in view without a measurement since it was measured or out of view
    int64_t source = 0;  // the obstacle it was seen on (one remembered obstacle in view per source)
    bool out_of_view = false;    // out of the image in the last Process (the blind zone)
    int hits = 1;                // frames it was measured at its predicted place (this point's lineage)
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
  // The remembered points in view that the sensor does not measure now and
  // (blind zone) those out of view, capped; in view first, by source.
  std::vector<MemoryPoint> MemoryToKeep(const ObstacleTemporalInput& input, const cv::Mat& measured_depth) const;
  // Appends one obstacle per source of the in-view points of `kept_memory`
  // and one per blob of its out-of-view points to *out, their points counted
  // in *counts; sets out->nearest_behind_m.
  void AddRememberedObstacles(const std::vector<MemoryPoint>& kept_memory, const FloorFrame& floor,
                              const ObstacleOptions& obstacle_options, bool with_contours, ObstacleResult* out,
                              cv::Mat* counts) const;
  // Per cell of memory_stride_px x memory_stride_px depth pixels (CV_32S):
  // the most hits of the remembered points that project into it and whose
  // depth this frame measured there (3x3) within the confirmation
  // tolerance; 0 = none.
  cv::Mat RememberedHits(const ObstacleTemporalInput& input, const cv::Mat& measured_depth) const;
  // Adds the measured, agreeing points of `out`'s obstacles (every memory_stride_px) to the memory,
  // each with 1 + the most hits in the 3x3 cells of `hits` around it.
  void Remember(const ObstacleTemporalInput& input, const cv::Mat& measured_depth, const cv::Mat& hits,
                const ObstacleResult& out, const cv::Mat& disagree);
  // Puts this frame's depth (and candidates, for persistence) first in the history.
  void PushHistory(const ObstacleTemporalInput& input, const cv::Mat& candidates_now);

  ObstacleTemporalOptions options_;
  // The time windows in frames at the current input's rate (set by Process).
  int confirm_history_frames_ = 1, memory_max_age_frames_ = 0, memory_interpolated_max_age_frames_ = 0;
  // Since a point was measured: blind_zone_max_age_s (memory_max_age_s without the blind zone); blind_zone_min_track_s.
  int longest_age_frames_ = 0, blind_zone_min_hits_ = 1;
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
