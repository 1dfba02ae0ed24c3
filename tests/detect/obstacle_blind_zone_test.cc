// The obstacle memory's blind zone on rendered drives through the clutter
// room (scene builder geometry, own trajectories, the whole pipeline): a
// low box that slips below the image while the chair turns on the spot stays
// the nearest obstacle in the drive corridor, flagged remembered; a wall
// seen, turned away from and reversed towards stays in the memory where it is.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/file_io.h"
#include "detect/pipeline.h"
#include "scenes/scene_builder.h"
#include "scenes/scene_loader.h"
#include "sensors/sensor.h"
#include "sim/ground_truth.h"
#include "sim/raycaster.h"
#include "sim/trajectory.h"
#include "tests/detect/preset_for.h"
#include "tests/detect/sim_capture.h"

namespace wheelsight::detect {
namespace {

namespace fs = std::filesystem;

struct Drive {
  scenes::Scene scene;
  sim::Trajectory trajectory;
};

// The clutter room (6 m x 6 m; low box 0.15 m tall at x -1.05..-0.65,
// z -3.05..-2.75; left wall's face at x = -3) with `path` (keyframes t, x,
// z, yaw_deg; docs/trajectory-format.md) at 30 fps, the default mount
// (0.9 m high, 0.3 m ahead of the base, pitch -20 deg).
Drive ClutterDrive(const nlohmann::json& path, const std::string& tag) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("ws_" + tag + "_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  scenes::SceneSpec spec;
  spec.type = scenes::SceneType::kClutter;
  const scenes::WrittenScene written =
      scenes::WriteBuiltScene(scenes::BuildScene(spec), (dir / (tag + ".gltf")).string(), "");
  const nlohmann::json trajectory = {{"scene", tag + ".gltf"}, {"fps", 30}, {"path", path}};
  const std::string trajectory_path = (dir / (tag + ".traj.json")).string();
  core::WriteTextFileAtomic(trajectory_path, trajectory.dump(2));
  return {scenes::LoadScene(written.scene_path), sim::LoadTrajectory(trajectory_path)};
}

// Runs every frame through `sensor_name` and the pipeline of its preset;
// check(frame index, detections, truth, pipeline) on each.
template <typename Check>
void RunDrive(const Drive& drive, const std::string& sensor_name, Check check) {
  const sim::RayCaster caster(drive.scene);
  const auto sensor = sensors::MakeSensor(sensor_name, nlohmann::json::object());
  const sim::GroundTruthOptions truth_options = testing::TruthOptionsFor(*sensor);
  Pipeline pipeline(PresetFor(sensor_name));
  for (int i = 0; i < drive.trajectory.FrameCount(); ++i) {
    const testing::SimulatedFrame simulated =
        testing::CaptureFrame(caster, drive.trajectory, *sensor, truth_options, i);
    const Detections detections = pipeline.Process(simulated.frame);
    check(i, detections, simulated.truth, pipeline);
  }
}

class BlindZoneDrive : public ::testing::TestWithParam<std::string> {};

// Drives up the low box's axis until the camera is 0.7 m before it (base
// from z -0.65 to -1.75 at 0.5 m/s), then turns left on the spot by 100
// degrees in 2 s. The box leaves the image's bottom at ~0.85 m (the
// Kinect's lowest ray meets the floor 1.02 m ahead) and the corridor after
// ~35 degrees of the turn.
TEST_P(BlindZoneDrive, TurnInPlaceBesideALowBoxKeepsItTheNearest) {
  const Drive drive = ClutterDrive(nlohmann::json::array({{{"t", 0.0}, {"x", -0.85}, {"z", -0.65}, {"yaw_deg", 0}},
                                                          {{"t", 2.2}, {"x", -0.85}, {"z", -1.75}, {"yaw_deg", 0}},
                                                          {{"t", 4.2}, {"x", -0.85}, {"z", -1.75}, {"yaw_deg", 100}},
                                                          {{"t", 4.5}, {"x", -0.85}, {"z", -1.75}, {"yaw_deg", 100}}}),
                                   "blind_turn_" + GetParam());
  int out_of_view = 0, kept = 0, flagged = 0, turning = 0;
  std::string missed;
  RunDrive(drive, GetParam(), [&](int i, const Detections& d, const sim::FrameTruth& truth, const Pipeline&) {
    // The truth over the whole corridor is the box (< 1 m) and out of the image.
    if (!truth.nearest_obstacle_all_m || *truth.nearest_obstacle_all_m > 1.0) return;
    if (truth.nearest_obstacle_m && *truth.nearest_obstacle_m < *truth.nearest_obstacle_all_m + 0.05) return;
    ++out_of_view;
    turning += i > 66;  // after t = 2.2 s
    const double truth_m = *truth.nearest_obstacle_all_m;
    if (d.nearest_obstacle_m && std::abs(*d.nearest_obstacle_m - truth_m) <= 0.06) {
      ++kept;
    } else {
      missed += " frame " + std::to_string(i) + " (true " + std::to_string(truth_m) + ", reported " +
                (d.nearest_obstacle_m ? std::to_string(*d.nearest_obstacle_m) : std::string("none")) + ")";
    }
    flagged += d.nearest_obstacle_remembered;
    // What the contract's metric scores (the part in view) is never nearer.
    if (d.nearest_obstacle_in_view_m) {
      EXPECT_GE(*d.nearest_obstacle_in_view_m, truth_m - 0.03) << "frame " << i;
    }
  });
  EXPECT_GE(out_of_view, 18);
  EXPECT_GE(turning, 12) << "frames of the turn with the box in the corridor";
  EXPECT_EQ(kept, out_of_view) << "the box lost in" << missed;
  EXPECT_EQ(flagged, out_of_view);
}

// Stands 1.2 m (camera) before the left wall, turns 180 degrees on the spot
// in 3 s and reverses 0.6 m towards it: the wall, behind the chair and out
// of view since the turn, stays in the memory at its place, and is the
// nearest obstacle behind.
TEST_P(BlindZoneDrive, ReverseTowardsAWallSeenBeforeTheTurn) {
  const Drive drive = ClutterDrive(nlohmann::json::array({{{"t", 0.0}, {"x", -1.5}, {"z", -2.0}, {"yaw_deg", 90}},
                                                          {{"t", 0.5}, {"x", -1.5}, {"z", -2.0}, {"yaw_deg", 90}},
                                                          {{"t", 3.5}, {"x", -1.5}, {"z", -2.0}, {"yaw_deg", 270}},
                                                          {{"t", 5.0}, {"x", -2.1}, {"z", -2.0}, {"yaw_deg", 270}}}),
                                   "blind_reverse_" + GetParam());
  const int last = drive.trajectory.FrameCount() - 1;
  RunDrive(drive, GetParam(), [&](int i, const Detections& d, const sim::FrameTruth& truth, const Pipeline& pipeline) {
    if (i != last) return;
    // The wall in this frame's floor frame: z = its true distance behind the camera's floor point.
    const double camera_x = truth.world_from_cam.translation().x();
    const double wall_z = -(camera_x - (-3.0));
    ASSERT_NEAR(wall_z, -1.2, 0.01);
    ASSERT_TRUE(pipeline.last().floor);
    int behind = 0, misplaced = 0;
    double worst_m = 0.0;
    for (const Eigen::Vector3d& p : pipeline.obstacle_tracker().RememberedPointsInFloor(*pipeline.last().floor, true)) {
      if (p.z() > -0.5 || std::abs(p.x()) > 0.4 || p.y() < 0.05) continue;  // the wall behind the chair
      ++behind;
      misplaced += std::abs(p.z() - wall_z) > 0.05;
      worst_m = std::max(worst_m, std::abs(p.z() - wall_z));
    }
    RecordProperty("wall_worst_error_mm", static_cast<int>(std::lround(1000 * worst_m)));
    EXPECT_GT(behind, 100) << "the wall behind is forgotten";
    EXPECT_EQ(misplaced, 0) << "of " << behind << " wall points more than 5 cm off (worst " << worst_m << " m)";
    ASSERT_TRUE(d.nearest_obstacle_behind_m);
    EXPECT_NEAR(*d.nearest_obstacle_behind_m, -wall_z, 0.05);
  });
}

INSTANTIATE_TEST_SUITE_P(Sensors, BlindZoneDrive, ::testing::Values("ideal", "kinect_v1"));

}  // namespace
}  // namespace wheelsight::detect
