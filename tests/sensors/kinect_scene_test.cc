// Kinect v1 through the ray-caster: projector shadows of a box on a wall,
// materials (specular, dark, glass), and a full Capture filling the Frame.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "sensors/kinect_v1.h"
#include "sim/raycaster.h"
#include "tests/sim/test_scenes.h"

namespace wheelsight::sensors {
namespace {

using sim::testing::AddBox;
using sim::testing::AddPlane;
using sim::testing::CameraPose;

// Camera at the origin looking toward -Z: OpenCV depth z is world -z.
const core::Rigid3d kWorldFromRig = CameraPose(Eigen::Vector3d::Zero());

int AddMaterial(scenes::Scene* scene, float ir_albedo, bool specular = false, bool transparent = false) {
  scenes::Material m;
  m.name = "m" + std::to_string(scene->materials.size());
  m.base_color = Eigen::Vector3f::Constant(0.7f);
  m.ir_albedo = ir_albedo;
  m.specular = specular;
  m.transparent = transparent;
  scene->materials.push_back(m);
  return static_cast<int>(scene->materials.size()) - 1;
}

KinectV1Sensor Sensor(const char* mode) { return KinectV1Sensor(ParseKinectOptions({{"mode", mode}})); }

// Length of the no-reading run in `row` just left of column `edge` (the
// box's left silhouette), bounded by valid readings on both sides.
int InvalidRunLeftOf(const cv::Mat& raw, int row, int edge) {
  // From just inside the box, walk left over its valid readings, then over
  // the no-reading run to the wall's first valid reading.
  int right = edge + 3;
  while (right > 0 && raw.at<uint16_t>(row, right - 1) != 2047) --right;
  int left = right - 1;
  while (left > 0 && raw.at<uint16_t>(row, left) == 2047) --left;
  return right - 1 - left;
}

class KinectShadow : public ::testing::TestWithParam<const char*> {};

TEST_P(KinectShadow, BoxLeavesBandOfPredictedWidthOnTheProjectorsFarSide) {
  // Wall at 2.5 m, box front face at 1.5 m spanning x in [-0.2, 0.3] m. The
  // projector sits at +x: the shadow falls on the wall left of the box, and
  // spans f b (1/z_box - 1/z_wall) px in the image.
  const double z_box = 1.5, z_wall = 2.5;
  scenes::Scene scene;
  const int white = AddMaterial(&scene, 0.8f);
  AddPlane(&scene, Eigen::Vector3f(0, 0, -z_wall), Eigen::Vector3f(0, 0, 1), 20.0f, scenes::SemanticClass::kWall, 1, white);
  AddBox(&scene, Eigen::Vector3f(-0.2f, -0.3f, -z_box - 0.3f), Eigen::Vector3f(0.3f, 0.3f, -z_box),
         scenes::SemanticClass::kObstacle, 2, white);
  const sim::RayCaster caster(scene);
  const KinectV1Sensor sensor = Sensor(GetParam());
  const KinectCalibration& cal = sensor.options().calibration;
  const double predicted = cal.FocalBaseline() * (1.0 / z_box - 1.0 / z_wall);
  const double left_edge_u = cal.ir_camera.fx * -0.2 / z_box + cal.ir_camera.cx;
  const double right_edge_u = cal.ir_camera.fx * 0.3 / z_box + cal.ir_camera.cx;

  const IrGeometry g = sensor.RenderGeometry(caster, kWorldFromRig);
  const KinectV1Sensor::RawResult raw = sensor.FromGeometry(g, 5, 0);
  std::vector<int> widths, unlit;
  int right_side_invalid = 0;
  for (int v = 200; v <= 280; v += 4) {
    widths.push_back(InvalidRunLeftOf(raw.raw_disparity, v, static_cast<int>(left_edge_u)));
    unlit.push_back(static_cast<int>(cv::countNonZero(g.lit.row(v) == 0)));
    for (int u = static_cast<int>(right_edge_u) - 6; u <= static_cast<int>(right_edge_u) + 6; ++u) {
      right_side_invalid += raw.raw_disparity.at<uint16_t>(v, u) == 2047;
    }
  }
  std::sort(widths.begin(), widths.end());
  std::sort(unlit.begin(), unlit.end());
  const int median = widths[widths.size() / 2];
  std::printf("[kinect] %s shadow band: predicted %.2f px, unlit %d px, no-reading band %d px (min %d max %d); "
              "right-edge no-reading pixels over %zu rows: %d\n",
              GetParam(), predicted, unlit[unlit.size() / 2], median, widths.front(), widths.back(), widths.size(),
              right_side_invalid);
  EXPECT_NEAR(unlit[unlit.size() / 2], predicted, 1.0);
  EXPECT_NEAR(median, predicted, 2.0);
  // No shadow band on the projector's side. The physical matcher does lose
  // windows that straddle the box's edge there (about 2.6 px a row with the
  // default noise and filter), far from the 11.6 px shadow: at most 3 px a row.
  EXPECT_LE(right_side_invalid, static_cast<int>(widths.size()) * 3);
}

INSTANTIATE_TEST_SUITE_P(Modes, KinectShadow, ::testing::Values("physical", "analytic"));

TEST(KinectV1, FusedProjectorVisibilityEqualsVisibleAndRigBuffersMatchTheWorldOnes) {
  // Box on a wall, glass pane in front: RenderGeometry's one-pass
  // visibility (rtcOccluded16 from the projector) must equal
  // RayCaster::Visible on the same segments, and the camera-frame buffers
  // the world ones moved into the rig frame.
  scenes::Scene scene;
  const int white = AddMaterial(&scene, 0.8f);
  const int glass = AddMaterial(&scene, 0.1f, false, /*transparent=*/true);
  AddPlane(&scene, Eigen::Vector3f(0, 0, -2.5f), Eigen::Vector3f(0, 0, 1), 20.0f, scenes::SemanticClass::kWall, 1, white);
  AddBox(&scene, Eigen::Vector3f(-0.2f, -0.3f, -1.8f), Eigen::Vector3f(0.3f, 0.3f, -1.5f),
         scenes::SemanticClass::kObstacle, 2, white);
  AddPlane(&scene, Eigen::Vector3f(0, 0, -1.0f), Eigen::Vector3f(0, 0, 1), 0.4f, scenes::SemanticClass::kGlass, 3, glass);
  const sim::RayCaster caster(scene);
  const core::Rigid3d world_from_rig = CameraPose(Eigen::Vector3d(0.05, 0.1, 0.2));
  const KinectV1Sensor sensor = Sensor("physical");
  const KinectCalibration& cal = sensor.options().calibration;
  const IrGeometry g = sensor.RenderGeometry(caster, world_from_rig);

  sim::RenderOptions ro;
  ro.skip_transparent = true;
  ro.compute_color = false;
  const sim::RenderBuffers b = caster.Render(cal.ir_camera, world_from_rig, ro);
  std::vector<Eigen::Vector3f> from, to;
  std::vector<int> index;
  const Eigen::Vector3f projector = (world_from_rig * cal.ProjectorInRig()).cast<float>();
  int worst_point = 0, worst_normal = 0, missing = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const float z = b.depth_m.at<float>(v, u);
      const cv::Vec3f pr = g.point_in_rig.at<cv::Vec3f>(v, u);
      if (!(z > 0)) {
        missing += pr[2] != 0 || g.lit.at<uint8_t>(v, u) != 0;
        continue;
      }
      const cv::Vec3f pw = b.point_in_world.at<cv::Vec3f>(v, u), nw = b.normal_in_world.at<cv::Vec3f>(v, u);
      const Eigen::Vector3d p_rig = world_from_rig.inverse() * Eigen::Vector3d(pw[0], pw[1], pw[2]);
      const Eigen::Vector3d n_rig = world_from_rig.linear().transpose() * Eigen::Vector3d(nw[0], nw[1], nw[2]);
      const cv::Vec3f nr = g.normal_in_rig.at<cv::Vec3f>(v, u);
      worst_point += (p_rig - Eigen::Vector3d(pr[0], pr[1], pr[2])).norm() > 1e-5;
      worst_normal += (n_rig - Eigen::Vector3d(nr[0], nr[1], nr[2])).norm() > 1e-5;
      from.push_back(projector);
      to.emplace_back(pw[0], pw[1], pw[2]);
      index.push_back(v * 640 + u);
    }
  EXPECT_EQ(missing, 0);
  EXPECT_EQ(worst_point, 0);
  EXPECT_EQ(worst_normal, 0);
  const std::vector<uint8_t> visible = caster.Visible(from, to, /*skip_transparent=*/true);
  int differing = 0, shadowed = 0;
  for (size_t i = 0; i < index.size(); ++i) {
    differing += (g.lit.data[index[i]] != 0) != (visible[i] != 0);
    shadowed += visible[i] == 0;
  }
  EXPECT_EQ(differing, 0);
  EXPECT_GT(shadowed, 1000);  // the box's shadow on the wall is there (and the glass casts none)
  EXPECT_LT(shadowed, 20000);
}

class KinectMaterials : public ::testing::TestWithParam<const char*> {};

TEST_P(KinectMaterials, SpecularAndDarkGiveNoReadingGlassReadsWhatIsBehind) {
  const KinectV1Sensor sensor = Sensor(GetParam());
  const cv::Rect centre(220, 140, 200, 200);
  auto valid_fraction = [&](const cv::Mat& depth) { return cv::countNonZero(depth(centre)) / double(centre.area()); };
  {
    scenes::Scene scene;
    const int mirror = AddMaterial(&scene, 0.8f, /*specular=*/true);
    AddPlane(&scene, Eigen::Vector3f(0, 0, -2.0f), Eigen::Vector3f(0, 0, 1), 20.0f, scenes::SemanticClass::kWall, 1, mirror);
    const sim::RayCaster caster(scene);
    const double valid = valid_fraction(sensor.FromGeometry(sensor.RenderGeometry(caster, kWorldFromRig), 1, 0).depth_m);
    EXPECT_LT(valid, 0.01) << "specular";
  }
  {
    scenes::Scene scene;
    const int black = AddMaterial(&scene, 0.01f);
    AddPlane(&scene, Eigen::Vector3f(0, 0, -3.0f), Eigen::Vector3f(0, 0, 1), 20.0f, scenes::SemanticClass::kWall, 1, black);
    const sim::RayCaster caster(scene);
    const double valid = valid_fraction(sensor.FromGeometry(sensor.RenderGeometry(caster, kWorldFromRig), 1, 0).depth_m);
    EXPECT_LT(valid, 0.05) << "dark";
  }
  {
    scenes::Scene scene;
    const int white = AddMaterial(&scene, 0.8f);
    const int glass = AddMaterial(&scene, 0.1f, false, /*transparent=*/true);
    AddPlane(&scene, Eigen::Vector3f(0, 0, -3.0f), Eigen::Vector3f(0, 0, 1), 20.0f, scenes::SemanticClass::kWall, 1, white);
    AddPlane(&scene, Eigen::Vector3f(0, 0, -1.5f), Eigen::Vector3f(0, 0, 1), 5.0f, scenes::SemanticClass::kGlass, 2, glass);
    const sim::RayCaster caster(scene);
    const cv::Mat depth = sensor.FromGeometry(sensor.RenderGeometry(caster, kWorldFromRig), 1, 0).depth_m;
    EXPECT_GT(valid_fraction(depth), 0.95) << "glass";
    const double mean = cv::mean(depth(centre), depth(centre) > 0)[0];
    EXPECT_NEAR(mean, 3.0, 0.03) << "through glass: the wall behind, not the pane at 1.5 m";
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, KinectMaterials, ::testing::Values("physical", "analytic"));

TEST(KinectV1, CaptureFillsEveryFrameField) {
  scenes::Scene scene;
  const int white = AddMaterial(&scene, 0.8f);
  AddPlane(&scene, Eigen::Vector3f(0, 0, -2.5f), Eigen::Vector3f(0, 0, 1), 20.0f, scenes::SemanticClass::kWall, 1, white);
  const sim::RayCaster caster(scene);
  for (const char* mode : {"physical", "analytic"}) {
    const KinectV1Sensor sensor = Sensor(mode);
    CaptureContext context;
    context.caster = &caster;
    context.world_from_rig = kWorldFromRig;
    context.timestamp_s = 1.25;
    context.frame_index = 3;
    context.seed = 11;
    const core::Frame f = sensor.Capture(context);
    EXPECT_EQ(f.sensor, "kinect_v1");
    EXPECT_EQ(f.index, 3);
    EXPECT_DOUBLE_EQ(f.timestamp_s, 1.25);
    ASSERT_EQ(f.depth_m.type(), CV_32F);
    ASSERT_EQ(f.raw_disparity.type(), CV_16U);
    ASSERT_EQ(f.color_bgr.type(), CV_8UC3);
    ASSERT_EQ(f.registered_depth_m.type(), CV_32F);
    EXPECT_EQ(f.depth_camera.fx, 580.0);
    EXPECT_EQ(f.color_camera.fx, 525.0);
    EXPECT_NEAR(f.depth_from_color.translation().x(), 0.025, 1e-12);
    if (std::string(mode) == "physical") {
      EXPECT_EQ(f.ir.type(), CV_16U);
    }
    const cv::Rect centre(220, 140, 200, 200);
    EXPECT_NEAR(cv::mean(f.depth_m(centre), f.depth_m(centre) > 0)[0], 2.5, 0.025) << mode;
    EXPECT_NEAR(cv::mean(f.registered_depth_m(centre), f.registered_depth_m(centre) > 0)[0], 2.5, 0.025) << mode;
    EXPECT_GT(cv::countNonZero(f.registered_depth_m(centre)), 0.9 * centre.area()) << mode;
    // raw and depth agree pixel by pixel through the calibration
    int mismatches = 0;
    for (int v = 0; v < 480; v += 7)
      for (int u = 0; u < 640; u += 7) {
        const uint16_t code = f.raw_disparity.at<uint16_t>(v, u);
        const double z = sensor.options().calibration.RawToDepthM(code);
        mismatches += std::abs(z - f.depth_m.at<float>(v, u)) > 1e-5;
      }
    EXPECT_EQ(mismatches, 0) << mode;
    ASSERT_TRUE(f.gravity_in_cam.has_value());
    EXPECT_NEAR((*f.gravity_in_cam - Eigen::Vector3d(0, 1, 0)).norm(), 0.0, 1e-9);  // down = +y in OpenCV axes
  }
}

}  // namespace
}  // namespace wheelsight::sensors
