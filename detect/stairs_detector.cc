#include "detect/stairs_detector.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "core/check.h"
#include "core/options.h"
#include "core/statistics.h"

namespace wheelsight::detect {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using core::Fail;
using core::Median;

struct Sample {
  double x, z, h;
  double nx = 0, nz = 0;  // vertical samples: the unit horizontal normal
};

bool PointAt(const cv::Mat& pts, int v, int u, Eigen::Vector3d* p) {
  const cv::Vec3f& q = pts.at<cv::Vec3f>(v, u);
  if (std::isnan(q[1])) return false;
  *p = Eigen::Vector3d(q[0], q[1], q[2]);
  return true;
}

// Least squares rise through the origin: levels L_k ~ k * rise.
double FitRise(const std::vector<double>& levels) {
  double num = 0, den = 0;
  for (size_t k = 0; k < levels.size(); ++k) num += (k + 1) * levels[k], den += (k + 1) * (k + 1);
  return num / den;
}

// Surface samples every stride_px (within max_height_m and max_distance_m):
// the normal from the four neighbours probe_px away (all measured, none
// farther than the neighbour gap); near-horizontal ones (treads) into
// *horizontal, near-vertical ones (risers, walls) into *vertical.
void NormalSamples(const StairsInput& in, const GeometricStairsOptions& o, std::vector<Sample>* horizontal,
                   std::vector<Sample>* vertical) {
  const cv::Mat& pts = in.points_in_floor;
  const int rows = pts.rows, cols = pts.cols, p = o.probe_px;
  const double cos_h = std::cos(o.horizontal_max_tilt_deg * M_PI / 180.0);
  const double sin_v = std::sin(o.vertical_max_tilt_deg * M_PI / 180.0);
  for (int v = p; v < rows - p; v += o.stride_px) {
    for (int u = p; u < cols - p; u += o.stride_px) {
      Eigen::Vector3d c, l, r, t, b;
      if (!PointAt(pts, v, u, &c)) continue;
      if (c.y() < 0.02 || c.y() > o.max_height_m || std::hypot(c.x(), c.z()) > o.max_distance_m) continue;
      if (!PointAt(pts, v, u - p, &l) || !PointAt(pts, v, u + p, &r) || !PointAt(pts, v - p, u, &t) ||
          !PointAt(pts, v + p, u, &b))
        continue;
      const double z = in.depth_m.at<float>(v, u);
      const double gap = o.max_neighbour_gap_m + o.neighbour_gap_per_m * z;
      if ((l - c).norm() > gap || (r - c).norm() > gap || (t - c).norm() > gap || (b - c).norm() > gap) continue;
      const Eigen::Vector3d n = (r - l).cross(b - t);
      const double len = n.norm();
      if (len < 1e-12) continue;
      const double ny = std::abs(n.y()) / len;
      if (ny >= cos_h) horizontal->push_back({c.x(), c.z(), c.y()});
      else if (ny <= sin_v) {
        const double nh = std::hypot(n.x(), n.z());
        vertical->push_back({c.x(), c.z(), c.y(), n.x() / nh, n.z() / nh});
      }
    }
  }
}

// The height levels of the horizontal samples: peaks of their height
// histogram (level_bin_m bins, smoothed 1-2-1) with min_level_samples,
// each the mean height of the samples within level_tolerance_m of the bin
// centre; ascending.
std::vector<double> TreadLevels(const std::vector<Sample>& horizontal, const GeometricStairsOptions& o) {
  const int bins = static_cast<int>(std::ceil(o.max_height_m / o.level_bin_m)) + 1;
  std::vector<double> hist(bins, 0.0), smooth(bins, 0.0);
  for (const Sample& s : horizontal) hist[std::min(bins - 1, static_cast<int>(s.h / o.level_bin_m))] += 1.0;
  for (int i = 0; i < bins; ++i) {
    smooth[i] = 2 * hist[i] + (i > 0 ? hist[i - 1] : 0) + (i + 1 < bins ? hist[i + 1] : 0);
  }
  std::vector<double> levels;
  for (int i = 0; i < bins; ++i) {
    if (smooth[i] < o.min_level_samples) continue;
    if ((i > 0 && smooth[i - 1] > smooth[i]) || (i + 1 < bins && smooth[i + 1] >= smooth[i])) continue;
    double sum = 0, n = 0;
    for (const Sample& s : horizontal) {
      if (std::abs(s.h - (i + 0.5) * o.level_bin_m) <= o.level_tolerance_m) sum += s.h, n += 1;
    }
    if (n >= o.min_level_samples) levels.push_back(sum / n);
  }
  return levels;
}

// The first-riser candidates: the vertical samples in the band just above
// the floor that any first riser covers (below min_rise_m), as floor points;
// at most max_riser_points of them, evenly spread (RANSAC cost grows with
// the points).
std::vector<FloorPoint2> FirstRiserPoints(const std::vector<Sample>& vertical, const GeometricStairsOptions& o) {
  std::vector<FloorPoint2> low;
  for (const Sample& s : vertical) {
    if (s.h > 0.02 && s.h < o.min_rise_m - 0.02) low.push_back({s.x, s.z, 0});
  }
  if (static_cast<int>(low.size()) > o.max_riser_points) {
    std::vector<FloorPoint2> kept;
    const double every = static_cast<double>(low.size()) / o.max_riser_points;
    for (int i = 0; i < o.max_riser_points; ++i) kept.push_back(low[static_cast<size_t>(i * every)]);
    low.swap(kept);
  }
  return low;
}

// A first-riser line on the floor: its direction (a to b) and its normal
// pointing away from the camera.
struct RiserLine {
  Eigen::Vector2d a, dir, nrm;
  double length = 0;
};

// The samples in front of a riser line's extent (10 cm margin) as (offset
// beyond the line, height): the vertical ones facing the line's way (within
// riser_facing_max_deg) into *vert, the horizontal ones into *hori.
void SamplesAlongRiser(const RiserLine& line, const std::vector<Sample>& vertical, const std::vector<Sample>& horizontal,
                       const GeometricStairsOptions& o, std::vector<std::pair<double, double>>* vert,
                       std::vector<std::pair<double, double>>* hori) {
  const Eigen::Vector2d& dir = line.dir;
  const Eigen::Vector2d& nrm = line.nrm;
  const double lo = -0.1, hi = line.length + 0.1;
  // Only surfaces parallel to the riser: a side wall or a box side at the
  // riser's end faces 90 deg away and goes on up (it made the riser's top
  // read high on stairs as wide as their corridor).
  const double cos_facing = std::cos(o.riser_facing_max_deg * M_PI / 180.0);
  for (const Sample& s : vertical) {
    if (std::abs(s.nx * nrm.x() + s.nz * nrm.y()) < cos_facing) continue;
    const Eigen::Vector2d r = Eigen::Vector2d(s.x, s.z) - line.a;
    const double along = dir.dot(r);
    if (along >= lo && along <= hi) vert->emplace_back(nrm.dot(r), s.h);
  }
  for (const Sample& s : horizontal) {
    const Eigen::Vector2d r = Eigen::Vector2d(s.x, s.z) - line.a;
    const double along = dir.dot(r);
    if (along >= lo && along <= hi) hori->emplace_back(nrm.dot(r), s.h);
  }
}

// Risers from the (offset, height) vertical samples: riser k stands at
// offset o_k (0 for the first), from the top of riser k-1 to its own top
// t_k, and must END there (a wall or box face goes on up); the rises agree.
// Their offsets into *riser_offsets, their tops into *riser_tops.
void FollowRisers(const std::vector<std::pair<double, double>>& vert, const GeometricStairsOptions& o,
                  std::vector<double>* riser_offsets, std::vector<double>* riser_tops) {
  double bottom = 0.0, prev_offset = 0.0;
  for (int k = 0; k < 30; ++k) {
    double offset_k = 0.0;
    if (k > 0) {
      std::vector<double> offs;
      for (const auto& [off, h] : vert) {
        if (h > bottom + 0.02 && h < bottom + o.min_rise_m - 0.02 && off > prev_offset + o.min_run_m &&
            off < prev_offset + o.max_run_m)
          offs.push_back(off);
      }
      if (static_cast<int>(offs.size()) < o.min_riser_support / 2) break;
      offset_k = Median(&offs);
    }
    std::vector<double> hs;
    int above = 0;
    for (const auto& [off, h] : vert) {
      if (std::abs(off - offset_k) > o.riser_inlier_m + 0.01 * std::abs(offset_k)) continue;
      if (h > bottom + 0.02 && h < bottom + o.max_rise_m + 0.1) hs.push_back(h);
    }
    if (static_cast<int>(hs.size()) < o.min_riser_support / 2) break;
    std::sort(hs.begin(), hs.end());
    const double top = hs[hs.size() - 1 - hs.size() / 20];
    for (const auto& [off, h] : vert) {
      if (std::abs(off - offset_k) <= o.riser_inlier_m + 0.01 * std::abs(offset_k) && h > top + 0.03 && h < top + 0.3)
        ++above;
    }
    const double rise = top - bottom;
    if (rise < o.min_rise_m - o.level_tolerance_m || rise > o.max_rise_m + o.level_tolerance_m) break;
    if (above > o.max_riser_overrun_fraction * hs.size()) break;
    // The first riser's top is measured low (no normals within probe_px of
    // the nosing); differences of tops from the second riser on are not.
    if (riser_tops->size() == 1 && std::abs(rise - (*riser_tops)[0]) > 2.0 * o.level_tolerance_m) break;
    if (riser_tops->size() >= 2 && std::abs(rise - ((*riser_tops)[1] - (*riser_tops)[0])) > o.level_tolerance_m) break;
    riser_offsets->push_back(offset_k);
    riser_tops->push_back(top);
    bottom = top, prev_offset = offset_k;
  }
}

// The treads beyond a riser line at the chain's levels, each farther than the
// last by a run in range: their median offsets (as many as consecutive levels found).
std::vector<double> FollowTreads(const std::vector<std::pair<double, double>>& hori, const std::vector<double>& levels,
                                 const GeometricStairsOptions& o) {
  std::vector<double> tread_offsets;
  for (size_t k = 0; k < levels.size(); ++k) {
    std::vector<double> offs;
    for (const auto& [off, h] : hori) {
      if (std::abs(h - levels[k]) <= o.level_tolerance_m) offs.push_back(off);
    }
    if (static_cast<int>(offs.size()) < o.min_level_samples / 2) break;
    const double m = Median(&offs);
    const double prev = tread_offsets.empty() ? 0.0 : tread_offsets.back();
    const double step = m - prev;
    if (step < (tread_offsets.empty() ? 0.0 : o.min_run_m) || step > o.max_run_m) break;
    tread_offsets.push_back(m);
  }
  return tread_offsets;
}

// A first-riser line fit keeps only its stretch that ends at a step's top.
// Stairs that rise from an opening in a wall have their first riser flush
// with the wall on either side: the line fit of the low vertical samples
// runs on along the wall, and the wall's samples going on up would read as
// the riser overrunning its top (FollowRisers) and the reported segment
// would span the wall. Along the line in bins of bin_m, a bin is wall when
// its samples above max_rise_m + 0.05 (up to 0.35 m more) number at least
// half of those in the riser band (0.02 m to min_rise_m - 0.02 m); the
// longest run of non-wall bins with riser samples (gaps of one empty bin
// bridged) is the riser. nullopt when no run is min_riser_length_m long.
std::optional<FloorLineFit> TrimRiserToItsTop(const FloorLineFit& fit, const std::vector<Sample>& vertical,
                                              const GeometricStairsOptions& o) {
  constexpr double kBinM = 0.1;
  const Eigen::Vector2d dir = (fit.b - fit.a).normalized(), nrm(-dir.y(), dir.x());
  const double length = (fit.b - fit.a).norm();
  const double margin = 0.5;  // look past the fit's ends: it may stop short of the wall's far end
  const int bins = static_cast<int>(std::ceil((length + 2 * margin) / kBinM));
  std::vector<int> riser(static_cast<size_t>(bins), 0), wall(static_cast<size_t>(bins), 0);
  std::vector<double> lo(static_cast<size_t>(bins), 1e9), hi(static_cast<size_t>(bins), -1e9);
  const double cos_facing = std::cos(o.riser_facing_max_deg * M_PI / 180.0);
  for (const Sample& s : vertical) {
    if (std::abs(s.nx * nrm.x() + s.nz * nrm.y()) < cos_facing) continue;
    const Eigen::Vector2d r = Eigen::Vector2d(s.x, s.z) - fit.a;
    if (std::abs(nrm.dot(r)) > o.riser_inlier_m) continue;
    const double along = dir.dot(r);
    const int bin = static_cast<int>(std::floor((along + margin) / kBinM));
    if (bin < 0 || bin >= bins) continue;
    if (s.h > 0.02 && s.h < o.min_rise_m - 0.02) {
      ++riser[static_cast<size_t>(bin)];
      lo[static_cast<size_t>(bin)] = std::min(lo[static_cast<size_t>(bin)], along);
      hi[static_cast<size_t>(bin)] = std::max(hi[static_cast<size_t>(bin)], along);
    } else if (s.h > o.max_rise_m + 0.05 && s.h < o.max_rise_m + 0.4) {
      ++wall[static_cast<size_t>(bin)];
    }
  }
  int best_start = -1, best_end = -1, start = -1, last = -1, gap = 0;
  auto close_run = [&] {
    if (start >= 0 && (best_start < 0 || hi[static_cast<size_t>(last)] - lo[static_cast<size_t>(start)] >
                                              hi[static_cast<size_t>(best_end)] - lo[static_cast<size_t>(best_start)])) {
      best_start = start, best_end = last;
    }
    start = -1, gap = 0;
  };
  for (int b = 0; b < bins; ++b) {
    const size_t i = static_cast<size_t>(b);
    const bool is_wall = wall[i] >= 2 && 2 * wall[i] >= riser[i];
    if (is_wall) {
      close_run();
    } else if (riser[i] > 0) {
      if (start < 0) start = b;
      last = b, gap = 0;
    } else if (start >= 0 && ++gap > 1) {
      close_run();
    }
  }
  close_run();
  if (best_start < 0) return std::nullopt;
  const double a = lo[static_cast<size_t>(best_start)], b = hi[static_cast<size_t>(best_end)];
  if (b - a < o.min_riser_length_m) return std::nullopt;
  FloorLineFit trimmed = fit;
  trimmed.a = fit.a + a * dir;
  trimmed.b = fit.a + b * dir;
  return trimmed;
}

// The stairs a riser fit stands for: its risers and treads followed; nullopt
// when the line is seen at grazing incidence (a side wall) or fewer than
// min_levels steps are found. `chain`: the tread levels (LongestLevelChain).
std::optional<StairsUp> StairsAtRiser(const FloorLineFit& fit, const std::vector<double>& chain,
                                      const std::vector<Sample>& vertical, const std::vector<Sample>& horizontal,
                                      const GeometricStairsOptions& o) {
  RiserLine line;
  line.a = fit.a;
  line.dir = (fit.b - fit.a).normalized();
  line.nrm = Eigen::Vector2d(-line.dir.y(), line.dir.x());
  const Eigen::Vector2d mid = 0.5 * (fit.a + fit.b);
  if (line.nrm.dot(mid) < 0) line.nrm = -line.nrm;  // pointing away from the camera
  // A riser faces the camera; a side wall is seen at grazing incidence.
  if (line.nrm.dot(mid.normalized()) < std::cos(o.max_riser_view_angle_deg * M_PI / 180.0)) return std::nullopt;
  line.length = (fit.b - fit.a).norm();
  std::vector<std::pair<double, double>> vert, hori;
  SamplesAlongRiser(line, vertical, horizontal, o, &vert, &hori);
  std::vector<double> riser_offsets, riser_tops;
  FollowRisers(vert, o, &riser_offsets, &riser_tops);
  if (riser_offsets.empty()) return std::nullopt;
  const std::vector<double> tread_offsets = FollowTreads(hori, chain, o);
  std::vector<double> levels_used(chain.begin(), chain.begin() + tread_offsets.size());
  // The first tread must agree with the first riser's top. That top reads
  // low (no normals within probe_px of the nosing, and stereo's correlation
  // window rounds the nosing off), so as for the second riser's rise above
  // it may lie up to 2 level tolerances below the tread, 1 above: stereo at
  // 3.3-4.0 m reads it 0.04-0.05 m low on 0.17 m stairs whose treads sit
  // at the right levels, and the second riser was often lost there.
  if (!levels_used.empty()) {
    const double riser_low_by = levels_used[0] - riser_tops[0];
    if (riser_low_by > 2.0 * o.level_tolerance_m || riser_low_by < -o.level_tolerance_m) levels_used.clear();
  }
  const int steps = std::max(static_cast<int>(levels_used.size()), static_cast<int>(riser_offsets.size()));
  if (steps < o.min_levels) return std::nullopt;
  StairsUp stairs;
  stairs.segment.a_in_floor = Eigen::Vector3d(fit.a.x(), 0.0, fit.a.y());
  stairs.segment.b_in_floor = Eigen::Vector3d(fit.b.x(), 0.0, fit.b.y());
  stairs.distance_m = HorizontalDistanceToSegment(stairs.segment);
  stairs.steps = steps;
  if (levels_used.size() >= 2 || riser_tops.size() < 2) {
    stairs.rise_m = levels_used.empty() ? riser_tops[0] : FitRise(levels_used);
  } else {
    stairs.rise_m = (riser_tops.back() - riser_tops[0]) / (riser_tops.size() - 1);
  }
  const std::vector<double>& offs = riser_offsets.size() >= 2 ? riser_offsets : tread_offsets;
  double num = 0, den = 0;
  for (size_t k = 0; k < offs.size(); ++k) num += k * (offs[k] - offs[0]), den += k * k;
  if (den > 0) stairs.run_m = num / den;
  return stairs;
}

std::vector<StairsUp> Geometric(const StairsInput& in, const GeometricStairsOptions& o, std::vector<double>* levels_out) {
  std::vector<Sample> horizontal, vertical;
  NormalSamples(in, o, &horizontal, &vertical);
  const std::vector<double> levels = TreadLevels(horizontal, o);
  if (levels_out) *levels_out = levels;
  // The longest chain of tread levels k * rise (may be empty: far away the
  // Kinect resolves the risers facing it but hardly any tread).
  const std::vector<double> best = internal::LongestLevelChain(levels, o);
  // First-riser candidates: lines of the vertical samples just above the floor.
  const std::vector<FloorLineFit> fits =
      FitFloorLines(FirstRiserPoints(vertical, o), o.riser_inlier_m, 0.005, o.min_riser_support, o.min_riser_length_m,
                    o.max_riser_candidates, o.ransac_iterations, o.seed);
  for (const FloorLineFit& fit : fits) {
    const std::optional<FloorLineFit> riser = TrimRiserToItsTop(fit, vertical, o);
    if (!riser) continue;
    if (std::optional<StairsUp> stairs = StairsAtRiser(*riser, best, vertical, horizontal, o)) return {*stairs};
  }
  return {};
}

// ---- the seed's parallel-line algorithm ------------------------------------------

struct LineInfo {
  LineSegment2 s;        // a = left end
  double mid_y = 0, depth = 0;
  bool start = false;
};

double BandStat(const cv::Mat& img, int u, int v0, int v1, bool mean_of_mask, int* n_out) {
  std::vector<double> vals;
  v0 = std::max(0, v0), v1 = std::min(img.rows - 1, v1);
  double sum = 0;
  int n = 0;
  for (int v = v0; v <= v1; ++v) {
    if (mean_of_mask) {
      sum += img.at<uint8_t>(v, u) ? 1.0 : 0.0, ++n;
    } else {
      const float z = img.at<float>(v, u);
      if (z > 0) vals.push_back(z);
    }
  }
  if (mean_of_mask) {
    if (n_out) *n_out = n;
    return n ? sum / n : kNaN;
  }
  if (n_out) *n_out = static_cast<int>(vals.size());
  return Median(&vals);
}

std::vector<StairsUp> Lines(const StairsInput& in, const LineStairsOptions& o,
                            std::vector<std::vector<LineSegment2>>* groups) {
  std::vector<LineInfo> infos;
  const cv::Size size = in.depth_m.size();
  for (LineSegment2 s : in.ridge_lines) {
    if (s.AngleToHorizontalDeg() > o.max_slope_deg) continue;
    if (s.a.x > s.b.x) std::swap(s.a, s.b);
    const std::vector<cv::Point> samples = SamplePixels(s, 4.0, size);
    if (samples.size() < 3) continue;
    std::vector<double> above, below, depth;
    double ga = 0, gb = 0;
    for (const cv::Point& p : samples) {
      int na = 0, nb = 0;
      const double za = BandStat(in.depth_m, p.x, p.y - o.offset_px - o.band_px, p.y - o.offset_px, false, &na);
      const double zb = BandStat(in.depth_m, p.x, p.y + o.offset_px, p.y + o.offset_px + o.band_px, false, &nb);
      if (na) above.push_back(za);
      if (nb) below.push_back(zb);
      if (na && nb) depth.push_back(0.5 * (za + zb));
      ga += BandStat(in.ground_mask, p.x, p.y - o.offset_px - o.band_px, p.y - o.offset_px, true, nullptr);
      gb += BandStat(in.ground_mask, p.x, p.y + o.offset_px, p.y + o.offset_px + o.band_px, true, nullptr);
    }
    ga /= samples.size(), gb /= samples.size();
    if (above.empty() || below.empty() || depth.empty()) continue;
    const double za = Median(&above), zb = Median(&below);
    if (std::abs(za - zb) > o.max_depth_jump_m) continue;          // a large depth change: not a stair edge
    if (ga >= o.ground_fraction && gb >= o.ground_fraction) continue;  // floor texture
    LineInfo info;
    info.s = s;
    info.mid_y = 0.5 * (s.a.y + s.b.y);
    info.depth = Median(&depth);
    info.start = gb >= o.ground_fraction && ga < 1.0 - o.ground_fraction;
    infos.push_back(info);
  }
  std::sort(infos.begin(), infos.end(), [](const LineInfo& a, const LineInfo& b) { return a.mid_y > b.mid_y; });
  std::vector<StairsUp> out;
  std::vector<char> used(infos.size(), 0);
  for (size_t i = 0; i < infos.size(); ++i) {
    if (!infos[i].start || used[i]) continue;
    std::vector<size_t> chain{i};
    for (size_t j = i + 1; j < infos.size(); ++j) {
      const LineInfo& prev = infos[chain.back()];
      const LineInfo& l = infos[j];
      if (l.mid_y >= prev.mid_y) continue;
      if (prev.mid_y - l.mid_y > o.max_vertical_gap_px) break;
      const double tol = std::max(o.endpoint_tolerance_px, o.endpoint_tolerance_fraction * prev.s.LengthPx());
      // The seed's fix: compare with the adjacent (previous accepted) segment.
      if (std::abs(l.s.a.x - prev.s.a.x) > tol || std::abs(l.s.b.x - prev.s.b.x) > tol) continue;
      if (l.depth < prev.depth + o.min_depth_step_m) continue;
      chain.push_back(j);
    }
    if (static_cast<int>(chain.size()) < o.min_lines) continue;
    // The starting line's floor points (just below it) give the segment.
    const LineSegment2& s = infos[i].s;
    std::vector<Eigen::Vector2d> ends;
    for (const cv::Point2f& e : {s.a, s.b}) {
      const int u = std::clamp(static_cast<int>(std::lround(e.x)), 0, size.width - 1);
      for (int v = static_cast<int>(std::lround(e.y)) + 1; v < std::min(size.height, static_cast<int>(e.y) + 10); ++v) {
        const cv::Vec3f& q = in.points_in_floor.at<cv::Vec3f>(v, u);
        if (!std::isnan(q[1])) {
          ends.emplace_back(q[0], q[2]);
          break;
        }
      }
    }
    if (ends.size() != 2) continue;
    StairsUp st;
    st.segment.a_in_floor = Eigen::Vector3d(ends[0].x(), 0, ends[0].y());
    st.segment.b_in_floor = Eigen::Vector3d(ends[1].x(), 0, ends[1].y());
    st.distance_m = HorizontalDistanceToSegment(st.segment);
    st.steps = static_cast<int>(chain.size()) - 1;
    out.push_back(st);
    std::vector<LineSegment2> g;
    for (size_t k : chain) used[k] = 1, g.push_back(infos[k].s);
    if (groups) groups->push_back(g);
  }
  return out;
}

bool Close(const Segment3& a, const Segment3& b, double distance_m) {
  const Eigen::Vector3d ma = 0.5 * (a.a_in_floor + a.b_in_floor), mb = 0.5 * (b.a_in_floor + b.b_in_floor);
  return std::hypot(ma.x() - mb.x(), ma.z() - mb.z()) < distance_m;
}

}  // namespace

namespace internal {

std::vector<double> LongestLevelChain(const std::vector<double>& levels, const GeometricStairsOptions& o) {
  std::vector<double> best;
  for (double first : levels) {
    if (first < o.min_rise_m || first > o.max_rise_m) continue;
    std::vector<double> chain{first};
    for (int k = 2;; ++k) {
      const double rise = FitRise(chain);
      double found = kNaN;
      for (double l : levels) {
        if (std::abs(l - k * rise) <= o.level_tolerance_m) found = l;
      }
      if (std::isnan(found)) break;
      chain.push_back(found);
    }
    if (chain.size() > best.size()) best = chain;
  }
  return best;
}

}  // namespace internal

const char* ToString(StairsMethod method) {
  switch (method) {
    case StairsMethod::kGeometric: return "geometric";
    case StairsMethod::kLines: return "lines";
    case StairsMethod::kBoth: return "both";
  }
  return "?";
}

StairsMethod StairsMethodFromString(const std::string& name, const std::string& where) {
  if (name == "geometric") return StairsMethod::kGeometric;
  if (name == "lines") return StairsMethod::kLines;
  if (name == "both") return StairsMethod::kBoth;
  core::ThrowInputError(where, "unknown stairs method '" + name + "' (geometric, lines, both)");
}

bool GeometricStairsOptions::Check(std::string* why) const {
  if (stride_px < 1 || probe_px < 1) return Fail(why, "stairs_up.geometric stride_px and probe_px must be >= 1");
  if (!(max_neighbour_gap_m > 0 && horizontal_max_tilt_deg > 0 && vertical_max_tilt_deg > 0))
    return Fail(why, "stairs_up.geometric gap and tilts must be > 0");
  if (!(min_rise_m > 0 && max_rise_m > min_rise_m)) return Fail(why, "stairs_up.geometric needs 0 < min_rise_m < max_rise_m");
  if (!(level_tolerance_m > 0 && level_bin_m > 0 && min_level_samples >= 1 && min_levels >= 1))
    return Fail(why, "stairs_up.geometric level options out of range");
  if (!(min_run_m >= 0 && max_run_m > min_run_m)) return Fail(why, "stairs_up.geometric needs 0 <= min_run_m < max_run_m");
  if (!(riser_inlier_m > 0 && min_riser_support >= 2 && min_riser_length_m >= 0 && ransac_iterations >= 1 &&
        max_riser_candidates >= 1 && max_riser_points >= min_riser_support && max_riser_view_angle_deg > 0 && max_riser_view_angle_deg <= 90 &&
        riser_facing_max_deg > 0 && riser_facing_max_deg < 90 &&
        max_riser_overrun_fraction >= 0))
    return Fail(why, "stairs_up.geometric riser fit options out of range");
  if (!(max_distance_m > 0 && max_height_m > max_rise_m)) return Fail(why, "stairs_up.geometric extent out of range");
  return true;
}

bool LineStairsOptions::Check(std::string* why) const {
  if (!(max_slope_deg >= 0 && max_slope_deg <= 90)) return Fail(why, "stairs_up.lines.max_slope_deg in [0, 90]");
  if (band_px < 1 || offset_px < 0) return Fail(why, "stairs_up.lines band/offset out of range");
  if (!(max_depth_jump_m > 0 && ground_fraction > 0 && ground_fraction <= 1))
    return Fail(why, "stairs_up.lines depth jump > 0, ground fraction in (0, 1]");
  if (!(endpoint_tolerance_px >= 0 && endpoint_tolerance_fraction >= 0 && max_vertical_gap_px > 0 &&
        min_depth_step_m >= 0 && min_lines >= 2))
    return Fail(why, "stairs_up.lines chain options out of range");
  return true;
}

bool StairsOptions::Check(std::string* why) const { return geometric.Check(why) && lines.Check(why); }

StairsResult DetectStairsUp(const StairsInput& input, const StairsOptions& options) {
  WS_CHECK(input.points_in_floor.type() == CV_32FC3 && input.depth_m.type() == CV_32F, "stairs input types");
  StairsResult result;
  if (options.method != StairsMethod::kLines) {
    result.geometric = Geometric(input, options.geometric, &result.levels_m);
  }
  if (options.method != StairsMethod::kGeometric && !input.ground_mask.empty()) {
    result.lines = Lines(input, options.lines, &result.line_groups);
  }
  switch (options.method) {
    case StairsMethod::kGeometric: result.stairs = result.geometric; break;
    case StairsMethod::kLines: result.stairs = result.lines; break;
    case StairsMethod::kBoth:
      for (const StairsUp& g : result.geometric) {
        for (const StairsUp& l : result.lines) {
          if (Close(g.segment, l.segment, 0.35)) {
            result.stairs.push_back(g);
            break;
          }
        }
      }
      break;
  }
  return result;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, GeometricStairsOptions* o, core::OptionRegistry* r) {
  r->AddInt(prefix + "stride_px", &o->stride_px, 1, 64, "px",
            "Geometric stairs: surface normals are computed on every n-th pixel (px) in u and v");
  r->AddInt(prefix + "probe_px", &o->probe_px, 1, 64, "px",
            "Geometric stairs: each normal comes from the four neighbours this many pixels away");
  r->AddDouble(prefix + "max_neighbour_gap_m", &o->max_neighbour_gap_m, 0.0, 2.0, "m",
               "Neighbours farther (3D) than this (m) + neighbour_gap_per_m x depth from a pixel lie across an edge: "
               "no normal there");
  r->AddDouble(
      prefix + "neighbour_gap_per_m", &o->neighbour_gap_per_m, 0.0, 1.0, "",
      "Depth-proportional part of the neighbour gap (m per m of depth), for treads seen at grazing incidence far away");
  r->AddDouble(prefix + "horizontal_max_tilt_deg", &o->horizontal_max_tilt_deg, 0.0, 90.0, "deg",
               "A sample is horizontal (a tread) when its normal lies within this angle (deg) of up");
  r->AddDouble(prefix + "vertical_max_tilt_deg", &o->vertical_max_tilt_deg, 0.0, 90.0, "deg",
               "A sample is vertical (a riser) when its normal lies within this angle (deg) of level");
  r->AddDouble(prefix + "min_rise_m", &o->min_rise_m, 0.0, 1.0, "m",
               "Smallest rise (m) of a step; building codes span about 0.10-0.22 m");
  r->AddDouble(prefix + "max_rise_m", &o->max_rise_m, 0.0, 1.0, "m",
               "Largest rise (m) of a step; building codes span about 0.10-0.22 m");
  r->AddDouble(prefix + "level_tolerance_m", &o->level_tolerance_m, 0.0, 0.5, "m",
               "Tread level k must lie within this (m) of k x rise; also the tolerance of the riser tops");
  r->AddDouble(prefix + "level_bin_m", &o->level_bin_m, 0.0, 0.1, "m",
               "Bin width (m) of the histogram of tread heights in which the levels are found");
  r->AddInt(prefix + "min_level_samples", &o->min_level_samples, 1, 100000, "",
            "Horizontal samples a tread level needs in the height histogram (half as many to place a tread)");
  r->AddInt(prefix + "min_levels", &o->min_levels, 1, 100, "",
            "Steps (treads or risers) a staircase needs; 2: a single step up is a curb, an obstacle");
  r->AddDouble(prefix + "min_run_m", &o->min_run_m, 0.0, 2.0, "m",
               "Each riser and tread must lie at least this much (m) beyond the previous one (the step's run)");
  r->AddDouble(prefix + "max_run_m", &o->max_run_m, 0.0, 2.0, "m",
               "Each riser and tread may lie at most this much (m) beyond the previous one (the step's run)");
  r->AddDouble(
      prefix + "riser_inlier_m", &o->riser_inlier_m, 0.0, 0.5, "m",
      "Riser line fit (RANSAC in the floor's x, z) of the vertical samples just above the floor: inlier band (m)");
  r->AddInt(
      prefix + "min_riser_support", &o->min_riser_support, 2, 100000, "",
      "Riser line fit: a first-riser line needs at least this many inlier samples (each further riser half as many)");
  r->AddDouble(prefix + "min_riser_length_m", &o->min_riser_length_m, 0.0, 10.0, "m",
               "Riser line fit: shortest first-riser line (m); its bottom line is the reported stairs segment");
  r->AddInt(prefix + "max_riser_candidates", &o->max_riser_candidates, 1, 100, "",
            "Riser line fit: most candidate first-riser lines, each tried in turn");
  r->AddInt(
      prefix + "max_riser_points", &o->max_riser_points, 2, 100000, "",
      "Riser line fit: at most this many vertical samples, evenly thinned (RANSAC cost); at least min_riser_support");
  r->AddDouble(prefix + "max_riser_view_angle_deg", &o->max_riser_view_angle_deg, 0.0, 90.0, "deg",
               "A riser faces the camera: its normal within this (deg) of the line of sight (side walls are seen at "
               "grazing incidence)");
  r->AddDouble(prefix + "riser_facing_max_deg", &o->riser_facing_max_deg, 0.0, 90.0, "deg",
               "Samples of a riser: vertical samples whose normal lies within this (deg) of the riser line's normal");
  r->AddDouble(
      prefix + "max_riser_overrun_fraction", &o->max_riser_overrun_fraction, 0.0, 10.0, "",
      "A riser must end at its top: vertical samples up to 0.3 m above it may number at most this share of its own");
  r->AddInt(prefix + "ransac_iterations", &o->ransac_iterations, 1, 100000, "",
            "Riser line fit: RANSAC iterations spent on each candidate first-riser line");
  r->AddUInt64(prefix + "seed", &o->seed,
               "Seed of the riser line fit's RANSAC sampler (the fit is deterministic for a given seed)");
  r->AddDouble(prefix + "max_distance_m", &o->max_distance_m, 0.0, 20.0, "m",
               "Geometric stairs: only points this close (m, horizontal) are sampled");
  r->AddDouble(
      prefix + "max_height_m", &o->max_height_m, 0.0, 5.0, "m",
      "Geometric stairs: only points up to this height (m) above the floor are sampled; must exceed max_rise_m");
}

void RegisterOptions(const std::string& prefix, LineStairsOptions* o, core::OptionRegistry* r) {
  r->AddDouble(prefix + "max_slope_deg", &o->max_slope_deg, 0.0, 90.0, "deg",
               "Seed line stairs: ridge segments within this angle (deg) of the image rows are step-edge candidates "
               "(seed 4.2.8)");
  r->AddInt(prefix + "band_px", &o->band_px, 1, 256, "px",
            "Seed line stairs: height (rows) of the bands above and below a segment for its depth and ground tests");
  r->AddInt(prefix + "offset_px", &o->offset_px, 0, 256, "px",
            "Seed line stairs: rows between a segment and its bands above and below");
  r->AddDouble(prefix + "max_depth_jump_m", &o->max_depth_jump_m, 0.0, 20.0, "m",
               "Seed line stairs: segments whose bands differ in depth by more than this (m) are removed (\"large "
               "change in depth\")");
  r->AddDouble(prefix + "ground_fraction", &o->ground_fraction, 0.0, 1.0, "",
               "Seed line stairs: ground share marking a band as floor; floor on both sides is texture, floor only "
               "below a start");
  r->AddDouble(prefix + "endpoint_tolerance_px", &o->endpoint_tolerance_px, 0.0, 4096.0, "px",
               "Seed line stairs: adjacent segments' endpoints lie within max(this in px, endpoint_tolerance_fraction "
               "x length)");
  r->AddDouble(prefix + "endpoint_tolerance_fraction", &o->endpoint_tolerance_fraction, 0.0, 1.0, "",
               "Seed line stairs: endpoint tolerance as a fraction of the adjacent segment's length, if above "
               "endpoint_tolerance_px");
  r->AddDouble(prefix + "max_vertical_gap_px", &o->max_vertical_gap_px, 0.0, 4096.0, "px",
               "Seed line stairs: most rows (px) between adjacent segments of one staircase");
  r->AddDouble(prefix + "min_depth_step_m", &o->min_depth_step_m, 0.0, 2.0, "m",
               "Seed line stairs: each next segment up must lie at least this much (m) deeper than the previous one");
  r->AddInt(prefix + "min_lines", &o->min_lines, 2, 100, "",
            "Seed line stairs: lines a staircase needs, the starting line at the ground's edge included");
}

void RegisterOptions(const std::string& prefix, StairsOptions* o, core::OptionRegistry* r) {
  r->AddEnum<StairsMethod>(
      prefix + "method", &o->method,
      {{"geometric", StairsMethod::kGeometric}, {"lines", StairsMethod::kLines}, {"both", StairsMethod::kBoth}},
      "Stairs detector: geometric (risers and treads from normals), the seed's parallel lines, or both (geometric "
      "confirmed by lines)");
  RegisterOptions(prefix + "geometric.", &o->geometric, r);
  RegisterOptions(prefix + "lines.", &o->lines, r);
}

}  // namespace wheelsight::detect
