// wheelsight bench run [--sensor S] [--mode M] [--streams LIST] [--frames N] [--no-report]
//                      [--sequential] [--png-compression L] [--baseline BIN] [--repeats N] [--json]:
// the main job's end-to-end throughput against its sensor's, side by side in
// one invocation on the built-in default scene (the one `run` uses) or on
// --scene/--trajectory:
//   sensor only   Sensor::Capture along the same trajectory (no truth, no
//                 files, no detection): what `bench sensor` measures
//   run           `wheelsight run` as a child process (this binary; with
//                 --baseline also another binary, e.g. an older build, with
//                 the flags both know): wall time, CPU time and peak RSS from
//                 wait4, and the bytes it wrote per frame
// and the ratio of the run's frames/s to the sensor's. With --repeats N the
// measurements alternate N times (sensor, run, baseline, sensor, ...) and
// each figure is the median of its N, so a burst of load on a shared
// machine skews one sample, not the ratio.
#include <sys/resource.h>
#include <sys/wait.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/statistics.h"
#include "scenes/scene_builder.h"
#include "sensors/simulate.h"
#include "sim/trajectory.h"
#include "tools/command.h"
#include "tools/scratch_dir.h"
#include "tools/sensor_flags.h"

namespace wheelsight::tools {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchRunFlags {
  SensorFlags sensor;
  StreamFlags streams;
  int frames = -1;
  int repeats = 1;
  bool no_report = false, sequential = false, json = false;
  std::string baseline;
  std::string scene, trajectory;  // default: the built-in default scene
};

struct ChildRun {
  double wall_s = 0.0, user_s = 0.0, system_s = 0.0;
  long peak_rss_kb = 0;
  uint64_t bytes = 0;
};

uint64_t BytesUnder(const fs::path& dir) {
  uint64_t total = 0;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    if (it->is_regular_file(ec)) total += it->file_size(ec);
  }
  return total;
}

// Runs `binary args...` with stdout and stderr discarded; throws when it fails.
ChildRun RunChild(const std::string& binary, const std::vector<std::string>& args, const fs::path& out) {
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(binary.c_str()));
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const auto t0 = Clock::now();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("bench run: fork failed");
  if (pid == 0) {
    if (!std::freopen("/dev/null", "w", stdout) || !std::freopen("/dev/null", "w", stderr)) _exit(126);
    execv(binary.c_str(), argv.data());
    _exit(127);
  }
  int status = 0;
  struct rusage usage {};
  if (wait4(pid, &status, 0, &usage) != pid) throw std::runtime_error("bench run: wait4 failed");
  ChildRun r;
  r.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    core::ThrowInputError(binary, "the run failed (exit status " + std::to_string(status) + "); try it by hand: " +
                                      binary + " " + args.front() + " ...");
  }
  r.user_s = usage.ru_utime.tv_sec + usage.ru_utime.tv_usec * 1e-6;
  r.system_s = usage.ru_stime.tv_sec + usage.ru_stime.tv_usec * 1e-6;
  r.peak_rss_kb = usage.ru_maxrss;
  r.bytes = BytesUnder(out);
  return r;
}

double CpuSecondsOfThisProcess() {
  struct rusage usage {};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_utime.tv_usec * 1e-6 + usage.ru_stime.tv_sec + usage.ru_stime.tv_usec * 1e-6;
}

struct SensorRun {
  double fps = 0.0, cpu_ms_per_frame = 0.0;
};

// Capture alone (what `bench sensor` times) along the trajectory.
SensorRun SensorOnly(const sensors::Simulation& simulation, int frames) {
  const auto t0 = Clock::now();
  const double cpu0 = CpuSecondsOfThisProcess();
  for (int i = 0; i < frames; ++i) (void)simulation.Capture(i, false);
  SensorRun r;
  r.fps = frames / std::chrono::duration<double>(Clock::now() - t0).count();
  r.cpu_ms_per_frame = 1000.0 * (CpuSecondsOfThisProcess() - cpu0) / frames;
  return r;
}

// core::Median of one figure over the repeats.
template <typename T, typename F>
double MedianOf(const std::vector<T>& runs, F figure) {
  std::vector<double> v;
  for (const T& r : runs) v.push_back(figure(r));
  return core::Median(&v);
}

// The median of each figure over the repeats.
ChildRun MedianRun(const std::vector<ChildRun>& runs) {
  ChildRun m;
  m.wall_s = MedianOf(runs, [](const ChildRun& r) { return r.wall_s; });
  m.user_s = MedianOf(runs, [](const ChildRun& r) { return r.user_s; });
  m.system_s = MedianOf(runs, [](const ChildRun& r) { return r.system_s; });
  m.peak_rss_kb = static_cast<long>(MedianOf(runs, [](const ChildRun& r) { return double(r.peak_rss_kb); }));
  m.bytes = static_cast<uint64_t>(MedianOf(runs, [](const ChildRun& r) { return double(r.bytes); }));
  return m;
}

// Share of the cores' time the run kept busy: near 1 when its stages overlap
// well, so that its speed is its CPU work divided by the cores.
double CoreUtilisation(const ChildRun& r, int threads) { return (r.user_s + r.system_s) / (r.wall_s * threads); }

nlohmann::json RunJson(const ChildRun& r, int frames, double sensor_fps, int threads) {
  const double fps = frames / r.wall_s;
  return {{"fps", fps},
          {"ratio_to_sensor", fps / sensor_fps},
          {"wall_s", r.wall_s},
          {"cpu_s", r.user_s + r.system_s},
          {"cpu_ms_per_frame", 1000.0 * (r.user_s + r.system_s) / frames},
          {"core_utilisation", CoreUtilisation(r, threads)},
          {"bytes_per_frame", static_cast<double>(r.bytes) / frames},
          {"peak_rss_mb", r.peak_rss_kb / 1024.0}};
}

int Run(const BenchRunFlags& flags, const GlobalFlags& global) {
  RefuseDetectOverrides(flags.sensor, "bench run");
  if (flags.frames == 0 || flags.frames < -1) core::ThrowInputError("--frames", "must be at least 1");
  if (flags.repeats < 1) core::ThrowInputError("--repeats", "must be at least 1");
  const ScratchDir scratch("bench-run");
  const fs::path& dir = scratch.path();
  if (flags.scene.empty() != flags.trajectory.empty()) {
    core::ThrowInputError(flags.scene.empty() ? "--trajectory" : "--scene", "needs --scene and --trajectory together");
  }
  scenes::WrittenScene scene;
  if (flags.scene.empty()) {
    scene = scenes::BuildDefaultScene((dir / "scene").string());
  } else {
    scene.scene_path = flags.scene;
    scene.trajectory_path = flags.trajectory;
  }
  const sim::Trajectory trajectory = sim::LoadTrajectory(scene.trajectory_path);
  const int frames = flags.frames > 0 ? std::min(flags.frames, trajectory.FrameCount()) : trajectory.FrameCount();

  sensors::SimulateOptions simulate;
  simulate.sensor = flags.sensor.sensor;
  simulate.sensor_options = flags.sensor.OptionsJson();
  const sensors::Simulation simulation(trajectory, simulate);
  (void)simulation.Capture(0, false);  // warm-up: first-touch of the caster and the sensor's buffers

  // The run's own flags, and those an older binary knows too.
  std::vector<std::string> common = {"-q",       "run",
                                     "--scene",  scene.scene_path,
                                     "--trajectory", scene.trajectory_path,
                                     "--sensor", flags.sensor.sensor,
                                     "--frames", std::to_string(frames)};
  if (!flags.sensor.mode.empty()) common.insert(common.end(), {"--mode", flags.sensor.mode});
  for (const std::string& s : flags.sensor.settings) common.insert(common.end(), {"--set", s});
  if (flags.no_report) common.push_back("--no-report");
  std::vector<std::string> args = common;
  args.insert(args.end(), {"--streams", flags.streams.streams, "--png-compression",
                           std::to_string(flags.streams.png_compression)});
  if (flags.sequential) args.push_back("--sequential");
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  const fs::path out = dir / "run";
  args.insert(args.end(), {"--out", out.string()});
  const fs::path base_out = dir / "baseline";
  std::vector<std::string> base_args = common;
  base_args.insert(base_args.end(), {"--out", base_out.string()});
  std::vector<SensorRun> sensor_runs;
  std::vector<ChildRun> runs, baseline_runs;
  for (int r = 0; r < flags.repeats; ++r) {
    sensor_runs.push_back(SensorOnly(simulation, frames));
    fs::remove_all(out);
    runs.push_back(RunChild(self, args, out));
    if (!flags.baseline.empty()) {
      fs::remove_all(base_out);
      baseline_runs.push_back(RunChild(flags.baseline, base_args, base_out));
    }
  }
  const double sensor_fps = MedianOf(sensor_runs, [](const SensorRun& s) { return s.fps; });
  const double sensor_cpu_ms = MedianOf(sensor_runs, [](const SensorRun& s) { return s.cpu_ms_per_frame; });
  const ChildRun run = MedianRun(runs);
  std::optional<ChildRun> baseline;
  if (!baseline_runs.empty()) baseline = MedianRun(baseline_runs);

  const std::string mode = flags.sensor.mode.empty() ? "physical" : flags.sensor.mode;
  const int threads = tbb::this_task_arena::max_concurrency();
  double load[3] = {0, 0, 0};
  const bool have_load = getloadavg(load, 3) == 3;
  if (flags.json) {
    nlohmann::json j = {{"scene", flags.scene.empty() ? "default" : flags.scene},
                        {"sensor", flags.sensor.sensor},
                        {"mode", mode},
                        {"frames", frames},
                        {"streams", flags.streams.streams},
                        {"png_compression", flags.streams.png_compression},
                        {"report", !flags.no_report},
                        {"pipelined", !flags.sequential},
                        {"threads", threads},
                        {"repeats", flags.repeats},
                        {"sensor_fps", sensor_fps},
                        {"sensor_cpu_ms_per_frame", sensor_cpu_ms},
                        {"run", RunJson(run, frames, sensor_fps, threads)}};
    if (baseline) {
      j["baseline"] = RunJson(*baseline, frames, sensor_fps, threads);
      j["baseline"]["binary"] = flags.baseline;
    }
    if (have_load) j["load_average_1min"] = load[0];
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  if (!global.quiet) {
    std::printf("run of %s, %s (%s), %d frames, streams %s, png %d, %s%s, %d threads, median of %d\n",
                flags.scene.empty() ? "the default scene" : flags.scene.c_str(), flags.sensor.sensor.c_str(),
                mode.c_str(), frames, flags.streams.streams.c_str(),
                flags.streams.png_compression, flags.sequential ? "sequential" : "pipelined",
                flags.no_report ? ", no report" : "", threads, flags.repeats);
  }
  auto line = [&](const char* name, const ChildRun& r) {
    std::printf("%-9s %6.2f frames/s  %.2fx sensor  %6.1f ms CPU/frame (cores %3.0f%% busy)  %6.2f MB/frame  "
                "peak RSS %6.1f MB\n",
                name, frames / r.wall_s, frames / r.wall_s / sensor_fps, 1000.0 * (r.user_s + r.system_s) / frames,
                100.0 * CoreUtilisation(r, threads), r.bytes / 1e6 / frames, r.peak_rss_kb / 1024.0);
  };
  std::printf("sensor    %6.2f frames/s  (capture only)  %6.1f ms CPU/frame\n", sensor_fps, sensor_cpu_ms);
  line("run", run);
  if (baseline) line("baseline", *baseline);
  if (have_load && !global.quiet) std::printf("load average %.2f\n", load[0]);
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "bench run", "End-to-end frames/s of the main job against its sensor's, bytes per frame, peak RSS",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<BenchRunFlags>();
      AddSensorFlags(app, &flags->sensor, "kinect_v1");
      AddStreamFlags(app, &flags->streams);
      app->add_option("--scene", flags->scene, "Scene (glTF) to run instead of the built-in default scene");
      app->add_option("--trajectory", flags->trajectory, "Trajectory of --scene");
      app->add_option("--frames", flags->frames, "Frames of the trajectory (default: all)");
      app->add_flag("--no-report", flags->no_report, "Run without report.html");
      app->add_flag("--sequential", flags->sequential, "Time the sequential job (simulate, then detect, evaluate)");
      app->add_option("--baseline", flags->baseline,
                      "Also time another wheelsight binary's run (e.g. an older build) with the flags both know");
      app->add_option("--repeats", flags->repeats, "Alternate the measurements N times; report medians")
          ->capture_default_str();
      app->add_flag("--json", flags->json, "Print JSON");
      return [flags, global] { return Run(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
