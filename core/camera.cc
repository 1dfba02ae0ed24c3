#include "core/camera.h"

#include <Eigen/Dense>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/check.h"

namespace wheelsight::core {

PinholeCamera PinholeCamera::FromHorizontalFov(int width, int height, double hfov_deg) {
  PinholeCamera camera;
  camera.width = width;
  camera.height = height;
  const double hfov_rad = hfov_deg * M_PI / 180.0;
  camera.fx = camera.fy = 0.5 * width / std::tan(0.5 * hfov_rad);
  camera.cx = 0.5 * (width - 1);
  camera.cy = 0.5 * (height - 1);
  return camera;
}

Eigen::Vector2d PinholeCamera::Distort(const Eigen::Vector2d& n) const {
  if (!HasDistortion()) return n;
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  return Eigen::Vector2d(x * radial + dx, y * radial + dy);
}

Eigen::Vector2d PinholeCamera::Undistort(const Eigen::Vector2d& d) const {
  if (!HasDistortion()) return d;
  // Newton iterations on Distort(n) = d with a numeric Jacobian.
  Eigen::Vector2d n = d;
  for (int iteration = 0; iteration < 20; ++iteration) {
    const Eigen::Vector2d residual = Distort(n) - d;
    if (residual.squaredNorm() < 1e-24) break;
    const double h = 1e-7;
    Eigen::Matrix2d jacobian;
    jacobian.col(0) = (Distort(n + Eigen::Vector2d(h, 0)) - Distort(n - Eigen::Vector2d(h, 0))) / (2 * h);
    jacobian.col(1) = (Distort(n + Eigen::Vector2d(0, h)) - Distort(n - Eigen::Vector2d(0, h))) / (2 * h);
    n -= jacobian.inverse() * residual;
  }
  return n;
}

Eigen::Vector2d PinholeCamera::Project(const Eigen::Vector3d& p) const {
  const Eigen::Vector2d d = Distort(Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()));
  return Eigen::Vector2d(fx * d.x() + cx, fy * d.y() + cy);
}

Eigen::Vector3d PinholeCamera::Unproject(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d d((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  const Eigen::Vector2d n = Undistort(d);
  return Eigen::Vector3d(n.x(), n.y(), 1.0);
}

void PinholeCamera::Validate(const std::string& where) const {
  auto finite = [&](double v, const char* name) {
    if (!std::isfinite(v)) ThrowInputError(where, std::string(name) + " is not a finite number");
  };
  if (width <= 0 || height <= 0 || width > 16384 || height > 16384) {
    ThrowInputError(where, "image size " + std::to_string(width) + "x" + std::to_string(height) +
                               " is outside 1..16384");
  }
  finite(fx, "fx"); finite(fy, "fy"); finite(cx, "cx"); finite(cy, "cy");
  finite(k1, "k1"); finite(k2, "k2"); finite(p1, "p1"); finite(p2, "p2"); finite(k3, "k3");
  if (fx <= 0 || fy <= 0) ThrowInputError(where, "focal lengths must be positive");
}

void to_json(nlohmann::json& j, const PinholeCamera& c) {
  j = nlohmann::json{{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy},
                     {"cx", c.cx},       {"cy", c.cy}};
  if (c.HasDistortion()) {
    j["distortion"] = {c.k1, c.k2, c.p1, c.p2, c.k3};
  }
}

void from_json(const nlohmann::json& j, PinholeCamera& c) {
  if (!j.is_object()) ThrowInputError("camera", "expected an object");
  auto number = [&](const char* key) {
    if (!j.contains(key) || !j.at(key).is_number()) ThrowInputError("camera", std::string("missing number '") + key + "'");
    return j.at(key).get<double>();
  };
  auto integer = [&](const char* key) {
    if (!j.contains(key) || !j.at(key).is_number_integer()) ThrowInputError("camera", std::string("missing integer '") + key + "'");
    return j.at(key).get<int>();
  };
  c.width = integer("width");
  c.height = integer("height");
  c.fx = number("fx");
  c.fy = number("fy");
  c.cx = number("cx");
  c.cy = number("cy");
  c.k1 = c.k2 = c.p1 = c.p2 = c.k3 = 0.0;
  if (j.contains("distortion")) {
    const auto& d = j.at("distortion");
    if (!d.is_array() || d.size() != 5) ThrowInputError("camera.distortion", "expected 5 numbers k1 k2 p1 p2 k3");
    for (const auto& v : d) if (!v.is_number()) ThrowInputError("camera.distortion", "expected numbers");
    c.k1 = d[0]; c.k2 = d[1]; c.p1 = d[2]; c.p2 = d[3]; c.k3 = d[4];
  }
  c.Validate("camera");
}

}  // namespace wheelsight::core
