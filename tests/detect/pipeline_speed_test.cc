// Concurrent stages (PipelineOptions::concurrent_stages) leave the
// detections unchanged: the same pipeline run one stage after the other
// gives the same detections on simulated Kinect v1 and Bumblebee2 frames of
// the suite's drive_turn (motion, obstacles, the obstacle tracker's history
// and memory, the hazard stages). The comparison over whole sequences is in
// docs/live.md, "Latency figures".
#include <gtest/gtest.h>

#include <memory>

#include "detect/pipeline.h"
#include "scenes/scene_loader.h"
#include "sensors/sensor.h"
#include "sim/raycaster.h"
#include "sim/trajectory.h"
#include "tests/detect/preset_for.h"

namespace wheelsight::detect {
namespace {

bool SameMat(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  if (a.size() != b.size() || a.type() != b.type()) return false;
  cv::Mat diff;
  cv::compare(a.reshape(1), b.reshape(1), diff, cv::CMP_NE);
  return cv::countNonZero(diff) == 0;
}

void CheckConcurrentEqualsSerial(const std::string& sensor_name, int first, int count) {
  const scenes::Scene scene = scenes::LoadScene(std::string(WS_SOURCE_DIR) + "/scenes/suite/drive_turn.gltf");
  const sim::Trajectory trajectory =
      sim::LoadTrajectory(std::string(WS_SOURCE_DIR) + "/scenes/suite/drive_turn.traj.json");
  const sim::RayCaster caster(scene);
  const std::unique_ptr<sensors::Sensor> sensor = sensors::MakeSensor(sensor_name, nlohmann::json::object());
  PipelineOptions concurrent = PresetFor(sensor_name);
  concurrent.concurrent_stages = true;
  PipelineOptions serial = concurrent;
  serial.concurrent_stages = false;
  Pipeline a(concurrent), b(serial);
  int with_obstacles = 0, with_motion = 0;
  for (int k = first; k < first + count; ++k) {
    const double t = trajectory.FrameTime(k);
    sensors::CaptureContext context;
    context.caster = &caster;
    context.world_from_rig = trajectory.WorldFromCamera(t);
    context.timestamp_s = t;
    context.frame_index = k;
    context.seed = 5;
    const core::Frame frame = sensor->Capture(context);
    const Detections da = a.Process(frame), db = b.Process(frame);
    nlohmann::json ja = DetectionsToJson(da), jb = DetectionsToJson(db);
    ja.erase("timing_ms");
    jb.erase("timing_ms");
    EXPECT_EQ(ja, jb) << sensor_name << " frame " << k;
    EXPECT_TRUE(SameMat(da.ground_mask, db.ground_mask)) << sensor_name << " frame " << k;
    EXPECT_TRUE(SameMat(da.top_down, db.top_down)) << sensor_name << " frame " << k;
    EXPECT_TRUE(SameMat(a.last().obstacles.obstacle_mask, b.last().obstacles.obstacle_mask)) << k;
    EXPECT_TRUE(SameMat(a.last().obstacles.occupancy, b.last().obstacles.occupancy)) << k;
    // Both branches' stages ran and were timed.
    for (const char* stage : {"floor_frame", "obstacles", "ego_motion", "obstacle_temporal", "lines", "stairs_up", "doors"}) {
      EXPECT_EQ(da.timing_ms.count(stage), 1u) << stage;
    }
    if (!da.obstacles.empty()) ++with_obstacles;
    // The ego-motion branch sees the frame's floor: the planar estimator is the
    // primary one (the rigid one stands in only without a floor), with the others as alternatives.
    if (da.ego_motion && da.ego_motion->method == "planar_ransac" && da.ego_motion_alternatives.size() == 2) ++with_motion;
  }
  // The frames exercise what runs side by side.
  EXPECT_GE(with_obstacles, count - 1) << sensor_name;
  EXPECT_GE(with_motion, count - 1) << sensor_name;
}

TEST(PipelineSpeed, ConcurrentStagesEqualSerialKinect) { CheckConcurrentEqualsSerial("kinect_v1", 130, 7); }

TEST(PipelineSpeed, ConcurrentStagesEqualSerialStereo) { CheckConcurrentEqualsSerial("bumblebee2", 130, 4); }

}  // namespace
}  // namespace wheelsight::detect
