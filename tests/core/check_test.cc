#include "core/check.h"

#include <gtest/gtest.h>

#include <string>

namespace wheelsight::core {
namespace {

template <typename Throw>
std::string MessageOf(Throw throw_it) {
  try {
    throw_it();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(nothing thrown)";
}

TEST(ThrowInputError, WhereColonWhat) {
  EXPECT_EQ(MessageOf([] { ThrowInputError("--frames", "must be at least 1"); }), "--frames: must be at least 1");
}

TEST(InputErrorAt, NamesTheFieldOfTheInput) {
  EXPECT_EQ(MessageOf([] { InputErrorAt("det/frames.jsonl:12")("ground_plane.normal", "missing"); }),
            "det/frames.jsonl:12: ground_plane.normal: missing");
  EXPECT_EQ(MessageOf([] { InputErrorAt::Member("calib.yml")("M1", "must be 3x3"); }), "calib.yml.M1: must be 3x3");
  EXPECT_EQ(MessageOf([] { InputErrorAt::Option("kinect_v1")("ambient_ir", "must be in [0, 1]"); }),
            "kinect_v1 option 'ambient_ir': must be in [0, 1]");
}

TEST(InputError, MessageIsEscaped) {
  // A key read from a file, with an ANSI colour and broken UTF-8 in it.
  EXPECT_EQ(MessageOf([] { InputErrorAt("a.json")("\x1b[31m\xc3\x28\xff", "unknown key"); }),
            "a.json: \\x1b[31m\\xc3(\\xff: unknown key");
  EXPECT_EQ(MessageOf([] { ThrowInputError("ramp", "15\xc2\xb0 is too steep"); }), "ramp: 15\xc2\xb0 is too steep");
  EXPECT_STREQ(InputError("two\nlines").what(), "two\\x0alines");
}

TEST(Fail, StoresTheReasonAndReturnsFalse) {
  std::string why;
  EXPECT_FALSE(Fail(&why, "cell_size_m must be > 0"));
  EXPECT_EQ(why, "cell_size_m must be > 0");
  EXPECT_FALSE(Fail(nullptr, "no one asks why"));
}

}  // namespace
}  // namespace wheelsight::core
