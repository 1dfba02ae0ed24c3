// Procedural scene builder: valid glTF (checked three ways: our own decoding
// of the buffer, tinygltf, scenes::LoadScene), classes and hazards where the
// geometry is (checked by casting rays into the loaded triangles), byte
// determinism, the shipped suite equal to a rebuild, trajectories that drive
// at wheelchair speed without collisions and stop where they should.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include "core/check.h"
#include "scenes/gltf_writer.h"
#include "scenes/procedural_texture.h"
#include "scenes/scene_builder.h"
#include "scenes/scene_loader.h"

namespace wheelsight::scenes {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kPi = 3.14159265358979323846;

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("ws_scene_builder_" + name + "_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

SceneSpec Spec(SceneType type, std::map<std::string, double> params = {}) {
  SceneSpec s;
  s.type = type;
  s.params = std::move(params);
  return s;
}

// Builds are deterministic, so tests share them (keeps the suite fast).
const BuiltScene& Built(const SceneSpec& spec) {
  static std::map<std::string, BuiltScene> cache;
  std::string key = SceneTypeName(spec.type);
  for (const auto& [k, v] : spec.params) key += " " + k + "=" + std::to_string(v);
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, BuildScene(spec)).first;
  return it->second;
}

// ---- our own decoding of the embedded buffer (independent of any loader)

struct Decoded {
  std::vector<Eigen::Vector3f> positions, normals;
  std::vector<Eigen::Vector2f> uvs;
  std::vector<uint32_t> indices;
};

std::vector<uint8_t> DecodeDataUri(const std::string& uri, const std::string& mime) {
  const std::string prefix = "data:" + mime + ";base64,";
  EXPECT_EQ(uri.rfind(prefix, 0), 0u) << uri.substr(0, 40);
  std::vector<uint8_t> bytes;
  EXPECT_TRUE(Base64Decode(uri.substr(prefix.size()), &bytes));
  return bytes;
}

template <typename T>
std::vector<T> ReadAccessor(const json& gltf, const std::vector<uint8_t>& buffer, int accessor_index, int components) {
  const json& acc = gltf["accessors"][accessor_index];
  const json& view = gltf["bufferViews"][acc["bufferView"].get<int>()];
  const size_t offset = view["byteOffset"].get<size_t>() + acc.value("byteOffset", size_t{0});
  const size_t count = acc["count"].get<size_t>() * components;
  EXPECT_LE(offset + count * sizeof(T), buffer.size());
  EXPECT_LE(acc.value("byteOffset", size_t{0}) + count * sizeof(T), view["byteLength"].get<size_t>());
  EXPECT_EQ(offset % sizeof(T), 0u);
  std::vector<T> out(count);
  std::memcpy(out.data(), buffer.data() + offset, count * sizeof(T));
  return out;
}

Decoded DecodePrimitive(const json& gltf, const std::vector<uint8_t>& buffer, const json& prim) {
  Decoded d;
  const json& attributes = prim["attributes"];
  const int pos = attributes["POSITION"], nrm = attributes["NORMAL"], uv = attributes["TEXCOORD_0"];
  EXPECT_EQ(gltf["accessors"][pos]["componentType"], 5126);
  const std::vector<float> p = ReadAccessor<float>(gltf, buffer, pos, 3);
  const std::vector<float> n = ReadAccessor<float>(gltf, buffer, nrm, 3);
  const std::vector<float> t = ReadAccessor<float>(gltf, buffer, uv, 2);
  for (size_t i = 0; i + 2 < p.size(); i += 3) d.positions.emplace_back(p[i], p[i + 1], p[i + 2]);
  for (size_t i = 0; i + 2 < n.size(); i += 3) d.normals.emplace_back(n[i], n[i + 1], n[i + 2]);
  for (size_t i = 0; i + 1 < t.size(); i += 2) d.uvs.emplace_back(t[i], t[i + 1]);
  // POSITION min/max are required by the spec and must be exact.
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = Eigen::Vector3f::Constant(-1e30f);
  for (const auto& v : d.positions) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(gltf["accessors"][pos]["min"][k].get<double>(), double{lo[k]});
    EXPECT_EQ(gltf["accessors"][pos]["max"][k].get<double>(), double{hi[k]});
  }
  const json& ia = gltf["accessors"][prim["indices"].get<int>()];
  if (ia["componentType"] == 5123) {
    for (uint16_t i : ReadAccessor<uint16_t>(gltf, buffer, prim["indices"], 1)) d.indices.push_back(i);
  } else {
    EXPECT_EQ(ia["componentType"], 5125);
    d.indices = ReadAccessor<uint32_t>(gltf, buffer, prim["indices"], 1);
  }
  return d;
}

// Checks the document's structure against docs/scene-format.md and returns
// the number of triangles whose winding agrees with their vertex normals.
void CheckDocument(const json& gltf, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(gltf["asset"]["version"], "2.0");
  EXPECT_FALSE(gltf.contains("extensionsRequired"));
  EXPECT_FALSE(gltf.contains("extensionsUsed"));
  ASSERT_EQ(gltf["buffers"].size(), 1u);
  const std::vector<uint8_t> buffer = DecodeDataUri(gltf["buffers"][0]["uri"], "application/octet-stream");
  EXPECT_EQ(buffer.size(), gltf["buffers"][0]["byteLength"].get<size_t>());
  for (const json& image : gltf.value("images", json::array())) {
    const std::vector<uint8_t> png = DecodeDataUri(image["uri"], "image/png");
    ASSERT_GE(png.size(), 8u);
    EXPECT_EQ(png[1], 'P');
    EXPECT_EQ(png[2], 'N');
    EXPECT_EQ(png[3], 'G');
  }
  for (const json& node : gltf["nodes"]) {
    EXPECT_FALSE(node.contains("matrix") || node.contains("translation") || node.contains("rotation"))
        << "builder bakes world coordinates";
    if (!node.contains("mesh")) continue;
    ASSERT_TRUE(node.contains("extras")) << node["name"];
    SemanticClass c;
    EXPECT_TRUE(ParseClassName(node["extras"]["class"].get<std::string>(), &c)) << node["name"];
    EXPECT_GE(node["extras"]["instance"].get<int>(), 1);
  }
  for (const json& mesh : gltf["meshes"]) {
    for (const json& prim : mesh["primitives"]) {
      EXPECT_EQ(prim["mode"], 4);
      const Decoded d = DecodePrimitive(gltf, buffer, prim);
      ASSERT_EQ(d.normals.size(), d.positions.size());
      ASSERT_EQ(d.uvs.size(), d.positions.size());
      ASSERT_EQ(d.indices.size() % 3, 0u);
      for (const auto& n : d.normals) EXPECT_NEAR(n.norm(), 1.0f, 1e-5f);
      for (size_t t = 0; t < d.indices.size(); t += 3) {
        ASSERT_LT(std::max({d.indices[t], d.indices[t + 1], d.indices[t + 2]}), d.positions.size());
        const Eigen::Vector3f a = d.positions[d.indices[t]], b = d.positions[d.indices[t + 1]],
                              c = d.positions[d.indices[t + 2]];
        const Eigen::Vector3f geometric = (b - a).cross(c - a);
        ASSERT_GT(geometric.norm(), 1e-8f) << mesh["name"] << ": degenerate triangle";
        // Counter-clockwise seen from the side the normal points to.
        EXPECT_GT(geometric.normalized().dot(d.normals[d.indices[t]]), 0.999f) << mesh["name"];
      }
    }
  }
}

// ---- ray casting into a loaded scene (Moller-Trumbore, all triangles)

struct Hit {
  double distance = std::numeric_limits<double>::infinity();
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  SemanticClass semantic = SemanticClass::kNothing;
  int instance = 0;
  std::string name;
};

std::optional<Hit> CastRay(const Scene& scene, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) {
  const Eigen::Vector3d d = direction.normalized();
  Hit best;
  for (const Mesh& mesh : scene.meshes) {
    for (const Eigen::Vector3i& tri : mesh.triangles) {
      const Eigen::Vector3d a = mesh.positions[tri[0]].cast<double>(), b = mesh.positions[tri[1]].cast<double>(),
                            c = mesh.positions[tri[2]].cast<double>();
      const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
      const double det = e1.dot(p);
      if (std::abs(det) < 1e-14) continue;
      const Eigen::Vector3d s = origin - a;
      const double u = s.dot(p) / det;
      if (u < 0.0 || u > 1.0) continue;
      const Eigen::Vector3d q = s.cross(e1);
      const double v = d.dot(q) / det;
      if (v < 0.0 || u + v > 1.0) continue;
      const double t = e2.dot(q) / det;
      if (t > 1e-9 && t < best.distance) {
        best.distance = t;
        best.point = origin + t * d;
        best.normal = e1.cross(e2).normalized();
        best.semantic = mesh.semantic;
        best.instance = mesh.instance;
        best.name = mesh.name;
      }
    }
  }
  if (!std::isfinite(best.distance)) return std::nullopt;
  return best;
}

// Every ray from a point inside the scene hits something (closed geometry)
// and hits a front face (the surface seen is facing the viewer).
void ExpectClosedFrom(const Scene& scene, const Eigen::Vector3d& origin) {
  int rays = 0;
  for (int i = 0; i < 12; ++i) {
    for (int j = 1; j < 12; ++j) {
      const double az = 2.0 * kPi * i / 12.0, el = kPi * j / 12.0 - kPi / 2.0;
      const Eigen::Vector3d dir(std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az));
      const auto hit = CastRay(scene, origin, dir);
      ASSERT_TRUE(hit.has_value()) << "ray " << dir.transpose() << " from " << origin.transpose() << " escapes";
      EXPECT_LT(hit->normal.dot(dir), 0.0) << "back face of " << hit->name << " seen along " << dir.transpose();
      ++rays;
    }
  }
  EXPECT_EQ(rays, 132);
}

Scene WriteAndLoad(const BuiltScene& built, const std::string& name) {
  const fs::path dir = TempDir(name);
  const std::string path = (dir / (name + ".gltf")).string();
  WriteBuiltScene(built, path, "");
  return LoadScene(path);
}

// ---------------------------------------------------------------- tests

TEST(SceneBuilder, DefaultOptionsAreValid) {
  for (SceneType type : AllSceneTypes()) {
    SCOPED_TRACE(SceneTypeName(type));
    const std::vector<SceneParam> params = SceneParams(type);
    std::set<std::string> names;
    for (const SceneParam& p : params) {
      EXPECT_TRUE(names.insert(p.name).second) << "duplicate " << p.name;
      EXPECT_LE(p.min_value, p.default_value) << p.name;
      EXPECT_LE(p.default_value, p.max_value) << p.name;
      EXPECT_FALSE(p.doc.empty()) << p.name;
    }
    EXPECT_NO_THROW(ResolveParams(Spec(type)));
    TextureOptions texture;
    std::string why;
    EXPECT_TRUE(texture.Check(&why)) << why;
  }
}

TEST(SceneBuilder, EveryTypeIsValidGltf) {
  for (SceneType type : AllSceneTypes()) {
    const BuiltScene& built = Built(Spec(type));
    CheckDocument(built.gltf, SceneTypeName(type));
    // tinygltf reads it without errors or warnings.
    tinygltf::TinyGLTF reader;
    tinygltf::Model model;
    std::string err, warn;
    const std::string text = SerializeGltf(built.gltf);
    ASSERT_TRUE(reader.LoadASCIIFromString(&model, &err, &warn, text.data(), static_cast<unsigned>(text.size()), ""))
        << SceneTypeName(type) << ": " << err;
    EXPECT_TRUE(err.empty()) << err;
    EXPECT_TRUE(warn.empty()) << warn;
    EXPECT_EQ(model.nodes.size(), built.gltf["nodes"].size());
    EXPECT_LT(text.size(), 2u * 1024 * 1024) << SceneTypeName(type) << " larger than 2 MB";
  }
}

TEST(SceneBuilder, LoadsThroughSceneLoaderWithClassesAndHazards) {
  const std::map<SceneType, std::set<SemanticClass>> expected = {
      {SceneType::kCorridor, {SemanticClass::kFloor, SemanticClass::kWall, SemanticClass::kCeiling}},
      {SceneType::kDropOff, {SemanticClass::kFloor, SemanticClass::kWall, SemanticClass::kCeiling}},
      {SceneType::kStairs, {SemanticClass::kFloor, SemanticClass::kWall, SemanticClass::kCeiling, SemanticClass::kStairs}},
      {SceneType::kDoor,
       {SemanticClass::kFloor, SemanticClass::kWall, SemanticClass::kCeiling, SemanticClass::kDoor,
        SemanticClass::kDoorFrame}},
      {SceneType::kClutter,
       {SemanticClass::kFloor, SemanticClass::kWall, SemanticClass::kCeiling, SemanticClass::kObstacle}},
      {SceneType::kRamp, {SemanticClass::kFloor, SemanticClass::kWall, SemanticClass::kCeiling, SemanticClass::kRamp}},
      {SceneType::kDrive, {SemanticClass::kFloor, SemanticClass::kWall, SemanticClass::kCeiling}},
  };
  for (SceneType type : AllSceneTypes()) {
    SCOPED_TRACE(SceneTypeName(type));
    const BuiltScene& built = Built(Spec(type));
    const Scene scene = WriteAndLoad(built, SceneTypeName(type));
    std::set<SemanticClass> classes;
    std::set<int> instances;
    for (const Mesh& mesh : scene.meshes) {
      classes.insert(mesh.semantic);
      instances.insert(mesh.instance);
      ASSERT_GE(mesh.material, 0);
      const Material& material = scene.materials[mesh.material];
      if (mesh.semantic == SemanticClass::kFloor || mesh.semantic == SemanticClass::kWall) {
        EXPECT_GE(material.texture, 0) << mesh.name << ": floors and walls are textured for stereo";
      }
      if (material.texture >= 0) {
        EXPECT_GE(material.ir_albedo, 0.0f) << mesh.name << ": textured materials give ir_albedo";
        EXPECT_LE(material.ir_albedo, 1.0f);
        EXPECT_FALSE(mesh.uvs.empty());
      }
    }
    EXPECT_EQ(classes, expected.at(type));
    EXPECT_EQ(instances.size(), built.objects.size());
    size_t triangles = 0;
    for (const BuiltObject& o : built.objects) triangles += o.triangles;
    EXPECT_EQ(scene.TriangleCount(), triangles);
    ASSERT_EQ(scene.hazards.size(), built.hazards.size());
    for (size_t i = 0; i < built.hazards.size(); ++i) {
      const Hazard &got = scene.hazards[i], &want = built.hazards[i];
      EXPECT_EQ(got.type, want.type);
      EXPECT_EQ(got.a, want.a);
      EXPECT_EQ(got.b, want.b);
      EXPECT_EQ(got.depth_m, want.depth_m);
      EXPECT_EQ(got.steps, want.steps);
      EXPECT_EQ(got.rise_m, want.rise_m);
      EXPECT_EQ(got.run_m, want.run_m);
      EXPECT_EQ(got.height_m, want.height_m);
      EXPECT_EQ(got.slope_deg, want.slope_deg);
    }
    // Floor under the start at y = 0.
    const auto down = CastRay(scene, Eigen::Vector3d(0.0, 1.0, 0.0), -Eigen::Vector3d::UnitY());
    ASSERT_TRUE(down.has_value());
    EXPECT_EQ(down->semantic, SemanticClass::kFloor);
    EXPECT_NEAR(down->point.y(), 0.0, 1e-6);
    // Closed where the camera can see: from the camera's start position every ray hits a front face.
    ExpectClosedFrom(scene, Eigen::Vector3d(0.0, 0.9, -0.3));
  }
}

TEST(SceneBuilder, HazardsPerType) {
  const std::map<SceneType, std::vector<HazardType>> expected = {
      {SceneType::kCorridor, {}},
      {SceneType::kDropOff, {HazardType::kDropOff}},
      {SceneType::kStairs, {HazardType::kStairsUp}},
      {SceneType::kDoor, {HazardType::kDoorOpen}},
      {SceneType::kClutter, {}},
      {SceneType::kRamp, {HazardType::kRamp}},
      {SceneType::kDrive, {}},
  };
  for (const auto& [type, hazards] : expected) {
    const BuiltScene& built = Built(Spec(type));
    std::vector<HazardType> got;
    for (const Hazard& h : built.hazards) got.push_back(h.type);
    EXPECT_EQ(got, hazards) << SceneTypeName(type);
    EXPECT_TRUE(built.gltf["scenes"][0]["extras"]["hazards"].is_array());
  }
  EXPECT_EQ(Built(Spec(SceneType::kDoor, {{"open", 0}})).hazards.at(0).type, HazardType::kDoorClosed);
}

TEST(SceneBuilder, DropEdgeLiesOnTheUpperFloorsEnd) {
  for (double drop : {0.40, 0.12}) {
    SCOPED_TRACE(drop);
    const BuiltScene built = BuildScene(Spec(SceneType::kDropOff, {{"drop_m", drop}, {"length_m", 7.5}}));
    const Scene scene = WriteAndLoad(built, "dropoff");
    ASSERT_EQ(scene.hazards.size(), 1u);
    const Hazard& h = scene.hazards[0];
    EXPECT_EQ(h.type, HazardType::kDropOff);
    EXPECT_EQ(h.a, Eigen::Vector3d(-1.0, 0.0, -7.5));
    EXPECT_EQ(h.b, Eigen::Vector3d(1.0, 0.0, -7.5));
    EXPECT_DOUBLE_EQ(h.depth_m, drop);
    const Eigen::Vector3d down = -Eigen::Vector3d::UnitY();
    for (double x : {-0.95, 0.0, 0.95}) {
      const auto before = CastRay(scene, Eigen::Vector3d(x, 1.0, -7.5 + 0.005), down);
      const auto after = CastRay(scene, Eigen::Vector3d(x, 1.0, -7.5 - 0.005), down);
      ASSERT_TRUE(before && after);
      EXPECT_EQ(before->semantic, SemanticClass::kFloor);
      EXPECT_NEAR(before->point.y(), 0.0, 1e-6);
      EXPECT_EQ(after->semantic, SemanticClass::kFloor) << "the lower floor is still floor";
      EXPECT_NEAR(after->point.y(), -drop, 1e-6);
    }
    // The vertical face of the drop is class wall, exactly at the lip, from 0 down to -drop.
    const auto face = CastRay(scene, Eigen::Vector3d(0.0, -drop / 2.0, -9.0), Eigen::Vector3d::UnitZ());
    ASSERT_TRUE(face);
    EXPECT_EQ(face->semantic, SemanticClass::kWall);
    EXPECT_NEAR(face->point.z(), -7.5, 1e-6);
    // The lip spans the corridor: walls at x = +-1 just beyond the edge's ends.
    const auto right = CastRay(scene, Eigen::Vector3d(0.0, 0.5, -7.5), Eigen::Vector3d::UnitX());
    ASSERT_TRUE(right);
    EXPECT_EQ(right->semantic, SemanticClass::kWall);
    EXPECT_NEAR(right->point.x(), h.b.x(), 1e-6);
  }
}

TEST(SceneBuilder, StairsEdgeAtTheFirstRiser) {
  const int steps = 4;
  const double rise = 0.15, run = 0.30;
  const BuiltScene built = BuildScene(
      Spec(SceneType::kStairs, {{"steps", steps}, {"rise_m", rise}, {"run_m", run}, {"width_m", 1.4}, {"length_m", 5.0}}));
  const Scene scene = WriteAndLoad(built, "stairs");
  ASSERT_EQ(scene.hazards.size(), 1u);
  const Hazard& h = scene.hazards[0];
  EXPECT_EQ(h.type, HazardType::kStairsUp);
  EXPECT_EQ(h.a, Eigen::Vector3d(-0.7, 0.0, -5.0));
  EXPECT_EQ(h.b, Eigen::Vector3d(0.7, 0.0, -5.0));
  EXPECT_EQ(h.steps, steps);
  EXPECT_DOUBLE_EQ(h.rise_m, rise);
  EXPECT_DOUBLE_EQ(h.run_m, run);
  // The first riser stands on the edge: a horizontal ray at half its height hits it there.
  const auto riser = CastRay(scene, Eigen::Vector3d(0.3, rise / 2.0, 0.0), -Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(riser);
  EXPECT_EQ(riser->semantic, SemanticClass::kStairs);
  EXPECT_NEAR(riser->point.z(), -5.0, 1e-6);
  EXPECT_NEAR(riser->normal.z(), 1.0, 1e-9);
  // Floor before the edge; each tread at (i + 1) * rise; each riser i at edge - i * run.
  const auto floor = CastRay(scene, Eigen::Vector3d(0.0, 2.0, -5.0 + 0.005), -Eigen::Vector3d::UnitY());
  ASSERT_TRUE(floor);
  EXPECT_EQ(floor->semantic, SemanticClass::kFloor);
  EXPECT_NEAR(floor->point.y(), 0.0, 1e-6);
  for (int i = 0; i < steps; ++i) {
    const auto tread = CastRay(scene, Eigen::Vector3d(0.0, 2.0, -5.0 - (i + 0.5) * run), -Eigen::Vector3d::UnitY());
    ASSERT_TRUE(tread);
    EXPECT_EQ(tread->semantic, SemanticClass::kStairs) << "tread " << i;
    EXPECT_NEAR(tread->point.y(), (i + 1) * rise, 1e-5) << "tread " << i;
    const auto riser_i = CastRay(scene, Eigen::Vector3d(0.0, (i + 0.5) * rise, 0.0), -Eigen::Vector3d::UnitZ());
    ASSERT_TRUE(riser_i);
    EXPECT_NEAR(riser_i->point.z(), -5.0 - i * run, 1e-5) << "riser " << i;
  }
  // The landing beyond is floor, flush with the last tread.
  const auto landing = CastRay(scene, Eigen::Vector3d(0.0, 2.0, -5.0 - steps * run - 0.5), -Eigen::Vector3d::UnitY());
  ASSERT_TRUE(landing);
  EXPECT_EQ(landing->semantic, SemanticClass::kFloor);
  EXPECT_NEAR(landing->point.y(), steps * rise, 1e-5);
}

TEST(SceneBuilder, DoorPostsAreTheJambsAndTheLeafSwings) {
  for (int open : {1, 0}) {
    SCOPED_TRACE(open);
    const double clear = 0.85, offset = 0.2;
    const BuiltScene built = BuildScene(Spec(SceneType::kDoor, {{"open", open}, {"door_width_m", clear},
                                                                {"door_offset_m", offset}, {"room_depth_m", 1.5}}));
    const Scene scene = WriteAndLoad(built, "door");
    ASSERT_EQ(scene.hazards.size(), 1u);
    const Hazard& h = scene.hazards[0];
    EXPECT_EQ(h.type, open ? HazardType::kDoorOpen : HazardType::kDoorClosed);
    EXPECT_NEAR((h.b - h.a).norm(), clear, 1e-9) << "width = distance of the posts";
    EXPECT_DOUBLE_EQ(h.height_m, 2.0);
    EXPECT_EQ(h.a.y(), 0.0);
    EXPECT_NEAR(h.a.z(), -6.0, 1e-12);
    // Inside the doorway, rays sideways hit the jambs' inner faces exactly at the posts.
    const Eigen::Vector3d mid(offset, 1.0, -6.0 - 0.06);
    const auto left = CastRay(scene, mid, -Eigen::Vector3d::UnitX());
    const auto right = CastRay(scene, mid, Eigen::Vector3d::UnitX());
    ASSERT_TRUE(left && right);
    EXPECT_EQ(left->semantic, SemanticClass::kDoorFrame);
    EXPECT_EQ(right->semantic, SemanticClass::kDoorFrame);
    EXPECT_NEAR(left->point.x(), h.a.x(), 1e-6);
    EXPECT_NEAR(right->point.x(), h.b.x(), 1e-6);
    // Lintel at the door height.
    const auto up = CastRay(scene, mid, Eigen::Vector3d::UnitY());
    ASSERT_TRUE(up);
    EXPECT_EQ(up->semantic, SemanticClass::kDoorFrame);
    EXPECT_NEAR(up->point.y(), h.height_m, 1e-6);
    // Straight through the doorway's middle: the leaf when shut, the room's
    // back wall (a depth step of 0.5-2 m behind the posts) when open.
    const auto through = CastRay(scene, Eigen::Vector3d(offset, 1.0, -4.0), -Eigen::Vector3d::UnitZ());
    ASSERT_TRUE(through);
    if (open) {
      EXPECT_EQ(through->semantic, SemanticClass::kWall);
      const double step = -6.0 - through->point.z();
      EXPECT_GE(step, 0.5);
      EXPECT_LE(step, 2.0);
      // The open leaf stands in the room along the hinge jamb, perpendicular to the wall.
      const auto leaf = CastRay(scene, Eigen::Vector3d(offset - clear / 2.0 + 0.1, 1.0, -6.12 - 0.4),
                                -Eigen::Vector3d::UnitX());
      ASSERT_TRUE(leaf);
      EXPECT_EQ(leaf->semantic, SemanticClass::kDoor);
      EXPECT_NEAR(leaf->point.x(), offset - clear / 2.0, 1e-5);
    } else {
      EXPECT_EQ(through->semantic, SemanticClass::kDoor);
      EXPECT_NEAR(through->point.z(), -6.12 - 0.01, 1e-5);
    }
  }
}

TEST(SceneBuilder, RampEdgeAndSlope) {
  const double slope = 6.0;
  const BuiltScene built = BuildScene(Spec(SceneType::kRamp, {{"slope_deg", slope}, {"length_m", 5.0}}));
  const Scene scene = WriteAndLoad(built, "ramp");
  ASSERT_EQ(scene.hazards.size(), 1u);
  const Hazard& h = scene.hazards[0];
  EXPECT_EQ(h.type, HazardType::kRamp);
  EXPECT_EQ(h.a, Eigen::Vector3d(-1.0, 0.0, -5.0));
  EXPECT_DOUBLE_EQ(h.slope_deg, slope);
  const double tan_slope = std::tan(slope * kPi / 180.0);
  for (double d : {0.01, 1.0, 2.9}) {
    const auto hit = CastRay(scene, Eigen::Vector3d(0.2, 2.0, -5.0 - d), -Eigen::Vector3d::UnitY());
    ASSERT_TRUE(hit);
    EXPECT_EQ(hit->semantic, SemanticClass::kRamp);
    EXPECT_NEAR(hit->point.y(), d * tan_slope, 1e-5);
    EXPECT_NEAR(std::acos(hit->normal.y()) * 180.0 / kPi, slope, 1e-3);
  }
  const auto floor = CastRay(scene, Eigen::Vector3d(0.2, 2.0, -5.0 + 0.005), -Eigen::Vector3d::UnitY());
  ASSERT_TRUE(floor);
  EXPECT_EQ(floor->semantic, SemanticClass::kFloor);
  EXPECT_NEAR(floor->point.y(), 0.0, 1e-6);
}

TEST(SceneBuilder, CorridorWallsAndUntexturedVariant) {
  const BuiltScene built = BuildScene(Spec(SceneType::kCorridor, {{"width_m", 1.8}}));
  const Scene scene = WriteAndLoad(built, "corridor");
  for (double z : {-1.0, -8.0}) {
    const auto right = CastRay(scene, Eigen::Vector3d(0.0, 1.0, z), Eigen::Vector3d::UnitX());
    ASSERT_TRUE(right);
    EXPECT_EQ(right->semantic, SemanticClass::kWall);
    EXPECT_NEAR(right->point.x(), 0.9, 1e-6);
  }
  // The side opening (centre z = -5) lets a ray through into the alcove (1.5 m deep).
  const auto alcove = CastRay(scene, Eigen::Vector3d(0.0, 1.0, -5.0), -Eigen::Vector3d::UnitX());
  ASSERT_TRUE(alcove);
  EXPECT_NEAR(alcove->point.x(), -0.9 - 1.5, 1e-6);
  const auto ceiling = CastRay(scene, Eigen::Vector3d(0.0, 1.0, -3.0), Eigen::Vector3d::UnitY());
  ASSERT_TRUE(ceiling);
  EXPECT_EQ(ceiling->semantic, SemanticClass::kCeiling);
  EXPECT_NEAR(ceiling->point.y(), 2.6, 1e-6);

  const Scene white = WriteAndLoad(BuildScene(Spec(SceneType::kCorridor, {{"untextured", 1}})), "corridor_white");
  for (const Mesh& mesh : white.meshes) {
    const Material& m = white.materials[mesh.material];
    if (mesh.semantic == SemanticClass::kWall || mesh.semantic == SemanticClass::kCeiling) {
      EXPECT_EQ(m.texture, -1) << mesh.name;
      EXPECT_GT(m.base_color.minCoeff(), 0.8f) << mesh.name << " is plain white";
    }
    if (mesh.semantic == SemanticClass::kFloor) {
      EXPECT_GE(m.texture, 0) << "floor stays textured";
    }
  }
}

TEST(SceneBuilder, ClutterObjectsAndMultiPartInstances) {
  const BuiltScene& built = Built(Spec(SceneType::kClutter));
  const Scene scene = WriteAndLoad(built, "clutter");
  std::map<std::string, const BuiltObject*> by_name;
  for (const BuiltObject& o : built.objects) by_name[o.name] = &o;
  for (const char* name : {"table", "chair_left", "chair_right", "bin", "low_box", "poster"}) {
    ASSERT_TRUE(by_name.count(name)) << name;
  }
  const BuiltObject& table = *by_name["table"];
  EXPECT_NEAR(table.bounds.max().y(), 0.75, 1e-6);
  EXPECT_NEAR(by_name["low_box"]->bounds.max().y(), 0.15, 1e-6);
  EXPECT_NEAR(by_name["bin"]->bounds.max().y(), 0.40, 1e-6);
  // The table's top overhangs its legs: a ray down near the top's edge hits the
  // top at 0.75 m, one further in at mid-height passes between the legs.
  const double table_z = table.bounds.center().z();
  const auto top = CastRay(scene, Eigen::Vector3d(table.bounds.min().x() + 0.03, 1.5, table_z), -Eigen::Vector3d::UnitY());
  ASSERT_TRUE(top);
  EXPECT_EQ(top->semantic, SemanticClass::kObstacle);
  EXPECT_NEAR(top->point.y(), 0.75, 1e-6);
  const auto under = CastRay(scene, Eigen::Vector3d(table.bounds.min().x() + 0.03, 0.3, 0.0), -Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(under);
  EXPECT_NE(under->instance, table.instance) << "nothing of the table at 0.3 m under its overhang";
  // Multi-part objects: several meshes, one instance.
  int table_meshes = 0;
  for (const Mesh& mesh : scene.meshes) table_meshes += mesh.instance == table.instance;
  EXPECT_EQ(table_meshes, 2);
  int chair_meshes = 0;
  for (const Mesh& mesh : scene.meshes) chair_meshes += mesh.instance == by_name["chair_left"]->instance;
  EXPECT_EQ(chair_meshes, 3);
  EXPECT_TRUE(built.hazards.empty());
  // The slalom ends facing the table, the camera 1 m short of its edge, the
  // table inside the drive corridor (|lateral| <= 0.4 m).
  const json& last = built.trajectory["path"].back();
  EXPECT_EQ(last["yaw_deg"], 0.0);
  EXPECT_NEAR(last["z"].get<double>() - 0.3 - table.bounds.max().z(), 1.0, 1e-6);
  EXPECT_LT(table.bounds.min().x(), last["x"].get<double>() - 0.4);
  EXPECT_GT(table.bounds.max().x(), last["x"].get<double>() + 0.4);
  // The bin and the low box each come into the drive corridor at some point of the drive.
  for (const char* name : {"bin", "low_box"}) {
    const BuiltObject& o = *by_name[name];
    bool ahead = false;
    for (const json& k : built.trajectory["path"]) {
      const double yaw = k["yaw_deg"].get<double>() * kPi / 180.0;
      const Eigen::Vector2d base(k["x"].get<double>(), k["z"].get<double>());
      const Eigen::Vector2d fwd(-std::sin(yaw), -std::cos(yaw)), left(-std::cos(yaw), std::sin(yaw));
      for (double fx : {o.bounds.min().x(), o.bounds.max().x()})
        for (double fz : {o.bounds.min().z(), o.bounds.max().z()}) {
          const Eigen::Vector2d d = Eigen::Vector2d(fx, fz) - base;
          ahead |= d.dot(fwd) > 0.0 && d.dot(fwd) < 5.0 && std::abs(d.dot(left)) <= 0.4;
        }
    }
    EXPECT_TRUE(ahead) << name << " never in the drive corridor";
  }
}

TEST(SceneBuilder, SameSpecSameBytesOtherSeedOtherTextures) {
  for (SceneType type : {SceneType::kDropOff, SceneType::kClutter}) {
    const std::string a = SerializeGltf(Built(Spec(type)).gltf);
    const std::string b = SerializeGltf(BuildScene(Spec(type)).gltf);  // a fresh build
    EXPECT_EQ(a, b) << SceneTypeName(type);
    const BuiltScene other = BuildScene(Spec(type, {{"seed", 7}}));
    EXPECT_NE(SerializeGltf(other.gltf), a);
    EXPECT_EQ(other.gltf["buffers"], Built(Spec(type)).gltf["buffers"]) << "seed changes textures only";
  }
}

TEST(SceneBuilder, ShippedSuiteEqualsARebuild) {
  const fs::path shipped = fs::path(WS_SOURCE_DIR) / "scenes" / "suite";
  ASSERT_TRUE(fs::is_directory(shipped)) << shipped;
  const fs::path dir = TempDir("suite");
  const std::vector<WrittenScene> written = BuildSuite(dir.string());
  ASSERT_EQ(written.size(), SuiteEntries().size());
  std::set<std::string> names;
  for (const WrittenScene& w : written) {
    for (const std::string& path : {w.scene_path, w.trajectory_path}) {
      const fs::path name = fs::path(path).filename();
      names.insert(name.string());
      ASSERT_TRUE(fs::exists(shipped / name)) << name << " not shipped";
      EXPECT_TRUE(ReadBytes(path) == ReadBytes(shipped / name))
          << name << " differs from a rebuild: run `wheelsight scene build-suite --out scenes/suite`";
    }
  }
  for (const char* required : {"corridor", "dropoff_40cm", "dropoff_curb_12cm", "stairs_up", "door_open", "door_closed",
                               "clutter", "ramp", "drive_turn", "corridor_white"}) {
    EXPECT_TRUE(names.count(std::string(required) + ".gltf")) << required;
    EXPECT_TRUE(names.count(std::string(required) + ".traj.json")) << required;
  }
  // Nothing stale in the shipped folder.
  for (const auto& entry : fs::directory_iterator(shipped)) {
    EXPECT_TRUE(names.count(entry.path().filename().string())) << "unexpected " << entry.path();
  }
}

// Poses of a contract trajectory, linearly interpolated (the contract's rule).
struct Pose2 {
  double x, z, yaw_deg;
};
Pose2 Interpolate(const json& path, double t) {
  for (size_t i = 1; i < path.size(); ++i) {
    const double t0 = path[i - 1]["t"], t1 = path[i]["t"];
    if (t <= t1 || i + 1 == path.size()) {
      const double s = std::clamp((t - t0) / (t1 - t0), 0.0, 1.0);
      auto lerp = [&](const char* k) { return path[i - 1][k].get<double>() * (1 - s) + path[i][k].get<double>() * s; };
      return {lerp("x"), lerp("z"), lerp("yaw_deg")};
    }
  }
  return {path[0]["x"], path[0]["z"], path[0]["yaw_deg"]};
}

TEST(SceneBuilder, TrajectoriesFollowTheContractAndDoNotCollide) {
  const WheelchairFootprint chair;
  for (const SuiteEntry& entry : SuiteEntries()) {
    SCOPED_TRACE(entry.name);
    const BuiltScene& built = Built(entry.spec);
    const json& traj = built.trajectory;
    std::set<std::string> keys;
    for (const auto& item : traj.items()) keys.insert(item.key());
    EXPECT_EQ(keys, (std::set<std::string>{"scene", "fps", "mount", "path"}));
    EXPECT_EQ(traj["fps"], 30);
    const double height = traj["mount"]["height_m"], pitch = traj["mount"]["pitch_deg"];
    EXPECT_GE(height, 0.8);
    EXPECT_LE(height, 1.2);
    EXPECT_LE(pitch, -15.0);
    EXPECT_GE(pitch, -30.0);
    EXPECT_EQ(traj["mount"]["forward_m"], 0.3);
    const json& path = traj["path"];
    ASSERT_GE(path.size(), 2u);
    EXPECT_EQ(path[0]["x"], 0.0);
    EXPECT_EQ(path[0]["z"], 0.0);
    EXPECT_EQ(path[0]["yaw_deg"], 0.0);
    const double duration = path.back()["t"].get<double>() - path[0]["t"].get<double>();
    EXPECT_GE(duration, 4.0);
    EXPECT_LE(duration, 10.0);
    for (size_t i = 1; i < path.size(); ++i) {
      const double dt = path[i]["t"].get<double>() - path[i - 1]["t"].get<double>();
      ASSERT_GT(dt, 0.0);
      const double dist = std::hypot(path[i]["x"].get<double>() - path[i - 1]["x"].get<double>(),
                                     path[i]["z"].get<double>() - path[i - 1]["z"].get<double>());
      const double speed = dist / dt;
      EXPECT_TRUE(speed < 1e-9 || (speed >= 0.5 && speed <= 1.2)) << "segment " << i << " at " << speed << " m/s";
      // Heading follows the motion (yaw 0 = -Z, positive = left).
      if (dist > 1e-6) {
        const double yaw = 0.5 * (path[i]["yaw_deg"].get<double>() + path[i - 1]["yaw_deg"].get<double>()) * kPi / 180.0;
        const Eigen::Vector2d heading(-std::sin(yaw), -std::cos(yaw));
        const Eigen::Vector2d motion(path[i]["x"].get<double>() - path[i - 1]["x"].get<double>(),
                                     path[i]["z"].get<double>() - path[i - 1]["z"].get<double>());
        EXPECT_GT(heading.dot(motion.normalized()), 0.999) << "segment " << i;
      }
    }
    // Footprint inside the free floor and clear of every obstacle, every frame.
    const int frames = static_cast<int>(std::floor(duration * 30.0 + 1e-9)) + 1;
    for (int f = 0; f < frames; ++f) {
      const Pose2 pose = Interpolate(path, f / 30.0);
      const double yaw = pose.yaw_deg * kPi / 180.0;
      const Eigen::Vector2d ahead(-std::sin(yaw), -std::cos(yaw)), left(-std::cos(yaw), std::sin(yaw));
      for (double a = -chair.rear_m; a <= chair.front_m + 1e-9; a += (chair.front_m + chair.rear_m) / 8) {
        for (double l = -chair.half_width_m; l <= chair.half_width_m + 1e-9; l += chair.half_width_m / 4) {
          const Eigen::Vector2d q = Eigen::Vector2d(pose.x, pose.z) + a * ahead + l * left;
          bool free = false;
          for (const Eigen::Vector4d& r : built.free_space)
            free |= q.x() >= r[0] && q.x() <= r[2] && q.y() >= r[1] && q.y() <= r[3];
          ASSERT_TRUE(free) << "frame " << f << ": chair point (" << q.transpose() << ") leaves the floor";
          for (const BuiltObject& o : built.objects) {
            if (o.semantic != SemanticClass::kObstacle) continue;
            const bool inside = q.x() > o.bounds.min().x() && q.x() < o.bounds.max().x() &&
                                q.y() > o.bounds.min().z() && q.y() < o.bounds.max().z();
            ASSERT_FALSE(inside) << "frame " << f << ": chair hits " << o.name;
          }
        }
      }
    }
    // Hazard scenes stop with the camera's floor point 1 m before the hazard line.
    if (!built.hazards.empty()) {
      const json& last = path.back();
      const double yaw = last["yaw_deg"].get<double>() * kPi / 180.0;
      const Eigen::Vector2d cam = Eigen::Vector2d(last["x"].get<double>(), last["z"].get<double>()) + 0.3 * Eigen::Vector2d(-std::sin(yaw), -std::cos(yaw));
      const Hazard& h = built.hazards[0];
      EXPECT_NEAR(std::abs(cam.y() - h.a.z()), 1.0, 1e-6);
      EXPECT_GT(h.a.z() - h.b.z(), -1e-9);  // the line is across the corridor (constant z)
      EXPECT_NEAR(h.a.z(), h.b.z(), 1e-12);
    }
  }
}

TEST(SceneBuilder, DriveHasStraightRunsAndOneLeftTurn) {
  const BuiltScene& built = Built(Spec(SceneType::kDrive));
  const json& path = built.trajectory["path"];
  EXPECT_EQ(path.back()["yaw_deg"], 90.0);
  double max_yaw_step = 0.0;
  for (size_t i = 1; i < path.size(); ++i)
    max_yaw_step = std::max(max_yaw_step, path[i]["yaw_deg"].get<double>() - path[i - 1]["yaw_deg"].get<double>());
  EXPECT_LE(max_yaw_step, 5.0 + 1e-9);
  // Straight runs: the first 4 m with yaw 0, the last 3 m with yaw 90.
  EXPECT_EQ(path[1]["z"], -4.0);
  EXPECT_EQ(path[1]["yaw_deg"], 0.0);
  EXPECT_EQ(path.back()["x"], -4.0);
  EXPECT_EQ(path.back()["z"], -5.0);
}

TEST(SceneBuilder, DefaultSceneIsTheDropOffCorridor) {
  EXPECT_EQ(DefaultSceneSpec().type, SceneType::kDropOff);
  const fs::path dir = TempDir("default");
  const WrittenScene written = BuildDefaultScene((dir / "sub").string());
  ASSERT_TRUE(fs::exists(written.scene_path));
  ASSERT_TRUE(fs::exists(written.trajectory_path));
  const json traj = json::parse(ReadBytes(written.trajectory_path));
  EXPECT_EQ(traj["scene"], fs::path(written.scene_path).filename().string());
  const Scene scene = LoadScene(written.scene_path);
  ASSERT_EQ(scene.hazards.size(), 1u);
  EXPECT_EQ(scene.hazards[0].type, HazardType::kDropOff);
  EXPECT_DOUBLE_EQ(scene.hazards[0].depth_m, 0.4);
  // No temporary files left behind.
  for (const auto& entry : fs::directory_iterator(dir / "sub")) EXPECT_NE(entry.path().extension(), ".tmp");
}

TEST(SceneBuilder, TrajectorySceneIsRelativeToTheTrajectoryFolder) {
  const fs::path dir = TempDir("relative");
  const BuiltScene built = BuildScene(Spec(SceneType::kRamp));
  WriteBuiltScene(built, (dir / "scenes" / "r.gltf").string(), (dir / "trajs" / "r.json").string());
  const json traj = json::parse(ReadBytes(dir / "trajs" / "r.json"));
  EXPECT_EQ(traj["scene"], "../scenes/r.gltf");
}

TEST(SceneBuilder, BadParamsNameTheParam) {
  auto message = [](const std::string& type, const std::vector<std::string>& kv) -> std::string {
    try {
      ParseSceneSpec(type, kv);
    } catch (const core::InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message("hallway", {}).find("--type hallway"), std::string::npos);
  EXPECT_NE(message("hallway", {}).find("corridor|dropoff"), std::string::npos);
  EXPECT_NE(message("dropoff", {"drop_m"}).find("expected key=value"), std::string::npos);
  EXPECT_NE(message("dropoff", {"=1"}).find("expected key=value"), std::string::npos);
  EXPECT_NE(message("dropoff", {"depth=0.4"}).find("scene param depth: unknown"), std::string::npos);
  EXPECT_NE(message("dropoff", {"depth=0.4"}).find("drop_m"), std::string::npos) << "lists the valid keys";
  EXPECT_NE(message("dropoff", {"drop_m=abc"}).find("not a number"), std::string::npos);
  EXPECT_NE(message("dropoff", {"drop_m=0.4x"}).find("not a number"), std::string::npos);
  EXPECT_NE(message("dropoff", {"drop_m="}).find("not a number"), std::string::npos);
  EXPECT_NE(message("dropoff", {"drop_m=nan"}).find("drop_m"), std::string::npos);
  EXPECT_NE(message("dropoff", {"drop_m=-0.4"}).find("outside"), std::string::npos);
  EXPECT_NE(message("stairs", {"steps=2.5"}).find("not an integer"), std::string::npos);
  EXPECT_NE(message("dropoff", {"drop_m=0.3", "drop_m=0.4"}).find("twice"), std::string::npos);
  EXPECT_NE(message("dropoff", {"tex_px=300"}).find("power of two"), std::string::npos);
  EXPECT_NE(message("clutter", {"drop_m=0.3"}).find("unknown for type clutter"), std::string::npos);
  EXPECT_EQ(message("dropoff", {"drop_m=0.12", "seed=3"}), "");
  // Geometric conflicts are caught when building.
  EXPECT_THROW(BuildScene(Spec(SceneType::kDoor, {{"door_width_m", 1.95}})), core::InputError);
  try {
    BuildScene(Spec(SceneType::kDropOff, {{"length_m", 3.0}, {"stop_before_m", 1.5}, {"forward_m", 1.0}}));
    ADD_FAILURE() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene param length_m: too short"), std::string::npos) << e.what();
  }
  EXPECT_THROW(BuildScene(Spec(SceneType::kCorridor, {{"travel_m", 10.0}})), core::InputError);
}

TEST(SceneBuilder, BoxAndPrismNormalsPointOutward) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translate(Eigen::Vector3d(1.0, 2.0, -3.0));
  pose.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, 1.0, 0.2).normalized()));
  const MeshData box = BoxMesh(Eigen::Vector3d(-0.5, 0.0, -0.2), Eigen::Vector3d(0.5, 1.0, 0.2), {1.0, 1.0}, kFaceAll, pose);
  EXPECT_EQ(box.positions.size(), 24u);
  EXPECT_EQ(box.indices.size(), 36u);
  const MeshData prism = PrismMesh(0.5, -1.0, 0.2, 0.0, 0.4, 16, {1.0, 1.0});
  EXPECT_EQ(prism.indices.size(), 3u * (2 * 14 + 16 * 2));
  for (const MeshData* mesh : {&box, &prism}) {
    Eigen::Vector3f centre = Eigen::Vector3f::Zero();
    for (const auto& p : mesh->positions) centre += p;
    centre /= static_cast<float>(mesh->positions.size());
    for (size_t t = 0; t < mesh->indices.size(); t += 3) {
      const Eigen::Vector3f a = mesh->positions[mesh->indices[t]], b = mesh->positions[mesh->indices[t + 1]],
                            c = mesh->positions[mesh->indices[t + 2]];
      const Eigen::Vector3f n = (b - a).cross(c - a).normalized();
      EXPECT_GT(n.dot((a + b + c) / 3.0f - centre), 0.0f) << "triangle " << t / 3 << " faces inward";
      EXPECT_GT(n.dot(mesh->normals[mesh->indices[t]]), 0.9999f);
    }
  }
  // A flat box emits only the face asked for; UVs are metres / repeat.
  const MeshData quad = BoxMesh(Eigen::Vector3d(0, 0, -2), Eigen::Vector3d(2, 1, -2), {0.5, 0.25}, kFaceNegZ);
  ASSERT_EQ(quad.positions.size(), 4u);
  for (const auto& n : quad.normals) EXPECT_EQ(n, Eigen::Vector3f(0, 0, -1));
  float u_max = 0, v_min = 0;
  for (const auto& uv : quad.uvs) {
    u_max = std::max(u_max, uv.x());
    v_min = std::min(v_min, uv.y());
  }
  EXPECT_FLOAT_EQ(u_max, 4.0f);   // 2 m / 0.5 m
  EXPECT_FLOAT_EQ(v_min, -4.0f);  // -(1 m) / 0.25 m: v grows downward
}

TEST(ProceduralTexture, DeterministicTileableAndTextured) {
  const TextureKind kinds[] = {TextureKind::kFloorTiles, TextureKind::kConcrete, TextureKind::kPlaster,
                               TextureKind::kCeiling,    TextureKind::kWood,     TextureKind::kFabric,
                               TextureKind::kCardboard,  TextureKind::kRubber,   TextureKind::kPaint};
  for (TextureKind kind : kinds) {
    SCOPED_TRACE(TextureKindName(kind));
    TextureOptions options;
    const cv::Mat a = MakeTexture(kind, options), b = MakeTexture(kind, options);
    ASSERT_EQ(a.type(), CV_8UC3);
    ASSERT_EQ(a.rows, 256);
    EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
    EXPECT_EQ(EncodePngRgb(a), EncodePngRgb(b));
    options.seed = 2;
    EXPECT_GT(cv::norm(a, MakeTexture(kind, options), cv::NORM_L1), 0.0);
    // Seamless: at low frequency (8x8 block means, removing per-pixel grain)
    // the jump across the wrap-around seam is no larger than between
    // neighbouring blocks inside the image.
    cv::Mat gray, blocks;
    cv::cvtColor(a, gray, cv::COLOR_RGB2GRAY);
    gray.convertTo(gray, CV_64F);
    cv::resize(gray, blocks, cv::Size(32, 32), 0, 0, cv::INTER_AREA);
    auto col_diff = [](const cv::Mat& m, int c0, int c1) { return cv::mean(cv::abs(m.col(c0) - m.col(c1)))[0]; };
    auto row_diff = [](const cv::Mat& m, int r0, int r1) { return cv::mean(cv::abs(m.row(r0) - m.row(r1)))[0]; };
    double inner_c = 0, inner_r = 0;
    for (int k = 0; k + 1 < blocks.cols; ++k) {
      inner_c = std::max(inner_c, col_diff(blocks, k, k + 1));
      inner_r = std::max(inner_r, row_diff(blocks, k, k + 1));
    }
    EXPECT_LE(col_diff(blocks, 31, 0), 1.25 * inner_c + 0.5);
    EXPECT_LE(row_diff(blocks, 31, 0), 1.25 * inner_r + 0.5);
    // Enough texture for a stereo matcher: pixel-to-pixel variation well above 8-bit noise.
    cv::Scalar mean, stddev;
    cv::meanStdDev(gray, mean, stddev);
    EXPECT_GT(stddev[0], 3.0);
    EXPECT_GT(col_diff(gray, 100, 101), 2.0);
    const double lum = MeanLinearLuminance(a);
    EXPECT_GT(lum, 0.0);
    EXPECT_LT(lum, 1.0);
  }
  EXPECT_NEAR(SrgbToLinear(255), 1.0, 1e-12);
  EXPECT_NEAR(SrgbToLinear(0), 0.0, 1e-12);
  EXPECT_NEAR(SrgbToLinear(188), 0.5, 0.005);
}

TEST(GltfWriter, Base64RoundTrip) {
  for (size_t n = 0; n < 40; ++n) {
    std::vector<uint8_t> bytes(n);
    for (size_t i = 0; i < n; ++i) bytes[i] = static_cast<uint8_t>(i * 37 + 11);
    const std::string text = Base64Encode(bytes.data(), bytes.size());
    EXPECT_EQ(text.size(), (n + 2) / 3 * 4);
    std::vector<uint8_t> back;
    ASSERT_TRUE(Base64Decode(text, &back));
    EXPECT_EQ(back, bytes);
  }
  EXPECT_EQ(Base64Encode(reinterpret_cast<const uint8_t*>("Man"), 3), "TWFu");
  EXPECT_EQ(Base64Encode(reinterpret_cast<const uint8_t*>("Ma"), 2), "TWE=");
  std::vector<uint8_t> out;
  EXPECT_FALSE(Base64Decode("TWE", &out));
  EXPECT_FALSE(Base64Decode("T=Fu", &out));
  EXPECT_FALSE(Base64Decode("TW!u", &out));
}

TEST(GltfWriter, WriteFailsWithTheFileName) {
  const fs::path dir = TempDir("unwritable");
  const fs::path blocker = dir / "file";
  std::ofstream(blocker) << "x";
  try {
    WriteGltf(json::object(), (blocker / "scene.gltf").string());
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.gltf"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace wheelsight::scenes
