#include "sim/raycaster.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <algorithm>
#include <cstring>
#include <vector>

#include "sim/simd_avx2.h"
#include "tests/sim/test_scenes.h"

namespace wheelsight::sim {
namespace {

using scenes::SemanticClass;
using testing::AddBox;
using testing::AddPlane;
using testing::AddQuad;
using testing::CameraPose;

core::PinholeCamera SmallCamera(bool distorted) {
  core::PinholeCamera camera;
  camera.width = 96;
  camera.height = 72;
  camera.fx = 80.0;
  camera.fy = 82.0;
  camera.cx = 47.5;
  camera.cy = 35.5;
  if (distorted) {
    camera.k1 = -0.21;
    camera.k2 = 0.05;
    camera.p1 = 0.001;
    camera.p2 = -0.0015;
    camera.k3 = -0.004;
  }
  return camera;
}

float SrgbToLinear(int byte) {
  const double c = byte / 255.0;
  return static_cast<float>(c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4));
}

// Analytic z-depth of pixel (u, v) on the plane n . X = c (world), camera at world_from_cam.
double AnalyticDepth(const core::PinholeCamera& camera, const core::Rigid3d& world_from_cam, int u, int v,
                     const Eigen::Vector3d& n, double c) {
  const Eigen::Vector3d d = world_from_cam.linear() * camera.Unproject(u, v);
  const Eigen::Vector3d o = world_from_cam.translation();
  return (c - n.dot(o)) / n.dot(d);
}

TEST(RaycasterTest, ProjectUnprojectRoundTrip) {
  for (bool distorted : {false, true}) {
    const core::PinholeCamera camera = SmallCamera(distorted);
    double worst = 0.0;
    for (int v = 0; v < camera.height; v += 3) {
      for (int u = 0; u < camera.width; u += 3) {
        const Eigen::Vector3d ray = camera.Unproject(u, v);
        EXPECT_DOUBLE_EQ(ray.z(), 1.0);
        const Eigen::Vector2d back = camera.Project(2.7 * ray);
        worst = std::max(worst, (back - Eigen::Vector2d(u, v)).norm());
      }
    }
    EXPECT_LT(worst, 1e-6) << "distorted=" << distorted;
  }
}

class PlaneDepthTest : public ::testing::TestWithParam<bool> {};

TEST_P(PlaneDepthTest, FrontoParallelPlaneDepthIsExact) {
  const core::PinholeCamera camera = SmallCamera(GetParam());
  scenes::Scene scene;
  AddPlane(&scene, Eigen::Vector3f(0, 0, -2.5f), Eigen::Vector3f(0, 0, 1), 50.0f, SemanticClass::kWall, 4);
  RayCaster caster(scene);
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d::Zero());
  const RenderBuffers out = caster.Render(camera, pose);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      ASSERT_NEAR(out.depth_m.at<float>(v, u), 2.5, 1e-4) << u << "," << v;
      ASSERT_NEAR(out.range_m.at<float>(v, u), 2.5 * camera.Unproject(u, v).norm(), 1e-4);
      ASSERT_EQ(out.class_id.at<uint8_t>(v, u), static_cast<int>(SemanticClass::kWall));
      ASSERT_EQ(out.instance_id.at<uint16_t>(v, u), 4);
      ASSERT_EQ(out.mesh_id.at<int32_t>(v, u), 0);
      const cv::Vec3f n = out.normal_in_world.at<cv::Vec3f>(v, u);
      ASSERT_NEAR(n[2], 1.0f, 1e-6);  // faces the camera
      const cv::Vec3f p = out.point_in_world.at<cv::Vec3f>(v, u);
      ASSERT_NEAR(p[2], -2.5f, 1e-5);
    }
  }
}

TEST_P(PlaneDepthTest, TiltedPlaneDepthIsExactFromATiltedCamera) {
  const core::PinholeCamera camera = SmallCamera(GetParam());
  const Eigen::Vector3d n = Eigen::Vector3d(0.4, 0.3, 1.0).normalized();
  const Eigen::Vector3d centre(0.2, 0.9, -3.0);
  scenes::Scene scene;
  AddPlane(&scene, centre.cast<float>(), n.cast<float>(), 60.0f, SemanticClass::kFloor, 1);
  RayCaster caster(scene);
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0.1, 1.0, 0.3), 12.0, -17.0, 5.0);
  const RenderBuffers out = caster.Render(camera, pose);
  double worst = 0.0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const double expected = AnalyticDepth(camera, pose, u, v, n, n.dot(centre));
      ASSERT_GT(expected, 0.5);
      worst = std::max(worst, std::abs(out.depth_m.at<float>(v, u) - expected));
    }
  }
  EXPECT_LT(worst, 1e-4);
}

TEST_P(PlaneDepthTest, FloorSeenFromAPitchedCameraIsExact) {
  const core::PinholeCamera camera = SmallCamera(GetParam());
  scenes::Scene scene;
  testing::AddFloor(&scene, 0.0f, -50, 50, -50, 50);
  RayCaster caster(scene);
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0, 0.9, 0), 30.0, -40.0, -3.0);
  const RenderBuffers out = caster.Render(camera, pose);
  int checked = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const double expected = AnalyticDepth(camera, pose, u, v, Eigen::Vector3d::UnitY(), 0.0);
      if (expected <= 0 || expected > 30) {
        continue;  // above the horizon or grazing beyond the floor's edge
      }
      ++checked;
      ASSERT_NEAR(out.depth_m.at<float>(v, u), expected, 1e-4) << u << "," << v;
      ASSERT_NEAR(out.point_in_world.at<cv::Vec3f>(v, u)[1], 0.0f, 1e-5);
    }
  }
  EXPECT_GT(checked, camera.width * camera.height / 2);
}

INSTANTIATE_TEST_SUITE_P(Distortion, PlaneDepthTest, ::testing::Bool());

TEST(RaycasterTest, MissesAreZero) {
  scenes::Scene scene;
  AddPlane(&scene, Eigen::Vector3f(0, 0, -2), Eigen::Vector3f(0, 0, 1), 0.1f, SemanticClass::kObstacle, 3);
  RayCaster caster(scene);
  const core::PinholeCamera camera = SmallCamera(false);
  const RenderBuffers out = caster.Render(camera, CameraPose(Eigen::Vector3d::Zero()));
  EXPECT_EQ(out.depth_m.at<float>(0, 0), 0.0f);
  EXPECT_EQ(out.range_m.at<float>(0, 0), 0.0f);
  EXPECT_EQ(out.class_id.at<uint8_t>(0, 0), 0);
  EXPECT_EQ(out.instance_id.at<uint16_t>(0, 0), 0);
  EXPECT_EQ(out.mesh_id.at<int32_t>(0, 0), -1);
  EXPECT_NEAR(out.depth_m.at<float>(36, 48), 2.0f, 1e-5);  // the centre sees the small plane
  EXPECT_EQ(out.instance_id.at<uint16_t>(36, 48), 3);
}

TEST(RaycasterTest, ClassesAndInstancesOfTwoBoxes) {
  scenes::Scene scene;
  AddPlane(&scene, Eigen::Vector3f(0, 0, -6), Eigen::Vector3f(0, 0, 1), 50.0f, SemanticClass::kWall, 1);
  AddBox(&scene, Eigen::Vector3f(-1.2f, -0.3f, -3.3f), Eigen::Vector3f(-0.6f, 0.3f, -2.7f), SemanticClass::kObstacle, 7);
  AddBox(&scene, Eigen::Vector3f(0.6f, -0.3f, -4.3f), Eigen::Vector3f(1.2f, 0.3f, -3.7f), SemanticClass::kDoor, 300);
  RayCaster caster(scene);
  const core::PinholeCamera camera = SmallCamera(true);
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d::Zero());
  const RenderBuffers out = caster.Render(camera, pose);
  auto pixel_of = [&](const Eigen::Vector3d& world) {
    const Eigen::Vector2d p = camera.Project(pose.inverse() * world);
    return cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  };
  const cv::Point a = pixel_of(Eigen::Vector3d(-0.9, 0, -2.7));
  const cv::Point b = pixel_of(Eigen::Vector3d(0.9, 0, -3.7));
  const cv::Point w = pixel_of(Eigen::Vector3d(0, 0, -6));
  EXPECT_EQ(out.class_id.at<uint8_t>(a), static_cast<int>(SemanticClass::kObstacle));
  EXPECT_EQ(out.instance_id.at<uint16_t>(a), 7);
  EXPECT_EQ(out.mesh_id.at<int32_t>(a), 1);
  EXPECT_NEAR(out.depth_m.at<float>(a), 2.7f, 1e-4);
  EXPECT_EQ(out.class_id.at<uint8_t>(b), static_cast<int>(SemanticClass::kDoor));
  EXPECT_EQ(out.instance_id.at<uint16_t>(b), 300);
  EXPECT_EQ(out.mesh_id.at<int32_t>(b), 2);
  EXPECT_NEAR(out.depth_m.at<float>(b), 3.7f, 1e-4);
  EXPECT_EQ(out.class_id.at<uint8_t>(w), static_cast<int>(SemanticClass::kWall));
  EXPECT_NEAR(out.depth_m.at<float>(w), 6.0f, 1e-4);
  // Every pixel's class agrees with its mesh.
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const int mesh = out.mesh_id.at<int32_t>(v, u);
      ASSERT_GE(mesh, 0);
      ASSERT_EQ(out.class_id.at<uint8_t>(v, u), static_cast<int>(scene.meshes[mesh].semantic));
    }
}

TEST(RaycasterTest, InterpolatedVertexNormals) {
  scenes::Scene scene;
  const int m = AddQuad(&scene, Eigen::Vector3f(-1, -1, -2), Eigen::Vector3f(1, -1, -2), Eigen::Vector3f(1, 1, -2),
                        Eigen::Vector3f(-1, 1, -2), SemanticClass::kWall, 1);
  // Normals tilt from -x at the left edge to +x at the right edge.
  scene.meshes[m].normals = {Eigen::Vector3f(-0.6f, 0, 0.8f), Eigen::Vector3f(0.6f, 0, 0.8f),
                             Eigen::Vector3f(0.6f, 0, 0.8f), Eigen::Vector3f(-0.6f, 0, 0.8f)};
  RayCaster caster(scene);
  core::PinholeCamera camera = SmallCamera(false);
  const RenderBuffers out = caster.Render(camera, CameraPose(Eigen::Vector3d::Zero()));
  const int v = 36;
  const cv::Vec3f centre = out.normal_in_world.at<cv::Vec3f>(v, 48);
  EXPECT_NEAR(centre[0], 0.0f, 0.02f);  // the middle of the quad: normal ~ +z
  // Left of centre the normal leans to -x, right of centre to +x; all unit length.
  EXPECT_LT(out.normal_in_world.at<cv::Vec3f>(v, 20)[0], -0.1f);
  EXPECT_GT(out.normal_in_world.at<cv::Vec3f>(v, 76)[0], 0.1f);
  EXPECT_NEAR(cv::norm(out.normal_in_world.at<cv::Vec3f>(v, 20)), 1.0, 1e-5);
}

struct TextureCase {
  scenes::WrapMode wrap;
  bool nearest;
  float u;
  float expected_linear;  // red channel
};

// 4x1 texture with red bytes 0, 85, 170, 255 (texel centres at u = 0.125, 0.375, 0.625, 0.875).
TEST(RaycasterTest, TextureSamplingHonoursWrapModesAndFilter) {
  const float t0 = SrgbToLinear(0), t1 = SrgbToLinear(85), t2 = SrgbToLinear(170), t3 = SrgbToLinear(255);
  EXPECT_NEAR(SrgbToLinear(128), 0.2158605f, 1e-6);
  const TextureCase cases[] = {
      {scenes::WrapMode::kRepeat, false, 0.375f, t1},
      {scenes::WrapMode::kRepeat, false, 0.5f, 0.5f * (t1 + t2)},
      {scenes::WrapMode::kRepeat, false, 0.0f, 0.5f * (t3 + t0)},       // wraps to the last texel
      {scenes::WrapMode::kRepeat, false, 1.125f, t0},
      {scenes::WrapMode::kRepeat, false, -0.875f, t0},
      {scenes::WrapMode::kClampToEdge, false, 0.0f, t0},
      {scenes::WrapMode::kClampToEdge, false, 1.6f, t3},
      {scenes::WrapMode::kClampToEdge, false, -3.0f, t0},
      {scenes::WrapMode::kMirroredRepeat, false, 1.125f, t3},           // mirrored: texel 4 -> 3
      {scenes::WrapMode::kMirroredRepeat, false, 1.375f, t2},
      {scenes::WrapMode::kMirroredRepeat, false, -0.125f, t0},          // texel -1 -> 0
      {scenes::WrapMode::kMirroredRepeat, false, 2.125f, t0},           // period 2: back to texel 0
      {scenes::WrapMode::kRepeat, true, 0.3f, t1},                      // nearest: no blending
      {scenes::WrapMode::kRepeat, true, 0.99f, t3},
  };
  for (const TextureCase& c : cases) {
    scenes::Scene scene;
    scenes::Texture texture;
    texture.rgb = cv::Mat(1, 4, CV_8UC3);
    for (int i = 0; i < 4; ++i) texture.rgb.at<cv::Vec3b>(0, i) = cv::Vec3b(85 * i, 255, 0);
    texture.wrap_s = texture.wrap_t = c.wrap;
    texture.nearest = c.nearest;
    scene.textures.push_back(texture);
    scenes::Material material;
    material.base_color = Eigen::Vector3f(1.0f, 0.5f, 1.0f);
    material.texture = 0;
    scene.materials.push_back(material);
    // Triangle with uvs (0,0) (4,0) (0,4): barycentrics (u, v) map to uv (4u, 4v).
    scenes::Mesh mesh;
    mesh.positions = {Eigen::Vector3f(0, 0, -1), Eigen::Vector3f(1, 0, -1), Eigen::Vector3f(0, 1, -1)};
    mesh.uvs = {Eigen::Vector2f(0, 0), Eigen::Vector2f(4, 0), Eigen::Vector2f(0, 4)};
    mesh.triangles = {Eigen::Vector3i(0, 1, 2)};
    mesh.material = 0;
    mesh.instance = 1;
    scene.meshes.push_back(mesh);
    RayCaster caster(scene);
    RayHit hit;
    hit.t = 1.0f;
    hit.mesh = 0;
    hit.triangle = 0;
    hit.u = c.u / 4.0f;
    hit.v = 0.1f / 4.0f;  // any t: the texture has one row
    const Eigen::Vector3f albedo = caster.SampleAlbedo(hit);
    EXPECT_NEAR(albedo.x(), c.expected_linear, 1e-5) << "u=" << c.u << " wrap=" << static_cast<int>(c.wrap)
                                                      << " nearest=" << c.nearest;
    EXPECT_NEAR(albedo.y(), 0.5f, 1e-6);  // base colour factor x linear(255)
    EXPECT_NEAR(albedo.z(), 0.0f, 1e-6);
  }
}

TEST(RaycasterTest, RenderedAlbedoIsTheTextureUnderThePixel) {
  scenes::Scene scene;
  scenes::Texture texture;
  texture.rgb = cv::Mat(2, 2, CV_8UC3);
  texture.rgb.at<cv::Vec3b>(0, 0) = cv::Vec3b(200, 0, 0);   // top-left: uv (0..0.5, 0..0.5)
  texture.rgb.at<cv::Vec3b>(0, 1) = cv::Vec3b(0, 200, 0);
  texture.rgb.at<cv::Vec3b>(1, 0) = cv::Vec3b(0, 0, 200);
  texture.rgb.at<cv::Vec3b>(1, 1) = cv::Vec3b(50, 50, 50);
  texture.nearest = true;
  scene.textures.push_back(texture);
  scenes::Material material;
  material.texture = 0;
  material.ir_albedo = 0.42f;
  material.specular = true;
  scene.materials.push_back(material);
  // Quad facing the camera: uv (0,0) at its top-left (x = -1, y = +1).
  AddQuad(&scene, Eigen::Vector3f(-1, 1, -2), Eigen::Vector3f(1, 1, -2), Eigen::Vector3f(1, -1, -2),
          Eigen::Vector3f(-1, -1, -2), SemanticClass::kWall, 1, 0);
  RayCaster caster(scene);
  const core::PinholeCamera camera = SmallCamera(false);
  const RenderBuffers out = caster.Render(camera, CameraPose(Eigen::Vector3d::Zero()));
  // Pixel (30, 20) sees x < 0, y > 0: the top-left texel; (70, 55) the bottom-right one.
  EXPECT_NEAR(out.albedo.at<cv::Vec3f>(20, 30)[0], SrgbToLinear(200), 1e-6);
  EXPECT_NEAR(out.albedo.at<cv::Vec3f>(20, 30)[1], 0.0f, 1e-6);
  EXPECT_NEAR(out.albedo.at<cv::Vec3f>(20, 70)[1], SrgbToLinear(200), 1e-6);
  EXPECT_NEAR(out.albedo.at<cv::Vec3f>(55, 30)[2], SrgbToLinear(200), 1e-6);
  EXPECT_NEAR(out.albedo.at<cv::Vec3f>(55, 70)[0], SrgbToLinear(50), 1e-6);
  EXPECT_FLOAT_EQ(out.ir_albedo.at<float>(20, 30), 0.42f);
  EXPECT_EQ(out.material_flags.at<uint8_t>(20, 30), 1);
}

TEST(RaycasterTest, LambertShadingAndShadows) {
  scenes::Scene scene;
  scenes::Material grey;
  grey.base_color = Eigen::Vector3f::Constant(0.5f);
  scene.materials.push_back(grey);
  const int floor = testing::AddFloor(&scene, 0.0f, -20, 20, -20, 20);
  scene.meshes[floor].material = 0;
  AddBox(&scene, Eigen::Vector3f(-0.2f, 1.0f, -2.2f), Eigen::Vector3f(0.2f, 1.2f, -1.8f), SemanticClass::kObstacle, 2, 0);
  RayCaster caster(scene);
  core::PinholeCamera camera = SmallCamera(false);
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0, 1.6, 0), 0, -50);
  RenderOptions options;
  options.ambient = Eigen::Vector3f::Constant(0.2f);
  Light sun;
  sun.direction_in_world = Eigen::Vector3f(0, -1, 0);  // straight down: n.l = 1 on the floor
  sun.color = Eigen::Vector3f::Constant(0.6f);
  options.lights = {sun};
  options.cast_shadows = true;
  const RenderBuffers out = caster.Render(camera, pose, options);
  auto expected_byte = [](float linear) {
    const double s = linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1 / 2.4) - 0.055;
    return static_cast<int>(std::lround(s * 255));
  };
  int lit = 0, shadowed = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      if (out.mesh_id.at<int32_t>(v, u) != floor) continue;
      const cv::Vec3f p = out.point_in_world.at<cv::Vec3f>(v, u);
      const bool under_box = std::abs(p[0]) < 0.19f && p[2] > -2.19f && p[2] < -1.81f;
      const bool clear = std::abs(p[0]) > 0.21f || p[2] < -2.21f || p[2] > -1.79f;
      const int byte = out.color_bgr.at<cv::Vec3b>(v, u)[1];
      if (under_box) {
        ASSERT_EQ(byte, expected_byte(0.5f * 0.2f)) << u << "," << v;
        ++shadowed;
      } else if (clear) {
        ASSERT_EQ(byte, expected_byte(0.5f * 0.8f)) << u << "," << v;
        ++lit;
      }
    }
  }
  EXPECT_GT(lit, 100);
  EXPECT_GT(shadowed, 10);
}

// With ambient 1 and no lights the lit colour is the albedo: every sRGB
// byte decoded to linear and encoded again must come back unchanged.
TEST(RaycasterTest, SrgbEncodingRoundTripsEveryByte) {
  scenes::Scene scene;
  scenes::Texture texture;
  texture.rgb = cv::Mat(1, 256, CV_8UC3);
  for (int b = 0; b < 256; ++b) texture.rgb.at<cv::Vec3b>(0, b) = cv::Vec3b(b, b, 255 - b);
  texture.nearest = true;
  texture.wrap_s = texture.wrap_t = scenes::WrapMode::kClampToEdge;
  scene.textures.push_back(texture);
  scenes::Material material;
  material.texture = 0;
  scene.materials.push_back(material);
  AddQuad(&scene, Eigen::Vector3f(-1, 1, -1), Eigen::Vector3f(1, 1, -1), Eigen::Vector3f(1, -1, -1),
          Eigen::Vector3f(-1, -1, -1), SemanticClass::kWall, 1, 0);
  RayCaster caster(scene);
  core::PinholeCamera camera;
  camera.width = 1024;
  camera.height = 2;
  camera.fx = camera.fy = 512.0;
  camera.cx = 511.5;
  camera.cy = 0.5;
  RenderOptions options;
  options.ambient = Eigen::Vector3f::Ones();
  options.lights.clear();
  const RenderBuffers out = caster.Render(camera, CameraPose(Eigen::Vector3d::Zero()), options);
  std::vector<int> seen(256, 0);
  for (int u = 0; u < camera.width; ++u) {
    const float r = out.albedo.at<cv::Vec3f>(0, u)[0];
    int byte = -1;
    for (int b = 0; b < 256; ++b)
      if (std::abs(r - SrgbToLinear(b)) < 1e-6f) byte = b;  // float vs double decoding: an ulp apart
    ASSERT_GE(byte, 0) << "albedo " << r << " is not a decoded byte";
    const cv::Vec3b bgr = out.color_bgr.at<cv::Vec3b>(0, u);
    ASSERT_EQ(bgr[2], byte);
    ASSERT_EQ(bgr[1], byte);
    ASSERT_EQ(bgr[0], 255 - byte);
    ++seen[byte];
  }
  EXPECT_EQ(std::count(seen.begin(), seen.end(), 0), 0);  // all 256 values covered
}

TEST(RaycasterTest, TransparentMaterialsAreSkippedOnRequest) {
  scenes::Scene scene;
  scenes::Material glass;
  glass.transparent = true;
  scene.materials.push_back(glass);
  AddPlane(&scene, Eigen::Vector3f(0, 0, -1), Eigen::Vector3f(0, 0, 1), 20.0f, SemanticClass::kGlass, 5, 0);
  AddPlane(&scene, Eigen::Vector3f(0, 0, -3), Eigen::Vector3f(0, 0, 1), 50.0f, SemanticClass::kWall, 6);
  RayCaster caster(scene);
  const core::PinholeCamera camera = SmallCamera(false);
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d::Zero());
  RenderOptions options;
  options.skip_transparent = false;
  const RenderBuffers seen = caster.Render(camera, pose, options);
  options.skip_transparent = true;
  const RenderBuffers through = caster.Render(camera, pose, options);
  for (int v = 0; v < camera.height; v += 5)
    for (int u = 0; u < camera.width; u += 5) {
      ASSERT_NEAR(seen.depth_m.at<float>(v, u), 1.0f, 1e-5);
      ASSERT_EQ(seen.class_id.at<uint8_t>(v, u), static_cast<int>(SemanticClass::kGlass));
      ASSERT_EQ(seen.material_flags.at<uint8_t>(v, u), 2);
      ASSERT_NEAR(through.depth_m.at<float>(v, u), 3.0f, 1e-4);
      ASSERT_EQ(through.class_id.at<uint8_t>(v, u), static_cast<int>(SemanticClass::kWall));
    }
  // Batch queries honour the flag too.
  std::vector<Ray> rays = {Ray{Eigen::Vector3f::Zero(), Eigen::Vector3f(0, 0, -1)}};
  std::vector<RayHit> hits;
  caster.Intersect(rays, &hits, false);
  EXPECT_NEAR(hits[0].t, 1.0f, 1e-6);
  EXPECT_EQ(hits[0].mesh, 0);
  caster.Intersect(rays, &hits, true);
  EXPECT_NEAR(hits[0].t, 3.0f, 1e-6);
  EXPECT_EQ(hits[0].mesh, 1);
}

TEST(RaycasterTest, VisibleOnConstructedCases) {
  scenes::Scene scene;
  scenes::Material glass;
  glass.transparent = true;
  scene.materials.push_back(glass);
  testing::AddFloor(&scene, 0.0f, -10, 10, -10, 10);
  AddBox(&scene, Eigen::Vector3f(-0.5f, 0, -2.5f), Eigen::Vector3f(0.5f, 1, -1.5f), SemanticClass::kObstacle, 2);
  AddPlane(&scene, Eigen::Vector3f(3, 1, -2), Eigen::Vector3f(1, 0, 0), 0.5f, SemanticClass::kGlass, 3, 0);
  RayCaster caster(scene);
  const Eigen::Vector3f eye(0, 0.5f, 0);
  const std::vector<Eigen::Vector3f> from = {eye, eye, eye, eye, Eigen::Vector3f(2, 1, -2), eye};
  const std::vector<Eigen::Vector3f> to = {
      Eigen::Vector3f(0, 0.5f, -4),   // through the box
      Eigen::Vector3f(2, 0.5f, -4),   // beside it
      Eigen::Vector3f(0, 0, -1),      // a point on the floor: the end itself is not an occluder
      Eigen::Vector3f(0, 0, -3),      // floor point behind the box
      Eigen::Vector3f(4, 1, -2),      // through the glass pane
      Eigen::Vector3f(0, -1, -1),     // below the floor
  };
  const std::vector<uint8_t> skip = caster.Visible(from, to, true);
  EXPECT_EQ(skip, (std::vector<uint8_t>{0, 1, 1, 0, 1, 0}));
  const std::vector<uint8_t> solid = caster.Visible(from, to, false);
  EXPECT_EQ(solid, (std::vector<uint8_t>{0, 1, 1, 0, 0, 0}));
}

TEST(RaycasterTest, IntersectBatchReportsExactHits) {
  scenes::Scene scene;
  testing::AddFloor(&scene, 0.0f, -10, 10, -10, 10, SemanticClass::kFloor, 1);
  RayCaster caster(scene);
  std::vector<Ray> rays;
  for (int i = 0; i < 200; ++i) {
    const float x = -3.0f + 0.03f * i;
    rays.push_back(Ray{Eigen::Vector3f(x, 2.0f, 1.0f), Eigen::Vector3f(0.1f, -0.5f, -0.2f)});
  }
  rays.push_back(Ray{Eigen::Vector3f(0, 2, 0), Eigen::Vector3f(0, 1, 0)});  // away from the floor
  rays.push_back(Ray{Eigen::Vector3f(0, 2, 0), Eigen::Vector3f(0, -1, 0), 0.0f, 1.5f});  // t_far too short
  std::vector<RayHit> hits;
  caster.Intersect(rays, &hits);
  ASSERT_EQ(hits.size(), rays.size());
  for (int i = 0; i < 200; ++i) {
    ASSERT_TRUE(hits[i].hit());
    EXPECT_NEAR(hits[i].t, 4.0f, 1e-5);  // 2 m down at 0.5 per unit t
    EXPECT_EQ(hits[i].mesh, 0);
    EXPECT_GT(std::abs(hits[i].geometric_normal.normalized().y()), 0.9999f);
  }
  EXPECT_FALSE(hits[200].hit());
  EXPECT_FALSE(hits[201].hit());
}

scenes::Scene DeterminismScene() {
  scenes::Scene scene;
  scenes::Texture texture;
  texture.rgb = cv::Mat(16, 16, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(texture.rgb, cv::RNG::UNIFORM, 0, 256);
  scene.textures.push_back(texture);
  scenes::Material textured;
  textured.texture = 0;
  scene.materials.push_back(textured);
  scenes::Material glass;
  glass.transparent = true;
  scene.materials.push_back(glass);
  const int floor = testing::AddFloor(&scene, 0.0f, -10, 10, -10, 10);
  scene.meshes[floor].material = 0;
  scene.meshes[floor].uvs = {Eigen::Vector2f(0, 0), Eigen::Vector2f(7, 0), Eigen::Vector2f(7, 7), Eigen::Vector2f(0, 7)};
  for (int i = 0; i < 12; ++i) {
    const float x = -2.0f + 0.37f * i, z = -1.5f - 0.41f * (i % 5);
    AddBox(&scene, Eigen::Vector3f(x, 0, z), Eigen::Vector3f(x + 0.2f, 0.3f + 0.1f * i, z + 0.25f),
           SemanticClass::kObstacle, 2 + i, i % 3 == 0 ? 1 : 0);
  }
  return scene;
}

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != b.type() || a.size() != b.size()) return false;
  const size_t row_bytes = a.cols * a.elemSize();
  for (int r = 0; r < a.rows; ++r)
    if (std::memcmp(a.ptr(r), b.ptr(r), row_bytes) != 0) return false;
  return true;
}

void ExpectSameBuffers(const RenderBuffers& a, const RenderBuffers& b) {
  EXPECT_TRUE(SameBytes(a.depth_m, b.depth_m));
  EXPECT_TRUE(SameBytes(a.range_m, b.range_m));
  EXPECT_TRUE(SameBytes(a.point_in_world, b.point_in_world));
  EXPECT_TRUE(SameBytes(a.normal_in_world, b.normal_in_world));
  EXPECT_TRUE(SameBytes(a.class_id, b.class_id));
  EXPECT_TRUE(SameBytes(a.instance_id, b.instance_id));
  EXPECT_TRUE(SameBytes(a.mesh_id, b.mesh_id));
  EXPECT_TRUE(SameBytes(a.albedo, b.albedo));
  EXPECT_TRUE(SameBytes(a.ir_albedo, b.ir_albedo));
  EXPECT_TRUE(SameBytes(a.material_flags, b.material_flags));
  EXPECT_TRUE(SameBytes(a.color_bgr, b.color_bgr));
}

TEST(RaycasterTest, OutputIsByteIdenticalWhateverTheThreadCount) {
  const scenes::Scene scene = DeterminismScene();
  RayCaster caster(scene);
  core::PinholeCamera camera = SmallCamera(true);
  camera.width = 131;  // not a multiple of the tile size
  camera.height = 77;
  camera.cx = 65.0;
  camera.cy = 38.0;
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0.3, 1.1, 0.5), 8, -25, 2);
  RenderOptions options;
  options.cast_shadows = true;
  options.skip_transparent = true;
  RenderBuffers one, two, global_one, global_two;
  options.threads = 1;
  one = caster.Render(camera, pose, options);
  options.threads = 2;
  two = caster.Render(camera, pose, options);
  options.threads = 0;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    global_one = caster.Render(camera, pose, options);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    global_two = caster.Render(camera, pose, options);
  }
  ExpectSameBuffers(one, two);
  ExpectSameBuffers(one, global_one);
  ExpectSameBuffers(one, global_two);
  // A fresh caster (BVH rebuilt) gives the same bytes as well.
  RayCaster again(scene);
  ExpectSameBuffers(one, again.Render(camera, pose, options));
}

// Every subset of buffers holds exactly the full render's bytes; the
// buffers left out are empty, also when a reused RenderBuffers held them.
TEST(RaycasterTest, BufferMaskFillsExactlyTheRequestedBuffersWithTheFullRendersBytes) {
  const scenes::Scene scene = DeterminismScene();
  RayCaster caster(scene);
  const core::PinholeCamera camera = SmallCamera(true);
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0.3, 1.1, 0.5), 8, -5, 2);  // floor, boxes, glass, sky
  for (bool skip_transparent : {false, true}) {
    RenderOptions options;
    options.cast_shadows = true;
    options.skip_transparent = skip_transparent;
    const RenderBuffers full = caster.Render(camera, pose, options);
    ASSERT_GT(cv::countNonZero(full.mesh_id < 0), 0);  // some misses
    ASSERT_GT(cv::countNonZero(full.material_flags == 2), skip_transparent ? -1 : 0);  // glass seen unless skipped
    RenderBuffers reused = caster.Render(camera, pose, options);  // holds every buffer before each masked render
    const std::vector<uint32_t> masks = {0u, kBufferDepth, kBufferRange, kBufferPoint, kBufferNormal, kBufferClass,
                                         kBufferInstance, kBufferMesh, kBufferAlbedo, kBufferIrAlbedo,
                                         kBufferMaterialFlags, kGroundTruthBuffers, kAllBuffers,
                                         kBufferDepth | kBufferIrAlbedo | kBufferMaterialFlags};
    for (uint32_t mask : masks) {
      for (bool color : {false, true}) {
        SCOPED_TRACE("mask " + std::to_string(mask) + (color ? " + colour" : ""));
        RenderOptions masked = options;
        masked.buffers = mask;
        masked.compute_color = color;
        const RenderBuffers fresh = caster.Render(camera, pose, masked);
        caster.Render(camera, pose, masked, &reused);
        for (const RenderBuffers* out : {&fresh, static_cast<const RenderBuffers*>(&reused)}) {
          auto expect = [&](const cv::Mat& got, const cv::Mat& want, bool wanted) {
            if (wanted) {
              EXPECT_TRUE(SameBytes(got, want));
            } else {
              EXPECT_TRUE(got.empty());
            }
          };
          expect(out->depth_m, full.depth_m, mask & kBufferDepth);
          expect(out->range_m, full.range_m, mask & kBufferRange);
          expect(out->point_in_world, full.point_in_world, mask & kBufferPoint);
          expect(out->normal_in_world, full.normal_in_world, mask & kBufferNormal);
          expect(out->class_id, full.class_id, mask & kBufferClass);
          expect(out->instance_id, full.instance_id, mask & kBufferInstance);
          expect(out->mesh_id, full.mesh_id, mask & kBufferMesh);
          expect(out->albedo, full.albedo, mask & kBufferAlbedo);
          expect(out->ir_albedo, full.ir_albedo, mask & kBufferIrAlbedo);
          expect(out->material_flags, full.material_flags, mask & kBufferMaterialFlags);
          expect(out->color_bgr, full.color_bgr, color);
        }
        caster.Render(camera, pose, options, &reused);  // refill everything for the next mask
      }
    }
  }
}

// A scene for the SIMD shading: DeterminismScene's textured floor, boxes and
// glass, plus smooth-shaded height fields (vertex normals, some zero, some
// facing away) under textures of every wrap mode and filter, power-of-two
// and not, and untextured materials of several colours.
scenes::Scene ShadingScene() {
  scenes::Scene scene = DeterminismScene();
  cv::RNG rng(11);
  const struct {
    int w, h;
    scenes::WrapMode wrap;
    bool nearest;
  } textures[] = {{5, 3, scenes::WrapMode::kRepeat, false},        {8, 4, scenes::WrapMode::kClampToEdge, false},
                  {6, 7, scenes::WrapMode::kMirroredRepeat, false}, {4, 4, scenes::WrapMode::kRepeat, true},
                  {3, 5, scenes::WrapMode::kMirroredRepeat, true}};
  for (const auto& t : textures) {
    scenes::Texture texture;
    texture.rgb = cv::Mat(t.h, t.w, CV_8UC3);
    rng.fill(texture.rgb, cv::RNG::UNIFORM, 0, 256);
    texture.wrap_s = t.wrap;
    texture.wrap_t = t.wrap == scenes::WrapMode::kRepeat ? scenes::WrapMode::kClampToEdge : t.wrap;
    texture.nearest = t.nearest;
    scene.textures.push_back(texture);
    scenes::Material material;
    material.texture = static_cast<int>(scene.textures.size()) - 1;
    material.base_color = Eigen::Vector3f(rng.uniform(0.3f, 1.0f), rng.uniform(0.3f, 1.0f), rng.uniform(0.3f, 1.0f));
    scene.materials.push_back(material);
  }
  for (int k = 0; k < 3; ++k) {
    scenes::Material plain;
    plain.base_color = Eigen::Vector3f(0.2f + 0.3f * k, 0.9f - 0.2f * k, 0.5f);
    scene.materials.push_back(plain);
  }
  // Height fields 1.2 m wide in front of the camera, one per material.
  const int materials = static_cast<int>(scene.materials.size());
  for (int m = 2; m < materials; ++m) {
    scenes::Mesh mesh;
    mesh.name = "field" + std::to_string(m);
    const int n = 7;
    const float x0 = -3.0f + 0.75f * (m - 2), z0 = -2.0f - 0.5f * (m % 3);
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const float x = x0 + 0.2f * i, z = z0 - 0.2f * j;
        const float y = 0.4f + 0.15f * std::sin(3.0f * x + m) * std::cos(2.0f * z);
        mesh.positions.push_back(Eigen::Vector3f(x, y, z));
        Eigen::Vector3f normal(rng.uniform(-0.5f, 0.5f), 1.0f, rng.uniform(-0.5f, 0.5f));
        if ((i + j + m) % 11 == 0) normal = Eigen::Vector3f::Zero();  // degenerate
        if ((i * j + m) % 13 == 0) normal = -normal;                 // facing away
        mesh.normals.push_back(normal);
        mesh.uvs.push_back(Eigen::Vector2f(rng.uniform(-3.0f, 4.0f), rng.uniform(-3.0f, 4.0f)));
      }
    }
    for (int j = 0; j + 1 < n; ++j) {
      for (int i = 0; i + 1 < n; ++i) {
        const int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
        mesh.triangles.push_back(Eigen::Vector3i(a, c, b));
        mesh.triangles.push_back(Eigen::Vector3i(b, c, d));
      }
    }
    if (m % 4 == 0) mesh.normals.clear();  // flat-shaded
    if (m % 5 == 0) mesh.uvs.clear();      // textured material without uvs: the base colour
    mesh.material = m;
    mesh.semantic = SemanticClass::kObstacle;
    mesh.instance = 20 + m;
    scene.meshes.push_back(mesh);
  }
  return scene;
}

// The SIMD shading (RenderOptions::simd, AVX2) writes exactly the scalar
// shading's bytes in every buffer: every buffer set the sensors use and the
// full render, colour with two lights (one from below, one saturating) and
// without, whole and partial tiles, distorted and not.
TEST(RaycasterTest, SimdShadingGivesTheScalarShadingsBytes) {
  if (!CpuHasAvx2()) GTEST_SKIP() << "this CPU has no AVX2: only the scalar shading runs";
  const scenes::Scene scene = ShadingScene();
  RayCaster caster(scene);
  const uint32_t ir_set = kBufferPointInCamera | kBufferNormalInCamera | kBufferIrAlbedo | kBufferMaterialFlags | kBufferVisible;
  const std::vector<uint32_t> masks = {0u, ir_set, kAllBuffers, kBufferAlbedo, kBufferNormal | kBufferNormalInCamera,
                                       kGroundTruthBuffers | kBufferPointInCamera};
  int colour_checked = 0;
  for (bool distorted : {false, true}) {
    for (const core::PinholeCamera& base : {SmallCamera(distorted)}) {
      for (int width : {base.width, 64}) {  // 96 x 72 has partial tiles; 64 x 72 is whole tiles
        core::PinholeCamera camera = base;
        camera.width = width;
        camera.cx = (width - 1) / 2.0;
        for (const core::Rigid3d& pose : {CameraPose(Eigen::Vector3d(0.3, 1.1, 0.5), 8, -20, 2),
                                          CameraPose(Eigen::Vector3d(-1.5, 1.4, 0.0), -12, -35, -4)}) {
          for (uint32_t mask : masks) {
            for (int lighting = 0; lighting < 3; ++lighting) {
              SCOPED_TRACE("mask " + std::to_string(mask) + " lighting " + std::to_string(lighting) + " width " +
                           std::to_string(width) + (distorted ? " distorted" : ""));
              RenderOptions options;
              options.buffers = mask;
              options.compute_color = lighting > 0;
              options.skip_transparent = mask == ir_set;
              options.visibility_origin_in_world = (pose * Eigen::Vector3d(0.075, 0, 0)).cast<float>();
              if (lighting == 2) {
                options.lights = {Light{}, Light{}};
                options.lights[1].direction_in_world = Eigen::Vector3f(0.1f, 1.0f, -0.3f).normalized();  // from below
                options.lights[0].color = Eigen::Vector3f(1.6f, 0.9f, 2.5f);                             // saturates
                options.ambient = Eigen::Vector3f(0.05f, 0.2f, 0.0f);
              }
              RenderOptions scalar = options;
              scalar.simd = false;
              const RenderBuffers a = caster.Render(camera, pose, options);
              const RenderBuffers b = caster.Render(camera, pose, scalar);
              ExpectSameBuffers(a, b);
              EXPECT_TRUE(SameBytes(a.point_in_camera, b.point_in_camera));
              EXPECT_TRUE(SameBytes(a.normal_in_camera, b.normal_in_camera));
              EXPECT_TRUE(SameBytes(a.visible, b.visible));
              if (options.compute_color) {
                ASSERT_FALSE(a.color_bgr.empty());
                colour_checked += cv::countNonZero(a.color_bgr.reshape(1) == 255) > 0;
              }
            }
          }
        }
      }
    }
  }
  EXPECT_GT(colour_checked, 0);  // some renders saturate
}

TEST(RaycasterTest, BareLoopCountsTheSameHitsAsRender) {
  const scenes::Scene scene = DeterminismScene();
  RayCaster caster(scene);
  const core::PinholeCamera camera = SmallCamera(false);
  const core::Rigid3d pose = CameraPose(Eigen::Vector3d(0.0, 1.0, 0.5), 0, 5);  // sees some sky
  RenderOptions options;
  const RenderBuffers out = caster.Render(camera, pose, options);
  const int hits = cv::countNonZero(out.mesh_id >= 0);
  EXPECT_GT(hits, 100);
  EXPECT_LT(hits, camera.width * camera.height);
  EXPECT_EQ(caster.BareIntersectLoop(camera, pose), hits);
}

TEST(RaycasterTest, BadMeshIsRefused) {
  scenes::Scene scene;
  testing::AddFloor(&scene, 0.0f, -1, 1, -1, 1);
  scene.meshes[0].triangles.push_back(Eigen::Vector3i(0, 1, 9));
  EXPECT_THROW(RayCaster caster(scene), std::runtime_error);
}

}  // namespace
}  // namespace wheelsight::sim
