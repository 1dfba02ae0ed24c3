// The plane bench on constructed data and on an ideal-sensor corridor: our
// RANSAC's plane against the exact floor, and the exported clouds byte for byte.
#include "eval/plane_bench.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/check.h"
#include "core/sequence.h"
#include "sensors/simulate.h"
#include "sim/trajectory.h"
#include "tests/eval/run_test_util.h"

namespace wheelsight::eval {
namespace {

using testing_util::FreshDir;
using testing_util::ReadFile;
using testing_util::WriteSmallScene;

TEST(PlaneBench, NormalAngleIgnoresSignAndScale) {
  EXPECT_NEAR(NormalAngleDeg(Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, 2, 0)), 0.0, 1e-9);
  EXPECT_NEAR(NormalAngleDeg(Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(1, 1, 0)), 45.0, 1e-9);
  EXPECT_NEAR(NormalAngleDeg(Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(1, 0, 0)), 90.0, 1e-9);
}

TEST(PlaneBench, GridCloudTakesEveryStrideThPixelInRange) {
  core::PinholeCamera camera;
  camera.width = 8;
  camera.height = 8;
  camera.fx = camera.fy = 10.0;
  camera.cx = camera.cy = 3.5;
  const detect::RayTable rays(camera);
  cv::Mat depth(8, 8, CV_32F, cv::Scalar(2.0f));
  depth.at<float>(4, 4) = 0.0f;     // on the grid, no reading
  depth.at<float>(0, 4) = 9.0f;     // on the grid, beyond max_depth_m
  depth.at<float>(1, 1) = 0.0f;     // off the grid: irrelevant
  detect::GroundPlaneOptions options;
  options.grid_stride_px = 4;
  options.max_depth_m = 5.0;
  const cv::Mat cloud = GridCloud(depth, rays, options);
  ASSERT_EQ(cloud.rows, 2);          // (0,0) and (4,0) in (u, v)
  const cv::Vec3f p = cloud.at<cv::Vec3f>(0), q = cloud.at<cv::Vec3f>(1);
  EXPECT_NEAR(p[0], (0 - 3.5) / 10.0 * 2.0, 1e-6);
  EXPECT_NEAR(p[1], (0 - 3.5) / 10.0 * 2.0, 1e-6);
  EXPECT_NEAR(p[2], 2.0, 1e-6);
  EXPECT_NEAR(q[0], (0 - 3.5) / 10.0 * 2.0, 1e-6);  // u = 0, v = 4
  EXPECT_NEAR(q[1], (4 - 3.5) / 10.0 * 2.0, 1e-6);
}

TEST(PlaneBench, NpyHeaderIsAlignedAndDataIsTheCloud) {
  const std::string dir = FreshDir("npy");
  cv::Mat cloud(3, 1, CV_32FC3);
  for (int i = 0; i < 3; ++i) cloud.at<cv::Vec3f>(i) = cv::Vec3f(i + 0.5f, -1.0f * i, 2.0f);
  WriteNpyPoints(cloud, dir + "/a.npy");
  const std::string bytes = ReadFile(dir + "/a.npy");
  ASSERT_EQ(bytes.compare(0, 8, std::string("\x93NUMPY\x01\x00", 8)), 0);
  const size_t header_len = static_cast<uint8_t>(bytes[8]) | (static_cast<uint8_t>(bytes[9]) << 8);
  EXPECT_EQ((10 + header_len) % 64, 0u);
  const std::string header = bytes.substr(10, header_len);
  EXPECT_NE(header.find("'descr': '<f4'"), std::string::npos) << header;
  EXPECT_NE(header.find("'shape': (3, 3)"), std::string::npos) << header;
  EXPECT_EQ(header.back(), '\n');
  ASSERT_EQ(bytes.size(), 10 + header_len + 3 * 3 * 4);
  float values[9];
  std::memcpy(values, bytes.data() + 10 + header_len, sizeof(values));
  EXPECT_EQ(values[3], 1.5f);
  EXPECT_EQ(values[4], -1.0f);
  EXPECT_EQ(values[8], 2.0f);
}

class PlaneBenchRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = FreshDir("plane_bench");
    const auto scene = WriteSmallScene(dir_, "corridor", scenes::SceneType::kCorridor);
    sensors::SimulateOptions sim;
    sim.sensor = "ideal";
    sim.max_frames = 3;
    sensors::Simulate(sim::LoadTrajectory(scene.trajectory_path), sim, dir_ + "/seq");
  }
  static std::string dir_;
};
std::string PlaneBenchRun::dir_;

TEST_F(PlaneBenchRun, IdealDepthGivesTheExactFloorAndTheExportMatches) {
  PlaneBenchOptions options;
  options.repeats = 1;
  const PlaneBenchResult r = RunPlaneBench(dir_ + "/seq", options);
  ASSERT_EQ(r.frames.size(), 3u);
  EXPECT_EQ(r.summary.frames_floor_in_view, 3);
  EXPECT_EQ(r.summary.planes_on_floor_frames, 3);
  EXPECT_EQ(r.summary.planes_without_floor, 0);
  for (const PlaneBenchFrame& f : r.frames) {
    ASSERT_TRUE(f.angle_error_deg && f.offset_error_m) << f.index;
    // Ideal depth: exact up to float rounding; the fit's least squares on the inliers.
    EXPECT_LT(*f.angle_error_deg, 0.1) << f.index;
    EXPECT_LT(*f.offset_error_m, 0.002) << f.index;
    EXPECT_GT(f.cloud_points, 1000);
    EXPECT_GT(f.iterations, 0);
  }
  ASSERT_TRUE(r.summary.angle_error_max_deg);
  EXPECT_LT(*r.summary.angle_error_max_deg, 0.1);

  ExportPlaneBench(r, dir_ + "/export");
  const nlohmann::json j = nlohmann::json::parse(ReadFile(dir_ + "/export/plane_bench.json"));
  ASSERT_EQ(j["frames"].size(), 3u);
  EXPECT_EQ(j["options"]["inlier_threshold_m"].get<double>(), r.ground_plane.inlier_threshold_m);
  EXPECT_EQ(j["options"]["max_iterations"].get<int>(), r.ground_plane.ransac.max_iterations);
  for (size_t k = 0; k < 3; ++k) {
    const std::string file = dir_ + "/export/" + j["frames"][k]["cloud"].get<std::string>();
    const std::string bytes = ReadFile(file);
    const size_t header_len = static_cast<uint8_t>(bytes[8]) | (static_cast<uint8_t>(bytes[9]) << 8);
    ASSERT_EQ(bytes.size(), 10 + header_len + static_cast<size_t>(r.frames[k].cloud_points) * 12) << file;
    EXPECT_EQ(std::memcmp(bytes.data() + 10 + header_len, r.frames[k].cloud.data, bytes.size() - 10 - header_len), 0);
    EXPECT_EQ(j["frames"][k]["cloud_points"].get<int>(), r.frames[k].cloud_points);
  }
}

TEST(PlaneBenchErrors, MissingSequenceIsNamed) {
  try {
    RunPlaneBench("/nonexistent/seq", PlaneBenchOptions{});
    FAIL() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/seq"), std::string::npos) << e.what();
  }
  PlaneBenchOptions bad;
  bad.repeats = 0;
  EXPECT_THROW(RunPlaneBench("/nonexistent/seq", bad), core::InputError);
}

}  // namespace
}  // namespace wheelsight::eval
