#include "sensors/kinect_validation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/check.h"

namespace wheelsight::sensors {
namespace {

struct Sample {
  double u, v, value;
};

// Least-squares plane value = a + b u + c v over the kept samples.
Eigen::Vector3d FitPlane(const std::vector<Sample>& s, const std::vector<uint8_t>& keep) {
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < s.size(); ++i) {
    if (!keep[i]) continue;
    const Eigen::Vector3d row(1.0, s[i].u, s[i].v);
    ata += row * row.transpose();
    atb += row * s[i].value;
  }
  return ata.ldlt().solve(atb);
}

// Residual function maps (sample, fitted value) to the reported residual.
template <typename Residual>
PlaneResidual Measure(const std::vector<Sample>& samples, int pixels, Residual residual) {
  PlaneResidual out;
  out.valid = static_cast<int>(samples.size());
  out.valid_fraction = pixels > 0 ? static_cast<double>(samples.size()) / pixels : 0.0;
  if (samples.size() < 10) return out;
  std::vector<uint8_t> keep(samples.size(), 1);
  Eigen::Vector3d plane = FitPlane(samples, keep);
  auto fitted = [&](const Sample& s) { return plane[0] + plane[1] * s.u + plane[2] * s.v; };
  // Sigma clipping: drop residuals beyond 4 RMS of the kept ones, refit,
  // three times (a median-based sigma fails on quantised readings, where
  // most residuals of a flat wall are identical).
  for (int pass = 0; pass < 3; ++pass) {
    double sum2 = 0;
    int n = 0;
    for (size_t i = 0; i < samples.size(); ++i) {
      if (!keep[i]) continue;
      const double r = samples[i].value - fitted(samples[i]);
      sum2 += r * r;
      ++n;
    }
    const double limit = 4.0 * std::sqrt(sum2 / std::max(1, n)) + 1e-12;
    for (size_t i = 0; i < samples.size(); ++i) keep[i] = std::abs(samples[i].value - fitted(samples[i])) <= limit;
    plane = FitPlane(samples, keep);
  }
  double sum2 = 0;
  int n = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!keep[i]) continue;
    const double r = residual(samples[i], fitted(samples[i]));
    sum2 += r * r;
    ++n;
  }
  out.inliers = n;
  out.a = plane[0];
  out.b = plane[1];
  out.c = plane[2];
  out.rms = n > 0 ? std::sqrt(sum2 / n) : 0.0;
  return out;
}

}  // namespace

cv::Rect CentralRoi(const cv::Size& image, int size) {
  return cv::Rect((image.width - size) / 2, (image.height - size) / 2, size, size) & cv::Rect(0, 0, image.width, image.height);
}

PlaneResidual RawDisparityPlaneResidual(const cv::Mat& raw, const cv::Rect& roi) {
  WS_CHECK(raw.type() == CV_16U, "raw disparity must be CV_16U");
  std::vector<Sample> samples;
  for (int v = roi.y; v < roi.y + roi.height; ++v) {
    for (int u = roi.x; u < roi.x + roi.width; ++u) {
      const uint16_t value = raw.at<uint16_t>(v, u);
      if (value < 2047) samples.push_back({static_cast<double>(u), static_cast<double>(v), static_cast<double>(value)});
    }
  }
  PlaneResidual out = Measure(samples, roi.area(), [](const Sample& s, double fit) { return s.value - fit; });
  double sum = 0;
  for (const Sample& s : samples) sum += s.value;
  out.mean = samples.empty() ? 0.0 : sum / samples.size();
  return out;
}

PlaneResidual DepthPlaneResidual(const cv::Mat& depth_m, const cv::Rect& roi) {
  WS_CHECK(depth_m.type() == CV_32F, "depth must be CV_32F");
  std::vector<Sample> samples;
  for (int v = roi.y; v < roi.y + roi.height; ++v) {
    for (int u = roi.x; u < roi.x + roi.width; ++u) {
      const float z = depth_m.at<float>(v, u);
      if (z > 0) samples.push_back({static_cast<double>(u), static_cast<double>(v), 1.0 / z});
    }
  }
  PlaneResidual out =
      Measure(samples, roi.area(), [](const Sample& s, double fit) { return 1.0 / s.value - 1.0 / fit; });
  double sum = 0;
  for (const Sample& s : samples) sum += 1.0 / s.value;
  out.mean = samples.empty() ? 0.0 : sum / samples.size();
  return out;
}

}  // namespace wheelsight::sensors
