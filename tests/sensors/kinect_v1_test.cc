// Kinect v1 model: options, conversions, pattern, matcher, flat-wall noise
// against the literature, range limits (no ray-caster needed: analytic
// geometry). Scene-based tests (shadows, materials, Capture) are in
// kinect_scene_test.cc; the real-frame comparison in kinect_realdata_test.cc.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <tbb/global_control.h>

#include "core/check.h"
#include "sensors/kinect_random.h"
#include "sensors/kinect_v1.h"
#include "sensors/kinect_validation.h"

namespace wheelsight::sensors {
namespace {

KinectOptions Options(const nlohmann::json& j = nlohmann::json::object()) { return ParseKinectOptions(j); }

TEST(KinectOptions, DefaultOptionsAreValid) {
  KinectOptions o;
  EXPECT_NO_THROW(o.Validate("kinect_v1"));
  EXPECT_NO_THROW(KinectV1Sensor sensor(o));
}

TEST(KinectOptions, UnknownKeyIsRefusedNamingIt) {
  try {
    ParseKinectOptions({{"ambient_irr", 3.0}});
    FAIL() << "accepted an unknown key";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ambient_irr"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseKinectOptions({{"mode", "fancy"}}), core::InputError);
  EXPECT_THROW(ParseKinectOptions({{"window_px", 8}}), core::InputError);        // even window
  EXPECT_THROW(ParseKinectOptions({{"window_px", 9.5}}), core::InputError);      // not an integer
  EXPECT_THROW(ParseKinectOptions({{"ambient_ir", "lots"}}), core::InputError);  // not a number
  EXPECT_THROW(ParseKinectOptions({{"range_max_m", 0.5}}), core::InputError);    // below range_min_m
  // A range the 64-px search cannot cover is refused at construction.
  EXPECT_THROW(KinectV1Sensor(ParseKinectOptions({{"range_min_m", 0.3}})), core::InputError);
}

TEST(KinectOptions, EveryNumericOptionIsSettableByName) {
  const nlohmann::json defaults = KinectOptionsToJson(KinectOptions{});
  KinectOptions bound;
  core::OptionRegistry registry;
  RegisterOptions(&bound, &registry);
  ASSERT_EQ(registry.size(), defaults.size());
  for (const core::OptionInfo& info : registry.List()) {
    const std::string& name = info.name;
    ASSERT_TRUE(defaults.contains(name)) << name;
    nlohmann::json j = nlohmann::json::object();
    j[name] = defaults[name];  // round trip of each default by name, also as text (--set k=v)
    const KinectOptions parsed = ParseKinectOptions(j);
    EXPECT_EQ(KinectOptionsToJson(parsed)[name], defaults[name]) << name;
    if (defaults[name].is_number()) {
      j[name] = defaults[name].dump();
      EXPECT_EQ(KinectOptionsToJson(ParseKinectOptions(j))[name], defaults[name]) << name;
    }
  }
  const KinectOptions o = Options({{"ambient_ir", 250}, {"analytic_noise_scale", "0.5"}, {"mode", "analytic"}});
  EXPECT_DOUBLE_EQ(o.ir.ambient_ir, 250.0);
  EXPECT_DOUBLE_EQ(o.analytic_noise_scale, 0.5);
  EXPECT_EQ(o.mode, KinectMode::kAnalytic);
}

TEST(KinectCalibration, RawDepthRoundTripAndFormulas) {
  const KinectCalibration cal;
  for (double z = 0.5; z < 8.0; z += 0.25) {
    EXPECT_NEAR(cal.RawToDepthM(cal.DepthToRaw(z)), z, 1e-9 * z);
  }
  EXPECT_EQ(cal.RawToDepthM(2047), 0.0);
  // One raw step at z moves depth by z^2 / (8 f b): ~2.6 cm at 3 m (Khoshelham).
  EXPECT_NEAR(cal.RawToDepthM(cal.DepthToRaw(3.0) + 1) - 3.0, 9.0 / (8 * 580 * 0.075), 1e-3);
  // The seed thesis' tan fit and the OpenKinect wiki's inverse-linear fit
  // describe the same device curve to within ~6% over 0.7-4 m (the tan
  // fit reads ~5% deeper at 0.7-1.5 m).
  for (double raw = 550; raw <= 1000; raw += 10) {
    const double z_tan = SeedThesisRawToDepthM(raw), z_lin = OpenKinectRawToDepthM(raw);
    EXPECT_NEAR(z_tan / z_lin, 1.0, 0.06) << raw;
  }
}

TEST(KinectPattern, DeterministicDensityAndSeedMatters) {
  DotPatternOptions o;
  const DotPattern a(640, 480, o), b(640, 480, o);
  o.pattern_seed += 1;
  const DotPattern c(640, 480, o);
  const int expected = static_cast<int>((640 + 2 * o.pattern_margin_px) * (480 + 2 * o.pattern_margin_px) * o.pattern_density);
  EXPECT_NEAR(a.dot_count(), expected, 0.03 * expected);
  int same_ab = 0, same_ac = 0;
  for (int i = 0; i < 1000; ++i) {
    const float u = -50.0f + 0.731f * i, v = 10.0f + 0.377f * i;
    same_ab += a.Sample(u, v) == b.Sample(u, v);
    same_ac += std::abs(a.Sample(u, v) - c.Sample(u, v)) < 1e-6f;
  }
  EXPECT_EQ(same_ab, 1000);
  EXPECT_LT(same_ac, 500);
}

// The pattern is locally unique along the rows within the search range: a
// reference window correlates with itself shifted by >= 2 px far below 1.
TEST(KinectPattern, LocallyUniqueAlongRowsWithinSearchRange) {
  const KinectV1Sensor sensor{KinectOptions{}};
  const ReferenceImage& ref = sensor.reference();
  const cv::Mat& img = ref.image();
  const int r = 4;
  int windows = 0, ambiguous = 0;
  double worst = -1;
  for (int y = 20; y < img.rows - 20; y += 23) {
    for (int x = 80; x < img.cols - 80; x += 17) {
      double best_other = -1;
      for (int s = -64; s <= 64; ++s) {
        if (std::abs(s) < 2) continue;
        double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
        for (int dy = -r; dy <= r; ++dy) {
          for (int dx = -r; dx <= r; ++dx) {
            const double a = img.at<uint16_t>(y + dy, x + dx), b = img.at<uint16_t>(y + dy, x + dx + s);
            sa += a; sb += b; saa += a * a; sbb += b * b; sab += a * b;
          }
        }
        const double n = 81;
        const double zncc = (sab - sa * sb / n) / std::sqrt((saa - sa * sa / n) * (sbb - sb * sb / n));
        best_other = std::max(best_other, zncc);
      }
      ++windows;
      ambiguous += best_other > 0.75;
      worst = std::max(worst, best_other);
    }
  }
  std::printf("[kinect] pattern uniqueness: %d windows, %d with a secondary ZNCC > 0.75 (worst %.3f)\n", windows,
              ambiguous, worst);
  EXPECT_LT(ambiguous, windows / 100 + 1);
}

TEST(KinectBlockMatcher, SubpixelShiftOfNoiseFreePlaneIsExact) {
  // A fronto-parallel plane: the IR image is the reference shifted by
  // d - d0; the matcher must recover it to a small fraction of a pixel
  // (the dots are under-sampled, sigma 0.7 px: window-dependent sub-pixel
  // errors of ~0.03-0.06 px remain, as in the real device, but no bias).
  KinectOptions o = Options({{"speckle_contrast", 0}, {"read_noise_dn", 0}, {"electrons_per_dn", 1e9}});
  const KinectV1Sensor sensor(o);
  const KinectCalibration& cal = o.calibration;
  for (double z : {0.8, 1.23, 2.0, 3.17, 5.5}) {
    const IrGeometry g = IrGeometry::Plane(cal.ir_camera, Eigen::Vector3d(0, 0, 1), z);
    const KinectV1Sensor::RawResult raw = sensor.FromGeometry(g, 1, 0);
    const double expected = cal.DepthToRaw(z);
    int n = 0, bad = 0;
    double sum = 0;
    for (int v = 100; v < 380; ++v) {
      for (int u = 100; u < 540; ++u) {
        const uint16_t code = raw.raw_disparity.at<uint16_t>(v, u);
        ++n;
        if (code == 2047 || std::abs(code - expected) > 1.5) { ++bad; continue; }
        sum += code - expected;
      }
    }
    EXPECT_LT(bad, n / 1000) << "z " << z;
    EXPECT_LT(std::abs(sum / (n - bad)), 0.3) << "mean raw bias at z " << z;
  }
}

// Same bits (NaN = NaN) in two CV_32F images; counts the differing pixels.
int DifferingFloats(const cv::Mat& a, const cv::Mat& b) {
  int differing = 0;
  for (int v = 0; v < a.rows; ++v)
    for (int u = 0; u < a.cols; ++u) {
      const float x = a.at<float>(v, u), y = b.at<float>(v, u);
      differing += !(x == y || (std::isnan(x) && std::isnan(y)));
    }
  return differing;
}

TEST(KinectBlockMatcher, FastMatcherEqualsThePlainFormulationBitForBit) {
  // Slanted, noisy plane with a dark patch (untextured windows) and a
  // shadowed band (no dots): every branch of the validity test is hit.
  const KinectV1Sensor sensor(Options());
  const KinectCalibration& cal = sensor.options().calibration;
  IrGeometry g = IrGeometry::Plane(cal.ir_camera, Eigen::Vector3d(0.3, -0.2, 1), 2.2);
  g.ir_albedo(cv::Rect(100, 100, 60, 40)).setTo(0.0f);
  g.lit(cv::Rect(300, 0, 15, 480)).setTo(0);
  const cv::Mat ir = FormIrImage(g, sensor.pattern(), cal.ir_camera, cal.ProjectorInRig(), sensor.options().ir, 99);
  const int min_shift = sensor.Parameters().at("search_min_shift_px").get<int>();
  for (int window_shift : {0, 1}) {
    BlockMatchOptions mo = sensor.options().matcher;
    mo.window_shift_px = window_shift;
    const BlockMatchResult fast = MatchBlocks(ir, sensor.reference(), min_shift, mo);
    const BlockMatchResult plain = MatchBlocksPlain(ir, sensor.reference(), min_shift, mo);
    EXPECT_EQ(DifferingFloats(fast.shift_px, plain.shift_px), 0) << window_shift;
    EXPECT_EQ(DifferingFloats(fast.peak_zncc, plain.peak_zncc), 0) << window_shift;
    const int matched = cv::countNonZero(fast.shift_px == fast.shift_px);  // not NaN
    EXPECT_GT(matched, 0.8 * 640 * 480) << window_shift;
    EXPECT_LT(matched, 0.97 * 640 * 480) << window_shift;  // the dark patch and the shadow are refused
  }
}

TEST(KinectNoise, TableNormalsHaveUnitVarianceAndAreIndependent) {
  const NormalTable& table = NormalTable::Get();
  double sum = 0, sum2 = 0, sum4 = 0, cross = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    float z[4];
    table.Four(StreamKey(7, 3, 1), i, z);
    for (float x : z) {
      sum += x;
      sum2 += x * x;
      sum4 += double(x) * x * x * x;
    }
    cross += z[0] * z[1] + z[2] * z[3];
  }
  const double m = sum / (4.0 * n), var = sum2 / (4.0 * n) - m * m;
  EXPECT_NEAR(m, 0.0, 0.005);
  EXPECT_NEAR(var, 1.0, 0.01);
  EXPECT_NEAR(sum4 / (4.0 * n), 3.0, 0.05);   // Gaussian kurtosis
  EXPECT_NEAR(cross / (2.0 * n), 0.0, 0.01);  // quarters of one hash are uncorrelated
  EXPECT_FLOAT_EQ(table[0], -table[NormalTable::kSize - 1]);
  EXPECT_NEAR(table[NormalTable::kSize / 2], 0.0, 1e-4);
  EXPECT_NEAR(table[0], -4.33, 0.02);
}

struct WallFigures {
  double spread_m = 0, mean_m = 0, valid = 0;
};

// Flat wall facing the camera: depth spread about a fitted plane in the
// central 100x100 px, averaged over frames and seeds.
WallFigures MeasureWall(const KinectV1Sensor& sensor, double z, int frames) {
  const IrGeometry g = IrGeometry::Plane(sensor.options().calibration.ir_camera, Eigen::Vector3d(0, 0, 1), z, 0.8f);
  WallFigures f;
  for (int i = 0; i < frames; ++i) {
    const KinectV1Sensor::RawResult raw = sensor.FromGeometry(g, 1000 + i, i);
    const PlaneResidual res = DepthPlaneResidual(raw.depth_m, CentralRoi(raw.depth_m.size(), 100));
    f.spread_m += res.rms / frames;
    f.mean_m += res.mean / frames;
    f.valid += res.valid_fraction / frames;
  }
  return f;
}

class KinectWall : public ::testing::TestWithParam<const char*> {};

TEST_P(KinectWall, SpreadBetweenKhoshelhamAndNguyenMeanWithinOnePercent) {
  const KinectV1Sensor sensor(Options({{"mode", GetParam()}}));
  std::printf("[kinect] %s wall: z_m spread_mm 0.6*Khoshelham_mm 1.6*Nguyen_mm mean_err_%% valid\n", GetParam());
  for (double z = 1.0; z <= 4.51; z += 0.5) {
    const WallFigures f = MeasureWall(sensor, z, 3);
    const double khoshelham = 1.425e-3 * z * z;
    const double nguyen = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
    std::printf("[kinect] %s wall: %.1f %.2f %.2f %.2f %+.3f %.3f\n", GetParam(), z, 1e3 * f.spread_m,
                0.6e3 * khoshelham, 1.6e3 * nguyen, 100 * (f.mean_m - z) / z, f.valid);
    EXPECT_GT(f.spread_m, 0.6 * khoshelham) << "z " << z;
    EXPECT_LT(f.spread_m, 1.6 * nguyen) << "z " << z;
    EXPECT_NEAR(f.mean_m, z, 0.01 * z);
    EXPECT_GT(f.valid, 0.95) << "z " << z;
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, KinectWall, ::testing::Values("physical", "analytic"));

class KinectRange : public ::testing::TestWithParam<const char*> {};

TEST_P(KinectRange, WallNearerThanMinOrBeyondMaxGivesNoReading) {
  const KinectV1Sensor sensor(Options({{"mode", GetParam()}}));
  const KinectCalibration& cal = sensor.options().calibration;
  for (double z : {0.4, 0.5, 0.6, 0.65, 7.5, 9.0, 12.0}) {
    const IrGeometry g = IrGeometry::Plane(cal.ir_camera, Eigen::Vector3d(0, 0, 1), z, 1.0f);
    const KinectV1Sensor::RawResult raw = sensor.FromGeometry(g, 7, 0);
    EXPECT_EQ(cv::countNonZero(raw.raw_disparity != 2047), 0) << GetParam() << " z " << z;
    EXPECT_EQ(cv::countNonZero(raw.depth_m), 0) << GetParam() << " z " << z;
  }
  for (double z : {0.75, 6.5}) {  // just inside: readings
    const IrGeometry g = IrGeometry::Plane(cal.ir_camera, Eigen::Vector3d(0, 0, 1), z, 1.0f);
    const KinectV1Sensor::RawResult raw = sensor.FromGeometry(g, 7, 0);
    EXPECT_GT(cv::countNonZero(raw.depth_m), 0.8 * 640 * 480) << GetParam() << " z " << z;
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, KinectRange, ::testing::Values("physical", "analytic"));

TEST(KinectV1, EdgeBandsHaveNoReading) {
  for (const char* mode : {"physical", "analytic"}) {
    const KinectV1Sensor sensor(Options({{"mode", mode}}));
    const IrGeometry g = IrGeometry::Plane(sensor.options().calibration.ir_camera, Eigen::Vector3d(0, 0, 1), 2.0);
    const cv::Mat raw = sensor.FromGeometry(g, 3, 0).raw_disparity;
    EXPECT_EQ(cv::countNonZero(raw.colRange(632, 640) != 2047), 0) << mode;
    EXPECT_EQ(cv::countNonZero(raw.colRange(0, 4) != 2047), 0) << mode;
    EXPECT_EQ(cv::countNonZero(raw.rowRange(0, 4) != 2047), 0) << mode;
    EXPECT_EQ(cv::countNonZero(raw.rowRange(476, 480) != 2047), 0) << mode;
    EXPECT_GT(cv::countNonZero(raw.colRange(4, 632) != 2047), 0.95 * 628 * 472) << mode;
  }
}

TEST(KinectV1, DeterministicWhateverTheThreadCountAndSeedMatters) {
  for (const char* mode : {"physical", "analytic"}) {
    const KinectV1Sensor sensor(Options({{"mode", mode}}));
    const IrGeometry g = IrGeometry::Plane(sensor.options().calibration.ir_camera, Eigen::Vector3d(0.2, 0.1, 1), 2.0);
    KinectV1Sensor::RawResult one, two;
    {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
      one = sensor.FromGeometry(g, 42, 5);
    }
    two = sensor.FromGeometry(g, 42, 5);
    EXPECT_EQ(cv::countNonZero(one.raw_disparity != two.raw_disparity), 0) << mode;
    const KinectV1Sensor::RawResult other = sensor.FromGeometry(g, 42, 6);
    EXPECT_GT(cv::countNonZero(one.raw_disparity != other.raw_disparity), 1000) << mode;
  }
}

TEST(KinectV1, SunlightWashesThePatternOutAndDarkSurfacesFail) {
  const KinectCalibration cal;
  const IrGeometry wall = IrGeometry::Plane(cal.ir_camera, Eigen::Vector3d(0, 0, 1), 2.5, 0.8f);
  const IrGeometry dark = IrGeometry::Plane(cal.ir_camera, Eigen::Vector3d(0, 0, 1), 2.5, 0.01f);
  for (const char* mode : {"physical", "analytic"}) {
    const double indoor = cv::countNonZero(KinectV1Sensor(Options({{"mode", mode}})).FromGeometry(wall, 1, 0).depth_m);
    const double sun =
        cv::countNonZero(KinectV1Sensor(Options({{"mode", mode}, {"ambient_ir", 3000}})).FromGeometry(wall, 1, 0).depth_m);
    const double black = cv::countNonZero(KinectV1Sensor(Options({{"mode", mode}})).FromGeometry(dark, 1, 0).depth_m);
    EXPECT_GT(indoor, 0.9 * 640 * 480) << mode;
    EXPECT_LT(sun, 0.01 * 640 * 480) << mode;
    EXPECT_LT(black, 0.05 * 640 * 480) << mode;
  }
}

}  // namespace
}  // namespace wheelsight::sensors
