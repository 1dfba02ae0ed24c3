// Every sensor's options as its core::OptionRegistry lists and parses them:
// defaults inside their ranges with a doc, range ends accepted, the exact
// refusals, and the keys whose value follows from others (no ray-caster
// needed: options are parsed, sensors are only built where cheap).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>

#include "core/check.h"
#include "core/options.h"
#include "sensors/kinect_v1.h"
#include "sensors/sensor.h"
#include "sensors/stereo_matcher.h"

namespace wheelsight::sensors {
namespace {

using nlohmann::json;

bool IsNumeric(const core::OptionInfo& o) {
  return o.type == core::OptionType::kInt || o.type == core::OptionType::kDouble;
}

const core::OptionInfo* FindOption(const std::vector<core::OptionInfo>& list, const std::string& name) {
  for (const core::OptionInfo& o : list) {
    if (o.name == name) return &o;
  }
  return nullptr;
}

// The error MakeSensor throws for `options`, "" when it accepts them.
std::string MakeSensorError(const std::string& sensor, const json& options) {
  try {
    MakeSensor(sensor, options);
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

class SensorOptions : public ::testing::TestWithParam<std::string> {};

TEST_P(SensorOptions, EveryDefaultLiesInItsRangeAndHasADoc) {
  const std::vector<core::OptionInfo> list = SensorOptionInfo(GetParam(), json::object());
  ASSERT_GE(list.size(), 10u);
  std::set<std::string> names;
  for (const core::OptionInfo& o : list) {
    EXPECT_TRUE(names.insert(o.name).second) << "listed twice: " << o.name;
    EXPECT_GE(o.doc.size(), 10u) << o.name << ": no doc";
    EXPECT_EQ(o.doc.find("see docs/"), std::string::npos) << o.name << ": a pointer, not a doc";
    switch (o.type) {
      case core::OptionType::kInt:
      case core::OptionType::kDouble:
        ASSERT_TRUE(o.value.is_number()) << o.name;
        EXPECT_LE(o.min, o.max) << o.name;
        EXPECT_GE(o.value.get<double>(), o.min) << o.name;
        EXPECT_LE(o.value.get<double>(), o.max) << o.name;
        if (o.type == core::OptionType::kInt) EXPECT_TRUE(o.value.is_number_integer()) << o.name;
        break;
      case core::OptionType::kBool: EXPECT_TRUE(o.value.is_boolean()) << o.name; break;
      case core::OptionType::kUInt64: EXPECT_TRUE(o.value.is_number_unsigned()) << o.name; break;
      case core::OptionType::kString:
      case core::OptionType::kEnum: {
        ASSERT_TRUE(o.value.is_string()) << o.name;
        ASSERT_FALSE(o.choices.empty()) << o.name;
        const std::string value = o.value.get<std::string>();
        EXPECT_NE(std::find(o.choices.begin(), o.choices.end(), value), o.choices.end()) << o.name << " = " << value;
        break;
      }
    }
  }
  EXPECT_TRUE(names.count("mode")) << "every sensor takes --mode";
}

// Each finite end of each numeric range, given alone: the registry accepts it
// (it is inside the inclusive range); the sensor's own rules may still refuse
// it (Validate's open ends such as baseline_m > 0.001, a rule across keys such
// as range_max_m > range_min_m) but never with the registry's range message.
TEST_P(SensorOptions, EveryRangeEndIsAcceptedByTheRegistry) {
  const std::vector<core::OptionInfo> defaults = SensorOptionInfo(GetParam(), json::object());
  int tried = 0, accepted = 0;
  for (const core::OptionInfo& o : defaults) {
    if (!IsNumeric(o)) continue;
    for (const double end : {o.min, o.max}) {
      if (!std::isfinite(end)) continue;
      ++tried;
      json options = json::object();
      options[o.name] = end;
      try {
        const std::vector<core::OptionInfo> list = SensorOptionInfo(GetParam(), options);
        const core::OptionInfo* set = FindOption(list, o.name);
        ASSERT_NE(set, nullptr) << o.name;
        EXPECT_EQ(set->value.get<double>(), end) << o.name;
        ++accepted;
      } catch (const core::InputError& e) {
        const std::string what = e.what();
        EXPECT_EQ(what.find("], got "), std::string::npos) << o.name << " = " << end << ": " << what;
        EXPECT_EQ(what.find("must be an integer"), std::string::npos) << o.name << " = " << end << ": " << what;
      }
    }
  }
  EXPECT_GE(tried, 15) << GetParam();
  // Most ends are valid alone; the rest are open ends or cross-key rules.
  EXPECT_GE(accepted, 0.6 * tried) << GetParam() << ": " << accepted << " of " << tried;
  std::printf("[options] %s: %d of %d range ends accepted alone\n", GetParam().c_str(), accepted, tried);
}

// A value given as text (--set key=value) sets the same value as the number.
TEST_P(SensorOptions, TextValuesAsSetGivesThemEqualNumbers) {
  const std::vector<core::OptionInfo> defaults = SensorOptionInfo(GetParam(), json::object());
  for (const core::OptionInfo& o : defaults) {
    if (!IsNumeric(o)) continue;
    json options = json::object();
    options[o.name] = o.value.dump();
    const std::vector<core::OptionInfo> listed = SensorOptionInfo(GetParam(), options);  // outlives `set`
    const core::OptionInfo* set = FindOption(listed, o.name);
    ASSERT_NE(set, nullptr) << o.name;
    EXPECT_EQ(set->value, o.value) << o.name;
  }
}

INSTANTIATE_TEST_SUITE_P(AllSensors, SensorOptions, ::testing::ValuesIn(SensorNames()),
                         [](const ::testing::TestParamInfo<std::string>& info) { return info.param; });

// The exact refusals: the registry's "<sensor> option '<key>': <rule>", with
// each sensor's wording for unknown keys kept.
TEST(SensorOptionMessages, UnknownKeysAndOutOfRangeValuesAreRefusedExactly) {
  EXPECT_EQ(MakeSensorError("ideal", {{"no_such_knob", 1}}), "ideal option 'no_such_knob': unknown option");
  EXPECT_EQ(MakeSensorError("kinect_v1", {{"no_such_knob", 1}}),
            "kinect_v1 option 'no_such_knob': unknown option (known: see docs/sensors/kinect.md)");
  EXPECT_EQ(MakeSensorError("bumblebee2", {{"no_such_knob", 1}}), "bumblebee2 option 'no_such_knob': unknown option");

  EXPECT_EQ(MakeSensorError("ideal", {{"width", "100000"}}), "ideal option 'width': must be in [1, 8192], got 100000");
  EXPECT_EQ(MakeSensorError("ideal", {{"hfov_deg", 171}}), "ideal option 'hfov_deg': must be in [0, 170], got 171");
  EXPECT_EQ(MakeSensorError("kinect_v1", {{"ambient_ir", "-1"}}),
            "kinect_v1 option 'ambient_ir': must be in [0, inf], got -1");
  EXPECT_EQ(MakeSensorError("kinect_v1", {{"window_px", 33}}), "kinect_v1 option 'window_px': must be in [3, 31], got 33");
  EXPECT_EQ(MakeSensorError("bumblebee2", {{"mask_size", 300}}),
            "bumblebee2 option 'mask_size': must be in [1, 255], got 300");
  EXPECT_EQ(MakeSensorError("bumblebee2", {{"mode", "magic"}}),
            "bumblebee2 option 'mode': 'magic' is not one of analytic|physical");
  EXPECT_EQ(MakeSensorError("bumblebee2", {{"resolution", "1x1"}}),
            "bumblebee2 option 'resolution': '1x1' is not one of 1024x768|1280x960|640x480");
  EXPECT_EQ(MakeSensorError("kinect_v1", {{"window_px", "9.5"}}), "kinect_v1 option 'window_px': must be an integer");
  EXPECT_EQ(MakeSensorError("kinect_v1", {{"render_rgb", "maybe"}}), "kinect_v1 option 'render_rgb': must be true or false");
}

// The checks beyond a range stay with the sensor, in its wording.
TEST(SensorOptionMessages, OpenEndsAndRulesAcrossKeysStayWithTheSensor) {
  EXPECT_EQ(MakeSensorError("kinect_v1", {{"baseline_m", 0.001}}), "kinect_v1 option 'baseline_m': must be in (0.001, 1) m");
  EXPECT_EQ(MakeSensorError("kinect_v1", {{"window_px", 8}}), "kinect_v1 option 'window_px': must be odd, 3..31");
  EXPECT_EQ(MakeSensorError("kinect_v1", {{"range_max_m", 0.5}}),
            "kinect_v1 option 'range_max_m': must be finite and > range_min_m");
  EXPECT_EQ(MakeSensorError("ideal", {{"range_min_m", 5}, {"range_max_m", 4}}),
            "ideal option 'range_max_m': must exceed range_min_m");
  EXPECT_EQ(MakeSensorError("bumblebee2", {{"mask_size", 8}}),
            "bumblebee2 option 'mask_size': must be odd and >= 5 for matcher bm (StereoBM)");
  EXPECT_EQ(MakeSensorError("bumblebee2", {{"num_disparities", 20}}),
            "bumblebee2 option 'num_disparities': must be a multiple of 16 (0 = auto)");
  EXPECT_EQ(MakeSensorError("ideal", {{"hfov_deg", 60}, {"fx", 400}}), "ideal option 'fx': cannot be given with hfov_deg");
}

TEST(IdealSensorOptions, FocalLengthAndCentreFollowTheWidthUnlessGiven) {
  const std::vector<core::OptionInfo> half = SensorOptionInfo("ideal", {{"width", 320}, {"height", "240"}});
  EXPECT_EQ(FindOption(half, "fx")->value, 262.5);  // 525 x 320 / 640
  EXPECT_EQ(FindOption(half, "fy")->value, 262.5);
  EXPECT_EQ(FindOption(half, "cx")->value, 159.5);
  EXPECT_EQ(FindOption(half, "cy")->value, 119.5);
  const std::vector<core::OptionInfo> given = SensorOptionInfo("ideal", {{"width", 320}, {"fx", 400}, {"cy", 10}});
  EXPECT_EQ(FindOption(given, "fx")->value, 400.0);
  EXPECT_EQ(FindOption(given, "fy")->value, 262.5);
  EXPECT_EQ(FindOption(given, "cy")->value, 10.0);
  // hfov_deg = 90: fx = (width / 2) / tan(45 deg).
  const std::unique_ptr<Sensor> wide = MakeSensor("ideal", {{"hfov_deg", 90}});
  EXPECT_NEAR(wide->DepthCamera().fx, 320.0, 1e-9);
}

TEST(Bumblebee2SensorOptions, ResolutionSetsTheSizeUnlessGiven) {
  const std::vector<core::OptionInfo> mode = SensorOptionInfo("bumblebee2", {{"resolution", "1024x768"}});
  EXPECT_EQ(FindOption(mode, "width")->value, 1024);
  EXPECT_EQ(FindOption(mode, "height")->value, 768);
  const std::vector<core::OptionInfo> wider =
      SensorOptionInfo("bumblebee2", {{"resolution", "1024x768"}, {"width", "1280"}});
  EXPECT_EQ(FindOption(wider, "width")->value, 1280);
  EXPECT_EQ(FindOption(wider, "height")->value, 768);
}

TEST(KinectSensorOptions, TheListingIsWhatParametersRecord) {
  // Parameters() (sequence.json) records every registered option under its
  // name, plus two derived entries.
  const std::vector<core::OptionInfo> list = SensorOptionInfo("kinect_v1", {{"mode", "analytic"}, {"ambient_ir", 3}});
  const json parameters = MakeSensor("kinect_v1", {{"mode", "analytic"}, {"ambient_ir", 3}})->Parameters();
  EXPECT_EQ(parameters.size(), list.size() + 2);
  for (const core::OptionInfo& o : list) EXPECT_EQ(parameters.at(o.name), o.value) << o.name;
  EXPECT_EQ(FindOption(list, "ambient_ir")->unit, "DN");
  EXPECT_EQ(FindOption(list, "baseline_m")->unit, "m");
  EXPECT_NE(FindOption(list, "baseline_m")->doc.find("Khoshelham"), std::string::npos);
}

TEST(StereoMatcherOptions, RegisteredNamesAreTheJsonKeys) {
  // One spelling of each matcher key: what bumblebee2 takes by name, what
  // Parameters() records under "matcher" and what --matcher-options takes.
  StereoMatcherOptions o;
  core::OptionRegistry registry;
  RegisterOptions(&o, &registry);
  const json keys = o;
  ASSERT_EQ(registry.size(), keys.size());
  for (const auto& item : keys.items()) {
    ASSERT_TRUE(registry.Has(item.key())) << item.key();
    EXPECT_EQ(registry.Get(item.key()), item.value()) << item.key();
  }
}

}  // namespace
}  // namespace wheelsight::sensors
