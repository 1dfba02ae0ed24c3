// acos in single precision, the same bits in scalar and AVX2 form: the
// FreeBSD/Sun fdlibm e_acosf.c algorithm (Ian Lance Taylor's float
// conversion; the rational approximation R(z) = p(z)/q(z) of Remez
// coefficients, acos(x) = pi/2 - (x + x R(x^2)) for |x| < 0.5, and
// 2 asin(sqrt((1 - x)/2)) forms beyond), step by step in float without fused
// multiply-adds. It is the algorithm of glibc's acosf on x86-64 (Debian 12,
// glibc 2.36): the two agree on every one of the 2,130,706,434 floats in
// [-1, 1] (checked exhaustively, docs/sensors/kinect.md). The Kinect model
// calls it instead of std::acos so its scalar, SSE2 and AVX2 paths agree on
// any C library.
#pragma once

#include <cstdint>
#include <cstring>

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#endif

namespace wheelsight::sensors {

namespace acos_detail {
constexpr float kPi = 3.1415925026e+00f, kPio2Hi = 1.5707962513e+00f, kPio2Lo = 7.5497894159e-08f;
constexpr float kPS0 = 1.6666667163e-01f, kPS1 = -3.2556581497e-01f, kPS2 = 2.0121252537e-01f,
                kPS3 = -4.0055535734e-02f, kPS4 = 7.9153501429e-04f, kPS5 = 3.4793309169e-05f;
constexpr float kQS1 = -2.4033949375e+00f, kQS2 = 2.0209457874e+00f, kQS3 = -6.8828397989e-01f,
                kQS4 = 7.7038154006e-02f;
inline int32_t Bits(float x) {
  int32_t i;
  std::memcpy(&i, &x, sizeof i);
  return i;
}
inline float FromBits(int32_t i) {
  float x;
  std::memcpy(&x, &i, sizeof x);
  return x;
}
inline float P(float z) { return z * (kPS0 + z * (kPS1 + z * (kPS2 + z * (kPS3 + z * (kPS4 + z * kPS5))))); }
inline float Q(float z) { return 1.0f + z * (kQS1 + z * (kQS2 + z * (kQS3 + z * kQS4))); }
}  // namespace acos_detail

inline float AcosF(float x) {
  using namespace acos_detail;
  const int32_t hx = Bits(x), ix = hx & 0x7fffffff;
  if (ix == 0x3f800000) return hx > 0 ? 0.0f : kPi + 2.0f * kPio2Lo;  // |x| = 1
  if (ix > 0x3f800000) return (x - x) / (x - x);                      // |x| > 1, NaN
  if (ix < 0x3f000000) {                                               // |x| < 0.5
    if (ix <= 0x32800000) return kPio2Hi + kPio2Lo;                    // |x| < 2^-26
    const float z = x * x;
    const float r = P(z) / Q(z);
    return kPio2Hi - (x - (kPio2Lo - x * r));
  }
  if (hx < 0) {  // x < -0.5
    const float z = (1.0f + x) * 0.5f;
    const float p = P(z), q = Q(z);
    const float s = __builtin_sqrtf(z);
    const float r = p / q;
    const float w = r * s - kPio2Lo;
    return kPi - 2.0f * (s + w);
  }
  // x > 0.5
  const float z = (1.0f - x) * 0.5f;
  const float s = __builtin_sqrtf(z);
  const float df = FromBits(Bits(s) & static_cast<int32_t>(0xfffff000));
  const float c = (z - df * df) / (s + df);
  const float r = P(z) / Q(z);
  const float w = r * s + c;
  return 2.0f * (df + w);
}

#if defined(__GNUC__) && defined(__x86_64__)
// AcosF of eight lanes: every branch computed, the lane's one selected.
__attribute__((target("avx2"))) inline __m256 AcosF8(__m256 x) {
  using namespace acos_detail;
  auto c = [](float v) __attribute__((target("avx2"))) { return _mm256_set1_ps(v); };
  auto p_of = [&](__m256 z) __attribute__((target("avx2"))) {
    __m256 p = _mm256_add_ps(c(kPS4), _mm256_mul_ps(z, c(kPS5)));
    p = _mm256_add_ps(c(kPS3), _mm256_mul_ps(z, p));
    p = _mm256_add_ps(c(kPS2), _mm256_mul_ps(z, p));
    p = _mm256_add_ps(c(kPS1), _mm256_mul_ps(z, p));
    p = _mm256_add_ps(c(kPS0), _mm256_mul_ps(z, p));
    return _mm256_mul_ps(z, p);
  };
  auto q_of = [&](__m256 z) __attribute__((target("avx2"))) {
    __m256 q = _mm256_add_ps(c(kQS3), _mm256_mul_ps(z, c(kQS4)));
    q = _mm256_add_ps(c(kQS2), _mm256_mul_ps(z, q));
    q = _mm256_add_ps(c(kQS1), _mm256_mul_ps(z, q));
    return _mm256_add_ps(c(1.0f), _mm256_mul_ps(z, q));
  };
  const __m256i hx = _mm256_castps_si256(x);
  const __m256i ix = _mm256_and_si256(hx, _mm256_set1_epi32(0x7fffffff));
  const __m256 one = c(1.0f), half = c(0.5f);
  // |x| < 0.5
  const __m256 z_small = _mm256_mul_ps(x, x);
  const __m256 r_small = _mm256_div_ps(p_of(z_small), q_of(z_small));
  const __m256 small = _mm256_sub_ps(c(kPio2Hi), _mm256_sub_ps(x, _mm256_sub_ps(c(kPio2Lo), _mm256_mul_ps(x, r_small))));
  // x < -0.5
  const __m256 z_neg = _mm256_mul_ps(_mm256_add_ps(one, x), half);
  const __m256 s_neg = _mm256_sqrt_ps(z_neg);
  const __m256 r_neg = _mm256_div_ps(p_of(z_neg), q_of(z_neg));
  const __m256 w_neg = _mm256_sub_ps(_mm256_mul_ps(r_neg, s_neg), c(kPio2Lo));
  const __m256 negative = _mm256_sub_ps(c(kPi), _mm256_mul_ps(c(2.0f), _mm256_add_ps(s_neg, w_neg)));
  // x > 0.5
  const __m256 z_pos = _mm256_mul_ps(_mm256_sub_ps(one, x), half);
  const __m256 s_pos = _mm256_sqrt_ps(z_pos);
  const __m256 df = _mm256_and_ps(s_pos, _mm256_castsi256_ps(_mm256_set1_epi32(static_cast<int32_t>(0xfffff000))));
  const __m256 cc = _mm256_div_ps(_mm256_sub_ps(z_pos, _mm256_mul_ps(df, df)), _mm256_add_ps(s_pos, df));
  const __m256 r_pos = _mm256_div_ps(p_of(z_pos), q_of(z_pos));
  const __m256 w_pos = _mm256_add_ps(_mm256_mul_ps(r_pos, s_pos), cc);
  const __m256 positive = _mm256_mul_ps(c(2.0f), _mm256_add_ps(df, w_pos));
  // Select, from the last test to the first (the scalar code's order of returns).
  const __m256i is_negative = _mm256_cmpgt_epi32(_mm256_setzero_si256(), hx);
  __m256 out = _mm256_blendv_ps(positive, negative, _mm256_castsi256_ps(is_negative));
  const __m256i below_half = _mm256_cmpgt_epi32(_mm256_set1_epi32(0x3f000000), ix);
  out = _mm256_blendv_ps(out, small, _mm256_castsi256_ps(below_half));
  const __m256i tiny = _mm256_cmpgt_epi32(_mm256_set1_epi32(0x32800001), ix);  // ix <= 0x32800000
  out = _mm256_blendv_ps(out, _mm256_add_ps(c(kPio2Hi), c(kPio2Lo)), _mm256_castsi256_ps(tiny));
  const __m256i above_one = _mm256_cmpgt_epi32(ix, _mm256_set1_epi32(0x3f800000));
  const __m256 nan = _mm256_div_ps(_mm256_sub_ps(x, x), _mm256_sub_ps(x, x));
  out = _mm256_blendv_ps(out, nan, _mm256_castsi256_ps(above_one));
  const __m256i unit = _mm256_cmpeq_epi32(ix, _mm256_set1_epi32(0x3f800000));
  const __m256 at_one = _mm256_blendv_ps(_mm256_setzero_ps(), _mm256_add_ps(c(kPi), _mm256_mul_ps(c(2.0f), c(kPio2Lo))),
                                         _mm256_castsi256_ps(is_negative));
  return _mm256_blendv_ps(out, at_one, _mm256_castsi256_ps(unit));
}
#endif

}  // namespace wheelsight::sensors
