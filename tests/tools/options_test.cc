// End-to-end: `wheelsight options --sensor S --json` through the real binary
// lists every parameter the sensor takes, as its option registry does.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "sensors/sensor.h"
#include "tests/tools/cli_runner.h"

namespace wheelsight {
namespace {
using nlohmann::json;
using testing::CliResult;
using testing::RunWheelsight;

json SensorOptionsJson(const std::string& args) {
  const CliResult r = RunWheelsight("options " + args + " --json");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const json out = json::parse(r.out);
  return out.at("sensor").at("options");
}

const json* Find(const json& options, const std::string& name) {
  for (const json& o : options) {
    if (o.at("name") == name) return &o;
  }
  return nullptr;
}

TEST(OptionsCommand, ListsEveryKinectParameterWithUnitRangeAndDoc) {
  const json options = SensorOptionsJson("--sensor kinect_v1");
  const std::vector<core::OptionInfo> expected = sensors::SensorOptionInfo("kinect_v1", json::object());
  ASSERT_EQ(options.size(), expected.size());
  ASSERT_GE(options.size(), 50u);
  std::set<std::string> types;
  for (size_t i = 0; i < options.size(); ++i) {
    const json& o = options[i];
    EXPECT_EQ(o.at("name"), expected[i].name);
    EXPECT_EQ(o.at("value"), expected[i].value) << expected[i].name;
    EXPECT_EQ(o.at("unit"), expected[i].unit) << expected[i].name;
    EXPECT_FALSE(o.at("doc").get<std::string>().empty()) << expected[i].name;
    types.insert(o.at("type").get<std::string>());
    if (o.at("type") == "int" || o.at("type") == "double") {
      ASSERT_TRUE(o.contains("range")) << expected[i].name;
      EXPECT_EQ(o.at("range").size(), 2u) << expected[i].name;
    }
  }
  EXPECT_EQ(types, (std::set<std::string>{"bool", "double", "enum", "int", "uint64"}));
  // Spot checks against the header's values and Validate's ranges.
  const json* baseline = Find(options, "baseline_m");
  ASSERT_NE(baseline, nullptr);
  EXPECT_EQ(baseline->at("unit"), "m");
  EXPECT_EQ(baseline->at("value"), 0.075);
  EXPECT_EQ(baseline->at("range"), json::array({0.001, 1.0}));
  const json* window = Find(options, "window_px");
  ASSERT_NE(window, nullptr);
  EXPECT_EQ(window->at("unit"), "px");
  EXPECT_EQ(window->at("range"), json::array({3, 31}));
  const json* ambient = Find(options, "ambient_ir");
  ASSERT_NE(ambient, nullptr);
  EXPECT_EQ(ambient->at("unit"), "DN");
  EXPECT_EQ(ambient->at("range"), json::array({0.0, nullptr}));  // unbounded above
  const json* mode = Find(options, "mode");
  ASSERT_NE(mode, nullptr);
  EXPECT_EQ(mode->at("choices"), json::array({"physical", "analytic"}));
}

TEST(OptionsCommand, ListsTheValuesOfTheModeGiven) {
  const json options = SensorOptionsJson("--sensor bumblebee2 --mode analytic");
  const json* mode = Find(options, "mode");
  ASSERT_NE(mode, nullptr);
  EXPECT_EQ(mode->at("value"), "analytic");
  const json* mask = Find(options, "mask_size");  // a matcher key, flat
  ASSERT_NE(mask, nullptr);
  EXPECT_EQ(mask->at("value"), 11);
  EXPECT_EQ(mask->at("range"), json::array({1, 255}));
}

}  // namespace
}  // namespace wheelsight
