#include "detect/drop_off_detector.h"

#include <gtest/gtest.h>

#include "tests/detect/hazard_scene.h"

namespace wheelsight::detect {
namespace {

using testing::HazardScene;
using testing::RenderHazardScene;

DropOffResult Detect(const testing::HazardFrame& hf, const DropOffOptions& options = DropOffOptions()) {
  const FloorFrame floor(hf.plane);
  DropOffInput in;
  in.depth_m = hf.frame.depth_m;
  in.points_in_floor = hf.points_in_floor;
  in.ground_mask = hf.ground_mask;
  in.rays = &hf.rays;
  in.floor = &floor;
  in.depth_noise_per_m = 0.0;
  in.discontinuity_lines = HoughSegments(DepthDiscontinuityMap(hf.frame.depth_m, DepthDiscontinuityOptions()),
                                         DepthDiscontinuityOptions().hough);
  return DetectDropOffs(in, options);
}

TEST(DropOffDetector, DefaultOptionsAreValid) {
  std::string why;
  EXPECT_TRUE(DropOffOptions().Check(&why)) << why;
  DropOffOptions bad;
  bad.frontier_options.min_drop_m = 0;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("frontier"), std::string::npos);
}

// A floor ending at z = lip with a lower floor `drop` below: the frontier
// finds the lip at its exact distance and the drop height.
class DropHeights : public ::testing::TestWithParam<double> {};

TEST_P(DropHeights, FrontierFindsLipDistanceAndHeight) {
  const double drop = GetParam();
  for (double lip : {1.5, 2.5, 3.5}) {
    HazardScene s;
    s.AddFloor(-1.0, lip, 0.0);
    s.AddFloor(lip, 9.0, -drop, 3.0, cv::Vec3b(90, 90, 140));
    const DropOffResult r = Detect(RenderHazardScene(s));
    ASSERT_EQ(r.frontier.size(), 1u) << "lip " << lip << " drop " << drop;
    const DropOff& d = r.frontier[0];
    // One row of floor at z covers about (h^2 + z^2) / (h f): 1.6 cm at 2.5 m.
    EXPECT_NEAR(d.distance_m, lip, 0.03 + 0.004 * lip * lip) << "lip " << lip;
    ASSERT_TRUE(d.drop_height_m.has_value());
    EXPECT_NEAR(*d.drop_height_m, drop, 0.01);
    EXPECT_LT(std::abs(d.segment.a_in_floor.z() - d.segment.b_in_floor.z()), 0.05);  // frontal edge
    ASSERT_EQ(r.drop_offs.size(), 1u);
    EXPECT_NEAR(r.drop_offs[0].distance_m, d.distance_m, 1e-9);
  }
}

INSTANTIATE_TEST_SUITE_P(CurbToStairwell, DropHeights, ::testing::Values(0.10, 0.12, 0.4, 1.0));

TEST(DropOffDetector, NoReturnBeyondTheLip) {
  // Nothing at all beyond the lip (a stairwell too deep for the sensor).
  HazardScene s;
  s.AddFloor(-1.0, 2.0, 0.0);
  const DropOffResult r = Detect(RenderHazardScene(s));
  ASSERT_EQ(r.frontier.size(), 1u);
  EXPECT_NEAR(r.frontier[0].distance_m, 2.0, 0.03);
  EXPECT_FALSE(r.frontier[0].drop_height_m.has_value());
  // Switched off, the same frame has none.
  DropOffOptions off;
  off.frontier_options.no_return = false;
  EXPECT_TRUE(Detect(RenderHazardScene(s), off).frontier.empty());
}

TEST(DropOffDetector, WallsBoxesAndFloorFadeOutAreNotDropOffs) {
  HazardScene s;
  s.AddFloor(-1.0, 9.0, 0.0);
  s.boxes.push_back({Eigen::Vector3d(-3, 0, 4.0), Eigen::Vector3d(3, 2.5, 4.2), cv::Vec3b(200, 200, 200)});  // wall
  s.boxes.push_back({Eigen::Vector3d(-0.3, 0, 2.0), Eigen::Vector3d(0.3, 0.5, 2.4), cv::Vec3b(40, 40, 200)});  // box
  EXPECT_TRUE(Detect(RenderHazardScene(s)).drop_offs.empty());
  // A floor that simply runs out of range beyond 4 m of depth is no drop-off either.
  HazardScene far;
  far.AddFloor(-1.0, 30.0, 0.0);
  EXPECT_TRUE(Detect(RenderHazardScene(far)).drop_offs.empty());
}

TEST(DropOffDetector, SeedMaskVariantConfirmsAndFusionKeepsOne) {
  HazardScene s;
  s.AddFloor(-1.0, 2.0, 0.0);
  s.AddFloor(2.0, 9.0, -0.4, 3.0, cv::Vec3b(90, 90, 140));
  const DropOffResult r = Detect(RenderHazardScene(s));
  ASSERT_FALSE(r.mask.empty());
  ASSERT_EQ(r.drop_offs.size(), 1u);
  EXPECT_EQ(r.drop_offs[0].source, "fused");
  // Alone, the mask variant is not enough (min_sources_without_frontier = 2).
  DropOffOptions only_mask;
  only_mask.frontier = false;
  EXPECT_TRUE(Detect(RenderHazardScene(s), only_mask).drop_offs.empty());
  only_mask.min_sources_without_frontier = 1;
  const DropOffResult m = Detect(RenderHazardScene(s), only_mask);
  ASSERT_EQ(m.drop_offs.size(), 1u);
  EXPECT_NEAR(m.drop_offs[0].distance_m, 2.0, 0.05);
  // require_frontier: the seed variants' agreement alone is not enough.
  DropOffOptions both_seed;
  both_seed.frontier = false;
  both_seed.min_sources_without_frontier = 1;
  both_seed.require_frontier = true;
  EXPECT_TRUE(Detect(RenderHazardScene(s), both_seed).drop_offs.empty());
  // ... while a cluster with a frontier member is kept.
  DropOffOptions with_frontier;
  with_frontier.require_frontier = true;
  const DropOffResult f = Detect(RenderHazardScene(s), with_frontier);
  ASSERT_EQ(f.drop_offs.size(), 1u);
  EXPECT_EQ(f.drop_offs[0].source, "fused");
}

TEST(HazardGeometry, DistanceToSegment) {
  Segment3 s;
  s.a_in_floor = Eigen::Vector3d(-1, 0, 2);
  s.b_in_floor = Eigen::Vector3d(1, 0, 2);
  EXPECT_DOUBLE_EQ(HorizontalDistanceToSegment(s), 2.0);
  s.a_in_floor = Eigen::Vector3d(1, 0, 0);
  s.b_in_floor = Eigen::Vector3d(3, 5, 0);
  EXPECT_DOUBLE_EQ(HorizontalDistanceToSegment(s), 1.0);
}

}  // namespace
}  // namespace wheelsight::detect
