#include "detect/hazard_geometry.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace wheelsight::detect {

double HorizontalDistanceToSegment(const Segment3& segment) {
  const Eigen::Vector2d a(segment.a_in_floor.x(), segment.a_in_floor.z());
  const Eigen::Vector2d b(segment.b_in_floor.x(), segment.b_in_floor.z());
  const Eigen::Vector2d d = b - a;
  const double len2 = d.squaredNorm();
  double t = len2 > 0 ? -a.dot(d) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (a + t * d).norm();
}

double HorizontalDistanceToSegment(const Segment3& segment, const Eigen::Vector3d& from) {
  Segment3 seen_from = segment;
  seen_from.a_in_floor -= from, seen_from.b_in_floor -= from;
  return HorizontalDistanceToSegment(seen_from);
}

std::vector<cv::Point> SamplePixels(const LineSegment2& segment, double step_px, cv::Size size) {
  std::vector<cv::Point> out;
  const double len = segment.LengthPx();
  const int n = std::max(1, static_cast<int>(std::floor(len / step_px)));
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    const int u = static_cast<int>(std::lround(segment.a.x + t * (segment.b.x - segment.a.x)));
    const int v = static_cast<int>(std::lround(segment.a.y + t * (segment.b.y - segment.a.y)));
    if (u >= 0 && v >= 0 && u < size.width && v < size.height) out.emplace_back(u, v);
  }
  return out;
}

std::vector<FloorLineFit> FitFloorLines(const std::vector<FloorPoint2>& points, double inlier_m,
                                        double inlier_per_m, int min_support, double min_length_m,
                                        int max_lines, int iterations, uint64_t seed) {
  std::vector<FloorLineFit> out;
  std::vector<int> remaining(points.size());
  for (size_t i = 0; i < points.size(); ++i) remaining[i] = static_cast<int>(i);
  std::mt19937_64 rng(seed);
  // Each point's inlier tolerance, once (not per hypothesis).
  std::vector<double> tolerance_of(points.size());
  for (size_t i = 0; i < points.size(); ++i) tolerance_of[i] = inlier_m + inlier_per_m * std::hypot(points[i].x, points[i].z);
  std::vector<int> inl;  // reused across hypotheses
  for (int line = 0; line < max_lines && static_cast<int>(remaining.size()) >= min_support; ++line) {
    std::uniform_int_distribution<size_t> pick(0, remaining.size() - 1);
    std::vector<int> best;
    for (int it = 0; it < iterations; ++it) {
      const FloorPoint2& p = points[remaining[pick(rng)]];
      const FloorPoint2& q = points[remaining[pick(rng)]];
      Eigen::Vector2d d(q.x - p.x, q.z - p.z);
      if (d.norm() < 0.05) continue;
      d.normalize();
      const Eigen::Vector2d n(-d.y(), d.x());
      inl.clear();
      for (int idx : remaining) {
        const FloorPoint2& r = points[idx];
        if (std::abs(n.dot(Eigen::Vector2d(r.x - p.x, r.z - p.z))) <= tolerance_of[idx]) inl.push_back(idx);
      }
      if (inl.size() > best.size()) best.swap(inl);
    }
    if (static_cast<int>(best.size()) < min_support) break;
    // Total least squares refinement, then inliers once more against it.
    for (int pass = 0; pass < 2; ++pass) {
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (int idx : best) mean += Eigen::Vector2d(points[idx].x, points[idx].z);
      mean /= static_cast<double>(best.size());
      Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
      for (int idx : best) {
        const Eigen::Vector2d r = Eigen::Vector2d(points[idx].x, points[idx].z) - mean;
        cov += r * r.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
      const Eigen::Vector2d d = eig.eigenvectors().col(1);
      const Eigen::Vector2d n(-d.y(), d.x());
      inl.clear();
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (int idx : remaining) {
        const Eigen::Vector2d r = Eigen::Vector2d(points[idx].x, points[idx].z) - mean;
        if (std::abs(n.dot(r)) <= tolerance_of[idx]) {
          inl.push_back(idx);
          lo = std::min(lo, d.dot(r));
          hi = std::max(hi, d.dot(r));
        }
      }
      if (static_cast<int>(inl.size()) < min_support) {
        best.clear();
        break;
      }
      best.swap(inl);
      if (pass == 1) {
        FloorLineFit fit;
        fit.a = mean + lo * d;
        fit.b = mean + hi * d;
        if (fit.a.x() > fit.b.x()) std::swap(fit.a, fit.b);
        fit.inliers = best;
        if ((fit.b - fit.a).norm() >= min_length_m) out.push_back(fit);
      }
    }
    if (best.empty()) break;
    std::vector<char> used(points.size(), 0);
    for (int idx : best) used[idx] = 1;
    std::vector<int> next;
    for (int idx : remaining) if (!used[idx]) next.push_back(idx);
    remaining.swap(next);
  }
  return out;
}

}  // namespace wheelsight::detect
