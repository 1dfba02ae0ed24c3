// The other live sources through the binary: sequence replay faults (a frame
// missing mid-stream: clear message, exit code, everything so far finished),
// OpenNI2 without a device or file, and the stereo source on a side-by-side
// video of a simulated Bumblebee2 pair with its OpenCV calibration file.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/check.h"
#include "core/sequence.h"
#include "detect/detections_io.h"
#include "live/stereo.h"
#include "tests/live/test_util.h"

namespace wheelsight {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::RunWheelsight;
using testing::TempDir;

using testing::Q;
std::string Simulate(const TempDir& dir, const std::string& sensor, int frames, const std::string& name) {
  const std::string out = dir / name;
  const CliResult sim = RunWheelsight("-q simulate --trajectory " +
                                      Q(std::string(WS_SOURCE_DIR) + "/scenes/suite/dropoff_40cm.traj.json") +
                                      " --sensor " + sensor + " --frames " + std::to_string(frames) + " --out " + Q(out));
  EXPECT_EQ(sim.exit_code, 0) << sim.err;
  return out;
}

TEST(LiveSequence, FrameMissingMidStreamIsAFaultAndWhatCameBeforeIsFinished) {
  TempDir dir("live_seq_fault");
  const std::string seq = Simulate(dir, "ideal", 4, "seq");
  // Frame 2's depth image disappears (a recording cut short on disk).
  const core::SequenceReader reader(seq);
  const std::string victim = seq + "/depth/" + core::FormatTimestamp(reader.Timestamp(2)) + ".png";
  ASSERT_TRUE(fs::remove(victim));
  const CliResult r = RunWheelsight("live --source sequence:" + Q(seq) + " --no-window --fast --out " +
                                    Q(dir / "out") + " --record " + Q(dir / "rec"));
  EXPECT_EQ(r.exit_code, 4) << r.out << r.err;
  EXPECT_NE(r.err.find("sequence: frame 2: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(core::FormatTimestamp(reader.Timestamp(2)) + ".png"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // Both folders are finished with the two frames before the fault.
  const detect::DetectionsReader d(dir / "out");
  EXPECT_EQ(d.size(), 2);
  EXPECT_EQ(d.summary().at("live").at("end"), "fault");
  const core::SequenceReader rec(dir / "rec");
  EXPECT_EQ(rec.size(), 2);
  EXPECT_EQ(rec.manifest().frame_count, 2);
}

TEST(LiveSequence, EmptyOrMissingFolderIsAFault) {
  TempDir dir("live_seq_empty");
  const CliResult missing = RunWheelsight("live --source sequence:" + Q(dir / "nothing") + " --no-window --out " +
                                          Q(dir / "out"));
  EXPECT_EQ(missing.exit_code, 4) << missing.err;
  EXPECT_NE(missing.err.find("is not a folder"), std::string::npos) << missing.err;
  fs::create_directories(dir / "tum");
  std::ofstream(dir / "tum/depth.txt") << "# depth maps\n";
  std::ofstream(dir / "tum/rgb.txt") << "# rgb\n";
  const CliResult empty = RunWheelsight("live --source sequence:" + Q(dir / "tum") + " --no-window --out " +
                                        Q(dir / "out"));
  EXPECT_EQ(empty.exit_code, 4) << empty.err;
  EXPECT_NE(empty.err.find("error: sequence: "), std::string::npos) << empty.err;
}

TEST(LiveSequence, BadSourceSpellingIsAUsageError) {
  TempDir dir("live_bad_source");
  const CliResult r = RunWheelsight("live --source webcam --no-window --out " + Q(dir / "out"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("unknown source 'webcam'"), std::string::npos) << r.err;
}

TEST(LiveOpenNi2, NoDeviceAndMissingFileAreClearFaults) {
  TempDir dir("live_openni2");
  const CliResult device = RunWheelsight("live --source openni2 --no-window --out " + Q(dir / "out"));
  if (device.exit_code == 0) GTEST_SKIP() << "an OpenNI2 device is attached";
  EXPECT_EQ(device.exit_code, 4) << device.out << device.err;
  EXPECT_NE(device.err.find("error: openni2: no device found"), std::string::npos) << device.err;
  const CliResult file = RunWheelsight("live --source openni2:" + Q(dir / "none.oni") + " --no-window --out " +
                                       Q(dir / "out"));
  EXPECT_EQ(file.exit_code, 4) << file.err;
  EXPECT_NE(file.err.find("recording " + (dir / "none.oni") + " not found"), std::string::npos) << file.err;
  EXPECT_FALSE(fs::exists(dir / "out/detections.json"));
}

// ---- stereo -------------------------------------------------------------------

void WriteCalibration(const std::string& path, const core::PinholeCamera& c, double baseline_m,
                      const std::string& extra_key = "", const std::string& drop_key = "") {
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  const cv::Mat k = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  const cv::Mat d = cv::Mat::zeros(1, 5, CV_64F);
  const cv::Mat t = (cv::Mat_<double>(3, 1) << -baseline_m, 0, 0);
  auto put = [&](const std::string& key, const cv::Mat& m) { if (key != drop_key) fs << key << m; };
  put("K1", k);
  put("D1", d);
  put("K2", k);
  put("D2", d);
  put("R", cv::Mat::eye(3, 3, CV_64F));
  put("T", t);
  if (drop_key != "image_width") fs << "image_width" << c.width;
  fs << "image_height" << c.height;
  if (!extra_key.empty()) fs << extra_key << 1;
}

TEST(LiveStereo, CalibrationFileIsStrict) {
  TempDir dir("live_stereo_calib");
  const core::PinholeCamera camera{640, 480, 500, 500, 319.5, 239.5};
  WriteCalibration(dir / "ok.yml", camera, 0.12);
  const live::StereoCalibration ok = live::ReadStereoCalibration(dir / "ok.yml");
  EXPECT_EQ(ok.image_size, cv::Size(640, 480));
  const live::StereoRectification rect = live::ComputeRectification(ok);
  EXPECT_NEAR(rect.baseline_m, 0.12, 1e-12);
  EXPECT_NEAR(rect.rectified.fx, 500, 1e-6);  // identity rectification of an already rectified pair

  WriteCalibration(dir / "unknown.yml", camera, 0.12, "baseline");
  const CliResult unknown = RunWheelsight("live --source stereo:" + Q(dir / "unknown.yml") + " --no-window --out " +
                                          Q(dir / "out"));
  EXPECT_EQ(unknown.exit_code, 2) << unknown.err;
  EXPECT_NE(unknown.err.find("unknown key 'baseline'"), std::string::npos) << unknown.err;
  for (const std::string key : {"T", "D2", "image_width"}) {
    WriteCalibration(dir / "missing.yml", camera, 0.12, "", key);
    EXPECT_THROW(
        try { live::ReadStereoCalibration(dir / "missing.yml"); } catch (const core::InputError& e) {
          EXPECT_NE(std::string(e.what()).find("missing key '" + key + "'"), std::string::npos) << e.what();
          throw;
        },
        core::InputError);
  }
  WriteCalibration(dir / "mm.yml", camera, 120.0);  // baseline in millimetres
  EXPECT_THROW(live::ReadStereoCalibration(dir / "mm.yml"), core::InputError);
}

TEST(LiveStereo, SideBySideVideoOfASimulatedPairFindsTheFloor) {
  TempDir dir("live_stereo_sbs");
  const std::string seq = Simulate(dir, "bumblebee2", 4, "seq");
  const core::SequenceReader reader(seq);
  const core::Frame first = reader.ReadFrame(0);
  ASSERT_FALSE(first.left.empty());
  ASSERT_FALSE(first.right.empty());
  WriteCalibration(dir / "calib.yml", first.depth_camera, first.baseline_m);
  // The pair as one side-by-side camera would deliver it (MJPEG, lossy).
  const std::string video = dir / "pair.avi";
  cv::VideoWriter writer(video, cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0,
                         cv::Size(2 * first.left.cols, first.left.rows));
  ASSERT_TRUE(writer.isOpened());
  for (int i = 0; i < reader.size(); ++i) {
    const core::Frame f = reader.ReadFrame(i);
    cv::Mat both, bgr;
    cv::hconcat(f.left, f.right, both);
    cv::cvtColor(both, bgr, cv::COLOR_GRAY2BGR);
    writer.write(bgr);
  }
  writer.release();
  const CliResult r = RunWheelsight("live --source stereo:" + Q(dir / "calib.yml") + " --side-by-side " + Q(video) +
                                    " --no-window --lossless --out " + Q(dir / "out") + " --record " + Q(dir / "rec"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("4 captured, 4 processed, 0 dropped"), std::string::npos) << r.out;
  const detect::DetectionsReader d(dir / "out");
  ASSERT_EQ(d.size(), 4);
  const core::Rigid3d world_from_cam = *reader.GroundTruthPose(0);
  const double true_height = world_from_cam.translation().y();
  for (int i = 0; i < d.size(); ++i) {
    ASSERT_TRUE(d.frame(i).ground_plane.has_value()) << i;
    EXPECT_NEAR(d.frame(i).ground_plane->camera_height_m, true_height, 0.05) << i;
  }
  const core::SequenceReader rec(dir / "rec");
  ASSERT_EQ(rec.size(), 4);
  EXPECT_FALSE(rec.ReadFrame(0).left.empty());
  // A frame of the wrong size for the calibration: a named fault.
  WriteCalibration(dir / "small.yml", core::PinholeCamera{320, 240, 250, 250, 159.5, 119.5}, first.baseline_m);
  const CliResult wrong = RunWheelsight("live --source stereo:" + Q(dir / "small.yml") + " --side-by-side " + Q(video) +
                                        " --no-window --out " + Q(dir / "out2"));
  EXPECT_EQ(wrong.exit_code, 4) << wrong.err;
  EXPECT_NE(wrong.err.find("the calibration needs 640x240"), std::string::npos) << wrong.err;
}

}  // namespace
}  // namespace wheelsight
