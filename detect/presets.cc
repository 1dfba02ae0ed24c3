#include "detect/presets.h"

#include <nlohmann/json.hpp>

#include "core/check.h"
#include "core/options.h"
#include "detect/pipeline.h"

namespace wheelsight::detect {

const std::vector<Preset>& Presets() {
  using core::DepthModality;
  static const std::vector<Preset> presets = {
      {DepthModality::kStructuredLight,
       Calibration::kAny,
       "structured_light/any",
       {
           // Drop-offs from depth only (the seed's Kinect variant used the
           // depth mask, not ridge lines on the colour image).
           {"detect.hazards.drop_off.lines", "false"},
           // The frontier trusts the floor to 4.0 m of depth: with the
           // imager's data-sheet noise the simulated Kinect reads a floor
           // to 4.46 m at 0.9 m / -20 deg (docs/sensors/kinect.md "Floor
           // range"; a real one to 6.7 m), less on darker floors and lower
           // mounts. Chosen on the random training worlds over 3.3 / 3.7 /
           // 4.0 (docs/detect.md "Kinect drop-offs past 3 m").
           {"detect.hazards.drop_off.frontier_options.floor_visible_max_depth_m", "4.0"},
           // ... but a lip with nothing returned beyond needs silent rows
           // where a surface sloping down by 2.8 deg would still be seen
           // (about the old 3.3 m reach): past 3 m the shipped ramp's dark
           // rubber (IR albedo 0.08) returns nothing, and silence past its
           // top edge is no drop. Depth cannot tell a dark surface from a
           // void there; the floor's slope before the lip does not either
           // (level: the ramp returns nothing at all). docs/detect.md.
           {"detect.hazards.drop_off.frontier_options.no_return_ramp_deg", "2.8"},
           // Silence past a lip line seen along the view is a side wall at
           // grazing incidence, not a drop.
           {"detect.hazards.drop_off.frontier_options.no_return_min_view_angle_deg", "30"},
           // A reading below the floor brackets a lip past the floor's range.
           {"detect.hazards.drop_off.frontier_options.bracket_max_m", "0.3"},
           // Lips extended by the 9x9 matcher's half window.
           {"detect.hazards.drop_off.frontier_options.lip_extension_px", "4"},
           // Door edges: the 9x9 correlation window, shiftable by 1 px
           // (sensors/kinect_block_matcher.h), fattens the wall by about 4 - 1 px.
           {"detect.hazards.door.edge_fattening_px", "3.0"},
       }},
      {DepthModality::kStructuredLight,
       Calibration::kReal,
       "structured_light/real",
       {
           // A real device's systematic depth distortion bends the floor by
           // several cm towards the image edges (Smisek et al. 2011; Herrera
           // et al. 2012), beyond the simulated sensor's random noise.
           {"detect.ground_classifier.height_threshold_m", "0.05"},
           {"detect.ground_plane.inlier_threshold_m", "0.03"},
           // With a 5 cm band the slope test is what keeps furniture feet off
           // the floor: every candidate is tested (TUM's desk and chairs,
           // NYU's box and table; docs/detect.md).
           {"detect.ground_classifier.slope_keep_height_m", "0.0"},
           // Real holes sit at object edges: a plain opening (the
           // hole-tolerant one left slivers on TUM's desk).
           {"detect.ground_classifier.opening_ignores_holes", "false"},
       }},
      {DepthModality::kPassiveStereo,
       Calibration::kAny,
       "passive_stereo/any",
       {
           // Noisier depth: a wider inlier band for the plane fit.
           {"detect.ground_plane.inlier_threshold_m", "0.03"},
           // The truth's ground band is 2 cm (a 5 deg ramp's foot); the
           // stereo height noise is below 1 cm within 3 m, the noise term
           // widens it beyond (docs/detect.md).
           {"detect.ground_classifier.height_threshold_m", "0.02"},
           // Window matching puts the floor's disparity on the untextured
           // wall base (foreground fattening): the edge test removes it.
           {"detect.ground_classifier.untextured_edge_test", "true"},
           {"detect.ground_classifier.slope_keep_height_m", "0.0"},
           // Mismatch blobs flicker at near-constant disparity: nothing
           // unconfirmed is reported (ObstacleTemporalOptions).
           {"detect.obstacle_tracking.confirm_drop_without_history", "true"},
           // Door edges: block matching fattens the wall into the opening by
           // up to half its window (mask 11: 5 px); measured 2.5-3.5 px.
           {"detect.hazards.door.edge_fattening_px", "3.0"},
           // The matcher one period off on repetitive texture gives readings
           // sinking along the rays past a ramp's foot: the frontier's
           // beyond-shape test refuses them and only the frontier applies it,
           // so a drop-off needs a frontier member; the seed's ridge-line
           // variant then adds nothing but its cost (docs/hazards.md#stereo).
           {"detect.hazards.drop_off.frontier_options.beyond_shape", "true"},
           // ... from 6 rows past the first reading: the window (mask 11)
           // straddling a real lip smears the floor onto the lower level
           // over about half its width, a steep descent (70 stereo training
           // worlds: drop-off TP 31 -> 52%, docs/detect.md).
           {"detect.hazards.drop_off.frontier_options.beyond_skip_px", "6"},
           {"detect.hazards.drop_off.require_frontier", "true"},
           {"detect.hazards.drop_off.lines", "false"},
       }},
  };
  return presets;
}

std::vector<const Preset*> PresetsFor(const core::DepthModel& model) {
  std::vector<const Preset*> out;
  for (const Preset& p : Presets()) {
    if (p.modality != model.modality) continue;
    if (p.calibration == Calibration::kSimulated && !model.simulated) continue;
    if (p.calibration == Calibration::kReal && model.simulated) continue;
    out.push_back(&p);
  }
  return out;
}

std::string PresetName(const core::DepthModel& model) {
  std::string name;
  for (const Preset* p : PresetsFor(model)) name += (name.empty() ? "" : "+") + p->name;
  return name.empty() ? "defaults" : name;
}

PipelineOptions OptionsForDepthModel(const core::DepthModel& model) {
  PipelineOptions options;
  core::OptionRegistry registry("detect option");
  RegisterOptions("detect.", &options, &registry);
  for (const Preset* p : PresetsFor(model)) {
    for (const PresetSetting& s : p->settings) registry.Set(s.key, s.value);
  }
  // What the model decides: no reading beyond a floor edge is evidence of a
  // drop only where no return means "far" (an active sensor), not where it
  // means "no texture to match" (passive stereo).
  options.hazards.drop_off.frontier_options.no_return = model.no_return == core::NoReturnMeaning::kFar;
  // The same for a doorway: silence where a wall would answer is an opening.
  options.hazards.door.no_return_opening = model.no_return == core::NoReturnMeaning::kFar;
  // And for a drop-off held from an earlier frame: a silent ray beyond its lip went past it.
  options.hazards.memory.no_return_far = model.no_return == core::NoReturnMeaning::kFar;
  return options;
}

PipelineOptions ResolveOptions(const core::DepthModel& model, const nlohmann::json& overrides) {
  return OptionsFromJson(overrides, "--set", OptionsForDepthModel(model));
}

nlohmann::json OptionsToJson(const PipelineOptions& options) {
  PipelineOptions copy = options;
  core::OptionRegistry registry("detect option");
  RegisterOptions("detect.", &copy, &registry);
  return registry.ToJson();
}

nlohmann::json DetectionConfigJson(const core::DepthModel& model, const PipelineOptions& options) {
  return {{"depth_model", model}, {"preset", PresetName(model)}, {"options", OptionsToJson(options)}};
}

PipelineOptions OptionsFromJson(const nlohmann::json& record, const std::string& where, PipelineOptions base) {
  core::OptionRegistry registry(where + ": detect option");
  RegisterOptions("detect.", &base, &registry);
  registry.Apply(record);
  return base;
}

}  // namespace wheelsight::detect
