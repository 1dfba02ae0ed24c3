#include "detect/ground_plane.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/check.h"

namespace wheelsight::detect {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

// Orients the plane so the camera (origin) is on its positive side: the
// normal then points up, towards the camera, and offset = camera height.
Plane3 OrientTowardsCamera(Plane3 plane) {
  if (plane.offset < 0.0) {
    plane.normal = -plane.normal;
    plane.offset = -plane.offset;
  }
  return plane;
}

enum class PriorKind { kPrevious, kGravity, kMount };

const char* PriorName(PriorKind kind) {
  switch (kind) {
    case PriorKind::kPrevious: return "previous";
    case PriorKind::kGravity: return "gravity";
    case PriorKind::kMount: return "mount";
  }
  return "mount";
}

// Is the (oriented) plane an admissible floor under the given prior?
bool Admissible(const Plane3& plane, PriorKind kind, const PlanePrior& prior,
                const GroundPlaneOptions& options) {
  if (plane.offset < options.min_camera_height_m || plane.offset > options.max_camera_height_m) return false;
  const Eigen::Vector3d& n = plane.normal;
  switch (kind) {
    case PriorKind::kPrevious:
      return AngleDeg(n, prior.previous->normal_in_cam) <= options.max_tilt_from_previous_deg &&
             std::abs(plane.offset - prior.previous->offset_m) <= options.max_height_change_from_previous_m;
    case PriorKind::kGravity:
      return AngleDeg(n, *prior.up_from_gravity_in_cam) <= options.max_tilt_from_gravity_deg;
    case PriorKind::kMount: {
      const double pitch_deg = std::asin(std::clamp(n.z(), -1.0, 1.0)) * kDegPerRad;
      const double roll_deg = std::atan2(-n.x(), -n.y()) * kDegPerRad;
      return pitch_deg >= options.min_pitch_deg && pitch_deg <= options.max_pitch_deg &&
             std::abs(roll_deg) <= options.max_abs_roll_deg;
    }
  }
  return false;
}

std::vector<Eigen::Vector3f> GridPoints(const cv::Mat& depth_m, const RayTable& rays,
                                        const GroundPlaneOptions& options, const cv::Mat* keep = nullptr) {
  std::vector<Eigen::Vector3f> points;
  const int stride = options.grid_stride_px;
  points.reserve(static_cast<size_t>(depth_m.rows / stride + 1) * (depth_m.cols / stride + 1));
  const float zmin = static_cast<float>(options.min_depth_m), zmax = static_cast<float>(options.max_depth_m);
  for (int v = stride / 2; v < depth_m.rows; v += stride) {
    const float* d = depth_m.ptr<float>(v);
    const float* rx = rays.RayX(v);
    const float* ry = rays.RayY(v);
    const uint8_t* k = keep ? keep->ptr<uint8_t>(v) : nullptr;
    for (int u = stride / 2; u < depth_m.cols; u += stride) {
      const float z = d[u];
      if (!(z >= zmin && z <= zmax)) continue;
      if (k && !k[u]) continue;
      points.emplace_back(rx[u] * z, ry[u] * z, z);
    }
  }
  return points;
}

int CountInliers(const std::vector<Eigen::Vector3f>& points, const Plane3& plane, float threshold) {
  const float nx = static_cast<float>(plane.normal.x()), ny = static_cast<float>(plane.normal.y()),
              nz = static_cast<float>(plane.normal.z()), d = static_cast<float>(plane.offset);
  int count = 0;
  for (const auto& p : points) {
    count += std::abs(nx * p.x() + ny * p.y() + nz * p.z() + d) < threshold;
  }
  return count;
}

// Least-squares refinement: inliers of the full grid, PCA, repeat. Keeps the
// last admissible plane. Returns the inlier count of the returned plane.
int Refine(const std::vector<Eigen::Vector3f>& grid, PriorKind kind, const PlanePrior& prior,
           const GroundPlaneOptions& options, Plane3* plane, double* rms_m) {
  const float threshold = static_cast<float>(options.inlier_threshold_m);
  std::vector<Eigen::Vector3f> inliers;
  inliers.reserve(grid.size());
  int count = CountInliers(grid, *plane, threshold);
  for (int iteration = 0; iteration < options.refine_iterations; ++iteration) {
    inliers.clear();
    const Plane3 current = *plane;
    for (const auto& p : grid) {
      if (std::abs(current.SignedDistance(p.cast<double>())) < threshold) inliers.push_back(p);
    }
    double rms = 0.0;
    const std::optional<Plane3> fitted = FitPlaneLeastSquares(inliers, &rms);
    if (!fitted) break;
    const Plane3 oriented = OrientTowardsCamera(*fitted);
    if (!Admissible(oriented, kind, prior, options)) break;
    const int refit_count = CountInliers(grid, oriented, threshold);
    *plane = oriented;
    count = refit_count;
    if (rms_m) *rms_m = rms;
  }
  return count;
}

GroundPlane ToGroundPlane(const Plane3& plane, int inliers) {
  GroundPlane ground;
  ground.normal_in_cam = plane.normal;
  ground.offset_m = plane.offset;
  ground.inliers = inliers;
  SetPlaneAngles(&ground);
  return ground;
}

GroundPlaneResult RansacWithPrior(const std::vector<Eigen::Vector3f>& grid, PriorKind kind,
                                  const PlanePrior& prior, int64_t frame_index,
                                  const GroundPlaneOptions& options) {
  GroundPlaneResult result;
  result.prior_used = PriorName(kind);
  result.valid_points = static_cast<int>(grid.size());
  const int min_support = std::max(options.min_inliers,
                                   static_cast<int>(std::ceil(options.min_inlier_fraction * grid.size())));
  if (static_cast<int>(grid.size()) < std::max(3, min_support)) {
    result.failure = "too few depth points in range (" + std::to_string(grid.size()) + ")";
    return result;
  }
  // Deterministic per frame: the same frame gives the same plane whatever came before.
  std::mt19937_64 rng(options.ransac.seed ^ (static_cast<uint64_t>(frame_index) * 0x9E3779B97F4A7C15ull));
  // The N points scored per hypothesis (seed step 1).
  std::vector<Eigen::Vector3f> sample;
  const size_t n = std::min<size_t>(grid.size(), static_cast<size_t>(options.ransac.sample_points));
  if (n == grid.size()) {
    sample = grid;
  } else {
    std::vector<uint32_t> index(grid.size());
    for (size_t i = 0; i < index.size(); ++i) index[i] = static_cast<uint32_t>(i);
    for (size_t i = 0; i < n; ++i) {
      std::uniform_int_distribution<size_t> pick(i, index.size() - 1);
      std::swap(index[i], index[pick(rng)]);
      sample.push_back(grid[index[i]]);
    }
  }
  const float threshold = static_cast<float>(options.inlier_threshold_m);
  std::uniform_int_distribution<size_t> pick(0, sample.size() - 1);
  int best_count = 0;
  Plane3 best;
  int needed = options.ransac.max_iterations;
  const int early_exit = static_cast<int>(std::ceil(options.ransac.early_exit_inlier_fraction * sample.size()));
  int iteration = 0;
  for (; iteration < needed; ++iteration) {
    const size_t i = pick(rng), j = pick(rng), k = pick(rng);
    if (i == j || j == k || i == k) continue;
    const std::optional<Plane3> hypothesis =
        PlaneFromPoints(sample[i].cast<double>(), sample[j].cast<double>(), sample[k].cast<double>());
    if (!hypothesis) continue;
    const Plane3 plane = OrientTowardsCamera(*hypothesis);
    if (!Admissible(plane, kind, prior, options)) continue;
    const int count = CountInliers(sample, plane, threshold);
    if (count > best_count) {
      best_count = count;
      best = plane;
      if (count >= early_exit) {
        ++iteration;
        break;
      }
      const double w = static_cast<double>(count) / sample.size();
      const double miss = 1.0 - w * w * w;
      if (miss <= 0.0) {
        ++iteration;
        break;
      }
      const double k_needed = std::log(1.0 - options.ransac.confidence) / std::log(miss);
      needed = std::min(options.ransac.max_iterations, static_cast<int>(std::ceil(k_needed)));
    }
  }
  result.iterations = iteration;
  if (best_count < 3) {
    result.failure = "no admissible floor hypothesis (" + std::string(PriorName(kind)) + " prior)";
    return result;
  }
  double rms = 0.0;
  const int count = Refine(grid, kind, prior, options, &best, &rms);
  result.inlier_rms_m = rms;
  if (count < min_support) {
    result.failure = "best admissible plane has " + std::to_string(count) + " inliers, below " +
                     std::to_string(min_support);
    return result;
  }
  result.plane = ToGroundPlane(best, count);
  return result;
}

// The order in which priors are tried: the previous plane first (if any),
// then gravity, else the mount assumption.
std::vector<PriorKind> PriorOrder(const PlanePrior& prior) {
  std::vector<PriorKind> order;
  if (prior.previous) order.push_back(PriorKind::kPrevious);
  order.push_back(prior.up_from_gravity_in_cam ? PriorKind::kGravity : PriorKind::kMount);
  return order;
}

}  // namespace

bool RansacOptions::Check(std::string* why) const {
  if (sample_points < 3) return Fail(why, "ransac.sample_points must be >= 3");
  if (max_iterations < 1) return Fail(why, "ransac.max_iterations must be >= 1");
  if (!(confidence > 0.0 && confidence < 1.0)) return Fail(why, "ransac.confidence must be in (0, 1)");
  if (!(early_exit_inlier_fraction > 0.0 && early_exit_inlier_fraction <= 1.0))
    return Fail(why, "ransac.early_exit_inlier_fraction must be in (0, 1]");
  return true;
}

bool VDisparityOptions::Check(std::string* why) const {
  if (!(bin_px > 0.0)) return Fail(why, "v_disparity.bin_px must be > 0");
  if (!(min_disparity_px >= 0.0)) return Fail(why, "v_disparity.min_disparity_px must be >= 0");
  if (!(hough_theta_step_deg > 0.0 && hough_theta_step_deg < 10.0))
    return Fail(why, "v_disparity.hough_theta_step_deg must be in (0, 10)");
  if (!(hough_rho_step_px > 0.0)) return Fail(why, "v_disparity.hough_rho_step_px must be > 0");
  if (!(line_tolerance_px > 0.0)) return Fail(why, "v_disparity.line_tolerance_px must be > 0");
  if (min_cell_count < 1) return Fail(why, "v_disparity.min_cell_count must be >= 1");
  if (max_lines_tried < 1) return Fail(why, "v_disparity.max_lines_tried must be >= 1");
  return true;
}

const char* ToString(GroundPlaneMethod method) {
  return method == GroundPlaneMethod::kVDisparity ? "v_disparity" : "ransac";
}

GroundPlaneMethod GroundPlaneMethodFromString(const std::string& name, const std::string& where) {
  if (name == "ransac") return GroundPlaneMethod::kRansac;
  if (name == "v_disparity") return GroundPlaneMethod::kVDisparity;
  core::ThrowInputError(where, "unknown ground plane method '" + name + "' (ransac, v_disparity)");
}

bool GroundPlaneOptions::Check(std::string* why) const {
  if (grid_stride_px < 1) return Fail(why, "ground_plane.grid_stride_px must be >= 1");
  if (!(min_depth_m >= 0.0 && max_depth_m > min_depth_m))
    return Fail(why, "ground_plane depth range must satisfy 0 <= min_depth_m < max_depth_m");
  if (!(inlier_threshold_m > 0.0)) return Fail(why, "ground_plane.inlier_threshold_m must be > 0");
  if (!(max_tilt_from_gravity_deg > 0.0 && max_tilt_from_gravity_deg < 90.0))
    return Fail(why, "ground_plane.max_tilt_from_gravity_deg must be in (0, 90)");
  if (!(max_tilt_from_previous_deg > 0.0 && max_tilt_from_previous_deg < 90.0))
    return Fail(why, "ground_plane.max_tilt_from_previous_deg must be in (0, 90)");
  if (!(max_height_change_from_previous_m > 0.0))
    return Fail(why, "ground_plane.max_height_change_from_previous_m must be > 0");
  if (max_prior_age_frames < 0) return Fail(why, "ground_plane.max_prior_age_frames must be >= 0");
  if (!(min_pitch_deg >= -90.0 && max_pitch_deg <= 90.0 && min_pitch_deg < max_pitch_deg))
    return Fail(why, "ground_plane pitch range must satisfy -90 <= min_pitch_deg < max_pitch_deg <= 90");
  if (!(max_abs_roll_deg > 0.0 && max_abs_roll_deg < 90.0))
    return Fail(why, "ground_plane.max_abs_roll_deg must be in (0, 90)");
  if (!(min_camera_height_m >= 0.0 && max_camera_height_m > min_camera_height_m))
    return Fail(why, "ground_plane camera height range must satisfy 0 <= min < max");
  if (!(min_inlier_fraction >= 0.0 && min_inlier_fraction < 1.0))
    return Fail(why, "ground_plane.min_inlier_fraction must be in [0, 1)");
  if (min_inliers < 3) return Fail(why, "ground_plane.min_inliers must be >= 3");
  if (refine_iterations < 0) return Fail(why, "ground_plane.refine_iterations must be >= 0");
  return ransac.Check(why) && v_disparity.Check(why);
}

void SetPlaneAngles(GroundPlane* plane) {
  const Eigen::Vector3d n = plane->normal_in_cam.normalized();
  plane->camera_height_m = plane->offset_m;
  plane->pitch_deg = std::asin(std::clamp(n.z(), -1.0, 1.0)) * kDegPerRad;
  plane->roll_deg = std::atan2(-n.x(), -n.y()) * kDegPerRad;
}

Eigen::Vector3d UpInCamFromPitchRoll(double pitch_deg, double roll_deg) {
  const double p = pitch_deg / kDegPerRad, r = roll_deg / kDegPerRad;
  return Eigen::Vector3d(-std::cos(p) * std::sin(r), -std::cos(p) * std::cos(r), std::sin(p));
}

GroundPlaneResult EstimateGroundPlaneRansac(const cv::Mat& depth_m, const RayTable& rays,
                                            const PlanePrior& prior, int64_t frame_index,
                                            const GroundPlaneOptions& options) {
  WS_CHECK(depth_m.type() == CV_32F, "depth must be CV_32F");
  WS_CHECK(rays.width() == depth_m.cols && rays.height() == depth_m.rows, "ray table does not match the depth grid");
  const std::vector<Eigen::Vector3f> grid = GridPoints(depth_m, rays, options);
  GroundPlaneResult result;
  for (PriorKind kind : PriorOrder(prior)) {
    result = RansacWithPrior(grid, kind, prior, frame_index, options);
    if (result.plane) return result;
  }
  return result;
}

GroundPlaneResult EstimateGroundPlaneVDisparity(const cv::Mat& disparity_px, const cv::Mat& depth_m,
                                                const RayTable& rays, const PlanePrior& prior,
                                                const GroundPlaneOptions& options) {
  WS_CHECK(disparity_px.type() == CV_32F && depth_m.type() == CV_32F, "disparity and depth must be CV_32F");
  WS_CHECK(disparity_px.size() == depth_m.size(), "disparity and depth grids differ");
  const VDisparityOptions& vo = options.v_disparity;
  GroundPlaneResult result;
  result.prior_used = prior.previous ? "previous" : (prior.up_from_gravity_in_cam ? "gravity" : "mount");
  const int rows = disparity_px.rows;
  double max_d = 0.0;
  cv::minMaxLoc(disparity_px, nullptr, &max_d);
  const int bins = static_cast<int>(std::ceil(max_d / vo.bin_px)) + 1;
  if (max_d <= vo.min_disparity_px || bins < 2) {
    result.failure = "no disparities above min_disparity_px";
    return result;
  }
  // v-disparity image: for each row, the count of pixels per disparity bin.
  cv::Mat vdisp = cv::Mat::zeros(rows, bins, CV_32S);
  for (int v = 0; v < rows; ++v) {
    const float* d = disparity_px.ptr<float>(v);
    int* h = vdisp.ptr<int>(v);
    for (int u = 0; u < disparity_px.cols; ++u) {
      if (d[u] >= vo.min_disparity_px) ++h[static_cast<int>(d[u] / vo.bin_px)];
    }
  }
  // Weighted Hough transform over (theta, rho) in the (x = disparity bin, y = row)
  // plane. The floor maps to a line whose disparity grows downwards; walls
  // (constant disparity) and the ceiling (decreasing) are outside the theta range.
  // Line: x cos(theta) + y sin(theta) = rho; x = bin, y = row.
  // Floor: x increases with y, so the normal (cos, sin) has cos > 0, sin < 0:
  // theta in (-90, 0) deg, excluding near -90 (horizontal in x: a wall) and near 0.
  const double theta_min = -88.0, theta_max = -1.0;
  const int n_theta = static_cast<int>((theta_max - theta_min) / vo.hough_theta_step_deg) + 1;
  const double rho_max = std::hypot(bins, rows);
  const int n_rho = static_cast<int>(2 * rho_max / vo.hough_rho_step_px) + 1;
  std::vector<double> cos_t(n_theta), sin_t(n_theta);
  for (int t = 0; t < n_theta; ++t) {
    const double theta = (theta_min + t * vo.hough_theta_step_deg) / kDegPerRad;
    cos_t[t] = std::cos(theta);
    sin_t[t] = std::sin(theta);
  }
  std::vector<double> accumulator(static_cast<size_t>(n_theta) * n_rho, 0.0);
  for (int v = 0; v < rows; ++v) {
    const int* h = vdisp.ptr<int>(v);
    for (int b = 0; b < bins; ++b) {
      if (h[b] < vo.min_cell_count) continue;
      const double x = b + 0.5, w = h[b];
      for (int t = 0; t < n_theta; ++t) {
        const double rho = x * cos_t[t] + v * sin_t[t];
        const int r = static_cast<int>((rho + rho_max) / vo.hough_rho_step_px);
        accumulator[static_cast<size_t>(t) * n_rho + r] += w;
      }
    }
  }
  const std::vector<Eigen::Vector3f> grid = GridPoints(depth_m, rays, options);
  result.valid_points = static_cast<int>(grid.size());
  const int min_support = std::max(options.min_inliers,
                                   static_cast<int>(std::ceil(options.min_inlier_fraction * grid.size())));
  // Try the strongest few lines (non-maximum suppressed) until one gives an
  // admissible floor: the strongest line may be a large fronto-parallel wall.
  for (int peak = 0; peak < vo.max_lines_tried; ++peak) {
    const size_t best = std::max_element(accumulator.begin(), accumulator.end()) - accumulator.begin();
    if (accumulator[best] <= 0.0) break;
    const int bt = static_cast<int>(best / n_rho), br = static_cast<int>(best % n_rho);
    for (int t = std::max(0, bt - 6); t <= std::min(n_theta - 1, bt + 6); ++t) {
      for (int r = std::max(0, br - 8); r <= std::min(n_rho - 1, br + 8); ++r) {
        accumulator[static_cast<size_t>(t) * n_rho + r] = 0.0;
      }
    }
    const double rho = (br + 0.5) * vo.hough_rho_step_px - rho_max;
    // Row v -> floor disparity in pixels: x = (rho - v sin) / cos, d = x * bin.
    const double ct = cos_t[bt], st = sin_t[bt];
    cv::Mat keep = cv::Mat::zeros(disparity_px.size(), CV_8U);
    for (int v = 0; v < rows; ++v) {
      const double line_d = (rho - v * st) / ct * vo.bin_px;
      if (line_d < vo.min_disparity_px) continue;
      const float* d = disparity_px.ptr<float>(v);
      uint8_t* k = keep.ptr<uint8_t>(v);
      for (int u = 0; u < disparity_px.cols; ++u) {
        k[u] = std::abs(d[u] - line_d) <= vo.line_tolerance_px + 0.5 * vo.bin_px;
      }
    }
    const std::vector<Eigen::Vector3f> floor_points = GridPoints(depth_m, rays, options, &keep);
    double rms = 0.0;
    const std::optional<Plane3> fitted = FitPlaneLeastSquares(floor_points, &rms);
    if (!fitted) continue;
    const Plane3 plane = OrientTowardsCamera(*fitted);
    for (PriorKind kind : PriorOrder(prior)) {
      if (!Admissible(plane, kind, prior, options)) continue;
      Plane3 refined = plane;
      const int count = Refine(grid, kind, prior, options, &refined, &rms);
      if (count < min_support) continue;
      result.prior_used = PriorName(kind);
      result.inlier_rms_m = rms;
      result.iterations = peak + 1;
      result.plane = ToGroundPlane(refined, count);
      return result;
    }
  }
  result.failure = "v-disparity floor line gives no admissible plane";
  return result;
}

}  // namespace wheelsight::detect
