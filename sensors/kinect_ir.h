// Formation of the Kinect's IR image from per-pixel geometry: the dot
// pattern where each surface point meets it, falloff, albedo, ambient IR,
// laser speckle, shot and read noise, 10-bit saturation.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "core/camera.h"
#include "sensors/kinect_pattern.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::sensors {

// What the IR camera sees, per pixel of its grid (rig = IR camera frame).
struct IrGeometry {
  cv::Mat point_in_rig;    // CV_32FC3 hit point; z <= 0: nothing hit
  cv::Mat normal_in_rig;   // CV_32FC3 unit normal facing the camera
  cv::Mat ir_albedo;       // CV_32F reflectance at 830 nm
  cv::Mat material_flags;  // CV_8U bit 0 specular, bit 1 transparent
  cv::Mat lit;             // CV_8U 1 = the projector sees the point (no shadow)

  // A plane n . X = offset_m (rig frame) filling the view, lit everywhere
  // (a plane casts no shadow on itself), uniform albedo. For tests/benches.
  static IrGeometry Plane(const core::PinholeCamera& camera, const Eigen::Vector3d& normal_in_rig,
                          double offset_m, float ir_albedo = 0.8f);
};

struct IrFormationOptions {
  // Brightest dot (DN, 10-bit) on a white Lambertian surface facing the
  // device at 1 m; scales as albedo cos(incidence) / r^2. Chosen so white
  // walls saturate the dots nearer than ~0.75 m, as the Kinect's over-exposure
  // near its minimum range (assumed; no published figure).
  double projector_peak_dn = 600.0;
  // Ambient IR radiance (DN for a white surface): ~2 indoors under
  // fluorescent light; sunlight through a window reaches the full scale and
  // washes the pattern out (Kinect fails outdoors: Khoshelham & Oude
  // Elberink 2012, Smisek et al. 2011). Swept as "ambient_ir".
  double ambient_ir = 2.0;
  // Laser speckle: multiplicative noise on the dot light, contrast = sigma/mean
  // after integration over a pixel (Gaussian approximation of partially
  // developed speckle). Fitted so the flat-wall raw-disparity spread matches
  // the real frames (~0.6 raw units, docs/sensors/kinect.md).
  double speckle_contrast = 0.28;
  // Read noise (DN) and conversion gain (electrons per DN) of the IR sensor,
  // from the Aptina/Micron MT9M001 data sheet (the Kinect's IR imager,
  // 10-bit): dynamic range 68.2 dB -> read noise = 1023 / 10^(68.2/20) =
  // 0.4 DN; maximum SNR 45 dB -> full well 10^(45/10) = 31.6 ke-, i.e. ~31
  // e-/DN. With the matcher's window texture test it sets how far the faint
  // pattern on a floor at grazing incidence is read (docs/sensors/kinect.md
  // "Floor range").
  double read_noise_dn = 0.4;
  double electrons_per_dn = 31.0;
  // 10-bit full scale.
  double saturation_dn = 1023.0;
  // Fraction of the dot light a specular (mirror-like) surface returns to the
  // camera: ~0, the pattern is reflected away (no reading).
  double specular_return = 0.0;

  void Validate(const std::string& where) const;
};
// Registers every member under its flat name (core/options.h) with the
// closed range of what Validate accepts (Validate still refuses an open end).
void RegisterOptions(IrFormationOptions* options, core::OptionRegistry* registry);

// The IR image (CV_16U, 10-bit DN). Noise is a pure function of (noise_key,
// pixel): deterministic whatever the thread count. `noise` false gives the
// noise-free expected image.
cv::Mat FormIrImage(const IrGeometry& geometry, const DotPattern& pattern, const core::PinholeCamera& ir_camera,
                    const Eigen::Vector3d& projector_in_rig, const IrFormationOptions& options, uint64_t noise_key,
                    bool noise = true);

}  // namespace wheelsight::sensors
