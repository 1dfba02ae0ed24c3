// wheelsight simulate: render a trajectory through a sensor into a sequence folder.
#include <cstdio>

#include "sensors/simulate.h"
#include "sim/trajectory.h"
#include "tools/command.h"
#include "tools/progress.h"
#include "tools/sensor_flags.h"

namespace wheelsight::tools {
namespace {

struct SimulateFlags {
  std::string trajectory, scene, out;
  SensorFlags sensor;
  uint64_t seed = 0;
  int frames = -1;
  bool no_ground_truth = false;
  StreamFlags streams;
};

std::function<int()> Setup(CLI::App* app, const GlobalFlags* global) {
  auto flags = std::make_shared<SimulateFlags>();
  app->add_option("--trajectory", flags->trajectory, "Trajectory file (JSON)")->required();
  app->add_option("--scene", flags->scene, "Scene (.gltf/.glb); overrides the trajectory's scene");
  AddSensorFlags(app, &flags->sensor, "ideal");
  app->add_option("--seed", flags->seed, "Random seed of the sensor noise")->capture_default_str();
  app->add_option("--frames", flags->frames, "Render at most N frames (default: all)");
  app->add_flag("--no-ground-truth", flags->no_ground_truth, "Do not write gt/ and groundtruth.txt");
  AddStreamFlags(app, &flags->streams);
  app->add_option("--out", flags->out, "Output sequence folder")->required();
  return [flags, global]() {
    RefuseDetectOverrides(flags->sensor, "simulate");
    const sim::Trajectory trajectory = sim::LoadTrajectory(flags->trajectory);
    sensors::SimulateOptions options;
    options.streams = flags->streams.Streams();
    options.png_compression = flags->streams.png_compression;
    options.scene_path = flags->scene;
    options.sensor = flags->sensor.sensor;
    options.sensor_options = flags->sensor.OptionsJson();
    options.seed = flags->seed;
    options.max_frames = flags->frames;
    options.write_ground_truth = !flags->no_ground_truth;
    ProgressBar progress("simulate", global->quiet);
    options.progress = [&progress](int done, int total) { progress.Update(done, total); };
    const sensors::SimulateResult result = sensors::Simulate(trajectory, options, flags->out);
    std::printf("simulated %d frames (%s) -> %s\n", result.frames, flags->sensor.sensor.c_str(),
                result.sequence_dir.c_str());
    return 0;
  };
}

const CommandRegistrar kRegistrar({"simulate", "Render a trajectory through a sensor into a sequence folder", Setup});

}  // namespace
}  // namespace wheelsight::tools
