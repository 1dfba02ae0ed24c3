#include "live/openni2.h"

#include <OpenNI.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "core/check.h"

namespace wheelsight::live {

namespace {

core::PinholeCamera CameraOf(const openni::VideoStream& stream) {
  const openni::VideoMode mode = stream.getVideoMode();
  core::PinholeCamera c;
  c.width = mode.getResolutionX();
  c.height = mode.getResolutionY();
  c.fx = c.width / 2.0 / std::tan(stream.getHorizontalFieldOfView() / 2.0);
  c.fy = c.height / 2.0 / std::tan(stream.getVerticalFieldOfView() / 2.0);
  c.cx = (c.width - 1) / 2.0;
  c.cy = (c.height - 1) / 2.0;
  return c;
}

std::string Error(const std::string& what) {
  const char* e = openni::OpenNI::getExtendedError();
  std::string text = e ? e : "";
  for (char& ch : text) if (ch == '\n' || ch == '\r') ch = ' ';
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return what + (text.empty() ? "" : " (OpenNI: " + text + ")");
}

}  // namespace

struct OpenNi2Source::Impl {
  bool initialized = false;
  openni::Device device;
  openni::VideoStream depth, color;
  bool has_color = false;
  bool registered = false;
  bool is_file = false;
  int depth_frames_in_file = -1;
  int depth_frames_read = 0;
  int64_t next_index = 0;
  uint64_t first_timestamp_us = 0;
  bool have_first = false;
  cv::Mat last_color;
  core::PinholeCamera depth_camera, color_camera;
  bool ended = false;
};

OpenNi2Source::OpenNi2Source(std::string file, bool realtime) : file_(std::move(file)), realtime_(realtime) {}

OpenNi2Source::~OpenNi2Source() { Close(); }

void OpenNi2Source::Open() {
  if (!file_.empty() && !std::filesystem::is_regular_file(file_)) {
    throw LiveFault("openni2: recording " + file_ + " not found");
  }
  impl_ = std::make_unique<Impl>();
  Impl& s = *impl_;
  if (openni::OpenNI::initialize() != openni::STATUS_OK) throw LiveFault(Error("openni2: initialisation failed"));
  s.initialized = true;
  const char* uri = file_.empty() ? openni::ANY_DEVICE : file_.c_str();
  if (s.device.open(uri) != openni::STATUS_OK) {
    throw LiveFault(file_.empty() ? Error("openni2: no device found; is the camera plugged in?")
                                  : Error("openni2: cannot open recording " + file_));
  }
  s.is_file = s.device.isFile();
  if (!s.device.hasSensor(openni::SENSOR_DEPTH) || s.depth.create(s.device, openni::SENSOR_DEPTH) != openni::STATUS_OK) {
    throw LiveFault(Error("openni2: " + Name() + " has no depth stream"));
  }
  if (s.device.hasSensor(openni::SENSOR_COLOR) && s.color.create(s.device, openni::SENSOR_COLOR) == openni::STATUS_OK) {
    s.has_color = true;
  }
  if (!s.is_file) {
    // 640x480 at 30 Hz, depth in millimetres, RGB888, where the device offers them.
    auto pick = [](openni::VideoStream& stream, bool depth) {
      const auto& modes = stream.getSensorInfo().getSupportedVideoModes();
      for (int i = 0; i < modes.getSize(); ++i) {
        const openni::VideoMode& m = modes[i];
        const bool format = depth ? m.getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_1_MM
                                  : m.getPixelFormat() == openni::PIXEL_FORMAT_RGB888;
        if (format && m.getResolutionX() == 640 && m.getResolutionY() == 480 && m.getFps() == 30) {
          stream.setVideoMode(m);
          return;
        }
      }
    };
    pick(s.depth, true);
    if (s.has_color) pick(s.color, false);
  }
  if (s.has_color && s.device.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR)) {
    s.registered = s.device.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) == openni::STATUS_OK;
  }
  if (s.has_color) s.device.setDepthColorSyncEnabled(true);
  if (s.is_file) {
    openni::PlaybackControl* playback = s.device.getPlaybackControl();
    if (playback) {
      playback->setRepeatEnabled(false);
      playback->setSpeed(realtime_ ? 1.0f : -1.0f);  // -1: a frame per read, as fast as taken
      s.depth_frames_in_file = playback->getNumberOfFrames(s.depth);
    }
    if (s.depth_frames_in_file == 0) throw LiveFault("openni2: recording " + file_ + " is empty (no depth frames)");
  }
  if (s.depth.start() != openni::STATUS_OK) throw LiveFault(Error("openni2: cannot start the depth stream"));
  if (s.has_color && s.color.start() != openni::STATUS_OK) s.has_color = false;
  s.depth_camera = CameraOf(s.depth);
  if (s.has_color) s.color_camera = CameraOf(s.color);
  if (s.registered) s.depth_camera = s.color_camera;
}

LiveResult OpenNi2Source::Next(double timeout_s) {
  WS_CHECK(impl_ != nullptr, "OpenNi2Source::Next before Open");
  Impl& s = *impl_;
  if (s.ended) return LiveResult::End("end of the recording");
  if (s.is_file && s.depth_frames_in_file > 0 && s.depth_frames_read >= s.depth_frames_in_file) {
    s.ended = true;
    return LiveResult::End("end of the recording (" + std::to_string(s.depth_frames_read) + " frames)");
  }
  const int timeout_ms = static_cast<int>(std::ceil(timeout_s * 1000.0));
  while (true) {
    openni::VideoStream* streams[2] = {&s.depth, &s.color};
    int ready = -1;
    const openni::Status st = openni::OpenNI::waitForAnyStream(streams, s.has_color ? 2 : 1, &ready, timeout_ms);
    if (st != openni::STATUS_OK) {
      if (s.is_file) {
        s.ended = true;
        return LiveResult::End("end of the recording (" + std::to_string(s.depth_frames_read) + " frames)");
      }
      return LiveResult::Timeout(Error("openni2: no frame for " + std::to_string(timeout_s) + " s (unplugged?)"));
    }
    openni::VideoFrameRef ref;
    if (streams[ready]->readFrame(&ref) != openni::STATUS_OK || !ref.isValid()) {
      return LiveResult::Fault(Error("openni2: reading a frame failed (device lost?)"));
    }
    if (ready == 1) {
      const openni::PixelFormat f = ref.getVideoMode().getPixelFormat();
      if (f != openni::PIXEL_FORMAT_RGB888) return LiveResult::Fault("openni2: colour stream is not RGB888");
      cv::Mat rgb(ref.getHeight(), ref.getWidth(), CV_8UC3, const_cast<void*>(ref.getData()), ref.getStrideInBytes());
      cv::cvtColor(rgb, s.last_color, cv::COLOR_RGB2BGR);
      continue;
    }
    ++s.depth_frames_read;
    const openni::PixelFormat f = ref.getVideoMode().getPixelFormat();
    double scale = 0.0;
    if (f == openni::PIXEL_FORMAT_DEPTH_1_MM) scale = 0.001;
    else if (f == openni::PIXEL_FORMAT_DEPTH_100_UM) scale = 0.0001;
    else return LiveResult::Fault("openni2: depth stream is neither DEPTH_1_MM nor DEPTH_100_UM");
    if (ref.getWidth() != s.depth_camera.width || ref.getHeight() != s.depth_camera.height) {
      return LiveResult::Fault("openni2: depth frame " + std::to_string(ref.getFrameIndex()) + " is " +
                               std::to_string(ref.getWidth()) + "x" + std::to_string(ref.getHeight()) +
                               ", the stream's mode " + std::to_string(s.depth_camera.width) + "x" +
                               std::to_string(s.depth_camera.height));
    }
    cv::Mat mm(ref.getHeight(), ref.getWidth(), CV_16U, const_cast<void*>(ref.getData()), ref.getStrideInBytes());
    core::Frame frame;
    frame.index = s.next_index++;
    if (!s.have_first) {
      s.first_timestamp_us = ref.getTimestamp();
      s.have_first = true;
    }
    frame.timestamp_s = (ref.getTimestamp() - s.first_timestamp_us) * 1e-6;
    frame.sensor = SensorModel();
    frame.depth_model = DescribeDepth();
    frame.depth_camera = s.depth_camera;
    mm.convertTo(frame.depth_m, CV_32F, scale);
    if (s.has_color && !s.last_color.empty()) {
      frame.color_camera = s.color_camera;
      frame.color_bgr = s.last_color.clone();
      if (s.registered) frame.registered_depth_m = frame.depth_m;
    }
    return LiveResult::Frame(std::move(frame));
  }
}

void OpenNi2Source::Close() {
  if (!impl_) return;
  Impl& s = *impl_;
  if (s.depth.isValid()) {
    s.depth.stop();
    s.depth.destroy();
  }
  if (s.color.isValid()) {
    s.color.stop();
    s.color.destroy();
  }
  if (s.device.isValid()) s.device.close();
  if (s.initialized) openni::OpenNI::shutdown();
  impl_.reset();
}

core::DepthModel OpenNi2Source::DescribeDepth() const {
  // OpenNI2 devices (Kinect v1 through the freenect driver, Asus Xtion,
  // PrimeSense Carmine) are structured light of the Kinect v1's class.
  return core::TumDepthModel(impl_ ? impl_->depth_camera.fx : core::PinholeCamera().fx);
}

core::SequenceManifest OpenNi2Source::RecordingManifest() const {
  core::SequenceManifest m;
  m.sensor = SensorModel();
  m.depth_model = DescribeDepth();
  m.fps = 30.0;
  if (impl_) {
    m.streams = {{"depth", impl_->depth_camera, core::Rigid3d::Identity()}};
    if (impl_->has_color) m.streams.push_back({"rgb", impl_->color_camera, core::Rigid3d::Identity()});
    m.extra = {{"live_source", Name()}, {"registered_to_color", impl_->registered}};
  }
  return m;
}

}  // namespace wheelsight::live
