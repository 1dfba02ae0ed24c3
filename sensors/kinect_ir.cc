#include "sensors/kinect_ir.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/check.h"
#include "core/options.h"
#include "sensors/kinect_random.h"

namespace wheelsight::sensors {

void IrFormationOptions::Validate(const std::string& where) const {
  const auto bad = core::InputErrorAt::Option(where);
  auto finite_nonneg = [&](double v, const char* key) {
    if (!std::isfinite(v) || v < 0) bad(key, "must be a finite number >= 0");
  };
  finite_nonneg(projector_peak_dn, "projector_peak_dn");
  finite_nonneg(ambient_ir, "ambient_ir");
  finite_nonneg(speckle_contrast, "speckle_contrast");
  finite_nonneg(read_noise_dn, "read_noise_dn");
  if (!(electrons_per_dn > 0) || !std::isfinite(electrons_per_dn)) bad("electrons_per_dn", "must be > 0");
  if (!(saturation_dn >= 1 && saturation_dn <= 65535)) bad("saturation_dn", "must be in [1, 65535]");
  if (!(specular_return >= 0 && specular_return <= 1)) bad("specular_return", "must be in [0, 1]");
}

void RegisterOptions(IrFormationOptions* o, core::OptionRegistry* r) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  r->AddDouble("projector_peak_dn", &o->projector_peak_dn, 0.0, kInf, "DN",
               "Brightest dot (10-bit) on a white Lambertian surface facing the device at 1 m, scaling as albedo "
               "cos(incidence) / r^2 (assumed: white walls saturate the dots nearer than ~0.75 m)");
  r->AddDouble("ambient_ir", &o->ambient_ir, 0.0, kInf, "DN",
               "Ambient IR radiance for a white surface: ~2 indoors; sunlight reaches full scale and washes the pattern "
               "out (Khoshelham & Oude Elberink 2012, Smisek et al. 2011)");
  r->AddDouble("speckle_contrast", &o->speckle_contrast, 0.0, kInf, "",
               "Laser speckle, multiplicative on the dot light (sigma / mean), fitted to the real frames' flat-wall raw "
               "spread of ~0.6 raw units");
  r->AddDouble("read_noise_dn", &o->read_noise_dn, 0.0, kInf, "DN",
               "IR sensor read noise: 1023 / 10^(68.2/20) = 0.4 DN from the 68.2 dB dynamic range (MT9M001 data sheet)");
  r->AddDouble("electrons_per_dn", &o->electrons_per_dn, 0.0, kInf, "e-/DN",
               "IR sensor conversion gain (shot noise): full well 10^(45/10) = 31.6 ke- over 10 bits (MT9M001 data "
               "sheet, 45 dB max SNR); must be > 0");
  r->AddDouble("saturation_dn", &o->saturation_dn, 1.0, 65535.0, "DN", "Full scale of the IR image (10-bit: 1023)");
  r->AddDouble("specular_return", &o->specular_return, 0.0, 1.0, "",
               "Fraction of the dot light a specular surface returns to the camera (~0: the pattern is reflected away)");
}

IrGeometry IrGeometry::Plane(const core::PinholeCamera& camera, const Eigen::Vector3d& normal_in_rig, double offset_m,
                             float ir_albedo) {
  IrGeometry g;
  const int w = camera.width, h = camera.height;
  g.point_in_rig = cv::Mat::zeros(h, w, CV_32FC3);
  g.normal_in_rig = cv::Mat::zeros(h, w, CV_32FC3);
  g.ir_albedo = cv::Mat(h, w, CV_32F, cv::Scalar(ir_albedo));
  g.material_flags = cv::Mat::zeros(h, w, CV_8U);
  g.lit = cv::Mat(h, w, CV_8U, cv::Scalar(1));
  const Eigen::Vector3d n = normal_in_rig.normalized();
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const Eigen::Vector3d ray = camera.Unproject(u, v);
      const double denom = n.dot(ray);
      if (std::abs(denom) < 1e-9) continue;
      const double t = offset_m / denom;
      if (t <= 0) continue;
      const Eigen::Vector3d p = ray * t;
      const Eigen::Vector3d facing = denom > 0 ? -n : n;  // towards the camera
      g.point_in_rig.at<cv::Vec3f>(v, u) = cv::Vec3f(p.x(), p.y(), p.z());
      g.normal_in_rig.at<cv::Vec3f>(v, u) = cv::Vec3f(facing.x(), facing.y(), facing.z());
    }
  }
  return g;
}

namespace {
// Dot light (DN, before speckle) and ambient (DN) at one pixel.
inline void PixelLight(const cv::Vec3f& p, const cv::Vec3f& n, float albedo, uint8_t flags, bool lit,
                       const DotPattern& pattern, const core::PinholeCamera& cam, const Eigen::Vector3f& proj,
                       const IrFormationOptions& o, float* dot_dn, float* ambient_dn) {
  *dot_dn = 0.0f;
  *ambient_dn = 0.0f;
  if (!(p[2] > 0.0f)) return;
  *ambient_dn = static_cast<float>(o.ambient_ir) * albedo;
  if (!lit) return;
  const float qx = p[0] - proj.x(), qy = p[1] - proj.y(), qz = p[2] - proj.z();
  if (!(qz > 1e-4f)) return;
  const float r2 = qx * qx + qy * qy + qz * qz;
  const float cos_p = -(n[0] * qx + n[1] * qy + n[2] * qz) / std::sqrt(r2);
  if (!(cos_p > 0.0f)) return;
  const float u_p = static_cast<float>(cam.fx) * qx / qz + static_cast<float>(cam.cx);
  const float v_p = static_cast<float>(cam.fy) * qy / qz + static_cast<float>(cam.cy);
  float value = static_cast<float>(o.projector_peak_dn) * albedo * cos_p / r2 * pattern.Sample(u_p, v_p);
  if (flags & 1u) value *= static_cast<float>(o.specular_return);
  *dot_dn = value;
}
}  // namespace

cv::Mat FormIrImage(const IrGeometry& g, const DotPattern& pattern, const core::PinholeCamera& cam,
                    const Eigen::Vector3d& projector_in_rig, const IrFormationOptions& o, uint64_t noise_key,
                    bool noise) {
  const int w = g.point_in_rig.cols, h = g.point_in_rig.rows;
  WS_CHECK(w == cam.width && h == cam.height, "geometry " << w << "x" << h << " vs camera");
  cv::Mat ir(h, w, CV_16U);
  const Eigen::Vector3f proj = projector_in_rig.cast<float>();
  const float sat = static_cast<float>(o.saturation_dn);
  const float inv_e = static_cast<float>(1.0 / o.electrons_per_dn);
  const float speckle = static_cast<float>(o.speckle_contrast), read_noise = static_cast<float>(o.read_noise_dn);
  const NormalTable& normals = NormalTable::Get();
  tbb::parallel_for(tbb::blocked_range<int>(0, h, 16), [&](const tbb::blocked_range<int>& rows) {
    for (int v = rows.begin(); v < rows.end(); ++v) {
      const cv::Vec3f* P = g.point_in_rig.ptr<cv::Vec3f>(v);
      const cv::Vec3f* N = g.normal_in_rig.ptr<cv::Vec3f>(v);
      const float* A = g.ir_albedo.ptr<float>(v);
      const uint8_t* F = g.material_flags.ptr<uint8_t>(v);
      const uint8_t* L = g.lit.ptr<uint8_t>(v);
      uint16_t* out = ir.ptr<uint16_t>(v);
      for (int u = 0; u < w; ++u) {
        float dot, ambient;
        PixelLight(P[u], N[u], A[u], F[u], L[u] != 0, pattern, cam, proj, o, &dot, &ambient);
        float value;
        if (noise) {
          float z[4];
          normals.Four(noise_key, static_cast<uint64_t>(v) * w + u, z);
          const float speckled = dot * std::max(0.0f, 1.0f + speckle * z[0]);
          const float signal = speckled + ambient;
          value = signal + std::sqrt(signal * inv_e) * z[1] + read_noise * z[2];
        } else {
          value = dot + ambient;
        }
        value = std::min(sat, std::max(0.0f, value));
        out[u] = static_cast<uint16_t>(std::lround(value));
      }
    }
  });
  return ir;
}

}  // namespace wheelsight::sensors
