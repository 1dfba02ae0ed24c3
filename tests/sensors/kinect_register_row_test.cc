// Registration pass 1 (kinect_register_row.h): the AVX2 path gives the same
// cells and z bits as the scalar (Eigen) reference on the depth of real
// simulated frames (analytic and physical Kinect on suite scenes), including
// the row tails and a calibration with a rotated, shifted RGB camera.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "scenes/scene_loader.h"
#include "sensors/kinect_analytic_cells.h"
#include "sensors/kinect_register_row.h"
#include "sensors/kinect_v1.h"
#include "sim/raycaster.h"
#include "sim/trajectory.h"

namespace wheelsight::sensors {
namespace {

TEST(KinectRegisterRow, Avx2MatchesScalarBitForBitOnSuiteFrames) {
  const std::string dir = std::string(WS_SOURCE_DIR) + "/scenes/suite/";
  if (!std::filesystem::exists(dir + "clutter.gltf")) GTEST_SKIP() << "scenes/suite not found in " << dir;
  if (!CpuHasAvx2()) GTEST_SKIP() << "this CPU has no AVX2: only the scalar registration path runs here";
  const scenes::Scene scene = scenes::LoadScene(dir + "clutter.gltf");
  const sim::Trajectory trajectory = sim::LoadTrajectory(dir + "clutter.traj.json");
  const sim::RayCaster caster(scene);
  long compared = 0, mapped = 0, mismatched = 0;
  for (const char* mode : {"analytic", "physical"}) {
    // The default calibration, and one with the RGB camera 4 cm off in x and y.
    for (int variant = 0; variant < 2; ++variant) {
      nlohmann::json options = {{"mode", mode}, {"render_rgb", false}};
      if (variant == 1) options.update({{"rgb_offset_x_m", 0.04}, {"rgb_offset_y_m", -0.04}, {"rgb_offset_z_m", 0.01}});
      const KinectV1Sensor sensor(ParseKinectOptions(options));
      const KinectCalibration& cal = sensor.options().calibration;
      const double t = trajectory.StartTime() + variant * 0.5 * (trajectory.EndTime() - trajectory.StartTime());
      CaptureContext context;
      context.caster = &caster;
      context.world_from_rig = trajectory.WorldFromCamera(t);
      context.seed = 3;
      context.frame_index = variant;
      const core::Frame frame = sensor.Capture(context);
      const core::Rigid3d color_from_depth = cal.DepthFromColor().inverse();
      RegisterRowParams params;
      params.rotation = color_from_depth.linear();
      params.translation = color_from_depth.translation();
      params.fx = cal.rgb_camera.fx;
      params.fy = cal.rgb_camera.fy;
      params.cx = cal.rgb_camera.cx;
      params.cy = cal.rgb_camera.cy;
      params.width = cal.rgb_camera.width;
      params.height = cal.rgb_camera.height;
      const int w = frame.depth_m.cols;
      for (int v = 0; v < frame.depth_m.rows; ++v) {
        std::vector<float> ray(2 * w);
        for (int u = 0; u < w; ++u) {
          const Eigen::Vector3d r = cal.ir_camera.Unproject(u, v);
          ray[2 * u] = static_cast<float>(r.x());
          ray[2 * u + 1] = static_cast<float>(r.y());
        }
        for (int width : {w, w - 3}) {
          std::vector<int32_t> cell_a(w, 7), cell_b(w, 7);
          std::vector<uint32_t> bits_a(w, 0), bits_b(w, 0);
          int lo_a, hi_a, lo_b, hi_b;
          const float* d = frame.depth_m.ptr<float>(v);
          RegisterRow(params, d, ray.data(), width, cell_a.data(), bits_a.data(), &lo_a, &hi_a, false);
          RegisterRow(params, d, ray.data(), width, cell_b.data(), bits_b.data(), &lo_b, &hi_b, true);
          EXPECT_EQ(lo_a, lo_b) << mode << " row " << v;
          EXPECT_EQ(hi_a, hi_b) << mode << " row " << v;
          for (int u = 0; u < width; ++u) {
            ++compared;
            if (cell_a[u] != cell_b[u] || (cell_a[u] >= 0 && bits_a[u] != bits_b[u])) ++mismatched;
            if (cell_a[u] >= 0) ++mapped;
          }
        }
      }
    }
  }
  EXPECT_EQ(mismatched, 0) << "of " << compared;
  EXPECT_GT(mapped, compared / 4);        // most pixels land in the RGB image...
  EXPECT_LT(mapped, compared - 1000);     // ...and some (no reading, outside) do not
}

}  // namespace
}  // namespace wheelsight::sensors
