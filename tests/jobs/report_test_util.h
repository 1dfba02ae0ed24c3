// Helpers of the report tests: decoding what report.html embeds.
#pragma once

#include <cstdint>
#include <string>

namespace wheelsight::jobs::testing_util {

// Standard base64 (RFC 4648) to bytes; "<bad>" on a character outside the
// alphabet, so a broken payload never equals what was encoded.
inline std::string Base64Decode(const std::string& text) {
  static const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  uint32_t buffer = 0;
  int bits = 0;
  for (const char c : text) {
    if (c == '=') break;
    const size_t v = alphabet.find(c);
    if (v == std::string::npos) return "<bad>";
    buffer = (buffer << 6) | static_cast<uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((buffer >> bits) & 0xFF);
    }
  }
  return out;
}

}  // namespace wheelsight::jobs::testing_util
