// The stereo failure on the suite's clutter scene, rebuilt on a constructed
// case: the chair stands still 1 m before an overhanging table top (no legs).
// In some frames the matcher measures nothing on the table (the untextured
// front face) and the disparity cleanup fills the hole with the mismatched
// top's far disparity; in later frames it measures the edge again while the
// history (hole-filled depth) still holds the far fill. The nearest obstacle
// must stay the table edge's, within the stereo tolerance.
#include <gtest/gtest.h>

#include <optional>

#include "detect/depth_geometry.h"
#include "detect/floor_frame.h"
#include "detect/obstacles.h"
#include "detect/pipeline.h"
#include "tests/detect/synthetic_scene.h"
#include "tests/detect/preset_for.h"

namespace wheelsight::detect {
namespace {

using testing::RenderSynthetic;
using testing::SyntheticFrame;
using testing::SyntheticScene;

SyntheticScene TableAhead() {
  SyntheticScene s;
  s.camera_height_m = 0.9;
  s.pitch_deg = -20.0;
  s.wall_ahead_m = 4.0;
  // Table top 0.72-0.75 m high, front edge 1.0 m ahead, across the corridor.
  s.boxes.push_back({Eigen::Vector3d(-0.6, 0.72, 1.0), Eigen::Vector3d(0.6, 0.75, 1.8)});
  return s;
}

struct StereoFrame {
  SyntheticFrame synthetic;
  cv::Mat measured;  // CV_8U, 255 = measured (DisparityCleanupResult::measured)
};

// kind 0: all measured, exact; 1: the table's pixels unmeasured and
// interpolated at 3 m (the fill of a mismatched table top).
StereoFrame Render(int kind) {
  StereoFrame f{RenderSynthetic(TableAhead()), cv::Mat()};
  f.synthetic.frame.depth_m = f.synthetic.frame.depth_m.clone();
  f.measured = f.synthetic.frame.depth_m > 0.0f;
  if (kind == 1) {
    const cv::Mat table = f.synthetic.truth_class == testing::kObstacle;
    f.synthetic.frame.depth_m.setTo(3.0f, table);
    f.measured.setTo(0, table);
  }
  return f;
}

// Runs the obstacle stage with the exact floor and the tracker (chair at rest).
std::optional<double> Step(const StereoFrame& f, const ObstacleOptions& options, bool first, ObstacleTracker* tracker) {
  const RayTable rays(f.synthetic.frame.depth_camera);
  GroundPlane plane;
  plane.normal_in_cam = f.synthetic.world_from_cam_linear.transpose() * Eigen::Vector3d(0, 1, 0);
  plane.offset_m = plane.camera_height_m = 0.9;
  plane.pitch_deg = -20.0;
  const FloorFrame floor(plane);
  const cv::Mat points = ComputeFloorPoints(f.synthetic.frame.depth_m, rays, floor, FloorPointsOptions());
  ObstacleResult result = DetectObstacles(f.synthetic.frame.depth_m, points, cv::Mat(), options);
  ObstacleTemporalInput in;
  in.depth_m = f.synthetic.frame.depth_m;
  in.points_in_floor = points;
  in.rays = &rays;
  in.floor = &floor;
  in.disparity_scale = 59.13;  // f B of the Bumblebee2 model (492.76 px x 0.12 m)
  in.measured = f.measured;
  if (!first) in.prev_cam_from_cam = core::Rigid3d::Identity();
  tracker->Process(in, options, &result);
  return result.nearest_in_corridor_m;
}

// Frames: three measured, three interpolated, two measured again.
constexpr int kKinds[] = {0, 0, 0, 1, 1, 1, 0, 0};

TEST(ObstacleOverhang, TableEdgeHeldThroughInterpolatedFramesAndReconfirmed) {
  const ObstacleOptions options;
  const ObstacleTemporalOptions temporal = PresetFor("bumblebee2").obstacle_tracking;
  ObstacleTracker tracker(temporal);
  for (int i = 0; i < 8; ++i) {
    const std::optional<double> nearest = Step(Render(kKinds[i]), options, i == 0, &tracker);
    if (i == 0) {
      EXPECT_FALSE(nearest) << "stereo reports nothing unconfirmed on the first frame";
      continue;
    }
    ASSERT_TRUE(nearest) << "frame " << i;
    EXPECT_NEAR(*nearest, 1.0, 0.05) << "frame " << i;  // the table edge (stereo tolerance 0.20)
  }
}

TEST(ObstacleOverhang, WithoutHysteresisAndInterpolatedMemoryTheEdgeIsLost) {
  // Both options off: a remembered point goes wherever the cleanup put a
  // depth, and regions are confirmed by the hole-filled history alone.
  const ObstacleOptions options;
  ObstacleTemporalOptions temporal = PresetFor("bumblebee2").obstacle_tracking;
  temporal.confirm_by_memory = false;
  temporal.memory_interpolated_max_age_s = 0.0;
  ObstacleTracker tracker(temporal);
  int wrong = 0;
  for (int i = 0; i < 8; ++i) {
    const std::optional<double> nearest = Step(Render(kKinds[i]), options, i == 0, &tracker);
    if (i > 0 && (!nearest || std::abs(*nearest - 1.0) > 0.5)) ++wrong;
  }
  EXPECT_GE(wrong, 3);
}

TEST(ObstacleOverhang, MeasuredMaskIsChecked) {
  const ObstacleOptions options;
  ObstacleTracker tracker(PresetFor("bumblebee2").obstacle_tracking);
  StereoFrame f = Render(0);
  f.measured = cv::Mat::zeros(10, 10, CV_8U);
  EXPECT_DEATH(Step(f, options, true, &tracker), "measured mask");
  ObstacleTemporalOptions bad;
  bad.memory_interpolated_max_age_s = -1.0;
  std::string why;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("memory_interpolated_max_age_s"), std::string::npos);
}

}  // namespace
}  // namespace wheelsight::detect
