// The real Kinect's raw-disparity noise on a plane (realdata/kinect_planes:
// a whiteboard at ~2.7 m, fakenect frames) against the simulated sensor's on
// the same plane, measured by the same code (sensors/kinect_validation.h).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/image_io.h"
#include "sensors/kinect_v1.h"
#include "sensors/kinect_validation.h"

namespace wheelsight::sensors {
namespace {

std::vector<std::string> DepthFrames(const std::string& dir) {
  std::vector<std::string> frames;
  std::ifstream index(dir + "/INDEX.txt");
  std::string line;
  while (std::getline(index, line)) {
    if (line.size() > 2 && line[0] == 'd' && line[1] == '-') frames.push_back(dir + "/" + line);
  }
  return frames;
}

TEST(KinectRealData, PlaneResidualOfRealAndSimulatedFramesAgreeWithinFactorTwo) {
  const std::string dir = std::string(WS_REALDATA_DIR) + "/kinect_planes";
  if (!std::filesystem::exists(dir + "/INDEX.txt")) GTEST_SKIP() << "realdata absent: " << dir;
  const std::vector<std::string> frames = DepthFrames(dir);
  ASSERT_EQ(frames.size(), 6u);
  const cv::Rect roi = CentralRoi(cv::Size(640, 480), 100);

  double real_rms = 0, mean_raw = 0;
  PlaneResidual first;
  for (const std::string& path : frames) {
    const cv::Mat raw = core::ReadFakenectPgm(path);
    const PlaneResidual r = RawDisparityPlaneResidual(raw, roi);
    EXPECT_GT(r.inliers, 0.97 * roi.area()) << path;  // the region is one plane
    real_rms += r.rms / frames.size();
    mean_raw += r.mean / frames.size();
    if (&path == &frames.front()) first = r;
  }

  // The same plane in the simulator: the fitted raw = a + b u + c v becomes
  // 1/z = (doff - raw) / (8 f b), linear in (u, v), hence the plane
  // n . X = 1 with n = (B f, C f, A + B cx + C cy) for 1/z = A + B u + C v.
  const KinectV1Sensor sensor{KinectOptions{}};
  const KinectCalibration& cal = sensor.options().calibration;
  const double k = 1.0 / (cal.raw_per_px * cal.FocalBaseline());
  const double A = (cal.raw_at_infinity - first.a) * k, B = -first.b * k, C = -first.c * k;
  const core::PinholeCamera& cam = cal.ir_camera;
  const Eigen::Vector3d n(B * cam.fx, C * cam.fy, A + B * cam.cx + C * cam.cy);
  const IrGeometry plane = IrGeometry::Plane(cam, n / n.norm(), 1.0 / n.norm(), 0.8f);
  double sim_rms = 0;
  const int sim_frames = 3;
  for (int i = 0; i < sim_frames; ++i) {
    const PlaneResidual r = RawDisparityPlaneResidual(sensor.FromGeometry(plane, 99 + i, i).raw_disparity, roi);
    EXPECT_GT(r.inliers, 0.97 * roi.area());
    sim_rms += r.rms / sim_frames;
  }
  std::printf("[kinect] real frames: central 100x100 raw-disparity residual about a fitted plane %.3f raw units "
              "(mean raw %.1f, z %.2f m); simulated physical sensor on the same plane: %.3f raw units\n",
              real_rms, mean_raw, cal.RawToDepthM(mean_raw), sim_rms);
  EXPECT_GT(real_rms, 0.45);
  EXPECT_LT(real_rms, 0.8);
  EXPECT_GT(sim_rms, real_rms / 2);
  EXPECT_LT(sim_rms, real_rms * 2);
}

}  // namespace
}  // namespace wheelsight::sensors
