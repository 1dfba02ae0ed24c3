// Pass 1 of the Kinect's analytic mode, per pixel: the reading that would be
// taken from it, as (true raw disparity, axial sigma to add in raw units,
// lateral sigma in px), sigma_add < 0 where no reading is possible. Three
// implementations of the same IEEE single-precision operations in the same
// order (scalar, SSE2 four pixels, AVX2 eight pixels; no FMA contraction),
// so all give the same bits; the fastest the CPU supports is chosen at run
// time, and tests compare them on real frames.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "sim/simd_avx2.h"

namespace wheelsight::sensors {

struct KinectOptions;

// The constants of the per-pixel model, as float (derived from KinectOptions).
struct AnalyticCellParams {
  float proj_x = 0;          // projector x in the rig (baseline, m)
  float cos_max_theta = 0;   // cos(analytic_max_incidence_deg)
  float dot_scale = 0;       // projector_peak_dn x the pattern's mean brightness
  float ambient_ir = 0, saturation = 0;
  float read2 = 0;           // read_noise_dn^2
  float inv_e = 0;           // 1 / electrons_per_dn
  float specular_return = 0;
  float min_snr = 0;
  float half_pi = 0;
  float ax_a = 0, ax_b = 0, ax_c = 0, ax_d = 0;  // Nguyen axial terms
  float lat_e = 0, lat_g = 0;                    // Nguyen lateral terms
  float noise_scale = 0;
  float raw_fb = 0;          // raw = doff - raw_fb / z
  float doff = 0;
  static AnalyticCellParams From(const KinectOptions& options, double pattern_mean_brightness);
};

enum class AnalyticSimd { kScalar, kSse2, kAvx2, kBest };

// True when the CPU runs the AVX2 paths (sim/simd_avx2.h).
using sim::CpuHasAvx2;

// One row of w pixels: P, N (CV_32FC3 rows, rig frame), albedo, material
// flags (bit 0 specular), lit (projector visibility) -> cells C (3 floats a pixel).
void AnalyticCellsRow(const AnalyticCellParams& params, const cv::Vec3f* P, const cv::Vec3f* N, const float* A,
                      const uint8_t* F, const uint8_t* L, int w, cv::Vec3f* C, AnalyticSimd simd = AnalyticSimd::kBest);

}  // namespace wheelsight::sensors

namespace wheelsight::sensors {

class NormalTable;

// Pass 2, one row v of the output over pixels [u_begin, u_end): the lateral
// noise (the reading comes from the pixel displaced by sigma_L N(0,1) in u
// and v, nearest neighbour, clamped to the image), then the axial noise of
// that pixel, rounded to the 11-bit code (1/8 px); codes whose depth_of_code
// is 0 (out of range) and cells without a reading leave raw/depth untouched.
// cells: the whole h x w CV_32FC3 of pass 1. Scalar reference and an AVX2
// path (4 pixels, the 64-bit hash in 64-bit lanes, gathers), the same bits.
void AnalyticNoiseRow(const cv::Mat& cells, int v, int u_begin, int u_end, uint64_t key, const NormalTable& normals,
                      const float* depth_of_code, uint16_t* raw, float* depth, AnalyticSimd simd = AnalyticSimd::kBest);

}  // namespace wheelsight::sensors
