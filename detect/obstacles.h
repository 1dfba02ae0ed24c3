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
#include "detect/detections.h"
#include "detect/floor_frame.h"

namespace wheelsight::detect {

struct ObstacleOptions {
  // Occupancy grid in the floor frame: 2 cm cells, 5 m ahead, 2.5 m to each side (issue 6).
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
  // An obstacle's distance is its k-th nearest point (robust to k-1 stray pixels).
  int nearest_rank = 3;
  // A grid cell is occupied with at least this many points.
  int min_points_per_cell = 1;
  // Image contours of the obstacles (cv::findContours on each region).
  bool contours = true;
  bool Check(std::string* why) const;
};

struct ObstacleResult {
  std::vector<Obstacle> obstacles;
  std::optional<double> nearest_in_corridor_m;
  // Per obstacle (same order): footprint polygon in the floor plane (x, z;
  // convex hull of its points) and image contour (depth-grid pixels).
  std::vector<std::vector<cv::Point2f>> footprints;
  std::vector<std::vector<cv::Point>> contours;
  cv::Mat occupancy;      // CV_8U grid, 255 = occupied; row 0 = farthest, column 0 = leftmost
  cv::Mat obstacle_mask;  // CV_8U on the depth grid, 255 = pixel of a kept obstacle
};

// `points_in_floor`: CV_32FC3 from ComputeFloorPoints; `ground_mask`: CV_8U, 255 = ground.
ObstacleResult DetectObstacles(const cv::Mat& depth_m, const cv::Mat& points_in_floor,
                               const cv::Mat& ground_mask, const ObstacleOptions& options);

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
