// The Kinect's projected dot pattern: a seeded pseudo-random field of dots in
// the projector's image plane, stored super-sampled so the IR model can
// sample it at the sub-pixel position where a surface point meets it.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::sensors {

struct DotPatternOptions {
  // Seed of the dot layout (a device's pattern is fixed; different seeds are
  // different devices).
  uint64_t pattern_seed = 20101104;
  // Dots per projector pixel (at IR-camera resolution). The PS1080 pattern
  // has ~3x10^4 bright dots over the 640x480 view (Konolige & Mihelich 2011;
  // Khoshelham & Oude Elberink 2012 show the pattern): ~0.1 per pixel, ~8 per
  // 9x9 correlation window.
  double pattern_density = 0.1;
  // Gaussian footprint of one dot on the IR sensor (px, sigma): optics blur
  // and the pixel's own extent; Kinect IR frames show dots ~1-2 px wide.
  double dot_sigma_px = 0.7;
  // Dot brightness is uniform in [pattern_brightness_min, 1] (the PS1080's
  // dots vary in brightness; the centre dots of its 3x3 tiles are brightest).
  double pattern_brightness_min = 0.5;
  // Pattern extent beyond the IR camera's view (px each side; the projector's
  // field is wider than the camera's). Points outside receive no dots.
  int pattern_margin_px = 160;
  // Super-sampling of the stored pattern (samples per pixel per axis);
  // bilinear interpolation error < 1% of a dot's peak at 4.
  int pattern_supersample = 4;

  void Validate(const std::string& where) const;
};
// Registers every member under its flat name (core/options.h) with the
// closed range of what Validate accepts (Validate still refuses an open end).
void RegisterOptions(DotPatternOptions* options, core::OptionRegistry* registry);

class DotPattern {
 public:
  // Builds the pattern for a projector whose image plane has the IR camera's
  // size (width x height px); deterministic in options.pattern_seed.
  DotPattern(int width, int height, const DotPatternOptions& options);

  // Pattern radiance (0..~1) at projector pixel coordinates (continuous,
  // pixel centres at integers, same convention as the IR camera); 0 outside.
  float Sample(float u_p, float v_p) const {
    const float x = (u_p + margin_) * scale_;
    const float y = (v_p + margin_) * scale_;
    if (!(x >= 0.0f && y >= 0.0f && x < max_x_ && y < max_y_)) return 0.0f;
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const float fx = x - x0, fy = y - y0;
    const float* r0 = image_.ptr<float>(y0) + x0;
    const float* r1 = image_.ptr<float>(y0 + 1) + x0;
    return (r0[0] * (1 - fx) + r0[1] * fx) * (1 - fy) + (r1[0] * (1 - fx) + r1[1] * fx) * fy;
  }

  int dot_count() const { return dot_count_; }
  double mean_brightness() const { return mean_brightness_; }
  const DotPatternOptions& options() const { return options_; }

  // The pattern as the IR camera sees it on a fronto-parallel plane whose
  // disparity is `disparity_px` (= f b / z), noise-free, scaled to peak_dn,
  // columns x_begin..x_end-1 of the (virtual, wider) IR image: the device's
  // factory reference image. CV_16U.
  cv::Mat RenderPlane(int height, double disparity_px, int x_begin, int x_end, double peak_dn) const;

 private:
  DotPatternOptions options_;
  cv::Mat image_;          // CV_32F, super-sampled, one guard row/column
  float margin_ = 0, scale_ = 1, max_x_ = 0, max_y_ = 0;
  int dot_count_ = 0;
  double mean_brightness_ = 0;
};

}  // namespace wheelsight::sensors
