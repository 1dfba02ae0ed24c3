#include "detect/pipeline.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/check.h"
#include "tests/detect/synthetic_scene.h"
#include "tests/detect/preset_for.h"

namespace wheelsight::detect {
namespace {

using testing::RenderSynthetic;
using testing::ScoreGroundMask;
using testing::SyntheticBox;
using testing::SyntheticScene;

// A room: side walls, a far wall, a box in the corridor, a box off to the side,
// a table (top only: an overhang) on the right.
SyntheticScene Room(uint64_t seed, double noise = 1.425e-3) {
  SyntheticScene s;
  s.camera_height_m = 0.9;
  s.pitch_deg = -22.0;
  s.roll_deg = 2.0;
  s.side_wall_m = 1.5;
  s.wall_ahead_m = 5.5;
  s.noise_per_m = noise;
  s.seed = seed;
  s.boxes.push_back({Eigen::Vector3d(-0.15, 0.0, 2.2), Eigen::Vector3d(0.25, 0.45, 2.6)});
  s.boxes.push_back({Eigen::Vector3d(-1.2, 0.0, 1.6), Eigen::Vector3d(-0.8, 0.3, 2.0), cv::Vec3b(200, 60, 40)});
  s.boxes.push_back({Eigen::Vector3d(0.6, 0.70, 3.0), Eigen::Vector3d(1.4, 0.74, 3.8), cv::Vec3b(60, 160, 200)});
  return s;
}

TEST(Pipeline, DefaultOptionsAreValid) {
  std::string why;
  EXPECT_TRUE(PipelineOptions().Check(&why)) << why;
  for (const char* sensor : {"kinect_v1", "bumblebee2", "ideal", "tum"}) {
    EXPECT_TRUE(PresetFor(sensor).Check(&why)) << sensor << ": " << why;
  }
  EXPECT_TRUE(FloorPointsOptions().Check(&why)) << why;
  EXPECT_TRUE(DisparityCleanupOptions().Check(&why)) << why;
  PipelineOptions bad;
  bad.obstacles.stride_px = 0;
  EXPECT_THROW(Pipeline{bad}, core::InputError);
}

TEST(Pipeline, SyntheticRoomGroundObstaclesAndFrame) {
  const auto synthetic = RenderSynthetic(Room(11));
  Pipeline pipeline(PresetFor("kinect_v1"));
  const Detections d = pipeline.Process(synthetic.frame);
  ASSERT_TRUE(d.ground_plane) << pipeline.last().ground_plane.failure;
  EXPECT_NEAR(d.ground_plane->camera_height_m, 0.9, 0.02);
  EXPECT_NEAR(d.ground_plane->pitch_deg, -22.0, 1.0);
  EXPECT_NEAR(d.ground_plane->roll_deg, 2.0, 1.0);
  const auto score = ScoreGroundMask(d.ground_mask, synthetic.truth_class, synthetic.frame.depth_m);
  EXPECT_GE(score.tp, 0.99) << "fp " << score.fp;
  EXPECT_LE(score.fp, 0.005) << "tp " << score.tp;
  // Nearest obstacle in the corridor: the box's front face at z = 2.2 (it spans x = 0).
  ASSERT_TRUE(d.nearest_obstacle_m);
  EXPECT_NEAR(*d.nearest_obstacle_m, 2.2, 0.10);
  // The side box is an obstacle outside the corridor; the table is marked at its footprint.
  bool side_box = false, table = false;
  for (const Obstacle& o : d.obstacles) {
    if (!o.in_corridor && o.max_in_floor.x() < -0.7 && o.min_in_floor.x() > -1.3) side_box = true;
    if (o.min_in_floor.y() > 0.6 && o.min_in_floor.x() > 0.5) table = true;
  }
  EXPECT_TRUE(side_box);
  EXPECT_TRUE(table);
  const cv::Mat& occupancy = pipeline.last().obstacles.occupancy;
  // Cell under the middle of the table top (x = 1.0, z = 3.4): row = (5 - z) / 0.02, col = (x + 2.5) / 0.02.
  const int row = static_cast<int>((5.0 - 3.4) / 0.02), col = static_cast<int>((1.0 + 2.5) / 0.02);
  int occupied = cv::countNonZero(occupancy(cv::Rect(col - 10, row - 10, 21, 21)));
  EXPECT_GT(occupied, 50) << "table footprint not in the grid";
  // Free floor in front of the corridor box (x = 0, z = 1.5) stays free.
  EXPECT_EQ(cv::countNonZero(occupancy(cv::Rect(static_cast<int>(2.5 / 0.02) - 5, static_cast<int>(3.5 / 0.02) - 5, 11, 11))), 0);
  for (const char* stage : {"ground_plane", "floor_frame", "ground_classification", "obstacles", "top_down", "total"}) {
    EXPECT_TRUE(d.timing_ms.count(stage)) << stage;
  }
  EXPECT_EQ(d.top_down.type(), CV_8UC3);
  EXPECT_EQ(d.top_down.rows, 250);
  EXPECT_EQ(d.top_down.cols, 250);
  cv::imwrite(::testing::TempDir() + "wheelsight_detect_synthetic_overlay.png",
              RenderOverlay(synthetic.frame.color_bgr, d.ground_mask, pipeline.last().obstacles.obstacle_mask));
  cv::imwrite(::testing::TempDir() + "wheelsight_detect_synthetic_topdown.png", d.top_down);
}

// Ground mask quality over noise seeds: count the frames that miss the seed's best figures.
TEST(Pipeline, GroundMaskOverSeeds) {
  int failures = 0;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    const auto synthetic = RenderSynthetic(Room(seed * 31));
    Pipeline pipeline(PipelineOptions{});
    const Detections d = pipeline.Process(synthetic.frame);
    if (!d.ground_plane) { ++failures; continue; }
    const auto score = ScoreGroundMask(d.ground_mask, synthetic.truth_class, synthetic.frame.depth_m);
    if (score.tp < 0.99 || score.fp > 0.005) {
      ++failures;
      ADD_FAILURE() << "seed " << seed << ": tp " << score.tp << " fp " << score.fp;
    }
  }
  EXPECT_EQ(failures, 0);
}

TEST(Pipeline, WallOnlyFrameHasNoPlaneNoGroundNoObstacles) {
  SyntheticScene s;
  s.floor = false;
  s.pitch_deg = 0.0;
  s.wall_ahead_m = 1.5;
  s.noise_per_m = 1.425e-3;
  Pipeline pipeline(PipelineOptions{});
  const Detections d = pipeline.Process(RenderSynthetic(s).frame);
  EXPECT_FALSE(d.ground_plane);
  EXPECT_EQ(cv::countNonZero(d.ground_mask), 0);
  EXPECT_TRUE(d.obstacles.empty());
  EXPECT_FALSE(d.nearest_obstacle_m);
}

TEST(Pipeline, PreviousPlaneIsUsedOnTheNextFrame) {
  Pipeline pipeline(PipelineOptions{});
  auto first = RenderSynthetic(Room(3));
  first.frame.index = 0;
  ASSERT_TRUE(pipeline.Process(first.frame).ground_plane);
  EXPECT_EQ(pipeline.last().ground_plane.prior_used, "mount");
  auto second = RenderSynthetic(Room(4));
  second.frame.index = 1;
  second.frame.timestamp_s = 1.0 / 30;
  ASSERT_TRUE(pipeline.Process(second.frame).ground_plane);
  EXPECT_EQ(pipeline.last().ground_plane.prior_used, "previous");
  pipeline.Reset();
  ASSERT_TRUE(pipeline.Process(second.frame).ground_plane);
  EXPECT_EQ(pipeline.last().ground_plane.prior_used, "mount");
}

TEST(Pipeline, GravityFromTheFrameIsUsed) {
  auto synthetic = RenderSynthetic(Room(5));
  synthetic.frame.gravity_in_cam = -UpInCamFromPitchRoll(-21.0, 2.5);
  Pipeline pipeline(PipelineOptions{});
  ASSERT_TRUE(pipeline.Process(synthetic.frame).ground_plane);
  EXPECT_EQ(pipeline.last().ground_plane.prior_used, "gravity");
}

TEST(Pipeline, FrameWithoutDepthIsAnInputError) {
  core::Frame frame;
  frame.index = 7;
  Pipeline pipeline(PipelineOptions{});
  try {
    pipeline.Process(frame);
    FAIL() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 7"), std::string::npos) << e.what();
  }
  frame.depth_m = cv::Mat::zeros(100, 100, CV_32F);  // not the camera's 640x480
  EXPECT_THROW(pipeline.Process(frame), core::InputError);
}

TEST(Pipeline, StereoFrameRunsCleanupAndFindsTheFloor) {
  const auto synthetic = RenderSynthetic(Room(8, 0.0));
  core::Frame frame = synthetic.frame;
  frame.baseline_m = 0.12;
  frame.disparity_px = cv::Mat::zeros(frame.depth_m.size(), CV_32F);
  cv::Mat noise(frame.depth_m.size(), CV_32F);
  cv::RNG rng(3);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 0.15);
  for (int v = 0; v < frame.depth_m.rows; ++v)
    for (int u = 0; u < frame.depth_m.cols; ++u) {
      const float z = frame.depth_m.at<float>(v, u);
      // Holes: every 7th column block has no match (textureless stripes).
      if (z > 0 && (u / 9) % 7 != 3) frame.disparity_px.at<float>(v, u) = 525.0f * 0.12f / z + noise.at<float>(v, u);
    }
  frame.depth_m.release();
  for (GroundPlaneMethod method : {GroundPlaneMethod::kRansac, GroundPlaneMethod::kVDisparity}) {
    PipelineOptions options = PresetFor("bumblebee2");
    options.ground_plane.method = method;
    Pipeline pipeline(options);
    const Detections d = pipeline.Process(frame);
    ASSERT_TRUE(d.ground_plane) << ToString(method) << ": " << pipeline.last().ground_plane.failure;
    EXPECT_NEAR(d.ground_plane->camera_height_m, 0.9, 0.02) << ToString(method);
    EXPECT_NEAR(d.ground_plane->pitch_deg, -22.0, 1.0) << ToString(method);
    EXPECT_TRUE(d.timing_ms.count("disparity_cleanup"));
    EXPECT_GT(pipeline.last().cleanup.filled_px, 10000);
    const auto score = ScoreGroundMask(d.ground_mask, synthetic.truth_class, synthetic.frame.depth_m);
    EXPECT_GE(score.tp, 0.95) << ToString(method);
    EXPECT_LE(score.fp, 0.01) << ToString(method);
  }
}

}  // namespace
}  // namespace wheelsight::detect
