#include "sensors/kinect_acos.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "sim/simd_avx2.h"

namespace wheelsight::sensors {
namespace {

float FromBits(uint32_t i) {
  float x;
  std::memcpy(&x, &i, sizeof x);
  return x;
}
uint32_t Bits(float x) {
  uint32_t i;
  std::memcpy(&i, &x, sizeof i);
  return i;
}

// Every 149th float of [-1, 1] (14 million), the branch edges (+-0.5, +-1,
// 2^-26) with their neighbours, and values outside the domain.
std::vector<float> Inputs() {
  std::vector<float> x;
  for (uint32_t sign : {0u, 0x80000000u}) {
    for (uint32_t m = 0; m <= 0x3f800000u; m += 149) x.push_back(FromBits(m | sign));
    for (uint32_t edge : {0x3f000000u, 0x3f800000u, 0x32800000u, 0u}) {
      for (int d = -3; d <= 3; ++d) x.push_back(FromBits((edge + d) | sign));
    }
  }
  for (float v : {1.5f, -2.0f, INFINITY, -INFINITY, NAN}) x.push_back(v);
  return x;
}

__attribute__((target("avx2"))) void AcosF8Into(const float* in, float* out) {
  _mm256_storeu_ps(out, AcosF8(_mm256_loadu_ps(in)));
}

TEST(KinectAcos, EightLanesGiveTheScalarBits) {
  if (!sim::CpuHasAvx2()) GTEST_SKIP() << "this CPU has no AVX2: only the scalar AcosF runs";
  const std::vector<float> x = Inputs();
  size_t differ = 0;
  for (size_t i = 0; i + 8 <= x.size(); i += 8) {
    float lanes[8];
    AcosF8Into(&x[i], lanes);
    for (int j = 0; j < 8; ++j) {
      const float want = AcosF(x[i + j]);
      const bool same = std::isnan(want) ? std::isnan(lanes[j]) : Bits(lanes[j]) == Bits(want);
      if (!same && ++differ <= 5) ADD_FAILURE() << "x = " << x[i + j] << ": " << lanes[j] << " vs " << want;
    }
  }
  EXPECT_EQ(differ, 0u);
}

// AcosF is glibc's acosf algorithm: on glibc 2.36 (Debian 12) the same bits
// on every input checked (and on all of [-1, 1], checked once exhaustively);
// against another C library, within one unit in the last place.
TEST(KinectAcos, MatchesTheCLibrary) {
  const std::vector<float> x = Inputs();
  size_t exact = 0, within_one_ulp = 0, checked = 0;
  for (float v : x) {
    if (!(std::abs(v) <= 1.0f)) {
      EXPECT_TRUE(std::isnan(AcosF(v))) << v;
      continue;
    }
    const float ours = AcosF(v), libm = std::acos(v);
    ++checked;
    exact += Bits(ours) == Bits(libm);
    within_one_ulp += std::abs(static_cast<int64_t>(Bits(ours)) - static_cast<int64_t>(Bits(libm))) <= 1;
  }
  EXPECT_EQ(within_one_ulp, checked);
#if defined(__GLIBC__) && __GLIBC__ == 2 && __GLIBC_MINOR__ == 36
  EXPECT_EQ(exact, checked) << "glibc 2.36's acosf should be this algorithm";
#endif
  RecordProperty("exact", static_cast<int>(exact));
}

}  // namespace
}  // namespace wheelsight::sensors
