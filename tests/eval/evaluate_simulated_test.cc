// The scorer on a real simulated sequence (the built-in default scene, the
// ideal sensor at 160x120): the oracle must come out exact against the
// simulator's own gt.json files, and detecting nothing must score tp 0.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/sequence.h"
#include "detect/detections_io.h"
#include "eval/metrics.h"
#include "scenes/scene_builder.h"
#include "sensors/simulate.h"
#include "sim/trajectory.h"

namespace wheelsight::eval {
namespace {
namespace fs = std::filesystem;

class SimulatedSequence : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = (fs::path(testing::TempDir()) / ("ws_eval_sim_" + std::to_string(::getpid()))).string();
    fs::remove_all(root_);
    const scenes::WrittenScene scene = scenes::BuildDefaultScene(root_ + "/scene");
    // Start 4 m down the corridor so the drop-off (7.7 m from the start) comes within 4 m.
    nlohmann::json traj = nlohmann::json::parse(std::ifstream(scene.trajectory_path));
    traj["path"][0] = {{"t", 4.0}, {"x", 0.0}, {"z", -4.0}, {"yaw_deg", 0.0}};
    const std::string late = root_ + "/scene/late.traj.json";
    std::ofstream(late) << traj.dump();
    const sim::Trajectory trajectory = sim::LoadTrajectory(late);
    sensors::SimulateOptions options;
    options.sensor = "ideal";
    options.sensor_options = {{"width", 160}, {"height", 120}};
    options.max_frames = 45;
    sensors::Simulate(trajectory, options, root_ + "/sequence");
  }
  static void TearDownTestSuite() {
    if (!std::getenv("WS_KEEP_TEST_OUTPUT")) fs::remove_all(root_);
  }
  static std::string root_;
};
std::string SimulatedSequence::root_;

TEST_F(SimulatedSequence, OracleIsExact) {
  EvaluateInput input;
  input.sequence_dir = root_ + "/sequence";
  input.oracle = true;
  const Metrics m = Evaluate(input, EvaluateOptions{});
  EXPECT_EQ(m.frames, 45);
  EXPECT_EQ(m.frames_with_gt, 45);
  ASSERT_TRUE(m.ground.tp) << "no true ground evaluated";
  EXPECT_GT(m.ground.true_ground_px, 1000);
  EXPECT_EQ(*m.ground.tp, 1.0);
  EXPECT_EQ(*m.ground.fp, 0.0);
  EXPECT_EQ(*m.ground_all.tp, 1.0);
  EXPECT_EQ(*m.camera.height_abs_error_m, 0.0);
  EXPECT_EQ(*m.camera.pitch_abs_error_deg, 0.0);
  EXPECT_EQ(*m.camera.roll_abs_error_deg, 0.0);
  EXPECT_GT(m.drop_off.frames_with_gt, 0) << "the default scene's drop-off is never visible";
  for (const HazardMetrics* h : {&m.drop_off, &m.stairs_up, &m.door_open}) {
    if (h->frames_with_gt > 0) {
      EXPECT_EQ(*h->tp_rate, 1.0);
    } else {
      EXPECT_FALSE(h->tp_rate);
    }
    EXPECT_EQ(*h->fp_rate, 0.0);
    for (const auto& bin : h->distance_abs_error_m) {
      if (bin) EXPECT_EQ(*bin, 0.0);
    }
  }
  bool any_bin = false;
  for (const auto& bin : m.drop_off.distance_abs_error_m) any_bin |= bin.has_value();
  EXPECT_TRUE(any_bin);
  for (const auto& bin : m.obstacle.distance_abs_error_m) {
    if (bin) EXPECT_EQ(*bin, 0.0);
  }
  // The simulator writes the whole corridor's truth: obstacle_all applies, exactly.
  EXPECT_EQ(m.obstacle_all.frames, m.obstacle.frames);
  for (const auto& bin : m.obstacle_all.distance_abs_error_m) {
    if (bin) EXPECT_EQ(*bin, 0.0);
  }
  if (m.obstacle_all.false_alarm_rate) EXPECT_EQ(*m.obstacle_all.false_alarm_rate, 0.0);
  if (m.obstacle_all.detected_rate) EXPECT_EQ(*m.obstacle_all.detected_rate, 1.0);
  ASSERT_TRUE(m.ego_motion.rpe_trans_m);
  EXPECT_GT(m.ego_motion.pairs, 0);
  EXPECT_LT(*m.ego_motion.rpe_trans_m, 1e-9);
  EXPECT_LT(*m.ego_motion.rpe_rot_deg, 1e-9);
}

TEST_F(SimulatedSequence, DetectsNothingScoresZero) {
  const std::string det = root_ + "/nothing";
  const core::SequenceReader reader(root_ + "/sequence");
  detect::DetectionsWriter writer(det);
  for (int i = 0; i < reader.size(); ++i) {
    detect::Detections d;
    d.timestamp_s = reader.Timestamp(i);
    writer.Write(d);
  }
  writer.Finish();
  EvaluateInput input;
  input.sequence_dir = root_ + "/sequence";
  input.detections_dir = det;
  const Metrics m = Evaluate(input, EvaluateOptions{});
  EXPECT_EQ(*m.ground.tp, 0.0);
  EXPECT_EQ(*m.ground.fp, 0.0);
  EXPECT_EQ(*m.drop_off.tp_rate, 0.0);
  EXPECT_EQ(*m.drop_off.fn_rate, 1.0);
  EXPECT_EQ(*m.drop_off.fp_rate, 0.0);
  EXPECT_FALSE(m.camera.height_abs_error_m);
  EXPECT_FALSE(m.ego_motion.rpe_trans_m);
}

}  // namespace
}  // namespace wheelsight::eval
