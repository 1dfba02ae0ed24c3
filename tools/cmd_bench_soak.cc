// wheelsight bench soak --sequence SEQ [--frames 10000] [--json]: replays a
// sequence (looping it) through one detection pipeline (detect::Pipeline) as
// a long drive would, and reports resident memory (VmRSS from
// /proc/self/status) after the first pass over the sequence (warm: caches,
// ray tables, allocator pools) and at the end, the growth between them and
// frames/s. A benchmark, not a test: its figures go in docs/hardening.md.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/sequence.h"
#include "detect/pipeline.h"
#include "detect/presets.h"
#include "tools/command.h"
#include "tools/sensor_flags.h"

namespace wheelsight::tools {
namespace {

struct BenchSoakFlags {
  std::string sequence;
  std::string sensor;  // --sensor override for the pipeline defaults
  int frames = 10000;
  bool json = false;
};

// Resident set size in kB from /proc/self/status ("VmRSS:   12345 kB").
long ResidentKb() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      long kb = 0;
      in >> kb;
      return kb;
    }
    std::string rest;
    std::getline(in, rest);
  }
  throw std::runtime_error("bench soak: no VmRSS in /proc/self/status");
}

int Run(const BenchSoakFlags& flags, const GlobalFlags& global) {
  if (flags.frames < 1) core::ThrowInputError("--frames", "must be at least 1");
  const core::SequenceReader sequence(flags.sequence);
  if (sequence.size() == 0) core::ThrowInputError(flags.sequence, "has no frames");
  const std::string sensor = !flags.sensor.empty() ? flags.sensor
                             : sequence.IsTum()               ? "tum"
                                                              : sequence.manifest().sensor;
  // The frames are read once (reading is not what is soaked) and replayed in
  // a loop; each replayed frame gets the next index and a timestamp that keeps
  // increasing, as a live drive's would.
  std::vector<core::Frame> frames;
  for (int i = 0; i < sequence.size(); ++i) frames.push_back(sequence.ReadFrame(i));
  const double period_s =
      sequence.size() > 1 ? (frames.back().timestamp_s - frames.front().timestamp_s) / (sequence.size() - 1) : 1.0 / 30;
  const double loop_s = period_s * sequence.size();

  detect::Pipeline pipeline(detect::OptionsForDepthModel(DepthModelFor(sequence, flags.sensor)));
  using Clock = std::chrono::steady_clock;
  const long start_kb = ResidentKb();
  long warm_kb = start_kb, peak_kb = start_kb;
  const int warm_frames = std::min(flags.frames, sequence.size());
  int with_plane = 0;
  const auto t0 = Clock::now();
  auto t_warm = t0;
  for (int n = 0; n < flags.frames; ++n) {
    core::Frame frame = frames[n % sequence.size()];
    frame.index = n;
    frame.timestamp_s = frames[n % sequence.size()].timestamp_s + (n / sequence.size()) * loop_s;
    const detect::Detections d = pipeline.Process(frame);
    with_plane += d.ground_plane.has_value();
    if (n + 1 == warm_frames) {
      warm_kb = ResidentKb();
      t_warm = Clock::now();
    }
    if ((n + 1) % 100 == 0) peak_kb = std::max(peak_kb, ResidentKb());
    if (!global.quiet && !flags.json && (n + 1) % 1000 == 0) {
      std::fprintf(stderr, "bench soak: %d/%d frames, VmRSS %.1f MB\n", n + 1, flags.frames, ResidentKb() / 1024.0);
    }
  }
  const auto t1 = Clock::now();
  const long end_kb = ResidentKb();
  peak_kb = std::max(peak_kb, end_kb);
  const double seconds = std::chrono::duration<double>(t1 - t0).count();
  const double fps = flags.frames / seconds;
  const int soaked = flags.frames - warm_frames;
  const double soak_fps = soaked > 0 ? soaked / std::chrono::duration<double>(t1 - t_warm).count() : fps;
  const double growth_mb = (end_kb - warm_kb) / 1024.0;
  if (flags.json) {
    const nlohmann::json j = {{"sequence", flags.sequence},
                              {"sensor", sensor},
                              {"sequence_frames", sequence.size()},
                              {"frames", flags.frames},
                              {"frames_with_ground_plane", with_plane},
                              {"rss_start_mb", start_kb / 1024.0},
                              {"rss_warm_mb", warm_kb / 1024.0},
                              {"rss_end_mb", end_kb / 1024.0},
                              {"rss_peak_mb", peak_kb / 1024.0},
                              {"rss_growth_mb", growth_mb},
                              {"frames_per_s", fps},
                              {"frames_per_s_after_warm_up", soak_fps}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf(
        "bench soak: %d frames (%d-frame sequence looped, %s), ground plane in %d\n"
        "VmRSS start %.1f MB, after first pass %.1f MB, end %.1f MB, peak %.1f MB: growth %.2f MB\n"
        "%.1f frames/s (%.1f after the first pass)\n",
        flags.frames, sequence.size(), sensor.c_str(), with_plane, start_kb / 1024.0, warm_kb / 1024.0,
        end_kb / 1024.0, peak_kb / 1024.0, growth_mb, fps, soak_fps);
  }
  return 0;
}

CommandRegistrar bench_soak_registrar(Command{
    "bench soak", "Long-run stability: loop a sequence through detection; resident memory at start/end, frames/s",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<BenchSoakFlags>();
      app->add_option("--sequence", flags->sequence, "Sequence folder or plain TUM RGB-D folder")->required();
      app->add_option("--frames", flags->frames, "Frames to process, looping the sequence (default 10000)");
      app->add_option("--sensor", flags->sensor, "Sensor name for the pipeline defaults (default: the sequence's)");
      app->add_flag("--json", flags->json, "Print JSON");
      return [flags, global] { return Run(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
