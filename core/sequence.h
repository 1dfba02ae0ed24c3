// The sequence folder (see docs/sequence-format.md): TUM RGB-D compatible at
// its core, plus sequence.json, raw sensor streams and exact ground truth.
//
// Writing is ordered so an interrupted run never leaves a folder whose
// sequence.json claims more than is there: any old sequence.json is removed
// first, frames are written, and sequence.json is written last (via a
// temporary file and rename) by Finish().
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "core/frame.h"
#include "core/image_io.h"
#include "core/pose.h"

namespace wheelsight::core {

inline constexpr double kTumDepthScale = 5000.0;   // depth PNG units per metre
inline constexpr int kKinectNoReading = 2047;      // raw 11-bit "no reading"
inline constexpr const char* kSequenceFormat = "wheelsight-sequence/1";

// The fixed class ids of gt/<ts>/class.png (contract), index = id.
inline constexpr int kNumClassIds = 10;
inline constexpr const char* kClassIdNames[kNumClassIds] = {
    "nothing", "floor", "wall", "ceiling", "stairs", "door", "door_frame", "ramp", "obstacle", "glass"};

// "%.6f", the TUM timestamp spelling, used for file names too.
std::string FormatTimestamp(double timestamp_s);

// The streams a sequence can hold: the image streams a sensor provides
// ("depth", "depth_registered", "rgb", "raw", "ir", "left", "right",
// "disparity") and "gt", the exact truth (gt/ and groundtruth.txt).
const std::vector<std::string>& SequenceStreamNames();
// What detection and scoring need: depth, depth_registered, rgb, left,
// disparity and gt (not the Kinect's raw and IR images, not the right view).
std::set<std::string> MinimalStreams();
// "all", "minimal", or a comma-separated list of stream names and those
// two; every selection holds "depth" (the frames' calibration lives on it).
// Throws InputError naming `where` and the unknown name.
std::set<std::string> ParseStreams(const std::string& text, const std::string& where = "--streams");

struct StreamInfo {
  std::string name;           // "depth", "rgb", "raw", "ir", "left", "right", "disparity", "depth_registered"
  PinholeCamera camera;
  Rigid3d rig_from_stream = Rigid3d::Identity();  // the stream's camera pose on the rig
};

struct SequenceManifest {
  std::string format = kSequenceFormat;
  std::string program_version;
  std::string sensor;                      // "ideal", "kinect_v1", "bumblebee2", "tum"
  nlohmann::json sensor_parameters = nlohmann::json::object();
  // The depth source (core/depth_model.h). A sequence.json without one (older
  // sequences) gets LegacyDepthModel of its sensor name; a TUM folder TumDepthModel.
  DepthModel depth_model;
  std::vector<StreamInfo> streams;
  std::string scene_path;                  // as given
  std::string scene_sha256;
  nlohmann::json trajectory;               // the trajectory file's content (or null)
  uint64_t seed = 0;
  double fps = 30.0;
  double depth_scale = kTumDepthScale;
  double disparity_scale = 16.0;           // disparity PNG units per pixel
  bool has_ground_truth = false;
  int frame_count = 0;                     // written by Finish()
  // The streams written, "gt" included (written by Finish()); empty for a
  // sequence written before the field existed: every listed stream, and gt
  // when has_ground_truth.
  std::vector<std::string> written_streams;
  nlohmann::json extra = nlohmann::json::object();  // anything a stage adds

  const StreamInfo* FindStream(const std::string& name) const;
};

void to_json(nlohmann::json& j, const SequenceManifest& manifest);
void from_json(const nlohmann::json& j, SequenceManifest& manifest);

struct SequenceWriterOptions {
  // PNG compression of every image (core::EncodeImage): -1 = OpenCV's speed tuning, 0-9 = zlib level.
  int png_compression = kDefaultPngCompression;
  // The streams written (SequenceStreamNames; ParseStreams). The manifest
  // lists only these of the sensor's streams; "gt" decides whether the
  // caller's truth is written (Writes("gt")).
  std::set<std::string> streams = ParseStreams("all");
};

// The manifest of `manifest` with only `streams` of its image streams listed,
// through its JSON: what a reader of the written sequence.json sees.
SequenceManifest StoredManifest(const SequenceManifest& manifest, const std::set<std::string>& streams);
// `frame` exactly as SequenceReader::ReadFrame returns it once written with
// `stored` (a StoredManifest): depth and disparity quantised to the PNG
// units, timestamp and gravity through their text, cameras and poses through
// sequence.json, only the listed streams. Thread-safe.
Frame StoredFrame(const Frame& frame, const SequenceManifest& stored);

// One frame's files, encoded: what SequenceWriter::Write puts on disk.
struct EncodedFrame {
  double timestamp_s = 0.0;
  std::vector<std::pair<std::string, std::vector<unsigned char>>> files;  // relative path, bytes
  std::string rgb_path, depth_path;                                      // for the TUM lists; "" = none
  std::string accelerometer_line;                                        // "" = none
};

class SequenceWriter {
 public:
  // Creates `dir` (and parents) and removes a stale sequence.json in it.
  SequenceWriter(std::string dir, SequenceManifest manifest, SequenceWriterOptions options = SequenceWriterOptions());
  // Encodes the frame's non-empty images of the selected streams (PNG, in
  // parallel). Thread-safe: frames may be encoded concurrently, out of order.
  EncodedFrame Encode(const Frame& frame) const;
  // Writes an encoded frame into its stream folders (each file through a
  // temporary and a rename) and appends to the TUM lists. Frames must come in
  // time order.
  void Write(const EncodedFrame& frame);
  // Encode, then Write.
  void WriteFrame(const Frame& frame) { Write(Encode(frame)); }
  // The frame exactly as SequenceReader::ReadFrame returns it once written
  // (StoredFrame). Thread-safe.
  Frame AsStored(const Frame& frame) const { return StoredFrame(frame, stored_manifest_); }
  // A stored pose, through groundtruth.txt's text.
  static Rigid3d StoredPose(const Rigid3d& world_from_cam);
  bool Writes(const std::string& stream) const { return options_.streams.count(stream) > 0; }
  int png_compression() const { return options_.png_compression; }
  // Records the true world_from_cam pose of the depth camera for groundtruth.txt.
  void WriteGroundTruthPose(double timestamp_s, const Rigid3d& world_from_cam);
  // Folder gt/<ts>/ for the frame (created); the simulator writes truth there.
  std::string GroundTruthDir(double timestamp_s) const;
  // Writes the lists and, last, sequence.json. Nothing claims completeness before.
  void Finish();
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  SequenceManifest manifest_;
  SequenceWriterOptions options_;
  SequenceManifest stored_manifest_;  // manifest_ through its JSON, as a reader sees it
  std::vector<double> timestamps_;
  std::vector<std::string> rgb_lines_, depth_lines_, pose_lines_, accel_lines_;
  std::set<std::string> written_;     // streams some frame wrote
  bool finished_ = false;
};

class SequenceReader {
 public:
  // Opens a wheelsight sequence (sequence.json) or a plain TUM RGB-D folder
  // (rgb.txt and depth.txt; `tum_intrinsics` used then, default TUM's).
  // Throws InputError naming the file and field on anything malformed.
  explicit SequenceReader(std::string dir,
                          std::optional<PinholeCamera> tum_intrinsics = std::nullopt);

  const SequenceManifest& manifest() const { return manifest_; }
  int size() const { return static_cast<int>(timestamps_.size()); }
  double Timestamp(int index) const { return timestamps_.at(index); }
  bool IsTum() const { return is_tum_; }
  // Replaces the depth model every frame carries (`--depth-model FILE.json`).
  void SetDepthModel(const DepthModel& model) { manifest_.depth_model = model; }

  // Reads frame `index`; throws InputError naming the missing/corrupt file.
  Frame ReadFrame(int index) const;
  // Whether the sequence holds the stream (SequenceStreamNames).
  bool HasStream(const std::string& stream) const;
  // Throws InputError "<dir>: has no '<stream>' stream (written: ...); <what_for>"
  // when the sequence lacks a stream a command needs.
  void RequireStream(const std::string& stream, const std::string& what_for) const;

  // Ground truth (empty when the sequence has none).
  std::optional<Rigid3d> GroundTruthPose(int index) const;
  std::string GroundTruthDir(int index) const;   // "" when absent
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  SequenceManifest manifest_;
  bool is_tum_ = false;
  std::vector<double> timestamps_;
  std::vector<std::string> rgb_paths_, depth_paths_;  // relative, TUM folders
  std::vector<std::optional<Rigid3d>> poses_;
  std::vector<std::optional<Eigen::Vector3d>> gravity_in_cam_;  // accelerometer.txt, per frame
};

}  // namespace wheelsight::core
