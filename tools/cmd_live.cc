// wheelsight live: the detection pipeline on a camera (or a recording played
// through the real driver), with a window, headless outputs and recording.
#include <csignal>
#include <ctime>
#include <cstdio>

#include "core/check.h"
#include "live/runner.h"
#include "live/source.h"
#include "tools/command.h"
#include "tools/sensor_flags.h"

namespace wheelsight::tools {
namespace {

// Set by SIGINT/SIGTERM; the runner polls it (a flag, not a parameter).
std::atomic<bool> g_stop_requested{false};

std::atomic<int64_t> g_first_signal_ns{0};

int64_t MonotonicNs() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);  // async-signal-safe
  return static_cast<int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}

// The first SIGINT/SIGTERM asks for a clean stop. The same signal may arrive
// twice at once (`timeout` signals the process and its group); a repeat more
// than a second later (a second Ctrl-C) ends the process at once.
extern "C" void OnStopSignal(int signal_number) {
  const int64_t now = MonotonicNs();
  if (!g_stop_requested.exchange(true)) {
    g_first_signal_ns = now;
    return;
  }
  if (now - g_first_signal_ns.load() > 1000000000) {
    std::signal(signal_number, SIG_DFL);
    std::raise(signal_number);
  }
}

// Exit code for a camera or recording fault (docs/live.md).
constexpr int kExitSourceFault = 4;

struct LiveFlags {
  std::string source, record, out, pipeline_sensor, overlay_dir, depth_model;
  std::vector<std::string> settings;  // --set detect.<name>=value
  std::string left = "/dev/video0", right = "/dev/video1", side_by_side;
  bool no_window = false, lossless = false, fast = false, preload = false, no_warm_up = false;
  int frames = -1, queue = 2, kinect_device = 0;
  double frame_timeout_s = 5.0;
};

std::function<int()> Setup(CLI::App* app, const GlobalFlags* global) {
  auto f = std::make_shared<LiveFlags>();
  app->add_option("--source", f->source, "kinect | openni2[:FILE.oni] | stereo:CALIB.yml | sequence:SEQ")->required();
  app->add_option("--out", f->out, "Detections folder (frames.jsonl, ground/, top_down/, detections.json)")->required();
  app->add_flag("--no-window", f->no_window, "No OpenCV window (headless)");
  app->add_option("--frames", f->frames, "Stop after N captured frames");
  app->add_option("--record", f->record, "Also write what the camera saw as a sequence folder (raw data included)");
  app->add_option("--queue", f->queue, "Frames waiting for detection; older ones are dropped")->capture_default_str();
  app->add_flag("--lossless", f->lossless, "Capture waits for detection instead of dropping stale frames");
  app->add_flag("--fast", f->fast, "sequence / .oni: replay as fast as detection takes frames (implies --lossless)");
  app->add_flag("--preload", f->preload, "sequence: decode every frame into memory before the replay starts");
  app->add_flag("--no-warm-up", f->no_warm_up,
                "Do not process the first frame once before the clock starts (its cold-pipeline cost then delays "
                "the next frames; docs/live.md)");
  app->add_option("--frame-timeout", f->frame_timeout_s, "Seconds without a frame before it is a fault")
      ->capture_default_str();
  app->add_option("--pipeline-sensor", f->pipeline_sensor,
                  "Detect with the depth model of this sensor name (default: the source's own: a Kinect v1 class "
                  "structured-light device, the stereo rig's calibration, or the sequence's)");
  app->add_option("--depth-model", f->depth_model,
                  "Detect with this depth model (JSON; or a sequence.json / detections.json holding one)");
  app->add_option("--set", f->settings,
                  "Detection option detect.<name>=value (repeatable; `wheelsight options` lists them)");
  app->add_option("--overlay-dir", f->overlay_dir, "Also write the window's picture per frame as PNG here");
  app->add_option("--kinect-device", f->kinect_device, "libfreenect device index")->capture_default_str();
  app->add_option("--left", f->left, "stereo: left camera (V4L2 device or index; a video file)")->capture_default_str();
  app->add_option("--right", f->right, "stereo: right camera")->capture_default_str();
  app->add_option("--side-by-side", f->side_by_side, "stereo: one camera delivering left|right in one image");
  return [f, global]() {
    live::LiveSourceOptions source_options;
    source_options.realtime = !f->fast;
    source_options.preload = f->preload;
    source_options.kinect_device = f->kinect_device;
    source_options.stereo_left = f->left;
    source_options.stereo_right = f->right;
    source_options.stereo_side_by_side = f->side_by_side;
    std::unique_ptr<live::LiveSource> source = live::MakeLiveSource(f->source, source_options);

    live::LiveRunOptions options;
    options.out_dir = f->out;
    options.record_dir = f->record;
    options.max_frames = f->frames;
    options.queue_capacity = f->queue;
    options.lossless = f->lossless || f->fast;
    options.warm_up = !f->no_warm_up;
    options.frame_timeout_s = f->frame_timeout_s;
    options.pipeline_sensor = f->pipeline_sensor;
    if (!f->depth_model.empty()) options.depth_model = core::LoadDepthModel(f->depth_model);
    options.detect_overrides = DetectOverrides(f->settings, true);
    options.window = !f->no_window;
    options.overlay_dir = f->overlay_dir;
    g_stop_requested = false;
    options.stop = &g_stop_requested;
    std::signal(SIGINT, OnStopSignal);
    std::signal(SIGTERM, OnStopSignal);
    const live::LiveRunResult result = live::RunLive(*source, options);
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);

    std::printf("%s\n", result.SummaryLine().c_str());
    if (!global->quiet && !result.source_status.empty()) std::printf("live: %s\n", result.source_status.c_str());
    if (!global->quiet && result.processed > 0) std::printf("live: detections -> %s\n", f->out.c_str());
    if (!f->record.empty() && result.recorded > 0)
      std::printf("live: recorded %d frames -> %s\n", result.recorded, f->record.c_str());
    if (!result.fault.empty()) {
      std::fprintf(stderr, "error: %s\n", result.fault.c_str());
      return kExitSourceFault;
    }
    return 0;
  };
}

const CommandRegistrar kRegistrar({"live", "Run the detection pipeline on a live camera or a replayed recording", Setup});

}  // namespace
}  // namespace wheelsight::tools
