// Regression cases found by fuzzing the detections reader (fuzz/
// fuzz_detections_jsonl, docs/hardening.md). Each input is also in the
// fuzzer's seed corpus (fuzz/corpus/fuzz_detections_jsonl/regress_*).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "core/check.h"
#include "detect/detections_io.h"

namespace wheelsight::detect {
namespace {

namespace fs = std::filesystem;

fs::path Folder(const std::string& name, const std::string& lines, const std::string& summary) {
  const fs::path dir = fs::temp_directory_path() / ("ws_det_fuzz_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "frames.jsonl", std::ios::binary) << lines;
  std::ofstream(dir / "detections.json", std::ios::binary) << summary;
  return dir;
}

// The reader must refuse with core::InputError naming the file, one line.
void ExpectRefused(const fs::path& dir, const std::string& file_and_line) {
  try {
    const DetectionsReader reader(dir.string());
    ADD_FAILURE() << "accepted " << dir;
  } catch (const core::InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file_and_line), std::string::npos) << what;
    EXPECT_NE(what.find("1e309"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  fs::remove_all(dir);
}

// crash-a73967f6...: a number beyond double range in a frames.jsonl line made
// nlohmann::json::parse throw out_of_range.406 (not a parse_error), which
// escaped the reader and terminated the program.
TEST(DetectionsFuzzRegression, NumberOverflowInALineIsAnInputError) {
  const fs::path dir = Folder("line", "1e309\n", "{\"format\": \"wheelsight-detections/1\", \"frame_count\": 1}");
  ExpectRefused(dir, "frames.jsonl:1");
  // The fuzzer's original input (the number followed by binary garbage).
  const std::string original("1e309esh\x80tamp\": \x00\x13" "5}\n", 21);
  ASSERT_EQ(original.size(), 21u);
  ExpectRefused(Folder("original", original, "{\"format\": \"wheelsight-detections/1\", \"frame_count\": 1}"),
                "frames.jsonl:1");
}

// The same overflow in detections.json (the summary).
TEST(DetectionsFuzzRegression, NumberOverflowInTheSummaryIsAnInputError) {
  ExpectRefused(Folder("summary", "{\"t\":1}\n", "{\"frame_count\": 1e309}"), "detections.json");
}

}  // namespace
}  // namespace wheelsight::detect
