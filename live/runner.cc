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
  if (detections.nearest_obstacle_m) line << "  nearest " << *detections.nearest_obstacle_m << " m";
  cv::putText(out, line.str(), cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 3);
  cv::putText(out, line.str(), cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1);
  if (!status.empty()) {
    cv::putText(out, status, cv::Point(8, out.rows - 10), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3);
    cv::putText(out, status, cv::Point(8, out.rows - 10), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1);
  }
  return out;
}

LiveRunResult RunLive(LiveSource& source, const LiveRunOptions& options) {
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
  LiveRunResult result;
  // Option names and values are checked before the device is touched; the
  // preset needs the source's depth model, known once it is open.
  detect::OptionsFromJson(options.detect_overrides, "--set", options.pipeline.value_or(detect::PipelineOptions()));

  try {
    source.Open();
  } catch (const LiveFault& e) {
    result.end = "fault";
    result.fault = e.what();
    return result;
  }
  result.pipeline_sensor = options.pipeline_sensor.empty() ? source.SensorModel() : options.pipeline_sensor;
  // A depth model other than the source's replaces the one its frames carry.
  std::optional<core::DepthModel> model_override = options.depth_model;
  if (!model_override && !options.pipeline_sensor.empty()) {
    const core::DepthModel m = source.DescribeDepth();
    model_override = core::LegacyDepthModel(options.pipeline_sensor, m.focal_px, m.baseline_m, m.frame_rate_hz);
  }
  const core::DepthModel depth_model = model_override.value_or(source.DescribeDepth());
  const detect::PipelineOptions pipeline_options =
      options.pipeline ? detect::OptionsFromJson(options.detect_overrides, "--set", *options.pipeline)
                       : detect::ResolveOptions(depth_model, options.detect_overrides);
  std::string why;
  if (!pipeline_options.Check(&why)) core::ThrowInputError("pipeline options", why);
  detect::Pipeline pipeline(pipeline_options);
  auto process = [&](core::Frame* frame) {
    if (model_override) frame->depth_model = *model_override;
    return pipeline.Process(*frame);
  };

  detect::DetectionsWriter detections_writer(options.out_dir);
  std::optional<core::SequenceWriter> recorder;
  if (!options.record_dir.empty()) {
    core::SequenceManifest manifest = source.RecordingManifest();
    manifest.program_version = WHEELSIGHT_VERSION;
    manifest.has_ground_truth = false;
    recorder.emplace(options.record_dir, manifest);
  }
  if (!options.overlay_dir.empty()) std::filesystem::create_directories(options.overlay_dir);

  BoundedQueue<Captured> detect_queue(options.queue_capacity);
  BoundedQueue<Processed> write_queue(16);
  BoundedQueue<core::Frame> record_queue(options.record_queue_frames);

  std::mutex stats_mutex;
  std::vector<double> latencies_ms, pipeline_ms;
  std::optional<Clock::time_point> first_capture, last_capture, first_done, last_done;
  double cpu_at_first_capture_ms = 0.0;
  std::atomic<bool> halt{false};     // capture should stop (window closed, detection fault)
  std::atomic<bool> faulted{false};
  std::string fault, end;
  std::atomic<int> dropped{0}, captured{0}, processed{0}, recorded{0};
  std::vector<int64_t> dropped_indices;  // capture thread only until joined

  // Display slot: the newest processed frame.
  std::mutex display_mutex;
  std::optional<Processed> display_item;
  bool display_new = false;
  std::atomic<bool> detection_done{false};

  // A fault stops capture. A source fault lets the frames already captured
  // through (they are good); a detection/writing fault skips the rest.
  auto set_fault = [&](const std::string& message, bool skip_queued = true) {
    std::lock_guard<std::mutex> lock(stats_mutex);
    if (fault.empty()) fault = core::EscapeForMessage(message);  // any exception's what(), a source's message
    if (skip_queued) faulted = true;
    halt = true;
  };

  std::thread recorder_thread;
  if (recorder) {
    recorder_thread = std::thread([&] {
      while (auto frame = record_queue.Pop()) {
        try {
          recorder->WriteFrame(*frame);
          ++recorded;
        } catch (const std::exception& e) {
          set_fault(std::string("record: ") + e.what());
        }
      }
    });
  }

  std::thread writer_thread([&] {
    while (auto item = write_queue.Pop()) {
      try {
        detections_writer.Write(item->detections);
      } catch (const std::exception& e) {
        set_fault(std::string("detections: ") + e.what());
      }
    }
  });

  std::thread detect_thread([&] {
    LiveViewRenderer renderer;  // overlay PNGs (headless)
    while (auto item = detect_queue.Pop()) {
      if (faulted) continue;  // a fault: drain without work
      const auto t0 = Clock::now();
      Processed out;
      try {
        out.detections = process(&item->frame);
      } catch (const std::exception& e) {
        set_fault("detect: frame " + std::to_string(item->frame.index) + ": " + e.what());
        continue;
      }
      const auto t1 = Clock::now();
      out.obstacle_mask = pipeline.last().obstacles.obstacle_mask.clone();
      out.frame = std::move(item->frame);
      {
        std::lock_guard<std::mutex> lock(stats_mutex);
        latencies_ms.push_back(Ms(t1 - item->captured_at));
        pipeline_ms.push_back(Ms(t1 - t0));
        if (!first_done) first_done = t1;
        last_done = t1;
      }
      ++processed;
      if (!options.overlay_dir.empty()) {
        const cv::Mat view = renderer.Render(out.frame, out.detections, out.obstacle_mask, "");
        try {
          core::WriteImageAtomic(
              (std::filesystem::path(options.overlay_dir) / (core::FormatTimestamp(out.frame.timestamp_s) + ".png"))
                  .string(),
              view);
        } catch (const std::exception& e) {
          set_fault(std::string("overlay: ") + e.what());
        }
      }
      if (options.window) {
        std::lock_guard<std::mutex> lock(display_mutex);
        display_item = Processed{out.frame, out.detections, out.obstacle_mask};
        display_new = true;
      }
      write_queue.PushWait(std::move(out));
    }
    detection_done = true;
  });

  std::thread capture_thread([&] {
    while (true) {
      if (options.stop && options.stop->load()) {
        end = "stopped (signal)";
        break;
      }
      if (halt) {
        std::lock_guard<std::mutex> lock(stats_mutex);
        end = fault.empty() ? "window closed" : "fault";
        break;
      }
      if (options.max_frames >= 0 && captured >= options.max_frames) {
        end = "frame limit";
        break;
      }
      // Short waits so a signal is seen promptly; the fault timeout accumulates.
      LiveResult r;
      const auto wait_start = Clock::now();
      while (true) {
        r = source.Next(std::min(0.25, options.frame_timeout_s));
        const bool timed_out = r.kind == LiveResult::Kind::kFault &&
                               std::chrono::duration<double>(Clock::now() - wait_start).count() < options.frame_timeout_s &&
                               r.message.find("no frame for") != std::string::npos;
        if (!timed_out || (options.stop && options.stop->load())) break;
      }
      if (options.stop && options.stop->load() && r.kind != LiveResult::Kind::kFrame) {
        end = "stopped (signal)";
        break;
      }
      if (r.kind == LiveResult::Kind::kEndOfStream) {
        end = "end of stream: " + r.message;
        break;
      }
      if (r.kind == LiveResult::Kind::kFault) {
        std::string message = r.message;
        if (message.find("no frame for") != std::string::npos) {
          std::ostringstream m;
          m << source.Name() << ": no frame for " << options.frame_timeout_s << " s (unplugged or stalled?)";
          message = m.str();
        }
        if (captured == 0 && message.find("no frame") != std::string::npos) message += "; nothing was captured";
        set_fault(message, false);
        end = "fault";
        break;
      }
      if (options.warm_up && captured == 0) {
        // Warm-up (LiveRunOptions::warm_up): the detection thread is idle
        // (nothing queued yet), so the pipeline is ours for this call.
        const auto w0 = Clock::now();
        try {
          (void)process(&r.frame);
        } catch (const std::exception&) {
          // The frame's own turn below reports it as a detection fault.
        }
        pipeline.Reset();
        result.warm_up_ms = Ms(Clock::now() - w0);
        result.warm_up_discarded = source.Resync(!options.lossless);
      }
      const auto now = Clock::now();
      {
        std::lock_guard<std::mutex> lock(stats_mutex);
        if (!first_capture) {
          first_capture = now;
          cpu_at_first_capture_ms = ProcessCpuMs();
        }
        last_capture = now;
      }
      ++captured;
      if (recorder) record_queue.PushWait(r.frame);  // shares the pixels (cv::Mat), written as is
      Captured item{std::move(r.frame), now};
      if (options.lossless) {
        detect_queue.PushWait(std::move(item));
      } else {
        for (const Captured& stale : detect_queue.PushDropOldest(std::move(item))) {
          ++dropped;
          if (dropped_indices.size() < 1000) dropped_indices.push_back(stale.frame.index);
        }
      }
    }
    detect_queue.Close();
  });

  // The calling thread: the window, or wait.
  if (options.window) {
    const std::string title = "wheelsight live: " + source.Name();
    cv::namedWindow(title, cv::WINDOW_AUTOSIZE);
    LiveViewRenderer renderer;
    while (!detection_done) {
      std::optional<Processed> item;
      {
        std::lock_guard<std::mutex> lock(display_mutex);
        if (display_new) {
          item = display_item;
          display_new = false;
        }
      }
      if (item) {
        std::ostringstream status;
        status.precision(1);
        status << std::fixed << "frames " << processed << "  dropped " << dropped << "  " << source.StatusLine();
        cv::imshow(title, renderer.Render(item->frame, item->detections, item->obstacle_mask, status.str()));
      }
      const int key = cv::waitKey(10);
      if (key == 27 || key == 'q') halt = true;
      if (cv::getWindowProperty(title, cv::WND_PROP_VISIBLE) < 1) halt = true;
    }
    cv::destroyWindow(title);
  }
  capture_thread.join();
  detect_thread.join();
  write_queue.Close();
  writer_thread.join();
  record_queue.Close();
  if (recorder_thread.joinable()) recorder_thread.join();
  const double cpu_end_ms = ProcessCpuMs();
  result.source_status = source.StatusLine();
  source.Close();

  result.captured = captured;
  result.processed = processed;
  result.dropped = dropped;
  result.recorded = recorded;
  result.dropped_indices = dropped_indices;
  result.fault = fault;
  result.end = fault.empty() ? end : "fault";
  if (first_capture && last_done) result.wall_s = std::chrono::duration<double>(*last_done - *first_capture).count();
  if (first_capture && last_capture && captured > 1)
    result.capture_fps = (captured - 1) / std::max(1e-9, std::chrono::duration<double>(*last_capture - *first_capture).count());
  // Detection rate: completions per second between the first and last.
  if (processed > 1 && first_done && last_done)
    result.fps = (processed - 1) / std::max(1e-9, std::chrono::duration<double>(*last_done - *first_done).count());
  if (processed > 0 && first_capture) result.cpu_ms_per_frame = (cpu_end_ms - cpu_at_first_capture_ms) / processed;
  // Nearest-rank percentiles (each one a measured time); they stay 0 when no frame was processed.
  if (!latencies_ms.empty()) {
    result.latency_p50_ms = core::NearestRankQuantile(latencies_ms, 0.50);
    result.latency_p95_ms = core::NearestRankQuantile(latencies_ms, 0.95);
    result.latency_max_ms = core::NearestRankQuantile(latencies_ms, 1.0);
    result.pipeline_p50_ms = core::NearestRankQuantile(pipeline_ms, 0.50);
    result.pipeline_p95_ms = core::NearestRankQuantile(pipeline_ms, 0.95);
  }

  // Finish both folders whatever happened: what was captured is complete.
  if (recorder) recorder->Finish();
  nlohmann::json summary = detect::DetectionConfigJson(depth_model, pipeline_options);
  summary["sensor"] = result.pipeline_sensor;
  summary["source"] = source.Name();
  summary["live"] = result.ToJson();
  detections_writer.Finish(summary);
  return result;
}

}  // namespace wheelsight::live
