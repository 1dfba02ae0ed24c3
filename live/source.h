// Live frame sources: real cameras (and recordings replayed through the real
// drivers) delivering the one core::Frame type to the one pipeline.
//
//   kinect             libfreenect async API (live/freenect.h)
//   openni2[:FILE.oni] OpenNI2 device or .oni recording (live/openni2.h)
//   stereo:CALIB.yml   two V4L2 cameras or one side-by-side camera, rectified
//                      with an OpenCV stereo calibration (live/stereo.h)
//   sequence:SEQ       a recorded or simulated sequence, or a plain TUM folder
//                      (live/sequence.h)
//
// Protocol: Open() once (throws LiveFault when the camera is absent, InputError
// for bad user input), then Next(timeout) until it returns kEndOfStream or
// kFault; Close() (also run by the destructor) stops every thread the source
// started. See docs/live.md.
#pragma once

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "core/frame.h"
#include "core/sequence.h"
#include "core/text.h"
#include "sensors/kinect_v1.h"

namespace wheelsight::live {

// A camera or recording fault (absent, unplugged, empty, wrong frame size):
// the message is one line naming the source. It quotes paths and recording
// contents, so it is escaped here (core::EscapeForMessage).
class LiveFault : public std::runtime_error {
 public:
  explicit LiveFault(const std::string& message) : std::runtime_error(core::EscapeForMessage(message)) {}
};

struct LiveResult {
  // kTimeout: no frame arrived within the timeout Next() was given. The
  // runner waits on (in short slices, so a signal stops it) until its own
  // frame timeout has passed, then reports the camera unplugged or stalled.
  enum class Kind { kFrame, kEndOfStream, kFault, kTimeout };
  Kind kind = Kind::kEndOfStream;
  core::Frame frame;     // kFrame
  std::string message;   // kFault, kTimeout (one line), kEndOfStream (why, e.g. "end of recording")

  static LiveResult Frame(core::Frame frame);
  static LiveResult End(std::string why);
  static LiveResult Fault(std::string message);
  static LiveResult Timeout(std::string message);
};

class LiveSource {
 public:
  virtual ~LiveSource() = default;
  // "kinect", "openni2", "openni2:FILE.oni", "stereo:CALIB.yml", "sequence:SEQ".
  virtual std::string Name() const = 0;
  // The source's label in frames and recordings ("live:kinect", "live:openni2",
  // "stereo", a sequence's sensor name). A label only: the detection
  // defaults come from DescribeDepth().
  virtual std::string SensorModel() const = 0;
  // What the depth source is (core/depth_model.h); valid after Open() (a
  // calibration or a recording is read there). Every frame carries it.
  virtual core::DepthModel DescribeDepth() const = 0;
  // Starts the device / opens the recording. Throws LiveFault (camera absent,
  // recording empty or malformed) or core::InputError (bad user input).
  virtual void Open() = 0;
  // The next frame, or the end of the stream, or a fault, or kTimeout when no
  // frame came within timeout_s. Frames come in time order with increasing
  // Frame::index.
  virtual LiveResult Next(double timeout_s) = 0;
  // Stops the device; idempotent.
  virtual void Close() {}
  // What `--record` writes into sequence.json (streams, sensor, parameters).
  virtual core::SequenceManifest RecordingManifest() const = 0;
  // Device state to report (e.g. the Kinect's tilt angle); empty when none.
  virtual std::string StatusLine() const { return ""; }
  // The consumer was busy since the last Next() (the runner's warm-up on the
  // first frame, LiveRunOptions::warm_up) and is ready now. A replay paced at
  // its own timestamps re-anchors its clock so the next frame is due one
  // frame period from now; a streaming device with discard_buffered drops the
  // frames it buffered meanwhile (stale before the run started). Returns how
  // many frames were discarded. Default: nothing to do (sources that read the
  // device synchronously in Next()).
  virtual int Resync(bool discard_buffered) {
    (void)discard_buffered;
    return 0;
  }
};

struct LiveSourceOptions {
  // sequence: replay at the sequence's own timestamps (true) or as fast as
  // the consumer takes frames (false).
  bool realtime = true;
  // sequence: decode every frame into memory at Open() (as a camera delivers
  // decoded buffers), so a replay measures the live path, not PNG decoding.
  // A frame that fails to read is still a fault at its turn in the stream.
  bool preload = false;
  // sequence / TUM: intrinsics for a plain TUM folder (default TUM's).
  std::optional<core::PinholeCamera> tum_intrinsics;
  // kinect: libfreenect device index.
  int kinect_device = 0;
  // stereo: V4L2 devices ("/dev/video0" or an index "0"; a video file also
  // works, which is how the tests feed it). side_by_side non-empty = one
  // camera delivering left|right in one image, left and right ignored.
  std::string stereo_left = "/dev/video0";
  std::string stereo_right = "/dev/video1";
  std::string stereo_side_by_side;
};

// Parses a --source value and builds the source (not yet opened). Throws
// core::InputError naming --source for an unknown kind or a missing argument.
std::unique_ptr<LiveSource> MakeLiveSource(const std::string& spec, const LiveSourceOptions& options);

// Raw 11-bit Kinect disparity to depth as a recording stores it: the Kinect
// model's conversion (KinectCalibration::RawToDepthM), quantised to the
// sequence folder's depth unit (1 / core::kTumDepthScale m), so a recorded
// live session replays bit-identically. 2047 and raw >= doff give 0.
class KinectRawToDepth {
 public:
  explicit KinectRawToDepth(const sensors::KinectCalibration& calibration, double depth_scale = core::kTumDepthScale);
  // raw: CV_16U, values > 2047 are treated as no reading.
  cv::Mat Convert(const cv::Mat& raw) const;
  float operator()(uint16_t raw) const { return raw < 2048 ? lut_[raw] : 0.0f; }

 private:
  float lut_[2048] = {};
};

}  // namespace wheelsight::live
