// Evaluate on constructed sequence folders (SequenceWriter + fake gt files in
// the schema of sim/ground_truth.h): the oracle comes out exact, "detects
// nothing" comes out as tp 0, bad folders fail with one line naming the file.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/check.h"
#include "core/image_io.h"
#include "core/sequence.h"
#include "detect/detections_io.h"
#include "eval/metrics.h"

namespace wheelsight::eval {
namespace {
namespace fs = std::filesystem;

constexpr int kW = 32, kH = 24, kFrames = 21;

std::string FreshDir(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / ("ws_eval_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir.string();
}

nlohmann::json HazardJson(const char* type, double ax, double az, double bx, double bz, double distance,
                          double visible) {
  return {{"type", type}, {"id", 0},
          {"a_in_floor", {ax, 0.0, az}}, {"b_in_floor", {bx, 0.0, bz}},
          {"a_in_world", {ax, 0.0, -az}}, {"b_in_world", {bx, 0.0, -bz}},
          {"distance_m", distance}, {"visible_fraction", visible}};
}

// 21 frames at 10 fps driving 0.5 m/s forward. Rows 12-23 are ground floor
// (2 m), rows 0-11 wall (3 m). From frame 5 a drop-off 2 m ahead is visible;
// an open door (60% visible) 3.5 m ahead in every frame; stairs up 10%
// visible (never scored as visible); an obstacle 1.8 m ahead in the corridor.
std::string WriteTinySequence(const std::string& name, bool with_truth = true) {
  const std::string dir = FreshDir(name);
  core::SequenceManifest manifest;
  manifest.sensor = "ideal";
  core::PinholeCamera camera;
  camera.width = kW;
  camera.height = kH;
  camera.fx = camera.fy = 30;
  camera.cx = (kW - 1) / 2.0;
  camera.cy = (kH - 1) / 2.0;
  manifest.streams = {core::StreamInfo{"depth", camera, core::Rigid3d::Identity()}};
  manifest.sensor_parameters = {{"range_min_m", 0.5}, {"range_max_m", 8.0}};
  manifest.fps = 10;
  core::SequenceWriter writer(dir, manifest);
  for (int i = 0; i < kFrames; ++i) {
    const double t = 0.1 * i;
    core::Frame frame;
    frame.timestamp_s = t;
    frame.depth_camera = camera;
    frame.depth_m = cv::Mat(kH, kW, CV_32F, cv::Scalar(3.0f));
    frame.depth_m.rowRange(12, kH).setTo(2.0f);
    frame.depth_m.at<float>(20, 10) = 0.0f;  // the sensor missed two ground pixels
    frame.depth_m.at<float>(21, 10) = 0.0f;
    writer.WriteFrame(frame);
    if (!with_truth) continue;
    core::Rigid3d world_from_cam = core::Rigid3d::Identity();
    world_from_cam.linear() = Eigen::AngleAxisd(0.02 * i, Eigen::Vector3d::UnitY()).toRotationMatrix();
    world_from_cam.translation() = Eigen::Vector3d(0.01 * i, 0.9, -0.05 * i);
    writer.WriteGroundTruthPose(t, world_from_cam);
    const std::string gt = writer.GroundTruthDir(t);
    cv::Mat depth(kH, kW, CV_32F, cv::Scalar(3.0f));
    depth.rowRange(12, kH).setTo(2.0f);
    cv::Mat cls(kH, kW, CV_8U, cv::Scalar(2));
    cls.rowRange(12, kH).setTo(1);
    cv::Mat ground = cv::Mat::zeros(kH, kW, CV_8U);
    ground.rowRange(12, kH).setTo(255);
    core::WriteImageAtomic(gt + "/depth.pfm", depth);
    core::WriteImageAtomic(gt + "/class.png", cls);
    core::WriteImageAtomic(gt + "/ground.png", ground);
    nlohmann::json hazards = nlohmann::json::array();
    nlohmann::json all = nlohmann::json::array();
    if (i >= 5) all.push_back(HazardJson("drop_off", -0.5, 2.0, 0.5, 2.0, 2.0, 1.0));
    all.push_back(HazardJson("door_open", -0.45, 3.5, 0.45, 3.5, 3.5, 0.6));
    all.push_back(HazardJson("stairs_up", -0.5, 1.0, 0.5, 1.0, 1.0, 0.1));
    for (const auto& h : all)
      if (h["visible_fraction"].get<double>() >= 0.3) hazards.push_back(h);
    const nlohmann::json j = {{"timestamp", core::FormatTimestamp(t)},
                              {"floor_height_m", 0.0},
                              {"camera_height_m", 0.9},
                              {"pitch_deg", -0.5 * i},
                              {"roll_deg", 0.1},
                              {"floor_normal_in_cam", {0.0, -1.0, 0.0}},
                              {"floor_offset_m", 0.9},
                              {"hazards", hazards},
                              {"all_hazards", all},
                              {"nearest_obstacle_m", 1.8},
                              {"nearest_obstacle_in_floor", {0.0, 0.3, 1.8}}};
    std::ofstream(gt + "/gt.json") << j.dump(2);
  }
  writer.Finish();
  return dir;
}

void ExpectExact(const Metrics& m) {
  EXPECT_EQ(m.frames, kFrames);
  EXPECT_EQ(m.frames_with_gt, kFrames);
  ASSERT_TRUE(m.ground.tp && m.ground.fp && m.ground.fn);
  EXPECT_EQ(*m.ground.tp, 1.0);
  EXPECT_EQ(*m.ground.fp, 0.0);
  EXPECT_EQ(*m.ground.fn, 0.0);
  EXPECT_EQ(*m.ground_all.tp, 1.0);
  EXPECT_EQ(*m.ground_all.fp, 0.0);
  // Rows 12-23 minus the band (rows 12, 13) = 10 rows; two pixels lack depth.
  EXPECT_EQ(m.ground_all.true_ground_px, int64_t{10} * kW * kFrames);
  EXPECT_EQ(m.ground.true_ground_px, int64_t{10 * kW - 2} * kFrames);
  EXPECT_EQ(*m.camera.height_abs_error_m, 0.0);
  EXPECT_EQ(*m.camera.pitch_abs_error_deg, 0.0);
  EXPECT_EQ(*m.camera.roll_abs_error_deg, 0.0);
  EXPECT_EQ(m.drop_off.frames_with_gt, kFrames - 5);
  EXPECT_EQ(*m.drop_off.tp_rate, 1.0);
  EXPECT_EQ(*m.drop_off.fn_rate, 0.0);
  EXPECT_EQ(*m.drop_off.fp_rate, 0.0);
  EXPECT_EQ(*m.drop_off.distance_abs_error_m[2], 0.0);
  EXPECT_FALSE(m.drop_off.distance_abs_error_m[0]);
  EXPECT_EQ(m.door_open.frames_with_gt, kFrames);
  EXPECT_EQ(*m.door_open.tp_rate, 1.0);
  EXPECT_EQ(*m.door_open.fp_rate, 0.0);
  EXPECT_EQ(*m.door_open.width_abs_error_m, 0.0);
  EXPECT_EQ(*m.door_open.distance_abs_error_m[3], 0.0);
  EXPECT_EQ(m.stairs_up.frames_with_gt, 0);  // 10% visible: never counted
  EXPECT_FALSE(m.stairs_up.tp_rate);
  EXPECT_EQ(*m.stairs_up.fp_rate, 0.0);
  EXPECT_EQ(m.obstacle.frames_with_gt, kFrames);
  EXPECT_EQ(*m.obstacle.distance_abs_error_m[1], 0.0);
  // 21 frames at 10 fps: pairs i = 0..9 (the window ending at the last pose is dropped).
  EXPECT_EQ(m.ego_motion.pairs, 10);
  EXPECT_LT(*m.ego_motion.rpe_trans_m, 1e-12);
  EXPECT_LT(*m.ego_motion.rpe_rot_deg, 1e-9);
}

TEST(Evaluate, OracleIsExact) {
  const std::string seq = WriteTinySequence("oracle");
  EvaluateInput input;
  input.sequence_dir = seq;
  input.oracle = true;
  const Metrics m = Evaluate(input, EvaluateOptions{});
  EXPECT_TRUE(m.oracle);
  ExpectExact(m);
  const nlohmann::json j = MetricsToJson(m, EvaluateOptions{});
  EXPECT_EQ(j["ego_motion"]["rpe_trans_m"].get<double>(), 0.0);  // rounded to 1e-9
  EXPECT_EQ(j["ego_motion"]["rpe_rot_deg"].get<double>(), 0.0);
  EXPECT_TRUE(j["timing_ms"].is_object());
  EXPECT_TRUE(j["timing_ms"].empty());
}

TEST(Evaluate, OracleWrittenAsAFolderScoresTheSame) {
  const std::string seq = WriteTinySequence("oracle_folder");
  const std::string det_dir = FreshDir("oracle_folder_det");
  const core::SequenceReader reader(seq);
  {
    detect::DetectionsWriter writer(det_dir);
    std::optional<StampedPose> previous;
    for (int i = 0; i < reader.size(); ++i) {
      const GroundTruthFrame truth = ReadGroundTruthFrame(reader.GroundTruthDir(i));
      const auto pose = reader.GroundTruthPose(i);
      detect::Detections d = OracleDetections(&truth, reader.Timestamp(i), previous, pose, EvaluateOptions{});
      d.timing_ms["ground_plane"] = 1.0 + i;
      writer.Write(d);
      previous = StampedPose{reader.Timestamp(i), *pose};
    }
    writer.Finish({{"sequence", seq}});
  }
  EXPECT_TRUE(fs::exists(fs::path(det_dir) / "ground" / (core::FormatTimestamp(0.5) + ".png")));
  EvaluateInput input;
  input.sequence_dir = seq;
  input.detections_dir = det_dir;
  const Metrics m = Evaluate(input, EvaluateOptions{});
  EXPECT_FALSE(m.oracle);
  ExpectExact(m);
  EXPECT_EQ(m.frames_detected, kFrames);
  EXPECT_DOUBLE_EQ(m.timing_ms.at("ground_plane").median_ms, 11.0);
  EXPECT_DOUBLE_EQ(m.timing_ms.at("ground_plane").p95_ms, 20.0);
}

std::string WriteNothingDetections(const std::string& seq, const std::string& name) {
  const std::string det_dir = FreshDir(name);
  const core::SequenceReader reader(seq);
  detect::DetectionsWriter writer(det_dir);
  for (int i = 0; i < reader.size(); ++i) {
    detect::Detections d;
    d.timestamp_s = reader.Timestamp(i);
    writer.Write(d);
  }
  writer.Finish();
  return det_dir;
}

TEST(Evaluate, DetectsNothingScoresZeroNotNull) {
  const std::string seq = WriteTinySequence("nothing");
  EvaluateInput input;
  input.sequence_dir = seq;
  input.detections_dir = WriteNothingDetections(seq, "nothing_det");
  const Metrics m = Evaluate(input, EvaluateOptions{});
  EXPECT_EQ(*m.ground.tp, 0.0);
  EXPECT_EQ(*m.ground.fn, 1.0);
  EXPECT_EQ(*m.ground.fp, 0.0);
  EXPECT_FALSE(m.camera.height_abs_error_m);  // no plane, no error figure
  EXPECT_EQ(m.camera.frames_with_plane, 0);
  EXPECT_EQ(*m.drop_off.tp_rate, 0.0);
  EXPECT_EQ(*m.drop_off.fn_rate, 1.0);
  EXPECT_EQ(*m.drop_off.fp_rate, 0.0);
  EXPECT_EQ(*m.door_open.tp_rate, 0.0);
  for (const auto& bin : m.drop_off.distance_abs_error_m) EXPECT_FALSE(bin);
  EXPECT_FALSE(m.door_open.width_abs_error_m);
  EXPECT_EQ(*m.obstacle.detected_rate, 0.0);
  for (const auto& bin : m.obstacle.distance_abs_error_m) EXPECT_FALSE(bin);
  EXPECT_FALSE(m.ego_motion.rpe_trans_m);
  EXPECT_TRUE(m.timing_ms.empty());
}

TEST(Evaluate, SequenceWithoutTruthGivesNulls) {
  const std::string seq = WriteTinySequence("no_truth", false);
  EvaluateInput input;
  input.sequence_dir = seq;
  input.detections_dir = WriteNothingDetections(seq, "no_truth_det");
  const nlohmann::json j = MetricsToJson(Evaluate(input, EvaluateOptions{}), EvaluateOptions{});
  EXPECT_EQ(j["frames"], kFrames);
  EXPECT_EQ(j["frames_with_gt"], 0);
  EXPECT_TRUE(j["ground"]["tp"].is_null());
  EXPECT_TRUE(j["drop_off"]["fp_rate"].is_null());
  EXPECT_TRUE(j["ego_motion"]["rpe_trans_m"].is_null());
}

std::string ErrorOf(const EvaluateInput& input) {
  try {
    Evaluate(input, EvaluateOptions{});
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Evaluate, BadFoldersFailNamingTheFile) {
  const std::string seq = WriteTinySequence("bad");
  EvaluateInput input;
  input.sequence_dir = seq;
  // Interrupted detect: no detections.json.
  input.detections_dir = WriteNothingDetections(seq, "bad_det");
  fs::remove(fs::path(input.detections_dir) / "detections.json");
  EXPECT_NE(ErrorOf(input).find("detections.json: missing"), std::string::npos) << ErrorOf(input);
  // A line whose timestamp is no frame of the sequence.
  const std::string det2 = FreshDir("bad_det2");
  {
    detect::DetectionsWriter writer(det2);
    detect::Detections d;
    d.timestamp_s = 7.25;
    writer.Write(d);
    writer.Finish();
  }
  input.detections_dir = det2;
  EXPECT_NE(ErrorOf(input).find("frames.jsonl:1: timestamp: 7.250000 is not a frame"), std::string::npos)
      << ErrorOf(input);
  // A ground mask on the wrong grid.
  const std::string det3 = FreshDir("bad_det3");
  {
    detect::DetectionsWriter writer(det3);
    detect::Detections d;
    d.ground_mask = cv::Mat::zeros(5, 5, CV_8U);
    writer.Write(d);
    writer.Finish();
  }
  input.detections_dir = det3;
  EXPECT_NE(ErrorOf(input).find("ground mask size differs"), std::string::npos) << ErrorOf(input);
  // A truth file missing a field.
  input.detections_dir = WriteNothingDetections(seq, "bad_det4");
  const std::string gt = (fs::path(seq) / "gt" / core::FormatTimestamp(0.3) / "gt.json").string();
  std::ofstream(gt) << R"({"camera_height_m": 0.9})";
  EXPECT_NE(ErrorOf(input).find("gt.json: pitch_deg: missing"), std::string::npos) << ErrorOf(input);
}

// The CLI end to end (needs the wheelsight binary, built by the `wheelsight` target).
int RunCli(const std::string& args, std::string* output) {
  const std::string command = std::string(WS_WHEELSIGHT_BIN) + " " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  char buffer[4096];
  output->clear();
  while (pipe && fgets(buffer, sizeof(buffer), pipe)) *output += buffer;
  const int status = pipe ? pclose(pipe) : -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(EvaluateCli, OracleAndErrors) {
  if (!fs::exists(WS_WHEELSIGHT_BIN)) GTEST_SKIP() << "wheelsight binary not built: " << WS_WHEELSIGHT_BIN;
  const std::string seq = WriteTinySequence("cli");
  const std::string out = FreshDir("cli_out") + "/metrics.json";
  std::string text;
  ASSERT_EQ(RunCli("evaluate --sequence " + seq + " --oracle --out " + out, &text), 0) << text;
  EXPECT_NE(text.find("98.58%"), std::string::npos) << text;
  std::ifstream in(out);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["ground"]["tp"].get<double>(), 1.0);
  EXPECT_EQ(j["drop_off"]["tp_rate"].get<double>(), 1.0);
  EXPECT_TRUE(j["stairs_up"]["tp_rate"].is_null());
  for (const char* key : {"frames", "ground", "camera", "drop_off", "stairs_up", "door_open", "obstacle",
                          "ego_motion", "timing_ms", "ground_all"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  const std::string det = WriteNothingDetections(seq, "cli_det");
  fs::remove(fs::path(det) / "detections.json");
  EXPECT_EQ(RunCli("evaluate --sequence " + seq + " --detections " + det + " --out " + out, &text), 2);
  EXPECT_NE(text.find("error: " + det + "/detections.json: missing"), std::string::npos) << text;
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  EXPECT_NE(RunCli("evaluate --sequence " + seq + " --out " + out, &text), 0);
  EXPECT_NE(text.find("--detections"), std::string::npos) << text;
}

}  // namespace
}  // namespace wheelsight::eval
