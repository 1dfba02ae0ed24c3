// The detection options the pipeline gets for a source reporting this name:
// the preset of its depth model (core::LegacyDepthModel, detect/presets.h).
#pragma once

#include <string>

#include "core/depth_model.h"
#include "detect/pipeline.h"
#include "detect/presets.h"

namespace wheelsight::detect {

inline PipelineOptions PresetFor(const std::string& sensor) {
  return OptionsForDepthModel(core::LegacyDepthModel(sensor, 525.0, 0.12, 30.0));
}

// The depth model of the hand-built frames of these tests: exact depth
// with the simulated Kinect's noise law (sigma_z = 1.425e-3 z^2) at 30 Hz,
// what the detection defaults were written against.
inline core::DepthModel TestDepthModel() {
  core::DepthModel m = core::TumDepthModel(525.0);
  m.simulated = true;
  return m;
}

}  // namespace wheelsight::detect
