// Detections folder: part 0 is frames.jsonl; part 1, when present, is
// detections.json, otherwise a valid summary whose frame_count is the number
// of non-blank lines is written, so the line parser runs to the end. The
// folder holds one valid mask, ground/m.png, for lines that name it.
#include <filesystem>
#include <opencv2/core.hpp>

#include "core/image_io.h"
#include "detect/detections_io.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace wheelsight;
  static const bool mask_written = [] {
    std::filesystem::create_directories(fuzz::WorkDir() / "det/ground");
    core::WriteImageAtomic((fuzz::WorkDir() / "det/ground/m.png").string(), cv::Mat(3, 4, CV_8UC1, cv::Scalar(255)));
    return true;
  }();
  (void)mask_written;
  const auto parts = fuzz::SplitParts(data, size, 2);
  fuzz::WriteInput("det/frames.jsonl", parts[0]);
  if (parts.size() > 1) {
    fuzz::WriteInput("det/detections.json", parts[1]);
  } else {
    int lines = 0;
    size_t start = 0;
    const std::string_view text = parts[0];
    while (start <= text.size()) {
      size_t end = text.find('\n', start);
      if (end == std::string_view::npos) end = text.size();
      if (text.substr(start, end - start).find_first_not_of(" \t\r") != std::string_view::npos) ++lines;
      start = end + 1;
    }
    fuzz::WriteInput("det/detections.json",
                     "{\"format\": \"wheelsight-detections/1\", \"frame_count\": " + std::to_string(lines) + "}");
  }
  return fuzz::RunAcceptingInputError([&] {
    const detect::DetectionsReader reader((fuzz::WorkDir() / "det").string());
    for (int i = 0; i < reader.size(); ++i) {
      (void)detect::DetectionsToJson(reader.frame(i)).dump();
      (void)reader.LoadGroundMask(i);
    }
  });
}
