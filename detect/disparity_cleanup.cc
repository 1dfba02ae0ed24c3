#include "detect/disparity_cleanup.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/check.h"
#include "core/options.h"

namespace wheelsight::detect {

bool DisparityCleanupOptions::Check(std::string* why) const {
  if (!(region_max_step_px > 0.0)) return core::Fail(why, "disparity_cleanup.region_max_step_px must be > 0");
  if (min_region_px < 1) return core::Fail(why, "disparity_cleanup.min_region_px must be >= 1");
  if (max_hole_px < 0) return core::Fail(why, "disparity_cleanup.max_hole_px must be >= 0");
  if (median_size < 1 || median_size % 2 == 0 || median_size > 63)
    return core::Fail(why, "disparity_cleanup.median_size must be odd, 1..63");
  if (median_quantum_per_px < 1 || median_quantum_per_px > 64)
    return core::Fail(why, "disparity_cleanup.median_quantum_per_px must be in 1..64");
  return true;
}

int RemoveSmallRegions(cv::Mat* disparity, double max_step_px, int min_region_px) {
  WS_CHECK(disparity->type() == CV_32F, "disparity must be CV_32F");
  const int w = disparity->cols, h = disparity->rows;
  std::vector<int> label(static_cast<size_t>(w) * h, -1);
  std::vector<int> members, stack;
  const float* d = disparity->ptr<float>(0);
  WS_CHECK(disparity->isContinuous(), "disparity must be continuous");
  float* out = disparity->ptr<float>(0);
  int removed = 0, next = 0;
  const float step = static_cast<float>(max_step_px);
  for (int start = 0; start < w * h; ++start) {
    if (!(d[start] > 0.0f) || label[start] >= 0) continue;
    members.clear();
    stack.assign(1, start);
    label[start] = next;
    while (!stack.empty()) {
      const int a = stack.back();
      stack.pop_back();
      members.push_back(a);
      const int x = a % w, y = a / w;
      const int neighbours[4] = {x > 0 ? a - 1 : -1, x + 1 < w ? a + 1 : -1, y > 0 ? a - w : -1,
                                 y + 1 < h ? a + w : -1};
      for (int b : neighbours) {
        if (b < 0 || label[b] >= 0 || !(d[b] > 0.0f) || std::abs(d[a] - d[b]) > step) continue;
        label[b] = next;
        stack.push_back(b);
      }
    }
    ++next;
    if (static_cast<int>(members.size()) < min_region_px) {
      for (int m : members) out[m] = 0.0f;
      removed += static_cast<int>(members.size());
    }
  }
  return removed;
}

ValidNeighbours FindValidNeighbours(const cv::Mat& src) {
  WS_CHECK(src.type() == CV_32F, "disparity must be CV_32F");
  const int w = src.cols, h = src.rows;
  cv::Mat left(h, w, CV_32S), right(h, w, CV_32S), up(h, w, CV_32S), down(h, w, CV_32S);
  for (int y = 0; y < h; ++y) {
    const float* s = src.ptr<float>(y);
    int* l = left.ptr<int>(y);
    int* r = right.ptr<int>(y);
    int last = -1;
    for (int x = 0; x < w; ++x) { l[x] = last; if (s[x] > 0.0f) last = x; }
    last = -1;
    for (int x = w - 1; x >= 0; --x) { r[x] = last; if (s[x] > 0.0f) last = x; }
  }
  for (int x = 0; x < w; ++x) {
    int last = -1;
    for (int y = 0; y < h; ++y) { up.at<int>(y, x) = last; if (src.at<float>(y, x) > 0.0f) last = y; }
    last = -1;
    for (int y = h - 1; y >= 0; --y) { down.at<int>(y, x) = last; if (src.at<float>(y, x) > 0.0f) last = y; }
  }
  return {left, right, up, down};
}

int FillHolesLinear(cv::Mat* disparity, int max_hole_px, int* horizontal) {
  WS_CHECK(disparity->type() == CV_32F, "disparity must be CV_32F");
  const int w = disparity->cols, h = disparity->rows;
  const cv::Mat src = disparity->clone();
  const ValidNeighbours n = FindValidNeighbours(src);
  int filled = 0, filled_h = 0;
  for (int y = 0; y < h; ++y) {
    const float* s = src.ptr<float>(y);
    float* o = disparity->ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      if (s[x] > 0.0f) continue;
      const int a = n.left.at<int>(y, x), b = n.right.at<int>(y, x);
      const int c = n.up.at<int>(y, x), d = n.down.at<int>(y, x);
      const bool row_ok = a >= 0 && b >= 0 && (max_hole_px == 0 || b - a - 1 <= max_hole_px);
      const bool col_ok = c >= 0 && d >= 0 && (max_hole_px == 0 || d - c - 1 <= max_hole_px);
      if (!row_ok && !col_ok) continue;
      const float da = row_ok ? s[a] : 0.0f, db = row_ok ? s[b] : 0.0f;
      const float dc = col_ok ? src.at<float>(c, x) : 0.0f, dd = col_ok ? src.at<float>(d, x) : 0.0f;
      // The pair with the smaller difference (|dA - dB| < |dC - dD|: horizontal).
      const bool use_row = row_ok && (!col_ok || std::abs(da - db) < std::abs(dc - dd));
      if (use_row) {
        const float t = static_cast<float>(x - a) / (b - a);
        o[x] = da + t * (db - da);
        ++filled_h;
      } else {
        const float t = static_cast<float>(y - c) / (d - c);
        o[x] = dc + t * (dd - dc);
      }
      ++filled;
    }
  }
  if (horizontal) *horizontal = filled_h;
  return filled;
}

cv::Mat MedianOfValid(const cv::Mat& disparity, int size, int quantum) {
  WS_CHECK(disparity.type() == CV_32F, "disparity must be CV_32F");
  const int w = disparity.cols, h = disparity.rows, r = size / 2;
  double max_d = 0.0;
  cv::minMaxLoc(disparity, nullptr, &max_d);
  const int levels = static_cast<int>(std::ceil(max_d * quantum)) + 2;
  // Quantised disparities, 0 = invalid (not counted).
  cv::Mat q(h, w, CV_32S);
  for (int y = 0; y < h; ++y) {
    const float* d = disparity.ptr<float>(y);
    int* o = q.ptr<int>(y);
    for (int x = 0; x < w; ++x) o[x] = d[x] > 0.0f ? std::max(1, static_cast<int>(std::lround(d[x] * quantum))) : 0;
  }
  cv::Mat out = cv::Mat::zeros(h, w, CV_32F);
  // Huang's sliding-histogram median per row; rows run in parallel.
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& range) {
    std::vector<int> hist(levels, 0);
    for (int y = range.start; y < range.end; ++y) {
      std::fill(hist.begin(), hist.end(), 0);
      const int y0 = std::max(0, y - r), y1 = std::min(h - 1, y + r);
      int count = 0;
      int median = 0, below = 0;  // below = number of counted values < median
      auto add_column = [&](int x, int sign) {
        for (int yy = y0; yy <= y1; ++yy) {
          const int value = q.at<int>(yy, x);
          if (value > 0) {
            hist[value] += sign;
            count += sign;
            if (value < median) below += sign;
          }
        }
      };
      for (int x = 0; x <= std::min(w - 1, r); ++x) add_column(x, +1);
      float* o = out.ptr<float>(y);
      const float* src = disparity.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        if (x > 0) {
          if (x + r < w) add_column(x + r, +1);
          if (x - r - 1 >= 0) add_column(x - r - 1, -1);
        }
        if (count == 0) {
          o[x] = 0.0f;
          continue;
        }
        // Move the median to the lower median of the window (Huang 1979).
        const int half = (count - 1) / 2;
        while (below > half) {
          --median;
          below -= hist[median];
        }
        while (below + hist[median] <= half) {
          below += hist[median];
          ++median;
        }
        // Only pixels with a disparity get one (the median does not invent data).
        o[x] = src[x] > 0.0f ? static_cast<float>(median) / quantum : 0.0f;
      }
    }
  });
  return out;
}

DisparityCleanupResult CleanDisparity(const cv::Mat& disparity_px, const DisparityCleanupOptions& o) {
  WS_CHECK(disparity_px.type() == CV_32F, "disparity must be CV_32F");
  DisparityCleanupResult result;
  cv::Mat d = disparity_px.clone();
  if (o.remove_small_regions) result.removed_px = RemoveSmallRegions(&d, o.region_max_step_px, o.min_region_px);
  result.measured = d > 0.0f;
  if (o.fill_holes) result.filled_px = FillHolesLinear(&d, o.max_hole_px, &result.filled_horizontal_px);
  if (o.median && o.median_size > 1) d = MedianOfValid(d, o.median_size, o.median_quantum_per_px);
  result.disparity_px = d;
  return result;
}

cv::Mat DepthFromDisparity(const cv::Mat& disparity_px, double fx, double baseline_m) {
  WS_CHECK(disparity_px.type() == CV_32F, "disparity must be CV_32F");
  cv::Mat depth = cv::Mat::zeros(disparity_px.size(), CV_32F);
  const float fb = static_cast<float>(fx * baseline_m);
  for (int y = 0; y < disparity_px.rows; ++y) {
    const float* d = disparity_px.ptr<float>(y);
    float* z = depth.ptr<float>(y);
    for (int x = 0; x < disparity_px.cols; ++x) z[x] = d[x] > 0.0f ? fb / d[x] : 0.0f;
  }
  return depth;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, DisparityCleanupOptions* o, core::OptionRegistry* r) {
  r->AddBool(prefix + "remove_small_regions", &o->remove_small_regions,
             "Clear small connected regions of similar disparity (stereo mismatch specks) before hole filling (seed "
             "thesis 4.2.1)");
  r->AddDouble(prefix + "region_max_step_px", &o->region_max_step_px, 0.0, 64.0, "px",
               "Small-region removal: 4-connected neighbours belong to one region when their disparities differ by at "
               "most this (px)");
  r->AddInt(prefix + "min_region_px", &o->min_region_px, 1, 100000, "px",
            "Small-region removal: regions of fewer pixels than this are cleared as noise (seed thesis 4.2.1)");
  r->AddBool(prefix + "fill_holes", &o->fill_holes,
             "Fill holes linearly between two known disparities along the row or column whose pair differs less (seed "
             "Fig. 4.3)");
  r->AddInt(prefix + "max_hole_px", &o->max_hole_px, 0, 4096, "px",
            "Longest hole (px) the hole filling bridges; longer ones stay empty. 0 = no limit (the seed's behaviour)");
  r->AddBool(
      prefix + "median", &o->median,
      "Median filter over the valid pixels of a median_size x median_size window after hole filling (seed: 11x11)");
  r->AddInt(prefix + "median_size", &o->median_size, 1, 63, "px",
            "Side (px, odd) of the square median window over the valid disparities; 1 = no median (seed: 11)");
  r->AddInt(
      prefix + "median_quantum_per_px", &o->median_quantum_per_px, 1, 64, "1/px",
      "Histogram bins per pixel of disparity in the median: disparities are quantised to 1/this px (16: 1/16 px)");
}

}  // namespace wheelsight::detect
