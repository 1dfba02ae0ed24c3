#include "live/freenect.h"

#include <libfreenect.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/check.h"

namespace wheelsight::live {
namespace fs = std::filesystem;

namespace {

constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr double kGravity = 9.80665;

void DepthTrampoline(freenect_device* dev, void* data, uint32_t timestamp) {
  static_cast<FreenectSource*>(freenect_get_user(dev))->OnDepth(data, timestamp);
}

void VideoTrampoline(freenect_device* dev, void* data, uint32_t timestamp) {
  static_cast<FreenectSource*>(freenect_get_user(dev))->OnVideo(data, timestamp);
}

// First line of a fakenect PGM/PPM: "P5 640 480 65535" or "P6 640 480 255".
void CheckHeader(const fs::path& path, const char* magic, int max_value) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw LiveFault("kinect: recording frame " + path.string() + " cannot be opened");
  std::string line;
  std::getline(in, line);
  std::istringstream words(line);
  std::string m;
  int w = 0, h = 0, maxv = 0;
  words >> m >> w >> h >> maxv;
  if (m != magic || maxv != max_value) {
    throw LiveFault("kinect: recording frame " + path.string() + " has header '" + line + "', expected '" + magic +
                    " 640 480 " + std::to_string(max_value) + "'");
  }
  if (w != kWidth || h != kHeight) {
    throw LiveFault("kinect: recording frame " + path.string() + " is " + std::to_string(w) + "x" +
                    std::to_string(h) + ", expected 640x480 (the Kinect's 11-bit/RGB mode)");
  }
  const auto bytes = fs::file_size(path);
  const uintmax_t payload = static_cast<uintmax_t>(kWidth) * kHeight * (magic[1] == '5' ? 2 : 3);
  if (bytes < payload + line.size() + 1) {
    throw LiveFault("kinect: recording frame " + path.string() + " is truncated (" + std::to_string(bytes) +
                    " bytes, header plus " + std::to_string(payload) + " expected)");
  }
}

}  // namespace

FreenectSource::FreenectSource(int device_index, FreenectOptions options)
    : device_index_(device_index), options_(std::move(options)), to_depth_(options_.calibration) {
  options_.calibration.Validate("kinect calibration");
  if (device_index_ < 0) core::ThrowInputError("--kinect-device", "must be >= 0");
}

FreenectSource::~FreenectSource() { Close(); }

void FreenectSource::CheckFakenectRecording(const std::string& dir) {
  const fs::path index = fs::path(dir) / "INDEX.txt";
  std::ifstream in(index);
  if (!in) throw LiveFault("kinect: fakenect recording " + index.string() + " not found (FAKENECT_PATH=" + dir + ")");
  std::string line;
  int depth_frames = 0, lines = 0;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    ++lines;
    const fs::path file = fs::path(dir) / line;
    // error_code overloads: a listed name the OS refuses (e.g. ENAMETOOLONG,
    // fuzz_fakenect_index crash-42fbed6a) is a fault, not a filesystem_error.
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) {
      throw LiveFault("kinect: " + index.string() + " line " + std::to_string(lines) + " lists " + line +
                      (ec ? ", which cannot be read (" + ec.message() + ")" : ", which does not exist"));
    }
    if (line[0] == 'd') {
      CheckHeader(file, "P5", 65535);
      ++depth_frames;
    } else if (line[0] == 'r') {
      CheckHeader(file, "P6", 255);
    } else if (line[0] == 'a') {
      const uintmax_t bytes = fs::file_size(file, ec);
      if (ec || bytes != sizeof(freenect_raw_tilt_state)) {
        throw LiveFault("kinect: accelerometer record " + file.string() + " has " +
                        (ec ? "no readable size (" + ec.message() + ")" : std::to_string(bytes) + " bytes") + ", expected " +
                        std::to_string(sizeof(freenect_raw_tilt_state)));
      }
    } else {
      throw LiveFault("kinect: " + index.string() + " line " + std::to_string(lines) + " '" + line +
                      "' is not a d-/r-/a- record");
    }
  }
  if (depth_frames == 0) throw LiveFault("kinect: fakenect recording " + dir + " is empty (no depth frame in INDEX.txt)");
}

void FreenectSource::Open() {
  WS_CHECK(ctx_ == nullptr, "FreenectSource opened twice");
  if (const char* path = std::getenv("FAKENECT_PATH"); path && *path) {
    fakenect_ = true;
    CheckFakenectRecording(path);
  }
  if (freenect_init(&ctx_, nullptr) < 0) {
    ctx_ = nullptr;
    throw LiveFault("kinect: freenect_init failed (no USB access?)");
  }
  freenect_set_log_level(ctx_, FREENECT_LOG_FATAL);
  freenect_select_subdevices(ctx_, static_cast<freenect_device_flags>(FREENECT_DEVICE_CAMERA | FREENECT_DEVICE_MOTOR));
  const int devices = freenect_num_devices(ctx_);
  if (devices <= device_index_) {
    freenect_shutdown(ctx_);
    ctx_ = nullptr;
    throw LiveFault("kinect: no Kinect found (" + std::to_string(std::max(devices, 0)) +
                    " device(s) on USB, device " + std::to_string(device_index_) +
                    " wanted); is it plugged in and powered?");
  }
  if (freenect_open_device(ctx_, &dev_, device_index_) < 0) {
    freenect_shutdown(ctx_);
    ctx_ = nullptr;
    dev_ = nullptr;
    throw LiveFault("kinect: cannot open device " + std::to_string(device_index_) +
                    " (in use by another program, or no permission on /dev/bus/usb?)");
  }
  freenect_set_user(dev_, this);
  const freenect_frame_mode depth_mode = freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT);
  const freenect_frame_mode video_mode = freenect_find_video_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_VIDEO_RGB);
  if (!depth_mode.is_valid || !video_mode.is_valid || freenect_set_depth_mode(dev_, depth_mode) < 0 ||
      freenect_set_video_mode(dev_, video_mode) < 0) {
    Close();
    throw LiveFault("kinect: the device refuses 640x480 11-bit depth / RGB");
  }
  freenect_set_depth_callback(dev_, DepthTrampoline);
  freenect_set_video_callback(dev_, VideoTrampoline);
  if (freenect_start_depth(dev_) < 0 || freenect_start_video(dev_) < 0) {
    Close();
    throw LiveFault("kinect: cannot start the depth and video streams");
  }
  stop_ = false;
  thread_ = std::thread([this] { CaptureLoop(); });
}

void FreenectSource::CaptureLoop() {
  while (!stop_) {
    timeval timeout{0, 100000};
    const int r = freenect_process_events_timeout(ctx_, &timeout);
    if (r < 0) {
      if (pending_) EmitPending(last_color_);
      if (fakenect_) {
        Push(LiveResult::End("end of the fakenect recording"));
      } else {
        Push(LiveResult::Fault("kinect: device lost (freenect_process_events returned " + std::to_string(r) +
                               "): unplugged?"));
      }
      return;
    }
  }
}

double FreenectSource::TicksToSeconds(uint32_t ticks) {
  if (!first_ticks_) {
    first_ticks_ = ticks;
    last_ticks_ = ticks;
    return 0.0;
  }
  wrapped_s_ += static_cast<uint32_t>(ticks - last_ticks_) / options_.timestamp_ticks_per_s;
  last_ticks_ = ticks;
  return wrapped_s_;
}

void FreenectSource::OnDepth(const void* data, uint32_t timestamp) {
  const freenect_frame_mode mode = freenect_get_current_depth_mode(dev_);
  if (pending_) EmitPending(last_color_);  // no colour came between two depth frames
  if (mode.width != kWidth || mode.height != kHeight) {
    Push(LiveResult::Fault("kinect: depth frame is " + std::to_string(mode.width) + "x" +
                           std::to_string(mode.height) + ", expected 640x480"));
    stop_ = true;
    return;
  }
  core::Frame frame;
  frame.index = next_index_++;
  frame.timestamp_s = TicksToSeconds(timestamp);
  frame.sensor = SensorModel();
  frame.depth_model = DescribeDepth();
  frame.depth_camera = options_.calibration.ir_camera;
  frame.color_camera = options_.calibration.rgb_camera;
  frame.depth_from_color = options_.calibration.DepthFromColor();
  cv::Mat raw(kHeight, kWidth, CV_16U, const_cast<void*>(data));
  frame.raw_disparity = raw.clone();
  frame.raw_disparity.setTo(core::kKinectNoReading, frame.raw_disparity > core::kKinectNoReading);
  frame.depth_m = to_depth_.Convert(frame.raw_disparity);
  // Accelerometer and tilt: read, never set.
  if (freenect_update_tilt_state(dev_) >= 0) {
    freenect_raw_tilt_state* state = freenect_get_tilt_state(dev_);
    double ax = 0, ay = 0, az = 0;
    freenect_get_mks_accel(state, &ax, &ay, &az);
    const Eigen::Vector3d accel(ax, ay, az);
    std::lock_guard<std::mutex> lock(mutex_);
    if (state->tilt_angle != -128) tilt_deg_ = freenect_get_tilt_degs(state);
    if (accel.norm() > 0.2 * kGravity) {  // all zero = no accelerometer data (e.g. a recording without a- records)
      last_accel_ = accel;
      frame.gravity_in_cam = -(options_.accel_axis_sign.cwiseProduct(accel)).normalized();
    }
  }
  pending_ = std::move(frame);
}

void FreenectSource::OnVideo(const void* data, uint32_t timestamp) {
  const freenect_frame_mode mode = freenect_get_current_video_mode(dev_);
  if (mode.width != kWidth || mode.height != kHeight) {
    Push(LiveResult::Fault("kinect: video frame is " + std::to_string(mode.width) + "x" +
                           std::to_string(mode.height) + ", expected 640x480"));
    stop_ = true;
    return;
  }
  cv::Mat rgb(kHeight, kWidth, CV_8UC3, const_cast<void*>(data));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  last_color_ = bgr;
  if (pending_) EmitPending(bgr);
}

void FreenectSource::EmitPending(std::optional<cv::Mat> color) {
  core::Frame frame = std::move(*pending_);
  pending_.reset();
  if (color) frame.color_bgr = *color;
  Push(LiveResult::Frame(std::move(frame)));
}

void FreenectSource::Push(LiveResult result) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (finished_) return;
  if (result.kind != LiveResult::Kind::kFrame) finished_ = true;
  // The driver's thread waits for room (bounded memory); Close() releases it.
  cv_.wait(lock, [&] { return stop_ || static_cast<int>(queue_.size()) < options_.queue_frames ||
                              result.kind != LiveResult::Kind::kFrame; });
  queue_.push_back(std::move(result));
  cv_.notify_all();
}

LiveResult FreenectSource::Next(double timeout_s) {
  std::unique_lock<std::mutex> lock(mutex_);
  const bool got = cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return !queue_.empty(); });
  if (!got) {
    std::ostringstream msg;
    msg << "kinect: no frame for " << timeout_s << " s (unplugged or stalled?)";
    return LiveResult::Timeout(msg.str());
  }
  LiveResult r = std::move(queue_.front());
  if (r.kind == LiveResult::Kind::kFrame) queue_.pop_front();  // end/fault stay: every later call sees them
  cv_.notify_all();
  return r;
}

int FreenectSource::Resync(bool discard_buffered) {
  if (!discard_buffered) return 0;
  std::lock_guard<std::mutex> lock(mutex_);
  int discarded = 0;
  while (!queue_.empty() && queue_.front().kind == LiveResult::Kind::kFrame) {
    queue_.pop_front();
    ++discarded;
  }
  cv_.notify_all();
  return discarded;
}

void FreenectSource::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    cv_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
  if (dev_) {
    freenect_stop_depth(dev_);
    freenect_stop_video(dev_);
    freenect_close_device(dev_);
    dev_ = nullptr;
  }
  if (ctx_) {
    freenect_shutdown(ctx_);
    ctx_ = nullptr;
  }
}

core::DepthModel FreenectSource::DescribeDepth() const {
  return sensors::KinectV1DepthModel(options_.calibration, /*simulated=*/false);
}

core::SequenceManifest FreenectSource::RecordingManifest() const {
  const sensors::KinectCalibration& cal = options_.calibration;
  core::SequenceManifest m;
  m.sensor = SensorModel();
  m.depth_model = DescribeDepth();
  m.fps = 30.0;
  m.streams = {{"depth", cal.ir_camera, core::Rigid3d::Identity()},
               {"raw", cal.ir_camera, core::Rigid3d::Identity()},
               {"rgb", cal.rgb_camera, cal.DepthFromColor()}};
  m.sensor_parameters = {{"ir_fx", cal.ir_camera.fx}, {"ir_fy", cal.ir_camera.fy}, {"ir_cx", cal.ir_camera.cx},
                         {"ir_cy", cal.ir_camera.cy}, {"baseline_m", cal.baseline_m},
                         {"raw_at_infinity", cal.raw_at_infinity}, {"raw_per_px", cal.raw_per_px},
                         {"depth_formula", "z = raw_per_px * ir_fx * baseline_m / (raw_at_infinity - raw)"}};
  m.extra = {{"live_source", fakenect_ ? "kinect (fakenect)" : "kinect"}};
  if (const char* path = std::getenv("FAKENECT_PATH"); fakenect_ && path) m.extra["fakenect_path"] = path;
  return m;
}

std::string FreenectSource::StatusLine() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::ostringstream s;
  if (tilt_deg_) s << "tilt " << *tilt_deg_ << " deg";
  if (last_accel_) {
    if (tilt_deg_) s << ", ";
    s << "accel " << last_accel_->x() << " " << last_accel_->y() << " " << last_accel_->z() << " m/s^2";
  }
  return s.str();
}

}  // namespace wheelsight::live
