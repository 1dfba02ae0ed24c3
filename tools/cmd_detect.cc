// wheelsight detect --sequence SEQ --out DET [--intrinsics fx,fy,cx,cy]
//                   [--depth-model FILE.json] [--options DET/detections.json] [--set detect.K=V ...]:
// runs the detection pipeline (detect::Pipeline) over every frame of a
// sequence folder or a plain TUM RGB-D folder and writes the detections
// folder (frames.jsonl, ground/<ts>.png, top_down/<ts>.png, detections.json).
// The options are the preset of the sequence's depth model (detect/presets.h),
// or every option recorded in an earlier detections.json (--options, which
// also brings its depth model), then each --set.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/sequence.h"
#include "core/statistics.h"
#include "detect/detections_io.h"
#include "core/file_io.h"
#include "detect/pipeline.h"
#include "detect/presets.h"
#include "tools/command.h"
#include "tools/sensor_flags.h"

namespace wheelsight::tools {
namespace {

struct DetectFlags {
  std::string sequence;
  std::string out;
  std::string intrinsics;
  std::string sensor;  // a sensor name whose depth model replaces the sequence's (older usage)
  std::string depth_model;  // FILE.json: replaces the sequence's depth model
  std::string options;      // an earlier detections.json: its options (and depth model)
  std::vector<std::string> settings;  // --set detect.<name>=value
};

// "fx,fy,cx,cy" -> a 640x480 TUM camera.
core::PinholeCamera ParseIntrinsics(const std::string& text) {
  std::vector<double> values;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    try {
      size_t used = 0;
      const double value = std::stod(item, &used);
      if (used != item.size()) throw std::invalid_argument(item);
      values.push_back(value);
    } catch (const std::exception&) {
      core::ThrowInputError("--intrinsics", "'" + item + "' is not a number (expected fx,fy,cx,cy)");
    }
  }
  if (values.size() != 4) core::ThrowInputError("--intrinsics", "expected 4 numbers fx,fy,cx,cy, got " + std::to_string(values.size()));
  core::PinholeCamera camera;  // TUM: 640x480
  camera.fx = values[0];
  camera.fy = values[1];
  camera.cx = values[2];
  camera.cy = values[3];
  camera.Validate("--intrinsics");
  return camera;
}

int Run(const DetectFlags& flags, const GlobalFlags& global) {
  std::optional<core::PinholeCamera> intrinsics;
  if (!flags.intrinsics.empty()) intrinsics = ParseIntrinsics(flags.intrinsics);
  core::SequenceReader sequence(flags.sequence, intrinsics);
  if (intrinsics && !sequence.IsTum()) {
    core::ThrowInputError("--intrinsics", "only applies to a plain TUM folder; " + flags.sequence +
                                              " has a sequence.json with its own calibration");
  }
  const std::string sensor = !flags.sensor.empty() ? flags.sensor : (sequence.IsTum() ? "tum" : sequence.manifest().sensor);
  // The depth model: the sequence's, or --sensor's, --options' or --depth-model's (last wins).
  core::DepthModel model = DepthModelFor(sequence, flags.sensor);
  std::optional<detect::PipelineOptions> recorded;
  if (!flags.options.empty()) {
    const nlohmann::json j = core::ReadJsonFile(flags.options);
    if (!j.is_object() || !j.contains("options")) {
      core::ThrowInputError(flags.options, "has no \"options\" block (a detections.json written by detect, run or live)");
    }
    recorded = detect::OptionsFromJson(j.at("options"), flags.options, detect::PipelineOptions());
    if (j.contains("depth_model")) model = core::LoadDepthModel(flags.options);
  }
  if (!flags.depth_model.empty()) model = core::LoadDepthModel(flags.depth_model);
  sequence.SetDepthModel(model);
  const nlohmann::json overrides = DetectOverrides(flags.settings, true);
  const detect::PipelineOptions options = recorded ? detect::OptionsFromJson(overrides, "--set", *recorded)
                                                   : detect::ResolveOptions(model, overrides);
  detect::Pipeline pipeline(options);
  detect::DetectionsWriter writer(flags.out);
  int with_plane = 0, with_obstacle = 0;
  std::vector<double> total_ms;
  for (int i = 0; i < sequence.size(); ++i) {
    const core::Frame frame = sequence.ReadFrame(i);
    const detect::Detections detections = pipeline.Process(frame);
    with_plane += detections.ground_plane.has_value();
    with_obstacle += detections.nearest_obstacle_m.has_value();
    total_ms.push_back(detections.timing_ms.at("total"));
    writer.Write(detections);
    if (!global.quiet && (i + 1) % 50 == 0) std::fprintf(stderr, "detect: %d/%d frames\n", i + 1, sequence.size());
  }
  nlohmann::json summary = detect::DetectionConfigJson(model, options);
  summary["sensor"] = sensor;
  summary["frames_in_sequence"] = sequence.size();
  writer.Finish(summary);
  std::printf("detect: %d frames (%s), ground plane in %d, obstacle in the corridor in %d, median %.1f ms/frame -> %s\n",
              sequence.size(), sensor.c_str(), with_plane, with_obstacle, total_ms.empty() ? 0.0 : core::UpperMedian(&total_ms), flags.out.c_str());
  return 0;
}

CommandRegistrar detect_registrar(Command{
    "detect", "Run the detection pipeline over a sequence (or plain TUM folder) into a detections folder",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<DetectFlags>();
      app->add_option("--sequence", flags->sequence, "Sequence folder or plain TUM RGB-D folder")->required();
      app->add_option("--out", flags->out, "Detections folder to write")->required();
      app->add_option("--intrinsics", flags->intrinsics,
                      "TUM folders: fx,fy,cx,cy of the depth camera (default 525,525,319.5,239.5)");
      app->add_option("--sensor", flags->sensor,
                      "Take the depth model of this sensor name (ideal, kinect_v1, bumblebee2, tum, stereo, ...) "
                      "instead of the sequence's");
      app->add_option("--depth-model", flags->depth_model,
                      "Depth model JSON (core::DepthModel; or a sequence.json / detections.json holding one) "
                      "instead of the sequence's: picks the preset, the depth noise and the frame rate");
      app->add_option("--options", flags->options,
                      "An earlier detections.json: run with every option it records (and its depth model)");
      app->add_option("--set", flags->settings,
                      "Detection option detect.<name>=value (repeatable; `wheelsight options` lists them)");
      return [flags, global] { return Run(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
