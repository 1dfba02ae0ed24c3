// Helpers of the eval and jobs tests (tests/eval/, tests/jobs/): fresh
// temporary folders and small procedural scenes written to disk
// (scenes::BuildScene), so a job runs in seconds with the ideal sensor.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "scenes/scene_builder.h"

namespace wheelsight::eval::testing_util {

// metrics.json without its per-stage timings (measurements, not results).
inline nlohmann::json WithoutTiming(nlohmann::json metrics) {
  metrics.erase("timing_ms");
  return metrics;
}

inline std::string FreshDir(const std::string& name) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / ("ws_run_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A small scene of `type` as dir/name.gltf + dir/name.traj.json: short
// corridors, small textures, 10 fps, so the hazard is in view from the first frame.
inline scenes::WrittenScene WriteSmallScene(const std::string& dir, const std::string& name, scenes::SceneType type,
                                            std::map<std::string, double> params = {}) {
  scenes::SceneSpec spec;
  spec.type = type;
  spec.params = {{"tex_px", 64}, {"fps", 10}};
  if (type == scenes::SceneType::kDropOff || type == scenes::SceneType::kStairs || type == scenes::SceneType::kDoor ||
      type == scenes::SceneType::kRamp) {
    spec.params["length_m"] = 3.0;
  }
  for (const auto& [k, v] : params) spec.params[k] = v;
  const std::filesystem::path d(dir);
  return scenes::WriteBuiltScene(scenes::BuildScene(spec), (d / (name + ".gltf")).string(),
                                 (d / (name + ".traj.json")).string());
}

}  // namespace wheelsight::eval::testing_util
