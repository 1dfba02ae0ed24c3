// Detection presets as data, keyed by what the depth source is
// (core::DepthModel: its modality and calibration state), never by a
// sensor's name. A preset is a list of option settings in the registry's
// syntax ("detect.<path>" = value), applied over the defaults; then the
// depth model itself sets what it decides (a pixel without depth beyond a
// floor edge is evidence of a drop only where no return means "far").
//
//   structured_light/any        the Kinect v1 class (simulated and real)
//   structured_light/real       + the real device's systematic depth error
//   passive_stereo/any          correlation stereo (simulated and real)
//   ideal, active_stereo, tof, unknown: the defaults
//
// docs/detect.md ("Presets") lists every setting and why.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/depth_model.h"

namespace wheelsight::detect {

struct PipelineOptions;

enum class Calibration { kAny, kSimulated, kReal };

struct PresetSetting {
  std::string key;    // registry name, "detect.ground_plane.inlier_threshold_m"
  std::string value;  // registry text, "0.03"
};

struct Preset {
  core::DepthModality modality = core::DepthModality::kUnknown;
  Calibration calibration = Calibration::kAny;
  std::string name;  // "structured_light/real"
  std::vector<PresetSetting> settings;
};

// Every preset, in the order they apply (a model takes each that matches
// its modality and calibration state, "any" before the specific one).
const std::vector<Preset>& Presets();
// The presets that apply to a model, in order.
std::vector<const Preset*> PresetsFor(const core::DepthModel& model);
// "structured_light/any+structured_light/real", "defaults" when none applies.
std::string PresetName(const core::DepthModel& model);

// The defaults, the presets of the model and the model's own settings.
PipelineOptions OptionsForDepthModel(const core::DepthModel& model);

// The options a run uses: OptionsForDepthModel(model), then `overrides`, a
// flat {"detect.<path>": value} object (from --set; values as JSON or as
// text). Throws InputError naming an unknown key or a value out of range.
PipelineOptions ResolveOptions(const core::DepthModel& model, const nlohmann::json& overrides);
// Every option, flat {"detect.<path>": value} (what detections.json records).
nlohmann::json OptionsToJson(const PipelineOptions& options);
// What detections.json records of a run's configuration: "depth_model",
// "preset" (PresetName) and "options" (OptionsToJson, every option used).
nlohmann::json DetectionConfigJson(const core::DepthModel& model, const PipelineOptions& options);
// Applies a flat record (a detections.json "options" block) over `base`.
// Throws InputError naming `where` and the key.
PipelineOptions OptionsFromJson(const nlohmann::json& record, const std::string& where,
                                PipelineOptions base);

}  // namespace wheelsight::detect
