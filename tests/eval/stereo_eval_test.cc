#include "eval/stereo_eval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <string>

#include "core/check.h"
#include "core/image_io.h"
#include "sensors/stereo_matcher.h"

namespace wheelsight::eval {
namespace {

TEST(StereoEval, CountsStrictlyGreaterMissingAsBadAndSkipsUnknownTruth) {
  // One row: truth 10 everywhere except an unknown pixel.
  cv::Mat truth(1, 6, CV_32F, cv::Scalar(10.0f));
  truth.at<float>(0, 5) = 0.0f;                       // unknown: not evaluated
  cv::Mat d = (cv::Mat_<float>(1, 6) << 10.5f, 11.0f, 12.0f, 12.5f, 0.0f, 3.0f);
  const StereoScore s = ScoreDisparity(d, truth, cv::Mat());
  EXPECT_EQ(s.evaluated, 5);
  EXPECT_EQ(s.matched, 4);
  // errors 0.5, 1, 2, 2.5, missing: > 0.5 -> 1, 2, 2.5, missing.
  EXPECT_DOUBLE_EQ(s.bad05, 4.0 / 5);
  EXPECT_DOUBLE_EQ(s.bad1, 3.0 / 5);
  EXPECT_DOUBLE_EQ(s.bad2, 2.0 / 5);
  EXPECT_DOUBLE_EQ(s.bad2_matched, 1.0 / 4);
  EXPECT_DOUBLE_EQ(s.density, 4.0 / 5);
  EXPECT_DOUBLE_EQ(BadFraction(d, truth, cv::Mat(), 1.0, false), s.bad1);
  EXPECT_DOUBLE_EQ(BadFraction(d, truth, cv::Mat(), 2.0, true), s.bad2_matched);
}

TEST(StereoEval, MaskSelectsOnly255) {
  cv::Mat truth(1, 4, CV_32F, cv::Scalar(5.0f));
  cv::Mat d = (cv::Mat_<float>(1, 4) << 5.0f, 9.0f, 9.0f, 9.0f);
  cv::Mat mask = (cv::Mat_<uint8_t>(1, 4) << 255, 128, 0, 255);
  const StereoScore s = ScoreDisparity(d, truth, mask);
  EXPECT_EQ(s.evaluated, 2);
  EXPECT_DOUBLE_EQ(s.bad1, 0.5);
}

TEST(StereoEval, NonFiniteDisparityIsUnmatched) {
  cv::Mat truth(1, 2, CV_32F, cv::Scalar(5.0f));
  cv::Mat d = (cv::Mat_<float>(1, 2) << std::numeric_limits<float>::quiet_NaN(), 5.0f);
  const StereoScore s = ScoreDisparity(d, truth, cv::Mat());
  EXPECT_EQ(s.matched, 1);
  EXPECT_DOUBLE_EQ(s.bad05, 0.5);
}

TEST(StereoEval, ReadsPfmWithInfAsUnknownAndScalesIntegerImages) {
  const std::string dir = ::testing::TempDir();
  cv::Mat pfm = (cv::Mat_<float>(2, 2) << 1.5f, std::numeric_limits<float>::infinity(), 3.0f, 4.25f);
  core::WritePfm(dir + "/gt.pfm", pfm);
  const cv::Mat read = ReadDisparityImage(dir + "/gt.pfm", 1.0);
  ASSERT_EQ(read.size(), cv::Size(2, 2));
  EXPECT_FLOAT_EQ(read.at<float>(0, 0), 1.5f);   // rows top-down after the bottom-up file
  EXPECT_FLOAT_EQ(read.at<float>(0, 1), 0.0f);
  EXPECT_FLOAT_EQ(read.at<float>(1, 1), 4.25f);

  cv::Mat png16 = (cv::Mat_<uint16_t>(1, 3) << 0, 256, 1000);
  core::WriteImageAtomic(dir + "/gt16.png", png16);
  const cv::Mat px = ReadDisparityImage(dir + "/gt16.png", 256.0);
  EXPECT_FLOAT_EQ(px.at<float>(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(px.at<float>(0, 1), 1.0f);
  EXPECT_FLOAT_EQ(px.at<float>(0, 2), 1000.0f / 256.0f);
}

TEST(StereoEval, RefusesBadInputNamingTheFile) {
  const std::string dir = ::testing::TempDir();
  cv::Mat colour(2, 2, CV_8UC3, cv::Scalar(1, 2, 3));
  core::WriteImageAtomic(dir + "/colour.png", colour);
  try {
    ReadDisparityImage(dir + "/colour.png", 1.0);
    FAIL() << "colour image accepted";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("colour.png"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadDisparityImage(dir + "/colour.png", 0.0), core::InputError);
  EXPECT_THROW(ReadDisparityImage(dir + "/does_not_exist.png", 1.0), core::InputError);
  EXPECT_THROW(RequireSameSize(colour, "a.png", cv::Size(3, 2), "gt.png"), core::InputError);
}

// The exactness test: alg117 (PatchMatch Stereo) scored with Middlebury's
// ground truth and masks reproduces the published v2 table's bad-1.0 figures.
TEST(StereoEval, ReproducesPublishedMiddleburyBad1OfAlg117) {
  const std::string root = std::string(WS_REALDATA_DIR) + "/middlebury";
  if (!std::filesystem::exists(root + "/tsukuba/alg117.png")) {
    GTEST_SKIP() << "Middlebury real data not found at " << root << " (../shared/realdata absent)";
  }
  struct Case {
    const char* name;
    double scale;
    double nonocc, all, disc;  // published bad-1.0, percent
  };
  const Case cases[] = {{"tsukuba", 16, 2.09, 2.33, 9.31},
                        {"venus", 8, 0.21, 0.39, 2.62},
                        {"teddy", 4, 2.99, 8.16, 9.62},
                        {"cones", 4, 2.47, 7.80, 7.11}};
  for (const Case& c : cases) {
    const std::string dir = root + "/" + c.name + "/";
    const cv::Mat truth = ReadDisparityImage(dir + "groundtruth.png", c.scale);
    const cv::Mat result = ReadDisparityImage(dir + "alg117.png", c.scale);
    const double published[3] = {c.nonocc, c.all, c.disc};
    const char* masks[3] = {"nonocc.png", "all.png", "disc.png"};
    for (int m = 0; m < 3; ++m) {
      const cv::Mat mask = ReadEvalMask(dir + masks[m]);
      ASSERT_EQ(mask.size(), truth.size());
      const StereoScore s = ScoreDisparity(result, truth, mask);
      const double percent = 100.0 * s.bad1;
      EXPECT_NEAR(std::round(percent * 100.0) / 100.0, published[m], 1e-9)
          << c.name << " " << masks[m] << ": " << percent;
    }
  }
}

}  // namespace
}  // namespace wheelsight::eval

namespace wheelsight::eval {
namespace {

// Our Triclops-style matcher against OpenCV's StereoBM defaults at the same
// window, at non-occluded pixels of the real Middlebury pairs.
TEST(StereoEval, TriclopsStyleMatcherIsNoWorseThanStereoBmDefaultsOnMiddlebury) {
  const std::string root = std::string(WS_REALDATA_DIR) + "/middlebury";
  if (!std::filesystem::exists(root + "/tsukuba/imL.png")) {
    GTEST_SKIP() << "Middlebury real data not found at " << root << " (../shared/realdata absent)";
  }
  struct Case { const char* name; double scale; int num_disparities; };
  const Case cases[] = {{"tsukuba", 16, 16}, {"venus", 8, 32}, {"teddy", 4, 64}, {"cones", 4, 64}};
  for (const Case& c : cases) {
    const std::string dir = root + "/" + c.name + "/";
    const cv::Mat truth = ReadDisparityImage(dir + "groundtruth.png", c.scale);
    const cv::Mat mask = ReadEvalMask(dir + "nonocc.png");
    const cv::Mat left = core::ReadImage(dir + "imL.png"), right = core::ReadImage(dir + "imR.png");
    sensors::StereoMatcherOptions ours;
    ours.num_disparities = c.num_disparities;
    const StereoScore s_ours = ScoreDisparity(sensors::MatchStereo(left, right, ours), truth, mask);
    const StereoScore s_bm = ScoreDisparity(
        sensors::MatchStereoOpenCvBmDefaults(left, right, ours.mask_size, 0, c.num_disparities), truth, mask);
    std::printf("[ %s nonocc ] ours bad2_matched %.2f%% density %.1f%% | StereoBM %.2f%% density %.1f%%\n", c.name,
                100 * s_ours.bad2_matched, 100 * s_ours.density, 100 * s_bm.bad2_matched, 100 * s_bm.density);
    EXPECT_LE(s_ours.bad2_matched, s_bm.bad2_matched) << c.name;
    // A density a correlation camera plausibly reaches on such scenes.
    EXPECT_GT(s_ours.density, 0.6) << c.name;
    EXPECT_LT(s_ours.density, 0.95) << c.name;
  }
}

}  // namespace
}  // namespace wheelsight::eval
