// The hazard memory (detect/hazard_memory.h): a drop-off or stairs up
// measured in an earlier frame stays reported, moved by the ego-motion,
// only while this frame's depth still shows it: the floor before its edge
// measured, the rays beyond a lip going past it, a riser's face where it
// stood; never when the floor is seen to go on, when the edge is out of
// view, without the motion, or past its age.
#include "detect/hazard_memory.h"

#include <gtest/gtest.h>

#include "core/depth_model.h"
#include "detect/hazard_stages.h"
#include "tests/detect/hazard_scene.h"

namespace wheelsight::detect {
namespace {

using testing::HazardScene;

// The floor up to edge_z; beyond it the lower floor drop_m down (none: nothing at all).
HazardScene DropScene(double edge_z, double drop_m, bool lower_floor = true) {
  HazardScene s;
  s.AddFloor(-1.0, edge_z, 0.0);
  if (lower_floor) s.AddFloor(edge_z, 14.0, -drop_m);
  return s;
}

HazardScene FlatFloor() {
  HazardScene s;
  s.AddFloor(-1.0, 14.0, 0.0);
  return s;
}

// Stairs up whose first riser stands at riser_z: 6 steps of 0.16 / 0.30 m, 2 m wide.
HazardScene Stairs(double riser_z) {
  HazardScene s;
  s.AddFloor(-1.0, 14.0, 0.0);
  for (int k = 0; k < 6; ++k) {
    s.boxes.push_back({Eigen::Vector3d(-1.0, 0.0, riser_z + 0.30 * k), Eigen::Vector3d(1.0, 0.16 * (k + 1), 14.0),
                       cv::Vec3b(120, 140, 160)});
  }
  return s;
}

struct View {
  testing::HazardFrame hf;
  FloorFrame floor;
};

View Render(const HazardScene& scene) {
  testing::HazardFrame hf = testing::RenderHazardScene(scene);
  const FloorFrame floor(hf.plane);
  return {std::move(hf), floor};
}

Segment3 Edge(double z, double x0 = -0.6, double x1 = 0.6) {
  Segment3 s;
  s.a_in_floor = Eigen::Vector3d(x0, 0.0, z);
  s.b_in_floor = Eigen::Vector3d(x1, 0.0, z);
  return s;
}

DropOff MeasuredDropOff(double z) {
  DropOff d;
  d.segment = Edge(z);
  d.distance_m = z;
  d.drop_height_m = 0.5;
  d.source = "frontier";
  return d;
}

StairsUp MeasuredStairs(double z) {
  StairsUp s;
  s.segment = Edge(z);
  s.distance_m = z;
  s.steps = 6;
  return s;
}

// The memory with hazards held after one measurement (*_min_measurements 1):
// these tests are about the confirmation; AFragmentMeasuredOnceIsNotHeld
// tests the default.
struct Memory {
  Memory() { options.drop_off_min_measurements = options.stairs_min_measurements = 1; }
  HazardMemory memory;
  HazardMemoryOptions options;
  HazardMemoryOutput Step(const View& view, int64_t index, std::vector<DropOff> drop_offs,
                          std::vector<StairsUp> stairs = {},
                          std::optional<core::Rigid3d> prev_cam_from_cam = core::Rigid3d::Identity()) {
    HazardMemoryInput in;
    in.drop_offs = std::move(drop_offs);
    in.stairs_up = std::move(stairs);
    in.floor = &view.floor;
    in.rays = &view.hf.rays;
    in.depth_m = view.hf.frame.depth_m;
    in.depth_noise_per_m = 0.0;
    in.prev_cam_from_cam = prev_cam_from_cam;
    in.frame_index = index;
    in.frame_rate_hz = 10.0;
    return memory.Process(in, options);
  }
};

TEST(HazardMemory, HoldsADropOffTheFrameStillShows) {
  const View view = Render(DropScene(2.5, 0.5));
  Memory m;
  const HazardMemoryOutput first = m.Step(view, 0, {MeasuredDropOff(2.5)});
  ASSERT_EQ(first.drop_offs.size(), 1u);
  EXPECT_FALSE(first.drop_offs[0].held);
  const HazardMemoryOutput held = m.Step(view, 1, {});
  ASSERT_EQ(held.drop_offs.size(), 1u);
  EXPECT_TRUE(held.drop_offs[0].held);
  EXPECT_EQ(held.drop_offs[0].source, "frontier");
  ASSERT_TRUE(held.drop_offs[0].drop_height_m);
  EXPECT_NEAR(*held.drop_offs[0].drop_height_m, 0.5, 1e-9);
  EXPECT_NEAR(held.drop_offs[0].distance_m, 2.5, 0.01);
  EXPECT_NEAR(held.drop_offs[0].segment.a_in_floor.x(), -0.6, 0.01);
  EXPECT_NEAR(held.drop_offs[0].segment.b_in_floor.z(), 2.5, 0.01);
}

TEST(HazardMemory, MovesTheHazardWithTheEgoMotion) {
  // 0.4 m ahead between the frames: the lip 2.5 m, then 2.1 m ahead.
  const View before = Render(DropScene(2.5, 0.5)), after = Render(DropScene(2.1, 0.5));
  core::Rigid3d prev_cam_from_cam = core::Rigid3d::Identity();
  prev_cam_from_cam.translation() = 0.4 * before.floor.ahead_in_cam();
  Memory m;
  m.Step(before, 0, {MeasuredDropOff(2.5)});
  const HazardMemoryOutput held = m.Step(after, 1, {}, {}, prev_cam_from_cam);
  ASSERT_EQ(held.drop_offs.size(), 1u);
  EXPECT_NEAR(held.drop_offs[0].distance_m, 2.1, 0.02);
  // Without that motion the held lip would sit 0.4 m beyond the real one,
  // where the depth shows the lower floor, not a lip: refused.
  Memory unmoved;
  unmoved.Step(before, 0, {MeasuredDropOff(2.5)});
  EXPECT_TRUE(unmoved.Step(after, 1, {}).drop_offs.empty());
}

TEST(HazardMemory, ForgetsWhatTheFrameContradictsOrCannotPlace) {
  const View drop = Render(DropScene(2.5, 0.5));
  {
    // The floor goes on where the lip was: not held.
    Memory m;
    m.Step(drop, 0, {MeasuredDropOff(2.5)});
    EXPECT_TRUE(m.Step(Render(FlatFloor()), 1, {}).drop_offs.empty());
  }
  {
    // No ego-motion: the lip cannot be placed in this frame.
    Memory m;
    m.Step(drop, 0, {MeasuredDropOff(2.5)});
    EXPECT_TRUE(m.Step(drop, 1, {}, {}, std::nullopt).drop_offs.empty());
    // ... and it stays forgotten once the motion is back.
    EXPECT_TRUE(m.Step(drop, 2, {}).drop_offs.empty());
  }
  {
    // A frame skipped: the motion given is not the motion since the held frame.
    Memory m;
    m.Step(drop, 0, {MeasuredDropOff(2.5)});
    EXPECT_TRUE(m.Step(drop, 2, {}).drop_offs.empty());
  }
  {
    // Out of view: the lip 0.5 m ahead is below the image (the lowest ray
    // meets the floor about 1 m ahead), so nothing confirms it.
    const View near = Render(DropScene(0.5, 0.5));
    Memory m;
    m.Step(near, 0, {MeasuredDropOff(0.5)});
    EXPECT_TRUE(m.Step(near, 1, {}).drop_offs.empty());
  }
  {
    // Older than max_age_s: 1 s at the input's 10 Hz, 10 frames.
    Memory m;
    m.Step(drop, 0, {MeasuredDropOff(2.5)});
    const int max_age = core::FramesIn(m.options.max_age_s, 10.0);
    EXPECT_EQ(max_age, 10);
    for (int i = 1; i <= max_age; ++i) ASSERT_EQ(m.Step(drop, i, {}).drop_offs.size(), 1u) << i;
    EXPECT_TRUE(m.Step(drop, max_age + 1, {}).drop_offs.empty());
  }
}

TEST(HazardMemory, AFragmentMeasuredOnceIsNotHeld) {
  const View view = Render(DropScene(2.5, 0.5));
  Memory m;
  m.options = HazardMemoryOptions();
  ASSERT_EQ(m.options.drop_off_min_measurements, 2);
  m.Step(view, 0, {MeasuredDropOff(2.5)});
  EXPECT_TRUE(m.Step(view, 1, {}).drop_offs.empty()) << "measured in one frame only";
  // Measured in two consecutive frames: held.
  m.Step(view, 2, {MeasuredDropOff(2.5)});
  m.Step(view, 3, {MeasuredDropOff(2.5)});
  const HazardMemoryOutput held = m.Step(view, 4, {});
  ASSERT_EQ(held.drop_offs.size(), 1u);
  EXPECT_TRUE(held.drop_offs[0].held);
  // Two measurements with a frame between them are not consecutive.
  Memory gap;
  gap.options = HazardMemoryOptions();
  gap.Step(view, 0, {MeasuredDropOff(2.5)});
  gap.Step(view, 1, {});
  gap.Step(view, 2, {MeasuredDropOff(2.5)});
  EXPECT_TRUE(gap.Step(view, 3, {}).drop_offs.empty());
}

TEST(HazardMemory, AMeasuredHazardReplacesTheHeldOne) {
  const View view = Render(DropScene(2.5, 0.5));
  Memory m;
  m.Step(view, 0, {MeasuredDropOff(2.5)});
  DropOff again = MeasuredDropOff(2.5);
  again.segment = Edge(2.52, -0.5, 0.7);  // the same lip, measured a little differently
  const HazardMemoryOutput out = m.Step(view, 1, {again});
  ASSERT_EQ(out.drop_offs.size(), 1u);
  EXPECT_FALSE(out.drop_offs[0].held);
  // A lip elsewhere does not replace it: both are reported.
  DropOff other = MeasuredDropOff(2.5);
  other.segment.a_in_floor = Eigen::Vector3d(1.5, 0, 1.0), other.segment.b_in_floor = Eigen::Vector3d(1.5, 0, 2.0);
  const HazardMemoryOutput both = m.Step(view, 2, {other});
  ASSERT_EQ(both.drop_offs.size(), 2u);
  EXPECT_TRUE(both.drop_offs[1].held);
}

TEST(HazardMemory, SilenceBeyondALipConfirmsItOnlyWhereNoReturnMeansFar) {
  // Nothing beyond the lip at all: the rays past it return nothing.
  const View view = Render(DropScene(2.5, 0.5, /*lower_floor=*/false));
  Memory active;
  active.options.no_return_far = true;
  active.Step(view, 0, {MeasuredDropOff(2.5)});
  EXPECT_EQ(active.Step(view, 1, {}).drop_offs.size(), 1u);
  Memory passive;  // passive stereo: silence is no evidence
  passive.Step(view, 0, {MeasuredDropOff(2.5)});
  EXPECT_TRUE(passive.Step(view, 1, {}).drop_offs.empty());
}

TEST(HazardMemory, HoldsStairsWhileTheirFirstRiserStandsWhereItWas) {
  const View stairs = Render(Stairs(2.0));
  Memory m;
  m.Step(stairs, 0, {}, {MeasuredStairs(2.0)});
  const HazardMemoryOutput held = m.Step(stairs, 1, {}, {});
  ASSERT_EQ(held.stairs_up.size(), 1u);
  EXPECT_TRUE(held.stairs_up[0].held);
  EXPECT_EQ(held.stairs_up[0].steps, 6);
  EXPECT_NEAR(held.stairs_up[0].distance_m, 2.0, 0.01);
  // The riser 0.4 m farther than held: its foot line shows floor, not a riser.
  EXPECT_TRUE(m.Step(Render(Stairs(2.4)), 2, {}, {}).stairs_up.empty());
  Memory flat;
  flat.Step(stairs, 0, {}, {MeasuredStairs(2.0)});
  EXPECT_TRUE(flat.Step(Render(FlatFloor()), 1, {}, {}).stairs_up.empty());
  // A held drop-off is no riser, and held stairs no lip.
  Memory kinds;
  kinds.Step(stairs, 0, {MeasuredDropOff(2.0)}, {});
  EXPECT_TRUE(kinds.Step(stairs, 1, {}, {}).drop_offs.empty());
  kinds.Step(Render(DropScene(2.5, 0.5)), 2, {}, {MeasuredStairs(2.5)});
  EXPECT_TRUE(kinds.Step(Render(DropScene(2.5, 0.5)), 3, {}, {}).stairs_up.empty());
}

TEST(HazardMemory, OffHoldsNothing) {
  const View view = Render(DropScene(2.5, 0.5));
  Memory m;
  m.options.drop_offs = false;
  m.Step(view, 0, {MeasuredDropOff(2.5)});
  const HazardMemoryOutput out = m.Step(view, 1, {});
  EXPECT_TRUE(out.drop_offs.empty());
}

TEST(HazardMemory, OptionsAreChecked) {
  std::string why;
  EXPECT_TRUE(HazardMemoryOptions().Check(&why)) << why;
  HazardMemoryOptions bad;
  bad.min_beyond_fraction = 1.5;
  EXPECT_FALSE(bad.Check(&why));
  bad = HazardMemoryOptions();
  bad.far_far_m = 0.1;  // nearer than far_near_m
  EXPECT_FALSE(bad.Check(&why));
  bad = HazardMemoryOptions();
  bad.stairs_min_measurements = 0;
  EXPECT_FALSE(bad.Check(&why));
  HazardOptions hazards;
  hazards.memory.max_age_s = -1.0;
  EXPECT_FALSE(hazards.Check(&why));
}

}  // namespace
}  // namespace wheelsight::detect
