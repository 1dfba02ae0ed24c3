#include "sensors/kinect_rgb_noise.h"

#include <algorithm>

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define WS_HAVE_AVX2_PATH 1
#endif

#include "sensors/kinect_analytic_cells.h"  // CpuHasAvx2
#include "sensors/kinect_round.h"

namespace wheelsight::sensors {
namespace {

void RowScalar(uint8_t* row, int u, int width, int v, uint64_t key, const NormalTable& normals, const float* sigma) {
  for (; u < width; ++u) {
    float n[4];
    normals.Four(key, static_cast<uint64_t>(v) * width + u, n);
    uint8_t* px = row + 3 * u;
    for (int c = 0; c < 3; ++c) {
      const float value = px[c];
      const float noisy = value + sigma[px[c]] * n[c];
      px[c] = static_cast<uint8_t>(RoundNonNegative(std::min(255.0f, std::max(0.0f, noisy))));
    }
  }
}

#ifdef WS_HAVE_AVX2_PATH
// Eight channels: bytes b[0..8) with their deviates n[0..8) -> rounded ints.
__attribute__((target("avx2"))) inline __m256i Noisy8(const uint8_t* b, const float* n, const float* sigma) {
  const __m256i value_i = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(b)));
  const __m256 value = _mm256_cvtepi32_ps(value_i);
  const __m256 s = _mm256_i32gather_ps(sigma, value_i, 4);
  const __m256 noisy = _mm256_add_ps(value, _mm256_mul_ps(s, _mm256_loadu_ps(n)));
  // std::max(0, x) = (0 < x) ? x : 0 = maxps(x, 0); std::min(255, x) = (x < 255) ? x : 255 = minps(x, 255).
  const __m256 x = _mm256_min_ps(_mm256_max_ps(noisy, _mm256_setzero_ps()), _mm256_set1_ps(255.0f));
  const __m256i i = _mm256_cvttps_epi32(_mm256_add_ps(x, _mm256_set1_ps(0.5f)));
  const __m256 up = _mm256_cmp_ps(_mm256_sub_ps(_mm256_cvtepi32_ps(i), x), _mm256_set1_ps(0.5f), _CMP_GT_OQ);
  return _mm256_add_epi32(i, _mm256_castps_si256(up));  // the mask is -1 where rounding went up
}

// Eight pixels (24 channels) at a time; returns the first pixel not done.
__attribute__((target("avx2"))) int RowAvx2(uint8_t* row, int width, int v, uint64_t key, const NormalTable& normals,
                                            const float* sigma) {
  int u = 0;
  for (; u + 8 <= width; u += 8) {
    alignas(32) float n[32];
    for (int j = 0; j < 8; ++j) {
      float four[4];
      normals.Four(key, static_cast<uint64_t>(v) * width + u + j, four);
      n[3 * j] = four[0];
      n[3 * j + 1] = four[1];
      n[3 * j + 2] = four[2];
    }
    uint8_t* px = row + 3 * u;
    alignas(32) int32_t out[24];
    _mm256_store_si256(reinterpret_cast<__m256i*>(out), Noisy8(px, n, sigma));
    _mm256_store_si256(reinterpret_cast<__m256i*>(out + 8), Noisy8(px + 8, n + 8, sigma));
    _mm256_store_si256(reinterpret_cast<__m256i*>(out + 16), Noisy8(px + 16, n + 16, sigma));
    for (int j = 0; j < 24; ++j) px[j] = static_cast<uint8_t>(out[j]);
  }
  return u;
}
#endif

}  // namespace

void AddRgbNoiseRow(uint8_t* row, int width, int v, uint64_t key, const NormalTable& normals, const float* sigma,
                    bool use_avx2) {
  int u = 0;
#ifdef WS_HAVE_AVX2_PATH
  if (use_avx2 && CpuHasAvx2()) u = RowAvx2(row, width, v, key, normals, sigma);
#endif
  RowScalar(row, u, width, v, key, normals, sigma);
}

}  // namespace wheelsight::sensors
