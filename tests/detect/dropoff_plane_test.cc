// The demo's 40 cm drop-off corridor through the simulated Kinect v1
// (physical mode). Near the edge only a thin strip of the floor we stand on
// is in view (its tilt is then set by depth quantisation) and then none at
// all while the lower floor fills the view. The plane must stay within 2 cm
// and 1 deg of the truth on the strip (a least-squares fit of the strip alone
// tilts by up to 4 deg) and must not jump to the lower floor (camera height
// 1.30 m instead of 0.90 m), which would label it ground: ground FP <= 0.5 %,
// TP >= 98 % (docs/detect.md, "The floor we stand on near a drop-off").
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/core.hpp>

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

TEST(DropOffPlane, KinectKeepsTheUpperFloorNearTheEdge) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("ws_dropoff_plane_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const scenes::WrittenScene written = scenes::BuildDefaultScene(dir.string());
  const scenes::Scene scene = scenes::LoadScene(written.scene_path);
  const sim::Trajectory trajectory = sim::LoadTrajectory(written.trajectory_path);
  const sim::RayCaster caster(scene);
  const auto sensor = sensors::MakeSensor("kinect_v1", nlohmann::json::object());
  const sim::GroundTruthOptions truth_options = testing::TruthOptionsFor(*sensor);

  Pipeline pipeline(PresetFor("kinect_v1"));
  // Every 5th frame (the temporal prior's reach) from a full floor view to
  // the lower floor only; the demo has 232 frames, the strip thins from ~185.
  int with_plane = 0, without_plane = 0;
  int64_t fp = 0, non_ground = 0, tp = 0, ground = 0;
  for (int i = 165; i <= 215 && i < trajectory.FrameCount(); i += 5) {
    const testing::SimulatedFrame simulated = testing::CaptureFrame(caster, trajectory, *sensor, truth_options, i);
    const core::Frame& frame = simulated.frame;
    const sim::FrameTruth& truth = simulated.truth;
    const Detections d = pipeline.Process(frame);
    if (d.ground_plane) {
      ++with_plane;
      EXPECT_NEAR(d.ground_plane->camera_height_m, truth.camera_height_m, 0.02) << "frame " << i;
      EXPECT_NEAR(d.ground_plane->pitch_deg, truth.pitch_deg, 1.0) << "frame " << i;
      EXPECT_NEAR(d.ground_plane->roll_deg, truth.roll_deg, 1.0) << "frame " << i;
    } else {
      ++without_plane;
    }
    // Ground mask against the truth where the sensor has depth (thesis protocol).
    for (int v = 0; v < truth.ground_mask.rows; ++v) {
      for (int u = 0; u < truth.ground_mask.cols; ++u) {
        if (!(frame.depth_m.at<float>(v, u) > 0.0f) || !(truth.depth_m.at<float>(v, u) > 0.0f)) continue;
        const bool predicted = d.ground_mask.at<uint8_t>(v, u) != 0;
        if (truth.ground_mask.at<uint8_t>(v, u)) {
          ++ground;
          tp += predicted;
        } else {
          ++non_ground;
          fp += predicted;
        }
      }
    }
  }
  // The strip frames keep a plane; once only the lower floor is in view there is none.
  EXPECT_GE(with_plane, 6);
  EXPECT_GE(without_plane, 2);
  ASSERT_GT(non_ground, 0);
  ASSERT_GT(ground, 0);
  EXPECT_LE(static_cast<double>(fp) / non_ground, 0.005) << "ground FP (lower floor labelled ground?)";
  EXPECT_GE(static_cast<double>(tp) / ground, 0.98);
  std::error_code ignored;
  fs::remove_all(dir, ignored);
}

}  // namespace
}  // namespace wheelsight::detect
