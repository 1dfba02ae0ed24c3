// glTF 2.0 scene loading (docs/scene-format.md).
//
// Three passes, so that nothing tinygltf does can be steered by hostile bytes:
//  1. Our own checks of the container (GLB header and chunks) and of the JSON
//     (parsed with nlohmann with depth and size limits; every index, count,
//     offset, enum and URI the file uses is checked here, with the element
//     path in the message). External files are resolved and confined to the
//     scene's folder; the resolved set becomes the only files tinygltf's
//     filesystem callbacks will open.
//  2. tinygltf decodes buffers (data URIs, external files, the GLB BIN
//     chunk); image bytes are kept raw and decoded by us.
//  3. Conversion to world-space meshes: node hierarchy walked iteratively,
//     transforms composed in double, attribute data range-checked and
//     finite-checked as it is read.
#include "scenes/scene_loader.h"

#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <unordered_set>

#include "core/check.h"
#include "core/text.h"
#include "scenes/sha256.h"

namespace wheelsight::scenes {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// ---- Limits (docs/scene-format.md, "Limits") ---------------------------------
// Largest scene file, external buffer or GLB we read (tinygltf takes 32-bit sizes).
constexpr uint64_t kMaxFileBytes = uint64_t{1} << 30;
// Largest external image file.
constexpr uint64_t kMaxImageFileBytes = uint64_t{256} << 20;
// JSON nesting depth; glTF itself needs ~6, extras get the rest.
constexpr int kMaxJsonDepth = 64;
// JSON values (objects, arrays, scalars) in the document.
constexpr size_t kMaxJsonValues = 4'000'000;
// Elements over all top-level arrays (nodes, accessors, ...) and primitives
// over all meshes: tinygltf spends ~0.3-2 KB on each.
constexpr size_t kMaxTopLevelElements = 1'000'000;
constexpr size_t kMaxPrimitives = 1'000'000;
constexpr size_t kMaxMaterialsOrTextures = 65'536;
// Elements in one accessor.
constexpr uint64_t kMaxAccessorCount = 50'000'000;
// Output totals (after instancing one mesh under many nodes).
constexpr uint64_t kMaxSceneVertices = 50'000'000;
constexpr uint64_t kMaxSceneTriangles = 50'000'000;
// Textures: side and pixel count of one image, pixels over all textures.
constexpr int64_t kMaxImageSide = 16384;
constexpr int64_t kMaxImagePixels = int64_t{64} << 20;
constexpr int64_t kMaxTotalTexturePixels = int64_t{256} << 20;
// Instance images are 16-bit (sim/raycaster.h), 0 = nothing.
constexpr int64_t kMaxInstanceId = 65535;
constexpr size_t kMaxHazards = 10'000;

// glTF enums.
constexpr int kByte = 5120, kUnsignedByte = 5121, kShort = 5122, kUnsignedShort = 5123,
              kUnsignedInt = 5125, kFloat = 5126;
constexpr int kNearest = 9728, kLinear = 9729;
constexpr int kClampToEdge = 33071, kMirroredRepeat = 33648, kRepeat = 10497;

// ---- Message helpers ---------------------------------------------------------

// Printable, single-line, bounded rendering of untrusted text: line breaks
// and tabs as spaces, every other control byte and broken UTF-8 as \xNN
// (core::EscapeForMessage); cut with "..." after the first escape or
// character that reaches max_chars bytes.
std::string Sanitize(const std::string& text, size_t max_chars = 96) {
  std::string flat = text;
  std::replace_if(flat.begin(), flat.end(), [](char c) { return c == '\n' || c == '\r' || c == '\t'; }, ' ');
  const std::string escaped = core::EscapeForMessage(flat);
  size_t cut = 0;
  while (cut < escaped.size() && cut < max_chars) {
    const unsigned char c = static_cast<unsigned char>(escaped[cut]);
    const bool escape = c == '\\' && cut + 3 < escaped.size() && escaped[cut + 1] == 'x' &&
                        std::isxdigit(static_cast<unsigned char>(escaped[cut + 2])) &&
                        std::isxdigit(static_cast<unsigned char>(escaped[cut + 3]));
    // The result is valid UTF-8: a lead byte gives its character's length.
    cut += escape ? 4 : c < 0x80 ? 1 : c < 0xE0 ? 2 : c < 0xF0 ? 3 : 4;
  }
  return cut < escaped.size() ? escaped.substr(0, cut) + "..." : escaped;
}

std::string Quote(const std::string& text) { return "\"" + Sanitize(text, 64) + "\""; }

std::string Indexed(const std::string& collection, size_t i) {
  return collection + "[" + std::to_string(i) + "]";
}

// "nodes[3] "Chair"" when the element has a name.
std::string Named(const std::string& element, const std::string& name) {
  return name.empty() ? element : element + " " + Quote(name);
}

std::string Describe(const json& v) {
  switch (v.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return v.get<bool>() ? "true" : "false";
    case json::value_t::string: return "string " + Quote(v.get<std::string>());
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float: {
      std::ostringstream s;
      s << v.dump();
      return Sanitize(s.str(), 40);
    }
    case json::value_t::object: return "an object";
    case json::value_t::array: return "a list";
    default: return "a value of unknown type";
  }
}

std::string FormatNumber(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// All errors of one load name the same file.
class Reporter {
 public:
  explicit Reporter(std::string file) : file_(std::move(file)) {}
  [[noreturn]] void Fail(const std::string& element, const std::string& rule) const {
    core::InputErrorAt{Sanitize(file_, 512)}(Sanitize(element, 160), Sanitize(rule, 400));
  }

 private:
  std::string file_;
};

// ---- JSON field access with checks -------------------------------------------

const json* Member(const json& object, const char* key) {
  if (!object.is_object()) return nullptr;
  auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

// An integer-valued number (1 and 1.0 alike) that fits int64.
bool AsInteger(const json& v, int64_t* out) {
  if (v.is_number_integer() && !v.is_number_unsigned()) {
    *out = v.get<int64_t>();
    return true;
  }
  if (v.is_number_unsigned()) {
    const uint64_t u = v.get<uint64_t>();
    if (u > uint64_t(std::numeric_limits<int64_t>::max())) return false;
    *out = int64_t(u);
    return true;
  }
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (!std::isfinite(d) || d != std::floor(d) || std::fabs(d) > 9.0e15) return false;
    *out = int64_t(d);
    return true;
  }
  return false;
}

class JsonChecker {
 public:
  explicit JsonChecker(const Reporter& reporter) : r_(reporter) {}

  // Integer member in [lo, hi]; `fallback` when absent and not required.
  int64_t Int(const json& object, const char* key, const std::string& where, int64_t lo, int64_t hi,
              bool required, int64_t fallback = 0) const {
    const json* v = Member(object, key);
    if (v == nullptr) {
      if (required) r_.Fail(where, std::string("missing required \"") + key + "\"");
      return fallback;
    }
    int64_t value = 0;
    if (!AsInteger(*v, &value)) r_.Fail(where + "." + key, "must be an integer, got " + Describe(*v));
    if (value < lo || value > hi) {
      r_.Fail(where + "." + key, "value " + std::to_string(value) + " out of range [" + std::to_string(lo) +
                                     ", " + std::to_string(hi) + "]");
    }
    return value;
  }

  // Index member into a collection of `count` elements; -1 when absent.
  int Index(const json& object, const char* key, const std::string& where, size_t count,
            const char* collection, bool required = false) const {
    const json* v = Member(object, key);
    if (v == nullptr) {
      if (required) r_.Fail(where, std::string("missing required \"") + key + "\"");
      return -1;
    }
    return IndexValue(*v, where + "." + key, count, collection);
  }

  int IndexValue(const json& v, const std::string& where, size_t count, const char* collection) const {
    int64_t value = 0;
    if (!AsInteger(v, &value)) r_.Fail(where, "must be an index (integer), got " + Describe(v));
    if (value < 0 || uint64_t(value) >= count) {
      r_.Fail(where, "index " + std::to_string(value) + " out of range (the file has " + std::to_string(count) +
                         " " + collection + ")");
    }
    return int(value);
  }

  double Number(const json& v, const std::string& where) const {
    if (!v.is_number()) r_.Fail(where, "must be a number, got " + Describe(v));
    const double d = v.get<double>();
    if (!std::isfinite(d)) r_.Fail(where, "must be finite, got " + Describe(v));
    return d;
  }

  // Fixed-length list of finite numbers.
  std::vector<double> Numbers(const json& v, const std::string& where, size_t length) const {
    if (!v.is_array() || v.size() != length) {
      r_.Fail(where, "must be a list of " + std::to_string(length) + " numbers, got " +
                         (v.is_array() ? "a list of " + std::to_string(v.size()) : Describe(v)));
    }
    std::vector<double> out;
    for (size_t i = 0; i < length; ++i) out.push_back(Number(v[i], Indexed(where, i)));
    return out;
  }

  std::string String(const json& object, const char* key, const std::string& where, bool required) const {
    const json* v = Member(object, key);
    if (v == nullptr) {
      if (required) r_.Fail(where, std::string("missing required \"") + key + "\"");
      return "";
    }
    if (!v->is_string()) r_.Fail(where + "." + key, "must be a string, got " + Describe(*v));
    return v->get<std::string>();
  }

  void Bool(const json& object, const char* key, const std::string& where) const {
    const json* v = Member(object, key);
    if (v != nullptr && !v->is_boolean()) r_.Fail(where + "." + key, "must be true or false, got " + Describe(*v));
  }

  // Optional member that must be an object when present.
  const json* Object(const json& object, const char* key, const std::string& where) const {
    const json* v = Member(object, key);
    if (v != nullptr && !v->is_object()) r_.Fail(where + "." + key, "must be an object, got " + Describe(*v));
    return v;
  }

  const Reporter& reporter() const { return r_; }

 private:
  const Reporter& r_;
};

// ---- File access ---------------------------------------------------------------

bool ReadFileBytes(const std::string& path, uint64_t max_bytes, std::vector<unsigned char>* out,
                   std::string* why) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status)) {
    *why = "file not found";
    return false;
  }
  if (!fs::is_regular_file(status)) {
    *why = "not a regular file";
    return false;
  }
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) {
    *why = "cannot read file size";
    return false;
  }
  if (size > max_bytes) {
    *why = "file has " + std::to_string(size) + " bytes, more than the limit of " + std::to_string(max_bytes);
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *why = "cannot open file";
    return false;
  }
  out->resize(size_t(size));
  if (size > 0 && !in.read(reinterpret_cast<char*>(out->data()), std::streamsize(size))) {
    *why = "read error";
    return false;
  }
  return true;
}

// The only files tinygltf may open: those the URI checks resolved.
struct FileGuard {
  std::set<std::string> allowed;  // canonical paths
};

std::string CanonicalOrEmpty(const std::string& path) {
  std::error_code ec;
  const fs::path canonical = fs::canonical(path, ec);
  return ec ? std::string() : canonical.string();
}

bool GuardFileExists(const std::string& path, void* user) {
  const auto* guard = static_cast<const FileGuard*>(user);
  const std::string canonical = CanonicalOrEmpty(path);
  return !canonical.empty() && guard->allowed.count(canonical) > 0;
}

std::string GuardExpandFilePath(const std::string& path, void*) { return path; }  // no ~ or $VAR expansion

bool GuardReadWholeFile(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  if (!GuardFileExists(path, user)) {
    if (err) *err += "refused to open a file outside the checked set";
    return false;
  }
  std::string why;
  if (!ReadFileBytes(path, kMaxFileBytes, out, &why)) {
    if (err) *err += why;
    return false;
  }
  return true;
}

bool GuardWriteWholeFile(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "writing is disabled while loading";
  return false;
}

// Keeps the encoded bytes; DecodeTexture() decodes the images we use.
bool KeepEncodedImage(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                      const unsigned char* bytes, int size, void*) {
  image->image.assign(bytes, bytes + std::max(size, 0));
  image->width = image->height = image->component = -1;  // marks "still encoded"
  return true;
}

// tinygltf's percent-decoding of URIs (dlib::urldecode), reproduced exactly so
// that we check the very path it will open ('+' becomes a space, bad hex 0).
std::string TinygltfUrlDecode(const std::string& s) {
  auto hex = [](unsigned char c) -> unsigned char {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return 0;
  };
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
      out += ' ';
    } else if (s[i] == '%' && s.size() > i + 2) {
      out += static_cast<char>((hex(static_cast<unsigned char>(s[i + 1])) << 4) |
                               hex(static_cast<unsigned char>(s[i + 2])));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

bool HasUriScheme(const std::string& uri) {
  if (uri.empty() || !std::isalpha(static_cast<unsigned char>(uri[0]))) return false;
  for (size_t i = 1; i < uri.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(uri[i]);
    if (c == ':') return true;
    if (!std::isalnum(c) && c != '+' && c != '-' && c != '.') return false;
  }
  return false;
}

// Number of bytes a base64 payload decodes to, as tinygltf's decoder reads it;
// -1 (and the offset) when a character other than the alphabet or trailing '='.
int64_t Base64DecodedSize(const std::string& text, size_t begin, size_t* bad_offset) {
  size_t symbols = 0;
  size_t i = begin;
  for (; i < text.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (std::isalnum(c) || c == '+' || c == '/') {
      ++symbols;
    } else {
      break;
    }
  }
  size_t padding = 0;
  for (; i < text.size() && text[i] == '=' && padding < 2; ++i) ++padding;
  if (i != text.size()) {
    *bad_offset = i - begin;
    return -1;
  }
  if ((symbols + padding) % 4 == 1) {
    *bad_offset = text.size() - begin;
    return -1;
  }
  return int64_t(symbols / 4 * 3 + (symbols % 4 == 0 ? 0 : symbols % 4 - 1));
}

// ---- GLB container ----------------------------------------------------------------

struct Container {
  bool is_glb = false;
  const char* json_begin = nullptr;
  size_t json_size = 0;
  size_t bin_size = 0;      // 0 = no BIN chunk
};

uint32_t ReadU32(const unsigned char* p) { return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24; }

std::string Hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08x", v);
  return buf;
}

Container SplitContainer(const std::vector<unsigned char>& bytes, const std::string& path, const Reporter& r) {
  Container c;
  const bool glb_magic = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  if (!glb_magic) {
    if (ext == ".glb") {
      if (bytes.size() < 4) r.Fail("glb header", "truncated: file has " + std::to_string(bytes.size()) + " bytes, the header needs 12");
      r.Fail("glb header", "bad magic " + Quote(std::string(bytes.begin(), bytes.begin() + 4)) + " (expected \"glTF\")");
    }
    c.json_begin = reinterpret_cast<const char*>(bytes.data());
    c.json_size = bytes.size();
    return c;
  }
  c.is_glb = true;
  const size_t size = bytes.size();
  if (size < 12) r.Fail("glb header", "truncated: file has " + std::to_string(size) + " bytes, the header needs 12");
  const uint32_t version = ReadU32(&bytes[4]);
  const uint32_t length = ReadU32(&bytes[8]);
  if (version != 2) r.Fail("glb header", "version " + std::to_string(version) + " is not supported (need 2)");
  if (length != size) {
    r.Fail("glb header", "declared length " + std::to_string(length) + " bytes but the file has " + std::to_string(size) +
                             (length > size ? " (truncated file?)" : ""));
  }
  if (size < 20) r.Fail("glb chunk 0", "truncated chunk header (file has " + std::to_string(size) + " bytes)");
  const uint64_t json_length = ReadU32(&bytes[12]);
  const uint32_t json_type = ReadU32(&bytes[16]);
  if (json_type != 0x4E4F534Au) r.Fail("glb chunk 0", "type " + Hex32(json_type) + " is not JSON (0x4e4f534a)");
  if (20 + json_length > size) {
    r.Fail("glb chunk 0", "length " + std::to_string(json_length) + " runs past the end of the file (" +
                              std::to_string(size) + " bytes)");
  }
  if (json_length == 0) r.Fail("glb chunk 0", "empty JSON chunk");
  if (json_length % 4 != 0) r.Fail("glb chunk 0", "length " + std::to_string(json_length) + " is not a multiple of 4");
  c.json_begin = reinterpret_cast<const char*>(&bytes[20]);
  c.json_size = size_t(json_length);
  uint64_t offset = 20 + json_length;
  for (int chunk = 1; offset < size; ++chunk) {
    const std::string where = "glb chunk " + std::to_string(chunk);
    if (offset + 8 > size) r.Fail(where, "truncated chunk header at byte " + std::to_string(offset));
    const uint64_t chunk_length = ReadU32(&bytes[offset]);
    const uint32_t chunk_type = ReadU32(&bytes[offset + 4]);
    if (offset + 8 + chunk_length > size) {
      r.Fail(where, "length " + std::to_string(chunk_length) + " runs past the end of the file (" +
                        std::to_string(size) + " bytes)");
    }
    if (chunk_length % 4 != 0) r.Fail(where, "length " + std::to_string(chunk_length) + " is not a multiple of 4");
    if (chunk == 1) {
      if (chunk_type != 0x004E4942u) r.Fail(where, "type " + Hex32(chunk_type) + " is not BIN (0x004e4942)");
      if (chunk_length == 0) r.Fail(where, "empty BIN chunk (omit the chunk instead)");
      c.bin_size = size_t(chunk_length);
    }  // later chunks: unknown types are ignored (glTF 2.0, 4.4.3.1)
    offset += 8 + chunk_length;
  }
  return c;
}

// ---- JSON parse with limits --------------------------------------------------------

json ParseJson(const Container& c, const Reporter& r) {
  if (c.json_size == 0) r.Fail("file", "empty file");
  size_t values = 0;
  json::parser_callback_t limits = [&](int depth, json::parse_event_t event, json&) {
    if (depth > kMaxJsonDepth) r.Fail("JSON", "nesting deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    if (event == json::parse_event_t::value || event == json::parse_event_t::object_start ||
        event == json::parse_event_t::array_start) {
      if (++values > kMaxJsonValues) r.Fail("JSON", "more than " + std::to_string(kMaxJsonValues) + " values");
    }
    return true;
  };
  json root;
  try {
    root = json::parse(c.json_begin, c.json_begin + c.json_size, limits);
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    const size_t colon = what.find(": ", what.find("parse error"));
    if (colon != std::string::npos) what = what.substr(colon + 2);
    r.Fail("JSON", "at byte " + std::to_string(e.byte) + ": " + what);
  } catch (const json::exception& e) {  // e.g. out_of_range.406: a number like 1e400 overflows
    std::string what = e.what();
    if (what.rfind("[json.exception.", 0) == 0 && what.find("] ") != std::string::npos) what = what.substr(what.find("] ") + 2);
    r.Fail("JSON", what);
  }
  if (!root.is_object()) r.Fail("JSON", "the top level must be an object, got " + Describe(root));
  return root;
}

// ---- Pass 1: structural checks of the document --------------------------------------

// What pass 1 learns and later passes use.
struct Checked {
  std::set<std::string> allowed_files;
  int scene = 0;                      // the scene to load
  std::vector<int> parent;            // per node, -1 = none
};

size_t Count(const json& root, const char* key) {
  const json* v = Member(root, key);
  return v != nullptr && v->is_array() ? v->size() : 0;
}

class DocumentChecker {
 public:
  DocumentChecker(const json& root, const Container& container, const fs::path& folder, const Reporter& r)
      : root_(root), container_(container), folder_(folder), r_(r), j_(r) {}

  Checked Run() {
    CheckAsset();
    size_t total = 0;
    for (const char* key : {"buffers", "bufferViews", "accessors", "meshes", "nodes", "scenes", "materials",
                            "textures", "images", "samplers", "cameras", "skins", "animations"}) {
      const json* v = Member(root_, key);
      if (v == nullptr) continue;
      if (!v->is_array()) r_.Fail(key, "must be a list, got " + Describe(*v));
      for (size_t i = 0; i < v->size(); ++i) {
        if (!(*v)[i].is_object()) r_.Fail(Indexed(key, i), "must be an object, got " + Describe((*v)[i]));
      }
      total += v->size();
    }
    if (total > kMaxTopLevelElements) {
      r_.Fail("file", std::to_string(total) + " elements, more than the limit of " + std::to_string(kMaxTopLevelElements));
    }
    for (const char* key : {"materials", "textures", "images", "samplers"}) {
      if (Count(root_, key) > kMaxMaterialsOrTextures) {
        r_.Fail(key, std::to_string(Count(root_, key)) + " entries, more than the limit of " +
                         std::to_string(kMaxMaterialsOrTextures));
      }
    }
    n_buffers_ = Count(root_, "buffers");
    n_views_ = Count(root_, "bufferViews");
    n_accessors_ = Count(root_, "accessors");
    n_meshes_ = Count(root_, "meshes");
    n_nodes_ = Count(root_, "nodes");
    n_materials_ = Count(root_, "materials");
    n_textures_ = Count(root_, "textures");
    n_images_ = Count(root_, "images");
    n_samplers_ = Count(root_, "samplers");
    CheckBuffers();
    CheckBufferViews();
    CheckAccessors();
    CheckImages();
    CheckSamplersAndTextures();
    CheckMaterials();
    CheckMeshes();
    CheckNodes();
    CheckScenes();
    return std::move(out_);
  }

 private:
  const json& At(const char* key, size_t i) const { return root_.at(key).at(i); }

  void CheckAsset() {
    const json* asset = Member(root_, "asset");
    if (asset == nullptr) r_.Fail("asset", "missing (every glTF file needs \"asset\": {\"version\": \"2.0\"})");
    if (!asset->is_object()) r_.Fail("asset", "must be an object, got " + Describe(*asset));
    const std::string version = j_.String(*asset, "version", "asset", true);
    if (version.rfind("2.", 0) != 0) r_.Fail("asset.version", "version " + Quote(version) + " is not supported (need 2.x)");
    if (const json* required = Member(root_, "extensionsRequired")) {
      if (!required->is_array()) r_.Fail("extensionsRequired", "must be a list, got " + Describe(*required));
      for (size_t i = 0; i < required->size(); ++i) {
        const json& name = (*required)[i];
        if (!name.is_string()) r_.Fail(Indexed("extensionsRequired", i), "must be a string, got " + Describe(name));
        // Material extensions only change shading we do not model; anything
        // else (compression, quantisation, ...) changes geometry we would misread.
        if (name.get<std::string>().rfind("KHR_materials_", 0) != 0) {
          r_.Fail(Indexed("extensionsRequired", i), "extension " + Quote(name.get<std::string>()) + " is not supported");
        }
      }
    }
  }

  // Resolves a relative URI inside the scene folder; the canonical path.
  std::string ResolveExternal(const std::string& uri, const std::string& where, uint64_t max_bytes) {
    const std::string shown = "uri " + Quote(uri);
    if (HasUriScheme(uri)) {
      r_.Fail(where, shown + ": URI schemes (file:, http:, ...) are refused; use a relative path inside the scene folder");
    }
    const std::string decoded = TinygltfUrlDecode(uri);
    if (decoded.empty()) r_.Fail(where, shown + ": empty path");
    for (unsigned char c : decoded) {
      if (c < 0x20 || c == 0x7f) r_.Fail(where, shown + ": control character in path");
    }
    if (decoded[0] == '/') r_.Fail(where, shown + ": absolute paths are refused; use a relative path inside the scene folder");
    if (decoded.find('\\') != std::string::npos) r_.Fail(where, shown + ": backslashes are refused; use '/'");
    std::stringstream parts(decoded);
    for (std::string part; std::getline(parts, part, '/');) {
      if (part == "..") r_.Fail(where, shown + ": '..' is refused (files must stay inside the scene folder)");
    }
    const fs::path full = folder_ / decoded;
    std::error_code ec;
    if (!fs::exists(full, ec)) r_.Fail(where, shown + ": file not found in the scene folder");
    const std::string canonical = CanonicalOrEmpty(full.string());
    const std::string folder = folder_.string();
    if (canonical.empty()) r_.Fail(where, shown + ": cannot resolve the path");
    if (canonical.compare(0, folder.size() + 1, folder + "/") != 0) {
      r_.Fail(where, shown + ": resolves outside the scene folder (symbolic link?)");
    }
    if (!fs::is_regular_file(canonical, ec)) r_.Fail(where, shown + ": not a regular file");
    const uintmax_t size = fs::file_size(canonical, ec);
    if (ec) r_.Fail(where, shown + ": cannot read file size");
    if (size > max_bytes) {
      r_.Fail(where, shown + ": file has " + std::to_string(size) + " bytes, more than the limit of " + std::to_string(max_bytes));
    }
    out_.allowed_files.insert(canonical);
    return canonical;
  }

  void CheckBuffers() {
    buffer_bytes_.assign(n_buffers_, 0);
    for (size_t i = 0; i < n_buffers_; ++i) {
      const json& b = At("buffers", i);
      const std::string where = Indexed("buffers", i);
      const int64_t length = j_.Int(b, "byteLength", where, 1, int64_t(kMaxFileBytes), true);
      buffer_bytes_[i] = uint64_t(length);
      const json* uri_value = Member(b, "uri");
      if (uri_value == nullptr) {
        if (!container_.is_glb) r_.Fail(where, "missing \"uri\" (only a .glb's buffers[0] may omit it)");
        if (i != 0) r_.Fail(where, "missing \"uri\" (only buffers[0] may use the GLB BIN chunk)");
        if (container_.bin_size == 0) r_.Fail(where, "has no \"uri\" but the .glb has no BIN chunk");
        if (uint64_t(length) > container_.bin_size) {
          r_.Fail(where, "byteLength " + std::to_string(length) + " exceeds the GLB BIN chunk (" +
                             std::to_string(container_.bin_size) + " bytes)");
        }
        continue;
      }
      if (!uri_value->is_string()) r_.Fail(where + ".uri", "must be a string, got " + Describe(*uri_value));
      const std::string uri = uri_value->get<std::string>();
      if (uri.rfind("data:", 0) == 0) {
        size_t payload = 0;
        for (const char* header : {"data:application/octet-stream;base64,", "data:application/gltf-buffer;base64,"}) {
          if (uri.rfind(header, 0) == 0) payload = std::strlen(header);
        }
        if (payload == 0) {
          r_.Fail(where + ".uri", "unsupported data URI " + Quote(uri) +
                                      " (need data:application/octet-stream;base64, or data:application/gltf-buffer;base64,)");
        }
        size_t bad = 0;
        const int64_t decoded = Base64DecodedSize(uri, payload, &bad);
        if (decoded < 0) r_.Fail(where + ".uri", "invalid base64 at offset " + std::to_string(bad) + " of the data");
        if (decoded != length) {
          r_.Fail(where, "data URI holds " + std::to_string(decoded) + " bytes but byteLength is " + std::to_string(length));
        }
      } else {
        const std::string path = ResolveExternal(uri, where, kMaxFileBytes);
        std::error_code ec;
        const uintmax_t size = fs::file_size(path, ec);
        if (ec || size != uint64_t(length)) {
          r_.Fail(where, "file " + Quote(uri) + " has " + std::to_string(size) + " bytes but byteLength is " +
                             std::to_string(length));
        }
      }
    }
  }

  void CheckBufferViews() {
    view_bytes_.assign(n_views_, 0);
    view_stride_.assign(n_views_, 0);
    for (size_t i = 0; i < n_views_; ++i) {
      const json& v = At("bufferViews", i);
      const std::string where = Indexed("bufferViews", i);
      const int buffer = j_.Index(v, "buffer", where, n_buffers_, "buffers", true);
      const int64_t offset = j_.Int(v, "byteOffset", where, 0, int64_t(kMaxFileBytes), false, 0);
      const int64_t length = j_.Int(v, "byteLength", where, 1, int64_t(kMaxFileBytes), true);
      view_stride_[i] = int(j_.Int(v, "byteStride", where, 4, 252, false, 0));
      if (view_stride_[i] % 4 != 0) {
        r_.Fail(where + ".byteStride", "value " + std::to_string(view_stride_[i]) + " is not a multiple of 4");
      }
      j_.Int(v, "target", where, 34962, 34963, false);
      if (uint64_t(offset + length) > buffer_bytes_[size_t(buffer)]) {
        r_.Fail(where, "byteOffset " + std::to_string(offset) + " + byteLength " + std::to_string(length) +
                           " exceeds buffers[" + std::to_string(buffer) + "] (" +
                           std::to_string(buffer_bytes_[size_t(buffer)]) + " bytes)");
      }
      view_bytes_[i] = uint64_t(length);
    }
  }

  static int ComponentCount(const std::string& type) {
    static const std::map<std::string, int> kCounts = {{"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}, {"VEC4", 4},
                                                       {"MAT2", 4},   {"MAT3", 9}, {"MAT4", 16}};
    auto it = kCounts.find(type);
    return it == kCounts.end() ? 0 : it->second;
  }

  static int ComponentBytes(int component_type) {
    switch (component_type) {
      case kByte: case kUnsignedByte: return 1;
      case kShort: case kUnsignedShort: return 2;
      case kUnsignedInt: case kFloat: return 4;
      default: return 0;
    }
  }

  void CheckAccessors() {
    for (size_t i = 0; i < n_accessors_; ++i) {
      const json& a = At("accessors", i);
      const std::string where = Indexed("accessors", i);
      const int view = j_.Index(a, "bufferView", where, n_views_, "bufferViews");
      const int64_t offset = j_.Int(a, "byteOffset", where, 0, int64_t(kMaxFileBytes), false, 0);
      const int component_type = int(j_.Int(a, "componentType", where, 0, 1 << 20, true));
      const int component_bytes = ComponentBytes(component_type);
      if (component_bytes == 0) {
        r_.Fail(where + ".componentType", "value " + std::to_string(component_type) +
                                              " is not a glTF component type (5120-5123, 5125, 5126)");
      }
      const int64_t count = j_.Int(a, "count", where, 1, std::numeric_limits<int64_t>::max(), true);
      if (uint64_t(count) > kMaxAccessorCount) {
        r_.Fail(where, "count " + std::to_string(count) + " exceeds the limit of " + std::to_string(kMaxAccessorCount) +
                           " elements");
      }
      const std::string type = j_.String(a, "type", where, true);
      const int components = ComponentCount(type);
      if (components == 0) r_.Fail(where + ".type", "unknown type " + Quote(type) + " (SCALAR, VEC2-4, MAT2-4)");
      j_.Bool(a, "normalized", where);
      if (const json* sparse = Member(a, "sparse")) {
        if (!sparse->is_object()) r_.Fail(where + ".sparse", "must be an object, got " + Describe(*sparse));
        // Sparse accessors are refused where used (CheckAttribute); their own
        // indices are still checked so tinygltf sees sane numbers.
        j_.Int(*sparse, "count", where + ".sparse", 1, int64_t(kMaxAccessorCount), true);
        for (const char* part : {"indices", "values"}) {
          const json* p = j_.Object(*sparse, part, where + ".sparse");
          if (p == nullptr) r_.Fail(where + ".sparse", std::string("missing required \"") + part + "\"");
          j_.Index(*p, "bufferView", where + ".sparse." + part, n_views_, "bufferViews", true);
          j_.Int(*p, "byteOffset", where + ".sparse." + part, 0, int64_t(kMaxFileBytes), false);
          if (std::string(part) == "indices") j_.Int(*p, "componentType", where + ".sparse.indices", 5121, 5125, true);
        }
      }
      if (view < 0) continue;
      const uint64_t element = uint64_t(components) * uint64_t(component_bytes);
      const int declared_stride = view_stride_[size_t(view)];
      const uint64_t stride = declared_stride > 0 ? uint64_t(declared_stride) : element;
      if (stride < element) {
        r_.Fail(where, "element of " + std::to_string(element) + " bytes does not fit bufferViews[" +
                           std::to_string(view) + "].byteStride " + std::to_string(stride));
      }
      const uint64_t needed = uint64_t(offset) + stride * uint64_t(count - 1) + element;
      if (needed > view_bytes_[size_t(view)]) {
        r_.Fail(where, "byteOffset " + std::to_string(offset) + " + count " + std::to_string(count) + " x " +
                           std::to_string(stride) + " bytes exceeds bufferViews[" + std::to_string(view) + "] (" +
                           std::to_string(view_bytes_[size_t(view)]) + " bytes)");
      }
    }
  }

  void CheckImages() {
    for (size_t i = 0; i < n_images_; ++i) {
      const json& image = At("images", i);
      const std::string where = Indexed("images", i);
      const json* uri_value = Member(image, "uri");
      const int view = j_.Index(image, "bufferView", where, n_views_, "bufferViews");
      if (uri_value != nullptr && view >= 0) r_.Fail(where, "has both \"uri\" and \"bufferView\"");
      if (uri_value == nullptr && view < 0) r_.Fail(where, "has neither \"uri\" nor \"bufferView\"");
      j_.String(image, "mimeType", where, false);
      if (view >= 0) continue;
      if (!uri_value->is_string()) r_.Fail(where + ".uri", "must be a string, got " + Describe(*uri_value));
      const std::string uri = uri_value->get<std::string>();
      if (uri.rfind("data:", 0) == 0) {
        size_t payload = 0;
        for (const char* header : {"data:image/png;base64,", "data:image/jpeg;base64,", "data:application/octet-stream;base64,"}) {
          if (uri.rfind(header, 0) == 0) payload = std::strlen(header);
        }
        if (payload == 0) r_.Fail(where + ".uri", "unsupported data URI " + Quote(uri) + " (need image/png or image/jpeg, base64)");
        size_t bad = 0;
        const int64_t decoded = Base64DecodedSize(uri, payload, &bad);
        if (decoded < 0) r_.Fail(where + ".uri", "invalid base64 at offset " + std::to_string(bad) + " of the data");
        if (decoded == 0) r_.Fail(where + ".uri", "empty image data");
      } else {
        ResolveExternal(uri, where, kMaxImageFileBytes);
        std::error_code ec;
        if (fs::file_size(folder_ / TinygltfUrlDecode(uri), ec) == 0) r_.Fail(where, "file " + Quote(uri) + " is empty");
      }
    }
  }

  void CheckSamplersAndTextures() {
    for (size_t i = 0; i < n_samplers_; ++i) {
      const json& s = At("samplers", i);
      const std::string where = Indexed("samplers", i);
      const int64_t mag = j_.Int(s, "magFilter", where, 0, 1 << 20, false, kLinear);
      if (mag != kNearest && mag != kLinear) r_.Fail(where + ".magFilter", "value " + std::to_string(mag) + " is not 9728 or 9729");
      const int64_t min = j_.Int(s, "minFilter", where, 0, 1 << 20, false, kLinear);
      if (min != kNearest && min != kLinear && (min < 9984 || min > 9987)) {
        r_.Fail(where + ".minFilter", "value " + std::to_string(min) + " is not a glTF filter");
      }
      for (const char* key : {"wrapS", "wrapT"}) {
        const int64_t wrap = j_.Int(s, key, where, 0, 1 << 20, false, kRepeat);
        if (wrap != kRepeat && wrap != kClampToEdge && wrap != kMirroredRepeat) {
          r_.Fail(where + "." + key, "value " + std::to_string(wrap) + " is not 10497, 33071 or 33648");
        }
      }
    }
    for (size_t i = 0; i < n_textures_; ++i) {
      const json& t = At("textures", i);
      const std::string where = Indexed("textures", i);
      j_.Index(t, "source", where, n_images_, "images");
      j_.Index(t, "sampler", where, n_samplers_, "samplers");
    }
  }

  void CheckTextureInfo(const json& parent, const char* key, const std::string& where) {
    const json* info = j_.Object(parent, key, where);
    if (info == nullptr) return;
    const std::string here = where + "." + key;
    j_.Index(*info, "index", here, n_textures_, "textures", true);
    const int64_t tex_coord = j_.Int(*info, "texCoord", here, 0, 1 << 20, false, 0);
    if (std::string(key) == "baseColorTexture" && tex_coord != 0) {
      r_.Fail(here + ".texCoord", "only TEXCOORD_0 is supported, got " + std::to_string(tex_coord));
    }
  }

  void CheckMaterials() {
    for (size_t i = 0; i < n_materials_; ++i) {
      const json& m = At("materials", i);
      const std::string where = Named(Indexed("materials", i), Member(m, "name") && m["name"].is_string()
                                                                    ? m["name"].get<std::string>() : "");
      j_.String(m, "name", where, false);
      if (const json* pbr = j_.Object(m, "pbrMetallicRoughness", where)) {
        const std::string here = where + ".pbrMetallicRoughness";
        if (const json* factor = Member(*pbr, "baseColorFactor")) {
          const std::vector<double> rgba = j_.Numbers(*factor, here + ".baseColorFactor", 4);
          for (size_t c = 0; c < 4; ++c) {
            if (rgba[c] < 0.0 || rgba[c] > 1.0) {
              r_.Fail(Indexed(here + ".baseColorFactor", c), "value " + FormatNumber(rgba[c]) + " outside [0, 1]");
            }
          }
        }
        CheckTextureInfo(*pbr, "baseColorTexture", here);
        CheckTextureInfo(*pbr, "metallicRoughnessTexture", here);
      }
      for (const char* key : {"normalTexture", "occlusionTexture", "emissiveTexture"}) CheckTextureInfo(m, key, where);
      const json* extras = Member(m, "extras");
      if (extras == nullptr || !extras->is_object()) continue;
      if (const json* albedo = Member(*extras, "ir_albedo")) {
        if (!albedo->is_number() || !std::isfinite(albedo->get<double>()) || albedo->get<double>() < 0.0 ||
            albedo->get<double>() > 1.0) {
          r_.Fail(where + ".extras.ir_albedo", "must be a number in [0, 1], got " + Describe(*albedo));
        }
      }
      j_.Bool(*extras, "specular", where + ".extras");
      j_.Bool(*extras, "transparent", where + ".extras");
    }
  }

  void CheckMeshes() {
    size_t primitives_total = 0;
    for (size_t i = 0; i < n_meshes_; ++i) {
      const json& mesh = At("meshes", i);
      const std::string where = Indexed("meshes", i);
      const json* primitives = Member(mesh, "primitives");
      if (primitives == nullptr) r_.Fail(where, "missing required \"primitives\"");
      if (!primitives->is_array() || primitives->empty()) {
        r_.Fail(where + ".primitives", "must be a non-empty list, got " + Describe(*primitives));
      }
      primitives_total += primitives->size();
      if (primitives_total > kMaxPrimitives) {
        r_.Fail(where, "more than " + std::to_string(kMaxPrimitives) + " primitives in the file");
      }
      for (size_t k = 0; k < primitives->size(); ++k) {
        const json& p = (*primitives)[k];
        const std::string here = where + Indexed(".primitives", k);
        if (!p.is_object()) r_.Fail(here, "must be an object, got " + Describe(p));
        const json* attributes = j_.Object(p, "attributes", here);
        if (attributes == nullptr) r_.Fail(here, "missing required \"attributes\"");
        for (auto it = attributes->begin(); it != attributes->end(); ++it) {
          j_.IndexValue(it.value(), here + ".attributes." + it.key(), n_accessors_, "accessors");
        }
        if (Member(*attributes, "POSITION") == nullptr) r_.Fail(here + ".attributes", "missing POSITION");
        j_.Index(p, "indices", here, n_accessors_, "accessors");
        j_.Index(p, "material", here, n_materials_, "materials");
        j_.Int(p, "mode", here, 0, 6, false, 4);
        if (const json* targets = Member(p, "targets")) {  // morph targets: ignored, but must be sane for tinygltf
          if (!targets->is_array()) r_.Fail(here + ".targets", "must be a list, got " + Describe(*targets));
          for (size_t t = 0; t < targets->size(); ++t) {
            const json& target = (*targets)[t];
            if (!target.is_object()) r_.Fail(here + Indexed(".targets", t), "must be an object");
            for (auto it = target.begin(); it != target.end(); ++it) {
              j_.IndexValue(it.value(), here + Indexed(".targets", t) + "." + it.key(), n_accessors_, "accessors");
            }
          }
        }
      }
    }
  }

  void CheckNodes() {
    out_.parent.assign(n_nodes_, -1);
    const size_t n_cameras = Count(root_, "cameras");
    const size_t n_skins = Count(root_, "skins");
    for (size_t i = 0; i < n_nodes_; ++i) {
      const json& node = At("nodes", i);
      const std::string name = Member(node, "name") && node["name"].is_string() ? node["name"].get<std::string>() : "";
      const std::string where = Named(Indexed("nodes", i), name);
      j_.String(node, "name", where, false);
      j_.Index(node, "mesh", where, n_meshes_, "meshes");
      j_.Index(node, "camera", where, n_cameras, "cameras");
      j_.Index(node, "skin", where, n_skins, "skins");
      if (const json* children = Member(node, "children")) {
        if (!children->is_array()) r_.Fail(where + ".children", "must be a list, got " + Describe(*children));
        for (size_t c = 0; c < children->size(); ++c) {
          const int child = j_.IndexValue((*children)[c], where + Indexed(".children", c), n_nodes_, "nodes");
          if (size_t(child) == i) r_.Fail(where, "is its own child (node cycle)");
          if (out_.parent[size_t(child)] >= 0) {
            r_.Fail(Indexed("nodes", size_t(child)), "has two parents, nodes[" + std::to_string(out_.parent[size_t(child)]) +
                                                      "] and nodes[" + std::to_string(i) +
                                                      "] (a node may be used only once)");
          }
          out_.parent[size_t(child)] = int(i);
        }
      }
      const json* matrix = Member(node, "matrix");
      if (matrix != nullptr) {
        const std::vector<double> m = j_.Numbers(*matrix, where + ".matrix", 16);
        // Column-major: the bottom row is elements 3, 7, 11, 15.
        if (std::fabs(m[3]) > 1e-6 || std::fabs(m[7]) > 1e-6 || std::fabs(m[11]) > 1e-6 ||
            std::fabs(m[15] - 1.0) > 1e-6) {
          r_.Fail(where + ".matrix", "bottom row must be 0 0 0 1 (affine transforms only)");
        }
      }
      for (const char* key : {"translation", "rotation", "scale"}) {
        const json* v = Member(node, key);
        if (v == nullptr) continue;
        if (matrix != nullptr) r_.Fail(where, std::string("has both \"matrix\" and \"") + key + "\"");
        const std::vector<double> values = j_.Numbers(*v, where + "." + key, std::string(key) == "rotation" ? 4 : 3);
        if (std::string(key) == "rotation") {
          const double norm = std::sqrt(values[0] * values[0] + values[1] * values[1] + values[2] * values[2] +
                                        values[3] * values[3]);
          if (std::fabs(norm - 1.0) > 1e-3) {
            r_.Fail(where + ".rotation", "quaternion must have unit length, has " + FormatNumber(norm));
          }
        }
      }
    }
    // With one parent each, a node unreachable from the parentless nodes sits
    // on (or under) a cycle: walk up from it until a node repeats.
    std::vector<char> reached(n_nodes_, 0);
    std::vector<size_t> stack;
    for (size_t i = 0; i < n_nodes_; ++i) {
      if (out_.parent[i] < 0) stack.push_back(i);
    }
    while (!stack.empty()) {
      const size_t n = stack.back();
      stack.pop_back();
      reached[n] = 1;
      if (const json* children = Member(At("nodes", n), "children")) {
        for (const json& c : *children) {
          int64_t child = 0;
          AsInteger(c, &child);
          stack.push_back(size_t(child));
        }
      }
    }
    for (size_t i = 0; i < n_nodes_; ++i) {
      if (reached[i]) continue;
      std::vector<char> seen(n_nodes_, 0);
      size_t n = i;
      while (!seen[n]) {
        seen[n] = 1;
        n = size_t(out_.parent[n]);
      }
      r_.Fail(Indexed("nodes", n), "is its own ancestor (node cycle)");
    }
  }

  void CheckScenes() {
    const size_t n_scenes = Count(root_, "scenes");
    for (size_t s = 0; s < n_scenes; ++s) {
      const json& scene = At("scenes", s);
      const std::string where = Indexed("scenes", s);
      const json* nodes = Member(scene, "nodes");
      if (nodes == nullptr) continue;
      if (!nodes->is_array()) r_.Fail(where + ".nodes", "must be a list, got " + Describe(*nodes));
      std::set<int> listed;
      for (size_t k = 0; k < nodes->size(); ++k) {
        const std::string here = where + Indexed(".nodes", k);
        const int n = j_.IndexValue((*nodes)[k], here, n_nodes_, "nodes");
        if (out_.parent[size_t(n)] >= 0) {
          r_.Fail(here, "nodes[" + std::to_string(n) + "] is a child of nodes[" +
                            std::to_string(out_.parent[size_t(n)]) + "], not a root node");
        }
        if (!listed.insert(n).second) r_.Fail(here, "nodes[" + std::to_string(n) + "] is listed twice");
      }
    }
    if (n_scenes == 0) r_.Fail("scenes", "the file has no scene");
    const json* scene = Member(root_, "scene");
    out_.scene = scene == nullptr ? 0 : j_.IndexValue(*scene, "scene", n_scenes, "scenes");
  }

  const json& root_;
  const Container& container_;
  const fs::path folder_;
  const Reporter& r_;
  JsonChecker j_;
  Checked out_;
  size_t n_buffers_ = 0, n_views_ = 0, n_accessors_ = 0, n_meshes_ = 0, n_nodes_ = 0, n_materials_ = 0,
         n_textures_ = 0, n_images_ = 0, n_samplers_ = 0;
  std::vector<uint64_t> buffer_bytes_, view_bytes_;
  std::vector<int> view_stride_;
};

// ---- Pass 3: reading accessors ---------------------------------------------------------

// A checked window onto one accessor's elements.
struct AccessorData {
  const unsigned char* base = nullptr;
  size_t stride = 0;
  size_t count = 0;
  int component_type = 0;
  int components = 0;
  bool normalized = false;

  double Component(size_t i, int c) const {
    const unsigned char* p = base + i * stride;
    switch (component_type) {
      case kFloat: { float v; std::memcpy(&v, p + 4 * c, 4); return v; }
      case kUnsignedByte: { const double v = p[c]; return normalized ? v / 255.0 : v; }
      case kByte: { const double v = static_cast<int8_t>(p[c]); return normalized ? std::max(v / 127.0, -1.0) : v; }
      case kUnsignedShort: { uint16_t v; std::memcpy(&v, p + 2 * c, 2); return normalized ? v / 65535.0 : v; }
      case kShort: { int16_t v; std::memcpy(&v, p + 2 * c, 2); return normalized ? std::max(v / 32767.0, -1.0) : v; }
      case kUnsignedInt: { uint32_t v; std::memcpy(&v, p + 4 * c, 4); return v; }
    }
    return 0.0;
  }

  uint32_t Index(size_t i) const {
    const unsigned char* p = base + i * stride;
    switch (component_type) {
      case kUnsignedByte: return p[0];
      case kUnsignedShort: { uint16_t v; std::memcpy(&v, p, 2); return v; }
      default: { uint32_t v; std::memcpy(&v, p, 4); return v; }
    }
  }
};

const char* ComponentTypeName(int component_type) {
  switch (component_type) {
    case kByte: return "byte";
    case kUnsignedByte: return "unsigned byte";
    case kShort: return "short";
    case kUnsignedShort: return "unsigned short";
    case kUnsignedInt: return "unsigned int";
    case kFloat: return "float";
  }
  return "unknown";
}

const char* TypeName(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return "SCALAR";
    case TINYGLTF_TYPE_VEC2: return "VEC2";
    case TINYGLTF_TYPE_VEC3: return "VEC3";
    case TINYGLTF_TYPE_VEC4: return "VEC4";
    case TINYGLTF_TYPE_MAT2: return "MAT2";
    case TINYGLTF_TYPE_MAT3: return "MAT3";
    case TINYGLTF_TYPE_MAT4: return "MAT4";
  }
  return "unknown";
}

// Allowed (type, component type, normalized) for one use of an accessor.
struct AccessorRule {
  const char* use;            // "POSITION", "indices", ...
  int type;
  std::vector<int> component_types;
  bool allow_normalized_ints;  // integer components must be normalized
};

AccessorData OpenAccessor(const tinygltf::Model& model, int index, const std::string& use_where,
                          const AccessorRule& rule, const Reporter& r) {
  const tinygltf::Accessor& a = model.accessors.at(size_t(index));
  const std::string where = Indexed("accessors", size_t(index));
  const bool type_ok = a.type == rule.type;
  const bool component_ok = std::find(rule.component_types.begin(), rule.component_types.end(), a.componentType) !=
                            rule.component_types.end();
  bool normalized_ok = true;
  if (rule.allow_normalized_ints) {
    normalized_ok = a.componentType == kFloat ? !a.normalized : a.normalized;
  } else if (a.normalized) {
    normalized_ok = false;
  }
  if (!type_ok || !component_ok || !normalized_ok) {
    std::string allowed;
    for (int ct : rule.component_types) allowed += std::string(allowed.empty() ? "" : "/") + ComponentTypeName(ct);
    r.Fail(use_where, std::string(rule.use) + " must be " + TypeName(rule.type) + " " + allowed +
                          (rule.allow_normalized_ints ? " (integers normalized)" : "") + ", but " + where + " is " +
                          TypeName(a.type) + " " + (a.normalized ? "normalized " : "") +
                          ComponentTypeName(a.componentType));
  }
  if (a.sparse.isSparse) r.Fail(where, std::string("sparse accessors are not supported (used as ") + rule.use + ")");
  if (a.bufferView < 0) r.Fail(where, std::string("has no bufferView (used as ") + rule.use + ")");
  const tinygltf::BufferView& view = model.bufferViews.at(size_t(a.bufferView));
  const tinygltf::Buffer& buffer = model.buffers.at(size_t(view.buffer));
  AccessorData d;
  d.components = tinygltf::GetNumComponentsInType(uint32_t(a.type));
  d.component_type = a.componentType;
  d.normalized = a.normalized;
  d.count = a.count;
  const size_t element = size_t(d.components) * size_t(tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType)));
  d.stride = view.byteStride > 0 ? view.byteStride : element;
  const uint64_t begin = uint64_t(view.byteOffset) + a.byteOffset;
  const uint64_t end = begin + uint64_t(d.stride) * (d.count - 1) + element;
  // Pass 1 checked the declared sizes; this holds against the bytes we got.
  if (d.count == 0 || end > uint64_t(view.byteOffset) + view.byteLength || end > buffer.data.size()) {
    r.Fail(where, "data runs past bufferViews[" + std::to_string(a.bufferView) + "] (" +
                      std::to_string(buffer.data.size()) + " bytes loaded)");
  }
  d.base = buffer.data.data() + begin;
  return d;
}

// ---- Pass 3: materials and textures ---------------------------------------------------

bool ReadImageSize(const std::vector<unsigned char>& b, int64_t* width, int64_t* height, bool* is_png) {
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (b.size() >= 24 && std::memcmp(b.data(), kPng, 8) == 0 && std::memcmp(&b[12], "IHDR", 4) == 0) {
    *is_png = true;
    *width = int64_t(b[16]) << 24 | int64_t(b[17]) << 16 | int64_t(b[18]) << 8 | int64_t(b[19]);
    *height = int64_t(b[20]) << 24 | int64_t(b[21]) << 16 | int64_t(b[22]) << 8 | int64_t(b[23]);
    return true;
  }
  if (b.size() >= 4 && b[0] == 0xFF && b[1] == 0xD8) {  // JPEG: walk markers to the frame header
    *is_png = false;
    size_t i = 2;
    while (i + 4 <= b.size()) {
      if (b[i] != 0xFF) return false;
      const unsigned char marker = b[i + 1];
      if (marker == 0xFF) { ++i; continue; }  // fill byte
      if (marker == 0xD8 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) { i += 2; continue; }
      if (marker == 0xD9 || marker == 0xDA) return false;  // end or scan before any frame header
      const size_t length = size_t(b[i + 2]) << 8 | b[i + 3];
      if (length < 2) return false;
      const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
      if (sof) {
        if (i + 9 > b.size() || length < 7) return false;
        *height = int64_t(b[i + 5]) << 8 | b[i + 6];
        *width = int64_t(b[i + 7]) << 8 | b[i + 8];
        return true;
      }
      i += 2 + length;
    }
  }
  return false;
}

Texture DecodeTexture(const tinygltf::Model& model, int texture_index, int64_t* total_pixels, const Reporter& r) {
  const tinygltf::Texture& t = model.textures.at(size_t(texture_index));
  const std::string where = Indexed("textures", size_t(texture_index));
  if (t.source < 0) r.Fail(where, "has no \"source\" image (texture extensions such as KHR_texture_basisu are not supported)");
  const tinygltf::Image& image = model.images.at(size_t(t.source));
  const std::string image_where = Named(Indexed("images", size_t(t.source)), image.name);
  const std::vector<unsigned char>& bytes = image.image;
  if (bytes.empty() || image.width != -1) r.Fail(image_where, "no image data was loaded");
  int64_t width = 0, height = 0;
  bool is_png = false;
  if (!ReadImageSize(bytes, &width, &height, &is_png)) {
    r.Fail(image_where, "not a PNG or JPEG image (or its header is corrupt)");
  }
  if (width < 1 || height < 1 || width > kMaxImageSide || height > kMaxImageSide || width * height > kMaxImagePixels) {
    r.Fail(image_where, std::to_string(width) + " x " + std::to_string(height) + " pixels is outside the limits (1.." +
                            std::to_string(kMaxImageSide) + " per side, " + std::to_string(kMaxImagePixels) +
                            " pixels)");
  }
  *total_pixels += width * height;
  if (*total_pixels > kMaxTotalTexturePixels) {
    r.Fail(image_where, "textures exceed the limit of " + std::to_string(kMaxTotalTexturePixels) + " pixels in total");
  }
  cv::Mat bgr;
  try {
    const cv::Mat encoded(1, int(bytes.size()), CV_8UC1, const_cast<unsigned char*>(bytes.data()));
    bgr = cv::imdecode(encoded, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
  } catch (const cv::Exception&) {
    bgr.release();
  }
  if (bgr.empty() || bgr.cols != width || bgr.rows != height || bgr.type() != CV_8UC3) {
    r.Fail(image_where, std::string("does not decode (corrupt ") + (is_png ? "PNG" : "JPEG") + " data)");
  }
  Texture texture;
  cv::cvtColor(bgr, texture.rgb, cv::COLOR_BGR2RGB);
  if (t.sampler >= 0) {
    const tinygltf::Sampler& s = model.samplers.at(size_t(t.sampler));
    auto wrap = [](int mode) {
      return mode == kClampToEdge ? WrapMode::kClampToEdge
                                  : mode == kMirroredRepeat ? WrapMode::kMirroredRepeat : WrapMode::kRepeat;
    };
    texture.wrap_s = wrap(s.wrapS);
    texture.wrap_t = wrap(s.wrapT);
    texture.nearest = s.magFilter == kNearest;
  }
  return texture;
}

void ConvertMaterials(const tinygltf::Model& model, const json& root, Scene* scene, const Reporter& r) {
  std::map<int, int> scene_texture_of;  // glTF texture -> Scene::textures
  int64_t total_pixels = 0;
  for (size_t i = 0; i < model.materials.size(); ++i) {
    const tinygltf::Material& m = model.materials[i];
    Material out;
    out.name = m.name;
    const std::vector<double>& factor = m.pbrMetallicRoughness.baseColorFactor;
    if (factor.size() == 4) out.base_color = Eigen::Vector3f(float(factor[0]), float(factor[1]), float(factor[2]));
    const int texture = m.pbrMetallicRoughness.baseColorTexture.index;
    if (texture >= 0) {
      auto it = scene_texture_of.find(texture);
      if (it == scene_texture_of.end()) {
        scene->textures.push_back(DecodeTexture(model, texture, &total_pixels, r));
        it = scene_texture_of.emplace(texture, int(scene->textures.size()) - 1).first;
      }
      out.texture = it->second;
    }
    // Extras from our own parse (pass 1 checked their types and ranges).
    const json* extras = Member(root.at("materials").at(i), "extras");
    if (extras != nullptr && extras->is_object()) {
      if (const json* v = Member(*extras, "ir_albedo")) out.ir_albedo = v->get<float>();
      if (const json* v = Member(*extras, "specular")) out.specular = v->get<bool>();
      if (const json* v = Member(*extras, "transparent")) out.transparent = v->get<bool>();
    }
    scene->materials.push_back(std::move(out));
  }
}

// ---- Pass 3: hazards -----------------------------------------------------------------------

void ConvertHazards(const json& scene_json, const std::string& scene_where, Scene* scene, const JsonChecker& j) {
  const Reporter& r = j.reporter();
  const json* extras = Member(scene_json, "extras");
  if (extras == nullptr || !extras->is_object()) return;
  const json* list = Member(*extras, "hazards");
  if (list == nullptr) return;
  const std::string list_where = scene_where + ".extras.hazards";
  if (!list->is_array()) r.Fail(list_where, "must be a list, got " + Describe(*list));
  if (list->size() > kMaxHazards) r.Fail(list_where, "more than " + std::to_string(kMaxHazards) + " hazards");
  struct TypeSpec {
    const char* name;
    HazardType type;
    std::vector<const char*> fields;
  };
  static const std::vector<TypeSpec> kTypes = {
      {"drop_off", HazardType::kDropOff, {"edge", "depth"}},
      {"stairs_up", HazardType::kStairsUp, {"edge", "steps", "rise", "run"}},
      {"stairs_down", HazardType::kStairsDown, {"edge", "steps", "rise", "run"}},
      {"door_open", HazardType::kDoorOpen, {"posts", "height"}},
      {"door_closed", HazardType::kDoorClosed, {"posts", "height"}},
      {"ramp", HazardType::kRamp, {"edge", "slope_deg"}},
  };
  for (size_t i = 0; i < list->size(); ++i) {
    const json& h = (*list)[i];
    const std::string where = Indexed(list_where, i);
    if (!h.is_object()) r.Fail(where, "must be an object, got " + Describe(h));
    const std::string type_name = j.String(h, "type", where, true);
    const TypeSpec* spec = nullptr;
    for (const TypeSpec& t : kTypes) {
      if (type_name == t.name) spec = &t;
    }
    if (spec == nullptr) {
      r.Fail(where + ".type", "unknown hazard type " + Quote(type_name) +
                                  " (drop_off, stairs_up, stairs_down, door_open, door_closed, ramp)");
    }
    for (auto it = h.begin(); it != h.end(); ++it) {
      const std::string& key = it.key();
      const bool known = key == "type" || key == "name" ||
                         std::any_of(spec->fields.begin(), spec->fields.end(), [&](const char* f) { return key == f; });
      if (!known) r.Fail(where + "." + key, std::string("unknown field for a ") + spec->name + " hazard");
    }
    Hazard hazard;
    hazard.type = spec->type;
    hazard.id = int(i);
    auto positive = [&](const char* key) {
      const json* v = Member(h, key);
      if (v == nullptr) r.Fail(where, std::string("missing required \"") + key + "\"");
      const double d = j.Number(*v, where + "." + key);
      if (d <= 0.0) r.Fail(where + "." + key, "must be > 0, got " + FormatNumber(d));
      return d;
    };
    for (const char* field : spec->fields) {
      const std::string key = field;
      if (key == "edge" || key == "posts") {
        const json* v = Member(h, field);
        if (v == nullptr) r.Fail(where, "missing required \"" + key + "\"");
        const std::string here = where + "." + key;
        if (!v->is_array() || v->size() != 2) {
          r.Fail(here, "must be [[x,y,z],[x,y,z]] (2 points), got " +
                           (v->is_array() ? "a list of " + std::to_string(v->size()) : Describe(*v)));
        }
        const std::vector<double> a = j.Numbers((*v)[0], here + "[0]", 3);
        const std::vector<double> b = j.Numbers((*v)[1], here + "[1]", 3);
        hazard.a = Eigen::Vector3d(a[0], a[1], a[2]);
        hazard.b = Eigen::Vector3d(b[0], b[1], b[2]);
        if ((hazard.a - hazard.b).norm() < 1e-6) r.Fail(here, "the two points coincide");
      } else if (key == "depth") {
        hazard.depth_m = positive(field);
      } else if (key == "steps") {
        hazard.steps = int(j.Int(h, field, where, 1, 1000, true));
      } else if (key == "rise") {
        hazard.rise_m = positive(field);
      } else if (key == "run") {
        hazard.run_m = positive(field);
      } else if (key == "height") {
        hazard.height_m = positive(field);
      } else if (key == "slope_deg") {
        hazard.slope_deg = positive(field);
        if (hazard.slope_deg >= 90.0) r.Fail(where + ".slope_deg", "must be < 90, got " + FormatNumber(hazard.slope_deg));
      }
    }
    scene->hazards.push_back(hazard);
  }
}

// scenes[i].extras.lighting: {"direction": [x,y,z], "intensity": k, "ambient": a}.
void ConvertLighting(const json& scene_json, const std::string& scene_where, Scene* scene, const JsonChecker& j) {
  const Reporter& r = j.reporter();
  const json* extras = Member(scene_json, "extras");
  if (extras == nullptr || !extras->is_object()) return;
  const json* light = Member(*extras, "lighting");
  if (light == nullptr) return;
  const std::string where = scene_where + ".extras.lighting";
  if (!light->is_object()) r.Fail(where, "must be an object, got " + Describe(*light));
  SceneLighting out;
  for (auto it = light->begin(); it != light->end(); ++it) {
    const std::string& key = it.key();
    if (key == "direction") {
      const std::vector<double> d = j.Numbers(it.value(), where + ".direction", 3);
      const Eigen::Vector3d v(d[0], d[1], d[2]);
      if (v.norm() < 1e-9) r.Fail(where + ".direction", "must not be zero");
      out.direction = v.normalized().cast<float>();
    } else if (key == "intensity" || key == "ambient") {
      const double v = j.Number(it.value(), where + "." + key);
      if (v < 0.0 || v > 10.0) r.Fail(where + "." + key, "must be in [0, 10], got " + FormatNumber(v));
      (key == "intensity" ? out.intensity : out.ambient) = static_cast<float>(v);
    } else {
      r.Fail(where + "." + key, "unknown key (direction, intensity, ambient)");
    }
  }
  scene->lighting = out;
}

// ---- Pass 3: node hierarchy and geometry ---------------------------------------------------

Eigen::Matrix4d LocalTransform(const tinygltf::Node& node) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (node.matrix.size() == 16) {
    for (int col = 0; col < 4; ++col)
      for (int row = 0; row < 4; ++row) m(row, col) = node.matrix[size_t(col * 4 + row)];
    return m;
  }
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  if (node.translation.size() == 3) t.translate(Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]));
  if (node.rotation.size() == 4) {
    // glTF stores x, y, z, w; Eigen's constructor takes w first.
    t.rotate(Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]).normalized());
  }
  if (node.scale.size() == 3) t.scale(Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]));
  return t.matrix();
}

class GeometryBuilder {
 public:
  GeometryBuilder(const tinygltf::Model& model, const json& root, const Reporter& r, Scene* scene)
      : model_(model), root_(root), r_(r), j_(r), scene_(scene) {}

  void Run(const Checked& checked) {
    const json& scene_json = root_.at("scenes").at(size_t(checked.scene));
    const std::string scene_where = Indexed("scenes", size_t(checked.scene));
    ConvertHazards(scene_json, scene_where, scene_, j_);
    ConvertLighting(scene_json, scene_where, scene_, j_);
    std::vector<int> roots;
    if (const json* nodes = Member(scene_json, "nodes")) {
      for (const json& n : *nodes) roots.push_back(n.get<int>());
    }
    // Walk 1: classes and explicit instances; walk 2 allocates default ids
    // around the explicit ones and emits geometry.
    std::vector<Frame> order;
    std::vector<Frame> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) {
      stack.push_back(Frame{*it, Eigen::Matrix4d::Identity(), SemanticClass::kObstacle, 0});
    }
    while (!stack.empty()) {
      Frame f = stack.back();
      stack.pop_back();
      const tinygltf::Node& node = model_.nodes.at(size_t(f.node));
      const Eigen::Matrix4d local = LocalTransform(node);
      f.world_from_node = f.world_from_node * local;
      if (!f.world_from_node.allFinite()) r_.Fail(NodeWhere(f.node), "world transform is not finite (overflow)");
      ReadNodeExtras(f.node, &f.semantic, &f.instance);
      order.push_back(f);
      for (auto it = node.children.rbegin(); it != node.children.rend(); ++it) {
        stack.push_back(Frame{*it, f.world_from_node, f.semantic, f.instance});
      }
    }
    std::set<int> explicit_ids;
    for (const Frame& f : order) {
      if (f.instance > 0) explicit_ids.insert(f.instance);
    }
    int next_id = 1;
    for (const Frame& f : order) {
      const tinygltf::Node& node = model_.nodes.at(size_t(f.node));
      if (node.mesh < 0) continue;
      int instance = f.instance;
      if (instance == 0) {
        while (explicit_ids.count(next_id)) ++next_id;
        if (next_id > kMaxInstanceId) {
          r_.Fail(NodeWhere(f.node), "more than " + std::to_string(kMaxInstanceId) + " instances in the scene");
        }
        instance = next_id++;
      }
      EmitMesh(f, instance);
    }
    if (scene_->TriangleCount() == 0) r_.Fail(scene_where, "has no triangles (a scene needs at least one)");
  }

 private:
  struct Frame {
    int node;
    Eigen::Matrix4d world_from_node;  // after the walk reaches `node`: including it
    SemanticClass semantic;
    int instance;                     // 0 = none inherited / set
  };

  std::string NodeWhere(int node) const { return Named(Indexed("nodes", size_t(node)), model_.nodes[size_t(node)].name); }

  void ReadNodeExtras(int node, SemanticClass* semantic, int* instance) const {
    const json* extras = Member(root_.at("nodes").at(size_t(node)), "extras");
    if (extras == nullptr || !extras->is_object()) return;
    const std::string where = NodeWhere(node) + ".extras";
    if (const json* c = Member(*extras, "class")) {
      if (!c->is_string()) r_.Fail(where + ".class", "must be a string, got " + Describe(*c));
      if (!ParseClassName(c->get<std::string>(), semantic)) {
        r_.Fail(where + ".class", "unknown class " + Quote(c->get<std::string>()) +
                                      " (floor, wall, ceiling, stairs, door, door_frame, ramp, obstacle, glass)");
      }
    }
    if (Member(*extras, "instance") != nullptr) *instance = int(j_.Int(*extras, "instance", where, 1, kMaxInstanceId, true));
  }

  void EmitMesh(const Frame& f, int instance) {
    const tinygltf::Node& node = model_.nodes.at(size_t(f.node));
    const tinygltf::Mesh& mesh = model_.meshes.at(size_t(node.mesh));
    const Eigen::Matrix3d linear = f.world_from_node.topLeftCorner<3, 3>();
    const Eigen::Vector3d offset = f.world_from_node.topRightCorner<3, 1>();
    const double det = linear.determinant();
    // Normals transform with the inverse transpose; none for a singular matrix.
    const bool normals_ok = std::isfinite(det) && std::fabs(det) > 1e-300;
    const Eigen::Matrix3d normal_from_local = normals_ok ? Eigen::Matrix3d(linear.inverse().transpose()) : Eigen::Matrix3d::Zero();
    for (size_t k = 0; k < mesh.primitives.size(); ++k) {
      const tinygltf::Primitive& p = mesh.primitives[k];
      const std::string where = Indexed("meshes", size_t(node.mesh)) + Indexed(".primitives", k);
      if (p.mode >= 0 && p.mode <= 3) {
        static const char* kNames[4] = {"points", "lines", "line loop", "line strip"};
        r_.Fail(where, "mode " + std::to_string(p.mode) + " (" + kNames[p.mode] +
                           ") is not supported; only triangles (4), triangle strips (5) and fans (6)");
      }
      Mesh out;
      out.name = node.name.empty() ? Indexed("nodes", size_t(f.node)) : node.name;
      if (mesh.primitives.size() > 1) out.name += "#" + std::to_string(k);
      out.semantic = f.semantic;
      out.instance = instance;
      out.material = p.material;

      static const AccessorRule kPosition{"POSITION", TINYGLTF_TYPE_VEC3, {kFloat}, false};
      static const AccessorRule kNormal{"NORMAL", TINYGLTF_TYPE_VEC3, {kFloat}, false};
      static const AccessorRule kUv{"TEXCOORD_0", TINYGLTF_TYPE_VEC2, {kFloat, kUnsignedByte, kUnsignedShort}, true};
      static const AccessorRule kIndices{"indices", TINYGLTF_TYPE_SCALAR, {kUnsignedByte, kUnsignedShort, kUnsignedInt}, false};

      const int position_index = p.attributes.at("POSITION");
      const AccessorData positions = OpenAccessor(model_, position_index, where + ".attributes.POSITION", kPosition, r_);
      const size_t n = positions.count;
      total_vertices_ += n;
      if (total_vertices_ > kMaxSceneVertices) {
        r_.Fail(where, "the scene exceeds the limit of " + std::to_string(kMaxSceneVertices) + " vertices");
      }
      out.positions.resize(n);
      for (size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d local(positions.Component(i, 0), positions.Component(i, 1), positions.Component(i, 2));
        if (!local.allFinite()) {
          r_.Fail(Indexed("accessors", size_t(position_index)), "POSITION element " + std::to_string(i) + " is not finite");
        }
        const Eigen::Vector3d world = linear * local + offset;
        const Eigen::Vector3f world_f = world.cast<float>();
        if (!world_f.allFinite()) r_.Fail(NodeWhere(f.node), "world position of vertex " + std::to_string(i) + " overflows");
        out.positions[i] = world_f;
      }
      auto attribute = [&](const char* name) {
        auto it = p.attributes.find(name);
        return it == p.attributes.end() ? -1 : it->second;
      };
      const int normal_index = attribute("NORMAL");
      if (normal_index >= 0) {
        const AccessorData normals = OpenAccessor(model_, normal_index, where + ".attributes.NORMAL", kNormal, r_);
        CheckSameCount(normals, n, where, "NORMAL");
        out.normals.resize(n);
        bool usable = normals_ok;
        for (size_t i = 0; i < n; ++i) {
          const Eigen::Vector3d local(normals.Component(i, 0), normals.Component(i, 1), normals.Component(i, 2));
          if (!local.allFinite()) {
            r_.Fail(Indexed("accessors", size_t(normal_index)), "NORMAL element " + std::to_string(i) + " is not finite");
          }
          const Eigen::Vector3d world = normal_from_local * local;
          const double length = world.norm();
          if (!(length > 1e-12) || !std::isfinite(length)) {
            usable = false;
          } else {
            out.normals[i] = (world / length).cast<float>();
          }
        }
        if (!usable) out.normals.clear();  // degenerate normals: flat shading
      }
      const int uv_index = attribute("TEXCOORD_0");
      if (uv_index >= 0) {
        const AccessorData uvs = OpenAccessor(model_, uv_index, where + ".attributes.TEXCOORD_0", kUv, r_);
        CheckSameCount(uvs, n, where, "TEXCOORD_0");
        out.uvs.resize(n);
        for (size_t i = 0; i < n; ++i) {
          const Eigen::Vector2d uv(uvs.Component(i, 0), uvs.Component(i, 1));
          if (!uv.allFinite()) r_.Fail(Indexed("accessors", size_t(uv_index)), "TEXCOORD_0 element " + std::to_string(i) + " is not finite");
          out.uvs[i] = uv.cast<float>();
        }
      }

      // Vertex order of the primitive.
      std::vector<uint32_t> order;
      if (p.indices >= 0) {
        const AccessorData indices = OpenAccessor(model_, p.indices, where + ".indices", kIndices, r_);
        order.resize(indices.count);
        for (size_t i = 0; i < indices.count; ++i) {
          order[i] = indices.Index(i);
          if (order[i] >= n) {
            r_.Fail(Indexed("accessors", size_t(p.indices)), "index value " + std::to_string(order[i]) + " at element " +
                                                                 std::to_string(i) + " >= vertex count " + std::to_string(n));
          }
        }
      } else {
        order.resize(n);
        for (size_t i = 0; i < n; ++i) order[i] = uint32_t(i);
      }
      const int mode = p.mode < 0 ? 4 : p.mode;
      if (mode == 4 && order.size() % 3 != 0) {
        r_.Fail(where, std::to_string(order.size()) + " vertices is not a multiple of 3 (mode 4, triangles)");
      }
      if (order.size() < 3) r_.Fail(where, std::to_string(order.size()) + " vertices cannot form a triangle");
      const size_t triangles = mode == 4 ? order.size() / 3 : order.size() - 2;
      total_triangles_ += triangles;
      if (total_triangles_ > kMaxSceneTriangles) {
        r_.Fail(where, "the scene exceeds the limit of " + std::to_string(kMaxSceneTriangles) + " triangles");
      }
      const bool mirrored = det < 0.0;  // a mirroring transform flips the winding (glTF 2.0, 3.5.2)
      out.triangles.reserve(triangles);
      for (size_t t = 0; t < triangles; ++t) {
        uint32_t a, b, c;
        if (mode == 4) {
          a = order[3 * t], b = order[3 * t + 1], c = order[3 * t + 2];
        } else if (mode == 5) {  // strip: every other triangle reversed to keep the winding
          a = order[t], b = order[t + 1 + t % 2], c = order[t + 2 - t % 2];
        } else {  // fan around the first vertex
          a = order[t + 1], b = order[t + 2], c = order[0];
        }
        if (a == b || b == c || a == c) continue;  // degenerate (strip restarts etc.)
        if (mirrored) std::swap(b, c);
        out.triangles.emplace_back(int(a), int(b), int(c));
      }
      if (!out.triangles.empty()) scene_->meshes.push_back(std::move(out));
    }
  }

  void CheckSameCount(const AccessorData& d, size_t n, const std::string& where, const char* name) const {
    if (d.count != n) {
      r_.Fail(where + ".attributes." + name, "count " + std::to_string(d.count) + " differs from POSITION count " +
                                                 std::to_string(n));
    }
  }

  const tinygltf::Model& model_;
  const json& root_;
  const Reporter& r_;
  JsonChecker j_;
  Scene* scene_;
  uint64_t total_vertices_ = 0, total_triangles_ = 0;
};

std::string OneLineTinygltfMessage(const std::string& text) {
  std::string out;
  for (char c : text) out += (c == '\n' || c == '\r') ? ' ' : c;
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

}  // namespace

std::string Sha256OfFile(const std::string& path) {
  std::vector<unsigned char> bytes;
  std::string why;
  if (!ReadFileBytes(path, std::numeric_limits<uint64_t>::max(), &bytes, &why)) core::ThrowInputError(path, why);
  return Sha256Hex(bytes.data(), bytes.size());
}

Scene LoadScene(const std::string& path) {
  const Reporter r(path);
  std::vector<unsigned char> bytes;
  std::string why;
  if (!ReadFileBytes(path, kMaxFileBytes, &bytes, &why)) r.Fail("file", why);
  if (bytes.empty()) r.Fail("file", "empty file (0 bytes)");

  Scene scene;
  scene.path = path;
  scene.sha256 = Sha256Hex(bytes.data(), bytes.size());

  // Pass 1: container, JSON, structure, external files.
  const Container container = SplitContainer(bytes, path, r);
  const json root = ParseJson(container, r);
  std::error_code ec;
  const fs::path folder = fs::canonical(fs::absolute(fs::path(path), ec).parent_path(), ec);
  if (ec) r.Fail("file", "cannot resolve the scene folder");
  const Checked checked = DocumentChecker(root, container, folder, r).Run();

  // Pass 2: tinygltf decodes buffers and gathers image bytes, opening only the
  // files pass 1 resolved.
  FileGuard guard;
  guard.allowed = checked.allowed_files;
  tinygltf::TinyGLTF loader;
  loader.SetFsCallbacks(
      tinygltf::FsCallbacks{&GuardFileExists, &GuardExpandFilePath, &GuardReadWholeFile, &GuardWriteWholeFile, &guard});
  loader.SetImageLoader(&KeepEncodedImage, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const bool ok = container.is_glb
                      ? loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(), unsigned(bytes.size()), folder.string())
                      : loader.LoadASCIIFromString(&model, &err, &warn, container.json_begin, unsigned(container.json_size),
                                                   folder.string());
  if (!ok) r.Fail("glTF", "tinygltf: " + OneLineTinygltfMessage(err.empty() ? "load failed" : err));
  if (!warn.empty()) r.Fail("glTF", "tinygltf: " + OneLineTinygltfMessage(warn));
  if (model.nodes.size() != Count(root, "nodes") || model.buffers.size() != Count(root, "buffers") ||
      model.bufferViews.size() != Count(root, "bufferViews") || model.textures.size() != Count(root, "textures") ||
      model.samplers.size() != Count(root, "samplers") || model.meshes.size() != Count(root, "meshes") ||
      model.materials.size() != Count(root, "materials") || model.images.size() != Count(root, "images") ||
      model.accessors.size() != Count(root, "accessors") || model.scenes.size() != Count(root, "scenes")) {
    r.Fail("glTF", "tinygltf read a different structure than the JSON holds");
  }

  // Pass 3: materials, textures, hazards, geometry.
  ConvertMaterials(model, root, &scene, r);
  GeometryBuilder(model, root, r, &scene).Run(checked);
  return scene;
}

}  // namespace wheelsight::scenes
