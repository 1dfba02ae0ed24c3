// Counter-based random numbers for the sensor models: every value is a pure
// function of (stream key, index), so noise is identical whatever the thread
// count or the order pixels are visited in.
#pragma once

#include <cmath>
#include <cstdint>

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
