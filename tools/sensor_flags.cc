#include "tools/sensor_flags.h"

#include "core/check.h"

namespace wheelsight::tools {

nlohmann::json SensorFlags::OptionsJson() const {
  nlohmann::json options = nlohmann::json::object();
  if (!mode.empty()) options["mode"] = mode;
  for (const std::string& setting : settings) {
    const size_t eq = setting.find('=');
    if (eq == std::string::npos || eq == 0) core::ThrowInputError("--set " + setting, "expected key=value");
    // Values stay text; each sensor's option reader converts and range-checks them.
    options[setting.substr(0, eq)] = setting.substr(eq + 1);
  }
  return options;
}

void AddSensorFlags(CLI::App* app, SensorFlags* flags, const std::string& default_sensor) {
  flags->sensor = default_sensor;
  app->add_option("--sensor", flags->sensor, "Sensor model: ideal, kinect_v1, bumblebee2")->capture_default_str();
  app->add_option("--mode", flags->mode, "Sensor mode: physical (default) or analytic")
      ->check(CLI::IsMember({"physical", "analytic"}));
  app->add_option("--set", flags->settings, "Sensor parameter key=value (repeatable), e.g. --set ambient_ir=0.2");
}

}  // namespace wheelsight::tools
