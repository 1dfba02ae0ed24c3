// LoadScene on valid files: geometry, transforms, topology, materials,
// classes, instances, hazards, containers.
#include "scenes/scene_loader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "core/check.h"
#include "tests/scenes/gltf_test_util.h"

namespace wheelsight::scenes {
namespace {

using testing::Bytes;
using testing::GltfBuilder;
using testing::json;
using testing::MinimalTriangle;
using testing::TempDir;

void ExpectNear(const Eigen::Vector3f& actual, const Eigen::Vector3d& expected, double tolerance = 1e-6) {
  EXPECT_LE((actual.cast<double>() - expected).norm(), tolerance) << "actual " << actual.transpose()
                                                                   << " expected " << expected.transpose();
}

Eigen::Vector3f FaceNormal(const Mesh& mesh, const Eigen::Vector3i& t) {
  return (mesh.positions[t[1]] - mesh.positions[t[0]]).cross(mesh.positions[t[2]] - mesh.positions[t[0]]);
}

Bytes EncodePng(const cv::Mat& bgr) {
  std::vector<uchar> png;
  cv::imencode(".png", bgr, png);
  return Bytes(png.begin(), png.end());
}

// 2x2 BGR image: red, green / blue, white (as RGB).
cv::Mat QuadImage() {
  cv::Mat bgr(2, 2, CV_8UC3);
  bgr.at<cv::Vec3b>(0, 0) = {0, 0, 255};
  bgr.at<cv::Vec3b>(0, 1) = {0, 255, 0};
  bgr.at<cv::Vec3b>(1, 0) = {255, 0, 0};
  bgr.at<cv::Vec3b>(1, 1) = {255, 255, 255};
  return bgr;
}

TEST(SceneLoader, MinimalTriangle) {
  TempDir dir;
  const Scene scene = LoadScene(dir.Write("s.gltf", MinimalTriangle().Text()));
  ASSERT_EQ(scene.meshes.size(), 1u);
  const Mesh& mesh = scene.meshes[0];
  EXPECT_EQ(mesh.name, "tri");
  ASSERT_EQ(mesh.positions.size(), 3u);
  ExpectNear(mesh.positions[1], {1, 0, 0}, 0);
  ExpectNear(mesh.positions[2], {0, 0, -1}, 0);
  ASSERT_EQ(mesh.triangles.size(), 1u);
  EXPECT_EQ(mesh.triangles[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(mesh.semantic, SemanticClass::kObstacle);
  EXPECT_EQ(mesh.instance, 1);
  EXPECT_EQ(mesh.material, -1);
  EXPECT_TRUE(mesh.normals.empty());
  EXPECT_TRUE(mesh.uvs.empty());
  EXPECT_TRUE(scene.hazards.empty());
  EXPECT_EQ(scene.TriangleCount(), 1u);
}

// Parent: T(1,2,3) R_y(90deg); child: S(2); grandchild: matrix T(1,0,0).
// v -> T R S M v, worked by hand: (0,0,0)->(1,2,1), (1,0,0)->(1,2,-1),
// (0,0,-1)->(-1,2,1).
TEST(SceneLoader, NestedTrsAndMatrixGiveExactWorldPositions) {
  TempDir dir;
  GltfBuilder b;
  const double h = std::sqrt(0.5);
  const int grandchild = b.AddTriangles({0, 0, 0, 1, 0, 0, 0, 0, -1}, {0, 1, 2},
                                        json{{"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 0, 0, 1}}}, false);
  const int child = b.AddNode(json{{"scale", {2, 2, 2}}, {"children", {grandchild}}}, false);
  b.AddNode(json{{"translation", {1, 2, 3}}, {"rotation", {0, h, 0, h}}, {"children", {child}}});
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.meshes.size(), 1u);
  ExpectNear(scene.meshes[0].positions[0], {1, 2, 1});
  ExpectNear(scene.meshes[0].positions[1], {1, 2, -1});
  ExpectNear(scene.meshes[0].positions[2], {-1, 2, 1});
}

TEST(SceneLoader, DeepHierarchyIsWalkedWithoutRecursionLimits) {
  TempDir dir;
  GltfBuilder b;
  constexpr int kDepth = 5000;
  const int leaf = b.AddTriangles({0, 0, 0, 1, 0, 0, 0, 0, -1}, {0, 1, 2}, json::object(), false);
  int below = leaf;
  for (int i = 0; i < kDepth; ++i) {
    below = b.AddNode(json{{"translation", {1, 0, 0}}, {"children", {below}}}, i == kDepth - 1);
  }
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.meshes.size(), 1u);
  ExpectNear(scene.meshes[0].positions[0], {kDepth, 0, 0}, 0);
}

TEST(SceneLoader, NormalsUseInverseTransposeAndAreUnitLength) {
  TempDir dir;
  GltfBuilder b;
  const float r = float(std::sqrt(0.5));
  const int pos = b.AddFloats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  const int nrm = b.AddFloats({r, r, 0, r, r, 0, r, r, 0}, "VEC3");
  const int mesh = b.AddMesh({{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}}}});
  b.AddNode({{"mesh", mesh}, {"scale", {2, 1, 1}}});
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.meshes.size(), 1u);
  ASSERT_EQ(scene.meshes[0].normals.size(), 3u);
  // inverse transpose of diag(2,1,1) is diag(0.5,1,1): (0.5,1,0)/|.|
  const Eigen::Vector3d expected = Eigen::Vector3d(0.5, 1, 0).normalized();
  for (const Eigen::Vector3f& n : scene.meshes[0].normals) ExpectNear(n, expected);
  ExpectNear(scene.meshes[0].positions[1], {2, 0, 0}, 0);
}

TEST(SceneLoader, MirroringTransformKeepsFacesOutward) {
  TempDir dir;
  GltfBuilder plain = MinimalTriangle();
  GltfBuilder mirrored = MinimalTriangle();
  mirrored.doc()["nodes"][0]["scale"] = {-1, 1, 1};
  const Scene a = LoadScene(dir.Write("a.gltf", plain.Text()));
  const Scene m = LoadScene(dir.Write("m.gltf", mirrored.Text()));
  const Eigen::Vector3f na = FaceNormal(a.meshes[0], a.meshes[0].triangles[0]);
  const Eigen::Vector3f nm = FaceNormal(m.meshes[0], m.meshes[0].triangles[0]);
  // The triangle faces +Y; mirroring in x must not turn it to face -Y.
  EXPECT_GT(na.y(), 0);
  EXPECT_GT(nm.y(), 0);
}

class IndexTypeTest : public ::testing::TestWithParam<int> {};

TEST_P(IndexTypeTest, LoadsSameTriangles) {
  TempDir dir;
  GltfBuilder b;
  const std::vector<float> quad = {0, 0, 0, 1, 0, 0, 1, 0, -1, 0, 0, -1};
  json primitive = {{"attributes", {{"POSITION", b.AddFloats(quad, "VEC3")}}}};
  const int component_type = GetParam();
  if (component_type != 0) {
    primitive["indices"] = b.AddIndices({0, 1, 2, 0, 2, 3}, component_type);
  } else {  // no indices: the vertices in order
    primitive["attributes"]["POSITION"] = b.AddFloats({0, 0, 0, 1, 0, 0, 1, 0, -1, 0, 0, 0, 1, 0, -1, 0, 0, -1}, "VEC3");
  }
  b.AddNode({{"mesh", b.AddMesh(primitive)}});
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.meshes.size(), 1u);
  const Mesh& mesh = scene.meshes[0];
  ASSERT_EQ(mesh.triangles.size(), 2u);
  const Eigen::Vector3i second = component_type != 0 ? Eigen::Vector3i(0, 2, 3) : Eigen::Vector3i(3, 4, 5);
  EXPECT_EQ(mesh.triangles[1], second);
  ExpectNear(mesh.positions[mesh.triangles[1][1]], {1, 0, -1}, 0);
  ExpectNear(mesh.positions[mesh.triangles[1][2]], {0, 0, -1}, 0);
}

INSTANTIATE_TEST_SUITE_P(AllIndexTypes, IndexTypeTest, ::testing::Values(0, 5121, 5123, 5125),
                         [](const ::testing::TestParamInfo<int>& info) {
                           switch (info.param) {
                             case 5121: return std::string("u8");
                             case 5123: return std::string("u16");
                             case 5125: return std::string("u32");
                           }
                           return std::string("none");
                         });

TEST(SceneLoader, TriangleStripAlternatesWinding) {
  TempDir dir;
  GltfBuilder b;
  // Zig-zag strip in the y=0 plane: 4 triangles, all must face +Y.
  b.AddTriangles({0, 0, 0, 1, 0, 0, 0, 0, -1, 1, 0, -1, 0, 0, -2, 1, 0, -2}, {0, 1, 2, 3, 4, 5}, json::object(), true, 5);
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.meshes.size(), 1u);
  const Mesh& mesh = scene.meshes[0];
  ASSERT_EQ(mesh.triangles.size(), 4u);
  EXPECT_EQ(mesh.triangles[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(mesh.triangles[1], Eigen::Vector3i(1, 3, 2));
  EXPECT_EQ(mesh.triangles[2], Eigen::Vector3i(2, 3, 4));
  EXPECT_EQ(mesh.triangles[3], Eigen::Vector3i(3, 5, 4));
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3f n = FaceNormal(mesh, t);
    EXPECT_NEAR(n.y(), 1.0f, 1e-6) << t.transpose();
  }
}

TEST(SceneLoader, TriangleFanAroundFirstVertex) {
  TempDir dir;
  GltfBuilder b;
  b.AddTriangles({0, 0, 0, 1, 0, 0, 1, 0, -1, 0, 0, -1, -1, 0, -1}, {}, json::object(), true, 6);
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.meshes.size(), 1u);
  const Mesh& mesh = scene.meshes[0];
  ASSERT_EQ(mesh.triangles.size(), 3u);
  EXPECT_EQ(mesh.triangles[0], Eigen::Vector3i(1, 2, 0));
  EXPECT_EQ(mesh.triangles[2], Eigen::Vector3i(3, 4, 0));
  for (const Eigen::Vector3i& t : mesh.triangles) EXPECT_GT(FaceNormal(mesh, t).y(), 0.0f);
}

TEST(SceneLoader, DegenerateTrianglesAreDropped) {
  TempDir dir;
  GltfBuilder b;
  b.AddTriangles({0, 0, 0, 1, 0, 0, 0, 0, -1}, {0, 0, 1, 0, 1, 2, 2, 2, 2});
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.TriangleCount(), 1u);
  EXPECT_EQ(scene.meshes[0].triangles[0], Eigen::Vector3i(0, 1, 2));
}

TEST(SceneLoader, ByteStrideAndAccessorByteOffsetAreHonoured) {
  TempDir dir;
  GltfBuilder b;
  // Interleaved position, normal (24-byte stride), after 8 bytes of padding.
  std::vector<float> data = {-7, -7};
  const float vertices[3][6] = {{0, 0, 0, 0, 1, 0}, {1, 0, 0, 0, 1, 0}, {0, 0, -1, 0, 1, 0}};
  for (const auto& v : vertices) data.insert(data.end(), v, v + 6);
  const int view = b.AddView(testing::ToBytes(data), 24);
  const int pos = b.AddAccessor(view, 5126, 3, "VEC3", 8);
  const int nrm = b.AddAccessor(view, 5126, 3, "VEC3", 20);
  b.AddNode({{"mesh", b.AddMesh({{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}}}})}});
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.meshes.size(), 1u);
  ExpectNear(scene.meshes[0].positions[1], {1, 0, 0}, 0);
  ExpectNear(scene.meshes[0].positions[2], {0, 0, -1}, 0);
  ASSERT_EQ(scene.meshes[0].normals.size(), 3u);
  ExpectNear(scene.meshes[0].normals[2], {0, 1, 0}, 0);
}

TEST(SceneLoader, FloatAndNormalizedIntegerUvs) {
  TempDir dir;
  GltfBuilder b;
  const int pos = b.AddFloats({0, 0, 0, 1, 0, 0, 0, 0, -1}, "VEC3");
  const std::vector<uint16_t> uv16 = {0, 0, 65535, 0, 0, 32768};
  const int uv = b.AddAccessor(b.AddView(testing::ToBytes(uv16)), 5123, 3, "VEC2", 0, true);
  b.AddNode({{"mesh", b.AddMesh({{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv}}}})}});
  const int pos2 = b.AddFloats({0, 0, 0, 1, 0, 0, 0, 0, -1}, "VEC3");
  const int uv2 = b.AddFloats({0.25f, 0.5f, 1.5f, -2.0f, 0, 1}, "VEC2");
  b.AddNode({{"mesh", b.AddMesh({{"attributes", {{"POSITION", pos2}, {"TEXCOORD_0", uv2}}}})}});
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.meshes.size(), 2u);
  ASSERT_EQ(scene.meshes[0].uvs.size(), 3u);
  EXPECT_FLOAT_EQ(scene.meshes[0].uvs[1].x(), 1.0f);
  EXPECT_NEAR(scene.meshes[0].uvs[2].y(), 32768.0 / 65535.0, 1e-7);
  EXPECT_EQ(scene.meshes[1].uvs[1], Eigen::Vector2f(1.5f, -2.0f));
}

TEST(SceneLoader, ExternalBufferAndImageInsideTheFolder) {
  TempDir dir;
  GltfBuilder b = MinimalTriangle();
  b.doc()["images"] = {{{"uri", "tex/quad%20image.png"}}};
  b.doc()["samplers"] = {{{"magFilter", 9728}, {"wrapS", 33071}, {"wrapT", 33648}}};
  b.doc()["textures"] = {{{"source", 0}, {"sampler", 0}}};
  b.doc()["materials"] = {{{"name", "tiles"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  b.doc()["meshes"][0]["primitives"][0]["material"] = 0;
  json doc = b.doc();
  doc["buffers"] = {{{"byteLength", b.bin().size()}, {"uri", "data/mesh.bin"}}};
  dir.Write("data/mesh.bin", b.bin());
  dir.Write("tex/quad image.png", EncodePng(QuadImage()));
  const Scene scene = LoadScene(dir.Write("s.gltf", doc.dump()));
  ASSERT_EQ(scene.meshes.size(), 1u);
  ExpectNear(scene.meshes[0].positions[2], {0, 0, -1}, 0);
  ASSERT_EQ(scene.materials.size(), 1u);
  EXPECT_EQ(scene.meshes[0].material, 0);
  ASSERT_EQ(scene.materials[0].texture, 0);
  ASSERT_EQ(scene.textures.size(), 1u);
  const Texture& t = scene.textures[0];
  ASSERT_EQ(t.rgb.type(), CV_8UC3);
  ASSERT_EQ(t.rgb.size(), cv::Size(2, 2));
  EXPECT_EQ(t.rgb.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 0, 0));  // red, in RGB order
  EXPECT_EQ(t.rgb.at<cv::Vec3b>(1, 0), cv::Vec3b(0, 0, 255));  // blue
  EXPECT_EQ(t.wrap_s, WrapMode::kClampToEdge);
  EXPECT_EQ(t.wrap_t, WrapMode::kMirroredRepeat);
  EXPECT_TRUE(t.nearest);
}

TEST(SceneLoader, EmbeddedImageDefaultsToRepeatLinear) {
  TempDir dir;
  GltfBuilder b = MinimalTriangle();
  b.doc()["images"] = {{{"uri", testing::DataUri(EncodePng(QuadImage()), "image/png")}}};
  b.doc()["textures"] = {{{"source", 0}}};
  b.doc()["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.textures.size(), 1u);
  EXPECT_EQ(scene.textures[0].rgb.at<cv::Vec3b>(0, 1), cv::Vec3b(0, 255, 0));
  EXPECT_EQ(scene.textures[0].wrap_s, WrapMode::kRepeat);
  EXPECT_FALSE(scene.textures[0].nearest);
}

TEST(SceneLoader, GlbRoundTripMatchesGltf) {
  TempDir dir;
  GltfBuilder b;
  b.AddTriangles({0, 0, 0, 1, 0, 0, 0, 0, -1}, {0, 1, 2}, json{{"translation", {0.5, 0, 0}}});
  const int image_view = b.AddView(EncodePng(QuadImage()));
  b.doc()["images"] = {{{"bufferView", image_view}, {"mimeType", "image/png"}}};
  b.doc()["textures"] = {{{"source", 0}}};
  b.doc()["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}, {"baseColorFactor", {0.5, 0.25, 1, 1}}}}}};
  b.doc()["meshes"][0]["primitives"][0]["material"] = 0;
  const Scene from_gltf = LoadScene(dir.Write("s.gltf", b.Text()));
  const Scene from_glb = LoadScene(dir.Write("s.glb", b.Glb()));
  ASSERT_EQ(from_glb.meshes.size(), 1u);
  EXPECT_EQ(from_glb.meshes[0].positions, from_gltf.meshes[0].positions);
  EXPECT_EQ(from_glb.meshes[0].triangles, from_gltf.meshes[0].triangles);
  ExpectNear(from_glb.meshes[0].positions[1], {1.5, 0, 0}, 0);
  ASSERT_EQ(from_glb.textures.size(), 1u);
  EXPECT_EQ(cv::norm(from_glb.textures[0].rgb, from_gltf.textures[0].rgb, cv::NORM_INF), 0.0);
  EXPECT_EQ(from_glb.materials[0].base_color, Eigen::Vector3f(0.5f, 0.25f, 1.0f));
  EXPECT_NE(from_glb.sha256, from_gltf.sha256);
}

TEST(SceneLoader, ClassesAreInheritedUnlessOverridden) {
  TempDir dir;
  GltfBuilder b;
  const std::vector<float> tri = {0, 0, 0, 1, 0, 0, 0, 0, -1};
  const int inherits = b.AddTriangles(tri, {}, json{{"name", "inherits"}}, false);
  const int overrides = b.AddTriangles(tri, {}, json{{"name", "overrides"}, {"extras", {{"class", "floor"}}}}, false);
  const int deep = b.AddTriangles(tri, {}, json{{"name", "deep"}}, false);
  const int middle = b.AddNode(json{{"children", {deep}}}, false);
  b.AddNode(json{{"name", "room"}, {"extras", {{"class", "wall"}}}, {"children", {inherits, overrides, middle}}});
  b.AddTriangles(tri, {}, json{{"name", "plain"}});
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.meshes.size(), 4u);
  std::map<std::string, SemanticClass> by_name;
  for (const Mesh& m : scene.meshes) by_name[m.name] = m.semantic;
  EXPECT_EQ(by_name["inherits"], SemanticClass::kWall);
  EXPECT_EQ(by_name["overrides"], SemanticClass::kFloor);
  EXPECT_EQ(by_name["deep"], SemanticClass::kWall);
  EXPECT_EQ(by_name["plain"], SemanticClass::kObstacle);
}

TEST(SceneLoader, AllContractClassNamesParse) {
  TempDir dir;
  const std::vector<std::pair<std::string, SemanticClass>> classes = {
      {"floor", SemanticClass::kFloor},   {"wall", SemanticClass::kWall},           {"ceiling", SemanticClass::kCeiling},
      {"stairs", SemanticClass::kStairs}, {"door", SemanticClass::kDoor},           {"door_frame", SemanticClass::kDoorFrame},
      {"ramp", SemanticClass::kRamp},     {"obstacle", SemanticClass::kObstacle},   {"glass", SemanticClass::kGlass}};
  GltfBuilder b;
  for (const auto& c : classes) b.AddTriangles({0, 0, 0, 1, 0, 0, 0, 0, -1}, {}, json{{"extras", {{"class", c.first}}}});
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.meshes.size(), classes.size());
  for (size_t i = 0; i < classes.size(); ++i) EXPECT_EQ(scene.meshes[i].semantic, classes[i].second) << classes[i].first;
}

TEST(SceneLoader, InstancesGroupAndDefaultsNeverCollide) {
  TempDir dir;
  GltfBuilder b;
  const std::vector<float> tri = {0, 0, 0, 1, 0, 0, 0, 0, -1};
  b.AddTriangles(tri, {}, json{{"name", "default_a"}});
  b.AddTriangles(tri, {}, json{{"name", "chair_seat"}, {"extras", {{"instance", 1}}}});
  b.AddTriangles(tri, {}, json{{"name", "chair_back"}, {"extras", {{"instance", 1.0}}}});
  const int leg = b.AddTriangles(tri, {}, json{{"name", "table_leg"}}, false);
  b.AddNode(json{{"name", "table"}, {"extras", {{"instance", 2}}}, {"children", {leg}}});
  b.AddTriangles(tri, {}, json{{"name", "default_b"}});
  // One mesh with two primitives is still one node: one instance.
  json prim = {{"attributes", {{"POSITION", b.AddFloats(tri, "VEC3")}}}};
  b.doc()["meshes"].push_back({{"primitives", {prim, prim}}});
  b.AddNode(json{{"name", "two_prims"}, {"mesh", int(b.doc()["meshes"].size()) - 1}});
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  std::map<std::string, int> id;
  for (const Mesh& m : scene.meshes) id[m.name] = m.instance;
  EXPECT_EQ(id["chair_seat"], 1);
  EXPECT_EQ(id["chair_back"], 1);
  EXPECT_EQ(id["table_leg"], 2);
  EXPECT_EQ(id["default_a"], 3);
  EXPECT_EQ(id["default_b"], 4);
  EXPECT_EQ(id["two_prims#0"], 5);
  EXPECT_EQ(id["two_prims#1"], 5);
}

TEST(SceneLoader, MaterialFactorsAndExtras) {
  TempDir dir;
  GltfBuilder b = MinimalTriangle();
  b.doc()["materials"] = {
      {{"name", "plain"}},
      {{"name", "glass"},
       {"pbrMetallicRoughness", {{"baseColorFactor", {0.2, 0.4, 0.6, 0.3}}}},
       {"extras", {{"ir_albedo", 0.35}, {"specular", true}, {"transparent", true}, {"blender_note", "ignored"}}}}};
  b.doc()["meshes"][0]["primitives"][0]["material"] = 1;
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.materials.size(), 2u);
  const Material& plain = scene.materials[0];
  EXPECT_EQ(plain.base_color, Eigen::Vector3f::Ones());
  EXPECT_FALSE(plain.specular);
  EXPECT_FALSE(plain.transparent);
  EXPECT_LT(plain.ir_albedo, 0.0f);
  EXPECT_NEAR(plain.IrAlbedo(), 1.0f, 1e-6);
  const Material& glass = scene.materials[1];
  EXPECT_EQ(glass.name, "glass");
  EXPECT_EQ(glass.base_color, Eigen::Vector3f(0.2f, 0.4f, 0.6f));
  EXPECT_FLOAT_EQ(glass.ir_albedo, 0.35f);
  EXPECT_FLOAT_EQ(glass.IrAlbedo(), 0.35f);
  EXPECT_TRUE(glass.specular);
  EXPECT_TRUE(glass.transparent);
  EXPECT_EQ(glass.texture, -1);
  EXPECT_EQ(scene.meshes[0].material, 1);
}

TEST(SceneLoader, HazardsOfEveryTypeAreParsed) {
  TempDir dir;
  GltfBuilder b = MinimalTriangle();
  b.doc()["scenes"][0]["extras"]["hazards"] = {
      {{"type", "drop_off"}, {"edge", {{-1, 0, -3}, {1, 0, -3}}}, {"depth", 0.5}},
      {{"type", "stairs_up"}, {"edge", {{-1, 0, -5}, {1, 0, -5}}}, {"steps", 4}, {"rise", 0.17}, {"run", 0.28}},
      {{"type", "stairs_down"}, {"edge", {{-1, 0, -6}, {1, 0, -6}}}, {"steps", 3}, {"rise", 0.18}, {"run", 0.3}},
      {{"type", "door_open"}, {"posts", {{-0.45, 0, -8}, {0.45, 0, -8}}}, {"height", 2.0}, {"name", "kitchen"}},
      {{"type", "door_closed"}, {"posts", {{2, 0, -8}, {2.9, 0, -8}}}, {"height", 2.1}},
      {{"type", "ramp"}, {"edge", {{-1, 0, -10}, {1, 0, -10}}}, {"slope_deg", 4.8}}};
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.hazards.size(), 6u);
  const Hazard& drop = scene.hazards[0];
  EXPECT_EQ(drop.type, HazardType::kDropOff);
  EXPECT_EQ(drop.id, 0);
  EXPECT_EQ(drop.a, Eigen::Vector3d(-1, 0, -3));
  EXPECT_EQ(drop.b, Eigen::Vector3d(1, 0, -3));
  EXPECT_EQ(drop.depth_m, 0.5);
  const Hazard& up = scene.hazards[1];
  EXPECT_EQ(up.type, HazardType::kStairsUp);
  EXPECT_EQ(up.steps, 4);
  EXPECT_EQ(up.rise_m, 0.17);
  EXPECT_EQ(up.run_m, 0.28);
  EXPECT_EQ(scene.hazards[2].type, HazardType::kStairsDown);
  EXPECT_EQ(scene.hazards[2].steps, 3);
  EXPECT_EQ(scene.hazards[3].type, HazardType::kDoorOpen);
  EXPECT_EQ(scene.hazards[3].height_m, 2.0);
  EXPECT_EQ(scene.hazards[3].b, Eigen::Vector3d(0.45, 0, -8));
  EXPECT_EQ(scene.hazards[4].type, HazardType::kDoorClosed);
  EXPECT_EQ(scene.hazards[5].type, HazardType::kRamp);
  EXPECT_EQ(scene.hazards[5].slope_deg, 4.8);
  EXPECT_EQ(scene.hazards[5].id, 5);
}

TEST(SceneLoader, DefaultSceneIsChosen) {
  TempDir dir;
  GltfBuilder b = MinimalTriangle();
  const int other = b.AddTriangles({5, 0, 0, 6, 0, 0, 5, 0, -1}, {}, json{{"name", "other"}}, false);
  b.doc()["scenes"].push_back({{"nodes", {other}}, {"extras", {{"hazards", json::array()}}}});
  b.doc()["scene"] = 1;
  const Scene scene = LoadScene(dir.Write("s.gltf", b.Text()));
  ASSERT_EQ(scene.meshes.size(), 1u);
  EXPECT_EQ(scene.meshes[0].name, "other");
  b.doc().erase("scene");  // absent: scene 0
  const Scene first = LoadScene(dir.Write("t.gltf", b.Text()));
  ASSERT_EQ(first.meshes.size(), 1u);
  EXPECT_EQ(first.meshes[0].name, "tri");
}

// A file laid out the way Blender's glTF exporter (3.x/4.x) writes it: Y-up
// data, "Custom Properties" as extras on nodes and the scene, material
// extensions Blender adds (KHR_materials_specular / _ior / emissive_strength),
// interleaving-free buffer views with targets, accessor min/max, a camera and
// a light node, uint16 indices, TEXCOORD_0, doubleSided, a PNG by file name.
TEST(SceneLoader, BlenderStyleExportLoads) {
  TempDir dir;
  GltfBuilder b;
  const int pos = b.AddFloats({-2, 0, 2, 2, 0, 2, -2, 0, -2, 2, 0, -2}, "VEC3");
  b.doc()["accessors"][pos]["min"] = {-2, 0, -2};
  b.doc()["accessors"][pos]["max"] = {2, 0, 2};
  const int nrm = b.AddFloats({0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0}, "VEC3");
  const int uv = b.AddFloats({0, 1, 1, 1, 0, 0, 1, 0}, "VEC2");
  const int idx = b.AddIndices({0, 1, 3, 0, 3, 2}, 5123);
  for (int v = 0; v < 3; ++v) b.doc()["bufferViews"][v]["target"] = 34962;
  b.doc()["bufferViews"][3]["target"] = 34963;
  json& doc = b.doc();
  doc["asset"] = {{"generator", "Khronos glTF Blender I/O v4.1.63"}, {"version", "2.0"}};
  doc["extensionsUsed"] = {"KHR_materials_specular", "KHR_materials_ior", "KHR_materials_emissive_strength",
                           "KHR_lights_punctual"};
  doc["extensions"] = {{"KHR_lights_punctual", {{"lights", {{{"color", {1, 1, 1}}, {"intensity", 543.5}, {"type", "point"}, {"name", "Light"}}}}}}};
  doc["scenes"][0]["name"] = "Scene";
  doc["scenes"][0]["extras"] = {{"hazards", {{{"type", "drop_off"}, {"edge", {{-2, 0, -2}, {2, 0, -2}}}, {"depth", 0.3}}}}};
  doc["meshes"] = {{{"name", "Plane"},
                    {"primitives", {{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}},
                                     {"indices", idx},
                                     {"material", 0}}}}}};
  doc["materials"] = {{{"doubleSided", true},
                       {"extensions", {{"KHR_materials_specular", {{"specularColorFactor", {1, 1, 1}}}},
                                       {"KHR_materials_ior", {{"ior", 1.45}}},
                                       {"KHR_materials_emissive_strength", {{"emissiveStrength", 1}}}}},
                       {"name", "Carpet"},
                       {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}, {"metallicFactor", 0}, {"roughnessFactor", 0.5}}},
                       {"extras", {{"ir_albedo", 0.6}}}}};
  doc["textures"] = {{{"sampler", 0}, {"source", 0}}};
  doc["samplers"] = {{{"magFilter", 9729}, {"minFilter", 9987}}};
  doc["images"] = {{{"mimeType", "image/png"}, {"name", "carpet"}, {"uri", "carpet.png"}}};
  doc["cameras"] = {{{"name", "Camera"}, {"type", "perspective"}, {"perspective", {{"aspectRatio", 1.7777}, {"yfov", 0.4}, {"zfar", 100}, {"znear", 0.1}}}}};
  doc["nodes"] = {
      {{"mesh", 0}, {"name", "Floor"}, {"extras", {{"class", "floor"}, {"instance", 3}}}, {"translation", {0, 0, -1}}},
      {{"name", "Light"}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}},
       {"rotation", {-0.28416627645492554, 0.7269423007965088, 0.34203392267227173, 0.5232754945755005}},
       {"translation", {4.076245307922363, 5.903861999511719, -1.0054539442062378}}},
      {{"camera", 0}, {"name", "Camera"}, {"rotation", {-0.20997442305088043, 0.3857114911079407, 0.0891387015581131, 0.8940421938896179}},
       {"translation", {7.358891487121582, 4.958309173583984, 6.925790786743164}}}};
  doc["scenes"][0]["nodes"] = {0, 1, 2};
  dir.Write("carpet.png", EncodePng(QuadImage()));
  json out = b.Json();
  const std::string bin_name = "Floor scene.bin";
  dir.Write(bin_name, b.bin());
  out["buffers"] = {{{"byteLength", b.bin().size()}, {"uri", "Floor%20scene.bin"}}};
  const Scene scene = LoadScene(dir.Write("blender.gltf", out.dump(4)));
  ASSERT_EQ(scene.meshes.size(), 1u);
  const Mesh& floor = scene.meshes[0];
  EXPECT_EQ(floor.name, "Floor");
  EXPECT_EQ(floor.semantic, SemanticClass::kFloor);
  EXPECT_EQ(floor.instance, 3);
  ExpectNear(floor.positions[2], {-2, 0, -3}, 0);
  EXPECT_EQ(floor.triangles.size(), 2u);
  ASSERT_EQ(floor.uvs.size(), 4u);
  ASSERT_EQ(floor.normals.size(), 4u);
  // Both triangles face +Y (Blender writes counter-clockwise faces).
  for (const Eigen::Vector3i& t : floor.triangles) EXPECT_GT(FaceNormal(floor, t).y(), 0.0f);
  EXPECT_FLOAT_EQ(scene.materials[0].IrAlbedo(), 0.6f);
  ASSERT_EQ(scene.hazards.size(), 1u);
  EXPECT_EQ(scene.hazards[0].depth_m, 0.3);
  const Eigen::Vector3f lo = scene.BoundsMin(), hi = scene.BoundsMax();
  ExpectNear(lo, {-2, 0, -3}, 0);
  ExpectNear(hi, {2, 0, 1}, 0);
}

TEST(SceneLoader, RequiredMaterialExtensionIsAccepted) {
  TempDir dir;
  GltfBuilder b = MinimalTriangle();
  b.doc()["extensionsUsed"] = {"KHR_materials_unlit"};
  b.doc()["extensionsRequired"] = {"KHR_materials_unlit"};
  EXPECT_EQ(LoadScene(dir.Write("s.gltf", b.Text())).TriangleCount(), 1u);
}

}  // namespace
}  // namespace wheelsight::scenes
