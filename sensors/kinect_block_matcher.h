// Block matching of the IR image against the reference image of the pattern,
// as the PS1080 does: zero-mean normalised cross-correlation over a square
// window along the rows (the projector is displaced along x only), integer
// search over a fixed shift range with running sums, then sub-pixel
// refinement of the correlation peak and a validity test.
#pragma once

#include <opencv2/core.hpp>
#include <string>

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::sensors {

struct BlockMatchOptions {
  // Correlation window (px, odd): 9x9 (Konolige & Mihelich 2011 estimate the
  // PS1080's window as 9x9 from its edge behaviour; also in Khoshelham &
  // Oude Elberink 2012's discussion of the depth resolution).
  int window_px = 9;
  // Integer shifts searched (px): 64 (the PS1080's disparity range; with
  // 1/8-px steps 512 raw codes; Konolige & Mihelich 2011).
  int search_range_px = 64;
  // A match is valid when the ZNCC peak reaches this value (set so a flat
  // wall in range is read everywhere while no wall out of range is) ...
  double min_peak_zncc = 0.6;
  // ... exceeds every correlation at least 2 px away by this margin ...
  double min_peak_margin = 0.1;
  // ... and the IR window is not flat (standard deviation in DN), which
  // rejects saturated (exactly flat) windows; shadowed and unlit ones fail
  // the correlation tests. Just above the read noise (0.4 DN): a faint
  // pattern at grazing incidence (far floor) is still matched, as by the
  // real device; a threshold well above the noise rejects those windows and
  // shortens the floor's range (docs/sensors/kinect.md "Floor range").
  double min_window_stddev_dn = 0.5;
  // Shiftable windows (Fusiello, Roberto & Trucco 1997; Bobick & Intille
  // 1999): a pixel takes the best valid window centred up to this many px
  // away along the row, so a window straddling a depth edge or a shadow
  // border does not widen the band of no readings by half a window. 0 = off.
  int window_shift_px = 1;

  void Validate(const std::string& where) const;
};
// Registers every member under its flat name (core/options.h) with the
// closed range of what Validate accepts (Validate still refuses an even
// window and a shift beyond window_px / 2).
void RegisterOptions(BlockMatchOptions* options, core::OptionRegistry* registry);

// The reference image with its window statistics precomputed once.
class ReferenceImage {
 public:
  // `image` (CV_16U) holds reference columns x_begin .. x_begin + cols - 1 of
  // the (virtual, wider than the camera) IR image.
  ReferenceImage(cv::Mat image, int x_begin, int window_px);
  const cv::Mat& image() const { return image_; }
  int x_begin() const { return x_begin_; }
  int window_px() const { return window_px_; }
  // Window sums and 1/sqrt(n sum R^2 - (sum R)^2)/... at window centre
  // (row, column index into image()).
  const cv::Mat& box_sum() const { return box_sum_; }     // CV_32S
  const cv::Mat& inv_stddev() const { return inv_sd_; }   // CV_32F, 1/sqrt(sum (R - mean)^2); 0 for flat windows
  // The same three with every row reversed (column j holds column
  // cols - 1 - j): the fast matcher reads the shifts of one IR column as a
  // contiguous run.
  const cv::Mat& image_reversed() const { return image_rev_; }        // CV_16U
  const cv::Mat& box_sum_reversed() const { return box_sum_rev_; }    // CV_32F (exact: sums < 2^24)
  const cv::Mat& inv_stddev_reversed() const { return inv_sd_rev_; }  // CV_32F

 private:
  cv::Mat image_, box_sum_, inv_sd_;
  cv::Mat image_rev_, box_sum_rev_, inv_sd_rev_;
  int x_begin_ = 0;
  int window_px_ = 9;
};

struct BlockMatchResult {
  // Sub-pixel shift s (px) with ir(x) ~ reference(x - s); NaN = no match.
  cv::Mat shift_px;   // CV_32F
  cv::Mat peak_zncc;  // CV_32F best correlation (0 where not computed)
};

// Searches shifts min_shift_px .. min_shift_px + search_range_px - 1 for
// every pixel whose window fits the image. Deterministic (integer running
// sums) whatever the thread count. The reference must cover the columns
// x - s +/- window/2 for every x and searched s (checked).
// Wall-clock split of MatchBlocks (ms): the integer search with the
// validity test, then the shiftable-window choice and sub-pixel fit.
struct BlockMatchTiming {
  double search_ms = 0;
  double subpixel_ms = 0;
};
BlockMatchResult MatchBlocks(const cv::Mat& ir, const ReferenceImage& reference, int min_shift_px,
                             const BlockMatchOptions& options, BlockMatchTiming* timing = nullptr);
// The same result (bit for bit) from the plain formulation: one pass per
// shift over the row, then the peak search. Kept as the specification the
// fast MatchBlocks (all shifts of a column at once, vectorised) is tested
// against; several times slower.
BlockMatchResult MatchBlocksPlain(const cv::Mat& ir, const ReferenceImage& reference, int min_shift_px,
                                  const BlockMatchOptions& options);

// Sub-pixel offset (-0.5..0.5) of a peak from three correlation samples:
// Gaussian (log-parabola) fit when all are positive (exact for the Gaussian
// peaks of a Gaussian-dot pattern, no pixel locking), parabola otherwise.
// In single precision (two logs), as the matchers use it.
float SubpixelPeakOffsetF(float c_minus, float c_zero, float c_plus);

}  // namespace wheelsight::sensors
