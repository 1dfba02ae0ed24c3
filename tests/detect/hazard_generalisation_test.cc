// Stairs and doorways of other sizes than the suite's, built with the scene
// builder, rendered through the simulated Kinect v1 (physical mode) and run
// through the whole pipeline: the hazard detectors must not be tuned to the
// suite's 0.17 m x 0.28 m stairs or its 0.9 m door.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "detect/pipeline.h"
#include "scenes/scene_builder.h"
#include "scenes/scene_loader.h"
#include "sensors/sensor.h"
#include "sim/ground_truth.h"
#include "sim/raycaster.h"
#include "sim/trajectory.h"
#include "tests/detect/sim_capture.h"
#include "tests/detect/preset_for.h"

namespace wheelsight::detect {
namespace {

namespace fs = std::filesystem;

struct Drive {
  scenes::Scene scene;
  sim::Trajectory trajectory;
};

Drive BuildDrive(scenes::SceneType type, const std::map<std::string, double>& params, const std::string& tag) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("ws_" + tag + "_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  scenes::SceneSpec spec;
  spec.type = type;
  spec.params = params;
  const scenes::WrittenScene written = scenes::WriteBuiltScene(
      scenes::BuildScene(spec), (dir / (tag + ".gltf")).string(), (dir / (tag + ".traj.json")).string());
  return {scenes::LoadScene(written.scene_path), sim::LoadTrajectory(written.trajectory_path)};
}

// Runs the frames first, first + stride, ... up to last and calls
// check(detections, truth) on each; with every_frame, runs all frames in
// between too (what needs the ego-motion from frame to frame: the door memory).
template <typename Check>
int RunDrive(const Drive& drive, int first, int last, int stride, Check check, const std::string& sensor_name = "kinect_v1",
             bool every_frame = false) {
  const sim::RayCaster caster(drive.scene);
  const auto sensor = sensors::MakeSensor(sensor_name, nlohmann::json::object());
  const sim::GroundTruthOptions truth_options = testing::TruthOptionsFor(*sensor);
  Pipeline pipeline(PresetFor(sensor_name));
  int checked = 0;
  for (int i = first; i <= last && i < drive.trajectory.FrameCount(); i += every_frame ? 1 : stride) {
    const testing::SimulatedFrame simulated =
        testing::CaptureFrame(caster, drive.trajectory, *sensor, truth_options, i);
    const Detections detections = pipeline.Process(simulated.frame);
    if ((i - first) % stride != 0) continue;
    check(detections, simulated.truth);
    ++checked;
  }
  return checked;
}

const sim::VisibleHazard* Truth(const sim::FrameTruth& truth, scenes::HazardType type) {
  for (const auto& h : truth.hazards) {
    if (h.type == type) return &h;
  }
  return nullptr;
}

TEST(StairsScene, LowerLongerNarrowerStairsThroughTheKinect) {
  // 4 steps of 0.14 m x 0.34 m, 1.2 m wide, first riser 5 m ahead (the suite: 5 x 0.17 x 0.28, 1.6 m).
  const Drive drive = BuildDrive(scenes::SceneType::kStairs,
                                 {{"steps", 4}, {"rise_m", 0.14}, {"run_m", 0.34}, {"width_m", 1.2}, {"length_m", 5.0}},
                                 "stairs_scene");
  int with_truth = 0, found = 0;
  std::string missed;
  // From ~3.4 m to ~1.4 m ahead of the first riser, every 10th frame.
  RunDrive(drive, 40, 100, 10, [&](const Detections& d, const sim::FrameTruth& truth) {
    const sim::VisibleHazard* h = Truth(truth, scenes::HazardType::kStairsUp);
    ASSERT_NE(h, nullptr);
    ++with_truth;
    if (d.stairs_up.empty()) {
      missed += " " + std::to_string(h->distance_m);
      return;
    }
    ++found;
    const StairsUp& s = d.stairs_up[0];
    EXPECT_NEAR(s.distance_m, h->distance_m, 0.15);
    ASSERT_TRUE(s.rise_m.has_value());
    EXPECT_NEAR(*s.rise_m, 0.14, 0.025);
    if (s.run_m) {
      EXPECT_NEAR(*s.run_m, 0.34, 0.05);
    }
    EXPECT_GE(s.steps, 2);
    const double mid_x = 0.5 * (s.segment.a_in_floor.x() + s.segment.b_in_floor.x());
    EXPECT_NEAR(mid_x, 0.0, 0.3);
  });
  EXPECT_GE(with_truth, 6);
  EXPECT_EQ(found, with_truth) << "stairs found in " << found << " of " << with_truth
                                << " frames; missed at true distances (m):" << missed;
}

TEST(DoorScene, NarrowOffsetDoorwayThroughTheKinect) {
  // A 0.85 m doorway 0.35 m right of the corridor's axis, deeper room (the suite: 0.9 m, centred, 1.8 m).
  const Drive drive = BuildDrive(scenes::SceneType::kDoor,
                                 {{"open", 1}, {"door_width_m", 0.85}, {"door_offset_m", 0.35}, {"room_depth_m", 2.5}},
                                 "door_scene");
  int with_truth = 0, found = 0;
  std::string missed;
  RunDrive(drive, 60, 130, 10, [&](const Detections& d, const sim::FrameTruth& truth) {
    const sim::VisibleHazard* h = Truth(truth, scenes::HazardType::kDoorOpen);
    ASSERT_NE(h, nullptr);
    // Both posts in view (near the end one post leaves the image; the width
    // cannot be measured and the detector rightly reports no door). One miss
    // is allowed: at 1.37 m the right post is at the image's edge with
    // hardly any wall beside it to confirm it.
    if (h->visible_fraction < 0.99) return;
    ++with_truth;
    if (d.doors.empty()) {
      missed += " " + std::to_string(h->distance_m);
      return;
    }
    ++found;
    ASSERT_EQ(d.doors.size(), 1u);
    const Door& door = d.doors[0];
    EXPECT_NEAR(door.width_m, 0.85, 0.05);
    EXPECT_TRUE(door.passable);
    const double mid_x = 0.5 * (door.segment.a_in_floor.x() + door.segment.b_in_floor.x());
    const double true_mid_x = 0.5 * (h->a_in_floor.x() + h->b_in_floor.x());
    EXPECT_NEAR(mid_x, true_mid_x, 0.1);
    EXPECT_NEAR(door.distance_m, h->distance_m, 0.15);
  });
  EXPECT_GE(with_truth, 6);
  EXPECT_GE(found, with_truth - 1) << "door found in " << found << " of " << with_truth
                                << " frames; missed at true distances (m):" << missed;
}

TEST(DoorScene, WideLeftDoorwayThroughTheStereoCamera) {
  // A 1.0 m doorway 0.3 m left of the axis, 2.2 m room (the suite: 0.9 m,
  // centred, 1.8 m), through the Bumblebee2 (physical): its left post goes
  // into the matcher's no-disparity band (the left 128 px) while still in the
  // image, and the door memory keeps it. Every 6th frame from ~3.6 m to the stop.
  const Drive drive = BuildDrive(scenes::SceneType::kDoor,
                                 {{"open", 1}, {"door_width_m", 1.0}, {"door_offset_m", -0.3}, {"room_depth_m", 2.2}},
                                 "door_scene_stereo");
  int with_truth = 0, found = 0;
  std::string missed;
  RunDrive(
      drive, 70, 160, 6,
      [&](const Detections& d, const sim::FrameTruth& truth) {
        const sim::VisibleHazard* h = Truth(truth, scenes::HazardType::kDoorOpen);
        if (h == nullptr || h->visible_fraction < 0.99 || h->distance_m > 4.0) return;
        ++with_truth;
        if (d.doors.empty()) {
          missed += " " + std::to_string(h->distance_m);
          return;
        }
        ++found;
        ASSERT_EQ(d.doors.size(), 1u);
        const Door& door = d.doors[0];
        EXPECT_NEAR(door.width_m, 1.0, 0.05) << "at " << h->distance_m << " m";
        EXPECT_TRUE(door.passable);
        const double mid_x = 0.5 * (door.segment.a_in_floor.x() + door.segment.b_in_floor.x());
        const double true_mid_x = 0.5 * (h->a_in_floor.x() + h->b_in_floor.x());
        EXPECT_NEAR(mid_x, true_mid_x, 0.1) << "at " << h->distance_m << " m";
        EXPECT_NEAR(door.distance_m, h->distance_m, 0.15) << "at " << h->distance_m << " m";
      },
      "bumblebee2", true);
  EXPECT_GE(with_truth, 8);
  EXPECT_GE(found, with_truth - 1) << "door found in " << found << " of " << with_truth
                                   << " frames; missed at true distances (m):" << missed;
}

}  // namespace
}  // namespace wheelsight::detect
