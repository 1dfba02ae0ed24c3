// The detections folder (contract run-and-metrics.md, "Detections folder"):
//   frames.jsonl       one DetectionsToJson line per frame, in time order
//   ground/<ts>.png    ground mask on the depth grid (255 = ground), when the frame has one
//   top_down/<ts>.png  top-down map, when the frame has one
//   detections.json    summary, written LAST (temporary file + rename): a folder
//                      without it is an interrupted run and every reader refuses it.
#pragma once

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "detect/detections.h"

namespace wheelsight::detect {

inline constexpr const char* kDetectionsFormat = "wheelsight-detections/1";

// One frame's detections, encoded: its frames.jsonl line and image files.
struct EncodedDetections {
  double timestamp_s = 0.0;
  std::string line;                                                      // without the newline
  std::vector<std::pair<std::string, std::vector<unsigned char>>> files;  // relative path, bytes
  std::vector<std::string> stages;                                       // timing keys
};

class DetectionsWriter {
 public:
  // Creates `dir` (and parents), removes a stale detections.json and starts
  // an empty frames.jsonl. Throws InputError naming the folder on failure.
  explicit DetectionsWriter(std::string dir);
  // The frame's line and images (ground mask, top-down map) encoded. Thread-safe.
  static EncodedDetections Encode(const Detections& detections);
  // Writes an encoded frame: the images first (a line never points at a file
  // that is not there yet), then the line. Timestamps must increase.
  void Write(const EncodedDetections& detections);
  // Encode, then Write.
  void Write(const Detections& detections) { Write(Encode(detections)); }
  // Writes detections.json: format, frame_count, stages (union of timing
  // keys), plus the caller's `summary` fields. Nothing claims completeness before.
  void Finish(const nlohmann::json& summary = nlohmann::json::object());
  const std::string& dir() const { return dir_; }
  int frame_count() const { return frame_count_; }

 private:
  std::string dir_;
  std::ofstream lines_;
  int frame_count_ = 0;
  double last_timestamp_s_ = -1.0;
  std::vector<std::string> stages_;
  bool finished_ = false;
};

class DetectionsReader {
 public:
  // Reads detections.json and every line of frames.jsonl (images are loaded
  // on demand). Throws InputError naming the file, line and field.
  explicit DetectionsReader(std::string dir);
  int size() const { return static_cast<int>(frames_.size()); }
  // The frame's detections without images.
  const Detections& frame(int index) const { return frames_.at(index); }
  // Ground mask of frame `index` (CV_8U), empty when the frame has none.
  cv::Mat LoadGroundMask(int index) const;
  const nlohmann::json& summary() const { return summary_; }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  nlohmann::json summary_;
  std::vector<Detections> frames_;
  std::vector<std::string> ground_paths_;  // relative; "" = none
};

}  // namespace wheelsight::detect
