#include "core/sequence.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/check.h"
#include "core/file_io.h"
#include "core/image_io.h"

#include <tbb/parallel_for.h>

namespace wheelsight::core {
namespace fs = std::filesystem;

namespace {

// Folders a sequence may contain; cleared before a sequence is rewritten.
const char* const kStreamFolders[] = {"rgb", "depth", "raw", "ir", "left", "right", "disparity",
                                      "depth_registered", "gt"};
const char* const kListFiles[] = {"rgb.txt", "depth.txt", "groundtruth.txt", "accelerometer.txt",
                                  "sequence.json"};

constexpr double kStandardGravity = 9.80665;  // m/s^2

// accelerometer.txt's text after the timestamp: the unit gravity direction
// times standard gravity, in m/s^2.
std::string FormatAccelerometer(const Eigen::Vector3d& gravity_in_cam) {
  const Eigen::Vector3d g = gravity_in_cam * kStandardGravity;
  char buffer[128];
  std::snprintf(buffer, sizeof(buffer), "%.6f %.6f %.6f", g.x(), g.y(), g.z());
  return buffer;
}

// The gravity direction of an accelerometer.txt entry; nullopt when it is
// not three finite numbers of non-zero length. A reading of standard gravity
// (this writer's) is divided back out, so a read-write round trip is
// byte-exact; other recordings are normalised.
std::optional<Eigen::Vector3d> ParseAccelerometer(const std::string& text) {
  std::istringstream in(text);
  Eigen::Vector3d g;
  if (!(in >> g.x() >> g.y() >> g.z()) || !g.allFinite() || g.norm() < 1e-6) return std::nullopt;
  return std::abs(g.norm() - kStandardGravity) < 1e-3 ? Eigen::Vector3d(g / kStandardGravity) : g.normalized();
}

// A timestamp as sequence.json stores it.
double StoredTimestamp(double timestamp_s) { return std::strtod(FormatTimestamp(timestamp_s).c_str(), nullptr); }

cv::Mat DepthToPng(const cv::Mat& depth_m, double scale) {
  WS_CHECK(depth_m.type() == CV_32FC1, "depth must be CV_32FC1");
  cv::Mat png(depth_m.size(), CV_16UC1);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* src = depth_m.ptr<float>(v);
    uint16_t* dst = png.ptr<uint16_t>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      const double units = std::isfinite(src[u]) && src[u] > 0 ? std::round(src[u] * scale) : 0.0;
      dst[u] = units > 65535.0 ? 0 : static_cast<uint16_t>(units);  // beyond the PNG's range: no reading
    }
  }
  return png;
}

cv::Mat PngToFloat(const cv::Mat& png, double scale, const std::string& path) {
  if (png.type() != CV_16UC1) ThrowInputError(path, "expected a 16-bit single-channel PNG");
  cv::Mat out;
  png.convertTo(out, CV_32F, 1.0 / scale);
  return out;
}

nlohmann::json PoseToJson(const Rigid3d& pose) {
  const Eigen::Quaterniond q(pose.rotation());
  const Eigen::Vector3d t = pose.translation();
  return {{"translation", {t.x(), t.y(), t.z()}}, {"quaternion_xyzw", {q.x(), q.y(), q.z(), q.w()}}};
}

Rigid3d PoseFromJson(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("translation") || !j.contains("quaternion_xyzw")) {
    ThrowInputError(where, "expected {translation, quaternion_xyzw}");
  }
  const auto& t = j.at("translation");
  const auto& q = j.at("quaternion_xyzw");
  if (!t.is_array() || t.size() != 3 || !q.is_array() || q.size() != 4) ThrowInputError(where, "bad pose arrays");
  std::ostringstream seven;
  for (const auto* array : {&t, &q})
    for (const auto& v : *array) {
      if (!v.is_number()) ThrowInputError(where, "pose entries must be numbers");
      seven << v.get<double>() << " ";
    }
  return ParseTumPose(seven.str(), where);
}

// Splits a TUM list line "timestamp rest..." (comments and blank lines skipped by caller).
bool ParseListLine(const std::string& line, double* timestamp, std::string* rest) {
  std::istringstream in(line);
  std::string ts;
  if (!(in >> ts)) return false;
  char* end = nullptr;
  *timestamp = std::strtod(ts.c_str(), &end);
  if (*end != '\0' || !std::isfinite(*timestamp)) return false;
  std::getline(in >> std::ws, *rest);
  while (!rest->empty() && (rest->back() == '\r' || rest->back() == ' ')) rest->pop_back();
  return true;
}

struct ListEntry {
  double timestamp;
  std::string rest;
};

std::vector<ListEntry> ReadList(const std::string& path, bool required) {
  std::vector<ListEntry> entries;
  if (!fs::exists(path)) {
    if (required) ThrowInputError(path, "missing");
    return entries;
  }
  std::istringstream in(ReadTextFile(path));
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#' || line.find_first_not_of(" \t\r") == std::string::npos) continue;
    ListEntry entry;
    if (!ParseListLine(line, &entry.timestamp, &entry.rest) || entry.rest.empty()) {
      ThrowInputError(path + ":" + std::to_string(line_number), "expected 'timestamp value...'");
    }
    if (!entries.empty() && entry.timestamp < entries.back().timestamp) {
      ThrowInputError(path + ":" + std::to_string(line_number), "timestamps must not decrease");
    }
    entries.push_back(entry);
  }
  return entries;
}

// Index of the entry nearest to t, or -1 if none within max_difference_s.
int Nearest(const std::vector<ListEntry>& entries, double t, double max_difference_s) {
  auto it = std::lower_bound(entries.begin(), entries.end(), t,
                             [](const ListEntry& e, double value) { return e.timestamp < value; });
  int best = -1;
  double best_difference = max_difference_s;
  for (auto candidate : {it, it == entries.begin() ? it : it - 1}) {
    if (candidate == entries.end()) continue;
    const double difference = std::abs(candidate->timestamp - t);
    if (difference <= best_difference) {
      best_difference = difference;
      best = static_cast<int>(candidate - entries.begin());
    }
  }
  return best;
}

// Rejects paths in lists that would leave the sequence folder.
void CheckRelative(const std::string& relative, const std::string& where) {
  const fs::path p(relative);
  if (p.is_absolute()) ThrowInputError(where, "absolute path '" + relative + "' not allowed");
  for (const auto& part : p)
    if (part == "..") ThrowInputError(where, "path '" + relative + "' leaves the sequence folder");
}

// The baseline frames carry: the sensor's "baseline_m" parameter, else the
// right stream's offset from the depth stream, else 0.
double BaselineM(const SequenceManifest& m) {
  const nlohmann::json& p = m.sensor_parameters;
  if (p.is_object() && p.contains("baseline_m") && p.at("baseline_m").is_number()) {
    return p.at("baseline_m").get<double>();
  }
  const StreamInfo* depth = m.FindStream("depth");
  const StreamInfo* right = m.FindStream("right");
  if (depth && right) return (depth->rig_from_stream.inverse() * right->rig_from_stream).translation().norm();
  return 0.0;
}

// The depth model of a sequence.json written before it carried one: from
// the sensor name, the depth camera, the baseline, fps and the sensor's own
// range parameters where it recorded them.
DepthModel ManifestLegacyDepthModel(const SequenceManifest& m) {
  const StreamInfo* depth = m.FindStream("depth");
  DepthModel model = LegacyDepthModel(m.sensor, depth ? depth->camera.fx : 0.0, BaselineM(m), m.fps);
  const nlohmann::json& p = m.sensor_parameters;
  auto number = [&](const char* key, double* out) {
    if (p.is_object() && p.contains(key) && p.at(key).is_number()) *out = p.at(key).get<double>();
  };
  number("range_min_m", &model.range_min_m);
  number("range_max_m", &model.range_max_m);
  model.Validate("sequence.json (depth model from the sensor name '" + m.sensor + "')");
  return model;
}

}  // namespace

std::string FormatTimestamp(double timestamp_s) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.6f", timestamp_s);
  return buffer;
}

const StreamInfo* SequenceManifest::FindStream(const std::string& name) const {
  for (const StreamInfo& stream : streams)
    if (stream.name == name) return &stream;
  return nullptr;
}

void to_json(nlohmann::json& j, const SequenceManifest& m) {
  nlohmann::json streams = nlohmann::json::object();
  for (const StreamInfo& s : m.streams) {
    nlohmann::json entry = s.camera;
    entry["folder"] = s.name;
    entry["rig_from_stream"] = PoseToJson(s.rig_from_stream);
    streams[s.name] = entry;
  }
  nlohmann::json classes = nlohmann::json::object();
  for (int id = 0; id < kNumClassIds; ++id) classes[kClassIdNames[id]] = id;
  j = nlohmann::json{{"format", m.format},
                     {"program_version", m.program_version},
                     {"sensor", m.sensor},
                     {"sensor_parameters", m.sensor_parameters},
                     {"depth_model", m.depth_model},
                     {"streams", streams},
                     {"scene", {{"path", m.scene_path}, {"sha256", m.scene_sha256}}},
                     {"trajectory", m.trajectory},
                     {"seed", m.seed},
                     {"fps", m.fps},
                     {"depth_scale", m.depth_scale},
                     {"disparity_scale", m.disparity_scale},
                     {"has_ground_truth", m.has_ground_truth},
                     {"class_ids", classes},
                     {"frame_count", m.frame_count},
                     {"written_streams", m.written_streams},
                     {"extra", m.extra}};
}

void from_json(const nlohmann::json& j, SequenceManifest& m) {
  const std::string where = "sequence.json";
  if (!j.is_object()) ThrowInputError(where, "expected a JSON object");
  auto get = [&](const char* key, auto* out, bool required) {
    if (!j.contains(key)) {
      if (required) ThrowInputError(where, std::string("missing '") + key + "'");
      return;
    }
    try {
      *out = j.at(key).get<std::decay_t<decltype(*out)>>();
    } catch (const nlohmann::json::exception&) {
      ThrowInputError(where, std::string("'") + key + "' has the wrong type");
    }
  };
  get("format", &m.format, true);
  if (m.format != kSequenceFormat) ThrowInputError(where, "unsupported format '" + m.format + "'");
  get("program_version", &m.program_version, false);
  get("sensor", &m.sensor, true);
  if (j.contains("sensor_parameters")) m.sensor_parameters = j.at("sensor_parameters");
  if (j.contains("trajectory")) m.trajectory = j.at("trajectory");
  if (j.contains("extra")) m.extra = j.at("extra");
  get("seed", &m.seed, false);
  get("fps", &m.fps, false);
  get("depth_scale", &m.depth_scale, false);
  get("disparity_scale", &m.disparity_scale, false);
  get("has_ground_truth", &m.has_ground_truth, false);
  get("frame_count", &m.frame_count, true);
  get("written_streams", &m.written_streams, false);
  if (!(m.depth_scale > 0) || !(m.disparity_scale > 0) || !(m.fps > 0)) {
    ThrowInputError(where, "depth_scale, disparity_scale and fps must be positive");
  }
  if (m.frame_count < 0) ThrowInputError(where, "frame_count must not be negative");
  if (j.contains("scene") && j.at("scene").is_object()) {
    m.scene_path = j.at("scene").value("path", "");
    m.scene_sha256 = j.at("scene").value("sha256", "");
  }
  m.streams.clear();
  if (!j.contains("streams") || !j.at("streams").is_object()) ThrowInputError(where, "missing object 'streams'");
  for (const auto& [name, entry] : j.at("streams").items()) {
    StreamInfo s;
    s.name = name;
    try {
      s.camera = entry.get<PinholeCamera>();
    } catch (const InputError& e) {
      ThrowInputError(where + ": streams." + name, e.what());
    } catch (const nlohmann::json::exception&) {
      ThrowInputError(where + ": streams." + name, "malformed camera");
    }
    if (entry.contains("rig_from_stream")) {
      s.rig_from_stream = PoseFromJson(entry.at("rig_from_stream"), where + ": streams." + name + ".rig_from_stream");
    }
    m.streams.push_back(s);
  }
  if (j.contains("depth_model")) {
    try {
      m.depth_model = j.at("depth_model").get<DepthModel>();
    } catch (const InputError& e) {
      ThrowInputError(where, e.what());
    }
  } else {
    m.depth_model = ManifestLegacyDepthModel(m);
  }
}

// ---------------------------------------------------------------- streams

const std::vector<std::string>& SequenceStreamNames() {
  static const std::vector<std::string> names = {"depth", "depth_registered", "rgb", "raw", "ir",
                                                 "left",  "right",            "disparity", "gt"};
  return names;
}

std::set<std::string> MinimalStreams() { return {"depth", "depth_registered", "rgb", "left", "disparity", "gt"}; }

std::set<std::string> ParseStreams(const std::string& text, const std::string& where) {
  std::set<std::string> streams;
  std::stringstream list(text);
  std::string name;
  const std::vector<std::string>& known = SequenceStreamNames();
  while (std::getline(list, name, ',')) {
    if (name == "all") {
      streams.insert(known.begin(), known.end());
    } else if (name == "minimal") {
      const std::set<std::string> minimal = MinimalStreams();
      streams.insert(minimal.begin(), minimal.end());
    } else if (std::find(known.begin(), known.end(), name) != known.end()) {
      streams.insert(name);
    } else {
      std::string names = "all, minimal";
      for (const std::string& k : known) names += ", " + k;
      ThrowInputError(where, "unknown stream '" + name + "' (known: " + names + ")");
    }
  }
  if (!streams.count("depth")) {
    ThrowInputError(where, "'" + text + "' lacks depth: every sequence holds it (the frames' calibration lives on it)");
  }
  return streams;
}

SequenceManifest StoredManifest(const SequenceManifest& manifest, const std::set<std::string>& streams) {
  SequenceManifest listed = manifest;
  listed.streams.erase(std::remove_if(listed.streams.begin(), listed.streams.end(),
                                      [&](const StreamInfo& s) { return !streams.count(s.name); }),
                       listed.streams.end());
  return nlohmann::json(listed).get<SequenceManifest>();
}

Frame StoredFrame(const Frame& frame, const SequenceManifest& m) {
  // What SequenceReader::ReadFrame does, on the frame's images instead of the files.
  Frame out;
  out.index = frame.index;
  out.timestamp_s = StoredTimestamp(frame.timestamp_s);
  out.sensor = m.sensor;
  out.depth_model = m.depth_model;
  const StreamInfo* depth_stream = m.FindStream("depth");
  const StreamInfo* rgb_stream = m.FindStream("rgb");
  if (depth_stream) out.depth_camera = depth_stream->camera;
  if (rgb_stream) {
    out.color_camera = rgb_stream->camera;
    if (depth_stream) out.depth_from_color = depth_stream->rig_from_stream.inverse() * rgb_stream->rig_from_stream;
  }
  auto stored = [&](const char* stream, const cv::Mat& image) {
    return m.FindStream(stream) && !image.empty() ? image : cv::Mat();
  };
  auto quantised = [&](const char* stream, const cv::Mat& image, double scale) {
    return m.FindStream(stream) && !image.empty() ? PngToFloat(DepthToPng(image, scale), scale, stream) : cv::Mat();
  };
  out.depth_m = quantised("depth", frame.depth_m, m.depth_scale);
  out.registered_depth_m = quantised("depth_registered", frame.registered_depth_m, m.depth_scale);
  out.disparity_px = quantised("disparity", frame.disparity_px, m.disparity_scale);
  out.color_bgr = stored("rgb", frame.color_bgr);
  out.raw_disparity = stored("raw", frame.raw_disparity);
  out.ir = stored("ir", frame.ir);
  out.left = stored("left", frame.left);
  out.right = stored("right", frame.right);
  out.baseline_m = BaselineM(m);
  if (frame.gravity_in_cam) out.gravity_in_cam = ParseAccelerometer(FormatAccelerometer(*frame.gravity_in_cam));
  return out;
}

// ---------------------------------------------------------------- writer

SequenceWriter::SequenceWriter(std::string dir, SequenceManifest manifest, SequenceWriterOptions options)
    : dir_(std::move(dir)), manifest_(std::move(manifest)), options_(std::move(options)) {
  WS_CHECK(options_.png_compression >= -1 && options_.png_compression <= 9, "png_compression");
  // Only the selected streams are listed: readers read what is listed.
  manifest_.streams.erase(std::remove_if(manifest_.streams.begin(), manifest_.streams.end(),
                                         [&](const StreamInfo& s) { return !Writes(s.name); }),
                          manifest_.streams.end());
  stored_manifest_ = StoredManifest(manifest_, options_.streams);
  std::error_code ec;
  if (fs::exists(dir_, ec) && !fs::is_directory(dir_, ec)) ThrowInputError(dir_, "exists and is not a folder");
  if (fs::is_directory(dir_, ec) && !fs::is_empty(dir_, ec)) {
    // Only an earlier sequence may be overwritten; anything else is refused.
    bool is_sequence = false;
    for (const char* file : kListFiles) is_sequence |= fs::exists(fs::path(dir_) / file);
    if (!is_sequence) ThrowInputError(dir_, "exists, is not empty and is not a sequence folder; refusing to overwrite");
    fs::remove(fs::path(dir_) / "sequence.json", ec);  // first: the folder no longer claims completeness
    for (const char* file : kListFiles) fs::remove(fs::path(dir_) / file, ec);
    for (const char* folder : kStreamFolders) fs::remove_all(fs::path(dir_) / folder, ec);
  }
  fs::create_directories(dir_, ec);
  if (ec) ThrowInputError(dir_, "cannot create folder: " + ec.message());
}

EncodedFrame SequenceWriter::Encode(const Frame& frame) const {
  EncodedFrame out;
  out.timestamp_s = frame.timestamp_s;
  const std::string ts = FormatTimestamp(frame.timestamp_s);
  // The frame's images of the selected streams, in a fixed order.
  std::vector<std::pair<std::string, cv::Mat>> images;
  auto add = [&](const char* stream, const cv::Mat& image) {
    if (!image.empty() && Writes(stream)) images.emplace_back(std::string(stream) + "/" + ts + ".png", image);
  };
  add("rgb", frame.color_bgr);
  if (!frame.depth_m.empty()) add("depth", DepthToPng(frame.depth_m, manifest_.depth_scale));
  if (!frame.registered_depth_m.empty() && Writes("depth_registered")) {
    add("depth_registered", DepthToPng(frame.registered_depth_m, manifest_.depth_scale));
  }
  add("raw", frame.raw_disparity);
  add("ir", frame.ir);
  add("left", frame.left);
  add("right", frame.right);
  if (!frame.disparity_px.empty() && Writes("disparity")) {
    add("disparity", DepthToPng(frame.disparity_px, manifest_.disparity_scale));
  }
  // PNG encoding is single-threaded: the images of a frame are encoded side by side.
  out.files.resize(images.size());
  tbb::parallel_for(size_t{0}, images.size(), [&](size_t k) {
    out.files[k] = {images[k].first, EncodeImage(images[k].first, images[k].second, options_.png_compression)};
  });
  for (const auto& [path, bytes] : out.files) {
    if (path.rfind("rgb/", 0) == 0) out.rgb_path = path;
    if (path.rfind("depth/", 0) == 0) out.depth_path = path;
  }
  if (frame.gravity_in_cam) out.accelerometer_line = ts + " " + FormatAccelerometer(*frame.gravity_in_cam);
  return out;
}

void SequenceWriter::Write(const EncodedFrame& frame) {
  WS_CHECK(!finished_, "Write after Finish");
  if (!timestamps_.empty() && frame.timestamp_s <= timestamps_.back()) {
    ThrowInputError(dir_, "frame timestamps must increase (" + FormatTimestamp(frame.timestamp_s) + ")");
  }
  const std::string ts = FormatTimestamp(frame.timestamp_s);
  for (const auto& [relative, bytes] : frame.files) {
    const fs::path path = fs::path(dir_) / relative;
    const std::string stream = path.parent_path().filename().string();
    if (written_.insert(stream).second) {
      std::error_code ec;
      fs::create_directories(path.parent_path(), ec);
      if (ec) ThrowInputError(path.parent_path().string(), "cannot create folder: " + ec.message());
    }
    WriteBytesAtomic(path.string(), bytes);
  }
  if (!frame.rgb_path.empty()) rgb_lines_.push_back(ts + " " + frame.rgb_path);
  if (!frame.depth_path.empty()) depth_lines_.push_back(ts + " " + frame.depth_path);
  if (!frame.accelerometer_line.empty()) accel_lines_.push_back(frame.accelerometer_line);
  timestamps_.push_back(frame.timestamp_s);
}

Rigid3d SequenceWriter::StoredPose(const Rigid3d& world_from_cam) {
  return ParseTumPose(FormatTumPose(world_from_cam), "pose");
}

void SequenceWriter::WriteGroundTruthPose(double timestamp_s, const Rigid3d& world_from_cam) {
  pose_lines_.push_back(FormatTimestamp(timestamp_s) + " " + FormatTumPose(world_from_cam));
  manifest_.has_ground_truth = true;
}

std::string SequenceWriter::GroundTruthDir(double timestamp_s) const {
  const fs::path dir = fs::path(dir_) / "gt" / FormatTimestamp(timestamp_s);
  fs::create_directories(dir);
  return dir.string();
}

void SequenceWriter::Finish() {
  WS_CHECK(!finished_, "Finish called twice");
  auto join = [](const std::string& header, const std::vector<std::string>& lines) {
    std::string text = header;
    for (const std::string& line : lines) text += line + "\n";
    return text;
  };
  WriteTextFileAtomic((fs::path(dir_) / "rgb.txt").string(),
                  join("# color images\n# timestamp filename\n", rgb_lines_));
  WriteTextFileAtomic((fs::path(dir_) / "depth.txt").string(),
                  join("# depth maps\n# timestamp filename\n", depth_lines_));
  if (!pose_lines_.empty()) {
    WriteTextFileAtomic((fs::path(dir_) / "groundtruth.txt").string(),
                    join("# ground truth trajectory (world from depth camera)\n# timestamp tx ty tz qx qy qz qw\n",
                         pose_lines_));
  }
  if (!accel_lines_.empty()) {
    WriteTextFileAtomic((fs::path(dir_) / "accelerometer.txt").string(),
                    join("# gravity in the depth camera frame (m/s^2, pointing down)\n# timestamp ax ay az\n",
                         accel_lines_));
  }
  manifest_.frame_count = static_cast<int>(timestamps_.size());
  manifest_.written_streams.clear();
  for (const std::string& stream : SequenceStreamNames()) {
    if (written_.count(stream) || (stream == "gt" && manifest_.has_ground_truth)) {
      manifest_.written_streams.push_back(stream);
    }
  }
  nlohmann::json j = manifest_;
  std::vector<std::string> stamps;
  for (double t : timestamps_) stamps.push_back(FormatTimestamp(t));
  j["timestamps"] = stamps;
  WriteTextFileAtomic((fs::path(dir_) / "sequence.json").string(), j.dump(2) + "\n");
  finished_ = true;
}

// ---------------------------------------------------------------- reader

SequenceReader::SequenceReader(std::string dir, std::optional<PinholeCamera> tum_intrinsics) : dir_(std::move(dir)) {
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) ThrowInputError(dir_, "no such sequence folder");
  const fs::path manifest_path = fs::path(dir_) / "sequence.json";
  if (fs::exists(manifest_path)) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(ReadTextFile(manifest_path.string()));
    } catch (const nlohmann::json::exception& e) {
      ThrowInputError(manifest_path.string(), std::string("invalid JSON: ") + e.what());
    }
    try {
      manifest_ = j.get<SequenceManifest>();
    } catch (const InputError& e) {
      ThrowInputError(dir_, e.what());
    }
    if (!j.contains("timestamps") || !j.at("timestamps").is_array()) {
      ThrowInputError(manifest_path.string(), "missing array 'timestamps'");
    }
    for (const auto& stamp : j.at("timestamps")) {
      if (!stamp.is_string()) ThrowInputError(manifest_path.string(), "timestamps must be strings");
      char* end = nullptr;
      const std::string text = stamp.get<std::string>();
      const double t = std::strtod(text.c_str(), &end);
      if (*end != '\0' || !std::isfinite(t)) ThrowInputError(manifest_path.string(), "bad timestamp '" + text + "'");
      timestamps_.push_back(t);
    }
    if (static_cast<int>(timestamps_.size()) != manifest_.frame_count) {
      ThrowInputError(manifest_path.string(), "frame_count " + std::to_string(manifest_.frame_count) + " but " +
                                                  std::to_string(timestamps_.size()) + " timestamps");
    }
  } else {
    // Plain TUM RGB-D folder: depth.txt drives the frames, rgb associated by time.
    is_tum_ = true;
    const auto depth_list = ReadList((fs::path(dir_) / "depth.txt").string(), true);
    const auto rgb_list = ReadList((fs::path(dir_) / "rgb.txt").string(), false);
    if (depth_list.empty()) ThrowInputError((fs::path(dir_) / "depth.txt").string(), "lists no frames");
    const PinholeCamera camera = tum_intrinsics.value_or(PinholeCamera{});
    camera.Validate("--intrinsics");
    manifest_.sensor = "tum";
    manifest_.depth_model = TumDepthModel(camera.fx);
    manifest_.streams = {StreamInfo{"depth", camera, Rigid3d::Identity()}, StreamInfo{"rgb", camera, Rigid3d::Identity()}};
    for (const auto& entry : depth_list) {
      CheckRelative(entry.rest, (fs::path(dir_) / "depth.txt").string());
      timestamps_.push_back(entry.timestamp);
      depth_paths_.push_back(entry.rest);
      const int rgb = Nearest(rgb_list, entry.timestamp, 0.02);  // TUM's associate.py default
      if (rgb >= 0) CheckRelative(rgb_list[rgb].rest, (fs::path(dir_) / "rgb.txt").string());
      rgb_paths_.push_back(rgb >= 0 ? rgb_list[rgb].rest : std::string());
    }
    manifest_.frame_count = static_cast<int>(timestamps_.size());
  }
  // Ground-truth poses, matched by timestamp.
  poses_.assign(timestamps_.size(), std::nullopt);
  const std::string gt_path = (fs::path(dir_) / "groundtruth.txt").string();
  const auto pose_list = ReadList(gt_path, false);
  for (size_t i = 0; i < timestamps_.size() && !pose_list.empty(); ++i) {
    const int k = Nearest(pose_list, timestamps_[i], is_tum_ ? 0.02 : 1e-6);
    if (k >= 0) poses_[i] = ParseTumPose(pose_list[k].rest, gt_path + " at " + FormatTimestamp(pose_list[k].timestamp));
  }
  // Accelerometer (gravity direction in the depth camera frame), matched by timestamp.
  gravity_in_cam_.assign(timestamps_.size(), std::nullopt);
  const std::string accel_path = (fs::path(dir_) / "accelerometer.txt").string();
  const auto accel_list = ReadList(accel_path, false);
  for (size_t i = 0; i < timestamps_.size() && !accel_list.empty(); ++i) {
    const int k = Nearest(accel_list, timestamps_[i], is_tum_ ? 0.02 : 1e-6);
    if (k < 0) continue;
    gravity_in_cam_[i] = ParseAccelerometer(accel_list[k].rest);
    if (!gravity_in_cam_[i]) {
      ThrowInputError(accel_path, "bad accelerometer line at " + FormatTimestamp(accel_list[k].timestamp));
    }
  }
}

Frame SequenceReader::ReadFrame(int index) const {
  if (index < 0 || index >= size()) ThrowInputError(dir_, "frame index " + std::to_string(index) + " out of range");
  Frame frame;
  frame.index = index;
  frame.timestamp_s = timestamps_[index];
  frame.sensor = manifest_.sensor;
  frame.depth_model = manifest_.depth_model;
  const std::string ts = FormatTimestamp(frame.timestamp_s);
  const StreamInfo* depth_stream = manifest_.FindStream("depth");
  const StreamInfo* rgb_stream = manifest_.FindStream("rgb");
  if (depth_stream) frame.depth_camera = depth_stream->camera;
  if (rgb_stream) {
    frame.color_camera = rgb_stream->camera;
    if (depth_stream) frame.depth_from_color = depth_stream->rig_from_stream.inverse() * rgb_stream->rig_from_stream;
  }
  auto check_size = [&](const cv::Mat& image, const StreamInfo* stream, const std::string& path) {
    if (stream && (image.cols != stream->camera.width || image.rows != stream->camera.height)) {
      ThrowInputError(path, "frame of wrong size " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                ", sequence.json says " + std::to_string(stream->camera.width) + "x" +
                                std::to_string(stream->camera.height));
    }
  };
  auto load = [&](const std::string& relative, const StreamInfo* stream) {
    const std::string path = (fs::path(dir_) / relative).string();
    cv::Mat image = ReadImage(path);
    check_size(image, stream, path);
    return std::make_pair(image, path);
  };
  if (is_tum_) {
    auto [depth, depth_path] = load(depth_paths_[index], depth_stream);
    frame.depth_m = PngToFloat(depth, kTumDepthScale, depth_path);
    if (!rgb_paths_[index].empty()) {
      auto [rgb, rgb_path] = load(rgb_paths_[index], rgb_stream);
      if (rgb.channels() != 3 || rgb.depth() != CV_8U) ThrowInputError(rgb_path, "expected an 8-bit colour image");
      frame.color_bgr = rgb;
    }
    return frame;
  }
  auto optional_stream = [&](const char* name) -> std::pair<cv::Mat, std::string> {
    const StreamInfo* stream = manifest_.FindStream(name);
    if (!stream) return {};
    const std::string relative = std::string(name) + "/" + ts + ".png";
    if (!fs::exists(fs::path(dir_) / relative)) ThrowInputError((fs::path(dir_) / relative).string(), "missing frame");
    return load(relative, stream);
  };
  if (auto [png, path] = optional_stream("depth"); !png.empty()) frame.depth_m = PngToFloat(png, manifest_.depth_scale, path);
  if (auto [png, path] = optional_stream("depth_registered"); !png.empty())
    frame.registered_depth_m = PngToFloat(png, manifest_.depth_scale, path);
  if (auto [png, path] = optional_stream("disparity"); !png.empty())
    frame.disparity_px = PngToFloat(png, manifest_.disparity_scale, path);
  frame.color_bgr = optional_stream("rgb").first;
  frame.raw_disparity = optional_stream("raw").first;
  frame.ir = optional_stream("ir").first;
  frame.left = optional_stream("left").first;
  frame.right = optional_stream("right").first;
  frame.baseline_m = BaselineM(manifest_);
  frame.gravity_in_cam = gravity_in_cam_[index];
  return frame;
}

bool SequenceReader::HasStream(const std::string& stream) const {
  const std::vector<std::string>& written = manifest_.written_streams;
  if (!written.empty()) return std::find(written.begin(), written.end(), stream) != written.end();
  if (stream == "gt") return manifest_.has_ground_truth;
  return manifest_.FindStream(stream) != nullptr;
}

void SequenceReader::RequireStream(const std::string& stream, const std::string& what_for) const {
  if (HasStream(stream)) return;
  std::string present;
  for (const std::string& name : SequenceStreamNames()) {
    if (HasStream(name)) present += (present.empty() ? "" : ",") + name;
  }
  ThrowInputError(dir_, "has no '" + stream + "' stream (it holds " + (present.empty() ? "none" : present) + "); " +
                            what_for);
}

std::optional<Rigid3d> SequenceReader::GroundTruthPose(int index) const { return poses_.at(index); }

std::string SequenceReader::GroundTruthDir(int index) const {
  if (index < 0 || index >= size()) return "";
  const fs::path dir = fs::path(dir_) / "gt" / FormatTimestamp(timestamps_[index]);
  return fs::is_directory(dir) ? dir.string() : "";
}

}  // namespace wheelsight::core
