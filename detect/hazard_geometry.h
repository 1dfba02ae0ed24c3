// Small geometry shared by the hazard detectors (drop-offs, stairs, doors):
// floor-frame line fits, image-segment sampling, the height noise of a
// depth reading, segment distances.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "detect/detections.h"
#include "detect/line_detector.h"

namespace wheelsight::detect {

// A point on the floor (x, z) with the image column it came from.
struct FloorPoint2 {
  double x = 0.0, z = 0.0;
  int u = 0;
};

// A line fitted to FloorPoint2s: its inliers and their extent along it.
struct FloorLineFit {
  Eigen::Vector2d a = Eigen::Vector2d::Zero(), b = Eigen::Vector2d::Zero();  // (x, z) end points
  std::vector<int> inliers;  // indices into the input
};

// Sequential RANSAC in the floor's (x, z): up to max_lines lines, each with
// at least min_support inliers within inlier_m + inlier_per_m * range of it
// and at least min_length_m long; refined by total least squares. Each
// line's inliers are removed before the next search. Deterministic in seed.
std::vector<FloorLineFit> FitFloorLines(const std::vector<FloorPoint2>& points, double inlier_m,
                                        double inlier_per_m, int min_support, double min_length_m,
                                        int max_lines, int iterations, uint64_t seed);

// Horizontal (x, z) distance from the origin to the nearest point of the segment.
double HorizontalDistanceToSegment(const Segment3& segment);
// ... from the point `from` (its x and z).
double HorizontalDistanceToSegment(const Segment3& segment, const Eigen::Vector3d& from);

// Pixels along a segment every step_px (rounded, inside the image).
std::vector<cv::Point> SamplePixels(const LineSegment2& segment, double step_px, cv::Size size);

// sigma of the height of a depth reading: depth_noise_per_m * z^2 * |up . ray|.
inline double HeightSigma(double depth_noise_per_m, double z, double up_dot_ray) {
  return depth_noise_per_m * z * z * std::abs(up_dot_ray);
}

}  // namespace wheelsight::detect
