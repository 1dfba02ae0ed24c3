#include "detect/line_detector.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>
#include <random>

namespace wheelsight::detect {
namespace {

TEST(LineDetector, DefaultOptionsAreValid) {
  std::string why;
  EXPECT_TRUE(RidgeLineOptions().Check(&why)) << why;
  EXPECT_TRUE(CannyLineOptions().Check(&why)) << why;
  EXPECT_TRUE(DepthDiscontinuityOptions().Check(&why)) << why;
  RidgeLineOptions bad;
  bad.scale_k = 1;
  EXPECT_FALSE(bad.Check(&why));
}

TEST(LineDetector, ThinningMatchesOpenCvContrib) {
  std::mt19937 rng(3);
  int failures = 0;
  for (int trial = 0; trial < 10; ++trial) {
    cv::Mat img = cv::Mat::zeros(120, 160, CV_8U);
    std::uniform_int_distribution<int> x(5, 150), y(5, 110), r(2, 12);
    for (int k = 0; k < 8; ++k) {
      cv::line(img, {x(rng), y(rng)}, {x(rng), y(rng)}, 255, r(rng) / 2 + 1);
      cv::circle(img, {x(rng), y(rng)}, r(rng), 255, cv::FILLED);
    }
    cv::Mat reference;
    cv::ximgproc::thinning(img, reference, cv::ximgproc::THINNING_ZHANGSUEN);
    if (cv::countNonZero(reference != ThinZhangSuen(img)) != 0) ++failures;
  }
  EXPECT_EQ(failures, 0);
}

TEST(LineDetector, RemoveShortEdgesByLength) {
  cv::Mat e = cv::Mat::zeros(50, 50, CV_8U);
  cv::line(e, {5, 5}, {45, 5}, 255);     // 41 px
  cv::line(e, {5, 20}, {12, 20}, 255);   // 8 px
  EXPECT_EQ(RemoveShortEdges(&e, 15), 1);
  EXPECT_EQ(cv::countNonZero(e), 41);
}

// Two flat regions meeting at a vertical boundary (plus mild texture): the
// ridge detector puts one segment on it; its standard deviation peaks there.
TEST(LineDetector, RidgeLineOnATextureBoundary) {
  cv::Mat img(240, 320, CV_8UC3);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 3);
  for (int v = 0; v < img.rows; ++v) {
    for (int u = 0; u < img.cols; ++u) {
      const double base = u < 160 ? 80 : 170;
      const uint8_t g = cv::saturate_cast<uint8_t>(base + noise(rng));
      img.at<cv::Vec3b>(v, u) = cv::Vec3b(g, g, cv::saturate_cast<uint8_t>(g + (u < 160 ? 30 : -20)));
    }
  }
  RidgeLineOptions o;
  const RidgeLineResult r = DetectRidgeLines(img, o);
  ASSERT_FALSE(r.segments.empty());
  for (const LineSegment2& s : r.segments) {
    EXPECT_NEAR(0.5 * (s.a.x + s.b.x), 159.5, 2.0);
    EXPECT_GT(s.AngleToHorizontalDeg(), 85.0);
  }
  double longest = 0;
  for (const auto& s : r.segments) longest = std::max(longest, s.LengthPx());
  EXPECT_GT(longest, 150.0);
  const CannyLineResult c = DetectCannyLines(img, CannyLineOptions());
  ASSERT_FALSE(c.segments.empty());
  EXPECT_NEAR(0.5 * (c.segments[0].a.x + c.segments[0].b.x), 159.5, 2.0);
}

TEST(LineDetector, DepthDiscontinuityOnTheNearSideAcrossHoles) {
  cv::Mat depth(100, 100, CV_32F, cv::Scalar(2.0f));
  depth(cv::Rect(50, 0, 50, 100)).setTo(4.0f);
  depth(cv::Rect(50, 0, 10, 100)).setTo(0.0f);  // a 10 px band without readings beside the edge
  DepthDiscontinuityOptions o;
  const cv::Mat m = DepthDiscontinuityMap(depth, o);
  EXPECT_EQ(m.at<uint8_t>(50, 49), 255);   // near side, next to the holes
  EXPECT_EQ(m.at<uint8_t>(50, 61), 0);     // far side is never marked
  EXPECT_EQ(m.at<uint8_t>(50, 20), 0);
  o.max_hole_px = 4;                        // too short a bridge
  EXPECT_EQ(DepthDiscontinuityMap(depth, o).at<uint8_t>(50, 49), 0);
}

}  // namespace
}  // namespace wheelsight::detect
