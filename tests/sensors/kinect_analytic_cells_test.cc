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

}  // namespace
}  // namespace wheelsight::sensors
