// Renders a trajectory through a sensor into a sequence folder, with the
// exact ground truth of every frame.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "sensors/sensor.h"
#include "sim/trajectory.h"

namespace wheelsight::sensors {

struct SimulateOptions {
  std::string scene_path;       // overrides the trajectory's "scene" when set
  std::string sensor = "ideal";
  nlohmann::json sensor_options = nlohmann::json::object();
  uint64_t seed = 0;
  int max_frames = -1;          // -1 = the whole trajectory
  bool write_ground_truth = true;
  std::function<void(int done, int total)> progress;  // optional
};

struct SimulateResult {
  int frames = 0;
  std::string sequence_dir;
};

// Throws core::InputError for a bad trajectory, scene or sensor option.
SimulateResult Simulate(const sim::Trajectory& trajectory, const SimulateOptions& options,
                        const std::string& out_dir);

}  // namespace wheelsight::sensors
