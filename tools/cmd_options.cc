// wheelsight options [--sensor S] [--mode M] [--depth-model FILE.json] [--json]:
// every option that can be set by name, with its value, unit, range and doc.
// The detection options (detect.<path>, set with --set on detect, run,
// suite, live; swept by study) are shown with the values of the preset that
// applies to the depth model of S (or of FILE), the defaults without either;
// with --sensor, the sensor's own parameters follow.
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include "core/check.h"
#include "core/options.h"
#include "detect/pipeline.h"
#include "detect/presets.h"
#include "sensors/sensor.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct OptionsFlags {
  std::string sensor, mode, depth_model;
  bool json = false;
};

std::string RangeText(const core::OptionInfo& o) {
  std::ostringstream out;
  switch (o.type) {
    case core::OptionType::kInt:
    case core::OptionType::kDouble: out << "[" << o.min << ", " << o.max << "]"; break;
    case core::OptionType::kEnum:
    case core::OptionType::kString: out << core::JoinChoices(o.choices); break;
    case core::OptionType::kBool: out << "true|false"; break;
    case core::OptionType::kUInt64: out << ">= 0"; break;
  }
  return out.str();
}

nlohmann::json InfoJson(const core::OptionInfo& o) {
  nlohmann::json j = {{"name", o.name}, {"type", core::ToString(o.type)}, {"value", o.value}, {"unit", o.unit},
                      {"doc", o.doc}};
  // Inclusive; an unbounded end (e.g. ambient_ir's [0, inf]) is null, as JSON has no infinity.
  if (o.type == core::OptionType::kInt || o.type == core::OptionType::kDouble) j["range"] = {o.min, o.max};
  if (!o.choices.empty()) j["choices"] = o.choices;
  return j;
}

void PrintTable(const std::string& title, const std::vector<core::OptionInfo>& list) {
  std::printf("%s (%zu)\n", title.c_str(), list.size());
  for (const core::OptionInfo& o : list) {
    std::printf("  %s = %s%s%s  %s\n      %s\n", o.name.c_str(), o.value.dump().c_str(), o.unit.empty() ? "" : " ",
                o.unit.c_str(), RangeText(o).c_str(), o.doc.c_str());
  }
}

int Run(const OptionsFlags& flags) {
  std::optional<core::DepthModel> model;
  std::vector<core::OptionInfo> sensor_options;
  if (!flags.sensor.empty()) {
    nlohmann::json sensor_json = nlohmann::json::object();
    if (!flags.mode.empty()) sensor_json["mode"] = flags.mode;
    model = sensors::MakeSensor(flags.sensor, sensor_json)->DescribeDepth();
    sensor_options = sensors::SensorOptionInfo(flags.sensor, sensor_json);
  }
  if (!flags.depth_model.empty()) model = core::LoadDepthModel(flags.depth_model);
  detect::PipelineOptions options = model ? detect::OptionsForDepthModel(*model) : detect::PipelineOptions();
  core::OptionRegistry registry("detect option");
  detect::RegisterOptions("detect.", &options, &registry);
  const std::string preset = model ? detect::PresetName(*model) : "defaults";
  if (flags.json) {
    nlohmann::json out = {{"preset", preset}, {"detect", nlohmann::json::array()}};
    if (model) out["depth_model"] = *model;
    for (const core::OptionInfo& o : registry.List()) out["detect"].push_back(InfoJson(o));
    if (!flags.sensor.empty()) {
      out["sensor"] = {{"name", flags.sensor}, {"options", nlohmann::json::array()}};
      for (const core::OptionInfo& o : sensor_options) out["sensor"]["options"].push_back(InfoJson(o));
    }
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  PrintTable("detection options, preset " + preset + " (--set detect.<name>=value)", registry.List());
  if (!flags.sensor.empty()) {
    std::printf("\n");
    PrintTable("sensor " + flags.sensor + " parameters (--set <name>=value)", sensor_options);
  }
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "options", "List every option settable by name: detection options and a sensor's parameters",
    [](CLI::App* app, const GlobalFlags*) -> std::function<int()> {
      auto flags = std::make_shared<OptionsFlags>();
      app->add_option("--sensor", flags->sensor,
                      "Show the preset of this sensor's depth model, and its parameters (ideal, kinect_v1, bumblebee2)");
      app->add_option("--mode", flags->mode, "Sensor mode: physical or analytic")
          ->check(CLI::IsMember({"physical", "analytic"}));
      app->add_option("--depth-model", flags->depth_model,
                      "Show the preset of this depth model (JSON; or a sequence.json / detections.json)");
      app->add_flag("--json", flags->json, "Print JSON instead of the table");
      return [flags] { return Run(*flags); };
    }});

}  // namespace
}  // namespace wheelsight::tools
