// The speed-ups of issue 9 leave the detections unchanged:
// - concurrent stages (PipelineOptions::concurrent_stages) against the same
//   pipeline run one stage after the other, on simulated Kinect v1 and
//   Bumblebee2 frames of the suite's drive_turn (motion, obstacles, the
//   obstacle tracker's history and memory, the hazard stages);
// - DepthDiscontinuityMap (lookup tables for the nearest reading) against the
//   original walk across the holes, on random depth with holes.
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "detect/line_detector.h"
#include "detect/pipeline.h"
#include "scenes/scene_loader.h"
#include "sensors/sensor.h"
#include "sim/raycaster.h"
#include "sim/trajectory.h"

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
  PipelineOptions concurrent = PipelineOptions::ForSensor(sensor_name);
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

// The original DepthDiscontinuityMap: walks from each pixel across the holes.
cv::Mat ReferenceDiscontinuity(const cv::Mat& depth_m, const DepthDiscontinuityOptions& options) {
  const int rows = depth_m.rows, cols = depth_m.cols, p = options.probe_px, holes = options.max_hole_px;
  cv::Mat out = cv::Mat::zeros(depth_m.size(), CV_8U);
  const float t0 = static_cast<float>(options.threshold_m), t1 = static_cast<float>(options.threshold_per_m);
  const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
  for (int v = 0; v < rows; ++v) {
    for (int u = 0; u < cols; ++u) {
      const float z = depth_m.at<float>(v, u);
      if (!(z > 0.0f)) continue;
      const float limit = z + t0 + t1 * z;
      for (int k = 0; k < 4 && !out.at<uint8_t>(v, u); ++k) {
        for (int s = p, skipped = 0; s <= p + holes; ++s) {
          const int uu = u + du[k] * s, vv = v + dv[k] * s;
          if (uu < 0 || vv < 0 || uu >= cols || vv >= rows) break;
          const float q = depth_m.at<float>(vv, uu);
          if (q > 0.0f) {
            if (q > limit) out.at<uint8_t>(v, u) = 255;
            break;
          }
          if (options.mark_holes) {
            out.at<uint8_t>(v, u) = 255;
            break;
          }
          if (++skipped > holes) break;
        }
      }
    }
  }
  return out;
}

TEST(PipelineSpeed, DepthDiscontinuityEqualsTheWalkAcrossHoles) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> depth(0.5f, 4.0f);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (int trial = 0; trial < 6; ++trial) {
    cv::Mat d(97 + trial, 131 - trial, CV_32F);
    // Smooth patches with steps, hole runs of up to 70 px, NaN and negative readings.
    for (int v = 0; v < d.rows; ++v) {
      for (int u = 0; u < d.cols; ++u) d.at<float>(v, u) = 1.0f + 0.5f * ((u / 17 + v / 13 + trial) % 4);
    }
    for (int h = 0; h < 60; ++h) {
      const int v = static_cast<int>(unit(rng) * d.rows), u = static_cast<int>(unit(rng) * d.cols);
      const int len = 1 + static_cast<int>(unit(rng) * 70);
      const bool vertical = unit(rng) < 0.5f;
      for (int i = 0; i < len; ++i) {
        const int uu = vertical ? u : u + i, vv = vertical ? v + i : v;
        if (uu < d.cols && vv < d.rows) d.at<float>(vv, uu) = unit(rng) < 0.1f ? std::nanf("") : (unit(rng) < 0.5f ? 0.0f : -1.0f);
      }
    }
    for (int i = 0; i < 200; ++i) {
      d.at<float>(static_cast<int>(unit(rng) * d.rows), static_cast<int>(unit(rng) * d.cols)) = depth(rng);
    }
    for (const bool mark_holes : {false, true}) {
      for (const int probe : {1, 2, 5}) {
        for (const int holes : {0, 3, 48, 64}) {
          DepthDiscontinuityOptions o;
          o.mark_holes = mark_holes;
          o.probe_px = probe;
          o.max_hole_px = holes;
          const cv::Mat expected = ReferenceDiscontinuity(d, o);
          const cv::Mat got = DepthDiscontinuityMap(d, o);
          ASSERT_GT(cv::countNonZero(expected), 0);
          EXPECT_TRUE(SameMat(expected, got)) << "trial " << trial << " holes " << mark_holes << " p " << probe
                                              << " h " << holes << ": " << cv::countNonZero(expected != got)
                                              << " pixels differ";
        }
      }
    }
  }
}

}  // namespace
}  // namespace wheelsight::detect
