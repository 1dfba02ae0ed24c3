// The cleanup evaluation on a constructed disparity where every count is
// known: two foreground boxes with the background between them unmeasured
// (the fill bridges them: invented depth), a small wrong blob (removed).
#include "eval/cleanup_eval.h"

#include <gtest/gtest.h>

#include "core/check.h"
#include "sensors/simulate.h"
#include "sim/trajectory.h"
#include "tests/eval/run_test_util.h"

namespace wheelsight::eval {
namespace {

constexpr double kFb = 100.0;  // fx * baseline (px m): 1 m = 100 px, 4 m = 25 px

struct Constructed {
  cv::Mat disparity, truth_m;
};

// 40 x 20: background at 4 m, boxes at 1 m in columns 5-14 and 25-34; the
// sensor sees the boxes and the outer background exactly, nothing between
// the boxes, and a wrong 2x2 blob (60 px) in the left background.
Constructed Make() {
  Constructed c;
  c.truth_m = cv::Mat(20, 40, CV_32F, cv::Scalar(4.0f));
  c.truth_m(cv::Rect(5, 0, 10, 20)).setTo(1.0f);
  c.truth_m(cv::Rect(25, 0, 10, 20)).setTo(1.0f);
  c.disparity = cv::Mat(20, 40, CV_32F, cv::Scalar(25.0f));
  c.disparity(cv::Rect(5, 0, 10, 20)).setTo(100.0f);
  c.disparity(cv::Rect(25, 0, 10, 20)).setTo(100.0f);
  c.disparity(cv::Rect(15, 0, 10, 20)).setTo(0.0f);
  c.disparity(cv::Rect(1, 5, 2, 2)).setTo(60.0f);
  return c;
}

detect::DisparityCleanupOptions Cleanup() {
  detect::DisparityCleanupOptions o;
  o.min_region_px = 5;
  o.region_max_step_px = 1.0;
  o.max_hole_px = 0;
  o.median_size = 3;
  return o;
}

TEST(CleanupEval, CountsEveryStepOnAConstructedPair) {
  const Constructed c = Make();
  std::vector<CleanupStepCounts> steps;
  AddCleanupFrame(c.disparity, c.truth_m, kFb, Cleanup(), CleanupEvalOptions{}, &steps);
  ASSERT_EQ(steps.size(), 4u);
  const CleanupStepCounts &raw = steps[0], &removal = steps[1], &fill = steps[2], &median = steps[3];
  EXPECT_EQ(raw.step, "raw");
  EXPECT_EQ(raw.pixels, 800);
  EXPECT_EQ(raw.valid_after, 600);
  EXPECT_EQ(raw.bad_after, 4);  // the blob
  EXPECT_EQ(raw.changed, 0);

  EXPECT_EQ(removal.step, "remove_small_regions");
  EXPECT_EQ(removal.changed, 4);
  EXPECT_EQ(removal.cleared, 4);
  EXPECT_EQ(removal.cleared_bad, 4);
  EXPECT_EQ(removal.valid_after, 596);
  EXPECT_EQ(removal.bad_after, 0);

  // The gap between the boxes (10 x 20) is filled at the boxes' 1 m: wrong
  // and bridging; the blob's hole is filled with the background: right.
  EXPECT_EQ(fill.step, "fill_holes");
  EXPECT_EQ(fill.filled, 204);
  EXPECT_EQ(fill.filled_bad, 200);
  EXPECT_EQ(fill.filled_bridge, 200);
  EXPECT_EQ(fill.valid_after, 800);
  EXPECT_EQ(fill.bad_after, 200);

  // A 3x3 median of piecewise-constant 10-wide strips keeps the bridge.
  EXPECT_EQ(median.step, "median");
  EXPECT_EQ(median.valid_after, 800);
  EXPECT_EQ(median.bad_after, 200);

  // A second frame adds up.
  AddCleanupFrame(c.disparity, c.truth_m, kFb, Cleanup(), CleanupEvalOptions{}, &steps);
  EXPECT_EQ(steps[2].filled_bridge, 400);
  EXPECT_EQ(steps[0].pixels, 1600);
}

TEST(CleanupEval, NoBridgeWhenTheGapIsNearerThanTheBoxes) {
  Constructed c = Make();
  // The truth between the boxes is a bar in front of them (0.8 m): the fill
  // at 1 m is 25 px off (wrong) but invents no depth beyond the boxes.
  c.truth_m(cv::Rect(15, 0, 10, 20)).setTo(0.8f);
  std::vector<CleanupStepCounts> steps;
  AddCleanupFrame(c.disparity, c.truth_m, kFb, Cleanup(), CleanupEvalOptions{}, &steps);
  EXPECT_EQ(steps[2].filled, 204);
  EXPECT_EQ(steps[2].filled_bad, 200);
  EXPECT_EQ(steps[2].filled_bridge, 0);
}

TEST(CleanupEval, RejectsANonStereoSequenceNamingIt) {
  const std::string dir = testing_util::FreshDir("cleanup_eval");
  const auto scene = testing_util::WriteSmallScene(dir, "corridor", scenes::SceneType::kCorridor);
  sensors::SimulateOptions sim;
  sim.sensor = "ideal";
  sim.max_frames = 1;
  sensors::Simulate(sim::LoadTrajectory(scene.trajectory_path), sim, dir + "/seq");
  try {
    RunCleanupEval(dir + "/seq", CleanupEvalOptions{});
    FAIL() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no stereo disparity"), std::string::npos) << e.what();
  }
  CleanupEvalOptions bad;
  bad.bad_px = 0.0;
  EXPECT_THROW(RunCleanupEval(dir + "/seq", bad), core::InputError);
}

}  // namespace
}  // namespace wheelsight::eval
