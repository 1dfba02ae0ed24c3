// wheelsight run [--scene S.gltf] [--trajectory T.json] [--sensor kinect_v1|bumblebee2|ideal]
//                [--mode physical|analytic] [--set K=V ...] [--seed N] [--frames N] --out DIR
// Simulate + detect + evaluate + report (jobs::RunJob); with no scene, the
// built-in default (a corridor with a drop-off, Kinect).
#include <cstdio>

#include "eval/thesis_tables.h"
#include "jobs/run_job.h"
#include "tools/command.h"
#include "tools/progress.h"
#include "tools/sensor_flags.h"

namespace wheelsight::tools {
namespace {

struct RunFlags {
  std::string scene, trajectory, out;
  SensorFlags sensor;
  uint64_t seed = 0;
  int frames = -1;
  bool no_report = false;
  bool sequential = false;
  StreamFlags streams;
};

int Run(const RunFlags& flags, const GlobalFlags& global, const CLI::App& app) {
  jobs::RunOptions options;
  options.scene_path = flags.scene;
  options.trajectory_path = flags.trajectory;
  // An explicit --sensor is never replaced; the default may fall back (with a notice).
  options.sensor = app.count("--sensor") > 0 ? flags.sensor.sensor : "";
  options.sensor_options = flags.sensor.OptionsJson();
  options.detect_overrides = flags.sensor.DetectOverrides();
  options.seed = flags.seed;
  options.max_frames = flags.frames;
  options.out_dir = flags.out;
  options.write_report = !flags.no_report;
  options.streams = flags.streams.Streams();
  options.png_compression = flags.streams.png_compression;
  options.pipelined = !flags.sequential;
  options.notice = [](const std::string& text) { std::fprintf(stderr, "notice: %s\n", text.c_str()); };
  std::unique_ptr<ProgressBar> bar;
  std::string stage;
  options.progress = [&](const std::string& name, int done, int total) {
    if (name != stage) {
      bar.reset();
      bar = std::make_unique<ProgressBar>(name, global.quiet);
      stage = name;
    }
    bar->Update(done, total);
  };
  const jobs::RunResult result = jobs::RunJob(options);
  bar.reset();
  std::fputs(eval::ThesisTablesMarkdown(result.metrics, options.evaluate).c_str(), stdout);
  std::printf("\nrun: %d frames of %s through %s%s\n", result.frames, result.scene_path.c_str(), result.sensor.c_str(),
              result.sensor_fallback ? " (fallback)" : "");
  std::printf("sequence: %s\ndetections: %s\nmetrics: %s\n", result.sequence_dir.c_str(),
              result.detections_dir.c_str(), result.metrics_path.c_str());
  if (!result.report_path.empty()) std::printf("report: %s\n", result.report_path.c_str());
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "run", "Simulate, detect, evaluate and report one run (default: the built-in drop-off corridor, Kinect)",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<RunFlags>();
      app->add_option("--scene", flags->scene, "Scene (.gltf/.glb); default: the built-in drop-off corridor");
      app->add_option("--trajectory", flags->trajectory,
                      "Trajectory (JSON); default: <scene>.traj.json next to the scene");
      AddSensorFlags(app, &flags->sensor, jobs::kDefaultRunSensor);
      app->add_option("--seed", flags->seed, "Random seed of the sensor noise")->capture_default_str();
      app->add_option("--frames", flags->frames, "Run at most N frames (default: all)");
      app->add_flag("--no-report", flags->no_report, "Do not write report.html");
      AddStreamFlags(app, &flags->streams);
      app->add_flag("--sequential", flags->sequential,
                    "Simulate, then detect and evaluate from the written files (the reference the pipelined job "
                    "equals; slower)");
      app->add_option("--out", flags->out, "Output folder")->required();
      return [flags, global, app] { return Run(*flags, *global, *app); };
    }});

}  // namespace
}  // namespace wheelsight::tools
