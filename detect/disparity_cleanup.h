// Disparity cleanup for stereo (and any sparse depth), seed thesis 4.2.1:
// removal of small connected regions of similar disparity (noise reduction),
// linear hole filling along the row or the column whose pair of known
// disparities differs less (no filling between a known value and the image
// border), then an 11x11 median. Each step is switchable.
#pragma once

#include <opencv2/core.hpp>
#include <string>

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

struct DisparityCleanupOptions {
  // Small-region removal: 4-connected regions whose neighbours differ by at
  // most region_max_step_px; regions under min_region_px pixels are cleared.
  bool remove_small_regions = true;
  double region_max_step_px = 1.0;
  int min_region_px = 200;
  // Linear interpolation of holes between two known disparities (seed Fig. 4.3).
  bool fill_holes = true;
  // Longest hole filled (px); 0 = no limit (the seed's behaviour).
  int max_hole_px = 0;
  // Median over the valid pixels of a (median_size x median_size) window (seed: 11).
  bool median = true;
  int median_size = 11;
  // Disparities are quantised to 1/median_quantum_px for the histogram median.
  int median_quantum_per_px = 16;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, DisparityCleanupOptions* options, core::OptionRegistry* registry);

struct DisparityCleanupResult {
  cv::Mat disparity_px;   // CV_32F, 0 = no disparity
  // CV_8U, 255 = a disparity the matcher measured that survived the
  // small-region removal (before hole filling and the median): where the
  // sensor saw something. Filled pixels are interpolated, not measured.
  cv::Mat measured;
  int removed_px = 0;     // cleared by the small-region removal
  int filled_px = 0;      // filled by interpolation
  int filled_horizontal_px = 0;
};

DisparityCleanupResult CleanDisparity(const cv::Mat& disparity_px, const DisparityCleanupOptions& options);

// The steps on their own (CV_32F in, CV_32F out; 0 = no disparity).
int RemoveSmallRegions(cv::Mat* disparity_px, double max_step_px, int min_region_px);
int FillHolesLinear(cv::Mat* disparity_px, int max_hole_px, int* horizontal = nullptr);
// The nearest valid pixel (disparity > 0) before and after each pixel along
// its row (left, right: a column) and its column (up, down: a row); -1 = none
// up to the border. The pairs FillHolesLinear interpolates between.
struct ValidNeighbours {
  cv::Mat left, right, up, down;  // CV_32S, the disparity's size
};
ValidNeighbours FindValidNeighbours(const cv::Mat& disparity_px);
cv::Mat MedianOfValid(const cv::Mat& disparity_px, int size, int quantum_per_px);

// z = f B / d (eq. 4.1); 0 where d <= 0.
cv::Mat DepthFromDisparity(const cv::Mat& disparity_px, double fx, double baseline_m);

}  // namespace wheelsight::detect
