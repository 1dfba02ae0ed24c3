// Walkable inclines are no obstacle (ObstacleOptions::incline_test): a ramp
// rising from the floor, and the landing at its top, are walkable in the
// scoring contract at any height, while boxes, table tops and walls stay
// obstacles, also where the only border they show with depth is the floor
// at their foot.
#include <gtest/gtest.h>

#include <optional>

#include "detect/depth_geometry.h"
#include "detect/floor_frame.h"
#include "detect/obstacles.h"
#include "detect/pipeline.h"
#include "tests/detect/preset_for.h"
#include "tests/detect/synthetic_scene.h"

namespace wheelsight::detect {
namespace {

using testing::RenderSynthetic;
using testing::SyntheticFrame;
using testing::SyntheticScene;

// The obstacle stage on the exact floor (no ground mask: the floor is what
// lies within min_height_m of it).
ObstacleResult Detect(const SyntheticScene& scene, const SyntheticFrame& f, const ObstacleOptions& options) {
  const RayTable rays(f.frame.depth_camera);
  GroundPlane plane;
  plane.normal_in_cam = f.world_from_cam_linear.transpose() * Eigen::Vector3d(0, 1, 0);
  plane.offset_m = plane.camera_height_m = scene.camera_height_m;
  plane.pitch_deg = scene.pitch_deg;
  const FloorFrame floor(plane);
  const cv::Mat points = ComputeFloorPoints(f.frame.depth_m, rays, floor, FloorPointsOptions());
  return DetectObstacles(f.frame.depth_m, points, cv::Mat(), options);
}

ObstacleResult Detect(const SyntheticScene& scene, const ObstacleOptions& options) {
  return Detect(scene, RenderSynthetic(scene), options);
}

// Calls edit(point in the floor frame, ray in the camera (z = 1), depth) on
// every floor pixel with depth of `f`; edit may change the depth.
template <typename Edit>
void EditFloorReadings(SyntheticFrame* f, Edit edit) {
  const core::PinholeCamera& cam = f->frame.depth_camera;
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      float& z = f->frame.depth_m.at<float>(v, u);
      if (z <= 0.0f || f->truth_class.at<uint8_t>(v, u) != testing::kFloor) continue;
      const Eigen::Vector3d ray((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      edit(f->ToWorld(ray * z), ray, &z);
    }
  }
}

// An 8 deg ramp from 1.5 m ahead, 2 m long, then its landing, and a wall
// 4.6 m ahead: the only obstacle in the corridor is the wall.
SyntheticScene RampToAWall() {
  SyntheticScene s;
  s.camera_height_m = 0.9;
  s.pitch_deg = -20.0;
  s.ramp_foot_m = 1.5;
  s.ramp_length_m = 2.0;
  s.ramp_slope_deg = 8.0;
  s.wall_ahead_m = 4.6;
  return s;
}

TEST(ObstacleIncline, ARampAndItsLandingAreNoObstacle) {
  const ObstacleResult result = Detect(RampToAWall(), ObstacleOptions());
  ASSERT_TRUE(result.nearest_in_corridor_m);
  EXPECT_NEAR(*result.nearest_in_corridor_m, 4.6, 0.03);  // the wall
  ASSERT_FALSE(result.walkable_incline.empty());
  EXPECT_GT(cv::countNonZero(result.walkable_incline), 1000);
}

TEST(ObstacleIncline, WithoutTheTestTheRampIsTheNearestObstacle) {
  ObstacleOptions options;
  options.incline_test = false;
  const ObstacleResult result = Detect(RampToAWall(), options);
  ASSERT_TRUE(result.nearest_in_corridor_m);
  // Where the ramp rises past min_height_m: 1.5 + 0.02 / tan(8 deg) = 1.64 m.
  EXPECT_NEAR(*result.nearest_in_corridor_m, 1.64, 0.03);
  EXPECT_TRUE(result.walkable_incline.empty());
}

TEST(ObstacleIncline, ANoisyRampIsNoObstacleEither) {
  // Kinect-like depth noise (sigma_z = 1.425e-3 z^2); the wall at 4.6 m.
  SyntheticScene s = RampToAWall();
  s.noise_per_m = 1.425e-3;
  const ObstacleResult result = Detect(s, ObstacleOptions());
  ASSERT_TRUE(result.nearest_in_corridor_m);
  EXPECT_GT(*result.nearest_in_corridor_m, 4.4);
}

TEST(ObstacleIncline, ASteepSlopeIsAnObstacle) {
  // A 30 deg "ramp" is no walkable incline: its foot is the nearest obstacle.
  SyntheticScene s = RampToAWall();
  s.ramp_slope_deg = 30.0;
  s.ramp_length_m = 0.5;
  const ObstacleResult result = Detect(s, ObstacleOptions());
  ASSERT_TRUE(result.nearest_in_corridor_m);
  EXPECT_NEAR(*result.nearest_in_corridor_m, 1.5 + 0.02 / std::tan(30.0 * M_PI / 180.0), 0.03);
}

TEST(ObstacleIncline, BoxesAndTableTopsStayObstacles) {
  SyntheticScene s;
  s.wall_ahead_m = 4.6;
  // A 0.15 m box 1.6 m ahead; a table top (no legs) 0.72-0.75 m high from 1.2 m.
  s.boxes.push_back({Eigen::Vector3d(-0.2, 0.0, 1.6), Eigen::Vector3d(0.2, 0.15, 1.9)});
  ObstacleResult result = Detect(s, ObstacleOptions());
  ASSERT_TRUE(result.nearest_in_corridor_m);
  EXPECT_NEAR(*result.nearest_in_corridor_m, 1.6, 0.02);
  s.boxes.push_back({Eigen::Vector3d(-0.6, 0.72, 1.2), Eigen::Vector3d(0.6, 0.75, 2.2)});
  result = Detect(s, ObstacleOptions());
  ASSERT_TRUE(result.nearest_in_corridor_m);
  EXPECT_NEAR(*result.nearest_in_corridor_m, 1.2, 0.02);
}

TEST(ObstacleIncline, ALowBoxWhoseOnlyBorderWithDepthIsTheFloorAtItsFootStays) {
  // A 0.10 m box 1.2 m ahead whose surroundings return nothing but the
  // floor before it (a Kinect's projector shadow, nothing in range beyond):
  // every border pixel with depth is walkable floor, but the box rises
  // above that border's height.
  SyntheticScene s;
  s.boxes.push_back({Eigen::Vector3d(-0.3, 0.0, 1.2), Eigen::Vector3d(0.3, 0.10, 1.4)});
  SyntheticFrame f = RenderSynthetic(s);
  EditFloorReadings(&f, [](const Eigen::Vector3d& p, const Eigen::Vector3d&, float* z) {
    if (p.z() > 1.18) *z = 0.0f;
  });
  const ObstacleResult result = Detect(s, f, ObstacleOptions());
  ASSERT_TRUE(result.nearest_in_corridor_m);
  EXPECT_NEAR(*result.nearest_in_corridor_m, 1.2, 0.02);
}

TEST(ObstacleIncline, APatchOfFloorNoiseIsCleared) {
  // Readings 3 cm above a level floor in a patch about 3 m ahead (a far
  // floor's noise) are no obstacle: level, and within incline_max_step_m of
  // the floor around them; without the test they are the nearest obstacle
  // (the patch's near edge, moved along its rays: 2.92 - 0.03 x 2.92 / 0.9).
  SyntheticScene s;
  s.wall_ahead_m = 4.6;
  SyntheticFrame f = RenderSynthetic(s);
  EditFloorReadings(&f, [&f](const Eigen::Vector3d& p, const Eigen::Vector3d& ray, float* z) {
    if (std::abs(p.x()) > 0.15 || std::abs(p.z() - 3.0) > 0.08) return;
    // Move the reading along its ray to 0.03 m above the floor.
    const Eigen::Vector3d d = f.world_from_cam_linear * ray;
    *z = static_cast<float>((0.03 - f.camera_in_world.y()) / d.y());
  });
  ObstacleResult result = Detect(s, f, ObstacleOptions());
  ASSERT_TRUE(result.nearest_in_corridor_m);
  EXPECT_NEAR(*result.nearest_in_corridor_m, 4.6, 0.03);
  ObstacleOptions off;
  off.incline_test = false;
  result = Detect(s, f, off);
  ASSERT_TRUE(result.nearest_in_corridor_m);
  EXPECT_NEAR(*result.nearest_in_corridor_m, 2.82, 0.03);
}

TEST(ObstacleIncline, ThroughTheKinectPipelineTheWallBeyondARampIsTheNearest) {
  // The whole pipeline (ground plane, ground mask, obstacles, one frame) on
  // a noisy Kinect-like frame: a 6 deg ramp 1.8 m ahead, its landing, side
  // walls and a wall 4.8 m ahead.
  SyntheticScene s = RampToAWall();
  s.ramp_foot_m = 1.8;
  s.ramp_slope_deg = 6.0;
  s.wall_ahead_m = 4.8;
  s.side_wall_m = 1.5;
  s.noise_per_m = 1.425e-3;
  s.seed = 5;
  const SyntheticFrame f = RenderSynthetic(s);
  Pipeline pipeline(PresetFor("kinect_v1"));
  const Detections d = pipeline.Process(f.frame);
  ASSERT_TRUE(d.ground_plane) << pipeline.last().ground_plane.failure;
  EXPECT_NEAR(d.ground_plane->camera_height_m, 0.9, 0.02);
  ASSERT_TRUE(d.nearest_obstacle_m);
  EXPECT_NEAR(*d.nearest_obstacle_m, 4.8, 0.1);
  // Off, the ramp is the nearest (0.02 / tan(6 deg) = 0.19 m past its foot).
  PipelineOptions off = PresetFor("kinect_v1");
  off.obstacles.incline_test = false;
  Pipeline without(off);
  const Detections e = without.Process(f.frame);
  ASSERT_TRUE(e.nearest_obstacle_m);
  EXPECT_LT(*e.nearest_obstacle_m, 2.3);
}

TEST(ObstacleIncline, OptionsAreChecked) {
  std::string why;
  ObstacleOptions o;
  EXPECT_TRUE(o.Check(&why)) << why;
  o.incline_window_px = 8;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("incline_window_px"), std::string::npos);
  o = ObstacleOptions();
  o.incline_max_noisy_slope_deg = o.incline_max_slope_deg - 1.0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("incline"), std::string::npos);
  o = ObstacleOptions();
  o.incline_island_disagree_fraction = 1.5;
  EXPECT_FALSE(o.Check(&why));
}

}  // namespace
}  // namespace wheelsight::detect
