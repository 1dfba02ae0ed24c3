// `wheelsight bench png` through the real binary: every PNG of a frame
// (streams and gt/) is timed for OpenCV's writer and each EncodePng level,
// each checked to decode to the same pixels; a bad frame index is refused.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "tests/tools/cli_runner.h"

namespace wheelsight {
namespace {
using nlohmann::json;
using testing::CliResult;
using testing::RunWheelsight;
using testing::TempDir;

TEST(BenchPng, TimesEveryImageOfTheFrameAtEveryLevel) {
  TempDir dir("bench_png");
  const CliResult run = RunWheelsight("-q run --sensor kinect_v1 --mode analytic --frames 2 --no-report --out '" +
                                      (dir / "run") + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const CliResult r = RunWheelsight("bench png --sequence '" + (dir / "run/sequence") + "' --frame 1 --repeats 1 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json out = json::parse(r.out);
  std::set<std::string> images;
  for (const json& row : out.at("images")) {
    images.insert(row.at("image").get<std::string>());
    // Stored is never smaller than level 1. (Higher levels are not always
    // smaller: on the noisy colour image level 9 loses to level 1.)
    EXPECT_GE(row.at("level 0").at("bytes").get<size_t>(), row.at("level 1").at("bytes").get<size_t>());
    if (row.at("image") == "depth") {
      EXPECT_LE(row.at("level 9").at("bytes").get<size_t>(), row.at("level 1").at("bytes").get<size_t>());
    }
    EXPECT_GT(row.at("opencv").at("bytes").get<size_t>(), 0u);
  }
  for (const char* expected : {"depth", "depth_registered", "rgb", "raw", "gt/depth", "gt/class", "gt/ground"}) {
    EXPECT_TRUE(images.count(expected)) << expected;
  }
  const CliResult bad = RunWheelsight("bench png --sequence '" + (dir / "run/sequence") + "' --frame 2");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--frame"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace wheelsight
