// Procedural surface textures for scenes built in code: seeded,
// deterministic (integer hashing only, no std:: distributions, so the same
// seed gives the same pixels on every platform) and seamlessly tileable
// (periodic noise), because glTF samplers repeat them across a wall.
// Stereo matching needs such texture on floors and walls.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace wheelsight::scenes {

enum class TextureKind {
  kFloorTiles,  // 2x2 terrazzo tiles with grout lines and speckle (one repeat = 2 tiles)
  kConcrete,    // grey mottled concrete with pores
  kPlaster,     // off-white plaster with low-frequency noise and grain
  kCeiling,     // acoustic ceiling tiles: white, dark pores, 2x2 grid
  kWood,        // brown wood grain along v
  kFabric,      // blue woven upholstery
  kPoster,      // light paper with coloured blocks and text-like bars
  kCardboard,   // brown corrugated cardboard
  kRubber,      // dark anti-slip rubber with raised dots (ramps)
  kPaint,       // near-white painted wood (door frames)
  // Floor and wall families of the random worlds (scenes/random_scene.h):
  kFineNoise,    // grey with pixel-scale noise and fine mottling (vinyl, fine concrete)
  kCoarseFlecks, // mid-grey with sparse large dark and light flecks (terrazzo, linoleum chips)
  kPlanks,       // wood planks: grain along u, staggered joints across v
  kCarpet,       // dense short-pile loop carpet: fine high-frequency noise with a faint pattern
  kLowContrast,  // nearly uniform: faint large-scale cloudiness only
};
const char* TextureKindName(TextureKind kind);

struct TextureOptions {
  // Edge length in pixels; a power of two so the periodic noise tiles.
  int size_px = 256;
  // Seeds every noise field; same seed -> same pixels.
  uint32_t seed = 1;
  bool Check(std::string* why) const;
};

// A size x size CV_8UC3 image in RGB order, sRGB-encoded (as glTF expects
// of baseColorTexture). WS_CHECKs the options.
cv::Mat MakeTexture(TextureKind kind, const TextureOptions& options);

// Scales every pixel's difference from the image's mean by `contrast`
// (1 = unchanged, 0 = flat), in place, clamped to 0..255.
void AdjustContrast(cv::Mat* rgb, double contrast);

// PNG bytes of an RGB image (cv::imencode, fixed compression level, so the
// bytes are deterministic for a given OpenCV/zlib build).
std::vector<uint8_t> EncodePngRgb(const cv::Mat& rgb);

// Mean linear (sRGB-decoded) Rec. 709 luminance of an sRGB RGB image, 0..1.
double MeanLinearLuminance(const cv::Mat& rgb);

// sRGB transfer function, 8-bit code -> linear 0..1.
double SrgbToLinear(int code);

}  // namespace wheelsight::scenes
