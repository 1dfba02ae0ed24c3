// wheelsight study --sweep PARAM=FROM:TO:STEPS [--sweep ...] --metric NAME [--metric ...]
//                  [--sensors ...] [--scenes DIR] [--frames N] [--mode ...] [--shard i/N | --shard auto [--shard-count N]] --out DIR
#include <cstdio>

#include "jobs/study.h"
#include "tools/command.h"
#include "tools/progress.h"
#include "tools/sensor_flags.h"

namespace wheelsight::tools {
namespace {

struct StudyFlags {
  std::vector<std::string> sweeps, metrics;
  std::vector<std::string> sensors = {"kinect_v1", "bumblebee2"};
  std::vector<std::string> scene_names;
  std::string scenes = "scenes/suite", shard, out, mode;
  int shard_count = 0;  // --shard-count (with --shard auto)
  std::vector<std::string> settings;
  int frames = -1;
  uint64_t seed = 0;
};

int RunStudyCommand(const StudyFlags& flags, const GlobalFlags& global) {
  jobs::StudyOptions options;
  for (const std::string& s : flags.sweeps) options.sweeps.push_back(jobs::ParseSweep(s));
  options.metrics = flags.metrics;
  options.suite.sensors = flags.sensors;
  options.suite.scenes_dir = flags.scenes;
  options.suite.scene_names = flags.scene_names;
  options.suite.max_frames = flags.frames;
  SensorFlags sensor;
  sensor.mode = flags.mode;
  sensor.settings = flags.settings;
  options.suite.sensor_options = sensor.OptionsJson();
  options.suite.detect_overrides = sensor.DetectOverrides();
  options.suite.seed = flags.seed;
  options.suite.shard = jobs::ParseShardFlags(flags.shard, flags.shard_count);
  options.suite.notice = [](const std::string& text) { std::fprintf(stderr, "notice: %s\n", text.c_str()); };
  ProgressBar bar("study", global.quiet);
  options.suite.progress = [&](const std::string& id, int done, int total) {
    bar.Update(done, total);
    if (!global.quiet && !id.empty()) std::fprintf(stderr, "\rstudy: job %d/%d %s\n", done + 1, total, id.c_str());
  };
  const jobs::StudyResult result = jobs::RunStudy(options, flags.out);
  std::printf("study: %zu of %d jobs%s -> %s, %s\n", result.rows.size(), result.jobs_total,
              options.suite.shard.IsWhole() ? "" : (" (shard " + std::to_string(options.suite.shard.index) + "/" + std::to_string(options.suite.shard.count) + ")").c_str(), result.csv_path.c_str(),
              result.html_path.c_str());
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "study", "Sweep sensor parameters over the suite; metrics as CSV and SVG plots",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<StudyFlags>();
      app->add_option("--sweep", flags->sweeps, "PARAM=FROM:TO:STEPS, a numeric sensor parameter (repeatable)")
          ->required();
      app->add_option("--metric", flags->metrics, "metrics.json path, e.g. drop_off.tp_rate (repeatable)")
          ->required();
      app->add_option("--sensors", flags->sensors, "Sensors, comma-separated")->delimiter(',')->capture_default_str();
      app->add_option("--scenes", flags->scenes, "Scene folder (NAME.gltf + NAME.traj.json)")->capture_default_str();
      app->add_option("--scene-names", flags->scene_names, "Only these scenes of the folder (comma-separated)")
          ->delimiter(',');
      app->add_option("--frames", flags->frames, "At most N frames per job (default: all)");
      app->add_option("--mode", flags->mode, "Sensor mode: physical (default) or analytic")
          ->check(CLI::IsMember({"physical", "analytic"}));
      app->add_option("--set", flags->settings, "Fixed sensor parameter key=value (repeatable)");
      app->add_option("--seed", flags->seed, "Random seed of the sensor noise")->capture_default_str();
      app->add_option("--shard", flags->shard,
                      "Run only shard i of N (jobs k with k % N == i - 1); 'auto': from a Slurm job array's or a "
                      "Kubernetes Indexed Job's environment");
      app->add_option("--shard-count", flags->shard_count, "With --shard auto in a Kubernetes Indexed Job: N");
      app->add_option("--out", flags->out, "Output folder")->required();
      return [flags, global] { return RunStudyCommand(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
