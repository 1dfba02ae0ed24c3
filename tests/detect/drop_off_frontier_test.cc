// The frontier's newer rules on exact box-scene frames: a lip whose floor
// has left the view (the chair at the edge), a lip beyond the sensor's floor
// range found by the floor's colour, a curb lip where nothing returns beyond
// and the floor's absence was seen, and the pipeline's drop-offs on the last
// plane when no floor is in view.
#include <gtest/gtest.h>

#include "detect/drop_off_detector.h"
#include "detect/pipeline.h"
#include "tests/detect/hazard_scene.h"

namespace wheelsight::detect {
namespace {

using testing::HazardFrame;
using testing::HazardScene;
using testing::RenderHazardScene;

// The simulated Kinect's blind spot: no reading of a floor (a box top at one
// of `levels`) beyond max_floor_depth_m of depth; walls still return.
void CutFloorBeyond(HazardFrame* hf, double max_floor_depth_m, const std::vector<double>& levels) {
  for (int v = 0; v < hf->frame.depth_m.rows; ++v) {
    for (int u = 0; u < hf->frame.depth_m.cols; ++u) {
      float& z = hf->frame.depth_m.at<float>(v, u);
      const float h = hf->points_in_floor.at<cv::Vec3f>(v, u)[1];
      bool on_a_floor = false;
      for (double level : levels) on_a_floor = on_a_floor || std::abs(h - level) < 1e-3;
      if (z > max_floor_depth_m && on_a_floor) z = 0.0f;
    }
  }
  const FloorFrame floor(hf->plane);
  hf->points_in_floor = ComputeFloorPoints(hf->frame.depth_m, hf->rays, floor, FloorPointsOptions());
}

DropOffResult Detect(const HazardFrame& hf, const DropOffOptions& options, bool colour = true) {
  const FloorFrame floor(hf.plane);
  DropOffInput in;
  in.depth_m = hf.frame.depth_m;
  in.points_in_floor = hf.points_in_floor;
  in.ground_mask = hf.ground_mask;
  in.rays = &hf.rays;
  in.floor = &floor;
  in.depth_noise_per_m = 0.0;
  if (colour) {
    in.color_bgr = hf.frame.color_bgr;
    in.color_camera = hf.frame.color_camera;
  }
  return DetectDropOffs(in, options);
}

// The Kinect's frontier settings (HazardOptions::ForSensor("kinect_v1")).
DropOffOptions KinectLike() {
  DropOffOptions o = HazardOptions::ForSensor("kinect_v1").drop_off;
  o.mask = false;
  return o;
}

TEST(DropOffFrontier, TruncatedLipWhenTheFloorBeforeItHasLeftTheView) {
  // f = 525, 20 deg pitch, 0.9 m: the bottom row sees the floor at 0.913 m.
  // The upper floor ends at 0.90 m: only the floor 0.4 m below is in view.
  HazardScene s;
  s.AddFloor(-1.0, 0.90, 0.0);
  s.AddFloor(0.90, 9.0, -0.4, 3.0, cv::Vec3b(140, 90, 90));
  const HazardFrame hf = RenderHazardScene(s);
  DropOffOptions o;
  o.mask = false;
  const DropOffResult r = Detect(hf, o);
  ASSERT_EQ(r.drop_offs.size(), 1u);
  // The lip is at or before the bottom row's floor point.
  EXPECT_NEAR(r.drop_offs[0].distance_m, 0.913, 0.005);
  ASSERT_TRUE(r.drop_offs[0].drop_height_m.has_value());
  EXPECT_NEAR(*r.drop_offs[0].drop_height_m, 0.4, 0.01);
  o.frontier_options.truncated_lips = false;
  EXPECT_TRUE(Detect(hf, o).drop_offs.empty());
}

TEST(DropOffFrontier, AppearanceLipBeyondTheFloorRange) {
  // A 0.4 m drop at 3.8 m, a wall at 7 m; no floor reading beyond 3.45 m of
  // depth (horizontal ~3.3 m): the depth alone cannot place the lip.
  HazardScene s;
  s.AddFloor(-1.0, 3.8, 0.0, 3.0, cv::Vec3b(170, 175, 180));
  s.AddFloor(3.8, 7.0, -0.4, 3.0, cv::Vec3b(150, 110, 100));
  s.boxes.push_back({Eigen::Vector3d(-3, -0.4, 7.0), Eigen::Vector3d(3, 2.5, 7.2), cv::Vec3b(120, 120, 120)});
  HazardFrame hf = RenderHazardScene(s);
  CutFloorBeyond(&hf, 3.45, {0.0, -0.4});
  const DropOffOptions o = KinectLike();
  const DropOffResult r = Detect(hf, o);
  ASSERT_EQ(r.drop_offs.size(), 1u);
  EXPECT_NEAR(r.drop_offs[0].distance_m, 3.8, 0.03);
  EXPECT_FALSE(r.drop_offs[0].drop_height_m.has_value());  // the readings beyond are the wall
  // Without colour, or with appearance off, the lip is not placed.
  EXPECT_TRUE(Detect(hf, o, false).drop_offs.empty());
  DropOffOptions off = o;
  off.frontier_options.appearance = false;
  EXPECT_TRUE(Detect(hf, off).drop_offs.empty());
}

TEST(DropOffFrontier, SameColourBeyondTheRangeIsNoLip) {
  // The same drop, but the lower floor looks like the upper one: the floor's
  // end is not seen, so nothing is reported rather than a guessed lip.
  HazardScene s;
  s.AddFloor(-1.0, 3.8, 0.0, 3.0, cv::Vec3b(170, 175, 180));
  s.AddFloor(3.8, 7.0, -0.4, 3.0, cv::Vec3b(170, 175, 180));
  s.boxes.push_back({Eigen::Vector3d(-3, -0.4, 7.0), Eigen::Vector3d(3, 2.5, 7.2), cv::Vec3b(120, 120, 120)});
  HazardFrame hf = RenderHazardScene(s);
  CutFloorBeyond(&hf, 3.45, {0.0, -0.4});
  EXPECT_TRUE(Detect(hf, KinectLike()).drop_offs.empty());
}

TEST(DropOffFrontier, CurbWithNoReturnBeyondIsPlacedAtItsLip) {
  // A 0.12 m curb at 2.8 m: the floor below is beyond the sensor's floor
  // range, but the rows between the lip and 3.3 m of depth would have shown
  // the upper floor and returned nothing.
  HazardScene s;
  s.AddFloor(-1.0, 2.8, 0.0);
  s.AddFloor(2.8, 7.0, -0.12, 3.0, cv::Vec3b(150, 110, 100));
  HazardFrame hf = RenderHazardScene(s);
  CutFloorBeyond(&hf, 3.45, {0.0, -0.12});
  const DropOffResult r = Detect(hf, KinectLike());
  ASSERT_EQ(r.drop_offs.size(), 1u);
  EXPECT_NEAR(r.drop_offs[0].distance_m, 2.8, 0.03);
  // A floor that merely fades out at 3.45 m of depth is none.
  HazardScene flat;
  flat.AddFloor(-1.0, 9.0, 0.0);
  HazardFrame hf_flat = RenderHazardScene(flat);
  CutFloorBeyond(&hf_flat, 3.45, {0.0});
  EXPECT_TRUE(Detect(hf_flat, KinectLike()).drop_offs.empty());
}

core::Frame FrameAt(const HazardScene& s, int index) {
  core::Frame f = RenderHazardScene(s).frame;
  f.index = index;
  f.timestamp_s = index / 30.0;
  f.sensor = "kinect_v1";
  return f;
}

TEST(DropOffFrontier, PipelineKeepsReportingOnTheLastPlaneWhenNoFloorIsInView) {
  PipelineOptions options = PipelineOptions::ForSensor("kinect_v1");
  options.ego_motion.enabled = false;
  options.hazards.stairs = options.hazards.doors = false;
  Pipeline pipeline(options);
  // Approach: the lip at 1.6 m, floor in view.
  HazardScene near;
  near.AddFloor(-1.0, 1.6, 0.0);
  near.AddFloor(1.6, 9.0, -0.4, 3.0, cv::Vec3b(140, 90, 90));
  const Detections d0 = pipeline.Process(FrameAt(near, 0));
  ASSERT_TRUE(d0.ground_plane.has_value());
  ASSERT_EQ(d0.drop_offs.size(), 1u);
  EXPECT_NEAR(d0.drop_offs[0].distance_m, 1.6, 0.03);
  // At the edge: only the floor below is in view. No plane is claimed, but
  // the drop-off is still reported on the last plane.
  HazardScene edge;
  edge.AddFloor(-1.0, 0.90, 0.0);
  edge.AddFloor(0.90, 9.0, -0.4, 3.0, cv::Vec3b(140, 90, 90));
  const Detections d1 = pipeline.Process(FrameAt(edge, 1));
  EXPECT_FALSE(d1.ground_plane.has_value());
  ASSERT_EQ(d1.drop_offs.size(), 1u);
  EXPECT_NEAR(d1.drop_offs[0].distance_m, 0.913, 0.01);
  // Switched off: nothing without a plane.
  options.hazards.held_floor_max_frames = 0;
  Pipeline no_hold(options);
  no_hold.Process(FrameAt(near, 0));
  const Detections d2 = no_hold.Process(FrameAt(edge, 1));
  EXPECT_FALSE(d2.ground_plane.has_value());
  EXPECT_TRUE(d2.drop_offs.empty());
}

}  // namespace
}  // namespace wheelsight::detect
