// Time to contact with the nearest obstacle ahead (seed thesis eq. 3.1,
// after Low and Wyeth: TTC = r / v for an object on a collision course at a
// constant relative speed v and distance r).
//
// r is the pipeline's horizontal distance to the nearest obstacle in the
// drive corridor; v the closing speed: the camera's horizontal velocity from
// the ego-motion (floor frame), projected on the direction to that obstacle
// and smoothed over a short time constant. Per frame.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "detect/detections.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

struct TimeToContactOptions {
  // Time constant of the exponential smoothing of the velocity (s); 0 = none.
  // 0.15 s: ~5 frames at 30 fps, under a tenth of the seed's reaction budget.
  double velocity_time_constant_s = 0.15;
  // Closing slower than this (m/s) means no contact: TTC null.
  double min_closing_speed_mps = 0.05;
  // TTC longer than this (s) is reported as null (nothing imminent).
  double max_time_s = 60.0;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, TimeToContactOptions* options, core::OptionRegistry* registry);

struct TimeToContactInput {
  std::optional<double> distance_m;              // nearest obstacle ahead, horizontal
  std::optional<Eigen::Vector3d> nearest_in_floor;  // its nearest point (direction); none = straight ahead
  // Camera velocity in the floor frame (x right, z ahead; y ignored), m/s.
  std::optional<Eigen::Vector3d> velocity_in_floor;
};

// Eq. 3.1 for one frame: r / v_closing, v_closing = velocity . direction to
// the obstacle (horizontal). nullopt without a distance or a velocity, or when
// not closing faster than the minimum, or beyond max_time_s.
std::optional<double> TimeToContact(const TimeToContactInput& input, const TimeToContactOptions& options);

// Camera velocity in the floor frame from one EgoMotion (prev_cam_from_cam
// over dt) and the floor frame's rotation floor_from_cam (x right, y up, z
// ahead). nullopt when dt <= 0.
std::optional<Eigen::Vector3d> VelocityInFloor(const EgoMotion& motion, const Eigen::Matrix3d& floor_from_cam);

// Per-frame TTC with the velocity smoothed across frames.
class TimeToContactEstimator {
 public:
  explicit TimeToContactEstimator(TimeToContactOptions options);
  // `motion` null (no ego-motion this frame) resets the smoothing.
  std::optional<double> Update(const std::optional<EgoMotion>& motion, const Eigen::Matrix3d& floor_from_cam,
                               const std::optional<double>& distance_m,
                               const std::optional<Eigen::Vector3d>& nearest_in_floor);
  void Reset() { velocity_.reset(); }
  const std::optional<Eigen::Vector3d>& velocity_in_floor() const { return velocity_; }

 private:
  TimeToContactOptions options_;
  std::optional<Eigen::Vector3d> velocity_;
};

}  // namespace wheelsight::detect
