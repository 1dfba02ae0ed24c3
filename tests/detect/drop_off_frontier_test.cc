// The frontier's newer rules on exact box-scene frames: a lip whose floor
// has left the view (the chair at the edge), a lip beyond the sensor's floor
// range found by the floor's colour, a curb lip where nothing returns beyond
// and the floor's absence was seen, and the pipeline's drop-offs on the last
// plane when no floor is in view.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>

#include "detect/drop_off_detector.h"
#include "detect/pipeline.h"
#include "tests/detect/hazard_scene.h"
#include "tests/detect/preset_for.h"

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

// The Kinect's frontier settings (PresetFor("kinect_v1").hazards).
DropOffOptions KinectLike() {
  DropOffOptions o = PresetFor("kinect_v1").hazards.drop_off;
  o.mask = false;
  return o;
}

// The same, for a sensor that reads the floor to 3.45 m of depth (a dark
// floor, a low mount: CutFloorBeyond(3.45)), with the frontier's floor range
// set to match.
DropOffOptions KinectLikeFloorTo345() {
  DropOffOptions o = KinectLike();
  o.frontier_options.floor_visible_max_depth_m = 3.3;
  o.frontier_options.no_return_ramp_deg = 0.0;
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

TEST(DropOffFrontier, AnObliqueEdgeHalfBelowTheViewGivesOneLine) {
  // The chair turned 30 deg beside a 0.4 m drop 0.8 m ahead (perpendicular):
  // to the left the edge lies nearer than the bottom row's floor (0.913 m
  // ahead), to the right it is in view. The columns whose first reading lies
  // below the floor give truncated lips along the bottom row, which the
  // measured lips of the edge in view do not explain.
  HazardScene s;
  s.yaw_deg = 30.0;
  s.AddFloor(-6.0, 0.8, 0.0, 6.0);
  s.AddFloor(0.8, 9.0, -0.4, 6.0, cv::Vec3b(140, 90, 90));
  const HazardFrame hf = RenderHazardScene(s);
  DropOffOptions o;
  o.mask = false;
  o.lines = false;
  // Acute angle between a detection and the floor frame's x axis (the image
  // rows' direction on the floor); the true edge is at 30 deg to it.
  auto angle_to_rows = [](const DropOff& d) {
    const Eigen::Vector3d dir = d.segment.b_in_floor - d.segment.a_in_floor;
    const double a = std::abs(std::atan2(dir.z(), dir.x())) * 180.0 / M_PI;
    return std::min(a, 180.0 - a);
  };
  const DropOffResult r = Detect(hf, o);
  ASSERT_EQ(r.drop_offs.size(), 1u);
  EXPECT_NEAR(angle_to_rows(r.drop_offs[0]), 30.0, 2.0);
  // The line runs on over the columns where the edge has left the view, to
  // the perpendicular foot (0.8 m) below the image.
  EXPECT_NEAR(r.drop_offs[0].distance_m, 0.8, 0.03);
  // Ended where the edge leaves the view, its nearest point lies past the foot.
  o.frontier_options.truncated_lips_extend = false;
  const DropOffResult in_view = Detect(hf, o);
  ASSERT_EQ(in_view.drop_offs.size(), 1u);
  EXPECT_GT(in_view.drop_offs[0].distance_m, 0.85);
  o.frontier_options.truncated_lips_extend = true;
  // Fitted together, the truncated lips make a second line along the image
  // rows, beyond the edge it stands for: a misplaced second drop-off.
  o.frontier_options.truncated_lips_alone = false;
  const DropOffResult mixed = Detect(hf, o);
  ASSERT_EQ(mixed.drop_offs.size(), 2u);
  EXPECT_LT(std::min(angle_to_rows(mixed.drop_offs[0]), angle_to_rows(mixed.drop_offs[1])), 5.0);
}

TEST(DropOffFrontier, ALandingsOwnEdgeIsFoundOnTheLowerLevel) {
  // A 0.3 m drop at 2.0 m onto a 1.2 m landing, whose far edge drops another
  // 0.5 m at 3.2 m; a wall at 6 m. The landing's edge is a drop-off of its
  // own, found by scanning the landing as the floor is scanned.
  HazardScene s;
  s.AddFloor(-1.0, 2.0, 0.0);
  s.AddFloor(2.0, 3.2, -0.3, 3.0, cv::Vec3b(140, 90, 90));
  s.AddFloor(3.2, 6.0, -0.8, 3.0, cv::Vec3b(90, 140, 90));
  s.boxes.push_back({Eigen::Vector3d(-3, -0.8, 6.0), Eigen::Vector3d(3, 2.5, 6.2), cv::Vec3b(120, 120, 120)});
  const HazardFrame hf = RenderHazardScene(s);
  DropOffOptions o;
  o.mask = false;
  o.lines = false;
  const DropOffResult r = Detect(hf, o);
  ASSERT_EQ(r.drop_offs.size(), 2u);
  std::vector<DropOff> d = r.drop_offs;
  std::sort(d.begin(), d.end(), [](const DropOff& a, const DropOff& b) { return a.distance_m < b.distance_m; });
  EXPECT_NEAR(d[0].distance_m, 2.0, 0.03);
  EXPECT_NEAR(d[1].distance_m, 3.2, 0.05);
  ASSERT_TRUE(d[0].drop_height_m && d[1].drop_height_m);
  EXPECT_NEAR(*d[0].drop_height_m, 0.3, 0.02);
  EXPECT_NEAR(*d[1].drop_height_m, 0.5, 0.02);  // the landing's own drop
  o.frontier_options.lower_levels = false;
  EXPECT_EQ(Detect(hf, o).drop_offs.size(), 1u);
}

TEST(DropOffFrontier, AFlightDownIsOneDropOffAtItsTop) {
  // Stairs down from 2.0 m: 6 treads 0.30 m deep, 0.17 m rise, then a floor
  // to a wall at 6 m. A tread is too short to be a level of its own: the
  // flight is one hazard at its top (the scene format's stairs_down).
  HazardScene s;
  s.AddFloor(-1.0, 2.0, 0.0);
  for (int k = 1; k <= 6; ++k) s.AddFloor(2.0 + 0.30 * (k - 1), 2.0 + 0.30 * k, -0.17 * k, 3.0, cv::Vec3b(140, 90, 90));
  s.AddFloor(3.8, 6.0, -1.19, 3.0, cv::Vec3b(90, 140, 90));
  s.boxes.push_back({Eigen::Vector3d(-3, -1.19, 6.0), Eigen::Vector3d(3, 2.5, 6.2), cv::Vec3b(120, 120, 120)});
  const HazardFrame hf = RenderHazardScene(s);
  DropOffOptions o;
  o.mask = false;
  o.lines = false;
  const DropOffResult r = Detect(hf, o);
  ASSERT_EQ(r.drop_offs.size(), 1u);
  EXPECT_NEAR(r.drop_offs[0].distance_m, 2.0, 0.03);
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
  const DropOffOptions o = KinectLikeFloorTo345();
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

TEST(DropOffFrontier, AppearanceLipOnAFleckedFloor) {
  // As above, but the upper floor is terrazzo-like: 5% black flecks on its
  // base colour, and the floor below differs from that base by only ~52
  // (BGR). The flecks inflate a mean/RMS model's spread (7-px means: about
  // 25, threshold ~75) beyond that difference; the median/MAD model sees the
  // base colour (threshold 30).
  HazardScene s;
  s.AddFloor(-1.0, 3.8, 0.0, 3.0, cv::Vec3b(170, 175, 180));
  s.AddFloor(3.8, 7.0, -0.4, 3.0, cv::Vec3b(140, 145, 150));
  s.boxes.push_back({Eigen::Vector3d(-3, -0.4, 7.0), Eigen::Vector3d(3, 2.5, 7.2), cv::Vec3b(120, 120, 120)});
  HazardFrame hf = RenderHazardScene(s);
  cv::RNG rng(11);
  for (int v = 0; v < hf.frame.color_bgr.rows; ++v) {
    for (int u = 0; u < hf.frame.color_bgr.cols; ++u) {
      cv::Vec3b& c = hf.frame.color_bgr.at<cv::Vec3b>(v, u);
      if (c == cv::Vec3b(170, 175, 180) && rng.uniform(0.0, 1.0) < 0.05) c = cv::Vec3b(0, 0, 0);
    }
  }
  CutFloorBeyond(&hf, 3.45, {0.0, -0.4});
  const DropOffResult r = Detect(hf, KinectLikeFloorTo345());
  ASSERT_EQ(r.drop_offs.size(), 1u);
  EXPECT_NEAR(r.drop_offs[0].distance_m, 3.8, 0.05);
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
  EXPECT_TRUE(Detect(hf, KinectLikeFloorTo345()).drop_offs.empty());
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
  const DropOffResult r = Detect(hf, KinectLikeFloorTo345());
  ASSERT_EQ(r.drop_offs.size(), 1u);
  EXPECT_NEAR(r.drop_offs[0].distance_m, 2.8, 0.03);
  // A floor that merely fades out at 3.45 m of depth is none.
  HazardScene flat;
  flat.AddFloor(-1.0, 9.0, 0.0);
  HazardFrame hf_flat = RenderHazardScene(flat);
  CutFloorBeyond(&hf_flat, 3.45, {0.0});
  EXPECT_TRUE(Detect(hf_flat, KinectLikeFloorTo345()).drop_offs.empty());
}

TEST(DropOffFrontier, AReadingBelowTheFloorBracketsALipPastTheFloorsRange) {
  // A 0.4 m drop at 3.6 m (3.70 m of depth), the lower floor the same colour
  // as the upper (no appearance edge), a wall at 7 m. The upper floor is
  // read to 3.60 m of depth only, within the 9x9 window's reach of the lip,
  // and the frontier trusts the floor to 3.3 m: whether the floor ended or
  // left the range is not known from the silent rows. The lower floor's
  // first reading is where the ray grazing the lip lands, so its crossing
  // of the floor level brackets the lip.
  HazardScene s;
  s.AddFloor(-1.0, 3.6, 0.0);
  s.AddFloor(3.6, 7.0, -0.4);
  s.boxes.push_back({Eigen::Vector3d(-3, -0.4, 7.0), Eigen::Vector3d(3, 2.5, 7.2)});
  HazardFrame hf = RenderHazardScene(s);
  CutFloorBeyond(&hf, 3.60, {0.0});
  DropOffOptions o = KinectLikeFloorTo345();
  o.frontier_options.bracket_max_m = 0.3;
  const DropOffResult r = Detect(hf, o);
  ASSERT_EQ(r.drop_offs.size(), 1u);
  EXPECT_NEAR(r.drop_offs[0].distance_m, 3.6, 0.06);
  ASSERT_TRUE(r.drop_offs[0].drop_height_m.has_value());
  EXPECT_NEAR(*r.drop_offs[0].drop_height_m, 0.4, 0.03);
  // Off, or with a bracket narrower than the gap, the lip is not placed.
  o.frontier_options.bracket_max_m = 0.0;
  EXPECT_TRUE(Detect(hf, o).drop_offs.empty());
  o.frontier_options.bracket_max_m = 0.03;
  EXPECT_TRUE(Detect(hf, o).drop_offs.empty());
  // A floor that faded out well before its edge gives a wide bracket: no
  // guessed lip (the floor read to 3.2 m of depth, 3.07 m ahead, the edge at
  // 3.6 m; fewer than no_return_min_rows silent rows before 3.3 m of depth).
  HazardFrame early = RenderHazardScene(s);
  CutFloorBeyond(&early, 3.2, {0.0});
  o.frontier_options.bracket_max_m = 0.3;
  EXPECT_TRUE(Detect(early, o).drop_offs.empty());
}

TEST(DropOffFrontier, SilencePastASideWallAtGrazingIncidenceIsNoLip) {
  // A corridor 1.8 m wide, its floor read to 4.3 m of depth, its right wall
  // lost beyond 2.5 m (the pattern fades at grazing incidence) and nothing
  // else in range: past the wall's base the frontier's columns see no reading
  // where the floor plane (behind the wall) would be within range. The lip
  // line that gives runs along the view.
  HazardScene s;
  s.AddFloor(-1.0, 12.0, 0.0);
  s.boxes.push_back({Eigen::Vector3d(0.9, 0.0, -1.0), Eigen::Vector3d(1.1, 2.5, 12.0)});
  HazardFrame hf = RenderHazardScene(s);
  CutFloorBeyond(&hf, 4.3, {0.0});
  for (int v = 0; v < hf.frame.depth_m.rows; ++v) {
    for (int u = 0; u < hf.frame.depth_m.cols; ++u) {
      float& z = hf.frame.depth_m.at<float>(v, u);
      const cv::Vec3f p = hf.points_in_floor.at<cv::Vec3f>(v, u);
      if (z > 2.5f && std::abs(p[0] - 0.9f) < 1e-3f) z = 0.0f;
    }
  }
  hf.points_in_floor = ComputeFloorPoints(hf.frame.depth_m, hf.rays, FloorFrame(hf.plane), FloorPointsOptions());
  DropOffOptions o = KinectLike();
  ASSERT_GT(o.frontier_options.no_return_min_view_angle_deg, 0.0);
  EXPECT_TRUE(Detect(hf, o).drop_offs.empty());
  // Without the view-angle test the wall's base reads as a lip along the drive.
  o.frontier_options.no_return_min_view_angle_deg = 0.0;
  const DropOffResult r = Detect(hf, o);
  ASSERT_FALSE(r.drop_offs.empty());
  const DropOff& d = r.drop_offs[0];
  EXPECT_NEAR(d.segment.a_in_floor.x(), 0.9, 0.05);
  EXPECT_NEAR(d.segment.b_in_floor.x(), 0.9, 0.05);
}

// Stereo's frontier settings (PresetFor("bumblebee2").hazards, whose
// beyond_shape is on), the frontier alone.
DropOffOptions StereoLike() {
  DropOffOptions o = PresetFor("bumblebee2").hazards.drop_off;
  o.frontier_options.beyond_shape = true;
  o.lines = o.mask = false;
  return o;
}

// Per column: the last floor row (|h| < 1 cm, from the bottom) and the first
// reading above it.
void ForEachFirstReadingBeyond(const HazardFrame& hf, const std::function<void(int u, int v_lip, int v_beyond)>& fn) {
  const cv::Mat& P = hf.points_in_floor;
  for (int u = 0; u < P.cols; ++u) {
    int v_lip = -1;
    for (int v = P.rows - 1; v >= 0; --v) {
      const float h = P.at<cv::Vec3f>(v, u)[1];
      if (std::isnan(h)) continue;
      if (std::abs(h) < 0.01) {
        v_lip = v;
        continue;
      }
      if (v_lip >= 0) fn(u, v_lip, v);
      break;
    }
  }
}

TEST(DropOffFrontier, BeyondShapeToleratesAMixedReadingAtTheLipsDepthEdge) {
  // A 0.4 m drop at 2.0 m, the lower floor level beyond. Stereo's matching
  // window straddles the lip's depth edge: the first reading beyond it is a
  // mix, a quarter of the way from the lip's depth to the lower floor's
  // (nearer and higher than the floor it belongs to). One such reading must
  // not make the level floor beyond look like a descent (a least-squares
  // slope through it does: docs/hazards.md, "Drop-offs: stereo on by default").
  HazardScene s;
  s.AddFloor(-1.0, 2.0, 0.0);
  s.AddFloor(2.0, 9.0, -0.4, 3.0, cv::Vec3b(140, 90, 90));
  HazardFrame hf = RenderHazardScene(s);
  ASSERT_EQ(Detect(hf, StereoLike()).drop_offs.size(), 1u);  // exact depth
  int mixed = 0;
  ForEachFirstReadingBeyond(hf, [&](int u, int v_lip, int v_beyond) {
    const float z_lip = hf.frame.depth_m.at<float>(v_lip, u);
    float& z = hf.frame.depth_m.at<float>(v_beyond, u);
    z = z_lip + 0.25f * (z - z_lip);
    ++mixed;
  });
  ASSERT_GT(mixed, 600);
  hf.points_in_floor = ComputeFloorPoints(hf.frame.depth_m, hf.rays, FloorFrame(hf.plane), FloorPointsOptions());
  const DropOffResult r = Detect(hf, StereoLike());
  ASSERT_EQ(r.drop_offs.size(), 1u);
  EXPECT_NEAR(r.drop_offs[0].distance_m, 2.0, 0.03);
}

TEST(DropOffFrontier, BeyondShapeSkipsTheMatchersSmearOntoTheLowerFloor) {
  // A 0.3 m drop at 2.0 m, the lower floor level beyond. A window matcher
  // straddling the lip blends the two levels over about half its window: the
  // first 5 readings past the lip step from the lip's depth to the lower
  // floor's, a steep descent onto a level floor. The descent test refuses it
  // from the first reading; the stereo preset starts it past the smear.
  HazardScene s;
  s.AddFloor(-1.0, 2.0, 0.0);
  s.AddFloor(2.0, 9.0, -0.3, 3.0, cv::Vec3b(140, 90, 90));
  HazardFrame hf = RenderHazardScene(s);
  int smeared = 0;
  ForEachFirstReadingBeyond(hf, [&](int u, int v_lip, int v_beyond) {
    const float z_lip = hf.frame.depth_m.at<float>(v_lip, u);
    for (int k = 0; k < 5 && v_beyond - k >= 0; ++k) {
      float& z = hf.frame.depth_m.at<float>(v_beyond - k, u);
      if (!(z > 0.0f)) continue;
      z = z_lip + static_cast<float>(k + 1) / 6.0f * (z - z_lip);
      ++smeared;
    }
  });
  ASSERT_GT(smeared, 3000);
  hf.points_in_floor = ComputeFloorPoints(hf.frame.depth_m, hf.rays, FloorFrame(hf.plane), FloorPointsOptions());
  DropOffOptions from_first = StereoLike();
  from_first.frontier_options.beyond_skip_px = 0;
  EXPECT_TRUE(Detect(hf, from_first).drop_offs.empty());
  ASSERT_EQ(StereoLike().frontier_options.beyond_skip_px, 6);
  const DropOffResult r = Detect(hf, StereoLike());
  ASSERT_EQ(r.drop_offs.size(), 1u);
  EXPECT_NEAR(r.drop_offs[0].distance_m, 2.0, 0.03);
}

TEST(DropOffFrontier, BeyondShapeRefusesASurfaceFallingAwayFromTheLip) {
  // Past the lip at 1.5 m the readings lie on a surface starting 0.2 m below
  // the floor and falling away at 20 deg down to 0.8 m below it (what stereo
  // one period off on a ramp's anti-slip dots looks like: readings sinking
  // along the rays; the rays past the lip fall at 31 deg, so they meet it).
  // Below the floor, so a lip without the shape test; none with it.
  HazardScene s;
  s.AddFloor(-1.0, 1.5, 0.0);
  s.AddFloor(1.5, 9.0, -0.8, 3.0, cv::Vec3b(140, 90, 90));
  HazardFrame hf = RenderHazardScene(s);
  const FloorFrame floor(hf.plane);
  const Eigen::Vector3d a = floor.ToFloor(Eigen::Vector3d::Zero());  // the camera in the floor frame
  const double t = std::tan(20.0 * M_PI / 180.0), lip = 1.5;
  int sloped = 0;
  for (int v = 0; v < hf.frame.depth_m.rows; ++v) {
    for (int u = 0; u < hf.frame.depth_m.cols; ++u) {
      float& z = hf.frame.depth_m.at<float>(v, u);
      if (!(z > 0.0f) || hf.points_in_floor.at<cv::Vec3f>(v, u)[2] <= lip) continue;
      // The ray's floor point is a + d b at depth d; on the slope y = -0.2 - t (z - lip).
      const Eigen::Vector3d b = floor.ToFloor(hf.rays.Point(u, v, 1.0)) - a;
      const double d = (-0.2 - t * (a.z() - lip) - a.y()) / (b.y() + t * b.z());
      if (d > 0 && a.y() + d * b.y() >= -0.8) z = static_cast<float>(d), ++sloped;
    }
  }
  ASSERT_GT(sloped, 1000);
  hf.points_in_floor = ComputeFloorPoints(hf.frame.depth_m, hf.rays, floor, FloorPointsOptions());
  DropOffOptions off = StereoLike();
  off.frontier_options.beyond_shape = false;
  ASSERT_EQ(Detect(hf, off).drop_offs.size(), 1u);
  EXPECT_TRUE(Detect(hf, StereoLike()).drop_offs.empty());
}

TEST(DropOffFrontier, StereoDefaultsRunDropOffsAndRequireTheFrontier) {
  const HazardOptions stereo = PresetFor("bumblebee2").hazards;
  EXPECT_TRUE(stereo.drop_offs);
  EXPECT_TRUE(stereo.drop_off.require_frontier);
  EXPECT_TRUE(stereo.drop_off.frontier && stereo.drop_off.frontier_options.beyond_shape);
  EXPECT_FALSE(stereo.drop_off.lines);  // adds only a label once the frontier is required
  // The stereo defaults as they are find a 0.4 m drop and a 0.12 m curb at
  // distances other than the suite's.
  for (const double drop : {0.4, 0.12}) {
    for (const double lip : {1.3, 2.5, 3.6}) {
      HazardScene s;
      s.AddFloor(-1.0, lip, 0.0);
      s.AddFloor(lip, 9.0, -drop, 3.0, cv::Vec3b(140, 90, 90));
      const DropOffResult r = Detect(RenderHazardScene(s), stereo.drop_off);
      ASSERT_EQ(r.drop_offs.size(), 1u) << "drop " << drop << " lip " << lip;
      EXPECT_NEAR(r.drop_offs[0].distance_m, lip, 0.03 + 0.004 * lip * lip) << "drop " << drop << " lip " << lip;
    }
  }
}

core::Frame FrameAt(const HazardScene& s, int index) {
  core::Frame f = RenderHazardScene(s).frame;
  f.index = index;
  f.timestamp_s = index / 30.0;
  f.sensor = "kinect_v1";
  return f;
}

TEST(DropOffFrontier, PipelineKeepsReportingOnTheLastPlaneWhenNoFloorIsInView) {
  PipelineOptions options = PresetFor("kinect_v1");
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
  options.hazards.held_floor_max_s = 0.0;
  Pipeline no_hold(options);
  no_hold.Process(FrameAt(near, 0));
  const Detections d2 = no_hold.Process(FrameAt(edge, 1));
  EXPECT_FALSE(d2.ground_plane.has_value());
  EXPECT_TRUE(d2.drop_offs.empty());
}

// A stereo pair on an untextured floor sees no floor, only the textured
// top of a box 0.3 m high: a horizontal patch 0.4 m wide and 0.5 m deep,
// with the real floor showing past it. The patch is the best plane in view,
// but it is no floor the chair drives on, and the lip at its far edge is no
// drop-off: hazards need a confirmed floor (HazardOptions::confirmed_floor_only).
TEST(DropOffFrontier, APatchNarrowerThanTheChairIsNoFloorToMeasureADropFrom) {
  HazardScene s;
  s.boxes.push_back({Eigen::Vector3d(0.0, -0.3, 1.2), Eigen::Vector3d(0.4, 0.0, 1.7), cv::Vec3b(150, 150, 150)});
  s.AddFloor(-1.0, 9.0, -0.3);
  HazardFrame h = RenderHazardScene(s);
  // The untextured floor returns nothing, except a patch past the box (its
  // shadow ends 1.7 x 1.2 / 0.9 = 2.27 m ahead) that the lip's test needs.
  for (int v = 0; v < h.frame.depth_m.rows; ++v) {
    for (int u = 0; u < h.frame.depth_m.cols; ++u) {
      const cv::Vec3f& p = h.points_in_floor.at<cv::Vec3f>(v, u);
      const bool on_box = p[1] > -0.01f;
      const bool past_box = p[0] >= 0.0f && p[0] <= 0.4f && p[2] >= 2.2f && p[2] <= 2.8f;
      if (!on_box && !past_box) h.frame.depth_m.at<float>(v, u) = 0.0f;
    }
  }
  h.frame.sensor = "kinect_v1";
  PipelineOptions options = PresetFor("kinect_v1");
  options.ego_motion.enabled = false;
  options.hazards.stairs = options.hazards.doors = false;
  options.hazards.confirmed_floor_only = false;
  const Detections unconfirmed = Pipeline(options).Process(h.frame);
  ASSERT_TRUE(unconfirmed.ground_plane.has_value());
  EXPECT_NEAR(unconfirmed.ground_plane->camera_height_m, 0.9, 0.02);  // the box top
  ASSERT_FALSE(unconfirmed.drop_offs.empty());  // what the detector would report on it
  options.hazards.confirmed_floor_only = true;
  const Detections confirmed = Pipeline(options).Process(h.frame);
  ASSERT_TRUE(confirmed.ground_plane.has_value());  // still the plane of the ground mask
  EXPECT_TRUE(confirmed.drop_offs.empty());
}

// A floor confirmed once stays confirmed while the plane is followed from
// frame to frame: at an edge the strip of floor in view can be narrower
// than the chair (an oblique edge, a narrow landing) without the drop-off
// being lost (the strip here spans 0.5 m ahead and 0.5 m across: neither
// well supported nor the chair's width; without the carry-over no drop-off).
TEST(DropOffFrontier, ANarrowStripFollowedFromAConfirmedFloorKeepsItsDropOff) {
  PipelineOptions options = PresetFor("kinect_v1");
  options.ego_motion.enabled = false;
  options.hazards.stairs = options.hazards.doors = false;
  HazardScene wide;
  wide.AddFloor(-1.0, 1.6, 0.0);
  wide.AddFloor(1.6, 9.0, -0.4, 3.0, cv::Vec3b(140, 90, 90));
  HazardScene narrow;  // a 0.6 m wide strip, ending 1.5 m ahead, the lower floor all round
  narrow.AddFloor(-1.0, 1.5, 0.0, 0.3);
  narrow.AddFloor(-1.0, 9.0, -0.4, 3.0, cv::Vec3b(140, 90, 90));
  Pipeline followed(options);
  ASSERT_FALSE(followed.Process(FrameAt(wide, 0)).drop_offs.empty());
  const Detections d1 = followed.Process(FrameAt(narrow, 1));
  ASSERT_TRUE(d1.ground_plane.has_value());
  EXPECT_NEAR(d1.ground_plane->camera_height_m, 0.9, 0.02);
  bool far_edge = false;
  for (const DropOff& d : d1.drop_offs) far_edge = far_edge || std::abs(d.distance_m - 1.5) < 0.1;
  EXPECT_TRUE(far_edge);
}

}  // namespace
}  // namespace wheelsight::detect
