#include "detect/stairs_detector.h"

#include <gtest/gtest.h>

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

StairsResult Detect(const HazardScene& scene, const StairsOptions& options = StairsOptions()) {
  const testing::HazardFrame hf = testing::RenderHazardScene(scene);
  const FloorFrame floor(hf.plane);
  StairsInput in;
  in.depth_m = hf.frame.depth_m;
  in.points_in_floor = hf.points_in_floor;
  in.ground_mask = hf.ground_mask;
  in.floor = &floor;
  return DetectStairsUp(in, options);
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

TEST(StairsDetector, BoxesAndTooHighStepsAreNotStairs) {
  HazardScene box;
  box.AddFloor(-1.0, 9.0, 0.0);
  box.boxes.push_back({Eigen::Vector3d(-0.4, 0, 2.0), Eigen::Vector3d(0.4, 0.45, 2.5)});
  box.boxes.push_back({Eigen::Vector3d(0.6, 0, 2.2), Eigen::Vector3d(1.2, 0.15, 2.8)});  // a low single step
  EXPECT_TRUE(Detect(box).stairs.empty());
  // Steps of 0.30 m are outside the 0.10-0.22 m rise band.
  EXPECT_TRUE(Detect(Stairs(1.8, 4, 0.30, 0.35)).stairs.empty());
}

}  // namespace
}  // namespace wheelsight::detect
