#include "jobs/run_job.h"

#include <algorithm>
#include <filesystem>

#include "core/check.h"
#include "core/sequence.h"
#include "detect/detections_io.h"
#include "detect/presets.h"
#include "scenes/scene_builder.h"
#include "sensors/sensor.h"
#include "sensors/simulate.h"
#include "sim/trajectory.h"

namespace wheelsight::jobs {
namespace fs = std::filesystem;
using json = nlohmann::json;
using eval::Evaluate;
using eval::EvaluateInput;
using eval::WriteMetricsJson;

namespace {

void RemoveIfPresent(const fs::path& path) {
  std::error_code ec;
  fs::remove_all(path, ec);
  if (ec) core::ThrowInputError(path.string(), "cannot remove the previous output: " + ec.message());
}

bool Registered(const std::string& sensor) {
  const std::vector<std::string> names = sensors::SensorNames();
  return std::find(names.begin(), names.end(), sensor) != names.end();
}

}  // namespace

std::string TrajectoryNextToScene(const std::string& scene_path) {
  const fs::path scene(scene_path);
  const std::string ext = scene.extension().string();
  if (ext != ".gltf" && ext != ".glb") return "";
  return (scene.parent_path() / (scene.stem().string() + ".traj.json")).string();
}

int DetectSequence(const std::string& sequence_dir, const std::string& detections_dir,
                   const detect::PipelineOptions& options, const std::function<void(int done, int total)>& progress) {
  const core::SequenceReader sequence(sequence_dir);
  detect::Pipeline pipeline(options);
  detect::DetectionsWriter writer(detections_dir);
  for (int i = 0; i < sequence.size(); ++i) {
    const core::Frame frame = sequence.ReadFrame(i);
    writer.Write(pipeline.Process(frame));
    if (progress) progress(i + 1, sequence.size());
  }
  nlohmann::json summary = detect::DetectionConfigJson(sequence.manifest().depth_model, options);
  summary["sensor"] = sequence.manifest().sensor;
  summary["frames_in_sequence"] = sequence.size();
  writer.Finish(summary);
  return writer.frame_count();
}

RunResult RunJob(const RunOptions& options) {
  if (options.out_dir.empty()) core::ThrowInputError("--out", "an output folder is required");
  std::string why;
  if (!options.evaluate.Check(&why)) core::ThrowInputError("evaluate options", why);
  if (!options.report.Check(&why)) core::ThrowInputError("report options", why);
  RunResult result;
  auto notice = [&](const std::string& text) {
    result.notices.push_back(text);
    if (options.notice) options.notice(text);
  };

  // The sensor: checked (options included) before anything is written.
  result.sensor = options.sensor;
  if (result.sensor.empty()) {
    result.sensor = kDefaultRunSensor;
    if (!Registered(kDefaultRunSensor)) {
      result.sensor = kFallbackRunSensor;
      result.sensor_fallback = true;
      notice(std::string("sensor ") + kDefaultRunSensor + " is not available in this build; using '" +
             kFallbackRunSensor + "' instead");
    }
  }
  // Throws InputError naming a bad option.
  const core::DepthModel depth_model = sensors::MakeSensor(result.sensor, options.sensor_options)->DescribeDepth();
  const detect::PipelineOptions pipeline_options =
      options.pipeline ? detect::OptionsFromJson(options.detect_overrides, "--set", *options.pipeline)
                       : detect::ResolveOptions(depth_model, options.detect_overrides);
  if (!pipeline_options.Check(&why)) core::ThrowInputError("pipeline options", why);

  const fs::path out(options.out_dir);
  result.sequence_dir = (out / "sequence").string();
  result.detections_dir = (out / "detections").string();
  result.metrics_path = (out / "metrics.json").string();

  // Scene and trajectory.
  std::string trajectory_path = options.trajectory_path;
  std::string scene_path = options.scene_path;
  if (trajectory_path.empty() && !scene_path.empty()) {
    trajectory_path = TrajectoryNextToScene(scene_path);
    if (trajectory_path.empty() || !fs::exists(trajectory_path)) {
      core::ThrowInputError("--trajectory", "required: the scene " + scene_path + " has no " +
                                                (trajectory_path.empty() ? "<name>.traj.json" : trajectory_path) +
                                                " next to it");
    }
  }
  std::optional<sim::Trajectory> trajectory;
  if (!trajectory_path.empty()) {
    trajectory = sim::LoadTrajectory(trajectory_path);
    if (scene_path.empty()) scene_path = trajectory->scene;
    if (scene_path.empty()) core::ThrowInputError(trajectory_path, "names no scene; pass --scene");
    if (!fs::exists(scene_path)) core::ThrowInputError(scene_path, "scene file not found");
  }

  // Old outputs go first, so nothing stale looks like part of this run.
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) core::ThrowInputError(options.out_dir, "cannot create the output folder: " + ec.message());
  RemoveIfPresent(out / "report.html");
  RemoveIfPresent(out / "metrics.json");
  RemoveIfPresent(out / "detections");
  RemoveIfPresent(out / "sequence");

  if (!trajectory) {
    RemoveIfPresent(out / "scene");
    const scenes::WrittenScene written = scenes::BuildDefaultScene((out / "scene").string());
    result.default_scene = true;
    scene_path = written.scene_path;
    trajectory_path = written.trajectory_path;
    trajectory = sim::LoadTrajectory(trajectory_path);
  }
  result.scene_path = scene_path;
  result.trajectory_path = trajectory_path;

  // Simulate.
  sensors::SimulateOptions simulate;
  simulate.scene_path = scene_path;
  simulate.sensor = result.sensor;
  simulate.sensor_options = options.sensor_options;
  simulate.seed = options.seed;
  simulate.max_frames = options.max_frames;
  simulate.write_ground_truth = true;
  if (options.progress) simulate.progress = [&](int done, int total) { options.progress("simulate", done, total); };
  result.frames = sensors::Simulate(*trajectory, simulate, result.sequence_dir).frames;

  // Detect.
  std::function<void(int, int)> detect_progress;
  if (options.progress) detect_progress = [&](int done, int total) { options.progress("detect", done, total); };
  DetectSequence(result.sequence_dir, result.detections_dir, pipeline_options, detect_progress);

  // Evaluate.
  EvaluateInput input;
  input.sequence_dir = result.sequence_dir;
  input.detections_dir = result.detections_dir;
  result.metrics = Evaluate(input, options.evaluate);
  WriteMetricsJson(result.metrics_path, result.metrics, options.evaluate);

  // Report, last.
  if (options.write_report) {
    ReportInput report;
    report.sequence_dir = result.sequence_dir;
    report.detections_dir = result.detections_dir;
    report.metrics = &result.metrics;
    report.evaluate = options.evaluate;
    report.title = "wheelsight run: " + fs::path(scene_path).stem().string() + " / " + result.sensor;
    // Paths as given (relative stays relative): the page holds no absolute path it did not receive.
    report.run_info = {{"scene", scene_path},
                       {"trajectory", trajectory_path},
                       {"sensor", result.sensor},
                       {"sensor options", options.sensor_options.dump()},
                       {"seed", options.seed},
                       {"detection preset", detect::PresetName(depth_model)}};
    if (!options.detect_overrides.empty()) report.run_info["detection overrides"] = options.detect_overrides.dump();
    if (result.default_scene) report.run_info["scene note"] = "the built-in default scene (40 cm drop-off corridor)";
    for (const std::string& n : result.notices) report.run_info["notice"] = n;
    result.report_path = (out / "report.html").string();
    WriteReport(report, options.report, result.report_path);
  }
  return result;
}

}  // namespace wheelsight::jobs
