// A minimal glTF 2.0 document writer for scenes built in code: triangle
// meshes (POSITION, NORMAL, TEXCOORD_0, u16/u32 indices), metallic-roughness
// materials, embedded images, nodes with extras. Everything (buffer and
// images) is embedded as base64 data: URIs, so a scene is one self-contained
// .gltf file. Output is deterministic: the same calls give the same bytes
// (keys are sorted, numbers printed shortest-round-trip, no timestamps).
// The contract it serves: docs/scene-format.md.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace wheelsight::scenes {

// Triangle soup of one glTF primitive: per-vertex attributes plus indices
// (three per triangle, counter-clockwise seen from outside).
struct MeshData {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;   // unit length, same count as positions
  std::vector<Eigen::Vector2f> uvs;       // TEXCOORD_0, same count as positions
  std::vector<uint32_t> indices;

  bool empty() const { return indices.empty(); }
  void Append(const MeshData& other);
};

struct GltfMaterial {
  std::string name;
  Eigen::Vector4f base_color_factor = Eigen::Vector4f::Ones();  // linear RGBA
  int base_color_texture = -1;   // index returned by AddTexture, -1 = none
  float metallic = 0.0f;
  float roughness = 0.9f;        // matte indoor surfaces
  nlohmann::json extras;         // e.g. {"ir_albedo": 0.55}; null = none
};

class GltfDocument {
 public:
  // Adds an image (encoded bytes, e.g. PNG) with a repeat-wrapping,
  // trilinear sampler; returns the texture index.
  int AddTexture(const std::string& name, const std::string& mime_type,
                 const std::vector<uint8_t>& encoded);
  int AddMaterial(const GltfMaterial& material);
  // One mesh with one primitive per (geometry, material) pair; empty
  // geometries are skipped (at least one must be non-empty). Returns the mesh index.
  int AddMesh(const std::string& name, const std::vector<std::pair<MeshData, int>>& primitives);
  // A node; mesh -1 = none. extras null = none. Returns the node index.
  int AddNode(const std::string& name, int mesh, const nlohmann::json& extras,
              const std::vector<int>& children = {});
  // Nodes listed in the scene (roots); by default every node that is nobody's child.
  void SetSceneExtras(const nlohmann::json& extras) { scene_extras_ = extras; }
  void SetAssetExtras(const nlohmann::json& extras) { asset_extras_ = extras; }

  int NodeCount() const { return static_cast<int>(nodes_.size()); }
  // The finished document, buffer embedded as a data: URI.
  nlohmann::json ToJson() const;

 private:
  // Appends bytes to the single binary buffer (4-byte aligned); returns the buffer view index.
  int AddBufferView(const void* data, size_t bytes, int target);

  std::vector<uint8_t> buffer_;
  nlohmann::json buffer_views_ = nlohmann::json::array();
  nlohmann::json accessors_ = nlohmann::json::array();
  nlohmann::json meshes_ = nlohmann::json::array();
  nlohmann::json materials_ = nlohmann::json::array();
  nlohmann::json textures_ = nlohmann::json::array();
  nlohmann::json images_ = nlohmann::json::array();
  nlohmann::json nodes_ = nlohmann::json::array();
  std::vector<bool> is_child_;
  nlohmann::json scene_extras_;
  nlohmann::json asset_extras_;
};

std::string Base64Encode(const uint8_t* data, size_t size);
// Decodes standard base64 (no line breaks); false on a bad character or length.
bool Base64Decode(const std::string& text, std::vector<uint8_t>* out);

// Serialises `gltf` (1-space indent, trailing newline) and writes it through
// a temporary file and a rename, so a reader never sees half a scene. Throws
// core::InputError naming the path when it cannot be written.
void WriteGltf(const nlohmann::json& gltf, const std::string& path);
// The exact bytes WriteGltf writes.
std::string SerializeGltf(const nlohmann::json& gltf);

// Writes any text file the same atomic way (used for trajectories).
void WriteTextFileAtomic(const std::string& path, const std::string& text);

}  // namespace wheelsight::scenes
