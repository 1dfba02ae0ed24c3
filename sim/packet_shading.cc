#include "sim/packet_shading.h"

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define WS_HAVE_AVX2_PATH 1
#endif

#include <stdexcept>

#include "sim/simd_avx2.h"

namespace wheelsight::sim::internal {

#ifdef WS_HAVE_AVX2_PATH
namespace {

#define WS_AVX2 __attribute__((target("avx2")))

WS_AVX2 inline __m256 Load(const float* p) { return _mm256_load_ps(p); }
WS_AVX2 inline __m256 Mask(const int32_t* p) { return _mm256_castsi256_ps(_mm256_load_si256(reinterpret_cast<const __m256i*>(p))); }
WS_AVX2 inline __m256 Select(__m256 mask, __m256 a, __m256 b) { return _mm256_blendv_ps(b, a, mask); }
WS_AVX2 inline __m256 Negate(__m256 x) { return _mm256_xor_ps(x, _mm256_set1_ps(-0.0f)); }
// Eigen's 3-term sum order for Vector3f (dot, squaredNorm): x + (y + z).
WS_AVX2 inline __m256 Dot3(__m256 ax, __m256 ay, __m256 az, __m256 bx, __m256 by, __m256 bz) {
  return _mm256_add_ps(_mm256_mul_ps(ax, bx), _mm256_add_ps(_mm256_mul_ps(ay, by), _mm256_mul_ps(az, bz)));
}
// All ones in lane j where bit l + j of `hits` is set.
WS_AVX2 inline __m256i HitMask8(int hits, int l) {
  const __m256i lane_bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
  return _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(hits >> l), lane_bit), lane_bit);
}

// out[k] lane j = in[j] lane k.
WS_AVX2 inline void Transpose8x8(const __m256 in[8], __m256 out[8]) {
  const __m256 t0 = _mm256_unpacklo_ps(in[0], in[1]), t1 = _mm256_unpackhi_ps(in[0], in[1]);
  const __m256 t2 = _mm256_unpacklo_ps(in[2], in[3]), t3 = _mm256_unpackhi_ps(in[2], in[3]);
  const __m256 t4 = _mm256_unpacklo_ps(in[4], in[5]), t5 = _mm256_unpackhi_ps(in[4], in[5]);
  const __m256 t6 = _mm256_unpacklo_ps(in[6], in[7]), t7 = _mm256_unpackhi_ps(in[6], in[7]);
  const __m256 s0 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0)), s1 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s2 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0)), s3 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s4 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(1, 0, 1, 0)), s5 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s6 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(1, 0, 1, 0)), s7 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(3, 2, 3, 2));
  out[0] = _mm256_permute2f128_ps(s0, s4, 0x20);
  out[1] = _mm256_permute2f128_ps(s1, s5, 0x20);
  out[2] = _mm256_permute2f128_ps(s2, s6, 0x20);
  out[3] = _mm256_permute2f128_ps(s3, s7, 0x20);
  out[4] = _mm256_permute2f128_ps(s0, s4, 0x31);
  out[5] = _mm256_permute2f128_ps(s1, s5, 0x31);
  out[6] = _mm256_permute2f128_ps(s2, s6, 0x31);
  out[7] = _mm256_permute2f128_ps(s3, s7, 0x31);
}
}  // namespace

// Scalar reference (raycaster.cc, shade_basics): depth = t, range = t * len,
// point_cam = (t x, t y, t), point = origin + t dir per coefficient; 0 for misses.
WS_AVX2 void BasicsAvx2(const PacketShading& p, const float origin[3], int hits, const BasicsOut& out) {
  for (int k = 0; k < 2; ++k) {
    const int l = 8 * k;
    const __m256 hit = _mm256_castsi256_ps(HitMask8(hits, l));
    const __m256 t = _mm256_and_ps(Load(p.t + l), hit);
    if (out.depth[k]) _mm256_storeu_ps(out.depth[k], t);
    if (out.range[k]) _mm256_storeu_ps(out.range[k], _mm256_and_ps(_mm256_mul_ps(t, Load(p.cam[2] + l)), hit));
    if (out.point_cam[k]) {
      StoreAos8(out.point_cam[k], _mm256_and_ps(_mm256_mul_ps(t, Load(p.cam[0] + l)), hit),
                _mm256_and_ps(_mm256_mul_ps(t, Load(p.cam[1] + l)), hit), t);
    }
    if (out.point[k]) {
      __m256 q[3];
      for (int a = 0; a < 3; ++a) {
        q[a] = _mm256_and_ps(_mm256_add_ps(_mm256_set1_ps(origin[a]), _mm256_mul_ps(t, Load(p.dir[a] + l))), hit);
      }
      StoreAos8(out.point[k], q[0], q[1], q[2]);
    }
  }
}

// Eight records are loaded as rows and transposed to lanes, block by block
// (a pure data move: the bits are the records' bits).
WS_AVX2 void GatherAvx2(const float* const records[kShadeLanes], const float* u, const float* v, int hits, bool normals,
                        bool uvs, PacketShading* p) {
  for (int l = 0; l < kShadeLanes; l += 8) {
    const __m256i hit = HitMask8(hits, l);
    _mm256_store_ps(p->bu + l, _mm256_and_ps(_mm256_loadu_ps(u + l), _mm256_castsi256_ps(hit)));
    _mm256_store_ps(p->bv + l, _mm256_and_ps(_mm256_loadu_ps(v + l), _mm256_castsi256_ps(hit)));
    const int blocks = uvs ? 3 : normals ? 2 : 0;
    __m256 field[kRecordFloats];
    for (int b = 0; b < blocks; ++b) {
      __m256 rows[8];
      for (int j = 0; j < 8; ++j) rows[j] = _mm256_loadu_ps(records[l + j] + 8 * b);
      Transpose8x8(rows, field + 8 * b);
    }
    if (blocks == 0) continue;
    const __m256i flags = _mm256_castps_si256(field[kRecordFlags]);
    if (normals) {
      const __m256i smooth = _mm256_set1_epi32(kRecordSmooth);
      _mm256_store_si256(reinterpret_cast<__m256i*>(p->smooth + l),
                         _mm256_cmpeq_epi32(_mm256_and_si256(flags, smooth), smooth));
      for (int a = 0; a < 3; ++a) {
        _mm256_store_ps(p->face[a] + l, field[kRecordFace + a]);
        _mm256_store_ps(p->unit_face[a] + l, field[kRecordUnitFace + a]);
        for (int k = 0; k < 3; ++k) _mm256_store_ps(p->vertex[k][a] + l, field[kRecordNormals + 3 * k + a]);
      }
    }
    if (uvs) {
      for (int k = 0; k < 3; ++k)
        for (int a = 0; a < 2; ++a) _mm256_store_ps(p->uv[k][a] + l, field[kRecordUv + 2 * k + a]);
      const __m256i nearest = _mm256_set1_epi32(kRecordNearest);
      _mm256_store_si256(reinterpret_cast<__m256i*>(p->nearest + l),
                         _mm256_cmpeq_epi32(_mm256_and_si256(flags, nearest), nearest));
      for (int h = 0; h < 8; h += 4) {  // sizes are integers: exact as floats and doubles
        const __m128 w = h == 0 ? _mm256_castps256_ps128(field[kRecordWidth]) : _mm256_extractf128_ps(field[kRecordWidth], 1);
        const __m128 ht = h == 0 ? _mm256_castps256_ps128(field[kRecordHeight]) : _mm256_extractf128_ps(field[kRecordHeight], 1);
        _mm256_store_pd(p->size[0] + l + h, _mm256_cvtps_pd(w));
        _mm256_store_pd(p->size[1] + l + h, _mm256_cvtps_pd(ht));
      }
    }
  }
}

// Scalar reference (raycaster.cc, shade_pixel):
//   flip = face . dir > 0
//   flat:   n = flip ? -unit_face : unit_face
//   smooth: g = flip ? -face : face; ns = ((1 - bu) - bv) n0 + bu n1 + bv n2 (summed left to right);
//           n = |ns|^2 > 0 ? (ns . g < 0 ? -ns : ns) : g; n /= sqrt(|n|^2) when |n|^2 > 0.
WS_AVX2 void ShadeNormalsAvx2(PacketShading* p) {
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  for (int l = 0; l < kShadeLanes; l += 8) {
    const __m256 dx = Load(p->dir[0] + l), dy = Load(p->dir[1] + l), dz = Load(p->dir[2] + l);
    const __m256 fx = Load(p->face[0] + l), fy = Load(p->face[1] + l), fz = Load(p->face[2] + l);
    const __m256 flip = _mm256_cmp_ps(Dot3(fx, fy, fz, dx, dy, dz), zero, _CMP_GT_OQ);
    // Flat.
    const __m256 ux = Load(p->unit_face[0] + l), uy = Load(p->unit_face[1] + l), uz = Load(p->unit_face[2] + l);
    const __m256 flat_x = Select(flip, Negate(ux), ux), flat_y = Select(flip, Negate(uy), uy),
                 flat_z = Select(flip, Negate(uz), uz);
    // Smooth.
    const __m256 gx = Select(flip, Negate(fx), fx), gy = Select(flip, Negate(fy), fy), gz = Select(flip, Negate(fz), fz);
    const __m256 bu = Load(p->bu + l), bv = Load(p->bv + l);
    const __m256 s0 = _mm256_sub_ps(_mm256_sub_ps(one, bu), bv);
    __m256 ns[3];
    for (int a = 0; a < 3; ++a) {
      ns[a] = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(s0, Load(p->vertex[0][a] + l)), _mm256_mul_ps(bu, Load(p->vertex[1][a] + l))),
                            _mm256_mul_ps(bv, Load(p->vertex[2][a] + l)));
    }
    const __m256 has_ns = _mm256_cmp_ps(Dot3(ns[0], ns[1], ns[2], ns[0], ns[1], ns[2]), zero, _CMP_GT_OQ);
    const __m256 against = _mm256_cmp_ps(Dot3(ns[0], ns[1], ns[2], gx, gy, gz), zero, _CMP_LT_OQ);
    __m256 m[3];
    const __m256 g[3] = {gx, gy, gz};
    for (int a = 0; a < 3; ++a) m[a] = Select(has_ns, Select(against, Negate(ns[a]), ns[a]), g[a]);
    const __m256 z = Dot3(m[0], m[1], m[2], m[0], m[1], m[2]);
    const __m256 positive = _mm256_cmp_ps(z, zero, _CMP_GT_OQ);
    // sqrt of a non-positive z is never used (the select keeps m there).
    const __m256 root = _mm256_sqrt_ps(_mm256_max_ps(z, zero));
    const __m256 smooth = Mask(p->smooth + l);
    const __m256 flat[3] = {flat_x, flat_y, flat_z};
    for (int a = 0; a < 3; ++a) {
      const __m256 unit = Select(positive, _mm256_div_ps(m[a], root), m[a]);
      _mm256_store_ps(p->normal[a] + l, Select(smooth, unit, flat[a]));
    }
  }
}

WS_AVX2 void RotateNormalsTransposedAvx2(const float rotation[9], const PacketShading& p, float out[3][kShadeLanes]) {
  for (int l = 0; l < kShadeLanes; l += 8) {
    const __m256 nx = Load(p.normal[0] + l), ny = Load(p.normal[1] + l), nz = Load(p.normal[2] + l);
    for (int i = 0; i < 3; ++i) {
      const __m256 r0 = _mm256_set1_ps(rotation[0 * 3 + i]), r1 = _mm256_set1_ps(rotation[1 * 3 + i]),
                   r2 = _mm256_set1_ps(rotation[2 * 3 + i]);
      _mm256_store_ps(out[i] + l, Dot3(r0, r1, r2, nx, ny, nz));
    }
  }
}

// Scalar reference (raycaster.cc, Albedo4 and SampleTexture):
//   uv = ((1 - bu) - bv) uv0 + bu uv1 + bv uv2 (left to right), in float;
//   x = double(uv.x) * width - 0.5 (y likewise);
//   nearest: x0 = int(floor(x + 0.5)); bilinear: x0 = int(floor(x)), x1 = int(floor(x) + 1), ax = float(x - floor(x)).
// floor is exact in both (the scalar FastFloor and roundpd toward -inf agree
// on every double, signed zeros aside, and x cannot be -0 here: x = a - 0.5).
WS_AVX2 void TexcoordsAvx2(PacketShading* p) {
  const __m256 one = _mm256_set1_ps(1.0f);
  const __m256d half = _mm256_set1_pd(0.5), oned = _mm256_set1_pd(1.0);
  for (int l = 0; l < kShadeLanes; l += 8) {
    const __m256 bu = Load(p->bu + l), bv = Load(p->bv + l);
    const __m256 s0 = _mm256_sub_ps(_mm256_sub_ps(one, bu), bv);
    __m256 uv[2];
    for (int a = 0; a < 2; ++a) {
      uv[a] = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(s0, Load(p->uv[0][a] + l)), _mm256_mul_ps(bu, Load(p->uv[1][a] + l))),
                            _mm256_mul_ps(bv, Load(p->uv[2][a] + l)));
    }
    for (int half_lane = 0; half_lane < 8; half_lane += 4) {
      const int k = l + half_lane;
      const __m128i nearest = _mm_load_si128(reinterpret_cast<const __m128i*>(p->nearest + k));
      for (int a = 0; a < 2; ++a) {
        const __m128 c = half_lane == 0 ? _mm256_castps256_ps128(uv[a]) : _mm256_extractf128_ps(uv[a], 1);
        const __m256d x = _mm256_sub_pd(_mm256_mul_pd(_mm256_cvtps_pd(c), _mm256_load_pd(p->size[a] + k)), half);
        const __m256d lo = _mm256_round_pd(x, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
        const __m256d hi = _mm256_add_pd(lo, oned);
        const __m256d nearest_x = _mm256_round_pd(_mm256_add_pd(x, half), _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
        const __m128i i0 = _mm_blendv_epi8(_mm256_cvttpd_epi32(lo), _mm256_cvttpd_epi32(nearest_x), nearest);
        const __m128i i1 = _mm256_cvttpd_epi32(hi);
        const __m128 w = _mm256_cvtpd_ps(_mm256_sub_pd(x, lo));
        int32_t* out0 = a == 0 ? p->x0 : p->y0;
        int32_t* out1 = a == 0 ? p->x1 : p->y1;
        float* weight = a == 0 ? p->ax : p->ay;
        _mm_store_si128(reinterpret_cast<__m128i*>(out0 + k), i0);
        _mm_store_si128(reinterpret_cast<__m128i*>(out1 + k), i1);
        _mm_store_ps(weight + k, w);
      }
    }
  }
}

// Scalar reference (raycaster.cc, shade_pixel):
//   light = ambient; per light: cosine = n . towards; if !(cosine <= 0) light += cosine * colour;
//   lit = albedo * light; byte = !(lit > 0) ? 0 : lit >= 1 ? 255 : b + (lit >= threshold[b]),
//   b = bucket_byte[int(lit * buckets)].
WS_AVX2 void LightAvx2(const ShadingConstants& c, PacketShading* p) {
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f), buckets = _mm256_set1_ps(c.srgb_buckets);
  for (int l = 0; l < kShadeLanes; l += 8) {
    const __m256 nx = Load(p->normal[0] + l), ny = Load(p->normal[1] + l), nz = Load(p->normal[2] + l);
    __m256 light[3] = {_mm256_set1_ps(c.ambient[0]), _mm256_set1_ps(c.ambient[1]), _mm256_set1_ps(c.ambient[2])};
    for (int i = 0; i < c.lights; ++i) {
      const float* t = c.to_light + 3 * i;
      const __m256 cosine = Dot3(nx, ny, nz, _mm256_set1_ps(t[0]), _mm256_set1_ps(t[1]), _mm256_set1_ps(t[2]));
      const __m256 lit_side = _mm256_cmp_ps(cosine, zero, _CMP_NLE_UQ);  // !(cosine <= 0)
      for (int a = 0; a < 3; ++a) {
        const __m256 added = _mm256_add_ps(light[a], _mm256_mul_ps(cosine, _mm256_set1_ps(c.light_color[3 * i + a])));
        light[a] = Select(lit_side, added, light[a]);
      }
    }
    for (int a = 0; a < 3; ++a) {
      const __m256 lit = _mm256_mul_ps(Load(p->albedo[a] + l), light[a]);
      const __m256 positive = _mm256_cmp_ps(lit, zero, _CMP_GT_OQ);
      const __m256 saturated = _mm256_cmp_ps(lit, one, _CMP_GE_OQ);
      const __m256 inside = _mm256_andnot_ps(saturated, positive);  // 0 < lit < 1
      const __m256i index = _mm256_and_si256(_mm256_cvttps_epi32(_mm256_mul_ps(lit, buckets)), _mm256_castps_si256(inside));
      const __m256i byte = _mm256_i32gather_epi32(c.srgb_bucket_byte, index, 4);
      const __m256 threshold = _mm256_i32gather_ps(c.srgb_threshold, byte, 4);
      const __m256i up = _mm256_castps_si256(_mm256_cmp_ps(lit, threshold, _CMP_GE_OQ));  // -1 where lit >= threshold
      __m256i value = _mm256_sub_epi32(byte, up);
      value = _mm256_and_si256(value, _mm256_castps_si256(inside));
      value = _mm256_or_si256(value, _mm256_and_si256(_mm256_castps_si256(saturated), _mm256_set1_epi32(255)));
      // B, G, R: channel 2 first.
      _mm256_store_si256(reinterpret_cast<__m256i*>(p->bgr[2 - a] + l), value);
    }
  }
}

#undef WS_AVX2
#else
void ShadeNormalsAvx2(PacketShading*) { throw std::logic_error("ShadeNormalsAvx2: no AVX2 path in this build"); }
void RotateNormalsTransposedAvx2(const float*, const PacketShading&, float (*)[kShadeLanes]) {
  throw std::logic_error("RotateNormalsTransposedAvx2: no AVX2 path in this build");
}
void TexcoordsAvx2(PacketShading*) { throw std::logic_error("TexcoordsAvx2: no AVX2 path in this build"); }
void BasicsAvx2(const PacketShading&, const float*, int, const BasicsOut&) {
  throw std::logic_error("BasicsAvx2: no AVX2 path in this build");
}
void GatherAvx2(const float* const*, const float*, const float*, int, bool, bool, PacketShading*) {
  throw std::logic_error("GatherAvx2: no AVX2 path in this build");
}
void LightAvx2(const ShadingConstants&, PacketShading*) { throw std::logic_error("LightAvx2: no AVX2 path in this build"); }
#endif

}  // namespace wheelsight::sim::internal
