#include "detect/drop_off_detector.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <optional>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "core/options.h"
#include "core/statistics.h"

namespace wheelsight::detect {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using core::Fail;
using core::Median;

// Shared per-frame lookups.
struct Frame {
  const DropOffInput& in;
  cv::Size size;
  Eigen::Vector3d up;
  double height_m;

  const cv::Vec3f& P(int v, int u) const { return in.points_in_floor.at<cv::Vec3f>(v, u); }
  bool Valid(int v, int u) const { return !std::isnan(P(v, u)[1]); }
  double UpDotRay(int v, int u) const {
    return up.x() * in.rays->RayX(v)[u] + up.y() * in.rays->RayY(v)[u] + up.z();
  }
  double Sigma(int v, int u) const {
    return HeightSigma(in.depth_noise_per_m, in.depth_m.at<float>(v, u), UpDotRay(v, u));
  }
  // Where the ray of (u, v) would meet the floor plane, camera / floor frame; nullopt when it points up.
  std::optional<Eigen::Vector3d> FloorHitCam(int v, int u) const {
    const double d = UpDotRay(v, u);
    if (d >= -1e-6) return std::nullopt;
    return in.rays->Point(u, v, -height_m / d);
  }
  std::optional<Eigen::Vector3d> FloorHit(int v, int u) const {
    const std::optional<Eigen::Vector3d> c = FloorHitCam(v, u);
    if (!c) return std::nullopt;
    return in.floor->ToFloor(*c);
  }
  // Mean colour of a short horizontal run of the colour image around the
  // projection of a depth-camera point; nullopt outside the image.
  std::optional<Eigen::Vector3d> ColourAt(const Eigen::Vector3d& point_in_depth_cam, int half_width) const {
    const Eigen::Vector3d p = in.color_from_depth * point_in_depth_cam;
    if (p.z() <= 1e-6) return std::nullopt;
    const Eigen::Vector2d px = in.color_camera.Project(p);
    const int cu = static_cast<int>(std::lround(px.x())), cv_ = static_cast<int>(std::lround(px.y()));
    if (cv_ < 0 || cv_ >= in.color_bgr.rows || cu - half_width < 0 || cu + half_width >= in.color_bgr.cols) return std::nullopt;
    const cv::Vec3b* row = in.color_bgr.ptr<cv::Vec3b>(cv_);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int x = cu - half_width; x <= cu + half_width; ++x) sum += Eigen::Vector3d(row[x][0], row[x][1], row[x][2]);
    return sum / (2.0 * half_width + 1.0);
  }
};

DropOff MakeDropOff(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double height, const std::string& source,
                    double score) {
  DropOff d;
  d.segment.a_in_floor = Eigen::Vector3d(a.x(), 0.0, a.y());
  d.segment.b_in_floor = Eigen::Vector3d(b.x(), 0.0, b.y());
  d.distance_m = HorizontalDistanceToSegment(d.segment);
  if (std::isfinite(height)) d.drop_height_m = height;
  d.score = score;
  d.source = source;
  return d;
}

// ---- frontier ----------------------------------------------------------------

struct Lip {
  FloorPoint2 p;
  double drop = kNaN;  // NaN: no return beyond
  cv::Point px;
  // Placed at the bottom row's floor point (the column's first reading lies
  // below the floor): a bound, the edge lies at or before it.
  bool truncated = false;
  // Horizontal length (m) of the floor run that ends at the lip (0 when
  // truncated).
  double run_m = 0.0;
};

// Would the floor plane, had it continued, be seen at row v of column u
// (its ray meets the plane within the sensor's floor range)?
bool FloorVisibleAt(const Frame& f, const FrontierOptions& o, int v, int u) {
  const std::optional<Eigen::Vector3d> hit = f.FloorHit(v, u);
  return hit && f.in.floor->ToCam(*hit).z() <= o.floor_visible_max_depth_m;
}

// The appearance lip of column u above the last floor pixel vg: the last row
// before first_reading (exclusive) whose floor-plane point still looks like
// the floor below; -1 when the floor's look does not end there.
int AppearanceLipRow(const Frame& f, const FrontierOptions& o, int u, int vg, int first_reading) {
  std::vector<Eigen::Vector3d> model;
  for (int v = vg; v < f.size.height && static_cast<int>(model.size()) < o.appearance_model_rows; ++v) {
    const float z = f.in.depth_m.at<float>(v, u);
    if (!(z > 0.0f) || !f.Valid(v, u) || std::abs(f.P(v, u)[1]) > o.ground_tolerance_m + 0.05) continue;
    if (const auto c = f.ColourAt(f.in.rays->Point(u, v, z), o.appearance_half_width_px)) model.push_back(*c);
  }
  if (static_cast<int>(model.size()) < o.appearance_model_rows / 2) return -1;
  // Robust model: per-channel median and 1.4826 x the median distance to it
  // (a normal's sigma). A textured floor's flecks and grout lines are
  // outliers: a mean and RMS spread would let a terrazzo floor's flecks widen
  // the threshold past its difference from the floor below (docs/hazards.md,
  // "Drop-offs: stereo on by default, Kinect lips past the floor's range").
  Eigen::Vector3d mean;
  for (int k = 0; k < 3; ++k) {
    std::vector<double> channel;
    for (const auto& c : model) channel.push_back(c[k]);
    mean[k] = Median(&channel);
  }
  std::vector<double> deviations;
  for (const auto& c : model) deviations.push_back((c - mean).norm());
  const double spread = 1.4826 * Median(&deviations);
  const double threshold = std::max(o.appearance_min_delta, o.appearance_sigmas * spread);
  int differing = 0;
  for (int v = vg - 1; v > first_reading; --v) {
    const std::optional<Eigen::Vector3d> hit = f.FloorHitCam(v, u);
    if (!hit) return -1;
    const std::optional<Eigen::Vector3d> c = f.ColourAt(*hit, o.appearance_half_width_px);
    if (!c) return -1;
    if ((*c - mean).norm() > threshold) {
      if (++differing >= o.appearance_rows) return v + o.appearance_rows;
    } else {
      differing = 0;
    }
  }
  return -1;
}

// FrontierOptions::beyond_shape: can the readings of column u from row
// first_reading upward be what lies past a drop at lip_dist (horizontal)?
bool BeyondLooksLikeDrop(const Frame& f, const FrontierOptions& o, int u, int first_reading, double lip_dist) {
  std::vector<double> dists, heights;
  int v = first_reading - o.beyond_skip_px;
  const int v_end = std::max(0, first_reading + 1 - o.max_gap_px);
  for (; v >= v_end && static_cast<int>(dists.size()) < o.beyond_shape_samples; --v) {
    if (!f.Valid(v, u)) continue;
    dists.push_back(std::hypot(f.P(v, u)[0], f.P(v, u)[2]));
    heights.push_back(f.P(v, u)[1]);
  }
  if (dists.size() >= 2) {
    // Theil-Sen slope (median of the pairwise slopes): the reading next to
    // the lip's depth edge is often a mixed one (stereo's window straddles
    // the edge: half-way down, nearer), and a least-squares slope through it
    // made a level lower floor look like a descent.
    double lo = dists[0], hi = dists[0];
    std::vector<double> slopes;
    for (size_t i = 0; i < dists.size(); ++i) {
      lo = std::min(lo, dists[i]), hi = std::max(hi, dists[i]);
      for (size_t j = i + 1; j < dists.size(); ++j) {
        if (std::abs(dists[j] - dists[i]) > 1e-6) slopes.push_back((heights[j] - heights[i]) / (dists[j] - dists[i]));
      }
    }
    if (hi - lo >= 0.05 && !slopes.empty() && Median(&slopes) < -std::tan(o.beyond_max_descent_deg * M_PI / 180.0))
      return false;
  }
  std::vector<double> sorted = dists;
  const double beyond_dist =
      sorted.empty() ? std::hypot(f.P(first_reading, u)[0], f.P(first_reading, u)[2]) : Median(&sorted);
  int run = 0;
  for (; v >= 0; --v) {
    if (!f.Valid(v, u)) continue;  // holes neither break nor extend a run
    const double d = std::hypot(f.P(v, u)[0], f.P(v, u)[2]);
    const double h = f.P(v, u)[1];
    const bool hovering = h >= -std::max(o.min_drop_m, o.noise_sigmas * f.Sigma(v, u)) && d > lip_dist &&
                          d < beyond_dist - o.beyond_hover_margin_m;
    run = hovering ? run + 1 : 0;
    if (run >= o.beyond_hover_min_run) return false;
  }
  return true;
}

// The column above the last floor pixel vg (or, truncated, the bottom of the
// image when vg == rows): readings below the floor, or rows where the floor
// would be seen and nothing returns, make vg a lip.
void EvaluateLip(const Frame& f, const FrontierOptions& o, int u, int vg, std::vector<Lip>* lips) {
  const int rows = f.size.height;
  const bool truncated = vg >= rows;  // no floor pixel: the floor ends at or before the image's bottom row
  Lip lip;
  double dist = 0.0;
  if (truncated) {
    const std::optional<Eigen::Vector3d> hit = f.FloorHit(rows - 1, u);
    if (!hit) return;
    lip.p = {hit->x(), hit->z(), u};
    lip.truncated = true;
    dist = std::hypot(hit->x(), hit->z());
  } else {
    const cv::Vec3f& g = f.P(vg, u);
    lip.p = {g[0], g[2], u};
    dist = std::hypot(g[0], g[2]);
  }
  lip.px = cv::Point(u, std::min(vg, rows - 1));
  if (dist > o.max_distance_m) return;
  std::vector<double> heights;
  double beyond_z = -1.0, beyond_sigma = 0.0;
  int first_reading = -1;
  // Rows without a reading before the first one: where the floor would have
  // been seen (silent), and whether any lies beyond the floor's range.
  int silent_visible = 0, silent_ramp_visible = 0;
  bool gap_beyond_range = false;
  // A surface sloping down by no_return_ramp_deg would be seen where the
  // ray meets the floor at least that much steeper than at the floor's range.
  const double h_cam = f.height_m;
  const double min_grazing_rad = std::asin(std::min(1.0, h_cam / o.floor_visible_max_depth_m)) + o.no_return_ramp_deg * M_PI / 180.0;
  const int v_start = truncated ? rows - 1 : vg - 1;
  const int v_end = std::max(0, v_start + 1 - o.max_gap_px);
  for (int v = v_start; v >= v_end && static_cast<int>(heights.size()) < o.beyond_samples; --v) {
    if (!f.Valid(v, u)) {
      if (first_reading < 0) {
        if (FloorVisibleAt(f, o, v, u)) {
          ++silent_visible;
          const double up_dot = -f.UpDotRay(v, u);
          const double norm = std::sqrt(f.in.rays->RayX(v)[u] * f.in.rays->RayX(v)[u] + f.in.rays->RayY(v)[u] * f.in.rays->RayY(v)[u] + 1.0);
          if (std::asin(std::clamp(up_dot / norm, -1.0, 1.0)) >= min_grazing_rad) ++silent_ramp_visible;
        } else {
          gap_beyond_range = true;
        }
      }
      continue;
    }
    heights.push_back(f.P(v, u)[1]);
    if (beyond_z < 0) beyond_z = std::hypot(f.P(v, u)[0], f.P(v, u)[2]), beyond_sigma = f.Sigma(v, u), first_reading = v;
  }
  const int gap_rows = first_reading >= 0 ? v_start - first_reading : v_start + 1 - v_end;
  if (!truncated && o.lip_extension_px > 0 && gap_rows >= o.lip_extension_px && vg - o.lip_extension_px >= 0) {
    if (const auto hit = f.FloorHit(vg - o.lip_extension_px, u)) lip.p = {hit->x(), hit->z(), u};
  }
  // The floor ended here (not merely out of the sensor's range) when the
  // rows before the next reading would all have shown it, or enough of them.
  const bool floor_ended = gap_rows <= o.max_hole_px || !gap_beyond_range || silent_visible >= o.no_return_min_rows;
  if (static_cast<int>(heights.size()) >= o.beyond_samples) {
    const double med = Median(&heights);
    const double thr = std::max(o.min_drop_m, o.noise_sigmas * beyond_sigma);
    const bool below = med < -thr && beyond_z > dist;
    // The floor may have left the sensor's range, but a reading below it
    // brackets the edge (FrontierOptions::bracket_max_m).
    bool bracketed = false;
    if (!floor_ended && below && o.bracket_max_m > 0 && !truncated) {
      if (const std::optional<Eigen::Vector3d> q = f.FloorHit(first_reading, u)) {
        const double crossing = std::hypot(q->x(), q->z());
        bracketed = crossing >= dist && crossing - dist <= o.bracket_max_m;
        if (bracketed && std::hypot(lip.p.x, lip.p.z) > crossing) lip.p = {q->x(), q->z(), u};
      }
    }
    if (floor_ended || bracketed) {
      if (!below) return;
      if (o.beyond_shape && !BeyondLooksLikeDrop(f, o, u, first_reading, dist)) return;
      lip.drop = -med;
      lips->push_back(lip);
      return;
    }
    // Otherwise the floor's colour tells where it ended.
    if (!o.appearance || truncated || f.in.color_bgr.empty()) return;
    if (!(med < -std::max(o.appearance_min_drop_m, o.noise_sigmas * beyond_sigma))) return;
    const int v_lip = AppearanceLipRow(f, o, u, vg, first_reading);
    if (v_lip < 0) return;
    const std::optional<Eigen::Vector3d> hit = f.FloorHit(v_lip, u);
    if (!hit || std::hypot(hit->x(), hit->z()) + o.appearance_min_beyond_m > beyond_z) return;
    if (std::hypot(hit->x(), hit->z()) > o.max_distance_m) return;
    lip.p = {hit->x(), hit->z(), u};
    lip.px = cv::Point(u, v_lip);
    lips->push_back(lip);  // drop height unknown: the readings beyond are a far wall, not the floor below
    return;
  }
  if (!o.no_return || truncated) return;
  // (Almost) nothing returned beyond: was the floor's absence seen?
  for (double h : heights) {
    if (h > -o.min_drop_m) return;  // a reading on or above the floor level: not a drop
  }
  if (silent_ramp_visible < o.no_return_min_rows) return;
  // The first reading farther up the column must lie below the floor too (a
  // far wall's base seen past the lip), or there must be none: a surface the
  // sensor lost at grazing incidence (a ramp down) hides the far wall's base,
  // whose first visible reading is then above the floor.
  if (o.no_return_first_reading_below) {
    for (int v = v_end - 1; v >= 0; --v) {
      if (!f.Valid(v, u)) continue;
      if (f.P(v, u)[1] > -std::max(o.min_drop_m, o.noise_sigmas * f.Sigma(v, u))) return;
      break;
    }
  }
  lips->push_back(lip);
}

// Sequential RANSAC lines through the lips (floor x, z), kept when dense in
// the columns they span; appended to *out.
void FitLipLines(const FrontierOptions& o, const std::vector<Lip>& lips, int cols, std::vector<DropOff>* out,
                 std::vector<cv::Point>* lip_pixels) {
  std::vector<FloorPoint2> points;
  points.reserve(lips.size());
  for (const Lip& l : lips) points.push_back(l.p);
  const std::vector<FloorLineFit> fits =
      FitFloorLines(points, o.fit_inlier_m, o.fit_inlier_per_m, o.min_support, o.min_length_m, o.max_lines,
                    o.ransac_iterations, o.seed);
  for (const FloorLineFit& fit : fits) {
    int u_min = cols, u_max = -1;
    for (int i : fit.inliers) u_min = std::min(u_min, lips[i].p.u), u_max = std::max(u_max, lips[i].p.u);
    const double scanned = (u_max - u_min) / static_cast<double>(o.column_stride_px) + 1.0;
    if (fit.inliers.size() < o.min_column_density * scanned) continue;
    std::vector<double> drops;
    for (int i : fit.inliers) {
      if (std::isfinite(lips[i].drop)) drops.push_back(lips[i].drop);
    }
    // A height only when most lip points measured one.
    const double height = 2 * drops.size() >= fit.inliers.size() ? Median(&drops) : kNaN;
    if (!std::isfinite(height) && o.no_return_min_view_angle_deg > 0.0) {
      // Silence past a line seen nearly along the line of sight is what a
      // side wall at grazing incidence gives (the pattern fades there as on
      // the far floor): such a lip needs readings beyond it.
      const Eigen::Vector2d mid = 0.5 * (fit.a + fit.b), dir = fit.b - fit.a;
      const double n = mid.norm() * dir.norm();
      if (n > 1e-12 && std::abs(mid.dot(dir)) / n > std::cos(o.no_return_min_view_angle_deg * M_PI / 180.0)) continue;
    }
    if (lip_pixels) {
      for (int i : fit.inliers) lip_pixels->push_back(lips[i].px);
    }
    out->push_back(MakeDropOff(fit.a, fit.b, height, "frontier", static_cast<double>(fit.inliers.size())));
  }
}

// Scans every column of the floor at f's level for lips (EvaluateLip at
// the far end of each floor run).
std::vector<Lip> CollectLips(const Frame& f, const FrontierOptions& o) {
  std::vector<Lip> lips;
  const int rows = f.size.height, cols = f.size.width;
  for (int u = o.column_stride_px / 2; u < cols; u += o.column_stride_px) {
    int run = 0, last_ground = -1, run_start = -1;
    bool any_reading = false, run_is_first = false;
    // The column's first run, starting within a run's length of the image's
    // bottom, is cut by the border: shorter ones count.
    auto long_enough = [&]() {
      return run >= o.min_ground_run_px ||
             (o.truncated_lips && run_is_first && run_start >= rows - 1 - o.min_ground_run_px - o.max_hole_px);
    };
    // The lip at the end of the current run, with the run's length.
    auto lip_at_run_end = [&]() {
      const size_t before = lips.size();
      EvaluateLip(f, o, u, last_ground, &lips);
      if (lips.size() > before) {
        const cv::Vec3f &p0 = f.P(run_start, u), &p1 = f.P(last_ground, u);
        lips.back().run_m = std::hypot(p1[0] - p0[0], p1[2] - p0[2]);
      }
    };
    for (int v = rows - 1; v >= 0; --v) {
      if (f.Valid(v, u)) {
        const double h = f.P(v, u)[1];
        const double tol = std::max(o.ground_tolerance_m, o.noise_sigmas * f.Sigma(v, u));
        if (std::abs(h) <= tol) {
          if (last_ground >= 0 && last_ground - v > o.max_hole_px + 1) run = 0;
          if (run == 0) run_start = v, run_is_first = !any_reading;
          ++run;
          last_ground = v;
          any_reading = true;
          continue;
        }
        // The first reading of the column lies off the floor: the floor may end
        // at or before the bottom row (the chair stands at the lip).
        if (!any_reading && o.truncated_lips && h < 0.0) EvaluateLip(f, o, u, rows, &lips);
        any_reading = true;
        if (run > 0 && long_enough()) lip_at_run_end();
        run = 0;
        last_ground = -1;
      } else if (last_ground >= 0 && last_ground - v > o.max_hole_px) {
        if (long_enough()) lip_at_run_end();
        run = 0;
        last_ground = -1;
      }
    }
  }
  return lips;
}

// FrontierOptions::truncated_lips_extend: the measured line d runs on over
// the bottom-row columns it explains. Where it crosses a column's bearing at
// or before the column's bound, the edge continues there below the view;
// contiguous columns (gaps <= kMaxGapM along the line) extend the segment,
// so its nearest point (the reported distance) is the edge's, not the view's.
void ExtendOverBoundLips(const std::vector<Lip>& truncated, DropOff* d) {
  constexpr double kMaxGapM = 0.3;       // along the line, between explained columns
  constexpr double kBoundMargin = 0.02;  // crossing at most 2% past the bound
  const Eigen::Vector2d a(d->segment.a_in_floor.x(), d->segment.a_in_floor.z());
  const Eigen::Vector2d b(d->segment.b_in_floor.x(), d->segment.b_in_floor.z());
  const double len = (b - a).norm();
  if (len < 1e-6) return;
  const Eigen::Vector2d dir = (b - a) / len;
  std::vector<double> ts;
  for (const Lip& l : truncated) {
    const Eigen::Vector2d p(l.p.x, l.p.z);
    // Solve a + t dir = s p (s in (0, 1]: at or before the bound).
    const double den = dir.x() * p.y() - dir.y() * p.x();
    if (std::abs(den) < 1e-9) continue;
    const double t = (p.x() * a.y() - p.y() * a.x()) / den;
    const Eigen::Vector2d q = a + t * dir;
    const double sc = q.dot(p) / p.squaredNorm();
    if (sc <= 0.0 || sc > 1.0 + kBoundMargin) continue;
    ts.push_back(t);
  }
  std::sort(ts.begin(), ts.end());
  double lo = 0.0, hi = len;
  for (auto it = std::lower_bound(ts.begin(), ts.end(), len); it != ts.end() && *it - hi <= kMaxGapM; ++it)
    hi = std::max(hi, *it);
  for (auto it = std::upper_bound(ts.begin(), ts.end(), 0.0); it != ts.begin();) {
    --it;
    if (lo - *it > kMaxGapM) break;
    lo = std::min(lo, *it);
  }
  if (lo < 0.0 || hi > len) {
    const std::optional<double> h = d->drop_height_m;
    *d = MakeDropOff(a + lo * dir, a + hi * dir, h ? *h : kNaN, d->source, d->score);
  }
}

std::vector<DropOff> Frontier(const Frame& f, const FrontierOptions& o, std::vector<cv::Point>* lip_pixels) {
  const int cols = f.size.width;
  const std::vector<Lip> lips = CollectLips(f, o);
  // Measured lips first. The truncated ones lie along the image's bottom row,
  // beyond the true edge wherever it has left the view: fitted with the
  // measured lips of an oblique edge they turn its line towards the bottom
  // row (on the forced drop-off training worlds, most of the Kinect's false
  // drop-offs were such lines, 20-35 deg off the edge while the chair stood
  // or turned beside it). With truncated_lips_alone they make a line only in
  // a frame where the measured lips make none.
  std::vector<DropOff> out;
  std::vector<Lip> measured, truncated;
  for (const Lip& l : lips) (l.truncated && o.truncated_lips_alone ? truncated : measured).push_back(l);
  FitLipLines(o, measured, cols, &out, lip_pixels);
  if (out.empty()) FitLipLines(o, truncated, cols, &out, lip_pixels);
  else if (o.truncated_lips_extend) {
    for (DropOff& d : out) ExtendOverBoundLips(truncated, &d);
  }
  if (!o.lower_levels) return out;
  // A lower level seen past an edge (a landing) may end in a drop of its own.
  // Each distinct measured drop height is a level: the same scan, with the
  // floor lowered to it, finds the lips at the far ends of runs on that level
  // with readings farther below. Only a run at least lower_level_min_run_m
  // long counts (a landing, not a stair's tread: those are 0.25-0.35 m deep,
  // and a flight down is one hazard at its top), and only lips with readings
  // beyond: the lower level's own range is unknown, so silence, colour and
  // the bottom row tell nothing there.
  std::vector<double> levels;
  for (const DropOff& d : out) {
    if (!d.drop_height_m || *d.drop_height_m < o.lower_level_min_drop_m) continue;
    bool seen = false;
    for (double l : levels) seen = seen || std::abs(l - *d.drop_height_m) < o.lower_level_merge_m;
    if (!seen) levels.push_back(*d.drop_height_m);
  }
  FrontierOptions lower = o;
  lower.no_return = false;
  lower.appearance = false;
  lower.truncated_lips = false;
  lower.lower_levels = false;
  const size_t upper_lines = out.size();
  for (double level : levels) {
    cv::Mat shifted;
    cv::add(f.in.points_in_floor, cv::Scalar(0.0, level, 0.0), shifted);  // NaN stays NaN
    DropOffInput in = f.in;
    in.points_in_floor = shifted;
    const Frame lowered{in, f.size, f.up, f.height_m + level};
    std::vector<Lip> level_lips;
    for (const Lip& l : CollectLips(lowered, lower)) {
      if (l.run_m >= o.lower_level_min_run_m) level_lips.push_back(l);
    }
    std::vector<DropOff> found;
    FitLipLines(lower, level_lips, cols, &found, lip_pixels);
    for (DropOff& d : found) {
      // Past an edge of this level's height, not in front of it.
      bool beyond = false;
      for (size_t i = 0; i < upper_lines; ++i) {
        if (out[i].drop_height_m && std::abs(*out[i].drop_height_m - level) < o.lower_level_merge_m &&
            d.distance_m > out[i].distance_m) {
          beyond = true;
          break;
        }
      }
      // As high as the level's own threshold (a stereo matcher's far noise
      // on the lower level gives lips a few centimetres deep).
      if (beyond && d.drop_height_m && *d.drop_height_m >= o.lower_level_min_drop_m) out.push_back(d);
    }
  }
  return out;
}

// ---- the seed's line-based variants ----------------------------------------------

// Median of a value over the rows [v0, v1] of column u (valid readings only).
template <typename Fn>
double BandMedian(const Frame& f, int u, int v0, int v1, Fn value, int* valid_count) {
  std::vector<double> vals;
  v0 = std::max(0, v0);
  v1 = std::min(f.size.height - 1, v1);
  for (int v = v0; v <= v1; ++v) {
    const double x = value(v, u);
    if (std::isfinite(x)) vals.push_back(x);
  }
  if (valid_count) *valid_count = static_cast<int>(vals.size());
  return Median(&vals);
}

// FrontierOptions::beyond_shape for a sample (u, v) of a seed variant's line:
// the lip is the first reading at or below row v + 1, the readings beyond
// start at the first one above row v - offset_px. True when there are none.
bool SampleLooksLikeDrop(const Frame& f, const FrontierOptions& o, const cv::Point& p, int offset_px) {
  int v_lip = -1, v_beyond = -1;
  for (int v = p.y + 1; v < std::min(f.size.height, p.y + 1 + o.max_gap_px); ++v) {
    if (f.Valid(v, p.x)) {
      v_lip = v;
      break;
    }
  }
  for (int v = p.y - offset_px; v >= std::max(0, p.y - offset_px - o.max_gap_px); --v) {
    if (v < f.size.height && f.Valid(v, p.x)) {
      v_beyond = v;
      break;
    }
  }
  if (v_lip < 0 || v_beyond < 0) return true;
  const double lip_dist = std::hypot(f.P(v_lip, p.x)[0], f.P(v_lip, p.x)[2]);
  return BeyondLooksLikeDrop(f, o, p.x, v_beyond, lip_dist);
}

// A candidate from the samples of an image segment that passed: the floor
// points just below them give the lip; its ends are the extreme samples.
std::optional<DropOff> CandidateFromSamples(const Frame& f, const std::vector<cv::Point>& passed, int offset_px,
                                            double drop, const std::string& source) {
  std::vector<FloorPoint2> pts;
  for (const cv::Point& p : passed) {
    for (int v = p.y + 1; v <= std::min(f.size.height - 1, p.y + offset_px + 4); ++v) {
      if (f.Valid(v, p.x)) {
        pts.push_back({f.P(v, p.x)[0], f.P(v, p.x)[2], p.x});
        break;
      }
    }
  }
  if (pts.size() < 2) return std::nullopt;
  // Least-squares line through the lip points, ends at the extreme columns.
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += Eigen::Vector2d(p.x, p.z);
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : pts) {
    const Eigen::Vector2d r = Eigen::Vector2d(p.x, p.z) - mean;
    cov += r * r.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  const Eigen::Vector2d d = eig.eigenvectors().col(1);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& p : pts) {
    const double t = d.dot(Eigen::Vector2d(p.x, p.z) - mean);
    lo = std::min(lo, t), hi = std::max(hi, t);
  }
  if (hi - lo < 0.05) return std::nullopt;
  Eigen::Vector2d a = mean + lo * d, b = mean + hi * d;
  if (a.x() > b.x()) std::swap(a, b);
  return MakeDropOff(a, b, drop, source, static_cast<double>(pts.size()));
}

std::vector<DropOff> SeedLines(const Frame& f, const SeedLineDropOptions& o, const FrontierOptions& shape) {
  std::vector<DropOff> out;
  const cv::Mat& depth = f.in.depth_m;
  auto depth_at = [&](int v, int u) {
    const float z = depth.at<float>(v, u);
    return z > 0 ? static_cast<double>(z) : kNaN;
  };
  auto ground_at = [&](int v, int u) { return f.in.ground_mask.at<uint8_t>(v, u) ? 1.0 : 0.0; };
  auto height_at = [&](int v, int u) { return f.Valid(v, u) ? static_cast<double>(f.P(v, u)[1]) : kNaN; };
  for (const LineSegment2& s : f.in.ridge_lines) {
    if (s.AngleToHorizontalDeg() > o.max_slope_deg) continue;
    const std::vector<cv::Point> samples = SamplePixels(s, o.sample_step_px, f.size);
    if (samples.size() < 3) continue;
    std::vector<cv::Point> passed;
    std::vector<double> ground, above_heights;
    for (const cv::Point& p : samples) {
      int n_above = 0, n_below = 0;
      const double above = BandMedian(f, p.x, p.y - o.offset_px - o.band_px, p.y - o.offset_px, depth_at, &n_above);
      const double below = BandMedian(f, p.x, p.y + o.offset_px, p.y + o.offset_px + o.band_px, depth_at, &n_below);
      ground.push_back(BandMedian(f, p.x, p.y + o.offset_px, p.y + o.offset_px + o.band_px, ground_at, nullptr));
      if (!(n_above > 0 && n_below > 0)) continue;
      if (above >= below * o.depth_ratio && above - below >= o.min_depth_jump_m &&
          (!shape.beyond_shape_seed_variants || SampleLooksLikeDrop(f, shape, p, o.offset_px))) {
        passed.push_back(p);
        const double h = BandMedian(f, p.x, p.y - o.offset_px - o.band_px, p.y - o.offset_px, height_at, nullptr);
        if (std::isfinite(h)) above_heights.push_back(h);
      }
    }
    double mean_ground = 0;
    for (double g : ground) mean_ground += std::isfinite(g) ? g : 0.0;
    mean_ground /= static_cast<double>(ground.size());
    if (passed.size() < o.min_jump_fraction * samples.size() || mean_ground < o.min_ground_fraction) continue;
    const double med = Median(&above_heights);
    const double drop = std::isfinite(med) && med < -0.03 ? -med : kNaN;
    if (auto d = CandidateFromSamples(f, passed, o.offset_px, drop, "lines")) out.push_back(*d);
  }
  return out;
}

std::vector<DropOff> SeedMask(const Frame& f, const SeedMaskDropOptions& o, const FrontierOptions& shape) {
  std::vector<LineSegment2> lines = f.in.discontinuity_lines;
  if (!f.in.ground_mask.empty()) {
    cv::Mat boundary;
    cv::Canny(f.in.ground_mask, boundary, 50, 150);
    const std::vector<LineSegment2> mask_lines = HoughSegments(boundary, o.hough);
    lines.insert(lines.end(), mask_lines.begin(), mask_lines.end());
  }
  auto height_at = [&](int v, int u) { return f.Valid(v, u) ? static_cast<double>(f.P(v, u)[1]) : kNaN; };
  std::vector<DropOff> out;
  for (const LineSegment2& s : lines) {
    if (s.AngleToHorizontalDeg() > o.max_slope_deg) continue;
    const std::vector<cv::Point> samples = SamplePixels(s, o.sample_step_px, f.size);
    if (samples.size() < 3) continue;
    std::vector<double> below_heights, drops;
    std::vector<cv::Point> passed;
    for (const cv::Point& p : samples) {
      int n_below = 0, n_above = 0;
      const double below = BandMedian(f, p.x, p.y + o.offset_px, p.y + o.offset_px + o.band_px, height_at, &n_below);
      if (n_below > 0) below_heights.push_back(below);
      const double above = BandMedian(f, p.x, p.y - o.offset_px - o.band_px, p.y - o.offset_px, height_at, &n_above);
      const bool drop_above = n_above == 0 || (above < -o.min_drop_m && (!shape.beyond_shape_seed_variants ||
                                                                        SampleLooksLikeDrop(f, shape, p, o.offset_px)));
      if (!o.require_drop_above || drop_above) passed.push_back(p);
      if (n_above > 0 && above < -o.min_drop_m) drops.push_back(-above);
    }
    if (below_heights.empty()) continue;
    double mean_below = 0;
    for (double h : below_heights) mean_below += h;
    mean_below /= static_cast<double>(below_heights.size());
    if (std::abs(mean_below) > o.max_below_height_m) continue;
    if (passed.size() < o.min_drop_fraction * samples.size()) continue;
    const double drop = 2 * drops.size() >= passed.size() ? Median(&drops) : kNaN;
    if (auto d = CandidateFromSamples(f, passed, o.offset_px, drop, "mask")) out.push_back(*d);
  }
  return out;
}

double SegmentAngleDeg(const Segment3& a, const Segment3& b) {
  const Eigen::Vector2d da(a.b_in_floor.x() - a.a_in_floor.x(), a.b_in_floor.z() - a.a_in_floor.z());
  const Eigen::Vector2d db(b.b_in_floor.x() - b.a_in_floor.x(), b.b_in_floor.z() - b.a_in_floor.z());
  if (da.norm() < 1e-9 || db.norm() < 1e-9) return 90.0;
  const double c = std::abs(da.normalized().dot(db.normalized()));
  return std::acos(std::min(1.0, c)) * 180.0 / M_PI;
}

// Horizontal distance from the midpoint of `a` to the segment `b`.
double MidpointToSegment(const Segment3& a, const Segment3& b) {
  const Eigen::Vector3d mid = 0.5 * (a.a_in_floor + a.b_in_floor);
  Segment3 shifted;
  shifted.a_in_floor = b.a_in_floor - mid;
  shifted.b_in_floor = b.b_in_floor - mid;
  return HorizontalDistanceToSegment(shifted);
}

}  // namespace

bool FrontierOptions::Check(std::string* why) const {
  if (column_stride_px < 1) return Fail(why, "drop_off.frontier.column_stride_px must be >= 1");
  if (!(ground_tolerance_m > 0 && noise_sigmas >= 0 && min_drop_m > 0))
    return Fail(why, "drop_off.frontier tolerances must be > 0");
  if (min_ground_run_px < 1 || max_hole_px < 0 || beyond_samples < 1 || max_gap_px < 1)
    return Fail(why, "drop_off.frontier pixel counts must be >= 1 (max_hole_px >= 0)");
  if (lip_extension_px < 0) return Fail(why, "drop_off.frontier.lip_extension_px must be >= 0");
  if (!(beyond_shape_samples >= 2 && beyond_max_descent_deg > 0 && beyond_max_descent_deg < 90 &&
        beyond_hover_min_run >= 1 && beyond_hover_margin_m >= 0 && beyond_skip_px >= 0))
    return Fail(why, "drop_off.frontier beyond_shape options out of range");
  if (!(no_return_min_view_angle_deg >= 0 && no_return_min_view_angle_deg < 90))
    return Fail(why, "drop_off.frontier.no_return_min_view_angle_deg must lie in [0, 90)");
  if (!(bracket_max_m >= 0)) return Fail(why, "drop_off.frontier.bracket_max_m must be >= 0");
  if (!(lower_level_min_drop_m > 0 && lower_level_merge_m >= 0 && lower_level_min_run_m >= 0))
    return Fail(why, "drop_off.frontier lower_level options out of range");
  if (!(appearance_min_drop_m > 0 && appearance_min_beyond_m >= 0 && appearance_rows >= 1 &&
        appearance_half_width_px >= 0 && appearance_model_rows >= 2 && appearance_min_delta > 0 && appearance_sigmas >= 0))
    return Fail(why, "drop_off.frontier appearance options out of range");
  if (!(floor_visible_max_depth_m > 0 && no_return_min_rows >= 1 && no_return_ramp_deg >= 0 && no_return_ramp_deg < 90 && max_distance_m > 0))
    return Fail(why, "drop_off.frontier distances must be > 0");
  if (!(fit_inlier_m > 0 && fit_inlier_per_m >= 0 && min_support >= 2 && min_length_m >= 0 && max_lines >= 1 &&
        ransac_iterations >= 1 && min_column_density >= 0 && min_column_density <= 1))
    return Fail(why, "drop_off.frontier line fit options out of range");
  return true;
}

bool SeedLineDropOptions::Check(std::string* why) const {
  if (!(max_slope_deg >= 0 && max_slope_deg <= 90)) return Fail(why, "drop_off.lines.max_slope_deg must lie in [0, 90]");
  if (band_px < 1 || offset_px < 0 || sample_step_px < 1) return Fail(why, "drop_off.lines band/offset/step out of range");
  if (!(depth_ratio >= 1 && min_depth_jump_m >= 0)) return Fail(why, "drop_off.lines depth_ratio >= 1, jump >= 0");
  if (!(min_jump_fraction >= 0 && min_jump_fraction <= 1 && min_ground_fraction >= 0 && min_ground_fraction <= 1))
    return Fail(why, "drop_off.lines fractions must lie in [0, 1]");
  return true;
}

bool SeedMaskDropOptions::Check(std::string* why) const {
  if (!(max_slope_deg >= 0 && max_slope_deg <= 90)) return Fail(why, "drop_off.mask.max_slope_deg must lie in [0, 90]");
  if (band_px < 1 || offset_px < 0 || sample_step_px < 1) return Fail(why, "drop_off.mask band/offset/step out of range");
  if (!(max_below_height_m > 0 && min_drop_m > 0)) return Fail(why, "drop_off.mask heights must be > 0");
  if (!(min_drop_fraction >= 0 && min_drop_fraction <= 1)) return Fail(why, "drop_off.mask.min_drop_fraction in [0, 1]");
  return hough.Check(why);
}

bool DropOffOptions::Check(std::string* why) const {
  if (!(fuse_distance_m > 0 && fuse_angle_deg > 0)) return Fail(why, "drop_off fusion thresholds must be > 0");
  if (min_sources_without_frontier < 1) return Fail(why, "drop_off.min_sources_without_frontier must be >= 1");
  if (!(max_distance_m > 0)) return Fail(why, "drop_off.max_distance_m must be > 0");
  return frontier_options.Check(why) && lines_options.Check(why) && mask_options.Check(why);
}

DropOffResult DetectDropOffs(const DropOffInput& input, const DropOffOptions& options) {
  WS_CHECK(input.rays && input.floor, "drop-off input needs rays and the floor frame");
  WS_CHECK(input.depth_m.type() == CV_32F && input.points_in_floor.type() == CV_32FC3, "drop-off input types");
  WS_CHECK(input.points_in_floor.size() == input.depth_m.size(), "drop-off input sizes differ");
  DropOffResult result;
  const Frame f{input, input.depth_m.size(), input.floor->up_in_cam(), input.floor->camera_height_m()};
  if (options.frontier) result.frontier = Frontier(f, options.frontier_options, &result.lip_pixels);
  if (options.lines && !input.ground_mask.empty()) result.lines = SeedLines(f, options.lines_options, options.frontier_options);
  if (options.mask) result.mask = SeedMask(f, options.mask_options, options.frontier_options);

  // Fusion: greedy clusters seeded by the frontier candidates (best geometry) first.
  struct Cluster {
    DropOff rep;
    bool frontier = false, lines = false, mask = false;
    double score = 0;
  };
  std::vector<Cluster> clusters;
  auto add = [&](const DropOff& d, int kind) {
    for (Cluster& c : clusters) {
      if (SegmentAngleDeg(c.rep.segment, d.segment) < options.fuse_angle_deg &&
          (MidpointToSegment(d.segment, c.rep.segment) < options.fuse_distance_m ||
           MidpointToSegment(c.rep.segment, d.segment) < options.fuse_distance_m)) {
        (kind == 0 ? c.frontier : kind == 1 ? c.lines : c.mask) = true;
        if (!c.rep.drop_height_m && d.drop_height_m) c.rep.drop_height_m = d.drop_height_m;
        c.score += d.score;
        return;
      }
    }
    Cluster c;
    c.rep = d;
    (kind == 0 ? c.frontier : kind == 1 ? c.lines : c.mask) = true;
    c.score = d.score;
    clusters.push_back(c);
  };
  for (const DropOff& d : result.frontier) add(d, 0);
  for (const DropOff& d : result.lines) add(d, 1);
  for (const DropOff& d : result.mask) add(d, 2);
  for (Cluster& c : clusters) {
    const int sources = c.frontier + c.lines + c.mask;
    if (!c.frontier && (options.require_frontier || sources < options.min_sources_without_frontier)) continue;
    if (c.rep.distance_m > options.max_distance_m) continue;
    c.rep.source = sources > 1 ? "fused" : c.rep.source;
    c.rep.score = c.score;
    result.drop_offs.push_back(c.rep);
  }
  return result;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, FrontierOptions* o, core::OptionRegistry* r) {
  r->AddInt(prefix + "column_stride_px", &o->column_stride_px, 1, 64, "px",
            "The frontier scans every n-th image column (px) for the far end of the floor");
  r->AddDouble(
      prefix + "ground_tolerance_m", &o->ground_tolerance_m, 0.0, 0.5, "m",
      "Frontier floor points lie within max(this, noise_sigmas x the reading's height noise) of the floor (m)");
  r->AddDouble(
      prefix + "noise_sigmas", &o->noise_sigmas, 0.0, 10.0, "",
      "Frontier: standard deviations of each reading's height noise in the floor band and in the drop thresholds");
  r->AddDouble(prefix + "min_drop_m", &o->min_drop_m, 0.0, 1.0, "m",
               "Readings beyond a lip lie at least max(this, noise_sigmas x height noise) below the floor (m; 0.05 "
               "clears a 10 cm curb)");
  r->AddInt(
      prefix + "min_ground_run_px", &o->min_ground_run_px, 1, 4096, "px",
      "A lip needs a run of at least this many floor pixels below it in its column (holes of max_hole_px bridged)");
  r->AddInt(prefix + "max_hole_px", &o->max_hole_px, 0, 256, "px",
            "Holes of up to this many pixels inside a column's run of floor pixels are bridged");
  r->AddInt(
      prefix + "beyond_samples", &o->beyond_samples, 1, 1000, "",
      "The decision beyond a lip uses the median height of this many first readings above it (within max_gap_px rows)");
  r->AddInt(prefix + "max_gap_px", &o->max_gap_px, 1, 4096, "px",
            "Readings beyond a lip are looked for within this many rows (px) above its last floor pixel");
  r->AddBool(
      prefix + "no_return", &o->no_return,
      "Allow lips with no reading beyond where the floor should be seen; the depth model sets it (no return = far)");
  r->AddDouble(prefix + "floor_visible_max_depth_m", &o->floor_visible_max_depth_m, 0.0, 20.0, "m",
               "Depth (m) to which the sensor sees the floor: rows whose floor point lies nearer and return nothing "
               "show it ended");
  r->AddInt(prefix + "no_return_min_rows", &o->no_return_min_rows, 1, 4096, "",
            "This many rows without a reading where the floor should be seen show that it ended (8: Kinect half window "
            "+ 4 rows)");
  r->AddDouble(prefix + "no_return_ramp_deg", &o->no_return_ramp_deg, 0.0, 90.0, "deg",
               "Lips with no reading beyond count only rows where a surface sloping down this much (deg) would be "
               "seen; 0 = off");
  r->AddBool(prefix + "no_return_first_reading_below", &o->no_return_first_reading_below,
             "A lip with no reading beyond needs the first reading farther up its column below the floor (a far wall's "
             "base, not a ramp)");
  r->AddBool(prefix + "beyond_shape", &o->beyond_shape,
             "Refuse lips whose readings beyond descend steeply or hover over the void, unlike a lower floor or far "
             "wall (stereo preset: on)");
  r->AddBool(prefix + "beyond_shape_seed_variants", &o->beyond_shape_seed_variants,
             "Apply the beyond-shape test to each sample the seed's line and mask drop-off variants pass as well");
  r->AddInt(prefix + "beyond_shape_samples", &o->beyond_shape_samples, 2, 1000, "",
            "Beyond-shape test: number of first readings beyond a lip whose Theil-Sen slope (height over distance) "
            "judges a descent");
  r->AddDouble(prefix + "beyond_max_descent_deg", &o->beyond_max_descent_deg, 0.0, 90.0, "deg",
               "Beyond-shape test: readings beyond a lip falling away steeper than this (deg) are a descending "
               "surface, refused");
  r->AddInt(prefix + "beyond_skip_px", &o->beyond_skip_px, 0, 1000, "px",
            "Beyond-shape test: the descent test starts this many rows past the first reading beyond the lip (the "
            "window matcher's smear across the lip descends steeply onto a real lower floor)");
  r->AddInt(prefix + "beyond_hover_min_run", &o->beyond_hover_min_run, 1, 1000, "",
            "Beyond-shape test: this many consecutive readings at floor level between the lip and the readings beyond "
            "refuse it");
  r->AddDouble(prefix + "beyond_hover_margin_m", &o->beyond_hover_margin_m, 0.0, 5.0, "m",
               "Beyond-shape test: readings hover when at least this (m) nearer than the readings beyond the lip, yet "
               "past the lip");
  r->AddBool(prefix + "truncated_lips", &o->truncated_lips,
             "Allow lips whose floor run starts at the image's bottom row, shorter runs included (the chair standing "
             "at the edge)");
  r->AddBool(prefix + "truncated_lips_extend", &o->truncated_lips_extend,
             "A measured lip line runs on over the bottom-row lips it explains (crossing their columns at or before "
             "their bound): the edge's part below the view, so the reported distance is the edge's");
  r->AddBool(prefix + "lower_levels", &o->lower_levels,
             "Look for drop-offs at the far end of a lower level seen past a drop-off (a landing's own edge)");
  r->AddDouble(prefix + "lower_level_min_drop_m", &o->lower_level_min_drop_m, 0.0, 5.0, "m",
               "Lower levels: only past drop-offs at least this high (measured), and only lower drop-offs at least this "
               "high");
  r->AddDouble(prefix + "lower_level_merge_m", &o->lower_level_merge_m, 0.0, 1.0, "m",
               "Lower levels: drop heights within this of each other are one level");
  r->AddDouble(prefix + "lower_level_min_run_m", &o->lower_level_min_run_m, 0.0, 10.0, "m",
               "Lower levels: a lip needs a run at least this long (horizontal) on its level (a landing, not a stair "
               "tread)");
  r->AddBool(prefix + "truncated_lips_alone", &o->truncated_lips_alone,
             "Lips at the bottom row's floor point (the column's first reading below the floor) make a line only in a "
             "frame whose measured lips make none: they lie beyond an edge that has left the view and turn a measured "
             "oblique edge's line towards the bottom row");
  r->AddDouble(prefix + "no_return_min_view_angle_deg", &o->no_return_min_view_angle_deg, 0.0, 89.9, "deg",
               "A lip line without measured drop height (nothing returned beyond) must cross the line of sight to "
               "its midpoint at least this steeply (deg): silence past a line seen along the view is a side wall at "
               "grazing incidence; 0 = off");
  r->AddDouble(prefix + "bracket_max_m", &o->bracket_max_m, 0.0, 5.0, "m",
               "Where the floor may have left the sensor's range, a reading below it still places the lip when the "
               "last floor pixel and that reading's ray's crossing of the floor level are at most this far apart (m, "
               "horizontal); 0 = off");
  r->AddBool(prefix + "appearance", &o->appearance,
             "Where the floor may have left the sensor's range, put the lip where the floor's colour ends (needs a "
             "colour image)");
  r->AddDouble(prefix + "appearance_min_drop_m", &o->appearance_min_drop_m, 0.0, 2.0, "m",
               "Appearance lip: the readings beyond must lie at least max(this, noise_sigmas x height noise) below the "
               "floor (m)");
  r->AddDouble(prefix + "appearance_min_beyond_m", &o->appearance_min_beyond_m, 0.0, 20.0, "m",
               "Appearance lip: the readings beyond must lie at least this (m) farther than the appearance lip");
  r->AddInt(prefix + "appearance_rows", &o->appearance_rows, 1, 256, "",
            "Appearance lip: this many consecutive rows differing in colour from the floor model end the floor");
  r->AddInt(prefix + "appearance_half_width_px", &o->appearance_half_width_px, 0, 64, "px",
            "Appearance lip: each colour sample is the mean of 2 x this + 1 pixels of a row (px)");
  r->AddInt(
      prefix + "appearance_model_rows", &o->appearance_model_rows, 2, 1024, "",
      "Appearance lip: floor pixels below the lip whose median colour models the floor (at least half must be found)");
  r->AddDouble(prefix + "appearance_min_delta", &o->appearance_min_delta, 0.0, 442.0, "",
               "Appearance lip: least colour difference from the floor model (BGR distance, 8-bit units) that is no "
               "longer floor");
  r->AddDouble(prefix + "appearance_sigmas", &o->appearance_sigmas, 0.0, 10.0, "",
               "Appearance lip: colour threshold in multiples of the floor model's robust spread (1.4826 x MAD) when "
               "above appearance_min_delta");
  r->AddInt(prefix + "lip_extension_px", &o->lip_extension_px, 0, 64, "px",
            "When no reading follows the last floor pixel for this many rows, the lip moves that many rows on (Kinect: "
            "4); 0 = off");
  r->AddDouble(prefix + "max_distance_m", &o->max_distance_m, 0.0, 20.0, "m",
               "Frontier lip points farther than this (m, horizontal) are ignored");
  r->AddDouble(prefix + "fit_inlier_m", &o->fit_inlier_m, 0.0, 1.0, "m",
               "Lip line fit (RANSAC in the floor's x, z): inlier band of this (m) + fit_inlier_per_m x distance");
  r->AddDouble(prefix + "fit_inlier_per_m", &o->fit_inlier_per_m, 0.0, 1.0, "",
               "Lip line fit: distance-proportional part of the inlier band (m per m of distance)");
  r->AddInt(prefix + "min_support", &o->min_support, 2, 10000, "",
            "Lip line fit: a drop-off line needs at least this many inlier lip points");
  r->AddDouble(
      prefix + "min_column_density", &o->min_column_density, 0.0, 1.0, "",
      "A lip line needs inliers in at least this fraction of the scanned columns it spans (chance alignments do not)");
  r->AddDouble(prefix + "min_length_m", &o->min_length_m, 0.0, 20.0, "m",
               "Lip line fit: shortest drop-off line (m) reported by the frontier");
  r->AddInt(prefix + "max_lines", &o->max_lines, 1, 100, "",
            "Lip line fit: most drop-off lines fitted per frame (sequential RANSAC)");
  r->AddInt(prefix + "ransac_iterations", &o->ransac_iterations, 1, 100000, "",
            "Lip line fit: RANSAC iterations spent on each drop-off line of the sequential fit");
  r->AddUInt64(prefix + "seed", &o->seed,
               "Seed of the lip line fit's RANSAC sampler (the fit is deterministic for a given seed)");
}

void RegisterOptions(const std::string& prefix, SeedLineDropOptions* o, core::OptionRegistry* r) {
  r->AddDouble(prefix + "max_slope_deg", &o->max_slope_deg, 0.0, 90.0, "deg",
               "Seed line variant: ridge segments within this angle (deg) of the image rows are drop-off candidates "
               "(seed 4.2.7)");
  r->AddInt(prefix + "band_px", &o->band_px, 1, 256, "px",
            "Seed line variant: height (rows) of the bands above and below a segment whose depths are compared");
  r->AddInt(prefix + "offset_px", &o->offset_px, 0, 256, "px",
            "Seed line variant: rows between a segment and its bands above and below");
  r->AddDouble(
      prefix + "depth_ratio", &o->depth_ratio, 1.0, 10.0, "",
      "Seed line variant: the band above must be at least this many times as deep as the band below (medians)");
  r->AddDouble(prefix + "min_depth_jump_m", &o->min_depth_jump_m, 0.0, 20.0, "m",
               "Seed line variant: the band above must also be at least this (m) deeper than the band below");
  r->AddDouble(prefix + "min_jump_fraction", &o->min_jump_fraction, 0.0, 1.0, "",
               "Seed line variant: fraction of a segment's samples that must show the depth jump");
  r->AddDouble(
      prefix + "min_ground_fraction", &o->min_ground_fraction, 0.0, 1.0, "",
      "Seed line variant: least mean share of ground-mask pixels in the band below (the seed's false-positive fix)");
  r->AddInt(prefix + "sample_step_px", &o->sample_step_px, 1, 256, "px",
            "Seed line variant: a segment is sampled every this many pixels");
}

void RegisterOptions(const std::string& prefix, SeedMaskDropOptions* o, core::OptionRegistry* r) {
  r->AddDouble(
      prefix + "max_slope_deg", &o->max_slope_deg, 0.0, 90.0, "deg",
      "Seed mask variant: lines within this angle (deg) of the image rows are drop-off candidates (seed 4.3.4)");
  r->AddInt(prefix + "band_px", &o->band_px, 1, 256, "px",
            "Seed mask variant: height (rows) of the bands above and below a line whose floor heights are tested");
  r->AddInt(prefix + "offset_px", &o->offset_px, 0, 256, "px",
            "Seed mask variant: rows between a line and its bands above and below");
  r->AddDouble(prefix + "max_below_height_m", &o->max_below_height_m, 0.0, 1.0, "m",
               "Seed mask variant: the band below a line must have a mean height within this (m) of the floor");
  r->AddBool(prefix + "require_drop_above", &o->require_drop_above,
             "Seed mask variant: the band above must lie min_drop_m below the floor or return nothing (else every wall "
             "base is a drop)");
  r->AddDouble(prefix + "min_drop_m", &o->min_drop_m, 0.0, 1.0, "m",
               "Seed mask variant: a sample shows a drop when its band above lies more than this (m) below the floor");
  r->AddDouble(prefix + "min_drop_fraction", &o->min_drop_fraction, 0.0, 1.0, "",
               "Seed mask variant: fraction of a line's samples that must show the drop (or return nothing above)");
  r->AddInt(prefix + "sample_step_px", &o->sample_step_px, 1, 256, "px",
            "Seed mask variant: a line is sampled every this many pixels for its band tests");
  RegisterOptions(prefix + "hough.", &o->hough, r);
}

void RegisterOptions(const std::string& prefix, DropOffOptions* o, core::OptionRegistry* r) {
  r->AddBool(prefix + "frontier", &o->frontier,
             "Run the frontier detector: per column, where the floor ends and readings beyond lie below it or nothing "
             "returns");
  r->AddBool(prefix + "lines", &o->lines,
             "Run the seed's stereo variant: near-horizontal ridge lines with a much deeper band above (needs the "
             "ridge lines)");
  r->AddBool(prefix + "mask", &o->mask,
             "Run the seed's Kinect variant: near-horizontal lines on the ground mask's boundary and the "
             "depth-discontinuity map");
  RegisterOptions(prefix + "frontier_options.", &o->frontier_options, r);
  RegisterOptions(prefix + "lines_options.", &o->lines_options, r);
  RegisterOptions(prefix + "mask_options.", &o->mask_options, r);
  r->AddDouble(prefix + "fuse_distance_m", &o->fuse_distance_m, 0.0, 5.0, "m",
               "Fusion: candidates join a cluster when one's midpoint lies within this (m) of the other's segment");
  r->AddDouble(prefix + "fuse_angle_deg", &o->fuse_angle_deg, 0.0, 90.0, "deg",
               "Fusion: candidates join a cluster when their directions differ by less than this (deg)");
  r->AddInt(
      prefix + "min_sources_without_frontier", &o->min_sources_without_frontier, 1, 3, "",
      "Fusion: a cluster without a frontier member needs candidates from at least this many of the three detectors");
  r->AddBool(prefix + "require_frontier", &o->require_frontier,
             "Keep only clusters with a frontier member (the seed's variants judge one depth map, no independent "
             "evidence); stereo preset: on");
  r->AddDouble(prefix + "max_distance_m", &o->max_distance_m, 0.0, 20.0, "m",
               "Report drop-offs only this close (m, horizontal): far lips carry large depth errors and the scoring "
               "stops at 4 m");
}

}  // namespace wheelsight::detect
