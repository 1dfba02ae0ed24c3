// Time to contact (detect/time_to_contact.h, the seed's eq. 3.1) on
// constructed approaches with exact answers.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/check.h"
#include "detect/ego_motion.h"
#include "detect/floor_frame.h"
#include "detect/time_to_contact.h"

namespace wheelsight::detect {
namespace {

TEST(TimeToContactOptions, DefaultsAreValidBadOnesRefused) {
  std::string why;
  EXPECT_TRUE(TimeToContactOptions().Check(&why)) << why;
  TimeToContactOptions o;
  o.min_closing_speed_mps = 0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("min_closing_speed_mps"), std::string::npos);
  EXPECT_THROW(TimeToContactEstimator{o}, core::InputError);
}

TEST(TimeToContact, IsDistanceOverClosingSpeed) {
  TimeToContactInput in;
  in.distance_m = 3.0;
  in.velocity_in_floor = Eigen::Vector3d(0, 0, 1.5);
  EXPECT_DOUBLE_EQ(*TimeToContact(in, TimeToContactOptions()), 2.0);
  // Obstacle 45 degrees to the right: only the component towards it closes.
  in.nearest_in_floor = Eigen::Vector3d(2.0, 0.3, 2.0);
  EXPECT_NEAR(*TimeToContact(in, TimeToContactOptions()), 3.0 / (1.5 * std::sqrt(0.5)), 1e-12);
  // Moving away, standing still, no distance, no velocity: no contact.
  in.nearest_in_floor.reset();
  in.velocity_in_floor = Eigen::Vector3d(0, 0, -0.5);
  EXPECT_FALSE(TimeToContact(in, TimeToContactOptions()));
  in.velocity_in_floor = Eigen::Vector3d(0, 0, 0.01);
  EXPECT_FALSE(TimeToContact(in, TimeToContactOptions()));
  in.velocity_in_floor = Eigen::Vector3d(0, 0, 1.0);
  in.distance_m.reset();
  EXPECT_FALSE(TimeToContact(in, TimeToContactOptions()));
  in.distance_m = 100.0;  // beyond max_time_s at 1 m/s
  EXPECT_FALSE(TimeToContact(in, TimeToContactOptions()));
}

TEST(TimeToContact, ConstantSpeedApproachFromThreeMetresWithinTenPercent) {
  // A camera pitched 20 degrees down driving at 0.8 m/s toward a wall 3 m
  // ahead, 30 fps; each frame's ego-motion carries 3% velocity noise (seeded)
  // and the distance 1 cm noise. The TTC must stay within 10% of the truth
  // (d / v) once the smoothing has settled (after 0.3 s), and be exact with
  // exact inputs.
  GroundPlane plane;
  const double pitch = -20.0 * M_PI / 180.0;
  plane.normal_in_cam = Eigen::Vector3d(0, -std::cos(pitch), std::sin(pitch));
  plane.offset_m = plane.camera_height_m = 0.9;
  const FloorFrame floor(plane);
  const Eigen::Vector3d ahead_in_cam = floor.ahead_in_cam();
  const double speed = 0.8, dt = 1.0 / 30.0;
  for (double noise : {0.0, 0.03}) {
    std::mt19937_64 rng(17);
    std::normal_distribution<double> gauss(0, 1);
    TimeToContactEstimator estimator{TimeToContactOptions()};
    int checked = 0, within = 0;
    double worst = 0;
    for (int k = 1; k * dt * speed < 2.5; ++k) {
      const double distance = 3.0 - k * dt * speed;
      core::Rigid3d step = core::Rigid3d::Identity();
      step.translation() = ahead_in_cam * speed * dt * (1.0 + noise * gauss(rng));
      const EgoMotion motion = ToEgoMotion(step, dt, "planar_ransac");
      const std::optional<double> ttc = estimator.Update(motion, floor.floor_from_cam_linear(),
                                                          distance + 0.01 * (noise > 0) * gauss(rng), std::nullopt);
      ASSERT_TRUE(ttc) << k;
      const double truth = distance / speed;
      if (noise == 0.0) {
        EXPECT_NEAR(*ttc, truth, 1e-9 * truth) << k;
        continue;
      }
      if (k * dt < 0.3) continue;
      ++checked;
      const double rel = std::abs(*ttc - truth) / truth;
      worst = std::max(worst, rel);
      within += rel <= 0.10;
    }
    if (noise > 0) {
      EXPECT_GT(checked, 60);
      EXPECT_EQ(within, checked) << "worst relative error " << worst;
    }
  }
}

TEST(TimeToContact, LostEgoMotionResetsTheSmoothing) {
  GroundPlane plane;
  plane.normal_in_cam = Eigen::Vector3d(0, -1, 0);
  plane.offset_m = 0.9;
  const FloorFrame floor(plane);
  TimeToContactEstimator estimator{TimeToContactOptions()};
  core::Rigid3d fast = core::Rigid3d::Identity();
  fast.translation() = Eigen::Vector3d(0, 0, 0.05);  // 1.5 m/s at 30 fps
  for (int k = 0; k < 10; ++k) estimator.Update(ToEgoMotion(fast, 1.0 / 30, "x"), floor.floor_from_cam_linear(), 3.0, std::nullopt);
  EXPECT_FALSE(estimator.Update(std::nullopt, floor.floor_from_cam_linear(), 3.0, std::nullopt));
  EXPECT_FALSE(estimator.velocity_in_floor());
  core::Rigid3d slow = core::Rigid3d::Identity();
  slow.translation() = Eigen::Vector3d(0, 0, 0.01);  // 0.3 m/s: the first estimate after a reset is unsmoothed
  EXPECT_NEAR(*estimator.Update(ToEgoMotion(slow, 1.0 / 30, "x"), floor.floor_from_cam_linear(), 3.0, std::nullopt),
              10.0, 1e-9);
}

}  // namespace
}  // namespace wheelsight::detect
