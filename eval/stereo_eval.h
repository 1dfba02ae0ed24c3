// Scoring a disparity map against ground truth, Middlebury v2 style.
//
// A pixel is evaluated when the mask says so (255) and its true disparity is
// known (> 0 and finite). It is "bad at t" when it has no match (disparity
// <= 0 or non-finite) or |d - d_true| > t pixels (strictly greater, the rule
// of the Middlebury v2 table: with it alg117's published bad-1.0 figures are
// reproduced exactly, see tests/eval/stereo_eval_test.cc).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>

namespace wheelsight::eval {

struct StereoScore {
  double bad05 = 0.0;         // fraction of evaluated pixels off by > 0.5 px (missing = bad)
  double bad1 = 0.0;          // ... > 1 px
  double bad2 = 0.0;          // ... > 2 px
  double bad2_matched = 0.0;  // fraction of evaluated *matched* pixels off by > 2 px
  double density = 0.0;       // matched / evaluated
  int64_t evaluated = 0;      // pixels in the mask with known truth
  int64_t matched = 0;        // of those, with a disparity
};

void to_json(nlohmann::json& j, const StereoScore& score);

// Fraction of evaluated pixels off by more than `threshold_px`; with
// `matched_only` the unmatched pixels are left out instead of counted bad.
double BadFraction(const cv::Mat& disparity_px, const cv::Mat& truth_px, const cv::Mat& mask,
                   double threshold_px, bool matched_only);

// All figures at once. disparity_px and truth_px: CV_32F pixels (0 = none /
// unknown); mask: CV_8U, 255 = evaluate, or empty = every pixel. Sizes must
// agree (programmer contract; check user files with RequireSameSize first).
StereoScore ScoreDisparity(const cv::Mat& disparity_px, const cv::Mat& truth_px, const cv::Mat& mask);

// Reads a disparity image as CV_32F pixels, 0 = unknown/none: 8/16-bit PNG
// (paletted and low bit depth too), PGM, divided by `scale` (units per pixel,
// e.g. 16 for Tsukuba); PFM values are pixels already and are multiplied by
// 1/scale as well (pass 1); inf/NaN become 0. Colour images are refused.
// Throws core::InputError naming the file.
cv::Mat ReadDisparityImage(const std::string& path, double scale);

// Reads an evaluation mask (single channel 8-bit; 255 = evaluate, any other
// value = skip). Throws core::InputError naming the file.
cv::Mat ReadEvalMask(const std::string& path);

// Throws core::InputError "<path>: size WxH differs from <reference> (WxH)".
void RequireSameSize(const cv::Mat& image, const std::string& path, const cv::Size& size,
                     const std::string& reference);

}  // namespace wheelsight::eval
