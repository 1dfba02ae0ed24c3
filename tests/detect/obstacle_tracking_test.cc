// Nearest obstacle in the drive corridor against the exact truth of
// synthetic frames (a layout unlike the suite's scenes), an empty noisy floor,
// and the obstacle tracker: memory where the sensor has no depth, and the
// confirmation that drops a flickering stereo-mismatch blob.
#include <gtest/gtest.h>

#include <optional>

#include "core/check.h"
#include "detect/depth_geometry.h"
#include "detect/floor_frame.h"
#include "detect/obstacles.h"
#include "detect/pipeline.h"
#include "tests/detect/synthetic_scene.h"
#include "tests/detect/preset_for.h"

namespace wheelsight::detect {
namespace {

using testing::RenderSynthetic;
using testing::SyntheticBox;
using testing::SyntheticFrame;
using testing::SyntheticScene;

// The contract's truth: over exact obstacle pixels, points 0.02..1.5 m above
// the floor with |x| <= 0.40 m and 0 < z <= 5 m; distance = z.
std::optional<double> TrueNearest(const SyntheticFrame& exact) {
  std::optional<double> best;
  const core::PinholeCamera& cam = exact.frame.depth_camera;
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const float z = exact.frame.depth_m.at<float>(v, u);
      if (!(z > 0) || exact.truth_class.at<uint8_t>(v, u) != testing::kObstacle) continue;
      const Eigen::Vector3d ray((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      const Eigen::Vector3d q = exact.ToWorld(ray * z);
      if (q.y() <= 0.02 || q.y() >= 1.5 || std::abs(q.x()) > 0.40 || q.z() <= 0.0 || q.z() > 5.0) continue;
      if (!best || q.z() < *best) best = q.z();
    }
  }
  return best;
}

// A layout unlike the suite: a box straddling the corridor's right edge, a
// low box (10 cm) in the middle, a table top (no legs: an overhang) nearest.
SyntheticScene Layout(uint64_t seed, double noise_per_m) {
  SyntheticScene s;
  s.camera_height_m = 0.85;
  s.pitch_deg = -18.0;
  s.side_wall_m = 1.8;
  s.wall_ahead_m = 6.0;
  s.noise_per_m = noise_per_m;
  s.seed = seed;
  s.boxes.push_back({Eigen::Vector3d(0.30, 0.0, 1.9), Eigen::Vector3d(0.75, 0.25, 2.3)});
  s.boxes.push_back({Eigen::Vector3d(-0.20, 0.0, 2.8), Eigen::Vector3d(0.10, 0.10, 3.1)});
  s.boxes.push_back({Eigen::Vector3d(-0.35, 0.68, 1.35), Eigen::Vector3d(0.30, 0.72, 1.9)});
  return s;
}

// Kinect-like axial noise sigma = 1.425e-3 z^2 (Khoshelham & Elberink 2012).
constexpr double kKinectNoise = 1.425e-3;

TEST(ObstacleNearest, LayoutWithinTheKinectToleranceAndTableTopAtItsFootprint) {
  SyntheticScene exact_scene = Layout(1, 0.0);
  const SyntheticFrame exact = RenderSynthetic(exact_scene);
  const std::optional<double> truth = TrueNearest(exact);
  ASSERT_TRUE(truth);
  EXPECT_NEAR(*truth, 1.35, 0.05);  // the table top's front edge
  Pipeline pipeline(PresetFor("kinect_v1"));
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    const SyntheticFrame noisy = RenderSynthetic(Layout(seed, kKinectNoise));
    const Detections d = pipeline.Process(noisy.frame);
    ASSERT_TRUE(d.ground_plane);
    ASSERT_TRUE(d.nearest_obstacle_m) << "seed " << seed;
    EXPECT_NEAR(*d.nearest_obstacle_m, *truth, 0.10) << "seed " << seed;
    // The table top is marked on the floor under it (row 0 = 5 m ahead, 2 cm cells).
    const cv::Mat& occupancy = pipeline.last().obstacles.occupancy;
    const int row = static_cast<int>((5.0 - 1.6) / 0.02), col = static_cast<int>((0.0 + 2.5) / 0.02);
    int occupied = 0;
    for (int r = row - 3; r <= row + 3; ++r)
      for (int c = col - 3; c <= col + 3; ++c) occupied += occupancy.at<uint8_t>(r, c) > 0;
    EXPECT_GT(occupied, 10) << "seed " << seed << ": the overhang's footprint is not in the grid";
  }
}

TEST(ObstacleNearest, EmptyNoisyFloorHasNoObstacle) {
  Pipeline pipeline(PresetFor("kinect_v1"));
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    SyntheticScene s;
    s.camera_height_m = 0.9;
    s.pitch_deg = -20.0;
    s.roll_deg = 1.5;
    s.noise_per_m = 2.0 * kKinectNoise;  // twice the Kinect's noise
    s.seed = seed;
    s.max_range_m = 5.0;
    const Detections d = pipeline.Process(RenderSynthetic(s).frame);
    ASSERT_TRUE(d.ground_plane);
    EXPECT_FALSE(d.nearest_obstacle_m) << "seed " << seed << ": false obstacle at " << *d.nearest_obstacle_m;
  }
}

// Runs the obstacle stage on an exact frame with the exact floor.
struct Stage {
  RayTable rays;
  std::optional<FloorFrame> floor;
  cv::Mat points;
  ObstacleResult result;
};

Stage RunStage(const SyntheticFrame& f, double height, double pitch_deg, const ObstacleOptions& options) {
  Stage s;
  s.rays = RayTable(f.frame.depth_camera);
  GroundPlane plane;
  // Floor normal (up) in the camera frame: the world's y axis seen from the camera.
  plane.normal_in_cam = f.world_from_cam_linear.transpose() * Eigen::Vector3d(0, 1, 0);
  plane.offset_m = height;
  plane.camera_height_m = height;
  plane.pitch_deg = pitch_deg;
  s.floor.emplace(plane);
  s.points = ComputeFloorPoints(f.frame.depth_m, s.rays, *s.floor, FloorPointsOptions());
  s.result = DetectObstacles(f.frame.depth_m, s.points, cv::Mat(), options);
  return s;
}

ObstacleTemporalInput TemporalInput(const SyntheticFrame& f, const Stage& s) {
  ObstacleTemporalInput in;
  in.depth_m = f.frame.depth_m;
  in.points_in_floor = s.points;
  in.rays = &s.rays;
  in.floor = &*s.floor;
  return in;
}

// The camera moved `ahead_m` forward along the floor: prev_cam_from_cam.
core::Rigid3d ForwardMotion(const SyntheticFrame& f, double ahead_m) {
  core::Rigid3d m = core::Rigid3d::Identity();
  m.translation() = f.world_from_cam_linear.transpose() * Eigen::Vector3d(0, 0, ahead_m);
  return m;
}

SyntheticScene BoxAhead(double shift_m) {
  SyntheticScene s;
  s.camera_height_m = 0.9;
  s.pitch_deg = -20.0;
  s.wall_ahead_m = 5.0 - shift_m;
  s.boxes.push_back({Eigen::Vector3d(-0.2, 0.0, 1.0 - shift_m), Eigen::Vector3d(0.2, 0.3, 1.4 - shift_m)});
  return s;
}

// A box straddling the corridor's right edge, its front at 1.0 - shift_m.
SyntheticScene BoxAtTheEdge(double shift_m) {
  SyntheticScene s;
  s.camera_height_m = 0.9;
  s.pitch_deg = -20.0;
  s.boxes.push_back({Eigen::Vector3d(0.25, 0.0, 1.0 - shift_m), Eigen::Vector3d(0.6, 0.3, 1.4 - shift_m)});
  return s;
}

TEST(ObstacleTracker, RemembersTheNearPartTheSensorNoLongerMeasures) {
  const ObstacleOptions options;
  ObstacleTemporalOptions temporal;
  temporal.confirm = false;  // the memory alone
  ObstacleTracker tracker(temporal);
  // Frame 1: the box front at z = 1.0, all measured.
  SyntheticFrame f1 = RenderSynthetic(BoxAtTheEdge(0.0));
  Stage s1 = RunStage(f1, 0.9, -20.0, options);
  tracker.Process(TemporalInput(f1, s1), options, &s1.result);
  ASSERT_TRUE(s1.result.nearest_in_corridor_m);
  EXPECT_NEAR(*s1.result.nearest_in_corridor_m, 1.0, 0.03);
  // Frame 2: 0.3 m closer; the columns u >= 440 have no depth (a border band
  // like the Kinect's right or the stereo pair's left), which now hold the
  // box's corridor part up to z ~ 0.94.
  SyntheticFrame f2 = RenderSynthetic(BoxAtTheEdge(0.3));
  const std::optional<double> truth = TrueNearest(f2);
  ASSERT_TRUE(truth);
  EXPECT_NEAR(*truth, 0.7, 0.02);
  f2.frame.depth_m = f2.frame.depth_m.clone();
  f2.frame.depth_m.colRange(440, f2.frame.depth_m.cols).setTo(0.0f);
  Stage s2 = RunStage(f2, 0.9, -20.0, options);
  ASSERT_TRUE(s2.result.nearest_in_corridor_m);
  EXPECT_GT(*s2.result.nearest_in_corridor_m - *truth, 0.15) << "the frame alone should miss the near part";
  ObstacleTemporalInput in2 = TemporalInput(f2, s2);
  in2.prev_cam_from_cam = ForwardMotion(f2, 0.3);
  tracker.Process(in2, options, &s2.result);
  ASSERT_TRUE(s2.result.nearest_in_corridor_m);
  EXPECT_NEAR(*s2.result.nearest_in_corridor_m, *truth, 0.03);
  EXPECT_GT(tracker.remembered_points(), 0);
  // Without ego-motion nothing is carried over.
  Stage s3 = RunStage(f2, 0.9, -20.0, options);
  tracker.Process(TemporalInput(f2, s3), options, &s3.result);
  ASSERT_TRUE(s3.result.nearest_in_corridor_m);
  EXPECT_GT(*s3.result.nearest_in_corridor_m - *truth, 0.08);
}

// ---- the blind zone -------------------------------------------------------

// A low box (0.15 m) across the corridor, its front face at front_m, 0.3 m
// deep; no walls: only the box and the floor.
SyntheticScene LowBox(double front_m, bool with_box = true) {
  SyntheticScene s;
  s.camera_height_m = 0.9;
  s.pitch_deg = -20.0;
  if (with_box) s.boxes.push_back({Eigen::Vector3d(-0.2, 0.0, front_m), Eigen::Vector3d(0.2, 0.15, front_m + 0.3)});
  return s;
}

// The camera turned left by 90 degrees about the vertical through its
// centre (pitch kept): prev_cam_from_cam. In the new floor frame a point
// that was ahead at z lies to the right at x = z.
core::Rigid3d TurnLeft90(const SyntheticFrame& f) {
  Eigen::Matrix3d yaw;  // floor frame (x right, y up, z ahead): new right = old ahead, new ahead = old left
  yaw << 0, 0, -1,  //
      0, 1, 0,      //
      1, 0, 0;
  core::Rigid3d m = core::Rigid3d::Identity();
  m.linear() = f.world_from_cam_linear.transpose() * yaw * f.world_from_cam_linear;
  return m;
}

// Runs the tracker on the exact frame of `scene` after `prev_cam_from_cam`.
struct TrackedFrame {
  SyntheticFrame frame;
  Stage stage;
};
TrackedFrame Track(ObstacleTracker* tracker, const SyntheticScene& scene,
                   const std::optional<core::Rigid3d>& prev_cam_from_cam) {
  TrackedFrame t;
  t.frame = RenderSynthetic(scene);
  t.stage = RunStage(t.frame, scene.camera_height_m, scene.pitch_deg, ObstacleOptions());
  ObstacleTemporalInput in = TemporalInput(t.frame, t.stage);
  // The stage's floor frame points at its own rays: re-point them after the copy.
  in.rays = &t.stage.rays;
  in.floor = &*t.stage.floor;
  in.prev_cam_from_cam = prev_cam_from_cam;
  tracker->Process(in, ObstacleOptions(), &t.stage.result);
  return t;
}

// The chair standing for `frames` frames before `scene` (the first without
// ego-motion): its obstacles are measured where they were, so their points
// may enter the blind zone (blind_zone_min_track_s: 3 frames at 30 Hz).
TrackedFrame StandBefore(ObstacleTracker* tracker, const SyntheticScene& scene, int frames = 3) {
  TrackedFrame t = Track(tracker, scene, std::nullopt);
  for (int i = 1; i < frames; ++i) t = Track(tracker, scene, core::Rigid3d::Identity());
  return t;
}

ObstacleTemporalOptions MemoryOnly() {
  ObstacleTemporalOptions o;
  o.confirm = false;  // the memory alone
  return o;
}

// Every remembered out-of-view point lies on the box [lo, hi] (floor frame) within tol_m.
void ExpectOnBox(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                 double tol_m) {
  ASSERT_FALSE(points.empty());
  int outside = 0;
  for (const Eigen::Vector3d& p : points) {
    outside += (p.array() < lo.array() - tol_m).any() || (p.array() > hi.array() + tol_m).any();
  }
  EXPECT_EQ(outside, 0) << "of " << points.size() << " points, first " << points.front().transpose();
}

TEST(ObstacleBlindZone, PointsBelowTheImageAreKeptAndMovedByTheEgoMotion) {
  ObstacleTracker tracker(MemoryOnly());
  // The box's top edge leaves the image's bottom row (44.6 deg down) at
  // 0.76 m: at 1.4, 1.2 and 1.0 m all of it is in view, at 0.3 m none.
  Track(&tracker, LowBox(1.4), std::nullopt);
  Track(&tracker, LowBox(1.2), ForwardMotion(RenderSynthetic(LowBox(1.2)), 0.2));
  TrackedFrame f = Track(&tracker, LowBox(1.0), ForwardMotion(RenderSynthetic(LowBox(1.0)), 0.2));
  ASSERT_TRUE(f.stage.result.nearest_in_corridor_m);
  EXPECT_NEAR(*f.stage.result.nearest_in_corridor_m, 1.0, 0.02);
  f = Track(&tracker, LowBox(0.3), ForwardMotion(f.frame, 0.7));
  const ObstacleResult& r = f.stage.result;
  // Nothing of the box in view: the frame alone finds nothing, the memory the box.
  EXPECT_FALSE(r.nearest_in_view_m);
  ASSERT_TRUE(r.nearest_in_corridor_m);
  EXPECT_NEAR(*r.nearest_in_corridor_m, 0.3, 0.02);
  EXPECT_TRUE(r.nearest_remembered);
  ASSERT_EQ(r.obstacles.size(), 1u) << "one blob";
  EXPECT_TRUE(r.obstacles[0].remembered);
  EXPECT_FALSE(r.obstacles[0].in_view);
  EXPECT_TRUE(r.obstacles[0].in_corridor);
  // Where the exact ego-motion put them: on the box within a centimetre.
  ExpectOnBox(tracker.RememberedPointsInFloor(*f.stage.floor, /*out_of_view_only=*/true),
              Eigen::Vector3d(-0.2, 0.0, 0.3), Eigen::Vector3d(0.2, 0.15, 0.6), 0.01);
  EXPECT_EQ(tracker.RememberedPointsInFloor(*f.stage.floor, true).size(),
            tracker.RememberedPointsInFloor(*f.stage.floor, false).size());

  // Driving on over it: behind the camera it is no obstacle ahead, but the
  // nearest behind (the box's far side, 0.4 m behind).
  f = Track(&tracker, LowBox(-0.7), ForwardMotion(f.frame, 1.0));
  EXPECT_FALSE(f.stage.result.nearest_in_corridor_m);
  EXPECT_TRUE(f.stage.result.obstacles.empty());
  ASSERT_TRUE(f.stage.result.nearest_behind_m);
  EXPECT_NEAR(*f.stage.result.nearest_behind_m, 0.4, 0.03);
  ExpectOnBox(tracker.RememberedPointsInFloor(*f.stage.floor, true), Eigen::Vector3d(-0.2, 0.0, -0.7),
              Eigen::Vector3d(0.2, 0.15, -0.4), 0.01);
  // Well behind (more than blind_zone_behind_m = 2.5 m): forgotten.
  f = Track(&tracker, LowBox(-2.7), ForwardMotion(f.frame, 2.0));
  EXPECT_GT(tracker.remembered_points(), 0) << "2.4-2.7 m behind: part of it still kept";
  f = Track(&tracker, LowBox(-3.2), ForwardMotion(f.frame, 0.5));
  EXPECT_EQ(tracker.remembered_points(), 0);
  EXPECT_FALSE(f.stage.result.nearest_behind_m);
}

TEST(ObstacleBlindZone, TurningOnTheSpotKeepsTheBoxBesideAndSeeingItFreeDropsIt) {
  ObstacleTracker tracker(MemoryOnly());
  TrackedFrame f = StandBefore(&tracker, LowBox(1.0));
  // Turned left by 90 degrees: the box is beside the chair, x = 1.0..1.3, out of view.
  SyntheticScene beside = LowBox(1.0, /*with_box=*/false);
  beside.boxes.push_back({Eigen::Vector3d(1.0, 0.0, -0.2), Eigen::Vector3d(1.3, 0.15, 0.2)});
  f = Track(&tracker, beside, TurnLeft90(f.frame));
  const ObstacleResult& r = f.stage.result;
  EXPECT_FALSE(r.nearest_in_corridor_m) << "beside the corridor";
  ASSERT_FALSE(r.obstacles.empty());
  for (const Obstacle& o : r.obstacles) {
    EXPECT_FALSE(o.in_view);
    EXPECT_FALSE(o.in_corridor);
  }
  // The part ahead of the camera's floor point is listed; all of it is kept.
  ExpectOnBox(tracker.RememberedPointsInFloor(*f.stage.floor, true), Eigen::Vector3d(1.0, 0.0, -0.2),
              Eigen::Vector3d(1.3, 0.15, 0.2), 0.01);
  const size_t kept = tracker.RememberedPointsInFloor(*f.stage.floor, true).size();
  // Another frame standing: still there, unchanged in number.
  f = Track(&tracker, beside, core::Rigid3d::Identity());
  EXPECT_EQ(tracker.RememberedPointsInFloor(*f.stage.floor, true).size(), kept);
  // Turning back (the inverse turn) to face where it was, and it has gone:
  // the floor is measured there, every point is dropped.
  f = Track(&tracker, LowBox(1.0, /*with_box=*/false), TurnLeft90(f.frame).inverse());
  EXPECT_EQ(tracker.remembered_points(), 0);
  EXPECT_FALSE(f.stage.result.nearest_in_corridor_m);
}

TEST(ObstacleBlindZone, BackInViewWhereTheSensorHasNoDepthItKeepsTheInViewRules) {
  ObstacleTracker tracker(MemoryOnly());
  StandBefore(&tracker, LowBox(1.0));
  TrackedFrame f = Track(&tracker, LowBox(0.3), ForwardMotion(RenderSynthetic(LowBox(0.3)), 0.7));
  ASSERT_TRUE(f.stage.result.nearest_in_corridor_m);
  // Reversing 0.7 m while the sensor returns nothing at all (covered): the
  // box is back in view, unmeasured, so it stays (memory_max_age_s)...
  SyntheticFrame blind = RenderSynthetic(LowBox(1.0));
  blind.frame.depth_m.setTo(0.0f);
  Stage s = RunStage(blind, 0.9, -20.0, ObstacleOptions());
  ObstacleTemporalInput in = TemporalInput(blind, s);
  in.prev_cam_from_cam = ForwardMotion(blind, -0.7);
  tracker.Process(in, ObstacleOptions(), &s.result);
  ASSERT_TRUE(s.result.nearest_in_corridor_m);
  EXPECT_NEAR(*s.result.nearest_in_corridor_m, 1.0, 0.02);
  EXPECT_TRUE(s.result.nearest_remembered);
  ASSERT_TRUE(s.result.nearest_in_view_m) << "back in view";
  // ... for at most memory_max_age_s (1.5 s = 45 frames at 30 Hz) from its return.
  for (int i = 0; i < 45; ++i) {
    in.prev_cam_from_cam = core::Rigid3d::Identity();
    s.result = DetectObstacles(blind.frame.depth_m, s.points, cv::Mat(), ObstacleOptions());
    tracker.Process(in, ObstacleOptions(), &s.result);
  }
  EXPECT_EQ(tracker.remembered_points(), 0);
}

// Only what was measured at its place in 3 frames (0.1 s) enters the blind
// zone: a box seen twice does not, and a stereo mismatch blob that keeps its
// pixels and disparity while the chair drives (its remembered points are
// predicted nearer every frame) never does, however long it is seen.
TEST(ObstacleBlindZone, OnlyWhatWasTrackedAtItsPlaceEntersTheBlindZone) {
  {
    ObstacleTracker tracker(MemoryOnly());
    StandBefore(&tracker, LowBox(1.0), 2);
    Track(&tracker, LowBox(0.3), ForwardMotion(RenderSynthetic(LowBox(0.3)), 0.7));
    EXPECT_EQ(tracker.remembered_points(), 0) << "seen in two frames";
  }
  for (double min_track_s : {0.1, 0.0}) {
    ObstacleTemporalOptions options = MemoryOnly();
    options.blind_zone_min_track_s = min_track_s;
    ObstacleTracker tracker(options);
    // A blob of constant depth 0.6 m over the bottom rows, 0.05 m of motion a frame (1.5 m/s).
    for (int i = 0; i < 8; ++i) {
      SyntheticFrame f = RenderSynthetic(LowBox(1.0, /*with_box=*/false));
      f.frame.depth_m(cv::Rect(280, 400, 80, 80)).setTo(0.6f);
      Stage stage = RunStage(f, 0.9, -20.0, ObstacleOptions());
      ObstacleTemporalInput in = TemporalInput(f, stage);
      in.disparity_scale = 60.0;  // f B of a Bumblebee2-like pair (px m): 0.8 px is 0.5 cm at 0.6 m
      if (i > 0) in.prev_cam_from_cam = ForwardMotion(f, 0.05);
      tracker.Process(in, ObstacleOptions(), &stage.result);
      ASSERT_TRUE(stage.result.nearest_in_view_m) << "the blob is an obstacle in every frame";
      const int out_of_view = static_cast<int>(tracker.RememberedPointsInFloor(*stage.floor, true).size());
      if (min_track_s > 0) {
        EXPECT_EQ(out_of_view, 0) << "frame " << i;
      } else if (i > 0) {
        EXPECT_GT(out_of_view, 0) << "frame " << i << ": without the rule the phantom goes below the image";
      }
    }
  }
}

TEST(ObstacleBlindZone, MemoryIsCappedKeepingTheNearest) {
  ObstacleTemporalOptions capped = MemoryOnly();
  capped.blind_zone_max_points = 50;
  ObstacleTracker small(capped), full(MemoryOnly());
  std::vector<Eigen::Vector3d> kept, all;
  std::optional<double> nearest_small, nearest_full;
  for (ObstacleTracker* tracker : {&small, &full}) {
    StandBefore(tracker, LowBox(1.0));
    const TrackedFrame f = Track(tracker, LowBox(0.3), ForwardMotion(RenderSynthetic(LowBox(0.3)), 0.7));
    (tracker == &small ? kept : all) = tracker->RememberedPointsInFloor(*f.stage.floor, true);
    (tracker == &small ? nearest_small : nearest_full) = f.stage.result.nearest_in_corridor_m;
  }
  ASSERT_GT(all.size(), 200u);
  ASSERT_EQ(kept.size(), 50u);
  std::vector<double> distances;
  for (const Eigen::Vector3d& p : all) distances.push_back(std::hypot(p.x(), p.z()));
  std::nth_element(distances.begin(), distances.begin() + 49, distances.end());
  for (const Eigen::Vector3d& p : kept) EXPECT_LE(std::hypot(p.x(), p.z()), distances[49] + 1e-9);
  ASSERT_TRUE(nearest_small && nearest_full);
  EXPECT_NEAR(*nearest_small, *nearest_full, 1e-3);
}

TEST(ObstacleBlindZone, OffItForgetsWhatLeavesTheImageAsBefore) {
  ObstacleTemporalOptions off = MemoryOnly();
  off.blind_zone = false;
  ObstacleTracker tracker(off);
  StandBefore(&tracker, LowBox(1.0));
  const TrackedFrame f = Track(&tracker, LowBox(0.3), ForwardMotion(RenderSynthetic(LowBox(0.3)), 0.7));
  EXPECT_FALSE(f.stage.result.nearest_in_corridor_m);
  EXPECT_EQ(tracker.remembered_points(), 0);
}

TEST(ObstacleBlindZone, LostEgoMotionResetsTheMemory) {
  ObstacleTracker tracker(MemoryOnly());
  StandBefore(&tracker, LowBox(1.0));
  Track(&tracker, LowBox(0.3), ForwardMotion(RenderSynthetic(LowBox(0.3)), 0.7));
  ASSERT_GT(tracker.remembered_points(), 0);
  const TrackedFrame f = Track(&tracker, LowBox(0.3), std::nullopt);
  EXPECT_EQ(tracker.remembered_points(), 0);
  EXPECT_FALSE(f.stage.result.nearest_in_corridor_m);
}

TEST(ObstacleTracker, ConfirmationDropsAMismatchBlobOfConstantDisparity) {
  const ObstacleOptions options;
  ObstacleTemporalOptions temporal;
  temporal.confirm = true;
  temporal.confirm_drop_without_history = true;  // the stereo default
  temporal.confirm_persistence = false;          // depth agreement alone
  temporal.memory = false;
  const double disparity_scale = 60.0;  // f B of a Bumblebee2-like pair (px m)
  // A blob of wrong depth 0.6 m at the same pixels in both frames (a
  // mismatch on the far wall's texture), the box 2 m ahead, 0.1 m of motion.
  auto render = [](double shift) {
    SyntheticScene s = BoxAhead(shift - 1.0);  // box front at 2.0 - shift
    SyntheticFrame f = RenderSynthetic(s);
    f.frame.depth_m(cv::Rect(300, 20, 40, 30)).setTo(0.6f);
    return f;
  };
  for (bool confirm : {false, true}) {
    temporal.confirm = confirm;
    ObstacleTracker tracker(temporal);
    SyntheticFrame f1 = render(0.0);
    Stage s1 = RunStage(f1, 0.9, -20.0, options);
    ObstacleTemporalInput in1 = TemporalInput(f1, s1);
    in1.disparity_scale = disparity_scale;
    tracker.Process(in1, options, &s1.result);
    if (confirm) {
      EXPECT_FALSE(s1.result.nearest_in_corridor_m) << "nothing to confirm against on the first frame";
    }
    SyntheticFrame f2 = render(0.1);
    Stage s2 = RunStage(f2, 0.9, -20.0, options);
    ObstacleTemporalInput in2 = TemporalInput(f2, s2);
    in2.disparity_scale = disparity_scale;
    in2.prev_cam_from_cam = ForwardMotion(f2, 0.1);
    tracker.Process(in2, options, &s2.result);
    ASSERT_TRUE(s2.result.nearest_in_corridor_m);
    if (confirm) {
      EXPECT_NEAR(*s2.result.nearest_in_corridor_m, 1.9, 0.03);  // the box, confirmed
    } else {
      EXPECT_LT(*s2.result.nearest_in_corridor_m, 0.8);  // the blob wins without confirmation
    }
  }
}

TEST(ObstacleTracker, OptionsAreChecked) {
  std::string why;
  EXPECT_TRUE(ObstacleTemporalOptions().Check(&why)) << why;
  ObstacleTemporalOptions bad;
  bad.confirm_history_s = 0.0;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("confirm_history_s"), std::string::npos);
  bad = ObstacleTemporalOptions();
  bad.confirm_min_fraction = 1.5;
  EXPECT_FALSE(bad.Check(&why));
  bad = ObstacleTemporalOptions();
  bad.blind_zone_max_age_s = 1.0;  // below memory_max_age_s
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("blind_zone_max_age_s"), std::string::npos);
  bad = ObstacleTemporalOptions();
  bad.blind_zone_min_track_s = -1.0;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("blind_zone_min_track_s"), std::string::npos);
  bad = ObstacleTemporalOptions();
  bad.blind_zone_cluster_m = 0.0;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("blind_zone_cluster_m"), std::string::npos);
  PipelineOptions pipeline;
  pipeline.obstacle_tracking.memory_stride_px = 0;
  EXPECT_THROW(Pipeline{pipeline}, core::InputError);
}

// The region growing on a 4 x 5 grid: 4-connected, regions numbered in raster
// order of their first pixel, neighbours joined when their depths differ by
// at most 0.05 m + 0.01 x the nearer (0.07 m at 2 m): 2.06 joins 2.0,
// 2.08 and 2.5 do not.
TEST(ObstacleRegions, GrowRegionsJoinsCloseNeighboursInRasterOrder) {
  const cv::Mat candidate = (cv::Mat_<uint8_t>(4, 5) << 1, 1, 0, 1, 1,  //
                             1, 0, 0, 0, 1,                              //
                             0, 0, 1, 1, 0,                              //
                             1, 0, 1, 1, 0);
  std::vector<float> depth(20, 2.0f);
  depth[1] = 2.5f;    // (row 0, col 1)
  depth[9] = 2.08f;   // (1, 4)
  depth[18] = 2.06f;  // (3, 3)
  cv::Mat labels;
  const std::vector<int> sizes = internal::GrowRegions(candidate, depth, 0.05f, 0.01f, &labels);
  EXPECT_EQ(sizes, (std::vector<int>{2, 1, 2, 1, 4, 1}));
  const cv::Mat expected = (cv::Mat_<int>(4, 5) << 0, 1, -1, 2, 2,  //
                            0, -1, -1, -1, 3,                        //
                            -1, -1, 4, 4, -1,                        //
                            5, -1, 4, 4, -1);
  ASSERT_EQ(labels.type(), CV_32S);
  EXPECT_EQ(cv::countNonZero(labels != expected), 0) << labels;
}

}  // namespace
}  // namespace wheelsight::detect
