#include "detect/detections_io.h"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "core/check.h"
#include "core/file_io.h"
#include "core/image_io.h"
#include "core/sequence.h"

namespace wheelsight::detect {
namespace fs = std::filesystem;

namespace {

// A relative image path from a line must stay inside the folder.
void CheckRelative(const std::string& relative, const std::string& where) {
  const fs::path p(relative);
  if (p.is_absolute()) core::ThrowInputError(where, "ground_mask: path '" + relative + "' must be relative");
  for (const auto& part : p)
    if (part == "..") core::ThrowInputError(where, "ground_mask: path '" + relative + "' leaves the folder");
}

}  // namespace

DetectionsWriter::DetectionsWriter(std::string dir) : dir_(std::move(dir)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec || !fs::is_directory(dir_)) core::ThrowInputError(dir_, "cannot create the detections folder");
  fs::remove(fs::path(dir_) / "detections.json", ec);
  if (fs::exists(fs::path(dir_) / "detections.json")) {
    core::ThrowInputError(dir_ + "/detections.json", "cannot remove the stale summary");
  }
  lines_.open(fs::path(dir_) / "frames.jsonl", std::ios::binary | std::ios::trunc);
  if (!lines_) core::ThrowInputError(dir_ + "/frames.jsonl", "cannot open for writing");
}

EncodedDetections DetectionsWriter::Encode(const Detections& d) {
  EncodedDetections out;
  out.timestamp_s = d.timestamp_s;
  const nlohmann::json line = DetectionsToJson(d);
  if (!d.ground_mask.empty()) {
    WS_CHECK(d.ground_mask.type() == CV_8UC1, "ground mask must be CV_8U");
    const std::string path = line.at("ground_mask").get<std::string>();
    out.files.emplace_back(path, core::EncodeImage(path, d.ground_mask));
  }
  if (!d.top_down.empty()) {
    const std::string path = line.at("top_down").get<std::string>();
    out.files.emplace_back(path, core::EncodeImage(path, d.top_down));
  }
  out.line = line.dump();
  for (const auto& [stage, ms] : d.timing_ms) out.stages.push_back(stage);
  return out;
}

void DetectionsWriter::Write(const EncodedDetections& d) {
  WS_CHECK(!finished_, "DetectionsWriter::Write after Finish");
  if (frame_count_ > 0 && !(d.timestamp_s > last_timestamp_s_)) {
    core::ThrowInputError(dir_ + "/frames.jsonl", "frames must come in time order (" +
                                                      core::FormatTimestamp(d.timestamp_s) + " after " +
                                                      core::FormatTimestamp(last_timestamp_s_) + ")");
  }
  // Images first: a line never points at a file that is not there yet.
  for (const auto& [relative, bytes] : d.files) {
    const fs::path path = fs::path(dir_) / relative;
    fs::create_directories(path.parent_path());
    core::WriteBytesAtomic(path.string(), bytes);
  }
  lines_ << d.line << '\n';
  lines_.flush();
  if (!lines_) core::ThrowInputError(dir_ + "/frames.jsonl", "write failed (disk full?)");
  for (const std::string& stage : d.stages) {
    if (std::find(stages_.begin(), stages_.end(), stage) == stages_.end()) stages_.push_back(stage);
  }
  last_timestamp_s_ = d.timestamp_s;
  ++frame_count_;
}

void DetectionsWriter::Finish(const nlohmann::json& summary) {
  WS_CHECK(!finished_, "DetectionsWriter::Finish twice");
  lines_.close();
  if (lines_.fail()) core::ThrowInputError(dir_ + "/frames.jsonl", "close failed");
  nlohmann::json j = summary.is_object() ? summary : nlohmann::json::object();
  j["format"] = kDetectionsFormat;
  j["frame_count"] = frame_count_;
  std::vector<std::string> stages = stages_;
  std::sort(stages.begin(), stages.end());
  j["stages"] = stages;
  core::WriteTextFileAtomic((fs::path(dir_) / "detections.json").string(), j.dump(2) + "\n");
  finished_ = true;
}

DetectionsReader::DetectionsReader(std::string dir) : dir_(std::move(dir)) {
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) core::ThrowInputError(dir_, "no such detections folder");
  const fs::path summary_path = fs::path(dir_) / "detections.json";
  const fs::path lines_path = fs::path(dir_) / "frames.jsonl";
  if (!fs::exists(summary_path)) {
    core::ThrowInputError(summary_path.string(),
                          "missing: the detections folder is incomplete (interrupted run?) or not a detections folder");
  }
  {
    std::ifstream in(summary_path, std::ios::binary);
    std::stringstream buffer;
    buffer << in.rdbuf();
    try {
      summary_ = nlohmann::json::parse(buffer.str());
    } catch (const nlohmann::json::exception& e) {  // parse errors and number overflow (out_of_range.406, e.g. 1e309)
      core::ThrowInputError(summary_path.string(), std::string("invalid JSON: ") + e.what());
    }
  }
  if (!summary_.is_object() || !summary_.contains("frame_count") || !summary_["frame_count"].is_number_integer()) {
    core::ThrowInputError(summary_path.string(), "frame_count: missing or not an integer");
  }
  std::ifstream in(lines_path, std::ios::binary);
  if (!in) core::ThrowInputError(lines_path.string(), "missing or unreadable");
  std::string text;
  int line_number = 0;
  while (std::getline(in, text)) {
    ++line_number;
    if (text.empty() || text.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = lines_path.string() + ":" + std::to_string(line_number);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {  // parse errors and number overflow (out_of_range.406, e.g. 1e309)
      core::ThrowInputError(where, std::string("invalid JSON: ") + e.what());
    }
    Detections d = DetectionsFromJson(j, where);
    if (!frames_.empty() && !(d.timestamp_s > frames_.back().timestamp_s)) {
      core::ThrowInputError(where, "timestamp: frames must be in increasing time order");
    }
    std::string ground;
    if (j.contains("ground_mask")) {
      if (!j["ground_mask"].is_null()) {
        if (!j["ground_mask"].is_string()) core::ThrowInputError(where, "ground_mask: expected a path or null");
        ground = j["ground_mask"].get<std::string>();
        CheckRelative(ground, where);
        if (!fs::exists(fs::path(dir_) / ground)) {
          core::ThrowInputError(where, "ground_mask: file '" + ground + "' is missing");
        }
      }
    } else {
      // Producers that do not list the mask: the contract's ground/<ts>.png if present.
      const std::string candidate = "ground/" + core::FormatTimestamp(d.timestamp_s) + ".png";
      if (fs::exists(fs::path(dir_) / candidate)) ground = candidate;
    }
    frames_.push_back(std::move(d));
    ground_paths_.push_back(ground);
  }
  const int64_t expected = summary_["frame_count"].get<int64_t>();
  if (expected != static_cast<int64_t>(frames_.size())) {
    core::ThrowInputError(lines_path.string(), "holds " + std::to_string(frames_.size()) + " frames but " +
                                                   summary_path.string() + " says frame_count " +
                                                   std::to_string(expected));
  }
}

cv::Mat DetectionsReader::LoadGroundMask(int index) const {
  const std::string& relative = ground_paths_.at(index);
  if (relative.empty()) return {};
  const std::string path = (fs::path(dir_) / relative).string();
  cv::Mat mask = core::ReadGrayImage(path);
  if (mask.depth() != CV_8U) core::ThrowInputError(path, "ground mask must be 8-bit");
  return mask;
}

}  // namespace wheelsight::detect
