// The random suite, `wheelsight suite --random N [--random-first S0]`:
// scene seeds S0 .. S0+N-1 (scenes/random_scene.h) through every sensor.
// The scenes are generated into DIR/scenes/random_<seed>.{gltf,traj.json,
// describe.json}; the jobs are the suite's (jobs/suite.h), and each summary
// row carries what pooling needs (its world's type and drawn parameters,
// and its metrics.json blocks with their error samples), so that
// summary.json's "random" block and summary.html are computed from the rows
// alone: a merge of shards rewrites them byte for byte.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

namespace wheelsight::jobs {

struct RandomSuite {
  uint64_t first = 0;   // --random-first
  int count = 0;        // --random
  double fps = 10.0;    // trajectory frame rate of the generated worlds
};

// "random_<seed>", the seed zero-padded to 8 digits.
std::string RandomSceneName(uint64_t seed);

// Writes the world of `seed` into scenes_dir as NAME.gltf, NAME.traj.json
// and NAME.describe.json (each atomically). Returns the description.
nlohmann::json WriteRandomScene(uint64_t seed, double fps, const std::string& scenes_dir);

// The row members of a random-suite job: "random" (seed, type and the
// parameters the plots and the failure list use) and "pool" (the
// metrics.json blocks ground, camera, drop_off, stairs_up, door_open,
// obstacle, obstacle_all and error_samples).
nlohmann::json RandomRowExtras(const nlohmann::json& description, const nlohmann::json& metrics);

// summary.json's "random" block from the config and the rows: seed_first,
// count, per sensor and scene type the pooled metrics (plus "all"), and
// the failure list (the worst 20 scenes per metric and sensor).
nlohmann::json RandomSummaryBlock(const nlohmann::json& config, const nlohmann::json& rows);

// Pools metrics.json blocks (each an object with the six blocks and
// error_samples) into one set of blocks, as metrics.json pools frames:
// counts summed, rates recomputed, maxima of maxima, means weighted by
// their frames, p95 of the pooled samples.
nlohmann::json PoolMetricBlocks(const std::vector<const nlohmann::json*>& pools);

// summary.html: TP rate against true distance, edge angle, drop height,
// floor texture family and mount pitch, per sensor.
std::string RandomSummaryHtml(const nlohmann::json& config, const nlohmann::json& block, const nlohmann::json& rows);

}  // namespace wheelsight::jobs
