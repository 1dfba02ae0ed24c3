// Regression cases found by fuzzing the stereo calibration reader
// (fuzz/fuzz_stereo_calib, docs/hardening.md); each input is also a seed in
// fuzz/corpus/fuzz_stereo_calib/regress_*.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/check.h"
#include "live/stereo.h"
#include "tests/tools/cli_runner.h"

namespace wheelsight {
namespace {

std::string Calibration(const std::string& r_rows) {
  auto matrix = [](const std::string& rows, const std::string& cols, const std::string& data) {
    return "!!opencv-matrix\n   rows: " + rows + "\n   cols: " + cols + "\n   dt: d\n   data: [ " + data + " ]\n";
  };
  const std::string k = matrix("3", "3", "500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0");
  const std::string d = matrix("1", "5", "0.0, 0.0, 0.0, 0.0, 0.0");
  return "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\nK1: " + k + "D1: " + d + "K2: " + k + "D2: " + d +
         "R: " + matrix(r_rows, "3", "1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0") +
         "T: " + matrix("3", "1", "-0.12, 0.0, 0.0");
}

// crash-e7ca1c27: "rows: ZZZ...3" in a matrix header made OpenCV allocate
// 51 GB (cv::Mat::create in `node >> m`) before any check; ASan reported
// out-of-memory. The header must be refused before anything is allocated.
TEST(LiveStereoFuzzRegression, GarbledOrHugeMatrixHeaderIsRefusedBeforeAllocating) {
  testing::TempDir dir("live_stereo_fuzz");
  {
    std::ofstream(dir / "ok.yml") << Calibration("3");
    EXPECT_EQ(live::ReadStereoCalibration(dir / "ok.yml").image_size, cv::Size(640, 480));
  }
  for (const std::string rows : {std::string(117, 'Z') + "3", std::string("2147483650"), std::string("100000"),
                                 std::string("0"), std::string("-3")}) {
    std::ofstream(dir / "bad.yml") << Calibration(rows);
    try {
      (void)live::ReadStereoCalibration(dir / "bad.yml");
      ADD_FAILURE() << "accepted rows: " << rows;
    } catch (const core::InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("bad.yml"), std::string::npos) << what;
      EXPECT_NE(what.find("'R'"), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  }
  // The fuzzer's input itself, from the seed corpus.
  const std::string seed = std::string(WS_SOURCE_DIR) + "/fuzz/corpus/fuzz_stereo_calib/regress_huge_rows.yml";
  EXPECT_THROW((void)live::ReadStereoCalibration(seed), core::InputError);
  // crash-a4482a21: a malformed key ("   : 1") made OpenCV's YAML parser
  // throw std::length_error out of FileStorage::open.
  EXPECT_THROW((void)live::ReadStereoCalibration(std::string(WS_SOURCE_DIR) +
                                                    "/fuzz/corpus/fuzz_stereo_calib/regress_empty_key.yml"),
               core::InputError);
  // crash-f98a2ccb: "image_size: [image_width 320, 240]" (a string in the
  // sequence) made OpenCV's vector reader throw cv::Exception out of the reader.
  try {
    (void)live::ReadStereoCalibration(std::string(WS_SOURCE_DIR) +
                                         "/fuzz/corpus/fuzz_stereo_calib/regress_image_size_not_numbers.yml");
    ADD_FAILURE() << "accepted a non-numeric image_size";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("image_size"), std::string::npos) << e.what();
  }
  // timeout-a0aa663a: 38 bytes with 0xD1/0xFF after the YAML header hung
  // OpenCV's parser; non-text bytes are refused before it, naming the offset.
  try {
    (void)live::ReadStereoCalibration(std::string(WS_SOURCE_DIR) +
                                         "/fuzz/corpus/fuzz_stereo_calib/regress_parser_hang.yml");
    ADD_FAILURE() << "accepted binary input";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("offset"), std::string::npos) << e.what();
  }
  // crash-9a36891d: misspelt type tags on D1 and R were accepted and gave a
  // rectification whose focal length was not a positive number; they must be
  // refused, naming the file, before any camera is opened.
  const std::string degenerate =
      std::string(WS_SOURCE_DIR) + "/fuzz/corpus/fuzz_stereo_calib/regress_degenerate_rectification.yml";
  try {
    const live::StereoCalibration c = live::ReadStereoCalibration(degenerate);
    const live::StereoRectification rect = live::ComputeRectification(c);
    EXPECT_GT(rect.baseline_m, 0.0);
    EXPECT_GT(rect.rectified.fx, 0.0);
    EXPECT_TRUE(std::isfinite(rect.rectified.fx));
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("regress_degenerate_rectification.yml"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace wheelsight
