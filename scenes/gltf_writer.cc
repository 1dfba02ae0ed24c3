#include "scenes/gltf_writer.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include "core/check.h"

namespace wheelsight::scenes {
namespace {

// glTF enums (glTF 2.0 spec, section 5).
constexpr int kFloat = 5126;
constexpr int kUnsignedShort = 5123;
constexpr int kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
constexpr int kTriangles = 4;
constexpr int kRepeat = 10497;
constexpr int kLinear = 9729;
constexpr int kLinearMipmapLinear = 9987;

// Short decimal for factors (0.8f prints as 0.8, not 0.800000011920929).
double Tidy(float value) { return std::round(static_cast<double>(value) * 1e6) / 1e6; }

constexpr char kBase64Alphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

}  // namespace

void MeshData::Append(const MeshData& other) {
  const uint32_t base = static_cast<uint32_t>(positions.size());
  positions.insert(positions.end(), other.positions.begin(), other.positions.end());
  normals.insert(normals.end(), other.normals.begin(), other.normals.end());
  uvs.insert(uvs.end(), other.uvs.begin(), other.uvs.end());
  for (uint32_t index : other.indices) indices.push_back(base + index);
}

std::string Base64Encode(const uint8_t* data, size_t size) {
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const uint32_t v = (uint32_t{data[i]} << 16) | (uint32_t{data[i + 1]} << 8) | data[i + 2];
    out.push_back(kBase64Alphabet[(v >> 18) & 63]);
    out.push_back(kBase64Alphabet[(v >> 12) & 63]);
    out.push_back(kBase64Alphabet[(v >> 6) & 63]);
    out.push_back(kBase64Alphabet[v & 63]);
  }
  if (i < size) {
    uint32_t v = uint32_t{data[i]} << 16;
    if (i + 1 < size) v |= uint32_t{data[i + 1]} << 8;
    out.push_back(kBase64Alphabet[(v >> 18) & 63]);
    out.push_back(kBase64Alphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < size ? kBase64Alphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

bool Base64Decode(const std::string& text, std::vector<uint8_t>* out) {
  out->clear();
  if (text.size() % 4 != 0) return false;
  int8_t table[256];
  std::memset(table, -1, sizeof(table));
  for (int i = 0; i < 64; ++i) table[static_cast<uint8_t>(kBase64Alphabet[i])] = static_cast<int8_t>(i);
  out->reserve(text.size() / 4 * 3);
  for (size_t i = 0; i < text.size(); i += 4) {
    uint32_t v = 0;
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = text[i + k];
      if (c == '=') {
        // Padding only in the last two places of the last quartet.
        if (i + 4 != text.size() || k < 2) return false;
        ++pad;
        v <<= 6;
        continue;
      }
      if (pad > 0) return false;
      const int8_t d = table[static_cast<uint8_t>(c)];
      if (d < 0) return false;
      v = (v << 6) | static_cast<uint32_t>(d);
    }
    out->push_back(static_cast<uint8_t>(v >> 16));
    if (pad < 2) out->push_back(static_cast<uint8_t>(v >> 8));
    if (pad < 1) out->push_back(static_cast<uint8_t>(v));
  }
  return true;
}

int GltfDocument::AddBufferView(const void* data, size_t bytes, int target) {
  while (buffer_.size() % 4 != 0) buffer_.push_back(0);
  const size_t offset = buffer_.size();
  const uint8_t* begin = static_cast<const uint8_t*>(data);
  buffer_.insert(buffer_.end(), begin, begin + bytes);
  buffer_views_.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}, {"target", target}});
  return static_cast<int>(buffer_views_.size()) - 1;
}

int GltfDocument::AddTexture(const std::string& name, const std::string& mime_type,
                             const std::vector<uint8_t>& encoded) {
  WS_CHECK(!encoded.empty(), "texture " << name << " has no bytes");
  images_.push_back({{"name", name},
                     {"mimeType", mime_type},
                     {"uri", "data:" + mime_type + ";base64," + Base64Encode(encoded.data(), encoded.size())}});
  textures_.push_back({{"name", name}, {"sampler", 0}, {"source", images_.size() - 1}});
  return static_cast<int>(textures_.size()) - 1;
}

int GltfDocument::AddMaterial(const GltfMaterial& material) {
  WS_CHECK(material.base_color_texture < static_cast<int>(textures_.size()), "material " << material.name);
  nlohmann::json pbr = {{"baseColorFactor",
                         {Tidy(material.base_color_factor[0]), Tidy(material.base_color_factor[1]),
                          Tidy(material.base_color_factor[2]), Tidy(material.base_color_factor[3])}},
                        {"metallicFactor", Tidy(material.metallic)},
                        {"roughnessFactor", Tidy(material.roughness)}};
  if (material.base_color_texture >= 0) {
    pbr["baseColorTexture"] = {{"index", material.base_color_texture}, {"texCoord", 0}};
  }
  nlohmann::json entry = {{"name", material.name}, {"pbrMetallicRoughness", pbr}};
  if (!material.extras.is_null()) entry["extras"] = material.extras;
  materials_.push_back(entry);
  return static_cast<int>(materials_.size()) - 1;
}

int GltfDocument::AddMesh(const std::string& name, const std::vector<std::pair<MeshData, int>>& primitives) {
  nlohmann::json prims = nlohmann::json::array();
  for (const auto& [data, material] : primitives) {
    if (data.empty()) continue;
    const size_t n = data.positions.size();
    WS_CHECK(data.normals.size() == n && data.uvs.size() == n, "mesh " << name << ": attribute counts differ");
    WS_CHECK(data.indices.size() % 3 == 0, "mesh " << name << ": index count not a multiple of 3");
    WS_CHECK(material >= 0 && material < static_cast<int>(materials_.size()), "mesh " << name << ": material");
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
    Eigen::Vector3f hi = Eigen::Vector3f::Constant(std::numeric_limits<float>::lowest());
    std::vector<float> positions, normals, uvs;
    positions.reserve(3 * n);
    normals.reserve(3 * n);
    uvs.reserve(2 * n);
    for (size_t i = 0; i < n; ++i) {
      lo = lo.cwiseMin(data.positions[i]);
      hi = hi.cwiseMax(data.positions[i]);
      for (int k = 0; k < 3; ++k) positions.push_back(data.positions[i][k]);
      for (int k = 0; k < 3; ++k) normals.push_back(data.normals[i][k]);
      for (int k = 0; k < 2; ++k) uvs.push_back(data.uvs[i][k]);
    }
    for (uint32_t index : data.indices) WS_CHECK(index < n, "mesh " << name << ": index out of range");
    const int position_view = AddBufferView(positions.data(), positions.size() * sizeof(float), kArrayBuffer);
    const int normal_view = AddBufferView(normals.data(), normals.size() * sizeof(float), kArrayBuffer);
    const int uv_view = AddBufferView(uvs.data(), uvs.size() * sizeof(float), kArrayBuffer);
    int index_view = -1;
    int index_type = kUnsignedShort;
    if (n <= 65535) {
      std::vector<uint16_t> indices(data.indices.begin(), data.indices.end());
      index_view = AddBufferView(indices.data(), indices.size() * sizeof(uint16_t), kElementArrayBuffer);
    } else {
      index_type = kUnsignedInt;
      index_view = AddBufferView(data.indices.data(), data.indices.size() * sizeof(uint32_t), kElementArrayBuffer);
    }
    auto add_accessor = [&](int view, int component, size_t count, const char* type) {
      accessors_.push_back({{"bufferView", view}, {"componentType", component}, {"count", count}, {"type", type}});
      return static_cast<int>(accessors_.size()) - 1;
    };
    const int position_accessor = add_accessor(position_view, kFloat, n, "VEC3");
    accessors_[position_accessor]["min"] = {double{lo.x()}, double{lo.y()}, double{lo.z()}};
    accessors_[position_accessor]["max"] = {double{hi.x()}, double{hi.y()}, double{hi.z()}};
    const int normal_accessor = add_accessor(normal_view, kFloat, n, "VEC3");
    const int uv_accessor = add_accessor(uv_view, kFloat, n, "VEC2");
    const int index_accessor = add_accessor(index_view, index_type, data.indices.size(), "SCALAR");
    prims.push_back({{"attributes", {{"POSITION", position_accessor}, {"NORMAL", normal_accessor},
                                     {"TEXCOORD_0", uv_accessor}}},
                     {"indices", index_accessor},
                     {"material", material},
                     {"mode", kTriangles}});
  }
  WS_CHECK(!prims.empty(), "mesh " << name << " has no triangles");
  meshes_.push_back({{"name", name}, {"primitives", prims}});
  return static_cast<int>(meshes_.size()) - 1;
}

int GltfDocument::AddNode(const std::string& name, int mesh, const nlohmann::json& extras,
                          const std::vector<int>& children) {
  nlohmann::json node = {{"name", name}};
  if (mesh >= 0) {
    WS_CHECK(mesh < static_cast<int>(meshes_.size()), "node " << name << ": mesh");
    node["mesh"] = mesh;
  }
  if (!extras.is_null()) node["extras"] = extras;
  if (!children.empty()) {
    for (int child : children) {
      WS_CHECK(child >= 0 && child < static_cast<int>(nodes_.size()) && !is_child_[child],
               "node " << name << ": child " << child);
      is_child_[child] = true;
    }
    node["children"] = children;
  }
  nodes_.push_back(node);
  is_child_.push_back(false);
  return static_cast<int>(nodes_.size()) - 1;
}

nlohmann::json GltfDocument::ToJson() const {
  nlohmann::json asset = {{"version", "2.0"}, {"generator", "wheelsight scene builder"}};
  if (!asset_extras_.is_null()) asset["extras"] = asset_extras_;
  nlohmann::json roots = nlohmann::json::array();
  for (size_t i = 0; i < nodes_.size(); ++i)
    if (!is_child_[i]) roots.push_back(i);
  nlohmann::json scene = {{"name", "scene"}, {"nodes", roots}};
  if (!scene_extras_.is_null()) scene["extras"] = scene_extras_;
  nlohmann::json gltf = {{"asset", asset},
                         {"scene", 0},
                         {"scenes", nlohmann::json::array({scene})},
                         {"nodes", nodes_},
                         {"meshes", meshes_},
                         {"materials", materials_},
                         {"accessors", accessors_},
                         {"bufferViews", buffer_views_},
                         {"buffers", nlohmann::json::array()}};
  gltf["buffers"].push_back({{"byteLength", buffer_.size()},
                             {"uri", "data:application/octet-stream;base64," +
                                         Base64Encode(buffer_.data(), buffer_.size())}});
  if (!textures_.empty()) {
    gltf["textures"] = textures_;
    gltf["images"] = images_;
    gltf["samplers"] = nlohmann::json::array();
    gltf["samplers"].push_back({{"magFilter", kLinear}, {"minFilter", kLinearMipmapLinear},
                                {"wrapS", kRepeat}, {"wrapT", kRepeat}});
  }
  return gltf;
}

std::string SerializeGltf(const nlohmann::json& gltf) { return gltf.dump(1) + "\n"; }

void WriteTextFileAtomic(const std::string& path, const std::string& text) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  std::error_code ec;
  if (target.has_parent_path()) {
    fs::create_directories(target.parent_path(), ec);
    if (ec) core::ThrowInputError(path, "cannot create folder " + target.parent_path().string() + ": " + ec.message());
  }
  const std::string temp = path + ".tmp";
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) core::ThrowInputError(path, "cannot open for writing");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) {
      fs::remove(temp, ec);
      core::ThrowInputError(path, "write failed");
    }
  }
  fs::rename(temp, target, ec);
  if (ec) {
    fs::remove(temp, ec);
    core::ThrowInputError(path, "cannot rename temporary file into place");
  }
}

void WriteGltf(const nlohmann::json& gltf, const std::string& path) {
  WriteTextFileAtomic(path, SerializeGltf(gltf));
}

}  // namespace wheelsight::scenes
