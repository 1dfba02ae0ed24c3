// The stereo calibration reader (live/opencv_storage_reader.h, used by
// live::ReadStereoCalibration): files written by cv::FileStorage read back
// exactly, the documented YAML forms (multi-line lists, comments, CRLF), and
// every malformed case refused with one line naming the file, line and key.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/check.h"
#include "live/opencv_storage_reader.h"
#include "live/stereo.h"
#include "tests/tools/cli_runner.h"

namespace wheelsight {
namespace {

using testing::TempDir;

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

// The largest absolute difference between two matrices of the same shape.
double MaxDiff(const cv::Mat& a, const cv::Mat& b) {
  EXPECT_EQ(a.size(), b.size());
  if (a.size() != b.size()) return 1e300;
  cv::Mat a64, b64;
  a.convertTo(a64, CV_64F);
  b.convertTo(b64, CV_64F);
  return cv::norm(a64, b64, cv::NORM_INF);
}

// A realistic calibration, not a rectified pair: skew-free K with
// non-round entries, five- and eight-coefficient distortion, a small
// rotation and a 12 cm baseline with a little vertical offset.
live::StereoCalibration KnownCalibration() {
  live::StereoCalibration c;
  c.k1 = (cv::Mat_<double>(3, 3) << 702.3456789012345, 0, 319.12345678901234, 0, 701.9876543210987, 241.98765432109876,
          0, 0, 1);
  c.d1 = (cv::Mat_<double>(1, 5) << -0.123456789012345, 0.0456789012345678, 1.23456789e-4, -9.87654321e-5,
          -0.0123456789);
  c.k2 = (cv::Mat_<double>(3, 3) << 698.7654321098765, 0, 322.5, 0, 699.1234567890123, 238.25, 0, 0, 1);
  c.d2 = (cv::Mat_<double>(1, 8) << -0.11, 0.04, 1e-4, -2e-5, -0.01, 1.5e-3, -2.5e-4, 3.75e-7);
  const cv::Mat rvec = (cv::Mat_<double>(3, 1) << 0.0123456789, -0.0234567891, 0.00456789123);
  cv::Rodrigues(rvec, c.r);
  c.t = (cv::Mat_<double>(3, 1) << -0.1201234567890123, 0.00123456789, -0.000456789);
  c.image_size = cv::Size(640, 480);
  return c;
}

// What a stereo calibration program writes (cv::stereoCalibrate's outputs
// plus cv::stereoRectify's), through cv::FileStorage itself.
void WriteWithFileStorage(const std::string& path, const live::StereoCalibration& c, bool image_size_as_list) {
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  ASSERT_TRUE(fs.isOpened()) << path;
  if (image_size_as_list) {
    fs << "image_size" << c.image_size;
  } else {
    fs << "image_width" << c.image_size.width << "image_height" << c.image_size.height;
  }
  fs << "K1" << c.k1 << "D1" << c.d1 << "K2" << c.k2 << "D2" << c.d2 << "R" << c.r << "T" << c.t;
  cv::Mat r1, r2, p1, p2, q, d1, t;
  c.d1.convertTo(d1, CV_64F);
  c.t.convertTo(t, CV_64F);
  cv::stereoRectify(c.k1, d1, c.k2, c.d2, c.image_size, c.r, t, r1, r2, p1, p2, q);
  fs << "R1" << r1 << "R2" << r2 << "P1" << p1 << "P2" << p2 << "Q" << q;
  fs << "E" << cv::Mat::eye(3, 3, CV_64F) << "F" << cv::Mat::eye(3, 3, CV_64F);
}

void ExpectSame(const live::StereoCalibration& a, const live::StereoCalibration& b, double tolerance) {
  EXPECT_LE(MaxDiff(a.k1, b.k1), tolerance);
  EXPECT_LE(MaxDiff(a.d1, b.d1), tolerance);
  EXPECT_LE(MaxDiff(a.k2, b.k2), tolerance);
  EXPECT_LE(MaxDiff(a.d2, b.d2), tolerance);
  EXPECT_LE(MaxDiff(a.r, b.r), tolerance);
  EXPECT_LE(MaxDiff(a.t, b.t), tolerance);
  EXPECT_EQ(a.image_size, b.image_size);
}

TEST(StereoCalibrationReader, ReadsWhatFileStorageWritesExactly) {
  TempDir dir("stereo_calib_roundtrip");
  const live::StereoCalibration known = KnownCalibration();
  for (const std::string name : {"calib.yml", "calib.yaml", "calib.xml"}) {
    for (const bool as_list : {false, true}) {
      SCOPED_TRACE(name + (as_list ? " image_size" : " image_width/height"));
      WriteWithFileStorage(dir / name, known, as_list);
      const live::StereoCalibration read = live::ReadStereoCalibration(dir / name);
      ExpectSame(read, known, 1e-12);
      for (const cv::Mat* m : {&read.k1, &read.d1, &read.k2, &read.d2, &read.r, &read.t}) {
        EXPECT_EQ(m->type(), CV_64F);
      }
      EXPECT_EQ(read.t.size(), cv::Size(1, 3));
      EXPECT_EQ(read.d2.size(), cv::Size(8, 1));
      // The rectification agrees with one computed from the original numbers.
      const live::StereoRectification rect = live::ComputeRectification(read);
      const live::StereoRectification truth = live::ComputeRectification(known);
      EXPECT_NEAR(rect.baseline_m, cv::norm(known.t), 1e-12);
      EXPECT_NEAR(rect.rectified.fx, truth.rectified.fx, 1e-9);
      EXPECT_NEAR(rect.rectified.cy, truth.rectified.cy, 1e-9);
    }
  }
  // Float matrices (dt: f) load as OpenCV loads them: each value rounded to float.
  live::StereoCalibration as_float = known;
  known.d1.convertTo(as_float.d1, CV_32F);
  known.t.convertTo(as_float.t, CV_32F);
  WriteWithFileStorage(dir / "float.yml", as_float, false);
  const live::StereoCalibration read = live::ReadStereoCalibration(dir / "float.yml");
  EXPECT_EQ(MaxDiff(read.t, as_float.t), 0.0);
  EXPECT_EQ(MaxDiff(read.d1, as_float.d1), 0.0);
  EXPECT_GT(MaxDiff(read.t, known.t), 0.0);  // float rounding did happen
}

// The seed files read exactly as cv::FileStorage reads them.
TEST(StereoCalibrationReader, AgreesWithFileStorageOnTheSeedFiles) {
  for (const std::string seed : {"wh.yml", "size_f.yml", "calib.xml"}) {
    SCOPED_TRACE(seed);
    const std::string path = std::string(WS_SOURCE_DIR) + "/fuzz/corpus/fuzz_stereo_calib/" + seed;
    const live::StereoCalibration ours = live::ReadStereoCalibration(path);
    cv::FileStorage fs(path, cv::FileStorage::READ);
    ASSERT_TRUE(fs.isOpened());
    auto read = [&](const char* key) {
      cv::Mat m;
      fs[key] >> m;
      m.convertTo(m, CV_64F);
      return m;
    };
    EXPECT_EQ(MaxDiff(ours.k1, read("K1")), 0.0);
    EXPECT_EQ(MaxDiff(ours.k2, read("K2")), 0.0);
    EXPECT_EQ(MaxDiff(ours.r, read("R")), 0.0);
    const cv::Mat d1 = read("D1"), t = read("T");
    EXPECT_EQ(MaxDiff(ours.d1, d1.rows == 1 ? d1 : cv::Mat(d1.t())), 0.0);
    EXPECT_EQ(MaxDiff(ours.t, t.cols == 1 ? t : cv::Mat(t.t())), 0.0);
  }
}

// A hand-written file: comments, blank lines, "%YAML 1.0", data lists over
// several lines with irregular spacing, a column D1, CRLF line ends, "...".
TEST(StereoCalibrationReader, HandWrittenYamlWithCommentsAndMultiLineLists) {
  TempDir dir("stereo_calib_hand");
  const std::string text =
      "# stereo rig 3, calibrated 2026-12-01\n"
      "%YAML 1.0\n"
      "---\n"
      "\n"
      "image_size: [ 752,   # width\n"
      "              480 ]   # height\n"
      "K1: !!opencv-matrix   # left\n"
      "  rows: 3\n"
      "  cols: 3\n"
      "  dt: d\n"
      "  data: [ 5.1e+02, 0., 375.5,\n"
      "     # second row\n"
      "     0.,510.0 , 239.75,\n"
      "\n"
      "     0., 0., 1. ]\n"
      "D1: !!opencv-matrix\n"
      "    rows: 5\n"
      "    cols: 1\n"
      "    dt: d\n"
      "    data: [ -0.25, 0.125, 0., 0.,\n"
      "            -.0625 ]\n"
      "K2: !!opencv-matrix\r\n"
      "  rows: 3\r\n"
      "  cols: 3\r\n"
      "  dt: d\r\n"
      "  data: [ 512., 0., 376.5, 0., 512., 240.25, 0., 0., 1. ]\r\n"
      "D2: !!opencv-matrix\n"
      "  rows: 1\n"
      "  cols: 4\n"
      "  dt: d\n"
      "  data: [ 1e-3, -2E-3, +3.5e-4, 0 ]\n"
      "R: !!opencv-matrix\n"
      "  rows: 3\n"
      "  cols: 3\n"
      "  dt: d\n"
      "  data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\n"
      "T: !!opencv-matrix\n"
      "  rows: 1\n"
      "  cols: 3\n"
      "  dt: d\n"
      "  data: [ -0.12, 0., 0. ]\n"
      "...\n"
      "# trailing comment\n";
  WriteText(dir / "hand.yml", text);
  const live::StereoCalibration c = live::ReadStereoCalibration(dir / "hand.yml");
  EXPECT_EQ(c.image_size, cv::Size(752, 480));
  EXPECT_EQ(MaxDiff(c.k1, (cv::Mat_<double>(3, 3) << 510, 0, 375.5, 0, 510, 239.75, 0, 0, 1)), 0.0);
  EXPECT_EQ(MaxDiff(c.d1, (cv::Mat_<double>(1, 5) << -0.25, 0.125, 0, 0, -0.0625)), 0.0);  // column read as a row
  EXPECT_EQ(MaxDiff(c.k2, (cv::Mat_<double>(3, 3) << 512, 0, 376.5, 0, 512, 240.25, 0, 0, 1)), 0.0);
  EXPECT_EQ(MaxDiff(c.d2, (cv::Mat_<double>(1, 4) << 1e-3, -2e-3, 3.5e-4, 0)), 0.0);
  EXPECT_EQ(MaxDiff(c.t, (cv::Mat_<double>(3, 1) << -0.12, 0, 0)), 0.0);  // row read as a column
}

// The parser itself on the forms the calibration does not use.
TEST(StereoCalibrationReader, ParserKindsAndNumbers) {
  const live::StorageFile file = live::ParseOpenCvStorage(
      "x.yml", "%YAML:1.0\n---\na: 1\nb: [ ]\nc: [ .Inf, -.Inf, .Nan, 1.5 ]\nd: word\n");
  ASSERT_EQ(file.entries.size(), 4u);
  EXPECT_EQ(file.format, "YAML");
  EXPECT_EQ(file.entries[1].kind, live::StorageEntry::Kind::kList);
  EXPECT_TRUE(file.entries[1].values.empty());
  EXPECT_EQ(file.entries[2].values.size(), 4u);
  EXPECT_EQ(file.entries[3].values[0].text, "word");
  EXPECT_EQ(file.entries[3].line, 6);
  double v = 0;
  EXPECT_TRUE(live::ParseStorageNumber(".Inf", &v) && std::isinf(v) && v > 0);
  EXPECT_TRUE(live::ParseStorageNumber("-.Inf", &v) && std::isinf(v) && v < 0);
  EXPECT_TRUE(live::ParseStorageNumber(".Nan", &v) && std::isnan(v));
  EXPECT_TRUE(live::ParseStorageNumber("0.", &v) && v == 0.0);
  EXPECT_TRUE(live::ParseStorageNumber("-.5", &v) && v == -0.5);
  EXPECT_TRUE(live::ParseStorageNumber("5.1234567890123446e+02", &v) && v == 5.1234567890123446e+02);
  for (const char* bad : {"", ".", "-", "1e", "1e+", "0x10", "010", "1.2.3", "1,5", "inf", "nan", "1e309", "e5",
                          "1 2", "--1"}) {
    EXPECT_FALSE(live::ParseStorageNumber(bad, &v)) << bad;
  }
  int i = 0;
  EXPECT_TRUE(live::ParseStorageInt("640", &i) && i == 640);
  EXPECT_TRUE(live::ParseStorageInt("-3", &i) && i == -3);
  EXPECT_TRUE(live::ParseStorageInt("0", &i) && i == 0);
  for (const char* bad : {"", "0640", "640.", "6e2", "1234567890", "+", "0x280", "64O"}) {
    EXPECT_FALSE(live::ParseStorageInt(bad, &i)) << bad;
  }
}

// ---- refusals ---------------------------------------------------------------

// A valid calibration; the line numbers below refer to it.
const std::string kBase =
    "%YAML:1.0\n"                                             // 1
    "---\n"                                                   // 2
    "image_width: 640\n"                                      // 3
    "image_height: 480\n"                                     // 4
    "K1: !!opencv-matrix\n"                                   // 5
    "   rows: 3\n"                                            // 6
    "   cols: 3\n"                                            // 7
    "   dt: d\n"                                              // 8
    "   data: [ 500., 0., 319.5, 0., 500., 239.5, 0., 0.,\n"  // 9
    "       1. ]\n"                                           // 10
    "D1: !!opencv-matrix\n"                                   // 11
    "   rows: 1\n"                                            // 12
    "   cols: 5\n"                                            // 13
    "   dt: d\n"                                              // 14
    "   data: [ 0., 0., 0., 0., 0. ]\n"                       // 15
    "K2: !!opencv-matrix\n"                                   // 16
    "   rows: 3\n"                                            // 17
    "   cols: 3\n"                                            // 18
    "   dt: d\n"                                              // 19
    "   data: [ 500., 0., 319.5, 0., 500., 239.5, 0., 0., 1. ]\n"  // 20
    "D2: !!opencv-matrix\n"                                   // 21
    "   rows: 1\n"                                            // 22
    "   cols: 5\n"                                            // 23
    "   dt: d\n"                                              // 24
    "   data: [ 0., 0., 0., 0., 0. ]\n"                       // 25
    "R: !!opencv-matrix\n"                                    // 26
    "   rows: 3\n"                                            // 27
    "   cols: 3\n"                                            // 28
    "   dt: d\n"                                              // 29
    "   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\n"       // 30
    "T: !!opencv-matrix\n"                                    // 31
    "   rows: 3\n"                                            // 32
    "   cols: 1\n"                                            // 33
    "   dt: d\n"                                              // 34
    "   data: [ -0.12, 0., 0. ]\n";                           // 35

// kBase with the first occurrence of `from` replaced by `to`.
std::string Mutate(const std::string& from, const std::string& to) {
  std::string s = kBase;
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

// Reads `text` as dir/name and expects a one-line InputError holding the
// file name and every one of `parts`.
void ExpectRefused(const TempDir& dir, const std::string& text, const std::vector<std::string>& parts,
                   const std::string& name = "bad.yml") {
  WriteText(dir / name, text);
  try {
    (void)live::ReadStereoCalibration(dir / name);
    ADD_FAILURE() << "accepted:\n" << text;
  } catch (const core::InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(dir / name, 0), 0u) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    for (const std::string& part : parts) EXPECT_NE(what.find(part), std::string::npos) << "'" << part << "' not in: " << what;
  }
}

TEST(StereoCalibrationReader, BaseIsAccepted) {
  TempDir dir("stereo_calib_base");
  WriteText(dir / "base.yml", kBase);
  EXPECT_EQ(live::ReadStereoCalibration(dir / "base.yml").image_size, cv::Size(640, 480));
}

TEST(StereoCalibrationReader, MalformedYamlIsRefusedNamingLineAndKey) {
  TempDir dir("stereo_calib_bad");
  // Missing keys.
  ExpectRefused(dir, Mutate("K2: !!opencv-matrix", "K3: !!opencv-matrix"), {"line 16", "unknown key 'K3'"});
  {
    std::string no_k2 = kBase;
    no_k2.erase(no_k2.find("K2:"), no_k2.find("D2:") - no_k2.find("K2:"));
    ExpectRefused(dir, no_k2, {"missing key 'K2'"});
  }
  ExpectRefused(dir, Mutate("image_height: 480\n", ""), {"missing key 'image_height'"});
  // rows x cols against the data count.
  ExpectRefused(dir, Mutate("[ 0., 0., 0., 0., 0. ]", "[ 0., 0., 0., 0. ]"),
                {"line 15", "key 'D1'", "data has 4 numbers", "1 x 5 = 5"});
  ExpectRefused(dir, Mutate("   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1.", "   rows: 3\n   cols: 2\n   dt: d\n   data: [ 1."),
                {"line 30", "key 'R'", "data has 9 numbers"});
  ExpectRefused(dir, Mutate("   rows: 3\n   cols: 1", "   rows: 17\n   cols: 1"), {"line 32", "key 'T'", "1..16"});
  // Not a number.
  ExpectRefused(dir, Mutate("500., 0., 319.5", "5OO., 0., 319.5"), {"line 9", "key 'K1'", "'5OO.'", "not a number"});
  ExpectRefused(dir, Mutate("       1. ]", "       1.0.0 ]"), {"line 10", "key 'K1'", "element 9"});
  ExpectRefused(dir, Mutate("[ -0.12, 0., 0. ]", "[ -0.12, 0., 1e999 ]"), {"line 35", "key 'T'", "within double range"});
  ExpectRefused(dir, Mutate("[ -0.12, 0., 0. ]", "[ -0.12, .Nan, 0. ]"), {"line 35", "key 'T'", "not finite"});
  ExpectRefused(dir, Mutate("image_width: 640", "image_width: 0640"), {"line 3", "key 'image_width'", "whole number"});
  ExpectRefused(dir, Mutate("image_width: 640", "image_width: 640.5"), {"line 3", "key 'image_width'"});
  ExpectRefused(dir, Mutate("image_width: 640", "image_width: six hundred"), {"line 3", "key 'image_width'"});
  // Duplicates.
  ExpectRefused(dir, kBase + "K1: !!opencv-matrix\n   rows: 1\n", {"line 36", "key 'K1'", "duplicate key (first at line 5)"});
  ExpectRefused(dir, Mutate("   rows: 1\n   cols: 5", "   rows: 1\n   rows: 1\n   cols: 5"),
                {"line 13", "key 'D1'", "duplicate matrix field 'rows' (first at line 12)"});
  // Structure.
  ExpectRefused(dir, Mutate("   dt: d\n   data: [ 0., 0., 0., 0., 0. ]", "   dt: d\n"), {"line 11", "key 'D1'", "without 'data'"});
  ExpectRefused(dir, Mutate("       1. ]\n", "       1.\n"), {"line 9", "key 'K1'", "not closed with ']'"});
  ExpectRefused(dir, Mutate("[ 0., 0., 0., 0., 0. ]", "[ 0., 0., 0. 0., 0. ]"), {"line 15", "key 'D1'", "missing ','"});
  ExpectRefused(dir, Mutate("[ 0., 0., 0., 0., 0. ]", "[ 0., 0., 0., 0., 0., ]"), {"line 15", "key 'D1'", "empty element"});
  ExpectRefused(dir, Mutate("[ 0., 0., 0., 0., 0. ]", "[ 0., 0., 0., 0., 0. ] 7"), {"line 15", "key 'D1'", "after the list"});
  ExpectRefused(dir, Mutate("[ 0., 0., 0., 0., 0. ]", "[ [0., 0.], 0., 0., 0. ]"), {"line 15", "key 'D1'", "nested"});
  ExpectRefused(dir, Mutate("D1: !!opencv-matrix", "D1: !!opencv-matix"), {"line 11", "key 'D1'", "unsupported type tag"});
  ExpectRefused(dir, Mutate("D1: !!opencv-matrix", "D1:"), {"line 11", "key 'D1'", "no value"});
  ExpectRefused(dir, Mutate("   dt: d\n   data: [ 0., 0., 0., 0., 0. ]", "   dt: u\n   data: [ 0., 0., 0., 0., 0. ]"),
                {"line 14", "key 'D1'", "dt 'u' not supported"});
  ExpectRefused(dir, Mutate("   cols: 5\n", "   colz: 5\n"), {"line 13", "key 'D1'", "unknown matrix field 'colz'"});
  ExpectRefused(dir, Mutate("   cols: 5\n", "     cols: 5\n"), {"line 13", "key 'D1'", "line up"});
  ExpectRefused(dir, Mutate("   cols: 5\n", "\tcols: 5\n"), {"line 13", "tab in the indentation"});
  ExpectRefused(dir, Mutate("image_width: 640", "image_width: \"640\""), {"line 3", "key 'image_width'", "quoted"});
  ExpectRefused(dir, Mutate("image_width: 640", "image_width:640"), {"line 3", "key 'image_width'", "': '"});
  ExpectRefused(dir, Mutate("image_width: 640", "image_width: 640\n  extra: 1"), {"line 4", "key 'image_width'", "indented"});
  ExpectRefused(dir, Mutate("image_width: 640", "image width: 640"), {"line 3", "bad key 'image width'"});
  ExpectRefused(dir, Mutate("image_width: 640", "- 640"), {"line 3", "not a list"});
  ExpectRefused(dir, kBase + "---\nK1: 1\n", {"line 36", "second YAML document"});
  ExpectRefused(dir, kBase + "...\nK3: 1\n", {"line 37", "after the end of the document"});
  ExpectRefused(dir, Mutate("image_width: 640", "image_width: 640\nimage_size: [ 640, 480 ]"),
                {"line 4", "either image_size or image_width"});
  // Headers and other formats.
  ExpectRefused(dir, Mutate("%YAML:1.0\n", ""), {"line 1", "%YAML:1.0"});
  ExpectRefused(dir, Mutate("%YAML:1.0", "%YAML:1.2"), {"line 1", "%YAML:1.0"});
  ExpectRefused(dir, Mutate("---\n", ""), {"line 2", "'---'"});
  ExpectRefused(dir, "", {"empty file"});
  ExpectRefused(dir, "{ \"K1\": 1 }\n", {"JSON calibration files are not supported"}, "calib.json");
  // Values the calibration checks refuse (baseline, rotation, camera matrix, image size), naming the line.
  ExpectRefused(dir, Mutate("[ -0.12, 0., 0. ]", "[ -120., 0., 0. ]"), {"line 31", "key 'T'", "baseline in metres"});
  ExpectRefused(dir, Mutate("[ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]", "[ 1., 0., 0., 0., 1., 0., 0., 0., -1. ]"),
                {"line 26", "key 'R'", "not a rotation"});
  ExpectRefused(dir, Mutate("500., 0., 319.5, 0., 500., 239.5, 0., 0.,\n       1. ]",
                            "500., 0., 319.5, 0., 500., 239.5, 0., 0.,\n       2. ]"),
                {"line 5", "key 'K1'", "not a camera matrix"});
  ExpectRefused(dir, Mutate("image_width: 640", "image_width: 100000"), {"image size 100000x480 out of range"});
}

TEST(StereoCalibrationReader, MalformedXmlIsRefusedNamingLineAndKey) {
  TempDir dir("stereo_calib_bad_xml");
  const std::string seed = testing::ReadFile(std::string(WS_SOURCE_DIR) + "/fuzz/corpus/fuzz_stereo_calib/calib.xml");
  auto mutate = [&](const std::string& from, const std::string& to) {
    std::string s = seed;
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
    return s;
  };
  ExpectRefused(dir, mutate("<data>0 0 0 0</data>", "<data>0 0 0</data>"), {"line 5", "key 'D1'", "data has 3 numbers"},
                "bad.xml");
  ExpectRefused(dir, mutate("<data>0 0 0 0</data>", "<data>0 0 0 zero</data>"), {"line 5", "key 'D1'", "'zero'"},
                "bad.xml");
  ExpectRefused(dir, mutate("<image_height>48</image_height>", "<image_width>48</image_width>"),
                {"line 3", "key 'image_width'", "duplicate key"}, "bad.xml");
  ExpectRefused(dir, mutate("<rows>1</rows>", "<rows>1</rows><rows>1</rows>"), {"line 5", "key 'D1'", "duplicate matrix field"},
                "bad.xml");
  ExpectRefused(dir, mutate("</opencv_storage>", ""), {"missing '</opencv_storage>'"}, "bad.xml");
  ExpectRefused(dir, mutate("</D1>", ""), {"line 6", "key 'D1'", "<K2>"}, "bad.xml");
  ExpectRefused(dir, mutate("<image_width>64</image_width>", "<image_width>&#54;4</image_width>"),
                {"line 3", "key 'image_width'", "entities"}, "bad.xml");
  ExpectRefused(dir, mutate("type_id=\"opencv-matrix\"><rows>1", "type_id=\"opencv-matrix\" x=\"1\"><rows>1"),
                {"line 5", "key 'D1'", "only type_id"}, "bad.xml");
  ExpectRefused(dir, mutate("<rows>1</rows>", "<rows x=\"1\">1</rows>"), {"line 5", "key 'D1'", "<rows> inside a matrix"},
                "bad.xml");
  ExpectRefused(dir, mutate("<image_width>64</image_width>", "<image_width/>"),
                {"line 3", "key 'image_width'", "empty element"}, "bad.xml");
  ExpectRefused(dir, mutate("<image_width>64</image_width>", "<image_width><a>64</a></image_width>"),
                {"line 3", "key 'image_width'", "nested elements"}, "bad.xml");
  ExpectRefused(dir, seed + "<!-- not closed", {"comment '<!--' not closed"}, "bad.xml");
  ExpectRefused(dir, seed + "<K1/>", {"after '</opencv_storage>'"}, "bad.xml");
  // Comments and other white space are fine.
  WriteText(dir / "ok.xml", mutate("<opencv_storage>", "<!-- rig 3 -->\n<opencv_storage>\n<!-- sizes -->\n"));
  EXPECT_EQ(live::ReadStereoCalibration(dir / "ok.xml").image_size, cv::Size(64, 48));
}

// fuzz_stereo_calib timeout-efe09880: 583 bytes of plain ASCII (a broken
// document marker, a long digit run with a '#' in image_width, misspelt
// matrix tags) on which OpenCV 4.6's YAML parser never returned. Our reader
// refuses it at once, at the broken '---' line; fixed up line by line, each
// later fault is refused too, naming its line and key.
TEST(StereoCalibrationReader, FuzzHangInputIsRefusedAtOnce) {
  const std::string seed =
      std::string(WS_SOURCE_DIR) + "/fuzz/corpus/fuzz_stereo_calib/regress_parser_hang_ascii.yml";
  try {
    (void)live::ReadStereoCalibration(seed);
    ADD_FAILURE() << "accepted";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(seed + ": line 2: expected '---'"), std::string::npos) << e.what();
  }
  TempDir dir("stereo_calib_hang");
  std::string text = testing::ReadFile(seed);
  ASSERT_EQ(text.size(), 583u);
  auto fix = [&](const std::string& from, const std::string& to) {
    const size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
  };
  fix("---ows: 8\n", "---\nK1: !!opencv-matrix\n   rows: 8\n");
  ExpectRefused(dir, text, {"line 9", "key 'image_width'", "'00020000022264035#8888888888888888888888...'",
                            "not a number or a single word"});
  fix("image_width: 00020000022264035#88888888888888888888888888888888-82, 0.0, 0.0, 0.0 ]", "image_width: 640");
  ExpectRefused(dir, text, {"line 20", "key 'R'", "unsupported type tag '!!opencv-marix'"});
  fix("!!opencv-marix", "!!opencv-matrix");
  fix("!!opencv-trix", "!!opencv-matrix");
  ExpectRefused(dir, text, {"line 7", "key 'K1'", "data has 9 numbers, rows x cols = 8 x 3 = 24"});
}

}  // namespace
}  // namespace wheelsight
