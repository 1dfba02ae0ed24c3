#include "detect/floor_frame.h"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "core/check.h"
#include "core/options.h"

namespace wheelsight::detect {

FloorFrame::FloorFrame(const GroundPlane& plane) {
  up_in_cam_ = plane.normal_in_cam.normalized();
  camera_height_m_ = plane.offset_m;
  // n . X + d = 0: the camera centre (origin) projects to -d n.
  origin_in_cam_ = -plane.offset_m * up_in_cam_;
  Eigen::Vector3d ahead = Eigen::Vector3d::UnitZ() - up_in_cam_.z() * up_in_cam_;
  if (ahead.norm() < 1e-9) {
    // Looking straight down: "ahead" is the image's up direction (-y) on the floor.
    ahead = -Eigen::Vector3d::UnitY() + up_in_cam_.y() * up_in_cam_;
  }
  ahead_in_cam_ = ahead.normalized();
  right_in_cam_ = ahead_in_cam_.cross(up_in_cam_).normalized();
  floor_from_cam_.row(0) = right_in_cam_.transpose();
  floor_from_cam_.row(1) = up_in_cam_.transpose();
  floor_from_cam_.row(2) = ahead_in_cam_.transpose();
  cam_from_floor_ = floor_from_cam_.transpose();  // orthonormal rows
}

bool FloorPointsOptions::Check(std::string* why) const {
  if (!(min_depth_m >= 0.0 && max_depth_m > min_depth_m)) {
    if (why) *why = "floor_points depth range must satisfy 0 <= min_depth_m < max_depth_m";
    return false;
  }
  return true;
}

cv::Mat ComputeFloorPoints(const cv::Mat& depth_m, const RayTable& rays, const FloorFrame& frame,
                           const FloorPointsOptions& options) {
  WS_CHECK(depth_m.type() == CV_32F, "depth must be CV_32F");
  WS_CHECK(rays.width() == depth_m.cols && rays.height() == depth_m.rows, "ray table does not match the depth grid");
  cv::Mat points(depth_m.size(), CV_32FC3);
  const Eigen::Matrix3f r = frame.floor_from_cam_linear().cast<float>();
  // floor = R (ray z - o) = z (R ray) - R o
  const Eigen::Vector3f ro = r * frame.origin_in_cam().cast<float>();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float zmin = static_cast<float>(options.min_depth_m), zmax = static_cast<float>(options.max_depth_m);
  cv::parallel_for_(cv::Range(0, depth_m.rows), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      const float* d = depth_m.ptr<float>(v);
      const float* rx = rays.RayX(v);
      const float* ry = rays.RayY(v);
      cv::Vec3f* out = points.ptr<cv::Vec3f>(v);
      for (int u = 0; u < depth_m.cols; ++u) {
        const float z = d[u];
        if (!(z >= zmin && z <= zmax)) {
          out[u] = cv::Vec3f(nan, nan, nan);
          continue;
        }
        const float x = rx[u], y = ry[u];
        out[u] = cv::Vec3f(z * (r(0, 0) * x + r(0, 1) * y + r(0, 2)) - ro.x(),
                           z * (r(1, 0) * x + r(1, 1) * y + r(1, 2)) - ro.y(),
                           z * (r(2, 0) * x + r(2, 1) * y + r(2, 2)) - ro.z());
      }
    }
  });
  return points;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, FloorPointsOptions* o, core::OptionRegistry* r) {
  r->AddDouble(
      prefix + "min_depth_m", &o->min_depth_m, 0.0, 20.0, "m",
      "Nearest depth (m) converted to floor-frame points; nearer pixels have no point (NaN) in every later stage");
  r->AddDouble(
      prefix + "max_depth_m", &o->max_depth_m, 0.0, 20.0, "m",
      "Farthest depth (m) converted to floor-frame points; farther pixels have no point (NaN) in every later stage");
}

}  // namespace wheelsight::detect
