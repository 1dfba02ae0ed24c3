#include "detect/time_to_contact.h"

#include <cmath>

#include "core/check.h"
#include "core/options.h"

namespace wheelsight::detect {

bool TimeToContactOptions::Check(std::string* why) const {
  if (!(velocity_time_constant_s >= 0.0)) return core::Fail(why, "time_to_contact.velocity_time_constant_s must be >= 0");
  if (!(min_closing_speed_mps > 0.0)) return core::Fail(why, "time_to_contact.min_closing_speed_mps must be > 0");
  if (!(max_time_s > 0.0)) return core::Fail(why, "time_to_contact.max_time_s must be > 0");
  return true;
}

std::optional<double> TimeToContact(const TimeToContactInput& input, const TimeToContactOptions& options) {
  if (!input.distance_m || !input.velocity_in_floor) return std::nullopt;
  const double r = *input.distance_m;
  if (!(r >= 0.0)) return std::nullopt;
  Eigen::Vector2d direction(0.0, 1.0);  // (x, z): straight ahead
  if (input.nearest_in_floor) {
    const Eigen::Vector2d d(input.nearest_in_floor->x(), input.nearest_in_floor->z());
    if (d.norm() > 1e-6) direction = d.normalized();
  }
  const Eigen::Vector2d v(input.velocity_in_floor->x(), input.velocity_in_floor->z());
  const double closing = v.dot(direction);
  if (!(closing >= options.min_closing_speed_mps)) return std::nullopt;
  const double ttc = r / closing;  // eq. 3.1
  if (ttc > options.max_time_s) return std::nullopt;
  return ttc;
}

std::optional<Eigen::Vector3d> VelocityInFloor(const EgoMotion& motion, const Eigen::Matrix3d& floor_from_cam) {
  if (!(motion.dt_s > 0.0)) return std::nullopt;
  // translation_m = the current camera centre in the previous camera's frame.
  return Eigen::Vector3d(floor_from_cam * motion.translation_m / motion.dt_s);
}

TimeToContactEstimator::TimeToContactEstimator(TimeToContactOptions options) : options_(options) {
  std::string why;
  if (!options_.Check(&why)) core::ThrowInputError("time-to-contact options", why);
}

std::optional<double> TimeToContactEstimator::Update(const std::optional<EgoMotion>& motion,
                                                     const Eigen::Matrix3d& floor_from_cam,
                                                     const std::optional<double>& distance_m,
                                                     const std::optional<Eigen::Vector3d>& nearest_in_floor) {
  const std::optional<Eigen::Vector3d> v = motion ? VelocityInFloor(*motion, floor_from_cam) : std::nullopt;
  if (!v) {
    velocity_.reset();
    return std::nullopt;
  }
  if (!velocity_ || options_.velocity_time_constant_s <= 0.0) {
    velocity_ = *v;
  } else {
    const double a = 1.0 - std::exp(-motion->dt_s / options_.velocity_time_constant_s);
    velocity_ = (1.0 - a) * *velocity_ + a * *v;
  }
  TimeToContactInput input;
  input.distance_m = distance_m;
  input.nearest_in_floor = nearest_in_floor;
  input.velocity_in_floor = velocity_;
  return TimeToContact(input, options_);
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, TimeToContactOptions* o, core::OptionRegistry* r) {
  r->AddDouble(
      prefix + "velocity_time_constant_s", &o->velocity_time_constant_s, 0.0, 10.0, "s",
      "Time constant (s) of the exponential smoothing of the camera velocity used for the time to contact; 0 = none");
  r->AddDouble(
      prefix + "min_closing_speed_mps", &o->min_closing_speed_mps, 0.0, 5.0, "m/s",
      "Closing on the nearest corridor obstacle slower than this (m/s) means no contact: the time to contact is null");
  r->AddDouble(prefix + "max_time_s", &o->max_time_s, 0.0, 600.0, "s",
               "Times to contact (seed eq. 3.1: distance / closing speed) above this (s) are reported as null: nothing "
               "imminent");
}

}  // namespace wheelsight::detect
