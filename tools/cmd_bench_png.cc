// wheelsight bench png --sequence SEQ [--frame I] [--repeats N] [--json]:
// what PNG writing costs per image: every PNG of frame I of a sequence (its
// streams and its gt/ images) encoded by OpenCV's writer (cv::imencode
// without parameters: zlib level 1, Sub filter, RLE strategy) and by
// core::EncodePng at levels 0, 1, 3, 6 and 9; median ms of N encodes (one
// thread) and the bytes. Each encoding is decoded back and checked to give
// the same pixels. The figures behind the default level
// (docs/run-and-report.md, "Stream writing").
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/image_io.h"
#include "core/png_encoder.h"
#include "core/sequence.h"
#include "core/statistics.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchPngFlags {
  std::string sequence;
  int frame = 0;
  int repeats = 10;
  bool json = false;
};

constexpr int kLevels[] = {0, 1, 3, 6, 9};

struct Encoding {
  std::string encoder;  // "opencv" or "level N"
  double ms = 0.0;      // median
  size_t bytes = 0;
};

// Median ms of `repeats` calls of `encode`; its last output in *bytes.
double MedianMs(int repeats, const std::function<std::vector<unsigned char>()>& encode,
                std::vector<unsigned char>* bytes) {
  std::vector<double> ms;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    *bytes = encode();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return core::Median(&ms);
}

bool SamePixels(const cv::Mat& a, const std::vector<unsigned char>& png) {
  const cv::Mat b = cv::imdecode(png, cv::IMREAD_UNCHANGED);
  if (a.type() != b.type() || a.size() != b.size()) return false;
  for (int y = 0; y < a.rows; ++y) {
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  }
  return true;
}

// The PNG files of frame `index`: each stream's and its gt/ folder's.
std::vector<std::pair<std::string, std::string>> FramePngs(const core::SequenceReader& reader, int index) {
  std::vector<std::pair<std::string, std::string>> files;  // name, path
  const std::string stamp = core::FormatTimestamp(reader.Timestamp(index));
  for (const core::StreamInfo& s : reader.manifest().streams) {
    const fs::path path = fs::path(reader.dir()) / s.name / (stamp + ".png");
    if (fs::exists(path)) files.push_back({s.name, path.string()});
  }
  const std::string gt = reader.GroundTruthDir(index);
  if (!gt.empty()) {
    for (const char* name : {"depth", "class", "instance", "ground"}) {
      const fs::path path = fs::path(gt) / (std::string(name) + ".png");
      if (fs::exists(path)) files.push_back({std::string("gt/") + name, path.string()});
    }
  }
  return files;
}

int Run(const BenchPngFlags& flags, const GlobalFlags& global) {
  if (flags.repeats < 1) core::ThrowInputError("--repeats", "must be at least 1");
  const core::SequenceReader reader(flags.sequence);
  if (flags.frame < 0 || flags.frame >= reader.size()) {
    core::ThrowInputError("--frame", "must be in [0, " + std::to_string(reader.size()) + ")");
  }
  const auto files = FramePngs(reader, flags.frame);
  if (files.empty()) core::ThrowInputError(flags.sequence, "frame " + std::to_string(flags.frame) + " has no PNG");
  nlohmann::json rows = nlohmann::json::array();
  std::vector<double> total_ms(1 + std::size(kLevels), 0.0);
  std::vector<size_t> total_bytes(1 + std::size(kLevels), 0);
  for (const auto& [name, path] : files) {
    const cv::Mat image = core::ReadImage(path);
    std::vector<Encoding> encodings;
    std::vector<unsigned char> bytes;
    Encoding opencv{"opencv"};
    opencv.ms = MedianMs(flags.repeats, [&] {
      std::vector<unsigned char> out;
      WS_CHECK(cv::imencode(".png", image, out), "cv::imencode failed on " << path);
      return out;
    }, &bytes);
    opencv.bytes = bytes.size();
    encodings.push_back(opencv);
    for (const int level : kLevels) {
      Encoding e{"level " + std::to_string(level)};
      e.ms = MedianMs(flags.repeats, [&] { return core::EncodePng(image, level); }, &bytes);
      e.bytes = bytes.size();
      if (!SamePixels(image, bytes)) core::ThrowInputError(path, "EncodePng level " + std::to_string(level) + " changed pixels");
      encodings.push_back(e);
    }
    nlohmann::json row = {{"image", name}, {"width", image.cols}, {"height", image.rows},
                          {"type", image.depth() == CV_16U ? "16-bit" : "8-bit"}, {"channels", image.channels()}};
    for (size_t k = 0; k < encodings.size(); ++k) {
      row[encodings[k].encoder] = {{"ms", encodings[k].ms}, {"bytes", encodings[k].bytes}};
      total_ms[k] += encodings[k].ms;
      total_bytes[k] += encodings[k].bytes;
    }
    rows.push_back(row);
  }
  if (flags.json) {
    std::printf("%s\n", nlohmann::json{{"sequence", flags.sequence}, {"frame", flags.frame}, {"images", rows}}.dump().c_str());
    return 0;
  }
  if (!global.quiet) {
    std::printf("PNG encoding of frame %d of %s, median of %d encodes, one thread: ms / KB\n", flags.frame,
                flags.sequence.c_str(), flags.repeats);
  }
  std::printf("%-18s %16s", "image", "opencv");
  for (const int level : kLevels) std::printf("  %14s", ("level " + std::to_string(level)).c_str());
  std::printf("\n");
  auto print_row = [&](const std::string& name, const std::vector<double>& ms, const std::vector<size_t>& bytes) {
    std::printf("%-18s %7.2f / %6.0f", name.c_str(), ms[0], bytes[0] / 1000.0);
    for (size_t k = 1; k < ms.size(); ++k) std::printf("  %5.2f / %6.0f", ms[k], bytes[k] / 1000.0);
    std::printf("\n");
  };
  for (const auto& row : rows) {
    std::vector<double> ms;
    std::vector<size_t> bytes;
    for (const char* key : {"opencv", "level 0", "level 1", "level 3", "level 6", "level 9"}) {
      ms.push_back(row[key]["ms"]);
      bytes.push_back(row[key]["bytes"]);
    }
    print_row(row["image"], ms, bytes);
  }
  print_row("frame", total_ms, total_bytes);
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "bench png", "PNG writing per image: OpenCV's writer against EncodePng's levels (ms, bytes, same pixels)",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<BenchPngFlags>();
      app->add_option("--sequence", flags->sequence, "Sequence folder")->required();
      app->add_option("--frame", flags->frame, "Frame index")->capture_default_str();
      app->add_option("--repeats", flags->repeats, "Encodes per image and encoder (median)")->capture_default_str();
      app->add_flag("--json", flags->json, "Print JSON");
      return [flags, global] { return Run(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
