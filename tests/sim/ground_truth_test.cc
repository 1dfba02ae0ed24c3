#include "sim/ground_truth.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/image_io.h"
#include "tests/sim/test_scenes.h"

namespace wheelsight::sim {
namespace {

using scenes::SemanticClass;
using testing::AddBox;
using testing::AddFloor;
using testing::CameraPose;

scenes::Hazard DropHazard(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          scenes::HazardType type = scenes::HazardType::kDropOff) {
  scenes::Hazard hazard;
  hazard.type = type;
  hazard.a = a;
  hazard.b = b;
  hazard.depth_m = 0.2;
  return hazard;
}

TEST(GroundTruthTest, DefaultOptionsMatchTheContract) {
  const GroundTruthOptions options;
  EXPECT_EQ(options.ground_height_tolerance_m, 0.02);
  EXPECT_EQ(options.ground_normal_tolerance_deg, 10.0);
  EXPECT_EQ(options.hazard_visible_fraction, 0.30);
  EXPECT_EQ(options.hazard_max_distance_m, 4.0);
  EXPECT_EQ(options.corridor_half_width_m, 0.40);
  EXPECT_EQ(options.corridor_length_m, 5.0);
  EXPECT_EQ(options.obstacle_min_height_m, 0.02);
  EXPECT_EQ(options.obstacle_max_height_m, 1.5);
  EXPECT_GT(options.hazard_samples, 0);
}

TEST(GroundTruthTest, FloorFrameAxes) {
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(1.0, 0.9, 2.0), 30.0, -20.0, 4.0);
  const core::Rigid3d floor_from_world = FloorFromWorld(pose, 0.1);
  // Origin: the camera centre's vertical projection onto the floor.
  EXPECT_LT((floor_from_world * Eigen::Vector3d(1.0, 0.1, 2.0)).norm(), 1e-12);
  // Yaw 30 deg (left) from -Z: ahead is (-sin 30, 0, -cos 30), right is (cos 30, 0, -sin 30).
  const double s = std::sin(testing::Deg(30)), c = std::cos(testing::Deg(30));
  const Eigen::Vector3d ahead = floor_from_world * Eigen::Vector3d(1.0 - 2 * s, 0.6, 2.0 - 2 * c);
  EXPECT_LT((ahead - Eigen::Vector3d(0, 0.5, 2)).norm(), 1e-12);
  const Eigen::Vector3d right = floor_from_world * Eigen::Vector3d(1.0 + 3 * c, 0.1, 2.0 - 3 * s);
  EXPECT_LT((right - Eigen::Vector3d(3, 0, 0)).norm(), 1e-12);
  // Looking straight down, ahead is the image's up direction.
  const core::Rigid3d down = CameraPose(Eigen::Vector3d(0, 1, 0), 0.0, -90.0, 0.0);
  EXPECT_LT((FloorFromWorld(down, 0.0) * Eigen::Vector3d(0, 0, -1) - Eigen::Vector3d(0, 0, 1)).norm(), 1e-9);
}

struct PoseCase {
  double yaw, pitch, roll, height;
};

TEST(GroundTruthTest, CameraHeightPitchRollAndFloorPlaneAreExact) {
  scenes::Scene scene;
  AddFloor(&scene, 0.0f, -30, 30, -30, 30);
  RayCaster caster(scene);
  core::PinholeCamera camera;
  camera.width = 64;
  camera.height = 48;
  camera.cx = 31.5;
  camera.cy = 23.5;
  camera.fx = camera.fy = 52.5;
  const PoseCase cases[] = {{0, -20, 0, 0.9}, {45, -35, 7, 1.1}, {-120, 10, -12, 0.5}, {200, -60, 25, 1.4}, {0, 0, 0, 0.7}};
  for (const PoseCase& c : cases) {
    const double floor_height = 0.25;
    const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0.3, floor_height + c.height, -0.4), c.yaw, c.pitch, c.roll);
    const FrameTruth truth = ComputeGroundTruth(caster, camera, pose, floor_height, 1.5, GroundTruthOptions{});
    EXPECT_NEAR(truth.camera_height_m, c.height, 1e-12);
    EXPECT_NEAR(truth.pitch_deg, c.pitch, 1e-9);
    EXPECT_NEAR(truth.roll_deg, c.roll, 1e-9);
    // n . X + d = 0 for points of the floor plane, in the camera frame; n points up.
    const core::Rigid3d cam_from_world = pose.inverse();
    for (const Eigen::Vector3d& p : {Eigen::Vector3d(1, floor_height, 2), Eigen::Vector3d(-3, floor_height, 0.5)}) {
      EXPECT_NEAR(truth.floor_normal_in_cam.dot(cam_from_world * p) + truth.floor_offset_m, 0.0, 1e-12);
    }
    EXPECT_NEAR((pose.linear() * truth.floor_normal_in_cam - Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-12);
    // The detector's formula from the normal agrees.
    const Eigen::Vector3d& n = truth.floor_normal_in_cam;
    EXPECT_NEAR(std::asin(n.z()) * 180 / M_PI, c.pitch, 1e-9);
    EXPECT_NEAR(std::atan2(-n.x(), -n.y()) * 180 / M_PI, c.roll, 1e-9);
  }
}

TEST(GroundTruthTest, FloorHeightAtStepsOverObstacles) {
  scenes::Scene scene = testing::StepScene(-3.0f, 0.2f, 1.0f);
  AddBox(&scene, Eigen::Vector3f(-0.3f, 0, -1.3f), Eigen::Vector3f(0.3f, 0.5f, -0.7f), SemanticClass::kObstacle, 9);
  RayCaster caster(scene);
  EXPECT_NEAR(FloorHeightAt(caster, 0.0, 0.0), 0.0, 1e-6);
  EXPECT_NEAR(FloorHeightAt(caster, 0.0, -1.0), 0.0, 1e-6);   // under the box
  EXPECT_NEAR(FloorHeightAt(caster, 0.5, -5.0), -0.2, 1e-6);  // the lower floor
  EXPECT_EQ(FloorHeightAt(caster, 5.0, 0.0), 0.0);            // nothing below
}

// Upper floor with a box on it and the lower floor beyond a 0.2 m drop.
TEST(GroundTruthTest, GroundMaskExcludesTheBoxAndTheLowerFloor) {
  scenes::Scene scene = testing::StepScene(-3.0f, 0.2f, 3.0f);
  const int box = AddBox(&scene, Eigen::Vector3f(-0.3f, 0, -2.0f), Eigen::Vector3f(0.3f, 0.4f, -1.5f),
                         SemanticClass::kObstacle, 9);
  // A floor-class surface tilted 15 degrees and a barely raised floor patch (1 cm: still ground).
  const int tilted = testing::AddQuad(&scene, Eigen::Vector3f(0.35f, 0.0f, -1.2f), Eigen::Vector3f(0.85f, 0.0f, -1.2f),
                                      Eigen::Vector3f(0.85f, 0.1340f, -1.7f), Eigen::Vector3f(0.35f, 0.1340f, -1.7f),
                                      SemanticClass::kFloor, 10);
  const int mat = AddFloor(&scene, 0.01f, -0.9f, -0.4f, -1.6f, -1.0f, SemanticClass::kFloor, 11);
  RayCaster caster(scene);
  const core::PinholeCamera camera;  // 640x480, f = 525
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0, 0.9, 0), 0, -20);
  const FrameTruth truth = ComputeGroundTruth(caster, camera, pose, 0.0, 0.0, GroundTruthOptions{});
  const RenderBuffers buffers = caster.Render(camera, pose);
  int upper = 0, lower = 0, on_box = 0, on_tilted = 0, on_mat = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const int mesh = buffers.mesh_id.at<int32_t>(v, u);
      const bool ground = truth.ground_mask.at<uint8_t>(v, u) == 255;
      const bool expected = mesh == 0 || mesh == mat;
      ASSERT_EQ(ground, expected) << "pixel " << u << "," << v << " mesh " << mesh;
      upper += mesh == 0;
      lower += mesh == 2;
      on_box += mesh == box;
      on_tilted += mesh == tilted;
      on_mat += mesh == mat;
    }
  }
  EXPECT_GT(upper, 1000);
  EXPECT_GT(lower, 1000);
  EXPECT_GT(on_box, 500);
  EXPECT_GT(on_tilted, 100);
  EXPECT_GT(on_mat, 100);
  EXPECT_EQ(cv::countNonZero(truth.class_id == static_cast<int>(SemanticClass::kFloor)),
            upper + lower + on_tilted + on_mat);
  // Depth is the exact render.
  EXPECT_EQ(cv::norm(truth.depth_m, buffers.depth_m, cv::NORM_INF), 0.0);
}

TEST(GroundTruthTest, RampIsGroundWithinItsSlopeNearTheFloorHeight) {
  scenes::Scene scene;
  AddFloor(&scene, 0.0f, -3, 3, -2, 2);
  // A 15-degree ramp rising from z = -2 towards -Z.
  const float rise = std::tan(static_cast<float>(testing::Deg(15)));
  testing::AddQuad(&scene, Eigen::Vector3f(-1, 0, -2), Eigen::Vector3f(1, 0, -2), Eigen::Vector3f(1, rise, -3),
                   Eigen::Vector3f(-1, rise, -3), SemanticClass::kRamp, 2);
  RayCaster caster_without(scene);
  const core::PinholeCamera camera;
  // Camera standing on the ramp's foot: floor height 0; the ramp's lowest
  // 0.02 m is ground only when the scene declares a ramp of that slope.
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0, 0.9, -1.0), 0, -30);
  const FrameTruth without = ComputeGroundTruth(caster_without, camera, pose, 0.0, 0.0, GroundTruthOptions{});
  scenes::Hazard ramp;
  ramp.type = scenes::HazardType::kRamp;
  ramp.a = Eigen::Vector3d(-1, 0, -2);
  ramp.b = Eigen::Vector3d(1, 0, -2);
  ramp.slope_deg = 15;
  scene.hazards.push_back(ramp);
  RayCaster caster_with(scene);
  const FrameTruth with = ComputeGroundTruth(caster_with, camera, pose, 0.0, 0.0, GroundTruthOptions{});
  const RenderBuffers buffers = caster_with.Render(camera, pose);
  int ramp_ground = 0, ramp_high = 0;
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      if (buffers.mesh_id.at<int32_t>(v, u) != 1) continue;
      EXPECT_EQ(without.ground_mask.at<uint8_t>(v, u), 0);
      const float y = buffers.point_in_world.at<cv::Vec3f>(v, u)[1];
      const bool ground = with.ground_mask.at<uint8_t>(v, u) == 255;
      ASSERT_EQ(ground, y <= 0.02f) << u << "," << v;
      ramp_ground += ground;
      ramp_high += !ground;
    }
  EXPECT_GT(ramp_ground, 50);
  EXPECT_GT(ramp_high, 1000);
}

// Flat floor, camera 0.9 m up looking along -Z, level: the image's right edge
// at depth z is x = z * (639.5 - 319.5) / 525.
class HazardRuleTest : public ::testing::Test {
 protected:
  void SetUp() override { AddFloor(&scene_, 0.0f, -20, 20, -20, 20); }
  FrameTruth Run(const GroundTruthOptions& options = GroundTruthOptions{}) {
    for (size_t i = 0; i < scene_.hazards.size(); ++i) scene_.hazards[i].id = static_cast<int>(i);
    RayCaster caster(scene_);
    return ComputeGroundTruth(caster, camera_, pose_, 0.0, 0.0, options);
  }
  // A segment on the floor at depth z of which `inside` (a fraction) lies inside the image.
  scenes::Hazard Crossing(double z, double inside, double length = 1.0) {
    const double edge = z * 320.0 / 525.0;
    return DropHazard(Eigen::Vector3d(edge - inside * length, 0, -z), Eigen::Vector3d(edge + (1 - inside) * length, 0, -z));
  }
  scenes::Scene scene_;
  core::PinholeCamera camera_;
  core::Rigid3d pose_ = CameraPose(Eigen::Vector3d(0, 0.9, 0));
};

TEST_F(HazardRuleTest, ThirtyPercentInsideTheImageIsTheThreshold) {
  scene_.hazards = {Crossing(3.0, 0.29), Crossing(3.0, 0.31)};
  for (int samples : {64, 1000}) {
    GroundTruthOptions options;
    options.hazard_samples = samples;
    const FrameTruth truth = Run(options);
    ASSERT_EQ(truth.all_hazards.size(), 2u);
    EXPECT_NEAR(truth.all_hazards[0].visible_fraction, 0.29, 1.0 / samples);
    EXPECT_LT(truth.all_hazards[0].visible_fraction, 0.30);
    EXPECT_GE(truth.all_hazards[1].visible_fraction, 0.30);
    ASSERT_EQ(truth.hazards.size(), 1u) << samples;
    EXPECT_EQ(truth.hazards[0].hazard->id, 1);
    // Nearest point: the segment's inner end, x = edge - 0.31, 3 m ahead.
    EXPECT_NEAR(truth.hazards[0].distance_m, std::hypot(3.0, 3.0 * 320.0 / 525.0 - 0.31), 1e-12);
  }
}

TEST_F(HazardRuleTest, DistanceLimitIsFourMetresHorizontally) {
  scene_.hazards = {DropHazard(Eigen::Vector3d(-0.5, 0, -3.99), Eigen::Vector3d(0.5, 0, -3.99)),
                    DropHazard(Eigen::Vector3d(-0.5, 0, -4.01), Eigen::Vector3d(0.5, 0, -4.01)),
                    // Oblique: nearest point (0.6, -2.0) at sqrt(0.36 + 4) m.
                    DropHazard(Eigen::Vector3d(0.6, 0, -2.0), Eigen::Vector3d(1.2, 0, -5.0))};
  const FrameTruth truth = Run();
  ASSERT_EQ(truth.all_hazards.size(), 3u);
  EXPECT_NEAR(truth.all_hazards[0].distance_m, 3.99, 1e-12);
  EXPECT_NEAR(truth.all_hazards[1].distance_m, 4.01, 1e-12);
  EXPECT_NEAR(truth.all_hazards[2].distance_m, std::sqrt(0.36 + 4.0), 1e-12);
  EXPECT_NEAR(truth.all_hazards[0].visible_fraction, 1.0, 1e-12);
  EXPECT_NEAR(truth.all_hazards[1].visible_fraction, 1.0, 1e-12);
  ASSERT_EQ(truth.hazards.size(), 2u);
  EXPECT_EQ(truth.hazards[0].hazard->id, 0);
  EXPECT_EQ(truth.hazards[1].hazard->id, 2);
}

TEST_F(HazardRuleTest, OccludedBehindAndOutOfRangeAreNotVisible) {
  scene_.hazards = {DropHazard(Eigen::Vector3d(-0.5, 0, -3.0), Eigen::Vector3d(0.5, 0, -3.0)),   // behind the box
                    DropHazard(Eigen::Vector3d(-0.5, 0, 2.0), Eigen::Vector3d(0.5, 0, 2.0)),     // behind the camera
                    DropHazard(Eigen::Vector3d(-1.7, 0, -3.0), Eigen::Vector3d(-1.2, 0, -3.0)),  // behind glass
                    DropHazard(Eigen::Vector3d(0.5, 0, -3.0), Eigen::Vector3d(1.8, 0, -3.0))};   // partly hidden
  AddBox(&scene_, Eigen::Vector3f(-0.6f, 0, -2.2f), Eigen::Vector3f(0.7f, 1.2f, -2.0f), SemanticClass::kObstacle, 5);
  // Glass does not hide a hazard.
  scenes::Material glass;
  glass.transparent = true;
  scene_.materials.push_back(glass);
  AddBox(&scene_, Eigen::Vector3f(-1.4f, 0, -2.2f), Eigen::Vector3f(-0.7f, 1.2f, -2.0f), SemanticClass::kGlass, 6, 0);
  const FrameTruth truth = Run(GroundTruthOptions{});
  ASSERT_EQ(truth.all_hazards.size(), 4u);
  EXPECT_EQ(truth.all_hazards[0].visible_fraction, 0.0);
  EXPECT_EQ(truth.all_hazards[1].visible_fraction, 0.0);
  EXPECT_NEAR(truth.all_hazards[1].distance_m, 2.0, 1e-12);  // near, but behind
  EXPECT_NEAR(truth.all_hazards[2].visible_fraction, 1.0, 1e-12);
  // The sightline to (x, 0, -3) meets the box's front face (z = -2) at
  // x * 2 / 3 (0.3 m up): hidden while that is <= 0.7, i.e. x <= 1.05.
  EXPECT_NEAR(truth.all_hazards[3].visible_fraction, (1.8 - 1.05) / 1.3, 0.02);
  ASSERT_EQ(truth.hazards.size(), 2u);
  EXPECT_EQ(truth.hazards[0].hazard->id, 2);
  EXPECT_EQ(truth.hazards[1].hazard->id, 3);

  GroundTruthOptions short_range;
  short_range.range_max_m = 2.5;  // z-depth of every segment is 3 m
  const FrameTruth near_only = Run(short_range);
  EXPECT_TRUE(near_only.hazards.empty());
}

TEST_F(HazardRuleTest, StairsDownAlsoCountsAsADropOff) {
  scenes::Hazard stairs = DropHazard(Eigen::Vector3d(-0.5, 0, -2.5), Eigen::Vector3d(0.5, 0, -2.5),
                                     scenes::HazardType::kStairsDown);
  stairs.steps = 4;
  stairs.rise_m = 0.17;
  stairs.run_m = 0.28;
  scene_.hazards = {stairs};
  const FrameTruth truth = Run();
  ASSERT_EQ(truth.hazards.size(), 2u);
  EXPECT_EQ(truth.hazards[0].type, scenes::HazardType::kStairsDown);
  EXPECT_EQ(truth.hazards[1].type, scenes::HazardType::kDropOff);
  EXPECT_TRUE(truth.hazards[1].derived_from_stairs_down);
  const nlohmann::json j = truth.ToJson();
  ASSERT_EQ(j["hazards"].size(), 2u);
  EXPECT_EQ(j["hazards"][0]["type"], "stairs_down");
  EXPECT_EQ(j["hazards"][0]["steps"], 4);
  EXPECT_EQ(j["hazards"][1]["type"], "drop_off");
  EXPECT_EQ(j["hazards"][1]["derived_from"], "stairs_down");
  EXPECT_NEAR(j["hazards"][1]["depth_m"].get<double>(), 0.68, 1e-12);
}

TEST(GroundTruthTest, NearestObstacleInTheDriveCorridor) {
  scenes::Scene scene;
  AddFloor(&scene, 0.0f, -10, 10, -10, 10);
  const core::PinholeCamera camera;
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0, 0.9, 0), 0, -20);
  {
    RayCaster caster(scene);
    const FrameTruth empty = ComputeGroundTruth(caster, camera, pose, 0.0, 0.0, GroundTruthOptions{});
    EXPECT_FALSE(empty.nearest_obstacle_m.has_value());
    EXPECT_TRUE(empty.ToJson()["nearest_obstacle"].is_null());
    EXPECT_FALSE(empty.nearest_obstacle_all_m.has_value());
    EXPECT_TRUE(empty.ToJson()["nearest_obstacle_all_m"].is_null());
  }
  AddBox(&scene, Eigen::Vector3f(-0.2f, 0, -2.5f), Eigen::Vector3f(0.2f, 0.5f, -2.0f), SemanticClass::kObstacle, 2);
  AddBox(&scene, Eigen::Vector3f(0.45f, 0, -1.3f), Eigen::Vector3f(0.8f, 0.5f, -1.0f), SemanticClass::kObstacle, 3);   // outside |x| <= 0.4
  AddBox(&scene, Eigen::Vector3f(-0.3f, 0, -1.6f), Eigen::Vector3f(0.3f, 0.015f, -1.4f), SemanticClass::kObstacle, 4);  // too low
  RayCaster caster(scene);
  const FrameTruth truth = ComputeGroundTruth(caster, camera, pose, 0.0, 0.0, GroundTruthOptions{});
  ASSERT_TRUE(truth.nearest_obstacle_m.has_value());
  EXPECT_NEAR(*truth.nearest_obstacle_m, 2.0, 1e-5);  // the front face of the corridor box
  EXPECT_NEAR(truth.nearest_obstacle_in_floor->z(), 2.0, 1e-5);
  EXPECT_LE(std::abs(truth.nearest_obstacle_in_floor->x()), 0.2 + 1e-6);
  EXPECT_GT(truth.nearest_obstacle_in_floor->y(), 0.02);
  // The same scene seen from a floor 0.1 m lower: the low box becomes an obstacle (0.115 m above it).
  const FrameTruth lower = ComputeGroundTruth(caster, camera, pose, -0.1, 0.0, GroundTruthOptions{});
  ASSERT_TRUE(lower.nearest_obstacle_m.has_value());
  EXPECT_NEAR(*lower.nearest_obstacle_m, 1.4, 1e-5);
  // Everything in view: the whole-scene figure is the same (exactly the face's z).
  ASSERT_TRUE(truth.nearest_obstacle_all_m && lower.nearest_obstacle_all_m);
  EXPECT_NEAR(*truth.nearest_obstacle_all_m, 2.0, 1e-6);
  EXPECT_NEAR(*lower.nearest_obstacle_all_m, 1.4, 1e-6);
  EXPECT_LE(std::abs(truth.nearest_obstacle_all_in_floor->x()), 0.2 + 1e-6);
}

TEST(GroundTruthTest, NearestObstacleAllIncludesTheCorridorOutOfView) {
  scenes::Scene scene;
  AddFloor(&scene, 0.0f, -10, 10, -10, 10);
  const core::PinholeCamera camera;
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0, 0.9, 0), 0, -20);
  AddBox(&scene, Eigen::Vector3f(-0.2f, 0, -2.5f), Eigen::Vector3f(0.2f, 0.5f, -2.0f), SemanticClass::kObstacle, 2);
  // Below the image (its lowest ray, 44.6 deg down, passes 0.2 m high 0.71 m ahead).
  AddBox(&scene, Eigen::Vector3f(0.1f, 0, -0.65f), Eigen::Vector3f(0.6f, 0.2f, -0.45f), SemanticClass::kObstacle, 3);
  // Behind the camera and beside the corridor: not in it.
  AddBox(&scene, Eigen::Vector3f(-0.3f, 0, 0.2f), Eigen::Vector3f(0.3f, 0.5f, 0.4f), SemanticClass::kObstacle, 4);
  AddBox(&scene, Eigen::Vector3f(-1.0f, 0, -0.4f), Eigen::Vector3f(-0.45f, 0.5f, -0.2f), SemanticClass::kObstacle, 5);
  RayCaster caster(scene);
  const FrameTruth truth = ComputeGroundTruth(caster, camera, pose, 0.0, 0.0, GroundTruthOptions{});
  ASSERT_TRUE(truth.nearest_obstacle_m && truth.nearest_obstacle_all_m);
  EXPECT_NEAR(*truth.nearest_obstacle_m, 2.0, 1e-5);
  EXPECT_NEAR(*truth.nearest_obstacle_all_m, 0.45, 1e-6);
  // Its nearest point: the front face's part inside |x| <= 0.4, 0.02..1.5 m high.
  const Eigen::Vector3d& q = *truth.nearest_obstacle_all_in_floor;
  EXPECT_GE(q.x(), 0.1 - 1e-6);
  EXPECT_LE(q.x(), 0.4 + 1e-6);
  EXPECT_GE(q.y(), 0.02 - 1e-6);
  EXPECT_LE(q.y(), 0.2 + 1e-6);
  const nlohmann::json j = truth.ToJson();
  EXPECT_NEAR(j["nearest_obstacle_all_m"].get<double>(), 0.45, 1e-6);
  EXPECT_EQ(j["nearest_obstacle_all_in_floor"].size(), 3u);
  EXPECT_NEAR(j["nearest_obstacle_m"].get<double>(), 2.0, 1e-5);
  // A walkable step (floor class, top 0.1 m high) in the corridor counts by its riser only.
  AddBox(&scene, Eigen::Vector3f(-0.3f, 0, -0.4f), Eigen::Vector3f(0.3f, 0.1f, -0.3f), SemanticClass::kFloor, 6);
  RayCaster with_step(scene);
  const FrameTruth step = ComputeGroundTruth(with_step, camera, pose, 0.0, 0.0, GroundTruthOptions{});
  ASSERT_TRUE(step.nearest_obstacle_all_m);
  EXPECT_NEAR(*step.nearest_obstacle_all_m, 0.3, 1e-6);
  EXPECT_LE(step.nearest_obstacle_all_in_floor->y(), 0.1 + 1e-6);
}

// A ramp wedge (5 deg, walkable) up to a landing box, a wall beyond: the
// landing's front face and the wedge's back face meet at 2 m and are hidden
// inside the solids; the whole-scene figure is the wall, as the pixels'.
TEST(GroundTruthTest, NearestObstacleAllIgnoresFacesHiddenInsideSolids) {
  scenes::Scene scene;
  AddFloor(&scene, 0.0f, -10, 10, -10, 10);
  const float top = static_cast<float>(std::tan(testing::Deg(5.0)));  // 1 m long
  scenes::Mesh wedge;
  wedge.positions = {{-1, 0, -1}, {1, 0, -1}, {1, top, -2}, {-1, top, -2}, {-1, 0, -2}, {1, 0, -2}};
  wedge.triangles = {{0, 1, 2}, {0, 2, 3},   // incline
                     {4, 3, 2}, {4, 2, 5},   // back, against the landing
                     {0, 3, 4}, {1, 5, 2}};  // sides
  wedge.semantic = SemanticClass::kRamp;
  wedge.instance = 2;
  scene.meshes.push_back(wedge);
  AddBox(&scene, Eigen::Vector3f(-1, 0, -3), Eigen::Vector3f(1, top, -2), SemanticClass::kFloor, 3);
  AddBox(&scene, Eigen::Vector3f(-2, 0, -4.6f), Eigen::Vector3f(2, 2, -4.5f), SemanticClass::kWall, 4);
  RayCaster caster(scene);
  const core::PinholeCamera camera;
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0, 0.9, 0), 0, -20);
  const FrameTruth truth = ComputeGroundTruth(caster, camera, pose, 0.0, 0.0, GroundTruthOptions{});
  ASSERT_TRUE(truth.nearest_obstacle_all_m);
  EXPECT_NEAR(*truth.nearest_obstacle_all_m, 4.5, 1e-5);
  ASSERT_TRUE(truth.nearest_obstacle_m);
  EXPECT_NEAR(*truth.nearest_obstacle_m, 4.5, 0.01);
}

TEST(GroundTruthTest, JsonSchemaAndFilesOnDisk) {
  scenes::Scene scene = testing::StepScene(-3.0f, 0.2f, 1.0f);
  scene.hazards[0].id = 0;
  AddBox(&scene, Eigen::Vector3f(-0.2f, 0, -2.0f), Eigen::Vector3f(0.2f, 0.3f, -1.8f), SemanticClass::kObstacle, 7);
  RayCaster caster(scene);
  core::PinholeCamera camera;
  camera.width = 160;
  camera.height = 120;
  camera.fx = camera.fy = 131.25;
  camera.cx = 79.5;
  camera.cy = 59.5;
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0, 0.9, 0), 0, -20, 3);
  const FrameTruth truth = ComputeGroundTruth(caster, camera, pose, 0.0, 12.25, GroundTruthOptions{});
  const nlohmann::json j = truth.ToJson();
  EXPECT_EQ(j["timestamp"], 12.25);
  EXPECT_EQ(j["world_from_cam"]["translation"].size(), 3u);
  EXPECT_EQ(j["world_from_cam"]["quaternion_xyzw"].size(), 4u);
  EXPECT_NEAR(j["camera"]["height_m"].get<double>(), 0.9, 1e-12);
  EXPECT_NEAR(j["camera"]["pitch_deg"].get<double>(), -20, 1e-9);
  EXPECT_NEAR(j["camera"]["roll_deg"].get<double>(), 3, 1e-9);
  EXPECT_NEAR(j["floor_plane_in_cam"]["offset_m"].get<double>(), 0.9, 1e-12);
  ASSERT_EQ(j["hazards"].size(), 1u);
  const nlohmann::json& h = j["hazards"][0];
  EXPECT_EQ(h["type"], "drop_off");
  EXPECT_EQ(h["id"], 0);
  EXPECT_NEAR(h["distance_m"].get<double>(), 3.0, 1e-12);
  EXPECT_NEAR(h["depth_m"].get<double>(), 0.2, 1e-7);
  EXPECT_NEAR(h["segment_world"][1][0].get<double>(), 1.0, 1e-12);
  // Floor frame: the lip is 3 m ahead, spanning x -1..1, at height 0.
  EXPECT_NEAR(h["segment_floor"][0][0].get<double>(), -1.0, 1e-12);
  EXPECT_NEAR(h["segment_floor"][0][2].get<double>(), 3.0, 1e-12);
  EXPECT_NEAR(h["segment_floor"][1][1].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR(j["nearest_obstacle"]["distance_m"].get<double>(), 1.8, 1e-5);
  EXPECT_EQ(j["nearest_obstacle"]["point_in_floor"].size(), 3u);
  EXPECT_NEAR(j["nearest_obstacle_m"].get<double>(), 1.8, 1e-5);

  const std::string dir = (std::filesystem::temp_directory_path() / "ws_gt_test" / "000012.250").string();
  std::filesystem::remove_all(dir);
  WriteGroundTruth(dir, truth);
  const cv::Mat depth16 = cv::imread(dir + "/depth.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth16.type(), CV_16U);
  for (int v = 0; v < camera.height; v += 7)
    for (int u = 0; u < camera.width; u += 7) {
      const float d = truth.depth_m.at<float>(v, u);
      const long units = std::lround(d * 5000.0);
      ASSERT_EQ(depth16.at<uint16_t>(v, u), units <= 65535 ? units : 0);  // beyond 13.1 m: no reading
    }
  const cv::Mat pfm = core::ReadPfm(dir + "/depth.pfm");
  EXPECT_EQ(cv::norm(pfm, truth.depth_m, cv::NORM_INF), 0.0);
  const cv::Mat cls = cv::imread(dir + "/class.png", cv::IMREAD_UNCHANGED);
  EXPECT_EQ(cv::norm(cls, truth.class_id, cv::NORM_INF), 0.0);
  const cv::Mat instance = cv::imread(dir + "/instance.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(instance.type(), CV_16U);
  EXPECT_EQ(cv::norm(instance, truth.instance_id, cv::NORM_INF), 0.0);
  const cv::Mat ground = cv::imread(dir + "/ground.png", cv::IMREAD_UNCHANGED);
  EXPECT_EQ(cv::norm(ground, truth.ground_mask, cv::NORM_INF), 0.0);
  std::ifstream in(dir + "/gt.json");
  EXPECT_EQ(nlohmann::json::parse(in), nlohmann::json::parse(j.dump()));
  EXPECT_FALSE(std::filesystem::exists(dir + "/gt.json.tmp"));
  std::filesystem::remove_all(std::filesystem::temp_directory_path() / "ws_gt_test");
}

// Truth from a render the caller made (a sensor's own view) is the truth
// ComputeGroundTruth renders itself, byte for byte, glass included; a render
// lacking a needed buffer is refused.
TEST(GroundTruthTest, TruthFromAGivenRenderIsByteIdentical) {
  scenes::Scene scene = testing::StepScene(-2.5f, 0.2f, 1.5f);
  scenes::Material glass;
  glass.transparent = true;
  scene.materials.push_back(glass);
  AddBox(&scene, Eigen::Vector3f(-0.3f, 0.0f, -1.6f), Eigen::Vector3f(0.1f, 0.5f, -1.4f), SemanticClass::kObstacle, 7);
  testing::AddQuad(&scene, Eigen::Vector3f(0.2f, 0.0f, -1.2f), Eigen::Vector3f(0.8f, 0.0f, -1.2f),
                   Eigen::Vector3f(0.8f, 1.5f, -1.2f), Eigen::Vector3f(0.2f, 1.5f, -1.2f), SemanticClass::kGlass, 8, 0);
  RayCaster caster(scene);
  core::PinholeCamera camera;
  camera.width = 120;
  camera.height = 90;
  camera.fx = camera.fy = 100.0;
  camera.cx = 59.5;
  camera.cy = 44.5;
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0.1, 0.9, 0.0), 3, -25, 1);
  GroundTruthOptions options;
  const FrameTruth expected = ComputeGroundTruth(caster, camera, pose, 0.0, 1.5, options);
  ASSERT_GT(cv::countNonZero(expected.class_id == static_cast<int>(SemanticClass::kGlass)), 0);
  ASSERT_TRUE(expected.nearest_obstacle_m.has_value());
  ASSERT_FALSE(expected.hazards.empty());

  auto expect_same = [&](const FrameTruth& got) {
    EXPECT_EQ(got.ToJson().dump(), expected.ToJson().dump());
    for (auto [a, b] : {std::pair{&got.depth_m, &expected.depth_m}, {&got.class_id, &expected.class_id},
                        {&got.instance_id, &expected.instance_id}, {&got.ground_mask, &expected.ground_mask}}) {
      ASSERT_EQ(a->type(), b->type());
      ASSERT_EQ(a->size(), b->size());
      EXPECT_EQ(std::memcmp(a->data, b->data, a->total() * a->elemSize()), 0);
    }
  };
  // A full colour render (as the ideal sensor makes) and the truth's own options both serve.
  RenderOptions sensor_options;
  sensor_options.cast_shadows = true;
  ASSERT_TRUE(RenderServesGroundTruth(sensor_options));
  expect_same(ComputeGroundTruth(caster, camera, pose, 0.0, 1.5, options, caster.Render(camera, pose, sensor_options)));
  ASSERT_TRUE(RenderServesGroundTruth(GroundTruthRenderOptions()));
  expect_same(ComputeGroundTruth(caster, camera, pose, 0.0, 1.5, options,
                                 caster.Render(camera, pose, GroundTruthRenderOptions())));

  // Renders that would change the truth are not accepted as its view.
  RenderOptions see_through = sensor_options;
  see_through.skip_transparent = true;
  EXPECT_FALSE(RenderServesGroundTruth(see_through));
  RenderOptions shorter = sensor_options;
  shorter.max_distance_m = 5.0f;
  EXPECT_FALSE(RenderServesGroundTruth(shorter));
  RenderOptions depth_only = sensor_options;
  depth_only.buffers = kBufferDepth;
  EXPECT_FALSE(RenderServesGroundTruth(depth_only));
  EXPECT_THROW(ComputeGroundTruth(caster, camera, pose, 0.0, 1.5, options, caster.Render(camera, pose, depth_only)),
               std::logic_error);
  core::PinholeCamera other = camera;
  other.width = 64;
  other.cx = 31.5;
  EXPECT_THROW(ComputeGroundTruth(caster, camera, pose, 0.0, 1.5, options, caster.Render(other, pose)),
               std::logic_error);
}

}  // namespace
}  // namespace wheelsight::sim
