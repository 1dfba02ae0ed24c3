// The Kinect v1 (PrimeSense PS1080) structured-light sensor model.
//
// Physical mode: a seeded pseudo-random dot pattern is projected from a
// projector 7.5 cm along +x of the IR camera; the IR image is formed per
// pixel from the ray-cast scene (projector shadows, 1/r^2 and incidence
// falloff, IR albedo, ambient IR, laser speckle, shot and read noise,
// saturation) and block-matched (ZNCC, 9x9, 64 px search) against the
// reference image of the pattern on a plane at a known distance, refined to
// 1/8 pixel and reported as the device's 11-bit raw disparity.
// Analytic mode: the true disparity plus the axial and lateral noise of
// Nguyen et al. 2012, 1/8-pixel quantisation, and the same shadows, range
// limits and material failures. See docs/sensors/kinect.md.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "sensors/kinect_block_matcher.h"
#include "sensors/kinect_ir.h"
#include "sensors/kinect_pattern.h"
#include "sensors/sensor.h"
#include "sensors/truth_view.h"

namespace wheelsight::sensors {

// Geometry and disparity constants of one device. Two devices with different
// calibrations coexist (no statics).
struct KinectCalibration {
  // IR camera: 640x480, f ~ 580 px (Konolige & Mihelich 2011, ROS
  // kinect_calibration "technical": f_IR = 580 px; 57.8 x 45 deg FOV, the
  // 57 x 43 deg of the data sheet). Principal point at the image centre.
  core::PinholeCamera ir_camera = {640, 480, 580.0, 580.0, 319.5, 239.5};
  // Projector centre along +x of the IR camera (m): 7.5 cm (Khoshelham &
  // Oude Elberink 2012; Konolige & Mihelich 2011: b ~ 7.5 cm).
  double baseline_m = 0.075;
  // RGB camera: 640x480, f ~ 525 px (ROS/OpenNI default, Konolige & Mihelich
  // 2011; Smisek et al. 2011 calibrate ~ 523 px).
  core::PinholeCamera rgb_camera = {640, 480, 525.0, 525.0, 319.5, 239.5};
  // RGB camera centre in the IR camera frame (m): between IR camera and
  // projector, ~2.5 cm from the IR camera (Smisek et al. 2011: 2.5 cm).
  double rgb_offset_x_m = 0.025;
  double rgb_offset_y_m = 0.0;
  double rgb_offset_z_m = 0.0;
  // Raw disparity at infinite depth, "doff" (raw units): the device reports
  // raw = doff - 8 d with d the disparity in pixels relative to infinity
  // (Konolige & Mihelich 2011: doff ~ 1090). So z = 8 f b / (doff - raw)
  // (inverse-linear, exact for triangulation); with f = 580, b = 0.075 the
  // slope is 1/348 m^-1 per raw unit vs the OpenKinect wiki's fit of another
  // device, 1/z = 3.3309495161 - 0.0030711016 raw (doff 1084.6, 8fb = 325.6).
  double raw_at_infinity = 1090.0;
  // Raw units per pixel of disparity: 1/8-pixel sub-pixel steps (Konolige &
  // Mihelich 2011; Khoshelham & Oude Elberink 2012).
  int raw_per_px = 8;
  // Distance of the factory reference plane the pattern is matched against
  // (m). Only shifts the search origin; any value gives the same depth.
  double reference_distance_m = 1.5;
  // Working range (m): no reading nearer or farther. Seed thesis chapter 5
  // (after [76]): useful range ~0.7 - 7 m; data sheet 1.2 - 3.5 m.
  double range_min_m = 0.7;
  double range_max_m = 7.0;
  // Invalid band at the right image edge (px): every libfreenect depth frame
  // has its last 8 columns at 2047 (measured on the realdata frames). The
  // other edges lose the half correlation window (see KinectOptions::window_px).
  int invalid_right_px = 8;

  core::Rigid3d DepthFromColor() const;
  Eigen::Vector3d ProjectorInRig() const { return Eigen::Vector3d(baseline_m, 0, 0); }
  // f * b in pixel-metres: disparity (px) = FocalBaseline() / z.
  double FocalBaseline() const { return ir_camera.fx * baseline_m; }
  // Raw 11-bit disparity (continuous) of a depth, and back. RawToDepthM
  // returns 0 for raw >= doff or the no-reading code.
  double DepthToRaw(double z_m) const;
  double RawToDepthM(double raw) const;
  void Validate(const std::string& where) const;
};
// Registers every member under its flat name (ir_fx, baseline_m, ...;
// core/options.h) with the closed range of what Validate accepts (Validate
// still refuses an open end and the cross-field rules).
void RegisterOptions(KinectCalibration* calibration, core::OptionRegistry* registry);

enum class KinectMode { kPhysical, kAnalytic };

// Wall-clock time of each stage of one Capture (ms), for `wheelsight bench
// sensor --json`. A stage the mode does not run stays 0.
struct KinectStageTimes {
  double render_ir_geometry_ms = 0;   // IR camera primary rays and per-pixel geometry
  double projector_shadows_ms = 0;    // visibility of each hit from the projector
  double ir_image_ms = 0;             // IR image formation (pattern, falloff, speckle/shot/read noise)
  double block_matching_ms = 0;       // ZNCC integer search and validity test
  double subpixel_ms = 0;             // shiftable-window choice and sub-pixel peak fit
  double disparity_to_depth_ms = 0;   // 11-bit coding, range test, region filter, depth
  double analytic_disparity_ms = 0;   // analytic mode: true disparity + Nguyen noise
  double rgb_render_ms = 0;           // RGB camera render
  double noise_ms = 0;                // RGB read/photon noise
  double registration_ms = 0;         // depth registered onto the RGB grid
  double total_ms = 0;                // the whole Capture
  nlohmann::json ToJson() const;      // keys as the fields above
};

struct KinectOptions {
  KinectMode mode = KinectMode::kPhysical;
  KinectCalibration calibration;
  DotPatternOptions pattern;
  IrFormationOptions ir;
  BlockMatchOptions matcher;

  // --- Analytic mode (Nguyen, Izadi & Lovell 2012, "Modeling Kinect sensor
  // noise for improved 3D reconstruction and tracking") ---
  // Axial sigma_z(z, theta) = a + b (z - c)^2 + d / sqrt(z) * theta^2 / (pi/2 - theta)^2 (m).
  double nguyen_axial_a_m = 0.0012;
  double nguyen_axial_b_per_m = 0.0019;
  double nguyen_axial_c_m = 0.4;
  double nguyen_axial_d_m = 0.0001;
  // Lateral sigma_L(theta) = e + g * theta / (pi/2 - theta) (px).
  double nguyen_lateral_e_px = 0.8;
  double nguyen_lateral_g_px = 0.035;
  // Multiplies both noise terms (1 = Nguyen's figures; 0 = noise-free, only
  // the 1/8-px quantisation remains).
  double analytic_noise_scale = 1.0;
  // Incidence angle beyond which the analytic mode gives no reading (deg);
  // Nguyen et al. measured up to ~70-80 deg before the data vanish.
  double analytic_max_incidence_deg = 80.0;
  // Analytic validity from the IR model's signal: the dot contrast must
  // exceed this many noise sigmas (same IR parameters as physical mode).
  double analytic_min_snr = 3.0;

  // Physical mode: connected regions of similar raw disparity (neighbours
  // within speckle_filter_raw_diff raw units) smaller than speckle_filter_px
  // pixels are removed, as the PS1080's output shows no isolated readings
  // (spurious correlation peaks). 0 disables.
  // 150 px: larger than the regions of chance peaks (52-127 px, ZNCC
  // 0.60-0.64) that a saturated white wall nearer than the search reaches
  // leaves (docs/sensors/kinect.md, "Parameters").
  int speckle_filter_px = 150;
  int speckle_filter_raw_diff = 8;

  // Render the RGB camera and registered depth (costs one more render).
  bool render_rgb = true;
  // RGB noise (8-bit sRGB DN): read noise and a photon term
  // sigma^2 = read^2 + value / rgb_electrons_per_dn (simplified, assumed).
  double rgb_read_noise_dn = 1.5;
  double rgb_electrons_per_dn = 8.0;

  void Validate(const std::string& where) const;
};
// Registers "mode" and every member of the options and their sub-structs
// (calibration, pattern, ir, matcher) under its flat name: the keys the
// sensor takes (`wheelsight options --sensor kinect_v1` lists them).
void RegisterOptions(KinectOptions* options, core::OptionRegistry* registry);

// Parses options from JSON (flat keys as registered above; strings as --set
// gives them): the defaults, every key through the option registry, then
// Validate. Unknown keys and bad values throw InputError naming the key
// ("<where> option 'key': ...").
KinectOptions ParseKinectOptions(const nlohmann::json& json, const std::string& where = "kinect_v1");
// Every registered option, name -> value (the registry's ToJson()).
nlohmann::json KinectOptionsToJson(const KinectOptions& options);

// The seed thesis' conversion (eq. 5.1, after the OpenKinect wiki):
// z = 0.1236 tan(raw / 2842.5 + 1.1863) m. An empirical fit for one device;
// provided for comparison, not used by the model (which uses the exact
// inverse-linear form of its own calibration, see KinectCalibration).
double SeedThesisRawToDepthM(double raw);
// The OpenKinect wiki's inverse-linear fit: z = 1 / (3.3309495161 - 0.0030711016 raw).
double OpenKinectRawToDepthM(double raw);

// The depth model of a Kinect v1 with this calibration (structured light,
// sigma_z = 1.425e-3 z^2, 30 Hz, no return = far), simulated or a real device.
core::DepthModel KinectV1DepthModel(const KinectCalibration& calibration, bool simulated);

class KinectV1Sensor : public Sensor, public TruthViewSensor {
 public:
  explicit KinectV1Sensor(const KinectOptions& options);
  std::string Name() const override { return "kinect_v1"; }
  core::PinholeCamera DepthCamera() const override { return options_.calibration.ir_camera; }
  double RangeMinM() const override { return options_.calibration.range_min_m; }
  double RangeMaxM() const override { return options_.calibration.range_max_m; }
  std::vector<core::StreamInfo> Streams() const override;
  nlohmann::json Parameters() const override;
  core::DepthModel DescribeDepth() const override;
  core::Frame Capture(const CaptureContext& context) const override;
  // Same frame, with the time of each stage in *times (may be null).
  core::Frame Capture(const CaptureContext& context, KinectStageTimes* times) const;
  // The same frame; in a scene without glass the IR render is the truth's
  // view too (the IR camera is the depth camera, skip_transparent then
  // changes nothing), rendered once with the truth's buffers added.
  bool CaptureWithTruthView(const CaptureContext& context, core::Frame* frame,
                            sim::RenderBuffers* view) const override;

  const KinectOptions& options() const { return options_; }
  const DotPattern& pattern() const { return *pattern_; }
  const ReferenceImage& reference() const { return *reference_; }

  // The stages below Capture, exposed for tests and validation: everything
  // from per-pixel geometry on (no ray-caster needed).
  struct RawResult {
    cv::Mat raw_disparity;  // CV_16U, 2047 = none
    cv::Mat depth_m;        // CV_32F, 0 = none
    cv::Mat ir;             // CV_16U 10-bit (physical mode; empty in analytic)
    cv::Mat peak_score;     // CV_32F ZNCC peak (physical mode)
  };
  RawResult FromGeometry(const IrGeometry& geometry, uint64_t seed, int64_t frame_index,
                         KinectStageTimes* times = nullptr) const;
  // Geometry of the IR camera's view from the ray-caster (shadow rays
  // included). With `truth_view`, the scene must have no glass: the render
  // then also holds the ground truth's buffers, into *truth_view.
  IrGeometry RenderGeometry(const sim::RayCaster& caster, const core::Rigid3d& world_from_rig,
                            KinectStageTimes* times = nullptr, sim::RenderBuffers* truth_view = nullptr) const;

 private:
  RawResult Physical(const IrGeometry& geometry, uint64_t seed, int64_t frame_index, KinectStageTimes* times) const;
  RawResult Analytic(const IrGeometry& geometry, uint64_t seed, int64_t frame_index, KinectStageTimes* times) const;
  core::Frame CaptureImpl(const CaptureContext& context, KinectStageTimes* times, sim::RenderBuffers* truth_view) const;
  // Registration of depth onto the RGB grid (forward mapping with a z-buffer, as OpenNI).
  cv::Mat RegisterDepth(const cv::Mat& depth_m) const;

  KinectOptions options_;
  std::shared_ptr<const DotPattern> pattern_;
  std::shared_ptr<const ReferenceImage> reference_;
  int search_min_shift_px_ = 0;  // integer shift range searched vs the reference
  std::vector<float> ir_ray_xy_;  // (x, y) of the IR camera's ray (x, y, 1) per pixel, row-major
  // Depth (m) of each 11-bit code, 0 where the code is no reading or out of
  // [range_min_m, range_max_m] (RawToDepthM plus the range test, as float).
  std::vector<float> depth_of_code_;
};

std::unique_ptr<Sensor> MakeKinectV1Sensor(const nlohmann::json& options);
// Every option with the values `options` give it (SensorOptionInfo).
std::vector<core::OptionInfo> KinectV1OptionInfo(const nlohmann::json& options);

}  // namespace wheelsight::sensors
