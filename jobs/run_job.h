// The main job, `wheelsight run`: simulate a trajectory through a sensor
// (sensors::Simulation), run the detection pipeline over every frame
// (detect::Pipeline, writing the detections folder), score it against the
// exact truth (eval::MetricsAccumulator) and write the report.
//
// Pipelined (the default): capture, encoding, writing, detection and scoring
// of a sequence overlap through a bounded TBB pipeline on the one shared
// pool (a few frames in flight, so memory does not grow with the sequence);
// detection and scoring take the frames in memory exactly as a reader of
// the written files would see them (core::StoredFrame, the truth through
// gt.json's text), so every output equals the sequential run's: simulate to
// disk, detect from disk, evaluate from disk (RunOptions::pipelined false).
// Leaves, in out_dir:
//   scene/            only when no scene was given: the built-in default
//                     (scenes::BuildDefaultScene, the 40 cm drop-off corridor)
//   sequence/         the sequence folder (contract "Sequence folder")
//   detections/       the detections folder (contract "Detections folder")
//   metrics.json      eval::WriteMetricsJson
//   report.html       jobs::WriteReport (unless write_report is false)
// Each output is removed before the job starts and written completely
// (each writer finishes with its marker file), so an interrupted job never
// leaves a folder that looks complete: report.html (or metrics.json without a
// report) is written last.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/sequence.h"
#include "detect/pipeline.h"
#include "eval/ego_motion_diagnosis.h"
#include "eval/metrics.h"
#include "jobs/report.h"

namespace wheelsight::jobs {

// The sensor `run` uses when none is named (contract: the Kinect).
inline constexpr const char* kDefaultRunSensor = "kinect_v1";
// Used instead, with a notice, only while kinect_v1 is not registered.
inline constexpr const char* kFallbackRunSensor = "ideal";

struct RunOptions {
  // Scene (.gltf/.glb). "" = the trajectory's scene; with no trajectory
  // either, the built-in default scene is built into out_dir/scene/.
  std::string scene_path;
  // Trajectory (JSON). "" with a scene = <scene without extension>.traj.json
  // next to it (the suite's convention); it must exist.
  std::string trajectory_path;
  // Sensor name. "" = kDefaultRunSensor (kFallbackRunSensor, with a notice,
  // when that is not registered). A named sensor is never replaced.
  std::string sensor;
  // Sensor options (sensors::MakeSensor): "mode" and parameters by name.
  nlohmann::json sensor_options = nlohmann::json::object();
  uint64_t seed = 0;          // sensor noise seed
  int max_frames = -1;        // -1 = the whole trajectory
  std::string out_dir;        // required
  bool write_report = true;
  ReportOptions report;
  eval::EvaluateOptions evaluate;
  // Detection options; unset = the preset of the sensor's depth model
  // (detect::OptionsForDepthModel). detect_overrides (flat
  // {"detect.<name>": value}, --set detect.*) apply on top of either.
  std::optional<detect::PipelineOptions> pipeline;
  nlohmann::json detect_overrides = nlohmann::json::object();
  // The streams of sequence/ (core::ParseStreams) and their PNG compression.
  // The report reads the sequence: it needs depth and gt.
  std::set<std::string> streams = core::ParseStreams("all");
  int png_compression = core::kDefaultPngCompression;
  // false: sequence/ is not kept. It is written (minimal streams) only for
  // the report and removed after it; without a report nothing is written.
  bool keep_sequence = true;
  // false: the sequential job (simulate, then detect and evaluate from the
  // files), the reference the pipelined one is tested against.
  bool pipelined = true;
  // Frames in flight in the pipelined job (bounds its memory).
  int frames_in_flight = 4;
  // Progress ("run" for the pipelined job; "simulate", "detect" for the sequential one); optional.
  std::function<void(const std::string& stage, int done, int total)> progress;
  // Called with each notice as it happens (e.g. the sensor fallback); optional.
  std::function<void(const std::string& notice)> notice;
};

struct RunResult {
  std::string sensor;                  // the sensor used
  bool sensor_fallback = false;        // kFallbackRunSensor replaced kDefaultRunSensor
  std::vector<std::string> notices;
  std::string scene_path, trajectory_path;
  bool default_scene = false;          // the built-in default was built
  int frames = 0;
  std::string sequence_dir, detections_dir, metrics_path, report_path;  // report_path "" when not written
  eval::Metrics metrics;
  // The report's ego-motion diagnosis, when the pipelined run computed it.
  std::optional<eval::EgoMotionDiagnosis> ego_motion_diagnosis;
};

// Throws core::InputError for bad user input (scene, trajectory, sensor,
// options) before writing anything where possible, naming the file/field.
RunResult RunJob(const RunOptions& options);

// Runs the detection pipeline over every frame of a sequence folder into a
// detections folder (what `run` does between simulate and evaluate);
// detections.json records the depth model, the preset and every option.
// Returns the number of frames processed.
int DetectSequence(const std::string& sequence_dir, const std::string& detections_dir,
                   const detect::PipelineOptions& options,
                   const std::function<void(int done, int total)>& progress = {});

// The trajectory `run` uses for a scene given without one: <stem>.traj.json
// next to it ("" when the scene has no .gltf/.glb extension).
std::string TrajectoryNextToScene(const std::string& scene_path);

}  // namespace wheelsight::jobs
