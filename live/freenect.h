// `--source kinect`: a Kinect v1 through libfreenect's asynchronous API.
//
// freenect_init, device 0 (LiveSourceOptions::kinect_device), 11-bit depth
// (FREENECT_DEPTH_11BIT) and RGB at 640x480, the accelerometer read with
// freenect_update_tilt_state / freenect_get_mks_accel after every depth frame
// as the gravity prior, the tilt angle read (never set). A capture thread
// runs freenect_process_events; each depth frame is paired with the video
// frame that follows it (the order of the device and of fakenect recordings),
// or with none when another depth frame comes first. Raw disparity becomes
// depth with the Kinect model's conversion (KinectCalibration::RawToDepthM).
//
// Under Debian's fakenect (FAKENECT_PATH set, LD_LIBRARY_PATH pointing at the
// fake libfreenect) freenect_process_events < 0 is the end of INDEX.txt: the
// end of the stream. On a real device it means the device is gone (unplugged):
// a fault. Recordings are checked before playback (INDEX.txt present, every
// listed frame readable with the 640x480 header), as fakenect itself exits the
// process on a missing file and copies a fixed 640x480 buffer whatever the
// file holds.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "live/source.h"
#include "sensors/kinect_v1.h"

// libfreenect's opaque types (libfreenect.h is included only in the .cc).
struct _freenect_context;
struct _freenect_device;

namespace wheelsight::live {

struct FreenectOptions {
  // The Kinect model's calibration (intrinsics, baseline, doff): the same
  // numbers the simulator uses (sensors/kinect_v1.h).
  sensors::KinectCalibration calibration;
  // Accelerometer axes to the depth camera's axes. The KXSD9 reads +1 g on
  // the axis pointing up; libfreenect's y reads ~ +819 counts (1 g) with the
  // Kinect standing level (OpenKinect glview's printout), i.e. accelerometer
  // y = -camera y; x is taken along camera x, z then along -camera z (right-
  // handed). Gravity (down) in the camera = -(accel_sign .* accel).
  Eigen::Vector3d accel_axis_sign = Eigen::Vector3d(1.0, -1.0, -1.0);
  // Ticks per second of the device timestamp passed to the callbacks (the
  // PS1080's 60 MHz clock: 100107750 ticks over 1.667 s of wall time in the
  // kinect_planes recording). Frame times are relative to the first frame.
  double timestamp_ticks_per_s = 60.0e6;
  // Frames waiting in the source for the consumer; the driver's thread waits
  // beyond this (libfreenect then drops isochronous packets, as the device does).
  int queue_frames = 4;
};

class FreenectSource : public LiveSource {
 public:
  explicit FreenectSource(int device_index, FreenectOptions options = {});
  ~FreenectSource() override;
  std::string Name() const override { return "kinect"; }
  std::string SensorModel() const override { return "live:kinect"; }
  core::DepthModel DescribeDepth() const override;
  void Open() override;
  LiveResult Next(double timeout_s) override;
  void Close() override;
  core::SequenceManifest RecordingManifest() const override;
  std::string StatusLine() const override;
  // discard_buffered: the depth frames queued while the consumer was busy are
  // dropped (an end or fault already queued stays).
  int Resync(bool discard_buffered) override;

  // libfreenect callbacks (public for the C trampolines).
  void OnDepth(const void* data, uint32_t timestamp);
  void OnVideo(const void* data, uint32_t timestamp);

  // fakenect recordings: INDEX.txt and the header of every listed frame
  // (throws LiveFault naming the file). Public for tests.
  static void CheckFakenectRecording(const std::string& dir);

 private:
  void CaptureLoop();
  void EmitPending(std::optional<cv::Mat> color);
  void Push(LiveResult result);
  double TicksToSeconds(uint32_t ticks);

  int device_index_;
  FreenectOptions options_;
  KinectRawToDepth to_depth_;
  bool fakenect_ = false;
  _freenect_context* ctx_ = nullptr;
  _freenect_device* dev_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};

  // Capture-thread state.
  std::optional<core::Frame> pending_;   // depth waiting for its colour
  std::optional<cv::Mat> last_color_;
  int64_t next_index_ = 0;
  std::optional<uint32_t> first_ticks_;
  uint32_t last_ticks_ = 0;
  double wrapped_s_ = 0.0;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<LiveResult> queue_;
  bool finished_ = false;           // end or fault queued
  std::optional<double> tilt_deg_;  // last read
  std::optional<Eigen::Vector3d> last_accel_;
};

}  // namespace wheelsight::live
