// `--source sequence:SEQ`: replays a recorded (`live --record`), simulated
// (`simulate`) or plain TUM RGB-D folder through the live path, at the
// sequence's own timestamps (LiveSourceOptions::realtime) or as fast as the
// consumer takes frames. The frames are exactly what core::SequenceReader
// reads, so a replay's detections equal offline `detect` on the same folder.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "core/sequence.h"
#include "live/source.h"

namespace wheelsight::live {

class SequenceSource : public LiveSource {
 public:
  SequenceSource(std::string dir, const LiveSourceOptions& options);
  std::string Name() const override { return "sequence:" + dir_; }
  std::string SensorModel() const override;
  // The sequence's (sequence.json, or the TUM default); before Open, TUM's.
  core::DepthModel DescribeDepth() const override;
  // Throws LiveFault for a missing, malformed or empty folder.
  void Open() override;
  LiveResult Next(double timeout_s) override;
  core::SequenceManifest RecordingManifest() const override;
  // Realtime replay: the next frame is due its own frame period after now.
  int Resync(bool discard_buffered) override;
  int size() const { return reader_ ? reader_->size() : 0; }

 private:
  std::string dir_;
  LiveSourceOptions options_;
  std::unique_ptr<core::SequenceReader> reader_;
  int next_ = 0;
  std::vector<core::Frame> preloaded_;  // LiveSourceOptions::preload
  int preload_failed_at_ = -1;
  std::string preload_failure_;
  cv::Size depth_size_, color_size_;
  std::chrono::steady_clock::time_point start_;
  bool failed_ = false;
  std::string failure_;
};

}  // namespace wheelsight::live
