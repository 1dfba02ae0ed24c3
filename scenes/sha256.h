// SHA-256 (FIPS 180-4) of byte strings and files, as lowercase hex. Used to
// fingerprint scene files in sequence manifests.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace wheelsight::scenes {

// Incremental SHA-256: Update() any number of times, then Finish() once.
class Sha256 {
 public:
  Sha256();
  void Update(const void* data, size_t size);
  // Lowercase hex digest (64 characters). The object must not be used after.
  std::string FinishHex();

 private:
  void Compress(const uint8_t* block);
  std::array<uint32_t, 8> state_;
  std::array<uint8_t, 64> block_{};
  size_t block_size_ = 0;   // bytes pending in block_
  uint64_t total_bytes_ = 0;
};

// Digest of a byte range as lowercase hex.
std::string Sha256Hex(const void* data, size_t size);

}  // namespace wheelsight::scenes
