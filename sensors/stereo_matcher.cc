#include "sensors/stereo_matcher.h"

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "core/options.h"

namespace wheelsight::sensors {
namespace {

cv::Mat ToGray(const cv::Mat& image) {
  WS_CHECK(image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3), "stereo images must be 8-bit grey or BGR");
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

// StereoMatcher output (CV_16S, 1/16 px, invalid < minDisparity*16 ... and
// (min-1)*16) to pixels with 0 = no match.
cv::Mat ToPixels(const cv::Mat& disparity16, bool subpixel) {
  cv::Mat px(disparity16.size(), CV_32F);
  for (int y = 0; y < px.rows; ++y) {
    const int16_t* src = disparity16.ptr<int16_t>(y);
    float* dst = px.ptr<float>(y);
    for (int x = 0; x < px.cols; ++x) {
      float d = src[x] / 16.0f;
      if (!subpixel) d = std::round(d);
      dst[x] = d > 0.0f ? d : 0.0f;
    }
  }
  return px;
}

void CheckGrayPair(const cv::Mat& left, const cv::Mat& right) {
  WS_CHECK(!left.empty() && left.size() == right.size(), "stereo pair sizes differ or are empty");
}

template <typename T>
void SetIfPresent(const nlohmann::json& j, const char* key, const std::string& where, T* value) {
  auto it = j.find(key);
  if (it == j.end()) return;
  try {
    *value = it->get<T>();
  } catch (const nlohmann::json::exception&) {
    core::ThrowInputError(where + "." + key, "wrong type (" + std::string(it->type_name()) + ")");
  }
}

}  // namespace

void StereoMatcherOptions::Validate(const std::string& where) const {
  const auto fail = core::InputErrorAt::Member(where);
  if (matcher != "bm" && matcher != "sgbm") fail("matcher", "must be \"bm\" or \"sgbm\" (got \"" + matcher + "\")");
  if (num_disparities <= 0 || num_disparities % 16 != 0) fail("num_disparities", "must be a positive multiple of 16");
  if (min_disparity_px < 0) fail("min_disparity_px", "must be >= 0");
  if (mask_size % 2 == 0 || mask_size < (matcher == "bm" ? 5 : 1) || mask_size > 255) {
    fail("mask_size", matcher == "bm" ? "must be odd and within 5..255" : "must be odd and within 1..255");
  }
  if (edge_filter != "sobel" && edge_filter != "log") fail("edge_filter", "must be \"sobel\" or \"log\"");
  if (edge_mask % 2 == 0 || edge_mask < 5 || edge_mask > 255) fail("edge_mask", "must be odd and within 5..255 (OpenCV preFilterSize)");
  if (prefilter_cap < 1 || prefilter_cap > 63) fail("prefilter_cap", "must be within 1..63");
  if (!std::isfinite(texture_threshold) || texture_threshold < 0) fail("texture_threshold", "must be >= 0");
  if (uniqueness_ratio_percent < 0 || uniqueness_ratio_percent > 100) fail("uniqueness_ratio_percent", "must be within 0..100");
  if (surface_size_px < 0) fail("surface_size_px", "must be >= 0");
  if (!std::isfinite(surface_difference_px) || surface_difference_px < 0) fail("surface_difference_px", "must be >= 0");
  if (back_forth_max_diff_px < 0) fail("back_forth_max_diff_px", "must be >= 0");
  if (sgbm_p1_factor < 0 || sgbm_p2_factor <= sgbm_p1_factor) fail("sgbm_p2_factor", "must exceed sgbm_p1_factor >= 0");
}

void RegisterOptions(StereoMatcherOptions* o, core::OptionRegistry* r) {
  // Choices in alphabetical order, as the refusal lists them.
  r->AddString("matcher", &o->matcher, {"bm", "sgbm"},
               "bm: Triclops-style block matching (OpenCV StereoBM); sgbm: StereoSGBM with the same validations");
  r->AddInt("min_disparity_px", &o->min_disparity_px, 0, 4096, "px",
            "Smallest disparity searched (Triclops triclopsSetDisparity min; OpenCV minDisparity)");
  r->AddInt("num_disparities", &o->num_disparities, 0, 4096, "px",
            "Disparities searched, a multiple of 16 (OpenCV numDisparities); 0 = enough for range_min_m");
  r->AddInt("mask_size", &o->mask_size, 1, 255, "px",
            "Triclops stereo mask, the correlation window side, odd (OpenCV blockSize, >= 5 for bm); Triclops' "
            "default is 11");
  r->AddBool("edge_correlation", &o->edge_correlation,
             "Triclops edge correlation: correlate a band-passed image (off: brightness-normalised intensity)");
  r->AddString("edge_filter", &o->edge_filter, {"log", "sobel"},
               "Edge prefilter: sobel = OpenCV PREFILTER_XSOBEL; log = NORMALIZED_RESPONSE over edge_mask (a DoG/LoG-like "
               "band pass)");
  r->AddInt("edge_mask", &o->edge_mask, 5, 255, "px",
            "Triclops edge mask: OpenCV preFilterSize of the log prefilter, odd");
  r->AddInt("prefilter_cap", &o->prefilter_cap, 1, 63, "",
            "Clamp of the prefiltered value (OpenCV preFilterCap; 31 = OpenCV's default)");
  r->AddBool("texture_validation", &o->texture_validation,
             "Triclops texture validation: reject windows whose prefiltered response is too flat");
  r->AddDouble("texture_threshold", &o->texture_threshold, 0.0, 63.0, "DN",
               "Texture validation: mean |prefiltered - cap| per window pixel (OpenCV textureThreshold = threshold x "
               "mask_size^2); 4 rejects windows no busier than ~1-2 DN of sensor noise");
  r->AddBool("uniqueness_validation", &o->uniqueness_validation, "Triclops uniqueness validation");
  r->AddInt("uniqueness_ratio_percent", &o->uniqueness_ratio_percent, 0, 100, "%",
            "Uniqueness: the best SAD must beat every other disparity (beyond +-1) by this margin (OpenCV "
            "uniquenessRatio; larger = more rejection, unlike Triclops' threshold)");
  r->AddBool("surface_validation", &o->surface_validation,
             "Triclops surface validation: reject small regions of similar disparity (cv::filterSpeckles)");
  r->AddInt("surface_size_px", &o->surface_size_px, 0, 1 << 24, "px",
            "Surface validation: regions smaller than this are rejected (Triclops' common range 100-500; 200 at "
            "640x480)");
  r->AddDouble("surface_difference_px", &o->surface_difference_px, 0.0, 256.0, "px",
               "Surface validation: neighbours within this disparity difference belong to one region");
  r->AddBool("back_forth_validation", &o->back_forth_validation,
             "Triclops back-forth validation: the right-to-left match must come back to the same pixel (OpenCV "
             "disp12MaxDiff)");
  r->AddInt("back_forth_max_diff_px", &o->back_forth_max_diff_px, 0, 256, "px",
            "Back-forth validation: largest difference accepted (whole pixels)");
  r->AddBool("subpixel", &o->subpixel,
             "Triclops sub-pixel interpolation (StereoBM/SGBM give 1/16 px; off = rounded to whole pixels)");
  r->AddInt("sgbm_p1_factor", &o->sgbm_p1_factor, 0, 1000, "",
            "SGBM smoothness penalty P1 in multiples of channels x mask_size^2 (OpenCV's documented 8)");
  r->AddInt("sgbm_p2_factor", &o->sgbm_p2_factor, 1, 4000, "",
            "SGBM smoothness penalty P2 in multiples of channels x mask_size^2 (OpenCV's documented 32); must exceed "
            "sgbm_p1_factor");
}

void to_json(nlohmann::json& j, const StereoMatcherOptions& o) {
  j = nlohmann::json{{"matcher", o.matcher},
                     {"min_disparity_px", o.min_disparity_px},
                     {"num_disparities", o.num_disparities},
                     {"mask_size", o.mask_size},
                     {"edge_correlation", o.edge_correlation},
                     {"edge_filter", o.edge_filter},
                     {"edge_mask", o.edge_mask},
                     {"prefilter_cap", o.prefilter_cap},
                     {"texture_validation", o.texture_validation},
                     {"texture_threshold", o.texture_threshold},
                     {"uniqueness_validation", o.uniqueness_validation},
                     {"uniqueness_ratio_percent", o.uniqueness_ratio_percent},
                     {"surface_validation", o.surface_validation},
                     {"surface_size_px", o.surface_size_px},
                     {"surface_difference_px", o.surface_difference_px},
                     {"back_forth_validation", o.back_forth_validation},
                     {"back_forth_max_diff_px", o.back_forth_max_diff_px},
                     {"subpixel", o.subpixel},
                     {"sgbm_p1_factor", o.sgbm_p1_factor},
                     {"sgbm_p2_factor", o.sgbm_p2_factor}};
}

void UpdateFromJson(const nlohmann::json& j, const std::string& where, StereoMatcherOptions* o) {
  if (!j.is_object()) core::ThrowInputError(where, "must be a JSON object");
  const nlohmann::json known = *o;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!known.contains(it.key())) core::ThrowInputError(where, "unknown key \"" + it.key() + "\"");
  }
  SetIfPresent(j, "matcher", where, &o->matcher);
  SetIfPresent(j, "min_disparity_px", where, &o->min_disparity_px);
  SetIfPresent(j, "num_disparities", where, &o->num_disparities);
  SetIfPresent(j, "mask_size", where, &o->mask_size);
  SetIfPresent(j, "edge_correlation", where, &o->edge_correlation);
  SetIfPresent(j, "edge_filter", where, &o->edge_filter);
  SetIfPresent(j, "edge_mask", where, &o->edge_mask);
  SetIfPresent(j, "prefilter_cap", where, &o->prefilter_cap);
  SetIfPresent(j, "texture_validation", where, &o->texture_validation);
  SetIfPresent(j, "texture_threshold", where, &o->texture_threshold);
  SetIfPresent(j, "uniqueness_validation", where, &o->uniqueness_validation);
  SetIfPresent(j, "uniqueness_ratio_percent", where, &o->uniqueness_ratio_percent);
  SetIfPresent(j, "surface_validation", where, &o->surface_validation);
  SetIfPresent(j, "surface_size_px", where, &o->surface_size_px);
  SetIfPresent(j, "surface_difference_px", where, &o->surface_difference_px);
  SetIfPresent(j, "back_forth_validation", where, &o->back_forth_validation);
  SetIfPresent(j, "back_forth_max_diff_px", where, &o->back_forth_max_diff_px);
  SetIfPresent(j, "subpixel", where, &o->subpixel);
  SetIfPresent(j, "sgbm_p1_factor", where, &o->sgbm_p1_factor);
  SetIfPresent(j, "sgbm_p2_factor", where, &o->sgbm_p2_factor);
}

cv::Mat MatchStereo(const cv::Mat& left_in, const cv::Mat& right_in, const StereoMatcherOptions& o) {
  CheckGrayPair(left_in, right_in);
  o.Validate("stereo matcher");
  const cv::Mat left = ToGray(left_in), right = ToGray(right_in);
  cv::Mat disparity16;
  if (o.matcher == "bm") {
    cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(o.num_disparities, o.mask_size);
    bm->setMinDisparity(o.min_disparity_px);
    if (o.edge_correlation && o.edge_filter == "sobel") {
      bm->setPreFilterType(cv::StereoBM::PREFILTER_XSOBEL);
    } else {
      bm->setPreFilterType(cv::StereoBM::PREFILTER_NORMALIZED_RESPONSE);
      // Without edge correlation: normalise brightness over a window wider
      // than the stereo mask, leaving intensity correlation within it.
      const int size = o.edge_correlation ? o.edge_mask : std::min(255, 4 * o.mask_size + 1);
      bm->setPreFilterSize(size);
    }
    bm->setPreFilterCap(o.prefilter_cap);
    bm->setTextureThreshold(o.texture_validation
                                ? static_cast<int>(std::lround(o.texture_threshold * o.mask_size * o.mask_size))
                                : 0);
    bm->setUniquenessRatio(o.uniqueness_validation ? o.uniqueness_ratio_percent : 0);
    bm->setSpeckleWindowSize(0);  // surface validation below, with explicit units
    bm->setSpeckleRange(0);
    bm->setDisp12MaxDiff(o.back_forth_validation ? o.back_forth_max_diff_px : -1);
    bm->compute(left, right, disparity16);
  } else {
    const int area = o.mask_size * o.mask_size;
    cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
        o.min_disparity_px, o.num_disparities, o.mask_size, o.sgbm_p1_factor * area, o.sgbm_p2_factor * area,
        o.back_forth_validation ? o.back_forth_max_diff_px : -1, o.prefilter_cap,
        o.uniqueness_validation ? o.uniqueness_ratio_percent : 0, 0, 0, cv::StereoSGBM::MODE_SGBM);
    sgbm->compute(left, right, disparity16);
  }
  if (o.surface_validation && o.surface_size_px > 0) {
    const int invalid = (o.min_disparity_px - 1) * 16;
    cv::filterSpeckles(disparity16, invalid, o.surface_size_px,
                       static_cast<int>(std::lround(o.surface_difference_px * 16.0)));
  }
  return ToPixels(disparity16, o.subpixel);
}

cv::Mat MatchStereoOpenCvBmDefaults(const cv::Mat& left, const cv::Mat& right, int block_size,
                                    int min_disparity_px, int num_disparities) {
  CheckGrayPair(left, right);
  cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(num_disparities, block_size);
  bm->setMinDisparity(min_disparity_px);
  cv::Mat disparity16;
  bm->compute(ToGray(left), ToGray(right), disparity16);
  return ToPixels(disparity16, true);
}

cv::Mat MatchStereoOpenCvSgbm(const cv::Mat& left, const cv::Mat& right, int block_size,
                              int min_disparity_px, int num_disparities) {
  CheckGrayPair(left, right);
  const cv::Mat l = ToGray(left), r = ToGray(right);
  const int area = block_size * block_size;
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(min_disparity_px, num_disparities, block_size, 8 * area,
                                                        32 * area, 1, 63, 10, 100, 2, cv::StereoSGBM::MODE_SGBM);
  cv::Mat disparity16;
  sgbm->compute(l, r, disparity16);
  return ToPixels(disparity16, true);
}

}  // namespace wheelsight::sensors
