// Pass 1 of the Kinect's depth-to-RGB registration for an RGB camera without
// distortion, one depth row: each pixel's target RGB cell (-1: none) and its
// z in the RGB camera as float bits. A scalar reference (Eigen, as
// KinectV1Sensor::RegisterDepth had it inline) and an AVX2 path (four pixels
// in double lanes, the same IEEE operations in the same order, no FMA)
// chosen at run time; tests compare them bit for bit on real frames.
#pragma once

#include <cstdint>

#include <Eigen/Core>

namespace wheelsight::sensors {

struct RegisterRowParams {
  Eigen::Matrix3d rotation;     // color_from_depth
  Eigen::Vector3d translation;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;    // RGB image
};

// d: w depths (m, > 0 = reading); ray_xy: (x, y) of each pixel's ray (x, y, 1).
// Writes cell[0..w) and bits[u] where cell[u] >= 0; *lo / *hi: the smallest
// and largest RGB row reached (height / -1 when none).
void RegisterRow(const RegisterRowParams& params, const float* d, const float* ray_xy, int w, int32_t* cell,
                 uint32_t* bits, int* lo, int* hi, bool use_avx2);

}  // namespace wheelsight::sensors
