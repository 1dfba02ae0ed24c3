#include "core/camera.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <random>

#include "core/check.h"

namespace wheelsight::core {
namespace {

TEST(PinholeCamera, CentreOfTheImageIsThePrincipalPoint) {
  const PinholeCamera camera;  // 640x480, cx = 319.5
  const Eigen::Vector2d centre = camera.Project(Eigen::Vector3d(0, 0, 2));
  EXPECT_DOUBLE_EQ(centre.x(), 319.5);
  EXPECT_DOUBLE_EQ(centre.y(), 239.5);
}

TEST(PinholeCamera, FromHorizontalFovPutsEdgesAtTheFov) {
  const PinholeCamera camera = PinholeCamera::FromHorizontalFov(640, 480, 66.0);
  // The left edge of pixel 0 (u = -0.5) sees 33 degrees to the left.
  const Eigen::Vector3d ray = camera.Unproject(-0.5, 239.5);
  EXPECT_NEAR(std::atan2(-ray.x(), ray.z()) * 180.0 / M_PI, 33.0, 1e-9);
}

class RoundTrip : public ::testing::TestWithParam<bool> {};

TEST_P(RoundTrip, ProjectUnprojectWithin1e6Pixels) {
  PinholeCamera camera;
  if (GetParam()) {  // moderate real-lens distortion
    camera.k1 = -0.28; camera.k2 = 0.09; camera.p1 = 0.0008; camera.p2 = -0.0004; camera.k3 = -0.01;
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, camera.width - 1), v(0, camera.height - 1), z(0.3, 9.0);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector2d pixel(u(rng), v(rng));
    const Eigen::Vector3d point = camera.Unproject(pixel) * z(rng);
    const Eigen::Vector2d back = camera.Project(point);
    ASSERT_LT((back - pixel).norm(), 1e-6) << "pixel " << pixel.transpose();
  }
}
INSTANTIATE_TEST_SUITE_P(WithAndWithoutDistortion, RoundTrip, ::testing::Values(false, true));

TEST(PinholeCamera, JsonRoundTripAndValidation) {
  PinholeCamera camera;
  camera.k1 = 0.1;
  const nlohmann::json j = camera;
  const PinholeCamera back = j.get<PinholeCamera>();
  EXPECT_EQ(back.width, 640);
  EXPECT_DOUBLE_EQ(back.k1, 0.1);
  nlohmann::json bad = j;
  bad["fx"] = -3;
  EXPECT_THROW(bad.get<PinholeCamera>(), InputError);
  bad = j;
  bad["width"] = 100000;
  EXPECT_THROW(bad.get<PinholeCamera>(), InputError);
  bad = j;
  bad.erase("cy");
  EXPECT_THROW(bad.get<PinholeCamera>(), InputError);
}

}  // namespace
}  // namespace wheelsight::core
