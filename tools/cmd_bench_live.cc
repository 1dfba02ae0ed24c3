// wheelsight bench live: a sequence replayed through the live runner, (1) at
// its own frame rate with the live drop policy (what a camera at that rate
// gets: frames/s kept, dropped frames, latency) and (2) as fast as the
// pipeline takes frames (throughput).
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>
#include <unistd.h>

#include "core/check.h"
#include "live/runner.h"
#include "live/sequence.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct BenchLiveFlags {
  std::string sequence, out, pipeline_sensor;
  int frames = -1, queue = 2;
  bool json = false;
  bool preload = true;
  bool warm_up = true;
};

live::LiveRunResult RunOnce(const BenchLiveFlags& f, bool realtime, const std::string& out) {
  live::LiveSourceOptions source_options;
  source_options.realtime = realtime;
  source_options.preload = f.preload;
  live::SequenceSource source(f.sequence, source_options);
  live::LiveRunOptions options;
  options.out_dir = out;
  options.max_frames = f.frames;
  options.lossless = !realtime;
  options.pipeline_sensor = f.pipeline_sensor;
  options.queue_capacity = f.queue;
  options.warm_up = f.warm_up;
  return live::RunLive(source, options);
}

std::function<int()> Setup(CLI::App* app, const GlobalFlags* global) {
  auto f = std::make_shared<BenchLiveFlags>();
  app->add_option("--sequence", f->sequence, "Sequence folder to replay")->required();
  app->add_option("--frames", f->frames, "Use at most N frames");
  app->add_option("--out", f->out, "Scratch folder for the detections (default: a temporary folder, removed)");
  app->add_option("--pipeline-sensor", f->pipeline_sensor, "Detection defaults (default: the sequence's sensor)");
  app->add_option("--queue", f->queue, "Detection queue of the paced run (frames; older ones are dropped)")
      ->capture_default_str();
  app->add_flag("--warm-up,!--no-warm-up", f->warm_up,
                "Process the first frame once before the clock starts (default, as `live`)");
  app->add_flag("--json", f->json, "Print JSON");
  app->add_flag("--preload,!--no-preload", f->preload,
                "Decode the frames into memory first, as a camera delivers them (default); --no-preload decodes "
                "PNGs on the capture thread");
  return [f, global]() {
    namespace fs = std::filesystem;
    const bool scratch = f->out.empty();
    const fs::path out = scratch ? fs::temp_directory_path() / ("wheelsight-bench-live-" + std::to_string(::getpid()))
                                 : fs::path(f->out);
    const live::LiveRunResult paced = RunOnce(*f, true, (out / "paced").string());
    const live::LiveRunResult full = RunOnce(*f, false, (out / "full_speed").string());
    if (scratch) fs::remove_all(out);
    for (const auto* r : {&paced, &full})
      if (!r->fault.empty()) core::ThrowInputError(f->sequence, r->fault);
    if (f->json) {
      std::printf("%s\n", nlohmann::json{{"sequence", f->sequence},
                                         {"hardware_threads", std::thread::hardware_concurrency()},
                                         {"preload", f->preload},
                                         {"queue", f->queue},
                                         {"warm_up", f->warm_up},
                                         {"paced", paced.ToJson()},
                                         {"full_speed", full.ToJson()}}
                              .dump()
                              .c_str());
    } else {
      std::string which;
      for (const int64_t i : paced.dropped_indices) which += (which.empty() ? " (frames " : ", ") + std::to_string(i);
      if (!which.empty()) which += ")";
      std::printf("paced at the sequence's rate (%.1f frames/s delivered, queue %d): %d frames, %d dropped%s, "
                  "%.1f frames/s, latency p50 %.1f ms p95 %.1f ms max %.1f ms; warm-up %.1f ms\n",
                  paced.capture_fps, f->queue, paced.captured, paced.dropped, which.c_str(), paced.fps,
                  paced.latency_p50_ms, paced.latency_p95_ms, paced.latency_max_ms, paced.warm_up_ms);
      std::printf("full speed (lossless): %d frames, %.1f frames/s, pipeline p50 %.1f ms p95 %.1f ms, latency p50 "
                  "%.1f ms p95 %.1f ms\n",
                  full.processed, full.fps, full.pipeline_p50_ms, full.pipeline_p95_ms, full.latency_p50_ms,
                  full.latency_p95_ms);
      std::printf("CPU %.1f ms per frame, all threads (%.0f%% of one core at 30 frames/s; 2 idle cores: up to %.0f "
                  "frames/s)\n",
                  full.cpu_ms_per_frame, full.cpu_ms_per_frame * 3.0, full.cpu_ms_per_frame > 0 ? 2000.0 / full.cpu_ms_per_frame : 0.0);
    }
    return 0;
  };
}

const CommandRegistrar kRegistrar({"bench live", "Replay a sequence through the live runner: frames/s, latency, drops",
                                   Setup});

}  // namespace
}  // namespace wheelsight::tools
