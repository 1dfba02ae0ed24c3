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

// How far the floor is read at grazing incidence: the real NYU basement
// frame (concrete floor through a doorway) against the simulated sensor on
// a floor plane at the same height and tilt, and at the suite's mount
// (0.9 m high, pitched 20 deg down), measured by the same code.
TEST(KinectRealData, FloorRangeOfRealFrameAndOfSimulatedFloorAtTheSameMount) {
  const std::string dir = std::string(WS_REALDATA_DIR) + "/nyu_basement_kinect";
  if (!std::filesystem::exists(dir + "/INDEX.txt")) GTEST_SKIP() << "realdata absent: " << dir;
  const std::vector<std::string> frames = DepthFrames(dir);
  ASSERT_EQ(frames.size(), 1u);
  const cv::Mat raw = core::ReadFakenectPgm(frames.front());
  cv::Mat depth(raw.size(), CV_32F);
  for (int v = 0; v < raw.rows; ++v)
    for (int u = 0; u < raw.cols; ++u)  // that device's own fit, not our calibration
      depth.at<float>(v, u) = static_cast<float>(OpenKinectRawToDepthM(raw.at<uint16_t>(v, u)));
  const KinectCalibration cal;
  const FloorRange real = MeasureFloorRange(depth, cal.ir_camera);
  std::printf("[kinect] floor range, real NYU frame: camera %.2f m high, axis %.1f deg below the horizon, "
              "floor read to p99 %.2f m (max %.2f m, %d px), grazing %.1f deg there\n",
              real.height_m, real.axis_below_horizon_deg, real.depth_p99_m, real.depth_max_m, real.inliers,
              real.grazing_deg_at_p99);
  EXPECT_GT(real.inliers, 50000);
  EXPECT_NEAR(real.height_m, 1.35, 0.1);
  EXPECT_GT(real.depth_p99_m, 6.0);  // the floor of the second room, ~6.7 m away

  const Eigen::Vector3d suite_normal(0, -std::cos(20 * M_PI / 180), -std::sin(20 * M_PI / 180));
  for (const char* mode : {"physical", "analytic"}) {
    const KinectV1Sensor sensor(ParseKinectOptions({{"mode", mode}}));
    struct Mount {
      const char* name;
      Eigen::Vector3d normal;
      double height_m;
    };
    for (const Mount& mount : {Mount{"NYU mount", real.normal_in_cam, real.height_m},
                               Mount{"suite mount", suite_normal, 0.9}}) {
      // Floor tiles of the scene builder: ir_albedo 0.507.
      const IrGeometry floor = IrGeometry::Plane(cal.ir_camera, mount.normal, -mount.height_m, 0.507f);
      const FloorRange sim = MeasureFloorRange(sensor.FromGeometry(floor, 3, 0).depth_m, cal.ir_camera);
      std::printf("[kinect] floor range, simulated %s, %s (%.2f m, %.1f deg): p99 %.2f m, max %.2f m, grazing %.1f deg\n",
                  mode, mount.name, sim.height_m, sim.axis_below_horizon_deg, sim.depth_p99_m, sim.depth_max_m,
                  sim.grazing_deg_at_p99);
      EXPECT_NEAR(sim.height_m, mount.height_m, 0.05) << mode << " " << mount.name;
      // The real sensor reads the floor to ~6.7 m (where the second room
      // ends: a lower bound of its reach); the model must not fall short of
      // it by more than 20% at the same mount, nor lose the floor before 4 m
      // at the suite mount (docs/sensors/kinect.md, "Floor range").
      if (std::string(mount.name) == "NYU mount") {
        EXPECT_GT(sim.depth_p99_m, 0.8 * real.depth_p99_m) << mode;
      } else {
        EXPECT_GT(sim.depth_p99_m, 4.0) << mode;
      }
    }
  }
}

}  // namespace
}  // namespace wheelsight::sensors
