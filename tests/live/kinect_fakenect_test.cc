// Fakenect export through the real library: a simulated Kinect sequence is
// exported, replayed by Debian's `fakenect` into a small program linked to
// libfreenect (async API), and the depth frames it receives must equal raw/.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/image_io.h"
#include "core/sequence.h"
#include "live/kinect_fakenect.h"
#include "sensors/kinect_v1.h"
#include "sim/raycaster.h"
#include "tests/sim/test_scenes.h"

namespace wheelsight::live {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("wheelsight-kinect-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::vector<std::string> ReadLines(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// Three frames of a wall with a box through the physical model.
fs::path WriteKinectSequence(const fs::path& dir) {
  scenes::Scene scene;
  scenes::Material white;
  white.ir_albedo = 0.8f;
  scene.materials.push_back(white);
  sim::testing::AddPlane(&scene, Eigen::Vector3f(0, 0, -3.0f), Eigen::Vector3f(0, 0, 1), 20.0f, scenes::SemanticClass::kWall, 1, 0);
  sim::testing::AddBox(&scene, Eigen::Vector3f(-0.3f, -0.3f, -2.0f), Eigen::Vector3f(0.3f, 0.3f, -1.6f),
                       scenes::SemanticClass::kObstacle, 2, 0);
  const sim::RayCaster caster(scene);
  const sensors::KinectV1Sensor sensor{sensors::KinectOptions{}};
  core::SequenceManifest manifest;
  manifest.sensor = sensor.Name();
  manifest.sensor_parameters = sensor.Parameters();
  manifest.streams = sensor.Streams();
  core::SequenceWriter writer(dir.string(), manifest);
  for (int i = 0; i < 3; ++i) {
    sensors::CaptureContext context;
    context.caster = &caster;
    context.world_from_rig = sim::testing::CameraPose(Eigen::Vector3d(0.05 * i, 0, 0), 2.0 * i);
    context.frame_index = i;
    context.timestamp_s = i / 30.0;
    context.seed = 4;
    writer.WriteFrame(sensor.Capture(context));
  }
  writer.Finish();
  return dir;
}

TEST(KinectFakenect, ExportWritesTheRecordingFormat) {
  const fs::path seq = WriteKinectSequence(TempDir("seq"));
  const fs::path out = TempDir("fakenect");
  const FakenectExportResult r = ExportFakenect(seq.string(), out.string());
  EXPECT_EQ(r.depth_frames, 3);
  EXPECT_EQ(r.rgb_frames, 3);
  EXPECT_EQ(r.accel_records, 3);
  const std::vector<std::string> index = ReadLines(out / "INDEX.txt");
  ASSERT_EQ(index.size(), 9u);
  EXPECT_EQ(index[0].substr(0, 2), "a-");
  EXPECT_EQ(index[1].substr(0, 2), "d-");
  EXPECT_EQ(index[2].substr(0, 2), "r-");
  const core::SequenceReader reader(seq.string());
  for (int i = 0; i < 3; ++i) {
    const std::string depth = (out / index[3 * i + 1]).string();
    std::ifstream in(depth, std::ios::binary);
    std::string header;
    std::getline(in, header);
    EXPECT_EQ(header, "P5 640 480 65535");
    EXPECT_EQ(fs::file_size(depth), header.size() + 1 + 640 * 480 * 2);
    const cv::Mat back = core::ReadFakenectPgm(depth);
    EXPECT_EQ(cv::countNonZero(back != reader.ReadFrame(i).raw_disparity), 0);
    EXPECT_EQ(fs::file_size(out / index[3 * i]), 12u);  // freenect_raw_tilt_state
    std::ifstream accel(out / index[3 * i], std::ios::binary);
    int16_t xyz[3];
    accel.read(reinterpret_cast<char*>(xyz), sizeof xyz);
    EXPECT_EQ(xyz[1], 819);  // level camera: +1 g along +y
    EXPECT_EQ(xyz[0], 0);
  }
  // A sequence without raw/ is refused, naming it.
  EXPECT_THROW(ExportFakenect((out / "nothing").string(), (out / "x").string()), core::InputError);
  fs::remove_all(seq);
  fs::remove_all(out);
}

TEST(KinectFakenect, DebianFakenectReplaysExactlyTheRawFrames) {
  if (std::system("command -v fakenect >/dev/null 2>&1 && command -v cc >/dev/null 2>&1") != 0 ||
      !fs::exists("/usr/include/libfreenect.h")) {
    GTEST_SKIP() << "fakenect (libfreenect-bin), libfreenect-dev or a C compiler is missing";
  }
  const fs::path seq = WriteKinectSequence(TempDir("seq2"));
  const fs::path out = TempDir("fakenect2");
  const fs::path work = TempDir("work");
  ExportFakenect(seq.string(), out.string());
  const std::string program = (work / "fakenect_dump").string();
  const std::string compile = "cc -O1 -o " + program + " " + std::string(WS_SOURCE_DIR) +
                              "/tests/live/data/fakenect_dump.c -lfreenect 2>" + (work / "cc.log").string();
  ASSERT_EQ(std::system(compile.c_str()), 0) << "compiling the libfreenect program failed: " << compile;
  fs::create_directories(work / "frames");
  const std::string run = "timeout 120 fakenect " + out.string() + " " + program + " " + (work / "frames").string() +
                          " >" + (work / "run.log").string() + " 2>&1";
  ASSERT_EQ(std::system(run.c_str()), 0) << run;
  const core::SequenceReader reader(seq.string());
  ASSERT_EQ(reader.size(), 3);
  int received = 0;
  for (const auto& entry : fs::directory_iterator(work / "frames")) received += entry.path().extension() == ".raw";
  EXPECT_EQ(received, 3);
  for (int i = 0; i < std::min(received, 3); ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "%04d.raw", i);
    std::ifstream in(work / "frames" / name, std::ios::binary);
    std::vector<uint16_t> got(640 * 480);
    in.read(reinterpret_cast<char*>(got.data()), static_cast<std::streamsize>(got.size() * 2));
    ASSERT_TRUE(in) << name;
    const cv::Mat expected = reader.ReadFrame(i).raw_disparity;
    ASSERT_TRUE(expected.isContinuous());
    EXPECT_EQ(std::memcmp(got.data(), expected.data, got.size() * 2), 0) << "frame " << i;  // little-endian host
  }
  fs::remove_all(seq);
  fs::remove_all(out);
  fs::remove_all(work);
}

}  // namespace
}  // namespace wheelsight::live
