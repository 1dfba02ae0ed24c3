#include "eval/plane_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/check.h"
#include "core/sequence.h"
#include "core/statistics.h"
#include "detect/disparity_cleanup.h"
#include "detect/presets.h"
#include "eval/ground_truth_reader.h"
#include "eval/metrics.h"

namespace wheelsight::eval {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

void WriteFileAtomic(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) core::ThrowInputError(path, "cannot open for writing");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) core::ThrowInputError(path, "write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) core::ThrowInputError(path, "cannot rename into place: " + ec.message());
}

json Opt(const std::optional<double>& x) { return x ? json(*x) : json(nullptr); }

}  // namespace

bool PlaneBenchOptions::Check(std::string* why) const {
  if (max_frames < 0) {
    if (why) *why = "max_frames must be >= 0";
    return false;
  }
  if (repeats < 1 || repeats > 1000) {
    if (why) *why = "repeats must be in [1, 1000]";
    return false;
  }
  if (!(min_true_ground_fraction >= 0.0 && min_true_ground_fraction <= 1.0)) {
    if (why) *why = "min_true_ground_fraction must be in [0, 1]";
    return false;
  }
  return true;
}

double NormalAngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = std::abs(a.normalized().dot(b.normalized()));
  return std::acos(std::min(1.0, c)) * 180.0 / M_PI;
}

cv::Mat GridCloud(const cv::Mat& depth_m, const detect::RayTable& rays, const detect::GroundPlaneOptions& options) {
  WS_CHECK(depth_m.type() == CV_32F && depth_m.cols == rays.width() && depth_m.rows == rays.height(),
           "GridCloud: depth must be CV_32F on the ray table's grid");
  const int stride = std::max(1, options.grid_stride_px);
  std::vector<cv::Vec3f> points;
  for (int v = 0; v < depth_m.rows; v += stride) {
    const float* z = depth_m.ptr<float>(v);
    const float* rx = rays.RayX(v);
    const float* ry = rays.RayY(v);
    for (int u = 0; u < depth_m.cols; u += stride) {
      if (!(z[u] >= options.min_depth_m && z[u] <= options.max_depth_m)) continue;
      points.emplace_back(rx[u] * z[u], ry[u] * z[u], z[u]);
    }
  }
  return points.empty() ? cv::Mat(0, 1, CV_32FC3) : cv::Mat(points, true);
}

PlaneBenchResult RunPlaneBench(const std::string& sequence_dir, const PlaneBenchOptions& options) {
  std::string why;
  if (!options.Check(&why)) core::ThrowInputError("plane bench options", why);
  const core::SequenceReader reader(sequence_dir);
  if (reader.size() == 0) core::ThrowInputError(sequence_dir, "has no frames");
  PlaneBenchResult result;
  result.sequence_dir = sequence_dir;
  result.sensor = reader.IsTum() ? std::string("tum") : reader.manifest().sensor;
  const detect::PipelineOptions pipeline =
      options.pipeline.value_or(detect::OptionsForDepthModel(reader.manifest().depth_model));
  result.ground_plane = pipeline.ground_plane;
  if (!result.ground_plane.Check(&why)) core::ThrowInputError("ground plane options", why);
  const int n = options.max_frames > 0 ? std::min(options.max_frames, reader.size()) : reader.size();
  std::vector<double> ms, iterations, points, angle, offset;
  for (int i = 0; i < n; ++i) {
    const core::Frame frame = reader.ReadFrame(i);
    const std::string gt_dir = reader.GroundTruthDir(i);
    if (gt_dir.empty()) core::ThrowInputError(sequence_dir, "frame " + std::to_string(i) + " has no gt/ (truth needed)");
    const GroundTruthFrame truth = ReadGroundTruthFrame(gt_dir, /*load_images=*/true);
    cv::Mat depth;
    if (!frame.disparity_px.empty()) {
      const cv::Mat disparity =
          pipeline.clean_disparity ? detect::CleanDisparity(frame.disparity_px, pipeline.disparity_cleanup).disparity_px
                                   : frame.disparity_px;
      depth = detect::DepthFromDisparity(disparity, frame.depth_camera.fx, frame.baseline_m);
    } else {
      depth = frame.depth_m;
    }
    if (depth.empty() || depth.type() != CV_32F) {
      core::ThrowInputError(sequence_dir, "frame " + std::to_string(i) + " has neither depth nor disparity");
    }
    const detect::RayTable rays(frame.depth_camera);
    PlaneBenchFrame f;
    f.index = i;
    f.timestamp_s = reader.Timestamp(i);
    f.cloud = GridCloud(depth, rays, result.ground_plane);
    f.cloud_points = f.cloud.rows;
    f.true_normal_in_cam = truth.floor_normal_in_cam;
    f.true_offset_m = truth.floor_offset_m;
    f.floor_in_view = !truth.ground_mask.empty() &&
                      cv::countNonZero(truth.ground_mask) >= options.min_true_ground_fraction * truth.ground_mask.total();
    std::vector<double> repeat_ms;
    detect::GroundPlaneResult fit;
    for (int r = 0; r < options.repeats; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      fit = detect::EstimateGroundPlaneRansac(depth, rays, detect::PlanePrior{}, frame.index, result.ground_plane);
      repeat_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    f.ms = core::Quantile(repeat_ms, 0.5);
    f.plane = fit.plane;
    f.iterations = fit.iterations;
    if (f.plane && f.floor_in_view) {
      f.angle_error_deg = NormalAngleDeg(f.plane->normal_in_cam, f.true_normal_in_cam);
      // Both normals point up (towards the camera): offset = camera height.
      f.offset_error_m = std::abs(f.plane->offset_m - f.true_offset_m);
      angle.push_back(*f.angle_error_deg);
      offset.push_back(*f.offset_error_m);
    }
    PlaneBenchSummary& s = result.summary;
    ++s.frames;
    s.frames_floor_in_view += f.floor_in_view;
    s.planes_on_floor_frames += f.floor_in_view && f.plane.has_value();
    s.planes_without_floor += !f.floor_in_view && f.plane.has_value();
    ms.push_back(f.ms);
    iterations.push_back(f.iterations);
    points.push_back(f.cloud_points);
    result.frames.push_back(std::move(f));
  }
  PlaneBenchSummary& s = result.summary;
  s.median_ms = core::Quantile(ms, 0.5);
  s.p95_ms = core::Quantile(ms, 0.95);
  s.median_iterations = core::Quantile(iterations, 0.5);
  s.median_cloud_points = core::Quantile(points, 0.5);
  if (!angle.empty()) {
    s.angle_error_median_deg = core::Quantile(angle, 0.5);
    s.angle_error_max_deg = *std::max_element(angle.begin(), angle.end());
    s.offset_error_median_m = core::Quantile(offset, 0.5);
    s.offset_error_max_m = *std::max_element(offset.begin(), offset.end());
  }
  return result;
}

json PlaneBenchToJson(const PlaneBenchResult& result) {
  const detect::GroundPlaneOptions& g = result.ground_plane;
  const PlaneBenchSummary& s = result.summary;
  json frames = json::array();
  for (const PlaneBenchFrame& f : result.frames) {
    json j = {{"index", f.index},
              {"timestamp_s", f.timestamp_s},
              {"cloud_points", f.cloud_points},
              {"floor_in_view", f.floor_in_view},
              {"true_normal_in_cam", {f.true_normal_in_cam.x(), f.true_normal_in_cam.y(), f.true_normal_in_cam.z()}},
              {"true_offset_m", f.true_offset_m},
              {"iterations", f.iterations},
              {"ms", f.ms},
              {"angle_error_deg", Opt(f.angle_error_deg)},
              {"offset_error_m", Opt(f.offset_error_m)}};
    if (f.plane) {
      j["plane"] = {{"normal_in_cam", {f.plane->normal_in_cam.x(), f.plane->normal_in_cam.y(), f.plane->normal_in_cam.z()}},
                    {"offset_m", f.plane->offset_m},
                    {"inliers", f.plane->inliers}};
    } else {
      j["plane"] = nullptr;
    }
    frames.push_back(j);
  }
  return {{"sequence", result.sequence_dir},
          {"sensor", result.sensor},
          {"method", "wheelsight detect::EstimateGroundPlaneRansac, no prior"},
          {"options",
           {{"grid_stride_px", g.grid_stride_px},
            {"min_depth_m", g.min_depth_m},
            {"max_depth_m", g.max_depth_m},
            {"inlier_threshold_m", g.inlier_threshold_m},
            {"max_iterations", g.ransac.max_iterations},
            {"sample_points", g.ransac.sample_points},
            {"confidence", g.ransac.confidence},
            {"early_exit_inlier_fraction", g.ransac.early_exit_inlier_fraction}}},
          {"summary",
           {{"frames", s.frames},
            {"frames_floor_in_view", s.frames_floor_in_view},
            {"planes_on_floor_frames", s.planes_on_floor_frames},
            {"planes_without_floor", s.planes_without_floor},
            {"median_ms", s.median_ms},
            {"p95_ms", s.p95_ms},
            {"median_iterations", s.median_iterations},
            {"median_cloud_points", s.median_cloud_points},
            {"angle_error_median_deg", Opt(s.angle_error_median_deg)},
            {"angle_error_max_deg", Opt(s.angle_error_max_deg)},
            {"offset_error_median_m", Opt(s.offset_error_median_m)},
            {"offset_error_max_m", Opt(s.offset_error_max_m)}}},
          {"frames", frames}};
}

void WriteNpyPoints(const cv::Mat& cloud, const std::string& path) {
  WS_CHECK(cloud.empty() || (cloud.type() == CV_32FC3 && cloud.cols == 1), "WriteNpyPoints: cloud must be CV_32FC3 N x 1");
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(cloud.rows) + ", 3), }";
  // Magic (6) + version (2) + header length (2) + header, padded with spaces
  // and ended by '\n' to a multiple of 64 bytes (the format's alignment).
  const size_t total = ((10 + header.size() + 1 + 63) / 64) * 64;
  header.append(total - 10 - header.size() - 1, ' ');
  header += '\n';
  std::string bytes("\x93NUMPY\x01\x00", 8);
  bytes += static_cast<char>(header.size() & 0xFF);
  bytes += static_cast<char>((header.size() >> 8) & 0xFF);
  bytes += header;
  static_assert(sizeof(float) == 4, "float32");
  const cv::Mat contiguous = cloud.isContinuous() ? cloud : cloud.clone();
  if (!contiguous.empty()) {
    bytes.append(reinterpret_cast<const char*>(contiguous.data), contiguous.total() * contiguous.elemSize());
  }
  WriteFileAtomic(path, bytes);
}

void ExportPlaneBench(const PlaneBenchResult& result, const std::string& dir) {
  std::error_code ec;
  fs::remove(fs::path(dir) / "plane_bench.json", ec);  // first: a half export never looks complete
  fs::remove_all(fs::path(dir) / "clouds", ec);
  fs::create_directories(fs::path(dir) / "clouds", ec);
  if (ec) core::ThrowInputError(dir, "cannot create: " + ec.message());
  json j = PlaneBenchToJson(result);
  for (size_t k = 0; k < result.frames.size(); ++k) {
    const std::string name = "clouds/" + std::to_string(result.frames[k].index) + ".npy";
    WriteNpyPoints(result.frames[k].cloud, (fs::path(dir) / name).string());
    j["frames"][k]["cloud"] = name;
  }
  WriteFileAtomic((fs::path(dir) / "plane_bench.json").string(), j.dump(1) + "\n");
}

std::string PlaneBenchMarkdown(const PlaneBenchResult& result) {
  const PlaneBenchSummary& s = result.summary;
  auto f = [](const std::optional<double>& x, int digits) {
    if (!x) return std::string("-");
    std::ostringstream o;
    o.setf(std::ios::fixed);
    o.precision(digits);
    o << *x;
    return o.str();
  };
  std::ostringstream o;
  o << "| sensor | frames (floor in view) | plane found | plane without floor | points (median) | iterations "
       "(median) | median ms | p95 ms | normal error median / max (deg) | offset error median / max (m) |\n";
  o << "|---|---|---|---|---|---|---|---|---|---|\n";
  o << "| " << result.sensor << " | " << s.frames << " (" << s.frames_floor_in_view << ") | "
    << s.planes_on_floor_frames << " | " << s.planes_without_floor << " | " << f(s.median_cloud_points, 0) << " | "
    << f(s.median_iterations, 0) << " | " << f(s.median_ms, 3) << " | " << f(s.p95_ms, 3) << " | "
    << f(s.angle_error_median_deg, 3) << " / " << f(s.angle_error_max_deg, 3) << " | " << f(s.offset_error_median_m, 4)
    << " / " << f(s.offset_error_max_m, 4) << " |\n";
  return o.str();
}

}  // namespace wheelsight::eval
