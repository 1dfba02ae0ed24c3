#include "detect/stairs_detector.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/check.h"
#include "tests/detect/hazard_scene.h"

namespace wheelsight::detect {
namespace {

using testing::HazardScene;

HazardScene Stairs(double first_riser_z, int steps, double rise, double run) {
  HazardScene s;
  s.AddFloor(-1.0, 9.0, 0.0);
  for (int k = 0; k < steps; ++k) {
    const cv::Vec3b c(static_cast<uint8_t>(120 + 20 * (k % 2)), 130, 110);
    s.boxes.push_back({Eigen::Vector3d(-0.8, 0.0, first_riser_z + k * run),
                       Eigen::Vector3d(0.8, (k + 1) * rise, first_riser_z + 3.0), c});
  }
  return s;
}

StairsResult DetectInFrame(const testing::HazardFrame& hf, const StairsOptions& options = StairsOptions()) {
  const FloorFrame floor(hf.plane);
  StairsInput in;
  in.depth_m = hf.frame.depth_m;
  in.points_in_floor = hf.points_in_floor;
  in.ground_mask = hf.ground_mask;
  in.floor = &floor;
  return DetectStairsUp(in, options);
}

StairsResult Detect(const HazardScene& scene, const StairsOptions& options = StairsOptions()) {
  return DetectInFrame(testing::RenderHazardScene(scene), options);
}

TEST(StairsDetector, DefaultOptionsAreValid) {
  std::string why;
  EXPECT_TRUE(StairsOptions().Check(&why)) << why;
  StairsOptions bad;
  bad.geometric.max_rise_m = 0.05;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_EQ(StairsMethodFromString("both", "x"), StairsMethod::kBoth);
  EXPECT_THROW(StairsMethodFromString("nope", "x"), core::InputError);
}

TEST(StairsDetector, GeometricFindsFirstRiserRiseAndRun) {
  for (const double rise : {0.12, 0.17, 0.20}) {
    for (const double z : {1.4, 2.0}) {
      const StairsResult r = Detect(Stairs(z, 5, rise, 0.28));
      ASSERT_EQ(r.stairs.size(), 1u) << "rise " << rise << " at " << z;
      const StairsUp& st = r.stairs[0];
      EXPECT_NEAR(st.distance_m, z, 0.03);
      ASSERT_TRUE(st.rise_m && st.run_m);
      EXPECT_NEAR(*st.rise_m, rise, 0.01);
      EXPECT_NEAR(*st.run_m, 0.28, 0.03);
      EXPECT_GE(st.steps, 2);
      EXPECT_NEAR(st.segment.a_in_floor.x(), -0.8, 0.05);
      EXPECT_NEAR(st.segment.b_in_floor.x(), 0.8, 0.05);
    }
  }
}

// Far away a stereo camera reads the first riser's top low (its correlation
// window rounds the nosing off) and loses the second riser, while the treads
// sit at their levels: the stairs are still found from the treads. A first
// riser whose top is far below the first tread is not the stairs' riser.
TEST(StairsDetector, FirstRiserReadLowWithTreadsAtTheirLevels) {
  const double z0 = 2.0, rise = 0.17, run = 0.28;
  auto detect_with_riser_top_cut = [&](double cut_m) {
    testing::HazardFrame hf = testing::RenderHazardScene(Stairs(z0, 4, rise, run));
    for (int v = 0; v < hf.points_in_floor.rows; ++v) {
      for (int u = 0; u < hf.points_in_floor.cols; ++u) {
        cv::Vec3f& q = hf.points_in_floor.at<cv::Vec3f>(v, u);
        if (std::isnan(q[1])) continue;
        const bool first_riser_top = std::abs(q[2] - z0) < 0.03 && q[1] > rise - cut_m && q[1] < rise + 0.005;
        const bool second_riser = std::abs(q[2] - (z0 + run)) < 0.03 && q[1] > rise + 0.005 && q[1] < 2 * rise;
        if (first_riser_top || second_riser) q = cv::Vec3f(NAN, NAN, NAN);
      }
    }
    return DetectInFrame(hf);
  };
  const StairsResult low = detect_with_riser_top_cut(0.05);
  ASSERT_EQ(low.stairs.size(), 1u);
  EXPECT_NEAR(low.stairs[0].distance_m, z0, 0.03);
  EXPECT_GE(low.stairs[0].steps, 3);
  ASSERT_TRUE(low.stairs[0].rise_m);
  EXPECT_NEAR(*low.stairs[0].rise_m, rise, 0.01);
  // Only 0.09 m of riser below a 0.17 m tread: refused (and the low riser's
  // 0.08 m is no rise of its own).
  EXPECT_TRUE(detect_with_riser_top_cut(0.09).stairs.empty());
}

TEST(StairsDetector, BoxesAndTooHighStepsAreNotStairs) {
  HazardScene box;
  box.AddFloor(-1.0, 9.0, 0.0);
  box.boxes.push_back({Eigen::Vector3d(-0.4, 0, 2.0), Eigen::Vector3d(0.4, 0.45, 2.5)});
  box.boxes.push_back({Eigen::Vector3d(0.6, 0, 2.2), Eigen::Vector3d(1.2, 0.15, 2.8)});  // a low single step
  EXPECT_TRUE(Detect(box).stairs.empty());
  // Steps of 0.30 m are outside the 0.10-0.22 m rise band.
  EXPECT_TRUE(Detect(Stairs(1.8, 4, 0.30, 0.35)).stairs.empty());
}

// The tread-level chain: 0.05 is below the rise range; from 0.17, level 2
// is the last one within 0.035 m of 2 x 0.17 (0.35, not 0.33), level 3 the
// one near 3 x 0.174 (the rise refitted through 0.17 and 0.35); 0.80 is too
// far from 4 x 0.171. A chain needs a first level in [min_rise, max_rise].
TEST(StairsDetector, LongestLevelChainFollowsTheRefittedRise) {
  GeometricStairsOptions o;
  o.min_rise_m = 0.10;
  o.max_rise_m = 0.22;
  o.level_tolerance_m = 0.035;
  EXPECT_EQ(internal::LongestLevelChain({0.05, 0.17, 0.33, 0.35, 0.51, 0.80}, o),
            (std::vector<double>{0.17, 0.35, 0.51}));
  EXPECT_EQ(internal::LongestLevelChain({0.12, 0.30}, o), (std::vector<double>{0.12}));
  EXPECT_TRUE(internal::LongestLevelChain({0.30, 0.60}, o).empty());
}

}  // namespace
}  // namespace wheelsight::detect
