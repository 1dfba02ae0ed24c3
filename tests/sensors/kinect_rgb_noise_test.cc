// RGB noise (kinect_rgb_noise.h): the AVX2 path gives the same bytes as the
// scalar reference on rendered RGB frames of suite scenes (row tails
// included), with the default and a strong noise (many values clamped).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <string>

#include "scenes/scene_loader.h"
#include "sensors/kinect_analytic_cells.h"
#include "sensors/kinect_rgb_noise.h"
#include "sensors/kinect_v1.h"
#include "sim/raycaster.h"
#include "sim/trajectory.h"

namespace wheelsight::sensors {
namespace {

TEST(KinectRgbNoise, Avx2MatchesScalarBitForBitOnRenderedFrames) {
  const std::string dir = std::string(WS_SOURCE_DIR) + "/scenes/suite/";
  if (!std::filesystem::exists(dir + "corridor.gltf")) GTEST_SKIP() << "scenes/suite not found in " << dir;
  if (!CpuHasAvx2()) GTEST_SKIP() << "this CPU has no AVX2: only the scalar noise path runs here";
  const NormalTable& normals = NormalTable::Get();
  long channels = 0, changed = 0, clamped = 0;
  for (const char* name : {"corridor", "clutter"}) {
    const scenes::Scene scene = scenes::LoadScene(dir + name + ".gltf");
    const sim::Trajectory trajectory = sim::LoadTrajectory(dir + name + ".traj.json");
    const sim::RayCaster caster(scene);
    const KinectCalibration cal = ParseKinectOptions({}).calibration;
    sim::RenderOptions ro;
    ro.skip_transparent = true;
    ro.buffers = 0;
    sim::RenderBuffers b;
    caster.Render(cal.rgb_camera, trajectory.WorldFromCamera(trajectory.StartTime()) * cal.DepthFromColor(), ro, &b);
    const cv::Mat clean = b.color_bgr;
    for (double read_noise : {1.5, 40.0}) {
      std::array<float, 256> sigma;
      for (int value = 0; value < 256; ++value) {
        sigma[value] = std::sqrt(static_cast<float>(read_noise * read_noise) + static_cast<float>(value) * 0.25f);
      }
      const uint64_t key = StreamKey(7, 2, 3);
      for (int width : {clean.cols, clean.cols - 3}) {
        cv::Mat a = clean.clone(), c = clean.clone();
        for (int v = 0; v < clean.rows; ++v) {
          AddRgbNoiseRow(a.ptr<uint8_t>(v), width, v, key, normals, sigma.data(), false);
          AddRgbNoiseRow(c.ptr<uint8_t>(v), width, v, key, normals, sigma.data(), true);
        }
        ASSERT_EQ(cv::norm(a, c, cv::NORM_INF), 0) << name << " read noise " << read_noise << " width " << width;
        for (int v = 0; v < clean.rows; ++v) {
          for (int k = 0; k < 3 * width; ++k) {
            ++channels;
            changed += a.ptr<uint8_t>(v)[k] != clean.ptr<uint8_t>(v)[k];
            clamped += a.ptr<uint8_t>(v)[k] == 0 || a.ptr<uint8_t>(v)[k] == 255;
          }
        }
      }
    }
  }
  EXPECT_GT(changed, channels / 4);  // the noise is there...
  EXPECT_GT(clamped, 1000);          // ...and the clamps are exercised
}

}  // namespace
}  // namespace wheelsight::sensors
