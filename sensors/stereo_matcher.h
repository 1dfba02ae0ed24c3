// Triclops-style correlation stereo on OpenCV's StereoBM (and StereoSGBM).
//
// Point Grey's Triclops pipeline (the Bumblebee2's host-side matcher) is:
// edge (band-pass) prefilter -> SAD correlation over a square "stereo mask"
// -> sub-pixel interpolation -> texture, uniqueness, surface and back-forth
// validation. StereoBM has exactly these stages; each Triclops option maps to
// one OpenCV parameter (the table is in docs/sensors/bumblebee2.md and next
// to each field below). Nothing here re-implements what OpenCV does.
#pragma once

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::sensors {

struct StereoMatcherOptions {
  // "bm": Triclops-style block matching (StereoBM); "sgbm": StereoSGBM with
  // the same validations (uniqueness, surface, back-forth).
  std::string matcher = "bm";
  // Triclops triclopsSetDisparity(min, max): searched range. OpenCV
  // minDisparity / numDisparities (a multiple of 16; max = min + num - 1).
  int min_disparity_px = 0;
  int num_disparities = 64;
  // Triclops stereo mask (correlation window side, odd). OpenCV blockSize
  // (odd, >= 5 for StereoBM). Triclops' own default is 11.
  int mask_size = 11;
  // Triclops edge correlation (on/off) and edge mask (3..11): correlate a
  // band-passed image. OpenCV preFilterType: XSOBEL (a horizontal derivative)
  // when "sobel", NORMALIZED_RESPONSE (image minus its local mean over
  // preFilterSize = edge_mask, a DoG/LoG-like band pass) when "log".
  // edge_correlation = false: NORMALIZED_RESPONSE over a window wider than
  // the stereo mask, i.e. brightness-normalised intensity correlation.
  bool edge_correlation = true;
  std::string edge_filter = "sobel";
  int edge_mask = 7;
  // OpenCV preFilterCap: clamp of the prefiltered value (1..63; 31 = OpenCV's default).
  int prefilter_cap = 31;
  // Triclops texture validation: reject windows whose prefiltered response is
  // too flat. Here in grey levels of mean |prefiltered - cap| per window pixel;
  // OpenCV textureThreshold = round(texture_threshold * mask_size^2). The
  // default rejects windows no busier than 8-bit sensor noise of ~1-2 DN.
  bool texture_validation = true;
  double texture_threshold = 4.0;
  // Triclops uniqueness validation: the best SAD must beat every other
  // disparity (beyond +-1) by this margin, percent. OpenCV uniquenessRatio.
  // (Triclops' threshold runs the other way: larger = less rejection.)
  bool uniqueness_validation = true;
  int uniqueness_ratio_percent = 15;
  // Triclops surface validation (size, difference): connected regions of
  // similar disparity smaller than size pixels are rejected (Triclops'
  // common range 100-500; 200 at 640x480). OpenCV filterSpeckles
  // (StereoBM speckleWindowSize / speckleRange).
  bool surface_validation = true;
  int surface_size_px = 200;
  double surface_difference_px = 1.0;
  // Triclops back-forth validation: the right-to-left match must come back
  // to the same pixel. OpenCV disp12MaxDiff (integer pixels).
  bool back_forth_validation = true;
  int back_forth_max_diff_px = 1;
  // Triclops sub-pixel interpolation. StereoBM/SGBM always interpolate to
  // 1/16 px; off = disparities rounded to whole pixels.
  bool subpixel = true;
  // SGBM smoothness penalties as multiples of channels * blockSize^2
  // (OpenCV's documented 8 and 32).
  int sgbm_p1_factor = 8;
  int sgbm_p2_factor = 32;

  // Throws core::InputError naming `where`.field for an out-of-range value.
  void Validate(const std::string& where) const;
};

// Registers every member under its flat name, the key of to_json (mask_size,
// num_disparities, ...; core/options.h), with the ranges a sensor accepts by
// name (bumblebee2); Validate keeps the rules beyond a range (odd sizes,
// multiples of 16, sgbm_p2_factor > sgbm_p1_factor). num_disparities 0 is in
// range for a sensor to resolve ("enough for range_min_m"); Validate refuses it.
void RegisterOptions(StereoMatcherOptions* options, core::OptionRegistry* registry);

void to_json(nlohmann::json& j, const StereoMatcherOptions& options);
// Sets every key given (unknown keys refused, naming `where` and the key),
// typed JSON only, no range check: `wheelsight stereo-eval --matcher-options`
// calls Validate after it.
void UpdateFromJson(const nlohmann::json& j, const std::string& where, StereoMatcherOptions* options);

// Left-view disparity in pixels (CV_32F, 0 = no match) of a rectified pair
// (CV_8U grey or BGR, converted to grey). Deterministic.
cv::Mat MatchStereo(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& options);

// The references for stereo-eval: StereoBM with OpenCV's defaults except the
// window and the range; StereoSGBM as OpenCV documents it (P1 = 8 cn w^2,
// P2 = 32 cn w^2, uniquenessRatio 10, speckle 100 / 2 px, disp12MaxDiff 1).
cv::Mat MatchStereoOpenCvBmDefaults(const cv::Mat& left, const cv::Mat& right, int block_size,
                                    int min_disparity_px, int num_disparities);
cv::Mat MatchStereoOpenCvSgbm(const cv::Mat& left, const cv::Mat& right, int block_size,
                              int min_disparity_px, int num_disparities);

}  // namespace wheelsight::sensors
