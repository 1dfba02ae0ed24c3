// The live runner: capture, detection and display on separate threads.
//
//   capture thread   source.Next() -> detection queue (bounded: when full the
//                    OLDEST waiting frame is dropped, so detection works on
//                    the newest frame instead of lagging) and, with --record,
//                    the recorder's queue (lossless: a recording keeps every
//                    frame the camera delivered)
//   detection thread detect::Pipeline -> writer queue and the display slot
//   writer thread    detect::DetectionsWriter (frames.jsonl, ground/, top_down/)
//   recorder thread  core::SequenceWriter (raw data included)
//   calling thread   the OpenCV window (highgui wants one thread), or waits
//
// Stops at the end of the stream, after max_frames, when *stop becomes true
// (SIGINT/SIGTERM) or on a fault; in every case the queues drain, and the
// detections folder and the recording are finished (detections.json and
// sequence.json written last), so what was recorded so far is a complete,
// replayable sequence. Faults come back in LiveRunResult::fault.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "detect/pipeline.h"
#include "live/source.h"

namespace wheelsight::live {

struct LiveRunOptions {
  std::string out_dir;            // detections folder (required)
  std::string record_dir;         // "" = no recording
  int max_frames = -1;            // stop after this many captured frames; -1 = no limit
  // Frames waiting for detection; when full, the oldest waiting frame is
  // dropped (stale), so detection never lags by more than this many frames.
  // 2 (default): a single frame costing up to ~3 frame periods (the first
  // frame of a stream or after tracking restarts: feature detection, no
  // plane prior, obstacle tracker start) is absorbed without a drop; with 1
  // any frame over 2 periods costs one (docs/live.md, "Why 2 frames"). When
  // detection is steadily faster than the camera the queue is empty at each
  // arrival, so the usual latency is the same as with 1; 1 = only the
  // newest frame waits.
  int queue_capacity = 2;
  // Capture waits for detection instead of dropping (replays, tests, bench).
  bool lossless = false;
  // Before the run's clock starts, the pipeline processes the first captured
  // frame once and is Reset() (result discarded), so the once-per-process
  // costs of a cold pipeline (ray table for the calibration, first-touch of
  // its buffers, OpenCV/TBB worker pools) are not paid while camera frames
  // queue behind it. The source is then resynchronised (LiveSource::Resync:
  // a paced replay re-anchors its clock; a device drops what it buffered
  // meanwhile unless lossless) and the frame goes through as frame 0 like
  // any other; detections are unchanged (Reset() restores a fresh pipeline's
  // temporal state). The per-stream start cost stays (see queue_capacity).
  bool warm_up = true;
  // No frame within this time: a fault ("unplugged or stalled").
  double frame_timeout_s = 5.0;
  // Recorder queue bound (frames); beyond it capture waits for the disk.
  int record_queue_frames = 64;
  // The depth model detection runs with: the source's (DescribeDepth), or
  // that of a sensor name (core::LegacyDepthModel), or a given one
  // (--depth-model), which also replaces the one the frames carry.
  std::string pipeline_sensor;
  std::optional<core::DepthModel> depth_model;
  // Detection options: the preset of that depth model, or these; then
  // detect_overrides (flat {"detect.<name>": value}, --set detect.*).
  std::optional<detect::PipelineOptions> pipeline;
  nlohmann::json detect_overrides = nlohmann::json::object();
  bool window = false;            // OpenCV window with overlays and the top-down map
  std::string overlay_dir;        // "" = none; else the window's picture per frame as PNG
  std::atomic<bool>* stop = nullptr;  // set from a signal handler
};

struct LiveRunResult {
  int captured = 0;       // frames the source delivered
  int processed = 0;      // frames detection ran on
  int dropped = 0;        // stale frames removed from the queue unprocessed
  int recorded = 0;       // frames written by --record
  std::vector<int64_t> dropped_indices;  // Frame::index of each dropped frame (first 1000)
  double warm_up_ms = 0.0;   // LiveRunOptions::warm_up: the first frame's cold Process(); 0 when off
  int warm_up_discarded = 0; // device frames buffered during the warm-up and discarded (LiveSource::Resync)
  double wall_s = 0.0;    // first capture to last detection
  double capture_fps = 0.0;
  double fps = 0.0;       // processed frames per second
  double latency_p50_ms = 0.0, latency_p95_ms = 0.0, latency_max_ms = 0.0;  // capture -> detections
  double pipeline_p50_ms = 0.0, pipeline_p95_ms = 0.0;                      // Pipeline::Process alone
  // Process CPU time (all threads: capture, detection, writing, recording)
  // from the first frame to the end, per processed frame. On a shared
  // machine this is the robust figure: cores / cpu_ms_per_frame bounds the
  // frames/s an idle machine with that many cores sustains.
  double cpu_ms_per_frame = 0.0;
  std::string end;        // "end of stream: ...", "frame limit", "stopped (signal)", "window closed", "fault"
  std::string fault;      // one line; empty when none
  std::string source_status;  // LiveSource::StatusLine() at the end
  std::string pipeline_sensor;
  nlohmann::json ToJson() const;
  std::string SummaryLine() const;
};

// What RunLive measures while it runs, for LiveRunResult's figures.
struct LiveTimings {
  using Clock = std::chrono::steady_clock;
  std::vector<double> latencies_ms;  // per processed frame: capture -> detections
  std::vector<double> pipeline_ms;   // per processed frame: Pipeline::Process alone
  std::optional<Clock::time_point> first_capture, last_capture;  // frames handed to detection
  std::optional<Clock::time_point> first_done, last_done;        // detections completed
  double cpu_at_first_capture_ms = 0.0;  // process CPU time at first_capture
};
// Sets result's wall_s (first capture to last detection), capture_fps and
// fps ((count - 1) over the first-to-last span), cpu_ms_per_frame (CPU time
// since the first capture per processed frame) and the nearest-rank latency
// and pipeline percentiles; a figure without its data is left as it is.
void SummarizeLiveTimings(const LiveTimings& timings, int captured, int processed, double cpu_end_ms,
                          LiveRunResult* result);

// Opens `source` (LiveFault from Open() is returned as a fault, nothing
// written), runs until it ends and returns the statistics. Throws
// core::InputError for bad options (before anything is written).
LiveRunResult RunLive(LiveSource& source, const LiveRunOptions& options);

// The window's picture: the colour image (or depth) with the ground tinted
// green and obstacles red (detect::RenderOverlay), and the top-down map
// beside it, with a status line.
class LiveViewRenderer {
 public:
  cv::Mat Render(const core::Frame& frame, const detect::Detections& detections, const cv::Mat& obstacle_mask,
                 const std::string& status);

 private:
  detect::RayTable rays_;  // cached per depth calibration
};

}  // namespace wheelsight::live
