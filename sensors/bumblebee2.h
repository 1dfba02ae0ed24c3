// The Point Grey (FLIR) Bumblebee2 stereo camera with Triclops matching.
//
// Physical mode: the left and right views are rendered by the ray-caster
// (textures, lights), turned into camera images (photon and read noise,
// gain, optional vignetting and motion blur, optional lens distortion that
// is then removed by OpenCV rectification), and matched like Triclops (see
// sensors/stereo_matcher.h). Analytic mode: true disparity plus sub-pixel
// noise, invalid where the left image lacks texture or the right view is
// occluded. See docs/sensors/bumblebee2.md for every parameter's source.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "core/camera.h"
#include "sensors/sensor.h"
#include "sensors/stereo_matcher.h"
#include "sensors/truth_view.h"
#include "sim/raycaster.h"

namespace wheelsight::sensors {

struct Bumblebee2Options {
  std::string mode = "physical";  // "physical" | "analytic"
  // Rig: 12 cm baseline (Bumblebee2 data sheet, BB2-03S2/08S2).
  double baseline_m = 0.12;
  // Lens focal length: 2.5, 3.8 or 6 mm give ~97, 66, 43 deg horizontal
  // FOV (data sheet); 3.8 mm = the seed thesis' 66 x 43 deg (Table 5.2).
  double lens_mm = 3.8;
  // Image mode: 640x480 (BB2-08S2 native), 1024x768 (BB2-03S2), 1280x960
  // (BB2-14S2; the seed's Table 5.2 frame size).
  int width = 640;
  int height = 480;
  // Lens distortion of the raw (unrectified) cameras, OpenCV order. 0 =
  // render the rectified pinhole directly. Non-zero: render through the
  // distorted camera and rectify with initUndistortRectifyMap/remap, as the
  // Triclops library does with the factory calibration.
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;
  // Working range (seed thesis Table 5.2: 0.5 - 4.5 m); depth_m outside is 0.
  double range_min_m = 0.5;
  double range_max_m = 4.5;

  // Image formation (Sony ICX204/ICX424 CCD class; see the doc). Indoors
  // the camera's auto exposure runs at a short shutter with analog gain: the
  // default 0.25 x full well at 12 dB keeps the rendered brightness (0.25 x
  // 3.98 ~ 1) with twice the noise of a well-lit exposure (assumption,
  // documented in docs/sensors/bumblebee2.md).
  double exposure = 0.25;       // rendered linear radiance 1.0 -> exposure x full well electrons
  double full_well_e = 17000.0; // electrons at saturation
  double read_noise_e = 20.0;   // electrons rms
  double gain_db = 12.0;        // analog gain (amplifies signal and noise)
  double image_noise = 1.0;     // scale on every noise std (0 = noiseless; studies sweep it)
  double vignetting = 0.0;      // 0..1: blend towards cos^4 falloff
  // Lens point spread and Bayer demosaicing as one Gaussian blur (px std)
  // of the irradiance before noise. 0 = the renderer's sharp pixels.
  double optics_blur_px = 0.0;
  int motion_blur_samples = 1;  // renders averaged over the shutter (1 = none)
  double shutter_s = 0.01;      // exposure time for motion blur

  // Matching. num_disparities 0 = enough for range_min_m.
  StereoMatcherOptions matcher = [] {
    StereoMatcherOptions m;
    m.num_disparities = 0;
    return m;
  }();
  // Analytic mode: sub-pixel noise std (px); < 0 = from the mask size,
  // FLIR's 0.18 px at a 5x5 mask down to 0.10 px at 15x15 (linear between).
  double subpixel_noise_px = -1.0;
  // Disparity PNG units per pixel: Triclops' 16-bit sub-pixel disparity
  // images count 1/256 px.
  double disparity_scale = 256.0;

  sim::RenderOptions render;
};

// Horizontal FOV of a Bumblebee2 lens (deg): 2.5 -> 97, 3.8 -> 66, 6 -> 43.
double Bumblebee2HfovDeg(double lens_mm);
// Analytic sub-pixel noise std for a stereo mask (px).
double Bumblebee2SubpixelNoisePx(int mask_size);

// Marks left pixels whose right-view correspondence is hidden (rectified
// pair, left disparity d_px, 0 = none): pixel x is occluded when some pixel
// right of it lands at or left of x - d in the right image; also when x - d
// leaves the image. CV_8U, 255 = occluded or out of view.
cv::Mat RightOcclusionMask(const cv::Mat& disparity_px);

// Thread safety: Capture keeps no state between calls (fresh images per
// frame; RayCaster's allocator policy makes them as cheap as reused ones).
class Bumblebee2Sensor : public Sensor, public TruthViewSensor {
 public:
  explicit Bumblebee2Sensor(Bumblebee2Options options);
  std::string Name() const override { return "bumblebee2"; }
  core::PinholeCamera DepthCamera() const override { return rectified_; }
  double RangeMinM() const override { return options_.range_min_m; }
  double RangeMaxM() const override { return options_.range_max_m; }
  std::vector<core::StreamInfo> Streams() const override;
  nlohmann::json Parameters() const override;
  core::DepthModel DescribeDepth() const override;
  double DisparityScale() const override { return options_.disparity_scale; }
  core::Frame Capture(const CaptureContext& context) const override;
  // The left view's render is the truth's view when there is no lens
  // distortion, a single render per view (no motion blur) and glass is seen.
  bool CaptureWithTruthView(const CaptureContext& context, core::Frame* frame,
                            sim::RenderBuffers* view) const override;

  const Bumblebee2Options& options() const { return options_; }
  const StereoMatcherOptions& matcher() const { return matcher_; }
  // The raw (distorted) camera the views are rendered through.
  const core::PinholeCamera& RawCamera() const { return raw_; }

 private:
  // One view: render(s), image formation, rectification. BGR 8-bit.
  // When truth_view is given and this view's single render is the truth's
  // view, that render (with sim::kGroundTruthBuffers) is left there and
  // *truth_view_filled set.
  cv::Mat CaptureView(const CaptureContext& context, const core::Rigid3d& rig_from_cam, uint64_t stream,
                      cv::Mat* depth_rectified, sim::RenderBuffers* truth_view = nullptr,
                      bool* truth_view_filled = nullptr) const;
  core::Frame CaptureImpl(const CaptureContext& context, sim::RenderBuffers* truth_view, bool* truth_view_filled) const;

  Bumblebee2Options options_;
  StereoMatcherOptions matcher_;   // with the range resolved
  core::PinholeCamera rectified_;  // ideal pinhole, both views
  core::PinholeCamera raw_;        // rectified_ + distortion
  cv::Mat map_x_, map_y_;          // rectification maps (raw -> rectified), empty without distortion
  cv::Mat vignette_;               // CV_32F gain per raw pixel, empty when off
};

// Options (flat JSON, through a core::OptionRegistry): mode, baseline_m,
// lens_mm, resolution, width, height, k1..k3, p1, p2, range_min_m,
// range_max_m, exposure, full_well_e, read_noise_e, gain_db, image_noise,
// vignetting, optics_blur_px, motion_blur_samples, shutter_s,
// subpixel_noise_px, disparity_scale, ambient, and every matcher option by
// its StereoMatcherOptions name (matcher, mask_size, num_disparities, ...).
std::unique_ptr<Sensor> MakeBumblebee2Sensor(const nlohmann::json& options);
// Every option with the values `options` give it (SensorOptionInfo).
std::vector<core::OptionInfo> Bumblebee2OptionInfo(const nlohmann::json& options);

}  // namespace wheelsight::sensors
