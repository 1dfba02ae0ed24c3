// The sensor flags shared by simulate, run, suite and study:
// --sensor NAME --mode physical|analytic --set key=value (repeatable).
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace wheelsight::tools {

struct SensorFlags {
  std::string sensor;
  std::string mode;
  std::vector<std::string> settings;   // "key=value"
  // The sensor options JSON ("mode" plus every --set); throws InputError on a malformed --set.
  nlohmann::json OptionsJson() const;
};

void AddSensorFlags(CLI::App* app, SensorFlags* flags, const std::string& default_sensor);

}  // namespace wheelsight::tools
