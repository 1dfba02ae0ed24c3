#include "jobs/run_job.h"

#include <tbb/parallel_pipeline.h>

#include <algorithm>
#include <filesystem>
#include <memory>

#include "core/check.h"
#include "core/sequence.h"
#include "detect/detections_io.h"
#include "detect/presets.h"
#include "eval/ground_truth_reader.h"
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

// What detections.json records (the sequential DetectSequence writes the same).
json DetectionsSummary(const core::SequenceManifest& stored, const detect::PipelineOptions& options, int frames) {
  json summary = detect::DetectionConfigJson(stored.depth_model, options);
  summary["sensor"] = stored.sensor;
  summary["frames_in_sequence"] = frames;
  return summary;
}

// One frame through the pipelined job.
struct FrameJob {
  sensors::CapturedFrame captured;
  core::Frame stored;                        // as a reader of the files sees it
  eval::GroundTruthFrame truth;              // as the scorer reads gt/<ts>/
  core::Rigid3d world_from_cam;              // as groundtruth.txt holds it
  std::optional<core::EncodedFrame> frame_files;
  std::optional<sim::EncodedTruth> truth_files;
  detect::Detections detections;             // as the pipeline made them
  detect::EncodedDetections detection_files;
  detect::Detections stored_detections;      // as frames.jsonl and ground/ hold them
  eval::GroundCounts ground_counts;
};

// The pipelined job's frames: capture (in order) -> encode and convert (in
// parallel) -> write the sequence (in order) -> detect (in order) -> encode
// the detections and count the ground pixels (in parallel) -> write the
// detections and score (in order) -> the report's ego-motion diagnosis (in
// order, when `diagnoser` is given). Returns the metrics; finishes `writer`
// (when given) and `detections`.
eval::Metrics RunFramesPipelined(const sensors::Simulation& simulation, core::SequenceWriter* writer,
                                 const core::SequenceManifest& stored_manifest,
                                 const detect::PipelineOptions& pipeline_options, detect::DetectionsWriter* detections,
                                 const eval::EvaluateOptions& evaluate, int frames_in_flight,
                                 eval::EgoMotionDiagnoser* diagnoser, const std::function<void(int, int)>& progress) {
  const int total = simulation.frame_count();
  const auto [range_min_m, range_max_m] = eval::EvaluationRange(stored_manifest, evaluate, "sequence.json");
  const bool write_truth = writer && writer->Writes("gt");
  detect::Pipeline pipeline(pipeline_options);
  eval::MetricsAccumulator accumulator(evaluate, range_min_m, range_max_m);
  int next = 0;
  using Job = std::shared_ptr<FrameJob>;
  tbb::parallel_pipeline(
      static_cast<size_t>(std::max(1, frames_in_flight)),
      tbb::make_filter<void, Job>(tbb::filter_mode::serial_in_order,
                                  [&](tbb::flow_control& control) -> Job {
                                    if (next >= total) {
                                      control.stop();
                                      return nullptr;
                                    }
                                    auto job = std::make_shared<FrameJob>();
                                    job->captured = simulation.Capture(next++, /*truth=*/true);
                                    return job;
                                  }) &
          tbb::make_filter<Job, Job>(
              tbb::filter_mode::parallel,
              [&](Job job) {
                const sensors::CapturedFrame& c = job->captured;
                const std::string truth_json = c.truth->ToJson().dump(1) + "\n";
                job->stored = core::StoredFrame(c.frame, stored_manifest);
                job->world_from_cam = core::SequenceWriter::StoredPose(c.world_from_rig);
                job->truth = eval::GroundTruthFromJson(json::parse(truth_json), "gt.json");
                job->truth.depth_m = c.truth->depth_m;
                job->truth.class_id = c.truth->class_id;
                job->truth.ground_mask = c.truth->ground_mask;
                if (writer) job->frame_files = writer->Encode(c.frame);
                if (write_truth) job->truth_files = sim::EncodeGroundTruth(*c.truth, writer->png_compression());
                return job;
              }) &
          tbb::make_filter<Job, Job>(tbb::filter_mode::serial_in_order,
                                     [&](Job job) {
                                       if (!writer) return job;
                                       const sensors::CapturedFrame& c = job->captured;
                                       writer->Write(*job->frame_files);
                                       if (job->truth_files) {
                                         sim::WriteEncodedGroundTruth(writer->GroundTruthDir(c.timestamp_s),
                                                                      *job->truth_files);
                                         writer->WriteGroundTruthPose(c.timestamp_s, c.world_from_rig);
                                       }
                                       job->frame_files.reset();
                                       job->truth_files.reset();
                                       return job;
                                     }) &
          tbb::make_filter<Job, Job>(tbb::filter_mode::serial_in_order,
                                     [&](Job job) {
                                       job->detections = pipeline.Process(job->stored);
                                       return job;
                                     }) &
          tbb::make_filter<Job, Job>(
              tbb::filter_mode::parallel,
              [&](Job job) {
                job->detection_files = detect::DetectionsWriter::Encode(job->detections);
                // What the scorer reads back: the line's numbers through their text, the mask as is.
                job->stored_detections = detect::DetectionsFromJson(json::parse(job->detection_files.line),
                                                                    "frames.jsonl");
                job->stored_detections.ground_mask = job->detections.ground_mask;
                job->ground_counts = eval::CountGround(job->truth, eval::SensorDepth(job->stored),
                                                       job->stored_detections.ground_mask, range_min_m, range_max_m,
                                                       evaluate.boundary_band_px);
                return job;
              }) &
          tbb::make_filter<Job, Job>(tbb::filter_mode::serial_in_order,
                                     [&](Job job) {
                                       if (diagnoser) {
                                         diagnoser->Add(job->stored, job->truth, job->world_from_cam,
                                                        &job->stored_detections);
                                       }
                                       return job;
                                     }) &
          tbb::make_filter<Job, void>(tbb::filter_mode::serial_in_order, [&](const Job& job) {
            detections->Write(job->detection_files);
            eval::FrameInput frame;
            frame.timestamp_s = job->stored.timestamp_s;
            frame.truth = &job->truth;
            frame.world_from_cam = job->world_from_cam;
            frame.sensor_depth_m = eval::SensorDepth(job->stored);
            frame.detections = &job->stored_detections;
            frame.ground_counts = job->ground_counts;
            accumulator.Add(frame);
            if (progress) progress(job->captured.index + 1, total);
          }));
  if (writer) writer->Finish();
  detections->Finish(DetectionsSummary(stored_manifest, pipeline_options, total));
  eval::Metrics metrics = accumulator.Finish();
  metrics.sensor = stored_manifest.sensor;
  return metrics;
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
  writer.Finish(DetectionsSummary(sequence.manifest(), options, sequence.size()));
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
  // The marker files first: interrupted while removing, no folder of the old
  // run still claims to be complete.
  RemoveIfPresent(out / "report.html");
  RemoveIfPresent(out / "metrics.json");
  RemoveIfPresent(out / "detections" / "detections.json");
  RemoveIfPresent(out / "sequence" / "sequence.json");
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

  // The streams: the report reads depth and the truth from sequence/.
  std::set<std::string> streams = options.keep_sequence ? options.streams : core::MinimalStreams();
  const bool write_sequence = options.keep_sequence || options.write_report;
  if (options.write_report) {
    for (const char* needed : {"depth", "gt"}) {
      if (!streams.count(needed)) {
        core::ThrowInputError("--streams", std::string("the report reads '") + needed +
                                               "' from sequence/: add it, or write no report");
      }
    }
  }

  sensors::SimulateOptions simulate;
  simulate.scene_path = scene_path;
  simulate.sensor = result.sensor;
  simulate.sensor_options = options.sensor_options;
  simulate.seed = options.seed;
  simulate.max_frames = options.max_frames;
  simulate.write_ground_truth = true;
  simulate.streams = streams;
  simulate.png_compression = options.png_compression;
  if (options.pipelined) {
    const sensors::Simulation simulation(*trajectory, simulate);
    result.frames = simulation.frame_count();
    core::SequenceWriterOptions writer_options;
    writer_options.streams = streams;
    writer_options.png_compression = options.png_compression;
    std::optional<core::SequenceWriter> writer;
    if (write_sequence) writer.emplace(result.sequence_dir, simulation.manifest(), writer_options);
    const core::SequenceManifest stored = core::StoredManifest(simulation.manifest(), streams);
    detect::DetectionsWriter detections(result.detections_dir);
    std::function<void(int, int)> progress;
    if (options.progress) progress = [&](int done, int total) { options.progress("run", done, total); };
    // The report's ego-motion diagnosis runs alongside, on the frames in
    // memory, instead of decoding the written folders again afterwards.
    std::optional<eval::EgoMotionDiagnoser> diagnoser;
    if (options.write_report && options.report.ego_motion_diagnosis) {
      diagnoser.emplace(stored.sensor, pipeline_options, eval::EgoMotionDiagnosisOptions(), /*with_detections=*/true);
    }
    result.metrics = RunFramesPipelined(simulation, writer ? &*writer : nullptr, stored, pipeline_options, &detections,
                                        options.evaluate, options.frames_in_flight, diagnoser ? &*diagnoser : nullptr,
                                        progress);
    if (diagnoser) result.ego_motion_diagnosis = diagnoser->Finish();
  } else {
    if (options.progress) simulate.progress = [&](int done, int total) { options.progress("simulate", done, total); };
    result.frames = sensors::Simulate(*trajectory, simulate, result.sequence_dir).frames;
    std::function<void(int, int)> detect_progress;
    if (options.progress) detect_progress = [&](int done, int total) { options.progress("detect", done, total); };
    DetectSequence(result.sequence_dir, result.detections_dir, pipeline_options, detect_progress);
    EvaluateInput input;
    input.sequence_dir = result.sequence_dir;
    input.detections_dir = result.detections_dir;
    result.metrics = Evaluate(input, options.evaluate);
  }
  WriteMetricsJson(result.metrics_path, result.metrics, options.evaluate);

  // Report, last.
  if (options.write_report) {
    ReportInput report;
    report.sequence_dir = result.sequence_dir;
    report.detections_dir = result.detections_dir;
    report.metrics = &result.metrics;
    report.ego_motion_diagnosis = result.ego_motion_diagnosis;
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
  if (!options.keep_sequence) {
    RemoveIfPresent(out / "sequence");
    result.sequence_dir.clear();
  }
  return result;
}

}  // namespace wheelsight::jobs
