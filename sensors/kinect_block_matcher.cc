#include "sensors/kinect_block_matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <vector>

#include "core/check.h"

namespace wheelsight::sensors {

void BlockMatchOptions::Validate(const std::string& where) const {
  auto bad = [&](const char* key, const std::string& rule) { core::ThrowInputError(where + " option '" + key + "'", rule); };
  if (window_px < 3 || window_px > 31 || window_px % 2 == 0) bad("window_px", "must be odd, 3..31");
  if (search_range_px < 4 || search_range_px > 256) bad("search_range_px", "must be in [4, 256]");
  if (!(min_peak_zncc >= -1 && min_peak_zncc <= 1)) bad("min_peak_zncc", "must be in [-1, 1]");
  if (!(min_peak_margin >= 0 && min_peak_margin <= 2)) bad("min_peak_margin", "must be in [0, 2]");
  if (window_shift_px < 0 || window_shift_px > window_px / 2) bad("window_shift_px", "must be in [0, window_px / 2]");
  if (!(min_window_stddev_dn >= 0) || !std::isfinite(min_window_stddev_dn)) bad("min_window_stddev_dn", "must be >= 0");
}

ReferenceImage::ReferenceImage(cv::Mat image, int x_begin, int window_px)
    : image_(std::move(image)), x_begin_(x_begin), window_px_(window_px) {
  WS_CHECK(image_.type() == CV_16U, "reference must be CV_16U");
  const int h = image_.rows, w = image_.cols, r = window_px / 2;
  const double n = static_cast<double>(window_px) * window_px;
  box_sum_ = cv::Mat::zeros(h, w, CV_32S);
  inv_sd_ = cv::Mat::zeros(h, w, CV_32F);
  for (int y = r; y < h - r; ++y) {
    for (int x = r; x < w - r; ++x) {
      int64_t s = 0, s2 = 0;
      for (int dy = -r; dy <= r; ++dy) {
        const uint16_t* row = image_.ptr<uint16_t>(y + dy);
        for (int dx = -r; dx <= r; ++dx) {
          const int64_t v = row[x + dx];
          s += v;
          s2 += v * v;
        }
      }
      box_sum_.at<int32_t>(y, x) = static_cast<int32_t>(s);
      const double var = static_cast<double>(s2) - static_cast<double>(s) * s / n;
      inv_sd_.at<float>(y, x) = var > 1e-9 ? static_cast<float>(1.0 / std::sqrt(var)) : 0.0f;
    }
  }
}

double SubpixelPeakOffset(double cm, double c0, double cp) {
  double offset = 0.0;
  if (cm > 0 && c0 > 0 && cp > 0) {
    const double lm = std::log(cm), l0 = std::log(c0), lp = std::log(cp);
    const double denom = lm - 2 * l0 + lp;
    if (denom < 0) offset = 0.5 * (lm - lp) / denom;
  } else {
    const double denom = cm - 2 * c0 + cp;
    if (denom < 0) offset = 0.5 * (cm - cp) / denom;
  }
  return std::min(0.5, std::max(-0.5, offset));
}

BlockMatchResult MatchBlocks(const cv::Mat& ir, const ReferenceImage& reference, int min_shift_px,
                             const BlockMatchOptions& o) {
  WS_CHECK(ir.type() == CV_16U, "IR image must be CV_16U");
  WS_CHECK(o.window_px == reference.window_px(), "window " << o.window_px << " vs reference " << reference.window_px());
  const cv::Mat& ref = reference.image();
  WS_CHECK(ref.rows == ir.rows, "reference rows " << ref.rows << " vs IR " << ir.rows);
  const int w = ir.cols, h = ir.rows, r = o.window_px / 2, n_shifts = o.search_range_px;
  const int max_shift = min_shift_px + n_shifts - 1;
  // Reference column index of IR column x at shift s: x - s - x_begin.
  const int off = -reference.x_begin();
  WS_CHECK(0 - max_shift - r + off >= 0 && (w - 1) - min_shift_px + r + off < ref.cols,
           "reference columns [" << reference.x_begin() << ", " << reference.x_begin() + ref.cols
                                 << ") do not cover shifts " << min_shift_px << ".." << max_shift);
  const float n = static_cast<float>(o.window_px * o.window_px);
  const double min_var = o.min_window_stddev_dn * o.min_window_stddev_dn * n;

  BlockMatchResult result;
  result.shift_px = cv::Mat(h, w, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  result.peak_zncc = cv::Mat::zeros(h, w, CV_32F);
  if (h < o.window_px || w < o.window_px) return result;

  const int y_first = r, y_last = h - 1 - r;  // rows with a full window
  const int block_rows = 8;
  const int n_blocks = (y_last - y_first + block_rows) / block_rows;
  tbb::parallel_for(tbb::blocked_range<int>(0, n_blocks, 1), [&](const tbb::blocked_range<int>& blocks) {
    // Per-task buffers: vertical window sums of I*R for every shift, of I and I^2.
    std::vector<uint32_t> col_ir(static_cast<size_t>(n_shifts) * w);
    std::vector<uint32_t> col_i(w), col_i2(w);
    std::vector<float> score(static_cast<size_t>(n_shifts) * w);
    std::vector<float> mean_i(w), inv_sd_i(w);
    std::vector<uint8_t> textured(w), passes(w);
    std::vector<int> best_k(w);
    std::vector<float> best_zncc(w);
    for (int block = blocks.begin(); block < blocks.end(); ++block) {
      const int y0 = y_first + block * block_rows;
      const int y1 = std::min(y_last, y0 + block_rows - 1);
      // Initialise the vertical sums at row y0 from scratch (exact integers:
      // the result does not depend on the block partition).
      std::fill(col_ir.begin(), col_ir.end(), 0u);
      std::fill(col_i.begin(), col_i.end(), 0u);
      std::fill(col_i2.begin(), col_i2.end(), 0u);
      for (int dy = -r; dy <= r; ++dy) {
        const uint16_t* irow = ir.ptr<uint16_t>(y0 + dy);
        const uint16_t* rrow = ref.ptr<uint16_t>(y0 + dy);
        for (int x = 0; x < w; ++x) {
          col_i[x] += irow[x];
          col_i2[x] += static_cast<uint32_t>(irow[x]) * irow[x];
        }
        for (int k = 0; k < n_shifts; ++k) {
          const uint16_t* rs = rrow + off - (min_shift_px + k);
          uint32_t* c = col_ir.data() + static_cast<size_t>(k) * w;
          for (int x = 0; x < w; ++x) c[x] += static_cast<uint32_t>(irow[x]) * rs[x];
        }
      }
      for (int y = y0; y <= y1; ++y) {
        if (y > y0) {  // slide the vertical windows down by one row
          const uint16_t* inew = ir.ptr<uint16_t>(y + r);
          const uint16_t* iold = ir.ptr<uint16_t>(y - r - 1);
          const uint16_t* rnew = ref.ptr<uint16_t>(y + r);
          const uint16_t* rold = ref.ptr<uint16_t>(y - r - 1);
          for (int x = 0; x < w; ++x) {
            col_i[x] += static_cast<uint32_t>(inew[x]) - iold[x];
            col_i2[x] += static_cast<uint32_t>(inew[x]) * inew[x] - static_cast<uint32_t>(iold[x]) * iold[x];
          }
          for (int k = 0; k < n_shifts; ++k) {
            const int shift = off - (min_shift_px + k);
            const uint16_t* rn = rnew + shift;
            const uint16_t* ro = rold + shift;
            uint32_t* c = col_ir.data() + static_cast<size_t>(k) * w;
            for (int x = 0; x < w; ++x) {
              c[x] += static_cast<uint32_t>(inew[x]) * rn[x] - static_cast<uint32_t>(iold[x]) * ro[x];
            }
          }
        }
        // Window statistics of the IR image along the row.
        {
          uint32_t s = 0, s2 = 0;
          for (int x = 0; x < 2 * r; ++x) {
            s += col_i[x];
            s2 += col_i2[x];
          }
          for (int x = r; x < w - r; ++x) {
            s += col_i[x + r];
            s2 += col_i2[x + r];
            const double var = static_cast<double>(s2) - static_cast<double>(s) * s / n;
            textured[x] = var >= min_var && var > 0;
            mean_i[x] = static_cast<float>(s) / n;
            inv_sd_i[x] = var > 0 ? static_cast<float>(1.0 / std::sqrt(var)) : 0.0f;
            s -= col_i[x - r];
            s2 -= col_i2[x - r];
          }
        }
        const int32_t* rbox = reference.box_sum().ptr<int32_t>(y);
        const float* rinv = reference.inv_stddev().ptr<float>(y);
        for (int k = 0; k < n_shifts; ++k) {
          const uint32_t* c = col_ir.data() + static_cast<size_t>(k) * w;
          float* sc = score.data() + static_cast<size_t>(k) * w;
          const int shift = off - (min_shift_px + k);
          uint32_t s = 0;
          for (int x = 0; x < 2 * r; ++x) s += c[x];
          for (int x = r; x < w - r; ++x) {
            s += c[x + r];
            const float num = static_cast<float>(s) - mean_i[x] * static_cast<float>(rbox[x + shift]);
            sc[x] = num * inv_sd_i[x] * rinv[x + shift];
            s -= c[x - r];
          }
        }
        float* out_shift = result.shift_px.ptr<float>(y);
        float* out_peak = result.peak_zncc.ptr<float>(y);
        // Best and second-best (>= 2 px away) shift of every window centre.
        for (int x = r; x < w - r; ++x) {
          int best = 0;
          float best_score = -2.0f;
          for (int k = 0; k < n_shifts; ++k) {
            const float v = score[static_cast<size_t>(k) * w + x];
            if (v > best_score) {
              best_score = v;
              best = k;
            }
          }
          float second = -2.0f;
          for (int k = 0; k < n_shifts; ++k) {
            if (k >= best - 1 && k <= best + 1) continue;
            second = std::max(second, score[static_cast<size_t>(k) * w + x]);
          }
          best_k[x] = best;
          best_zncc[x] = best_score;
          passes[x] = textured[x] && best > 0 && best < n_shifts - 1 && best_score >= o.min_peak_zncc &&
                      best_score - second >= o.min_peak_margin;
        }
        // Shiftable windows: a pixel takes the best passing window among
        // those centred within window_shift_px of it along the row.
        for (int x = r; x < w - r; ++x) {
          int centre = -1;
          float centre_score = -2.0f;
          for (int c = std::max(r, x - o.window_shift_px); c <= std::min(w - 1 - r, x + o.window_shift_px); ++c) {
            if (passes[c] && best_zncc[c] > centre_score) {
              centre_score = best_zncc[c];
              centre = c;
            }
          }
          out_peak[x] = best_zncc[x];
          if (centre < 0) continue;
          const int best = best_k[centre];
          const double delta = SubpixelPeakOffset(score[static_cast<size_t>(best - 1) * w + centre], best_zncc[centre],
                                                  score[static_cast<size_t>(best + 1) * w + centre]);
          out_shift[x] = static_cast<float>(min_shift_px + best + delta);
        }
      }
    }
  });
  return result;
}

}  // namespace wheelsight::sensors
