// `--source openni2[:FILE.oni]`: a PrimeSense/Kinect/Xtion device through
// OpenNI2 (Debian's libopenni2-0 with its PS1080 driver), or an OpenNI .oni
// recording (its OniFile driver). Depth is registered to the colour camera by
// the device (IMAGE_REGISTRATION_DEPTH_TO_COLOR, frame sync on) when it can,
// so the depth grid is the colour camera's; intrinsics come from the streams'
// fields of view (f = w / 2 / tan(fov / 2), principal point at the centre).
// A recording plays once (no repeat), at its own speed or, with
// LiveSourceOptions::realtime false, frame by frame as fast as taken.
#pragma once

#include <memory>
#include <string>

#include "live/source.h"

namespace wheelsight::live {

class OpenNi2Source : public LiveSource {
 public:
  // file empty = the first device found.
  explicit OpenNi2Source(std::string file, bool realtime = true);
  ~OpenNi2Source() override;
  std::string Name() const override { return file_.empty() ? "openni2" : "openni2:" + file_; }
  std::string SensorModel() const override { return "live:openni2"; }
  core::DepthModel DescribeDepth() const override;
  void Open() override;
  LiveResult Next(double timeout_s) override;
  void Close() override;
  core::SequenceManifest RecordingManifest() const override;

 private:
  struct Impl;
  std::string file_;
  bool realtime_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wheelsight::live
