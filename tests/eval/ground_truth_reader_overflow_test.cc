// The number overflow the detections fuzzer found (tests/detect/
// detections_fuzz_regression_test.cc) in the other nlohmann reader that
// caught only parse_error: a gt.json with a number beyond double range must
// be an InputError naming the file, not an escaping out_of_range.406.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "core/check.h"
#include "eval/ground_truth_reader.h"

namespace wheelsight::eval {
namespace {

TEST(GroundTruthReaderOverflow, NumberOverflowIsAnInputError) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("ws_gt_overflow_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "gt.json") << "{\"timestamp\": 1e309}";
  try {
    (void)ReadGroundTruthFrame(dir.string(), false);
    ADD_FAILURE() << "accepted";
  } catch (const core::InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("gt.json"), std::string::npos) << what;
    EXPECT_NE(what.find("1e309"), std::string::npos) << what;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wheelsight::eval
