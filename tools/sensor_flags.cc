#include "tools/sensor_flags.h"

#include "core/check.h"

namespace wheelsight::tools {
namespace {

constexpr const char* kDetectPrefix = "detect.";

// "key=value" -> (key, value); throws InputError naming the setting.
std::pair<std::string, std::string> SplitSetting(const std::string& setting) {
  const size_t eq = setting.find('=');
  if (eq == std::string::npos || eq == 0) core::ThrowInputError("--set " + setting, "expected key=value");
  return {setting.substr(0, eq), setting.substr(eq + 1)};
}

bool IsDetectKey(const std::string& key) { return key.rfind(kDetectPrefix, 0) == 0; }

}  // namespace

nlohmann::json DetectOverrides(const std::vector<std::string>& settings, bool only_detect) {
  nlohmann::json overrides = nlohmann::json::object();
  for (const std::string& setting : settings) {
    const auto [key, value] = SplitSetting(setting);
    if (IsDetectKey(key)) {
      // Values stay text; the option registry converts and range-checks them.
      overrides[key] = value;
    } else if (only_detect) {
      core::ThrowInputError("--set " + setting, "this command takes detection options only (detect.<name>=value)");
    }
  }
  return overrides;
}

void AddStreamFlags(CLI::App* app, StreamFlags* flags) {
  app->add_option("--streams", flags->streams,
                  "Streams written: all, minimal (what detection and scoring need: depth, depth_registered, rgb, "
                  "left, disparity, gt) or a comma list of depth, depth_registered, rgb, raw, ir, left, right, "
                  "disparity, gt")
      ->capture_default_str();
  app->add_option("--png-compression", flags->png_compression,
                  "PNG deflate level: 0 (stored) .. 9 (smallest); -1 = the default")
      ->check(CLI::Range(-1, 9))
      ->capture_default_str();
}

void RefuseDetectOverrides(const SensorFlags& flags, const std::string& command) {
  const nlohmann::json overrides = flags.DetectOverrides();
  if (!overrides.empty()) {
    core::ThrowInputError("--set " + overrides.begin().key(), command + " runs no detection; detect.* options "
                                                                        "apply to detect, run, suite, study and live");
  }
}

core::DepthModel DepthModelFor(const core::SequenceReader& reader, const std::string& sensor_override) {
  const core::DepthModel& m = reader.manifest().depth_model;
  if (sensor_override.empty()) return m;
  return core::LegacyDepthModel(sensor_override, m.focal_px, m.baseline_m, m.frame_rate_hz);
}

nlohmann::json SensorFlags::OptionsJson() const {
  nlohmann::json options = nlohmann::json::object();
  if (!mode.empty()) options["mode"] = mode;
  for (const std::string& setting : settings) {
    const auto [key, value] = SplitSetting(setting);
    // Values stay text; each sensor's option reader converts and range-checks them.
    if (!IsDetectKey(key)) options[key] = value;
  }
  return options;
}

nlohmann::json SensorFlags::DetectOverrides() const { return tools::DetectOverrides(settings, false); }

void AddSensorFlags(CLI::App* app, SensorFlags* flags, const std::string& default_sensor) {
  flags->sensor = default_sensor;
  app->add_option("--sensor", flags->sensor, "Sensor model: ideal, kinect_v1, bumblebee2")->capture_default_str();
  app->add_option("--mode", flags->mode, "Sensor mode: physical (default) or analytic")
      ->check(CLI::IsMember({"physical", "analytic"}));
  app->add_option("--set", flags->settings,
                  "key=value (repeatable): a sensor parameter (--set ambient_ir=0.2) or, with the detect. prefix, a "
                  "detection option (--set detect.ground_plane.inlier_threshold_m=0.03); `wheelsight options` lists them");
}

}  // namespace wheelsight::tools
