// The sensor flags shared by simulate, run, suite and study:
// --sensor NAME --mode physical|analytic --set key=value (repeatable). A key
// with the "detect." prefix is a detection option (the option registry,
// `wheelsight options`), any other a sensor parameter.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "core/sequence.h"

namespace wheelsight::tools {

struct SensorFlags {
  std::string sensor;
  std::string mode;
  std::vector<std::string> settings;   // "key=value"
  // The sensor options JSON ("mode" plus every --set without the detect.
  // prefix); throws InputError on a malformed --set.
  nlohmann::json OptionsJson() const;
  // The detection overrides: every --set detect.<name>=value, flat.
  nlohmann::json DetectOverrides() const;
};

// The detect.* settings of `settings` ("key=value") as a flat object; with
// only_detect, any other key is refused (detect and live take no sensor
// parameters).
nlohmann::json DetectOverrides(const std::vector<std::string>& settings, bool only_detect);

// --streams LIST and --png-compression N (simulate, run, suite).
struct StreamFlags {
  std::string streams = "all";
  int png_compression = core::kDefaultPngCompression;
  std::set<std::string> Streams() const { return core::ParseStreams(streams); }
};
void AddStreamFlags(CLI::App* app, StreamFlags* flags);

// Refuses --set detect.* on a command that runs no detection.
void RefuseDetectOverrides(const SensorFlags& flags, const std::string& command);

// The depth model a command runs the pipeline with: the sequence's, or, for
// a --sensor NAME given to pick the defaults, that name's
// (core::LegacyDepthModel with the sequence's focal length, baseline, rate).
core::DepthModel DepthModelFor(const core::SequenceReader& reader, const std::string& sensor_override);

void AddSensorFlags(CLI::App* app, SensorFlags* flags, const std::string& default_sensor);

}  // namespace wheelsight::tools
