// The ego-motion diagnosis (eval/ego_motion_diagnosis.h) on a short run
// through the ideal sensor, whose depth is the truth: the "sensor" and
// "truth" rows must then agree, the depth error at the tracked points must
// be the PNG quantisation only, and the RPE of the sound estimators tiny.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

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


TEST(EgoMotionDiagnosis, DepthErrorStatisticsOfKnownErrors) {
  // |errors| sorted 0.01 0.02 0.06 0.10: median (type 7) 0.04, p90 0.06 + 0.7 * 0.04.
  const DepthErrorStats s = SummarizeDepthErrors("cleaned", {0.01, -0.02, 0.06, -0.10}, {0.01, 0.05, 0.02, 0.03});
  EXPECT_EQ(s.depth, "cleaned");
  EXPECT_EQ(s.points, 4);
  EXPECT_NEAR(s.median_abs_m, 0.04, 1e-12);
  EXPECT_NEAR(s.p90_abs_m, 0.088, 1e-12);
  EXPECT_NEAR(s.mean_signed_m, -0.0125, 1e-12);
  EXPECT_EQ(s.fraction_over_5cm, 0.5);  // 0.06 and 0.10
  EXPECT_NEAR(s.median_relative, 0.025, 1e-12);

  const DepthErrorStats none = SummarizeDepthErrors("sensor", {}, {});
  EXPECT_EQ(none.depth, "sensor");
  EXPECT_EQ(none.points, 0);
  EXPECT_EQ(none.median_abs_m, 0.0);
  EXPECT_EQ(none.fraction_over_5cm, 0.0);
}

TEST(EgoMotionDiagnosis, TimeToContactStatisticsOfKnownErrors) {
  const TtcStats t = SummarizeTimeToContact(5, 3, {0.1, 0.3, 0.2});
  EXPECT_EQ(t.frames, 5);
  EXPECT_EQ(t.reported, 3);
  ASSERT_TRUE(t.median_relative_error && t.p90_relative_error && t.max_relative_error);
  EXPECT_NEAR(*t.median_relative_error, 0.2, 1e-12);
  EXPECT_NEAR(*t.p90_relative_error, 0.28, 1e-12);  // 0.2 + 0.8 * 0.1
  EXPECT_EQ(*t.max_relative_error, 0.3);

  const TtcStats none = SummarizeTimeToContact(2, 0, {});
  EXPECT_EQ(none.frames, 2);
  EXPECT_EQ(none.reported, 0);
  EXPECT_FALSE(none.median_relative_error || none.p90_relative_error || none.max_relative_error);
}

// A level camera 0.9 m above the floor (normal (0, -1, 0): floor x = cam x,
// floor z = cam z), 2 m from the nearest obstacle.
GroundTruthFrame LevelTruth() {
  GroundTruthFrame truth;
  truth.floor_normal_in_cam = Eigen::Vector3d(0, -1, 0);
  truth.floor_offset_m = 0.9;
  truth.camera_height_m = 0.9;
  truth.nearest_obstacle_m = 2.0;
  return truth;
}

core::Rigid3d At(const Eigen::Vector3d& position, const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity()) {
  core::Rigid3d pose = core::Rigid3d::Identity();
  pose.linear() = rotation;
  pose.translation() = position;
  return pose;
}

TEST(EgoMotionDiagnosis, TrueTimeToContactIsDistanceOverClosingSpeed) {
  GroundTruthFrame truth = LevelTruth();
  // 0.2 m along the optical axis in 0.2 s: 1 m/s straight at it.
  const core::Rigid3d now = At({0, 0, 0.1}), before = At({0, 0, 0}), after = At({0, 0, 0.2});
  const std::optional<double> ahead = TrueTimeToContactS(truth, now, before, after, 0.2, 0.2);
  ASSERT_TRUE(ahead);
  EXPECT_NEAR(*ahead, 2.0, 1e-12);

  // The obstacle 45 degrees to the right: 1 / sqrt(2) m/s of the motion closes on it.
  truth.nearest_obstacle_in_floor = Eigen::Vector3d(1.0, 0.5, 1.0);
  const std::optional<double> diagonal = TrueTimeToContactS(truth, now, before, after, 0.2, 0.2);
  ASSERT_TRUE(diagonal);
  EXPECT_NEAR(*diagonal, 2.0 * std::sqrt(2.0), 1e-12);

  // Closing at 1 / sqrt(2) m/s is below a 0.8 m/s minimum; backing away never closes.
  EXPECT_FALSE(TrueTimeToContactS(truth, now, before, after, 0.2, 0.8));
  EXPECT_FALSE(TrueTimeToContactS(truth, now, after, before, 0.2, 0.2));
  truth.nearest_obstacle_m.reset();
  EXPECT_FALSE(TrueTimeToContactS(truth, now, before, after, 0.2, 0.2));
}

TEST(EgoMotionDiagnosis, TrueTimeToContactTakesTheVelocityIntoTheCamera) {
  const GroundTruthFrame truth = LevelTruth();
  // The camera looks along world +x (its z axis turned 90 degrees about y).
  const Eigen::Matrix3d world_from_cam = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  // Along world x is straight ahead: 0.5 m/s, 4 s.
  const std::optional<double> ahead = TrueTimeToContactS(truth, At({0.05, 0, 0}, world_from_cam),
                                                         At({0, 0, 0}, world_from_cam), At({0.1, 0, 0}, world_from_cam),
                                                         0.2, 0.2);
  ASSERT_TRUE(ahead);
  EXPECT_NEAR(*ahead, 4.0, 1e-12);
  // Along world z is sideways for this camera: no closing speed.
  EXPECT_FALSE(TrueTimeToContactS(truth, At({0, 0, 0.05}, world_from_cam), At({0, 0, 0}, world_from_cam),
                                  At({0, 0, 0.1}, world_from_cam), 0.2, 0.2));
}

}  // namespace
}  // namespace wheelsight::eval
