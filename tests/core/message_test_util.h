// Checks on the text of an error message (core::EscapeForMessage's promise).
#pragma once

#include <gtest/gtest.h>

#include <string>

namespace wheelsight::testing {

// Success when `text` is one line of valid UTF-8 (well-formed sequences) with
// no byte below 0x20 and no DEL; a failure names the first offending byte.
inline ::testing::AssertionResult IsOneSafeLine(const std::string& text) {
  for (size_t i = 0; i < text.size();) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c == 0x7f) return ::testing::AssertionFailure() << "control byte " << int(c) << " at " << i;
    const size_t n = c < 0x80 ? 1 : (c & 0xe0) == 0xc0 ? 2 : (c & 0xf0) == 0xe0 ? 3 : (c & 0xf8) == 0xf0 ? 4 : 0;
    bool valid = n != 0 && i + n <= text.size();
    for (size_t k = 1; valid && k < n; ++k) valid = (static_cast<unsigned char>(text[i + k]) & 0xc0) == 0x80;
    if (!valid) return ::testing::AssertionFailure() << "invalid UTF-8 at byte " << i;
    i += n;
  }
  return ::testing::AssertionSuccess();
}

}  // namespace wheelsight::testing
