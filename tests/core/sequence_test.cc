#include "core/sequence.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "core/check.h"

namespace wheelsight::core {
namespace {
namespace fs = std::filesystem;

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class Sequence : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ws_sequence_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  static SequenceManifest Manifest() {
    SequenceManifest m;
    m.program_version = "test";
    m.sensor = "kinect_v1";
    PinholeCamera camera;
    camera.width = 8;
    camera.height = 6;
    camera.cx = 3.5;
    camera.cy = 2.5;
    Rigid3d rgb_pose = Rigid3d::Identity();
    rgb_pose.translation() = Eigen::Vector3d(0.025, 0, 0);
    m.streams = {{"depth", camera, Rigid3d::Identity()}, {"rgb", camera, rgb_pose}, {"raw", camera, Rigid3d::Identity()},
                 {"ir", camera, Rigid3d::Identity()}, {"depth_registered", camera, rgb_pose}};
    m.seed = 42;
    m.sensor_parameters = {{"window", 9}};
    return m;
  }

  static Frame MakeFrame(int i, std::mt19937* rng) {
    Frame f;
    f.timestamp_s = i / 30.0;
    f.depth_m = cv::Mat(6, 8, CV_32F);
    f.registered_depth_m = cv::Mat(6, 8, CV_32F, cv::Scalar(0));
    f.raw_disparity = cv::Mat(6, 8, CV_16U);
    f.ir = cv::Mat(6, 8, CV_8U);
    f.color_bgr = cv::Mat(6, 8, CV_8UC3);
    std::uniform_int_distribution<int> units(0, 40000), raw(0, 2047), byte(0, 255);
    for (int v = 0; v < 6; ++v)
      for (int u = 0; u < 8; ++u) {
        f.depth_m.at<float>(v, u) = units(*rng) / 5000.0f;
        f.raw_disparity.at<uint16_t>(v, u) = static_cast<uint16_t>(raw(*rng));
        f.ir.at<uint8_t>(v, u) = static_cast<uint8_t>(byte(*rng));
        f.color_bgr.at<cv::Vec3b>(v, u) = cv::Vec3b(byte(*rng), byte(*rng), byte(*rng));
      }
    f.gravity_in_cam = Eigen::Vector3d(0, 0.94, -0.34).normalized();
    return f;
  }
  fs::path dir_;
};

TEST_F(Sequence, RoundTripIsByteExact) {
  std::mt19937 rng(3);
  const fs::path a = dir_ / "a", b = dir_ / "b";
  {
    SequenceWriter writer(a.string(), Manifest());
    for (int i = 0; i < 4; ++i) {
      writer.WriteFrame(MakeFrame(i, &rng));
      Rigid3d pose = Rigid3d::Identity();
      pose.translation() = Eigen::Vector3d(0, 0.9, -0.1 * i);
      writer.WriteGroundTruthPose(i / 30.0, pose);
    }
    writer.Finish();
  }
  const SequenceReader reader(a.string());
  ASSERT_EQ(reader.size(), 4);
  EXPECT_EQ(reader.manifest().sensor, "kinect_v1");
  EXPECT_EQ(reader.manifest().seed, 42u);
  ASSERT_TRUE(reader.GroundTruthPose(2).has_value());
  EXPECT_NEAR(reader.GroundTruthPose(2)->translation().z(), -0.2, 1e-9);
  {
    SequenceWriter writer(b.string(), reader.manifest());
    for (int i = 0; i < reader.size(); ++i) {
      const Frame frame = reader.ReadFrame(i);
      EXPECT_NEAR(frame.depth_from_color.translation().x(), 0.025, 1e-12);
      ASSERT_TRUE(frame.gravity_in_cam.has_value());
      writer.WriteFrame(frame);
      writer.WriteGroundTruthPose(frame.timestamp_s, *reader.GroundTruthPose(i));
    }
    writer.Finish();
  }
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(a)) {
    if (!entry.is_regular_file()) continue;
    const fs::path relative = fs::relative(entry.path(), a);
    ASSERT_TRUE(fs::exists(b / relative)) << relative;
    EXPECT_EQ(ReadAll(entry.path()), ReadAll(b / relative)) << relative << " differs";
    ++files;
  }
  EXPECT_GE(files, 4 * 5 + 5);
}

TEST_F(Sequence, NoManifestUntilFinishAndStaleManifestRemoved) {
  std::mt19937 rng(1);
  const fs::path seq = dir_ / "s";
  {
    SequenceWriter writer(seq.string(), Manifest());
    writer.WriteFrame(MakeFrame(0, &rng));
    writer.Finish();
  }
  ASSERT_TRUE(fs::exists(seq / "sequence.json"));
  // A second run over the same folder that is interrupted before Finish().
  {
    SequenceWriter writer(seq.string(), Manifest());
    EXPECT_FALSE(fs::exists(seq / "sequence.json")) << "a rewrite must first withdraw the old claim";
    writer.WriteFrame(MakeFrame(0, &rng));
    writer.WriteFrame(MakeFrame(1, &rng));
    // destroyed without Finish(): as if the process died
  }
  EXPECT_FALSE(fs::exists(seq / "sequence.json"));
  EXPECT_THROW(SequenceReader{seq.string()}, InputError);  // depth.txt absent too: not a readable sequence
}

TEST_F(Sequence, RefusesToOverwriteAFolderThatIsNotASequence) {
  fs::create_directories(dir_ / "precious");
  std::ofstream(dir_ / "precious" / "thesis.txt") << "do not delete";
  EXPECT_THROW(SequenceWriter((dir_ / "precious").string(), Manifest()), InputError);
  EXPECT_TRUE(fs::exists(dir_ / "precious" / "thesis.txt"));
}

TEST_F(Sequence, MissingAndWrongSizeFramesAreNamed) {
  std::mt19937 rng(2);
  const fs::path seq = dir_ / "s";
  {
    SequenceWriter writer(seq.string(), Manifest());
    writer.WriteFrame(MakeFrame(0, &rng));
    writer.WriteFrame(MakeFrame(1, &rng));
    writer.Finish();
  }
  const std::string ts = FormatTimestamp(1 / 30.0);
  fs::remove(seq / "depth" / (ts + ".png"));
  cv::imwrite((seq / "raw" / (FormatTimestamp(0.0) + ".png")).string(), cv::Mat(3, 3, CV_16U, cv::Scalar(0)));
  const SequenceReader reader(seq.string());
  try {
    reader.ReadFrame(1);
    FAIL() << "missing frame accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(ts + ".png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
  try {
    reader.ReadFrame(0);
    FAIL() << "wrong-size frame accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("wrong size"), std::string::npos) << e.what();
  }
}

TEST_F(Sequence, CorruptManifestIsRefusedWithItsName) {
  fs::create_directories(dir_ / "s");
  std::ofstream(dir_ / "s" / "sequence.json") << "{ \"format\": ";
  try {
    SequenceReader reader((dir_ / "s").string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sequence.json"), std::string::npos);
  }
  std::ofstream(dir_ / "s" / "sequence.json") << R"({"format": "wheelsight-sequence/1", "sensor": "x", "frame_count": 3, "streams": {}, "timestamps": ["0.000000"]})";
  EXPECT_THROW(SequenceReader((dir_ / "s").string()), InputError);  // frame_count disagrees
}

TEST_F(Sequence, ReadsAPlainTumFolder) {
  const fs::path tum = dir_ / "tum";
  fs::create_directories(tum / "rgb");
  fs::create_directories(tum / "depth");
  cv::imwrite((tum / "rgb" / "1.000.png").string(), cv::Mat(480, 640, CV_8UC3, cv::Scalar(10, 20, 30)));
  cv::imwrite((tum / "depth" / "1.010.png").string(), cv::Mat(480, 640, CV_16U, cv::Scalar(10000)));
  std::ofstream(tum / "rgb.txt") << "# color images\n1.000 rgb/1.000.png\n";
  std::ofstream(tum / "depth.txt") << "# depth maps\n1.010 depth/1.010.png\n";
  const SequenceReader reader(tum.string());
  ASSERT_TRUE(reader.IsTum());
  ASSERT_EQ(reader.size(), 1);
  const Frame frame = reader.ReadFrame(0);
  EXPECT_FLOAT_EQ(frame.depth_m.at<float>(100, 100), 2.0f);
  EXPECT_EQ(frame.color_bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(10, 20, 30));
  EXPECT_DOUBLE_EQ(frame.depth_camera.fx, 525.0);
  // Paths that leave the folder are refused.
  std::ofstream(tum / "depth.txt") << "1.0 ../../etc/passwd\n";
  EXPECT_THROW(SequenceReader{tum.string()}, InputError);
}

}  // namespace
}  // namespace wheelsight::core
