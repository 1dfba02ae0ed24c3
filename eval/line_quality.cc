#include "eval/line_quality.h"

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "core/sequence.h"
#include "detect/depth_geometry.h"
#include "detect/pipeline.h"

namespace wheelsight::eval {

bool TrueBoundaryOptions::Check(std::string* why) const {
  if (!(depth_jump_m > 0 && depth_jump_per_m >= 0 && normal_angle_deg > 0 && normal_probe_px >= 1)) {
    if (why) *why = "true boundary options: jumps > 0, angle > 0, probe >= 1";
    return false;
  }
  return true;
}

void LineQuality::Add(const LineQuality& o) {
  detected_length_px += o.detected_length_px;
  matched_length_px += o.matched_length_px;
  boundary_px += o.boundary_px;
  recalled_px += o.recalled_px;
  segments += o.segments;
}

cv::Mat TrueBoundaryImage(const GroundTruthFrame& truth, const core::PinholeCamera& camera,
                          const TrueBoundaryOptions& options) {
  const cv::Mat& depth = truth.depth_m;
  WS_CHECK(depth.type() == CV_32F && depth.cols == camera.width && depth.rows == camera.height,
           "truth depth must be CV_32F on the camera grid");
  const bool classes = options.class_changes && !truth.class_id.empty();
  if (classes) WS_CHECK(truth.class_id.size() == depth.size(), "class image size differs from the depth");
  const detect::RayTable rays(camera);
  const int rows = depth.rows, cols = depth.cols, p = options.normal_probe_px;
  // Normals from the exact depth.
  cv::Mat normals(depth.size(), CV_32FC3, cv::Scalar(0, 0, 0));
  for (int v = p; v < rows - p; ++v) {
    for (int u = p; u < cols - p; ++u) {
      const float zl = depth.at<float>(v, u - p), zr = depth.at<float>(v, u + p);
      const float zt = depth.at<float>(v - p, u), zb = depth.at<float>(v + p, u);
      if (!(zl > 0 && zr > 0 && zt > 0 && zb > 0)) continue;
      // No normal across a depth jump (it would mix two surfaces).
      const float z = depth.at<float>(v, u);
      const double jump = options.depth_jump_m + options.depth_jump_per_m * z;
      if (std::abs(zl - z) > jump || std::abs(zr - z) > jump || std::abs(zt - z) > jump || std::abs(zb - z) > jump) continue;
      const Eigen::Vector3d n = (rays.Point(u + p, v, zr) - rays.Point(u - p, v, zl))
                                    .cross(rays.Point(u, v + p, zb) - rays.Point(u, v - p, zt));
      if (n.norm() < 1e-12) continue;
      const Eigen::Vector3d nn = n.normalized();
      normals.at<cv::Vec3f>(v, u) = cv::Vec3f(nn.x(), nn.y(), nn.z());
    }
  }
  const double cos_limit = std::cos(options.normal_angle_deg * M_PI / 180.0);
  cv::Mat out = cv::Mat::zeros(depth.size(), CV_8U);
  auto differ = [&](int v0, int u0, int v1, int u1) {
    const float a = depth.at<float>(v0, u0), b = depth.at<float>(v1, u1);
    if ((a > 0) != (b > 0)) return true;
    if (classes && truth.class_id.at<uint8_t>(v0, u0) != truth.class_id.at<uint8_t>(v1, u1)) return true;
    if (!(a > 0)) return false;
    if (std::abs(a - b) > options.depth_jump_m + options.depth_jump_per_m * std::min(a, b)) return true;
    // Normals p pixels out on either side (the probes of the pair's own
    // normals straddle a crease and blur it).
    const int du = u1 - u0, dv = v1 - v0;
    const int ua = u0 - du * p, va = v0 - dv * p, ub = u1 + du * p, vb = v1 + dv * p;
    if (ua < 0 || va < 0 || ub >= cols || vb >= rows) return false;
    const cv::Vec3f na = normals.at<cv::Vec3f>(va, ua), nb = normals.at<cv::Vec3f>(vb, ub);
    if (na.dot(na) < 0.5f || nb.dot(nb) < 0.5f) return false;
    return std::abs(na.dot(nb)) < cos_limit;
  };
  for (int v = 0; v < rows; ++v) {
    for (int u = 0; u < cols; ++u) {
      // Mark both pixels of a differing pair: the boundary lies between them.
      if (u + 1 < cols && differ(v, u, v, u + 1)) out.at<uint8_t>(v, u) = out.at<uint8_t>(v, u + 1) = 255;
      if (v + 1 < rows && differ(v, u, v + 1, u)) out.at<uint8_t>(v, u) = out.at<uint8_t>(v + 1, u) = 255;
    }
  }
  // Normals are undefined within the probe of the image border: no boundary there.
  return out;
}

LineQuality ScoreLines(const std::vector<detect::LineSegment2>& segments, const cv::Mat& boundary, double tolerance_px) {
  WS_CHECK(boundary.type() == CV_8U, "boundary must be CV_8U");
  LineQuality q;
  q.segments = static_cast<int>(segments.size());
  cv::Mat dist_to_boundary;
  cv::distanceTransform(boundary == 0, dist_to_boundary, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::Mat drawn = cv::Mat::zeros(boundary.size(), CV_8U);
  for (const detect::LineSegment2& s : segments) {
    const double len = s.LengthPx();
    q.detected_length_px += len;
    // Length within tolerance: samples every 0.5 px, each carrying its share of the length.
    const int n = std::max(1, static_cast<int>(std::ceil(len / 0.5)));
    double matched = 0;
    for (int i = 0; i < n; ++i) {
      const double t = (i + 0.5) / n;
      const int u = static_cast<int>(std::lround(s.a.x + t * (s.b.x - s.a.x)));
      const int v = static_cast<int>(std::lround(s.a.y + t * (s.b.y - s.a.y)));
      if (u < 0 || v < 0 || u >= boundary.cols || v >= boundary.rows) continue;
      if (dist_to_boundary.at<float>(v, u) <= tolerance_px) matched += len / n;
    }
    q.matched_length_px += matched;
    cv::line(drawn, cv::Point(static_cast<int>(std::lround(s.a.x)), static_cast<int>(std::lround(s.a.y))),
             cv::Point(static_cast<int>(std::lround(s.b.x)), static_cast<int>(std::lround(s.b.y))), 255, 1, cv::LINE_8);
  }
  cv::Mat dist_to_lines;
  cv::distanceTransform(drawn == 0, dist_to_lines, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  for (int v = 0; v < boundary.rows; ++v) {
    const uint8_t* b = boundary.ptr<uint8_t>(v);
    const float* d = dist_to_lines.ptr<float>(v);
    for (int u = 0; u < boundary.cols; ++u) {
      if (!b[u]) continue;
      ++q.boundary_px;
      if (d[u] <= tolerance_px) ++q.recalled_px;
    }
  }
  return q;
}

LineQualityRun MeasureLineQuality(const std::string& sequence_dir, const LineQualityRunOptions& options) {
  WS_CHECK(options.stride >= 1, "stride must be >= 1");
  const core::SequenceReader sequence(sequence_dir);
  LineQualityRun run;
  run.sequence = sequence_dir;
  run.sensor = sequence.manifest().sensor;
  detect::RayTable rays;
  for (int i = 0; i < sequence.size(); i += options.stride) {
    const std::string gt_dir = sequence.GroundTruthDir(i);
    if (gt_dir.empty()) continue;
    const GroundTruthFrame truth = ReadGroundTruthFrame(gt_dir);
    const core::Frame frame = sequence.ReadFrame(i);
    if (!rays.Matches(frame.depth_camera)) rays = detect::RayTable(frame.depth_camera);
    // The colour on the depth grid: through the exact depth, so a Kinect's
    // holes do not blank the image.
    const cv::Mat colour = detect::ColorOnDepthGrid(frame, truth.depth_m, rays);
    if (colour.empty()) continue;
    const cv::Mat valid = truth.depth_m > 0.0f;
    const cv::Mat boundary = TrueBoundaryImage(truth, frame.depth_camera, options.boundary);
    run.ridge.Add(ScoreLines(detect::DetectRidgeLines(colour, options.ridge).segments, boundary, options.tolerance_px));
    run.canny.Add(ScoreLines(detect::DetectCannyLines(colour, options.canny).segments, boundary, options.tolerance_px));
    ++run.frames;
  }
  if (run.frames == 0) core::ThrowInputError(sequence_dir, "no frame with ground truth (gt/) and a colour image");
  return run;
}

}  // namespace wheelsight::eval
