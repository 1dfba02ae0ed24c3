// Measurements for validating the Kinect model against the literature and
// real frames: the spread of readings about a plane fitted in image space.
// The same code measures real (fakenect) and simulated frames.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>

#include "core/camera.h"

namespace wheelsight::sensors {

struct PlaneResidual {
  int valid = 0;             // readings in the region
  int inliers = 0;           // kept after outlier rejection
  double rms = 0;            // RMS residual of the inliers (units of the input)
  double mean = 0;           // mean of the inlier values (depth: metres)
  double valid_fraction = 0; // valid / pixels in the region
  // The fitted plane: value = a + b u + c v (raw units, or 1/z in 1/m).
  double a = 0, b = 0, c = 0;
};

// Raw 11-bit disparity (CV_16U, 2047 = none): fits raw = a + b u + c v (a
// plane in space is a plane in (u, v, disparity)) by least squares, rejects
// residuals beyond 4 RMS (sigma clipping, three passes) and refits.
PlaneResidual RawDisparityPlaneResidual(const cv::Mat& raw, const cv::Rect& roi);

// Depth (CV_32F metres, 0 = none): fits 1/z = a + b u + c v (exact for any
// plane) the same way and reports the RMS of z - 1/fit in metres.
PlaneResidual DepthPlaneResidual(const cv::Mat& depth_m, const cv::Rect& roi);

// How far a depth image reads the floor: RANSAC plane (deterministic in
// `seed`) among the points of rows >= min_row whose normal is within ~53 deg
// of the image's down axis, inliers over the whole image below row 150
// within 0.03 + 0.005 z^2 m (the Kinect's quantisation step at z is
// ~z^2 / 348 m), and the depth reached by the floor's readings.
struct FloorRange {
  Eigen::Vector3d normal_in_cam = Eigen::Vector3d::Zero();  // unit, towards the camera
  double height_m = 0;            // camera centre above the floor
  double axis_below_horizon_deg = 0;
  int inliers = 0;
  double depth_p50_m = 0, depth_p99_m = 0, depth_max_m = 0;  // of the floor inliers
  double grazing_deg_at_p99 = 0;  // angle between the ray and the floor at depth_p99_m (approximate)
};
FloorRange MeasureFloorRange(const cv::Mat& depth_m, const core::PinholeCamera& camera, int min_row = 300,
                             uint64_t seed = 1);

// Centred square region of side `size` px.
cv::Rect CentralRoi(const cv::Size& image, int size);

}  // namespace wheelsight::sensors
