// The wheelchair's frame on the floor (seed thesis 4.2.3, equations 4.4-4.5):
// origin at the camera centre projected onto the ground plane, y up (the
// plane normal), z ahead (the optical axis projected onto the plane), x right.
// Note x right / y up / z ahead is a left-handed triple: floor_from_cam is a
// rotation composed with a reflection (det = -1), not a proper rotation.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>

#include "detect/depth_geometry.h"
#include "detect/detections.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

class FloorFrame {
 public:
  // `plane`: unit normal pointing up (towards the camera), offset = camera height.
  explicit FloorFrame(const GroundPlane& plane);

  // Point (camera frame) -> floor frame. The height (y) equals the seed's
  // distance along the normal to its projection P' (eq. 4.4-4.5).
  Eigen::Vector3d ToFloor(const Eigen::Vector3d& point_in_cam) const {
    return floor_from_cam_ * (point_in_cam - origin_in_cam_);
  }
  Eigen::Vector3d ToCam(const Eigen::Vector3d& point_in_floor) const {
    return cam_from_floor_ * point_in_floor + origin_in_cam_;
  }
  const Eigen::Matrix3d& floor_from_cam_linear() const { return floor_from_cam_; }
  const Eigen::Vector3d& origin_in_cam() const { return origin_in_cam_; }
  const Eigen::Vector3d& up_in_cam() const { return up_in_cam_; }
  const Eigen::Vector3d& ahead_in_cam() const { return ahead_in_cam_; }
  const Eigen::Vector3d& right_in_cam() const { return right_in_cam_; }
  double camera_height_m() const { return camera_height_m_; }

 private:
  Eigen::Vector3d up_in_cam_, ahead_in_cam_, right_in_cam_, origin_in_cam_;
  Eigen::Matrix3d floor_from_cam_, cam_from_floor_;
  double camera_height_m_ = 0.0;
};

struct FloorPointsOptions {
  // Depth range of the points converted (outside: NaN), metres.
  double min_depth_m = 0.1;
  double max_depth_m = 10.0;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, FloorPointsOptions* options, core::OptionRegistry* registry);

// Every pixel's position in the floor frame: CV_32FC3 (x, y = height, z),
// NaN where there is no depth. O(pixels) with the cached rays.
cv::Mat ComputeFloorPoints(const cv::Mat& depth_m, const RayTable& rays, const FloorFrame& frame,
                           const FloorPointsOptions& options);

}  // namespace wheelsight::detect
