// The analytic mode's pass 1 (kinect_analytic_cells.h): the SSE2 and AVX2
// paths give the same bits as the scalar reference on every pixel of real
// rendered frames of the suite scenes, with the validity tests' options varied.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "scenes/scene_loader.h"
#include "sensors/kinect_analytic_cells.h"
#include "sensors/kinect_random.h"
#include "sensors/kinect_v1.h"
#include "sim/raycaster.h"
#include "sim/trajectory.h"

namespace wheelsight::sensors {
namespace {

struct Counts {
  long valid = 0, invalid = 0, mismatched = 0;
};

// Cells of every row (and of each row cut to an odd width, for the tails) by
// `simd`, compared bit for bit with the scalar path.
Counts CompareWithScalar(const IrGeometry& g, const AnalyticCellParams& params, AnalyticSimd simd) {
  Counts c;
  const int w = g.point_in_rig.cols;
  std::vector<cv::Vec3f> ref(w), got(w);
  for (int v = 0; v < g.point_in_rig.rows; ++v) {
    for (int width : {w, w - 3}) {
      const auto* P = g.point_in_rig.ptr<cv::Vec3f>(v);
      const auto* N = g.normal_in_rig.ptr<cv::Vec3f>(v);
      const float* A = g.ir_albedo.ptr<float>(v);
      const uint8_t* F = g.material_flags.ptr<uint8_t>(v);
      const uint8_t* L = g.lit.ptr<uint8_t>(v);
      AnalyticCellsRow(params, P, N, A, F, L, width, ref.data(), AnalyticSimd::kScalar);
      AnalyticCellsRow(params, P, N, A, F, L, width, got.data(), simd);
      for (int u = 0; u < width; ++u) {
        if (std::memcmp(&ref[u], &got[u], sizeof(cv::Vec3f)) != 0) ++c.mismatched;
        if (width == w) ++(ref[u][1] < 0 ? c.invalid : c.valid);
      }
    }
  }
  return c;
}

TEST(KinectAnalyticCells, SimdPathsMatchScalarBitForBitOnSuiteFrames) {
  const std::string dir = std::string(WS_SOURCE_DIR) + "/scenes/suite/";
  if (!std::filesystem::exists(dir + "corridor.gltf")) GTEST_SKIP() << "scenes/suite not found in " << dir;
  const bool avx2 = CpuHasAvx2();
  if (!avx2) std::printf("note: this CPU has no AVX2; only the SSE2 path is compared\n");
  // Defaults, specular surfaces returning light, a bright ambient that
  // saturates the darkest albedos out, and a strict contrast test.
  const std::vector<nlohmann::json> variants = {
      {{"mode", "analytic"}},
      {{"mode", "analytic"}, {"specular_return", 0.3}},
      {{"mode", "analytic"}, {"ambient_ir", 900.0}, {"analytic_min_snr", 6.0}},
      {{"mode", "analytic"}, {"analytic_max_incidence_deg", 60.0}, {"analytic_noise_scale", 2.0}},
  };
  for (const char* name : {"corridor", "clutter", "door_closed"}) {
    const scenes::Scene scene = scenes::LoadScene(dir + name + ".gltf");
    const sim::Trajectory trajectory = sim::LoadTrajectory(dir + name + ".traj.json");
    const sim::RayCaster caster(scene);
    for (size_t k = 0; k < variants.size(); ++k) {
      const KinectV1Sensor sensor(ParseKinectOptions(variants[k]));
      const AnalyticCellParams params = AnalyticCellParams::From(sensor.options(), sensor.pattern().mean_brightness());
      const double t = trajectory.StartTime() + (k % 2) * 0.5 * (trajectory.EndTime() - trajectory.StartTime());
      const IrGeometry g = sensor.RenderGeometry(caster, trajectory.WorldFromCamera(t));
      std::vector<AnalyticSimd> paths = {AnalyticSimd::kSse2, AnalyticSimd::kBest};
      if (avx2) paths.push_back(AnalyticSimd::kAvx2);
      for (AnalyticSimd simd : paths) {
        const Counts c = CompareWithScalar(g, params, simd);
        EXPECT_EQ(c.mismatched, 0) << name << " variant " << k << " path " << static_cast<int>(simd);
        // Both kinds of pixel occur, so the comparison covers the model and its rejections.
        EXPECT_GT(c.valid, 10000) << name << " variant " << k;
        EXPECT_GT(c.invalid, 100) << name << " variant " << k;
      }
    }
  }
}


// Pass 2 (AnalyticNoiseRow): the AVX2 path writes the same codes and depths
// as the scalar one from the cells of real frames, over the whole row range
// pass 2 uses and an odd sub-range (tails), for several seeds.
TEST(KinectAnalyticCells, NoiseRowAvx2MatchesScalarBitForBit) {
  const std::string dir = std::string(WS_SOURCE_DIR) + "/scenes/suite/";
  if (!std::filesystem::exists(dir + "clutter.gltf")) GTEST_SKIP() << "scenes/suite not found in " << dir;
  if (!CpuHasAvx2()) GTEST_SKIP() << "this CPU has no AVX2: only the scalar pass 2 runs here";
  const NormalTable& normals = NormalTable::Get();
  long readings = 0, mismatched = 0;
  for (const char* name : {"clutter", "door_closed"}) {
    const scenes::Scene scene = scenes::LoadScene(dir + name + ".gltf");
    const sim::Trajectory trajectory = sim::LoadTrajectory(dir + name + ".traj.json");
    const sim::RayCaster caster(scene);
    const KinectV1Sensor sensor(ParseKinectOptions({{"mode", "analytic"}, {"analytic_noise_scale", 3.0}}));
    const KinectCalibration& cal = sensor.options().calibration;
    const AnalyticCellParams params = AnalyticCellParams::From(sensor.options(), sensor.pattern().mean_brightness());
    const IrGeometry g = sensor.RenderGeometry(caster, trajectory.WorldFromCamera(trajectory.StartTime()));
    const int w = g.point_in_rig.cols, h = g.point_in_rig.rows;
    cv::Mat cells(h, w, CV_32FC3);
    for (int v = 0; v < h; ++v) {
      AnalyticCellsRow(params, g.point_in_rig.ptr<cv::Vec3f>(v), g.normal_in_rig.ptr<cv::Vec3f>(v),
                       g.ir_albedo.ptr<float>(v), g.material_flags.ptr<uint8_t>(v), g.lit.ptr<uint8_t>(v), w,
                       cells.ptr<cv::Vec3f>(v), AnalyticSimd::kScalar);
    }
    // Depth of each 11-bit code, 0 outside the range (as the sensor's table).
    std::vector<float> depth_of_code(2048, 0.0f);
    for (int code = 0; code < 2047; ++code) {
      const double z = cal.RawToDepthM(code);
      if (z >= cal.range_min_m && z <= cal.range_max_m) depth_of_code[code] = static_cast<float>(z);
    }
    for (uint64_t seed : {1u, 2u, 3u}) {
      const uint64_t key = StreamKey(seed, 4, 2);
      for (const auto& [u0, u1] : {std::pair<int, int>{4, w - 8}, std::pair<int, int>{7, w - 13}}) {
        cv::Mat raw_a(h, w, CV_16U, cv::Scalar(2047)), raw_b = raw_a.clone();
        cv::Mat depth_a = cv::Mat::zeros(h, w, CV_32F), depth_b = depth_a.clone();
        for (int v = 4; v < h - 4; ++v) {
          AnalyticNoiseRow(cells, v, u0, u1, key, normals, depth_of_code.data(), raw_a.ptr<uint16_t>(v),
                           depth_a.ptr<float>(v), AnalyticSimd::kScalar);
          AnalyticNoiseRow(cells, v, u0, u1, key, normals, depth_of_code.data(), raw_b.ptr<uint16_t>(v),
                           depth_b.ptr<float>(v), AnalyticSimd::kAvx2);
        }
        mismatched += cv::countNonZero(raw_a != raw_b);
        mismatched += static_cast<long>(std::memcmp(depth_a.data, depth_b.data, depth_a.total() * 4) != 0);
        readings += cv::countNonZero(raw_a != 2047);
      }
    }
  }
  EXPECT_EQ(mismatched, 0);
  EXPECT_GT(readings, 100000);
}

}  // namespace
}  // namespace wheelsight::sensors
