// std::lround for non-negative arguments without the library call or a
// branch on the (random) fraction: x + 0.5 truncated, corrected where the
// sum rounded up to the next integer (x just below k - 0.5; k - x is exact
// there). Shared by the Kinect model's scalar paths (kinect_v1.cc and the
// per-row kernels), whose SIMD paths reproduce it lane by lane.
#pragma once

namespace wheelsight::sensors {

// 0 <= x < 2^22.
inline int RoundNonNegative(float x) {
  const int i = static_cast<int>(x + 0.5f);
  return i - static_cast<int>(static_cast<float>(i) - x > 0.5f);
}

// 0 <= x < 2^30.
inline int RoundNonNegative(double x) {
  const int i = static_cast<int>(x + 0.5);
  return i - static_cast<int>(static_cast<double>(i) - x > 0.5);
}

}  // namespace wheelsight::sensors
