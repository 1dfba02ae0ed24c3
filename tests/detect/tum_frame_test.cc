// The real Kinect frame (TUM RGB-D, ../shared/realdata/tum_desk_frame): the
// detected ground covers the visible floor and none of the desk, the chairs
// or the partition. Labels are polygons drawn by hand on rgb.png.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/image_io.h"
#include "core/sequence.h"
#include "detect/pipeline.h"
#include "tests/detect/preset_for.h"

namespace wheelsight::detect {
namespace {

const std::string kDir = std::string(WS_REALDATA_DIR) + "/tum_desk_frame";

core::Frame LoadTumFrame() {
  core::Frame frame;
  frame.sensor = "tum";
  frame.depth_camera = core::PinholeCamera{};  // TUM defaults: 640x480, 525, 525, 319.5, 239.5
  frame.depth_model = core::TumDepthModel(frame.depth_camera.fx);
  frame.color_camera = frame.depth_camera;
  const cv::Mat raw = core::ReadImage(kDir + "/depth.png");
  raw.convertTo(frame.depth_m, CV_32F, 1.0 / core::kTumDepthScale);
  frame.color_bgr = core::ReadImage(kDir + "/rgb.png");
  return frame;
}

// Hand labels on rgb.png (640x480). Floor: clearly visible floor in front of
// the desk, away from chair legs and desk legs. Non-floor: cores of the
// desk top, the partition with the cabinet, the two chairs' seats and backs
// (kept 5-10 px inside each outline: the TUM depth is registered to the
// colour image only to a few pixels). Thin parts (chair and desk legs) are
// left out: at 2-3 m they are narrower than that registration error.
const std::vector<std::vector<cv::Point>> kFloor = {
    {{250, 380}, {370, 380}, {370, 460}, {250, 460}},   // between the chairs, below the desk legs
    {{240, 310}, {308, 310}, {308, 375}, {240, 375}},   // between the left chair and the desk leg
    {{240, 440}, {600, 440}, {600, 462}, {240, 462}},   // the front strip
    {{530, 390}, {600, 390}, {600, 460}, {530, 460}},   // right, below the desk leg
    {{585, 300}, {600, 300}, {600, 390}, {585, 390}},   // right edge
};
const std::vector<std::vector<cv::Point>> kDesk = {{{45, 195}, {615, 195}, {620, 245}, {40, 240}}};
const std::vector<std::vector<cv::Point>> kPartition = {
    {{55, 15}, {575, 15}, {575, 165}, {320, 170}, {315, 190}, {90, 190}, {60, 180}}};
const std::vector<std::vector<cv::Point>> kChairs = {
    {{35, 290}, {105, 288}, {185, 325}, {172, 372}, {100, 380}, {45, 350}},  // left chair seat and back
    {{415, 245}, {518, 243}, {508, 292}, {418, 292}},                         // yellow chair back and seat
    {{467, 302}, {479, 302}, {479, 328}, {467, 328}},                         // its post
};

cv::Mat Polygons(const std::vector<std::vector<cv::Point>>& polygons) {
  cv::Mat mask = cv::Mat::zeros(480, 640, CV_8U);
  cv::fillPoly(mask, polygons, cv::Scalar(255));
  return mask;
}

TEST(TumDeskFrame, GroundCoversTheFloorAndNoneOfTheFurniture) {
  if (!std::filesystem::exists(kDir + "/depth.png")) GTEST_SKIP() << "real data absent: " << kDir;
  const core::Frame frame = LoadTumFrame();
  Pipeline pipeline(PresetFor("tum"));
  const Detections d = pipeline.Process(frame);
  cv::imwrite(::testing::TempDir() + "wheelsight_tum_overlay.png",
              RenderOverlay(frame.color_bgr, d.ground_mask, pipeline.last().obstacles.obstacle_mask));
  if (!d.top_down.empty()) cv::imwrite(::testing::TempDir() + "wheelsight_tum_topdown.png", d.top_down);
  ASSERT_TRUE(d.ground_plane) << pipeline.last().ground_plane.failure;
  if (std::getenv("WS_DEBUG_TUM")) {
    cv::Mat labels = frame.color_bgr.clone();
    cv::polylines(labels, kFloor, true, cv::Scalar(0, 255, 0), 2);
    cv::polylines(labels, kDesk, true, cv::Scalar(0, 0, 255), 2);
    cv::polylines(labels, kPartition, true, cv::Scalar(255, 0, 0), 2);
    cv::polylines(labels, kChairs, true, cv::Scalar(0, 255, 255), 2);
    cv::imwrite(::testing::TempDir() + "wheelsight_tum_labels.png", labels);
    cv::Mat overlay = RenderOverlay(frame.color_bgr, d.ground_mask, pipeline.last().obstacles.obstacle_mask), crop;
    cv::polylines(overlay, kChairs, true, cv::Scalar(0, 255, 255), 1);
    cv::resize(overlay(cv::Rect(0, 230, 560, 170)), crop, cv::Size(), 2, 2, cv::INTER_NEAREST);
    cv::imwrite(::testing::TempDir() + "wheelsight_tum_crop.png", crop);
    cv::Mat h(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) {
        const float y = pipeline.last().points_in_floor.at<cv::Vec3f>(v, u)[1];
        if (!(y == y)) continue;
        const int cm = static_cast<int>(std::abs(y) * 100);
        h.at<cv::Vec3b>(v, u) = y < 0 ? cv::Vec3b(255, 0, 0) : cv::Vec3b(0, 0, 0);
        if (std::abs(y) < 0.10) h.at<cv::Vec3b>(v, u) = cv::Vec3b(0, 255 - cm * 25, cm * 25);
      }
    cv::imwrite(::testing::TempDir() + "wheelsight_tum_height.png", h);
  }
  auto fraction = [&](const std::vector<std::vector<cv::Point>>& polygons) {
    const cv::Mat label = Polygons(polygons);
    cv::Mat both;
    cv::bitwise_and(label, d.ground_mask, both);
    return static_cast<double>(cv::countNonZero(both)) / cv::countNonZero(label);
  };
  const double floor = fraction(kFloor), desk = fraction(kDesk), partition = fraction(kPartition),
               chairs = fraction(kChairs);
  std::printf("TUM ground: floor covered %.4f, desk %.4f, partition %.4f, chairs %.4f\n", floor, desk, partition,
              chairs);
  EXPECT_GE(floor, 0.97);
  EXPECT_LE(desk, 0.001);
  EXPECT_LE(partition, 0.001);
  EXPECT_LE(chairs, 0.001);
  std::printf("TUM plane: height %.3f m pitch %.2f roll %.2f inliers %d\n", d.ground_plane->camera_height_m,
              d.ground_plane->pitch_deg, d.ground_plane->roll_deg, d.ground_plane->inliers);
}

}  // namespace
}  // namespace wheelsight::detect
