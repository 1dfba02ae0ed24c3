// SIMD shading of one 16-ray packet (two 8-pixel rows of a tile) for
// RayCaster::Render, structure of arrays, eight lanes per AVX2 operation.
//
// Every function performs exactly the IEEE operations of the renderer's
// per-pixel (scalar) shading, in the same order, lane by lane: vector
// add/mul/div/sqrt round as their scalar forms, comparisons and selects
// reproduce the scalar branches (NaN included), and there is no fused
// multiply-add. So the SIMD and scalar paths give the same bits, which
// tests/sim/raycaster_test.cc checks on whole renders (RenderOptions::simd).
// Internal to sim/: the gather of per-hit data and the scatter to the
// buffers stay in raycaster.cc.
#pragma once

#include <cstdint>

namespace wheelsight::sim::internal {

constexpr int kShadeLanes = 16;

// Inputs and outputs of the packet, one array entry per lane. Lanes that hit
// nothing may hold anything finite; the caller ignores their outputs.
struct PacketShading {
  // The hit's ray parameter t and the pixel's camera-frame ray (x, y, 1) as
  // x, y and its length |(x, y, 1)|.
  alignas(32) float t[kShadeLanes];
  alignas(32) float cam[3][kShadeLanes];

  // Normals. The world-frame ray direction, the triangle's face normal
  // (p1 - p0) x (p2 - p0), its normalised form (used where `smooth` is 0),
  // the vertex normals [vertex][axis] and the hit's barycentrics.
  alignas(32) float dir[3][kShadeLanes];
  alignas(32) float face[3][kShadeLanes];
  alignas(32) float unit_face[3][kShadeLanes];
  alignas(32) float vertex[3][3][kShadeLanes];
  alignas(32) float bu[kShadeLanes];
  alignas(32) float bv[kShadeLanes];
  alignas(32) int32_t smooth[kShadeLanes];  // -1: the mesh has vertex normals
  // Output of ShadeNormals: the unit normal facing the ray, world frame.
  alignas(32) float normal[3][kShadeLanes];

  // Texture coordinates: the triangle's uvs [vertex][u or v], the texture's
  // size and filter. Output of Texcoords: the texel indices (before
  // wrapping) and bilinear weights; for a nearest lane x0/y0 is the texel
  // and the rest is unused.
  alignas(32) float uv[3][2][kShadeLanes];
  alignas(32) double size[2][kShadeLanes];      // width, height
  alignas(32) int32_t nearest[kShadeLanes];     // -1: nearest filter
  alignas(32) int32_t x0[kShadeLanes], x1[kShadeLanes], y0[kShadeLanes], y1[kShadeLanes];
  alignas(32) float ax[kShadeLanes], ay[kShadeLanes];

  // Lighting: the albedo (linear RGB), filled by the caller; output of
  // Light: the sRGB bytes, in B, G, R order.
  alignas(32) float albedo[3][kShadeLanes];
  alignas(32) int32_t bgr[3][kShadeLanes];
};

// Directional lights and the sRGB encoder's tables, as the renderer holds them.
struct ShadingConstants {
  float ambient[3] = {0, 0, 0};
  int lights = 0;
  const float* to_light = nullptr;     // 3 per light: unit vector towards the light
  const float* light_color = nullptr;  // 3 per light
  const float* srgb_threshold = nullptr;     // 256: linear value at which byte k turns to k + 1 ([255] = +inf)
  const int32_t* srgb_bucket_byte = nullptr; // buckets + 1 entries
  float srgb_buckets = 0;
};

// A triangle's shading record, kRecordFloats floats in three blocks of
// eight: flags (int bits: kRecordSmooth where the mesh has vertex normals,
// kRecordNearest where its texture is nearest-filtered), the face normal
// (p1 - p0) x (p2 - p0), the three vertex normals, the unit face normal
// (meshes without vertex normals); then the three vertex uvs and the size of
// the texture the mesh samples (1 x 1 if none). Zeros where absent.
constexpr int kRecordFlags = 0, kRecordFace = 1, kRecordNormals = 4, kRecordUnitFace = 13, kRecordUv = 16,
              kRecordWidth = 22, kRecordHeight = 23, kRecordFloats = 24;
constexpr int32_t kRecordSmooth = 1, kRecordNearest = 2;

// Where the per-pixel copies of a hit go, per packet row (lanes 8k to
// 8k + 7 are 8 consecutive pixels); nullptr: not wanted.
struct BasicsOut {
  float* depth[2] = {nullptr, nullptr};      // t
  float* range[2] = {nullptr, nullptr};      // t |(x, y, 1)|
  float* point_cam[2] = {nullptr, nullptr};  // (t x, t y, t), 3 floats per pixel
  float* point[2] = {nullptr, nullptr};      // origin + t dir (world), 3 floats per pixel
};
// The buffers above from t, cam and dir; zeros where bit `lane` of `hits` is clear.
void BasicsAvx2(const PacketShading& p, const float origin[3], int hits, const BasicsOut& out);

// Fills the inputs of ShadeNormals (when `normals`: the first two blocks)
// and Texcoords (when `uvs`: all three) from each lane's record, with the
// hit's barycentrics where bit `lane` of `hits` is set (0 elsewhere).
void GatherAvx2(const float* const records[kShadeLanes], const float* u, const float* v, int hits, bool normals,
                bool uvs, PacketShading* p);

// normal = the renderer's per-hit normal (flat or interpolated), all lanes.
void ShadeNormalsAvx2(PacketShading* p);
// out[i] = R(0,i) n.x + (R(1,i) n.y + R(2,i) n.z): rotation^T * normal (Eigen's
// coefficient order), R row-major.
void RotateNormalsTransposedAvx2(const float rotation[9], const PacketShading& p, float out[3][kShadeLanes]);
// x0..y1, ax, ay from uv, barycentrics and texture size.
void TexcoordsAvx2(PacketShading* p);
// bgr from normal, albedo and the lights.
void LightAvx2(const ShadingConstants& c, PacketShading* p);

}  // namespace wheelsight::sim::internal
