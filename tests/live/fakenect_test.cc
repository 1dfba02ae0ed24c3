// `wheelsight live --source kinect` through Debian's fakenect (the real
// libfreenect API, a recording instead of the USB device): (a) a simulated
// Kinect sequence written as a fakenect recording gives exactly the
// detections of the offline pipeline on that sequence, and its --record
// replays bit-identically; (b) the real recordings in shared/realdata flow,
// the NYU basement floor is found at a plausible height, and its ground mask
// covers the hand-labelled floor and not the wardrobe, bins or walls.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "core/sequence.h"
#include "detect/detections_io.h"
#include "detect/pipeline.h"
#include "tests/detect/preset_for.h"
#include "tests/live/test_util.h"

namespace wheelsight {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::RunUnderFakenect;
using testing::RunWheelsight;
using testing::TempDir;

using testing::Q;
class LiveFakenectSim : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("live_fakenect_sim");
    const CliResult sim = RunWheelsight("-q simulate --trajectory " + Q(std::string(WS_SOURCE_DIR) +
                                        "/scenes/suite/dropoff_40cm.traj.json") +
                                        " --sensor kinect_v1 --frames 5 --out " + Q(*dir_ / "seq"));
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
    testing::WriteFakenectRecording(*dir_ / "seq", *dir_ / "fakenect");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  void SetUp() override {
    if (!testing::HaveFakenect()) GTEST_SKIP() << "Debian's fakenect (package libfreenect-bin) is not installed";
  }
  static TempDir* dir_;
};
TempDir* LiveFakenectSim::dir_ = nullptr;

// The offline reference: the pipeline over the sequence's frames, exactly
// what `wheelsight detect` and `run` do (jobs::DetectSequence).
std::vector<detect::Detections> Offline(const std::string& sequence_dir, const std::string& sensor) {
  const core::SequenceReader reader(sequence_dir);
  detect::Pipeline pipeline(detect::PresetFor(sensor));
  std::vector<detect::Detections> out;
  for (int i = 0; i < reader.size(); ++i) out.push_back(pipeline.Process(reader.ReadFrame(i)));
  return out;
}

void ExpectSameDetections(const std::vector<detect::Detections>& offline, const detect::DetectionsReader& live) {
  ASSERT_EQ(live.size(), static_cast<int>(offline.size()));
  for (int i = 0; i < live.size(); ++i) {
    SCOPED_TRACE("frame " + std::to_string(i));
    const detect::Detections& l = live.frame(i);
    const detect::Detections& o = offline[i];
    EXPECT_NEAR(l.timestamp_s, o.timestamp_s, 1e-6);
    ASSERT_EQ(l.ground_plane.has_value(), o.ground_plane.has_value());
    if (o.ground_plane) {
      // frames.jsonl carries the numbers as JSON doubles: equal to the last bit.
      EXPECT_EQ(l.ground_plane->camera_height_m, o.ground_plane->camera_height_m);
      EXPECT_EQ(l.ground_plane->pitch_deg, o.ground_plane->pitch_deg);
      EXPECT_EQ(l.ground_plane->roll_deg, o.ground_plane->roll_deg);
      EXPECT_EQ(l.ground_plane->inliers, o.ground_plane->inliers);
      EXPECT_EQ((l.ground_plane->normal_in_cam - o.ground_plane->normal_in_cam).norm(), 0.0);
    }
    const cv::Mat mask = live.LoadGroundMask(i);
    ASSERT_EQ(mask.empty(), o.ground_mask.empty());
    if (!mask.empty()) {
      EXPECT_EQ(cv::countNonZero(mask != o.ground_mask), 0);
      EXPECT_GT(cv::countNonZero(mask), 10000);  // the corridor floor is there
    }
    EXPECT_EQ(l.obstacles.size(), o.obstacles.size());
    EXPECT_EQ(l.drop_offs.size(), o.drop_offs.size());
  }
}

TEST_F(LiveFakenectSim, LiveDetectionsEqualOfflineAndRecordingReplaysIdentically) {
  const CliResult live = RunUnderFakenect(
      *dir_ / "fakenect", "live --source kinect --no-window --lossless --pipeline-sensor kinect_v1 --out " +
                              Q(*dir_ / "live") + " --record " + Q(*dir_ / "rec"));
  ASSERT_EQ(live.exit_code, 0) << live.out << live.err;
  EXPECT_NE(live.out.find("5 captured, 5 processed, 0 dropped"), std::string::npos) << live.out;
  EXPECT_NE(live.out.find("end of stream: end of the fakenect recording"), std::string::npos) << live.out;

  const auto offline = Offline(*dir_ / "seq", "kinect_v1");
  const detect::DetectionsReader live_detections(*dir_ / "live");
  ExpectSameDetections(offline, live_detections);
  EXPECT_EQ(live_detections.summary().at("live").at("dropped"), 0);

  // The recording holds what the driver delivered: the simulator's raw
  // disparity, its colour, the depth from the Kinect model's conversion
  // (equal to the simulator's stored depth) and the accelerometer's gravity.
  const core::SequenceReader sim(*dir_ / "seq");
  const core::SequenceReader rec(*dir_ / "rec");
  ASSERT_EQ(rec.size(), sim.size());
  EXPECT_EQ(rec.manifest().sensor, "live:kinect");
  for (int i = 0; i < rec.size(); ++i) {
    const core::Frame a = sim.ReadFrame(i), b = rec.ReadFrame(i);
    EXPECT_EQ(cv::countNonZero(a.raw_disparity != b.raw_disparity), 0);
    EXPECT_EQ(cv::countNonZero(a.depth_m != b.depth_m), 0);
    EXPECT_EQ(cv::norm(a.color_bgr, b.color_bgr, cv::NORM_INF), 0.0);
    ASSERT_TRUE(b.gravity_in_cam.has_value());
    EXPECT_LT(std::acos(std::min(1.0, a.gravity_in_cam->dot(b.gravity_in_cam->normalized()))), 0.002);  // counts
  }
  // Replaying the recording through the live path reproduces the live run.
  const CliResult replay = RunWheelsight("live --source sequence:" + Q(*dir_ / "rec") +
                                         " --no-window --fast --pipeline-sensor kinect_v1 --out " + Q(*dir_ / "replay"));
  ASSERT_EQ(replay.exit_code, 0) << replay.err;
  ExpectSameDetections(offline, detect::DetectionsReader(*dir_ / "replay"));
}

TEST_F(LiveFakenectSim, EmptyRecordingIsAFault) {
  const std::string empty = *dir_ / "empty";
  fs::create_directories(empty);
  std::ofstream(fs::path(empty) / "INDEX.txt").flush();
  const CliResult r = RunUnderFakenect(empty, "live --source kinect --no-window --out " + Q(*dir_ / "empty_out"));
  EXPECT_EQ(r.exit_code, 4) << r.out << r.err;
  EXPECT_NE(r.err.find("is empty (no depth frame in INDEX.txt)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(*dir_ / "empty_out/detections.json"));  // nothing claims a run happened
}

TEST_F(LiveFakenectSim, MissingIndexIsAFault) {
  const CliResult r = RunUnderFakenect(*dir_ / "nowhere", "live --source kinect --no-window --out " + Q(*dir_ / "x"));
  EXPECT_EQ(r.exit_code, 4) << r.err;
  EXPECT_NE(r.err.find("INDEX.txt not found"), std::string::npos) << r.err;
}

TEST_F(LiveFakenectSim, WrongFrameSizeIsNamed) {
  const std::string bad = *dir_ / "small";
  fs::create_directories(bad);
  core::WriteFakenectPgm((fs::path(bad) / "d-1000000000.000000-0.pgm").string(), cv::Mat(240, 320, CV_16U, cv::Scalar(800)));
  std::ofstream(fs::path(bad) / "INDEX.txt") << "d-1000000000.000000-0.pgm\n";
  const CliResult r = RunUnderFakenect(bad, "live --source kinect --no-window --out " + Q(*dir_ / "small_out"));
  EXPECT_EQ(r.exit_code, 4) << r.err;
  EXPECT_NE(r.err.find("is 320x240, expected 640x480"), std::string::npos) << r.err;
}

TEST(LiveFreenect, NoDeviceWithoutFakenectIsAClearFault) {
  // The real libfreenect with no Kinect on the bus (the test machines have none).
  TempDir dir("live_nodevice");
  const CliResult r = testing::RunWith("env -u FAKENECT_PATH", "live --source kinect --no-window --out " + Q(dir / "out"));
  if (r.exit_code == 0) GTEST_SKIP() << "a real Kinect is attached";
  EXPECT_EQ(r.exit_code, 4) << r.out << r.err;
  EXPECT_EQ(r.err.rfind("error: kinect: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;  // one line
}

// ---- (b) the real recordings ------------------------------------------------

std::string RealData(const std::string& name) { return std::string(WS_REALDATA_DIR) + "/" + name; }

// Hand labels on the depth (IR) grid of the NYU frame, drawn on the live
// overlay (the colour image resampled onto that grid; 640x480, x right, y
// down). Visible floor with depth (libfreenect's last 8 columns and the
// projector shadow band near x > 600 have none), and things that are not floor.
const std::vector<cv::Point> kNyuNearFloor = {{60, 400},  {190, 370}, {315, 375}, {315, 432}, {410, 428},
                                              {460, 380}, {595, 380}, {595, 470}, {60, 470}};
const std::vector<cv::Point> kNyuFarRoomFloor = {{470, 265}, {595, 265}, {595, 330}, {470, 330}};  // through the doorway
const std::vector<std::pair<const char*, std::vector<cv::Point>>> kNyuNotFloor = {
    {"wardrobe", {{175, 70}, {310, 70}, {310, 330}, {175, 330}}},
    {"storage bins", {{45, 180}, {125, 180}, {125, 330}, {45, 330}}},
    {"cardboard box", {{335, 340}, {400, 340}, {400, 395}, {335, 395}}},
    {"door frame and wall", {{380, 40}, {455, 40}, {455, 240}, {380, 240}}},
    {"far room wall", {{475, 40}, {600, 40}, {600, 150}, {475, 150}}},
    {"table and chairs", {{470, 165}, {600, 165}, {600, 225}, {470, 225}}},
};

double Fraction(const cv::Mat& mask, const std::vector<cv::Point>& polygon) {
  cv::Mat region(mask.size(), CV_8U, cv::Scalar(0));
  cv::fillPoly(region, std::vector<std::vector<cv::Point>>{polygon}, cv::Scalar(255));
  return static_cast<double>(cv::countNonZero(region & mask)) / std::max(1, cv::countNonZero(region));
}

TEST(LiveFakenectRealData, NyuBasementFloorFound) {
  if (!testing::HaveFakenect()) GTEST_SKIP() << "Debian's fakenect (package libfreenect-bin) is not installed";
  const std::string nyu = RealData("nyu_basement_kinect");
  if (!fs::exists(nyu + "/INDEX.txt")) GTEST_SKIP() << "real data not found at " << nyu << " (../shared/realdata)";
  TempDir dir("live_nyu");
  const CliResult r = RunUnderFakenect(nyu, "live --source kinect --no-window --out " + Q(dir / "out") +
                                                " --overlay-dir " + Q(dir / "overlay") + " --record " + Q(dir / "rec"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("1 captured, 1 processed, 0 dropped"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("end of stream"), std::string::npos) << r.out;
  const detect::DetectionsReader d(dir / "out");
  ASSERT_EQ(d.size(), 1);
  ASSERT_TRUE(d.frame(0).ground_plane.has_value());
  const detect::GroundPlane& g = *d.frame(0).ground_plane;
  // NYU Depth V2 was filmed with a hand-held Kinect (Silberman et al. 2012):
  // chest height, 1.2-1.6 m (1.46 m with the Kinect model's calibration).
  EXPECT_GT(g.camera_height_m, 1.2);
  EXPECT_LT(g.camera_height_m, 1.6);
  EXPECT_LT(g.pitch_deg, 0.0);   // looking down at the floor
  EXPECT_LT(std::abs(g.roll_deg), 10.0);
  const cv::Mat mask = d.LoadGroundMask(0);
  ASSERT_FALSE(mask.empty());
  EXPECT_GT(Fraction(mask, kNyuNearFloor), 0.9);
  EXPECT_GT(Fraction(mask, kNyuFarRoomFloor), 0.6);
  for (const auto& [name, polygon] : kNyuNotFloor) EXPECT_LT(Fraction(mask, polygon), 0.02) << name;
  // The overlay the window shows, written headless.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "overlay"), fs::directory_iterator()), 1);
  if (const char* keep = std::getenv("WS_LIVE_KEEP_OVERLAY"); keep && *keep) {
    fs::copy_file(fs::directory_iterator(dir / "overlay")->path(), keep, fs::copy_options::overwrite_existing);
  }
  // The recording is a complete sequence with the raw 11-bit data.
  const core::SequenceReader rec(dir / "rec");
  ASSERT_EQ(rec.size(), 1);
  const core::Frame f = rec.ReadFrame(0);
  EXPECT_EQ(f.raw_disparity.type(), CV_16UC1);
  EXPECT_EQ(f.raw_disparity.at<uint16_t>(240, 636), 2047);  // libfreenect's invalid right band
}

TEST(LiveFakenectRealData, KinectPlanesFlowToTheEnd) {
  if (!testing::HaveFakenect()) GTEST_SKIP() << "Debian's fakenect (package libfreenect-bin) is not installed";
  const std::string planes = RealData("kinect_planes");
  if (!fs::exists(planes + "/INDEX.txt")) GTEST_SKIP() << "real data not found at " << planes;
  TempDir dir("live_planes");
  // fakenect replays at the recording's pace (frames ~1.7 s apart).
  const CliResult r = RunUnderFakenect(planes, "live --source kinect --no-window --out " + Q(dir / "out"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("6 captured, 6 processed, 0 dropped"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("end of stream"), std::string::npos) << r.out;
  const detect::DetectionsReader d(dir / "out");
  ASSERT_EQ(d.size(), 6);
  // Frame times: the device timestamps of INDEX.txt (60 MHz) from the first.
  std::ifstream index(planes + "/INDEX.txt");
  std::vector<double> ticks;
  for (std::string line; std::getline(index, line);) {
    if (line.rfind("d-", 0) == 0) ticks.push_back(std::stod(line.substr(line.find('-', 2) + 1)));
  }
  ASSERT_EQ(ticks.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(d.frame(i).timestamp_s, (ticks[i] - ticks[0]) / 60.0e6, 1e-6);
}

TEST(LiveFakenectRealData, SigtermMidStreamFinishesEverything) {
  if (!testing::HaveFakenect()) GTEST_SKIP() << "Debian's fakenect (package libfreenect-bin) is not installed";
  const std::string planes = RealData("kinect_planes");
  if (!fs::exists(planes + "/INDEX.txt")) GTEST_SKIP() << "real data not found at " << planes;
  TempDir dir("live_sigterm");
  // `timeout` sends SIGTERM after 4 s, mid-recording (it lasts ~9 s); the
  // environment /usr/bin/fakenect sets, without its bash in between.
  const CliResult r = testing::RunWith("env FAKENECT_PATH=" + Q(planes) + " LD_LIBRARY_PATH=" +
                                           fs::path(testing::kFakenectLibrary).parent_path().string() +
                                           " timeout --preserve-status -s TERM 4",
                                       "live --source kinect --no-window --out " + Q(dir / "out") + " --record " +
                                           Q(dir / "rec"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("stopped (signal)"), std::string::npos) << r.out;
  const detect::DetectionsReader d(dir / "out");
  const core::SequenceReader rec(dir / "rec");
  EXPECT_GE(d.size(), 1);
  EXPECT_LT(d.size(), 6);
  EXPECT_EQ(rec.size(), d.size());
}

}  // namespace
}  // namespace wheelsight
