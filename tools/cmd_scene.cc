// wheelsight scene build|build-suite|params: procedural glTF scenes and their
// trajectories (scenes/scene_builder.h; the suite is described in docs/scenes.md).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "core/check.h"
#include "scenes/random_scene.h"
#include "scenes/scene_builder.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct SceneBuildFlags {
  std::string type;
  std::vector<std::string> params;
  std::string out;
  std::string trajectory;
};

int RunBuild(const SceneBuildFlags& f, const GlobalFlags& global) {
  const scenes::SceneSpec spec = scenes::ParseSceneSpec(f.type, f.params);
  const scenes::BuiltScene built = scenes::BuildScene(spec);
  const scenes::WrittenScene written = scenes::WriteBuiltScene(built, f.out, f.trajectory);
  if (!global.quiet) {
    size_t triangles = 0;
    for (const auto& object : built.objects) triangles += object.triangles;
    std::printf("scene %s: %zu objects, %zu triangles, %zu hazards -> %s\n", scenes::SceneTypeName(built.type),
                built.objects.size(), triangles, built.hazards.size(), written.scene_path.c_str());
    for (const scenes::Hazard& h : built.hazards) {
      std::printf("  hazard %s: (%.3f, %.3f, %.3f) - (%.3f, %.3f, %.3f)\n", scenes::HazardTypeName(h.type), h.a.x(),
                  h.a.y(), h.a.z(), h.b.x(), h.b.y(), h.b.z());
    }
    if (!written.trajectory_path.empty()) {
      const auto& path = built.trajectory["path"];
      std::printf("trajectory: %zu keyframes, %.2f s -> %s\n", path.size(), path.back()["t"].get<double>(),
                  written.trajectory_path.c_str());
    }
  }
  return 0;
}

int RunBuildSuite(const std::string& out, const GlobalFlags& global) {
  const std::vector<scenes::WrittenScene> written = scenes::BuildSuite(out);
  if (!global.quiet) {
    for (const auto& w : written) std::printf("%s + %s\n", w.scene_path.c_str(), w.trajectory_path.c_str());
    std::printf("suite: %zu scenes -> %s\n", written.size(), out.c_str());
  }
  return 0;
}

struct SceneRandomFlags {
  uint64_t seed = 0;
  std::string type;
  std::string out;
  std::string trajectory;
  bool describe = false;
  double fps = 10.0;
  int texture_px = 256;
};

scenes::RandomSceneOptions RandomOptions(const SceneRandomFlags& f) {
  scenes::RandomSceneOptions options;
  options.seed = f.seed;
  options.fps = f.fps;
  options.texture_px = f.texture_px;
  if (!f.type.empty()) {
    scenes::RandomType type;
    if (!scenes::ParseRandomType(f.type, &type)) {
      std::string valid;
      for (scenes::RandomType t : scenes::AllRandomTypes()) valid += (valid.empty() ? "" : "|") + std::string(scenes::RandomTypeName(t));
      core::ThrowInputError("--type " + f.type, "unknown random world type (valid: " + valid + ")");
    }
    options.type = type;
  }
  return options;
}

int RunRandom(const SceneRandomFlags& f, const GlobalFlags& global) {
  const scenes::RandomSceneOptions options = RandomOptions(f);
  if (f.describe && f.out.empty()) {
    std::printf("%s\n", scenes::DescribeRandomScene(options).dump(2).c_str());
    return 0;
  }
  if (f.out.empty()) core::ThrowInputError("--out", "a scene path is required (or --describe alone)");
  const scenes::RandomScene scene = scenes::BuildRandomScene(options);
  const scenes::WrittenScene written = scenes::WriteBuiltScene(scene.built, f.out, f.trajectory);
  if (f.describe) {
    std::printf("%s\n", scene.description.dump(2).c_str());
  } else if (!global.quiet) {
    size_t triangles = 0;
    for (const auto& object : scene.built.objects) triangles += object.triangles;
    std::printf("random world %llu (%s): %zu objects, %zu triangles, %zu hazards -> %s\n",
                static_cast<unsigned long long>(scene.seed), scenes::RandomTypeName(scene.type),
                scene.built.objects.size(), triangles, scene.built.hazards.size(), written.scene_path.c_str());
    if (!written.trajectory_path.empty()) {
      const auto& path = scene.built.trajectory["path"];
      std::printf("trajectory: %zu keyframes, %.2f s -> %s\n", path.size(), path.back()["t"].get<double>(),
                  written.trajectory_path.c_str());
    }
  }
  return 0;
}

int RunParams(const std::string& type_name) {
  scenes::SceneType type;
  if (!scenes::ParseSceneType(type_name, &type)) {
    // Reuse the library's message listing the valid types.
    scenes::ParseSceneSpec(type_name, {});
  }
  std::printf("%-22s %10s %10s %12s  %s\n", "param", "default", "min", "max", "meaning");
  for (const scenes::SceneParam& p : scenes::SceneParams(type)) {
    std::printf("%-22s %10g %10g %12g  %s\n", p.name.c_str(), p.default_value, p.min_value, p.max_value, p.doc.c_str());
  }
  return 0;
}

CommandRegistrar scene_build_registrar(Command{
    "scene build", "Build a procedural glTF scene (and optionally its trajectory)",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<SceneBuildFlags>();
      app->add_option("--type", flags->type, "corridor|dropoff|stairs|door|clutter|ramp|drive")->required();
      app->add_option("--param", flags->params, "key=value (repeatable); see `wheelsight scene params --type T`");
      app->add_option("--out", flags->out, "Output .gltf")->required();
      app->add_option("--trajectory", flags->trajectory, "Also write the matching trajectory JSON here");
      return [flags, global] { return RunBuild(*flags, *global); };
    }});

CommandRegistrar scene_suite_registrar(Command{
    "scene build-suite", "Regenerate the shipped scene suite (scenes/suite)",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto out = std::make_shared<std::string>();
      app->add_option("--out", *out, "Output folder (e.g. scenes/suite)")->required();
      return [out, global] { return RunBuildSuite(*out, *global); };
    }});

CommandRegistrar scene_random_registrar(Command{
    "scene random", "Build a randomized indoor world (and its trajectory) from a seed; docs/random-worlds.md",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<SceneRandomFlags>();
      app->add_option("--seed", flags->seed, "World seed: the same seed gives the same bytes")->required();
      app->add_option("--type", flags->type,
                      "dropoff|curb|stairs_up|stairs_down|door|ramp|clutter|corridor|mixed (default: drawn from the seed)");
      app->add_option("--out", flags->out, "Output .gltf");
      app->add_option("--trajectory", flags->trajectory, "Also write the matching trajectory JSON here");
      app->add_flag("--describe", flags->describe, "Print the drawn parameters as JSON (alone: write nothing)");
      app->add_option("--fps", flags->fps, "Trajectory frame rate")->capture_default_str();
      app->add_option("--texture-px", flags->texture_px, "Texture edge length (power of two)")->capture_default_str();
      return [flags, global] { return RunRandom(*flags, *global); };
    }});

CommandRegistrar scene_params_registrar(Command{
    "scene params", "List a scene type's parameters with defaults and ranges",
    [](CLI::App* app, const GlobalFlags*) -> std::function<int()> {
      auto type = std::make_shared<std::string>();
      app->add_option("--type", *type, "corridor|dropoff|stairs|door|clutter|ramp|drive")->required();
      return [type] { return RunParams(*type); };
    }});

}  // namespace
}  // namespace wheelsight::tools
