// Embree 3 ray-caster over a scenes::Scene, with exact per-pixel buffers.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "scenes/scene.h"

namespace wheelsight::sim {

struct Light {
  Eigen::Vector3f direction_in_world = Eigen::Vector3f(0.3f, -1.0f, 0.2f).normalized();  // light travels along this
  Eigen::Vector3f color = Eigen::Vector3f::Constant(0.8f);
  bool point = false;                 // true: position_in_world is a point light
  Eigen::Vector3f position_in_world = Eigen::Vector3f(0, 2.5f, 0);
};

// Which RenderBuffers a render fills (bit mask). A buffer left out is
// released (empty Mat), never left holding an older frame; every buffer that
// is filled holds exactly the bytes a full render gives (the mask changes
// what is stored, not how anything is computed).
enum RenderBuffer : uint32_t {
  kBufferDepth = 1u << 0,          // depth_m
  kBufferRange = 1u << 1,          // range_m
  kBufferPoint = 1u << 2,          // point_in_world
  kBufferNormal = 1u << 3,         // normal_in_world
  kBufferClass = 1u << 4,          // class_id
  kBufferInstance = 1u << 5,       // instance_id
  kBufferMesh = 1u << 6,           // mesh_id
  kBufferAlbedo = 1u << 7,         // albedo
  kBufferIrAlbedo = 1u << 8,       // ir_albedo
  kBufferMaterialFlags = 1u << 9,  // material_flags
  kAllBuffers = (1u << 10) - 1,    // every buffer above (colour is RenderOptions::compute_color)
  // Only on request (not in kAllBuffers): the hit point and normal in the
  // camera frame, and visibility from a point (RenderOptions::visibility_*).
  kBufferPointInCamera = 1u << 10,   // point_in_camera
  kBufferNormalInCamera = 1u << 11,  // normal_in_camera
  kBufferVisible = 1u << 12,         // visible
  // What ComputeGroundTruth reads.
  kGroundTruthBuffers = kBufferDepth | kBufferPoint | kBufferNormal | kBufferClass | kBufferInstance | kBufferMesh,
};

struct RenderOptions;
// Applies the scene's lighting (scenes::Scene::lighting) to colour renders:
// the first light takes its direction and intensity x its colour, the
// ambient term is scaled by its ambient factor. No lighting: unchanged.
void ApplySceneLighting(const scenes::Scene& scene, RenderOptions* options);

struct RenderOptions {
  // Rays pass through `transparent` materials (glass) when true; the truth
  // renders glass (class 9) with this false.
  bool skip_transparent = false;
  bool compute_color = true;          // shading into color_bgr
  uint32_t buffers = kAllBuffers;     // RenderBuffer bits to fill (default: all)
  Eigen::Vector3f ambient = Eigen::Vector3f::Constant(0.35f);
  std::vector<Light> lights = {Light{}};
  bool cast_shadows = false;          // shadow rays towards lights
  float max_distance_m = 1e4f;
  // kBufferVisible: visible = 1 where the segment from this point to the hit
  // is unobstructed (tested up to (1 - visibility_epsilon) of its length,
  // as Visible() does), one rtcOccluded16 packet per primary packet; glass is
  // skipped when skip_transparent is. E.g. a structured-light projector.
  Eigen::Vector3f visibility_origin_in_world = Eigen::Vector3f::Zero();
  float visibility_epsilon = 1e-4f;
  int threads = 0;                    // 0 = all (TBB default)
  // Shade eight pixels at a time with AVX2 where the CPU has it (and the
  // colour casts no shadow rays); the same bytes as the scalar shading, which
  // false forces (tests compare the two).
  bool simd = true;
};

// Everything one render produces, on the camera's pixel grid.
struct RenderBuffers {
  cv::Mat depth_m;        // CV_32F z along the optical axis, 0 = nothing hit
  cv::Mat range_m;        // CV_32F ray length from the camera centre, 0 = nothing
  cv::Mat point_in_world; // CV_32FC3
  cv::Mat normal_in_world;// CV_32FC3, facing the camera
  cv::Mat class_id;       // CV_8U, scenes::SemanticClass ids
  cv::Mat instance_id;    // CV_16U, 0 = nothing
  cv::Mat mesh_id;        // CV_32S, -1 = nothing
  cv::Mat albedo;         // CV_32FC3 linear RGB, texture-sampled
  cv::Mat ir_albedo;      // CV_32F reflectance at 830 nm
  cv::Mat material_flags; // CV_8U bit 0 specular, bit 1 transparent
  cv::Mat color_bgr;      // CV_8UC3 lit colour (sRGB-encoded), if compute_color
  cv::Mat point_in_camera;  // CV_32FC3 t * (x, y, 1) in the camera frame, 0 = nothing hit
  cv::Mat normal_in_camera; // CV_32FC3 unit normal facing the camera, camera frame, 0 = nothing
  cv::Mat visible;          // CV_8U 1 = hit seen from visibility_origin_in_world, 0 = not or nothing hit
};

struct Ray {
  Eigen::Vector3f origin;
  Eigen::Vector3f direction;          // need not be unit length; t is in its units
  float t_near = 0.0f;
  float t_far = 1e30f;
};

struct RayHit {
  float t = -1.0f;                    // < 0: miss
  int mesh = -1;
  int triangle = -1;
  float u = 0, v = 0;                 // barycentrics (Embree convention)
  Eigen::Vector3f geometric_normal = Eigen::Vector3f::Zero();  // world, unnormalised
  bool hit() const { return t >= 0.0f; }
};

// Makes the C allocator keep freed large blocks for reuse instead of giving
// them back to the kernel (glibc: mmap threshold 32 MiB, no heap trimming
// below 1 GiB). Renders and sensor models allocate ~20-60 MB of images per
// frame; by default glibc maps every block >= 128 KiB (its dynamic threshold
// grows only up to the largest freed block, and the heap top is trimmed
// again), so each frame page-faults its memory in afresh: ~14 us per 4 KiB
// page on the project's VM, ~100 ms per 640x480 frame, more than the ray
// casting itself. Process-wide and idempotent; the cost is that the peak heap
// stays resident until exit (what a frame loop reuses anyway). Called by the
// RayCaster constructor, so every program that renders gets it; a no-op
// outside glibc. Changes no output.
void RetainFreedMemoryForReuse();

class RayCaster {
 public:
  // Builds the Embree device and scene (RAII; errors reported through the
  // device error callback and thrown as std::runtime_error). Calls
  // RetainFreedMemoryForReuse().
  explicit RayCaster(const scenes::Scene& scene);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  const scenes::Scene& scene() const { return scene_; }

  // Full render through a camera (distortion honoured) at world_from_cam:
  // one ray per pixel centre, 8x8 tiles on TBB traced as 16-wide packets;
  // every pixel is computed from its own ray only, so the bytes do not
  // depend on the thread count.
  RenderBuffers Render(const core::PinholeCamera& camera, const core::Rigid3d& world_from_cam,
                       const RenderOptions& options = {}) const;
  // Same, into `buffers`, reusing their memory when sizes and types match
  // (a sequence loop avoids reallocating ~60 bytes per pixel every frame).
  // Every pixel of every requested buffer is overwritten; the others are
  // released. Not safe to call concurrently on the same `buffers`.
  void Render(const core::PinholeCamera& camera, const core::Rigid3d& world_from_cam, const RenderOptions& options,
              RenderBuffers* buffers) const;

  // True when some mesh is transparent (glass). Without glass,
  // RenderOptions::skip_transparent changes nothing: every buffer is the same.
  bool HasTransparentGeometry() const;

  // Batch closest-hit query (multi-threaded).
  void Intersect(const std::vector<Ray>& rays, std::vector<RayHit>* hits,
                 bool skip_transparent = false) const;

  // Batch visibility: visible[i] = 1 when the segment from[i] -> to[i] is
  // unobstructed (occlusion tested up to (1 - epsilon) of its length).
  std::vector<uint8_t> Visible(const std::vector<Eigen::Vector3f>& from,
                               const std::vector<Eigen::Vector3f>& to,
                               bool skip_transparent = true, float epsilon = 1e-4f) const;

  // Bare rtcIntersect1 loop over the camera's primary rays, for benchmarks
  // (returns the number of hits so the work cannot be optimised away). Same
  // rays, same 8x8 tiles and same TBB default arena (all hardware threads) as
  // Render with threads = 0; no shading, no buffers.
  int64_t BareIntersectLoop(const core::PinholeCamera& camera, const core::Rigid3d& world_from_cam) const;

  // Texture-sampled albedo (linear RGB) of a hit.
  Eigen::Vector3f SampleAlbedo(const RayHit& hit) const;

 private:
  struct Impl;
  const scenes::Scene& scene_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wheelsight::sim
