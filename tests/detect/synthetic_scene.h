// Exact synthetic depth frames for the detection tests: an analytic
// ray-caster over a floor (y = 0), axis-aligned boxes and vertical walls in
// the floor frame (x right, y up, z ahead; camera at (0, height, 0)).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "core/frame.h"
#include "tests/detect/preset_for.h"

namespace wheelsight::detect::testing {

enum SyntheticClass : uint8_t { kNothing = 0, kFloor = 1, kWall = 2, kCeiling = 3, kRamp = 7, kObstacle = 8 };

struct SyntheticBox {
  Eigen::Vector3d min, max;  // floor frame
  cv::Vec3b color_bgr = cv::Vec3b(40, 40, 200);
};

struct SyntheticScene {
  double camera_height_m = 0.9;
  double pitch_deg = -20.0;   // negative = looking down
  double roll_deg = 0.0;      // positive = clockwise seen from behind
  bool floor = true;
  std::vector<SyntheticBox> boxes;
  // Walls z = wall_ahead_m (facing the camera) and x = +-side_wall_m; <= 0: none.
  double wall_ahead_m = 0.0;
  double side_wall_m = 0.0;
  double ceiling_m = 0.0;     // ceiling height; <= 0: none
  // A ramp across the whole width rising at ramp_slope_deg from its foot at
  // z = ramp_foot_m for ramp_length_m, then a level landing at its top
  // height (class kFloor) on to infinity; ramp_length_m <= 0: none.
  double ramp_foot_m = 0.0;
  double ramp_length_m = 0.0;
  double ramp_slope_deg = 0.0;
  core::PinholeCamera camera;  // default 640x480, f = 525
  double noise_per_m = 0.0;    // depth noise sigma = noise_per_m * z^2
  double max_range_m = 8.0;
  uint64_t seed = 1;
  cv::Vec3b floor_bgr = cv::Vec3b(120, 120, 120);
  cv::Vec3b wall_bgr = cv::Vec3b(220, 225, 230);
};

struct SyntheticFrame {
  core::Frame frame;
  cv::Mat truth_class;  // CV_8U SyntheticClass
  Eigen::Matrix3d world_from_cam_linear;  // columns: camera axes in the floor frame
  Eigen::Vector3d camera_in_world;
  // Camera -> floor frame for an exact check.
  Eigen::Vector3d ToWorld(const Eigen::Vector3d& p_in_cam) const {
    return world_from_cam_linear * p_in_cam + camera_in_world;
  }
};

inline SyntheticFrame RenderSynthetic(const SyntheticScene& s) {
  SyntheticFrame out;
  const double p = s.pitch_deg * M_PI / 180.0, r = s.roll_deg * M_PI / 180.0;
  const Eigen::Vector3d z_c(0, std::sin(p), std::cos(p));
  const Eigen::Vector3d y_c0(0, -std::cos(p), std::sin(p));
  const Eigen::Vector3d x_c0(1, 0, 0);
  const Eigen::Vector3d x_c = std::cos(r) * x_c0 + std::sin(r) * y_c0;
  const Eigen::Vector3d y_c = -std::sin(r) * x_c0 + std::cos(r) * y_c0;
  out.world_from_cam_linear.col(0) = x_c;
  out.world_from_cam_linear.col(1) = y_c;
  out.world_from_cam_linear.col(2) = z_c;
  out.camera_in_world = Eigen::Vector3d(0, s.camera_height_m, 0);
  const core::PinholeCamera& cam = s.camera;
  core::Frame& f = out.frame;
  f.sensor = "synthetic";
  f.depth_model = TestDepthModel();
  f.depth_camera = cam;
  f.color_camera = cam;
  f.depth_m = cv::Mat::zeros(cam.height, cam.width, CV_32F);
  f.color_bgr = cv::Mat::zeros(cam.height, cam.width, CV_8UC3);
  out.truth_class = cv::Mat::zeros(cam.height, cam.width, CV_8U);
  std::mt19937_64 rng(s.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d c = out.camera_in_world;
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d ray_cam((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      const Eigen::Vector3d d = out.world_from_cam_linear * ray_cam;  // t = z-depth
      double best = inf;
      uint8_t cls = kNothing;
      cv::Vec3b colour(0, 0, 0);
      auto consider = [&](double t, uint8_t k, const cv::Vec3b& col) {
        if (t > 1e-6 && t < best) { best = t; cls = k; colour = col; }
      };
      const bool ramp = s.ramp_length_m > 0;
      if (s.floor && d.y() < 0) {
        const double t = -c.y() / d.y();
        if (!ramp || c.z() + t * d.z() < s.ramp_foot_m) consider(t, kFloor, s.floor_bgr);
      }
      if (ramp) {
        // Incline y = (z - foot) tan(slope) for foot <= z <= foot + length.
        const double k = std::tan(s.ramp_slope_deg * M_PI / 180.0);
        const double denom = d.z() * k - d.y();
        if (std::abs(denom) > 1e-12) {
          const double t = (c.y() - (c.z() - s.ramp_foot_m) * k) / denom;
          const double z = c.z() + t * d.z();
          if (z >= s.ramp_foot_m && z <= s.ramp_foot_m + s.ramp_length_m) consider(t, kRamp, s.floor_bgr);
        }
        const double top = s.ramp_length_m * k;
        if (d.y() < 0 && c.y() > top) {
          const double t = (top - c.y()) / d.y();
          if (c.z() + t * d.z() > s.ramp_foot_m + s.ramp_length_m) consider(t, kFloor, s.floor_bgr);
        }
      }
      if (s.ceiling_m > 0 && d.y() > 0) consider((s.ceiling_m - c.y()) / d.y(), kCeiling, s.wall_bgr);
      if (s.wall_ahead_m > 0 && d.z() > 0) consider((s.wall_ahead_m - c.z()) / d.z(), kWall, s.wall_bgr);
      if (s.side_wall_m > 0 && d.x() > 0) consider((s.side_wall_m - c.x()) / d.x(), kWall, s.wall_bgr);
      if (s.side_wall_m > 0 && d.x() < 0) consider((-s.side_wall_m - c.x()) / d.x(), kWall, s.wall_bgr);
      for (const SyntheticBox& b : s.boxes) {
        double t0 = -inf, t1 = inf;
        bool hit = true;
        for (int a = 0; a < 3 && hit; ++a) {
          if (std::abs(d(a)) < 1e-12) {
            if (c(a) < b.min(a) || c(a) > b.max(a)) hit = false;
            continue;
          }
          double ta = (b.min(a) - c(a)) / d(a), tb = (b.max(a) - c(a)) / d(a);
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
          if (t0 > t1) hit = false;
        }
        if (hit) consider(t0, kObstacle, b.color_bgr);
      }
      if (best == inf || best > s.max_range_m) continue;
      double z = best;
      if (s.noise_per_m > 0) z += s.noise_per_m * z * z * gauss(rng);
      f.depth_m.at<float>(v, u) = static_cast<float>(z);
      f.color_bgr.at<cv::Vec3b>(v, u) = colour;
      out.truth_class.at<uint8_t>(v, u) = cls;
    }
  }
  return out;
}

// Ground mask scoring like the contract: true ground = floor class; pixels
// within 2 px of a class boundary and pixels without depth are excluded.
struct MaskScore {
  double tp = 0.0, fp = 0.0;
  int ground = 0, non_ground = 0;
};

inline MaskScore ScoreGroundMask(const cv::Mat& predicted, const cv::Mat& truth_class, const cv::Mat& depth_m) {
  MaskScore score;
  int tp = 0, fp = 0;
  const int band = 2;
  for (int v = 0; v < truth_class.rows; ++v) {
    for (int u = 0; u < truth_class.cols; ++u) {
      const uint8_t k = truth_class.at<uint8_t>(v, u);
      if (k == kNothing || !(depth_m.at<float>(v, u) > 0.0f)) continue;
      bool near_boundary = false;
      for (int dv = -band; dv <= band && !near_boundary; ++dv) {
        for (int du = -band; du <= band; ++du) {
          const int y = v + dv, x = u + du;
          if (y < 0 || x < 0 || y >= truth_class.rows || x >= truth_class.cols) continue;
          if (truth_class.at<uint8_t>(y, x) != k) { near_boundary = true; break; }
        }
      }
      if (near_boundary) continue;
      const bool pred = predicted.at<uint8_t>(v, u) != 0;
      if (k == kFloor) { ++score.ground; tp += pred; }
      else { ++score.non_ground; fp += pred; }
    }
  }
  score.tp = score.ground ? static_cast<double>(tp) / score.ground : 1.0;
  score.fp = score.non_ground ? static_cast<double>(fp) / score.non_ground : 0.0;
  return score;
}

}  // namespace wheelsight::detect::testing
