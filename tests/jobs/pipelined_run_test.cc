// The pipelined main job against the sequential one (simulate to disk, then
// detect and evaluate from the files): the same sequence files, detections
// and metrics, whatever the thread count; --streams and --no-sequences;
// nothing that looks complete after an interruption or a full disk.
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <chrono>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "core/check.h"
#include "core/file_io.h"
#include "core/sequence.h"
#include "eval/ego_motion_diagnosis.h"
#include "jobs/run_job.h"
#include "jobs/suite.h"
#include "sensors/sensor.h"
#include "sensors/simulate.h"
#include "sim/trajectory.h"
#include "tests/eval/run_test_util.h"
#include "tests/tools/cli_runner.h"

namespace wheelsight::jobs {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using eval::testing_util::FreshDir;
using eval::testing_util::WithoutTiming;
using eval::testing_util::ReadFile;
using eval::testing_util::WriteSmallScene;

// frames.jsonl without the timing (which differs run to run).
std::vector<json> Lines(const std::string& detections_dir) {
  std::vector<json> lines;
  std::istringstream in(ReadFile(detections_dir + "/frames.jsonl"));
  for (std::string line; std::getline(in, line);) {
    json j = json::parse(line);
    j.erase("timing_ms");
    lines.push_back(j);
  }
  return lines;
}

// Every file under `a` equals the one under `b` (and the same files exist).
void ExpectSameTree(const fs::path& a, const fs::path& b) {
  std::vector<std::string> files_a, files_b;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (e.is_regular_file()) files_a.push_back(fs::relative(e.path(), a).string());
  }
  for (const auto& e : fs::recursive_directory_iterator(b)) {
    if (e.is_regular_file()) files_b.push_back(fs::relative(e.path(), b).string());
  }
  std::sort(files_a.begin(), files_a.end());
  std::sort(files_b.begin(), files_b.end());
  ASSERT_EQ(files_a, files_b);
  for (const std::string& f : files_a) {
    EXPECT_TRUE(ReadFile((a / f).string()) == ReadFile((b / f).string())) << f;
  }
}

void ExpectSameRun(const RunResult& a, const RunResult& b) {
  EXPECT_EQ(a.frames, b.frames);
  EXPECT_EQ(Lines(a.detections_dir), Lines(b.detections_dir));
  ExpectSameTree(fs::path(a.detections_dir) / "ground", fs::path(b.detections_dir) / "ground");
  EXPECT_EQ(ReadFile(a.detections_dir + "/detections.json"), ReadFile(b.detections_dir + "/detections.json"));
  EXPECT_EQ(WithoutTiming(json::parse(ReadFile(a.metrics_path))), WithoutTiming(json::parse(ReadFile(b.metrics_path))));
}

RunOptions Options(const scenes::WrittenScene& scene, const std::string& sensor, const std::string& out) {
  RunOptions options;
  options.scene_path = scene.scene_path;
  options.sensor = sensor;
  options.max_frames = 10;
  options.out_dir = out;
  options.write_report = false;
  return options;
}

class PipelinedRun : public ::testing::TestWithParam<std::string> {};

TEST_P(PipelinedRun, EqualsTheSequentialRunWhateverTheThreadCount) {
  const std::string sensor = GetParam();
  const std::string dir = FreshDir("pipelined_" + sensor);
  const auto scene = WriteSmallScene(dir, "drop", scenes::SceneType::kDropOff);
  RunOptions sequential = Options(scene, sensor, dir + "/sequential");
  sequential.pipelined = false;
  const RunResult reference = RunJob(sequential);
  ASSERT_EQ(reference.frames, 10);
  for (const int threads : {1, 2}) {
    SCOPED_TRACE(std::to_string(threads) + " threads");
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
    const RunResult pipelined = RunJob(Options(scene, sensor, dir + "/pipelined" + std::to_string(threads)));
    ExpectSameRun(reference, pipelined);
    ExpectSameTree(reference.sequence_dir, pipelined.sequence_dir);
  }
}

TEST_P(PipelinedRun, MinimalStreamsAndNoSequenceGiveTheSameDetectionsAndMetrics) {
  const std::string sensor = GetParam();
  const std::string dir = FreshDir("streams_" + sensor);
  const auto scene = WriteSmallScene(dir, "drop", scenes::SceneType::kDropOff);
  const RunResult all = RunJob(Options(scene, sensor, dir + "/all"));
  RunOptions minimal = Options(scene, sensor, dir + "/minimal");
  minimal.streams = core::MinimalStreams();
  const RunResult small = RunJob(minimal);
  ExpectSameRun(all, small);
  const core::SequenceReader reader(small.sequence_dir);
  for (const char* dropped : {"raw", "ir", "right"}) {
    EXPECT_FALSE(reader.HasStream(dropped)) << dropped;
    EXPECT_FALSE(fs::exists(fs::path(small.sequence_dir) / dropped)) << dropped;
  }
  EXPECT_TRUE(reader.HasStream("gt"));
  RunOptions none = Options(scene, sensor, dir + "/none");
  none.keep_sequence = false;
  const RunResult nothing = RunJob(none);
  EXPECT_TRUE(nothing.sequence_dir.empty());
  EXPECT_FALSE(fs::exists(dir + "/none/sequence"));
  ExpectSameRun(all, nothing);
}

// The report's ego-motion diagnosis, computed in memory while the frames
// stream through, equals the one computed afterwards from the written
// folders (what the sequential run's report does), time to contact included.
TEST_P(PipelinedRun, EgoMotionDiagnosisInMemoryEqualsTheOneFromTheFolders) {
  const std::string sensor = GetParam();
  const std::string dir = FreshDir("diagnosis_" + sensor);
  const auto scene = WriteSmallScene(dir, "clutter", scenes::SceneType::kClutter);
  RunOptions options = Options(scene, sensor, dir + "/run");
  options.max_frames = 30;
  options.write_report = true;
  const RunResult run = RunJob(options);
  ASSERT_TRUE(run.ego_motion_diagnosis.has_value());
  const eval::EgoMotionDiagnosis from_files =
      eval::DiagnoseEgoMotion(run.sequence_dir, run.detections_dir, eval::EgoMotionDiagnosisOptions());
  EXPECT_EQ(eval::EgoMotionDiagnosisToJson(*run.ego_motion_diagnosis), eval::EgoMotionDiagnosisToJson(from_files));
  EXPECT_EQ(from_files.frames, 30);
  EXPECT_FALSE(from_files.rows.empty());
  ASSERT_TRUE(from_files.ttc.has_value());
  EXPECT_GT(from_files.ttc->frames, 0) << "the scene should bring an obstacle within range";
  // A cut-short diagnosis (max_frames) covers only its frames.
  eval::EgoMotionDiagnosisOptions first_ten;
  first_ten.max_frames = 10;
  EXPECT_EQ(eval::DiagnoseEgoMotion(run.sequence_dir, run.detections_dir, first_ten).frames, 10);
}

INSTANTIATE_TEST_SUITE_P(Sensors, PipelinedRun, ::testing::Values("kinect_v1", "bumblebee2"),
                         [](const auto& info) { return info.param; });

// The frames as the job detects them equal the frames a reader of the
// written sequence returns, field by field and bit for bit.
TEST(StoredFrame, EqualsTheReadBackFrameForEverySensor) {
  const std::string dir = FreshDir("stored_frame");
  const auto scene = WriteSmallScene(dir, "drop", scenes::SceneType::kDropOff);
  for (const std::string& sensor : sensors::SensorNames()) {
    SCOPED_TRACE(sensor);
    const sim::Trajectory trajectory = sim::LoadTrajectory(scene.trajectory_path);
    sensors::SimulateOptions options;
    options.sensor = sensor;
    const sensors::Simulation simulation(trajectory, options);
    const std::set<std::string> streams = core::ParseStreams("all");
    core::SequenceWriterOptions writer_options;
    writer_options.streams = streams;
    const std::string seq = dir + "/" + sensor;
    std::vector<core::Frame> stored;
    {
      core::SequenceWriter writer(seq, simulation.manifest(), writer_options);
      for (int i = 0; i < 3; ++i) {
        core::Frame frame = simulation.Capture(i, false).frame;
        frame.gravity_in_cam = Eigen::Vector3d(0.01 * i, 0.94, 0.342).normalized();  // through accelerometer.txt
        stored.push_back(writer.AsStored(frame));
        EXPECT_EQ(core::StoredFrame(frame, core::StoredManifest(simulation.manifest(), streams)).timestamp_s,
                  stored.back().timestamp_s);
        writer.WriteFrame(frame);
      }
      writer.Finish();
    }
    const core::SequenceReader reader(seq);
    ASSERT_EQ(reader.size(), 3);
    auto same = [](const cv::Mat& a, const cv::Mat& b) {
      return a.empty() == b.empty() && (a.empty() || (a.type() == b.type() && a.size() == b.size() &&
                                                      cv::norm(a, b, cv::NORM_INF) == 0.0));
    };
    for (int i = 0; i < 3; ++i) {
      const core::Frame read = reader.ReadFrame(i);
      const core::Frame& mine = stored[i];
      EXPECT_EQ(read.timestamp_s, mine.timestamp_s);
      EXPECT_EQ(read.index, mine.index);
      EXPECT_EQ(read.sensor, mine.sensor);
      EXPECT_EQ(read.depth_model, mine.depth_model);
      EXPECT_EQ(read.depth_camera, mine.depth_camera);
      EXPECT_EQ(read.color_camera, mine.color_camera);
      EXPECT_TRUE(read.depth_from_color.matrix() == mine.depth_from_color.matrix());
      EXPECT_EQ(read.baseline_m, mine.baseline_m);
      ASSERT_TRUE(read.gravity_in_cam && mine.gravity_in_cam);
      EXPECT_TRUE(*read.gravity_in_cam == *mine.gravity_in_cam);
      EXPECT_TRUE(same(read.depth_m, mine.depth_m));
      EXPECT_TRUE(same(read.registered_depth_m, mine.registered_depth_m));
      EXPECT_TRUE(same(read.disparity_px, mine.disparity_px));
      EXPECT_TRUE(same(read.color_bgr, mine.color_bgr));
      EXPECT_TRUE(same(read.raw_disparity, mine.raw_disparity));
      EXPECT_TRUE(same(read.ir, mine.ir));
      EXPECT_TRUE(same(read.left, mine.left));
      EXPECT_TRUE(same(read.right, mine.right));
    }
  }
}

TEST(Streams, ParsingAndReaderRequirements) {
  EXPECT_EQ(core::ParseStreams("minimal"), core::MinimalStreams());
  EXPECT_EQ(core::ParseStreams("depth,rgb,gt"), (std::set<std::string>{"depth", "gt", "rgb"}));
  EXPECT_EQ(core::ParseStreams("minimal,ir").count("ir"), 1u);
  EXPECT_EQ(core::ParseStreams("all").size(), core::SequenceStreamNames().size());
  try {
    core::ParseStreams("depth,colour");
    FAIL() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--streams: unknown stream 'colour'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(core::ParseStreams("rgb,gt"), core::InputError);  // no depth

  const std::string dir = FreshDir("streams_reader");
  const auto scene = WriteSmallScene(dir, "drop", scenes::SceneType::kDropOff);
  sensors::SimulateOptions options;
  options.sensor = "kinect_v1";
  options.max_frames = 2;
  options.streams = core::ParseStreams("depth,rgb");
  sensors::Simulate(sim::LoadTrajectory(scene.trajectory_path), options, dir + "/seq");
  const core::SequenceReader reader(dir + "/seq");
  EXPECT_EQ(reader.manifest().written_streams, (std::vector<std::string>{"depth", "rgb"}));
  EXPECT_FALSE(reader.manifest().has_ground_truth);
  EXPECT_FALSE(fs::exists(dir + "/seq/gt"));
  EXPECT_FALSE(fs::exists(dir + "/seq/raw"));
  try {
    reader.RequireStream("raw", "the fakenect export needs the raw disparity");
    FAIL() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir + "/seq: has no 'raw' stream (it holds depth,rgb); the fakenect export needs "
                                           "the raw disparity");
  }
  const core::Frame frame = reader.ReadFrame(1);
  EXPECT_FALSE(frame.depth_m.empty());
  EXPECT_TRUE(frame.raw_disparity.empty());
  EXPECT_TRUE(frame.registered_depth_m.empty());
}

// Whatever stopped the job, no output claims to be complete: the marker
// files (sequence.json, detections.json, metrics.json, report.html) are
// written last, and the old ones go first.
void ExpectNothingComplete(const std::string& out) {
  for (const char* marker : {"sequence/sequence.json", "detections/detections.json", "metrics.json", "report.html"}) {
    EXPECT_FALSE(fs::exists(fs::path(out) / marker)) << marker;
  }
}

TEST(InterruptedRun, SigintLeavesNothingThatLooksComplete) {
  const std::string dir = FreshDir("sigint");
  // A complete earlier run in the same folder must not survive as if it were this one's.
  const wheelsight::testing::CliResult first = wheelsight::testing::RunWheelsight("-q run --sensor kinect_v1 --frames 3 --out " + dir + "/out");
  ASSERT_EQ(first.exit_code, 0) << first.err;
  ASSERT_TRUE(fs::exists(dir + "/out/metrics.json"));
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    setpgid(0, 0);
    execl(WS_WHEELSIGHT_BIN, WS_WHEELSIGHT_BIN, "-q", "run", "--sensor", "kinect_v1", "--out",
          (dir + "/out").c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until the new run is under way (the old outputs removed, its first
  // detections written), then interrupt it.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  bool old_removed = false;
  while (std::chrono::steady_clock::now() < deadline) {
    old_removed = old_removed || !fs::exists(dir + "/out/metrics.json");
    std::error_code ec;
    if (old_removed && fs::exists(dir + "/out/detections/frames.jsonl") &&
        fs::file_size(dir + "/out/detections/frames.jsonl", ec) > 0 && !ec) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(old_removed) << "the run never started";
  kill(child, SIGINT);
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) || (WIFEXITED(status) && WEXITSTATUS(status) != 0)) << status;
  ExpectNothingComplete(dir + "/out");
}

TEST(InterruptedRun, FullDiskIsOneLineErrorAndNothingLooksComplete) {
  const std::string dir = FreshDir("full_disk");
  const std::string mount_point = dir + "/small";
  fs::create_directories(mount_point);
  if (mount("tmpfs", mount_point.c_str(), "tmpfs", 0, "size=3m") != 0) {
    GTEST_SKIP() << "cannot mount a small tmpfs here (needs root): " << std::strerror(errno);
  }
  const wheelsight::testing::CliResult r =
      wheelsight::testing::RunWheelsight("-q run --sensor kinect_v1 --frames 40 --out " + mount_point + "/out");
  ExpectNothingComplete(mount_point + "/out");
  umount(mount_point.c_str());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("disk full"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << r.err;
}

}  // namespace
}  // namespace wheelsight::jobs
