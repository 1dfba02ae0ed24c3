// Random byte mutations of valid files must load or throw InputError: never
// crash, hang or throw anything else. (Fuzz targets come later; this is the
// cheap, seeded version that runs with the unit tests.)
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <random>

#include "core/check.h"
#include "scenes/scene_loader.h"
#include "tests/scenes/gltf_test_util.h"

namespace wheelsight::scenes {
namespace {

using testing::Bytes;
using testing::GltfBuilder;
using testing::json;

// A small scene that exercises most of the loader: hierarchy, normals, UVs,
// u16 indices, a PNG texture in a buffer view, material extras and hazards.
GltfBuilder RichScene() {
  GltfBuilder b;
  const int pos = b.AddFloats({0, 0, 0, 1, 0, 0, 1, 0, -1, 0, 0, -1}, "VEC3");
  const int nrm = b.AddFloats({0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0}, "VEC3");
  const int uv = b.AddFloats({0, 0, 1, 0, 1, 1, 0, 1}, "VEC2");
  const int idx = b.AddIndices({0, 1, 2, 0, 2, 3}, 5123);
  std::vector<uchar> png;
  cv::imencode(".png", cv::Mat(4, 4, CV_8UC3, cv::Scalar(40, 80, 120)), png);
  const int image_view = b.AddView(Bytes(png.begin(), png.end()));
  json& d = b.doc();
  d["images"] = {{{"bufferView", image_view}, {"mimeType", "image/png"}}};
  d["samplers"] = {{{"magFilter", 9728}, {"wrapS", 33071}}};
  d["textures"] = {{{"source", 0}, {"sampler", 0}}};
  d["materials"] = {{{"name", "floor"},
                     {"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.8, 0.8, 1}}, {"baseColorTexture", {{"index", 0}}}}},
                     {"extras", {{"ir_albedo", 0.5}, {"specular", false}}}}};
  const int mesh = b.AddMesh({{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}},
                              {"indices", idx},
                              {"material", 0}});
  const int child = b.AddNode({{"mesh", mesh}, {"scale", {2, 1, 2}}, {"extras", {{"instance", 4}}}}, false);
  b.AddNode({{"name", "room"},
             {"translation", {1, 0, -1}},
             {"rotation", {0, 0.7071068, 0, 0.7071068}},
             {"children", {child}},
             {"extras", {{"class", "floor"}}}});
  d["scenes"][0]["extras"] = {{"hazards", {{{"type", "drop_off"}, {"edge", {{0, 0, -2}, {2, 0, -2}}}, {"depth", 0.3}}}}};
  return b;
}

// Mutations: flip bits, overwrite with interesting bytes, insert, delete,
// truncate. Returns how many mutants loaded.
int MutateAndLoad(const Bytes& original, const std::string& name, uint32_t seed, int rounds) {
  testing::TempDir dir;
  std::mt19937 rng(seed);
  const uint8_t interesting[] = {0x00, 0xff, 0x7f, 0x80, '0', '9', '-', '"', '[', ']', '{', '}', ',', ':', 'e'};
  int loaded = 0;
  for (int round = 0; round < rounds; ++round) {
    Bytes bytes = original;
    const int edits = 1 + int(rng() % 4);
    for (int e = 0; e < edits && !bytes.empty(); ++e) {
      const size_t at = rng() % bytes.size();
      switch (rng() % 5) {
        case 0: bytes[at] ^= uint8_t(1u << (rng() % 8)); break;
        case 1: bytes[at] = interesting[rng() % sizeof(interesting)]; break;
        case 2: bytes.insert(bytes.begin() + long(at), interesting[rng() % sizeof(interesting)]); break;
        case 3: bytes.erase(bytes.begin() + long(at)); break;
        case 4: if (rng() % 4 == 0) bytes.resize(at); break;
      }
    }
    const std::string path = dir.Write(name, bytes);
    try {
      const Scene scene = LoadScene(path);
      EXPECT_GE(scene.TriangleCount(), 1u);
      ++loaded;
    } catch (const core::InputError& e) {
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "round " << round << ": non-InputError exception: " << e.what();
    }
  }
  return loaded;
}

TEST(SceneLoaderMutation, GlbMutantsLoadOrThrowInputError) {
  const Bytes glb = RichScene().Glb();
  {
    testing::TempDir dir;
    ASSERT_EQ(LoadScene(dir.Write("s.glb", glb)).TriangleCount(), 2u);  // the original is valid
  }
  const int loaded = MutateAndLoad(glb, "m.glb", 20240611, 300);
  // Mutants in padding, names or the PNG's ancillary bytes still load: the test
  // exercises both outcomes.
  EXPECT_GT(loaded, 0);
  EXPECT_LT(loaded, 300);
}

TEST(SceneLoaderMutation, GltfMutantsLoadOrThrowInputError) {
  const std::string text = RichScene().Text();
  const Bytes gltf(text.begin(), text.end());
  {
    testing::TempDir dir;
    ASSERT_EQ(LoadScene(dir.Write("s.gltf", gltf)).TriangleCount(), 2u);
  }
  const int loaded = MutateAndLoad(gltf, "m.gltf", 7, 300);
  EXPECT_GT(loaded, 0);
  EXPECT_LT(loaded, 300);
}

}  // namespace
}  // namespace wheelsight::scenes
