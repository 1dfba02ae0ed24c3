#include "detect/ground_plane.h"

#include "core/check.h"

#include <gtest/gtest.h>

#include "tests/detect/synthetic_scene.h"

namespace wheelsight::detect {
namespace {

using testing::RenderSynthetic;
using testing::SyntheticBox;
using testing::SyntheticScene;

GroundPlaneResult Fit(const core::Frame& frame, const PlanePrior& prior = {}, int64_t index = 0,
                      const GroundPlaneOptions& options = {}) {
  return EstimateGroundPlaneRansac(frame.depth_m, RayTable(frame.depth_camera), prior, index, options);
}

SyntheticScene Corridor(double height, double pitch, double roll, uint64_t seed) {
  SyntheticScene s;
  s.camera_height_m = height;
  s.pitch_deg = pitch;
  s.roll_deg = roll;
  s.side_wall_m = 1.1;
  s.wall_ahead_m = 6.0;
  s.noise_per_m = 1.425e-3;  // Kinect v1 axial noise
  s.seed = seed;
  s.boxes.push_back({Eigen::Vector3d(-0.3, 0, 2.0), Eigen::Vector3d(0.3, 0.5, 2.4)});
  return s;
}

TEST(GroundPlane, DefaultOptionsAreValid) {
  std::string why;
  EXPECT_TRUE(RansacOptions().Check(&why)) << why;
  EXPECT_TRUE(VDisparityOptions().Check(&why)) << why;
  EXPECT_TRUE(GroundPlaneOptions().Check(&why)) << why;
  GroundPlaneOptions bad;
  bad.inlier_threshold_m = 0.0;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("inlier_threshold_m"), std::string::npos);
  bad = GroundPlaneOptions();
  bad.ransac.confidence = 1.0;
  EXPECT_FALSE(bad.Check(&why));
  bad = GroundPlaneOptions();
  bad.min_pitch_deg = 10;
  bad.max_pitch_deg = -10;
  EXPECT_FALSE(bad.Check(&why));
}

TEST(GroundPlane, AnglesFromPitchRollRoundTrip) {
  for (double pitch : {-60.0, -20.0, 0.0, 10.0}) {
    for (double roll : {-15.0, 0.0, 7.5}) {
      GroundPlane plane;
      plane.normal_in_cam = UpInCamFromPitchRoll(pitch, roll);
      plane.offset_m = 0.8;
      SetPlaneAngles(&plane);
      EXPECT_NEAR(plane.pitch_deg, pitch, 1e-9);
      EXPECT_NEAR(plane.roll_deg, roll, 1e-9);
      EXPECT_DOUBLE_EQ(plane.camera_height_m, 0.8);
    }
  }
}

TEST(GroundPlane, ExactFloorIsRecoveredExactly) {
  SyntheticScene s = Corridor(0.9, -20.0, 3.0, 1);
  s.noise_per_m = 0.0;
  const auto synthetic = RenderSynthetic(s);
  const GroundPlaneResult result = Fit(synthetic.frame);
  ASSERT_TRUE(result.plane) << result.failure;
  EXPECT_NEAR(result.plane->camera_height_m, 0.9, 1e-4);
  EXPECT_NEAR(result.plane->pitch_deg, -20.0, 0.01);
  EXPECT_NEAR(result.plane->roll_deg, 3.0, 0.01);
  EXPECT_LT(result.inlier_rms_m, 5e-4);  // wall-base points within the tightened band
  EXPECT_EQ(result.prior_used, "mount");
}

// Many poses and noise seeds: count the failures (height 2 cm, angles 1 deg).
TEST(GroundPlane, NoisyFloorWithinTolerancesOverManyPoses) {
  int failures = 0, runs = 0;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> height(0.5, 1.4), pitch(-50.0, -5.0), roll(-10.0, 10.0);
  for (int i = 0; i < 16; ++i) {
    const double h = height(rng), p = pitch(rng), r = roll(rng);
    const auto synthetic = RenderSynthetic(Corridor(h, p, r, 100 + i));
    const GroundPlaneResult result = Fit(synthetic.frame, {}, i);
    ++runs;
    if (!result.plane || std::abs(result.plane->camera_height_m - h) > 0.02 ||
        std::abs(result.plane->pitch_deg - p) > 1.0 || std::abs(result.plane->roll_deg - r) > 1.0) {
      ++failures;
      ADD_FAILURE() << "pose h=" << h << " pitch=" << p << " roll=" << r << ": "
                    << (result.plane ? "h=" + std::to_string(result.plane->camera_height_m) +
                                           " pitch=" + std::to_string(result.plane->pitch_deg) +
                                           " roll=" + std::to_string(result.plane->roll_deg)
                                     : result.failure);
    }
  }
  EXPECT_EQ(failures, 0) << "of " << runs;
}

TEST(GroundPlane, WallOnlyFrameReportsNoPlane) {
  SyntheticScene s;
  s.floor = false;
  s.pitch_deg = 0.0;
  s.wall_ahead_m = 2.0;
  s.noise_per_m = 1.425e-3;
  const GroundPlaneResult result = Fit(RenderSynthetic(s).frame);
  EXPECT_FALSE(result.plane) << "took a wall: height " << result.plane->camera_height_m;
  EXPECT_FALSE(result.failure.empty());
}

TEST(GroundPlane, CeilingAndSideWallsWithoutFloorReportNoPlane) {
  SyntheticScene s;
  s.floor = false;
  s.pitch_deg = 25.0;  // looking up
  s.ceiling_m = 2.4;
  s.side_wall_m = 1.0;
  s.wall_ahead_m = 5.0;
  const GroundPlaneResult result = Fit(RenderSynthetic(s).frame);
  EXPECT_FALSE(result.plane);
}

TEST(GroundPlane, SmallFloorStripAgainstAWallIsStillFound) {
  // Wall 1.6 m ahead: the floor fills only the bottom of the image.
  SyntheticScene s;
  s.pitch_deg = -20.0;
  s.camera_height_m = 0.8;
  s.wall_ahead_m = 1.6;
  s.noise_per_m = 1.425e-3;
  const auto synthetic = RenderSynthetic(s);
  GroundPlaneResult result = Fit(synthetic.frame);
  ASSERT_TRUE(result.plane) << result.failure;
  EXPECT_NEAR(result.plane->camera_height_m, 0.8, 0.02);
  EXPECT_NEAR(result.plane->pitch_deg, -20.0, 1.0);
  // Nearly level camera, a strip of ~30 rows: a slanted plane through the
  // wall-floor corner has more points within the band than the floor; the
  // normal test and the least-squares check reject it, with or without gravity.
  s.pitch_deg = -5.0;
  const auto strip = RenderSynthetic(s);
  result = Fit(strip.frame);
  ASSERT_TRUE(result.plane) << result.failure;
  EXPECT_NEAR(result.plane->camera_height_m, 0.8, 0.02);
  EXPECT_NEAR(result.plane->pitch_deg, -5.0, 1.0);
  PlanePrior prior;
  prior.up_from_gravity_in_cam = UpInCamFromPitchRoll(-6.0, 1.0);
  result = Fit(strip.frame, prior);
  ASSERT_TRUE(result.plane) << result.failure;
  EXPECT_NEAR(result.plane->camera_height_m, 0.8, 0.02);
  EXPECT_NEAR(result.plane->pitch_deg, -5.0, 1.0);
}

TEST(GroundPlane, GravityPriorAdmitsARollOutsideTheMountRange) {
  SyntheticScene s = Corridor(1.0, -25.0, 35.0, 3);
  const auto synthetic = RenderSynthetic(s);
  EXPECT_FALSE(Fit(synthetic.frame).plane) << "35 deg roll is outside the mount assumption";
  PlanePrior prior;
  prior.up_from_gravity_in_cam = UpInCamFromPitchRoll(-24.0, 33.0);  // accelerometer, 2 deg off
  const GroundPlaneResult result = Fit(synthetic.frame, prior);
  ASSERT_TRUE(result.plane) << result.failure;
  EXPECT_EQ(result.prior_used, "gravity");
  EXPECT_NEAR(result.plane->roll_deg, 35.0, 1.0);
  EXPECT_NEAR(result.plane->camera_height_m, 1.0, 0.02);
}

TEST(GroundPlane, PreviousPlanePriorRejectsALargeTableTop) {
  // A low camera over a big table top whose area exceeds the floor's: without
  // a prior the mount constraint admits both; the previous plane picks the floor.
  SyntheticScene s;
  s.camera_height_m = 1.0;
  s.pitch_deg = -40.0;
  s.boxes.push_back({Eigen::Vector3d(-1.5, 0.0, 0.9), Eigen::Vector3d(1.5, 0.55, 3.0)});
  s.noise_per_m = 1.425e-3;
  const auto synthetic = RenderSynthetic(s);
  PlanePrior prior;
  GroundPlane previous;
  previous.normal_in_cam = UpInCamFromPitchRoll(-39.0, 1.0);
  previous.offset_m = 1.02;
  SetPlaneAngles(&previous);
  prior.previous = previous;
  const GroundPlaneResult result = Fit(synthetic.frame, prior);
  ASSERT_TRUE(result.plane) << result.failure;
  EXPECT_EQ(result.prior_used, "previous");
  EXPECT_NEAR(result.plane->camera_height_m, 1.0, 0.02);
}

TEST(GroundPlane, SameFrameSameSeedSamePlane) {
  const auto synthetic = RenderSynthetic(Corridor(0.9, -20, 0, 5));
  const auto a = Fit(synthetic.frame, {}, 3), b = Fit(synthetic.frame, {}, 3);
  ASSERT_TRUE(a.plane && b.plane);
  EXPECT_EQ(a.plane->normal_in_cam, b.plane->normal_in_cam);
  EXPECT_EQ(a.plane->offset_m, b.plane->offset_m);
  EXPECT_EQ(a.iterations, b.iterations);
}

TEST(GroundPlane, VDisparityOnStereoFrame) {
  SyntheticScene s = Corridor(0.9, -15.0, 2.0, 9);
  s.noise_per_m = 0.0;
  const auto synthetic = RenderSynthetic(s);
  const double baseline = 0.12, fx = synthetic.frame.depth_camera.fx;
  cv::Mat disparity = cv::Mat::zeros(synthetic.frame.depth_m.size(), CV_32F);
  std::mt19937 rng(4);
  std::normal_distribution<float> noise(0.0f, 0.2f);
  for (int v = 0; v < disparity.rows; ++v)
    for (int u = 0; u < disparity.cols; ++u) {
      const float z = synthetic.frame.depth_m.at<float>(v, u);
      if (z > 0) disparity.at<float>(v, u) = static_cast<float>(fx * baseline / z) + noise(rng);
    }
  cv::Mat depth = cv::Mat::zeros(disparity.size(), CV_32F);
  for (int v = 0; v < disparity.rows; ++v)
    for (int u = 0; u < disparity.cols; ++u)
      if (disparity.at<float>(v, u) > 0) depth.at<float>(v, u) = static_cast<float>(fx * baseline) / disparity.at<float>(v, u);
  GroundPlaneOptions options;
  options.inlier_threshold_m = 0.03;
  const GroundPlaneResult result =
      EstimateGroundPlaneVDisparity(disparity, depth, RayTable(synthetic.frame.depth_camera), {}, options);
  ASSERT_TRUE(result.plane) << result.failure;
  EXPECT_NEAR(result.plane->camera_height_m, 0.9, 0.02);
  EXPECT_NEAR(result.plane->pitch_deg, -15.0, 1.0);
  EXPECT_NEAR(result.plane->roll_deg, 2.0, 1.0);
}

TEST(GroundPlane, MethodNamesRoundTripAndUnknownIsAnError) {
  EXPECT_EQ(GroundPlaneMethodFromString("ransac", "x"), GroundPlaneMethod::kRansac);
  EXPECT_EQ(GroundPlaneMethodFromString(ToString(GroundPlaneMethod::kVDisparity), "x"), GroundPlaneMethod::kVDisparity);
  EXPECT_THROW(GroundPlaneMethodFromString("hough", "opts.json: method"), core::InputError);
}

// The hypothesis list keeps the strongest distinct planes: a similar plane
// (within 2 deg and 5 cm) replaces a weaker one and is refused by a
// stronger one; a full list takes only planes stronger than its weakest;
// prior planes are added unless a similar one is listed.
TEST(GroundPlane, StrongestPlanesKeepsTheStrongestDistinct) {
  auto plane = [](double tilt_deg, double offset) {
    Plane3 p;
    const double a = tilt_deg * M_PI / 180.0;
    p.normal = Eigen::Vector3d(0.0, -std::cos(a), -std::sin(a));
    p.offset = offset;
    return p;
  };
  const Plane3 a = plane(0, 1.0), b = plane(0, 1.03), c = plane(0, 1.5), d = plane(10, 1.0);
  internal::StrongestPlanes top(2);
  auto listed = [&] {
    std::vector<std::pair<int, double>> out;
    for (const auto& h : top.hypotheses()) out.emplace_back(h.count, h.plane.offset);
    return out;
  };
  using List = std::vector<std::pair<int, double>>;
  EXPECT_TRUE(top.Add(10, a));
  EXPECT_FALSE(top.Add(8, b));  // similar to a and weaker
  EXPECT_EQ(listed(), (List{{10, 1.0}}));
  EXPECT_TRUE(top.Add(12, b));  // replaces a
  EXPECT_TRUE(top.Add(5, c));
  EXPECT_EQ(listed(), (List{{12, 1.03}, {5, 1.5}}));
  EXPECT_FALSE(top.Add(5, d));  // full, not stronger than the weakest
  EXPECT_TRUE(top.Add(7, d));   // c drops out
  EXPECT_EQ(listed(), (List{{12, 1.03}, {7, 1.0}}));
  EXPECT_NEAR(top.hypotheses()[1].plane.normal.y(), -std::cos(10 * M_PI / 180.0), 1e-15);
  top.AddUnlessSimilar(20, a);  // similar to b: not added
  top.AddUnlessSimilar(9, c);
  EXPECT_EQ(listed(), (List{{12, 1.03}, {9, 1.5}}));
}

}  // namespace
}  // namespace wheelsight::detect
