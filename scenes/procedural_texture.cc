#include "scenes/procedural_texture.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/check.h"

namespace wheelsight::scenes {
namespace {

constexpr double kPi = 3.14159265358979323846;

// 32-bit integer hash (lowbias32 by C. Wellons): well mixed, platform independent.
uint32_t Mix(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

uint32_t Hash(int x, int y, uint32_t seed) {
  return Mix(static_cast<uint32_t>(x) * 0x9E3779B1U ^ Mix(static_cast<uint32_t>(y) + 0x85EBCA77U * seed) ^ seed);
}

// Uniform in [0, 1).
double Uniform(int x, int y, uint32_t seed) { return (Hash(x, y, seed) >> 8) * (1.0 / 16777216.0); }

int Wrap(int value, int period) {
  const int r = value % period;
  return r < 0 ? r + period : r;
}

// Value noise on a lattice of cells_u x cells_v over the unit square,
// periodic with period 1 in u and v. Returns [0, 1).
double PeriodicValueNoise(double u, double v, int cells_u, int cells_v, uint32_t seed) {
  const double x = u * cells_u, y = v * cells_v;
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  const double sx = fx * fx * (3.0 - 2.0 * fx), sy = fy * fy * (3.0 - 2.0 * fy);
  auto at = [&](int i, int j) { return Uniform(Wrap(i, cells_u), Wrap(j, cells_v), seed); };
  const double a = at(x0, y0), b = at(x0 + 1, y0), c = at(x0, y0 + 1), d = at(x0 + 1, y0 + 1);
  const double top = a + (b - a) * sx, bottom = c + (d - c) * sx;
  return top + (bottom - top) * sy;
}

// Fractal sum of `octaves` periodic value noises, frequency doubling, gain
// 0.5, normalised to [-1, 1). Anisotropic when cells_u != cells_v.
double Fbm(double u, double v, int cells_u, int cells_v, int octaves, uint32_t seed) {
  double sum = 0.0, amplitude = 1.0, norm = 0.0;
  for (int o = 0; o < octaves; ++o) {
    sum += amplitude * (2.0 * PeriodicValueNoise(u, v, cells_u << o, cells_v << o, seed + 7919U * (o + 1)) - 1.0);
    norm += amplitude;
    amplitude *= 0.5;
  }
  return sum / norm;
}

double Fbm(double u, double v, int cells, int octaves, uint32_t seed) { return Fbm(u, v, cells, cells, octaves, seed); }

uint8_t Clamp8(double value) { return static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L)); }

struct Rgb {
  double r, g, b;
};

void Put(cv::Mat* image, int row, int col, const Rgb& c) {
  cv::Vec3b& px = image->at<cv::Vec3b>(row, col);
  px[0] = Clamp8(c.r);
  px[1] = Clamp8(c.g);
  px[2] = Clamp8(c.b);
}

Rgb Shade(const Rgb& base, double delta) { return {base.r + delta, base.g + delta, base.b + delta}; }
Rgb Scale(const Rgb& base, double factor) { return {base.r * factor, base.g * factor, base.b * factor}; }

// Per-kind salt so two kinds with the same seed do not share noise.
uint32_t KindSeed(TextureKind kind, uint32_t seed) {
  return Mix(seed * 0x27d4eb2dU + static_cast<uint32_t>(kind) * 0x165667b1U + 1U);
}

void FloorTiles(cv::Mat* img, uint32_t seed) {
  const int n = img->rows, tile = n / 2;
  const int grout = std::max(2, n / 96);
  const Rgb base{198, 191, 178};
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      const int tr = r / tile, tc = c / tile;
      const int lr = r % tile, lc = c % tile;
      // Grout at the tile borders (half a line on each side, so repeats join).
      if (lr < grout / 2 + 1 || lr >= tile - grout / 2 || lc < grout / 2 + 1 || lc >= tile - grout / 2) {
        Put(img, r, c, Shade({142, 138, 130}, 10.0 * (Uniform(c, r, seed + 3) - 0.5)));
        continue;
      }
      const double tint = 14.0 * (Uniform(tc, tr, seed + 1) - 0.5);
      const double mottle = 12.0 * Fbm(u, v, 8, 4, seed + 2);
      // Terrazzo chips: 2x2-pixel cells, dark and light.
      const double chip = Uniform(c / 2, r / 2, seed + 4);
      double speck = 0.0;
      if (chip < 0.07) speck = -70.0;
      else if (chip < 0.12) speck = 35.0;
      else if (chip < 0.16) speck = -30.0;
      const double grain = 10.0 * (Uniform(c, r, seed + 5) - 0.5);
      Rgb color = Shade(base, tint + mottle + speck + grain);
      if (chip >= 0.16 && chip < 0.18) color = {150, 95, 70};  // a few warm chips
      Put(img, r, c, color);
    }
  }
}

void Concrete(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const Rgb base{150, 149, 146};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      double delta = 26.0 * Fbm(u, v, 4, 5, seed + 1) + 12.0 * (Uniform(c, r, seed + 2) - 0.5);
      if (Uniform(c / 2, r / 2, seed + 3) < 0.05) delta -= 45.0;  // pores
      Put(img, r, c, Shade(base, delta));
    }
}

void Plaster(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const Rgb base{222, 216, 204};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      double delta = 20.0 * Fbm(u, v, 4, 6, seed + 1) + 10.0 * (Uniform(c, r, seed + 2) - 0.5);
      const double fleck = Uniform(c / 2, r / 2, seed + 3);
      if (fleck < 0.04) delta -= 30.0;
      else if (fleck < 0.07) delta += 14.0;
      Put(img, r, c, Shade(base, delta));
    }
}

void Ceiling(cv::Mat* img, uint32_t seed) {
  const int n = img->rows, tile = n / 2;
  const Rgb base{236, 235, 230};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      if (r % tile < 2 || c % tile < 2) {  // T-bar grid
        Put(img, r, c, {200, 200, 198});
        continue;
      }
      double delta = 8.0 * Fbm(u, v, 8, 3, seed + 1) + 6.0 * (Uniform(c, r, seed + 2) - 0.5);
      if (Uniform(c, r, seed + 3) < 0.09) delta -= 40.0;  // fissures / pores
      Put(img, r, c, Shade(base, delta));
    }
}

void Wood(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const Rgb light{168, 118, 72}, dark{118, 76, 44};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      // Grain runs along v (up a door leaf): rings across u, gently warped.
      const double warp = 0.06 * Fbm(u, v, 2, 3, seed + 1);
      const double ring = 0.5 + 0.5 * std::sin(2.0 * kPi * (16.0 * (u + warp)));
      const double streak = 0.15 * Fbm(u, v, 16, 4, 2, seed + 2);
      const double t = std::clamp(ring * 0.8 + streak + 0.1, 0.0, 1.0);
      Rgb color{light.r + (dark.r - light.r) * t, light.g + (dark.g - light.g) * t,
                light.b + (dark.b - light.b) * t};
      Put(img, r, c, Shade(color, 8.0 * (Uniform(c, r, seed + 3) - 0.5)));
    }
}

void Fabric(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const Rgb base{58, 78, 128};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      const double weave = ((r / 2 + c / 2) % 2 == 0) ? 9.0 : -9.0;
      const double delta = weave + 10.0 * Fbm(u, v, 8, 3, seed + 1) + 8.0 * (Uniform(c, r, seed + 2) - 0.5);
      Put(img, r, c, Shade(base, delta));
    }
}

void Poster(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  img->setTo(cv::Scalar(238, 232, 218));
  const Rgb palette[] = {{200, 60, 50}, {40, 110, 180}, {240, 190, 40}, {50, 150, 80}, {30, 30, 40}};
  // A header band, a few coloured blocks, then text-like bars.
  cv::rectangle(*img, cv::Rect(n / 16, n / 16, n - n / 8, n / 6), cv::Scalar(30, 50, 90), cv::FILLED);
  for (int k = 0; k < 6; ++k) {
    const int w = n / 8 + static_cast<int>(Uniform(k, 1, seed) * n / 4);
    const int h = n / 10 + static_cast<int>(Uniform(k, 2, seed) * n / 5);
    const int x = n / 16 + static_cast<int>(Uniform(k, 3, seed) * (n - w - n / 8));
    const int y = n / 4 + static_cast<int>(Uniform(k, 4, seed) * (n / 3));
    const Rgb& col = palette[Hash(k, 5, seed) % 5];
    cv::rectangle(*img, cv::Rect(x, y, w, h), cv::Scalar(col.r, col.g, col.b), cv::FILLED);
  }
  for (int line = 0; line < 9; ++line) {
    const int y = n * 5 / 8 + line * n / 28;
    int x = n / 16;
    for (int word = 0; x < n - n / 16; ++word) {
      const int w = n / 32 + static_cast<int>(Uniform(word, line, seed + 9) * n / 10);
      cv::rectangle(*img, cv::Rect(x, y, std::min(w, n - n / 16 - x), std::max(2, n / 64)),
                    cv::Scalar(40, 40, 45), cv::FILLED);
      x += w + n / 40;
    }
  }
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      cv::Vec3b& px = img->at<cv::Vec3b>(r, c);
      const double d = 6.0 * (Uniform(c, r, seed + 11) - 0.5);
      for (int k = 0; k < 3; ++k) px[k] = Clamp8(px[k] + d);
    }
}

void Cardboard(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const Rgb base{176, 134, 88};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      const double fibre = 10.0 * Fbm(u, v, 4, 64, 2, seed + 1);  // streaks along u
      const double delta = fibre + 10.0 * Fbm(u, v, 4, 4, seed + 2) + 8.0 * (Uniform(c, r, seed + 3) - 0.5);
      Put(img, r, c, Scale(Shade(base, delta), 1.0));
    }
}

void Rubber(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const int pitch = std::max(8, n / 16);
  const Rgb base{66, 68, 72};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      const double dx = (c % pitch) - pitch / 2 + 0.5, dy = (r % pitch) - pitch / 2 + 0.5;
      const double dist = std::sqrt(dx * dx + dy * dy);
      double delta = 12.0 * Fbm(u, v, 8, 3, seed + 1) + 12.0 * (Uniform(c, r, seed + 2) - 0.5);
      if (dist < pitch * 0.28) delta += 38.0 - 20.0 * dist / pitch;  // raised studs catch the light
      Put(img, r, c, Shade(base, delta));
    }
}

void Paint(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const Rgb base{226, 224, 216};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      const double delta = 10.0 * Fbm(u, v, 8, 4, seed + 1) + 8.0 * (Uniform(c, r, seed + 2) - 0.5);
      Put(img, r, c, Shade(base, delta));
    }
}

void FineNoise(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const Rgb base{160, 160, 158};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      const double delta = 10.0 * Fbm(u, v, 16, 3, seed + 1) + 36.0 * (Uniform(c, r, seed + 2) - 0.5);
      Put(img, r, c, Shade(base, delta));
    }
}

void CoarseFlecks(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const Rgb base{150, 148, 142};
  // Flecks on an 8 x 8 pixel lattice of cells: each cell may hold one disc
  // of radius 1.5-3.5 px, dark or light, centred at a random point of the cell.
  const int cell = 8, cells = n / cell;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      double delta = 8.0 * Fbm(u, v, 4, 3, seed + 1) + 6.0 * (Uniform(c, r, seed + 2) - 0.5);
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int ci = Wrap(c / cell + di, cells), cj = Wrap(r / cell + dj, cells);
          const double pick = Uniform(ci, cj, seed + 3);
          if (pick > 0.35) continue;
          const double fx = (c / cell + di) * cell + cell * Uniform(ci, cj, seed + 4);
          const double fy = (r / cell + dj) * cell + cell * Uniform(ci, cj, seed + 5);
          const double radius = 1.5 + 2.0 * Uniform(ci, cj, seed + 6);
          if ((c + 0.5 - fx) * (c + 0.5 - fx) + (r + 0.5 - fy) * (r + 0.5 - fy) <= radius * radius) {
            delta = pick < 0.2 ? -85.0 : 70.0;
          }
        }
      Put(img, r, c, Shade(base, delta));
    }
}

void Planks(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const int planks = 4, plank = n / planks, joint = std::max(1, n / 128);
  const Rgb light{176, 128, 82}, dark{126, 84, 50};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      const int row = r / plank;
      // Joints: along each plank's long side, and one butt joint per plank
      // staggered by row (the image repeats, so the planks tile).
      const int butt = static_cast<int>(Uniform(row, 0, seed + 1) * n);
      if (r % plank < joint || std::abs(Wrap(c - butt, n)) < joint) {
        Put(img, r, c, {70, 48, 30});
        continue;
      }
      const double warp = 0.05 * Fbm(u, v, 3, 3, seed + 2);
      const double grain = 0.5 + 0.5 * std::sin(2.0 * kPi * (24.0 * (v + warp)));
      const double tint = 0.25 * (Uniform(row, 1, seed + 3) - 0.5);
      const double t = std::clamp(grain * 0.6 + 0.2 + tint + 0.15 * Fbm(u, v, 32, 4, 2, seed + 4), 0.0, 1.0);
      const Rgb color{light.r + (dark.r - light.r) * t, light.g + (dark.g - light.g) * t,
                      light.b + (dark.b - light.b) * t};
      Put(img, r, c, Shade(color, 6.0 * (Uniform(c, r, seed + 5) - 0.5)));
    }
}

void Carpet(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const Rgb base{96, 92, 104};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      // Loops: a 2-pixel checker of tufts, each tuft's brightness random.
      const double tuft = 28.0 * (Uniform(c / 2, r / 2, seed + 1) - 0.5);
      const double pattern = 10.0 * std::sin(2.0 * kPi * 8.0 * u) * std::sin(2.0 * kPi * 8.0 * v);
      const double delta = tuft + pattern + 8.0 * Fbm(u, v, 8, 2, seed + 2) + 10.0 * (Uniform(c, r, seed + 3) - 0.5);
      Put(img, r, c, Shade(base, delta));
    }
}

void LowContrast(cv::Mat* img, uint32_t seed) {
  const int n = img->rows;
  const Rgb base{190, 188, 184};
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n, v = (r + 0.5) / n;
      Put(img, r, c, Shade(base, 5.0 * Fbm(u, v, 2, 3, seed + 1) + 2.0 * (Uniform(c, r, seed + 2) - 0.5)));
    }
}

}  // namespace

const char* TextureKindName(TextureKind kind) {
  switch (kind) {
    case TextureKind::kFloorTiles: return "floor_tiles";
    case TextureKind::kConcrete: return "concrete";
    case TextureKind::kPlaster: return "plaster";
    case TextureKind::kCeiling: return "ceiling_tiles";
    case TextureKind::kWood: return "wood";
    case TextureKind::kFabric: return "fabric";
    case TextureKind::kPoster: return "poster";
    case TextureKind::kCardboard: return "cardboard";
    case TextureKind::kRubber: return "rubber";
    case TextureKind::kPaint: return "paint";
    case TextureKind::kFineNoise: return "fine_noise";
    case TextureKind::kCoarseFlecks: return "coarse_flecks";
    case TextureKind::kPlanks: return "wood_planks";
    case TextureKind::kCarpet: return "carpet";
    case TextureKind::kLowContrast: return "low_contrast";
  }
  return "invalid";
}

bool TextureOptions::Check(std::string* why) const {
  if (size_px < 32 || size_px > 2048 || (size_px & (size_px - 1)) != 0) {
    if (why) *why = "size_px must be a power of two in [32, 2048], got " + std::to_string(size_px);
    return false;
  }
  return true;
}

cv::Mat MakeTexture(TextureKind kind, const TextureOptions& options) {
  std::string why;
  WS_CHECK(options.Check(&why), << why);
  cv::Mat img(options.size_px, options.size_px, CV_8UC3, cv::Scalar::all(0));
  const uint32_t seed = KindSeed(kind, options.seed);
  switch (kind) {
    case TextureKind::kFloorTiles: FloorTiles(&img, seed); break;
    case TextureKind::kConcrete: Concrete(&img, seed); break;
    case TextureKind::kPlaster: Plaster(&img, seed); break;
    case TextureKind::kCeiling: Ceiling(&img, seed); break;
    case TextureKind::kWood: Wood(&img, seed); break;
    case TextureKind::kFabric: Fabric(&img, seed); break;
    case TextureKind::kPoster: Poster(&img, seed); break;
    case TextureKind::kCardboard: Cardboard(&img, seed); break;
    case TextureKind::kRubber: Rubber(&img, seed); break;
    case TextureKind::kPaint: Paint(&img, seed); break;
    case TextureKind::kFineNoise: FineNoise(&img, seed); break;
    case TextureKind::kCoarseFlecks: CoarseFlecks(&img, seed); break;
    case TextureKind::kPlanks: Planks(&img, seed); break;
    case TextureKind::kCarpet: Carpet(&img, seed); break;
    case TextureKind::kLowContrast: LowContrast(&img, seed); break;
  }
  return img;
}

void AdjustContrast(cv::Mat* rgb, double contrast) {
  WS_CHECK(rgb->type() == CV_8UC3 && !rgb->empty(), "AdjustContrast needs a CV_8UC3 image");
  const cv::Scalar mean = cv::mean(*rgb);
  for (int r = 0; r < rgb->rows; ++r)
    for (int c = 0; c < rgb->cols; ++c) {
      cv::Vec3b& px = rgb->at<cv::Vec3b>(r, c);
      for (int k = 0; k < 3; ++k) px[k] = Clamp8(mean[k] + contrast * (px[k] - mean[k]));
    }
}

std::vector<uint8_t> EncodePngRgb(const cv::Mat& rgb) {
  WS_CHECK(rgb.type() == CV_8UC3 && !rgb.empty(), "EncodePngRgb needs a CV_8UC3 image");
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<uint8_t> bytes;
  const std::vector<int> params = {cv::IMWRITE_PNG_COMPRESSION, 9, cv::IMWRITE_PNG_STRATEGY,
                                   cv::IMWRITE_PNG_STRATEGY_DEFAULT};
  WS_CHECK(cv::imencode(".png", bgr, bytes, params), "PNG encoding failed");
  return bytes;
}

double SrgbToLinear(int code) {
  const double c = code / 255.0;
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

double MeanLinearLuminance(const cv::Mat& rgb) {
  WS_CHECK(rgb.type() == CV_8UC3 && !rgb.empty(), "MeanLinearLuminance needs a CV_8UC3 image");
  double lut[256];
  for (int i = 0; i < 256; ++i) lut[i] = SrgbToLinear(i);
  double sum = 0.0;
  for (int r = 0; r < rgb.rows; ++r)
    for (int c = 0; c < rgb.cols; ++c) {
      const cv::Vec3b& px = rgb.at<cv::Vec3b>(r, c);
      sum += 0.2126 * lut[px[0]] + 0.7152 * lut[px[1]] + 0.0722 * lut[px[2]];
    }
  return sum / (static_cast<double>(rgb.rows) * rgb.cols);
}

}  // namespace wheelsight::scenes
