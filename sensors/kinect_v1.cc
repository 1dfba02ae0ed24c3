#include "sensors/kinect_v1.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <cmath>
#include <limits>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <emmintrin.h>

#include "core/check.h"
#include "core/options.h"
#include "sensors/kinect_analytic_cells.h"
#include "sensors/kinect_random.h"
#include "sensors/kinect_round.h"
#include "sensors/kinect_register_row.h"
#include "sim/ground_truth.h"
#include "sensors/kinect_rgb_noise.h"

namespace wheelsight::sensors {
namespace {

constexpr uint16_t kNoReading = 2047;
// Noise stream tags.
constexpr uint64_t kTagIr = 1, kTagAnalytic = 2, kTagRgb = 3;


// Adds the time since construction (or the last Lap) to *ms when ms is set.
class StageTimer {
 public:
  StageTimer() : t0_(std::chrono::steady_clock::now()) {}
  void Lap(double* ms) {
    const auto t1 = std::chrono::steady_clock::now();
    if (ms) *ms += std::chrono::duration<double, std::milli>(t1 - t0_).count();
    t0_ = t1;
  }

 private:
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace

nlohmann::json KinectStageTimes::ToJson() const {
  return {{"render_ir_geometry", render_ir_geometry_ms}, {"projector_shadows", projector_shadows_ms},
          {"ir_image", ir_image_ms},                     {"block_matching", block_matching_ms},
          {"subpixel", subpixel_ms},                     {"disparity_to_depth", disparity_to_depth_ms},
          {"analytic_disparity", analytic_disparity_ms}, {"rgb_render", rgb_render_ms},
          {"noise", noise_ms},                           {"registration", registration_ms},
          {"total", total_ms}};
}

// ------------------------------------------------------------ calibration
core::Rigid3d KinectCalibration::DepthFromColor() const {
  core::Rigid3d t = core::Rigid3d::Identity();
  t.translation() = Eigen::Vector3d(rgb_offset_x_m, rgb_offset_y_m, rgb_offset_z_m);
  return t;
}

double KinectCalibration::DepthToRaw(double z_m) const {
  return raw_at_infinity - raw_per_px * FocalBaseline() / z_m;
}

double KinectCalibration::RawToDepthM(double raw) const {
  if (raw >= kNoReading || raw >= raw_at_infinity) return 0.0;
  return raw_per_px * FocalBaseline() / (raw_at_infinity - raw);
}

void KinectCalibration::Validate(const std::string& where) const {
  ir_camera.Validate(where + ": ir camera");
  rgb_camera.Validate(where + ": rgb camera");
  const auto bad = core::InputErrorAt::Option(where);
  if (!(baseline_m > 0.001 && baseline_m < 1.0)) bad("baseline_m", "must be in (0.001, 1) m");
  if (!std::isfinite(rgb_offset_x_m) || !std::isfinite(rgb_offset_y_m) || !std::isfinite(rgb_offset_z_m) ||
      std::abs(rgb_offset_x_m) > 1 || std::abs(rgb_offset_y_m) > 1 || std::abs(rgb_offset_z_m) > 1) {
    bad("rgb_offset_x_m", "offsets must be finite and within 1 m");
  }
  if (!(raw_at_infinity > 100 && raw_at_infinity < 2047)) bad("raw_at_infinity", "must be in (100, 2047)");
  if (raw_per_px < 1 || raw_per_px > 64) bad("raw_per_px", "must be in [1, 64]");
  if (!(reference_distance_m > 0.1 && reference_distance_m < 100)) bad("reference_distance_m", "must be in (0.1, 100) m");
  if (!(range_min_m > 0.05)) bad("range_min_m", "must be > 0.05 m");
  if (!(range_max_m > range_min_m) || !std::isfinite(range_max_m)) bad("range_max_m", "must be finite and > range_min_m");
  if (DepthToRaw(range_min_m) < 0) bad("range_min_m", "too near: its raw disparity would be negative");
  if (invalid_right_px < 0 || invalid_right_px > ir_camera.width / 2) bad("invalid_right_px", "must be in [0, width/2]");
}

void KinectOptions::Validate(const std::string& where) const {
  calibration.Validate(where);
  pattern.Validate(where);
  ir.Validate(where);
  matcher.Validate(where);
  const auto bad = core::InputErrorAt::Option(where);
  for (double v : {nguyen_axial_a_m, nguyen_axial_b_per_m, nguyen_axial_c_m, nguyen_axial_d_m, nguyen_lateral_e_px,
                   nguyen_lateral_g_px}) {
    if (!std::isfinite(v) || v < 0) bad("nguyen_*", "noise coefficients must be finite and >= 0");
  }
  if (!(analytic_noise_scale >= 0 && analytic_noise_scale <= 100)) bad("analytic_noise_scale", "must be in [0, 100]");
  if (!(analytic_max_incidence_deg > 0 && analytic_max_incidence_deg < 90)) bad("analytic_max_incidence_deg", "must be in (0, 90)");
  if (!(analytic_min_snr >= 0) || !std::isfinite(analytic_min_snr)) bad("analytic_min_snr", "must be >= 0");
  if (speckle_filter_px < 0 || speckle_filter_px > 100000) bad("speckle_filter_px", "must be in [0, 100000]");
  if (speckle_filter_raw_diff < 0 || speckle_filter_raw_diff > 2047) bad("speckle_filter_raw_diff", "must be in [0, 2047]");
  if (!(rgb_read_noise_dn >= 0) || !std::isfinite(rgb_read_noise_dn)) bad("rgb_read_noise_dn", "must be >= 0");
  if (!(rgb_electrons_per_dn > 0) || !std::isfinite(rgb_electrons_per_dn)) bad("rgb_electrons_per_dn", "must be > 0");
}

void RegisterOptions(KinectCalibration* c, core::OptionRegistry* r) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Image sizes: core::PinholeCamera::Validate's 1..16384.
  r->AddInt("ir_width", &c->ir_camera.width, 1, 16384, "px", "IR camera image width (640x480 PS1080 depth)");
  r->AddInt("ir_height", &c->ir_camera.height, 1, 16384, "px", "IR camera image height");
  r->AddDouble("ir_fx", &c->ir_camera.fx, 0.0, kInf, "px",
               "IR camera focal length x, ~580 px (Konolige & Mihelich 2011; ROS kinect_calibration \"technical\"); "
               "must be > 0");
  r->AddDouble("ir_fy", &c->ir_camera.fy, 0.0, kInf, "px", "IR camera focal length y (as ir_fx); must be > 0");
  r->AddDouble("ir_cx", &c->ir_camera.cx, -kInf, kInf, "px", "IR camera principal point x (the image centre)");
  r->AddDouble("ir_cy", &c->ir_camera.cy, -kInf, kInf, "px", "IR camera principal point y (the image centre)");
  r->AddDouble("baseline_m", &c->baseline_m, 0.001, 1.0, "m",
               "Projector centre along +x of the IR camera: 7.5 cm (Khoshelham & Oude Elberink 2012; Konolige & "
               "Mihelich 2011); ends excluded");
  r->AddInt("rgb_width", &c->rgb_camera.width, 1, 16384, "px", "RGB camera image width");
  r->AddInt("rgb_height", &c->rgb_camera.height, 1, 16384, "px", "RGB camera image height");
  r->AddDouble("rgb_fx", &c->rgb_camera.fx, 0.0, kInf, "px",
               "RGB camera focal length x, ~525 px (ROS/OpenNI default, Konolige & Mihelich 2011; Smisek et al. 2011: "
               "~523 px); must be > 0");
  r->AddDouble("rgb_fy", &c->rgb_camera.fy, 0.0, kInf, "px", "RGB camera focal length y (as rgb_fx); must be > 0");
  r->AddDouble("rgb_cx", &c->rgb_camera.cx, -kInf, kInf, "px", "RGB camera principal point x (the image centre)");
  r->AddDouble("rgb_cy", &c->rgb_camera.cy, -kInf, kInf, "px", "RGB camera principal point y (the image centre)");
  r->AddDouble("rgb_offset_x_m", &c->rgb_offset_x_m, -1.0, 1.0, "m",
               "RGB camera centre in the IR camera frame, x: ~2.5 cm towards the projector (Smisek et al. 2011)");
  r->AddDouble("rgb_offset_y_m", &c->rgb_offset_y_m, -1.0, 1.0, "m", "RGB camera centre in the IR camera frame, y");
  r->AddDouble("rgb_offset_z_m", &c->rgb_offset_z_m, -1.0, 1.0, "m", "RGB camera centre in the IR camera frame, z");
  r->AddDouble("raw_at_infinity", &c->raw_at_infinity, 100.0, 2047.0, "raw",
               "Raw disparity at infinite depth (doff): z = raw_per_px f b / (doff - raw), doff ~ 1090 (Konolige & "
               "Mihelich 2011); ends excluded");
  r->AddInt("raw_per_px", &c->raw_per_px, 1, 64, "raw/px",
            "Raw units per pixel of disparity: 1/8-px steps (Konolige & Mihelich 2011; Khoshelham & Oude Elberink "
            "2012)");
  r->AddDouble("reference_distance_m", &c->reference_distance_m, 0.1, 100.0, "m",
               "Distance of the factory reference plane the pattern is matched against; only shifts the search origin; "
               "ends excluded");
  r->AddDouble("range_min_m", &c->range_min_m, 0.05, kInf, "m",
               "Working range, near end (no reading nearer): ~0.7 m (seed thesis ch. 5 after [76]; data sheet 1.2 m); "
               "must be > 0.05");
  r->AddDouble("range_max_m", &c->range_max_m, 0.05, kInf, "m",
               "Working range, far end (no reading farther): ~7 m (seed thesis ch. 5 after [76]; data sheet 3.5 m); "
               "must be > range_min_m");
  r->AddInt("invalid_right_px", &c->invalid_right_px, 0, 16384 / 2, "px",
            "No-reading band at the right image edge: every libfreenect depth frame has its last 8 columns at 2047 "
            "(realdata frames); at most ir_width / 2");
}

void RegisterOptions(KinectOptions* o, core::OptionRegistry* r) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  r->AddEnum<KinectMode>("mode", &o->mode, {{"physical", KinectMode::kPhysical}, {"analytic", KinectMode::kAnalytic}},
                         "physical: IR image formation and block matching; analytic: true disparity plus the noise of "
                         "Nguyen et al. 2012");
  RegisterOptions(&o->calibration, r);
  RegisterOptions(&o->pattern, r);
  RegisterOptions(&o->ir, r);
  RegisterOptions(&o->matcher, r);
  // Validate: finite and >= 0.
  r->AddDouble("nguyen_axial_a_m", &o->nguyen_axial_a_m, 0.0, kInf, "m",
               "Analytic axial noise sigma_z = a + b (z - c)^2 + d / sqrt(z) theta^2 / (pi/2 - theta)^2: a (Nguyen, "
               "Izadi & Lovell 2012)");
  r->AddDouble("nguyen_axial_b_per_m", &o->nguyen_axial_b_per_m, 0.0, kInf, "1/m",
               "Analytic axial noise: b (Nguyen et al. 2012)");
  r->AddDouble("nguyen_axial_c_m", &o->nguyen_axial_c_m, 0.0, kInf, "m", "Analytic axial noise: c (Nguyen et al. 2012)");
  r->AddDouble("nguyen_axial_d_m", &o->nguyen_axial_d_m, 0.0, kInf, "m", "Analytic axial noise: d (Nguyen et al. 2012)");
  r->AddDouble("nguyen_lateral_e_px", &o->nguyen_lateral_e_px, 0.0, kInf, "px",
               "Analytic lateral noise sigma_L = e + g theta / (pi/2 - theta): e (Nguyen et al. 2012)");
  r->AddDouble("nguyen_lateral_g_px", &o->nguyen_lateral_g_px, 0.0, kInf, "px",
               "Analytic lateral noise: g (Nguyen et al. 2012)");
  r->AddDouble("analytic_noise_scale", &o->analytic_noise_scale, 0.0, 100.0, "",
               "Analytic mode: multiplies both noise terms (1 = Nguyen's figures; 0 = only the 1/8-px quantisation)");
  r->AddDouble("analytic_max_incidence_deg", &o->analytic_max_incidence_deg, 0.0, 90.0, "deg",
               "Analytic mode: no reading beyond this incidence angle (Nguyen et al. 2012 measured up to ~70-80 deg); "
               "ends excluded");
  r->AddDouble("analytic_min_snr", &o->analytic_min_snr, 0.0, kInf, "",
               "Analytic mode: a reading needs the expected dot contrast to exceed this many noise sigmas (the IR "
               "parameters of physical mode)");
  r->AddInt("speckle_filter_px", &o->speckle_filter_px, 0, 100000, "px",
            "Physical mode: regions of similar raw disparity smaller than this are removed as spurious peaks (150: "
            "none left on near saturated walls, 50 left some); 0 = off");
  r->AddInt("speckle_filter_raw_diff", &o->speckle_filter_raw_diff, 0, 2047, "raw",
            "Physical mode: neighbours within this many raw units belong to one region of the speckle filter");
  r->AddBool("render_rgb", &o->render_rgb, "Render the RGB camera and the registered depth (one more render)");
  r->AddDouble("rgb_read_noise_dn", &o->rgb_read_noise_dn, 0.0, kInf, "DN",
               "RGB read noise (8-bit): sigma^2 = read^2 + value / rgb_electrons_per_dn (assumed)");
  r->AddDouble("rgb_electrons_per_dn", &o->rgb_electrons_per_dn, 0.0, kInf, "e-/DN",
               "RGB photon noise: sigma^2 = read^2 + value / rgb_electrons_per_dn (assumed); must be > 0");
}

KinectOptions ParseKinectOptions(const nlohmann::json& json, const std::string& where) {
  if (!json.is_null() && !json.is_object()) core::ThrowInputError(where, "options must be a JSON object");
  KinectOptions o;
  core::OptionRegistry registry(where + " option");
  registry.set_unknown_hint(" (known: see docs/sensors/kinect.md)");
  RegisterOptions(&o, &registry);
  registry.Apply(json);
  o.Validate(where);
  return o;
}

nlohmann::json KinectOptionsToJson(const KinectOptions& options) {
  KinectOptions copy = options;  // the registry binds to members it may write
  core::OptionRegistry registry;
  RegisterOptions(&copy, &registry);
  return registry.ToJson();
}

// The options `wheelsight options --sensor kinect_v1` lists: ParseKinectOptions
// of `json`, registered again to be listed (sensor.cc's table holds this).
std::vector<core::OptionInfo> KinectV1OptionInfo(const nlohmann::json& json) {
  KinectOptions o = ParseKinectOptions(json, "kinect_v1");
  core::OptionRegistry registry("kinect_v1 option");
  RegisterOptions(&o, &registry);
  return registry.List();
}

core::DepthModel KinectV1DepthModel(const KinectCalibration& cal, bool simulated) {
  core::DepthModel m;
  m.modality = core::DepthModality::kStructuredLight;
  m.simulated = simulated;
  m.baseline_m = cal.baseline_m;
  m.focal_px = cal.ir_camera.fx;
  // The measured law (Khoshelham & Oude Elberink 2012) that the simulated
  // matcher reproduces (docs/sensors/kinect.md); sigma_d is its disparity form.
  m.noise_law = core::DepthNoiseLaw::kQuadratic;
  m.noise_per_m = core::kKinectV1DepthNoisePerM;
  m.disparity_sigma_px = core::kKinectV1DepthNoisePerM * cal.FocalBaseline();
  m.subpixel_step_px = 1.0 / cal.raw_per_px;  // one raw code
  m.range_min_m = cal.range_min_m;
  m.range_max_m = cal.range_max_m;
  m.frame_rate_hz = 30.0;
  // An active sensor: no reading = nothing within range, or a surface that
  // returns too little of the pattern (dark, specular, grazing).
  m.no_return = core::NoReturnMeaning::kFar;
  return m;
}

core::DepthModel KinectV1Sensor::DescribeDepth() const { return KinectV1DepthModel(options_.calibration, true); }

double SeedThesisRawToDepthM(double raw) {
  if (raw >= kNoReading) return 0.0;
  return 0.1236 * std::tan(raw / 2842.5 + 1.1863);
}

double OpenKinectRawToDepthM(double raw) {
  const double inv = 3.3309495161 - 0.0030711016 * raw;
  return raw >= kNoReading || inv <= 0 ? 0.0 : 1.0 / inv;
}

// ----------------------------------------------------------------- sensor
KinectV1Sensor::KinectV1Sensor(const KinectOptions& options) : options_(options) {
  options_.Validate("kinect_v1");
  const KinectCalibration& cal = options_.calibration;
  const int w = cal.ir_camera.width, h = cal.ir_camera.height, r = options_.matcher.window_px / 2;
  // The search window: shifts relative to the reference plane, from 2 px
  // below the disparity of range_max_m; it must reach 1 px past the
  // disparity of range_min_m (a peak on the search boundary is refused).
  const double fb = cal.FocalBaseline();
  const double d0 = fb / cal.reference_distance_m;
  search_min_shift_px_ = static_cast<int>(std::floor(fb / cal.range_max_m - d0)) - 2;
  const int max_shift = search_min_shift_px_ + options_.matcher.search_range_px - 1;
  if (max_shift < static_cast<int>(std::ceil(fb / cal.range_min_m - d0)) + 1) {
    core::ThrowInputError("kinect_v1", "range_min_m: " + std::to_string(cal.range_min_m) + " m to range_max_m " +
                                           std::to_string(cal.range_max_m) + " m needs more than search_range_px = " +
                                           std::to_string(options_.matcher.search_range_px) + " px of disparity");
  }
  pattern_ = std::make_shared<DotPattern>(w, h, options_.pattern);
  ir_ray_xy_.resize(static_cast<size_t>(w) * h * 2);
  tbb::parallel_for(0, h, [&](int v) {
    for (int u = 0; u < w; ++u) {
      const Eigen::Vector3d ray = cal.ir_camera.Unproject(u, v);
      ir_ray_xy_[(static_cast<size_t>(v) * w + u) * 2] = static_cast<float>(ray.x());
      ir_ray_xy_[(static_cast<size_t>(v) * w + u) * 2 + 1] = static_cast<float>(ray.y());
    }
  });
  depth_of_code_.assign(kNoReading + 1, 0.0f);
  for (int code = 0; code < kNoReading; ++code) {
    const double z = cal.RawToDepthM(code);
    if (z >= cal.range_min_m && z <= cal.range_max_m) depth_of_code_[code] = static_cast<float>(z);
  }
  const int x_begin = -max_shift - r - 1, x_end = w - search_min_shift_px_ + r + 1;
  cv::Mat ref = pattern_->RenderPlane(h, d0, x_begin, x_end, 700.0);
  reference_ = std::make_shared<ReferenceImage>(ref, x_begin, options_.matcher.window_px);
}

std::vector<core::StreamInfo> KinectV1Sensor::Streams() const {
  const KinectCalibration& cal = options_.calibration;
  std::vector<core::StreamInfo> streams = {{"depth", cal.ir_camera, core::Rigid3d::Identity()},
                                           {"raw", cal.ir_camera, core::Rigid3d::Identity()}};
  if (options_.mode == KinectMode::kPhysical) streams.push_back({"ir", cal.ir_camera, core::Rigid3d::Identity()});
  if (options_.render_rgb) {
    streams.push_back({"rgb", cal.rgb_camera, cal.DepthFromColor()});
    streams.push_back({"depth_registered", cal.rgb_camera, cal.DepthFromColor()});
  }
  return streams;
}

nlohmann::json KinectV1Sensor::Parameters() const {
  nlohmann::json j = KinectOptionsToJson(options_);
  j["search_min_shift_px"] = search_min_shift_px_;
  j["depth_formula"] = "z = raw_per_px * ir_fx * baseline_m / (raw_at_infinity - raw)";
  return j;
}

IrGeometry KinectV1Sensor::RenderGeometry(const sim::RayCaster& caster, const core::Rigid3d& world_from_rig,
                                          KinectStageTimes* times, sim::RenderBuffers* truth_view) const {
  StageTimer timer;
  const KinectCalibration& cal = options_.calibration;
  sim::RenderOptions ro;
  ro.skip_transparent = true;  // IR light passes through glass: the reading is of what lies behind it
  ro.compute_color = false;
  // Only what the IR model reads, in the rig (= IR camera) frame; the
  // projector shadows are tested in the same pass, one rtcOccluded16 packet
  // from the projector centre per primary packet (segments to the hits,
  // glass skipped), so their time is part of render_ir_geometry.
  ro.buffers = sim::kBufferPointInCamera | sim::kBufferNormalInCamera | sim::kBufferIrAlbedo |
               sim::kBufferMaterialFlags | sim::kBufferVisible;
  ro.visibility_origin_in_world = (world_from_rig * cal.ProjectorInRig()).cast<float>();
  sim::RenderBuffers b;
  if (truth_view) {
    WS_CHECK(!caster.HasTransparentGeometry(), "the Kinect's IR render is not the truth's view in a scene with glass");
    ro.skip_transparent = false;  // no glass: the same hits
    ro.buffers |= sim::kGroundTruthBuffers;
    WS_CHECK(sim::RenderServesGroundTruth(ro), "the Kinect's IR render options do not serve the ground truth");
    caster.Render(cal.ir_camera, world_from_rig, ro, truth_view);
    b = *truth_view;  // shares the memory
  } else {
    caster.Render(cal.ir_camera, world_from_rig, ro, &b);
  }
  IrGeometry g;
  g.point_in_rig = b.point_in_camera;
  g.normal_in_rig = b.normal_in_camera;
  g.ir_albedo = b.ir_albedo;
  g.material_flags = b.material_flags;
  g.lit = b.visible;
  timer.Lap(times ? &times->render_ir_geometry_ms : nullptr);
  return g;
}

KinectV1Sensor::RawResult KinectV1Sensor::FromGeometry(const IrGeometry& geometry, uint64_t seed, int64_t frame_index,
                                                       KinectStageTimes* times) const {
  return options_.mode == KinectMode::kPhysical ? Physical(geometry, seed, frame_index, times)
                                                : Analytic(geometry, seed, frame_index, times);
}

KinectV1Sensor::RawResult KinectV1Sensor::Physical(const IrGeometry& geometry, uint64_t seed, int64_t frame_index,
                                                   KinectStageTimes* times) const {
  StageTimer timer;
  const KinectCalibration& cal = options_.calibration;
  RawResult out;
  out.ir = FormIrImage(geometry, *pattern_, cal.ir_camera, cal.ProjectorInRig(), options_.ir,
                       StreamKey(seed, frame_index, kTagIr));
  timer.Lap(times ? &times->ir_image_ms : nullptr);
  BlockMatchTiming match_timing;
  const BlockMatchResult match = MatchBlocks(out.ir, *reference_, search_min_shift_px_, options_.matcher, &match_timing);
  if (times) {
    times->block_matching_ms += match_timing.search_ms;
    times->subpixel_ms += match_timing.subpixel_ms;
  }
  timer.Lap(nullptr);
  out.peak_score = match.peak_zncc;
  const int w = out.ir.cols, h = out.ir.rows;
  out.raw_disparity = cv::Mat(h, w, CV_16U, cv::Scalar(kNoReading));
  out.depth_m = cv::Mat::zeros(h, w, CV_32F);
  const double d0 = cal.FocalBaseline() / cal.reference_distance_m;
  const int x_end = w - cal.invalid_right_px;
  tbb::parallel_for(0, h, [&](int v) {
    const float* shift = match.shift_px.ptr<float>(v);
    uint16_t* raw = out.raw_disparity.ptr<uint16_t>(v);
    for (int u = 0; u < x_end; ++u) {
      if (std::isnan(shift[u])) continue;
      const double code = std::round(cal.raw_at_infinity - cal.raw_per_px * (shift[u] + d0));
      if (code < 0 || code >= kNoReading) continue;
      const double z = cal.RawToDepthM(code);
      if (!(z >= cal.range_min_m && z <= cal.range_max_m)) continue;
      raw[u] = static_cast<uint16_t>(code);
    }
  });
  // Region filter: isolated matches (small connected regions of similar
  // disparity) are spurious peaks; the device's depth maps show none.
  if (options_.speckle_filter_px > 0) {
    cv::Mat raw16s;
    out.raw_disparity.convertTo(raw16s, CV_16S);
    cv::filterSpeckles(raw16s, kNoReading, options_.speckle_filter_px, options_.speckle_filter_raw_diff);
    raw16s.convertTo(out.raw_disparity, CV_16U);
  }
  tbb::parallel_for(0, h, [&](int v) {
    const uint16_t* raw = out.raw_disparity.ptr<uint16_t>(v);
    float* depth = out.depth_m.ptr<float>(v);
    for (int u = 0; u < w; ++u) {
      if (raw[u] != kNoReading) depth[u] = static_cast<float>(cal.RawToDepthM(raw[u]));
    }
  });
  timer.Lap(times ? &times->disparity_to_depth_ms : nullptr);
  return out;
}

KinectV1Sensor::RawResult KinectV1Sensor::Analytic(const IrGeometry& g, uint64_t seed, int64_t frame_index,
                                                   KinectStageTimes* times) const {
  StageTimer timer;
  const KinectCalibration& cal = options_.calibration;
  const KinectOptions& o = options_;
  const int w = g.point_in_rig.cols, h = g.point_in_rig.rows;
  const int r = o.matcher.window_px / 2;
  RawResult out;
  out.raw_disparity = cv::Mat(h, w, CV_16U, cv::Scalar(kNoReading));
  out.depth_m = cv::Mat::zeros(h, w, CV_32F);
  const uint64_t key = StreamKey(seed, frame_index, kTagAnalytic);
  const NormalTable& normals = NormalTable::Get();
  // Everything per pixel in float (the noise is a statistical model; the
  // 11-bit code is an integer and its depth comes from depth_of_code_).
  const int x_end = w - std::max(r, cal.invalid_right_px);
  // Pass 1, per pixel: the reading that would be taken from it, as
  // (true raw disparity, axial sigma to add in raw units, lateral sigma of a
  // reading at this pixel in px); sigma_add < 0 where no reading is possible
  // (nothing hit, shadow, specular, beyond analytic_max_incidence_deg,
  // ambient saturating, dot contrast below analytic_min_snr noise sigmas).
  const AnalyticCellParams params = AnalyticCellParams::From(o, pattern_->mean_brightness());
  const AnalyticSimd simd = CpuHasAvx2() ? AnalyticSimd::kAvx2 : AnalyticSimd::kSse2;
  cv::Mat cells(h, w, CV_32FC3);
  // (kinect_analytic_cells.h: scalar, SSE2 and AVX2 paths give the same bits.)
  tbb::parallel_for(tbb::blocked_range<int>(0, h, 8), [&](const tbb::blocked_range<int>& rows) {
    for (int v = rows.begin(); v < rows.end(); ++v) {
      AnalyticCellsRow(params, g.point_in_rig.ptr<cv::Vec3f>(v), g.normal_in_rig.ptr<cv::Vec3f>(v),
                       g.ir_albedo.ptr<float>(v), g.material_flags.ptr<uint8_t>(v), g.lit.ptr<uint8_t>(v), w,
                       cells.ptr<cv::Vec3f>(v), simd);
    }
  });
  const AnalyticSimd noise_simd = CpuHasAvx2() ? AnalyticSimd::kAvx2 : AnalyticSimd::kScalar;
  // Pass 2 (AnalyticNoiseRow): lateral noise (the reading comes from a pixel displaced by
  // sigma_L, nearest neighbour, so edges fray), then the axial noise of that
  // pixel, rounded to the 11-bit code (1/8 px).
  tbb::parallel_for(tbb::blocked_range<int>(r, h - r, 8), [&](const tbb::blocked_range<int>& rows) {
    for (int v = rows.begin(); v < rows.end(); ++v) {
      uint16_t* raw = out.raw_disparity.ptr<uint16_t>(v);
      float* depth = out.depth_m.ptr<float>(v);
      AnalyticNoiseRow(cells, v, r, x_end, key, normals, depth_of_code_.data(), raw, depth, noise_simd);
    }
  });
  timer.Lap(times ? &times->analytic_disparity_ms : nullptr);
  return out;
}

cv::Mat KinectV1Sensor::RegisterDepth(const cv::Mat& depth_m) const {
  const KinectCalibration& cal = options_.calibration;
  const core::PinholeCamera& ir = cal.ir_camera;
  const core::PinholeCamera& rgb = cal.rgb_camera;
  WS_CHECK(depth_m.rows == ir.height && depth_m.cols == ir.width && depth_m.type() == CV_32F, "RegisterDepth input");
  const core::Rigid3d color_from_depth = cal.DepthFromColor().inverse();
  const Eigen::Matrix3d rotation = color_from_depth.linear();
  const Eigen::Vector3d translation = color_from_depth.translation();
  cv::Mat out = cv::Mat::zeros(rgb.height, rgb.width, CV_32F);
  // Forward mapping with a z-buffer (nearest surface wins), as OpenNI's
  // registration: each depth pixel lands on the RGB pixel it projects to.
  // Pass 1, rows in parallel: each depth pixel's target cell (-1: none) and
  // its z as float bits (positive floats order as their bits), and per depth
  // row the range of RGB rows it reaches. Pass 2, bands of RGB rows in
  // parallel: each band owns its rows and takes the minimum over the depth
  // rows that reach it, with plain loads and stores (no atomics). The
  // minimum does not depend on the order, so neither does the result on the
  // thread count.
  const int w = depth_m.cols, h = depth_m.rows;
  // (Default-initialised: pass 1 writes every target, and a z only where its target is set.)
  const std::unique_ptr<int32_t[]> target(new int32_t[static_cast<size_t>(w) * h]);
  const std::unique_ptr<uint32_t[]> z_bits(new uint32_t[static_cast<size_t>(w) * h]);
  std::vector<int> row_min(h), row_max(h);
  const bool distorted = rgb.HasDistortion();
  RegisterRowParams row_params;
  row_params.rotation = rotation;
  row_params.translation = translation;
  row_params.fx = rgb.fx;
  row_params.fy = rgb.fy;
  row_params.cx = rgb.cx;
  row_params.cy = rgb.cy;
  row_params.width = rgb.width;
  row_params.height = rgb.height;
  const bool avx2 = CpuHasAvx2();
  tbb::parallel_for(tbb::blocked_range<int>(0, h, 8), [&](const tbb::blocked_range<int>& rows) {
    for (int v = rows.begin(); v < rows.end(); ++v) {
      const float* d = depth_m.ptr<float>(v);
      const float* ray = &ir_ray_xy_[static_cast<size_t>(v) * w * 2];
      int32_t* cell = &target[static_cast<size_t>(v) * w];
      uint32_t* bits_out = &z_bits[static_cast<size_t>(v) * w];
      if (!distorted) {  // kinect_register_row.h: the same bits, AVX2 where the CPU has it
        RegisterRow(row_params, d, ray, w, cell, bits_out, &row_min[v], &row_max[v], avx2);
        continue;
      }
      int lo = rgb.height, hi = -1;
      for (int u = 0; u < w; ++u) {
        cell[u] = -1;
        if (!(d[u] > 0)) continue;
        const Eigen::Vector3d p = rotation * (Eigen::Vector3d(ray[2 * u], ray[2 * u + 1], 1.0) * d[u]) + translation;
        if (p.z() <= 0) continue;
        // rgb.Project(p), then lround: the pixel is inside exactly when the
        // coordinate lies in (-0.5, size - 0.5).
        const Eigen::Vector2d px = rgb.Project(p);
        if (!(px.x() > -0.5 && px.x() < rgb.width - 0.5 && px.y() > -0.5 && px.y() < rgb.height - 0.5)) continue;
        const int x = RoundNonNegative(std::max(0.0, px.x())), y = RoundNonNegative(std::max(0.0, px.y()));
        const float z = static_cast<float>(p.z());
        std::memcpy(&bits_out[u], &z, sizeof z);
        cell[u] = y * rgb.width + x;
        lo = std::min(lo, y);
        hi = std::max(hi, y);
      }
      row_min[v] = lo;
      row_max[v] = hi;
    }
  });
  uint32_t* cells = reinterpret_cast<uint32_t*>(out.data);
  constexpr int kBand = 16;  // RGB rows per task
  tbb::parallel_for(tbb::blocked_range<int>(0, (rgb.height + kBand - 1) / kBand, 1), [&](const tbb::blocked_range<int>& bands) {
    for (int band = bands.begin(); band < bands.end(); ++band) {
      const int y0 = band * kBand, y1 = std::min(rgb.height, y0 + kBand);
      const int32_t first = y0 * rgb.width, last = y1 * rgb.width;  // cells [first, last)
      for (int v = 0; v < h; ++v) {
        if (row_max[v] < y0 || row_min[v] >= y1) continue;
        const int32_t* cell = &target[static_cast<size_t>(v) * w];
        const uint32_t* bits_in = &z_bits[static_cast<size_t>(v) * w];
        for (int u = 0; u < w; ++u) {
          const int32_t c = cell[u];
          if (c < first || c >= last) continue;
          const uint32_t bits = bits_in[u], current = cells[c];
          if (current == 0 || bits < current) cells[c] = bits;
        }
      }
    }
  });
  return out;
}

core::Frame KinectV1Sensor::Capture(const CaptureContext& context) const { return Capture(context, nullptr); }

core::Frame KinectV1Sensor::Capture(const CaptureContext& context, KinectStageTimes* times) const {
  return CaptureImpl(context, times, nullptr);
}

bool KinectV1Sensor::CaptureWithTruthView(const CaptureContext& context, core::Frame* frame,
                                          sim::RenderBuffers* view) const {
  WS_CHECK(context.caster != nullptr, "CaptureContext without a ray-caster");
  const bool share = !context.caster->HasTransparentGeometry();
  *frame = CaptureImpl(context, nullptr, share ? view : nullptr);
  return share;
}

core::Frame KinectV1Sensor::CaptureImpl(const CaptureContext& context, KinectStageTimes* times,
                                        sim::RenderBuffers* truth_view) const {
  StageTimer total;
  if (times) *times = KinectStageTimes{};
  WS_CHECK(context.caster != nullptr, "CaptureContext without a ray-caster");
  const KinectCalibration& cal = options_.calibration;
  core::Frame frame;
  frame.timestamp_s = context.timestamp_s;
  frame.index = context.frame_index;
  frame.sensor = Name();
  frame.depth_model = DescribeDepth();
  frame.depth_camera = cal.ir_camera;
  // The depth chain (IR render, the disparity model, registration to the RGB camera) and the colour
  // chain (RGB render, then its noise) are independent: they run as two
  // concurrent tasks (their parallel loops share the threads, so a core that
  // one chain's serial steps or stage ends would leave idle works on the
  // other). Each is a pure function of the pose, seed and frame index, so
  // the bytes do not depend on the interleaving or the thread count. Stage
  // times are each chain's own wall time, so they overlap and add up to more
  // than the frame's total.
  IrGeometry geometry;
  RawResult raw;
  cv::Mat color, registered;
  auto depth_chain = [&] {
    geometry = RenderGeometry(*context.caster, context.world_from_rig, times, truth_view);
    raw = FromGeometry(geometry, context.seed, context.frame_index, times);
    if (options_.render_rgb) {  // registration needs only the depth: it overlaps the colour chain's tail
      StageTimer timer;
      registered = RegisterDepth(raw.depth_m);
      timer.Lap(times ? &times->registration_ms : nullptr);
    }
  };
  auto color_chain = [&] {
    StageTimer timer;
    sim::RenderOptions ro;
    ro.skip_transparent = true;  // the colour camera sees through glass too
    ro.compute_color = true;
    ro.buffers = 0;  // the colour image only
    sim::ApplySceneLighting(context.caster->scene(), &ro);
    sim::RenderBuffers b;
    context.caster->Render(cal.rgb_camera, context.world_from_rig * cal.DepthFromColor(), ro, &b);
    color = b.color_bgr;
    timer.Lap(times ? &times->rgb_render_ms : nullptr);
    const uint64_t key = StreamKey(context.seed, context.frame_index, kTagRgb);
    const NormalTable& normals = NormalTable::Get();
    const float read2 = static_cast<float>(options_.rgb_read_noise_dn * options_.rgb_read_noise_dn);
    const float inv_e = static_cast<float>(1.0 / options_.rgb_electrons_per_dn);
    // sigma of each 8-bit value, the same float expression per value as per pixel.
    std::array<float, 256> sigma;
    for (int value = 0; value < 256; ++value) sigma[value] = std::sqrt(read2 + static_cast<float>(value) * inv_e);
    const bool avx2 = CpuHasAvx2();
    tbb::parallel_for(tbb::blocked_range<int>(0, color.rows, 8), [&](const tbb::blocked_range<int>& rows) {
      // (kinect_rgb_noise.h: the same bits, AVX2 where the CPU has it.)
      for (int v = rows.begin(); v < rows.end(); ++v) {
        AddRgbNoiseRow(color.ptr<uint8_t>(v), color.cols, v, key, normals, sigma.data(), avx2);
      }
    });
    timer.Lap(times ? &times->noise_ms : nullptr);
  };
  if (options_.render_rgb) {
    tbb::parallel_invoke(depth_chain, color_chain);
  } else {
    depth_chain();
  }
  frame.depth_m = raw.depth_m;
  frame.raw_disparity = raw.raw_disparity;
  frame.ir = raw.ir;
  frame.color_camera = cal.rgb_camera;
  frame.depth_from_color = cal.DepthFromColor();
  if (options_.render_rgb) {
    frame.color_bgr = color;
    frame.registered_depth_m = registered;
  }
  const Eigen::Vector3d g = context.world_from_rig.rotation().transpose() * context.gravity_in_world;
  if (g.norm() > 0) frame.gravity_in_cam = g.normalized();
  total.Lap(times ? &times->total_ms : nullptr);
  return frame;
}

std::unique_ptr<Sensor> MakeKinectV1Sensor(const nlohmann::json& options) {
  return std::make_unique<KinectV1Sensor>(ParseKinectOptions(options, "kinect_v1"));
}

}  // namespace wheelsight::sensors
