// Measurements for validating the Kinect model against the literature and
// real frames: the spread of readings about a plane fitted in image space.
// The same code measures real (fakenect) and simulated frames.
#pragma once

#include <opencv2/core.hpp>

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

// Centred square region of side `size` px.
cv::Rect CentralRoi(const cv::Size& image, int size);

}  // namespace wheelsight::sensors
