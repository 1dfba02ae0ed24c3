// The Bumblebee2 model on scenes built in code with exact answers: a
// textured wall at 2.5 m, a white corridor, a box in front of a wall.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "sensors/bumblebee2.h"
#include "sensors/sensor.h"
#include "sim/raycaster.h"
#include "tests/sensors/bumblebee2_test_scenes.h"

namespace wheelsight::sensors {
namespace {

core::Frame CaptureOnce(const sim::RayCaster& caster, const nlohmann::json& options, uint64_t seed = 1,
                        int64_t frame_index = 0) {
  std::unique_ptr<Sensor> sensor = MakeSensor("bumblebee2", options);
  CaptureContext context;
  context.caster = &caster;
  context.world_from_rig = testing::LookAlongZ(1.0);
  context.seed = seed;
  context.frame_index = frame_index;
  return sensor->Capture(context);
}

struct PlaneFit {
  double rms_px = 0;      // residual spread about the fitted plane d = a u + b v + c
  double center_px = 0;   // fitted disparity at the principal point
  double density = 0;     // matched fraction of the region
};

PlaneFit FitDisparityPlane(const cv::Mat& d, const cv::Rect& region) {
  std::vector<Eigen::Vector3d> rows;
  std::vector<double> values;
  for (int v = region.y; v < region.y + region.height; ++v) {
    for (int u = region.x; u < region.x + region.width; ++u) {
      const float x = d.at<float>(v, u);
      if (x > 0) rows.emplace_back(u, v, 1.0), values.push_back(x);
    }
  }
  PlaneFit fit;
  fit.density = static_cast<double>(values.size()) / region.area();
  if (values.size() < 3) return fit;
  Eigen::MatrixXd a(values.size(), 3);
  Eigen::VectorXd b(values.size());
  for (size_t i = 0; i < values.size(); ++i) a.row(i) = rows[i].transpose(), b(i) = values[i];
  const Eigen::Vector3d p = a.colPivHouseholderQr().solve(b);
  fit.rms_px = std::sqrt((b - a * p).squaredNorm() / values.size());
  fit.center_px = p(0) * 0.5 * (d.cols - 1) + p(1) * 0.5 * (d.rows - 1) + p(2);
  return fit;
}

// The region right of the disparity search's dead band (StereoBM leaves the
// first num_disparities columns unmatched, as Triclops does), off the borders.
cv::Rect Inner(const core::Frame& f) { return cv::Rect(150, 40, f.disparity_px.cols - 190, f.disparity_px.rows - 80); }

TEST(Bumblebee2Scene, TexturedWallAt2p5mHasSubpixelSpreadAndUnbiasedDepth) {
  const scenes::Scene scene = testing::WallScene(2.5, true);
  const sim::RayCaster caster(scene);
  for (const std::string mode : {"physical", "analytic"}) {
    const core::Frame f = CaptureOnce(caster, {{"mode", mode}});
    ASSERT_EQ(f.left.type(), CV_8UC1);
    ASSERT_EQ(f.disparity_px.type(), CV_32FC1);
    const PlaneFit fit = FitDisparityPlane(f.disparity_px, Inner(f));
    const double fb = f.depth_camera.fx * f.baseline_m;
    const double depth_bias = fb / fit.center_px / 2.5 - 1.0;
    std::printf("[ wall 2.5 m %s ] spread %.3f px, depth bias %.3f %%, density %.3f\n", mode.c_str(), fit.rms_px,
                100 * depth_bias, fit.density);
    EXPECT_GT(fit.density, 0.9) << mode;
    EXPECT_GE(fit.rms_px, 0.05) << mode;
    EXPECT_LE(fit.rms_px, 0.2) << mode;
    EXPECT_LT(std::abs(depth_bias), 0.01) << mode;
    // depth_m = f B / d where matched.
    const int u = 320, v = 240;
    ASSERT_GT(f.disparity_px.at<float>(v, u), 0);
    EXPECT_NEAR(f.depth_m.at<float>(v, u), fb / f.disparity_px.at<float>(v, u), 1e-4);
    EXPECT_NEAR(f.depth_m.at<float>(v, u), 2.5, 0.05);
  }
}

TEST(Bumblebee2Scene, WhiteCorridorWallsMostlyHaveNoMatch) {
  const scenes::Scene scene = testing::WhiteCorridor();
  const sim::RayCaster caster(scene);
  const core::Frame f = CaptureOnce(caster, nlohmann::json::object());
  std::unique_ptr<Sensor> sensor = MakeSensor("bumblebee2", nlohmann::json::object());
  const sim::RenderBuffers truth = caster.Render(sensor->DepthCamera(), testing::LookAlongZ(1.0));
  const cv::Mat wall = truth.class_id == static_cast<int>(scenes::SemanticClass::kWall);
  const int wall_pixels = cv::countNonZero(wall);
  const int matched = cv::countNonZero(wall & (f.disparity_px > 0));
  const double fraction = static_cast<double>(matched) / wall_pixels;
  std::printf("[ white corridor ] wall pixels matched: %.3f (%d of %d); whole image %.3f\n", fraction, matched,
              wall_pixels, cv::countNonZero(f.disparity_px > 0) / static_cast<double>(f.disparity_px.total()));
  EXPECT_GT(wall_pixels, 50000);
  EXPECT_LT(fraction, 0.15);
}

TEST(Bumblebee2Scene, OcclusionBandLeftOfABoxHasThePredictedWidth) {
  scenes::Scene scene = testing::WallScene(3.0, true);
  testing::AddBox(&scene, {-0.3f, 0.5f, 1.5f}, {0.3f, 1.5f, 1.8f}, 2, 0);
  const sim::RayCaster caster(scene);
  for (const std::string mode : {"physical", "analytic"}) {
    const core::Frame f = CaptureOnce(caster, {{"mode", mode}});
    const double fb = f.depth_camera.fx * f.baseline_m;
    const double d_box = fb / 1.5, d_wall = fb / 3.0, predicted = d_box - d_wall;
    // The box's image-left edge (world x = +0.3 is image left: x_cam = -x_world).
    const int edge = static_cast<int>(std::lround(f.depth_camera.cx - f.depth_camera.fx * 0.3 / 1.5));
    std::vector<int> widths;
    for (int v = 190; v <= 290; v += 4) {
      const float* d = f.disparity_px.ptr<float>(v);
      int first_box = -1, last_wall = -1;
      for (int u = edge - 30; u < edge + 15 && first_box < 0; ++u) {
        if (std::abs(d[u] - d_box) < 1.5) first_box = u;
      }
      for (int u = first_box - 1; first_box > 0 && u > first_box - 80 && last_wall < 0; --u) {
        if (std::abs(d[u] - d_wall) < 1.5) last_wall = u;
      }
      if (first_box > 0 && last_wall > 0) widths.push_back(first_box - last_wall - 1);
    }
    ASSERT_GE(widths.size(), 20u) << mode;
    std::nth_element(widths.begin(), widths.begin() + widths.size() / 2, widths.end());
    const int median = widths[widths.size() / 2];
    std::printf("[ occlusion %s ] band %d px, predicted %.2f px\n", mode.c_str(), median, predicted);
    EXPECT_NEAR(median, predicted, 2.0) << mode;
  }
}

TEST(Bumblebee2Scene, NoiselessImagesAreTheRenderAndNoiseIsSeeded) {
  const scenes::Scene scene = testing::WallScene(2.5, true);
  const sim::RayCaster caster(scene);
  const nlohmann::json small = {{"width", 320}, {"height", 240}, {"num_disparities", 32}};
  nlohmann::json ideal = small;
  ideal["image_noise"] = 0, ideal["exposure"] = 1.0, ideal["gain_db"] = 0.0;
  const core::Frame f = CaptureOnce(caster, ideal);
  std::unique_ptr<Sensor> sensor = MakeSensor("bumblebee2", small);
  const sim::RenderBuffers render = caster.Render(sensor->DepthCamera(), testing::LookAlongZ(1.0));
  EXPECT_EQ(cv::norm(f.color_bgr, render.color_bgr, cv::NORM_INF), 0.0);
  const core::Frame a = CaptureOnce(caster, small, 5, 3), b = CaptureOnce(caster, small, 5, 3),
                    c = CaptureOnce(caster, small, 5, 4);
  EXPECT_EQ(cv::norm(a.left, b.left, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.disparity_px, b.disparity_px, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.left, c.left, cv::NORM_L1), 0.0);
  // Noise at mid grey is a few grey levels (photon + read noise at 12 dB).
  cv::Mat diff;
  cv::absdiff(a.left, f.left, diff);
  const double mean_abs = cv::mean(diff)[0];
  EXPECT_GT(mean_abs, 0.5);
  EXPECT_LT(mean_abs, 6.0);
}

TEST(Bumblebee2Scene, LensDistortionIsRenderedAndRectifiedAway) {
  const scenes::Scene scene = testing::WallScene(2.5, true);
  const sim::RayCaster caster(scene);
  const core::Frame f = CaptureOnce(caster, {{"k1", -0.2}, {"k2", 0.05}});
  const PlaneFit fit = FitDisparityPlane(f.disparity_px, Inner(f));
  const double fb = f.depth_camera.fx * f.baseline_m;
  std::printf("[ distorted lens, rectified ] spread %.3f px, depth %.4f m, density %.3f\n", fit.rms_px,
              fb / fit.center_px, fit.density);
  EXPECT_GT(fit.density, 0.85);
  EXPECT_LT(fit.rms_px, 0.2);
  EXPECT_NEAR(fb / fit.center_px, 2.5, 0.025);
}

TEST(Bumblebee2Scene, MotionBlurSmearsAlongTheMotion) {
  const scenes::Scene scene = testing::WallScene(2.5, true);
  const sim::RayCaster caster(scene);
  std::unique_ptr<Sensor> sensor =
      MakeSensor("bumblebee2", {{"width", 320}, {"height", 240}, {"num_disparities", 32}, {"image_noise", 0},
                                {"motion_blur_samples", 5}, {"shutter_s", 0.03}});
  CaptureContext context;
  context.caster = &caster;
  context.world_from_rig = testing::LookAlongZ(1.0);
  const core::Frame still = sensor->Capture(context);
  context.velocity_in_world = Eigen::Vector3d(1.0, 0, 0);  // 3 cm over the shutter ~ 3 px at 2.5 m
  const core::Frame moving = sensor->Capture(context);
  auto gradient_energy = [](const cv::Mat& image, int dx, int dy) {
    cv::Mat g;
    cv::Sobel(image, g, CV_32F, dx, dy, 3);
    return cv::norm(g, cv::NORM_L2SQR);
  };
  // Horizontal motion removes horizontal detail much more than vertical.
  const double x_ratio = gradient_energy(moving.left, 1, 0) / gradient_energy(still.left, 1, 0);
  const double y_ratio = gradient_energy(moving.left, 0, 1) / gradient_energy(still.left, 0, 1);
  std::printf("[ motion blur ] gradient energy kept: x %.2f, y %.2f\n", x_ratio, y_ratio);
  EXPECT_LT(x_ratio, 0.8 * y_ratio);
  EXPECT_LT(y_ratio, 1.0);
}

}  // namespace
}  // namespace wheelsight::sensors
