#include "core/pose.h"

#include <gtest/gtest.h>

#include "core/check.h"

namespace wheelsight::core {
namespace {

TEST(TumPose, FormatParseRoundTrip) {
  Rigid3d pose = Rigid3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(1.5, -0.25, 3.0);
  const Rigid3d back = ParseTumPose(FormatTumPose(pose), "test");
  EXPECT_LT((back.matrix() - pose.matrix()).norm(), 1e-8);
  EXPECT_TRUE(IsValidRigid(back));
}

TEST(TumPose, BadLinesAreRefused) {
  EXPECT_THROW(ParseTumPose("1 2 3 0 0 0", "f:1"), InputError);
  EXPECT_THROW(ParseTumPose("1 2 nan 0 0 0 1", "f:1"), InputError);
  EXPECT_THROW(ParseTumPose("1 2 3 0 0 0 0", "f:1"), InputError);
}

}  // namespace
}  // namespace wheelsight::core
