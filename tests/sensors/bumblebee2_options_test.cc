// Bumblebee2 options, lens table, occlusion geometry and the Triclops-style
// matcher on synthetic pairs with exact disparity (no ray-caster needed).
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "sensors/bumblebee2.h"
#include "sensors/sensor.h"
#include "sensors/stereo_matcher.h"

namespace wheelsight::sensors {
namespace {

TEST(Bumblebee2Options, DefaultOptionsAreValid) {
  std::unique_ptr<Sensor> sensor = MakeSensor("bumblebee2", nlohmann::json::object());
  auto* bb = dynamic_cast<Bumblebee2Sensor*>(sensor.get());
  ASSERT_NE(bb, nullptr);
  EXPECT_EQ(sensor->Name(), "bumblebee2");
  EXPECT_EQ(sensor->DepthCamera().width, 640);
  EXPECT_EQ(sensor->DepthCamera().height, 480);
  EXPECT_NEAR(sensor->DepthCamera().fx, 320.0 / std::tan(33.0 * M_PI / 180.0), 1.0);
  EXPECT_DOUBLE_EQ(bb->options().baseline_m, 0.12);
  EXPECT_DOUBLE_EQ(sensor->DisparityScale(), 256.0);
  EXPECT_DOUBLE_EQ(sensor->RangeMinM(), 0.5);
  EXPECT_DOUBLE_EQ(sensor->RangeMaxM(), 4.5);
  // The search range reaches the near limit: f B / 0.5 m = 118 px -> 128.
  EXPECT_EQ(bb->matcher().num_disparities, 128);
  EXPECT_NO_THROW(bb->matcher().Validate("test"));
  EXPECT_EQ(sensor->Streams().size(), 5u);
  EXPECT_NEAR(sensor->Streams()[1].rig_from_stream.translation().x(), 0.12, 1e-12);
  const nlohmann::json p = sensor->Parameters();
  EXPECT_EQ(p.at("matcher").at("mask_size"), 11);
  EXPECT_FALSE(bb->RawCamera().HasDistortion());
}

TEST(Bumblebee2Options, LensesGiveTheDataSheetFieldsOfView) {
  EXPECT_NEAR(Bumblebee2HfovDeg(2.5), 97.0, 1e-9);
  EXPECT_NEAR(Bumblebee2HfovDeg(3.8), 66.0, 1e-9);
  EXPECT_NEAR(Bumblebee2HfovDeg(6.0), 43.0, 1e-9);
  EXPECT_GT(Bumblebee2HfovDeg(3.0), 66.0);
  EXPECT_LT(Bumblebee2HfovDeg(3.0), 97.0);
  auto wide = MakeSensor("bumblebee2", {{"lens_mm", 2.5}, {"resolution", "1280x960"}});
  EXPECT_EQ(wide->DepthCamera().width, 1280);
  EXPECT_NEAR(2.0 * std::atan(0.5 * 1280 / wide->DepthCamera().fx) * 180 / M_PI, 97.0, 0.2);
}

TEST(Bumblebee2Options, EveryNumericOptionIsSettableByNameAndUnknownKeysAreRefused) {
  auto s = MakeSensor("bumblebee2", {{"image_noise", "0.5"}, {"mask_size", 7}, {"texture_threshold", 2.5},
                                     {"uniqueness_ratio_percent", 20}, {"num_disparities", 64}});
  auto* bb = dynamic_cast<Bumblebee2Sensor*>(s.get());
  EXPECT_DOUBLE_EQ(bb->options().image_noise, 0.5);
  EXPECT_EQ(bb->matcher().mask_size, 7);
  EXPECT_DOUBLE_EQ(bb->matcher().texture_threshold, 2.5);
  EXPECT_EQ(bb->matcher().uniqueness_ratio_percent, 20);
  EXPECT_EQ(bb->matcher().num_disparities, 64);
  try {
    MakeSensor("bumblebee2", {{"stereo_mask_typo", 3}});
    FAIL() << "unknown key accepted";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("stereo_mask_typo"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MakeSensor("bumblebee2", {{"mask_size", 8}}), core::InputError);
  EXPECT_THROW(MakeSensor("bumblebee2", {{"num_disparities", 20}}), core::InputError);
  EXPECT_THROW(MakeSensor("bumblebee2", {{"mode", "magic"}}), core::InputError);
  EXPECT_THROW(MakeSensor("bumblebee2", {{"range_min_m", 3.0}, {"range_max_m", 2.0}}), core::InputError);
  EXPECT_THROW(MakeSensor("bumblebee2", {{"matcher", "census"}}), core::InputError);
}

TEST(Bumblebee2Options, SubpixelNoiseFollowsTheMaskSize) {
  EXPECT_NEAR(Bumblebee2SubpixelNoisePx(5), 0.18, 1e-12);
  EXPECT_NEAR(Bumblebee2SubpixelNoisePx(15), 0.10, 1e-12);
  EXPECT_GT(Bumblebee2SubpixelNoisePx(7), Bumblebee2SubpixelNoisePx(11));
}

TEST(RightOcclusion, BandLeftOfAForegroundStepHasTheDisparityJumpsWidth) {
  // Background at 10 px, foreground (columns 100..149) at 30 px: the 20
  // background pixels left of the foreground are hidden from the right camera,
  // and the first 10 columns map outside the right image.
  cv::Mat d(3, 200, CV_32F, cv::Scalar(10.0f));
  d.colRange(100, 150).setTo(30.0f);
  const cv::Mat occluded = RightOcclusionMask(d);
  for (int x = 0; x < 200; ++x) {
    const bool expected = x < 10 || (x >= 80 && x < 100);
    EXPECT_EQ(occluded.at<uint8_t>(1, x) == 255, expected) << "x = " << x;
  }
}

// Random-dot pair with a known integer + fractional shift.
void MakeShiftedPair(double shift_px, cv::Mat* left, cv::Mat* right) {
  cv::Mat base(240, 400, CV_8U);
  cv::RNG rng(3);
  rng.fill(base, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(base, base, cv::Size(0, 0), 1.0);
  *left = base;
  // right(x) = left(x + shift): the left pixel x matches right x - shift.
  cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, shift_px, 0, 1, 0);
  cv::warpAffine(base, *right, m, base.size(), cv::INTER_CUBIC | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
}

TEST(StereoMatcher, RecoversAKnownShiftToSubpixelAccuracy) {
  for (const std::string matcher : {"bm", "sgbm"}) {
    for (double shift : {12.0, 17.25, 20.5}) {
      cv::Mat left, right;
      MakeShiftedPair(shift, &left, &right);
      StereoMatcherOptions o;
      o.matcher = matcher;
      o.num_disparities = 32;
      const cv::Mat d = MatchStereo(left, right, o);
      const cv::Rect inner(60, 20, 300, 200);
      const cv::Mat valid = d(inner) > 0;
      EXPECT_GT(cv::countNonZero(valid), 0.9 * inner.area()) << matcher << " " << shift;
      const double mean = cv::mean(d(inner), valid)[0];
      // SAD + parabola sub-pixel fits lock towards whole pixels (~0.13 px
      // at a quarter pixel for StereoBM); within 0.15 px of the truth.
      EXPECT_NEAR(mean, shift, 0.15) << matcher << " " << shift;
      // Without sub-pixel interpolation the result is whole pixels.
      o.subpixel = false;
      const cv::Mat whole = MatchStereo(left, right, o);
      const float w = whole.at<float>(120, 200);
      EXPECT_FLOAT_EQ(w, std::round(w));
    }
  }
}

TEST(StereoMatcher, FlatImagesFailTextureValidationAndNoiseFailsUniqueness) {
  cv::Mat flat(120, 200, CV_8U, cv::Scalar(128));
  StereoMatcherOptions o;
  o.num_disparities = 32;
  EXPECT_EQ(cv::countNonZero(MatchStereo(flat, flat, o)), 0);
  // Independent sensor noise on a white wall: nothing consistent to match.
  cv::Mat a(120, 200, CV_8U), b(120, 200, CV_8U);
  cv::RNG rng(5);
  rng.fill(a, cv::RNG::NORMAL, 200, 2);
  rng.fill(b, cv::RNG::NORMAL, 200, 2);
  EXPECT_LT(cv::countNonZero(MatchStereo(a, b, o)), 0.02 * a.total());
}

TEST(StereoMatcher, OptionsRoundTripThroughJsonAndRefuseUnknownKeys) {
  StereoMatcherOptions o;
  o.mask_size = 9;
  o.matcher = "sgbm";
  const nlohmann::json j = o;
  StereoMatcherOptions back;
  UpdateFromJson(j, "test", &back);
  EXPECT_EQ(nlohmann::json(back), j);
  EXPECT_THROW(UpdateFromJson({{"window", 3}}, "test", &back), core::InputError);
  EXPECT_THROW(UpdateFromJson({{"mask_size", "big"}}, "test", &back), core::InputError);
  StereoMatcherOptions bad;
  bad.num_disparities = 30;
  EXPECT_THROW(bad.Validate("test"), core::InputError);
}

}  // namespace
}  // namespace wheelsight::sensors
