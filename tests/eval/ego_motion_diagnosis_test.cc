// The ego-motion diagnosis (eval/ego_motion_diagnosis.h) on a short run
// through the ideal sensor, whose depth is the truth: the "sensor" and
// "truth" rows must then agree, the depth error at the tracked points must
// be the PNG quantisation only, and the RPE of the sound estimators tiny.
#include <gtest/gtest.h>

#include "core/check.h"
#include "eval/ego_motion_diagnosis.h"
#include "jobs/run_job.h"
#include "tests/eval/run_test_util.h"

namespace wheelsight::eval {
namespace {

using testing_util::FreshDir;
using testing_util::WriteSmallScene;
using jobs::RunJob;
using jobs::RunOptions;
using jobs::RunResult;

TEST(EgoMotionDiagnosis, IdealSensorDepthIsTheTruthAndTheSoundEstimatorsAreExact) {
  const std::string dir = FreshDir("ego_diag");
  const auto scene = WriteSmallScene(dir, "corridor", scenes::SceneType::kCorridor,
                                     {{"fps", 30}, {"tex_px", 256}, {"length_m", 8}, {"travel_m", 4}});
  RunOptions options;
  options.scene_path = scene.scene_path;
  options.sensor = "ideal";
  options.max_frames = 45;  // 1.5 s at 1 m/s: 14 windows of 1 s
  options.write_report = false;
  options.out_dir = dir + "/run";
  const RunResult run = RunJob(options);
  ASSERT_TRUE(run.metrics.ego_motion.rpe_trans_m);
  EXPECT_LT(*run.metrics.ego_motion.rpe_trans_m, 0.003);
  EXPECT_LT(*run.metrics.ego_motion.rpe_rot_deg, 0.1);

  const EgoMotionDiagnosis d = DiagnoseEgoMotion(run.sequence_dir, run.detections_dir, EgoMotionDiagnosisOptions());
  EXPECT_EQ(d.sensor, "ideal");
  EXPECT_EQ(d.frames, 45);
  EXPECT_EQ(d.plane_source, "detections");
  ASSERT_EQ(d.rows.size(), 6u);  // 3 methods x {sensor, truth}; no "cleaned" without stereo
  for (int m = 0; m < 3; ++m) {
    const EgoMotionRpeRow& sensor = d.rows[m];
    const EgoMotionRpeRow& truth = d.rows[3 + m];
    EXPECT_EQ(sensor.depth, "sensor");
    EXPECT_EQ(truth.depth, "truth");
    EXPECT_EQ(sensor.method, truth.method);
    ASSERT_TRUE(sensor.rpe_trans_m && truth.rpe_trans_m) << sensor.method;
    EXPECT_GT(sensor.pairs, 10);
    // Same images, same tracks, depth equal up to the 0.2 mm PNG step.
    EXPECT_NEAR(*sensor.rpe_trans_m, *truth.rpe_trans_m, 0.002) << sensor.method;
    if (sensor.method != "seed_flow") {
      EXPECT_LT(*sensor.rpe_trans_m, 0.003) << sensor.method;
      EXPECT_LT(*sensor.rpe_rot_deg, 0.1) << sensor.method;
    }
  }
  // The pipeline's planar estimate is what `evaluate` scored.
  EXPECT_NEAR(*d.rows[2].rpe_trans_m, *run.metrics.ego_motion.rpe_trans_m, 1e-9);
  ASSERT_EQ(d.depth_errors.size(), 1u);
  EXPECT_GT(d.depth_errors[0].points, 1000);
  EXPECT_LT(d.depth_errors[0].median_abs_m, 2e-4);  // depth.png stores 1/5000 m
  EXPECT_EQ(d.depth_errors[0].fraction_over_5cm, 0.0);
  ASSERT_TRUE(d.ttc);

  const std::string md = EgoMotionDiagnosisMarkdown(d);
  EXPECT_NE(md.find("| planar_ransac | truth |"), std::string::npos) << md;
  const nlohmann::json j = EgoMotionDiagnosisToJson(d);
  EXPECT_EQ(j.at("rpe").size(), 6u);
  EXPECT_EQ(j.at("sensor"), "ideal");

  // Without the detections folder: the truth's plane.
  EgoMotionDiagnosisOptions short_run;
  short_run.max_frames = 10;
  short_run.truth_depth = false;
  const EgoMotionDiagnosis t = DiagnoseEgoMotion(run.sequence_dir, "", short_run);
  EXPECT_EQ(t.plane_source, "truth");
  EXPECT_EQ(t.rows.size(), 3u);
  EXPECT_FALSE(t.ttc);
}

TEST(EgoMotionDiagnosis, RefusesBadOptionsAndMissingFolders) {
  EgoMotionDiagnosisOptions bad;
  bad.rpe_delta_s = 0;
  std::string why;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_THROW(DiagnoseEgoMotion("/nonexistent", "", bad), core::InputError);
  EXPECT_THROW(DiagnoseEgoMotion("/nonexistent/sequence", "", EgoMotionDiagnosisOptions()), core::InputError);
}

}  // namespace
}  // namespace wheelsight::eval
