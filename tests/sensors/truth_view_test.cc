// Sensors that hand their own render to the ground truth
// (TruthViewSensor): the frame is Capture()'s, byte for byte, and the truth
// computed from the shared render is the truth ComputeGroundTruth renders
// itself; views that differ from the truth's (distortion, motion blur, glass
// see-through) are not shared.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "sensors/bumblebee2.h"
#include "sensors/ideal_sensor.h"
#include "sensors/sensor.h"
#include "sensors/truth_view.h"
#include "sim/ground_truth.h"
#include "tests/sim/test_scenes.h"

namespace wheelsight::sensors {
namespace {

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  if (a.type() != b.type() || a.size() != b.size()) return false;
  for (int r = 0; r < a.rows; ++r)
    if (std::memcmp(a.ptr(r), b.ptr(r), a.cols * a.elemSize()) != 0) return false;
  return true;
}

void ExpectSameFrame(const core::Frame& a, const core::Frame& b) {
  EXPECT_TRUE(SameBytes(a.depth_m, b.depth_m));
  EXPECT_TRUE(SameBytes(a.color_bgr, b.color_bgr));
  EXPECT_TRUE(SameBytes(a.left, b.left));
  EXPECT_TRUE(SameBytes(a.right, b.right));
  EXPECT_TRUE(SameBytes(a.disparity_px, b.disparity_px));
  EXPECT_TRUE(SameBytes(a.raw_disparity, b.raw_disparity));
  EXPECT_TRUE(SameBytes(a.ir, b.ir));
  EXPECT_TRUE(SameBytes(a.registered_depth_m, b.registered_depth_m));
  EXPECT_EQ(a.timestamp_s, b.timestamp_s);
  EXPECT_EQ(a.index, b.index);
}

// Textured floor, a box, a glass pane (unless `glass_pane` is false) and a drop-off ahead.
scenes::Scene TestScene(bool glass_pane = true) {
  scenes::Scene scene = sim::testing::StepScene(-3.0f, 0.2f, 2.0f);
  scenes::Texture texture;
  texture.rgb = cv::Mat(32, 32, CV_8UC3);
  cv::RNG rng(3);
  rng.fill(texture.rgb, cv::RNG::UNIFORM, 0, 256);
  scene.textures.push_back(texture);
  scenes::Material textured;
  textured.texture = 0;
  scene.materials.push_back(textured);
  scenes::Material glass;
  glass.transparent = true;
  scene.materials.push_back(glass);
  for (scenes::Mesh& mesh : scene.meshes) {
    mesh.material = 0;
    for (Eigen::Vector2f& uv : mesh.uvs) uv *= 6.0f;
  }
  sim::testing::AddBox(&scene, Eigen::Vector3f(-0.5f, 0.0f, -1.8f), Eigen::Vector3f(-0.1f, 0.4f, -1.5f),
                       scenes::SemanticClass::kObstacle, 5, 0);
  if (glass_pane) {
    sim::testing::AddQuad(&scene, Eigen::Vector3f(0.2f, 0.0f, -1.3f), Eigen::Vector3f(0.9f, 0.0f, -1.3f),
                          Eigen::Vector3f(0.9f, 1.5f, -1.3f), Eigen::Vector3f(0.2f, 1.5f, -1.3f),
                          scenes::SemanticClass::kGlass, 6, 1);
  }
  return scene;
}

CaptureContext Context(const sim::RayCaster& caster, bool moving) {
  CaptureContext context;
  context.caster = &caster;
  context.world_from_rig = sim::testing::CameraPose(Eigen::Vector3d(0.05, 0.9, 0.0), 2, -25, 0.5);
  if (moving) context.velocity_in_world = Eigen::Vector3d(0, 0, -1.0);
  context.timestamp_s = 0.5;
  context.frame_index = 7;
  context.seed = 11;
  return context;
}

// Captures both ways; returns whether the view was shared, and checks the
// frame and (when shared) the truth.
bool CheckSensor(const Sensor& sensor, const CaptureContext& context) {
  const auto* truth_view = dynamic_cast<const TruthViewSensor*>(&sensor);
  EXPECT_NE(truth_view, nullptr);
  if (!truth_view) return false;
  const core::Frame expected = sensor.Capture(context);
  core::Frame frame;
  sim::RenderBuffers view;
  const bool shared = truth_view->CaptureWithTruthView(context, &frame, &view);
  ExpectSameFrame(frame, expected);
  if (shared) {
    sim::GroundTruthOptions options;
    options.range_max_m = sensor.RangeMaxM();
    const sim::FrameTruth own = sim::ComputeGroundTruth(*context.caster, sensor.DepthCamera(),
                                                        context.world_from_rig, 0.0, context.timestamp_s, options);
    const sim::FrameTruth from_view = sim::ComputeGroundTruth(
        *context.caster, sensor.DepthCamera(), context.world_from_rig, 0.0, context.timestamp_s, options, view);
    EXPECT_EQ(from_view.ToJson().dump(), own.ToJson().dump());
    EXPECT_TRUE(SameBytes(from_view.depth_m, own.depth_m));
    EXPECT_TRUE(SameBytes(from_view.class_id, own.class_id));
    EXPECT_TRUE(SameBytes(from_view.instance_id, own.instance_id));
    EXPECT_TRUE(SameBytes(from_view.ground_mask, own.ground_mask));
    EXPECT_EQ(cv::countNonZero(own.class_id == static_cast<int>(scenes::SemanticClass::kGlass)) > 0,
              context.caster->HasTransparentGeometry());
    EXPECT_GT(cv::countNonZero(own.class_id == static_cast<int>(scenes::SemanticClass::kObstacle)), 0);
  }
  return shared;
}

TEST(TruthViewTest, IdealSensorSharesItsRenderUnlessItSeesThroughGlass) {
  const scenes::Scene scene = TestScene();
  const sim::RayCaster caster(scene);
  const auto ideal = MakeSensor("ideal", {{"width", 120}, {"height", 90}, {"hfov_deg", 70}, {"range_max_m", 6}});
  EXPECT_TRUE(CheckSensor(*ideal, Context(caster, false)));
  EXPECT_TRUE(CheckSensor(*ideal, Context(caster, true)));  // the ideal camera has no motion blur

  IdealSensorOptions see_through;
  see_through.camera = ideal->DepthCamera();
  see_through.render.skip_transparent = true;
  EXPECT_FALSE(CheckSensor(IdealSensor(see_through), Context(caster, false)));
}

TEST(TruthViewTest, Bumblebee2SharesItsLeftRenderOnlyWhenItIsTheTruthsView) {
  const scenes::Scene scene = TestScene();
  const sim::RayCaster caster(scene);
  const nlohmann::json small = {{"width", 160}, {"height", 120}};
  for (const char* mode : {"physical", "analytic"}) {
    SCOPED_TRACE(mode);
    nlohmann::json options = small;
    options["mode"] = mode;
    EXPECT_TRUE(CheckSensor(*MakeSensor("bumblebee2", options), Context(caster, true)));
    nlohmann::json distorted = options;
    distorted["k1"] = -0.2;
    EXPECT_FALSE(CheckSensor(*MakeSensor("bumblebee2", distorted), Context(caster, false)));
    nlohmann::json blurred = options;
    blurred["motion_blur_samples"] = 3;
    EXPECT_FALSE(CheckSensor(*MakeSensor("bumblebee2", blurred), Context(caster, true)));
    EXPECT_TRUE(CheckSensor(*MakeSensor("bumblebee2", blurred), Context(caster, false)));  // still: one render
  }
}

// The Kinect's IR camera is its depth camera, but its render skips glass
// (IR passes through): it is the truth's view only in a scene without glass.
TEST(TruthViewTest, KinectSharesItsIrRenderOnlyInAGlasslessScene) {
  const scenes::Scene glassless = TestScene(false);
  const sim::RayCaster caster(glassless);
  ASSERT_FALSE(caster.HasTransparentGeometry());
  for (const char* mode : {"physical", "analytic"}) {
    SCOPED_TRACE(mode);
    EXPECT_TRUE(CheckSensor(*MakeSensor("kinect_v1", {{"mode", mode}}), Context(caster, true)));
  }
  const scenes::Scene with_glass = TestScene(true);
  const sim::RayCaster glass_caster(with_glass);
  ASSERT_TRUE(glass_caster.HasTransparentGeometry());
  EXPECT_FALSE(CheckSensor(*MakeSensor("kinect_v1", {}), Context(glass_caster, false)));
}

}  // namespace
}  // namespace wheelsight::sensors
