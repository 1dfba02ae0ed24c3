// wheelsight suite [--sensors kinect_v1,bumblebee2] [--scenes DIR] [--frames N] [--mode ...]
//                  [--set k=v ...] [--seed N] [--shard i/N | --shard auto [--shard-count N]] [--streams ...] [--no-sequences] --out DIR
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/check.h"
#include "jobs/suite.h"
#include "tools/command.h"
#include "tools/progress.h"
#include "tools/sensor_flags.h"

namespace wheelsight::tools {
namespace {

struct SuiteFlags {
  std::vector<std::string> sensors = {"kinect_v1", "bumblebee2"};
  std::vector<std::string> scene_names;
  std::string scenes = "scenes/suite", shard, out;
  int shard_count = 0;  // --shard-count (with --shard auto)
  std::string mode;
  std::vector<std::string> settings;
  int frames = -1;
  uint64_t seed = 0;
  bool no_reports = false;
  bool no_sequences = false;
  StreamFlags streams;
  int random = 0;            // --random N (0 = the scene folder)
  uint64_t random_first = 0;
  double random_fps = 10.0;
  bool resume = false;
};

int RunSuiteCommand(const SuiteFlags& flags, const GlobalFlags& global) {
  jobs::SuiteOptions options;
  options.sensors = flags.sensors;
  options.scenes_dir = flags.scenes;
  options.scene_names = flags.scene_names;
  options.max_frames = flags.frames;
  SensorFlags sensor;
  sensor.mode = flags.mode;
  sensor.settings = flags.settings;
  options.sensor_options = sensor.OptionsJson();
  options.detect_overrides = sensor.DetectOverrides();
  options.seed = flags.seed;
  options.shard = jobs::ParseShardFlags(flags.shard, flags.shard_count);
  options.write_reports = !flags.no_reports;
  options.streams = flags.streams.Streams();
  options.png_compression = flags.streams.png_compression;
  options.keep_sequences = !flags.no_sequences;
  options.resume = flags.resume;
  if (flags.random != 0) {
    if (flags.random < 0) core::ThrowInputError("--random", "must be a positive number of scenes");
    jobs::RandomSuite random;
    random.first = flags.random_first;
    random.count = flags.random;
    random.fps = flags.random_fps;
    if (!(random.fps >= 1.0 && random.fps <= 120.0)) core::ThrowInputError("--random-fps", "must be in [1, 120]");
    options.random = random;
  } else if (flags.random_first != 0) {
    core::ThrowInputError("--random-first", "needs --random N");
  }
  options.notice = [](const std::string& text) { std::fprintf(stderr, "notice: %s\n", text.c_str()); };
  ProgressBar bar("suite", global.quiet);
  options.progress = [&](const std::string& id, int done, int total) {
    bar.Update(done, total);
    if (!global.quiet && !id.empty()) std::fprintf(stderr, "\rsuite: job %d/%d %s\n", done + 1, total, id.c_str());
  };
  const jobs::SuiteResult result = jobs::RunSuite(options, flags.out);
  std::ifstream md(result.summary_md);
  std::stringstream text;
  text << md.rdbuf();
  if (!global.quiet) std::fputs(text.str().c_str(), stdout);
  std::printf(options.random ? "suite: %zu of %d jobs%s -> %s (summary.json, summary.md, summary.html)\n"
                             : "suite: %zu of %d jobs%s -> %s (summary.json, summary.md)\n", result.job_ids.size(), result.jobs_total,
              options.shard.IsWhole() ? "" : (" (shard " + std::to_string(options.shard.index) + "/" + std::to_string(options.shard.count) + ")").c_str(), flags.out.c_str());
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "suite", "Run every scene of the suite through every sensor; summary table (Markdown and JSON)",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<SuiteFlags>();
      app->add_option("--sensors", flags->sensors, "Sensors, comma-separated")->delimiter(',')->capture_default_str();
      app->add_option("--scenes", flags->scenes, "Scene folder (NAME.gltf + NAME.traj.json)")->capture_default_str();
      app->add_option("--scene-names", flags->scene_names, "Only these scenes of the folder (comma-separated)")
          ->delimiter(',');
      app->add_option("--frames", flags->frames, "At most N frames per job (default: all)");
      app->add_option("--mode", flags->mode, "Sensor mode: physical (default) or analytic")
          ->check(CLI::IsMember({"physical", "analytic"}));
      app->add_option("--set", flags->settings,
                      "Sensor parameter key=value, or detection option detect.<name>=value, for every job "
                      "(repeatable)");
      app->add_option("--seed", flags->seed, "Random seed of the sensor noise")->capture_default_str();
      app->add_option("--shard", flags->shard,
                      "Run only shard i of N (jobs k with k % N == i - 1); 'auto': from a Slurm job array's or a "
                      "Kubernetes Indexed Job's environment");
      app->add_option("--shard-count", flags->shard_count, "With --shard auto in a Kubernetes Indexed Job: N");
      app->add_flag("--no-reports", flags->no_reports, "Do not write each job's report.html");
      AddStreamFlags(app, &flags->streams);
      app->add_flag("--no-sequences", flags->no_sequences,
                    "Keep only each job's detections, metrics and report (no sequence/ folders)");
      app->add_option("--random", flags->random,
                      "Run N randomized worlds (scene seeds --random-first .. +N-1, generated into DIR/scenes/) "
                      "instead of the scene folder");
      app->add_option("--random-first", flags->random_first, "First scene seed of --random (default 0)");
      app->add_option("--random-fps", flags->random_fps, "Frame rate of the random worlds' drives")->capture_default_str();
      app->add_flag("--resume", flags->resume, "Keep the jobs of --out that finished (their metrics.json exists)");
      app->add_option("--out", flags->out, "Output folder")->required();
      return [flags, global] { return RunSuiteCommand(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
