#include "sensors/bumblebee2.h"

#include <tbb/parallel_invoke.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cstring>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/check.h"
#include "core/image_io.h"
#include "core/options.h"
#include "sim/ground_truth.h"

namespace wheelsight::sensors {
namespace {

// SplitMix64 finaliser: independent streams from (seed, frame, stream).
uint64_t Mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
uint64_t StreamSeed(uint64_t seed, int64_t frame, uint64_t stream) {
  return Mix(Mix(Mix(seed) ^ static_cast<uint64_t>(frame)) ^ stream) | 1ull;  // cv::RNG: state 0 is special
}

double SrgbDecode(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }
double SrgbEncode(double l) { return l <= 0.0031308 ? 12.92 * l : 1.055 * std::pow(l, 1.0 / 2.4) - 0.055; }

// Lookup tables of the camera's transfer curve (sRGB, as the renderer's
// output): 8-bit code -> linear, and linear in 1/65535 steps -> code. The
// fine table makes decode -> encode the identity on every code (tested).
struct Transfer {
  cv::Mat decode;                 // 1x256 CV_32F
  std::vector<uint8_t> encode;    // 65536
  Transfer() : decode(1, 256, CV_32F), encode(65536) {
    for (int i = 0; i < 256; ++i) decode.at<float>(0, i) = static_cast<float>(SrgbDecode(i / 255.0));
    for (int i = 0; i < 65536; ++i) {
      encode[i] = static_cast<uint8_t>(std::lround(std::clamp(SrgbEncode(i / 65535.0), 0.0, 1.0) * 255.0));
    }
  }
};
const Transfer& TransferTables() {
  static const Transfer tables;  // constants of the sRGB curve, not parameters
  return tables;
}

// tan(HFOV/2) of the data sheet's three lenses, interpolated linearly in 1/f.
const std::array<std::pair<double, double>, 3> kLensHfov = {{{2.5, 97.0}, {3.8, 66.0}, {6.0, 43.0}}};

}  // namespace

double Bumblebee2HfovDeg(double lens_mm) {
  WS_CHECK(lens_mm > 0, "lens focal length must be positive");
  const double f = std::clamp(lens_mm, kLensHfov.front().first, kLensHfov.back().first);
  for (size_t i = 0; i + 1 < kLensHfov.size(); ++i) {
    const auto [f0, h0] = kLensHfov[i];
    const auto [f1, h1] = kLensHfov[i + 1];
    if (f <= f1) {
      const double t = (1.0 / f - 1.0 / f0) / (1.0 / f1 - 1.0 / f0);
      const double tan_half = std::tan(h0 * M_PI / 360.0) + t * (std::tan(h1 * M_PI / 360.0) - std::tan(h0 * M_PI / 360.0));
      return 360.0 / M_PI * std::atan(tan_half);
    }
  }
  return kLensHfov.back().second;
}

double Bumblebee2SubpixelNoisePx(int mask_size) {
  const double t = std::clamp((mask_size - 5) / 10.0, 0.0, 1.0);
  return 0.18 + t * (0.10 - 0.18);
}

cv::Mat RightOcclusionMask(const cv::Mat& disparity_px) {
  WS_CHECK(disparity_px.type() == CV_32FC1, "disparity must be CV_32F");
  cv::Mat mask(disparity_px.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < disparity_px.rows; ++y) {
    const float* d = disparity_px.ptr<float>(y);
    uint8_t* m = mask.ptr<uint8_t>(y);
    float min_xr_right = std::numeric_limits<float>::infinity();
    for (int x = disparity_px.cols - 1; x >= 0; --x) {
      if (!(d[x] > 0.0f)) continue;
      const float xr = static_cast<float>(x) - d[x];
      if (xr < -0.5f || min_xr_right <= xr) m[x] = 255;
      min_xr_right = std::min(min_xr_right, xr);
    }
  }
  return mask;
}

Bumblebee2Sensor::Bumblebee2Sensor(Bumblebee2Options options) : options_(std::move(options)) {
  const Bumblebee2Options& o = options_;
  rectified_ = core::PinholeCamera::FromHorizontalFov(o.width, o.height, Bumblebee2HfovDeg(o.lens_mm));
  raw_ = rectified_;
  raw_.k1 = o.k1, raw_.k2 = o.k2, raw_.p1 = o.p1, raw_.p2 = o.p2, raw_.k3 = o.k3;
  matcher_ = o.matcher;
  if (matcher_.num_disparities <= 0) {
    const double max_px = rectified_.fx * o.baseline_m / o.range_min_m;
    matcher_.num_disparities = 16 * static_cast<int>(std::ceil((max_px + 1.0) / 16.0));
  }
  if (matcher_.num_disparities >= o.width) {
    core::ThrowInputError("bumblebee2 option 'range_min_m'", "needs a disparity range of " +
                                                                 std::to_string(matcher_.num_disparities) +
                                                                 " px, not less than the image width");
  }
  matcher_.Validate("bumblebee2 matcher");
  if (raw_.HasDistortion()) {
    const cv::Matx33d k(rectified_.fx, 0, rectified_.cx, 0, rectified_.fy, rectified_.cy, 0, 0, 1);
    const cv::Vec<double, 5> dist(o.k1, o.k2, o.p1, o.p2, o.k3);
    cv::initUndistortRectifyMap(k, dist, cv::Matx33d::eye(), k, cv::Size(o.width, o.height), CV_32FC1, map_x_, map_y_);
  }
  if (o.vignetting > 0.0) {
    vignette_.create(o.height, o.width, CV_32F);
    for (int v = 0; v < o.height; ++v) {
      for (int u = 0; u < o.width; ++u) {
        const Eigen::Vector3d ray = raw_.Unproject(u, v);  // (x, y, 1)
        const double cos2 = 1.0 / ray.squaredNorm();
        vignette_.at<float>(v, u) = static_cast<float>((1.0 - o.vignetting) + o.vignetting * cos2 * cos2);
      }
    }
  }
}

std::vector<core::StreamInfo> Bumblebee2Sensor::Streams() const {
  core::Rigid3d rig_from_right = core::Rigid3d::Identity();
  rig_from_right.translation() = Eigen::Vector3d(options_.baseline_m, 0, 0);
  return {{"left", rectified_, core::Rigid3d::Identity()},
          {"right", rectified_, rig_from_right},
          {"disparity", rectified_, core::Rigid3d::Identity()},
          {"depth", rectified_, core::Rigid3d::Identity()},
          {"rgb", rectified_, core::Rigid3d::Identity()}};
}

core::DepthModel Bumblebee2Sensor::DescribeDepth() const {
  core::DepthModel m;
  m.modality = core::DepthModality::kPassiveStereo;
  m.simulated = true;
  m.baseline_m = options_.baseline_m;
  m.focal_px = rectified_.fx;
  // sigma_z = sigma_d z^2 / (f B) with the correlation matcher's one-sigma
  // disparity error, mismatches included: 0.25 px, above FLIR's 0.10-0.18 px
  // sub-pixel figure for a clean match (docs/sensors/bumblebee2.md).
  m.noise_law = core::DepthNoiseLaw::kDisparity;
  m.disparity_sigma_px = 0.25;
  m.subpixel_step_px = options_.matcher.subpixel ? 1.0 / 16.0 : 1.0;  // StereoBM/SGBM's fixed point
  m.range_min_m = options_.range_min_m;
  m.range_max_m = options_.range_max_m;
  m.frame_rate_hz = 30.0;
  // No match means no texture (or an occlusion), not "nothing there".
  m.no_return = core::NoReturnMeaning::kUnknown;
  return m;
}

nlohmann::json Bumblebee2Sensor::Parameters() const {
  const Bumblebee2Options& o = options_;
  nlohmann::json matcher = matcher_;
  nlohmann::json rectified = rectified_, raw = raw_;
  return {{"mode", o.mode},
          {"baseline_m", o.baseline_m},
          {"lens_mm", o.lens_mm},
          {"hfov_deg", Bumblebee2HfovDeg(o.lens_mm)},
          {"width", o.width},
          {"height", o.height},
          {"rectified_camera", rectified},
          {"raw_camera", raw},
          {"range_min_m", o.range_min_m},
          {"range_max_m", o.range_max_m},
          {"exposure", o.exposure},
          {"full_well_e", o.full_well_e},
          {"read_noise_e", o.read_noise_e},
          {"gain_db", o.gain_db},
          {"image_noise", o.image_noise},
          {"vignetting", o.vignetting},
          {"optics_blur_px", o.optics_blur_px},
          {"motion_blur_samples", o.motion_blur_samples},
          {"shutter_s", o.shutter_s},
          {"subpixel_noise_px", o.subpixel_noise_px >= 0 ? o.subpixel_noise_px
                                                         : Bumblebee2SubpixelNoisePx(matcher_.mask_size)},
          {"disparity_scale", o.disparity_scale},
          {"ambient", o.render.ambient.x()},
          {"matcher", matcher}};
}

cv::Mat Bumblebee2Sensor::CaptureView(const CaptureContext& context, const core::Rigid3d& rig_from_cam,
                                      uint64_t stream, cv::Mat* depth_rectified, sim::RenderBuffers* truth_view,
                                      bool* truth_view_filled) const {
  const Bumblebee2Options& o = options_;
  const Transfer& tables = TransferTables();
  const core::Rigid3d world_from_cam = context.world_from_rig * rig_from_cam;
  // Motion blur: average the linear radiance of renders spread over the
  // shutter, moving with the rig's velocity (and turning with its angular
  // velocity) about the centre of the exposure.
  const bool moving = context.velocity_in_world.squaredNorm() > 0 || context.angular_velocity_in_world.squaredNorm() > 0;
  const int samples = moving ? std::max(1, o.motion_blur_samples) : 1;
  cv::Mat linear(o.height, o.width, CV_32FC3, cv::Scalar::all(0));
  cv::Mat depth_raw;
  for (int s = 0; s < samples; ++s) {
    const double dt = samples == 1 ? 0.0 : o.shutter_s * ((s + 0.5) / samples - 0.5);
    core::Rigid3d pose = world_from_cam;
    if (dt != 0.0) {
      const Eigen::Vector3d w = context.angular_velocity_in_world * dt;
      if (w.norm() > 0) pose.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * pose.linear();
      pose.translation() += context.velocity_in_world * dt;
    }
    // Only colour and depth are used: the other buffers are not filled.
    sim::RenderOptions render = o.render;
    sim::ApplySceneLighting(context.caster->scene(), &render);
    render.buffers = sim::kGroundTruthBuffers;  // when shared with the truth; else depth only
    sim::RenderBuffers buffers;
    const bool share = truth_view != nullptr && samples == 1 && !raw_.HasDistortion() &&
                       sim::RenderServesGroundTruth(render) &&
                       std::memcmp(pose.data(), context.world_from_rig.data(), sizeof(double) * 16) == 0;
    if (share) {
      context.caster->Render(raw_, pose, render, truth_view);
      buffers = *truth_view;  // shares the memory
      if (truth_view_filled) *truth_view_filled = true;
    } else {
      render.buffers = sim::kBufferDepth;
      context.caster->Render(raw_, pose, render, &buffers);
    }
    cv::Mat decoded;
    cv::LUT(buffers.color_bgr, tables.decode, decoded);  // CV_32FC3 linear
    linear += decoded;
    if (s == samples / 2) depth_raw = buffers.depth_m;
  }
  if (samples > 1) linear *= 1.0 / samples;
  if (o.optics_blur_px > 0.0) cv::GaussianBlur(linear, linear, cv::Size(0, 0), o.optics_blur_px, o.optics_blur_px, cv::BORDER_REPLICATE);

  // Photon (Poisson, as Gaussian with variance = mean electrons) and read
  // noise, analog gain, vignetting; then the camera's transfer curve.
  const double gain = std::pow(10.0, o.gain_db / 20.0);
  cv::Mat signal_e = linear * (o.exposure * o.full_well_e);
  if (!vignette_.empty()) {
    cv::Mat v3;
    cv::merge(std::vector<cv::Mat>{vignette_, vignette_, vignette_}, v3);
    cv::multiply(signal_e, v3, signal_e);
  }
  if (o.image_noise > 0.0) {
    cv::Mat variance = cv::max(signal_e, 0.0) + o.read_noise_e * o.read_noise_e;
    cv::Mat sigma;
    cv::sqrt(variance, sigma);
    cv::Mat noise(signal_e.size(), CV_32FC3);
    cv::RNG rng(StreamSeed(context.seed, context.frame_index, stream));
    rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
    cv::multiply(noise, sigma, noise, o.image_noise);
    signal_e += noise;
  }
  const float to_code = static_cast<float>(gain / o.full_well_e * 65535.0);
  cv::Mat bgr(o.height, o.width, CV_8UC3);
  for (int v = 0; v < o.height; ++v) {
    const float* src = signal_e.ptr<float>(v);
    uint8_t* dst = bgr.ptr<uint8_t>(v);
    for (int i = 0; i < 3 * o.width; ++i) {
      const float idx = std::clamp(src[i] * to_code, 0.0f, 65535.0f);
      dst[i] = tables.encode[static_cast<size_t>(idx + 0.5f)];
    }
  }
  if (!map_x_.empty()) {  // rectification removes the lens distortion
    cv::Mat rectified;
    cv::remap(bgr, rectified, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
    bgr = rectified;
    if (depth_rectified) cv::remap(depth_raw, *depth_rectified, map_x_, map_y_, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  } else if (depth_rectified) {
    *depth_rectified = depth_raw;
  }
  return bgr;
}

core::Frame Bumblebee2Sensor::Capture(const CaptureContext& context) const {
  return CaptureImpl(context, nullptr, nullptr);
}

bool Bumblebee2Sensor::CaptureWithTruthView(const CaptureContext& context, core::Frame* frame,
                                            sim::RenderBuffers* view) const {
  bool filled = false;
  *frame = CaptureImpl(context, view, &filled);
  return filled;
}

core::Frame Bumblebee2Sensor::CaptureImpl(const CaptureContext& context, sim::RenderBuffers* truth_view,
                                          bool* truth_view_filled) const {
  WS_CHECK(context.caster != nullptr, "CaptureContext without a ray-caster");
  const Bumblebee2Options& o = options_;
  core::Rigid3d rig_from_right = core::Rigid3d::Identity();
  rig_from_right.translation() = Eigen::Vector3d(o.baseline_m, 0, 0);
  cv::Mat depth_true;
  const bool analytic = o.mode == "analytic";
  // The two views are independent (own renders, own noise streams): they
  // are formed concurrently, so one view's single-threaded image formation
  // overlaps the other's render. The bytes do not depend on the overlap.
  cv::Mat left_bgr, right_bgr;
  tbb::parallel_invoke(
      [&] { left_bgr = CaptureView(context, core::Rigid3d::Identity(), 1, &depth_true, truth_view, truth_view_filled); },
      [&] { right_bgr = CaptureView(context, rig_from_right, 2, nullptr); });

  core::Frame frame;
  frame.timestamp_s = context.timestamp_s;
  frame.index = context.frame_index;
  frame.sensor = Name();
  frame.depth_model = DescribeDepth();
  frame.depth_camera = rectified_;
  frame.color_camera = rectified_;
  frame.color_bgr = left_bgr;
  frame.baseline_m = o.baseline_m;
  cv::cvtColor(left_bgr, frame.left, cv::COLOR_BGR2GRAY);
  cv::cvtColor(right_bgr, frame.right, cv::COLOR_BGR2GRAY);
  const float fb = static_cast<float>(rectified_.fx * o.baseline_m);

  if (!analytic) {
    frame.disparity_px = MatchStereo(frame.left, frame.right, matcher_);
  } else {
    // True disparity, hidden where the right view is occluded, where the
    // left image lacks texture (the matcher's texture test, on the image)
    // and outside the search range; plus sub-pixel noise.
    cv::Mat d(depth_true.size(), CV_32F, cv::Scalar(0));
    for (int v = 0; v < d.rows; ++v) {
      const float* z = depth_true.ptr<float>(v);
      float* dv = d.ptr<float>(v);
      for (int u = 0; u < d.cols; ++u) dv[u] = z[u] > 0 ? fb / z[u] : 0.0f;
    }
    const cv::Mat occluded = RightOcclusionMask(d);
    cv::Mat invalid = occluded.clone();
    if (matcher_.texture_validation) {
      cv::Mat dx;
      cv::Sobel(frame.left, dx, CV_32F, 1, 0, 3);  // StereoBM's x-Sobel prefilter
      dx = cv::min(cv::max(dx, -matcher_.prefilter_cap), matcher_.prefilter_cap);
      cv::Mat texture = cv::abs(dx);
      cv::blur(texture, texture, cv::Size(matcher_.mask_size, matcher_.mask_size));
      invalid |= texture < matcher_.texture_threshold;
    }
    const float d_min = static_cast<float>(matcher_.min_disparity_px);
    const float d_max = static_cast<float>(matcher_.min_disparity_px + matcher_.num_disparities - 1);
    invalid |= (d < d_min) | (d > d_max);
    cv::Mat noise(d.size(), CV_32F);
    cv::RNG rng(StreamSeed(context.seed, context.frame_index, 3));
    const double sigma = o.subpixel_noise_px >= 0 ? o.subpixel_noise_px : Bumblebee2SubpixelNoisePx(matcher_.mask_size);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma * o.image_noise);
    d += noise;
    d.setTo(0.0f, invalid | (d <= 0));
    frame.disparity_px = d;
  }
  frame.depth_m = cv::Mat(frame.disparity_px.size(), CV_32F, cv::Scalar(0));
  for (int v = 0; v < frame.depth_m.rows; ++v) {
    const float* dv = frame.disparity_px.ptr<float>(v);
    float* z = frame.depth_m.ptr<float>(v);
    for (int u = 0; u < frame.depth_m.cols; ++u) {
      if (dv[u] <= 0) continue;
      const float depth = fb / dv[u];
      if (depth >= o.range_min_m && depth <= o.range_max_m) z[u] = depth;
    }
  }
  frame.gravity_in_cam = context.world_from_rig.linear().transpose() * context.gravity_in_world.normalized();
  return frame;
}

namespace {

// What a user sets by name: the options (their matcher's keys flat, as
// StereoMatcherOptions names them), plus two keys that are not members.
struct Bumblebee2Settings {
  Bumblebee2Options options;
  // An image mode of the data sheet; sets width and height unless they are
  // given themselves ("" = width x height).
  std::string resolution;
  // The renderer's ambient light, all three channels (options.render.ambient).
  double ambient = options.render.ambient.x();
};

void RegisterOptions(Bumblebee2Settings* s, core::OptionRegistry* r) {
  Bumblebee2Options& o = s->options;
  // Choices in alphabetical order, as the refusal lists them.
  r->AddString("mode", &o.mode, {"analytic", "physical"},
               "physical: render both views, form the camera images, match like Triclops; analytic: true disparity "
               "plus sub-pixel noise");
  r->AddDouble("baseline_m", &o.baseline_m, 0.01, 1.0, "m", "Stereo baseline: 12 cm (Bumblebee2 data sheet, BB2-03S2/08S2)");
  r->AddDouble("lens_mm", &o.lens_mm, 2.5, 6.0, "mm",
               "Lens focal length: 2.5, 3.8, 6 mm give 97, 66, 43 deg HFOV (data sheet; others interpolated in 1/f); "
               "3.8 mm = the seed thesis' 66 deg (Table 5.2)");
  r->AddString("resolution", &s->resolution, {"", "1024x768", "1280x960", "640x480"},
               "Image mode: 640x480 (BB2-08S2), 1024x768 (BB2-03S2), 1280x960 (BB2-14S2; seed Table 5.2); sets width "
               "and height unless they are given");
  r->AddInt("width", &o.width, 32, core::kMaxImageEdgeForSensors, "px", "Image width (640: BB2-08S2 native)");
  r->AddInt("height", &o.height, 32, core::kMaxImageEdgeForSensors, "px", "Image height (480: BB2-08S2 native)");
  r->AddDouble("k1", &o.k1, -2.0, 2.0, "",
               "Lens distortion of the raw cameras (OpenCV order); non-zero: rendered distorted, then rectified with "
               "initUndistortRectifyMap/remap as Triclops does (0 = the rectified pinhole)");
  r->AddDouble("k2", &o.k2, -2.0, 2.0, "", "Lens distortion k2 (see k1)");
  r->AddDouble("p1", &o.p1, -0.5, 0.5, "", "Lens distortion p1, tangential (see k1)");
  r->AddDouble("p2", &o.p2, -0.5, 0.5, "", "Lens distortion p2, tangential (see k1)");
  r->AddDouble("k3", &o.k3, -2.0, 2.0, "", "Lens distortion k3 (see k1)");
  r->AddDouble("range_min_m", &o.range_min_m, 0.05, 100.0, "m",
               "Working range, near end (seed thesis Table 5.2: 0.5 m): depth nearer is 0; num_disparities 0 reaches it");
  r->AddDouble("range_max_m", &o.range_max_m, 0.05, 1000.0, "m",
               "Working range, far end (seed thesis Table 5.2: 4.5 m): depth farther is 0; must exceed range_min_m");
  r->AddDouble("exposure", &o.exposure, 0.0, 100.0, "",
               "Rendered linear radiance 1.0 -> exposure x full_well_e electrons (0.25 at 12 dB: indoor auto exposure, "
               "assumed; docs/sensors/bumblebee2.md)");
  r->AddDouble("full_well_e", &o.full_well_e, 1.0, 1e7, "e-",
               "Electrons at saturation (assumed: typical of the BB2's Sony ICX204/ICX424 CCDs)");
  r->AddDouble("read_noise_e", &o.read_noise_e, 0.0, 1e4, "e-",
               "Read noise, rms (assumed: typical of the BB2's Sony ICX204/ICX424 CCDs)");
  r->AddDouble("gain_db", &o.gain_db, -20.0, 40.0, "dB",
               "Analog gain, amplifying signal and noise (12 dB: indoor auto exposure, assumed)");
  r->AddDouble("image_noise", &o.image_noise, 0.0, 100.0, "",
               "Scale on every noise std (0 = noiseless; studies sweep it)");
  r->AddDouble("vignetting", &o.vignetting, 0.0, 1.0, "", "Blend towards cos^4 falloff (0 = off)");
  r->AddDouble("optics_blur_px", &o.optics_blur_px, 0.0, 20.0, "px",
               "Lens point spread and Bayer demosaicing as one Gaussian blur (std) of the irradiance before noise (0 = "
               "the renderer's sharp pixels)");
  r->AddInt("motion_blur_samples", &o.motion_blur_samples, 1, 64, "",
            "Renders averaged over the shutter while moving (1 = no motion blur)");
  r->AddDouble("shutter_s", &o.shutter_s, 0.0, 1.0, "s", "Exposure time, for motion blur");
  r->AddDouble("subpixel_noise_px", &o.subpixel_noise_px, -1.0, 10.0, "px",
               "Analytic mode: sub-pixel disparity noise std; < 0 = from the mask size, FLIR's 0.18 px at 5x5 to 0.10 "
               "px at 15x15 (linear between)");
  r->AddDouble("disparity_scale", &o.disparity_scale, 1.0, 65535.0, "",
               "Disparity PNG units per pixel: Triclops' 16-bit sub-pixel disparity counts 1/256 px");
  r->AddDouble("ambient", &s->ambient, 0.0, 10.0, "", "Ambient light of the renderer (all channels)");
  RegisterOptions(&o.matcher, r);
}

// Defaults, every key of `json` through the registry, then what the keys
// imply (resolution, ambient) and the rules across keys; the sensor's
// constructor checks the disparity range against the width.
Bumblebee2Settings ParseBumblebee2Settings(const nlohmann::json& json) {
  Bumblebee2Settings s;
  core::OptionRegistry registry("bumblebee2 option");
  registry.set_unknown_hint("");
  RegisterOptions(&s, &registry);
  registry.Apply(json);
  Bumblebee2Options& o = s.options;
  const StereoMatcherOptions& m = o.matcher;
  if (!s.resolution.empty()) {
    auto given = [&](const char* key) { return json.is_object() && json.contains(key); };
    if (!given("width")) o.width = std::stoi(s.resolution.substr(0, s.resolution.find('x')));
    if (!given("height")) o.height = std::stoi(s.resolution.substr(s.resolution.find('x') + 1));
  }
  o.render.ambient = Eigen::Vector3f::Constant(static_cast<float>(s.ambient));
  if (o.range_max_m <= o.range_min_m) core::ThrowInputError("bumblebee2 option 'range_max_m'", "must exceed range_min_m");
  if (m.matcher == "bm" && (m.mask_size < 5 || m.mask_size % 2 == 0)) {
    core::ThrowInputError("bumblebee2 option 'mask_size'", "must be odd and >= 5 for matcher bm (StereoBM)");
  }
  if (m.num_disparities % 16 != 0) core::ThrowInputError("bumblebee2 option 'num_disparities'", "must be a multiple of 16 (0 = auto)");
  return s;
}

}  // namespace

std::unique_ptr<Sensor> MakeBumblebee2Sensor(const nlohmann::json& json) {
  return std::make_unique<Bumblebee2Sensor>(ParseBumblebee2Settings(json).options);
}

std::vector<core::OptionInfo> Bumblebee2OptionInfo(const nlohmann::json& json) {
  Bumblebee2Settings s = ParseBumblebee2Settings(json);
  core::OptionRegistry registry("bumblebee2 option");
  RegisterOptions(&s, &registry);
  return registry.List();
}

}  // namespace wheelsight::sensors
