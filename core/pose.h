// Rigid transforms. Names follow target_from_source (COLMAP's rule):
// point_in_cam = cam_from_world * point_in_world.
#pragma once

#include <Eigen/Geometry>
#include <string>

namespace wheelsight::core {

using Rigid3d = Eigen::Isometry3d;

// Rotation from OpenCV camera axes (x right, y down, z forward) to glTF-style
// axes of a body that looks toward its -Z (x right, y up): diag(1, -1, -1).
inline Eigen::Matrix3d GltfFromOpenCvRotation() {
  return Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
}

// TUM pose line "tx ty tz qx qy qz qw" of world_from_cam.
std::string FormatTumPose(const Rigid3d& world_from_cam);
// Parses the 7 numbers of a TUM pose; throws InputError naming `where` when
// the numbers are missing, non-finite, or the quaternion is degenerate.
Rigid3d ParseTumPose(const std::string& seven_numbers, const std::string& where);

// True when every entry of the 3x4 matrix is finite and the rotation is orthonormal.
bool IsValidRigid(const Rigid3d& transform, double tolerance = 1e-6);

}  // namespace wheelsight::core
