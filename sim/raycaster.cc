// Embree 3 ray-caster: one triangle geometry per scenes::Mesh (geomID = mesh
// index), primary rays in 8x8 tiles traced as 16-wide packets (two rows of 8)
// on TBB, shading per hit in the camera's pixel order so the output does not
// depend on how tiles are scheduled.
#include "sim/raycaster.h"

#include <embree3/rtcore.h>
#include <xmmintrin.h>
#include <emmintrin.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "sim/packet_shading.h"
#include "sim/simd_avx2.h"

namespace wheelsight::sim {
namespace {

constexpr int kTile = 8;            // tile edge in pixels
constexpr int kPacket = 16;         // rays per packet: two 8-pixel rows of a tile
constexpr int kPacketRows = kPacket / kTile;
constexpr float kInf = std::numeric_limits<float>::infinity();

// Intersection context carrying our per-query flags to the filter callback.
struct QueryContext {
  RTCIntersectContext base;
  bool skip_transparent = false;
};

void InitContext(QueryContext* context, bool coherent, bool skip_transparent) {
  rtcInitIntersectContext(&context->base);
  context->base.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  context->skip_transparent = skip_transparent;
}

// Attached only to transparent geometries: rejects the hit when the query
// asks to see through glass, so the ray continues to what lies behind.
void TransparentFilter(const RTCFilterFunctionNArguments* args) {
  const auto* context = reinterpret_cast<const QueryContext*>(args->context);
  if (!context->skip_transparent) return;
  for (unsigned int i = 0; i < args->N; ++i) args->valid[i] = 0;
}

const char* ErrorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE: return "none";
    case RTC_ERROR_UNKNOWN: return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "error";
}

float SrgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

double LinearToSrgb(double c) { return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055; }

// sRGB encoding to 8 bits without pow per pixel, exact: threshold[k - 1] is
// the linear value at which the byte turns from k - 1 to k (the encoded value
// crosses (k - 0.5) / 255). A bucket table gives the byte at each bucket's
// start; one comparison finishes. That is exact when no bucket holds two
// thresholds, i.e. when buckets are no wider than the smallest gap between
// consecutive thresholds (~3.0e-4, near black): the bucket count is the
// smallest power of two that satisfies this (4096 buckets, 4 KiB, so the
// table stays in L1; a power of two so c * count is exact).
struct SrgbEncoder {
  std::array<float, 256> threshold{};  // threshold[255] = +inf sentinel
  std::vector<uint8_t> bucket_byte;
  std::vector<int32_t> bucket_byte32;  // the same as 32-bit integers (for SIMD gathers)
  float buckets = 0.0f;  // bucket count (a power of two)
  SrgbEncoder() {
    for (int k = 1; k < 256; ++k) {
      double lo = 0.0, hi = 1.0;  // invert the encoding by bisection
      for (int i = 0; i < 60; ++i) {
        const double mid = 0.5 * (lo + hi);
        (LinearToSrgb(mid) * 255.0 < k - 0.5 ? lo : hi) = mid;
      }
      threshold[k - 1] = static_cast<float>(hi);
    }
    threshold[255] = kInf;
    double min_gap = 1.0;
    for (int k = 1; k < 255; ++k) min_gap = std::min(min_gap, static_cast<double>(threshold[k]) - threshold[k - 1]);
    int count = 1;
    while (1.0 / count > min_gap) count *= 2;
    buckets = static_cast<float>(count);
    bucket_byte.resize(static_cast<size_t>(count) + 1);
    for (int b = 0; b <= count; ++b) {
      const float c = static_cast<float>(b) / buckets;
      bucket_byte[b] = static_cast<uint8_t>(std::upper_bound(threshold.begin(), threshold.end(), c) - threshold.begin());
    }
    bucket_byte32.assign(bucket_byte.begin(), bucket_byte.end());
  }
  uint8_t operator()(float c) const {
    if (!(c > 0.0f)) return 0;
    if (c >= 1.0f) return 255;
    const uint8_t byte = bucket_byte[static_cast<int>(c * buckets)];
    return static_cast<uint8_t>(byte + (c >= threshold[byte]));  // no branch on the (image-dependent) comparison
  }
};

// std::floor without the library call (x86-64's baseline SSE2 has no
// rounding instruction, so std::floor is a call): truncation, one down for
// negative non-integers. Exact; |x| >= 2^52 (already an integer) or NaN
// falls back to std::floor.
inline double FastFloor(double x) {
  if (!(std::abs(x) < 4503599627370496.0)) return std::floor(x);
  const double t = static_cast<double>(static_cast<int64_t>(x));
  return t - (t > x ? 1.0 : 0.0);
}

int WrapIndex(int i, int n, scenes::WrapMode mode) {
  switch (mode) {
    case scenes::WrapMode::kRepeat:
      if ((n & (n - 1)) == 0) return i & (n - 1);  // power of two (two's complement wraps negatives too)
      return ((i % n) + n) % n;
    case scenes::WrapMode::kClampToEdge: return std::clamp(i, 0, n - 1);
    case scenes::WrapMode::kMirroredRepeat: {
      const int period = 2 * n;
      const int m = ((i % period) + period) % period;
      return m < n ? m : period - 1 - m;
    }
  }
  return 0;
}

// Everything Render needs to know about a camera's pixel grid: the ray of
// every pixel centre in the camera frame as (x, y, 1) (Unproject, so lens
// distortion is honoured) and its length.
struct RayGrid {
  core::PinholeCamera camera;
  std::vector<float> dirs;  // 4 floats per pixel: x, y, 1, |(x, y, 1)|
  // Per pixel, the primary ray's t_far for the default RenderOptions
  // max_distance_m: max_distance_m / |(x, y, 1)|, the same division Render
  // would do per ray.
  float tfar_max_distance_m = RenderOptions{}.max_distance_m;
  std::vector<float> tfar;
  // The same rays, compact, when x depends on u alone and y on v alone (no
  // lens distortion: checked on every pixel): x per column, y per row and
  // the length per pixel, a quarter of the bytes per pixel that the packet
  // set-up reads (t_far is then divided per ray, the same division). The
  // lengths are stored tile by tile (kTile x kTile, row-major inside a tile;
  // 1 outside the image), the order the set-up reads them.
  bool separable = false;
  std::vector<float> x_of_u, y_of_v, tile_length;
};

struct Tiling {
  int tiles_x, tiles_y;
  explicit Tiling(const core::PinholeCamera& camera)
      : tiles_x((camera.width + kTile - 1) / kTile), tiles_y((camera.height + kTile - 1) / kTile) {}
  int count() const { return tiles_x * tiles_y; }
  // Index of pixel (u, v) in an array stored tile by tile (row-major inside a tile).
  size_t TileOffset(int u, int v) const {
    return (static_cast<size_t>(v / kTile) * tiles_x + u / kTile) * kTile * kTile + (v % kTile) * kTile + u % kTile;
  }
};

// Runs `body` inside an arena of `threads` threads (0 = TBB's default).
template <typename Body>
void InArena(int threads, const Body& body) {
  if (threads > 0) {
    tbb::task_arena arena(threads);
    arena.execute(body);
  } else {
    body();
  }
}

// Creates every buffer `options` asks for on the camera's pixel grid and
// releases the others. create() keeps the memory when size and type already
// match, so a sequence loop does not reallocate.
void PrepareBuffers(const core::PinholeCamera& camera, const RenderOptions& options, RenderBuffers* buffers) {
  const int width = camera.width, height = camera.height;
  RenderBuffers& out = *buffers;
  const uint32_t wanted = options.buffers;
  auto prepare = [&](cv::Mat* mat, bool want, int type) {
    if (want) {
      mat->create(height, width, type);
    } else {
      mat->release();
    }
  };
  prepare(&out.depth_m, wanted & kBufferDepth, CV_32F);
  prepare(&out.range_m, wanted & kBufferRange, CV_32F);
  prepare(&out.point_in_world, wanted & kBufferPoint, CV_32FC3);
  prepare(&out.normal_in_world, wanted & kBufferNormal, CV_32FC3);
  prepare(&out.class_id, wanted & kBufferClass, CV_8U);
  prepare(&out.instance_id, wanted & kBufferInstance, CV_16U);
  prepare(&out.mesh_id, wanted & kBufferMesh, CV_32S);
  prepare(&out.albedo, wanted & kBufferAlbedo, CV_32FC3);
  prepare(&out.ir_albedo, wanted & kBufferIrAlbedo, CV_32F);
  prepare(&out.material_flags, wanted & kBufferMaterialFlags, CV_8U);
  prepare(&out.color_bgr, options.compute_color, CV_8UC3);
  prepare(&out.point_in_camera, wanted & kBufferPointInCamera, CV_32FC3);
  prepare(&out.normal_in_camera, wanted & kBufferNormalInCamera, CV_32FC3);
  prepare(&out.visible, wanted & kBufferVisible, CV_8U);
}

// Pointers to pixel (u0, v) of every buffer (nullptr: not filled), taken
// once per packet row instead of per pixel and per buffer.
struct RowOut {
  float* depth = nullptr;
  float* range = nullptr;
  float* point = nullptr;
  float* normal = nullptr;
  uint8_t* class_id = nullptr;
  uint16_t* instance = nullptr;
  int32_t* mesh = nullptr;
  float* albedo = nullptr;
  float* ir = nullptr;
  uint8_t* flags = nullptr;
  uint8_t* bgr = nullptr;
  float* point_cam = nullptr;
  float* normal_cam = nullptr;
  uint8_t* visible = nullptr;
  const float* dirs = nullptr;  // grid.dirs of pixel (u0, v)
};

// The RowOut of pixel (u0, v): into `out`, whose buffers PrepareBuffers made
// on `grid`'s camera.
inline RowOut RowPointers(RenderBuffers& out, const RayGrid& grid, int u0, int v) {
  RowOut r;
  auto at = [&](cv::Mat& m, int channels, auto* type) {
    using T = std::remove_pointer_t<decltype(type)>;
    return m.data ? m.ptr<T>(v) + static_cast<size_t>(channels) * u0 : static_cast<T*>(nullptr);  // (empty() is not inlined)
  };
  r.depth = at(out.depth_m, 1, static_cast<float*>(nullptr));
  r.range = at(out.range_m, 1, static_cast<float*>(nullptr));
  r.point = at(out.point_in_world, 3, static_cast<float*>(nullptr));
  r.normal = at(out.normal_in_world, 3, static_cast<float*>(nullptr));
  r.class_id = at(out.class_id, 1, static_cast<uint8_t*>(nullptr));
  r.instance = at(out.instance_id, 1, static_cast<uint16_t*>(nullptr));
  r.mesh = at(out.mesh_id, 1, static_cast<int32_t*>(nullptr));
  r.albedo = at(out.albedo, 3, static_cast<float*>(nullptr));
  r.ir = at(out.ir_albedo, 1, static_cast<float*>(nullptr));
  r.flags = at(out.material_flags, 1, static_cast<uint8_t*>(nullptr));
  r.bgr = at(out.color_bgr, 3, static_cast<uint8_t*>(nullptr));
  r.point_cam = at(out.point_in_camera, 3, static_cast<float*>(nullptr));
  r.normal_cam = at(out.normal_in_camera, 3, static_cast<float*>(nullptr));
  r.visible = at(out.visible, 1, static_cast<uint8_t*>(nullptr));
  r.dirs = &grid.dirs[(static_cast<size_t>(v) * grid.camera.width + u0) * 4];
  return r;
}

// Which buffers a pixel's shading stores, and what it needs for them.
struct Wants {
  bool depth, range, point, normal, class_id, instance, mesh, albedo, ir, flags, point_cam, normal_cam, color;
  bool need_normal, need_albedo;
};

// The Wants of the buffer mask `wanted` (RenderBuffer bits) and of
// compute_color. kFull: the full render (every buffer of kAllBuffers), which
// is compiled as its own specialisation so it pays no per-pixel mask tests.
template <bool kFull>
__attribute__((always_inline)) inline Wants WantsOf(uint32_t wanted, bool compute_color) {
  Wants w;
  w.depth = kFull || (wanted & kBufferDepth);
  w.range = kFull || (wanted & kBufferRange);
  w.point = kFull || (wanted & kBufferPoint);
  w.normal = kFull || (wanted & kBufferNormal);
  w.class_id = kFull || (wanted & kBufferClass);
  w.instance = kFull || (wanted & kBufferInstance);
  w.mesh = kFull || (wanted & kBufferMesh);
  w.albedo = kFull || (wanted & kBufferAlbedo);
  w.ir = kFull || (wanted & kBufferIrAlbedo);
  w.flags = kFull || (wanted & kBufferMaterialFlags);
  w.point_cam = !kFull && (wanted & kBufferPointInCamera);
  w.normal_cam = !kFull && (wanted & kBufferNormalInCamera);
  w.color = compute_color;
  w.need_normal = w.normal || w.normal_cam || w.color;
  w.need_albedo = w.albedo || w.color;
  return w;
}

}  // namespace

void RetainFreedMemoryForReuse() {
#if defined(__GLIBC__)
  static std::once_flag once;  // a process-wide switch, set once; not a parameter
  std::call_once(once, [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest allowed value on 64-bit (HEAP_MAX_SIZE / 2)
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
  });
#endif
}

struct RayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene rtc_scene = nullptr;

  std::mutex error_mutex;
  std::string first_error;  // recorded by the device callback, thrown by Check()
  bool has_transparent = false;  // some mesh's material is transparent (glass)

  // Per mesh (index = geomID).
  // A texture decoded once to linear RGB (srgb_to_linear of each byte, in
  // the image's RGB order; 4th lane 0), so a bilinear sample is four 16-byte
  // loads and lane-wise arithmetic: the same float operations per channel as
  // decoding the bytes at every sample, hence the same values.
  struct LinearTexture {
    std::vector<Eigen::Array4f> texels;  // row-major, width * height
    int width = 0, height = 0;
    int mask_s = -1, mask_t = -1;        // size - 1 for a power-of-two kRepeat axis, else -1 (WrapIndex)
    scenes::WrapMode wrap_s = scenes::WrapMode::kRepeat, wrap_t = scenes::WrapMode::kRepeat;
    bool nearest = false;
  };
  struct MeshInfo {
    const scenes::Material* material = nullptr;  // nullptr = default white
    const scenes::Texture* texture = nullptr;
    const LinearTexture* linear_texture = nullptr;  // texture decoded (set when texture is)
    Eigen::Vector3f base_color = Eigen::Vector3f::Ones();
    Eigen::Array4f base_color4 = Eigen::Array4f(1, 1, 1, 0);
    float ir_albedo = 1.0f;
    uint8_t flags = 0;
    uint8_t class_id = 0;
    uint16_t instance = 0;
    // Per triangle, computed once as the renderer computed them per hit:
    // (p1 - p0) x (p2 - p0), and for a mesh without vertex normals that
    // vector normalised (a flat hit's normal is it or its negation, which
    // normalises to the negation of it, bit for bit).
    std::vector<Eigen::Vector3f> face_normal;
    std::vector<Eigen::Vector3f> unit_face_normal;  // only when the mesh has no vertex normals
    const LinearTexture* sampled_texture = nullptr;  // linear_texture where the mesh has uvs (Albedo4 samples it)
  };
  std::vector<MeshInfo> meshes;
  // The same data as flat records for the SIMD shading (packet_shading.h):
  // per triangle face_normal, Mesh::normals, unit_face_normal, Mesh::uvs and
  // the sampled texture's size and filter, mesh by mesh, then one record of
  // zeros (for misses); per mesh the index of its first record.
  std::vector<float> records;
  std::vector<size_t> first_record;
  std::vector<LinearTexture> linear_textures;  // index = scene texture index
  std::array<float, 256> srgb_to_linear{};
  SrgbEncoder srgb_encode;

  std::mutex grid_mutex;
  std::vector<std::shared_ptr<const RayGrid>> grids;  // small cache, newest last

  ~Impl() {
    if (rtc_scene) rtcReleaseScene(rtc_scene);
    if (device) rtcReleaseDevice(device);
  }

  static void OnError(void* user, RTCError code, const char* message) {
    auto* impl = static_cast<Impl*>(user);
    std::lock_guard<std::mutex> lock(impl->error_mutex);
    if (impl->first_error.empty()) {
      impl->first_error = std::string("embree: ") + ErrorName(code) + ": " + (message ? message : "");
    }
  }

  void Check(const char* where) {
    std::lock_guard<std::mutex> lock(error_mutex);
    if (!first_error.empty()) {
      std::string message = std::string(where) + ": " + first_error;
      first_error.clear();
      throw std::runtime_error(message);
    }
  }

  std::shared_ptr<const RayGrid> Grid(const core::PinholeCamera& camera) {
    {
      std::lock_guard<std::mutex> lock(grid_mutex);
      for (const auto& grid : grids)
        if (grid->camera == camera) return grid;
    }
    auto grid = std::make_shared<RayGrid>();
    grid->camera = camera;
    grid->dirs.resize(static_cast<size_t>(camera.width) * camera.height * 4);
    grid->tfar.resize(static_cast<size_t>(camera.width) * camera.height);
    tbb::parallel_for(tbb::blocked_range<int>(0, camera.height), [&](const tbb::blocked_range<int>& rows) {
      for (int v = rows.begin(); v < rows.end(); ++v) {
        for (int u = 0; u < camera.width; ++u) {
          const Eigen::Vector3d d = camera.Unproject(u, v);
          float* out = &grid->dirs[(static_cast<size_t>(v) * camera.width + u) * 4];
          out[0] = static_cast<float>(d.x());
          out[1] = static_cast<float>(d.y());
          out[2] = 1.0f;
          out[3] = static_cast<float>(d.norm());
          grid->tfar[static_cast<size_t>(v) * camera.width + u] = grid->tfar_max_distance_m / out[3];
        }
      }
    });
    const int w = camera.width, h = camera.height;
    const Tiling tiling(camera);
    grid->x_of_u.resize(w);
    grid->y_of_v.resize(h);
    grid->tile_length.assign(static_cast<size_t>(tiling.count()) * kTile * kTile, 1.0f);
    for (int u = 0; u < w; ++u) grid->x_of_u[u] = grid->dirs[4 * static_cast<size_t>(u)];
    for (int v = 0; v < h; ++v) grid->y_of_v[v] = grid->dirs[4 * static_cast<size_t>(v) * w + 1];
    bool separable = true;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const float* d = &grid->dirs[(static_cast<size_t>(v) * w + u) * 4];
        separable = separable && d[0] == grid->x_of_u[u] && d[1] == grid->y_of_v[v];
        grid->tile_length[tiling.TileOffset(u, v)] = d[3];
      }
    }
    grid->separable = separable;
    if (!separable) {
      grid->x_of_u.clear();
      grid->y_of_v.clear();
      grid->tile_length.clear();
    }
    std::lock_guard<std::mutex> lock(grid_mutex);
    if (grids.size() >= 4) grids.erase(grids.begin());
    grids.push_back(grid);
    return grid;
  }

  // (96 bytes per triangle; only where the SIMD shading can run.)
  void BuildShadingRecords(const scenes::Scene& scene) {
    if (!CpuHasAvx2()) return;
    size_t triangles = 0;
    for (const scenes::Mesh& mesh : scene.meshes) triangles += mesh.triangles.size();
    records.assign((triangles + 1) * internal::kRecordFloats, 0.0f);
    first_record.assign(scene.meshes.size(), 0);
    size_t next = 0;
    for (size_t m = 0; m < scene.meshes.size(); ++m) {
      const scenes::Mesh& mesh = scene.meshes[m];
      const MeshInfo& info = meshes[m];
      first_record[m] = next;
      const bool smooth = !mesh.normals.empty();
      const int32_t flags = (smooth ? internal::kRecordSmooth : 0) |
                            (info.sampled_texture && info.sampled_texture->nearest ? internal::kRecordNearest : 0);
      for (size_t t = 0; t < mesh.triangles.size(); ++t, ++next) {
        float* record = &records[next * internal::kRecordFloats];
        std::memcpy(&record[internal::kRecordFlags], &flags, sizeof flags);
        const Eigen::Vector3i& tri = mesh.triangles[t];  // (indices checked when the mesh was added)
        for (int a = 0; a < 3; ++a) {
          record[internal::kRecordFace + a] = info.face_normal[t][a];
          if (!smooth) record[internal::kRecordUnitFace + a] = info.unit_face_normal[t][a];
        }
        for (int v = 0; v < 3; ++v) {
          if (smooth)
            for (int a = 0; a < 3; ++a) record[internal::kRecordNormals + 3 * v + a] = mesh.normals[tri[v]][a];
          if (!mesh.uvs.empty())
            for (int a = 0; a < 2; ++a) record[internal::kRecordUv + 2 * v + a] = mesh.uvs[tri[v]][a];
        }
        // Texture sizes are far below 2^24: exact as floats.
        record[internal::kRecordWidth] = info.sampled_texture ? static_cast<float>(info.sampled_texture->width) : 1.0f;
        record[internal::kRecordHeight] = info.sampled_texture ? static_cast<float>(info.sampled_texture->height) : 1.0f;
      }
    }
    const size_t none = triangles * internal::kRecordFloats;  // the zero record of misses: sizes 1
    records[none + internal::kRecordWidth] = records[none + internal::kRecordHeight] = 1.0f;
  }

  const float* Record(unsigned geom, unsigned prim) const {
    return &records[(first_record[geom] + prim) * internal::kRecordFloats];
  }
  const float* NoRecord() const { return &records[records.size() - internal::kRecordFloats]; }

  static int Wrap(int i, int n, int mask, scenes::WrapMode mode) { return mask >= 0 ? (i & mask) : WrapIndex(i, n, mode); }

  // Bilinear (or nearest) sample of a decoded texture, linear RGB in lanes 0-2.
  static Eigen::Array4f SampleTexture(const LinearTexture& texture, const Eigen::Vector2f& uv) {
    // glTF: uv (0, 0) is the top-left corner of the image; texel centres at (i + 0.5) / size.
    const double x = static_cast<double>(uv.x()) * texture.width - 0.5;
    const double y = static_cast<double>(uv.y()) * texture.height - 0.5;
    auto texel = [&](double tx, double ty) { return Texel(texture, static_cast<int>(tx), static_cast<int>(ty)); };
    if (texture.nearest) return texel(FastFloor(x + 0.5), FastFloor(y + 0.5));
    const double x0 = FastFloor(x), y0 = FastFloor(y);
    const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
    return Blend(texel(x0, y0), texel(x0 + 1, y0), texel(x0, y0 + 1), texel(x0 + 1, y0 + 1), ax, ay);
  }

  // Texel (x, y) of a texture, the indices wrapped by its wrap modes.
  __attribute__((always_inline)) static const Eigen::Array4f& Texel(const LinearTexture& texture, int x, int y) {
    return texture.texels[static_cast<size_t>(Wrap(y, texture.height, texture.mask_t, texture.wrap_t)) * texture.width +
                          Wrap(x, texture.width, texture.mask_s, texture.wrap_s)];
  }

  // The bilinear blend of texels (x0, y0), (x1, y0), (x0, y1), (x1, y1).
  static Eigen::Array4f Blend(const Eigen::Array4f& t00, const Eigen::Array4f& t10, const Eigen::Array4f& t01,
                              const Eigen::Array4f& t11, float ax, float ay) {
    return (1 - ay) * ((1 - ax) * t00 + ax * t10) + ay * ((1 - ax) * t01 + ax * t11);
  }

  // SampleTexture from the texel indices and weights TexcoordsAvx2 computed for `lane`.
  __attribute__((always_inline)) static Eigen::Array4f SampleLane(const LinearTexture& texture, const internal::PacketShading& s, int lane) {
    if (texture.nearest) return Texel(texture, s.x0[lane], s.y0[lane]);
    return Blend(Texel(texture, s.x0[lane], s.y0[lane]), Texel(texture, s.x1[lane], s.y0[lane]),
                 Texel(texture, s.x0[lane], s.y1[lane]), Texel(texture, s.x1[lane], s.y1[lane]), s.ax[lane], s.ay[lane]);
  }

  // Albedo (linear RGB in lanes 0-2, lane 3 = 0) at barycentrics (u, v) of a triangle.
  static Eigen::Array4f Albedo4(const scenes::Mesh& mesh, const MeshInfo& info, int triangle, float u, float v) {
    if (!info.linear_texture || mesh.uvs.empty()) return info.base_color4;
    const Eigen::Vector3i& tri = mesh.triangles[triangle];
    const Eigen::Vector2f uv = (1 - u - v) * mesh.uvs[tri[0]] + u * mesh.uvs[tri[1]] + v * mesh.uvs[tri[2]];
    return info.base_color4 * SampleTexture(*info.linear_texture, uv);
  }

  Eigen::Vector3f Albedo(const scenes::Mesh& mesh, const MeshInfo& info, int triangle, float u, float v) const {
    return Albedo4(mesh, info, triangle, u, v).head<3>().matrix();
  }

  struct FrameRenderer;  // one Render call (defined with Render)
};

RayCaster::RayCaster(const scenes::Scene& scene) : scene_(scene), impl_(std::make_unique<Impl>()) {
  RetainFreedMemoryForReuse();
  Impl& impl = *impl_;
  for (int i = 0; i < 256; ++i) impl.srgb_to_linear[i] = SrgbToLinear(i / 255.0f);

  impl.device = rtcNewDevice(nullptr);
  if (!impl.device) {
    throw std::runtime_error(std::string("embree: cannot create device: ") + ErrorName(rtcGetDeviceError(nullptr)));
  }
  rtcSetDeviceErrorFunction(impl.device, &Impl::OnError, &impl);
  if (!rtcGetDeviceProperty(impl.device, RTC_DEVICE_PROPERTY_FILTER_FUNCTION_SUPPORTED)) {
    throw std::runtime_error("embree: this Embree build has no filter-function support (needed for glass)");
  }

  impl.rtc_scene = rtcNewScene(impl.device);
  rtcSetSceneFlags(impl.rtc_scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(impl.rtc_scene, RTC_BUILD_QUALITY_HIGH);
  impl.Check("RayCaster: new scene");

  impl.linear_textures.resize(scene.textures.size());
  for (size_t k = 0; k < scene.textures.size(); ++k) {
    const scenes::Texture& texture = scene.textures[k];
    if (texture.rgb.empty() || texture.rgb.type() != CV_8UC3) continue;  // refused below if a mesh uses it
    Impl::LinearTexture& linear = impl.linear_textures[k];
    linear.width = texture.rgb.cols;
    linear.height = texture.rgb.rows;
    linear.wrap_s = texture.wrap_s;
    linear.wrap_t = texture.wrap_t;
    linear.nearest = texture.nearest;
    auto mask = [](int n, scenes::WrapMode mode) {
      return mode == scenes::WrapMode::kRepeat && (n & (n - 1)) == 0 ? n - 1 : -1;
    };
    linear.mask_s = mask(linear.width, linear.wrap_s);
    linear.mask_t = mask(linear.height, linear.wrap_t);
    linear.texels.resize(static_cast<size_t>(linear.width) * linear.height);
    for (int y = 0; y < linear.height; ++y) {
      const uint8_t* row = texture.rgb.ptr<uint8_t>(y);
      for (int x = 0; x < linear.width; ++x) {
        const uint8_t* p = row + 3 * x;
        linear.texels[static_cast<size_t>(y) * linear.width + x] =
            Eigen::Array4f(impl.srgb_to_linear[p[0]], impl.srgb_to_linear[p[1]], impl.srgb_to_linear[p[2]], 0.0f);
      }
    }
  }

  impl.meshes.resize(scene.meshes.size());
  for (size_t m = 0; m < scene.meshes.size(); ++m) {
    const scenes::Mesh& mesh = scene.meshes[m];
    const std::string where = "RayCaster: mesh " + std::to_string(m) + " '" + mesh.name + "'";
    Impl::MeshInfo& info = impl.meshes[m];
    if (mesh.material >= 0) {
      if (mesh.material >= static_cast<int>(scene.materials.size())) {
        throw std::runtime_error(where + ": material index " + std::to_string(mesh.material) + " out of range");
      }
      info.material = &scene.materials[mesh.material];
      info.base_color = info.material->base_color;
      info.base_color4 = Eigen::Array4f(info.base_color.x(), info.base_color.y(), info.base_color.z(), 0.0f);
      info.ir_albedo = info.material->IrAlbedo();
      info.flags = (info.material->specular ? 1 : 0) | (info.material->transparent ? 2 : 0);
      if (info.material->texture >= 0) {
        if (info.material->texture >= static_cast<int>(scene.textures.size())) {
          throw std::runtime_error(where + ": texture index out of range");
        }
        info.texture = &scene.textures[info.material->texture];
        if (info.texture->rgb.empty() || info.texture->rgb.type() != CV_8UC3) {
          throw std::runtime_error(where + ": texture is not a non-empty CV_8UC3 image");
        }
        info.linear_texture = &impl.linear_textures[info.material->texture];
      }
    }
    info.class_id = static_cast<uint8_t>(mesh.semantic);
    info.instance = static_cast<uint16_t>(std::clamp(mesh.instance, 0, 65535));
    if (!mesh.normals.empty() && mesh.normals.size() != mesh.positions.size()) {
      throw std::runtime_error(where + ": normals and positions differ in count");
    }
    if (!mesh.uvs.empty() && mesh.uvs.size() != mesh.positions.size()) {
      throw std::runtime_error(where + ": uvs and positions differ in count");
    }
    if (mesh.triangles.empty()) continue;
    const int vertex_count = static_cast<int>(mesh.positions.size());
    for (const Eigen::Vector3i& tri : mesh.triangles) {
      if ((tri.array() < 0).any() || (tri.array() >= vertex_count).any()) {
        throw std::runtime_error(where + ": triangle index out of range");
      }
    }
    info.face_normal.resize(mesh.triangles.size());
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
      const Eigen::Vector3i& tri = mesh.triangles[t];
      const Eigen::Vector3f& p0 = mesh.positions[tri[0]];
      info.face_normal[t] = (mesh.positions[tri[1]] - p0).cross(mesh.positions[tri[2]] - p0);
    }
    if (mesh.normals.empty()) {
      info.unit_face_normal = info.face_normal;
      for (Eigen::Vector3f& n : info.unit_face_normal) n.normalize();
    }
    if (!mesh.uvs.empty()) info.sampled_texture = info.linear_texture;

    RTCGeometry geometry = rtcNewGeometry(impl.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.positions.size()));
    auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.triangles.size()));
    if (!vertices || !indices) {
      rtcReleaseGeometry(geometry);
      impl.Check(where.c_str());
      throw std::runtime_error(where + ": embree could not allocate buffers");
    }
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
      vertices[3 * i + 0] = mesh.positions[i].x();
      vertices[3 * i + 1] = mesh.positions[i].y();
      vertices[3 * i + 2] = mesh.positions[i].z();
    }
    for (size_t i = 0; i < mesh.triangles.size(); ++i) {
      for (int k = 0; k < 3; ++k) indices[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
    }
    if (info.flags & 2) {
      impl.has_transparent = true;
      rtcSetGeometryIntersectFilterFunction(geometry, &TransparentFilter);
      rtcSetGeometryOccludedFilterFunction(geometry, &TransparentFilter);
    }
    rtcCommitGeometry(geometry);
    rtcAttachGeometryByID(impl.rtc_scene, geometry, static_cast<unsigned>(m));
    rtcReleaseGeometry(geometry);
    impl.Check(where.c_str());
  }
  rtcCommitScene(impl.rtc_scene);
  impl.Check("RayCaster: scene build");
  impl.BuildShadingRecords(scene);
}

RayCaster::~RayCaster() = default;

void ApplySceneLighting(const scenes::Scene& scene, RenderOptions* options) {
  if (!scene.lighting) return;
  if (options->lights.empty()) options->lights.push_back(Light{});
  Light& key = options->lights.front();
  key.point = false;
  key.direction_in_world = scene.lighting->direction;
  key.color *= scene.lighting->intensity;
  options->ambient *= scene.lighting->ambient;
}

RenderBuffers RayCaster::Render(const core::PinholeCamera& camera, const core::Rigid3d& world_from_cam,
                                const RenderOptions& options) const {
  RenderBuffers out;
  Render(camera, world_from_cam, options, &out);
  return out;
}

// One Render call: its constants (pose, lights, the buffers wanted) and the
// steps that trace and shade a range of tiles. Read-only once built, shared
// by the TBB tasks; each task's packets are a RenderTiles local (TileTask).
struct RayCaster::Impl::FrameRenderer {
  const Impl& impl;
  const scenes::Scene& scene;
  const RenderOptions& options;
  RenderBuffers& out;
  const RayGrid& grid;
  const int width, height;
  const uint32_t wanted;
  const bool want_visible;
  const Eigen::Vector3f visibility_origin;
  const float visibility_t_far;
  const Eigen::Matrix3f rotation;
  const Eigen::Vector3f origin;
  const Tiling tiling;
  // Light directions towards the light (unit), evaluated once.
  std::vector<Eigen::Vector3f> to_light;
  // Lit colour terms as 4-lane arrays (lane 3 unused): the same per-channel
  // float operations as 3-vectors.
  Eigen::Array4f ambient4;
  std::vector<Eigen::Array4f> light_color4;
  // SIMD shading (packet_shading.h, the same bits as ShadePixel) where the
  // CPU has AVX2 and the colour, if any, needs no shadow rays: directional
  // lights only, no cast_shadows.
  bool simd_shading = false;
  std::vector<float> to_light_flat, light_color_flat;
  internal::ShadingConstants constants;
  float rotation_row_major[9];
  const float* tfar_cached;  // grid.tfar when it was computed for options.max_distance_m, else nullptr

  FrameRenderer(const Impl& impl, const scenes::Scene& scene, const RayGrid& grid, const core::Rigid3d& world_from_cam,
                const RenderOptions& options, RenderBuffers* buffers)
      : impl(impl),
        scene(scene),
        options(options),
        out(*buffers),
        grid(grid),
        width(grid.camera.width),
        height(grid.camera.height),
        wanted(options.buffers),
        want_visible(options.buffers & kBufferVisible),
        visibility_origin(options.visibility_origin_in_world),
        visibility_t_far(1.0f - options.visibility_epsilon),
        rotation(world_from_cam.linear().cast<float>()),
        origin(world_from_cam.translation().cast<float>()),
        tiling(grid.camera),
        tfar_cached(options.max_distance_m == grid.tfar_max_distance_m ? grid.tfar.data() : nullptr) {
    to_light.resize(options.lights.size());
    for (size_t i = 0; i < options.lights.size(); ++i) to_light[i] = -options.lights[i].direction_in_world.normalized();
    ambient4 = Eigen::Array4f(options.ambient.x(), options.ambient.y(), options.ambient.z(), 0.0f);
    light_color4.resize(options.lights.size());
    for (size_t i = 0; i < options.lights.size(); ++i) {
      const Eigen::Vector3f& c = options.lights[i].color;
      light_color4[i] = Eigen::Array4f(c.x(), c.y(), c.z(), 0.0f);
    }
    simd_shading = options.simd && CpuHasAvx2() && !impl.records.empty();
    if (options.compute_color) {
      simd_shading = simd_shading && !options.cast_shadows;
      for (const Light& l : options.lights) simd_shading = simd_shading && !l.point;
    }
    for (size_t i = 0; i < options.lights.size(); ++i) {
      to_light_flat.insert(to_light_flat.end(), to_light[i].data(), to_light[i].data() + 3);
      light_color_flat.insert(light_color_flat.end(), options.lights[i].color.data(), options.lights[i].color.data() + 3);
    }
    for (int a = 0; a < 3; ++a) constants.ambient[a] = options.ambient[a];
    constants.lights = static_cast<int>(options.lights.size());
    constants.to_light = to_light_flat.data();
    constants.light_color = light_color_flat.data();
    constants.srgb_threshold = impl.srgb_encode.threshold.data();
    constants.srgb_bucket_byte = impl.srgb_encode.bucket_byte32.data();
    constants.srgb_buckets = impl.srgb_encode.buckets;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) rotation_row_major[3 * i + j] = rotation(i, j);
  }
  FrameRenderer(const FrameRenderer&) = delete;
  FrameRenderer& operator=(const FrameRenderer&) = delete;

  template <bool kFull>
  __attribute__((always_inline)) Wants WantsHere() const { return WantsOf<kFull>(wanted, options.compute_color); }

  // One TBB task's packets: the primary packet and the visibility packet
  // with the fields Embree does not write (it writes only tfar and the hit)
  // set once, their query contexts, the packet's RowOuts and SIMD shading
  // state, and the frame's constants as SSE registers.
  struct TileTask {
    QueryContext context;
    alignas(64) RTCRayHit16 packet;
    alignas(64) int valid[kPacket];
    QueryContext shadow_context;
    alignas(64) RTCRay16 shadow;
    alignas(64) int shadow_valid[kPacket];
    RowOut rows[kPacketRows];
    internal::PacketShading shading;  // (aligned by its members)
    __m128 r00, r01, r02, r10, r11, r12, r20, r21, r22;
    __m128 max_distance, origin_x, origin_y, origin_z, vis_x, vis_y, vis_z;
    __m128i invalid_id, all_valid;

    explicit TileTask(const FrameRenderer& f) {
      const Eigen::Matrix3f& rotation = f.rotation;
      const Eigen::Vector3f& origin = f.origin;
      const Eigen::Vector3f& visibility_origin = f.visibility_origin;
      InitContext(&context, true, f.options.skip_transparent);
      InitContext(&shadow_context, true, f.options.skip_transparent);
      for (int lane = 0; lane < kPacket; ++lane) {
        packet.ray.org_x[lane] = origin.x();
        packet.ray.org_y[lane] = origin.y();
        packet.ray.org_z[lane] = origin.z();
        packet.ray.tnear[lane] = 0.0f;
        packet.ray.time[lane] = 0.0f;
        packet.ray.mask[lane] = 0xFFFFFFFFu;
        packet.ray.id[lane] = lane;
        packet.ray.flags[lane] = 0;
      }
      r00 = _mm_set1_ps(rotation(0, 0)), r01 = _mm_set1_ps(rotation(0, 1)), r02 = _mm_set1_ps(rotation(0, 2));
      r10 = _mm_set1_ps(rotation(1, 0)), r11 = _mm_set1_ps(rotation(1, 1)), r12 = _mm_set1_ps(rotation(1, 2));
      r20 = _mm_set1_ps(rotation(2, 0)), r21 = _mm_set1_ps(rotation(2, 1)), r22 = _mm_set1_ps(rotation(2, 2));
      max_distance = _mm_set1_ps(f.options.max_distance_m);
      origin_x = _mm_set1_ps(origin.x()), origin_y = _mm_set1_ps(origin.y()), origin_z = _mm_set1_ps(origin.z());
      vis_x = _mm_set1_ps(visibility_origin.x()), vis_y = _mm_set1_ps(visibility_origin.y()),
      vis_z = _mm_set1_ps(visibility_origin.z());
      for (int lane = 0; lane < kPacket; ++lane) {  // visibility packet: the fields Embree does not write
        shadow.tnear[lane] = 0.0f;
        shadow.time[lane] = 0.0f;
        shadow.mask[lane] = 0xFFFFFFFFu;
        shadow.id[lane] = lane;
        shadow.flags[lane] = 0;
        shadow.org_x[lane] = visibility_origin.x();
        shadow.org_y[lane] = visibility_origin.y();
        shadow.org_z[lane] = visibility_origin.z();
      }
      invalid_id = _mm_set1_epi32(static_cast<int>(RTC_INVALID_GEOMETRY_ID)), all_valid = _mm_set1_epi32(-1);
    }
  };

  // Traces and shades tiles [range.begin(), range.end()) into the buffers,
  // packet by packet (two rows of a tile).
  template <bool kFull>
  void RenderTiles(const tbb::blocked_range<int>& range) const {
    TileTask task(*this);
    for (int tile = range.begin(); tile < range.end(); ++tile) {
      const int u0 = (tile % tiling.tiles_x) * kTile;
      const int v0 = (tile / tiling.tiles_x) * kTile;
      const bool whole_tile = u0 + kTile <= width && v0 + kTile <= height;
      for (int row = 0; row < kTile; row += kPacketRows) {
        for (int k = 0; k < kPacketRows; ++k) {
          if (v0 + row + k < height) task.rows[k] = RowPointers(out, grid, u0, v0 + row + k);
        }
        if (whole_tile) {
          SetUpWholePacket(tile, u0, v0, row, &task);
        } else {
          SetUpEdgePacket(u0, v0, row, &task);
        }
        rtcIntersect16(task.valid, impl.rtc_scene, &task.context.base, &task.packet);
        if (simd_shading && whole_tile) {
          ShadePacket<kFull>(task.rows, task.packet, task.shading);
        } else {
          for (int lane = 0; lane < kPacket; ++lane) {
            if (task.valid[lane]) ShadePixel<kFull>(task.rows[lane / kTile], lane % kTile, task.packet, lane);
          }
        }
        if (want_visible) TraceVisibility(&task);
      }
    }
  }

  // The primary rays of packet rows v0 + row, v0 + row + 1 of a tile inside
  // the image, four pixels at a time: the camera-frame rays (x, y, 1, |.|)
  // of a row transposed to lanes, rotated as Eigen's rotation * (x, y, 1)
  // does per coefficient (R(i,0) x + (R(i,1) y + R(i,2) 1)); their t_far,
  // the hit ids reset, every lane valid (and the camera-frame rays in
  // task->shading for the SIMD shading).
  __attribute__((always_inline)) void SetUpWholePacket(int tile, int u0, int v0, int row, TileTask* task) const {
    TileTask& t = *task;
    for (int group = 0; group < kPacket; group += 4) {
      const int k = group / kTile, c = group % kTile;
      __m128 x, y, one, length;
      const size_t pixel = static_cast<size_t>(v0 + row + k) * width + u0 + c;
      if (grid.separable) {
        x = _mm_loadu_ps(&grid.x_of_u[u0 + c]);
        y = _mm_set1_ps(grid.y_of_v[v0 + row + k]);
        one = _mm_set1_ps(1.0f);
        length = _mm_loadu_ps(&grid.tile_length[(static_cast<size_t>(tile) * kTile + row + k) * kTile + c]);
      } else {
        const float* d = t.rows[k].dirs + 4 * c;
        x = _mm_loadu_ps(d), y = _mm_loadu_ps(d + 4), one = _mm_loadu_ps(d + 8), length = _mm_loadu_ps(d + 12);
        _MM_TRANSPOSE4_PS(x, y, one, length);
      }
      if (simd_shading) {
        _mm_store_ps(t.shading.cam[0] + group, x);
        _mm_store_ps(t.shading.cam[1] + group, y);
        _mm_store_ps(t.shading.cam[2] + group, length);
      }
      _mm_store_ps(t.packet.ray.dir_x + group,
                   _mm_add_ps(_mm_mul_ps(t.r00, x), _mm_add_ps(_mm_mul_ps(t.r01, y), _mm_mul_ps(t.r02, one))));
      _mm_store_ps(t.packet.ray.dir_y + group,
                   _mm_add_ps(_mm_mul_ps(t.r10, x), _mm_add_ps(_mm_mul_ps(t.r11, y), _mm_mul_ps(t.r12, one))));
      _mm_store_ps(t.packet.ray.dir_z + group,
                   _mm_add_ps(_mm_mul_ps(t.r20, x), _mm_add_ps(_mm_mul_ps(t.r21, y), _mm_mul_ps(t.r22, one))));
      const __m128 tfar = tfar_cached && !grid.separable ? _mm_loadu_ps(tfar_cached + pixel)
                                                         : _mm_div_ps(t.max_distance, length);
      _mm_store_ps(t.packet.ray.tfar + group, tfar);
      _mm_store_si128(reinterpret_cast<__m128i*>(t.packet.hit.geomID + group), t.invalid_id);
      _mm_store_si128(reinterpret_cast<__m128i*>(t.packet.hit.instID[0] + group), t.invalid_id);
      _mm_store_si128(reinterpret_cast<__m128i*>(t.valid + group), t.all_valid);
    }
  }

  // The primary rays of packet rows v0 + row, v0 + row + 1 of a tile that
  // crosses the image edge, lane by lane: pixels outside the image are
  // invalid lanes (and get a harmless ray).
  __attribute__((always_inline)) void SetUpEdgePacket(int u0, int v0, int row, TileTask* task) const {
    RTCRayHit16& packet = task->packet;
    int* valid = task->valid;
    for (int lane = 0; lane < kPacket; ++lane) {
      const int u = u0 + lane % kTile, v = v0 + row + lane / kTile;
      packet.hit.geomID[lane] = RTC_INVALID_GEOMETRY_ID;
      packet.hit.instID[0][lane] = RTC_INVALID_GEOMETRY_ID;
      if (u < width && v < height) {
        const float* d = task->rows[lane / kTile].dirs + 4 * (lane % kTile);
        const Eigen::Vector3f dir = rotation * Eigen::Vector3f(d[0], d[1], 1.0f);
        packet.ray.dir_x[lane] = dir.x();
        packet.ray.dir_y[lane] = dir.y();
        packet.ray.dir_z[lane] = dir.z();
        packet.ray.tfar[lane] =
            tfar_cached ? tfar_cached[static_cast<size_t>(v) * width + u] : options.max_distance_m / d[3];
        valid[lane] = -1;
      } else {
        packet.ray.dir_x[lane] = packet.ray.dir_y[lane] = 0.0f;
        packet.ray.dir_z[lane] = 1.0f;
        packet.ray.tfar[lane] = -kInf;
        valid[lane] = 0;
      }
    }
  }

  // The visible buffer of the traced packet in `task`: segments from the
  // visibility origin to the packet's hits (the same hit point
  // p = origin + t dir as the point buffer, per coefficient o + t d, then
  // minus the visibility origin), four lanes at a time, tested with one
  // rtcOccluded16; the squared length is summed as Eigen's squaredNorm does
  // (x^2 + (y^2 + z^2)). A zero-length segment is visible.
  __attribute__((always_inline)) void TraceVisibility(TileTask* task) const {
    TileTask& t = *task;
    const RTCRayHit16& packet = t.packet;
    RTCRay16& shadow = t.shadow;
    int tested_bits = 0, zero_length_bits = 0;
    for (int group = 0; group < kPacket; group += 4) {
      const __m128i geom = _mm_load_si128(reinterpret_cast<const __m128i*>(packet.hit.geomID + group));
      const __m128 hit = _mm_andnot_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(geom, t.invalid_id)),
                                       _mm_castsi128_ps(_mm_load_si128(reinterpret_cast<const __m128i*>(t.valid + group))));
      const __m128 tf = _mm_load_ps(packet.ray.tfar + group);
      const __m128 dx = _mm_sub_ps(_mm_add_ps(t.origin_x, _mm_mul_ps(tf, _mm_load_ps(packet.ray.dir_x + group))), t.vis_x);
      const __m128 dy = _mm_sub_ps(_mm_add_ps(t.origin_y, _mm_mul_ps(tf, _mm_load_ps(packet.ray.dir_y + group))), t.vis_y);
      const __m128 dz = _mm_sub_ps(_mm_add_ps(t.origin_z, _mm_mul_ps(tf, _mm_load_ps(packet.ray.dir_z + group))), t.vis_z);
      const __m128 squared = _mm_add_ps(_mm_mul_ps(dx, dx), _mm_add_ps(_mm_mul_ps(dy, dy), _mm_mul_ps(dz, dz)));
      const __m128 zero_length = _mm_cmpeq_ps(squared, _mm_setzero_ps());
      const __m128 test = _mm_andnot_ps(zero_length, hit);
      auto select = [](__m128 mask, __m128 a, __m128 b) { return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b)); };
      _mm_store_ps(shadow.dir_x + group, select(test, dx, _mm_setzero_ps()));
      _mm_store_ps(shadow.dir_y + group, select(test, dy, _mm_setzero_ps()));
      _mm_store_ps(shadow.dir_z + group, select(test, dz, _mm_set1_ps(1.0f)));
      _mm_store_ps(shadow.tfar + group, select(test, _mm_set1_ps(visibility_t_far), _mm_set1_ps(-kInf)));
      _mm_store_si128(reinterpret_cast<__m128i*>(t.shadow_valid + group), _mm_castps_si128(test));
      tested_bits |= _mm_movemask_ps(test) << group;
      zero_length_bits |= _mm_movemask_ps(_mm_and_ps(zero_length, hit)) << group;
    }
    rtcOccluded16(t.shadow_valid, impl.rtc_scene, &t.shadow_context.base, &shadow);
    for (int lane = 0; lane < kPacket; ++lane) {
      if (!t.valid[lane]) continue;
      const bool visible = ((zero_length_bits >> lane) & 1) || (((tested_bits >> lane) & 1) && shadow.tfar[lane] != -kInf);
      t.rows[lane / kTile].visible[lane % kTile] = visible ? 1 : 0;
    }
  }

  // The buffers of pixel c that copy the hit mesh's data (class, instance,
  // mesh id, IR albedo, material flags); their empty values for a miss.
  // Shared by the scalar and the SIMD shading.
  __attribute__((always_inline)) void StoreMeshCopies(const Wants& w, const RowOut& r, int c, unsigned geom) const {
    const bool hit = geom != RTC_INVALID_GEOMETRY_ID;
    const Impl::MeshInfo* info = hit ? &impl.meshes[geom] : nullptr;
    if (w.class_id) r.class_id[c] = hit ? info->class_id : 0;
    if (w.instance) r.instance[c] = hit ? info->instance : 0;
    if (w.mesh) r.mesh[c] = hit ? static_cast<int32_t>(geom) : -1;
    if (w.ir) r.ir[c] = hit ? info->ir_albedo : 0.0f;
    if (w.flags) r.flags[c] = hit ? info->flags : 0;
  }

  // Pixel c (0-7) of a packet row whose buffers start at `r`: every buffer
  // that is a copy of the hit (depth, range, points, ids, IR albedo, flags),
  // and zeros in every wanted buffer where nothing was hit. Returns whether
  // something was hit.
  template <bool kFull>
  __attribute__((always_inline)) bool ShadeBasics(const RowOut& r, int c, const RTCRayHit16& packet, int lane) const {
    const Wants w = WantsHere<kFull>();  // (a local: byte stores below cannot alias it, so it stays in registers)
    const float t = packet.ray.tfar[lane];
    const unsigned geom = packet.hit.geomID[lane];
    if (geom == RTC_INVALID_GEOMETRY_ID) {
      if (w.depth) r.depth[c] = 0.0f;
      if (w.range) r.range[c] = 0.0f;
      if (w.point) std::fill_n(r.point + 3 * c, 3, 0.0f);
      if (w.normal) std::fill_n(r.normal + 3 * c, 3, 0.0f);
      if (w.albedo) std::fill_n(r.albedo + 3 * c, 3, 0.0f);
      StoreMeshCopies(w, r, c, geom);
      if (w.color) std::fill_n(r.bgr + 3 * c, 3, uint8_t{0});
      if (w.point_cam) std::fill_n(r.point_cam + 3 * c, 3, 0.0f);
      if (w.normal_cam) std::fill_n(r.normal_cam + 3 * c, 3, 0.0f);
      return false;
    }
    const float* d = r.dirs + 4 * c;
    if (w.depth) r.depth[c] = t;  // the camera-frame ray is (x, y, 1): its parameter is the z-depth
    if (w.range) r.range[c] = t * d[3];
    if (w.point) {
      const Eigen::Vector3f dir(packet.ray.dir_x[lane], packet.ray.dir_y[lane], packet.ray.dir_z[lane]);
      const Eigen::Vector3f p = origin + t * dir;
      float* point = r.point + 3 * c;
      point[0] = p.x(); point[1] = p.y(); point[2] = p.z();
    }
    StoreMeshCopies(w, r, c, geom);
    if (w.point_cam) {
      float* point = r.point_cam + 3 * c;
      point[0] = t * d[0]; point[1] = t * d[1]; point[2] = t;
    }
    return true;
  }

  // The shading normal of a hit on triangle `prim` at barycentrics (bu, bv)
  // along world ray direction `dir`: the geometric normal
  // (p1 - p0) x (p2 - p0) turned to face the ray, or the interpolated vertex
  // normal on its side when the mesh has vertex normals; unit length.
  static Eigen::Vector3f ShadingNormal(const scenes::Mesh& mesh, const Impl::MeshInfo& info, unsigned prim, float bu,
                                       float bv, const Eigen::Vector3f& dir) {
    Eigen::Vector3f n = Eigen::Vector3f::Zero();
    Eigen::Vector3f ng = info.face_normal[prim];
    const bool flip = ng.dot(dir) > 0;
    if (mesh.normals.empty()) {
      n = info.unit_face_normal[prim];
      if (flip) n = -n;
    } else {
      if (flip) ng = -ng;
      n = ng;
      const Eigen::Vector3i& tri = mesh.triangles[prim];
      const Eigen::Vector3f ns = (1 - bu - bv) * mesh.normals[tri[0]] + bu * mesh.normals[tri[1]] + bv * mesh.normals[tri[2]];
      if (ns.squaredNorm() > 0) n = ns.dot(ng) < 0 ? -ns : ns;
      n.normalize();
    }
    return n;
  }

  // The light reaching surface point p with unit normal n: the ambient term
  // plus, per light on n's side (and not shadowed, with cast_shadows), its
  // colour times the cosine; linear RGB in lanes 0-2.
  Eigen::Array4f Irradiance(const Eigen::Vector3f& p, const Eigen::Vector3f& n) const {
    Eigen::Array4f light = ambient4;
    for (size_t i = 0; i < options.lights.size(); ++i) {
      const Light& l = options.lights[i];
      Eigen::Vector3f towards = to_light[i];
      float distance = kInf;
      if (l.point) {
        towards = l.position_in_world - p;
        distance = towards.norm();
        if (distance <= 0) continue;
        towards /= distance;
      }
      const float cosine = n.dot(towards);
      if (cosine <= 0) continue;
      if (options.cast_shadows) {
        QueryContext context;
        InitContext(&context, false, options.skip_transparent);
        RTCRay shadow{};
        const float offset = 1e-4f * std::max(1.0f, p.cwiseAbs().maxCoeff());
        const Eigen::Vector3f start = p + offset * n;
        shadow.org_x = start.x(); shadow.org_y = start.y(); shadow.org_z = start.z();
        shadow.dir_x = towards.x(); shadow.dir_y = towards.y(); shadow.dir_z = towards.z();
        shadow.tnear = 0.0f;
        shadow.tfar = l.point ? distance - offset : kInf;
        shadow.mask = 0xFFFFFFFFu;
        shadow.flags = 0;
        rtcOccluded1(impl.rtc_scene, &context.base, &shadow);
        if (shadow.tfar == -kInf) continue;
      }
      light += cosine * light_color4[i];
    }
    return light;
  }

  // The scalar shading of pixel c: the basics, then the normal, albedo and colour.
  template <bool kFull>
  void ShadePixel(const RowOut& r, int c, const RTCRayHit16& packet, int lane) const {
    if (!ShadeBasics<kFull>(r, c, packet, lane)) return;
    const Wants w = WantsHere<kFull>();
    if (!w.need_normal && !w.need_albedo) return;
    const float t = packet.ray.tfar[lane];
    const unsigned geom = packet.hit.geomID[lane];
    const scenes::Mesh& mesh = scene.meshes[geom];
    const Impl::MeshInfo& info = impl.meshes[geom];
    const unsigned prim = packet.hit.primID[lane];
    const float bu = packet.hit.u[lane], bv = packet.hit.v[lane];
    const Eigen::Vector3f dir(packet.ray.dir_x[lane], packet.ray.dir_y[lane], packet.ray.dir_z[lane]);
    const Eigen::Vector3f p = origin + t * dir;

    Eigen::Vector3f n = Eigen::Vector3f::Zero();
    if (w.need_normal) {
      n = ShadingNormal(mesh, info, prim, bu, bv, dir);
      if (w.normal) {
        float* normal = r.normal + 3 * c;
        normal[0] = n.x(); normal[1] = n.y(); normal[2] = n.z();
      }
      if (w.normal_cam) {
        const Eigen::Vector3f nc = rotation.transpose() * n;
        float* normal = r.normal_cam + 3 * c;
        normal[0] = nc.x(); normal[1] = nc.y(); normal[2] = nc.z();
      }
    }
    if (!w.need_albedo) return;

    const Eigen::Array4f a = Impl::Albedo4(mesh, info, prim, bu, bv);
    if (w.albedo) {
      float* albedo = r.albedo + 3 * c;
      albedo[0] = a[0]; albedo[1] = a[1]; albedo[2] = a[2];
    }
    if (w.color) {
      const Eigen::Array4f lit = a * Irradiance(p, n);
      uint8_t* bgr = r.bgr + 3 * c;
      bgr[0] = impl.srgb_encode(lit[2]);
      bgr[1] = impl.srgb_encode(lit[1]);
      bgr[2] = impl.srgb_encode(lit[0]);
    }
  }

  // Per lane of a traced packet: the copies of the hit's mesh (ids, IR
  // albedo, flags) stored, and the hit's mesh info, sampled texture (when the
  // albedo is needed) and triangle record; nullptrs and the zero record for
  // misses. Returns the bit mask of the lanes that hit.
  __attribute__((always_inline)) int GatherPacketMeshes(const Wants& w, const RowOut* rows, const RTCRayHit16& packet,
                                                        const Impl::MeshInfo** infos, const Impl::LinearTexture** textures,
                                                        const float** records) const {
    int hits = 0;
    for (int lane = 0; lane < kPacket; ++lane) {
      const RowOut& r = rows[lane / kTile];
      const int c = lane % kTile;
      const unsigned geom = packet.hit.geomID[lane];
      textures[lane] = nullptr;
      infos[lane] = nullptr;
      records[lane] = impl.NoRecord();
      StoreMeshCopies(w, r, c, geom);
      if (geom == RTC_INVALID_GEOMETRY_ID) continue;
      hits |= 1 << lane;
      const Impl::MeshInfo& info = impl.meshes[geom];
      infos[lane] = &info;
      records[lane] = impl.Record(geom, packet.hit.primID[lane]);
      if (w.need_albedo) textures[lane] = info.sampled_texture;
    }
    return hits;
  }

  // A whole packet (all 16 lanes valid) the SIMD way: the mesh copies and
  // the triangle records per lane, then the basics, normals, texture
  // coordinates and lighting eight lanes at a time; texels fetched per lane.
  template <bool kFull>
  void ShadePacket(const RowOut* rows, const RTCRayHit16& packet, internal::PacketShading& s) const {
    const Wants w = WantsHere<kFull>();
    const Impl::MeshInfo* infos[kPacket];
    const Impl::LinearTexture* textures[kPacket];
    const float* records[kPacket];
    const int hits = GatherPacketMeshes(w, rows, packet, infos, textures, records);
    // Eight lanes at a time: depth, range, points (s.cam was filled with the packet's rays).
    std::copy_n(packet.ray.tfar, kPacket, s.t);
    std::copy_n(packet.ray.dir_x, kPacket, s.dir[0]);
    std::copy_n(packet.ray.dir_y, kPacket, s.dir[1]);
    std::copy_n(packet.ray.dir_z, kPacket, s.dir[2]);
    internal::BasicsOut basics;
    for (int k = 0; k < kPacketRows; ++k) {
      if (w.depth) basics.depth[k] = rows[k].depth;
      if (w.range) basics.range[k] = rows[k].range;
      if (w.point_cam) basics.point_cam[k] = rows[k].point_cam;
      if (w.point) basics.point[k] = rows[k].point;
    }
    if (w.depth || w.range || w.point_cam || w.point) internal::BasicsAvx2(s, origin.data(), hits, basics);
    if (!w.need_normal && !w.need_albedo) return;
    // Stores lane `lane` of a 3-vector output, zeros for misses.
    auto store3 = [&](float* row, int lane, const float (*value)[internal::kShadeLanes]) {
      float* out = row + 3 * (lane % kTile);
      const bool hit = (hits >> lane) & 1;
      for (int a = 0; a < 3; ++a) out[a] = hit ? value[a][lane] : 0.0f;
    };
    internal::GatherAvx2(records, packet.hit.u, packet.hit.v, hits, w.need_normal, w.need_albedo, &s);
    if (w.need_normal) {
      internal::ShadeNormalsAvx2(&s);
      if (w.normal) {
        for (int lane = 0; lane < kPacket; ++lane) store3(rows[lane / kTile].normal, lane, s.normal);
      }
      if (w.normal_cam) {
        alignas(32) float camera_normal[3][internal::kShadeLanes];
        internal::RotateNormalsTransposedAvx2(rotation_row_major, s, camera_normal);
        for (int lane = 0; lane < kPacket; ++lane) store3(rows[lane / kTile].normal_cam, lane, camera_normal);
      }
    }
    if (!w.need_albedo) return;
    internal::TexcoordsAvx2(&s);
    for (int lane = 0; lane < kPacket; ++lane) {
      Eigen::Array4f a = Eigen::Array4f::Zero();
      if ((hits >> lane) & 1) {
        a = textures[lane] ? infos[lane]->base_color4 * Impl::SampleLane(*textures[lane], s, lane) : infos[lane]->base_color4;
      }
      for (int k = 0; k < 3; ++k) s.albedo[k][lane] = a[k];
    }
    if (w.albedo) {
      for (int lane = 0; lane < kPacket; ++lane) store3(rows[lane / kTile].albedo, lane, s.albedo);
    }
    if (!w.color) return;
    internal::LightAvx2(constants, &s);
    for (int lane = 0; lane < kPacket; ++lane) {
      uint8_t* bgr = rows[lane / kTile].bgr + 3 * (lane % kTile);
      const bool hit = (hits >> lane) & 1;
      for (int k = 0; k < 3; ++k) bgr[k] = hit ? static_cast<uint8_t>(s.bgr[k][lane]) : uint8_t{0};
    }
  }
};

void RayCaster::Render(const core::PinholeCamera& camera, const core::Rigid3d& world_from_cam,
                       const RenderOptions& options, RenderBuffers* buffers) const {
  camera.Validate("Render camera");
  PrepareBuffers(camera, options, buffers);
  const std::shared_ptr<const RayGrid> grid = impl_->Grid(camera);
  const Impl::FrameRenderer renderer(*impl_, scene_, *grid, world_from_cam, options, buffers);
  InArena(options.threads, [&] {
    const tbb::blocked_range<int> tiles(0, renderer.tiling.count());
    if (options.buffers == kAllBuffers) {
      tbb::parallel_for(tiles, [&](const tbb::blocked_range<int>& r) { renderer.RenderTiles<true>(r); });
    } else {
      tbb::parallel_for(tiles, [&](const tbb::blocked_range<int>& r) { renderer.RenderTiles<false>(r); });
    }
  });
  impl_->Check("Render");
}

void RayCaster::Intersect(const std::vector<Ray>& rays, std::vector<RayHit>* hits, bool skip_transparent) const {
  hits->assign(rays.size(), RayHit{});
  const Impl& impl = *impl_;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, rays.size(), 64), [&](const tbb::blocked_range<size_t>& range) {
    QueryContext context;
    InitContext(&context, false, skip_transparent);
    for (size_t i = range.begin(); i < range.end(); ++i) {
      const Ray& ray = rays[i];
      RTCRayHit rh{};
      rh.ray.org_x = ray.origin.x(); rh.ray.org_y = ray.origin.y(); rh.ray.org_z = ray.origin.z();
      rh.ray.dir_x = ray.direction.x(); rh.ray.dir_y = ray.direction.y(); rh.ray.dir_z = ray.direction.z();
      rh.ray.tnear = ray.t_near;
      rh.ray.tfar = ray.t_far;
      rh.ray.mask = 0xFFFFFFFFu;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(impl.rtc_scene, &context.base, &rh);
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
      RayHit& hit = (*hits)[i];
      hit.t = rh.ray.tfar;
      hit.mesh = static_cast<int>(rh.hit.geomID);
      hit.triangle = static_cast<int>(rh.hit.primID);
      hit.u = rh.hit.u;
      hit.v = rh.hit.v;
      hit.geometric_normal = Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
    }
  });
  impl_->Check("Intersect");
}

std::vector<uint8_t> RayCaster::Visible(const std::vector<Eigen::Vector3f>& from, const std::vector<Eigen::Vector3f>& to,
                                        bool skip_transparent, float epsilon) const {
  if (from.size() != to.size()) throw std::invalid_argument("Visible: 'from' and 'to' differ in size");
  std::vector<uint8_t> visible(from.size(), 0);
  const Impl& impl = *impl_;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, from.size(), 64), [&](const tbb::blocked_range<size_t>& range) {
    QueryContext context;
    InitContext(&context, false, skip_transparent);
    for (size_t i = range.begin(); i < range.end(); ++i) {
      const Eigen::Vector3f d = to[i] - from[i];
      RTCRay ray{};
      ray.org_x = from[i].x(); ray.org_y = from[i].y(); ray.org_z = from[i].z();
      ray.dir_x = d.x(); ray.dir_y = d.y(); ray.dir_z = d.z();
      ray.tnear = 0.0f;
      ray.tfar = 1.0f - epsilon;  // direction spans the segment: t in [0, 1]
      ray.mask = 0xFFFFFFFFu;
      if (d.squaredNorm() == 0.0f) {
        visible[i] = 1;
        continue;
      }
      rtcOccluded1(impl.rtc_scene, &context.base, &ray);
      visible[i] = ray.tfar != -kInf ? 1 : 0;
    }
  });
  impl_->Check("Visible");
  return visible;
}

bool RayCaster::HasTransparentGeometry() const { return impl_->has_transparent; }

int64_t RayCaster::BareIntersectLoop(const core::PinholeCamera& camera, const core::Rigid3d& world_from_cam) const {
  camera.Validate("BareIntersectLoop camera");
  const std::shared_ptr<const RayGrid> grid = impl_->Grid(camera);
  const Eigen::Matrix3f rotation = world_from_cam.linear().cast<float>();
  const Eigen::Vector3f origin = world_from_cam.translation().cast<float>();
  const Tiling tiling(camera);
  const RTCScene scene = impl_->rtc_scene;
  const int width = camera.width, height = camera.height;
  // Same tiles, same TBB default arena and same rays as Render; one
  // rtcIntersect1 per pixel and nothing else.
  const int64_t hits = tbb::parallel_reduce(
      tbb::blocked_range<int>(0, tiling.count()), int64_t{0},
      [&](const tbb::blocked_range<int>& range, int64_t count) {
        QueryContext context;
        InitContext(&context, true, false);
        for (int tile = range.begin(); tile < range.end(); ++tile) {
          const int u0 = (tile % tiling.tiles_x) * kTile, v0 = (tile / tiling.tiles_x) * kTile;
          for (int v = v0; v < std::min(v0 + kTile, height); ++v) {
            for (int u = u0; u < std::min(u0 + kTile, width); ++u) {
              const float* d = &grid->dirs[(static_cast<size_t>(v) * width + u) * 4];
              const Eigen::Vector3f dir = rotation * Eigen::Vector3f(d[0], d[1], 1.0f);
              RTCRayHit rh;
              rh.ray.org_x = origin.x(); rh.ray.org_y = origin.y(); rh.ray.org_z = origin.z();
              rh.ray.dir_x = dir.x(); rh.ray.dir_y = dir.y(); rh.ray.dir_z = dir.z();
              rh.ray.tnear = 0.0f;
              rh.ray.tfar = kInf;
              rh.ray.time = 0.0f;
              rh.ray.mask = 0xFFFFFFFFu;
              rh.ray.id = 0;
              rh.ray.flags = 0;
              rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
              rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
              rtcIntersect1(scene, &context.base, &rh);
              count += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
            }
          }
        }
        return count;
      },
      [](int64_t a, int64_t b) { return a + b; });
  impl_->Check("BareIntersectLoop");
  return hits;
}

Eigen::Vector3f RayCaster::SampleAlbedo(const RayHit& hit) const {
  if (!hit.hit() || hit.mesh < 0 || hit.mesh >= static_cast<int>(scene_.meshes.size())) return Eigen::Vector3f::Zero();
  const scenes::Mesh& mesh = scene_.meshes[hit.mesh];
  if (hit.triangle < 0 || hit.triangle >= static_cast<int>(mesh.triangles.size())) return Eigen::Vector3f::Zero();
  return impl_->Albedo(mesh, impl_->meshes[hit.mesh], hit.triangle, hit.u, hit.v);
}

}  // namespace wheelsight::sim
