// `--source stereo:CALIB.yml`: two V4L2 cameras (or one side-by-side camera
// delivering left|right in one image) rectified with an OpenCV stereo
// calibration, matched by the project's stereo matcher (sensors/stereo_matcher.h).
//
// CALIB.yml (cv::FileStorage YAML or XML, what cv::stereoCalibrate gives; read
// by the strict reader of live/opencv_storage_reader.h, not by OpenCV):
//   K1, D1, K2, D2   3x3 camera matrices and distortion vectors (1x4..1x14)
//   R, T             rotation and translation of the right camera from the
//                    left (x_right = R x_left + T), T in metres
//   image_width, image_height   or   image_size: [w, h]
//   optional: E, F, R1, R2, P1, P2, Q (ignored: rectification is recomputed)
// Strict: a missing or unknown key is an error naming the file, line and key.
// Any rectified pair (e.g. a Bumblebee2 through its own SDK's output) is an
// ordinary stereo pair with D = 0, R = I, T = (-B, 0, 0).
#pragma once

#include <chrono>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>

#include "live/source.h"
#include "sensors/stereo_matcher.h"

namespace wheelsight::live {

struct StereoCalibration {
  cv::Mat k1, d1, k2, d2, r, t;  // CV_64F
  cv::Size image_size;
};

// Reads and checks CALIB.yml; throws core::InputError naming the file and key.
StereoCalibration ReadStereoCalibration(const std::string& path);

// Rectification maps and the rectified left camera.
struct StereoRectification {
  cv::Mat map_left_x, map_left_y, map_right_x, map_right_y;
  core::PinholeCamera rectified;  // left, after rectification
  double baseline_m = 0.0;
};
StereoRectification ComputeRectification(const StereoCalibration& calibration);

// A rectified pair to a Frame (the Bumblebee2 sensor's layout): left/right
// grey, colour = rectified left, disparity from MatchStereo, depth = f B / d.
core::Frame StereoFrame(const cv::Mat& left_bgr, const cv::Mat& right_bgr, const StereoRectification& rect,
                        const sensors::StereoMatcherOptions& matcher);

class StereoSource : public LiveSource {
 public:
  StereoSource(std::string calibration_path, const LiveSourceOptions& options);
  std::string Name() const override { return "stereo:" + calibration_path_; }
  std::string SensorModel() const override { return "stereo"; }
  core::DepthModel DescribeDepth() const override;
  void Open() override;
  LiveResult Next(double timeout_s) override;
  void Close() override;
  core::SequenceManifest RecordingManifest() const override;

 private:
  void OpenCapture(cv::VideoCapture* capture, const std::string& device, cv::Size size);
  std::string calibration_path_;
  LiveSourceOptions options_;
  StereoCalibration calibration_;
  StereoRectification rect_;
  sensors::StereoMatcherOptions matcher_;
  cv::VideoCapture left_, right_;
  bool side_by_side_ = false;
  bool from_file_ = false;
  int64_t next_index_ = 0;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace wheelsight::live
