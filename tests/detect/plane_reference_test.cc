// The ground plane's reference (the floor under the chair, fixed by the
// mount) across a frame sequence, and the stereo edge-fattening test.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <random>

#include "detect/ground_classifier.h"
#include "detect/ground_plane.h"
#include "detect/pipeline.h"
#include "tests/detect/synthetic_scene.h"
#include "tests/detect/preset_for.h"

namespace wheelsight::detect {
namespace {

using testing::RenderSynthetic;
using testing::SyntheticBox;
using testing::SyntheticScene;

// The chair stands on a raised floor (a box, top at curb_m above y = 0) that
// ends edge_z_m ahead; beyond it the lower floor (y = 0). Camera 0.90 m above
// the raised floor, pitched down 20 deg, Kinect-like noise.
core::Frame CurbFrame(double edge_z_m, double curb_m, uint64_t seed, int64_t index) {
  SyntheticScene s;
  s.camera_height_m = 0.90 + curb_m;
  s.pitch_deg = -20.0;
  s.roll_deg = 0.0;
  s.side_wall_m = 1.2;
  s.wall_ahead_m = 7.0;
  s.noise_per_m = 1.425e-3;
  s.seed = seed;
  s.boxes.push_back({Eigen::Vector3d(-1.2, 0.0, -1.0), Eigen::Vector3d(1.2, curb_m, edge_z_m)});
  core::Frame frame = RenderSynthetic(s).frame;
  frame.index = index;
  frame.timestamp_s = index / 30.0;
  frame.gravity_in_cam = -UpInCamFromPitchRoll(-20.0, 0.0);
  return frame;
}

// The chair drives up to a 12 cm curb and stops with the edge just in view:
// the lower floor fills the view while only a strip of the floor it stands on
// remains. Every plane reported must be the upper floor (0.90 m, -20 deg),
// never the lower one (1.02 m) or a plane tilted between them.
TEST(PlaneReference, CurbApproachKeepsTheFloorUnderTheChair) {
  Pipeline pipeline(PresetFor("kinect_v1"));
  int planes = 0, frames = 0;
  int64_t index = 0;
  for (double edge = 3.5; edge >= 1.10; edge -= 0.15) {
    const core::Frame frame = CurbFrame(edge, 0.12, 100 + index, index);
    const Detections d = pipeline.Process(frame);
    ++frames;
    ++index;
    if (edge > 1.6) ASSERT_TRUE(d.ground_plane) << "edge " << edge << ": " << pipeline.last().ground_plane.failure;
    if (!d.ground_plane) continue;
    ++planes;
    EXPECT_NEAR(d.ground_plane->camera_height_m, 0.90, 0.02) << "edge at " << edge << " m";
    EXPECT_NEAR(d.ground_plane->pitch_deg, -20.0, 1.0) << "edge at " << edge << " m";
    EXPECT_NEAR(d.ground_plane->roll_deg, 0.0, 1.0) << "edge at " << edge << " m";
  }
  EXPECT_GE(planes, frames / 2);
  // Held at the edge: the same frame again and again must not drift.
  for (int k = 0; k < 20; ++k) {
    const Detections d = pipeline.Process(CurbFrame(1.10, 0.12, 500 + k, index++));
    if (!d.ground_plane) continue;
    EXPECT_NEAR(d.ground_plane->camera_height_m, 0.90, 0.02) << "held frame " << k;
    EXPECT_NEAR(d.ground_plane->pitch_deg, -20.0, 1.0) << "held frame " << k;
  }
}

// Without the reference (a fresh pipeline) the lower floor is the largest
// plane of the edge frame; the reference is what keeps the upper one.
TEST(PlaneReference, FreshPipelineAtTheEdgeTakesTheLargestPlane) {
  Pipeline pipeline(PresetFor("kinect_v1"));
  const Detections d = pipeline.Process(CurbFrame(1.15, 0.12, 7, 0));
  ASSERT_TRUE(d.ground_plane);
  EXPECT_NEAR(d.ground_plane->camera_height_m, 1.02, 0.02);
}

TEST(PlaneReference, UpdateFollowsWellSupportedPlanesSlowlyAndOnlyNearby) {
  GroundPlaneOptions options;
  std::optional<double> height;
  std::optional<Eigen::Vector3d> normal;
  GroundPlaneResult r;
  r.plane = GroundPlane();
  r.plane->normal_in_cam = UpInCamFromPitchRoll(-20.0, 0.0);
  r.plane->offset_m = r.plane->camera_height_m = 0.90;
  r.forward_extent_m = 0.5;  // weak: sets the height only
  EXPECT_FALSE(UpdatePlaneReference(r, options, &height, &normal));
  ASSERT_TRUE(height);
  EXPECT_FALSE(normal);
  r.forward_extent_m = 1.5;
  EXPECT_TRUE(UpdatePlaneReference(r, options, &height, &normal));
  ASSERT_TRUE(normal);
  EXPECT_NEAR(*height, 0.90, 1e-12);
  // A plane 5 mm higher moves it by the update rate.
  r.plane->offset_m = r.plane->camera_height_m = 0.905;
  EXPECT_TRUE(UpdatePlaneReference(r, options, &height, &normal));
  EXPECT_NEAR(*height, 0.90 + options.reference_update_rate * 0.005, 1e-12);
  // A plane 3 cm off (a bridging plane) does not move it at all.
  r.plane->offset_m = r.plane->camera_height_m = 0.87;
  EXPECT_FALSE(UpdatePlaneReference(r, options, &height, &normal));
  EXPECT_NEAR(*height, 0.90 + options.reference_update_rate * 0.005, 1e-12);
}

// Stereo edge fattening: a flat (untextured) band next to unmeasured pixels is
// rejected; the same flat band far from holes and textured pixels next to
// holes are kept.
TEST(GroundClassifierEdge, UntexturedPixelsNextToHolesAreRejected) {
  const int w = 120, h = 60;
  cv::Mat grey(h, w, CV_8U, cv::Scalar(128));
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> level(60, 200);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < 60; ++u) grey.at<uint8_t>(v, u) = static_cast<uint8_t>(level(rng));  // textured left half
  }
  cv::Mat measured(h, w, CV_8U, cv::Scalar(255));
  measured.colRange(100, 120).setTo(0);  // unmeasured wall on the right
  measured.rowRange(0, 5).colRange(0, 60).setTo(0);  // a hole in the textured half
  GroundClassifierOptions options;
  const cv::Mat reject = UntexturedEdgeMask(grey, measured, options);
  // Flat pixels within 6 px of the unmeasured columns (94..99) are rejected.
  for (int u = 94; u < 100; ++u) EXPECT_EQ(reject.at<uint8_t>(30, u), 255) << u;
  // Flat pixels farther away (62..92) are kept.
  for (int u = 64; u < 93; ++u) EXPECT_EQ(reject.at<uint8_t>(30, u), 0) << u;
  // Textured pixels next to the hole are kept.
  for (int u = 2; u < 57; ++u) EXPECT_EQ(reject.at<uint8_t>(6, u), 0) << u;
  EXPECT_EQ(cv::countNonZero(reject.rowRange(10, 50).colRange(94, 100)), 40 * 6);

  // Through ClassifyGround: a flat floor plane, the test drops exactly the band.
  GroundClassifierInput in;
  in.depth_m = cv::Mat(h, w, CV_32F, cv::Scalar(2.0f));
  in.points_in_floor = cv::Mat(h, w, CV_32FC3, cv::Scalar(0.0f, 0.0f, 2.0f));
  in.plane.camera_height_m = in.plane.offset_m = 0.9;
  in.grey = grey;
  in.measured = measured;
  options.morphology = false;
  options.slope_test = false;
  GroundClassifierResult off = ClassifyGround(in, options);
  EXPECT_EQ(cv::countNonZero(off.mask), w * h);
  options.untextured_edge_test = true;
  GroundClassifierResult on = ClassifyGround(in, options);
  EXPECT_EQ(on.untextured_edge_removed, cv::countNonZero(reject));
  EXPECT_EQ(cv::countNonZero(on.mask), w * h - cv::countNonZero(reject));
  std::string why;
  GroundClassifierOptions bad;
  bad.texture_window_px = 4;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("texture_window_px"), std::string::npos);
}


// A floor of sparse texture (coarse flecks): the matcher reads the floor only
// around its flecks, and the untextured rims of those islands border holes
// the floor encloses. Those holes do not count; a blank wall's hole, which
// reaches the top of the image, still does, and so does a hole whose border
// is mostly not ground. The matcher's invalid band at the left is no hole.
TEST(GroundClassifierEdge, HolesTheFloorEnclosesDoNotCount) {
  const int w = 160, h = 100;
  cv::Mat grey(h, w, CV_8U, cv::Scalar(128));  // untextured everywhere
  cv::Mat measured(h, w, CV_8U, cv::Scalar(255));
  measured.colRange(0, 20).setTo(0);                                // invalid band, every row
  measured(cv::Rect(20, 60, 30, 20)).setTo(0);                      // floor hole touching the band
  measured(cv::Rect(80, 50, 20, 20)).setTo(0);                      // floor hole in the middle
  measured(cv::Rect(120, 0, 20, 40)).setTo(0);                      // blank wall: reaches the top
  measured(cv::Rect(60, 85, 20, 15)).setTo(0);                      // floor hole at the bottom edge
  cv::Mat ground = measured.clone();                                // every measured pixel a candidate
  ground(cv::Rect(30, 10, 60, 30)).setTo(0);                        // a non-ground block (an object) ...
  measured(cv::Rect(45, 20, 30, 10)).setTo(0);                      // ... with a hole inside it
  GroundClassifierOptions options;

  const cv::Mat enclosed = EnclosedFloorHoles(measured, ground, options.floor_hole_ground_fraction);
  EXPECT_EQ(enclosed.at<uint8_t>(70, 30), 255);  // beside the band
  EXPECT_EQ(enclosed.at<uint8_t>(60, 90), 255);  // middle
  EXPECT_EQ(enclosed.at<uint8_t>(95, 70), 255);  // bottom edge
  EXPECT_EQ(enclosed.at<uint8_t>(20, 130), 0);   // the wall
  EXPECT_EQ(enclosed.at<uint8_t>(25, 60), 0);    // inside the object
  EXPECT_EQ(cv::countNonZero(enclosed.colRange(0, 20)), 0);  // the band is no hole

  const cv::Mat reject = UntexturedEdgeMask(grey, measured, options, ground);
  const cv::Mat every_hole = UntexturedEdgeMask(grey, measured, options);
  // Rims of the floor's own holes are kept with the ground, dropped without it.
  EXPECT_EQ(reject.at<uint8_t>(60, 78), 0);
  EXPECT_EQ(every_hole.at<uint8_t>(60, 78), 255);
  EXPECT_EQ(reject.at<uint8_t>(70, 52), 0);
  // The wall base and the object's rim are still rejected.
  EXPECT_EQ(reject.at<uint8_t>(42, 130), 255);
  EXPECT_EQ(reject.at<uint8_t>(32, 60), 255);
  // A fraction of 0 restores the test without the exemption.
  options.floor_hole_ground_fraction = 0.0;
  EXPECT_EQ(cv::countNonZero(UntexturedEdgeMask(grey, measured, options, ground) != every_hole), 0);
  // A fraction above 1 is refused with its name.
  std::string why;
  options.floor_hole_ground_fraction = 1.5;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("floor_hole_ground_fraction"), std::string::npos);
}

}  // namespace
}  // namespace wheelsight::detect
