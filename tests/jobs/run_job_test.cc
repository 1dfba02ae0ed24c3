#include "jobs/run_job.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/check.h"
#include "core/sequence.h"
#include "detect/detections_io.h"
#include "sensors/sensor.h"
#include "tests/eval/run_test_util.h"

namespace wheelsight::jobs {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using eval::testing_util::FreshDir;
using eval::testing_util::WithoutTiming;
using eval::testing_util::ReadFile;
using eval::testing_util::WriteSmallScene;

TEST(RunJob, IdealSensorWritesEveryOutputAndScoresTheExactCamera) {
  const std::string dir = FreshDir("ideal");
  const auto scene = WriteSmallScene(dir, "drop", scenes::SceneType::kDropOff);
  RunOptions options;
  options.scene_path = scene.scene_path;  // trajectory found next to it
  options.sensor = "ideal";
  options.max_frames = 4;
  options.out_dir = dir + "/out";
  const RunResult r = RunJob(options);
  EXPECT_EQ(r.sensor, "ideal");
  EXPECT_FALSE(r.sensor_fallback);
  EXPECT_FALSE(r.default_scene);
  EXPECT_EQ(r.trajectory_path, scene.trajectory_path);
  EXPECT_EQ(r.frames, 4);
  EXPECT_TRUE(fs::exists(dir + "/out/sequence/sequence.json"));
  EXPECT_TRUE(fs::exists(dir + "/out/detections/detections.json"));
  EXPECT_TRUE(fs::exists(dir + "/out/metrics.json"));
  EXPECT_TRUE(fs::exists(dir + "/out/report.html"));
  EXPECT_EQ(r.report_path, (fs::path(dir) / "out" / "report.html").string());
  EXPECT_FALSE(fs::exists(dir + "/out/scene"));

  const core::SequenceReader sequence(r.sequence_dir);
  EXPECT_EQ(sequence.size(), 4);
  EXPECT_EQ(sequence.manifest().sensor, "ideal");
  const detect::DetectionsReader detections(r.detections_dir);
  EXPECT_EQ(detections.size(), 4);

  const json metrics = json::parse(ReadFile(r.metrics_path));
  EXPECT_EQ(metrics["frames"], 4);
  EXPECT_EQ(metrics["frames_with_gt"], 4);
  EXPECT_EQ(metrics["frames_detected"], 4);
  EXPECT_EQ(metrics["sensor"], "ideal");
  EXPECT_EQ(r.metrics.frames, 4);
  // Exact depth: the plane fit recovers the mount (0.9 m, -20 deg) essentially exactly.
  ASSERT_TRUE(metrics["camera"]["height_abs_error_m"].is_number());
  EXPECT_LT(metrics["camera"]["height_abs_error_m"].get<double>(), 0.005);
  EXPECT_LT(metrics["camera"]["pitch_abs_error_deg"].get<double>(), 0.2);
  ASSERT_TRUE(metrics["ground"]["tp"].is_number());
  EXPECT_GT(metrics["ground"]["tp"].get<double>(), 0.95);
  EXPECT_LT(metrics["ground"]["fp"].get<double>(), 0.02);
  // The drop-off 3 m ahead is in view: the scorer counts frames with it.
  EXPECT_EQ(metrics["drop_off"]["frames_with_gt"], 4);
}

TEST(RunJob, SameInputsGiveTheSameFilesAndARerunLeavesNothingStale) {
  const std::string dir = FreshDir("determinism");
  const auto scene = WriteSmallScene(dir, "corr", scenes::SceneType::kCorridor, {{"length_m", 6}, {"travel_m", 2}, {"side_opening_m", 0}});
  RunOptions options;
  options.trajectory_path = scene.trajectory_path;  // scene from the trajectory
  options.sensor = "ideal";
  options.max_frames = 3;
  options.write_report = false;
  options.out_dir = dir + "/a";
  const RunResult a = RunJob(options);
  EXPECT_TRUE(a.report_path.empty());
  EXPECT_FALSE(fs::exists(dir + "/a/report.html"));
  options.out_dir = dir + "/b";
  RunJob(options);
  for (const char* file : {"sequence/sequence.json", "sequence/depth.txt", "sequence/groundtruth.txt",
                           "detections/detections.json"}) {
    EXPECT_EQ(ReadFile(dir + "/a/" + file), ReadFile(dir + "/b/" + file)) << file;
  }
  const core::SequenceReader seq(dir + "/a/sequence");
  for (int i = 0; i < seq.size(); ++i) {
    const std::string depth = "/sequence/depth/" + core::FormatTimestamp(seq.Timestamp(i)) + ".png";
    EXPECT_EQ(ReadFile(dir + "/a" + depth), ReadFile(dir + "/b" + depth)) << depth;
  }
  EXPECT_EQ(WithoutTiming(json::parse(ReadFile(dir + "/a/metrics.json"))),
            WithoutTiming(json::parse(ReadFile(dir + "/b/metrics.json"))));

  // Rerun into the same folder with fewer frames: no frame of the first run remains.
  options.out_dir = dir + "/a";
  options.max_frames = 2;
  RunJob(options);
  EXPECT_EQ(core::SequenceReader(dir + "/a/sequence").size(), 2);
  int depth_files = 0;
  for (const auto& e : fs::directory_iterator(dir + "/a/sequence/depth")) depth_files += e.is_regular_file();
  EXPECT_EQ(depth_files, 2);
  EXPECT_EQ(json::parse(ReadFile(dir + "/a/metrics.json"))["frames"], 2);
}

TEST(RunJob, NoSceneBuildsTheDefaultDropOffCorridorWithTheKinect) {
  const std::string dir = FreshDir("default");
  RunOptions options;
  options.max_frames = 2;
  options.sensor_options = {{"mode", "analytic"}};  // the sensor's fast mode; the default is physical
  options.out_dir = dir;
  std::vector<std::string> notices;
  options.notice = [&](const std::string& n) { notices.push_back(n); };
  const RunResult r = RunJob(options);
  EXPECT_TRUE(r.default_scene);
  EXPECT_TRUE(fs::exists(dir + "/scene/default_dropoff.gltf"));
  EXPECT_TRUE(fs::exists(dir + "/scene/default_dropoff.traj.json"));
  const std::vector<std::string> names = sensors::SensorNames();
  if (std::find(names.begin(), names.end(), "kinect_v1") != names.end()) {
    EXPECT_EQ(r.sensor, "kinect_v1");
    EXPECT_FALSE(r.sensor_fallback);
    EXPECT_TRUE(notices.empty());
  } else {
    EXPECT_EQ(r.sensor, "ideal");
    EXPECT_TRUE(r.sensor_fallback);
    ASSERT_EQ(notices.size(), 1u);
  }
  EXPECT_EQ(core::SequenceReader(r.sequence_dir).manifest().sensor, r.sensor);
  EXPECT_EQ(r.frames, 2);
}

TEST(RunJob, BadInputIsRefusedBeforeAnythingIsWritten) {
  const std::string dir = FreshDir("bad");
  const auto scene = WriteSmallScene(dir, "drop", scenes::SceneType::kDropOff);
  RunOptions options;
  options.scene_path = scene.scene_path;
  options.out_dir = dir + "/out";
  options.sensor = "ideal";
  options.sensor_options = {{"no_such_parameter", 1.0}};
  try {
    RunJob(options);
    FAIL() << "an unknown sensor option must be refused";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_parameter"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir + "/out"));

  options.sensor_options = json::object();
  options.sensor = "no_such_sensor";
  EXPECT_THROW(RunJob(options), core::InputError);
  EXPECT_FALSE(fs::exists(dir + "/out"));

  // A scene without a trajectory next to it needs --trajectory.
  options.sensor = "ideal";
  fs::copy_file(scene.scene_path, dir + "/lonely.gltf");
  options.scene_path = dir + "/lonely.gltf";
  try {
    RunJob(options);
    FAIL() << "a scene without trajectory must be refused";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--trajectory"), std::string::npos) << e.what();
  }
  options.scene_path.clear();
  options.trajectory_path = dir + "/missing.traj.json";
  EXPECT_THROW(RunJob(options), core::InputError);
  options.trajectory_path.clear();
  options.out_dir.clear();
  EXPECT_THROW(RunJob(options), core::InputError);
  EXPECT_FALSE(fs::exists(dir + "/out"));
}

TEST(RunJob, TrajectoryNextToScene) {
  EXPECT_EQ(TrajectoryNextToScene("a/b/x.gltf"), "a/b/x.traj.json");
  EXPECT_EQ(TrajectoryNextToScene("x.glb"), "x.traj.json");
  EXPECT_EQ(TrajectoryNextToScene("x.obj"), "");
}

}  // namespace
}  // namespace wheelsight::jobs
