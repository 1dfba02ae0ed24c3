// The door memory (detect/door_memory.h): a door measured with both posts in
// view stays reported while one post lies where the sensor measures nothing
// (stereo's no-disparity band, the image's edge), only while the rest of the
// door is still seen where the motion puts it.
#include "detect/door_memory.h"

#include <gtest/gtest.h>

#include "core/depth_model.h"
#include "detect/door_detector.h"
#include "tests/detect/hazard_scene.h"

namespace wheelsight::detect {
namespace {

using testing::HazardScene;

// A 0.12 m wall at z = wall_z, with an opening [x0, x1] (open) or none, a room behind to wall_z + 1.9.
HazardScene Doorway(double wall_z, double x0, double x1, bool open) {
  HazardScene s;
  s.AddFloor(-1.0, 12.0, 0.0);
  const cv::Vec3b wall(210, 210, 215);
  if (open) {
    s.boxes.push_back({Eigen::Vector3d(-4, 0, wall_z), Eigen::Vector3d(x0, 2.5, wall_z + 0.12), wall});
    s.boxes.push_back({Eigen::Vector3d(x1, 0, wall_z), Eigen::Vector3d(4, 2.5, wall_z + 0.12), wall});
    s.boxes.push_back({Eigen::Vector3d(-4, 2.0, wall_z), Eigen::Vector3d(4, 2.5, wall_z + 0.12), wall});
  } else {
    s.boxes.push_back({Eigen::Vector3d(-4, 0, wall_z), Eigen::Vector3d(4, 2.5, wall_z + 0.12), wall});
  }
  s.boxes.push_back({Eigen::Vector3d(-4, 0, wall_z + 1.9), Eigen::Vector3d(4, 2.5, wall_z + 2.0), cv::Vec3b(180, 200, 190)});
  return s;
}

struct View {
  testing::HazardFrame hf;
  FloorFrame floor;
};

// Rendered, with no readings in the image columns u < blank_left_px (a
// stereo matcher's band with no disparity range).
View Render(const HazardScene& scene, int blank_left_px) {
  testing::HazardFrame hf = testing::RenderHazardScene(scene);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < hf.frame.depth_m.rows; ++v) {
    for (int u = 0; u < blank_left_px; ++u) {
      hf.frame.depth_m.at<float>(v, u) = 0.0f;
      hf.points_in_floor.at<cv::Vec3f>(v, u) = cv::Vec3f(nan, nan, nan);
    }
  }
  const FloorFrame floor(hf.plane);
  return {std::move(hf), floor};
}

// This frame's doors; `partial`: also those with one post out of the field
// (off by default here: the memory's own tests are about whole doors).
std::vector<Door> Measure(const View& view, bool partial = false) {
  DoorInput in;
  in.depth_m = view.hf.frame.depth_m;
  in.points_in_floor = view.hf.points_in_floor;
  in.rays = &view.hf.rays;
  in.floor = &view.floor;
  DoorOptions options;
  options.partial = partial;
  return DetectDoors(in, options).doors;
}

std::vector<Door> Remember(DoorMemory* memory, const View& view, int64_t index,
                           std::optional<core::Rigid3d> prev_cam_from_cam = core::Rigid3d::Identity(),
                           bool partial = false) {
  DoorMemoryInput in;
  in.measured = Measure(view, partial);
  in.floor = &view.floor;
  in.rays = &view.hf.rays;
  in.depth_m = view.hf.frame.depth_m;
  in.prev_cam_from_cam = prev_cam_from_cam;
  in.frame_index = index;
  return memory->Process(in, DoorMemoryOptions());
}

// The left 215 px hold the whole wall left of a 0.9 m doorway 2 m ahead (its
// left post projects near u = 202).
constexpr int kBand = 215;

TEST(DoorMemory, HoldsADoorWhosePostLeftTheMeasuredField) {
  const View full = Render(Doorway(2.0, -0.45, 0.45, true), 0);
  const View band = Render(Doorway(2.0, -0.45, 0.45, true), kBand);
  ASSERT_EQ(Measure(full).size(), 1u);
  EXPECT_TRUE(Measure(band).empty()) << "the per-frame detector needs the wall on both sides";
  DoorMemory memory;
  ASSERT_EQ(Remember(&memory, full, 0).size(), 1u);
  const std::vector<Door> held = Remember(&memory, band, 1);
  ASSERT_EQ(held.size(), 1u);
  EXPECT_NEAR(held[0].width_m, 0.90, 0.03);
  EXPECT_NEAR(held[0].segment.a_in_floor.x(), -0.45, 0.03);
  EXPECT_NEAR(held[0].segment.b_in_floor.x(), 0.45, 0.03);
  EXPECT_NEAR(held[0].distance_m, 2.0, 0.05);
}

TEST(DoorMemory, MovesTheDoorWithTheEgoMotion) {
  // The camera drives 0.3 m ahead between the frames: the doorway 2.0 m, then 1.7 m ahead.
  const View full = Render(Doorway(2.0, -0.45, 0.45, true), 0);
  const View band = Render(Doorway(1.7, -0.45, 0.45, true), 260);
  ASSERT_TRUE(Measure(band).empty());
  core::Rigid3d prev_cam_from_cam = core::Rigid3d::Identity();
  prev_cam_from_cam.translation() = 0.3 * full.floor.ahead_in_cam();
  DoorMemory memory;
  ASSERT_EQ(Remember(&memory, full, 0).size(), 1u);
  const std::vector<Door> held = Remember(&memory, band, 1, prev_cam_from_cam);
  ASSERT_EQ(held.size(), 1u);
  EXPECT_NEAR(held[0].distance_m, 1.7, 0.05);
  EXPECT_NEAR(held[0].width_m, 0.90, 0.03);
}

TEST(DoorMemory, ForgetsWhatTheFrameContradictsOrCannotPlace) {
  const View full = Render(Doorway(2.0, -0.45, 0.45, true), 0);
  {
    // The opening is shut now (a closed door where it was): not held.
    DoorMemory memory;
    Remember(&memory, full, 0);
    EXPECT_TRUE(Remember(&memory, Render(Doorway(2.0, -0.45, 0.45, false), kBand), 1).empty());
  }
  {
    // Both posts in view and no door measured: the detector saw it all.
    DoorMemory memory;
    Remember(&memory, full, 0);
    EXPECT_TRUE(Remember(&memory, Render(Doorway(2.0, -0.45, 0.45, false), 0), 1).empty());
  }
  {
    // No ego-motion: the door cannot be placed in this frame.
    DoorMemory memory;
    Remember(&memory, full, 0);
    EXPECT_TRUE(Remember(&memory, Render(Doorway(2.0, -0.45, 0.45, true), kBand), 1, std::nullopt).empty());
  }
  {
    // Older than max_age_s: 2 s at the input's 30 Hz, 60 frames.
    DoorMemory memory;
    Remember(&memory, full, 0);
    const View band = Render(Doorway(2.0, -0.45, 0.45, true), kBand);
    const int max_age = core::FramesIn(DoorMemoryOptions().max_age_s, DoorMemoryInput().frame_rate_hz);
    EXPECT_EQ(max_age, 60);
    for (int i = 1; i <= max_age; ++i) ASSERT_EQ(Remember(&memory, band, i).size(), 1u) << i;
    EXPECT_TRUE(Remember(&memory, band, max_age + 1).empty());
  }
}

TEST(DoorMemory, OptionsAreChecked) {
  std::string why;
  EXPECT_TRUE(DoorMemoryOptions().Check(&why)) << why;
  DoorMemoryOptions bad;
  bad.min_open_fraction = 1.5;
  EXPECT_FALSE(bad.Check(&why));
  DoorOptions door;
  door.memory.max_age_s = -1.0;
  EXPECT_FALSE(door.Check(&why));
}

// A partial door (one post out of the field) that is part of a held whole
// door yields to it (the whole width is kept); a partial door alone is
// reported but never held.
TEST(DoorMemory, PartialDoorsYieldToAHeldWholeDoorAndAreNotHeld) {
  const View full = Render(Doorway(2.0, -0.45, 0.45, true), 0);
  const View band = Render(Doorway(2.0, -0.45, 0.45, true), kBand);
  const std::vector<Door> piece = Measure(band, true);
  ASSERT_EQ(piece.size(), 1u);
  ASSERT_TRUE(piece[0].partial);
  {
    DoorMemory memory;
    ASSERT_EQ(Remember(&memory, full, 0).size(), 1u);
    const std::vector<Door> out = Remember(&memory, band, 1, core::Rigid3d::Identity(), true);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_FALSE(out[0].partial);
    EXPECT_NEAR(out[0].width_m, 0.90, 0.03);
  }
  {
    DoorMemory memory;
    const std::vector<Door> first = Remember(&memory, band, 0, core::Rigid3d::Identity(), true);
    ASSERT_EQ(first.size(), 1u);
    EXPECT_TRUE(first[0].partial);
    EXPECT_TRUE(Remember(&memory, band, 1).empty()) << "a partial door is not held";
  }
}

}  // namespace
}  // namespace wheelsight::detect
