// Renders a trajectory through a sensor into a sequence folder, with the
// exact ground truth of every frame. The capture (Simulation) is separate
// from the writing, so the main job (jobs/run_job.h) can detect and score
// the frames in memory while they are written.
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>

#include "core/sequence.h"
#include "scenes/scene.h"
#include "sensors/sensor.h"
#include "sim/ground_truth.h"
#include "sim/raycaster.h"
#include "sim/trajectory.h"

namespace wheelsight::sensors {

struct SimulateOptions {
  std::string scene_path;       // overrides the trajectory's "scene" when set
  std::string sensor = "ideal";
  nlohmann::json sensor_options = nlohmann::json::object();
  uint64_t seed = 0;
  int max_frames = -1;          // -1 = the whole trajectory
  bool write_ground_truth = true;
  // The streams written (core::ParseStreams): "gt" is dropped when
  // write_ground_truth is false. PNG compression of every image.
  std::set<std::string> streams = core::ParseStreams("all");
  int png_compression = core::kDefaultPngCompression;
  std::function<void(int done, int total)> progress;  // optional
};

struct SimulateResult {
  int frames = 0;
  std::string sequence_dir;
};

// One captured frame: the sensor's frame, its exact truth (when asked for)
// and the true pose of the depth camera.
struct CapturedFrame {
  int index = 0;
  double timestamp_s = 0.0;
  core::Rigid3d world_from_rig = core::Rigid3d::Identity();
  core::Frame frame;
  std::optional<sim::FrameTruth> truth;
};

// A trajectory through a sensor in a scene: the scene loaded, the sensor
// made, the ray-caster built, the manifest of the sequence it makes.
class Simulation {
 public:
  // Throws core::InputError for a bad trajectory, scene or sensor option
  // (before anything is written anywhere).
  Simulation(const sim::Trajectory& trajectory, const SimulateOptions& options);
  int frame_count() const { return frame_count_; }
  const Sensor& sensor() const { return *sensor_; }
  // The sequence's manifest (every stream of the sensor; the writer keeps
  // the selected ones). Its depth model runs at the trajectory's rate.
  const core::SequenceManifest& manifest() const { return manifest_; }
  // Frame i and, with `truth`, its exact truth. Deterministic in (seed, i);
  // uses the TBB pool inside; not to be called for two frames at once.
  CapturedFrame Capture(int i, bool truth) const;

 private:
  sim::Trajectory trajectory_;
  SimulateOptions options_;
  std::unique_ptr<scenes::Scene> scene_;
  std::unique_ptr<Sensor> sensor_;
  std::unique_ptr<sim::RayCaster> caster_;
  core::SequenceManifest manifest_;
  sim::GroundTruthOptions truth_options_;
  int frame_count_ = 0;
};

// Throws core::InputError for a bad trajectory, scene or sensor option.
SimulateResult Simulate(const sim::Trajectory& trajectory, const SimulateOptions& options,
                        const std::string& out_dir);

}  // namespace wheelsight::sensors
