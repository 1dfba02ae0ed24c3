// The one frame type every source (simulated or live) delivers and every
// detector consumes. Detectors see only this: never the scene or the truth.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "core/camera.h"
#include "core/depth_model.h"
#include "core/pose.h"

namespace wheelsight::core {

struct Frame {
  double timestamp_s = 0.0;
  int64_t index = 0;        // position in its sequence, 0-based
  std::string sensor;       // "ideal", "kinect_v1", "bumblebee2", "tum", "live:..." (a label, never a switch)
  // What the depth source is: modality, noise law, range, frame rate
  // (core/depth_model.h). The detectors derive their noise and time
  // constants from it.
  DepthModel depth_model;

  // Depth (z along the optical axis, metres, CV_32F, 0 = no reading) on the
  // grid of `depth_camera`. For the Kinect this is the IR camera, for stereo
  // the rectified left camera. Ground masks are written on this grid.
  PinholeCamera depth_camera;
  cv::Mat depth_m;

  // Colour image (CV_8UC3, OpenCV's BGR order in memory) on `color_camera`'s grid.
  PinholeCamera color_camera;
  cv::Mat color_bgr;
  // Rigid transform from the colour camera to the depth camera.
  Rigid3d depth_from_color = Rigid3d::Identity();
  // Depth registered to the colour camera's grid (CV_32F metres, 0 = none); may be empty.
  cv::Mat registered_depth_m;

  // Sensor-specific raw data; empty when the sensor has none.
  cv::Mat raw_disparity;    // Kinect: CV_16U 11-bit raw disparity, 2047 = no reading
  cv::Mat ir;               // Kinect: CV_8U or CV_16U IR image
  cv::Mat left, right;      // stereo: rectified pair (CV_8U grey or CV_8UC3 BGR)
  cv::Mat disparity_px;     // stereo: CV_32F disparity of the left view in pixels, 0 = no match
  double baseline_m = 0.0;  // stereo baseline (0 when not stereo)

  // Gravity direction measured by the device (unit vector in the depth
  // camera frame, pointing down), where the source has an accelerometer.
  std::optional<Eigen::Vector3d> gravity_in_cam;

  bool HasDepth() const { return !depth_m.empty(); }
};

}  // namespace wheelsight::core
