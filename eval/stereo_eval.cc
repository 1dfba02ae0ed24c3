#include "eval/stereo_eval.h"

#include <cmath>

#include "core/check.h"
#include "core/image_io.h"

namespace wheelsight::eval {
namespace {

bool Known(float truth) { return std::isfinite(truth) && truth > 0.0f; }
bool Matched(float d) { return std::isfinite(d) && d > 0.0f; }

void CheckInputs(const cv::Mat& disparity_px, const cv::Mat& truth_px, const cv::Mat& mask) {
  WS_CHECK(disparity_px.type() == CV_32FC1 && truth_px.type() == CV_32FC1, "disparity and truth must be CV_32F");
  WS_CHECK(disparity_px.size() == truth_px.size(), "disparity and truth sizes differ");
  WS_CHECK(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == truth_px.size()), "mask must be CV_8U of the truth's size");
}

}  // namespace

void to_json(nlohmann::json& j, const StereoScore& score) {
  j = nlohmann::json{{"bad05", score.bad05},         {"bad1", score.bad1},
                     {"bad2", score.bad2},           {"bad2_matched", score.bad2_matched},
                     {"density", score.density},     {"evaluated", score.evaluated},
                     {"matched", score.matched}};
}

double BadFraction(const cv::Mat& disparity_px, const cv::Mat& truth_px, const cv::Mat& mask,
                   double threshold_px, bool matched_only) {
  CheckInputs(disparity_px, truth_px, mask);
  int64_t counted = 0, bad = 0;
  for (int y = 0; y < truth_px.rows; ++y) {
    const float* d = disparity_px.ptr<float>(y);
    const float* t = truth_px.ptr<float>(y);
    const uint8_t* m = mask.empty() ? nullptr : mask.ptr<uint8_t>(y);
    for (int x = 0; x < truth_px.cols; ++x) {
      if ((m && m[x] != 255) || !Known(t[x])) continue;
      const bool matched = Matched(d[x]);
      if (matched_only && !matched) continue;
      ++counted;
      if (!matched || std::abs(static_cast<double>(d[x]) - t[x]) > threshold_px) ++bad;
    }
  }
  return counted == 0 ? 0.0 : static_cast<double>(bad) / counted;
}

StereoScore ScoreDisparity(const cv::Mat& disparity_px, const cv::Mat& truth_px, const cv::Mat& mask) {
  CheckInputs(disparity_px, truth_px, mask);
  int64_t evaluated = 0, matched = 0, bad05 = 0, bad1 = 0, bad2 = 0, bad2_matched = 0;
  for (int y = 0; y < truth_px.rows; ++y) {
    const float* d = disparity_px.ptr<float>(y);
    const float* t = truth_px.ptr<float>(y);
    const uint8_t* m = mask.empty() ? nullptr : mask.ptr<uint8_t>(y);
    for (int x = 0; x < truth_px.cols; ++x) {
      if ((m && m[x] != 255) || !Known(t[x])) continue;
      ++evaluated;
      if (!Matched(d[x])) {
        ++bad05, ++bad1, ++bad2;
        continue;
      }
      ++matched;
      const double error = std::abs(static_cast<double>(d[x]) - t[x]);
      if (error > 0.5) ++bad05;
      if (error > 1.0) ++bad1;
      if (error > 2.0) ++bad2, ++bad2_matched;
    }
  }
  StereoScore score;
  score.evaluated = evaluated;
  score.matched = matched;
  if (evaluated > 0) {
    score.bad05 = static_cast<double>(bad05) / evaluated;
    score.bad1 = static_cast<double>(bad1) / evaluated;
    score.bad2 = static_cast<double>(bad2) / evaluated;
    score.density = static_cast<double>(matched) / evaluated;
  }
  if (matched > 0) score.bad2_matched = static_cast<double>(bad2_matched) / matched;
  return score;
}

cv::Mat ReadDisparityImage(const std::string& path, double scale) {
  if (!std::isfinite(scale) || scale <= 0.0) {
    core::ThrowInputError(path, "disparity scale must be a positive number (got " + std::to_string(scale) + ")");
  }
  // ReadGrayImage: PNG (paletted grey palettes come back as one channel; low
  // bit depths are expanded by libpng), PGM, PFM; colour is refused.
  const cv::Mat raw = core::ReadGrayImage(path);
  cv::Mat disparity;
  if (raw.depth() == CV_8U || raw.depth() == CV_16U || raw.depth() == CV_32F) {
    raw.convertTo(disparity, CV_32F, 1.0 / scale);
  } else {
    core::ThrowInputError(path, "unsupported disparity sample type (need 8/16-bit or float)");
  }
  for (int y = 0; y < disparity.rows; ++y) {
    float* row = disparity.ptr<float>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      if (!std::isfinite(row[x]) || row[x] < 0.0f) row[x] = 0.0f;  // PFM inf = unknown
    }
  }
  return disparity;
}

cv::Mat ReadEvalMask(const std::string& path) {
  const cv::Mat mask = core::ReadGrayImage(path);
  if (mask.type() != CV_8UC1) core::ThrowInputError(path, "a mask must be an 8-bit single-channel image");
  return mask;
}

void RequireSameSize(const cv::Mat& image, const std::string& path, const cv::Size& size,
                     const std::string& reference) {
  if (image.size() != size) {
    core::ThrowInputError(path, "size " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                    " differs from " + reference + " (" + std::to_string(size.width) + "x" +
                                    std::to_string(size.height) + ")");
  }
}

}  // namespace wheelsight::eval
