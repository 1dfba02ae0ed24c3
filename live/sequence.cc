#include "live/sequence.h"

#include <filesystem>
#include <thread>

#include "core/check.h"

namespace wheelsight::live {

SequenceSource::SequenceSource(std::string dir, const LiveSourceOptions& options)
    : dir_(std::move(dir)), options_(options) {}

std::string SequenceSource::SensorModel() const {
  return reader_ && !reader_->manifest().sensor.empty() ? reader_->manifest().sensor : "tum";
}

core::DepthModel SequenceSource::DescribeDepth() const {
  return reader_ ? reader_->manifest().depth_model : core::TumDepthModel(core::PinholeCamera().fx);
}

void SequenceSource::Open() {
  if (!std::filesystem::is_directory(dir_)) throw LiveFault("sequence: " + dir_ + " is not a folder");
  try {
    reader_ = std::make_unique<core::SequenceReader>(dir_, options_.tum_intrinsics);
  } catch (const core::InputError& e) {
    throw LiveFault(std::string("sequence: ") + e.what());
  }
  if (reader_->size() == 0) throw LiveFault("sequence: " + dir_ + " is empty (no frames)");
  next_ = 0;
  if (options_.preload) {
    preloaded_.clear();
    for (int i = 0; i < reader_->size(); ++i) {
      try {
        preloaded_.push_back(reader_->ReadFrame(i));
      } catch (const core::InputError& e) {
        preload_failed_at_ = i;
        preload_failure_ = e.what();
        break;
      }
    }
  }
}

LiveResult SequenceSource::Next(double timeout_s) {
  WS_CHECK(reader_ != nullptr, "SequenceSource::Next before Open");
  if (failed_) return LiveResult::Fault(failure_);
  if (next_ >= reader_->size()) return LiveResult::End("end of the sequence (" + std::to_string(next_) + " frames)");
  if (options_.realtime) {
    if (next_ == 0) start_ = std::chrono::steady_clock::now();
    const double offset_s = reader_->Timestamp(next_) - reader_->Timestamp(0);
    std::this_thread::sleep_until(start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                               std::chrono::duration<double>(offset_s)));
  }
  const int i = next_++;
  core::Frame frame;
  try {
    if (!options_.preload) {
      frame = reader_->ReadFrame(i);
    } else if (i == preload_failed_at_) {
      throw core::InputError(preload_failure_);
    } else {
      frame = std::move(preloaded_[i]);
    }
  } catch (const core::InputError& e) {
    failed_ = true;
    failure_ = "sequence: frame " + std::to_string(i) + ": " + e.what();
    return LiveResult::Fault(failure_);
  }
  frame.index = i;
  auto size_of = [](const cv::Mat& m) { return m.empty() ? cv::Size() : m.size(); };
  const cv::Size depth = size_of(frame.depth_m.empty() ? frame.disparity_px : frame.depth_m);
  const cv::Size color = size_of(frame.color_bgr);
  if (i == 0) {
    depth_size_ = depth;
    color_size_ = color;
  } else if (depth != depth_size_ || color != color_size_) {
    failed_ = true;
    auto text = [](cv::Size s) { return std::to_string(s.width) + "x" + std::to_string(s.height); };
    failure_ = "sequence: frame " + std::to_string(i) + " (t=" + core::FormatTimestamp(frame.timestamp_s) +
               ") has depth " + text(depth) + " / colour " + text(color) + ", the first frame " + text(depth_size_) +
               " / " + text(color_size_);
    return LiveResult::Fault(failure_);
  }
  return LiveResult::Frame(std::move(frame));
}

int SequenceSource::Resync(bool /*discard_buffered*/) {
  // A replay buffers nothing: it only moves its clock, so that the frame after
  // the one delivered last is due as long after now as after that frame.
  if (options_.realtime && reader_ && next_ > 0) {
    const double delivered_offset_s = reader_->Timestamp(next_ - 1) - reader_->Timestamp(0);
    start_ = std::chrono::steady_clock::now() -
             std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                 std::chrono::duration<double>(delivered_offset_s));
  }
  return 0;
}

core::SequenceManifest SequenceSource::RecordingManifest() const {
  WS_CHECK(reader_ != nullptr, "RecordingManifest before Open");
  core::SequenceManifest m = reader_->manifest();
  m.has_ground_truth = false;
  m.frame_count = 0;
  m.extra["live_source"] = "sequence:" + dir_;
  return m;
}

}  // namespace wheelsight::live
