// What a depth source is: the typed description every simulated sensor and
// every live source publishes (in sequence.json and in each core::Frame),
// and from which the detection pipeline derives its noise and time
// constants and picks its preset (detect/presets.h). The detectors never
// branch on a sensor's name.
//
//   modality     how depth is measured (structured light, passive or active
//                stereo, time of flight, ideal, unknown)
//   simulated    calibration state: exact simulated calibration, or a real
//                device whose factory calibration leaves systematic error
//   geometry     baseline and focal length of a triangulating sensor
//   noise        depth-noise law: none, quadratic (sigma_z = k z^2, as
//                measured, e.g. Khoshelham & Oude Elberink 2012), or from the
//                disparity noise (sigma_z = sigma_d z^2 / (f B))
//   range        working range (m)
//   timing       nominal frame rate (frames per second)
//   no return    what a pixel without depth means: "far" (nothing within
//                range, or an absorbing surface, as for an active sensor) or
//                "unknown" (passive stereo: no texture to match)
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

namespace wheelsight::core {

// Kinect v1 depth noise, sigma_z = k z^2 with k in 1/m: Khoshelham & Oude
// Elberink 2012, eq. 10, with m / (f b) = 2.85e-5 per cm and sigma_d = 1/2 px
// of the normalised disparity. The TUM default and the simulated Kinect use it.
inline constexpr double kKinectV1DepthNoisePerM = 1.425e-3;

enum class DepthModality { kUnknown, kStructuredLight, kPassiveStereo, kActiveStereo, kTimeOfFlight, kIdeal };
// "unknown", "structured_light", "passive_stereo", "active_stereo", "tof", "ideal".
const char* ToString(DepthModality modality);
std::vector<std::string> DepthModalityNames();
// Throws InputError naming `where` for an unknown name.
DepthModality DepthModalityFromString(const std::string& name, const std::string& where);

enum class DepthNoiseLaw { kNone, kQuadratic, kDisparity };
// "none", "quadratic", "disparity".
const char* ToString(DepthNoiseLaw law);
DepthNoiseLaw DepthNoiseLawFromString(const std::string& name, const std::string& where);

enum class NoReturnMeaning { kUnknown, kFar };
// "unknown", "far".
const char* ToString(NoReturnMeaning meaning);
NoReturnMeaning NoReturnMeaningFromString(const std::string& name, const std::string& where);

struct DepthModel {
  DepthModality modality = DepthModality::kUnknown;
  bool simulated = false;
  double baseline_m = 0.0;          // triangulating sensors; 0 = none
  double focal_px = 0.0;            // focal length of the depth camera (px)
  double disparity_sigma_px = 0.0;  // disparity noise, one sigma (px)
  double subpixel_step_px = 0.0;    // disparity quantisation step (px); 0 = continuous
  DepthNoiseLaw noise_law = DepthNoiseLaw::kNone;
  double noise_per_m = 0.0;         // kQuadratic: k in sigma_z = k z^2 (1/m)
  double range_min_m = 0.0;
  double range_max_m = 0.0;
  double frame_rate_hz = 30.0;
  NoReturnMeaning no_return = NoReturnMeaning::kUnknown;

  // k of sigma_z = k z^2 under the noise law (1/m): 0 for kNone, noise_per_m
  // for kQuadratic, disparity_sigma_px / (focal_px baseline_m) for kDisparity.
  double DepthNoisePerM() const;
  // One-sigma depth noise at depth z_m (m).
  double DepthSigmaM(double z_m) const { return DepthNoisePerM() * z_m * z_m; }
  // "structured_light/simulated", "passive_stereo/real", ...
  std::string Key() const;
  // Throws InputError naming `where` and the field when a value is out of
  // range or inconsistent (a disparity law without focal length or baseline).
  void Validate(const std::string& where) const;

  bool operator==(const DepthModel& other) const;
  bool operator!=(const DepthModel& other) const { return !(*this == other); }
};

void to_json(nlohmann::json& j, const DepthModel& model);
// Every field optional except "modality"; unknown keys refused naming them;
// validates. Errors name "depth_model.<field>".
void from_json(const nlohmann::json& j, DepthModel& model);
// Reads a depth model JSON file (`--depth-model FILE.json`): either the model
// itself, or any file with a "depth_model" member (a sequence.json, a
// detections.json). Throws InputError naming the file.
DepthModel LoadDepthModel(const std::string& path);

// The model a plain TUM RGB-D folder gets (docs/sequence-format.md): the
// Kinect v1 those sequences were recorded with, as a real device:
// structured light, sigma_z = 1.425e-3 z^2 (Khoshelham & Oude Elberink 2012,
// eq. 10 with sigma_d = 1/2 px of the normalised disparity), 0.5 - 4.5 m,
// 30 Hz, no return = far. focal_px from the folder's intrinsics.
DepthModel TumDepthModel(double focal_px);

// The model of a sequence written before sequence.json carried one,
// from its sensor name ("ideal", "kinect_v1", "bumblebee2", "tum", the live
// sources' names, "stereo", ...), the depth camera's focal length, the
// stereo baseline (0 when none), the working range and frame rate found in
// the manifest. Unknown names give modality kUnknown with the TUM noise.
DepthModel LegacyDepthModel(const std::string& sensor, double focal_px, double baseline_m, double fps);

// Frames needed to cover `seconds` at `frame_rate_hz`: round(seconds * rate),
// at least 0. Options hold time windows in seconds; stages that count frames
// convert with the source's nominal rate.
int FramesIn(double seconds, double frame_rate_hz);

}  // namespace wheelsight::core
