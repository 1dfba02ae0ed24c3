// Test helpers: build small glTF/GLB files in code (then corrupt them).
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace wheelsight::scenes::testing {

using json = nlohmann::json;
using Bytes = std::vector<uint8_t>;

inline std::string Base64(const Bytes& data) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < data.size(); i += 3) {
    const uint32_t v = uint32_t(data[i]) << 16 | uint32_t(data[i + 1]) << 8 | data[i + 2];
    for (int s = 18; s >= 0; s -= 6) out += kAlphabet[(v >> s) & 63];
  }
  if (i + 1 == data.size()) {
    const uint32_t v = uint32_t(data[i]) << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == data.size()) {
    const uint32_t v = uint32_t(data[i]) << 16 | uint32_t(data[i + 1]) << 8;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

inline std::string DataUri(const Bytes& data, const std::string& mime = "application/octet-stream") {
  return "data:" + mime + ";base64," + Base64(data);
}

template <typename T>
Bytes ToBytes(const std::vector<T>& values) {
  Bytes out(values.size() * sizeof(T));
  if (!out.empty()) std::memcpy(out.data(), values.data(), out.size());
  return out;
}

// A unique folder, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "ws_scene_test_XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }

  std::string Write(const std::string& name, const std::string& text) const {
    return Write(name, Bytes(text.begin(), text.end()));
  }
  std::string Write(const std::string& name, const Bytes& bytes) const {
    const std::filesystem::path p = path_ / name;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream out(p, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    return p.string();
  }

 private:
  std::filesystem::path path_;
};

// Builds a glTF document with one binary buffer (embedded as a data URI in
// .gltf, or as the BIN chunk of a .glb).
class GltfBuilder {
 public:
  GltfBuilder() {
    doc_ = {{"asset", {{"version", "2.0"}, {"generator", "wheelsight tests"}}},
            {"scene", 0},
            {"scenes", json::array({json{{"nodes", json::array()}}})},
            {"nodes", json::array()},
            {"meshes", json::array()},
            {"accessors", json::array()},
            {"bufferViews", json::array()}};
  }

  json& doc() { return doc_; }
  Bytes& bin() { return bin_; }

  // Appends bytes (4-byte aligned) as a new buffer view; returns its index.
  int AddView(const Bytes& bytes, int byte_stride = 0) {
    while (bin_.size() % 4 != 0) bin_.push_back(0);
    json view = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes.size()}};
    if (byte_stride > 0) view["byteStride"] = byte_stride;
    bin_.insert(bin_.end(), bytes.begin(), bytes.end());
    doc_["bufferViews"].push_back(view);
    return int(doc_["bufferViews"].size()) - 1;
  }

  int AddAccessor(int view, int component_type, size_t count, const std::string& type, size_t byte_offset = 0,
                  bool normalized = false) {
    json a = {{"bufferView", view}, {"componentType", component_type}, {"count", count}, {"type", type}};
    if (byte_offset > 0) a["byteOffset"] = byte_offset;
    if (normalized) a["normalized"] = true;
    doc_["accessors"].push_back(a);
    return int(doc_["accessors"].size()) - 1;
  }

  int AddFloats(const std::vector<float>& values, const std::string& type) {
    const size_t components = type == "SCALAR" ? 1 : type == "VEC2" ? 2 : type == "VEC3" ? 3 : 4;
    return AddAccessor(AddView(ToBytes(values)), 5126, values.size() / components, type);
  }

  // Indices packed as 5121 (u8), 5123 (u16) or 5125 (u32).
  int AddIndices(const std::vector<uint32_t>& indices, int component_type = 5125) {
    Bytes bytes;
    for (uint32_t i : indices) {
      const int size = component_type == 5121 ? 1 : component_type == 5123 ? 2 : 4;
      for (int b = 0; b < size; ++b) bytes.push_back(uint8_t(i >> (8 * b)));
    }
    return AddAccessor(AddView(bytes), component_type, indices.size(), "SCALAR");
  }

  int AddMesh(const json& primitive) {
    doc_["meshes"].push_back({{"primitives", json::array({primitive})}});
    return int(doc_["meshes"].size()) - 1;
  }

  // Adds a node; `root` lists it in scenes[0].
  int AddNode(const json& node, bool root = true) {
    doc_["nodes"].push_back(node);
    const int index = int(doc_["nodes"].size()) - 1;
    if (root) doc_["scenes"][0]["nodes"].push_back(index);
    return index;
  }

  // A node with a mesh of one triangle primitive from positions (+ indices).
  int AddTriangles(const std::vector<float>& positions, const std::vector<uint32_t>& indices = {},
                   json node = json::object(), bool root = true, int mode = 4) {
    json primitive = {{"attributes", {{"POSITION", AddFloats(positions, "VEC3")}}}};
    if (!indices.empty()) primitive["indices"] = AddIndices(indices);
    if (mode != 4) primitive["mode"] = mode;
    node["mesh"] = AddMesh(primitive);
    return AddNode(node, root);
  }

  // The document with buffers[0] embedded as a data URI.
  json Json() const {
    json out = doc_;
    if (!bin_.empty()) out["buffers"] = json::array({json{{"byteLength", bin_.size()}, {"uri", DataUri(bin_)}}});
    return out;
  }
  std::string Text() const { return Json().dump(2); }

  // The document as a .glb: buffers[0] without uri, data in the BIN chunk.
  Bytes Glb() const {
    json out = doc_;
    Bytes bin = bin_;
    while (bin.size() % 4 != 0) bin.push_back(0);
    if (!bin_.empty()) out["buffers"] = json::array({json{{"byteLength", bin_.size()}}});
    std::string text = out.dump();
    while (text.size() % 4 != 0) text += ' ';
    Bytes glb;
    auto u32 = [&glb](uint32_t v) {
      for (int b = 0; b < 4; ++b) glb.push_back(uint8_t(v >> (8 * b)));
    };
    const uint32_t length = uint32_t(12 + 8 + text.size() + (bin.empty() ? 0 : 8 + bin.size()));
    glb.insert(glb.end(), {'g', 'l', 'T', 'F'});
    u32(2);
    u32(length);
    u32(uint32_t(text.size()));
    u32(0x4E4F534A);
    glb.insert(glb.end(), text.begin(), text.end());
    if (!bin.empty()) {
      u32(uint32_t(bin.size()));
      u32(0x004E4942);
      glb.insert(glb.end(), bin.begin(), bin.end());
    }
    return glb;
  }

 private:
  json doc_;
  Bytes bin_;
};

// The smallest valid scene: one triangle (0,0,0) (1,0,0) (0,0,-1), indexed,
// in node 0 ("tri") at the root of scene 0.
inline GltfBuilder MinimalTriangle() {
  GltfBuilder b;
  b.AddTriangles({0, 0, 0, 1, 0, 0, 0, 0, -1}, {0, 1, 2}, json{{"name", "tri"}});
  return b;
}

}  // namespace wheelsight::scenes::testing
