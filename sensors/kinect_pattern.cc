#include "sensors/kinect_pattern.h"

#include <cmath>
#include <tbb/parallel_for.h>
#include <vector>

#include "core/check.h"
#include "core/options.h"
#include "sensors/kinect_random.h"

namespace wheelsight::sensors {

void DotPatternOptions::Validate(const std::string& where) const {
  const auto bad = core::InputErrorAt::Option(where);
  if (!(pattern_density > 0.005 && pattern_density <= 0.5)) bad("pattern_density", "must be in (0.005, 0.5] dots per pixel");
  if (!(dot_sigma_px >= 0.2 && dot_sigma_px <= 3.0)) bad("dot_sigma_px", "must be in [0.2, 3] px");
  if (!(pattern_brightness_min >= 0.0 && pattern_brightness_min <= 1.0)) bad("pattern_brightness_min", "must be in [0, 1]");
  if (pattern_margin_px < 0 || pattern_margin_px > 1000) bad("pattern_margin_px", "must be in [0, 1000]");
  if (pattern_supersample < 1 || pattern_supersample > 16) bad("pattern_supersample", "must be in [1, 16]");
}

void RegisterOptions(DotPatternOptions* o, core::OptionRegistry* r) {
  r->AddUInt64("pattern_seed", &o->pattern_seed,
               "Seed of the dot layout (a device's pattern is fixed; other seeds are other devices)");
  r->AddDouble("pattern_density", &o->pattern_density, 0.005, 0.5, "dots/px",
               "Dots per projector pixel: ~3x10^4 over the 640x480 view, ~0.1 (Konolige & Mihelich 2011; Khoshelham & "
               "Oude Elberink 2012); lower end excluded");
  r->AddDouble("dot_sigma_px", &o->dot_sigma_px, 0.2, 3.0, "px",
               "Gaussian footprint (sigma) of one dot on the IR sensor: optics blur and pixel extent (Kinect IR frames "
               "show dots ~1-2 px wide)");
  r->AddDouble("pattern_brightness_min", &o->pattern_brightness_min, 0.0, 1.0, "",
               "Dot brightness is uniform in [pattern_brightness_min, 1] (the PS1080's dots vary in brightness)");
  r->AddInt("pattern_margin_px", &o->pattern_margin_px, 0, 1000, "px",
            "Pattern extent beyond the IR camera's view, each side (the projector's field is wider than the camera's)");
  r->AddInt("pattern_supersample", &o->pattern_supersample, 1, 16, "",
            "Samples per pixel per axis of the stored pattern (bilinear error < 1% of a dot's peak at 4)");
}

DotPattern::DotPattern(int width, int height, const DotPatternOptions& options) : options_(options) {
  options_.Validate("kinect_v1");
  WS_CHECK(width > 0 && height > 0, "pattern size " << width << "x" << height);
  const int margin = options.pattern_margin_px;
  const int ss = options.pattern_supersample;
  margin_ = static_cast<float>(margin);
  scale_ = static_cast<float>(ss);
  const int w_px = width + 2 * margin, h_px = height + 2 * margin;
  const int w = w_px * ss + 2, h = h_px * ss + 2;  // +1 guard sample for bilinear, +1 slack
  max_x_ = static_cast<float>(w - 2);
  max_y_ = static_cast<float>(h - 2);

  // Jittered grid: one dot per cell of area 1/density at a uniform position
  // within it, so every correlation window holds a similar number of dots
  // while the layout stays random (locally unique along the rows).
  const double cell = 1.0 / std::sqrt(options.pattern_density);
  const int cells_x = static_cast<int>(std::ceil(w_px / cell));
  const int cells_y = static_cast<int>(std::ceil(h_px / cell));
  struct Dot { float x, y, a; };
  std::vector<Dot> dots;
  dots.reserve(static_cast<size_t>(cells_x) * cells_y);
  CounterRng rng(Mix64(options.pattern_seed ^ 0x5041545445524EULL));
  double brightness_sum = 0;
  for (int cy = 0; cy < cells_y; ++cy) {
    for (int cx = 0; cx < cells_x; ++cx) {
      Dot d;
      d.x = static_cast<float>((cx + rng.Uniform()) * cell - 0.5);  // in stored-pixel units (pixel centre 0)
      d.y = static_cast<float>((cy + rng.Uniform()) * cell - 0.5);
      d.a = static_cast<float>(options.pattern_brightness_min + (1.0 - options.pattern_brightness_min) * rng.Uniform());
      if (d.x < -0.5 || d.x > w_px - 0.5 || d.y < -0.5 || d.y > h_px - 0.5) continue;
      dots.push_back(d);
      brightness_sum += d.a;
    }
  }
  dot_count_ = static_cast<int>(dots.size());
  mean_brightness_ = dots.empty() ? 0.0 : brightness_sum / dots.size();

  // Splat each dot's Gaussian onto the super-sampled grid (rows in parallel,
  // each row sums the dots of its neighbouring cell rows: deterministic).
  image_ = cv::Mat::zeros(h, w, CV_32F);
  const double sigma = options.dot_sigma_px;
  const double radius = 3.5 * sigma;
  const double inv2s2 = 1.0 / (2.0 * sigma * sigma);
  std::vector<std::vector<int>> dots_by_cell_row(cells_y);
  for (int i = 0; i < static_cast<int>(dots.size()); ++i) {
    const int row = std::min(cells_y - 1, std::max(0, static_cast<int>((dots[i].y + 0.5) / cell)));
    dots_by_cell_row[row].push_back(i);
  }
  tbb::parallel_for(0, h, [&](int sy) {
    float* out = image_.ptr<float>(sy);
    const double y = static_cast<double>(sy) / ss;  // stored-pixel coordinate of this sample row
    const int row_lo = std::max(0, static_cast<int>((y + 0.5 - radius) / cell) - 1);
    const int row_hi = std::min(cells_y - 1, static_cast<int>((y + 0.5 + radius) / cell) + 1);
    for (int row = row_lo; row <= row_hi; ++row) {
      for (int i : dots_by_cell_row[row]) {
        const Dot& d = dots[i];
        const double dy = y - d.y;
        if (std::abs(dy) > radius) continue;
        const double gy = std::exp(-dy * dy * inv2s2) * d.a;
        const int sx_lo = std::max(0, static_cast<int>(std::ceil((d.x - radius) * ss)));
        const int sx_hi = std::min(w - 1, static_cast<int>(std::floor((d.x + radius) * ss)));
        for (int sx = sx_lo; sx <= sx_hi; ++sx) {
          const double dx = static_cast<double>(sx) / ss - d.x;
          out[sx] += static_cast<float>(gy * std::exp(-dx * dx * inv2s2));
        }
      }
    }
  });
}

cv::Mat DotPattern::RenderPlane(int height, double disparity_px, int x_begin, int x_end, double peak_dn) const {
  WS_CHECK(x_end > x_begin && height > 0);
  cv::Mat out(height, x_end - x_begin, CV_16U);
  tbb::parallel_for(0, height, [&](int y) {
    uint16_t* row = out.ptr<uint16_t>(y);
    for (int x = x_begin; x < x_end; ++x) {
      const double value = peak_dn * Sample(static_cast<float>(x - disparity_px), static_cast<float>(y));
      row[x - x_begin] = static_cast<uint16_t>(std::min(1023.0, std::max(0.0, std::round(value))));
    }
  });
  return out;
}

}  // namespace wheelsight::sensors
