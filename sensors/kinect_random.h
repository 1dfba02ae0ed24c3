// Counter-based random numbers for the sensor models: every value is a pure
// function of (stream key, index), so noise is identical whatever the thread
// count or the order pixels are visited in.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace wheelsight::sensors {

// SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mix.
inline uint64_t Mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// Key of one noise stream: run seed, frame index and a stream tag.
inline uint64_t StreamKey(uint64_t seed, int64_t frame_index, uint64_t tag) {
  return Mix64(Mix64(Mix64(seed) ^ static_cast<uint64_t>(frame_index)) ^ (tag * 0xD1B54A32D192ED03ULL));
}

// Uniform in (0, 1) from the 53 high bits, never exactly 0 or 1.
inline double UniformOpen(uint64_t bits) { return ((bits >> 11) + 0.5) * (1.0 / 9007199254740992.0); }

// Two independent standard normals for counter `index` of stream `key`
// (Box-Muller on two hashed uniforms).
inline void GaussianPair(uint64_t key, uint64_t index, float* n0, float* n1) {
  const uint64_t a = Mix64(key ^ (2 * index));
  const uint64_t b = Mix64(key ^ (2 * index + 1));
  const double r = std::sqrt(-2.0 * std::log(UniformOpen(a)));
  const double phi = 6.283185307179586 * UniformOpen(b);
  *n0 = static_cast<float>(r * std::cos(phi));
  *n1 = static_cast<float>(r * std::sin(phi));
}

// Standard normal deviates by table lookup, four from one 64-bit hash: the
// inverse normal CDF at the centres of 2^16 equal-probability bins (each
// 16-bit quarter of the hash picks a bin), scaled so the table has exactly
// unit variance. Tails stop at |z| = 4.33 (probability 1.5e-5 beyond); the
// mean is exactly 0 (the table is antisymmetric). ~10x cheaper than
// Box-Muller (no log/sqrt/sin/cos) and a pure function of (key, index), so
// noise is identical whatever the thread count.
class NormalTable {
 public:
  static constexpr int kBits = 16;
  static constexpr int kSize = 1 << kBits;
  // The table is a mathematical constant, built once per process (thread-safe).
  static const NormalTable& Get() {
    static const NormalTable table;
    return table;
  }
  float operator[](uint32_t bin) const { return table_[bin & (kSize - 1)]; }
  const float* data() const { return table_.data(); }  // kSize entries
  // Four independent N(0, 1) for counter `index` of stream `key`.
  void Four(uint64_t key, uint64_t index, float out[4]) const {
    const uint64_t bits = Mix64(key ^ (index * 0x9E3779B97F4A7C15ULL));
    out[0] = table_[bits & 0xFFFF];
    out[1] = table_[(bits >> 16) & 0xFFFF];
    out[2] = table_[(bits >> 32) & 0xFFFF];
    out[3] = table_[bits >> 48];
  }

 private:
  NormalTable() : table_(kSize) {
    double sum2 = 0;
    for (int k = 0; k < kSize / 2; ++k) {
      const double z = InverseNormalCdf((k + 0.5) / kSize);  // negative half
      table_[k] = static_cast<float>(z);
      sum2 += 2 * z * z;
    }
    const double scale = 1.0 / std::sqrt(sum2 / kSize);
    for (int k = 0; k < kSize / 2; ++k) {
      const float z = static_cast<float>(table_[k] * scale);
      table_[k] = z;
      table_[kSize - 1 - k] = -z;
    }
  }
  // Acklam's rational approximation (relative error 1.15e-9) refined by one
  // Halley step on erfc: double precision over (0, 1).
  static double InverseNormalCdf(double p) {
    static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                                   1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
    static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                                   6.680131188771972e+01,  -1.328068155288572e+01};
    static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                                   -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
    static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                                   3.754408661907416e+00};
    double x;
    if (p < 0.02425) {
      const double q = std::sqrt(-2 * std::log(p));
      x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
          ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    } else if (p > 1 - 0.02425) {
      const double q = std::sqrt(-2 * std::log(1 - p));
      x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
          ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    } else {
      const double q = p - 0.5, r = q * q;
      x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
          (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
    }
    const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
    const double u = e * std::sqrt(2 * M_PI) * std::exp(x * x / 2);
    return x - u / (1 + x * u / 2);
  }
  std::vector<float> table_;
};

// A small sequential generator seeded from a key (for layouts built once).
class CounterRng {
 public:
  explicit CounterRng(uint64_t key) : key_(key) {}
  uint64_t NextBits() { return Mix64(key_ ^ (counter_++ * 0x9E3779B97F4A7C15ULL)); }
  double Uniform() { return UniformOpen(NextBits()); }

 private:
  uint64_t key_;
  uint64_t counter_ = 0;
};

}  // namespace wheelsight::sensors
