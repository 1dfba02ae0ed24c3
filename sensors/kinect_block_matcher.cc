#include "sensors/kinect_block_matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <vector>

#include <chrono>
#include <cstring>
#include <opencv2/core.hpp>

#include "core/check.h"
#include "core/options.h"

namespace wheelsight::sensors {

void BlockMatchOptions::Validate(const std::string& where) const {
  const auto bad = core::InputErrorAt::Option(where);
  if (window_px < 3 || window_px > 31 || window_px % 2 == 0) bad("window_px", "must be odd, 3..31");
  if (search_range_px < 4 || search_range_px > 256) bad("search_range_px", "must be in [4, 256]");
  if (!(min_peak_zncc >= -1 && min_peak_zncc <= 1)) bad("min_peak_zncc", "must be in [-1, 1]");
  if (!(min_peak_margin >= 0 && min_peak_margin <= 2)) bad("min_peak_margin", "must be in [0, 2]");
  if (window_shift_px < 0 || window_shift_px > window_px / 2) bad("window_shift_px", "must be in [0, window_px / 2]");
  if (!(min_window_stddev_dn >= 0) || !std::isfinite(min_window_stddev_dn)) bad("min_window_stddev_dn", "must be >= 0");
}

void RegisterOptions(BlockMatchOptions* o, core::OptionRegistry* r) {
  r->AddInt("window_px", &o->window_px, 3, 31, "px",
            "Correlation window side, odd: 9 (Konolige & Mihelich 2011, from the PS1080's edge behaviour)");
  r->AddInt("search_range_px", &o->search_range_px, 4, 256, "px",
            "Integer shifts searched: 64, the PS1080's disparity range (Konolige & Mihelich 2011)");
  r->AddDouble("min_peak_zncc", &o->min_peak_zncc, -1.0, 1.0, "",
               "A match needs its ZNCC peak to reach this (in-range walls read everywhere, out-of-range walls nowhere)");
  r->AddDouble("min_peak_margin", &o->min_peak_margin, 0.0, 2.0, "",
               "A match needs its peak to exceed every correlation at least 2 px away by this margin");
  r->AddDouble("min_window_stddev_dn", &o->min_window_stddev_dn, 0.0, std::numeric_limits<double>::infinity(), "DN",
               "A match needs the IR window's standard deviation to reach this (rejects saturated windows; just above "
               "the 0.4 DN read noise)");
  r->AddInt("window_shift_px", &o->window_shift_px, 0, 31 / 2, "px",
            "Shiftable windows (Fusiello, Roberto & Trucco 1997): the best valid window centred up to this far along "
            "the row; at most window_px / 2, 0 = off");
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
  cv::flip(image_, image_rev_, 1);
  cv::Mat box_float;
  box_sum_.convertTo(box_float, CV_32F);
  cv::flip(box_float, box_sum_rev_, 1);
  cv::flip(inv_sd_, inv_sd_rev_, 1);
}

float SubpixelPeakOffsetF(float cm, float c0, float cp) {
  float offset = 0.0f;
  if (cm > 0 && c0 > 0 && cp > 0) {
    // log cm - 2 log c0 + log cp and log cm - log cp with two logs.
    const float denom = std::log(cm * cp / (c0 * c0));
    if (denom < 0) offset = 0.5f * std::log(cm / cp) / denom;
  } else {
    const float denom = cm - 2 * c0 + cp;
    if (denom < 0) offset = 0.5f * (cm - cp) / denom;
  }
  return std::min(0.5f, std::max(-0.5f, offset));
}

// ------------------------------------------------------------ fast matcher
// Layout: for each IR column x, the K = search_range_px shifts are
// contiguous (shift index k fastest), so every per-column step is a
// vectorisable run over k. With the reference rows reversed, the reference
// column x - s_k + off (s_k = min_shift + k) is reversed column
// base - x + k, base = cols - 1 - off + min_shift: contiguous in k too.
// x86-64 builds carry an AVX2 clone chosen at load time; both clones do the
// same integer and IEEE single-precision operations in the same order (no
// FMA contraction), so the result does not depend on the CPU.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define WS_KINECT_SIMD __attribute__((target_clones("avx2", "default")))
#else
#define WS_KINECT_SIMD
#endif

namespace {

// col[x K + k] += a[x] R_new[base - x + k] (- b[x] R_old[base - x + k] when old).
WS_KINECT_SIMD void SlideColumns(uint32_t* __restrict col, const uint16_t* __restrict inew,
                                 const uint16_t* __restrict iold, const uint16_t* __restrict rnew,
                                 const uint16_t* __restrict rold, int w, int K, int base) {
  for (int x = 0; x < w; ++x) {
    uint32_t* __restrict c = col + static_cast<size_t>(x) * K;
    const uint32_t a = inew[x];
    const uint16_t* __restrict rn = rnew + base - x;
    if (iold) {
      const uint32_t b = iold[x];
      const uint16_t* __restrict ro = rold + base - x;
      for (int k = 0; k < K; ++k) c[k] += a * rn[k] - b * ro[k];
    } else {
      for (int k = 0; k < K; ++k) c[k] += a * rn[k];
    }
  }
}

// Order-preserving map of a float's bits to int32 (an involution): integer
// max over the keys is the float max, and vectorises without fast-math.
inline int32_t OrderKey(float f) {
  int32_t i;
  std::memcpy(&i, &f, sizeof i);
  return i ^ ((i >> 31) & 0x7FFFFFFF);
}
inline float KeyToFloat(int32_t key) {
  const int32_t i = key ^ ((key >> 31) & 0x7FFFFFFF);
  float f;
  std::memcpy(&f, &i, sizeof f);
  return f;
}

struct RowPeaks {
  uint8_t* best_k;   // argmax shift index (first maximum)
  float* c0;         // peak ZNCC
  float* cm;         // ZNCC at best - 1 (0 when best = 0)
  float* cp;         // ZNCC at best + 1 (0 when best = K - 1)
  uint8_t* passes;   // validity test passed
};

// One row: horizontal window sums of every shift, ZNCC, peak, second peak
// >= 2 shifts away, validity. Columns r .. w - r - 1.
WS_KINECT_SIMD void ScoreRow(const uint32_t* __restrict col, int w, int K, int r, int base,
                             const float* __restrict rbox, const float* __restrict rinv,
                             const float* __restrict mean_i, const float* __restrict inv_sd_i,
                             const uint8_t* __restrict textured, double min_zncc, double min_margin,
                             int32_t* __restrict acc, float* __restrict score, int32_t* __restrict keys,
                             RowPeaks out) {
  std::fill(acc, acc + K, 0);
  for (int x = 0; x < 2 * r; ++x) {
    const uint32_t* c = col + static_cast<size_t>(x) * K;
    for (int k = 0; k < K; ++k) acc[k] += static_cast<int32_t>(c[k]);
  }
  for (int x = r; x < w - r; ++x) {
    const uint32_t* add = col + static_cast<size_t>(x + r) * K;
    for (int k = 0; k < K; ++k) acc[k] += static_cast<int32_t>(add[k]);
    const float mean = mean_i[x], isd = inv_sd_i[x];
    const float* __restrict rb = rbox + base - x;
    const float* __restrict ri = rinv + base - x;
    int32_t best_key = std::numeric_limits<int32_t>::min();
    for (int k = 0; k < K; ++k) {
      const float num = static_cast<float>(acc[k]) - mean * rb[k];
      const float sc = num * isd * ri[k];
      score[k] = sc;
      const int32_t key = OrderKey(sc);
      keys[k] = key;
      best_key = std::max(best_key, key);
    }
    // First index of the maximum: 8 lanes each keep their first maximum
    // (blocks of 8 shifts, vectorised), then the smallest index among the
    // lanes holding the overall maximum.
    int best = K;
    {
      constexpr int kLanes = 8;
      int32_t lane_key[kLanes];
      int32_t lane_k[kLanes];
      for (int l = 0; l < kLanes; ++l) {
        lane_key[l] = std::numeric_limits<int32_t>::min();
        lane_k[l] = K;
      }
      const int k_blocked = K / kLanes * kLanes;
      for (int kb = 0; kb < k_blocked; kb += kLanes) {
        for (int l = 0; l < kLanes; ++l) {
          const bool greater = keys[kb + l] > lane_key[l];
          lane_key[l] = greater ? keys[kb + l] : lane_key[l];
          lane_k[l] = greater ? kb + l : lane_k[l];
        }
      }
      for (int l = 0; l < kLanes; ++l)
        if (lane_key[l] == best_key) best = std::min(best, lane_k[l]);
      for (int k = k_blocked; k < K && best == K; ++k)
        if (keys[k] == best_key) best = k;
    }
    // Best correlation at least 2 shifts away from the peak.
    int32_t second_key = std::numeric_limits<int32_t>::min();
    for (int k = 0; k < best - 1; ++k) second_key = std::max(second_key, keys[k]);
    for (int k = best + 2; k < K; ++k) second_key = std::max(second_key, keys[k]);
    const float best_score = score[best];
    const float second = KeyToFloat(second_key);
    out.best_k[x] = static_cast<uint8_t>(best);
    out.c0[x] = best_score;
    out.cm[x] = best > 0 ? score[best - 1] : 0.0f;
    out.cp[x] = best < K - 1 ? score[best + 1] : 0.0f;
    // Compared in double, as the options are (MatchBlocksPlain does the same).
    out.passes[x] = textured[x] && best > 0 && best < K - 1 && best_score >= min_zncc &&
                    best_score - second >= min_margin;
    const uint32_t* sub = col + static_cast<size_t>(x - r) * K;
    for (int k = 0; k < K; ++k) acc[k] -= static_cast<int32_t>(sub[k]);
  }
}

// Window statistics of the IR image along one row from its column sums
// (col_i, col_i2 over the window's rows): the texture test, the mean and the
// inverse standard deviation of every full window, x in [r, w - r). Shared by
// MatchBlocks and MatchBlocksPlain so both stay bit-identical.
void RowWindowStats(const uint32_t* col_i, const uint32_t* col_i2, int w, int r, float n, double min_var,
                    uint8_t* textured, float* mean_i, float* inv_sd_i) {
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

}  // namespace

BlockMatchResult MatchBlocks(const cv::Mat& ir, const ReferenceImage& reference, int min_shift_px,
                             const BlockMatchOptions& o, BlockMatchTiming* timing) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  WS_CHECK(ir.type() == CV_16U, "IR image must be CV_16U");
  WS_CHECK(o.window_px == reference.window_px(), "window " << o.window_px << " vs reference " << reference.window_px());
  const cv::Mat& ref_rev = reference.image_reversed();
  WS_CHECK(ref_rev.rows == ir.rows, "reference rows " << ref_rev.rows << " vs IR " << ir.rows);
  const int w = ir.cols, h = ir.rows, r = o.window_px / 2, K = o.search_range_px;
  WS_CHECK(K <= 256, "search range " << K);
  const int max_shift = min_shift_px + K - 1;
  const int off = -reference.x_begin();
  const int ref_cols = ref_rev.cols;
  WS_CHECK(0 - max_shift - r + off >= 0 && (w - 1) - min_shift_px + r + off < ref_cols,
           "reference columns [" << reference.x_begin() << ", " << reference.x_begin() + ref_cols
                                 << ") do not cover shifts " << min_shift_px << ".." << max_shift);
  // Reversed column of reference column x - s_k + off is base - x + k.
  const int base = ref_cols - 1 - off + min_shift_px;
  const float n = static_cast<float>(o.window_px * o.window_px);
  const double min_var = o.min_window_stddev_dn * o.min_window_stddev_dn * n;

  BlockMatchResult result;
  result.shift_px = cv::Mat(h, w, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  result.peak_zncc = cv::Mat::zeros(h, w, CV_32F);
  if (h < o.window_px || w < o.window_px) return result;
  cv::Mat best_k(h, w, CV_8U, cv::Scalar(0)), passes(h, w, CV_8U, cv::Scalar(0));
  cv::Mat c0(h, w, CV_32F, cv::Scalar(0)), cm(h, w, CV_32F, cv::Scalar(0)), cp(h, w, CV_32F, cv::Scalar(0));

  const int y_first = r, y_last = h - 1 - r;  // rows with a full window
  // Blocks of rows: each starts its vertical sums from scratch (exact
  // integers: the result does not depend on the partition).
  const int block_rows = 16;
  const int n_blocks = (y_last - y_first + block_rows) / block_rows;
  tbb::parallel_for(tbb::blocked_range<int>(0, n_blocks, 1), [&](const tbb::blocked_range<int>& blocks) {
    std::vector<uint32_t> col(static_cast<size_t>(K) * w);
    std::vector<uint32_t> col_i(w), col_i2(w);
    std::vector<float> mean_i(w), inv_sd_i(w), score(K);
    std::vector<int32_t> acc(K), keys(K);
    std::vector<uint8_t> textured(w);
    for (int block = blocks.begin(); block < blocks.end(); ++block) {
      const int y0 = y_first + block * block_rows;
      const int y1 = std::min(y_last, y0 + block_rows - 1);
      std::fill(col.begin(), col.end(), 0u);
      std::fill(col_i.begin(), col_i.end(), 0u);
      std::fill(col_i2.begin(), col_i2.end(), 0u);
      for (int dy = -r; dy <= r; ++dy) {
        const uint16_t* irow = ir.ptr<uint16_t>(y0 + dy);
        for (int x = 0; x < w; ++x) {
          col_i[x] += irow[x];
          col_i2[x] += static_cast<uint32_t>(irow[x]) * irow[x];
        }
        SlideColumns(col.data(), irow, nullptr, ref_rev.ptr<uint16_t>(y0 + dy), nullptr, w, K, base);
      }
      for (int y = y0; y <= y1; ++y) {
        if (y > y0) {  // slide the vertical windows down by one row
          const uint16_t* inew = ir.ptr<uint16_t>(y + r);
          const uint16_t* iold = ir.ptr<uint16_t>(y - r - 1);
          for (int x = 0; x < w; ++x) {
            col_i[x] += static_cast<uint32_t>(inew[x]) - iold[x];
            col_i2[x] += static_cast<uint32_t>(inew[x]) * inew[x] - static_cast<uint32_t>(iold[x]) * iold[x];
          }
          SlideColumns(col.data(), inew, iold, ref_rev.ptr<uint16_t>(y + r), ref_rev.ptr<uint16_t>(y - r - 1), w, K,
                       base);
        }
        RowWindowStats(col_i.data(), col_i2.data(), w, r, n, min_var, textured.data(), mean_i.data(), inv_sd_i.data());
        const RowPeaks peaks{best_k.ptr<uint8_t>(y), c0.ptr<float>(y), cm.ptr<float>(y), cp.ptr<float>(y),
                             passes.ptr<uint8_t>(y)};
        ScoreRow(col.data(), w, K, r, base, reference.box_sum_reversed().ptr<float>(y),
                 reference.inv_stddev_reversed().ptr<float>(y), mean_i.data(), inv_sd_i.data(), textured.data(),
                 o.min_peak_zncc, o.min_peak_margin, acc.data(), score.data(),
                 keys.data(), peaks);
      }
    }
  });
  const auto t1 = Clock::now();
  // Shiftable windows: a pixel takes the best passing window among those
  // centred within window_shift_px of it along the row; sub-pixel fit of
  // that window's peak.
  tbb::parallel_for(tbb::blocked_range<int>(y_first, y_last + 1, 8), [&](const tbb::blocked_range<int>& rows) {
    std::vector<float> delta(w);
    for (int y = rows.begin(); y < rows.end(); ++y) {
      const uint8_t* pass = passes.ptr<uint8_t>(y);
      const uint8_t* bk = best_k.ptr<uint8_t>(y);
      const float* p0 = c0.ptr<float>(y);
      const float* pm = cm.ptr<float>(y);
      const float* pp = cp.ptr<float>(y);
      for (int x = r; x < w - r; ++x) {
        if (pass[x]) delta[x] = SubpixelPeakOffsetF(pm[x], p0[x], pp[x]);
      }
      float* out_shift = result.shift_px.ptr<float>(y);
      float* out_peak = result.peak_zncc.ptr<float>(y);
      for (int x = r; x < w - r; ++x) {
        int centre = -1;
        float centre_score = -2.0f;
        for (int c = std::max(r, x - o.window_shift_px); c <= std::min(w - 1 - r, x + o.window_shift_px); ++c) {
          if (pass[c] && p0[c] > centre_score) {
            centre_score = p0[c];
            centre = c;
          }
        }
        out_peak[x] = p0[x];
        if (centre < 0) continue;
        out_shift[x] = static_cast<float>(min_shift_px + bk[centre] + delta[centre]);
      }
    }
  });
  if (timing) {
    const auto t2 = Clock::now();
    timing->search_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    timing->subpixel_ms += std::chrono::duration<double, std::milli>(t2 - t1).count();
  }
  return result;
}


BlockMatchResult MatchBlocksPlain(const cv::Mat& ir, const ReferenceImage& reference, int min_shift_px,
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
        RowWindowStats(col_i.data(), col_i2.data(), w, r, n, min_var, textured.data(), mean_i.data(), inv_sd_i.data());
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
          const float delta = SubpixelPeakOffsetF(score[static_cast<size_t>(best - 1) * w + centre], best_zncc[centre],
                                                  score[static_cast<size_t>(best + 1) * w + centre]);
          out_shift[x] = static_cast<float>(min_shift_px + best + delta);
        }
      }
    }
  });
  return result;
}

}  // namespace wheelsight::sensors
