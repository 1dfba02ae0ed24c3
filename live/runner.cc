#include "live/runner.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <mutex>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <sys/resource.h>
#include <thread>

#include "core/check.h"
#include "detect/presets.h"
#include "core/image_io.h"
#include "core/sequence.h"
#include "core/statistics.h"
#include "core/text.h"
#include "detect/detections_io.h"

namespace wheelsight::live {

namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

double ProcessCpuMs() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return (u.ru_utime.tv_sec + u.ru_stime.tv_sec) * 1e3 + (u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-3;
}

// A bounded FIFO. Push either drops the oldest entry when full (returns how
// many were dropped) or waits for room; Close() wakes everyone and makes Pop
// return nullopt once drained.
template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(int capacity) : capacity_(std::max(1, capacity)) {}
  // Returns the entries dropped to make room (oldest first).
  std::vector<T> PushDropOldest(T item) {
    std::vector<T> dropped;
    std::lock_guard<std::mutex> lock(mutex_);
    while (static_cast<int>(items_.size()) >= capacity_) {
      dropped.push_back(std::move(items_.front()));
      items_.pop_front();
    }
    items_.push_back(std::move(item));
    cv_.notify_all();
    return dropped;
  }
  void PushWait(T item) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return closed_ || static_cast<int>(items_.size()) < capacity_; });
    items_.push_back(std::move(item));
    cv_.notify_all();
  }
  std::optional<T> Pop() {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return closed_ || !items_.empty(); });
    if (items_.empty()) return std::nullopt;
    T item = std::move(items_.front());
    items_.pop_front();
    cv_.notify_all();
    return item;
  }
  void Close() {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    cv_.notify_all();
  }

 private:
  int capacity_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<T> items_;
  bool closed_ = false;
};

struct Captured {
  core::Frame frame;
  Clock::time_point captured_at;
};

struct Processed {
  core::Frame frame;
  detect::Detections detections;
  cv::Mat obstacle_mask;
};

bool HaveDisplay() {
  const char* x = std::getenv("DISPLAY");
  const char* w = std::getenv("WAYLAND_DISPLAY");
  return (x && *x) || (w && *w);
}

}  // namespace

nlohmann::json LiveRunResult::ToJson() const {
  return {{"captured", captured},
          {"processed", processed},
          {"dropped", dropped},
          {"recorded", recorded},
          {"dropped_indices", dropped_indices},
          {"warm_up_ms", warm_up_ms},
          {"warm_up_discarded", warm_up_discarded},
          {"wall_s", wall_s},
          {"capture_fps", capture_fps},
          {"fps", fps},
          {"latency_ms", {{"p50", latency_p50_ms}, {"p95", latency_p95_ms}, {"max", latency_max_ms}}},
          {"pipeline_ms", {{"p50", pipeline_p50_ms}, {"p95", pipeline_p95_ms}}},
          {"cpu_ms_per_frame", cpu_ms_per_frame},
          {"end", end},
          {"fault", fault},
          {"pipeline_sensor", pipeline_sensor},
          {"source_status", source_status}};
}

std::string LiveRunResult::SummaryLine() const {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "live: %d captured, %d processed, %d dropped, %.1f frames/s (capture %.1f), latency p50 %.1f ms "
                "p95 %.1f ms, pipeline p50 %.1f ms; %s",
                captured, processed, dropped, fps, capture_fps, latency_p50_ms, latency_p95_ms, pipeline_p50_ms,
                end.c_str());
  return buf;
}

cv::Mat LiveViewRenderer::Render(const core::Frame& frame, const detect::Detections& detections,
                                 const cv::Mat& obstacle_mask, const std::string& status) {
  const cv::Mat& depth = frame.depth_m;
  cv::Mat base;
  if (!depth.empty()) {
    if (!rays_.Matches(frame.depth_camera)) rays_ = detect::RayTable(frame.depth_camera);
    base = detect::ColorOnDepthGrid(frame, depth, rays_);
  }
  if (base.empty() && !depth.empty()) {  // no colour: depth as grey, near = bright
    cv::Mat grey(depth.size(), CV_8U, cv::Scalar(0));
    for (int v = 0; v < depth.rows; ++v)
      for (int u = 0; u < depth.cols; ++u) {
        const float z = depth.at<float>(v, u);
        if (z > 0) grey.at<uint8_t>(v, u) = static_cast<uint8_t>(std::clamp(255.0 - z * 36.0, 20.0, 255.0));
      }
    base = grey;
  }
  if (base.empty()) base = cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat ground = detections.ground_mask.size() == base.size() ? detections.ground_mask : cv::Mat();
  cv::Mat obstacles = obstacle_mask.size() == base.size() ? obstacle_mask : cv::Mat();
  cv::Mat view = detect::RenderOverlay(base, ground, obstacles);
  // Top-down map beside it, scaled to the view's height.
  cv::Mat map;
  if (!detections.top_down.empty()) {
    const double s = static_cast<double>(view.rows) / detections.top_down.rows;
    cv::resize(detections.top_down, map, cv::Size(std::max(1, static_cast<int>(detections.top_down.cols * s)), view.rows),
               0, 0, cv::INTER_NEAREST);
    if (map.type() != CV_8UC3) cv::cvtColor(map, map, cv::COLOR_GRAY2BGR);
  } else {
    map = cv::Mat(view.rows, view.rows / 2, CV_8UC3, cv::Scalar(40, 40, 40));
  }
  cv::Mat out;
  cv::hconcat(view, map, out);
  std::ostringstream line;
  line << "t=" << core::FormatTimestamp(frame.timestamp_s);
  if (detections.ground_plane) {
    line.precision(2);
    line << std::fixed << "  h=" << detections.ground_plane->camera_height_m << " m  pitch="
         << detections.ground_plane->pitch_deg << " deg";
  } else {
    line << "  no floor";
  }
  if (detections.nearest_obstacle_m) {
    line << "  nearest " << *detections.nearest_obstacle_m << " m";
    if (detections.nearest_obstacle_remembered) line << " (remembered)";
  }
  cv::putText(out, line.str(), cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 3);
  cv::putText(out, line.str(), cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1);
  if (!status.empty()) {
    cv::putText(out, status, cv::Point(8, out.rows - 10), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3);
    cv::putText(out, status, cv::Point(8, out.rows - 10), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1);
  }
  return out;
}

void SummarizeLiveTimings(const LiveTimings& timings, int captured, int processed, double cpu_end_ms,
                          LiveRunResult* result) {
  const auto seconds = [](LiveTimings::Clock::duration d) { return std::chrono::duration<double>(d).count(); };
  if (timings.first_capture && timings.last_done) result->wall_s = seconds(*timings.last_done - *timings.first_capture);
  if (timings.first_capture && timings.last_capture && captured > 1)
    result->capture_fps = (captured - 1) / std::max(1e-9, seconds(*timings.last_capture - *timings.first_capture));
  // Detection rate: completions per second between the first and last.
  if (processed > 1 && timings.first_done && timings.last_done)
    result->fps = (processed - 1) / std::max(1e-9, seconds(*timings.last_done - *timings.first_done));
  if (processed > 0 && timings.first_capture)
    result->cpu_ms_per_frame = (cpu_end_ms - timings.cpu_at_first_capture_ms) / processed;
  // Nearest-rank percentiles (each one a measured time); they stay 0 when no frame was processed.
  if (!timings.latencies_ms.empty()) {
    result->latency_p50_ms = core::NearestRankQuantile(timings.latencies_ms, 0.50);
    result->latency_p95_ms = core::NearestRankQuantile(timings.latencies_ms, 0.95);
    result->latency_max_ms = core::NearestRankQuantile(timings.latencies_ms, 1.0);
    result->pipeline_p50_ms = core::NearestRankQuantile(timings.pipeline_ms, 0.50);
    result->pipeline_p95_ms = core::NearestRankQuantile(timings.pipeline_ms, 0.95);
  }
}

namespace {

// Throws core::InputError for options RunLive cannot run with (nothing touched yet).
void CheckLiveRunOptions(const LiveRunOptions& options) {
  if (options.out_dir.empty()) core::ThrowInputError("--out", "an output folder is required");
  if (options.queue_capacity < 1) core::ThrowInputError("--queue", "must be >= 1");
  if (!(options.frame_timeout_s > 0)) core::ThrowInputError("--frame-timeout", "must be > 0 s");
  if (options.window && !HaveDisplay()) {
    core::ThrowInputError("--window", "no display (DISPLAY is not set); use --no-window");
  }
  if (!options.record_dir.empty()) {
    const auto a = std::filesystem::weakly_canonical(options.record_dir);
    const auto b = std::filesystem::weakly_canonical(options.out_dir);
    if (a == b) core::ThrowInputError("--record", "must differ from --out");
  }
}

// What detection runs with, known once the source is open.
struct LivePipelineSetup {
  std::string pipeline_sensor;
  // A depth model other than the source's replaces the one its frames carry.
  std::optional<core::DepthModel> model_override;
  core::DepthModel depth_model;  // the override, else the source's
  detect::PipelineOptions pipeline_options;
};

// The depth model (LiveRunOptions::depth_model, that of pipeline_sensor, or
// the source's) and the checked detection options; throws core::InputError
// for invalid ones.
LivePipelineSetup ResolveLivePipeline(const LiveSource& source, const LiveRunOptions& options) {
  LivePipelineSetup setup;
  setup.pipeline_sensor = options.pipeline_sensor.empty() ? source.SensorModel() : options.pipeline_sensor;
  setup.model_override = options.depth_model;
  if (!setup.model_override && !options.pipeline_sensor.empty()) {
    const core::DepthModel m = source.DescribeDepth();
    setup.model_override = core::LegacyDepthModel(options.pipeline_sensor, m.focal_px, m.baseline_m, m.frame_rate_hz);
  }
  setup.depth_model = setup.model_override.value_or(source.DescribeDepth());
  setup.pipeline_options = options.pipeline
                               ? detect::OptionsFromJson(options.detect_overrides, "--set", *options.pipeline)
                               : detect::ResolveOptions(setup.depth_model, options.detect_overrides);
  std::string why;
  if (!setup.pipeline_options.Check(&why)) core::ThrowInputError("pipeline options", why);
  return setup;
}

// The recording (--record): the source's manifest, marked as ours and without
// truth; nullopt without --record.
std::optional<core::SequenceWriter> OpenRecording(const LiveSource& source, const LiveRunOptions& options) {
  if (options.record_dir.empty()) return std::nullopt;
  core::SequenceManifest manifest = source.RecordingManifest();
  manifest.program_version = WHEELSIGHT_VERSION;
  manifest.has_ground_truth = false;
  return std::optional<core::SequenceWriter>(std::in_place, options.record_dir, manifest);
}

// One run of the live runner (runner.h): the pipeline, the two output
// folders, the queues between the threads and the state they share. One
// method per thread; Run() starts them, serves the window and joins them,
// Finish() closes the source and both folders and returns the statistics.
class LiveRun {
 public:
  // Creates the detections folder, the recording (with --record) and the overlay folder.
  LiveRun(LiveSource& source, const LiveRunOptions& options, const LivePipelineSetup& setup);
  // Runs the threads until capture stops and every queue has drained.
  void Run();
  // Closes the source, finishes the recording and the detections folder; returns the run's figures.
  LiveRunResult Finish();

 private:
  // The threads.
  void RecordFrames();     // recorder: record queue -> the recording
  void WriteDetections();  // writer: write queue -> the detections folder
  void DetectFrames();     // detection: detection queue -> write queue, overlay PNGs, display slot
  void CaptureFrames();    // capture: source -> detection queue (and record queue)
  void ShowWindow();       // calling thread: the newest processed frame until detection is done

  // Capture's steps.
  // Why capture stops before asking for the next frame (signal, halt, frame limit); nullopt = go on.
  std::optional<std::string> StopBeforeNext();
  // The source's next result, in short waits (a signal is seen promptly) up to frame_timeout_s.
  LiveResult WaitForNext();
  // Why capture stops on a result that is not a frame (signal, end of stream, fault: recorded).
  std::string StopOn(const LiveResult& r);
  // The first frame's cold Process(), discarded: Reset() and the source's Resync.
  void WarmUp(core::Frame* frame);
  // Stamps a captured frame and queues it for recording (lossless) and detection (dropping stale ones).
  void Enqueue(core::Frame frame);

  // Detection's steps.
  // Pipeline::Process with the depth-model override applied to the frame.
  detect::Detections Process(core::Frame* frame);
  // Detects one queued frame and records its times; nullopt on a detection fault (recorded).
  std::optional<Processed> DetectOne(Captured* item);
  // Writes the window's picture of `out` into overlay_dir.
  void WriteOverlay(LiveViewRenderer* renderer, const Processed& out);

  // Records the first fault's message and halts capture. A source fault lets
  // the frames already captured through (they are good); a detection or
  // writing fault (skip_queued) skips the rest.
  void SetFault(const std::string& message, bool skip_queued = true);

  LiveSource& source_;
  const LiveRunOptions& options_;
  const LivePipelineSetup setup_;
  LiveRunResult result_;  // warm-up figures from capture; the rest in Finish()
  detect::Pipeline pipeline_;
  detect::DetectionsWriter detections_writer_;
  std::optional<core::SequenceWriter> recorder_;

  BoundedQueue<Captured> detect_queue_;
  BoundedQueue<Processed> write_queue_{16};
  BoundedQueue<core::Frame> record_queue_;

  std::mutex stats_mutex_;  // guards timings_ and fault_
  LiveTimings timings_;
  std::atomic<bool> halt_{false};  // capture should stop (window closed, a fault)
  std::atomic<bool> faulted_{false};  // detection skips what is queued
  std::string fault_;
  std::string end_;  // capture thread only until joined
  std::atomic<int> dropped_{0}, captured_{0}, processed_{0}, recorded_{0};
  std::vector<int64_t> dropped_indices_;  // capture thread only until joined

  // Display slot: the newest processed frame.
  std::mutex display_mutex_;
  std::optional<Processed> display_item_;
  bool display_new_ = false;
  std::atomic<bool> detection_done_{false};
};

LiveRun::LiveRun(LiveSource& source, const LiveRunOptions& options, const LivePipelineSetup& setup)
    : source_(source),
      options_(options),
      setup_(setup),
      pipeline_(setup.pipeline_options),
      detections_writer_(options.out_dir),
      recorder_(OpenRecording(source, options)),
      detect_queue_(options.queue_capacity),
      record_queue_(options.record_queue_frames) {
  result_.pipeline_sensor = setup.pipeline_sensor;
  if (!options.overlay_dir.empty()) std::filesystem::create_directories(options.overlay_dir);
}

void LiveRun::Run() {
  std::thread recorder_thread;
  if (recorder_) recorder_thread = std::thread([this] { RecordFrames(); });
  std::thread writer_thread([this] { WriteDetections(); });
  std::thread detect_thread([this] { DetectFrames(); });
  std::thread capture_thread([this] { CaptureFrames(); });
  if (options_.window) ShowWindow();
  // Capture closes the detection queue; each stage then drains and closes the next.
  capture_thread.join();
  detect_thread.join();
  write_queue_.Close();
  writer_thread.join();
  record_queue_.Close();
  if (recorder_thread.joinable()) recorder_thread.join();
}

LiveRunResult LiveRun::Finish() {
  const double cpu_end_ms = ProcessCpuMs();
  result_.source_status = source_.StatusLine();
  source_.Close();

  result_.captured = captured_;
  result_.processed = processed_;
  result_.dropped = dropped_;
  result_.recorded = recorded_;
  result_.dropped_indices = dropped_indices_;
  result_.fault = fault_;
  result_.end = fault_.empty() ? end_ : "fault";
  SummarizeLiveTimings(timings_, result_.captured, result_.processed, cpu_end_ms, &result_);

  // Finish both folders whatever happened: what was captured is complete.
  if (recorder_) recorder_->Finish();
  nlohmann::json summary = detect::DetectionConfigJson(setup_.depth_model, setup_.pipeline_options);
  summary["sensor"] = result_.pipeline_sensor;
  summary["source"] = source_.Name();
  summary["live"] = result_.ToJson();
  detections_writer_.Finish(summary);
  return result_;
}

void LiveRun::SetFault(const std::string& message, bool skip_queued) {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  if (fault_.empty()) fault_ = core::EscapeForMessage(message);  // any exception's what(), a source's message
  if (skip_queued) faulted_ = true;
  halt_ = true;
}

void LiveRun::RecordFrames() {
  while (auto frame = record_queue_.Pop()) {
    try {
      recorder_->WriteFrame(*frame);
      ++recorded_;
    } catch (const std::exception& e) {
      SetFault(std::string("record: ") + e.what());
    }
  }
}

void LiveRun::WriteDetections() {
  while (auto item = write_queue_.Pop()) {
    try {
      detections_writer_.Write(item->detections);
    } catch (const std::exception& e) {
      SetFault(std::string("detections: ") + e.what());
    }
  }
}

detect::Detections LiveRun::Process(core::Frame* frame) {
  if (setup_.model_override) frame->depth_model = *setup_.model_override;
  return pipeline_.Process(*frame);
}

void LiveRun::DetectFrames() {
  LiveViewRenderer renderer;  // overlay PNGs (headless)
  while (auto item = detect_queue_.Pop()) {
    if (faulted_) continue;  // a fault: drain without work
    std::optional<Processed> out = DetectOne(&*item);
    if (!out) continue;
    if (!options_.overlay_dir.empty()) WriteOverlay(&renderer, *out);
    if (options_.window) {
      std::lock_guard<std::mutex> lock(display_mutex_);
      display_item_ = Processed{out->frame, out->detections, out->obstacle_mask};
      display_new_ = true;
    }
    write_queue_.PushWait(std::move(*out));
  }
  detection_done_ = true;
}

std::optional<Processed> LiveRun::DetectOne(Captured* item) {
  const auto t0 = Clock::now();
  Processed out;
  try {
    out.detections = Process(&item->frame);
  } catch (const std::exception& e) {
    SetFault("detect: frame " + std::to_string(item->frame.index) + ": " + e.what());
    return std::nullopt;
  }
  const auto t1 = Clock::now();
  out.obstacle_mask = pipeline_.last().obstacles.obstacle_mask.clone();
  out.frame = std::move(item->frame);
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    timings_.latencies_ms.push_back(Ms(t1 - item->captured_at));
    timings_.pipeline_ms.push_back(Ms(t1 - t0));
    if (!timings_.first_done) timings_.first_done = t1;
    timings_.last_done = t1;
  }
  ++processed_;
  return out;
}

void LiveRun::WriteOverlay(LiveViewRenderer* renderer, const Processed& out) {
  const cv::Mat view = renderer->Render(out.frame, out.detections, out.obstacle_mask, "");
  try {
    core::WriteImageAtomic(
        (std::filesystem::path(options_.overlay_dir) / (core::FormatTimestamp(out.frame.timestamp_s) + ".png"))
            .string(),
        view);
  } catch (const std::exception& e) {
    SetFault(std::string("overlay: ") + e.what());
  }
}

void LiveRun::CaptureFrames() {
  while (true) {
    if (std::optional<std::string> why = StopBeforeNext()) {
      end_ = *why;
      break;
    }
    LiveResult r = WaitForNext();
    if (r.kind != LiveResult::Kind::kFrame) {
      end_ = StopOn(r);
      break;
    }
    if (options_.warm_up && captured_ == 0) WarmUp(&r.frame);
    Enqueue(std::move(r.frame));
  }
  detect_queue_.Close();
}

std::optional<std::string> LiveRun::StopBeforeNext() {
  if (options_.stop && options_.stop->load()) return "stopped (signal)";
  if (halt_) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    return fault_.empty() ? "window closed" : "fault";
  }
  if (options_.max_frames >= 0 && captured_ >= options_.max_frames) return "frame limit";
  return std::nullopt;
}

LiveResult LiveRun::WaitForNext() {
  LiveResult r;
  const auto wait_start = Clock::now();
  while (true) {
    r = source_.Next(std::min(0.25, options_.frame_timeout_s));
    const bool wait_on = r.kind == LiveResult::Kind::kTimeout &&
                         std::chrono::duration<double>(Clock::now() - wait_start).count() < options_.frame_timeout_s;
    if (!wait_on || (options_.stop && options_.stop->load())) break;
  }
  return r;
}

std::string LiveRun::StopOn(const LiveResult& r) {
  if (options_.stop && options_.stop->load()) return "stopped (signal)";
  if (r.kind == LiveResult::Kind::kEndOfStream) return "end of stream: " + r.message;
  std::string message = r.message;
  if (r.kind == LiveResult::Kind::kTimeout) {
    std::ostringstream m;
    m << source_.Name() << ": no frame for " << options_.frame_timeout_s << " s (unplugged or stalled?)";
    message = m.str();
  }
  if (captured_ == 0) message += "; nothing was captured";
  SetFault(message, false);
  return "fault";
}

void LiveRun::WarmUp(core::Frame* frame) {
  // The detection thread is idle (nothing queued yet), so the pipeline is ours for this call.
  const auto w0 = Clock::now();
  try {
    (void)Process(frame);
  } catch (const std::exception&) {
    // The frame's own turn reports it as a detection fault.
  }
  pipeline_.Reset();
  result_.warm_up_ms = Ms(Clock::now() - w0);
  result_.warm_up_discarded = source_.Resync(!options_.lossless);
}

void LiveRun::Enqueue(core::Frame frame) {
  const auto now = Clock::now();
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    if (!timings_.first_capture) {
      timings_.first_capture = now;
      timings_.cpu_at_first_capture_ms = ProcessCpuMs();
    }
    timings_.last_capture = now;
  }
  ++captured_;
  if (recorder_) record_queue_.PushWait(frame);  // shares the pixels (cv::Mat), written as is
  Captured item{std::move(frame), now};
  if (options_.lossless) {
    detect_queue_.PushWait(std::move(item));
    return;
  }
  for (const Captured& stale : detect_queue_.PushDropOldest(std::move(item))) {
    ++dropped_;
    if (dropped_indices_.size() < 1000) dropped_indices_.push_back(stale.frame.index);
  }
}

void LiveRun::ShowWindow() {
  const std::string title = "wheelsight live: " + source_.Name();
  cv::namedWindow(title, cv::WINDOW_AUTOSIZE);
  LiveViewRenderer renderer;
  while (!detection_done_) {
    std::optional<Processed> item;
    {
      std::lock_guard<std::mutex> lock(display_mutex_);
      if (display_new_) {
        item = display_item_;
        display_new_ = false;
      }
    }
    if (item) {
      std::ostringstream status;
      status.precision(1);
      status << std::fixed << "frames " << processed_ << "  dropped " << dropped_ << "  " << source_.StatusLine();
      cv::imshow(title, renderer.Render(item->frame, item->detections, item->obstacle_mask, status.str()));
    }
    const int key = cv::waitKey(10);
    if (key == 27 || key == 'q') halt_ = true;
    if (cv::getWindowProperty(title, cv::WND_PROP_VISIBLE) < 1) halt_ = true;
  }
  cv::destroyWindow(title);
}

}  // namespace

LiveRunResult RunLive(LiveSource& source, const LiveRunOptions& options) {
  // Bad options are an input error before anything is touched.
  CheckLiveRunOptions(options);
  // Option names and values are checked before the device is touched; the
  // preset needs the source's depth model, known once it is open.
  detect::OptionsFromJson(options.detect_overrides, "--set", options.pipeline.value_or(detect::PipelineOptions()));
  // A fault opening the source is the run's result; nothing is written.
  try {
    source.Open();
  } catch (const LiveFault& e) {
    LiveRunResult result;
    result.end = "fault";
    result.fault = e.what();
    return result;
  }
  // The depth model and the detection options, now that the source is open.
  const LivePipelineSetup setup = ResolveLivePipeline(source, options);
  // The output folders and queues; the threads until capture stops and the
  // queues drain; then both folders finished and the figures.
  LiveRun run(source, options, setup);
  run.Run();
  return run.Finish();
}

}  // namespace wheelsight::live
