// Randomized indoor worlds: `wheelsight scene random --seed S [--type T]`.
// Each seed gives one contract-compliant scene (docs/scene-format.md) with
// exact hazard annotations and a matching trajectory: a hall ending in a
// drop-off, a curb, stairs up or down, a ramp or a doorway; a cluttered room;
// an L-shaped corridor; or a mixed floor plan with several hazards. The
// geometry, textures, IR albedo, lighting, camera mount and the drive are
// all drawn from the seed; docs/random-worlds.md lists every range.
//
// Determinism: the same seed (and options) gives the same bytes on every
// platform. Draws use SplitMix64 (Steele, Lea & Flood, "Fast splittable
// pseudorandom number generators", OOPSLA 2014) with one stream per named
// group of parameters, so adding a draw to one group does not move another;
// no std:: distributions (their output is implementation-defined).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "scenes/scene_builder.h"

namespace wheelsight::scenes {

enum class RandomType { kDropOff, kCurb, kStairsUp, kStairsDown, kDoor, kRamp, kClutter, kCorridor, kMixed };
const char* RandomTypeName(RandomType type);  // "dropoff", "curb", "stairs_up", ...
bool ParseRandomType(const std::string& name, RandomType* out);
std::vector<RandomType> AllRandomTypes();
// The type a seed draws when none is given.
RandomType RandomTypeOfSeed(uint64_t seed);

// The floor and wall texture families.
const std::vector<std::string>& TextureFamilies();

struct RandomSceneOptions {
  uint64_t seed = 0;
  std::optional<RandomType> type;  // unset: drawn from the seed
  // Trajectory frame rate. The random suite samples the drives at 10 Hz to
  // keep thousands of scenes affordable; every time window of the detectors
  // is in seconds (core::DepthModel), so they hold at any rate.
  double fps = 10.0;
  int texture_px = 256;            // texture edge length, a power of two
  bool Check(std::string* why) const;
};

struct RandomScene {
  uint64_t seed = 0;
  RandomType type = RandomType::kDropOff;
  BuiltScene built;
  // Every drawn parameter (what --describe prints; the random suite's
  // failure list and plots read it): "seed", "type", "floor", "walls",
  // "mount", "lighting", "drive", "hazard" and "objects".
  nlohmann::json description;
};

// Builds the world of `options.seed`. Throws core::InputError for bad options.
RandomScene BuildRandomScene(const RandomSceneOptions& options);

// The description only (cheap: no textures or meshes are made; the same
// JSON as BuildRandomScene's).
nlohmann::json DescribeRandomScene(const RandomSceneOptions& options);

}  // namespace wheelsight::scenes
