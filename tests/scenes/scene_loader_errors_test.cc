// LoadScene on malformed files: every case must throw core::InputError with
// one line "<file>: <element>: <rule>".
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "core/check.h"
#include "scenes/scene_loader.h"
#include "tests/core/message_test_util.h"
#include "tests/scenes/gltf_test_util.h"

namespace wheelsight::scenes {
namespace {

using testing::Bytes;
using testing::GltfBuilder;
using testing::json;
using testing::MinimalTriangle;

class LoadError : public ::testing::Test {
 protected:
  std::string Write(const std::string& text, const std::string& name = "bad.gltf") { return dir_.Write(name, text); }
  std::string Write(const GltfBuilder& b, const std::string& name = "bad.gltf") { return dir_.Write(name, b.Text()); }
  std::string WriteJson(const json& doc, const std::string& name = "bad.gltf") { return dir_.Write(name, doc.dump()); }
  std::string WriteBytes(const Bytes& bytes, const std::string& name = "bad.glb") { return dir_.Write(name, bytes); }

  // Loading `path` throws InputError "<path>: <element>: ...<fragment>...".
  static ::testing::AssertionResult Fails(const std::string& path, const std::string& element,
                                          const std::string& fragment) {
    try {
      LoadScene(path);
    } catch (const core::InputError& e) {
      const std::string message = e.what();
      const std::string prefix = path + ": " + element + ": ";
      if (message.rfind(prefix, 0) != 0) {
        return ::testing::AssertionFailure() << "message does not start with \"" << prefix << "\": " << message;
      }
      if (message.find(fragment) == std::string::npos) {
        return ::testing::AssertionFailure() << "message lacks \"" << fragment << "\": " << message;
      }
      if (message.find('\n') != std::string::npos) return ::testing::AssertionFailure() << "multi-line: " << message;
      return ::testing::AssertionSuccess();
    } catch (const std::exception& e) {
      return ::testing::AssertionFailure() << "wrong exception type: " << e.what();
    }
    return ::testing::AssertionFailure() << "loaded without error";
  }

  // MinimalTriangle() with `edit` applied to its document (buffer embedded).
  template <typename Edit>
  std::string Corrupt(Edit edit, const std::string& name = "bad.gltf") {
    json doc = MinimalTriangle().Json();
    edit(doc);
    return WriteJson(doc, name);
  }

  testing::TempDir dir_;
};

// ---- files and containers -----------------------------------------------------

TEST_F(LoadError, MissingFile) { EXPECT_TRUE(Fails((dir_.path() / "nope.gltf").string(), "file", "file not found")); }

TEST_F(LoadError, Directory) { EXPECT_TRUE(Fails(dir_.path().string(), "file", "not a regular file")); }

TEST_F(LoadError, EmptyFile) { EXPECT_TRUE(Fails(Write(""), "file", "empty file")); }

TEST_F(LoadError, TruncatedGltf) {
  const std::string text = MinimalTriangle().Text();
  EXPECT_TRUE(Fails(Write(text.substr(0, text.size() / 2)), "JSON", "at byte"));
}

TEST_F(LoadError, BadJson) { EXPECT_TRUE(Fails(Write("{\"asset\": {\"version\": \"2.0\"},, }"), "JSON", "syntax error")); }

TEST_F(LoadError, InvalidUtf8InJson) {
  EXPECT_TRUE(Fails(Write("{\"asset\": {\"version\": \"2.0\", \"generator\": \"\xff\xfe\"}}"), "JSON", "syntax error"));
}

TEST_F(LoadError, JsonNestedTooDeep) {
  json doc = MinimalTriangle().Json();
  std::string text = doc.dump();
  text.insert(text.size() - 1, ",\"extras\":" + std::string(100, '[') + std::string(100, ']'));
  EXPECT_TRUE(Fails(Write(text), "JSON", "nesting deeper than 64"));
}

TEST_F(LoadError, TopLevelNotAnObject) { EXPECT_TRUE(Fails(Write("[1, 2, 3]"), "JSON", "must be an object")); }

TEST_F(LoadError, MissingAsset) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d.erase("asset"); }), "asset", "missing"));
}

TEST_F(LoadError, WrongVersion) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["asset"]["version"] = "1.0"; }), "asset.version", "need 2.x"));
}

TEST_F(LoadError, UnsupportedRequiredExtension) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["extensionsRequired"] = {"KHR_draco_mesh_compression"}; }),
                    "extensionsRequired[0]", "KHR_draco_mesh_compression"));
}

TEST_F(LoadError, GlbBadMagic) {
  Bytes glb = MinimalTriangle().Glb();
  glb[3] = 'X';
  EXPECT_TRUE(Fails(WriteBytes(glb), "glb header", "bad magic"));
}

TEST_F(LoadError, GlbTooShortForHeader) { EXPECT_TRUE(Fails(WriteBytes({'g', 'l', 'T', 'F', 2, 0}), "glb header", "truncated")); }

TEST_F(LoadError, GlbBadVersion) {
  Bytes glb = MinimalTriangle().Glb();
  glb[4] = 1;
  EXPECT_TRUE(Fails(WriteBytes(glb), "glb header", "version 1"));
}

TEST_F(LoadError, GlbTruncated) {
  Bytes glb = MinimalTriangle().Glb();
  glb.resize(glb.size() - 10);
  EXPECT_TRUE(Fails(WriteBytes(glb), "glb header", "truncated file"));
}

TEST_F(LoadError, GlbLengthFieldWrong) {
  Bytes glb = MinimalTriangle().Glb();
  glb[8] = uint8_t(glb[8] - 4);
  EXPECT_TRUE(Fails(WriteBytes(glb), "glb header", "declared length"));
}

TEST_F(LoadError, GlbJsonChunkPastEnd) {
  Bytes glb = MinimalTriangle().Glb();
  glb[14] = 0x10;  // JSON chunk length + 1 MiB
  EXPECT_TRUE(Fails(WriteBytes(glb), "glb chunk 0", "runs past the end"));
}

TEST_F(LoadError, GlbFirstChunkNotJson) {
  Bytes glb = MinimalTriangle().Glb();
  glb[16] = 'X';
  EXPECT_TRUE(Fails(WriteBytes(glb), "glb chunk 0", "is not JSON"));
}

TEST_F(LoadError, GlbBinChunkPastEnd) {
  Bytes glb = MinimalTriangle().Glb();
  const uint32_t json_length = uint32_t(glb[12]) | uint32_t(glb[13]) << 8;
  glb[20 + json_length] += 4;  // BIN length runs 4 bytes past the file
  EXPECT_TRUE(Fails(WriteBytes(glb), "glb chunk 1", "runs past the end"));
}

TEST_F(LoadError, GlbBinChunkWrongType) {
  Bytes glb = MinimalTriangle().Glb();
  const uint32_t json_length = uint32_t(glb[12]) | uint32_t(glb[13]) << 8;
  glb[20 + json_length + 4] = 'Q';
  EXPECT_TRUE(Fails(WriteBytes(glb), "glb chunk 1", "is not BIN"));
}

TEST_F(LoadError, GlbBufferLongerThanBinChunk) {
  GltfBuilder b = MinimalTriangle();
  Bytes glb = b.Glb();
  // Rewrite the JSON chunk in place with a larger byteLength of the same width.
  std::string text(glb.begin() + 20, glb.begin() + 20 + (uint32_t(glb[12]) | uint32_t(glb[13]) << 8));
  const size_t at = text.find("\"byteLength\":48}");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 16, "\"byteLength\":96}");
  std::copy(text.begin(), text.end(), glb.begin() + 20);
  EXPECT_TRUE(Fails(WriteBytes(glb), "buffers[0]", "exceeds the GLB BIN chunk"));
}

TEST_F(LoadError, GlbExtensionWithJsonInside) {
  EXPECT_TRUE(Fails(Write(MinimalTriangle().Text(), "bad.glb"), "glb header", "bad magic"));
}

// ---- indices out of range ----------------------------------------------------------

TEST_F(LoadError, AccessorBufferViewOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["accessors"][1]["bufferView"] = 7; }), "accessors[1].bufferView",
                    "index 7 out of range (the file has 2 bufferViews)"));
}

TEST_F(LoadError, BufferViewBufferOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["bufferViews"][0]["buffer"] = 1; }), "bufferViews[0].buffer", "out of range"));
}

TEST_F(LoadError, NodeMeshOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["mesh"] = 3; }), "nodes[0] \"tri\".mesh", "out of range"));
}

TEST_F(LoadError, NodeChildOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["children"] = {5}; }), "nodes[0] \"tri\".children[0]",
                    "out of range"));
}

TEST_F(LoadError, NegativeIndex) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["mesh"] = -1; }), "nodes[0] \"tri\".mesh", "index -1 out of range"));
}

TEST_F(LoadError, FractionalIndex) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["mesh"] = 0.5; }), "nodes[0] \"tri\".mesh", "must be an index"));
}

TEST_F(LoadError, HugeIndexDoesNotWrap) {
  // 2^32 would truncate to 0 in a 32-bit parse.
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["mesh"] = 4294967296ull; }), "nodes[0] \"tri\".mesh", "out of range"));
}

TEST_F(LoadError, PrimitiveMaterialOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["meshes"][0]["primitives"][0]["material"] = 0; }),
                    "meshes[0].primitives[0].material", "out of range (the file has 0 materials)"));
}

TEST_F(LoadError, AttributeAccessorOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 9; }),
                    "meshes[0].primitives[0].attributes.NORMAL", "out of range"));
}

TEST_F(LoadError, IndicesAccessorOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["meshes"][0]["primitives"][0]["indices"] = 2; }),
                    "meshes[0].primitives[0].indices", "out of range"));
}

TEST_F(LoadError, MaterialTextureOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) {
                      d["materials"] = {{{"name", "m"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
                    }),
                    "materials[0] \"m\".pbrMetallicRoughness.baseColorTexture.index", "out of range"));
}

TEST_F(LoadError, TextureImageOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["textures"] = {{{"source", 2}}}; }), "textures[0].source", "out of range"));
}

TEST_F(LoadError, TextureSamplerOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["textures"] = {{{"sampler", 0}}}; }), "textures[0].sampler", "out of range"));
}

TEST_F(LoadError, ImageBufferViewOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["images"] = {{{"bufferView", 4}, {"mimeType", "image/png"}}}; }),
                    "images[0].bufferView", "out of range"));
}

TEST_F(LoadError, SceneNodeOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["scenes"][0]["nodes"] = {0, 1}; }), "scenes[0].nodes[1]", "out of range"));
}

TEST_F(LoadError, DefaultSceneOutOfRange) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["scene"] = 1; }), "scene", "out of range (the file has 1 scenes)"));
}

TEST_F(LoadError, NoScenes) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d.erase("scenes"); d.erase("scene"); }), "scenes", "no scene"));
}

TEST_F(LoadError, CollectionNotAList) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"] = json::object(); }), "nodes", "must be a list"));
}

TEST_F(LoadError, ElementNotAnObject) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["accessors"][0] = 3; }), "accessors[0]", "must be an object"));
}

// ---- sizes ---------------------------------------------------------------------------

TEST_F(LoadError, AccessorCountExceedsBufferView) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["accessors"][0]["count"] = 900; }), "accessors[0]",
                    "byteOffset 0 + count 900 x 12 bytes exceeds bufferViews[0] (36 bytes)"));
}

TEST_F(LoadError, AccessorByteOffsetExceedsBufferView) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["accessors"][0]["byteOffset"] = 4; }), "accessors[0]", "exceeds bufferViews[0]"));
}

TEST_F(LoadError, StrideSmallerThanElement) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["bufferViews"][0]["byteStride"] = 8; }), "accessors[0]", "does not fit"));
}

TEST_F(LoadError, BufferViewExceedsBuffer) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["bufferViews"][1]["byteLength"] = 100; }), "bufferViews[1]",
                    "byteOffset 36 + byteLength 100 exceeds buffers[0] (48 bytes)"));
}

TEST_F(LoadError, DataUriShorterThanByteLength) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["buffers"][0]["byteLength"] = 60; }), "buffers[0]",
                    "data URI holds 48 bytes but byteLength is 60"));
}

TEST_F(LoadError, DataUriBadBase64) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["buffers"][0]["uri"] = d["buffers"][0]["uri"].get<std::string>() + "*"; }),
                    "buffers[0].uri", "invalid base64"));
}

TEST_F(LoadError, AccessorCountAboveLimit) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["accessors"][0]["count"] = 60000000; }), "accessors[0]", "exceeds the limit"));
}

TEST_F(LoadError, NegativeCount) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["accessors"][0]["count"] = -3; }), "accessors[0].count", "out of range"));
}

TEST_F(LoadError, UnknownComponentType) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["accessors"][0]["componentType"] = 5124; }), "accessors[0].componentType",
                    "not a glTF component type"));
}

TEST_F(LoadError, UnknownAccessorType) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["accessors"][0]["type"] = "VEC5"; }), "accessors[0].type", "unknown type"));
}

// ---- geometry content ------------------------------------------------------------------

TEST_F(LoadError, IndexValueBeyondVertexCount) {
  GltfBuilder b;
  b.AddTriangles({0, 0, 0, 1, 0, 0, 0, 0, -1}, {0, 1, 3});
  EXPECT_TRUE(Fails(Write(b), "accessors[1]", "index value 3 at element 2 >= vertex count 3"));
}

TEST_F(LoadError, PositionsNotVec3) {
  GltfBuilder b;
  b.AddNode({{"mesh", b.AddMesh({{"attributes", {{"POSITION", b.AddFloats({0, 0, 1, 0, 0, 1}, "VEC2")}}}})}});
  EXPECT_TRUE(Fails(Write(b), "meshes[0].primitives[0].attributes.POSITION", "must be VEC3 float, but accessors[0] is VEC2"));
}

TEST_F(LoadError, PositionsNotFloat) {
  GltfBuilder b;
  const std::vector<uint16_t> p = {0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
  const int pos = b.AddAccessor(b.AddView(testing::ToBytes(p)), 5123, 3, "VEC3");
  b.AddNode({{"mesh", b.AddMesh({{"attributes", {{"POSITION", pos}}}})}});
  EXPECT_TRUE(Fails(Write(b), "meshes[0].primitives[0].attributes.POSITION", "unsigned short"));
}

TEST_F(LoadError, IndicesFloat) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["meshes"][0]["primitives"][0]["indices"] = 0; }),
                    "meshes[0].primitives[0].indices", "indices must be SCALAR"));
}

TEST_F(LoadError, IndicesSignedShort) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) {
                      d["accessors"][1]["componentType"] = 5122;
                      d["accessors"][1]["count"] = 6;
                    }),
                    "meshes[0].primitives[0].indices", "but accessors[1] is SCALAR short"));
}

TEST_F(LoadError, UvsNotVec2) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = 0; }),
                    "meshes[0].primitives[0].attributes.TEXCOORD_0", "TEXCOORD_0 must be VEC2"));
}

TEST_F(LoadError, UvsIntegerNotNormalized) {
  GltfBuilder b = MinimalTriangle();
  const std::vector<uint16_t> uv = {0, 0, 1, 0, 0, 1};
  const int acc = b.AddAccessor(b.AddView(testing::ToBytes(uv)), 5123, 3, "VEC2");
  b.doc()["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = acc;
  EXPECT_TRUE(Fails(Write(b), "meshes[0].primitives[0].attributes.TEXCOORD_0", "integers normalized"));
}

TEST_F(LoadError, NormalCountDiffers) {
  GltfBuilder b = MinimalTriangle();
  b.doc()["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = b.AddFloats({0, 1, 0, 0, 1, 0}, "VEC3");
  EXPECT_TRUE(Fails(Write(b), "meshes[0].primitives[0].attributes.NORMAL", "count 2 differs from POSITION count 3"));
}

TEST_F(LoadError, NanPosition) {
  GltfBuilder b;
  b.AddTriangles({0, 0, 0, std::numeric_limits<float>::quiet_NaN(), 0, 0, 0, 0, -1}, {0, 1, 2});
  EXPECT_TRUE(Fails(Write(b), "accessors[0]", "POSITION element 1 is not finite"));
}

TEST_F(LoadError, InfinitePosition) {
  GltfBuilder b;
  b.AddTriangles({0, 0, 0, 1, 0, 0, 0, 0, -std::numeric_limits<float>::infinity()}, {0, 1, 2});
  EXPECT_TRUE(Fails(Write(b), "accessors[0]", "POSITION element 2 is not finite"));
}

TEST_F(LoadError, NanNormal) {
  GltfBuilder b = MinimalTriangle();
  b.doc()["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] =
      b.AddFloats({0, 1, 0, 0, 1, 0, 0, std::numeric_limits<float>::quiet_NaN(), 0}, "VEC3");
  EXPECT_TRUE(Fails(Write(b), "accessors[2]", "NORMAL element 2 is not finite"));
}

TEST_F(LoadError, WorldPositionOverflowsFloat) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["scale"] = {1e300, 1, 1}; }), "nodes[0] \"tri\"", "overflows"));
}

TEST_F(LoadError, InfiniteMatrixValue) {
  // JSON has no infinity; an overflowing literal is refused by the parser.
  std::string text = MinimalTriangle().Json().dump();
  text.insert(text.find("\"name\":\"tri\""), "\"matrix\":[1e400,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1],");
  EXPECT_TRUE(Fails(Write(text), "JSON", "number overflow parsing '1e400'"));
}

TEST_F(LoadError, MatrixWrongLength) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0}; }),
                    "nodes[0] \"tri\".matrix", "must be a list of 16 numbers, got a list of 12"));
}

TEST_F(LoadError, MatrixNotAffine) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["matrix"] = {1, 0, 0, 0.5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }),
                    "nodes[0] \"tri\".matrix", "affine"));
}

TEST_F(LoadError, TranslationNotNumbers) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["translation"] = {0, "up", 0}; }), "nodes[0] \"tri\".translation[1]",
                    "must be a number"));
}

TEST_F(LoadError, RotationNotUnit) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["rotation"] = {0, 0, 0, 2}; }), "nodes[0] \"tri\".rotation",
                    "unit length"));
}

TEST_F(LoadError, MatrixAndTrsTogether) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) {
                      d["nodes"][0]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
                      d["nodes"][0]["scale"] = {1, 1, 1};
                    }),
                    "nodes[0] \"tri\"", "both \"matrix\" and \"scale\""));
}

TEST_F(LoadError, PointsRefused) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["meshes"][0]["primitives"][0]["mode"] = 0; }), "meshes[0].primitives[0]",
                    "mode 0 (points) is not supported"));
}

TEST_F(LoadError, LinesRefused) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["meshes"][0]["primitives"][0]["mode"] = 1; }), "meshes[0].primitives[0]",
                    "mode 1 (lines)"));
}

TEST_F(LoadError, LineStripRefused) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["meshes"][0]["primitives"][0]["mode"] = 3; }), "meshes[0].primitives[0]",
                    "mode 3 (line strip)"));
}

TEST_F(LoadError, UnknownMode) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["meshes"][0]["primitives"][0]["mode"] = 7; }), "meshes[0].primitives[0].mode",
                    "out of range [0, 6]"));
}

TEST_F(LoadError, TriangleListNotMultipleOfThree) {
  GltfBuilder b;
  b.AddTriangles({0, 0, 0, 1, 0, 0, 0, 0, -1}, {0, 1, 2, 0});
  EXPECT_TRUE(Fails(Write(b), "meshes[0].primitives[0]", "not a multiple of 3"));
}

TEST_F(LoadError, SparseAccessorRefused) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) {
                      d["accessors"][0]["sparse"] = {{"count", 1},
                                                     {"indices", {{"bufferView", 1}, {"componentType", 5125}}},
                                                     {"values", {{"bufferView", 0}}}};
                    }),
                    "accessors[0]", "sparse accessors are not supported"));
}

TEST_F(LoadError, AccessorWithoutBufferView) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["accessors"][0].erase("bufferView"); }), "accessors[0]", "has no bufferView"));
}

TEST_F(LoadError, MissingPosition) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["meshes"][0]["primitives"][0]["attributes"] = {{"NORMAL", 0}}; }),
                    "meshes[0].primitives[0].attributes", "missing POSITION"));
}

TEST_F(LoadError, NoTriangles) {
  GltfBuilder b;
  b.AddTriangles({0, 0, 0, 1, 0, 0, 0, 0, -1}, {0, 0, 1});
  EXPECT_TRUE(Fails(Write(b), "scenes[0]", "has no triangles"));
}

TEST_F(LoadError, NoMeshNodes) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0].erase("mesh"); }), "scenes[0]", "has no triangles"));
}

// ---- hierarchy -----------------------------------------------------------------------------

TEST_F(LoadError, NodeIsItsOwnChild) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["children"] = {0}; }), "nodes[0] \"tri\"", "is its own child"));
}

TEST_F(LoadError, NodeCycle) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) {
                      d["nodes"].push_back({{"children", {2}}});  // 1 -> 2 -> 1, unreachable from the root
                      d["nodes"].push_back({{"children", {1}}});
                    }),
                    "nodes[1]", "is its own ancestor (node cycle)"));
}

TEST_F(LoadError, NodeWithTwoParents) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) {
                      d["nodes"].push_back({{"children", {0}}});
                      d["nodes"].push_back({{"children", {0}}});
                      d["scenes"][0]["nodes"] = {1, 2};
                    }),
                    "nodes[0]", "has two parents, nodes[1] and nodes[2]"));
}

TEST_F(LoadError, SceneRootIsAChild) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) {
                      d["nodes"].push_back({{"children", {0}}});
                      d["scenes"][0]["nodes"] = {1, 0};
                    }),
                    "scenes[0].nodes[1]", "nodes[0] is a child of nodes[1], not a root node"));
}

TEST_F(LoadError, SceneRootListedTwice) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["scenes"][0]["nodes"] = {0, 0}; }), "scenes[0].nodes[1]", "listed twice"));
}

// ---- external files ----------------------------------------------------------------------

// MinimalTriangle with buffers[0] at `uri`.
json ExternalBuffer(const std::string& uri) {
  GltfBuilder b = MinimalTriangle();
  json doc = b.Json();
  doc["buffers"][0]["uri"] = uri;
  return doc;
}

TEST_F(LoadError, MissingExternalBuffer) {
  EXPECT_TRUE(Fails(WriteJson(ExternalBuffer("mesh.bin")), "buffers[0]", "uri \"mesh.bin\": file not found"));
}

TEST_F(LoadError, ExternalBufferWrongSize) {
  dir_.Write("mesh.bin", Bytes(40, 0));
  EXPECT_TRUE(Fails(WriteJson(ExternalBuffer("mesh.bin")), "buffers[0]", "has 40 bytes but byteLength is 48"));
}

TEST_F(LoadError, ParentDirectoryEscape) {
  dir_.Write("mesh.bin", MinimalTriangle().bin());  // exists one level up from the scene
  EXPECT_TRUE(Fails(dir_.Write("sub/bad.gltf", ExternalBuffer("../mesh.bin").dump()), "buffers[0]",
                    "uri \"../mesh.bin\": '..' is refused"));
}

TEST_F(LoadError, PercentEncodedEscape) {
  dir_.Write("mesh.bin", MinimalTriangle().bin());
  EXPECT_TRUE(Fails(dir_.Write("sub/bad.gltf", ExternalBuffer("%2e%2e/mesh.bin").dump()), "buffers[0]", "'..' is refused"));
}

TEST_F(LoadError, AbsolutePath) {
  const std::string absolute = dir_.Write("mesh.bin", MinimalTriangle().bin());
  EXPECT_TRUE(Fails(WriteJson(ExternalBuffer(absolute)), "buffers[0]", "absolute paths are refused"));
}

TEST_F(LoadError, FileSchemeUri) {
  const std::string absolute = dir_.Write("mesh.bin", MinimalTriangle().bin());
  EXPECT_TRUE(Fails(WriteJson(ExternalBuffer("file://" + absolute)), "buffers[0]", "URI schemes"));
}

TEST_F(LoadError, HttpUri) {
  EXPECT_TRUE(Fails(WriteJson(ExternalBuffer("https://example.com/mesh.bin")), "buffers[0]",
                    "uri \"https://example.com/mesh.bin\": URI schemes"));
}

TEST_F(LoadError, UnsupportedDataUri) {
  EXPECT_TRUE(Fails(WriteJson(ExternalBuffer("data:text/html;base64,AAAA")), "buffers[0].uri", "unsupported data URI"));
}

TEST_F(LoadError, SymlinkOutOfTheFolder) {
  testing::TempDir elsewhere;
  const std::string target = elsewhere.Write("mesh.bin", MinimalTriangle().bin());
  std::filesystem::create_symlink(target, dir_.path() / "link.bin");
  EXPECT_TRUE(Fails(WriteJson(ExternalBuffer("link.bin")), "buffers[0]", "resolves outside the scene folder"));
}

TEST_F(LoadError, BufferWithoutUriInGltf) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["buffers"][0].erase("uri"); }), "buffers[0]", "missing \"uri\""));
}

// ---- images ----------------------------------------------------------------------------------

json WithTexture(const json& image) {
  json doc = MinimalTriangle().Json();
  doc["images"] = {image};
  doc["textures"] = {{{"source", 0}}};
  doc["materials"] = {{{"name", "m"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  return doc;
}

TEST_F(LoadError, MissingExternalImage) {
  EXPECT_TRUE(Fails(WriteJson(WithTexture({{"uri", "wall.png"}})), "images[0]", "uri \"wall.png\": file not found"));
}

TEST_F(LoadError, ImageEscapesFolder) {
  EXPECT_TRUE(Fails(WriteJson(WithTexture({{"uri", "/etc/hostname"}})), "images[0]", "absolute paths are refused"));
}

TEST_F(LoadError, ImageDoesNotDecode) {
  std::vector<uchar> png;
  cv::imencode(".png", cv::Mat(8, 8, CV_8UC3, cv::Scalar(10, 20, 30)), png);
  Bytes bytes(png.begin(), png.begin() + 40);  // signature and IHDR survive, the data does not
  bytes.resize(60, 0x55);
  dir_.Write("wall.png", bytes);
  EXPECT_TRUE(Fails(WriteJson(WithTexture({{"uri", "wall.png"}})), "images[0]", "does not decode (corrupt PNG data)"));
}

TEST_F(LoadError, ImageNotPngOrJpeg) {
  dir_.Write("wall.png", std::string("GIF89a not really"));
  EXPECT_TRUE(Fails(WriteJson(WithTexture({{"uri", "wall.png"}})), "images[0]", "not a PNG or JPEG"));
}

TEST_F(LoadError, ImageDimensionsAboveLimit) {
  std::vector<uchar> png;
  cv::imencode(".png", cv::Mat(1, 1, CV_8UC3, cv::Scalar(0, 0, 0)), png);
  png[16] = 0x00, png[17] = 0x01, png[18] = 0x86, png[19] = 0xA0;  // width 100000
  dir_.Write("wall.png", Bytes(png.begin(), png.end()));
  EXPECT_TRUE(Fails(WriteJson(WithTexture({{"uri", "wall.png"}})), "images[0]", "outside the limits"));
}

TEST_F(LoadError, ImageWithoutSource) {
  EXPECT_TRUE(Fails(WriteJson(WithTexture({{"mimeType", "image/png"}})), "images[0]", "neither \"uri\" nor \"bufferView\""));
}

TEST_F(LoadError, TextureWithoutSource) {
  json doc = WithTexture({{"uri", testing::DataUri(Bytes{0x89, 'P', 'N', 'G'}, "image/png")}});
  doc["textures"][0].erase("source");
  EXPECT_TRUE(Fails(WriteJson(doc), "textures[0]", "has no \"source\""));
}

TEST_F(LoadError, BadSamplerEnum) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["samplers"] = {{{"wrapS", 1234}}}; }), "samplers[0].wrapS", "is not 10497"));
}

TEST_F(LoadError, SecondTexCoordRefused) {
  json doc = WithTexture({{"uri", testing::DataUri(Bytes{1, 2, 3}, "image/png")}});
  doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"] = 1;
  EXPECT_TRUE(Fails(WriteJson(doc), "materials[0] \"m\".pbrMetallicRoughness.baseColorTexture.texCoord", "only TEXCOORD_0"));
}

// ---- classes and instances -----------------------------------------------------------------

TEST_F(LoadError, UnknownClassName) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["extras"] = {{"class", "sofa"}}; }), "nodes[0] \"tri\".extras.class",
                    "unknown class \"sofa\""));
}

TEST_F(LoadError, ClassNotAString) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["extras"] = {{"class", 2}}; }), "nodes[0] \"tri\".extras.class",
                    "must be a string"));
}

TEST_F(LoadError, UnknownClassOnMeshlessParent) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) {
                      d["nodes"].push_back({{"name", "group"}, {"extras", {{"class", "Wall"}}}, {"children", {0}}});
                      d["scenes"][0]["nodes"] = {1};
                    }),
                    "nodes[1] \"group\".extras.class", "unknown class \"Wall\""));
}

TEST_F(LoadError, NonIntegerInstance) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["extras"] = {{"instance", 1.5}}; }),
                    "nodes[0] \"tri\".extras.instance", "must be an integer, got 1.5"));
}

TEST_F(LoadError, StringInstance) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["extras"] = {{"instance", "7"}}; }),
                    "nodes[0] \"tri\".extras.instance", "must be an integer"));
}

TEST_F(LoadError, InstanceZero) {
  EXPECT_TRUE(Fails(Corrupt([](json& d) { d["nodes"][0]["extras"] = {{"instance", 0}}; }),
                    "nodes[0] \"tri\".extras.instance", "out of range [1, 65535]"));
}

// ---- materials -------------------------------------------------------------------------------

json WithMaterial(const json& material) {
  json doc = MinimalTriangle().Json();
  doc["materials"] = {material};
  doc["meshes"][0]["primitives"][0]["material"] = 0;
  return doc;
}

TEST_F(LoadError, IrAlbedoOutOfRange) {
  EXPECT_TRUE(Fails(WriteJson(WithMaterial({{"name", "tile"}, {"extras", {{"ir_albedo", 1.5}}}})),
                    "materials[0] \"tile\".extras.ir_albedo", "must be a number in [0, 1], got 1.5"));
}

TEST_F(LoadError, IrAlbedoWrongType) {
  EXPECT_TRUE(Fails(WriteJson(WithMaterial({{"name", "tile"}, {"extras", {{"ir_albedo", "high"}}}})),
                    "materials[0] \"tile\".extras.ir_albedo", "got string \"high\""));
}

TEST_F(LoadError, SpecularWrongType) {
  EXPECT_TRUE(Fails(WriteJson(WithMaterial({{"name", "mirror"}, {"extras", {{"specular", 1}}}})),
                    "materials[0] \"mirror\".extras.specular", "must be true or false"));
}

TEST_F(LoadError, TransparentWrongType) {
  EXPECT_TRUE(Fails(WriteJson(WithMaterial({{"extras", {{"transparent", "yes"}}}})), "materials[0].extras.transparent",
                    "must be true or false"));
}

TEST_F(LoadError, BaseColorFactorOutOfRange) {
  EXPECT_TRUE(Fails(WriteJson(WithMaterial({{"pbrMetallicRoughness", {{"baseColorFactor", {1, 2, 0, 1}}}}})),
                    "materials[0].pbrMetallicRoughness.baseColorFactor[1]", "outside [0, 1]"));
}

// ---- hazards ----------------------------------------------------------------------------------

json WithHazards(const json& hazards) {
  json doc = MinimalTriangle().Json();
  doc["scenes"][0]["extras"] = {{"hazards", hazards}};
  return doc;
}

const json kDrop = {{"type", "drop_off"}, {"edge", {{0, 0, -1}, {1, 0, -1}}}, {"depth", 0.4}};

TEST_F(LoadError, HazardsNotAList) {
  EXPECT_TRUE(Fails(WriteJson(WithHazards(kDrop)), "scenes[0].extras.hazards", "must be a list"));
}

TEST_F(LoadError, HazardUnknownType) {
  json h = kDrop;
  h["type"] = "cliff";
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({kDrop, kDrop, h}))), "scenes[0].extras.hazards[2].type", "unknown hazard type \"cliff\""));
}

TEST_F(LoadError, HazardMissingType) {
  json h = kDrop;
  h.erase("type");
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({h}))), "scenes[0].extras.hazards[0]", "missing required \"type\""));
}

TEST_F(LoadError, HazardMissingField) {
  json h = kDrop;
  h.erase("depth");
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({h}))), "scenes[0].extras.hazards[0]", "missing required \"depth\""));
}

TEST_F(LoadError, HazardEdgeWrongLength) {
  json h = kDrop;
  h["edge"] = {{0, 0, -1}, {1, 0, -1}, {2, 0, -1}};
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({kDrop, kDrop, h}))), "scenes[0].extras.hazards[2].edge", "(2 points)"));
}

TEST_F(LoadError, HazardPointWrongLength) {
  json h = kDrop;
  h["edge"] = {{0, 0}, {1, 0, -1}};
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({h}))), "scenes[0].extras.hazards[0].edge[0]", "list of 3 numbers"));
}

TEST_F(LoadError, HazardPointNotANumber) {
  json h = kDrop;
  h["edge"] = {{0, 0, -1}, {1, nullptr, -1}};
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({h}))), "scenes[0].extras.hazards[0].edge[1][1]", "must be a number, got null"));
}

TEST_F(LoadError, HazardNonFiniteValue) {
  std::string text = WithHazards(json::array({kDrop})).dump();
  const size_t at = text.find("\"depth\":0.4");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 11, "\"depth\":-1e999");
  EXPECT_TRUE(Fails(Write(text), "JSON", "number overflow"));
}

TEST_F(LoadError, HazardNegativeDepth) {
  json h = kDrop;
  h["depth"] = -0.2;
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({h}))), "scenes[0].extras.hazards[0].depth", "must be > 0"));
}

TEST_F(LoadError, HazardDegenerateEdge) {
  json h = kDrop;
  h["edge"] = {{1, 0, -1}, {1, 0, -1}};
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({h}))), "scenes[0].extras.hazards[0].edge", "coincide"));
}

TEST_F(LoadError, HazardStepsNotInteger) {
  const json h = {{"type", "stairs_up"}, {"edge", {{0, 0, -1}, {1, 0, -1}}}, {"steps", 2.5}, {"rise", 0.17}, {"run", 0.3}};
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({h}))), "scenes[0].extras.hazards[0].steps", "must be an integer"));
}

TEST_F(LoadError, HazardDoorMissingPosts) {
  const json h = {{"type", "door_open"}, {"height", 2.0}};
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({h}))), "scenes[0].extras.hazards[0]", "missing required \"posts\""));
}

TEST_F(LoadError, HazardRampSlopeTooSteep) {
  const json h = {{"type", "ramp"}, {"edge", {{0, 0, -1}, {1, 0, -1}}}, {"slope_deg", 95}};
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({h}))), "scenes[0].extras.hazards[0].slope_deg", "must be < 90"));
}

TEST_F(LoadError, HazardUnknownField) {
  json h = kDrop;
  h["dpeth"] = 0.4;
  EXPECT_TRUE(Fails(WriteJson(WithHazards(json::array({h}))), "scenes[0].extras.hazards[0].dpeth", "unknown field"));
}

// ---- raw bytes in the input -----------------------------------------------------------
// The error quotes what the file holds; whatever bytes those are, the message
// is one line of valid UTF-8 without control characters, each bad byte shown
// as the four characters \xNN (core::EscapeForMessage).

// The InputError message of loading `path`.
std::string LoadErrorMessage(const std::string& path) {
  try {
    LoadScene(path);
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "(loaded without error)";
}

// Raw bytes in the file: nlohmann-json refuses them and quotes what it read.
TEST_F(LoadError, RawBytesInKeyAndValueAreEscaped) {
  const std::string bad = "\xc3\x28\xff\x1b[31m";
  const std::string path =
      Write("{\"asset\": {\"version\": \"2.0\"}, \"extras\": {\"" + bad + "\": \"" + bad + "\"}}", "bad\x1b[31m\xff.gltf");
  const std::string message = LoadErrorMessage(path);
  EXPECT_TRUE(wheelsight::testing::IsOneSafeLine(message)) << message;
  EXPECT_EQ(message.rfind((dir_.path() / "bad\\x1b[31m\\xff.gltf").string() + ": JSON: at byte 44: ", 0), 0u) << message;
  EXPECT_NE(message.find("ill-formed UTF-8 byte; last read: '\"\\xc3('"), std::string::npos) << message;
}

TEST_F(LoadError, RawEscapeCharacterInKeyIsEscaped) {
  const std::string path = Write("{\"asset\": {\"version\": \"2.0\"}, \"\x1b[31m\xc3\x28\xff\": 1}");
  const std::string message = LoadErrorMessage(path);
  EXPECT_TRUE(wheelsight::testing::IsOneSafeLine(message)) << message;
  EXPECT_TRUE(Fails(path, "JSON", "control character U+001B (ESC)"));
}

// Bytes written as JSON escapes ("\u001b") reach the loader as raw bytes in
// keys and values; the messages that quote them escape them, and keep valid
// UTF-8 such as the degree sign.
TEST_F(LoadError, EscapedControlCharactersInKeyAndValueAreEscaped) {
  const std::string red = "\x1b[31m";
  json h = kDrop;
  h[red + "\xc2\xb0"] = 1;
  const std::string key_message = LoadErrorMessage(WriteJson(WithHazards(json::array({h}))));
  EXPECT_TRUE(wheelsight::testing::IsOneSafeLine(key_message)) << key_message;
  EXPECT_NE(key_message.find(": scenes[0].extras.hazards[0].\\x1b[31m\xc2\xb0: unknown field for a drop_off hazard"),
            std::string::npos)
      << key_message;

  const std::string path = Corrupt([&](json& d) {
    d["nodes"][0]["name"] = red + "tri";
    d["nodes"][0]["extras"] = {{"class", red + "sofa\xc2\xb0"}};
  });
  const std::string value_message = LoadErrorMessage(path);
  EXPECT_TRUE(wheelsight::testing::IsOneSafeLine(value_message)) << value_message;
  EXPECT_TRUE(Fails(path, "nodes[0] \"\\x1b[31mtri\".extras.class", "unknown class \"\\x1b[31msofa\xc2\xb0\""));
}

}  // namespace
}  // namespace wheelsight::scenes
