#include "core/pose.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/check.h"

namespace wheelsight::core {

std::string FormatTumPose(const Rigid3d& world_from_cam) {
  const Eigen::Vector3d t = world_from_cam.translation();
  Eigen::Quaterniond q(world_from_cam.rotation());
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;  // canonical sign, so output is reproducible
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), "%.9f %.9f %.9f %.9f %.9f %.9f %.9f", t.x(), t.y(), t.z(),
                q.x(), q.y(), q.z(), q.w());
  return buffer;
}

Rigid3d ParseTumPose(const std::string& seven_numbers, const std::string& where) {
  std::istringstream in(seven_numbers);
  double v[7];
  for (double& x : v) {
    if (!(in >> x)) ThrowInputError(where, "expected 7 numbers 'tx ty tz qx qy qz qw'");
    if (!std::isfinite(x)) ThrowInputError(where, "pose has a non-finite number");
  }
  Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  const double norm = q.norm();
  if (!(norm > 0.5 && norm < 1.5)) ThrowInputError(where, "quaternion is not of unit length");
  q.normalize();
  Rigid3d pose = Rigid3d::Identity();
  pose.linear() = q.toRotationMatrix();
  pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return pose;
}

bool IsValidRigid(const Rigid3d& transform, double tolerance) {
  if (!transform.matrix().allFinite()) return false;
  const Eigen::Matrix3d r = transform.linear();
  return (r * r.transpose() - Eigen::Matrix3d::Identity()).norm() < tolerance &&
         std::abs(r.determinant() - 1.0) < tolerance;
}

}  // namespace wheelsight::core
