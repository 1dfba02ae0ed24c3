#include "core/text.h"

#include <gtest/gtest.h>

#include <string>

#include "tests/core/message_test_util.h"

namespace wheelsight::core {
namespace {

TEST(EscapeForMessage, PrintableAsciiStays) {
  const std::string ascii = "scene.gltf: nodes[3] \"Chair\".extras.class: unknown class 'sofa' (~{|}\\)";
  EXPECT_EQ(EscapeForMessage(ascii), ascii);
  std::string all;
  for (int c = 0x20; c < 0x7F; ++c) all += static_cast<char>(c);
  EXPECT_EQ(EscapeForMessage(all), all);
  EXPECT_EQ(EscapeForMessage(""), "");
}

TEST(EscapeForMessage, ValidUtf8Stays) {
  for (const std::string s : {"15\xc2\xb0 ramp",                 // U+00B0 degree sign, 2 bytes
                              "\xc2\xa0", "\xdf\xbf",            // U+00A0 (first after C1), U+07FF
                              "\xe0\xa0\x80", "\xe2\x82\xac",    // U+0800, euro sign
                              "\xed\x9f\xbf", "\xee\x80\x80",    // U+D7FF (below surrogates), U+E000
                              "\xef\xbf\xbd",                    // U+FFFD
                              "\xf0\x90\x80\x80", "\xf0\x9f\x98\x80",  // U+10000, an emoji
                              "\xf4\x8f\xbf\xbf"}) {                   // U+10FFFF
    EXPECT_EQ(EscapeForMessage(s), s) << s;
  }
}

TEST(EscapeForMessage, ControlCharactersBecomeHex) {
  EXPECT_EQ(EscapeForMessage("\x1b[31mred"), "\\x1b[31mred");  // ANSI colour
  EXPECT_EQ(EscapeForMessage(std::string("a\0b", 3)), "a\\x00b");
  EXPECT_EQ(EscapeForMessage("line\nnext\r\t"), "line\\x0anext\\x0d\\x09");
  EXPECT_EQ(EscapeForMessage("\x7f"), "\\x7f");
  // C1 controls (valid UTF-8, U+0080..U+009F): U+009B is a one-byte CSI on some terminals.
  EXPECT_EQ(EscapeForMessage("\xc2\x80"), "\\xc2\\x80");
  EXPECT_EQ(EscapeForMessage("\xc2\x9b" "31m"), "\\xc2\\x9b31m");
}

TEST(EscapeForMessage, InvalidUtf8BecomesHex) {
  EXPECT_EQ(EscapeForMessage("\xff"), "\\xff");
  EXPECT_EQ(EscapeForMessage("\xfe\xff"), "\\xfe\\xff");
  EXPECT_EQ(EscapeForMessage("\xc3\x28"), "\\xc3(");          // lead byte without its continuation
  EXPECT_EQ(EscapeForMessage("\x80"), "\\x80");                // lone continuation byte
  EXPECT_EQ(EscapeForMessage("ab\xc3"), "ab\\xc3");            // truncated at the end
  EXPECT_EQ(EscapeForMessage("\xe2\x82"), "\\xe2\\x82");       // 3-byte sequence cut after 2
  EXPECT_EQ(EscapeForMessage("\xf0\x9f\x98"), "\\xf0\\x9f\\x98");
  EXPECT_EQ(EscapeForMessage("\xc0\xaf"), "\\xc0\\xaf");       // overlong '/'
  EXPECT_EQ(EscapeForMessage("\xc1\xbf"), "\\xc1\\xbf");       // overlong U+007F
  EXPECT_EQ(EscapeForMessage("\xe0\x80\xaf"), "\\xe0\\x80\\xaf");        // overlong, 3 bytes
  EXPECT_EQ(EscapeForMessage("\xf0\x80\x80\xaf"), "\\xf0\\x80\\x80\\xaf");  // overlong, 4 bytes
  EXPECT_EQ(EscapeForMessage("\xed\xa0\x80"), "\\xed\\xa0\\x80");        // surrogate U+D800
  EXPECT_EQ(EscapeForMessage("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");  // above U+10FFFF
  EXPECT_EQ(EscapeForMessage("\xf5\x80\x80\x80"), "\\xf5\\x80\\x80\\x80");
  // A valid character right after a broken one is kept.
  EXPECT_EQ(EscapeForMessage("\xe2\xc2\xb0"), "\\xe2\xc2\xb0");
}

TEST(EscapeForMessage, EveryByteStringComesOutSafeAndEscapingTwiceChangesNothing) {
  // Every 1- and 2-byte string, and 3-byte strings over a set of interesting bytes.
  const unsigned char interesting[] = {0x00, 0x09, 0x0a, 0x1b, 0x20, 0x41, 0x5c, 0x7f, 0x80, 0x9b, 0xa0, 0xbf,
                                       0xc0, 0xc2, 0xc3, 0xdf, 0xe0, 0xe2, 0xed, 0xef, 0xf0, 0xf4, 0xf5, 0xff};
  int failures = 0;
  auto check = [&](const std::string& s) {
    const std::string once = EscapeForMessage(s);
    failures += !wheelsight::testing::IsOneSafeLine(once) || EscapeForMessage(once) != once;
  };
  for (int a = 0; a < 256; ++a) {
    check(std::string(1, static_cast<char>(a)));
    for (int b = 0; b < 256; ++b) check(std::string{static_cast<char>(a), static_cast<char>(b)});
  }
  for (unsigned char a : interesting)
    for (unsigned char b : interesting)
      for (unsigned char c : interesting) check(std::string{char(a), char(b), char(c)});
  EXPECT_EQ(failures, 0);
}

}  // namespace
}  // namespace wheelsight::core
