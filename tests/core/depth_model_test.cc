#include "core/depth_model.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/check.h"

namespace wheelsight::core {
namespace {

DepthModel Stereo() {
  DepthModel m;
  m.modality = DepthModality::kPassiveStereo;
  m.simulated = true;
  m.baseline_m = 0.12;
  m.focal_px = 480.0;
  m.disparity_sigma_px = 0.25;
  m.noise_law = DepthNoiseLaw::kDisparity;
  m.range_min_m = 0.5;
  m.range_max_m = 4.5;
  return m;
}

TEST(DepthModel, NoiseLaws) {
  DepthModel m = Stereo();
  // sigma_z = sigma_d z^2 / (f B): at 3 m, 0.25 * 9 / 57.6 = 0.0390625 m.
  EXPECT_DOUBLE_EQ(m.DepthNoisePerM(), 0.25 / (480.0 * 0.12));
  EXPECT_DOUBLE_EQ(m.DepthSigmaM(3.0), 0.0390625);
  m.noise_law = DepthNoiseLaw::kQuadratic;
  m.noise_per_m = kKinectV1DepthNoisePerM;
  EXPECT_EQ(m.DepthNoisePerM(), 1.425e-3);
  m.noise_law = DepthNoiseLaw::kNone;
  EXPECT_EQ(m.DepthNoisePerM(), 0.0);
}

TEST(DepthModel, JsonRoundTripIsExact) {
  DepthModel m = Stereo();
  m.frame_rate_hz = 48.0;
  m.subpixel_step_px = 1.0 / 16.0;
  m.no_return = NoReturnMeaning::kUnknown;
  const nlohmann::json j = m;
  const DepthModel back = nlohmann::json::parse(j.dump()).get<DepthModel>();
  EXPECT_EQ(back, m);
  EXPECT_EQ(j.at("modality"), "passive_stereo");
  EXPECT_EQ(j.at("noise_law"), "disparity");
  EXPECT_EQ(back.Key(), "passive_stereo/simulated");
}

TEST(DepthModel, RefusesBadFieldsNamingThem) {
  auto error_of = [](nlohmann::json j) -> std::string {
    try {
      j.get<DepthModel>();
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  const nlohmann::json good = Stereo();
  nlohmann::json j = good;
  j["modality"] = "sonar";
  EXPECT_NE(error_of(j).find("depth_model.modality"), std::string::npos) << error_of(j);
  j = good;
  j["focal"] = 1;
  EXPECT_EQ(error_of(j), "depth_model.focal: unknown field");
  j = good;
  j["frame_rate_hz"] = 0;
  EXPECT_NE(error_of(j).find("depth_model.frame_rate_hz"), std::string::npos) << error_of(j);
  j = good;
  j["baseline_m"] = 0;  // a disparity law needs the baseline
  EXPECT_NE(error_of(j).find("depth_model.noise_law"), std::string::npos) << error_of(j);
  j = good;
  j.erase("modality");
  EXPECT_EQ(error_of(j), "depth_model.modality: is required");
  j = good;
  j["range_max_m"] = 0.2;  // below range_min_m
  EXPECT_NE(error_of(j).find("depth_model.range_max_m"), std::string::npos) << error_of(j);
}

TEST(DepthModel, LoadsFromItsOwnFileOrAFileHoldingOne) {
  const std::string dir = ::testing::TempDir() + "/depth_model_test";
  std::filesystem::create_directories(dir);
  const nlohmann::json model = Stereo();
  std::ofstream(dir + "/model.json") << model.dump();
  std::ofstream(dir + "/detections.json") << nlohmann::json{{"format", "x"}, {"depth_model", model}}.dump();
  std::ofstream(dir + "/broken.json") << "{";
  EXPECT_EQ(LoadDepthModel(dir + "/model.json"), Stereo());
  EXPECT_EQ(LoadDepthModel(dir + "/detections.json"), Stereo());
  try {
    LoadDepthModel(dir + "/broken.json");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(dir + "/broken.json: invalid JSON", 0), 0u) << e.what();
  }
  EXPECT_THROW(LoadDepthModel(dir + "/missing.json"), InputError);
}

// Every name a sensor, a live source or a sequence reader reports maps to the
// model its detections need (sequences written before sequence.json carried one).
TEST(DepthModel, LegacyNamesMapToTheirModality) {
  struct Case {
    const char* name;
    DepthModality modality;
    bool simulated;
    NoReturnMeaning no_return;
  };
  const Case cases[] = {
      {"ideal", DepthModality::kIdeal, true, NoReturnMeaning::kFar},
      {"kinect_v1", DepthModality::kStructuredLight, true, NoReturnMeaning::kFar},
      {"bumblebee2", DepthModality::kPassiveStereo, true, NoReturnMeaning::kUnknown},
      {"tum", DepthModality::kStructuredLight, false, NoReturnMeaning::kFar},
      {"live:kinect", DepthModality::kStructuredLight, false, NoReturnMeaning::kFar},
      {"live:openni2", DepthModality::kStructuredLight, false, NoReturnMeaning::kFar},
      {"stereo", DepthModality::kPassiveStereo, false, NoReturnMeaning::kUnknown},
      {"live:stereo", DepthModality::kPassiveStereo, false, NoReturnMeaning::kUnknown},
      {"something_else", DepthModality::kUnknown, false, NoReturnMeaning::kFar},
  };
  for (const Case& c : cases) {
    const DepthModel m = LegacyDepthModel(c.name, 500.0, 0.12, 25.0);
    EXPECT_EQ(m.modality, c.modality) << c.name;
    EXPECT_EQ(m.simulated, c.simulated) << c.name;
    EXPECT_EQ(m.no_return, c.no_return) << c.name;
    EXPECT_EQ(m.frame_rate_hz, 25.0) << c.name;
    EXPECT_NO_THROW(m.Validate(c.name));
  }
  EXPECT_DOUBLE_EQ(LegacyDepthModel("bumblebee2", 500.0, 0.12, 30.0).DepthNoisePerM(), 0.25 / 60.0);
  EXPECT_EQ(LegacyDepthModel("kinect_v1", 580.0, 0.075, 30.0).DepthNoisePerM(), kKinectV1DepthNoisePerM);
  EXPECT_EQ(TumDepthModel(525.0).DepthNoisePerM(), kKinectV1DepthNoisePerM);
}

TEST(DepthModel, FramesInRoundsToWholeFrames) {
  EXPECT_EQ(FramesIn(0.17, 30.0), 5);
  EXPECT_EQ(FramesIn(1.5, 30.0), 45);
  EXPECT_EQ(FramesIn(10.0, 30.0), 300);
  EXPECT_EQ(FramesIn(1.5, 15.0), 23);  // 22.5 rounds away from zero
  EXPECT_EQ(FramesIn(0.0, 30.0), 0);
  EXPECT_EQ(FramesIn(-1.0, 30.0), 0);
}

}  // namespace
}  // namespace wheelsight::core
