// Pinhole camera with optional Brown-Conrady distortion, in OpenCV's frame:
// x right, y down, z forward; pixel centres at integer coordinates, so
// cx = (width - 1) / 2 is the middle of the image.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <string>

namespace wheelsight::core {

struct PinholeCamera {
  int width = 640;
  int height = 480;
  double fx = 525.0;
  double fy = 525.0;
  double cx = 319.5;
  double cy = 239.5;
  // OpenCV's distortion order (k1, k2, p1, p2, k3); all zero = ideal pinhole.
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;

  bool HasDistortion() const { return k1 != 0.0 || k2 != 0.0 || p1 != 0.0 || p2 != 0.0 || k3 != 0.0; }

  // Every field equal (doubles by ==: a NaN field equals nothing).
  bool operator==(const PinholeCamera& other) const {
    return width == other.width && height == other.height && fx == other.fx && fy == other.fy &&
           cx == other.cx && cy == other.cy && k1 == other.k1 && k2 == other.k2 && p1 == other.p1 &&
           p2 == other.p2 && k3 == other.k3;
  }
  bool operator!=(const PinholeCamera& other) const { return !(*this == other); }

  // Camera with the given size and horizontal field of view, square pixels,
  // principal point at the image centre.
  static PinholeCamera FromHorizontalFov(int width, int height, double hfov_deg);

  // Distorts a normalised image point (x/z, y/z).
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  // Inverse of Distort by fixed-point iteration (converges for the moderate
  // distortion of real lenses; exact when there is none).
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted) const;

  // Pixel of a point in the camera frame (z > 0 expected).
  Eigen::Vector2d Project(const Eigen::Vector3d& point_in_cam) const;
  // Ray through a pixel as (x, y, 1): multiply by a z-depth to get the point.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel) const;
  Eigen::Vector3d Unproject(double u, double v) const { return Unproject(Eigen::Vector2d(u, v)); }

  bool InImage(const Eigen::Vector2d& pixel) const {
    return pixel.x() > -0.5 && pixel.y() > -0.5 && pixel.x() < width - 0.5 && pixel.y() < height - 0.5;
  }

  // Throws InputError naming `where` if a field is out of range or non-finite.
  void Validate(const std::string& where) const;
};

// A field added to PinholeCamera must be added to operator== (and to the test
// PinholeCamera.EachFieldTakesPartInEquality); then update this size.
static_assert(sizeof(PinholeCamera) == 2 * sizeof(int) + 9 * sizeof(double),
              "PinholeCamera changed: compare the new field in operator==");

void to_json(nlohmann::json& j, const PinholeCamera& camera);
// Reads width, height, fx, fy, cx, cy and optional k1..k3; validates.
void from_json(const nlohmann::json& j, PinholeCamera& camera);

}  // namespace wheelsight::core
