// The ground-plane RANSAC fit measured on its own (for the side-by-side
// with Open3D's RANSAC, docs/detect.md): per frame of a sequence, the depth
// the pipeline would fit (stereo: cleaned disparity -> depth, as
// detect::Pipeline does), detect::EstimateGroundPlaneRansac timed with no
// prior (each frame on its own: Open3D gets no prior either), and the plane
// against the truth (normal angle error, offset error). The point cloud the
// RANSAC samples from (the subsampling grid, depth in range) can be exported
// as .npy files with the figures, so tools/bench_plane_open3d.py fits the
// very same points.
#pragma once

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "detect/ground_plane.h"
#include "detect/pipeline.h"

namespace wheelsight::eval {

struct PlaneBenchOptions {
  // Frames used (from the first); 0 = all.
  int max_frames = 0;
  // Timed fits per frame; the frame's time is their median (3: one outlier
  // from a context switch does not move it).
  int repeats = 3;
  // Accuracy is taken on frames whose true ground mask covers at least this
  // share of the image ("floor in view"; no plane is required elsewhere).
  double min_true_ground_fraction = 0.05;
  // The fit and the cleanup, by default the preset of the sequence's depth
  // model (detect::OptionsForDepthModel).
  std::optional<detect::PipelineOptions> pipeline;
  bool Check(std::string* why) const;
};

struct PlaneBenchFrame {
  int index = 0;
  double timestamp_s = 0.0;
  int cloud_points = 0;               // grid points with depth in [min_depth_m, max_depth_m]
  bool floor_in_view = false;         // by the truth (min_true_ground_fraction)
  Eigen::Vector3d true_normal_in_cam = Eigen::Vector3d::Zero();
  double true_offset_m = 0.0;
  std::optional<detect::GroundPlane> plane;
  int iterations = 0;                 // hypotheses drawn
  double ms = 0.0;                    // median over the repeats
  std::optional<double> angle_error_deg, offset_error_m;  // when a plane and the truth
  cv::Mat cloud;                      // CV_32FC3 N x 1, camera frame (metres)
};

struct PlaneBenchSummary {
  int frames = 0, frames_floor_in_view = 0, planes_on_floor_frames = 0, planes_without_floor = 0;
  double median_ms = 0.0, p95_ms = 0.0;
  double median_iterations = 0.0;
  double median_cloud_points = 0.0;
  // Over floor-in-view frames with a plane.
  std::optional<double> angle_error_median_deg, angle_error_max_deg;
  std::optional<double> offset_error_median_m, offset_error_max_m;
};

struct PlaneBenchResult {
  std::string sequence_dir, sensor;
  detect::GroundPlaneOptions ground_plane;   // as used
  std::vector<PlaneBenchFrame> frames;
  PlaneBenchSummary summary;
};

// Throws core::InputError naming the folder when it has no frames, no truth
// or no depth.
PlaneBenchResult RunPlaneBench(const std::string& sequence_dir, const PlaneBenchOptions& options);

// The points EstimateGroundPlaneRansac samples from: every grid_stride_px-th
// pixel in u and v with depth in [min_depth_m, max_depth_m].
cv::Mat GridCloud(const cv::Mat& depth_m, const detect::RayTable& rays, const detect::GroundPlaneOptions& options);

// Angle (deg, [0, 90]) between two plane normals regardless of sign.
double NormalAngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

nlohmann::json PlaneBenchToJson(const PlaneBenchResult& result);
// DIR/clouds/<index>.npy (float32, N x 3, little endian) per frame and
// DIR/plane_bench.json (PlaneBenchToJson, with each frame's cloud file),
// written last; a previous export in DIR is replaced.
void ExportPlaneBench(const PlaneBenchResult& result, const std::string& dir);
// A float32 N x 3 array in NumPy's .npy format (version 1.0).
void WriteNpyPoints(const cv::Mat& cloud, const std::string& path);
// Markdown table of the summary (one row).
std::string PlaneBenchMarkdown(const PlaneBenchResult& result);

}  // namespace wheelsight::eval
