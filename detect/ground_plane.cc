#include "detect/ground_plane.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/check.h"
#include "core/options.h"
#include "core/statistics.h"

namespace wheelsight::detect {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

using core::Fail;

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
  if (prior.reference_height_m &&
      std::abs(plane.offset - *prior.reference_height_m) > options.max_height_change_from_reference_m) {
    return false;
  }
  const Eigen::Vector3d& n = plane.normal;
  if (prior.reference_normal_in_cam && AngleDeg(n, *prior.reference_normal_in_cam) > options.max_tilt_from_reference_deg) {
    return false;
  }
  if (prior.up_from_gravity_in_cam && AngleDeg(n, *prior.up_from_gravity_in_cam) > options.max_tilt_from_gravity_deg) {
    return false;
  }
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

// Grid cell of every point and the point of every cell (-1: none), for local sampling.
struct GridIndex {
  int rows = 0, cols = 0;
  std::vector<int> point_of_cell;
  std::vector<int> cell_of_point;
};

// Points with their local surface normals (zero = none: far, or a neighbour missing).
struct Cloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> normals;
  size_t size() const { return points.size(); }
  void Add(const Cloud& other, size_t i) {
    points.push_back(other.points[i]);
    if (!other.normals.empty()) normals.push_back(other.normals[i]);
  }
};

// Local normals from the grid neighbours (cross product of the horizontal and
// vertical central differences), for points nearer than max_depth_m.
void ComputeNormals(const GridIndex& index, double max_depth_m, Cloud* cloud) {
  cloud->normals.assign(cloud->points.size(), Eigen::Vector3f::Zero());
  auto at = [&](int r, int c) -> const Eigen::Vector3f* {
    if (r < 0 || c < 0 || r >= index.rows || c >= index.cols) return nullptr;
    const int p = index.point_of_cell[static_cast<size_t>(r) * index.cols + c];
    return p >= 0 ? &cloud->points[p] : nullptr;
  };
  for (size_t i = 0; i < cloud->points.size(); ++i) {
    if (cloud->points[i].z() > max_depth_m) continue;
    const int cell = index.cell_of_point[i], r = cell / index.cols, c = cell % index.cols;
    const Eigen::Vector3f *left = at(r, c - 1), *right = at(r, c + 1), *up = at(r - 1, c), *down = at(r + 1, c);
    if (!left || !right || !up || !down) continue;
    const Eigen::Vector3f n = (*right - *left).cross(*down - *up);
    const float norm = n.norm();
    if (norm > 0.0f) cloud->normals[i] = n / norm;
  }
}

Cloud GridPoints(const cv::Mat& depth_m, const RayTable& rays, const GroundPlaneOptions& options,
                 const cv::Mat* keep = nullptr, GridIndex* index = nullptr) {
  Cloud cloud;
  std::vector<Eigen::Vector3f>& points = cloud.points;
  const int stride = options.grid_stride_px;
  if (index) {
    index->rows = (depth_m.rows - stride / 2 + stride - 1) / stride;
    index->cols = (depth_m.cols - stride / 2 + stride - 1) / stride;
    index->point_of_cell.assign(static_cast<size_t>(index->rows) * index->cols, -1);
    index->cell_of_point.clear();
  }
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
      if (index) {
        const int cell = (v / stride) * index->cols + u / stride;
        index->point_of_cell[cell] = static_cast<int>(points.size());
        index->cell_of_point.push_back(cell);
      }
      points.emplace_back(rx[u] * z, ry[u] * z, z);
    }
  }
  if (index && options.normal_check_max_depth_m > 0.0) ComputeNormals(*index, options.normal_check_max_depth_m, &cloud);
  return cloud;
}

// A point supports the plane when it is within `threshold` of it and its
// local normal (where known) is within the deviation cone of the plane's.
inline bool Supports(const Eigen::Vector3f& p, const Eigen::Vector3f* normal, const Eigen::Vector3f& n, float d,
                     float threshold, float min_cos) {
  if (!(std::abs(n.dot(p) + d) < threshold)) return false;
  if (!normal || normal->isZero()) return true;
  return std::abs(normal->dot(n)) >= min_cos;
}

int CountInliers(const Cloud& cloud, const Plane3& plane, float threshold, float min_cos) {
  const Eigen::Vector3f n = plane.normal.cast<float>();
  const float d = static_cast<float>(plane.offset);
  const bool normals = !cloud.normals.empty();
  int count = 0;
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    count += Supports(cloud.points[i], normals ? &cloud.normals[i] : nullptr, n, d, threshold, min_cos);
  }
  return count;
}

float MinCos(const GroundPlaneOptions& options) {
  return static_cast<float>(std::cos(options.max_normal_deviation_deg * M_PI / 180.0));
}

// Least-squares refinement: inliers of the full grid, PCA, repeat; then a
// few re-fits with the band tightened to the inliers' own spread (so points
// of walls and objects just above the floor pull less). A hypothesis whose
// least-squares plane is not an admissible floor is rejected: a plane
// cutting a wall at a slant has the wall as its least-squares plane.
std::optional<int> Refine(const Cloud& grid, PriorKind kind, const PlanePrior& prior,
                          const GroundPlaneOptions& options, Plane3* plane, double* rms_m) {
  std::vector<Eigen::Vector3f> inliers;
  inliers.reserve(grid.size());
  float threshold = static_cast<float>(options.inlier_threshold_m);
  const int total = options.refine_iterations + options.tighten_iterations;
  for (int iteration = 0; iteration < total; ++iteration) {
    inliers.clear();
    const Plane3 current = *plane;
    const Eigen::Vector3f n = current.normal.cast<float>();
    const float d = static_cast<float>(current.offset);
    for (size_t i = 0; i < grid.size(); ++i) {
      if (Supports(grid.points[i], grid.normals.empty() ? nullptr : &grid.normals[i], n, d, threshold, MinCos(options)))
        inliers.push_back(grid.points[i]);
    }
    double rms = 0.0;
    const std::optional<Plane3> fitted = FitPlaneLeastSquares(inliers, &rms);
    if (!fitted) return std::nullopt;
    const Plane3 oriented = OrientTowardsCamera(*fitted);
    if (!Admissible(oriented, kind, prior, options)) return std::nullopt;
    *plane = oriented;
    if (rms_m) *rms_m = rms;
    if (iteration + 1 >= options.refine_iterations) {
      threshold = static_cast<float>(std::clamp(options.tighten_sigmas * rms, options.min_inlier_threshold_m,
                                                options.inlier_threshold_m));
    }
  }
  // Support is counted with the full band.
  const int count = CountInliers(grid, *plane, static_cast<float>(options.inlier_threshold_m), MinCos(options));
  // Under the weak mount assumption, a plane through a wall-floor corner at
  // a slant is admissible; it has the wall behind it. Nothing but a drop-off
  // lies below the floor: reject planes with more points below than on them.
  if (kind == PriorKind::kMount && options.max_below_to_inlier_ratio > 0.0) {
    const float below = static_cast<float>(-options.below_distance_m);
    int count_below = 0;
    for (const auto& p : grid.points) count_below += plane->SignedDistance(p.cast<double>()) < below;
    if (count_below > options.max_below_to_inlier_ratio * count) return std::nullopt;
  }
  return count;
}

// The reference plane (height and normal), when the prior has both.
std::optional<Plane3> ReferencePlane(const PlanePrior& prior) {
  if (!prior.reference_height_m || !prior.reference_normal_in_cam) return std::nullopt;
  Plane3 plane;
  plane.normal = prior.reference_normal_in_cam->normalized();
  plane.offset = *prior.reference_height_m;
  return plane;
}

// Weak support (see GroundPlaneOptions::weak_support_forward_extent_m): the
// forward span of the plane's inliers; below the threshold, the prior's
// normal with the offset re-fitted (median) on the inliers.
void ApplyWeakSupportPrior(const Cloud& grid, PriorKind kind, const PlanePrior& prior,
                           const GroundPlaneOptions& options, Plane3* plane, int* count,
                           GroundPlaneResult* result) {
  result->normal_from_prior = false;
  result->forward_extent_m = 0.0;
  result->lateral_extent_m = 0.0;
  const float threshold = static_cast<float>(options.inlier_threshold_m);
  const float min_cos = MinCos(options);
  auto inliers_of = [&](const Plane3& p) {
    std::vector<size_t> in;
    const Eigen::Vector3f n = p.normal.cast<float>();
    const float d = static_cast<float>(p.offset);
    for (size_t i = 0; i < grid.size(); ++i) {
      if (Supports(grid.points[i], grid.normals.empty() ? nullptr : &grid.normals[i], n, d, threshold, min_cos))
        in.push_back(i);
    }
    return in;
  };
  const std::vector<size_t> inliers = inliers_of(*plane);
  if (inliers.size() < 3) return;
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ() - plane->normal.z() * plane->normal;
  if (forward.norm() < 1e-6) return;
  forward.normalize();
  // Only inliers whose local normal confirmed them count: far inliers (no
  // normal check) include the lines where a tilted plane cuts walls and the
  // lower floor beyond a drop-off, which would fake a long floor.
  const Eigen::Vector3f across = forward.cross(plane->normal).normalized().cast<float>();
  std::vector<float> along, side;
  along.reserve(inliers.size());
  side.reserve(inliers.size());
  for (size_t i : inliers) {
    if (!grid.normals.empty() && grid.normals[i].isZero()) continue;
    along.push_back(forward.cast<float>().dot(grid.points[i]));
    side.push_back(across.dot(grid.points[i]));
  }
  if (along.empty()) {
    along.push_back(0.0f);
    side.push_back(0.0f);
  }
  auto percentile = [](std::vector<float>* values, double q) {
    const size_t k = static_cast<size_t>(q * (values->size() - 1));
    std::nth_element(values->begin(), values->begin() + k, values->end());
    return (*values)[k];
  };
  const double lo = percentile(&along, 0.05), hi = percentile(&along, 0.95);
  result->forward_extent_m = hi - lo;
  result->lateral_extent_m = percentile(&side, 0.95) - percentile(&side, 0.05);
  if (!(options.weak_support_forward_extent_m > 0.0) || result->forward_extent_m >= options.weak_support_forward_extent_m)
    return;
  // With a reference plane: the floor under the chair, as it is (the rigid
  // mount; a thin strip's own fit is worse than the reference).
  if (ReferencePlane(prior)) {
    const Plane3 reference = *ReferencePlane(prior);
    const int reference_count = static_cast<int>(inliers_of(reference).size());
    if (Admissible(reference, kind, prior, options) && reference_count >= 3) {
      *plane = reference;
      *count = reference_count;
      result->normal_from_prior = true;
      result->reference_kept = true;
    }
    return;
  }
  // Else only the previous plane: gravity is no floor normal on a ramp (up to
  // 4.8 deg) and carries the accelerometer's own error.
  if (kind != PriorKind::kPrevious) return;
  const std::optional<Eigen::Vector3d> normal = prior.previous->normal_in_cam.normalized();
  Plane3 fixed;
  fixed.normal = *normal;
  fixed.offset = plane->offset;
  // Offset: median of the inliers' offsets under the prior normal, twice
  // (the second time on the inliers of the first estimate).
  std::vector<size_t> support = inliers;
  for (int pass = 0; pass < 2 && support.size() >= 3; ++pass) {
    std::vector<double> offsets(support.size());
    for (size_t i = 0; i < support.size(); ++i) offsets[i] = -fixed.normal.dot(grid.points[support[i]].cast<double>());
    fixed.offset = core::UpperMedian(&offsets);
    support = inliers_of(fixed);
  }
  if (!Admissible(fixed, kind, prior, options)) return;
  *plane = fixed;
  *count = static_cast<int>(support.size());
  result->normal_from_prior = true;
}

GroundPlane ToGroundPlane(const Plane3& plane, int inliers) {
  GroundPlane ground;
  ground.normal_in_cam = plane.normal;
  ground.offset_m = plane.offset;
  ground.inliers = inliers;
  SetPlaneAngles(&ground);
  return ground;
}

// keep_reference_plane: `hypothesis` is the reference plane, its refinement
// failed; report it as it is when enough points support it.
bool KeepReference(const Cloud& grid, const Plane3& hypothesis, const PlanePrior& prior,
                   const GroundPlaneOptions& options, int min_support, GroundPlaneResult* result) {
  if (!options.keep_reference_plane) return false;
  const std::optional<Plane3> reference = ReferencePlane(prior);
  if (!reference || (reference->normal - hypothesis.normal).norm() > 1e-12 ||
      std::abs(reference->offset - hypothesis.offset) > 1e-12) {
    return false;
  }
  const int count = CountInliers(grid, *reference, static_cast<float>(options.inlier_threshold_m), MinCos(options));
  if (count < min_support) return false;
  result->failure.clear();
  result->prior_used = "reference";
  result->normal_from_prior = true;
  result->reference_kept = true;
  result->inlier_rms_m = 0.0;
  result->plane = ToGroundPlane(*reference, count);
  return true;
}

// The N points scored per hypothesis (seed step 1): all of `grid` when it
// has at most n points, else n drawn without replacement (a partial
// Fisher-Yates shuffle of the indices, one draw from `rng` per point).
Cloud ScoringSample(const Cloud& grid, size_t n, std::mt19937_64* rng) {
  Cloud sample;
  if (n == grid.size()) {
    sample = grid;
    return sample;
  }
  std::vector<uint32_t> index(grid.size());
  for (size_t i = 0; i < index.size(); ++i) index[i] = static_cast<uint32_t>(i);
  for (size_t i = 0; i < n; ++i) {
    std::uniform_int_distribution<size_t> pick(i, index.size() - 1);
    std::swap(index[i], index[pick(*rng)]);
    sample.Add(grid, index[i]);
  }
  return sample;
}

// The prior's planes, scored as hypotheses before any random one: the
// reference plane (if the prior has one), then the previous frame's.
std::vector<Plane3> PriorPlanes(const PlanePrior& prior) {
  std::vector<Plane3> prior_planes;
  if (std::optional<Plane3> reference = ReferencePlane(prior)) prior_planes.push_back(*reference);
  if (prior.previous) {
    Plane3 previous;
    previous.normal = prior.previous->normal_in_cam.normalized();
    previous.offset = prior.previous->offset_m;
    prior_planes.push_back(previous);
  }
  return prior_planes;
}

// A grid point near grid point `centre` (a random cell within `offset` rows
// and columns of its cell, up to 8 tries) for NAPSAC-style local
// hypotheses; -1 when the tries find no other point.
int LocalNeighbour(const GridIndex& grid_index, size_t centre, std::uniform_int_distribution<int>* offset,
                   std::mt19937_64* rng) {
  const int cell = grid_index.cell_of_point[centre];
  const int r0 = cell / grid_index.cols, c0 = cell % grid_index.cols;
  for (int attempt = 0; attempt < 8; ++attempt) {
    const int r = r0 + (*offset)(*rng), c = c0 + (*offset)(*rng);
    if (r < 0 || c < 0 || r >= grid_index.rows || c >= grid_index.cols) continue;
    const int point = grid_index.point_of_cell[static_cast<size_t>(r) * grid_index.cols + c];
    if (point >= 0 && point != static_cast<int>(centre)) return point;
  }
  return -1;
}

// The RANSAC hypotheses into *top (which holds the prior planes already):
// on every other iteration (local_radius_cells > 0) a random grid point and
// two of its neighbours, else three points of `sample`; each admissible
// plane scored on `sample`. The iteration count adapts to the best inlier
// ratio so far (confidence), with an early exit at
// early_exit_inlier_fraction. Returns the iterations run.
int SampleHypotheses(const Cloud& grid, const GridIndex& grid_index, const Cloud& sample, PriorKind kind,
                     const PlanePrior& prior, const GroundPlaneOptions& options, std::mt19937_64* rng_state,
                     internal::StrongestPlanes* top) {
  std::mt19937_64& rng = *rng_state;
  const float threshold = static_cast<float>(options.inlier_threshold_m);
  std::uniform_int_distribution<size_t> pick(0, sample.size() - 1);
  int best_count = 0;
  int needed = options.ransac.max_iterations;
  const int early_exit = static_cast<int>(std::ceil(options.ransac.early_exit_inlier_fraction * sample.size()));
  int iteration = 0;
  // Every other hypothesis is local (NAPSAC-style): a random grid point and two
  // from its image neighbourhood, so a floor covering a few percent of the
  // view still yields all-floor triples at the rate of its area, not its cube.
  std::uniform_int_distribution<size_t> pick_grid(0, grid.size() - 1);
  const int radius = options.ransac.local_radius_cells;
  std::uniform_int_distribution<int> offset(-radius, radius);
  for (; iteration < needed; ++iteration) {
    Eigen::Vector3d a, b, c;
    if (radius > 0 && (iteration & 1)) {
      const size_t centre = pick_grid(rng);
      const int j = LocalNeighbour(grid_index, centre, &offset, &rng), k = LocalNeighbour(grid_index, centre, &offset, &rng);
      if (j < 0 || k < 0 || j == k) continue;
      a = grid.points[centre].cast<double>();
      b = grid.points[j].cast<double>();
      c = grid.points[k].cast<double>();
    } else {
      const size_t i = pick(rng), j = pick(rng), k = pick(rng);
      if (i == j || j == k || i == k) continue;
      a = sample.points[i].cast<double>();
      b = sample.points[j].cast<double>();
      c = sample.points[k].cast<double>();
    }
    const std::optional<Plane3> hypothesis = PlaneFromPoints(a, b, c);
    if (!hypothesis) continue;
    const Plane3 plane = OrientTowardsCamera(*hypothesis);
    if (!Admissible(plane, kind, prior, options)) continue;
    const int count = CountInliers(sample, plane, threshold, MinCos(options));
    if (!top->Add(count, plane)) continue;
    if (count > best_count) {
      best_count = count;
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
  return iteration;
}

// The first of the hypotheses (strongest first) that survives refinement on
// the full grid with min_support inliers, as the result's plane; the
// reference plane kept as it is (keep_reference_plane) where its refinement
// fails. Returns whether one did; *result's failure says why not.
bool RefineStrongest(const Cloud& grid, const std::vector<internal::StrongestPlanes::Hypothesis>& top, PriorKind kind,
                     const PlanePrior& prior, const GroundPlaneOptions& options, int min_support,
                     GroundPlaneResult* result) {
  result->failure = "no hypothesis survives refinement (" + std::string(PriorName(kind)) + " prior)";
  for (const internal::StrongestPlanes::Hypothesis& h : top) {
    Plane3 plane = h.plane;
    double rms = 0.0;
    std::optional<int> count = Refine(grid, kind, prior, options, &plane, &rms);
    if (!count) {
      if (KeepReference(grid, h.plane, prior, options, min_support, result)) return true;
      continue;
    }
    ApplyWeakSupportPrior(grid, kind, prior, options, &plane, &*count, result);
    if (*count < min_support) {
      result->failure = "best admissible plane has " + std::to_string(*count) + " inliers, below " +
                        std::to_string(min_support);
      continue;
    }
    result->inlier_rms_m = rms;
    result->failure.clear();
    result->plane = ToGroundPlane(plane, *count);
    return true;
  }
  return false;
}

GroundPlaneResult RansacWithPrior(const Cloud& grid, const GridIndex& grid_index,
                                  PriorKind kind, const PlanePrior& prior, int64_t frame_index,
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
  const Cloud sample =
      ScoringSample(grid, std::min<size_t>(grid.size(), static_cast<size_t>(options.ransac.sample_points)), &rng);
  // The strongest distinct hypotheses, strongest first; each is refined in
  // turn. The reference and previous planes are hypotheses too (scored first).
  internal::StrongestPlanes top(static_cast<size_t>(options.ransac.hypotheses_refined));
  const std::optional<Plane3> reference = ReferencePlane(prior);
  for (const Plane3& plane : PriorPlanes(prior)) {
    if (!Admissible(plane, kind, prior, options)) continue;
    top.AddUnlessSimilar(CountInliers(sample, plane, static_cast<float>(options.inlier_threshold_m), MinCos(options)),
                         plane);
  }
  result.iterations = SampleHypotheses(grid, grid_index, sample, kind, prior, options, &rng, &top);
  if (top.hypotheses().empty()) {
    result.failure = "no admissible floor hypothesis (" + std::string(PriorName(kind)) + " prior)";
    return result;
  }
  if (RefineStrongest(grid, top.hypotheses(), kind, prior, options, min_support, &result)) return result;
  // The reference plane, even when stronger hypotheses pushed it off the list.
  if (reference && Admissible(*reference, kind, prior, options) &&
      KeepReference(grid, *reference, prior, options, min_support, &result)) {
    return result;
  }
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

namespace internal {

bool StrongestPlanes::Distinct(const Plane3& a, const Plane3& b) {
  return AngleDeg(a.normal, b.normal) > 2.0 || std::abs(a.offset - b.offset) > 0.05;
}

void StrongestPlanes::Insert(int count, const Plane3& plane) {
  top_.insert(std::upper_bound(top_.begin(), top_.end(), count, [](int c, const Hypothesis& h) { return c > h.count; }),
              Hypothesis{count, plane});
  if (top_.size() > capacity_) top_.pop_back();
}

void StrongestPlanes::AddUnlessSimilar(int count, const Plane3& plane) {
  auto similar = std::find_if(top_.begin(), top_.end(), [&](const Hypothesis& h) { return !Distinct(h.plane, plane); });
  if (similar != top_.end()) return;
  Insert(count, plane);
}

bool StrongestPlanes::Add(int count, const Plane3& plane) {
  if (top_.size() == capacity_ && count <= top_.back().count) return false;
  // Insert, replacing a similar weaker hypothesis.
  auto similar = std::find_if(top_.begin(), top_.end(), [&](const Hypothesis& h) { return !Distinct(h.plane, plane); });
  if (similar != top_.end()) {
    if (similar->count >= count) return false;
    top_.erase(similar);
  }
  Insert(count, plane);
  return true;
}

}  // namespace internal

bool RansacOptions::Check(std::string* why) const {
  if (sample_points < 3) return Fail(why, "ransac.sample_points must be >= 3");
  if (max_iterations < 1) return Fail(why, "ransac.max_iterations must be >= 1");
  if (hypotheses_refined < 1) return Fail(why, "ransac.hypotheses_refined must be >= 1");
  if (local_radius_cells < 0) return Fail(why, "ransac.local_radius_cells must be >= 0");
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
  if (!(max_prior_age_s >= 0.0)) return Fail(why, "ground_plane.max_prior_age_s must be >= 0");
  if (!(max_height_change_from_reference_m > 0.0))
    return Fail(why, "ground_plane.max_height_change_from_reference_m must be > 0");
  if (!(max_reference_age_s >= 0.0)) return Fail(why, "ground_plane.max_reference_age_s must be >= 0");
  if (!(max_tilt_from_reference_deg > 0.0 && max_tilt_from_reference_deg < 90.0))
    return Fail(why, "ground_plane.max_tilt_from_reference_deg must be in (0, 90)");
  if (!(reference_update_rate >= 0.0 && reference_update_rate <= 1.0))
    return Fail(why, "ground_plane.reference_update_rate must be in [0, 1]");
  if (!(reference_update_max_tilt_deg >= 0.0) || !(reference_update_max_height_m >= 0.0))
    return Fail(why, "ground_plane.reference_update_max_tilt_deg and reference_update_max_height_m must be >= 0");
  if (!(weak_support_forward_extent_m >= 0.0))
    return Fail(why, "ground_plane.weak_support_forward_extent_m must be >= 0");
  if (!(min_pitch_deg >= -90.0 && max_pitch_deg <= 90.0 && min_pitch_deg < max_pitch_deg))
    return Fail(why, "ground_plane pitch range must satisfy -90 <= min_pitch_deg < max_pitch_deg <= 90");
  if (!(max_abs_roll_deg > 0.0 && max_abs_roll_deg < 90.0))
    return Fail(why, "ground_plane.max_abs_roll_deg must be in (0, 90)");
  if (!(min_camera_height_m >= 0.0 && max_camera_height_m > min_camera_height_m))
    return Fail(why, "ground_plane camera height range must satisfy 0 <= min < max");
  if (!(min_inlier_fraction >= 0.0 && min_inlier_fraction < 1.0))
    return Fail(why, "ground_plane.min_inlier_fraction must be in [0, 1)");
  if (min_inliers < 3) return Fail(why, "ground_plane.min_inliers must be >= 3");
  if (!(max_below_to_inlier_ratio >= 0.0)) return Fail(why, "ground_plane.max_below_to_inlier_ratio must be >= 0");
  if (!(below_distance_m > 0.0)) return Fail(why, "ground_plane.below_distance_m must be > 0");
  if (!(max_normal_deviation_deg > 0.0 && max_normal_deviation_deg <= 90.0))
    return Fail(why, "ground_plane.max_normal_deviation_deg must be in (0, 90]");
  if (refine_iterations < 1) return Fail(why, "ground_plane.refine_iterations must be >= 1");
  if (tighten_iterations < 0) return Fail(why, "ground_plane.tighten_iterations must be >= 0");
  if (!(tighten_sigmas > 0.0)) return Fail(why, "ground_plane.tighten_sigmas must be > 0");
  if (!(min_inlier_threshold_m > 0.0 && min_inlier_threshold_m <= inlier_threshold_m))
    return Fail(why, "ground_plane.min_inlier_threshold_m must be in (0, inlier_threshold_m]");
  return ransac.Check(why) && v_disparity.Check(why);
}

bool UpdatePlaneReference(const GroundPlaneResult& result, const GroundPlaneOptions& options,
                          std::optional<double>* reference_height_m,
                          std::optional<Eigen::Vector3d>* reference_normal_in_cam) {
  if (!result.plane) return false;
  const Eigen::Vector3d n = result.plane->normal_in_cam.normalized();
  const double h = result.plane->camera_height_m;
  const bool well_supported =
      !result.normal_from_prior && !result.reference_kept &&
      !(options.weak_support_forward_extent_m > 0.0 && result.forward_extent_m < options.weak_support_forward_extent_m);
  if (!well_supported) {
    // Before any well-supported plane, the first plane's height gates the next ones.
    if (!*reference_height_m) *reference_height_m = h;
    return false;
  }
  if (!*reference_height_m || !*reference_normal_in_cam) {
    *reference_height_m = h;
    *reference_normal_in_cam = n;
    return true;
  }
  if (AngleDeg(n, **reference_normal_in_cam) > options.reference_update_max_tilt_deg ||
      std::abs(h - **reference_height_m) > options.reference_update_max_height_m) {
    return false;
  }
  const double a = options.reference_update_rate;
  *reference_height_m = (1.0 - a) * **reference_height_m + a * h;
  *reference_normal_in_cam = ((1.0 - a) * **reference_normal_in_cam + a * n).normalized();
  return true;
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
  GridIndex grid_index;
  const Cloud grid = GridPoints(depth_m, rays, options, nullptr, &grid_index);
  GroundPlaneResult result;
  for (PriorKind kind : PriorOrder(prior)) {
    result = RansacWithPrior(grid, grid_index, kind, prior, frame_index, options);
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
  GridIndex grid_index;
  const Cloud grid = GridPoints(depth_m, rays, options, nullptr, &grid_index);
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
    const Cloud floor_points = GridPoints(depth_m, rays, options, &keep);
    double rms = 0.0;
    const std::optional<Plane3> fitted = FitPlaneLeastSquares(floor_points.points, &rms);
    if (!fitted) continue;
    const Plane3 plane = OrientTowardsCamera(*fitted);
    for (PriorKind kind : PriorOrder(prior)) {
      if (!Admissible(plane, kind, prior, options)) continue;
      Plane3 refined = plane;
      std::optional<int> count = Refine(grid, kind, prior, options, &refined, &rms);
      if (!count) continue;
      ApplyWeakSupportPrior(grid, kind, prior, options, &refined, &*count, &result);
      if (*count < min_support) continue;
      result.prior_used = PriorName(kind);
      result.inlier_rms_m = rms;
      result.iterations = peak + 1;
      result.plane = ToGroundPlane(refined, *count);
      return result;
    }
  }
  if (const std::optional<Plane3> reference = ReferencePlane(prior)) {
    if (KeepReference(grid, *reference, prior, options, min_support, &result)) return result;
  }
  result.failure = "v-disparity floor line gives no admissible plane";
  return result;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, RansacOptions* o, core::OptionRegistry* r) {
  r->AddInt(prefix + "sample_points", &o->sample_points, 3, 1000000, "",
            "Points drawn at random from the subsampled depth grid to score each plane hypothesis (seed thesis 4.2.2 "
            "step 1)");
  r->AddInt(prefix + "max_iterations", &o->max_iterations, 1, 100000, "",
            "Most plane hypotheses drawn per prior; the adaptive termination (confidence) usually stops far earlier");
  r->AddDouble(prefix + "confidence", &o->confidence, 0.0, 1.0, "",
               "Stop drawing once the chance of having missed an all-floor point triple falls below 1 - this; strictly "
               "between 0 and 1");
  r->AddDouble(prefix + "early_exit_inlier_fraction", &o->early_exit_inlier_fraction, 0.0, 1.0, "",
               "Stop drawing as soon as one hypothesis explains this fraction of the sampled points (the seed's "
               "fitting-points threshold)");
  r->AddInt(prefix + "hypotheses_refined", &o->hypotheses_refined, 1, 100, "",
            "Strongest distinct hypotheses refined in turn; the first whose least-squares plane is still an admissible "
            "floor wins");
  r->AddInt(prefix + "local_radius_cells", &o->local_radius_cells, 0, 1000, "",
            "Every other hypothesis takes its 2nd and 3rd points within this many grid cells of its 1st (NAPSAC, Torr "
            "et al. 2002); 0 = global");
  r->AddUInt64(
      prefix + "seed", &o->seed,
      "Seed of the random plane hypotheses, combined with the frame index so that each frame's plane is reproducible");
}

void RegisterOptions(const std::string& prefix, VDisparityOptions* o, core::OptionRegistry* r) {
  r->AddDouble(prefix + "bin_px", &o->bin_px, 0.0, 16.0, "px",
               "Disparity bin width (px) of the v-disparity image in which the floor line is searched");
  r->AddDouble(prefix + "min_disparity_px", &o->min_disparity_px, 0.0, 256.0, "px",
               "Disparities below this (px; far points, where the floor line is ill-defined) are left out of the "
               "v-disparity image");
  r->AddDouble(prefix + "hough_theta_step_deg", &o->hough_theta_step_deg, 0.0, 10.0, "deg",
               "Angle step (deg) of the Hough accumulator that finds the floor line in the v-disparity image");
  r->AddDouble(prefix + "hough_rho_step_px", &o->hough_rho_step_px, 0.0, 100.0, "px",
               "Distance step (px) of the Hough accumulator that finds the floor line in the v-disparity image");
  r->AddDouble(
      prefix + "line_tolerance_px", &o->line_tolerance_px, 0.0, 64.0, "px",
      "A pixel is floor for the plane fit when its disparity lies within this (px, plus half a bin) of the floor line");
  r->AddInt(prefix + "min_cell_count", &o->min_cell_count, 1, 4096, "",
            "v-disparity cells (one row, one disparity bin) with fewer pixels than this cast no Hough votes");
  r->AddInt(
      prefix + "max_lines_tried", &o->max_lines_tried, 1, 100, "",
      "Strongest Hough lines tried in turn until one yields an admissible floor (the strongest may be a facing wall)");
}

void RegisterOptions(const std::string& prefix, GroundPlaneOptions* o, core::OptionRegistry* r) {
  r->AddEnum<GroundPlaneMethod>(
      prefix + "method", &o->method,
      {{"ransac", GroundPlaneMethod::kRansac}, {"v_disparity", GroundPlaneMethod::kVDisparity}},
      "Plane fit: RANSAC on the depth points, or a Hough line in the v-disparity image (stereo frames; others use "
      "RANSAC)");
  r->AddInt(prefix + "grid_stride_px", &o->grid_stride_px, 1, 64, "px",
            "The fit uses every n-th depth pixel in u and v (cost ~ pixels / n^2; 4 gives 19200 points at 640x480)");
  r->AddDouble(prefix + "min_depth_m", &o->min_depth_m, 0.0, 20.0, "m",
               "Nearest depth (m) of the points used for the plane fit (Kinect v1 measures from about 0.5 m)");
  r->AddDouble(prefix + "max_depth_m", &o->max_depth_m, 0.0, 20.0, "m",
               "Farthest depth (m) of the points used for the plane fit; far points are noisy (Khoshelham & Oude "
               "Elberink 2012)");
  r->AddDouble(
      prefix + "inlier_threshold_m", &o->inlier_threshold_m, 0.0, 0.5, "m",
      "A point within this distance (m) of a plane supports it; about 3x a Kinect's floor-height noise at 4 m");
  r->AddDouble(prefix + "max_tilt_from_gravity_deg", &o->max_tilt_from_gravity_deg, 0.0, 90.0, "deg",
               "With the accelerometer: largest angle (deg) of the plane normal from gravity's up; 1:12 ramps tilt 4.8 "
               "deg (seed 4.2.2)");
  r->AddDouble(prefix + "max_tilt_from_previous_deg", &o->max_tilt_from_previous_deg, 0.0, 90.0, "deg",
               "With the previous frame's plane as prior: largest change (deg) of the plane normal from it (the chair "
               "moves little per frame)");
  r->AddDouble(
      prefix + "max_height_change_from_previous_m", &o->max_height_change_from_previous_m, 0.0, 5.0, "m",
      "With the previous frame's plane as prior: largest change (m) of the camera height above the plane from it");
  r->AddDouble(prefix + "max_prior_age_s", &o->max_prior_age_s, 0.0, 10.0, "s",
               "The previous plane is a prior only when at most this old (s, counted in frames of the source's rate: "
               "0.17 = 5 at 30 Hz)");
  r->AddDouble(prefix + "max_height_change_from_reference_m", &o->max_height_change_from_reference_m, 0.0, 5.0, "m",
               "Reject planes whose camera height differs by more than this (m) from the reference floor's (the lower "
               "floor past a drop-off)");
  r->AddDouble(prefix + "max_reference_age_s", &o->max_reference_age_s, 0.0, 600.0, "s",
               "The reference floor (height and normal of the last well-supported planes) expires after this long (s) "
               "without any plane");
  r->AddDouble(prefix + "max_tilt_from_reference_deg", &o->max_tilt_from_reference_deg, 0.0, 90.0, "deg",
               "Reject planes whose normal lies more than this (deg) from the reference floor's, so the plane cannot "
               "walk onto a curb's bridging plane");
  r->AddDouble(prefix + "reference_update_rate", &o->reference_update_rate, 0.0, 1.0, "",
               "Weight per frame of the exponential average by which the reference follows well-supported planes; 0 = "
               "fixed at the first");
  r->AddDouble(
      prefix + "reference_update_max_tilt_deg", &o->reference_update_max_tilt_deg, 0.0, 90.0, "deg",
      "A well-supported plane updates the reference only when its normal lies within this (deg) of the reference's");
  r->AddDouble(prefix + "reference_update_max_height_m", &o->reference_update_max_height_m, 0.0, 5.0, "m",
               "A well-supported plane updates the reference only when its camera height lies within this (m) of the "
               "reference's");
  r->AddBool(prefix + "keep_reference_plane", &o->keep_reference_plane,
             "Where the reference plane's refinement fails (a ramp filling the view), report it as it is if "
             "min_inliers points support it");
  r->AddDouble(prefix + "weak_support_forward_extent_m", &o->weak_support_forward_extent_m, 0.0, 20.0, "m",
               "Inliers spanning less than this (m) ahead: the normal comes from the reference or previous plane, only "
               "the height is fitted; 0 = off");
  r->AddDouble(prefix + "min_pitch_deg", &o->min_pitch_deg, -90.0, 90.0, "deg",
               "Without any prior: lowest camera pitch (deg, negative = looking down) an admissible plane may imply");
  r->AddDouble(prefix + "max_pitch_deg", &o->max_pitch_deg, -90.0, 90.0, "deg",
               "Without any prior: highest camera pitch (deg, negative = looking down) an admissible plane may imply");
  r->AddDouble(prefix + "max_abs_roll_deg", &o->max_abs_roll_deg, 0.0, 90.0, "deg",
               "Without any prior: largest camera roll (deg, either way) an admissible plane may imply");
  r->AddDouble(
      prefix + "min_camera_height_m", &o->min_camera_height_m, 0.0, 5.0, "m",
      "Lowest camera height (m) above an admissible floor (a wheelchair mount; rejects table tops under a low camera)");
  r->AddDouble(prefix + "max_camera_height_m", &o->max_camera_height_m, 0.0, 5.0, "m",
               "Highest camera height (m) above an admissible floor (a wheelchair mount)");
  r->AddDouble(prefix + "min_inlier_fraction", &o->min_inlier_fraction, 0.0, 1.0, "",
               "Least support as a fraction of the valid grid points (below 1); a frame whose best plane has less "
               "reports no plane");
  r->AddInt(prefix + "min_inliers", &o->min_inliers, 3, 100000, "",
            "Least support in grid points; the larger of this and min_inlier_fraction applies, a frame below it "
            "reports no plane");
  r->AddInt(prefix + "refine_iterations", &o->refine_iterations, 1, 100, "",
            "Least-squares (PCA) re-fits on the grid inliers, each with a fresh inlier set; a hypothesis must survive "
            "its own fit");
  r->AddInt(prefix + "tighten_iterations", &o->tighten_iterations, 0, 100, "",
            "Further re-fits with the band narrowed to tighten_sigmas x the inliers' rms distance, so wall bases pull "
            "the plane less");
  r->AddDouble(prefix + "tighten_sigmas", &o->tighten_sigmas, 0.0, 10.0, "",
               "Half width of the tightened inlier band in multiples of the inliers' rms distance to the plane");
  r->AddDouble(prefix + "min_inlier_threshold_m", &o->min_inlier_threshold_m, 0.0, 0.5, "m",
               "Narrowest inlier band (m) the tightened re-fits may use; at most inlier_threshold_m");
  r->AddDouble(prefix + "max_normal_deviation_deg", &o->max_normal_deviation_deg, 0.0, 90.0, "deg",
               "A point supports a plane only if its local normal lies within this (deg) of the plane's; keeps "
               "wall-floor corners out");
  r->AddDouble(
      prefix + "normal_check_max_depth_m", &o->normal_check_max_depth_m, 0.0, 20.0, "m",
      "The local-normal test applies to points nearer than this (m; farther, depth noise swamps the normal); 0 = off");
  r->AddDouble(prefix + "max_below_to_inlier_ratio", &o->max_below_to_inlier_ratio, 0.0, 100.0, "",
               "Without gravity or a previous plane: reject planes with more than this many points below them per "
               "inlier; 0 = off");
  r->AddDouble(prefix + "below_distance_m", &o->below_distance_m, 0.0, 2.0, "m",
               "A point counts as below a plane (max_below_to_inlier_ratio) when it lies more than this (m) under it");
  RegisterOptions(prefix + "ransac.", &o->ransac, r);
  RegisterOptions(prefix + "v_disparity.", &o->v_disparity, r);
}

}  // namespace wheelsight::detect
