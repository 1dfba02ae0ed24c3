#include "sensors/kinect_register_row.h"

#include <algorithm>
#include <cstring>

#include <Eigen/Dense>
#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define WS_HAVE_AVX2_PATH 1
#endif

#include "sensors/kinect_analytic_cells.h"  // CpuHasAvx2
#include "sensors/kinect_round.h"

namespace wheelsight::sensors {
namespace {

void RowScalar(const RegisterRowParams& k, const float* d, const float* ray, int u, int w, int32_t* cell,
               uint32_t* bits_out, int* lo, int* hi) {
  for (; u < w; ++u) {
    cell[u] = -1;
    if (!(d[u] > 0)) continue;
    const Eigen::Vector3d p = k.rotation * (Eigen::Vector3d(ray[2 * u], ray[2 * u + 1], 1.0) * d[u]) + k.translation;
    if (p.z() <= 0) continue;
    // Pinhole projection, then lround: the pixel is inside exactly when the
    // coordinate lies in (-0.5, size - 0.5).
    const Eigen::Vector2d px(k.fx * (p.x() / p.z()) + k.cx, k.fy * (p.y() / p.z()) + k.cy);
    if (!(px.x() > -0.5 && px.x() < k.width - 0.5 && px.y() > -0.5 && px.y() < k.height - 0.5)) continue;
    const int x = RoundNonNegative(std::max(0.0, px.x())), y = RoundNonNegative(std::max(0.0, px.y()));
    const float z = static_cast<float>(p.z());
    std::memcpy(&bits_out[u], &z, sizeof z);
    cell[u] = y * k.width + x;
    *lo = std::min(*lo, y);
    *hi = std::max(*hi, y);
  }
}

#ifdef WS_HAVE_AVX2_PATH
// RoundNonNegative of 4 doubles (already >= 0) as int32 lanes.
__attribute__((target("avx2"))) inline __m128i Round4(__m256d x) {
  const __m128i i = _mm256_cvttpd_epi32(_mm256_add_pd(x, _mm256_set1_pd(0.5)));
  const __m256d up = _mm256_cmp_pd(_mm256_sub_pd(_mm256_cvtepi32_pd(i), x), _mm256_set1_pd(0.5), _CMP_GT_OQ);
  // The double mask's lanes (all ones or zeros) narrowed to int32: -1 or 0, added.
  const __m128i up32 = _mm256_cvtpd_epi32(_mm256_and_pd(up, _mm256_set1_pd(-1.0)));
  return _mm_add_epi32(i, up32);
}

// Four pixels at a time; returns the first pixel not done. Eigen's 3x3 x 3
// product sums rows 0 and 1 as (a0 + a1) + a2 (its packet path) and row 2
// as a0 + (a1 + a2) (its scalar reduction); reproduced here.
__attribute__((target("avx2"))) int RowAvx2(const RegisterRowParams& k, const float* d, const float* ray, int w,
                                            int32_t* cell, uint32_t* bits_out, int* lo, int* hi) {
  const Eigen::Matrix3d& R = k.rotation;
  const __m256d r00 = _mm256_set1_pd(R(0, 0)), r01 = _mm256_set1_pd(R(0, 1)), r02 = _mm256_set1_pd(R(0, 2));
  const __m256d r10 = _mm256_set1_pd(R(1, 0)), r11 = _mm256_set1_pd(R(1, 1)), r12 = _mm256_set1_pd(R(1, 2));
  const __m256d r20 = _mm256_set1_pd(R(2, 0)), r21 = _mm256_set1_pd(R(2, 1)), r22 = _mm256_set1_pd(R(2, 2));
  const __m256d t0 = _mm256_set1_pd(k.translation.x()), t1 = _mm256_set1_pd(k.translation.y());
  const __m256d t2 = _mm256_set1_pd(k.translation.z());
  const __m256d fx = _mm256_set1_pd(k.fx), fy = _mm256_set1_pd(k.fy), cx = _mm256_set1_pd(k.cx), cy = _mm256_set1_pd(k.cy);
  const __m256d zero = _mm256_setzero_pd(), minus_half = _mm256_set1_pd(-0.5);
  const __m256d x_max = _mm256_set1_pd(k.width - 0.5), y_max = _mm256_set1_pd(k.height - 0.5);
  const __m128i width = _mm_set1_epi32(k.width);
  __m128i lo4 = _mm_set1_epi32(*lo), hi4 = _mm_set1_epi32(*hi);
  int u = 0;
  for (; u + 4 <= w; u += 4) {
    const __m128 d4 = _mm_loadu_ps(d + u);
    const __m128 a = _mm_loadu_ps(ray + 2 * u), b = _mm_loadu_ps(ray + 2 * u + 4);
    const __m256d dd = _mm256_cvtps_pd(d4);
    const __m256d x = _mm256_mul_pd(_mm256_cvtps_pd(_mm_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0))), dd);
    const __m256d y = _mm256_mul_pd(_mm256_cvtps_pd(_mm_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1))), dd);
    const __m256d z = _mm256_mul_pd(_mm256_set1_pd(1.0), dd);
    const __m256d p0 = _mm256_add_pd(
        _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(r00, x), _mm256_mul_pd(r01, y)), _mm256_mul_pd(r02, z)), t0);
    const __m256d p1 = _mm256_add_pd(
        _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(r10, x), _mm256_mul_pd(r11, y)), _mm256_mul_pd(r12, z)), t1);
    const __m256d p2 = _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(r20, x), _mm256_add_pd(_mm256_mul_pd(r21, y), _mm256_mul_pd(r22, z))), t2);
    const __m256d qx = _mm256_add_pd(_mm256_mul_pd(fx, _mm256_div_pd(p0, p2)), cx);
    const __m256d qy = _mm256_add_pd(_mm256_mul_pd(fy, _mm256_div_pd(p1, p2)), cy);
    // d > 0 (float compare, as a double it is the same), !(p2 <= 0), inside.
    __m256d ok = _mm256_and_pd(_mm256_cmp_pd(dd, zero, _CMP_GT_OQ), _mm256_cmp_pd(p2, zero, _CMP_NLE_UQ));
    ok = _mm256_and_pd(ok, _mm256_and_pd(_mm256_cmp_pd(qx, minus_half, _CMP_GT_OQ), _mm256_cmp_pd(qx, x_max, _CMP_LT_OQ)));
    ok = _mm256_and_pd(ok, _mm256_and_pd(_mm256_cmp_pd(qy, minus_half, _CMP_GT_OQ), _mm256_cmp_pd(qy, y_max, _CMP_LT_OQ)));
    const int ok_bits = _mm256_movemask_pd(ok);
    if (ok_bits == 0) {
      _mm_storeu_si128(reinterpret_cast<__m128i*>(cell + u), _mm_set1_epi32(-1));
      continue;
    }
    // std::max(0.0, q) = (0 < q) ? q : 0; maxpd(q, 0) returns 0 exactly when !(q > 0).
    // Lanes outside `ok` are masked to 0 first (no conversion of wild values).
    const __m128i ix = Round4(_mm256_max_pd(_mm256_and_pd(ok, qx), zero));
    const __m128i iy = Round4(_mm256_max_pd(_mm256_and_pd(ok, qy), zero));
    const __m128i ok32 = _mm256_cvtpd_epi32(_mm256_and_pd(ok, _mm256_set1_pd(-1.0)));  // -1 / 0
    const __m128i c = _mm_add_epi32(_mm_mullo_epi32(iy, width), ix);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(cell + u), _mm_or_si128(_mm_and_si128(ok32, c), _mm_andnot_si128(ok32, _mm_set1_epi32(-1))));
    const __m128 zf = _mm256_cvtpd_ps(p2);
    alignas(16) uint32_t zb[4];
    _mm_store_ps(reinterpret_cast<float*>(zb), zf);
    for (int j = 0; j < 4; ++j) {
      if ((ok_bits >> j) & 1) bits_out[u + j] = zb[j];
    }
    lo4 = _mm_min_epi32(lo4, _mm_or_si128(_mm_and_si128(ok32, iy), _mm_andnot_si128(ok32, _mm_set1_epi32(k.height))));
    hi4 = _mm_max_epi32(hi4, _mm_or_si128(_mm_and_si128(ok32, iy), _mm_andnot_si128(ok32, _mm_set1_epi32(-1))));
  }
  alignas(16) int32_t l[4], h[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(l), lo4);
  _mm_store_si128(reinterpret_cast<__m128i*>(h), hi4);
  *lo = std::min(std::min(l[0], l[1]), std::min(l[2], l[3]));
  *hi = std::max(std::max(h[0], h[1]), std::max(h[2], h[3]));
  return u;
}
#endif

}  // namespace

void RegisterRow(const RegisterRowParams& params, const float* d, const float* ray_xy, int w, int32_t* cell,
                 uint32_t* bits, int* lo, int* hi, bool use_avx2) {
  *lo = params.height;
  *hi = -1;
  int u = 0;
#ifdef WS_HAVE_AVX2_PATH
  if (use_avx2 && CpuHasAvx2()) u = RowAvx2(params, d, ray_xy, w, cell, bits, lo, hi);
#endif
  RowScalar(params, d, ray_xy, u, w, cell, bits, lo, hi);
}

}  // namespace wheelsight::sensors
