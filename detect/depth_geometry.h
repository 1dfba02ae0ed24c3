// Per-pixel geometry shared by the detection stages: viewing rays of the
// depth camera (cached once per calibration, so the per-frame work is a
// multiply per pixel) and plane fits on point sets.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "core/camera.h"

namespace wheelsight::detect {

// ray(u, v) = (x, y, 1) in the camera frame, so the point of a pixel with
// z-depth z is ray * z. Distortion is undone once, when the table is built.
class RayTable {
 public:
  RayTable() = default;
  explicit RayTable(const core::PinholeCamera& camera);

  bool Matches(const core::PinholeCamera& camera) const;
  const core::PinholeCamera& camera() const { return camera_; }
  int width() const { return camera_.width; }
  int height() const { return camera_.height; }
  bool empty() const { return x_.empty(); }

  // Row pointers into the CV_32F ray tables.
  const float* RayX(int v) const { return x_.ptr<float>(v); }
  const float* RayY(int v) const { return y_.ptr<float>(v); }
  Eigen::Vector3d Ray(int u, int v) const {
    return Eigen::Vector3d(x_.at<float>(v, u), y_.at<float>(v, u), 1.0);
  }
  Eigen::Vector3d Point(int u, int v, double depth_m) const { return Ray(u, v) * depth_m; }

 private:
  core::PinholeCamera camera_;
  cv::Mat x_, y_;
};

// Plane n . X + d = 0 with unit n.
struct Plane3 {
  Eigen::Vector3d normal = Eigen::Vector3d(0, -1, 0);
  double offset = 0.0;
  double SignedDistance(const Eigen::Vector3d& point) const { return normal.dot(point) + offset; }
};

// Plane through three points; nullopt when they are (nearly) collinear.
std::optional<Plane3> PlaneFromPoints(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                      const Eigen::Vector3d& c);
// Total least-squares plane (PCA: normal = eigenvector of the smallest
// eigenvalue of the covariance); nullopt for fewer than 3 points or a
// degenerate (line-like) set. Optional rms distance of the points to it.
std::optional<Plane3> FitPlaneLeastSquares(const std::vector<Eigen::Vector3f>& points,
                                           double* rms_m = nullptr);

// Angle between two directions in degrees (0..180).
double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

}  // namespace wheelsight::detect
