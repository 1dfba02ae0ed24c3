// What the run-time dispatched AVX2 paths of sim/ and sensors/ share: the
// CPU test, and moves between eight consecutive 3-float records (array of
// structures: x0 y0 z0 x1 ...) and three 8-lane registers (x, y, z), pure
// data moves (the bits are unchanged). The moves exist on x86-64 GCC/Clang
// only; CpuHasAvx2() is false elsewhere.
#pragma once

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#endif

namespace wheelsight::sim {

// True when this CPU runs AVX2 code (functions built with target("avx2")).
inline bool CpuHasAvx2() {
#if defined(__GNUC__) && defined(__x86_64__)
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}

}  // namespace wheelsight::sim

#if defined(__GNUC__) && defined(__x86_64__)
namespace wheelsight::sim {

// 8 consecutive Vec3f (24 floats) to x, y, z lanes: three pairs of 128-bit
// loads and five in-lane shuffles (lower half pixels 0-3, upper 4-7).
__attribute__((target("avx2"))) inline void LoadSoa8(const float* p, __m256* x, __m256* y, __m256* z) {
  const __m256 m03 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p)), _mm_loadu_ps(p + 12), 1);
  const __m256 m14 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + 4)), _mm_loadu_ps(p + 16), 1);
  const __m256 m25 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + 8)), _mm_loadu_ps(p + 20), 1);
  const __m256 xy = _mm256_shuffle_ps(m14, m25, _MM_SHUFFLE(2, 1, 3, 2));  // x2 y2 x3 y3
  const __m256 yz = _mm256_shuffle_ps(m03, m14, _MM_SHUFFLE(1, 0, 2, 1));  // y0 z0 y1 z1
  *x = _mm256_shuffle_ps(m03, xy, _MM_SHUFFLE(2, 0, 3, 0));
  *y = _mm256_shuffle_ps(yz, xy, _MM_SHUFFLE(3, 1, 2, 0));
  *z = _mm256_shuffle_ps(yz, m25, _MM_SHUFFLE(3, 0, 3, 1));
}

// The inverse: x, y, z lanes to 8 consecutive Vec3f.
__attribute__((target("avx2"))) inline void StoreAos8(float* p, __m256 x, __m256 y, __m256 z) {
  const __m256 t0 = _mm256_shuffle_ps(x, y, _MM_SHUFFLE(2, 0, 2, 0));  // x0 x2 y0 y2
  const __m256 t2 = _mm256_shuffle_ps(z, x, _MM_SHUFFLE(3, 1, 2, 0));  // z0 z2 x1 x3
  const __m256 t4 = _mm256_shuffle_ps(y, z, _MM_SHUFFLE(3, 1, 3, 1));  // y1 y3 z1 z3
  const __m256 o0 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(2, 0, 2, 0));  // x0 y0 z0 x1
  const __m256 o1 = _mm256_shuffle_ps(t4, t0, _MM_SHUFFLE(3, 1, 2, 0));  // y1 z1 x2 y2
  const __m256 o2 = _mm256_shuffle_ps(t2, t4, _MM_SHUFFLE(3, 1, 3, 1));  // z2 x3 y3 z3
  _mm_storeu_ps(p, _mm256_castps256_ps128(o0));
  _mm_storeu_ps(p + 4, _mm256_castps256_ps128(o1));
  _mm_storeu_ps(p + 8, _mm256_castps256_ps128(o2));
  _mm_storeu_ps(p + 12, _mm256_extractf128_ps(o0, 1));
  _mm_storeu_ps(p + 16, _mm256_extractf128_ps(o1, 1));
  _mm_storeu_ps(p + 20, _mm256_extractf128_ps(o2, 1));
}

}  // namespace wheelsight::sim

#endif
