#include "sensors/kinect_validation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/check.h"
#include "sensors/kinect_random.h"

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

FloorRange MeasureFloorRange(const cv::Mat& depth_m, const core::PinholeCamera& camera, int min_row, uint64_t seed) {
  WS_CHECK(depth_m.type() == CV_32F && depth_m.rows == camera.height && depth_m.cols == camera.width,
           "MeasureFloorRange: depth must be CV_32F on the camera grid");
  struct Point {
    Eigen::Vector3d p;
    int v;
  };
  std::vector<Point> points, low;
  for (int v = 0; v < depth_m.rows; ++v)
    for (int u = 0; u < depth_m.cols; ++u) {
      const float z = depth_m.at<float>(v, u);
      if (!(z > 0)) continue;
      points.push_back({camera.Unproject(u, v) * z, v});
      if (v >= min_row) low.push_back(points.back());
    }
  FloorRange out;
  if (low.size() < 100) return out;
  CounterRng rng(Mix64(seed ^ 0x464C4F4FULL));
  auto pick = [&]() -> const Point& { return low[static_cast<size_t>(rng.Uniform() * low.size()) % low.size()]; };
  int best_count = -1;
  Eigen::Vector3d best_n = Eigen::Vector3d::Zero();
  double best_d = 0;
  for (int it = 0; it < 2000; ++it) {
    const Eigen::Vector3d a = pick().p, b = pick().p, c = pick().p;
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-9) continue;
    n.normalize();
    if (n.y() > 0) n = -n;  // towards the camera (up = -y in OpenCV axes)
    if (std::abs(n.y()) < 0.6) continue;
    const double d = -n.dot(a);
    int count = 0;
    for (size_t i = 0; i < low.size(); i += 4) count += std::abs(n.dot(low[i].p) + d) < 0.03;
    if (count > best_count) {
      best_count = count;
      best_n = n;
      best_d = d;
    }
  }
  if (best_count <= 0) return out;
  std::vector<double> depths;
  for (const Point& q : points) {
    const double z = q.p.z();
    if (q.v >= 150 && std::abs(best_n.dot(q.p) + best_d) < 0.03 + 0.005 * z * z) depths.push_back(z);
  }
  if (depths.empty()) return out;
  std::sort(depths.begin(), depths.end());
  out.normal_in_cam = best_n;
  out.height_m = std::abs(best_d);
  out.axis_below_horizon_deg = std::asin(std::min(1.0, std::abs(best_n.z()))) * 180.0 / M_PI;
  out.inliers = static_cast<int>(depths.size());
  out.depth_p50_m = depths[depths.size() / 2];
  out.depth_p99_m = depths[depths.size() * 99 / 100];
  out.depth_max_m = depths.back();
  // Range to the floor at depth z along the axis ~ z / cos(axis tilt); sin(grazing) = height / range.
  const double range = out.depth_p99_m / std::cos(out.axis_below_horizon_deg * M_PI / 180.0);
  out.grazing_deg_at_p99 = std::asin(std::min(1.0, out.height_m / range)) * 180.0 / M_PI;
  return out;
}

}  // namespace wheelsight::sensors
