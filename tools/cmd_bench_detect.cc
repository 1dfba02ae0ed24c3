// wheelsight bench detect --sequence SEQ [--frames N] [--threads T] [--json]:
// per-stage median milliseconds of the detection pipeline on a recorded
// sequence (frames read into memory first: no I/O in the figures), in frame
// order so the temporal prior works as in a run. The Detection I path is
// ground plane + floor frame + ground classification + obstacles (and their
// temporal memory) + top-down map (+ disparity cleanup on stereo); the
// Detection II path is lines + the three hazard detectors. Each is summed per
// frame, median reported.
#include <tbb/global_control.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/sequence.h"
#include "core/statistics.h"
#include "detect/pipeline.h"
#include "detect/presets.h"
#include "tools/command.h"
#include "tools/sensor_flags.h"

namespace wheelsight::tools {
namespace {

struct BenchDetectFlags {
  std::string sequence;
  std::string sensor;
  int frames = 30;
  int threads = 2;
  int repeats = 1;
  bool json = false;
};

int Run(const BenchDetectFlags& flags, const GlobalFlags& global) {
  if (flags.frames < 1) core::ThrowInputError("--frames", "must be at least 1");
  if (flags.threads < 1) core::ThrowInputError("--threads", "must be at least 1");
  if (flags.repeats < 1) core::ThrowInputError("--repeats", "must be at least 1");
  const core::SequenceReader reader(flags.sequence);
  if (reader.size() == 0) core::ThrowInputError(flags.sequence, "has no frames");
  const std::string sensor = !flags.sensor.empty() ? flags.sensor
                             : reader.IsTum()     ? std::string("tum")
                                                  : reader.manifest().sensor;
  std::vector<core::Frame> frames;
  for (int i = 0; i < std::min(flags.frames, reader.size()); ++i) frames.push_back(reader.ReadFrame(i));

  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(flags.threads));
  cv::setNumThreads(flags.threads);
  detect::PipelineOptions options = detect::OptionsForDepthModel(DepthModelFor(reader, flags.sensor));
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> path_ms, hazard_ms;
  bool stereo = false;
  for (int repeat = 0; repeat < flags.repeats; ++repeat) {
    detect::Pipeline pipeline(options);
    for (const core::Frame& frame : frames) {
      const detect::Detections d = pipeline.Process(frame);
      double path = 0.0, hazards = 0.0;
      for (const auto& [stage, ms] : d.timing_ms) {
        stage_ms[stage].push_back(ms);
        if (stage == "disparity_cleanup" || stage == "ground_plane" || stage == "floor_frame" ||
            stage == "ground_classification" || stage == "obstacles" || stage == "obstacle_temporal" ||
            stage == "top_down") {
          path += ms;
        }
        if (stage == "lines" || stage == "drop_off" || stage == "stairs_up" || stage == "doors") hazards += ms;
        if (stage == "disparity_cleanup") stereo = true;
      }
      path_ms.push_back(path);
      hazard_ms.push_back(hazards);
    }
  }
  const int width = frames.front().depth_camera.width, height = frames.front().depth_camera.height;
  const double budget_ms = stereo ? 30.0 : 15.0;
  const double path_median = core::UpperMedian(&path_ms);
  const double hazard_median = core::UpperMedian(&hazard_ms);
  constexpr double kHazardBudgetMs = 20.0;  // lines + the three hazard detectors (docs/detect.md, Benchmark)
  if (flags.json) {
    nlohmann::json j = {{"sequence", flags.sequence}, {"sensor", sensor}, {"frames", frames.size()},
                        {"repeats", flags.repeats}, {"threads", flags.threads}, {"width", width},
                        {"height", height}, {"stereo", stereo}, {"detection_i_path_median_ms", path_median},
                        {"detection_i_budget_ms", budget_ms},
                        {"detection_ii_path_median_ms", hazard_median}, {"detection_ii_budget_ms", kHazardBudgetMs}};
    for (auto& [stage, values] : stage_ms) j["stages_median_ms"][stage] = core::UpperMedian(&values);
    std::printf("%s\n", j.dump().c_str());
  } else {
    if (!global.quiet) {
      std::printf("%s: %zu frames x %d, %dx%d, sensor defaults '%s', %d threads\n", flags.sequence.c_str(),
                  frames.size(), flags.repeats, width, height, sensor.c_str(), flags.threads);
      for (auto& [stage, values] : stage_ms) std::printf("  %-22s %8.2f ms (median)\n", stage.c_str(), core::UpperMedian(&values));
    }
    std::printf("Detection I path (%s) median %.2f ms per frame (budget %.0f ms)\n",
                stereo ? "cleanup + plane + frame + classification + obstacles + obstacle memory + top-down"
                       : "plane + frame + classification + obstacles + obstacle memory + top-down",
                path_median, budget_ms);
    std::printf("Detection II path (lines + drop-offs + stairs + doors) median %.2f ms per frame (budget %.0f ms)\n",
                hazard_median, kHazardBudgetMs);
  }
  return 0;
}

CommandRegistrar bench_detect_registrar(Command{
    "bench detect", "Detection pipeline: per-stage median ms on a sequence",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<BenchDetectFlags>();
      app->add_option("--sequence", flags->sequence, "Sequence folder (or plain TUM folder)")->required();
      app->add_option("--sensor", flags->sensor, "Sensor name for the defaults (default: the manifest's)");
      app->add_option("--frames", flags->frames, "Frames read and processed (default 30)");
      app->add_option("--threads", flags->threads, "Worker threads (default 2)");
      app->add_option("--repeats", flags->repeats, "Passes over the frames (default 1)");
      app->add_flag("--json", flags->json, "Print JSON");
      return [flags, global] { return Run(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
