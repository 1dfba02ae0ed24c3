#include "eval/line_quality.h"

#include <gtest/gtest.h>

namespace wheelsight::eval {
namespace {

// A frontal plane at 2 m whose right half steps back to 3 m: the true
// boundary is the pair of columns 99/100.
GroundTruthFrame StepFrame() {
  GroundTruthFrame t;
  t.depth_m = cv::Mat(200, 200, CV_32F, cv::Scalar(2.0f));
  t.depth_m(cv::Rect(100, 0, 100, 200)).setTo(3.0f);
  t.class_id = cv::Mat(200, 200, CV_8U, cv::Scalar(2));
  return t;
}

core::PinholeCamera Camera() {
  core::PinholeCamera c;
  c.width = 200, c.height = 200, c.fx = c.fy = 200, c.cx = c.cy = 99.5;
  return c;
}

TEST(LineQuality, TrueBoundaryOfADepthStepAndAClassChange) {
  GroundTruthFrame t = StepFrame();
  const cv::Mat b = TrueBoundaryImage(t, Camera(), TrueBoundaryOptions());
  EXPECT_EQ(cv::countNonZero(b), 2 * 200);
  EXPECT_EQ(b.at<uint8_t>(50, 99), 255);
  EXPECT_EQ(b.at<uint8_t>(50, 100), 255);
  // A class change alone (same depth) is a boundary too.
  t.depth_m.setTo(2.0f);
  t.class_id(cv::Rect(0, 150, 200, 50)).setTo(1);
  EXPECT_EQ(cv::countNonZero(TrueBoundaryImage(t, Camera(), TrueBoundaryOptions())), 2 * 200);
}

TEST(LineQuality, NormalDiscontinuityOfACorner) {
  // Two planes meeting at a convex corner (a wall edge seen head-on): depth
  // continuous, normals 90 degrees apart.
  GroundTruthFrame t;
  t.depth_m = cv::Mat(100, 100, CV_32F);
  t.class_id = cv::Mat(100, 100, CV_8U, cv::Scalar(2));
  for (int v = 0; v < 100; ++v)
    for (int u = 0; u < 100; ++u) {
      // z = 2 + |x| with x = (u - 49.5) / 100 * z  ->  z = 2 / (1 - |u - 49.5| / 100)
      t.depth_m.at<float>(v, u) = static_cast<float>(2.0 / (1.0 - std::abs(u - 49.5) / 100.0));
    }
  core::PinholeCamera c;
  c.width = c.height = 100, c.fx = c.fy = 100, c.cx = c.cy = 49.5;
  const cv::Mat b = TrueBoundaryImage(t, c, TrueBoundaryOptions());
  // Normals from 2 px probes blur the corner over +-2 px.
  EXPECT_GT(cv::countNonZero(b(cv::Rect(46, 50, 8, 1))), 0);
  EXPECT_EQ(b.at<uint8_t>(50, 20), 0);
  EXPECT_EQ(b.at<uint8_t>(50, 80), 0);
}

TEST(LineQuality, PrecisionAndRecallOfSegments) {
  const cv::Mat b = TrueBoundaryImage(StepFrame(), Camera(), TrueBoundaryOptions());
  // On the boundary over the full height: precision 1, recall 1.
  LineQuality q = ScoreLines({{cv::Point2f(99.5f, 0), cv::Point2f(99.5f, 199)}}, b);
  EXPECT_NEAR(q.Precision(), 1.0, 1e-9);
  EXPECT_NEAR(q.Recall(), 1.0, 1e-9);
  // Half as long: recall about 1/2 (+ the 2 px tolerance at its end).
  q = ScoreLines({{cv::Point2f(99.5f, 0), cv::Point2f(99.5f, 99)}}, b);
  EXPECT_NEAR(q.Precision(), 1.0, 1e-9);
  EXPECT_NEAR(q.Recall(), 102.0 / 200.0, 0.01);
  // 10 px away: nothing matches.
  q = ScoreLines({{cv::Point2f(110, 0), cv::Point2f(110, 199)}}, b);
  EXPECT_EQ(q.Precision(), 0.0);
  EXPECT_EQ(q.Recall(), 0.0);
  // A segment crossing the boundary horizontally: only 2 + 2 px (+ 2 columns) of its 100 px match.
  q = ScoreLines({{cv::Point2f(50, 100), cv::Point2f(150, 100)}}, b);
  EXPECT_NEAR(q.Precision(), 6.0 / 100.0, 0.011);
}

}  // namespace
}  // namespace wheelsight::eval
