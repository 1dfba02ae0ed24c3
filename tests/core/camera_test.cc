#include "core/camera.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <random>
#include <utility>
#include <vector>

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

TEST(PinholeCamera, EqualToItselfAndToACopy) {
  const PinholeCamera camera;
  EXPECT_TRUE(camera == camera);
  EXPECT_FALSE(camera != camera);
  PinholeCamera copy = camera;
  EXPECT_TRUE(copy == camera);
  copy.k1 = -0.28;
  PinholeCamera distorted = copy;
  EXPECT_TRUE(distorted == copy);
}

// Changing any one field makes the cameras differ. A field added to
// PinholeCamera needs a line here and in operator== (core/camera.h has a
// static_assert on the size as the reminder).
TEST(PinholeCamera, EachFieldTakesPartInEquality) {
  const std::vector<std::pair<const char*, void (*)(PinholeCamera*)>> edits = {
      {"width", [](PinholeCamera* c) { c->width += 1; }},  {"height", [](PinholeCamera* c) { c->height += 1; }},
      {"fx", [](PinholeCamera* c) { c->fx += 1e-9; }},      {"fy", [](PinholeCamera* c) { c->fy += 1e-9; }},
      {"cx", [](PinholeCamera* c) { c->cx += 1e-9; }},      {"cy", [](PinholeCamera* c) { c->cy += 1e-9; }},
      {"k1", [](PinholeCamera* c) { c->k1 = 1e-12; }},      {"k2", [](PinholeCamera* c) { c->k2 = 1e-12; }},
      {"p1", [](PinholeCamera* c) { c->p1 = 1e-12; }},      {"p2", [](PinholeCamera* c) { c->p2 = 1e-12; }},
      {"k3", [](PinholeCamera* c) { c->k3 = 1e-12; }},
  };
  // Every field of the struct is listed: 2 ints and 9 doubles.
  static_assert(sizeof(PinholeCamera) == 2 * sizeof(int) + 9 * sizeof(double));
  EXPECT_EQ(edits.size(), 11u);
  const PinholeCamera reference;
  for (const auto& [field, edit] : edits) {
    PinholeCamera changed = reference;
    edit(&changed);
    EXPECT_FALSE(changed == reference) << field;
    EXPECT_TRUE(changed != reference) << field;
    EXPECT_FALSE(reference == changed) << field;
  }
}

TEST(PinholeCamera, NanFieldEqualsNothing) {
  PinholeCamera camera;
  camera.fx = std::nan("");
  EXPECT_FALSE(camera == camera);
}

}  // namespace
}  // namespace wheelsight::core
