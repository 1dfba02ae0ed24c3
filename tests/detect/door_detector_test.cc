#include "detect/door_detector.h"

#include <gtest/gtest.h>

#include "detect/hazard_stages.h"
#include "tests/detect/hazard_scene.h"

namespace wheelsight::detect {
namespace {

using testing::HazardScene;

// A wall at z = wall_z with an opening [x0, x1], a room behind it to far_z.
HazardScene Doorway(double wall_z, double x0, double x1, double far_z) {
  HazardScene s;
  s.AddFloor(-1.0, 12.0, 0.0);
  const cv::Vec3b wall(210, 210, 215);
  s.boxes.push_back({Eigen::Vector3d(-4, 0, wall_z), Eigen::Vector3d(x0, 2.5, wall_z + 0.12), wall});
  s.boxes.push_back({Eigen::Vector3d(x1, 0, wall_z), Eigen::Vector3d(4, 2.5, wall_z + 0.12), wall});
  s.boxes.push_back({Eigen::Vector3d(-4, 2.0, wall_z), Eigen::Vector3d(4, 2.5, wall_z + 0.12), wall});  // lintel
  s.boxes.push_back({Eigen::Vector3d(-4, 0, far_z), Eigen::Vector3d(4, 2.5, far_z + 0.1), cv::Vec3b(180, 200, 190)});
  return s;
}

DoorResult Detect(const HazardScene& scene, const DoorOptions& options = DoorOptions(),
                  double depth_noise_per_m = 1.425e-3) {
  const testing::HazardFrame hf = testing::RenderHazardScene(scene);
  const FloorFrame floor(hf.plane);
  DoorInput in;
  in.depth_noise_per_m = depth_noise_per_m;
  in.depth_m = hf.frame.depth_m;
  in.points_in_floor = hf.points_in_floor;
  in.rays = &hf.rays;
  in.floor = &floor;
  const DepthDiscontinuityOptions d;
  in.discontinuity_lines = HoughSegments(DepthDiscontinuityMap(hf.frame.depth_m, d), d.hough);
  return DetectDoors(in, options);
}

TEST(DoorDetector, DefaultOptionsAreValid) {
  std::string why;
  EXPECT_TRUE(DoorOptions().Check(&why)) << why;
  DoorOptions bad;
  bad.max_step_m = 0.1;
  EXPECT_FALSE(bad.Check(&why));
}

TEST(DoorDetector, WidthPositionAndPassable) {
  struct Case {
    double x0, x1, wall_z;
    bool passable;
  };
  for (const Case& c : {Case{-0.45, 0.45, 2.5, true}, Case{-0.30, 0.60, 3.0, true}, Case{-0.35, 0.35, 2.2, false}}) {
    const DoorResult r = Detect(Doorway(c.wall_z, c.x0, c.x1, c.wall_z + 1.5));
    std::string jambs;
    for (const auto& j : r.jambs) jambs += " T" + std::to_string(j.type) + "@" + std::to_string(j.edge_xz.x()) + "," + std::to_string(j.edge_xz.y()) + " h" + std::to_string(j.bottom_m) + "-" + std::to_string(j.top_m);
    ASSERT_EQ(r.doors.size(), 1u) << c.x0 << ".." << c.x1 << jambs;
    const Door& d = r.doors[0];
    EXPECT_NEAR(d.width_m, c.x1 - c.x0, 0.02);
    EXPECT_NEAR(d.segment.a_in_floor.x(), c.x0, 0.02);
    EXPECT_NEAR(d.segment.b_in_floor.x(), c.x1, 0.02);
    // The depth edge is the far end of the jamb's visible inner face: within the wall's 0.12 m.
    EXPECT_GE(d.distance_m, c.wall_z - 0.02);
    EXPECT_LE(d.distance_m, c.wall_z + 0.12 + 0.02);
    EXPECT_EQ(d.passable, c.passable);
  }
}

// Where the sensor's depth noise exceeds the wall's inlier band no gap is
// judged: stereo's sigma_z = 4.2e-3 z^2 (0.25 px over f B = 493 px x 0.12 m)
// passes the band (0.04 + 0.01 z) at 4.5 m; the Kinect's 1.425e-3 z^2 not
// before 9 m. (Without the gate, a line through a few noisy columns there
// makes a door: docs/hazards.md, "Doors: stereo near the door", noise gate.)
TEST(DoorDetector, NoGapJudgedWhereTheNoiseExceedsTheWallBand) {
  const double stereo = 0.25 / (492.76 * 0.12);
  EXPECT_EQ(Detect(Doorway(5.2, -0.45, 0.45, 6.7)).doors.size(), 1u);
  EXPECT_TRUE(Detect(Doorway(5.2, -0.45, 0.45, 6.7), DoorOptions(), stereo).doors.empty());
  EXPECT_EQ(Detect(Doorway(3.5, -0.45, 0.45, 5.0), DoorOptions(), stereo).doors.size(), 1u);
}

TEST(DoorDetector, DepthStepOutsideTheSeedRangeIsNoDoor) {
  // Room behind only 0.3 m deep (a niche): below min_step_m.
  EXPECT_TRUE(Detect(Doorway(2.5, -0.45, 0.45, 2.5 + 0.3)).doors.empty());
  // A plain wall: no jambs at all.
  HazardScene wall;
  wall.AddFloor(-1.0, 9.0, 0.0);
  wall.boxes.push_back({Eigen::Vector3d(-4, 0, 2.5), Eigen::Vector3d(4, 2.5, 2.6)});
  EXPECT_TRUE(Detect(wall).doors.empty());
}

TEST(DoorDetector, MergesCloseParallelVerticalLines) {
  DoorOptions o;
  const std::vector<LineSegment2> lines = {
      {cv::Point2f(100, 10), cv::Point2f(101, 200)},
      {cv::Point2f(103, 180), cv::Point2f(104, 400)},   // continues the first, 3 px aside
      {cv::Point2f(300, 10), cv::Point2f(300, 300)},    // another jamb
      {cv::Point2f(10, 100), cv::Point2f(300, 110)}};   // horizontal: ignored
  const std::vector<LineSegment2> merged = MergeVerticalLines(lines, o);
  ASSERT_EQ(merged.size(), 2u);
  double span = 0;
  for (const auto& m : merged) span = std::max(span, static_cast<double>(std::abs(m.b.y - m.a.y)));
  EXPECT_NEAR(span, 390.0, 1.0);
}

// The wall's depth spread fattening_px into the opening on both sides, as a
// block matcher does at a depth edge (the background pixels within about half
// its window take the foreground's disparity).
testing::HazardFrame Fattened(const HazardScene& scene, int fattening_px) {
  testing::HazardFrame hf = testing::RenderHazardScene(scene);
  cv::Mat depth = hf.frame.depth_m.clone();
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 1; u + 1 < depth.cols; ++u) {
      const float z = hf.frame.depth_m.at<float>(v, u);
      for (int step : {-1, 1}) {
        // A nearer pixel within fattening_px along the row, more than 0.3 m nearer.
        for (int k = 1; k <= fattening_px; ++k) {
          const int w = u + step * k;
          if (w < 0 || w >= depth.cols) break;
          const float zw = hf.frame.depth_m.at<float>(v, w);
          if (zw > 0 && zw < z - 0.3f) {
            depth.at<float>(v, u) = std::min(depth.at<float>(v, u), zw);
            break;
          }
        }
      }
    }
  }
  hf.frame.depth_m = depth;
  hf.points_in_floor = ComputeFloorPoints(depth, hf.rays, FloorFrame(hf.plane), FloorPointsOptions());
  return hf;
}

TEST(DoorDetector, EdgeFatteningIsUndone) {
  // A 0.9 m doorway 2.5 m ahead, off-axis: the camera (x = 0) is left of
  // both posts, so the left post is an occluding edge (its reveal faces
  // away) and the right one shows its reveal. The wall fattened by 3 px
  // into the opening (1.4 cm there) moves only the occluding edge.
  const HazardScene scene = Doorway(2.5, 0.25, 1.15, 4.0);
  const testing::HazardFrame hf = Fattened(scene, 3);
  const FloorFrame floor(hf.plane);
  DoorInput in;
  in.depth_m = hf.frame.depth_m;
  in.points_in_floor = hf.points_in_floor;
  in.rays = &hf.rays;
  in.floor = &floor;
  DoorOptions options;
  const DoorResult plain = DetectDoors(in, options);
  options.edge_fattening_px = 3.0;
  const DoorResult corrected = DetectDoors(in, options);
  ASSERT_EQ(plain.doors.size(), 1u);
  ASSERT_EQ(corrected.doors.size(), 1u);
  EXPECT_GT(plain.doors[0].segment.a_in_floor.x(), 0.25 + 0.01);
  EXPECT_NEAR(corrected.doors[0].segment.a_in_floor.x(), 0.25, 0.006);
  EXPECT_NEAR(plain.doors[0].segment.b_in_floor.x(), 1.15, 0.01);
  EXPECT_NEAR(corrected.doors[0].segment.b_in_floor.x(), 1.15, 0.01);
  EXPECT_NEAR(corrected.doors[0].width_m, 0.90, 0.012);
}

TEST(DoorDetector, EdgesAreTheWallsEndsNotTheRevealOrALeaf) {
  // Near a doorway (1.3 m) both reveals are in view, and an open leaf stands
  // in the opening at right angles to the wall, hinged on the left post on
  // the room side, 4 cm thick: the edges are still the posts.
  HazardScene scene = Doorway(1.3, -0.45, 0.45, 1.3 + 1.9);
  scene.boxes.push_back({Eigen::Vector3d(-0.45, 0.0, 1.42), Eigen::Vector3d(-0.41, 2.0, 2.32), cv::Vec3b(90, 60, 40)});
  const DoorResult r = Detect(scene);
  ASSERT_EQ(r.doors.size(), 1u);
  EXPECT_NEAR(r.doors[0].width_m, 0.90, 0.02);
  EXPECT_NEAR(r.doors[0].segment.a_in_floor.x(), -0.45, 0.015);
  EXPECT_NEAR(r.doors[0].segment.b_in_floor.x(), 0.45, 0.015);
}

// A doorway onto a room beyond the sensor's range: nothing answers through
// the opening and the floor in front ends at the wall. Silence is an opening
// only where no return means "far" (the Kinect's depth model); for a passive
// stereo matcher it means "no texture" and proves nothing.
TEST(DoorDetector, SilenceThroughAGapIsAnOpeningWhereNoReturnMeansFar) {
  HazardScene scene = Doorway(2.8, -0.45, 0.45, 1000.0);
  scene.boxes.erase(scene.boxes.begin());  // the floor: only up to the wall
  scene.boxes.pop_back();                  // no room behind
  scene.AddFloor(-1.0, 2.8 + 0.12, 0.0);
  EXPECT_TRUE(Detect(scene).doors.empty());
  DoorOptions active;
  active.no_return_opening = true;
  const DoorResult r = Detect(scene, active);
  ASSERT_EQ(r.doors.size(), 1u);
  EXPECT_NEAR(r.doors[0].width_m, 0.90, 0.02);
}

// Stairs down (or a drop) set in a wall opening: through the gap the camera
// sees a lower level. That is the drop-off and stairs detectors' hazard, not
// an open door onto a room.
TEST(DoorDetector, AnOpeningOntoALowerLevelIsNoDoor) {
  HazardScene scene;
  scene.AddFloor(-1.0, 2.62, 0.0);
  const cv::Vec3b wall(210, 210, 215);
  scene.boxes.push_back({Eigen::Vector3d(-4, 0, 2.5), Eigen::Vector3d(-0.6, 2.5, 2.62), wall});
  scene.boxes.push_back({Eigen::Vector3d(0.6, 0, 2.5), Eigen::Vector3d(4, 2.5, 2.62), wall});
  scene.boxes.push_back({Eigen::Vector3d(-4, 2.0, 2.5), Eigen::Vector3d(4, 2.5, 2.62), wall});
  scene.AddFloor(2.62, 6.0, -0.7);  // the lower hall, 0.7 m down
  scene.boxes.push_back({Eigen::Vector3d(-4, -0.7, 4.6), Eigen::Vector3d(4, 2.5, 4.7), cv::Vec3b(180, 200, 190)});
  EXPECT_TRUE(Detect(scene).doors.empty());
  DoorOptions any_level;
  any_level.max_down_fraction = 1.0;
  EXPECT_EQ(Detect(scene, any_level).doors.size(), 1u);
}

// Stairs up rising from a wall opening, their first riser flush with the
// wall: through the gap the camera sees treads going up, and no floor
// going on. The stairs detector's hazard, not an open door; the same
// opening onto a room is one.
TEST(DoorDetector, AnOpeningStairsRiseFromIsNoDoor) {
  auto stairwell = [](bool stairs) {
    HazardScene scene = Doorway(2.5, -0.5, 0.5, 8.0);
    if (stairs) {
      for (int k = 0; k < 10; ++k) {
        scene.boxes.push_back({Eigen::Vector3d(-0.5, 0.0, 2.5 + 0.28 * k), Eigen::Vector3d(0.5, 0.17 * (k + 1), 8.0),
                               cv::Vec3b(120, 140, 160)});
      }
    }
    return scene;
  };
  EXPECT_EQ(Detect(stairwell(false)).doors.size(), 1u);
  EXPECT_TRUE(Detect(stairwell(true)).doors.empty());
  DoorOptions any_level;
  any_level.max_up_fraction = 1.0;
  EXPECT_EQ(Detect(stairwell(true), any_level).doors.size(), 1u) << "the opening itself is found";
  DoorOptions bad;
  bad.step_min_height_m = bad.band_min_height_m;
  std::string why;
  EXPECT_FALSE(bad.Check(&why));
}

// Chair backs and table legs standing in a row in front of a room's back
// wall: thin uprights on one line, the wall seen between them. A line fit
// takes the row for a wall with door-wide gaps; a wall beside a doorway
// runs on from its post, an upright ends within centimetres.
TEST(DoorDetector, UprightsInARowAreNoWall) {
  HazardScene row;
  row.AddFloor(-1.0, 12.0, 0.0);
  row.boxes.push_back({Eigen::Vector3d(-4, 0, 3.5), Eigen::Vector3d(4, 2.5, 3.6), cv::Vec3b(210, 210, 215)});
  for (double x : {-1.8, -0.9, 0.0, 0.9, 1.8}) {
    row.boxes.push_back({Eigen::Vector3d(x - 0.03, 0, 2.6), Eigen::Vector3d(x + 0.03, 1.0, 2.66), cv::Vec3b(90, 90, 95)});
  }
  DoorOptions unchecked;
  unchecked.min_post_wall_m = 0.0;
  EXPECT_FALSE(Detect(row, unchecked).doors.empty()) << "the row passes as a wall with doorways";
  DoorOptions checked;
  checked.min_post_wall_m = 0.15;
  EXPECT_TRUE(Detect(row, checked).doors.empty());
  // A doorway in a wall is still found, its posts 0.2 m from the wall's ends.
  HazardScene door = Doorway(2.6, -0.45, 0.45, 2.6 + 2.0);
  EXPECT_EQ(Detect(door, checked).doors.size(), 1u);
  HazardScene stubs;
  stubs.AddFloor(-1.0, 12.0, 0.0);
  stubs.boxes.push_back({Eigen::Vector3d(-0.65, 0, 2.6), Eigen::Vector3d(-0.45, 2.5, 2.72), cv::Vec3b(210, 210, 215)});
  stubs.boxes.push_back({Eigen::Vector3d(0.45, 0, 2.6), Eigen::Vector3d(0.65, 2.5, 2.72), cv::Vec3b(210, 210, 215)});
  stubs.boxes.push_back({Eigen::Vector3d(-4, 0, 4.6), Eigen::Vector3d(4, 2.5, 4.7), cv::Vec3b(180, 200, 190)});
  // (Their outer ends, open to the far wall, are partial doors.)
  int whole = 0;
  for (const Door& d : Detect(stubs, checked).doors) {
    if (d.partial) continue;
    ++whole;
    EXPECT_NEAR(d.width_m, 0.90, 0.03);
  }
  EXPECT_EQ(whole, 1) << "wall stubs 0.2 m long beside the doorway";
  DoorOptions bad;
  bad.min_post_wall_m = -0.1;
  std::string why;
  EXPECT_FALSE(bad.Check(&why));
}

// Pitched down 35 deg, a doorway towards the image's side: its posts lean
// across image columns, and the columns beside a post's foot look through
// the opening higher up. Columns of one floor-frame bearing keep each post
// in one column: the width and the posts stay exact.
TEST(DoorDetector, PostsThatLeanInThePitchedImageKeepTheirWidth) {
  HazardScene scene = Doorway(1.9, 0.35, 1.25, 1.9 + 2.0);
  scene.pitch_deg = -35.0;
  scene.camera_height_m = 1.2;
  const DoorResult r = Detect(scene);
  ASSERT_EQ(r.doors.size(), 1u);
  EXPECT_NEAR(r.doors[0].width_m, 0.90, 0.02);
  EXPECT_NEAR(r.doors[0].segment.a_in_floor.x(), 0.35, 0.015);
  EXPECT_NEAR(r.doors[0].segment.b_in_floor.x(), 1.25, 0.015);
}

// A post hidden behind something nearer: the wall reappears from behind the
// occluder, not at the post, so the width is unknown and no door is
// reported (rather than one too wide).
TEST(DoorDetector, AHiddenPostGivesNoDoor) {
  HazardScene scene = Doorway(2.6, -0.45, 0.45, 2.6 + 2.0);
  EXPECT_EQ(Detect(scene).doors.size(), 1u);
  // A 0.3 m column 1.3 m ahead covering the right post's bearing.
  scene.boxes.push_back({Eigen::Vector3d(0.10, 0.0, 1.3), Eigen::Vector3d(0.30, 2.2, 1.5), cv::Vec3b(60, 90, 120)});
  EXPECT_TRUE(Detect(scene).doors.empty());
}

// Close to a doorway towards the side, its right post is out of the image:
// a partial door from the seen post to the image's edge, its width the
// width seen (a lower bound); with partial doors off, nothing.
TEST(DoorDetector, APostOutOfTheImageGivesAPartialDoor) {
  const HazardScene scene = Doorway(2.0, 0.55, 1.75, 2.0 + 2.0);
  const DoorResult r = Detect(scene);
  ASSERT_EQ(r.doors.size(), 1u);
  const Door& d = r.doors[0];
  EXPECT_TRUE(d.partial);
  EXPECT_NEAR(d.segment.a_in_floor.x(), 0.55, 0.015);
  EXPECT_GE(d.width_m, 0.35);
  EXPECT_LT(d.width_m, 1.20);
  EXPECT_NEAR(d.distance_m, HorizontalDistanceToSegment(d.segment), 1e-12);
  DoorOptions whole_only;
  whole_only.partial = false;
  EXPECT_TRUE(Detect(scene, whole_only).doors.empty());
  // The whole doorway in view: one whole door, no partial pieces.
  const DoorResult whole = Detect(Doorway(2.6, -0.45, 0.45, 2.6 + 2.0));
  ASSERT_EQ(whole.doors.size(), 1u);
  EXPECT_FALSE(whole.doors[0].partial);
}

TEST(DoorOnHazard, ADoorWhoseThresholdIsAHazardsEdgeIsDropped) {
  auto door = [](double x0, double z0, double x1, double z1) {
    Door d;
    d.segment.a_in_floor = Eigen::Vector3d(x0, 0, z0);
    d.segment.b_in_floor = Eigen::Vector3d(x1, 0, z1);
    return d;
  };
  auto edge = [](double x0, double z0, double x1, double z1) {
    Segment3 e;
    e.a_in_floor = Eigen::Vector3d(x0, 0, z0);
    e.b_in_floor = Eigen::Vector3d(x1, 0, z1);
    return e;
  };
  // A stairwell's first edge 0.2 m past a 0.9 m opening at 3 m, a wall's
  // drop-off 2 m to the side, and one across the opening's line.
  const std::vector<Segment3> edges = {edge(-1.0, 3.2, 1.0, 3.2), edge(2.0, 3.0, 4.0, 3.0),
                                       edge(-0.2, 2.0, -0.2, 4.0)};
  std::vector<Door> doors = {door(-0.45, 3.0, 0.45, 3.0),   // on the stairwell's edge: dropped
                             door(-0.45, 3.0, 0.45, 3.35),  // 21 deg off parallel: kept
                             door(-3.5, 3.0, -2.6, 3.0),    // beside the edges: kept
                             door(-0.45, 2.6, 0.45, 2.6)};  // 0.6 m before the edge: kept
  DropDoorsOnHazardEdges(edges, 0.30, &doors);
  ASSERT_EQ(doors.size(), 3u);
  EXPECT_DOUBLE_EQ(doors[0].segment.b_in_floor.z(), 3.35);
  EXPECT_DOUBLE_EQ(doors[1].segment.a_in_floor.x(), -3.5);
  EXPECT_DOUBLE_EQ(doors[2].segment.a_in_floor.z(), 2.6);
  // Within 0.7 m the door before the edge goes too.
  DropDoorsOnHazardEdges(edges, 0.70, &doors);
  EXPECT_EQ(doors.size(), 2u);
  // No edges: nothing dropped.
  DropDoorsOnHazardEdges({}, 0.70, &doors);
  EXPECT_EQ(doors.size(), 2u);
}

}  // namespace
}  // namespace wheelsight::detect
