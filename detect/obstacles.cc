#include "detect/obstacles.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <unordered_map>

#include "core/check.h"
#include "core/depth_model.h"
#include "core/options.h"

namespace wheelsight::detect {
namespace {

using core::Fail;

struct Region {
  int pixels = 0;
  Eigen::Vector3d min = Eigen::Vector3d::Constant(1e30), max = Eigen::Vector3d::Constant(-1e30);
  // (z ahead, point) inside the corridor; (horizontal distance, point) for all.
  std::vector<std::pair<float, cv::Vec3f>> corridor, all;
  std::vector<cv::Point2f> footprint_points;
  int u0 = 1 << 30, v0 = 1 << 30, u1 = -1, v1 = -1;  // bounding box on the grid
};

// k-th nearest (1-based rank, clamped) of a list of (distance, point).
std::pair<float, cv::Vec3f> KthNearest(std::vector<std::pair<float, cv::Vec3f>>* list, int rank) {
  const size_t k = std::min(list->size(), static_cast<size_t>(std::max(rank, 1))) - 1;
  std::nth_element(list->begin(), list->begin() + k, list->end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  return (*list)[k];
}

}  // namespace

bool ObstacleOptions::Check(std::string* why) const {
  if (!(cell_size_m > 0.0)) return Fail(why, "obstacles.cell_size_m must be > 0");
  if (!(grid_ahead_m > 0.0 && grid_half_width_m > 0.0)) return Fail(why, "obstacles grid extent must be > 0");
  if (grid_ahead_m / cell_size_m > 20000 || 2 * grid_half_width_m / cell_size_m > 20000)
    return Fail(why, "obstacles grid has more than 20000 cells along an axis");
  if (!(max_height_m > min_height_m)) return Fail(why, "obstacles heights must satisfy min_height_m < max_height_m");
  if (!(corridor_half_width_m > 0.0 && corridor_ahead_m > 0.0)) return Fail(why, "obstacles corridor must be > 0");
  if (stride_px < 1) return Fail(why, "obstacles.stride_px must be >= 1");
  if (!(region_tolerance_m > 0.0 && region_tolerance_per_m >= 0.0))
    return Fail(why, "obstacles region tolerances must be > 0 and >= 0");
  if (min_region_pixels < 1) return Fail(why, "obstacles.min_region_pixels must be >= 1");
  if (!(min_region_growth_per_m >= 0.0)) return Fail(why, "obstacles.min_region_growth_per_m must be >= 0");
  if (nearest_rank < 1) return Fail(why, "obstacles.nearest_rank must be >= 1");
  if (min_points_per_cell < 1) return Fail(why, "obstacles.min_points_per_cell must be >= 1");
  if (!(incline_max_slope_deg >= 0.0 && incline_max_noisy_slope_deg >= incline_max_slope_deg &&
        incline_max_noisy_slope_deg < 90.0))
    return Fail(why, "obstacles incline slopes must satisfy 0 <= incline_max_slope_deg <= incline_max_noisy_slope_deg < 90");
  if (incline_window_px < 3 || incline_window_px % 2 == 0)
    return Fail(why, "obstacles.incline_window_px must be odd and >= 3");
  if (!(incline_max_residual_m >= 0.0 && incline_residual_per_m2 >= 0.0 && incline_max_step_m >= 0.0 &&
        incline_slope_sigmas >= 0.0 && incline_island_disagree_fraction >= 0.0 &&
        incline_island_disagree_fraction <= 1.0 && incline_island_max_span_m >= 0.0))
    return Fail(why, "obstacles incline residual, step and slope_sigmas must be >= 0, island fraction in [0, 1]");
  return true;
}

bool TopDownOptions::Check(std::string* why) const {
  if (!(cell_size_m > 0.0 && ahead_m > 0.0 && half_width_m > 0.0)) return Fail(why, "top_down extent must be > 0");
  if (ahead_m / cell_size_m > 8192 || 2 * half_width_m / cell_size_m > 8192)
    return Fail(why, "top_down map larger than 8192 pixels along an axis");
  if (!(homography_half_width_m > 0.0 && homography_near_m > 0.0 && homography_far_m > homography_near_m))
    return Fail(why, "top_down homography points must satisfy 0 < near < far and half width > 0");
  return true;
}

namespace {

// Candidate obstacle pixels on the grid of every s-th depth pixel (gw x gh):
// CV_8U, 1 where the floor point is in the height band, not ground and on the map.
cv::Mat CandidateGrid(const cv::Mat& points_in_floor, const cv::Mat& ground_mask, int gw, int gh,
                      const ObstacleOptions& o) {
  const int s = o.stride_px;
  cv::Mat candidate = cv::Mat::zeros(gh, gw, CV_8U);
  const float hmin = static_cast<float>(o.min_height_m), hmax = static_cast<float>(o.max_height_m);
  const float ahead = static_cast<float>(o.grid_ahead_m), half = static_cast<float>(o.grid_half_width_m);
  for (int gv = 0; gv < gh; ++gv) {
    const int v = gv * s;
    const cv::Vec3f* p = points_in_floor.ptr<cv::Vec3f>(v);
    const uint8_t* g = ground_mask.empty() ? nullptr : ground_mask.ptr<uint8_t>(v);
    uint8_t* c = candidate.ptr<uint8_t>(gv);
    for (int gu = 0; gu < gw; ++gu) {
      const int u = gu * s;
      const cv::Vec3f& q = p[u];
      if (!(q[1] >= hmin && q[1] <= hmax)) continue;  // NaN fails too
      if (g && g[u]) continue;
      if (!(q[2] > 0.0f && q[2] <= ahead && std::abs(q[0]) <= half)) continue;
      c[gu] = 1;
    }
  }
  return candidate;
}

// Prefix sums of the floor points' moments over the grid (valid points
// only), for least-squares plane fits h = a x + b z + c over any window in
// O(1) (integral images; Viola & Jones 2001, as in PCL's integral-image
// normal estimation).
class MomentSums {
 public:
  enum { kN, kX, kZ, kH, kXX, kXZ, kZZ, kXH, kZH, kHH, kCount };
  MomentSums(const cv::Mat& points_in_floor, int gw, int gh, int s) : w_(gw + 1), sums_((gw + 1) * (gh + 1)) {
    for (int gv = 0; gv < gh; ++gv) {
      const cv::Vec3f* p = points_in_floor.ptr<cv::Vec3f>(gv * s);
      std::array<double, kCount> row{};
      for (int gu = 0; gu < gw; ++gu) {
        const cv::Vec3f& q = p[gu * s];
        if (std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(q[2])) {
          const double x = q[0], h = q[1], z = q[2];
          const double m[kCount] = {1.0, x, z, h, x * x, x * z, z * z, x * h, z * h, h * h};
          for (int k = 0; k < kCount; ++k) row[k] += m[k];
        }
        const std::array<double, kCount>& above = sums_[gv * w_ + gu + 1];
        std::array<double, kCount>& out = sums_[(gv + 1) * w_ + gu + 1];
        for (int k = 0; k < kCount; ++k) out[k] = above[k] + row[k];
      }
    }
  }
  // Sums over grid columns [u0, u1) and rows [v0, v1).
  std::array<double, kCount> Window(int u0, int v0, int u1, int v1) const {
    const auto& a = sums_[v1 * w_ + u1];
    const auto& b = sums_[v0 * w_ + u1];
    const auto& c = sums_[v1 * w_ + u0];
    const auto& d = sums_[v0 * w_ + u0];
    std::array<double, kCount> out;
    for (int k = 0; k < kCount; ++k) out[k] = a[k] - b[k] - c[k] + d[k];
    return out;
  }

 private:
  int w_;
  std::vector<std::array<double, kCount>> sums_;
};

// Whether the surface around grid pixel (gu, gv) is a walkable incline:
// the window's least-squares plane h = a x + b z + c fits within the
// residual allowed at `depth_m`, its footprint on the floor is not a line
// (4 det / trace^2 of the points' x-z covariance at least 0.02: a wall seen
// edge-on gives about 0), and its slope is at most incline_max_slope_deg
// give or take incline_slope_sigmas standard errors (a far floor's noisy
// fit), never beyond incline_max_noisy_slope_deg (a face seen nearly
// edge-on fits a steep plane with a large error).
bool WalkableIncline(const MomentSums& sums, int gu, int gv, int gw, int gh, float depth_m,
                     const ObstacleOptions& o) {
  using M = MomentSums;
  const int r = o.incline_window_px / 2;
  const int u0 = std::max(0, gu - r), v0 = std::max(0, gv - r);
  const int u1 = std::min(gw, gu + r + 1), v1 = std::min(gh, gv + r + 1);
  const std::array<double, M::kCount> m = sums.Window(u0, v0, u1, v1);
  const double n = m[M::kN];
  if (n < std::max(6.0, 0.25 * o.incline_window_px * o.incline_window_px)) return false;
  const double mx = m[M::kX] / n, mz = m[M::kZ] / n, mh = m[M::kH] / n;
  const double sxx = m[M::kXX] - n * mx * mx, sxz = m[M::kXZ] - n * mx * mz, szz = m[M::kZZ] - n * mz * mz;
  const double sxh = m[M::kXH] - n * mx * mh, szh = m[M::kZH] - n * mz * mh, shh = m[M::kHH] - n * mh * mh;
  const double det = sxx * szz - sxz * sxz, trace = sxx + szz;
  if (!(trace > 0.0) || 4.0 * det < 0.02 * trace * trace) return false;
  const double a = (szz * sxh - sxz * szh) / det, b = (sxx * szh - sxz * sxh) / det;
  const double rms = std::sqrt(std::max(0.0, shh - a * sxh - b * szh) / n);
  if (rms > o.incline_max_residual_m + o.incline_residual_per_m2 * depth_m * depth_m) return false;
  const double slope = std::hypot(a, b);
  if (slope > std::tan(o.incline_max_noisy_slope_deg * M_PI / 180.0)) return false;
  // The slope's standard error: the fit's covariance sigma^2 S^-1 (S the
  // x-z scatter matrix, sigma^2 the residual variance), the root of its
  // largest eigenvalue (S^-1 has trace trace / det and determinant 1 / det).
  const double sigma2 = rms * rms * n / std::max(1.0, n - 3.0);
  const double inv_half_trace = 0.5 * trace / det;
  const double inv_largest = inv_half_trace + std::sqrt(std::max(0.0, inv_half_trace * inv_half_trace - 1.0 / det));
  const double slope_sigma = std::sqrt(sigma2 * inv_largest);
  return slope - o.incline_slope_sigmas * slope_sigma <= std::tan(o.incline_max_slope_deg * M_PI / 180.0);
}

struct WalkableFlood {
  cv::Mat cleared;             // CV_8U on the grid, 255 = candidate cleared as incline
  std::vector<uint8_t> state;  // per grid pixel: 1 = walkable (floor or cleared incline)
  std::vector<float> height;   // per grid pixel: floor-frame height, NaN = no depth
};

// Clears the candidates that are walkable inclines (ObstacleOptions::
// incline_test): a flood from the floor's grid pixels (ground, or within
// min_height_m of the floor) over 4-neighbours, jumping over at most two
// grid pixels without depth (the Kinect's far floor thins to scattered
// dots), into candidates that pass WalkableIncline and lie within
// incline_max_step_m in height of the pixel they are reached from.
WalkableFlood ClearWalkableInclines(const cv::Mat& points_in_floor, const cv::Mat& ground_mask,
                                    const std::vector<float>& grid_depth, const ObstacleOptions& o,
                                    cv::Mat* candidate) {
  const int s = o.stride_px, gw = candidate->cols, gh = candidate->rows;
  const MomentSums sums(points_in_floor, gw, gh, s);
  // 0 = not reached, 1 = walkable, 2 = a candidate whose fit failed.
  std::vector<uint8_t> state(static_cast<size_t>(gw) * gh, 0);
  std::vector<float> height(static_cast<size_t>(gw) * gh, std::numeric_limits<float>::quiet_NaN());
  std::vector<int> open;
  const float floor_band = static_cast<float>(o.min_height_m);
  for (int gv = 0; gv < gh; ++gv) {
    const cv::Vec3f* p = points_in_floor.ptr<cv::Vec3f>(gv * s);
    const uint8_t* g = ground_mask.empty() ? nullptr : ground_mask.ptr<uint8_t>(gv * s);
    for (int gu = 0; gu < gw; ++gu) {
      const float h = p[gu * s][1];
      const int i = gv * gw + gu;
      height[i] = std::isfinite(p[gu * s][2]) ? h : std::numeric_limits<float>::quiet_NaN();
      if (!std::isfinite(height[i])) continue;
      if ((g && g[gu * s]) || std::abs(h) <= floor_band) {
        state[i] = 1;
        open.push_back(i);
      }
    }
  }
  WalkableFlood flood;
  flood.cleared = cv::Mat::zeros(gh, gw, CV_8U);
  const float max_step = static_cast<float>(o.incline_max_step_m);
  constexpr int kMaxGap = 2;
  while (!open.empty()) {
    const int a = open.back();
    open.pop_back();
    const int ax = a % gw, ay = a / gw;
    const int dx[4] = {1, -1, 0, 0}, dy[4] = {0, 0, 1, -1};
    for (int k = 0; k < 4; ++k) {
      // The first pixel with depth in this direction, past at most kMaxGap without.
      int b = -1;
      for (int step = 1; step <= kMaxGap + 1; ++step) {
        const int bx = ax + dx[k] * step, by = ay + dy[k] * step;
        if (bx < 0 || bx >= gw || by < 0 || by >= gh) break;
        if (std::isfinite(height[by * gw + bx])) {
          b = by * gw + bx;
          break;
        }
      }
      if (b < 0 || state[b] != 0 || !candidate->data[b]) continue;
      if (std::abs(height[b] - height[a]) > max_step) continue;
      if (!WalkableIncline(sums, b % gw, b / gw, gw, gh, grid_depth[b], o)) {
        state[b] = 2;
        continue;
      }
      state[b] = 1;
      flood.cleared.data[b] = 255;
      candidate->data[b] = 0;
      open.push_back(b);
    }
  }
  flood.state = std::move(state);
  flood.height = std::move(height);
  return flood;
}

// Islands of candidates inside the walkable floor: a region no taller than
// incline_island_max_span_m whose every neighbour with depth (4-neighbours
// outside it) is walkable and within incline_max_step_m of the region pixel
// beside it, up to incline_island_disagree_fraction of them, and whose
// heights stay within incline_max_step_m of the range of those neighbours'
// heights, is floor (depth noise where the far floor or incline fades, a
// patch the local fit refused) and is cleared: labels -1, size 0, and
// marked in flood->cleared. A real object in full view has a border with a
// height step (its top or sides against the floor beyond it, or another
// region); the image's edge counts against (a wall whose top is out of
// view), and an object whose only border with depth is the floor at its
// foot (shadowed by the Kinect's projector, or with nothing beyond in
// range) rises above that border.
void ClearWalkableIslands(const ObstacleOptions& o, WalkableFlood* flood, cv::Mat* labels,
                          std::vector<int>* region_size) {
  const int gw = labels->cols, gh = labels->rows;
  std::vector<int> agree(region_size->size(), 0), disagree(region_size->size(), 0);
  std::vector<float> hmin(region_size->size(), 1e30f), hmax(region_size->size(), -1e30f);
  std::vector<float> border_min(region_size->size(), 1e30f), border_max(region_size->size(), -1e30f);
  const float max_step = static_cast<float>(o.incline_max_step_m);
  int* lab = labels->ptr<int>(0);
  for (int gv = 0; gv < gh; ++gv) {
    for (int gu = 0; gu < gw; ++gu) {
      const int a = gv * gw + gu, id = lab[a];
      if (id < 0) continue;
      const bool inside[4] = {gu + 1 < gw, gu > 0, gv + 1 < gh, gv > 0};
      const int next[4] = {a + 1, a - 1, a + gw, a - gw};
      hmin[id] = std::min(hmin[id], flood->height[a]);
      hmax[id] = std::max(hmax[id], flood->height[a]);
      for (int k = 0; k < 4; ++k) {
        if (!inside[k]) {  // the region goes on out of the view
          ++disagree[id];
          continue;
        }
        const int b = next[k];
        if (lab[b] == id || !std::isfinite(flood->height[b])) continue;
        if (flood->state[b] == 1 && std::abs(flood->height[b] - flood->height[a]) <= max_step) {
          ++agree[id];
          border_min[id] = std::min(border_min[id], flood->height[b]);
          border_max[id] = std::max(border_max[id], flood->height[b]);
        } else {
          ++disagree[id];
        }
      }
    }
  }
  std::vector<uint8_t> clear(region_size->size(), 0);
  for (size_t i = 0; i < clear.size(); ++i) {
    clear[i] = agree[i] > 0 && disagree[i] <= o.incline_island_disagree_fraction * (agree[i] + disagree[i]) &&
               hmax[i] - hmin[i] <= o.incline_island_max_span_m && hmax[i] <= border_max[i] + max_step &&
               hmin[i] >= border_min[i] - max_step;
    if (clear[i]) (*region_size)[i] = 0;
  }
  for (int i = 0; i < gw * gh; ++i) {
    if (lab[i] < 0 || !clear[lab[i]]) continue;
    lab[i] = -1;
    flood->cleared.data[i] = 255;
  }
}

// The obstacle a region of `size` grid pixels with statistics `region`
// makes; false when the region is too small for its median distance
// (min_region_growth_per_m). Partially sorts the region's point lists.
bool ObstacleOfRegion(Region* region, int size, const ObstacleOptions& o, Obstacle* obstacle) {
  Region& r = *region;
  if (o.min_region_growth_per_m > 0.0) {
    // The minimum size grows with the region's median distance.
    std::vector<std::pair<float, cv::Vec3f>> by_distance = r.all;
    const float median = KthNearest(&by_distance, static_cast<int>(by_distance.size() / 2) + 1).first;
    if (size < o.min_region_pixels * (1.0 + o.min_region_growth_per_m * median)) return false;
  }
  obstacle->min_in_floor = r.min;
  obstacle->max_in_floor = r.max;
  obstacle->pixels = r.pixels * o.stride_px * o.stride_px;  // in depth-grid pixels
  obstacle->in_corridor = static_cast<int>(r.corridor.size()) >= std::min(o.nearest_rank, r.pixels);
  const auto nearest = KthNearest(obstacle->in_corridor ? &r.corridor : &r.all, o.nearest_rank);
  obstacle->distance_m = nearest.first;
  obstacle->nearest_in_floor = Eigen::Vector3d(nearest.second[0], nearest.second[1], nearest.second[2]);
  return true;
}

// Per region grown on the grid (labels: CV_32S region index, -1 = none) of
// at least min_region_pixels pixels: its points' bounding boxes (3D and on
// the grid), distances and floor footprint; empty statistics for smaller
// regions (noise).
std::vector<Region> RegionStatistics(const cv::Mat& labels, const std::vector<int>& region_size,
                                     const cv::Mat& points_in_floor, const ObstacleOptions& o) {
  const int s = o.stride_px;
  std::vector<Region> regions(region_size.size());
  const float corridor_half = static_cast<float>(o.corridor_half_width_m);
  const float corridor_ahead = static_cast<float>(o.corridor_ahead_m);
  for (int gv = 0; gv < labels.rows; ++gv) {
    const int* l = labels.ptr<int>(gv);
    const cv::Vec3f* p = points_in_floor.ptr<cv::Vec3f>(gv * s);
    for (int gu = 0; gu < labels.cols; ++gu) {
      if (l[gu] < 0 || region_size[l[gu]] < o.min_region_pixels) continue;  // noise: no statistics
      Region& r = regions[l[gu]];
      const cv::Vec3f& q = p[gu * s];
      ++r.pixels;
      r.u0 = std::min(r.u0, gu);
      r.u1 = std::max(r.u1, gu);
      r.v0 = std::min(r.v0, gv);
      r.v1 = std::max(r.v1, gv);
      const Eigen::Vector3d e(q[0], q[1], q[2]);
      r.min = r.min.cwiseMin(e);
      r.max = r.max.cwiseMax(e);
      const float distance = std::hypot(q[0], q[2]);
      r.all.emplace_back(distance, q);
      if (std::abs(q[0]) <= corridor_half && q[2] > 0.0f && q[2] <= corridor_ahead) r.corridor.emplace_back(q[2], q);
      r.footprint_points.emplace_back(q[0], q[2]);
    }
  }
  return regions;
}

// The kept regions' pixels on the depth grid (nearest-neighbour upsampling
// of the grid by the stride, cropped to the depth image, ground cleared):
// CV_8U, 255 = obstacle. kept_index: per region, its obstacle or -1.
cv::Mat KeptRegionMask(const cv::Mat& labels, const std::vector<int>& kept_index, const cv::Size& depth_size,
                       const cv::Mat& ground_mask, int s) {
  const int gw = labels.cols, gh = labels.rows;
  cv::Mat kept_grid(gh, gw, CV_8U);
  for (int gv = 0; gv < gh; ++gv) {
    const int* l = labels.ptr<int>(gv);
    uint8_t* k = kept_grid.ptr<uint8_t>(gv);
    for (int gu = 0; gu < gw; ++gu) k[gu] = (l[gu] >= 0 && kept_index[l[gu]] >= 0) ? 255 : 0;
  }
  if (s == 1) return kept_grid;
  cv::Mat up;
  cv::resize(kept_grid, up, cv::Size(gw * s, gh * s), 0, 0, cv::INTER_NEAREST);
  cv::Mat mask = up(cv::Rect(0, 0, depth_size.width, depth_size.height)).clone();
  if (!ground_mask.empty()) mask.setTo(0, ground_mask);
  return mask;
}

// The image contour of each kept region (its largest outer contour on the
// grid, scaled to depth-grid pixels), indexed by obstacle; empty where none.
std::vector<std::vector<cv::Point>> RegionContours(const cv::Mat& labels, const std::vector<Region>& regions,
                                                   const std::vector<int>& kept_index, int obstacles, int s) {
  std::vector<std::vector<cv::Point>> contours(obstacles);
  const int gw = labels.cols, gh = labels.rows;
  for (size_t i = 0; i < regions.size(); ++i) {
    if (kept_index[i] < 0) continue;
    const Region& r = regions[i];
    // Within the region's bounding box (one pixel of margin), offset back to the grid.
    const cv::Rect box = cv::Rect(r.u0 - 1, r.v0 - 1, r.u1 - r.u0 + 3, r.v1 - r.v0 + 3) & cv::Rect(0, 0, gw, gh);
    cv::Mat region_mask = labels(box) == static_cast<int>(i);
    std::vector<std::vector<cv::Point>> found;
    cv::findContours(region_mask, found, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE, box.tl());
    if (found.empty()) continue;
    auto largest = std::max_element(found.begin(), found.end(), [](const auto& a, const auto& b) {
      return cv::contourArea(a) < cv::contourArea(b);
    });
    for (cv::Point& pt : *largest) pt *= s;
    contours[kept_index[i]] = std::move(*largest);
  }
  return contours;
}

}  // namespace

namespace internal {

std::vector<int> GrowRegions(const cv::Mat& candidate, const std::vector<float>& grid_depth, float tolerance_m,
                             float tolerance_per_m, cv::Mat* labels) {
  const int gw = candidate.cols, gh = candidate.rows;
  const float tol0 = tolerance_m, tol1 = tolerance_per_m;
  *labels = cv::Mat(gh, gw, CV_32S, cv::Scalar(-1));
  std::vector<int> region_size;
  CV_Assert(candidate.isContinuous() && labels->isContinuous());
  const uint8_t* cand = candidate.ptr<uint8_t>(0);
  int* lab = labels->ptr<int>(0);
  std::vector<int> open;  // grid indices, the same order as a stack of points
  for (int gv = 0; gv < gh; ++gv) {
    for (int gu = 0; gu < gw; ++gu) {
      const int start = gv * gw + gu;
      if (!cand[start] || lab[start] >= 0) continue;
      const int id = static_cast<int>(region_size.size());
      lab[start] = id;
      open.assign(1, start);
      int size = 0;
      while (!open.empty()) {
        const int a = open.back();
        open.pop_back();
        ++size;
        const int ax = a % gw, ay = a / gw;
        const float za = grid_depth[a];
        // Right, left, down, up.
        const bool inside[4] = {ax + 1 < gw, ax > 0, ay + 1 < gh, ay > 0};
        const int next[4] = {a + 1, a - 1, a + gw, a - gw};
        for (int k = 0; k < 4; ++k) {
          if (!inside[k]) continue;
          const int b = next[k];
          if (!cand[b] || lab[b] >= 0) continue;
          const float zb = grid_depth[b];
          if (std::abs(za - zb) > tol0 + tol1 * std::min(za, zb)) continue;
          lab[b] = id;
          open.push_back(b);
        }
      }
      region_size.push_back(size);
    }
  }
  return region_size;
}

}  // namespace internal

ObstacleResult DetectObstacles(const cv::Mat& depth_m, const cv::Mat& points_in_floor, const cv::Mat& ground_mask,
                               const ObstacleOptions& o) {
  WS_CHECK(points_in_floor.type() == CV_32FC3 && depth_m.type() == CV_32F, "obstacle inputs have wrong types");
  WS_CHECK(ground_mask.empty() || ground_mask.size() == depth_m.size(), "ground mask grid mismatch");
  const int s = o.stride_px;
  const int gw = (depth_m.cols + s - 1) / s, gh = (depth_m.rows + s - 1) / s;
  cv::Mat candidate = CandidateGrid(points_in_floor, ground_mask, gw, gh, o);
  // Region growing (flood fill) on depth closeness, 4-connected, over the
  // depth at the grid pixels (contiguous: the flood fill reads it per neighbour).
  std::vector<float> grid_depth(static_cast<size_t>(gw) * gh);
  for (int gv = 0; gv < gh; ++gv) {
    const float* d = depth_m.ptr<float>(gv * s);
    for (int gu = 0; gu < gw; ++gu) grid_depth[static_cast<size_t>(gv) * gw + gu] = d[gu * s];
  }
  WalkableFlood flood;
  if (o.incline_test) flood = ClearWalkableInclines(points_in_floor, ground_mask, grid_depth, o, &candidate);
  cv::Mat labels;
  std::vector<int> region_size =
      internal::GrowRegions(candidate, grid_depth, static_cast<float>(o.region_tolerance_m),
                            static_cast<float>(o.region_tolerance_per_m), &labels);
  if (o.incline_test) ClearWalkableIslands(o, &flood, &labels, &region_size);
  std::vector<Region> regions = RegionStatistics(labels, region_size, points_in_floor, o);
  // The regions large enough, as obstacles; their footprints on the occupancy grid.
  ObstacleResult result;
  const int rows = static_cast<int>(std::ceil(o.grid_ahead_m / o.cell_size_m));
  const int cols = static_cast<int>(std::ceil(2.0 * o.grid_half_width_m / o.cell_size_m));
  cv::Mat counts = cv::Mat::zeros(rows, cols, CV_32S);
  std::vector<int> kept_index(regions.size(), -1);
  for (size_t i = 0; i < regions.size(); ++i) {
    Region& r = regions[i];
    if (region_size[i] < o.min_region_pixels) continue;
    Obstacle obstacle;
    if (!ObstacleOfRegion(&r, region_size[i], o, &obstacle)) continue;
    if (obstacle.in_corridor &&
        (!result.nearest_in_corridor_m || obstacle.distance_m < *result.nearest_in_corridor_m)) {
      result.nearest_in_corridor_m = obstacle.distance_m;
    }
    // Footprint: every point projected onto the floor (overhangs included).
    for (const cv::Point2f& f : r.footprint_points) {
      const int row = static_cast<int>((o.grid_ahead_m - f.y) / o.cell_size_m);
      const int col = static_cast<int>((f.x + o.grid_half_width_m) / o.cell_size_m);
      if (row >= 0 && row < rows && col >= 0 && col < cols) ++counts.at<int>(row, col);
    }
    std::vector<cv::Point2f> hull;
    cv::convexHull(r.footprint_points, hull);
    kept_index[i] = static_cast<int>(result.obstacles.size());
    result.obstacles.push_back(obstacle);
    result.footprints.push_back(std::move(hull));
  }
  result.nearest_in_view_m = result.nearest_in_corridor_m;  // one frame: everything is in view
  result.occupancy = counts >= o.min_points_per_cell;
  result.stride_px = s;
  result.labels = cv::Mat(gh, gw, CV_32S, cv::Scalar(-1));
  for (int gv = 0; gv < gh; ++gv) {
    const int* l = labels.ptr<int>(gv);
    int* out = result.labels.ptr<int>(gv);
    for (int gu = 0; gu < gw; ++gu) out[gu] = l[gu] >= 0 ? kept_index[l[gu]] : -1;
  }
  result.obstacle_mask = KeptRegionMask(labels, kept_index, depth_m.size(), ground_mask, s);
  result.walkable_incline = flood.cleared;
  if (o.contours) {
    result.contours = RegionContours(labels, regions, kept_index, static_cast<int>(result.obstacles.size()), s);
  }
  return result;
}

bool ObstacleTemporalOptions::Check(std::string* why) const {
  if (!(confirm_history_s > 0.0)) return Fail(why, "obstacle_temporal.confirm_history_s must be > 0");
  if (!(confirm_tolerance_m >= 0.0 && confirm_tolerance_per_m2 >= 0.0 && confirm_tolerance_px > 0.0))
    return Fail(why, "obstacle_temporal tolerances must be >= 0 (tolerance_px > 0)");
  if (!(confirm_min_fraction >= 0.0 && confirm_min_fraction <= 1.0))
    return Fail(why, "obstacle_temporal.confirm_min_fraction must be in [0, 1]");
  if (confirm_min_points < 1) return Fail(why, "obstacle_temporal.confirm_min_points must be >= 1");
  if (!(memory_max_age_s >= 0.0)) return Fail(why, "obstacle_temporal.memory_max_age_s must be >= 0");
  if (memory_stride_px < 1) return Fail(why, "obstacle_temporal.memory_stride_px must be >= 1");
  if (memory_view_margin_px < 0) return Fail(why, "obstacle_temporal.memory_view_margin_px must be >= 0");
  if (!(memory_interpolated_max_age_s >= 0.0))
    return Fail(why, "obstacle_temporal.memory_interpolated_max_age_s must be >= 0");
  if (blind_zone && !(blind_zone_max_age_s >= memory_max_age_s))
    return Fail(why, "obstacle_temporal.blind_zone_max_age_s must be >= memory_max_age_s");
  if (!(blind_zone_behind_m >= 0.0 && blind_zone_radius_m > 0.0))
    return Fail(why, "obstacle_temporal blind zone must satisfy blind_zone_behind_m >= 0, blind_zone_radius_m > 0");
  if (blind_zone_max_points < 0) return Fail(why, "obstacle_temporal.blind_zone_max_points must be >= 0");
  if (!(blind_zone_cluster_m > 0.0)) return Fail(why, "obstacle_temporal.blind_zone_cluster_m must be > 0");
  if (!(blind_zone_min_track_s >= 0.0)) return Fail(why, "obstacle_temporal.blind_zone_min_track_s must be >= 0");
  return true;
}

void ObstacleTracker::Reset() {
  history_.clear();
  memory_.clear();
}

namespace {

// Whether the depth image has a reading in the 3x3 neighbourhood of (u, v).
bool HasDepthNear(const cv::Mat& depth, int u, int v) {
  for (int dv = -1; dv <= 1; ++dv) {
    const int y = v + dv;
    if (y < 0 || y >= depth.rows) continue;
    const float* row = depth.ptr<float>(y);
    for (int du = -1; du <= 1; ++du) {
      const int x = u + du;
      if (x >= 0 && x < depth.cols && row[x] > 0.0f) return true;
    }
  }
  return false;
}

// std::lround for |x| < 2^52 without the libm call: x - trunc(x) is exact.
inline long RoundHalfAway(double x) {
  if (!(std::abs(x) < 4.0e15)) return std::lround(x);
  long r = static_cast<long>(x);
  const double f = x - static_cast<double>(r);
  if (f >= 0.5) ++r;
  else if (f <= -0.5) --r;
  return r;
}

// Whether the depth image (3x3 around (u, v)) holds a value within the
// confirmation tolerance of depth z (disparity for stereo).
bool AgreesNear(const cv::Mat& depth, int u, int v, double z, double disparity_scale, const ObstacleTemporalOptions& o) {
  const double tolerance =
      disparity_scale > 0.0 ? o.confirm_tolerance_px : o.confirm_tolerance_m + o.confirm_tolerance_per_m2 * z * z;
  for (int y = std::max(v - 1, 0); y <= std::min(v + 1, depth.rows - 1); ++y) {
    const float* row = depth.ptr<float>(y);
    for (int x = std::max(u - 1, 0); x <= std::min(u + 1, depth.cols - 1); ++x) {
      if (!(row[x] > 0.0f)) continue;
      const double diff =
          disparity_scale > 0.0 ? std::abs(disparity_scale / row[x] - disparity_scale / z) : std::abs(row[x] - z);
      if (diff <= tolerance) return true;
    }
  }
  return false;
}

bool InCorridor(const Eigen::Vector3d& q, const ObstacleOptions& o) {
  return std::abs(q.x()) <= o.corridor_half_width_m && q.z() > 0.0 && q.z() <= o.corridor_ahead_m;
}

// The camera constants and tolerances of the confirmation (ObstacleTracker's
// options): how a point is projected into an earlier frame and when that
// frame's depth agrees with it.
struct ConfirmationTest {
  const core::PinholeCamera* camera;
  bool distorted;
  double fx, fy, cx, cy;
  bool stereo;       // disparity_scale > 0: compare disparities
  double scale;      // disparity_scale (focal length x baseline)
  double tol_m, tol_m2, tol_px;
  bool persistence;  // also require an obstacle candidate there
};

// How an earlier frame saw point q (its camera frame): 0 = not at all (behind
// the camera, outside the image, no reading in the 3x3 neighbourhood of its
// pixel: valid_near), 1 = seen, no agreeing reading there (or, with
// persistence, no obstacle candidate: candidates_near), 2 = seen with a
// reading within the tolerance.
inline int FrameVerdict(const Eigen::Vector3d& q, const cv::Mat& depth_m, const cv::Mat& valid_near,
                        const cv::Mat& candidates_near, const ConfirmationTest& c) {
  if (!(q.z() > 0.05)) return 0;
  double px_x, px_y;
  if (c.distorted) {
    const Eigen::Vector2d px = c.camera->Project(q);
    px_x = px.x();
    px_y = px.y();
  } else {
    // PinholeCamera::Project without distortion, the same operations.
    px_x = c.fx * (q.x() / q.z()) + c.cx;
    px_y = c.fy * (q.y() / q.z()) + c.cy;
  }
  const int u = static_cast<int>(RoundHalfAway(px_x)), v = static_cast<int>(RoundHalfAway(px_y));
  const int cols = depth_m.cols, rows = depth_m.rows;
  if (u < 0 || v < 0 || u >= cols || v >= rows) return 0;
  // Seen: some reading in the 3x3 neighbourhood (precomputed per earlier
  // frame); agrees: some reading within the tolerance there, and
  // (persistence) an obstacle candidate there.
  if (!valid_near.ptr<uint8_t>(v)[u]) return 0;
  if (c.persistence && !candidates_near.empty() && !candidates_near.ptr<uint8_t>(v)[u]) return 1;
  const int x0 = std::max(u - 1, 0), x1 = std::min(u + 1, cols - 1);
  const int y0 = std::max(v - 1, 0), y1 = std::min(v + 1, rows - 1);
  const double qz = q.z();
  bool within = false;
  if (c.stereo) {
    const double disparity_q = c.scale / qz;
    for (int y = y0; y <= y1 && !within; ++y) {
      const float* drow = depth_m.ptr<float>(y);
      for (int x = x0; x <= x1; ++x) {
        const float d = drow[x];
        if (d > 0.0f && std::abs(c.scale / d - disparity_q) <= c.tol_px) {
          within = true;
          break;
        }
      }
    }
  } else {
    const double tolerance = c.tol_m + c.tol_m2 * qz * qz;
    for (int y = y0; y <= y1 && !within; ++y) {
      const float* drow = depth_m.ptr<float>(y);
      for (int x = x0; x <= x1; ++x) {
        const float d = drow[x];
        if (d > 0.0f && std::abs(d - qz) <= tolerance) {
          within = true;
          break;
        }
      }
    }
  }
  return within ? 2 : 1;
}

// The depth the sensor measured (stereo: the cleanup's interpolated pixels
// cleared); a new buffer, in.depth_m stays as it is.
cv::Mat MeasuredDepth(const ObstacleTemporalInput& in) {
  cv::Mat measured_depth = in.depth_m;
  if (!in.measured.empty()) {
    WS_CHECK(in.measured.type() == CV_8U && in.measured.size() == in.depth_m.size(),
             "obstacle tracker: measured mask is not CV_8U on the depth grid");
    measured_depth = cv::Mat(in.depth_m.size(), CV_32F, cv::Scalar(0));
    in.depth_m.copyTo(measured_depth, in.measured);
  }
  return measured_depth;
}

// Counts floor point (x, z) in its cell of the occupancy grid `counts`
// (CV_32S; row 0 = farthest), if it falls on the grid.
inline void CountCell(double x, double z, const ObstacleOptions& o, cv::Mat* counts) {
  const int rows = counts->rows, cols = counts->cols;
  const int row = static_cast<int>((o.grid_ahead_m - z) / o.cell_size_m);
  const int col = static_cast<int>((x + o.grid_half_width_m) / o.cell_size_m);
  if (row >= 0 && row < rows && col >= 0 && col < cols) ++counts->at<int>(row, col);
}

// The obstacles of `result` (the obstacle stage's) that `keep` keeps, in
// order, with new indices (new_index: per old obstacle, its new one or -1)
// and labels; each one's distance from its points that do not disagree
// (`disagree`, on the label grid), which also fill the occupancy `counts`.
ObstacleResult KeptObstacles(const ObstacleResult& result, const std::vector<char>& keep, const cv::Mat& disagree,
                             const cv::Mat& points_in_floor, const ObstacleOptions& o, std::vector<int>* new_index,
                             cv::Mat* counts) {
  const int n = static_cast<int>(result.obstacles.size());
  const int s = result.stride_px;
  const cv::Mat& labels = result.labels;
  new_index->assign(n, -1);
  ObstacleResult out;
  out.stride_px = s;
  for (int i = 0; i < n; ++i) {
    if (!keep[i]) continue;
    (*new_index)[i] = static_cast<int>(out.obstacles.size());
    out.obstacles.push_back(result.obstacles[i]);
    out.footprints.push_back(result.footprints[i]);
    if (i < static_cast<int>(result.contours.size())) out.contours.push_back(result.contours[i]);
  }
  std::vector<std::vector<std::pair<float, cv::Vec3f>>> corridor(out.obstacles.size()), all(out.obstacles.size());
  out.labels = cv::Mat(labels.size(), CV_32S, cv::Scalar(-1));
  for (int gv = 0; gv < labels.rows; ++gv) {
    const int* l = labels.ptr<int>(gv);
    int* nl = out.labels.ptr<int>(gv);
    const cv::Vec3f* pf = points_in_floor.ptr<cv::Vec3f>(gv * s);
    for (int gu = 0; gu < labels.cols; ++gu) {
      if (l[gu] < 0 || (*new_index)[l[gu]] < 0) continue;
      const int k = (*new_index)[l[gu]];
      nl[gu] = k;
      if (disagree.at<uint8_t>(gv, gu)) continue;
      const cv::Vec3f& q = pf[gu * s];
      CountCell(q[0], q[2], o, counts);
      all[k].emplace_back(std::hypot(q[0], q[2]), q);
      if (InCorridor(Eigen::Vector3d(q[0], q[1], q[2]), o)) corridor[k].emplace_back(q[2], q);
    }
  }
  for (size_t k = 0; k < out.obstacles.size(); ++k) {
    Obstacle& obstacle = out.obstacles[k];
    if (all[k].empty()) continue;  // every point disagreed: keep the stage's own figures
    obstacle.in_corridor = static_cast<int>(corridor[k].size()) >= std::min<int>(o.nearest_rank, all[k].size());
    const auto nearest = KthNearest(obstacle.in_corridor ? &corridor[k] : &all[k], o.nearest_rank);
    obstacle.distance_m = nearest.first;
    obstacle.nearest_in_floor = Eigen::Vector3d(nearest.second[0], nearest.second[1], nearest.second[2]);
  }
  return out;
}

// The obstacle mask (CV_8U, depth grid) with the pixels of obstacles that
// were not kept cleared: the label of depth pixel (u, v) is that of grid
// pixel (min(u / s, cols - 1), min(v / s, rows - 1)).
cv::Mat KeptObstacleMask(const cv::Mat& obstacle_mask, const cv::Mat& labels, const std::vector<int>& new_index, int s) {
  cv::Mat mask = obstacle_mask.clone();
  if (mask.empty() || labels.empty()) return mask;
  std::vector<int> label_col(mask.cols);
  for (int u = 0; u < mask.cols; ++u) label_col[u] = std::min(u / s, labels.cols - 1);
  for (int v = 0; v < mask.rows; ++v) {
    uint8_t* mrow = mask.ptr<uint8_t>(v);
    const int* l = labels.ptr<int>(std::min(v / s, labels.rows - 1));
    for (int u = 0; u < mask.cols; ++u) {
      if (!mrow[u]) continue;
      const int label = l[label_col[u]];
      if (label < 0 || new_index[label] < 0) mrow[u] = 0;
    }
  }
  return mask;
}

}  // namespace

void ObstacleTracker::MoveIntoThisFrame(const ObstacleTemporalInput& in) {
  if (!in.prev_cam_from_cam) {
    Reset();
    return;
  }
  const core::Rigid3d cam_from_prev = in.prev_cam_from_cam->inverse();
  for (HistoryFrame& h : history_) h.cam_from_current = h.cam_from_current * *in.prev_cam_from_cam;
  const Eigen::Matrix3f r = cam_from_prev.linear().cast<float>();
  const Eigen::Vector3f t = cam_from_prev.translation().cast<float>();
  for (MemoryPoint& m : memory_) {
    m.in_cam = r * m.in_cam + t;
    ++m.age;
    ++m.unmeasured_in_view;
  }
}

cv::Mat ObstacleTracker::ConfirmationVerdicts(const ObstacleTemporalInput& in, const cv::Mat& labels, int s) const {
  const RayTable& rays = *in.rays;
  const core::PinholeCamera& camera = rays.camera();
  cv::Mat verdict = cv::Mat::zeros(labels.size(), CV_8U);
  ConfirmationTest test;
  test.camera = &camera;
  test.stereo = in.disparity_scale > 0.0;
  test.scale = in.disparity_scale;
  test.persistence = options_.confirm_persistence;
  test.tol_m = options_.confirm_tolerance_m, test.tol_m2 = options_.confirm_tolerance_per_m2;
  test.tol_px = options_.confirm_tolerance_px;
  test.distorted = camera.HasDistortion();
  test.fx = camera.fx, test.fy = camera.fy, test.cx = camera.cx, test.cy = camera.cy;
  cv::parallel_for_(cv::Range(0, labels.rows), [&](const cv::Range& range) {
    for (int gv = range.start; gv < range.end; ++gv) {
      const int* l = labels.ptr<int>(gv);
      const int v_now = gv * s;
      const float* depth_row = in.depth_m.ptr<float>(v_now);
      const float* ray_x = rays.RayX(v_now);
      const float* ray_y = rays.RayY(v_now);
      uint8_t* out_row = verdict.ptr<uint8_t>(gv);
      for (int gu = 0; gu < labels.cols; ++gu) {
        if (l[gu] < 0) continue;
        const int u_now = gu * s;
        const float z = depth_row[u_now];
        if (!(z > 0.0f)) continue;
        // rays.Point(u, v, z): (x, y, 1) * z in double.
        const double zd = z;
        const Eigen::Vector3d p(static_cast<double>(ray_x[u_now]) * zd, static_cast<double>(ray_y[u_now]) * zd, zd);
        int seen = 0, agreeing = 0;
        for (const HistoryFrame& h : history_) {
          const int frame_verdict =
              FrameVerdict(h.cam_from_current * p, h.depth_m, h.valid_near, h.candidates_near, test);
          if (frame_verdict > 0) ++seen;
          if (frame_verdict == 2) ++agreeing;
        }
        if (seen == 0) continue;
        // The point agrees when at least half of the frames that saw it measured it
        // (one frame with a poor ego-motion estimate or a mismatch of its own does not decide).
        out_row[gu] = 2 * agreeing < seen ? 2 : 1;
      }
    }
  });
  return verdict;
}

void ObstacleTracker::Confirm(const ObstacleTemporalInput& in, const ObstacleResult& result, std::vector<char>* keep,
                              cv::Mat* disagree) const {
  const cv::Mat& labels = result.labels;
  const int n = static_cast<int>(result.obstacles.size());
  if (history_.empty()) {
    // Nothing to confirm against (first frame, no ego-motion): unconfirmed,
    // or nothing until the next frame confirms it.
    if (options_.confirm_drop_without_history) std::fill(keep->begin(), keep->end(), 0);
    return;
  }
  if (labels.empty()) return;
  const cv::Mat verdict = ConfirmationVerdicts(in, labels, result.stride_px);
  std::vector<int> region_points(n, 0), checked(n, 0), agreed(n, 0);
  for (int gv = 0; gv < labels.rows; ++gv) {
    const int* l = labels.ptr<int>(gv);
    const uint8_t* verdict_row = verdict.ptr<uint8_t>(gv);
    uint8_t* disagree_row = disagree->ptr<uint8_t>(gv);
    for (int gu = 0; gu < labels.cols; ++gu) {
      if (l[gu] < 0) continue;
      ++region_points[l[gu]];
      if (verdict_row[gu] == 0) continue;
      ++checked[l[gu]];
      if (verdict_row[gu] == 2) disagree_row[gu] = 1;
      else ++agreed[l[gu]];
    }
  }
  for (int i = 0; i < n; ++i) {
    const int needed = std::min(options_.confirm_min_points, std::max(1, region_points[i] / 2));
    (*keep)[i] = checked[i] >= needed && agreed[i] >= options_.confirm_min_fraction * checked[i];
  }
}

cv::Mat ObstacleTracker::RememberedDepth(const core::PinholeCamera& camera) const {
  cv::Mat remembered(camera.height, camera.width, CV_32F, cv::Scalar(0));
  const int r = std::max(1, options_.memory_stride_px / 2);
  for (const MemoryPoint& m : memory_) {
    // The points MemoryToKeep keeps in view (a point back from the blind zone counts from its return).
    if (m.unmeasured_in_view > memory_max_age_frames_ || m.age > longest_age_frames_ ||
        !(m.in_cam.z() > 0.05f)) {
      continue;
    }
    const Eigen::Vector2d px = camera.Project(m.in_cam.cast<double>());
    if (!(std::abs(px.x()) < 1e6 && std::abs(px.y()) < 1e6)) continue;
    const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
    for (int y = std::max(v - r, 0); y <= std::min(v + r, camera.height - 1); ++y) {
      float* row = remembered.ptr<float>(y);
      for (int x = std::max(u - r, 0); x <= std::min(u + r, camera.width - 1); ++x) {
        if (!(row[x] > 0.0f) || m.in_cam.z() < row[x]) row[x] = m.in_cam.z();
      }
    }
  }
  return remembered;
}

void ObstacleTracker::KeepByMemory(const ObstacleTemporalInput& in, const cv::Mat& measured_depth,
                                   const ObstacleResult& result, std::vector<char>* keep, cv::Mat* disagree) const {
  const cv::Mat& labels = result.labels;
  const int n = static_cast<int>(result.obstacles.size());
  const int s = result.stride_px;
  const cv::Mat remembered = RememberedDepth(in.rays->camera());
  std::vector<int> points(n, 0), measured_points(n, 0), matched(n, 0);
  cv::Mat match = cv::Mat::zeros(labels.size(), CV_8U);
  for (int gv = 0; gv < labels.rows; ++gv) {
    const int* l = labels.ptr<int>(gv);
    for (int gu = 0; gu < labels.cols; ++gu) {
      if (l[gu] < 0 || ((*keep)[l[gu]] && !disagree->at<uint8_t>(gv, gu))) continue;
      ++points[l[gu]];
      const float z = measured_depth.at<float>(gv * s, gu * s);
      if (!(z > 0.0f)) continue;
      ++measured_points[l[gu]];
      if (AgreesNear(remembered, gu * s, gv * s, z, in.disparity_scale, options_)) {
        ++matched[l[gu]];
        match.at<uint8_t>(gv, gu) = 1;
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    if ((*keep)[i]) continue;
    const int needed = std::min(options_.confirm_min_points, std::max(1, points[i] / 2));
    (*keep)[i] = measured_points[i] >= needed && matched[i] >= options_.confirm_min_fraction * measured_points[i];
  }
  // The re-measured points count for the distance (also in regions the
  // confirmation kept: their points the hole-filled history outvoted).
  for (int gv = 0; gv < labels.rows; ++gv) {
    const int* l = labels.ptr<int>(gv);
    uint8_t* d = disagree->ptr<uint8_t>(gv);
    const uint8_t* mr = match.ptr<uint8_t>(gv);
    for (int gu = 0; gu < labels.cols; ++gu) {
      if (l[gu] >= 0 && (*keep)[l[gu]] && mr[gu]) d[gu] = 0;
    }
  }
}

namespace {

// Beyond these normalised image coordinates (|x/z|, |y/z|) a point is out of
// view whatever its pixel: the border pixels' rays widened by `margin_px` + 1
// pixels. Guards the pixel test against a distortion polynomial that folds
// points far outside the field of view back into the image.
Eigen::Vector2d NormalisedViewExtent(const RayTable& rays, int margin_px) {
  const core::PinholeCamera& camera = rays.camera();
  Eigen::Vector2d extent = Eigen::Vector2d::Zero();
  for (int v = 0; v < camera.height; ++v) {
    extent.x() = std::max({extent.x(), std::abs(static_cast<double>(rays.RayX(v)[0])),
                           std::abs(static_cast<double>(rays.RayX(v)[camera.width - 1]))});
  }
  for (int v : {0, camera.height - 1}) {
    for (int u = 0; u < camera.width; ++u) {
      extent.y() = std::max(extent.y(), std::abs(static_cast<double>(rays.RayY(v)[u])));
    }
  }
  extent.x() += (margin_px + 1.0) / camera.fx;
  extent.y() += (margin_px + 1.0) / camera.fy;
  return extent;
}

}  // namespace

std::vector<ObstacleTracker::MemoryPoint> ObstacleTracker::MemoryToKeep(const ObstacleTemporalInput& in,
                                                                       const cv::Mat& measured_depth) const {
  const core::PinholeCamera& camera = in.rays->camera();
  const int margin = options_.memory_view_margin_px;
  const bool blind_zone = options_.blind_zone;
  const Eigen::Vector2d extent = NormalisedViewExtent(*in.rays, margin);
  std::vector<MemoryPoint> kept_memory, out_of_view;
  for (const MemoryPoint& m : memory_) {
    if (m.age > longest_age_frames_) continue;
    const Eigen::Vector3d p = m.in_cam.cast<double>();
    bool in_view = false;
    int u = 0, v = 0;
    if (p.z() > 0.05 && std::abs(p.x() / p.z()) <= extent.x() && std::abs(p.y() / p.z()) <= extent.y()) {
      const Eigen::Vector2d px = camera.Project(p);
      u = static_cast<int>(std::lround(px.x()));
      v = static_cast<int>(std::lround(px.y()));
      in_view = u >= -margin && v >= -margin && u < camera.width + margin && v < camera.height + margin;
    }
    if (!in_view) {
      // The blind zone: kept while near the chair and not behind it, once it
      // was measured at its place in enough frames (a mismatch blob that
      // moves with the camera never is).
      if (!blind_zone || m.hits < blind_zone_min_hits_) continue;
      const Eigen::Vector3d q = in.floor->ToFloor(p);
      if (q.z() < -options_.blind_zone_behind_m || std::hypot(q.x(), q.z()) > options_.blind_zone_radius_m) continue;
      MemoryPoint k = m;
      k.out_of_view = true;
      k.unmeasured_in_view = 0;
      out_of_view.push_back(k);
      continue;
    }
    if (m.unmeasured_in_view > memory_max_age_frames_) continue;
    if (HasDepthNear(measured_depth, u, v)) continue;  // measured now: this frame decides
    // Interpolated now (stereo hole filling): no evidence either way, for a while.
    if (m.unmeasured_in_view > memory_interpolated_max_age_frames_ && HasDepthNear(in.depth_m, u, v)) continue;
    MemoryPoint k = m;
    k.out_of_view = false;
    kept_memory.push_back(k);
  }
  // One remembered obstacle in view per source.
  std::stable_sort(kept_memory.begin(), kept_memory.end(),
                   [](const MemoryPoint& a, const MemoryPoint& b) { return a.source < b.source; });
  // The cap: the nearest blind_zone_max_points out of view (horizontal distance), in memory order.
  const size_t cap = static_cast<size_t>(options_.blind_zone_max_points);
  if (out_of_view.size() > cap) {
    std::vector<std::pair<double, size_t>> by_distance(out_of_view.size());
    for (size_t i = 0; i < out_of_view.size(); ++i) {
      const Eigen::Vector3d q = in.floor->ToFloor(out_of_view[i].in_cam.cast<double>());
      by_distance[i] = {std::hypot(q.x(), q.z()), i};
    }
    std::nth_element(by_distance.begin(), by_distance.begin() + cap, by_distance.end());
    std::vector<char> keep(out_of_view.size(), 0);
    for (size_t i = 0; i < cap; ++i) keep[by_distance[i].second] = 1;
    size_t n = 0;
    for (size_t i = 0; i < out_of_view.size(); ++i) {
      if (keep[i]) out_of_view[n++] = out_of_view[i];
    }
    out_of_view.resize(n);
  }
  kept_memory.insert(kept_memory.end(), out_of_view.begin(), out_of_view.end());
  return kept_memory;
}

namespace {

// A remembered obstacle from floor points (already in the height band and on the map).
struct RememberedBuilder {
  Obstacle obstacle;
  std::vector<std::pair<float, cv::Vec3f>> in_corridor, any;
  std::vector<cv::Point2f> footprint;
  RememberedBuilder() {
    obstacle.min_in_floor = Eigen::Vector3d::Constant(1e30);
    obstacle.max_in_floor = Eigen::Vector3d::Constant(-1e30);
    obstacle.remembered = true;
  }
  void Add(const Eigen::Vector3d& q, const ObstacleOptions& o, cv::Mat* counts) {
    const cv::Vec3f qf(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()));
    obstacle.min_in_floor = obstacle.min_in_floor.cwiseMin(q);
    obstacle.max_in_floor = obstacle.max_in_floor.cwiseMax(q);
    any.emplace_back(std::hypot(qf[0], qf[2]), qf);
    if (InCorridor(q, o)) in_corridor.emplace_back(qf[2], qf);
    footprint.emplace_back(qf[0], qf[2]);
    CountCell(q.x(), q.z(), o, counts);
  }
  // Appends the obstacle (if it has points) to *out.
  void Finish(bool in_view, bool with_contours, ObstacleResult* out) {
    if (any.empty()) return;
    obstacle.in_view = in_view;
    obstacle.pixels = static_cast<int>(any.size());
    obstacle.in_corridor = !in_corridor.empty();
    const auto nearest = KthNearest(obstacle.in_corridor ? &in_corridor : &any, 1);
    obstacle.distance_m = nearest.first;
    obstacle.nearest_in_floor = Eigen::Vector3d(nearest.second[0], nearest.second[1], nearest.second[2]);
    std::vector<cv::Point2f> hull;
    cv::convexHull(footprint, hull);
    out->obstacles.push_back(obstacle);
    out->footprints.push_back(std::move(hull));
    if (!out->contours.empty() || with_contours) out->contours.emplace_back();
  }
};

// The 8-connected blobs of the points' cells (cell_m, floor x and z):
// per point its blob, numbered in the order of the points. O(n) expected.
std::vector<int> CellBlobs(const std::vector<Eigen::Vector3d>& points, double cell_m) {
  std::unordered_map<int64_t, int> cell_index;  // packed cell -> index into cells
  std::vector<std::pair<int64_t, int64_t>> cells;
  std::vector<int> point_cell(points.size());
  auto pack = [](int64_t ix, int64_t iz) {
    return static_cast<int64_t>((static_cast<uint64_t>(ix) << 32) ^ (static_cast<uint64_t>(iz) & 0xffffffffu));
  };
  for (size_t i = 0; i < points.size(); ++i) {
    const int64_t ix = static_cast<int64_t>(std::floor(points[i].x() / cell_m));
    const int64_t iz = static_cast<int64_t>(std::floor(points[i].z() / cell_m));
    auto [it, added] = cell_index.emplace(pack(ix, iz), static_cast<int>(cells.size()));
    if (added) cells.emplace_back(ix, iz);
    point_cell[i] = it->second;
  }
  std::vector<int> cell_blob(cells.size(), -1);
  int blobs = 0;
  std::vector<int> open;
  for (size_t c = 0; c < cells.size(); ++c) {
    if (cell_blob[c] >= 0) continue;
    cell_blob[c] = blobs;
    open.assign(1, static_cast<int>(c));
    while (!open.empty()) {
      const int a = open.back();
      open.pop_back();
      for (int64_t dx = -1; dx <= 1; ++dx) {
        for (int64_t dz = -1; dz <= 1; ++dz) {
          auto it = cell_index.find(pack(cells[a].first + dx, cells[a].second + dz));
          if (it == cell_index.end() || cell_blob[it->second] >= 0) continue;
          cell_blob[it->second] = blobs;
          open.push_back(it->second);
        }
      }
    }
    ++blobs;
  }
  std::vector<int> blob(points.size());
  for (size_t i = 0; i < points.size(); ++i) blob[i] = cell_blob[point_cell[i]];
  return blob;
}

}  // namespace

void ObstacleTracker::AddRememberedObstacles(const std::vector<MemoryPoint>& kept_memory, const FloorFrame& floor,
                                             const ObstacleOptions& o, bool with_contours, ObstacleResult* out,
                                             cv::Mat* counts) const {
  auto on_map = [&](const Eigen::Vector3d& q) {
    return q.y() >= o.min_height_m && q.y() <= o.max_height_m && q.z() > 0.0 && q.z() <= o.grid_ahead_m &&
           std::abs(q.x()) <= o.grid_half_width_m;
  };
  std::vector<Eigen::Vector3d> in_floor(kept_memory.size());
  for (size_t i = 0; i < kept_memory.size(); ++i) in_floor[i] = floor.ToFloor(kept_memory[i].in_cam.cast<double>());
  // In view: one obstacle per source (kept_memory has them first, by source).
  size_t a = 0;
  while (a < kept_memory.size() && !kept_memory[a].out_of_view) {
    RememberedBuilder builder;
    size_t b = a;
    for (; b < kept_memory.size() && !kept_memory[b].out_of_view && kept_memory[b].source == kept_memory[a].source;
         ++b) {
      if (on_map(in_floor[b])) builder.Add(in_floor[b], o, counts);
    }
    builder.Finish(/*in_view=*/true, with_contours, out);
    a = b;
  }
  // Out of view: one obstacle per blob; behind the camera, the nearest in the corridor's width.
  std::vector<Eigen::Vector3d> ahead;
  for (size_t i = a; i < kept_memory.size(); ++i) {
    if (on_map(in_floor[i])) ahead.push_back(in_floor[i]);
  }
  for (const Eigen::Vector3d& q : in_floor) {
    if (q.z() < 0.0 && std::abs(q.x()) <= o.corridor_half_width_m && q.y() >= o.min_height_m &&
        q.y() <= o.max_height_m && (!out->nearest_behind_m || -q.z() < *out->nearest_behind_m)) {
      out->nearest_behind_m = -q.z();
    }
  }
  if (ahead.empty()) return;
  const std::vector<int> blob = CellBlobs(ahead, options_.blind_zone_cluster_m);
  const int blobs = *std::max_element(blob.begin(), blob.end()) + 1;
  std::vector<RememberedBuilder> builders(blobs);
  for (size_t i = 0; i < ahead.size(); ++i) builders[blob[i]].Add(ahead[i], o, counts);
  for (RememberedBuilder& builder : builders) builder.Finish(/*in_view=*/false, with_contours, out);
}

std::vector<Eigen::Vector3d> ObstacleTracker::RememberedPointsInFloor(const FloorFrame& floor,
                                                                      bool out_of_view_only) const {
  std::vector<Eigen::Vector3d> points;
  for (const MemoryPoint& m : memory_) {
    if (!out_of_view_only || m.out_of_view) points.push_back(floor.ToFloor(m.in_cam.cast<double>()));
  }
  return points;
}

cv::Mat ObstacleTracker::RememberedHits(const ObstacleTemporalInput& in, const cv::Mat& measured_depth) const {
  const core::PinholeCamera& camera = in.rays->camera();
  const int cell = options_.memory_stride_px;
  cv::Mat hits((camera.height + cell - 1) / cell, (camera.width + cell - 1) / cell, CV_32S, cv::Scalar(0));
  for (const MemoryPoint& m : memory_) {
    if (!(m.in_cam.z() > 0.05f)) continue;
    const Eigen::Vector2d px = camera.Project(m.in_cam.cast<double>());
    if (!(std::abs(px.x()) < 1e6 && std::abs(px.y()) < 1e6)) continue;
    const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
    if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) continue;
    if (!AgreesNear(measured_depth, u, v, m.in_cam.z(), in.disparity_scale, options_)) continue;
    int& h = hits.at<int>(v / cell, u / cell);
    h = std::max(h, m.hits);
  }
  return hits;
}

void ObstacleTracker::Remember(const ObstacleTemporalInput& in, const cv::Mat& measured_depth, const cv::Mat& hits,
                               const ObstacleResult& out, const cv::Mat& disagree) {
  const int s = out.stride_px;
  const int step = std::max(1, options_.memory_stride_px / s);
  const int hits_cell = options_.memory_stride_px;
  std::vector<int64_t> source_of(out.obstacles.size(), 0);
  for (size_t k = 0; k < out.obstacles.size(); ++k) source_of[k] = next_source_++;
  for (int gv = 0; gv < out.labels.rows; gv += step) {
    const int* l = out.labels.ptr<int>(gv);
    for (int gu = 0; gu < out.labels.cols; gu += step) {
      if (l[gu] < 0 || disagree.at<uint8_t>(gv, gu)) continue;
      // Only measured points: an interpolated depth would never be measured away.
      if (!(measured_depth.at<float>(gv * s, gu * s) > 0.0f)) continue;
      const float z = in.depth_m.at<float>(gv * s, gu * s);
      if (!(z > 0.0f)) continue;
      MemoryPoint m;
      m.in_cam = in.rays->Point(gu * s, gv * s, z).cast<float>();
      m.source = source_of[l[gu]];
      // The re-measured lineage: the most hits in the 3x3 cells around this pixel.
      const int cu = gu * s / hits_cell, cv_ = gv * s / hits_cell;
      int before = 0;
      for (int y = std::max(cv_ - 1, 0); y <= std::min(cv_ + 1, hits.rows - 1); ++y) {
        for (int x = std::max(cu - 1, 0); x <= std::min(cu + 1, hits.cols - 1); ++x) {
          before = std::max(before, hits.at<int>(y, x));
        }
      }
      m.hits = 1 + before;
      memory_.push_back(m);
    }
  }
}

void ObstacleTracker::PushHistory(const ObstacleTemporalInput& in, const cv::Mat& candidates_now) {
  HistoryFrame frame;
  if (static_cast<int>(history_.size()) >= confirm_history_frames_) {
    // Reuse the buffer of the frame that drops out (private to the history).
    frame.depth_m = history_.back().depth_m;
    history_.pop_back();
  }
  in.depth_m.copyTo(frame.depth_m);
  // Whether each pixel's 3x3 neighbourhood has a reading / a candidate
  // (dilation: pixels outside the image take no part).
  cv::dilate(frame.depth_m > 0.0f, frame.valid_near, cv::Mat());
  if (options_.confirm_persistence && !candidates_now.empty()) cv::dilate(candidates_now, frame.candidates_near, cv::Mat());
  history_.insert(history_.begin(), std::move(frame));
  if (static_cast<int>(history_.size()) > confirm_history_frames_) {
    history_.resize(confirm_history_frames_);
  }
}

void ObstacleTracker::Process(const ObstacleTemporalInput& in, const ObstacleOptions& o, ObstacleResult* result) {
  WS_CHECK(in.rays && in.floor && result, "obstacle tracker input incomplete");
  WS_CHECK(in.depth_m.type() == CV_32F && in.points_in_floor.type() == CV_32FC3, "obstacle tracker inputs have wrong types");
  confirm_history_frames_ = std::max(1, core::FramesIn(options_.confirm_history_s, in.frame_rate_hz));
  memory_max_age_frames_ = core::FramesIn(options_.memory_max_age_s, in.frame_rate_hz);
  memory_interpolated_max_age_frames_ = core::FramesIn(options_.memory_interpolated_max_age_s, in.frame_rate_hz);
  blind_zone_min_hits_ = std::max(1, core::FramesIn(options_.blind_zone_min_track_s, in.frame_rate_hz));
  longest_age_frames_ = options_.blind_zone ? core::FramesIn(options_.blind_zone_max_age_s, in.frame_rate_hz)
                                            : memory_max_age_frames_;
  MoveIntoThisFrame(in);
  const cv::Mat measured_depth = MeasuredDepth(in);
  // Before the memory is filtered: which remembered points this frame re-measures where they should be.
  const cv::Mat hits = options_.memory && options_.blind_zone ? RememberedHits(in, measured_depth) : cv::Mat();
  const cv::Mat& labels = result->labels;
  const int n = static_cast<int>(result->obstacles.size());
  // Confirmation against the earlier depth images, then the hysteresis: a
  // dropped region whose measured points re-measure remembered (earlier
  // confirmed) obstacle points stays. disagree: per label-grid pixel, 1 where
  // the point takes no part in its obstacle's distance.
  cv::Mat disagree = cv::Mat::zeros(labels.size(), CV_8U);
  std::vector<char> keep(n, 1);
  if (options_.confirm) Confirm(in, *result, &keep, &disagree);
  if (options_.confirm && options_.confirm_by_memory && !history_.empty() && !memory_.empty() && !labels.empty()) {
    KeepByMemory(in, measured_depth, *result, &keep, &disagree);
  }
  // The kept regions (new indices, distances without disagreeing points),
  // then the remembered obstacles where the sensor has no depth now.
  std::vector<int> new_index;
  const int rows = static_cast<int>(std::ceil(o.grid_ahead_m / o.cell_size_m));
  const int cols = static_cast<int>(std::ceil(2.0 * o.grid_half_width_m / o.cell_size_m));
  cv::Mat counts = cv::Mat::zeros(rows, cols, CV_32S);
  ObstacleResult out = KeptObstacles(*result, keep, disagree, in.points_in_floor, o, &new_index, &counts);
  std::vector<MemoryPoint> kept_memory;
  if (options_.memory) {
    kept_memory = MemoryToKeep(in, measured_depth);
    AddRememberedObstacles(kept_memory, *in.floor, o, !result->contours.empty(), &out, &counts);
  }
  for (const Obstacle& obstacle : out.obstacles) {
    if (!obstacle.in_corridor) continue;
    if (!out.nearest_in_corridor_m || obstacle.distance_m < *out.nearest_in_corridor_m) {
      out.nearest_in_corridor_m = obstacle.distance_m;
      out.nearest_remembered = obstacle.remembered;
    }
    if (obstacle.in_view && (!out.nearest_in_view_m || obstacle.distance_m < *out.nearest_in_view_m)) {
      out.nearest_in_view_m = obstacle.distance_m;
    }
  }
  out.occupancy = counts >= o.min_points_per_cell;
  out.obstacle_mask = KeptObstacleMask(result->obstacle_mask, labels, new_index, result->stride_px);
  // Remember this frame: its kept obstacles' measured points, its depth.
  memory_ = std::move(kept_memory);
  if (options_.memory) {
    Remember(in, measured_depth, hits.empty() ? cv::Mat(1, 1, CV_32S, cv::Scalar(0)) : hits, out, disagree);
  }
  if (options_.confirm) PushHistory(in, result->obstacle_mask);
  *result = std::move(out);
}

cv::Matx33d TopDownHomography(const FloorFrame& floor, const core::PinholeCamera& image_camera,
                              const core::Rigid3d& image_cam_from_depth_cam, const TopDownOptions& o) {
  const double xs[4] = {-o.homography_half_width_m, o.homography_half_width_m, o.homography_half_width_m,
                        -o.homography_half_width_m};
  const double zs[4] = {o.homography_near_m, o.homography_near_m, o.homography_far_m, o.homography_far_m};
  std::vector<cv::Point2f> image_points, map_points;
  for (int i = 0; i < 4; ++i) {
    // Steps 1-3: floor point -> camera frame -> image pixel.
    const Eigen::Vector3d in_cam = image_cam_from_depth_cam * floor.ToCam(Eigen::Vector3d(xs[i], 0.0, zs[i]));
    if (!(in_cam.z() > 1e-6)) return cv::Matx33d::zeros();
    const Eigen::Vector2d pixel = image_camera.Project(in_cam);
    image_points.emplace_back(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()));
    map_points.emplace_back(static_cast<float>((xs[i] + o.half_width_m) / o.cell_size_m - 0.5),
                            static_cast<float>((o.ahead_m - zs[i]) / o.cell_size_m - 0.5));
  }
  // Step 4: the 3x3 homography from the four correspondences.
  const cv::Mat h = cv::getPerspectiveTransform(image_points, map_points);
  return cv::Matx33d(h);
}

cv::Mat RenderTopDown(const cv::Mat& image, const core::PinholeCamera& image_camera,
                      const core::Rigid3d& image_cam_from_depth_cam, const FloorFrame& floor,
                      const cv::Mat& occupancy, const TopDownOptions& o) {
  const int rows = static_cast<int>(std::ceil(o.ahead_m / o.cell_size_m));
  const int cols = static_cast<int>(std::ceil(2.0 * o.half_width_m / o.cell_size_m));
  cv::Mat map = cv::Mat::zeros(rows, cols, CV_8UC3);
  if (!image.empty()) {
    cv::Mat bgr = image;
    if (image.type() == CV_8U) cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
    WS_CHECK(bgr.type() == CV_8UC3, "top-down image must be CV_8U or CV_8UC3");
    const cv::Matx33d h = TopDownHomography(floor, image_camera, image_cam_from_depth_cam, o);
    if (h != cv::Matx33d::zeros()) {
      // Step 5: the perspective warp.
      cv::warpPerspective(bgr, map, h, map.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
      // Map cells behind the image plane have no image: black them out (z_cam is affine in x, z).
      const Eigen::Vector3d o0 = image_cam_from_depth_cam * floor.ToCam(Eigen::Vector3d(0, 0, 0));
      const Eigen::Vector3d ox = image_cam_from_depth_cam * floor.ToCam(Eigen::Vector3d(1, 0, 0)) - o0;
      const Eigen::Vector3d oz = image_cam_from_depth_cam * floor.ToCam(Eigen::Vector3d(0, 0, 1)) - o0;
      for (int r = 0; r < rows; ++r) {
        const double z = o.ahead_m - (r + 0.5) * o.cell_size_m;
        cv::Vec3b* row = map.ptr<cv::Vec3b>(r);
        for (int c = 0; c < cols; ++c) {
          const double x = (c + 0.5) * o.cell_size_m - o.half_width_m;
          if (o0.z() + x * ox.z() + z * oz.z() <= 0.05) row[c] = cv::Vec3b(0, 0, 0);
        }
      }
    }
  }
  if (o.draw_occupancy && !occupancy.empty()) {
    cv::Mat occ = occupancy;
    if (occ.size() != map.size()) cv::resize(occupancy, occ, map.size(), 0, 0, cv::INTER_NEAREST);
    map.setTo(cv::Scalar(0, 0, 255), occ);
  }
  if (o.draw_corridor) {
    const int left = static_cast<int>((o.half_width_m - o.corridor_half_width_m) / o.cell_size_m);
    const int right = static_cast<int>((o.half_width_m + o.corridor_half_width_m) / o.cell_size_m);
    cv::line(map, {left, 0}, {left, rows - 1}, cv::Scalar(0, 255, 255), 1);
    cv::line(map, {right, 0}, {right, rows - 1}, cv::Scalar(0, 255, 255), 1);
  }
  return map;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, ObstacleOptions* o, core::OptionRegistry* r) {
  r->AddDouble(prefix + "cell_size_m", &o->cell_size_m, 0.0, 1.0, "m",
               "Cell size (m) of the occupancy grid in the floor frame (at most 20000 cells along an axis)");
  r->AddDouble(prefix + "grid_ahead_m", &o->grid_ahead_m, 0.0, 20.0, "m",
               "Extent (m) of the occupancy grid ahead of the camera; obstacle points farther ahead are ignored");
  r->AddDouble(prefix + "grid_half_width_m", &o->grid_half_width_m, 0.0, 10.0, "m",
               "Half width (m) of the occupancy grid to each side; obstacle points farther to the side are ignored");
  r->AddDouble(
      prefix + "min_height_m", &o->min_height_m, 0.0, 3.0, "m",
      "Non-ground points higher than this (m) above the floor are obstacle points (the scoring contract: 0.02)");
  r->AddDouble(prefix + "max_height_m", &o->max_height_m, 0.0, 3.0, "m",
               "Points higher than this (m) above the floor are not obstacle points (the scoring contract: 1.5)");
  r->AddDouble(prefix + "corridor_half_width_m", &o->corridor_half_width_m, 0.0, 5.0, "m",
               "Half width (m) of the drive corridor ahead in which the nearest obstacle is reported (the scoring "
               "contract: 0.40)");
  r->AddDouble(
      prefix + "corridor_ahead_m", &o->corridor_ahead_m, 0.0, 20.0, "m",
      "Length (m) of the drive corridor ahead in which the nearest obstacle is reported (the scoring contract: 5)");
  r->AddInt(prefix + "stride_px", &o->stride_px, 1, 64, "px",
            "Region growing runs on every n-th depth pixel in u and v (cost ~ pixels / n^2)");
  r->AddDouble(prefix + "region_tolerance_m", &o->region_tolerance_m, 0.0, 1.0, "m",
               "Region growing: neighbours join when their depths differ by less than this (m) + "
               "region_tolerance_per_m x depth (seed 4.3.3)");
  r->AddDouble(prefix + "region_tolerance_per_m", &o->region_tolerance_per_m, 0.0, 1.0, "",
               "Region growing: depth-proportional part of the joining tolerance (m per m of depth), like the Kinect's "
               "quantisation step");
  r->AddInt(prefix + "min_region_pixels", &o->min_region_pixels, 1, 100000, "px",
            "Regions of fewer region-growing grid pixels than this are noise (\"contours with small area are "
            "removed\", seed 4.3.3)");
  r->AddDouble(prefix + "min_region_growth_per_m", &o->min_region_growth_per_m, 0.0, 10.0, "1/m",
               "Noise size grows with range to min_region_pixels x (1 + this x median distance in m), for stereo "
               "mismatch blobs; 0 = fixed");
  r->AddInt(
      prefix + "nearest_rank", &o->nearest_rank, 1, 1000, "",
      "An obstacle's distance is that of its k-th nearest point (robust to k-1 stray pixels); along z in the corridor");
  r->AddInt(prefix + "min_points_per_cell", &o->min_points_per_cell, 1, 10000, "",
            "An occupancy grid cell is occupied when at least this many obstacle points fall into it");
  r->AddBool(prefix + "contours", &o->contours,
             "Compute each obstacle's image contour (cv::findContours on its region) for the detections and overlays");
  r->AddBool(prefix + "incline_test", &o->incline_test,
             "Walkable inclines (a ramp, and the landing it leads to) are no obstacle: a flood from the floor into "
             "candidates whose local plane fit is tilted at most incline_max_slope_deg");
  r->AddDouble(prefix + "incline_max_slope_deg", &o->incline_max_slope_deg, 0.0, 89.9, "deg",
               "Incline test: steepest walkable local plane (deg from level)");
  r->AddDouble(prefix + "incline_slope_sigmas", &o->incline_slope_sigmas, 0.0, 100.0, "",
               "Incline test: a local plane is walkable when its slope less this many standard errors of the fit's "
               "slope is at most incline_max_slope_deg (far, noisy floor readings)");
  r->AddDouble(prefix + "incline_max_noisy_slope_deg", &o->incline_max_noisy_slope_deg, 0.0, 89.9, "deg",
               "Incline test: steepest local plane (deg) the noise allowance (incline_slope_sigmas) may accept; a face "
               "seen edge-on fits a steep plane with a large standard error");
  r->AddInt(prefix + "incline_window_px", &o->incline_window_px, 3, 63, "px",
            "Incline test: side of the plane-fit window in region-growing grid pixels (odd)");
  r->AddDouble(prefix + "incline_max_residual_m", &o->incline_max_residual_m, 0.0, 1.0, "m",
               "Incline test: RMS residual of the local plane fit allowed at zero depth (m)");
  r->AddDouble(prefix + "incline_residual_per_m2", &o->incline_residual_per_m2, 0.0, 1.0, "1/m",
               "Incline test: residual allowance growing with depth^2, like the depth noise (m per m^2)");
  r->AddDouble(prefix + "incline_max_step_m", &o->incline_max_step_m, 0.0, 1.0, "m",
               "Incline test: the flood crosses no height step larger than this (m) between neighbouring grid pixels");
  r->AddDouble(prefix + "incline_island_disagree_fraction", &o->incline_island_disagree_fraction, 0.0, 1.0, "",
               "Incline test: a region bordered by walkable floor at its own height (within incline_max_step_m) "
               "except for at most this fraction of its border is floor; 0 = every border pixel must agree");
  r->AddDouble(prefix + "incline_island_max_span_m", &o->incline_island_max_span_m, 0.0, 3.0, "m",
               "Incline test: an island of candidates in the walkable floor is floor only when its heights span at most "
               "this (m)");
}

void RegisterOptions(const std::string& prefix, ObstacleTemporalOptions* o, core::OptionRegistry* r) {
  r->AddBool(
      prefix + "confirm", &o->confirm,
      "Report an obstacle region only when the earlier depth images, moved by the ego-motion, confirm its points");
  r->AddBool(prefix + "confirm_drop_without_history", &o->confirm_drop_without_history,
             "With no history to confirm against (first frame, ego-motion lost) drop the regions instead of reporting "
             "them unconfirmed");
  r->AddDouble(prefix + "confirm_history_s", &o->confirm_history_s, 0.01, 10.0, "s",
               "Earlier depth images kept to confirm obstacles against: those of the last this-many seconds");
  r->AddDouble(prefix + "confirm_tolerance_m", &o->confirm_tolerance_m, 0.0, 1.0, "m",
               "A point agrees with an earlier frame that measured it within this (m) + confirm_tolerance_per_m2 x "
               "depth^2 (3x3 pixels)");
  r->AddDouble(prefix + "confirm_tolerance_per_m2", &o->confirm_tolerance_per_m2, 0.0, 1.0, "1/m",
               "Depth-squared part of the agreement tolerance, ~Kinect quantisation at 1/8 px (Khoshelham & Oude "
               "Elberink 2012)");
  r->AddDouble(prefix + "confirm_tolerance_px", &o->confirm_tolerance_px, 0.0, 16.0, "px",
               "Stereo: a point agrees in disparity instead, when predicted and measured disparities differ by at most "
               "this (px)");
  r->AddDouble(
      prefix + "confirm_min_fraction", &o->confirm_min_fraction, 0.0, 1.0, "",
      "A region is kept when at least this fraction of its checked points agree (also the memory hysteresis's share)");
  r->AddInt(prefix + "confirm_min_points", &o->confirm_min_points, 1, 10000, "",
            "Checked points a region needs (capped at half its points) to be confirmed; with fewer it is dropped "
            "unless memory keeps it");
  r->AddBool(prefix + "confirm_persistence", &o->confirm_persistence,
             "A point agrees with an earlier frame only where that frame also had an obstacle candidate (drops "
             "flickering floor noise)");
  r->AddBool(prefix + "memory", &o->memory,
             "Keep earlier obstacle points where the sensor returns no depth now (invalid bands, too close) while they "
             "are in view");
  r->AddDouble(prefix + "memory_max_age_s", &o->memory_max_age_s, 0.0, 60.0, "s",
               "Remembered obstacle points are forgotten when not measured again for this long (s)");
  r->AddInt(prefix + "memory_stride_px", &o->memory_stride_px, 1, 64, "px",
            "The obstacle memory keeps every n-th obstacle pixel in u and v (px)");
  r->AddInt(
      prefix + "memory_view_margin_px", &o->memory_view_margin_px, 0, 64, "px",
      "A remembered point up to this far (px) outside the image still counts as in view (rounding at the border)");
  r->AddDouble(prefix + "memory_interpolated_max_age_s", &o->memory_interpolated_max_age_s, 0.0, 60.0, "s",
               "Stereo: over a pixel whose depth the cleanup only interpolated, a remembered point stays at most this "
               "long (s)");
  r->AddBool(prefix + "confirm_by_memory", &o->confirm_by_memory,
             "Hysteresis: keep a region the confirmation drops when its measured points re-measure remembered obstacle "
             "points");
  r->AddBool(prefix + "blind_zone", &o->blind_zone,
             "Keep remembered obstacle points that leave the view (below the image, beside or behind the chair), moved "
             "by the ego-motion, and report them (in_view false)");
  r->AddDouble(prefix + "blind_zone_max_age_s", &o->blind_zone_max_age_s, 0.0, 600.0, "s",
               "A remembered point is forgotten this long (s) after it was last measured, in view or not; >= "
               "memory_max_age_s");
  r->AddDouble(prefix + "blind_zone_min_track_s", &o->blind_zone_min_track_s, 0.0, 10.0, "s",
               "A point enters the blind zone only once measured at its predicted place in frames spanning this long "
               "(s; drops stereo mismatch blobs that move with the camera)");
  r->AddDouble(prefix + "blind_zone_behind_m", &o->blind_zone_behind_m, 0.0, 20.0, "m",
               "Out-of-view points more than this (m) behind the camera's floor point are forgotten");
  r->AddDouble(prefix + "blind_zone_radius_m", &o->blind_zone_radius_m, 0.0, 20.0, "m",
               "Out-of-view points farther than this (m, horizontal) from the camera's floor point are forgotten");
  r->AddInt(prefix + "blind_zone_max_points", &o->blind_zone_max_points, 0, 10000000, "",
            "At most this many remembered points out of view (the farthest go first); bounds memory and time");
  r->AddDouble(prefix + "blind_zone_cluster_m", &o->blind_zone_cluster_m, 0.01, 1.0, "m",
               "Out-of-view points are reported as one obstacle per 8-connected blob of floor cells of this size (m)");
}

void RegisterOptions(const std::string& prefix, TopDownOptions* o, core::OptionRegistry* r) {
  r->AddDouble(prefix + "cell_size_m", &o->cell_size_m, 0.0, 1.0, "m",
               "Cell size (m) of the top-down map, one map pixel per cell (at most 8192 pixels along an axis)");
  r->AddDouble(prefix + "ahead_m", &o->ahead_m, 0.0, 20.0, "m",
               "Extent (m) of the top-down map ahead of the camera; with cell_size_m it sets the map's rows");
  r->AddDouble(prefix + "half_width_m", &o->half_width_m, 0.0, 10.0, "m",
               "Half width (m) of the top-down map to each side of the camera");
  r->AddDouble(
      prefix + "homography_half_width_m", &o->homography_half_width_m, 0.0, 10.0, "m",
      "The four floor points of the inverse-perspective homography lie at x = +-this (m) (seed 4.3.3 steps 1-4)");
  r->AddDouble(prefix + "homography_near_m", &o->homography_near_m, 0.0, 20.0, "m",
               "Distance ahead (m) of the homography's two near floor points (seed 4.3.3)");
  r->AddDouble(prefix + "homography_far_m", &o->homography_far_m, 0.0, 20.0, "m",
               "Distance ahead (m) of the homography's two far floor points; beyond homography_near_m (seed 4.3.3)");
  r->AddBool(prefix + "draw_occupancy", &o->draw_occupancy,
             "Draw the occupied cells of the obstacles' occupancy grid in red on the top-down map");
  r->AddBool(prefix + "draw_corridor", &o->draw_corridor,
             "Draw the outline of the drive corridor in yellow on the top-down map");
  r->AddDouble(prefix + "corridor_half_width_m", &o->corridor_half_width_m, 0.0, 5.0, "m",
               "Half width (m) of the corridor outline drawn on the top-down map (drawing only; not "
               "obstacles.corridor_half_width_m)");
}

}  // namespace wheelsight::detect
