#include "detect/depth_geometry.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace wheelsight::detect {

RayTable::RayTable(const core::PinholeCamera& camera) : camera_(camera) {
  x_.create(camera.height, camera.width, CV_32F);
  y_.create(camera.height, camera.width, CV_32F);
  for (int v = 0; v < camera.height; ++v) {
    float* xr = x_.ptr<float>(v);
    float* yr = y_.ptr<float>(v);
    for (int u = 0; u < camera.width; ++u) {
      if (camera.HasDistortion()) {
        const Eigen::Vector3d ray = camera.Unproject(u, v);
        xr[u] = static_cast<float>(ray.x());
        yr[u] = static_cast<float>(ray.y());
      } else {
        xr[u] = static_cast<float>((u - camera.cx) / camera.fx);
        yr[u] = static_cast<float>((v - camera.cy) / camera.fy);
      }
    }
  }
}

bool RayTable::Matches(const core::PinholeCamera& c) const {
  return !empty() && camera_ == c;
}

std::optional<Plane3> PlaneFromPoints(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                      const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a;
  Eigen::Vector3d n = ab.cross(ac);
  const double norm = n.norm();
  // Reject slivers: |ab x ac| small against |ab||ac| means nearly collinear.
  if (!(norm > 1e-3 * ab.norm() * ac.norm()) || norm <= 0.0) return std::nullopt;
  n /= norm;
  return Plane3{n, -n.dot(a)};
}

std::optional<Plane3> FitPlaneLeastSquares(const std::vector<Eigen::Vector3f>& points, double* rms_m) {
  if (points.size() < 3) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p.cast<double>();
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d q = p.cast<double>() - mean;
    cov.noalias() += q * q.transpose();
  }
  cov /= static_cast<double>(points.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  if (solver.info() != Eigen::Success) return std::nullopt;
  const Eigen::Vector3d eigenvalues = solver.eigenvalues();  // ascending
  // A line-like set has two vanishing eigenvalues: no plane.
  if (!(eigenvalues(1) > 1e-10)) return std::nullopt;
  const Eigen::Vector3d n = solver.eigenvectors().col(0).normalized();
  if (rms_m) *rms_m = std::sqrt(std::max(0.0, eigenvalues(0)));
  return Plane3{n, -n.dot(mean)};
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = a.normalized().dot(b.normalized());
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

}  // namespace wheelsight::detect
