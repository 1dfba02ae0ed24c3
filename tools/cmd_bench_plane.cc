// wheelsight bench plane --sequence SEQ [--frames N] [--repeats R] [--threads T] [--export DIR] [--json]
// Our ground-plane RANSAC on each frame's point cloud, timed (median ms) and
// scored against the truth (normal angle, offset); --export writes the same
// clouds (.npy) and figures for tools/bench_plane_open3d.py (eval/plane_bench.h).
#include <tbb/global_control.h>

#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>

#include "core/check.h"
#include "eval/plane_bench.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct BenchPlaneFlags {
  std::string sequence;
  std::string export_dir;
  int frames = 0;
  int repeats = 3;
  int threads = 1;
  bool json = false;
};

int RunBenchPlane(const BenchPlaneFlags& flags, const GlobalFlags& global) {
  if (flags.frames < 0) core::ThrowInputError("--frames", "must be >= 0");
  if (flags.repeats < 1) core::ThrowInputError("--repeats", "must be at least 1");
  if (flags.threads < 1) core::ThrowInputError("--threads", "must be at least 1");
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(flags.threads));
  cv::setNumThreads(flags.threads);
  eval::PlaneBenchOptions options;
  options.max_frames = flags.frames;
  options.repeats = flags.repeats;
  const eval::PlaneBenchResult result = eval::RunPlaneBench(flags.sequence, options);
  if (!flags.export_dir.empty()) eval::ExportPlaneBench(result, flags.export_dir);
  if (flags.json) {
    nlohmann::json j = eval::PlaneBenchToJson(result);
    j["threads"] = flags.threads;
    j["repeats"] = flags.repeats;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s", eval::PlaneBenchMarkdown(result).c_str());
    if (!global.quiet) {
      std::printf("threads %d, %d timed fits per frame, inlier threshold %.3f m, up to %d iterations\n", flags.threads,
                  flags.repeats, result.ground_plane.inlier_threshold_m, result.ground_plane.ransac.max_iterations);
      if (!flags.export_dir.empty()) std::printf("exported: %s/plane_bench.json\n", flags.export_dir.c_str());
    }
  }
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "bench plane", "Time and score the ground-plane RANSAC on a sequence's clouds (export them for Open3D)",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<BenchPlaneFlags>();
      app->add_option("--sequence", flags->sequence, "Sequence folder with ground truth")->required();
      app->add_option("--frames", flags->frames, "Only the first N frames (default all)");
      app->add_option("--repeats", flags->repeats, "Timed fits per frame, median (default 3)");
      app->add_option("--threads", flags->threads, "Worker threads (default 1, as the Open3D script)");
      app->add_option("--export", flags->export_dir, "Write DIR/clouds/<index>.npy and DIR/plane_bench.json");
      app->add_flag("--json", flags->json, "JSON (every frame) instead of the summary table");
      return [flags, global] { return RunBenchPlane(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
