// Exact frames for the hazard detector tests: an analytic ray-caster over
// axis-aligned boxes in the floor frame (x right, y up, z ahead; camera at
// (0, height, 0) pitched down), so drop-offs (a floor box that ends), stairs
// (stacked boxes) and doorways (wall boxes with a gap) have exact depth and
// exact answers. Also the floor frame, floor points and ground mask the
// pipeline would hand the detectors, from the true plane.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <vector>

#include "core/frame.h"
#include "detect/depth_geometry.h"
#include "detect/detections.h"
#include "detect/floor_frame.h"
#include "tests/detect/preset_for.h"

namespace wheelsight::detect::testing {

struct HazardBox {
  Eigen::Vector3d min, max;
  cv::Vec3b bgr = cv::Vec3b(128, 128, 128);
};

struct HazardScene {
  double camera_height_m = 0.9;
  double pitch_deg = -20.0;
  // Heading about the world's up axis (deg): edges along the world's x axis
  // are then seen at this angle to the image rows.
  double yaw_deg = 0.0;
  std::vector<HazardBox> boxes;
  core::PinholeCamera camera;  // default 640x480, f = 525

  void AddFloor(double z0, double z1, double top_y, double half_width = 3.0, cv::Vec3b bgr = cv::Vec3b(150, 150, 150)) {
    boxes.push_back({Eigen::Vector3d(-half_width, top_y - 0.5, z0), Eigen::Vector3d(half_width, top_y, z1), bgr});
  }
};

struct HazardFrame {
  core::Frame frame;
  GroundPlane plane;           // the true floor plane in the camera frame
  RayTable rays;
  cv::Mat points_in_floor;     // CV_32FC3
  cv::Mat ground_mask;         // |height| <= 0.02 m
};

inline HazardFrame RenderHazardScene(const HazardScene& s) {
  HazardFrame out;
  const double p = s.pitch_deg * M_PI / 180.0;
  Eigen::Matrix3d world_from_cam;
  world_from_cam.col(0) = Eigen::Vector3d(1, 0, 0);
  world_from_cam.col(1) = Eigen::Vector3d(0, -std::cos(p), std::sin(p));
  world_from_cam.col(2) = Eigen::Vector3d(0, std::sin(p), std::cos(p));
  world_from_cam = Eigen::AngleAxisd(s.yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix() * world_from_cam;
  const Eigen::Vector3d c(0, s.camera_height_m, 0);
  const core::PinholeCamera& cam = s.camera;
  core::Frame& f = out.frame;
  f.sensor = "ideal";
  f.depth_model = TestDepthModel();
  f.depth_camera = f.color_camera = cam;
  f.depth_m = cv::Mat::zeros(cam.height, cam.width, CV_32F);
  f.color_bgr = cv::Mat::zeros(cam.height, cam.width, CV_8UC3);
  const double inf = std::numeric_limits<double>::infinity();
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d d = world_from_cam * Eigen::Vector3d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      double best = inf;
      cv::Vec3b colour(0, 0, 0);
      for (const HazardBox& b : s.boxes) {
        double t0 = 1e-6, t1 = inf;
        bool hit = true;
        for (int k = 0; k < 3 && hit; ++k) {
          if (std::abs(d[k]) < 1e-12) {
            if (c[k] < b.min[k] || c[k] > b.max[k]) hit = false;
            continue;
          }
          double a = (b.min[k] - c[k]) / d[k], e = (b.max[k] - c[k]) / d[k];
          if (a > e) std::swap(a, e);
          t0 = std::max(t0, a), t1 = std::min(t1, e);
          if (t0 > t1) hit = false;
        }
        if (hit && t0 < best) best = t0, colour = b.bgr;
      }
      if (best < 10.0) {
        f.depth_m.at<float>(v, u) = static_cast<float>(best);  // t is the z-depth (ray z = 1)
        f.color_bgr.at<cv::Vec3b>(v, u) = colour;
      }
    }
  }
  out.plane.normal_in_cam = world_from_cam.transpose() * Eigen::Vector3d(0, 1, 0);
  out.plane.offset_m = s.camera_height_m;
  out.plane.camera_height_m = s.camera_height_m;
  out.plane.pitch_deg = s.pitch_deg;
  out.rays = RayTable(cam);
  const FloorFrame floor(out.plane);
  out.points_in_floor = ComputeFloorPoints(f.depth_m, out.rays, floor, FloorPointsOptions());
  out.ground_mask = cv::Mat::zeros(f.depth_m.size(), CV_8U);
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const float h = out.points_in_floor.at<cv::Vec3f>(v, u)[1];
      if (std::abs(h) <= 0.02f) out.ground_mask.at<uint8_t>(v, u) = 255;
    }
  }
  return out;
}

}  // namespace wheelsight::detect::testing
