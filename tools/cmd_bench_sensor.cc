// wheelsight bench sensor: capture throughput of one sensor model (the
// Sensor::Capture call alone: renders, image formation, matching; no truth,
// no file writing) at its own resolution, on a procedural corridor built into
// a temporary folder, along the first frames of the corridor's trajectory.
#include <tbb/task_arena.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/statistics.h"
#include "scenes/scene_builder.h"
#include "scenes/scene_loader.h"
#include "sensors/kinect_v1.h"
#include "sensors/sensor.h"
#include "sim/ground_truth.h"
#include "sim/trajectory.h"
#include "tools/command.h"
#include "tools/scratch_dir.h"
#include "tools/sensor_flags.h"

namespace wheelsight::tools {
namespace {

struct BenchSensorFlags {
  SensorFlags sensor;
  int frames = 20;
  int warmup = 2;
  bool json = false;
};

int Run(const BenchSensorFlags& flags, const GlobalFlags& global) {
  if (flags.frames < 1) core::ThrowInputError("--frames", "must be at least 1");
  if (flags.warmup < 0) core::ThrowInputError("--warmup", "must not be negative");
  RefuseDetectOverrides(flags.sensor, "bench sensor");
  const nlohmann::json sensor_options = flags.sensor.OptionsJson();
  const std::unique_ptr<sensors::Sensor> sensor = sensors::MakeSensor(flags.sensor.sensor, sensor_options);

  const ScratchDir scratch("bench-sensor");
  const std::filesystem::path& dir = scratch.path();
  const scenes::BuiltScene built = scenes::BuildScene(scenes::ParseSceneSpec("corridor", {}));
  const scenes::WrittenScene written =
      scenes::WriteBuiltScene(built, (dir / "corridor.gltf").string(), (dir / "corridor.traj.json").string());
  const scenes::Scene scene = scenes::LoadScene(written.scene_path);
  const sim::Trajectory trajectory = sim::LoadTrajectory(written.trajectory_path);
  const sim::RayCaster caster(scene);

  // The poses `wheelsight simulate` uses for the first frames (cycled when
  // more are asked for than the trajectory has).
  const int total = flags.warmup + flags.frames;
  std::vector<sensors::CaptureContext> contexts;
  for (int i = 0; i < total; ++i) {
    const int k = i % std::max(1, trajectory.FrameCount());
    const double t = trajectory.FrameTime(k);
    const Eigen::Vector3d base = trajectory.WorldFromBase(t).translation();
    sensors::CaptureContext context;
    context.caster = &caster;
    context.world_from_rig = trajectory.WorldFromCamera(t, sim::FloorHeightAt(caster, base.x(), base.z()));
    context.velocity_in_world = trajectory.BaseVelocity(t);
    context.timestamp_s = t;
    context.frame_index = i;
    contexts.push_back(context);
  }

  // The Kinect model also reports the time of each of its stages.
  const auto* kinect = dynamic_cast<const sensors::KinectV1Sensor*>(sensor.get());
  std::vector<nlohmann::json> stage_times;
  using Clock = std::chrono::steady_clock;
  std::vector<double> ms;
  for (int i = 0; i < total; ++i) {
    sensors::KinectStageTimes stages;
    const auto t0 = Clock::now();
    const core::Frame frame = kinect ? kinect->Capture(contexts[i], &stages) : sensor->Capture(contexts[i]);
    const auto t1 = Clock::now();
    if (kinect && i >= flags.warmup) stage_times.push_back(stages.ToJson());
    if (frame.depth_m.empty() && frame.disparity_px.empty()) {
      throw std::runtime_error("bench sensor: the sensor returned a frame without depth or disparity");
    }
    if (i >= flags.warmup) ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  double sum_ms = 0.0;
  for (double m : ms) sum_ms += m;
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  const size_t n = sorted.size();
  const double median_ms = core::Median(&ms);
  // Per-stage medians over the timed frames (ms; keys in alphabetical order).
  nlohmann::json stages_median = nlohmann::json::object();
  std::string stages_text;
  if (!stage_times.empty()) {
    for (const auto& item : stage_times.front().items()) {
      const std::string key = item.key();
      std::vector<double> values;
      for (const nlohmann::json& st : stage_times) values.push_back(st.at(key).get<double>());
      const double m = core::Median(&values);
      stages_median[key] = m;
      if (key != "total" && m > 0) {
        char text[96];
        std::snprintf(text, sizeof text, "%s%s %.1f", stages_text.empty() ? "" : ", ", key.c_str(), m);
        stages_text += text;
      }
    }
  }
  const double fps = 1000.0 * n / sum_ms;
  const core::PinholeCamera camera = sensor->DepthCamera();
  const std::string mode = sensor_options.value("mode", std::string("physical"));
  const int threads = tbb::this_task_arena::max_concurrency();
  if (flags.json) {
    nlohmann::json j = {{"sensor", sensor->Name()},
                              {"mode", mode},
                              {"width", camera.width},
                              {"height", camera.height},
                              {"frames", flags.frames},
                              {"fps", fps},
                              {"fps_from_median", 1000.0 / median_ms},
                              {"ms_per_frame_median", median_ms},
                              {"ms_per_frame_min", sorted.front()},
                              {"ms_per_frame_max", sorted.back()},
                              {"threads", threads}};
    if (kinect) j["stages_ms_median"] = stages_median;
    double load[3] = {0, 0, 0};
    if (getloadavg(load, 3) == 3) j["load_average_1min"] = load[0];
    std::printf("%s\n", j.dump().c_str());
  } else {
    if (!global.quiet) {
      std::printf("sensor %s (%s), %dx%d, corridor scene, %d frames after %d warm-up, %d threads\n",
                  sensor->Name().c_str(), mode.c_str(), camera.width, camera.height, flags.frames, flags.warmup,
                  threads);
    }
    std::printf("%.2f frames/s (mean), %.1f ms/frame median (min %.1f, max %.1f)\n", fps, median_ms, sorted.front(),
                sorted.back());
    if (!stages_text.empty()) std::printf("stages (median ms): %s\n", stages_text.c_str());
  }
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "bench sensor", "Sensor capture throughput (frames/s) on a procedural corridor",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<BenchSensorFlags>();
      AddSensorFlags(app, &flags->sensor, "ideal");
      app->add_option("--frames", flags->frames, "Timed frames (default 20)");
      app->add_option("--warmup", flags->warmup, "Untimed frames first (default 2)");
      app->add_flag("--json", flags->json, "Print JSON");
      return [flags, global] { return Run(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
