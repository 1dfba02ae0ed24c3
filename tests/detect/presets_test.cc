// The option registry over every detection option, and the presets keyed by
// the depth model: every name a sensor, a live source or a sequence reader
// reports gets the settings of its modality.
#include "detect/presets.h"

#include <gtest/gtest.h>

#include <set>

#include "core/check.h"
#include "core/options.h"
#include "detect/pipeline.h"
#include "sensors/sensor.h"

namespace wheelsight::detect {
namespace {

nlohmann::json Record(const PipelineOptions& options) { return OptionsToJson(options); }

TEST(DetectOptions, EveryDefaultIsValidAndWithinItsRegisteredRange) {
  PipelineOptions options;
  core::OptionRegistry registry("detect option");
  RegisterOptions("detect.", &options, &registry);
  EXPECT_GT(registry.size(), 300u);  // every Options struct of the pipeline
  std::string why;
  EXPECT_TRUE(registry.CheckRanges(&why)) << why;
  EXPECT_TRUE(options.Check(&why)) << why;
  for (const core::OptionInfo& o : registry.List()) {
    EXPECT_EQ(o.name.rfind("detect.", 0), 0u) << o.name;
    EXPECT_FALSE(o.doc.empty()) << o.name << " has no doc";
  }
}

TEST(DetectOptions, EveryPresetIsValidAndWithinRanges) {
  for (const core::DepthModality m :
       {core::DepthModality::kUnknown, core::DepthModality::kStructuredLight, core::DepthModality::kPassiveStereo,
        core::DepthModality::kActiveStereo, core::DepthModality::kTimeOfFlight, core::DepthModality::kIdeal}) {
    for (const bool simulated : {false, true}) {
      core::DepthModel model;
      model.modality = m;
      model.simulated = simulated;
      PipelineOptions options = OptionsForDepthModel(model);
      core::OptionRegistry registry("detect option");
      RegisterOptions("detect.", &options, &registry);
      std::string why;
      EXPECT_TRUE(registry.CheckRanges(&why)) << model.Key() << ": " << why;
      EXPECT_TRUE(options.Check(&why)) << model.Key() << ": " << why;
    }
  }
}

TEST(DetectOptions, SetByNameReachesTheMemberAndTheRecordReproducesIt) {
  const PipelineOptions options = ResolveOptions(
      core::TumDepthModel(525.0), {{"detect.ground_plane.inlier_threshold_m", "0.025"},
                                   {"detect.hazards.drop_off.frontier_options.no_return", "false"},
                                   {"detect.ground_plane.method", "v_disparity"},
                                   {"detect.hazards.held_floor_max_s", 2.5}});
  EXPECT_EQ(options.ground_plane.inlier_threshold_m, 0.025);
  EXPECT_FALSE(options.hazards.drop_off.frontier_options.no_return);
  EXPECT_EQ(options.ground_plane.method, GroundPlaneMethod::kVDisparity);
  EXPECT_EQ(options.hazards.held_floor_max_s, 2.5);
  const nlohmann::json record = nlohmann::json::parse(Record(options).dump());
  const PipelineOptions back = OptionsFromJson(record, "DET/detections.json", PipelineOptions());
  EXPECT_EQ(Record(back), Record(options));
}

TEST(DetectOptions, UnknownNamesAndOutOfRangeValuesAreRefusedNamingThem) {
  const core::DepthModel model = core::TumDepthModel(525.0);
  try {
    ResolveOptions(model, {{"detect.ground_plane.inlier_treshold_m", "0.02"}});
    FAIL() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'detect.ground_plane.inlier_treshold_m': unknown option"), std::string::npos)
        << e.what();
  }
  try {
    ResolveOptions(model, {{"detect.ground_plane.ransac.confidence", "2"}});
    FAIL() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("must be in [0, 1], got 2"), std::string::npos) << e.what();
  }
}

// Every name a simulated sensor, a live source or a sequence reader reports,
// with the preset its depth model gets and the two settings that tell the
// modalities apart in the hazard stages.
TEST(Presets, EveryReportedSourceNameGetsItsModalitysPreset) {
  struct Case {
    const char* name;
    const char* preset;
    bool no_return;
    bool require_frontier;
  };
  const Case cases[] = {
      {"ideal", "defaults", true, false},
      {"kinect_v1", "structured_light/any", true, false},
      {"bumblebee2", "passive_stereo/any", false, true},
      {"tum", "structured_light/any+structured_light/real", true, false},
      {"live:kinect", "structured_light/any+structured_light/real", true, false},
      {"live:openni2", "structured_light/any+structured_light/real", true, false},
      // The live or replayed stereo camera reports "stereo": the stereo hazard
      // defaults (no_return off, frontier required), not the Kinect's.
      {"stereo", "passive_stereo/any", false, true},
      {"live:stereo", "passive_stereo/any", false, true},
  };
  for (const Case& c : cases) {
    const core::DepthModel model = core::LegacyDepthModel(c.name, 500.0, 0.12, 30.0);
    EXPECT_EQ(PresetName(model), c.preset) << c.name;
    const PipelineOptions o = OptionsForDepthModel(model);
    EXPECT_EQ(o.hazards.drop_off.frontier_options.no_return, c.no_return) << c.name;
    EXPECT_EQ(o.hazards.drop_off.require_frontier, c.require_frontier) << c.name;
  }
}

// The simulated sensors publish the models the presets expect.
TEST(Presets, SimulatedSensorsPublishTheirModality) {
  for (const std::string& name : sensors::SensorNames()) {
    const core::DepthModel model = sensors::MakeSensor(name, nlohmann::json::object())->DescribeDepth();
    EXPECT_TRUE(model.simulated) << name;
    EXPECT_NO_THROW(model.Validate(name));
    EXPECT_EQ(PresetName(model), PresetName(core::LegacyDepthModel(name, model.focal_px, model.baseline_m, 30.0)))
        << name;
  }
  const core::DepthModel stereo = sensors::MakeSensor("bumblebee2", nlohmann::json::object())->DescribeDepth();
  EXPECT_EQ(stereo.modality, core::DepthModality::kPassiveStereo);
  EXPECT_EQ(stereo.no_return, core::NoReturnMeaning::kUnknown);
  const core::DepthModel kinect = sensors::MakeSensor("kinect_v1", nlohmann::json::object())->DescribeDepth();
  EXPECT_EQ(kinect.DepthNoisePerM(), core::kKinectV1DepthNoisePerM);
}

}  // namespace
}  // namespace wheelsight::detect
