#include "sensors/kinect_analytic_cells.h"

#include <algorithm>
#include <cmath>

#include <emmintrin.h>
#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define WS_HAVE_AVX2_PATH 1
#endif

#include "sensors/kinect_acos.h"
#include "sensors/kinect_random.h"
#include "sensors/kinect_round.h"
#include "sensors/kinect_v1.h"
#include "sim/simd_avx2.h"

namespace wheelsight::sensors {

AnalyticCellParams AnalyticCellParams::From(const KinectOptions& o, double pattern_mean_brightness) {
  const KinectCalibration& cal = o.calibration;
  AnalyticCellParams p;
  p.proj_x = static_cast<float>(cal.baseline_m);
  p.cos_max_theta = static_cast<float>(std::cos(o.analytic_max_incidence_deg * M_PI / 180.0));
  p.dot_scale = static_cast<float>(o.ir.projector_peak_dn * pattern_mean_brightness);
  p.ambient_ir = static_cast<float>(o.ir.ambient_ir);
  p.saturation = static_cast<float>(o.ir.saturation_dn);
  p.read2 = static_cast<float>(o.ir.read_noise_dn * o.ir.read_noise_dn);
  p.inv_e = static_cast<float>(1.0 / o.ir.electrons_per_dn);
  p.specular_return = static_cast<float>(o.ir.specular_return);
  p.min_snr = static_cast<float>(o.analytic_min_snr);
  p.half_pi = static_cast<float>(0.5 * M_PI);
  p.ax_a = static_cast<float>(o.nguyen_axial_a_m);
  p.ax_b = static_cast<float>(o.nguyen_axial_b_per_m);
  p.ax_c = static_cast<float>(o.nguyen_axial_c_m);
  p.ax_d = static_cast<float>(o.nguyen_axial_d_m);
  p.lat_e = static_cast<float>(o.nguyen_lateral_e_px);
  p.lat_g = static_cast<float>(o.nguyen_lateral_g_px);
  p.noise_scale = static_cast<float>(o.analytic_noise_scale);
  p.raw_fb = static_cast<float>(cal.raw_per_px * cal.FocalBaseline());
  p.doff = static_cast<float>(cal.raw_at_infinity);
  return p;
}


namespace {

// One pixel, scalar: the reference. The SSE2 and AVX2 paths perform exactly
// these IEEE operations in the same order, lane by lane; vector
// add/mul/div/sqrt round as their scalar forms, max/compare-and-select
// reproduce std::max/std::clamp including signed zeros and NaN, and acos is
// AcosF (kinect_acos.h: glibc's acosf algorithm) per lane, or AcosF8 with
// its bits, so all give the same bits.
inline cv::Vec3f Cell(const AnalyticCellParams& k, const cv::Vec3f& p, const cv::Vec3f& n, float albedo, uint8_t flags,
                      uint8_t lit) {
  const cv::Vec3f none(0.0f, -1.0f, 0.0f);
  if (!(p[2] > 0) || !lit) return none;
  const bool specular = flags & 1u;
  if (specular && !(k.specular_return > 0)) return none;
  // theta: between the normal and the viewing ray.
  const float cos_view = std::clamp(-(n[0] * p[0] + n[1] * p[1] + n[2] * p[2]) /
                                        std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]), -1.0f, 1.0f);
  if (cos_view < k.cos_max_theta) return none;
  // The IR model's expected dot contrast and noise (FormIrImage's, without speckle).
  const float qx = p[0] - k.proj_x, qy = p[1], qz = p[2];
  const float r2 = qx * qx + qy * qy + qz * qz;
  const float cos_p = std::max(0.0f, -(n[0] * qx + n[1] * qy + n[2] * qz) / std::sqrt(r2));
  float dot = k.dot_scale * albedo * cos_p / r2;
  const float ambient = k.ambient_ir * albedo;
  if (ambient >= k.saturation) return none;
  const float noise = std::sqrt(k.read2 + (dot + ambient) * k.inv_e);
  if (specular) dot *= k.specular_return;
  if (!(dot >= k.min_snr * noise)) return none;
  const float theta = AcosF(cos_view);
  const float t = theta / (k.half_pi - theta);
  const float z = p[2];
  // Axial noise (Nguyen et al. 2012) in raw units; the 1/8-px rounding
  // adds 1/12 raw^2 of variance, deducted so the total matches Nguyen's.
  const float sigma_z = k.ax_a + k.ax_b * (z - k.ax_c) * (z - k.ax_c) + k.ax_d / std::sqrt(z) * t * t;
  const float sigma_raw = k.noise_scale * sigma_z * k.raw_fb / (z * z);
  const float sigma_add = std::sqrt(std::max(0.0f, sigma_raw * sigma_raw - 1.0f / 12.0f));
  return cv::Vec3f(k.doff - k.raw_fb / z, sigma_add, k.noise_scale * (k.lat_e + k.lat_g * t));
}

void RowScalar(const AnalyticCellParams& k, const cv::Vec3f* P, const cv::Vec3f* N, const float* A, const uint8_t* F,
               const uint8_t* L, int u, int w, cv::Vec3f* C) {
  for (; u < w; ++u) C[u] = Cell(k, P[u], N[u], A[u], F[u], L[u]);
}

// Four pixels at a time; returns the first pixel not done.
int RowSse2(const AnalyticCellParams& k, const cv::Vec3f* P, const cv::Vec3f* N, const float* A, const uint8_t* F,
            const uint8_t* L, int w, cv::Vec3f* C) {
  const bool specular_returns = k.specular_return > 0;
  const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f), minus_one = _mm_set1_ps(-1.0f);
  const __m128 sign = _mm_set1_ps(-0.0f);
  auto select = [](__m128 mask, __m128 a, __m128 b) { return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b)); };
  int u = 0;
  for (; u + 4 <= w; u += 4) {
    const __m128 px = _mm_setr_ps(P[u][0], P[u + 1][0], P[u + 2][0], P[u + 3][0]);
    const __m128 py = _mm_setr_ps(P[u][1], P[u + 1][1], P[u + 2][1], P[u + 3][1]);
    const __m128 pz = _mm_setr_ps(P[u][2], P[u + 1][2], P[u + 2][2], P[u + 3][2]);
    const __m128 nx = _mm_setr_ps(N[u][0], N[u + 1][0], N[u + 2][0], N[u + 3][0]);
    const __m128 ny = _mm_setr_ps(N[u][1], N[u + 1][1], N[u + 2][1], N[u + 3][1]);
    const __m128 nz = _mm_setr_ps(N[u][2], N[u + 1][2], N[u + 2][2], N[u + 3][2]);
    const __m128 albedo = _mm_loadu_ps(A + u);
    // Lanes that may give a reading: hit, lit, not a specular surface that returns nothing.
    alignas(16) int32_t gate[4];
    for (int j = 0; j < 4; ++j) gate[j] = (L[u + j] && (!(F[u + j] & 1u) || specular_returns)) ? -1 : 0;
    __m128 keep = _mm_and_ps(_mm_cmpgt_ps(pz, zero), _mm_load_ps(reinterpret_cast<const float*>(gate)));
    if (_mm_movemask_ps(keep) == 0) {
      for (int j = 0; j < 4; ++j) C[u + j] = cv::Vec3f(0.0f, -1.0f, 0.0f);
      continue;
    }
    const __m128 view_dot = _mm_add_ps(_mm_add_ps(_mm_mul_ps(nx, px), _mm_mul_ps(ny, py)), _mm_mul_ps(nz, pz));
    const __m128 p_len = _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(px, px), _mm_mul_ps(py, py)), _mm_mul_ps(pz, pz)));
    const __m128 cos_raw = _mm_div_ps(_mm_xor_ps(view_dot, sign), p_len);
    // std::clamp(x, -1, 1): x < -1 ? -1 : (1 < x ? 1 : x).
    const __m128 cos_view =
        select(_mm_cmplt_ps(cos_raw, minus_one), minus_one, select(_mm_cmplt_ps(one, cos_raw), one, cos_raw));
    keep = _mm_andnot_ps(_mm_cmplt_ps(cos_view, _mm_set1_ps(k.cos_max_theta)), keep);
    const __m128 qx = _mm_sub_ps(px, _mm_set1_ps(k.proj_x));
    const __m128 r2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(qx, qx), _mm_mul_ps(py, py)), _mm_mul_ps(pz, pz));
    const __m128 proj_dot = _mm_add_ps(_mm_add_ps(_mm_mul_ps(nx, qx), _mm_mul_ps(ny, py)), _mm_mul_ps(nz, pz));
    // std::max(0, x) = (0 < x) ? x : 0 = maxps(x, 0).
    const __m128 cos_p = _mm_max_ps(_mm_div_ps(_mm_xor_ps(proj_dot, sign), _mm_sqrt_ps(r2)), zero);
    __m128 dot = _mm_div_ps(_mm_mul_ps(_mm_mul_ps(_mm_set1_ps(k.dot_scale), albedo), cos_p), r2);
    const __m128 ambient = _mm_mul_ps(_mm_set1_ps(k.ambient_ir), albedo);
    keep = _mm_andnot_ps(_mm_cmpge_ps(ambient, _mm_set1_ps(k.saturation)), keep);
    const __m128 noise =
        _mm_sqrt_ps(_mm_add_ps(_mm_set1_ps(k.read2), _mm_mul_ps(_mm_add_ps(dot, ambient), _mm_set1_ps(k.inv_e))));
    alignas(16) int32_t specular_lane[4];
    for (int j = 0; j < 4; ++j) specular_lane[j] = (F[u + j] & 1u) ? -1 : 0;
    dot = select(_mm_load_ps(reinterpret_cast<const float*>(specular_lane)),
                 _mm_mul_ps(dot, _mm_set1_ps(k.specular_return)), dot);
    keep = _mm_and_ps(_mm_cmpge_ps(dot, _mm_mul_ps(_mm_set1_ps(k.min_snr), noise)), keep);
    const int keep_bits = _mm_movemask_ps(keep);
    if (keep_bits == 0) {
      for (int j = 0; j < 4; ++j) C[u + j] = cv::Vec3f(0.0f, -1.0f, 0.0f);
      continue;
    }
    alignas(16) float cos_lane[4], theta_lane[4];
    _mm_store_ps(cos_lane, cos_view);
    for (int j = 0; j < 4; ++j) theta_lane[j] = (keep_bits >> j) & 1 ? AcosF(cos_lane[j]) : 0.0f;
    const __m128 theta = _mm_load_ps(theta_lane);
    const __m128 t = _mm_div_ps(theta, _mm_sub_ps(_mm_set1_ps(k.half_pi), theta));
    const __m128 dz = _mm_sub_ps(pz, _mm_set1_ps(k.ax_c));
    const __m128 sigma_z =
        _mm_add_ps(_mm_add_ps(_mm_set1_ps(k.ax_a), _mm_mul_ps(_mm_mul_ps(_mm_set1_ps(k.ax_b), dz), dz)),
                   _mm_mul_ps(_mm_mul_ps(_mm_div_ps(_mm_set1_ps(k.ax_d), _mm_sqrt_ps(pz)), t), t));
    const __m128 sigma_raw =
        _mm_div_ps(_mm_mul_ps(_mm_mul_ps(_mm_set1_ps(k.noise_scale), sigma_z), _mm_set1_ps(k.raw_fb)), _mm_mul_ps(pz, pz));
    const __m128 sigma_add =
        _mm_sqrt_ps(_mm_max_ps(_mm_sub_ps(_mm_mul_ps(sigma_raw, sigma_raw), _mm_set1_ps(1.0f / 12.0f)), zero));
    const __m128 raw = _mm_sub_ps(_mm_set1_ps(k.doff), _mm_div_ps(_mm_set1_ps(k.raw_fb), pz));
    const __m128 lateral =
        _mm_mul_ps(_mm_set1_ps(k.noise_scale), _mm_add_ps(_mm_set1_ps(k.lat_e), _mm_mul_ps(_mm_set1_ps(k.lat_g), t)));
    alignas(16) float raw_lane[4], add_lane[4], lat_lane[4];
    _mm_store_ps(raw_lane, raw);
    _mm_store_ps(add_lane, sigma_add);
    _mm_store_ps(lat_lane, lateral);
    for (int j = 0; j < 4; ++j) {
      C[u + j] = (keep_bits >> j) & 1 ? cv::Vec3f(raw_lane[j], add_lane[j], lat_lane[j]) : cv::Vec3f(0.0f, -1.0f, 0.0f);
    }
  }
  return u;
}

#ifdef WS_HAVE_AVX2_PATH
using sim::LoadSoa8;
using sim::StoreAos8;

__attribute__((target("avx2"))) inline __m256 Select8(__m256 mask, __m256 a, __m256 b) {
  return _mm256_or_ps(_mm256_and_ps(mask, a), _mm256_andnot_ps(mask, b));
}

// Eight pixels at a time (the SSE2 path's operations, 8 lanes); returns the first pixel not done.
__attribute__((target("avx2"))) int RowAvx2(const AnalyticCellParams& k, const cv::Vec3f* P, const cv::Vec3f* N,
                                            const float* A, const uint8_t* F, const uint8_t* L, int w, cv::Vec3f* C) {
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f), minus_one = _mm256_set1_ps(-1.0f);
  const __m256 sign = _mm256_set1_ps(-0.0f);
  const __m256i ione = _mm256_set1_epi32(1), izero = _mm256_setzero_si256();
  const __m256i spec_ok = _mm256_set1_epi32(k.specular_return > 0 ? -1 : 0);
  int u = 0;
  for (; u + 8 <= w; u += 8) {
    float* out = reinterpret_cast<float*>(C + u);
    __m256 px, py, pz, nx, ny, nz;
    LoadSoa8(reinterpret_cast<const float*>(P + u), &px, &py, &pz);
    // Gate: lit and (not specular or specular surfaces return light).
    const __m256i lit = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(L + u)));
    const __m256i spec = _mm256_cmpeq_epi32(
        _mm256_and_si256(_mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(F + u))), ione), ione);
    const __m256i gate = _mm256_andnot_si256(_mm256_cmpeq_epi32(lit, izero), _mm256_or_si256(_mm256_xor_si256(spec, _mm256_set1_epi32(-1)), spec_ok));
    __m256 keep = _mm256_and_ps(_mm256_cmp_ps(pz, zero, _CMP_GT_OQ), _mm256_castsi256_ps(gate));
    if (_mm256_movemask_ps(keep) == 0) {
      StoreAos8(out, zero, minus_one, zero);
      continue;
    }
    LoadSoa8(reinterpret_cast<const float*>(N + u), &nx, &ny, &nz);
    const __m256 albedo = _mm256_loadu_ps(A + u);
    const __m256 view_dot =
        _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(nx, px), _mm256_mul_ps(ny, py)), _mm256_mul_ps(nz, pz));
    const __m256 p_len =
        _mm256_sqrt_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(px, px), _mm256_mul_ps(py, py)), _mm256_mul_ps(pz, pz)));
    const __m256 cos_raw = _mm256_div_ps(_mm256_xor_ps(view_dot, sign), p_len);
    const __m256 cos_view = Select8(_mm256_cmp_ps(cos_raw, minus_one, _CMP_LT_OQ), minus_one,
                                   Select8(_mm256_cmp_ps(one, cos_raw, _CMP_LT_OQ), one, cos_raw));
    keep = _mm256_andnot_ps(_mm256_cmp_ps(cos_view, _mm256_set1_ps(k.cos_max_theta), _CMP_LT_OQ), keep);
    const __m256 qx = _mm256_sub_ps(px, _mm256_set1_ps(k.proj_x));
    const __m256 r2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(qx, qx), _mm256_mul_ps(py, py)), _mm256_mul_ps(pz, pz));
    const __m256 proj_dot =
        _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(nx, qx), _mm256_mul_ps(ny, py)), _mm256_mul_ps(nz, pz));
    const __m256 cos_p = _mm256_max_ps(_mm256_div_ps(_mm256_xor_ps(proj_dot, sign), _mm256_sqrt_ps(r2)), zero);
    __m256 dot = _mm256_div_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(k.dot_scale), albedo), cos_p), r2);
    const __m256 ambient = _mm256_mul_ps(_mm256_set1_ps(k.ambient_ir), albedo);
    keep = _mm256_andnot_ps(_mm256_cmp_ps(ambient, _mm256_set1_ps(k.saturation), _CMP_GE_OQ), keep);
    const __m256 noise = _mm256_sqrt_ps(
        _mm256_add_ps(_mm256_set1_ps(k.read2), _mm256_mul_ps(_mm256_add_ps(dot, ambient), _mm256_set1_ps(k.inv_e))));
    dot = Select8(_mm256_castsi256_ps(spec), _mm256_mul_ps(dot, _mm256_set1_ps(k.specular_return)), dot);
    keep = _mm256_and_ps(_mm256_cmp_ps(dot, _mm256_mul_ps(_mm256_set1_ps(k.min_snr), noise), _CMP_GE_OQ), keep);
    const int keep_bits = _mm256_movemask_ps(keep);
    if (keep_bits == 0) {
      StoreAos8(out, zero, minus_one, zero);
      continue;
    }
    const __m256 theta = _mm256_and_ps(AcosF8(cos_view), keep);  // 0 where not kept
    const __m256 t = _mm256_div_ps(theta, _mm256_sub_ps(_mm256_set1_ps(k.half_pi), theta));
    const __m256 dz = _mm256_sub_ps(pz, _mm256_set1_ps(k.ax_c));
    const __m256 sigma_z = _mm256_add_ps(
        _mm256_add_ps(_mm256_set1_ps(k.ax_a), _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(k.ax_b), dz), dz)),
        _mm256_mul_ps(_mm256_mul_ps(_mm256_div_ps(_mm256_set1_ps(k.ax_d), _mm256_sqrt_ps(pz)), t), t));
    const __m256 sigma_raw = _mm256_div_ps(
        _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(k.noise_scale), sigma_z), _mm256_set1_ps(k.raw_fb)),
        _mm256_mul_ps(pz, pz));
    const __m256 sigma_add = _mm256_sqrt_ps(
        _mm256_max_ps(_mm256_sub_ps(_mm256_mul_ps(sigma_raw, sigma_raw), _mm256_set1_ps(1.0f / 12.0f)), zero));
    const __m256 raw = _mm256_sub_ps(_mm256_set1_ps(k.doff), _mm256_div_ps(_mm256_set1_ps(k.raw_fb), pz));
    const __m256 lateral = _mm256_mul_ps(_mm256_set1_ps(k.noise_scale),
                                         _mm256_add_ps(_mm256_set1_ps(k.lat_e), _mm256_mul_ps(_mm256_set1_ps(k.lat_g), t)));
    StoreAos8(out, Select8(keep, raw, zero), Select8(keep, sigma_add, minus_one), Select8(keep, lateral, zero));
  }
  return u;
}
#endif

}  // namespace

void AnalyticCellsRow(const AnalyticCellParams& params, const cv::Vec3f* P, const cv::Vec3f* N, const float* A,
                      const uint8_t* F, const uint8_t* L, int w, cv::Vec3f* C, AnalyticSimd simd) {
  if (simd == AnalyticSimd::kBest) simd = CpuHasAvx2() ? AnalyticSimd::kAvx2 : AnalyticSimd::kSse2;
  int u = 0;
#ifdef WS_HAVE_AVX2_PATH
  if (simd == AnalyticSimd::kAvx2 && CpuHasAvx2()) u = RowAvx2(params, P, N, A, F, L, w, C);
#endif
  if (simd == AnalyticSimd::kSse2) u = RowSse2(params, P, N, A, F, L, w, C);
  RowScalar(params, P, N, A, F, L, u, w, C);
}

}  // namespace wheelsight::sensors

namespace wheelsight::sensors {
namespace {

constexpr float kNoReadingF = 2047;

void NoiseScalar(const cv::Mat& cells, int v, int u, int u_end, uint64_t key, const NormalTable& normals,
                 const float* depth_of_code, uint16_t* raw, float* depth) {
  const int w = cells.cols, h = cells.rows;
  const cv::Vec3f* C = cells.ptr<cv::Vec3f>(v);
  for (; u < u_end; ++u) {
    if (C[u][1] < 0) continue;
    float z4[4];
    normals.Four(key, static_cast<uint64_t>(v) * w + u, z4);
    const float sigma_l = C[u][2];
    // (lround of a negative shift clamps to 0 all the same.)
    const int us = std::min(RoundNonNegative(std::max(0.0f, u + sigma_l * z4[0])), w - 1);
    const int vs = std::min(RoundNonNegative(std::max(0.0f, v + sigma_l * z4[1])), h - 1);
    const cv::Vec3f& source = cells.at<cv::Vec3f>(vs, us);
    if (source[1] < 0) continue;
    const float raw_noisy = source[0] + source[1] * z4[2];
    if (!(raw_noisy > -0.5f && raw_noisy < kNoReadingF - 0.5f)) continue;  // lround outside [0, 2046]
    const int code = RoundNonNegative(std::max(0.0f, raw_noisy));
    const float z = depth_of_code[code];
    if (!(z > 0)) continue;  // out of range
    raw[u] = static_cast<uint16_t>(code);
    depth[u] = z;
  }
}

#ifdef WS_HAVE_AVX2_PATH
// x * c mod 2^64 in four 64-bit lanes (AVX2 has no 64-bit multiply).
__attribute__((target("avx2"))) inline __m256i Mul64(__m256i x, uint64_t c) {
  const __m256i c_lo = _mm256_set1_epi64x(static_cast<int64_t>(c & 0xFFFFFFFFull));
  const __m256i c_hi = _mm256_set1_epi64x(static_cast<int64_t>(c >> 32));
  const __m256i lo = _mm256_mul_epu32(x, c_lo);
  const __m256i cross = _mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(x, 32), c_lo), _mm256_mul_epu32(x, c_hi));
  return _mm256_add_epi64(lo, _mm256_slli_epi64(cross, 32));
}
__attribute__((target("avx2"))) inline __m256i Mix64x4(__m256i x) {
  x = _mm256_add_epi64(x, _mm256_set1_epi64x(static_cast<int64_t>(0x9E3779B97F4A7C15ULL)));
  x = Mul64(_mm256_xor_si256(x, _mm256_srli_epi64(x, 30)), 0xBF58476D1CE4E5B9ULL);
  x = Mul64(_mm256_xor_si256(x, _mm256_srli_epi64(x, 27)), 0x94D049BB133111EBULL);
  return _mm256_xor_si256(x, _mm256_srli_epi64(x, 31));
}
// RoundNonNegative of 4 floats (>= 0) as int32 lanes.
__attribute__((target("avx2"))) inline __m128i Round4f(__m128 x) {
  const __m128i i = _mm_cvttps_epi32(_mm_add_ps(x, _mm_set1_ps(0.5f)));
  const __m128 up = _mm_cmpgt_ps(_mm_sub_ps(_mm_cvtepi32_ps(i), x), _mm_set1_ps(0.5f));
  return _mm_add_epi32(i, _mm_castps_si128(up));
}

// Four pixels at a time; returns the first pixel not done.
__attribute__((target("avx2"))) int NoiseAvx2(const cv::Mat& cells, int v, int u, int u_end, uint64_t key,
                                              const NormalTable& normals, const float* depth_of_code, uint16_t* raw,
                                              float* depth) {
  const int w = cells.cols, h = cells.rows;
  const float* C = cells.ptr<float>(v);
  const float* all = cells.ptr<float>(0);
  const float* table = normals.data();
  constexpr uint64_t kG = 0x9E3779B97F4A7C15ULL;
  const __m256i key4 = _mm256_set1_epi64x(static_cast<int64_t>(key));
  const __m256i step = _mm256_set1_epi64x(static_cast<int64_t>(4 * kG));
  const uint64_t first = (static_cast<uint64_t>(v) * w + u) * kG;
  __m256i m = _mm256_setr_epi64x(static_cast<int64_t>(first), static_cast<int64_t>(first + kG),
                                 static_cast<int64_t>(first + 2 * kG), static_cast<int64_t>(first + 3 * kG));
  const __m256i mask16 = _mm256_set1_epi64x(0xFFFF);
  const __m128i lane3 = _mm_setr_epi32(0, 3, 6, 9);
  const __m128 zero = _mm_setzero_ps();
  const __m128i w_max = _mm_set1_epi32(w - 1), h_max = _mm_set1_epi32(h - 1), width = _mm_set1_epi32(w);
  for (; u + 4 <= u_end; u += 4, m = _mm256_add_epi64(m, step)) {
    const float* c = C + 3 * u;
    const __m128 add = _mm_i32gather_ps(c + 1, lane3, 4);
    __m128 ok = _mm_cmpnlt_ps(add, zero);  // !(C[u][1] < 0)
    if (_mm_movemask_ps(ok) == 0) continue;
    const __m128 sigma_l = _mm_i32gather_ps(c + 2, lane3, 4);
    const __m256i bits = Mix64x4(_mm256_xor_si256(key4, m));
    const __m128 z0 = _mm256_i64gather_ps(table, _mm256_and_si256(bits, mask16), 4);
    const __m128 z1 = _mm256_i64gather_ps(table, _mm256_and_si256(_mm256_srli_epi64(bits, 16), mask16), 4);
    const __m128 z2 = _mm256_i64gather_ps(table, _mm256_and_si256(_mm256_srli_epi64(bits, 32), mask16), 4);
    const __m128 uf = _mm_cvtepi32_ps(_mm_add_epi32(_mm_set1_epi32(u), _mm_setr_epi32(0, 1, 2, 3)));
    const __m128 vf = _mm_set1_ps(static_cast<float>(v));
    // std::max(0, x) = maxps(x, 0), then RoundNonNegative, then std::min with the last index.
    const __m128i us = _mm_min_epi32(Round4f(_mm_max_ps(_mm_add_ps(uf, _mm_mul_ps(sigma_l, z0)), zero)), w_max);
    const __m128i vs = _mm_min_epi32(Round4f(_mm_max_ps(_mm_add_ps(vf, _mm_mul_ps(sigma_l, z1)), zero)), h_max);
    // Lanes without a reading read cell 0 (a valid address; masked out below).
    const __m128i at = _mm_and_si128(_mm_castps_si128(ok), _mm_mullo_epi32(_mm_add_epi32(_mm_mullo_epi32(vs, width), us), _mm_set1_epi32(3)));
    // Each displaced cell's first two floats in one 64-bit gather, then split.
    const __m256 pair = _mm256_permutevar8x32_ps(
        _mm256_castsi256_ps(_mm256_i32gather_epi64(reinterpret_cast<const long long*>(all), at, 4)),
        _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7));
    const __m128 s0 = _mm256_castps256_ps128(pair);
    const __m128 s1 = _mm256_extractf128_ps(pair, 1);
    ok = _mm_and_ps(ok, _mm_cmpnlt_ps(s1, zero));
    const __m128 raw_noisy = _mm_add_ps(s0, _mm_mul_ps(s1, z2));
    ok = _mm_and_ps(ok, _mm_and_ps(_mm_cmpgt_ps(raw_noisy, _mm_set1_ps(-0.5f)),
                                   _mm_cmplt_ps(raw_noisy, _mm_set1_ps(kNoReadingF - 0.5f))));
    const __m128i code = _mm_and_si128(_mm_castps_si128(ok), Round4f(_mm_max_ps(raw_noisy, zero)));
    const __m128 z = _mm_i32gather_ps(depth_of_code, code, 4);
    ok = _mm_and_ps(ok, _mm_cmpgt_ps(z, zero));
    const int ok_bits = _mm_movemask_ps(ok);
    if (ok_bits == 0) continue;
    alignas(16) int32_t code_lane[4];
    alignas(16) float z_lane[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(code_lane), code);
    _mm_store_ps(z_lane, z);
    for (int j = 0; j < 4; ++j) {
      if ((ok_bits >> j) & 1) {
        raw[u + j] = static_cast<uint16_t>(code_lane[j]);
        depth[u + j] = z_lane[j];
      }
    }
  }
  return u;
}
#endif

}  // namespace

void AnalyticNoiseRow(const cv::Mat& cells, int v, int u_begin, int u_end, uint64_t key, const NormalTable& normals,
                      const float* depth_of_code, uint16_t* raw, float* depth, AnalyticSimd simd) {
  if (simd == AnalyticSimd::kBest) simd = CpuHasAvx2() ? AnalyticSimd::kAvx2 : AnalyticSimd::kScalar;
  int u = u_begin;
#ifdef WS_HAVE_AVX2_PATH
  if (simd == AnalyticSimd::kAvx2 && CpuHasAvx2()) u = NoiseAvx2(cells, v, u, u_end, key, normals, depth_of_code, raw, depth);
#endif
  NoiseScalar(cells, v, u, u_end, key, normals, depth_of_code, raw, depth);
}

}  // namespace wheelsight::sensors
