#include "detect/door_detector.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/check.h"
#include "core/options.h"
#include "core/statistics.h"

namespace wheelsight::detect {
namespace {

using core::Fail;
using core::Median;

double TiltFromVerticalDeg(const LineSegment2& s) { return 90.0 - s.AngleToHorizontalDeg(); }

// Unit direction pointing down the image (dy >= 0).
cv::Point2d DownDir(const LineSegment2& s) {
  cv::Point2d d(s.b.x - s.a.x, s.b.y - s.a.y);
  if (d.y < 0) d = -d;
  const double n = std::hypot(d.x, d.y);
  return n > 0 ? d / n : cv::Point2d(0, 1);
}

double PerpDistance(const LineSegment2& line, const cv::Point2d& p) {
  const cv::Point2d d = DownDir(line);
  const cv::Point2d r(p.x - line.a.x, p.y - line.a.y);
  return std::abs(r.x * d.y - r.y * d.x);
}

int Find(std::vector<int>* parent, int i) {
  while ((*parent)[i] != i) i = (*parent)[i] = (*parent)[(*parent)[i]];
  return i;
}

// Median of the first `count` readings met walking from u0 in direction
// `step` (+1 / -1) over at most `reach` pixels: bands of no reading beside a
// depth edge (the Kinect's projector shadow) are crossed.
double SideMedianDepth(const cv::Mat& depth, int v, int u0, int step, int count, int reach) {
  std::vector<double> vals;
  for (int k = 0; k < reach && static_cast<int>(vals.size()) < count; ++k) {
    const int u = u0 + step * k;
    if (u < 0 || u >= depth.cols) break;
    const float z = depth.at<float>(v, u);
    if (z > 0) vals.push_back(z);
  }
  return Median(&vals);
}

DoorJamb AnalyseJamb(const DoorInput& in, const LineSegment2& line, const DoorOptions& o) {
  DoorJamb jamb;
  jamb.line = line;
  const cv::Mat& depth = in.depth_m;
  const std::vector<cv::Point> samples = SamplePixels(line, o.sample_step_px, depth.size());
  int votes[3] = {0, 0, 0}, both = 0;
  std::vector<double> near1, far1, near2, far2;
  for (const cv::Point& p : samples) {
    const double zl = SideMedianDepth(depth, p.y, p.x - o.side_offset_px, -1, o.side_band_px, o.side_reach_px);
    const double zr = SideMedianDepth(depth, p.y, p.x + o.side_offset_px, +1, o.side_band_px, o.side_reach_px);
    if (!(std::isfinite(zl) && std::isfinite(zr))) continue;
    ++both;
    if (zr - zl >= o.min_step_m && zr - zl <= o.max_step_m) ++votes[1], near1.push_back(zl), far1.push_back(zr);
    else if (zl - zr >= o.min_step_m && zl - zr <= o.max_step_m) ++votes[2], near2.push_back(zr), far2.push_back(zl);
  }
  if (both == 0) return jamb;
  const int type = votes[1] >= votes[2] ? 1 : 2;
  if (votes[type] < o.min_type_fraction * both) return jamb;
  jamb.type = type;
  jamb.near_depth_m = Median(type == 1 ? &near1 : &near2);
  jamb.far_depth_m = Median(type == 1 ? &far1 : &far2);
  // Edge pixels: walking from the near side towards the far side, the last
  // near reading before the first far one; the edge lies half a pixel on.
  const int toward_far = type == 1 ? 1 : -1;
  const double split = 0.5 * (jamb.near_depth_m + jamb.far_depth_m);
  std::vector<double> xs, zs, hs;
  for (const cv::Point& p : samples) {
    int last_near = -1;
    float last_z = 0;
    for (int k = -o.side_offset_px - 2; k <= o.side_reach_px; ++k) {
      const int u = p.x + toward_far * k;
      if (u < 0 || u + 1 >= depth.cols) break;
      const float z = depth.at<float>(p.y, u);
      if (!(z > 0)) {
        if (last_near >= 0) break;  // the no-reading band beside the edge starts
        continue;
      }
      if (z > split) break;
      last_near = u, last_z = z;
    }
    if (last_near < 0) continue;
    const int other = last_near + toward_far;
    if (other < 0 || other >= depth.cols) continue;
    const Eigen::Vector3d ray = 0.5 * (in.rays->Ray(last_near, p.y) + in.rays->Ray(other, p.y));
    const Eigen::Vector3d edge = in.floor->ToFloor(ray * last_z);
    xs.push_back(edge.x()), zs.push_back(edge.z()), hs.push_back(edge.y());
  }
  if (xs.size() < 3) {
    jamb.type = 0;
    return jamb;
  }
  jamb.edge_xz = Eigen::Vector2d(Median(&xs), Median(&zs));
  std::sort(hs.begin(), hs.end());
  jamb.bottom_m = hs[hs.size() / 10];
  jamb.top_m = hs[hs.size() - 1 - hs.size() / 10];
  return jamb;
}

// A column: the pixels whose rays share one bearing (x / z in the floor
// frame, seen from the camera's floor point) within a bin as wide as
// column_step_px image columns at the principal point. A vertical edge in the
// world keeps one bearing at every height, so a door post is one column even
// where the pitched camera leans it across image columns.
struct DoorColumn {
  std::vector<int> pixels;  // v * width + u of the bin's pixels, row by row
  bool valid = false;
  Eigen::Vector2d xz = Eigen::Vector2d::Zero();
  double bearing = 0.0;  // median x / z of its band points (the column's direction in the floor frame)
  double range = 0.0;
  double surface_top_m = 0.0;  // highest band point on the column's median surface
  // The height where the column's highest ray reaches its median range:
  // how high it could see a wall standing there (valid columns only).
  double view_top_m = 0.0;
  // The farthest floor point of the column (floor seen through a doorway
  // whose room is beyond the band's reach or the sensor's range).
  bool has_floor = false;
  Eigen::Vector2d floor_far_xz = Eigen::Vector2d::Zero();
  // The farthest point more than below_floor_m under the floor (a lower
  // level seen past an edge), if any.
  bool has_below = false;
  Eigen::Vector2d below_far_xz = Eigen::Vector2d::Zero();
  // The farthest point at a step's height (step_min_height_m up to the
  // band), if any: treads seen through an opening stairs rise from.
  bool has_step = false;
  Eigen::Vector2d step_far_xz = Eigen::Vector2d::Zero();
};

// The floor-frame direction of pixel (u, v)'s ray.
Eigen::Vector3d FloorRay(const DoorInput& in, int u, int v) {
  return in.floor->floor_from_cam_linear() * in.rays->Ray(u, v);
}

std::vector<DoorColumn> BandColumns(const DoorInput& in, const DoorOptions& o) {
  // Indexed by v * width + u below (a column's pixel list).
  const cv::Mat pts = in.points_in_floor.isContinuous() ? in.points_in_floor : in.points_in_floor.clone();
  const cv::Vec3f* point = pts.ptr<cv::Vec3f>(0);
  const int width = pts.cols, height = pts.rows;
  // Bins of bearing, left to right; the bin width is column_step_px pixels
  // at the principal point.
  const core::PinholeCamera& camera = in.rays->camera();
  const double step = o.column_step_px / camera.fx;
  const Eigen::Matrix3d& r = in.floor->floor_from_cam_linear();
  // bearing = (row 0 of r . ray) / (row 2 of r . ray), ray = (x, y, 1).
  // Image columns with no reading at all lie outside the measured field
  // (the Kinect's 8-pixel band on the right, a stereo matcher's band on the
  // left): their pixels belong to no bin, neither seen nor silent.
  std::vector<char> measured(width, 0);
  for (int v = 0; v < height; ++v) {
    const float* depth = in.depth_m.ptr<float>(v);
    for (int u = 0; u < width; ++u) measured[u] |= depth[u] > 0.0f;
  }
  std::vector<float> bearing(static_cast<size_t>(width) * height, std::numeric_limits<float>::quiet_NaN());
  double lo = 1e9, hi = -1e9;
  for (int v = 0; v < height; ++v) {
    const float* rx = in.rays->RayX(v);
    const float* ry = in.rays->RayY(v);
    float* out = &bearing[static_cast<size_t>(v) * width];
    for (int u = 0; u < width; ++u) {
      if (!measured[u]) continue;
      const double dz = r(2, 0) * rx[u] + r(2, 1) * ry[u] + r(2, 2);
      if (dz <= 1e-6) continue;  // looking back or straight down
      const double b = (r(0, 0) * rx[u] + r(0, 1) * ry[u] + r(0, 2)) / dz;
      if (std::abs(b) > 20.0) continue;
      out[u] = static_cast<float>(b);
      lo = std::min(lo, b), hi = std::max(hi, b);
    }
  }
  std::vector<DoorColumn> columns;
  if (!(hi > lo)) return columns;
  const int bins = std::min(4 * width, static_cast<int>((hi - lo) / step) + 1);
  columns.resize(bins);
  std::vector<int> bin_of(bearing.size(), -1), count(bins, 0);
  for (size_t p = 0; p < bearing.size(); ++p) {
    if (std::isnan(bearing[p])) continue;
    bin_of[p] = std::min(bins - 1, static_cast<int>((bearing[p] - lo) / step));
    ++count[bin_of[p]];
  }
  for (int i = 0; i < bins; ++i) columns[i].pixels.reserve(count[i]);
  for (size_t p = 0; p < bearing.size(); ++p) {
    if (bin_of[p] >= 0) columns[bin_of[p]].pixels.push_back(static_cast<int>(p));
  }
  std::vector<double> xs, zs, rs, ts;
  for (DoorColumn& c : columns) {
    xs.clear(), zs.clear(), rs.clear(), ts.clear();
    double floor_far = -1.0, below_far = -1.0, step_far = -1.0;
    for (int p : c.pixels) {
      const cv::Vec3f& q = point[p];
      if (std::isnan(q[1])) continue;
      // The farthest point of a level: floor, below the floor, step-high.
      const auto keep_farthest = [&q](double* far, Eigen::Vector2d* xz) {
        const double r = std::hypot(q[0], q[2]);
        if (r > *far) *far = r, *xz = Eigen::Vector2d(q[0], q[2]);
      };
      if (std::abs(q[1]) <= o.floor_band_m) {
        keep_farthest(&floor_far, &c.floor_far_xz);
      } else if (q[1] < -o.below_floor_m) {
        keep_farthest(&below_far, &c.below_far_xz);
      } else if (q[1] >= o.step_min_height_m && q[1] < o.band_min_height_m) {
        keep_farthest(&step_far, &c.step_far_xz);
      }
      if (q[1] < o.band_min_height_m || q[1] > o.band_max_height_m) continue;
      const double r = std::hypot(q[0], q[2]);
      if (r > o.max_distance_m) continue;
      xs.push_back(q[0]), zs.push_back(q[2]), rs.push_back(r);
      if (q[2] > 0) ts.push_back(q[0] / q[2]);
    }
    c.has_floor = floor_far > 0.0;
    c.has_below = below_far > 0.0;
    c.has_step = step_far > 0.0;
    if (static_cast<int>(xs.size()) >= o.min_band_points) {
      c.valid = true;
      c.range = Median(&rs);
      c.xz = Eigen::Vector2d(Median(&xs), Median(&zs));
      c.bearing = ts.empty() ? c.xz.x() / std::max(1e-6, c.xz.y()) : Median(&ts);
      const double tol = o.wall_inlier_m + o.wall_inlier_per_m * c.range;
      double top = -1e9;
      for (int p : c.pixels) {
        const cv::Vec3f& q = point[p];
        if (std::isnan(q[1]) || q[1] < o.band_min_height_m) continue;
        if (std::abs(std::hypot(q[0], q[2]) - c.range) <= tol + 0.05) top = std::max<double>(top, q[1]);
      }
      c.surface_top_m = top;
      // Geometric, not the highest reading: a column whose upper rays
      // returned nothing (an opening onto a room beyond range) still saw
      // that no wall stands there.
      // (The pixels are in row order and a ray's elevation falls down the
      // image: the bin's first rows hold its highest ray.)
      double view = -1e9;
      const int first_row = c.pixels.front() / width;
      for (int p : c.pixels) {
        if (p / width > first_row + 2) break;
        const Eigen::Vector3d d = FloorRay(in, p % width, p / width);
        const double horizontal = std::hypot(d.x(), d.z());
        if (horizontal > 1e-9) view = std::max(view, in.floor->camera_height_m() + c.range * d.y() / horizontal);
      }
      c.view_top_m = view;
    }
  }
  // Drop the bins no pixel fell in (the bearing range's far ends).
  columns.erase(std::remove_if(columns.begin(), columns.end(), [](const DoorColumn& c) { return c.pixels.empty(); }),
                columns.end());
  return columns;
}

// Whether column c looks through the wall line (a, dir, facing normal
// nrm): of the column's pixels whose rays meet the wall's vertical plane
// between band_min_height_m and band_max_height_m, at least min_band_points
// and a no_return_min_fraction share returned no reading or one from at
// least min_gap_depth_m behind the wall (beyond the band's max_distance_m).
// An active sensor's silence there means the surface is beyond its range
// (an open doorway onto a deep room) where a wall would have answered. On
// success `along` is where the column meets the wall line at mid-band. (The
// caller also asks that the column's floor reach the wall line: a stairwell
// or a drop seen past a side wall's end is silent too, but its floor ends
// short of the line.)
bool SilentThroughWall(const DoorInput& in, const DoorColumn& c, const Eigen::Vector2d& a, const Eigen::Vector2d& dir,
                       const Eigen::Vector2d& nrm, const DoorOptions& o, double* along) {
  const int width = in.depth_m.cols;
  const double cam_height = in.floor->camera_height_m();
  const double to_wall = nrm.dot(a);  // from the camera (the floor frame's origin), nrm facing away
  int expected = 0, silent = 0;
  double along_sum = 0.0;
  for (int p : c.pixels) {
    const int v = p / width, u = p % width;
    const Eigen::Vector3d d = FloorRay(in, u, v);
    const double rate = nrm.x() * d.x() + nrm.y() * d.z();
    if (rate <= 1e-9) continue;  // the ray runs parallel to the wall or away from it
    const double t = to_wall / rate;
    const double height = cam_height + t * d.y();
    if (height < o.band_min_height_m || height > o.band_max_height_m) continue;
    ++expected;
    // Silent, or answered from well behind the wall (t is the ray's camera
    // depth at the wall: the rays have unit z).
    const float depth = in.depth_m.at<float>(v, u);
    if (depth > 0.0f && depth < t + o.min_gap_depth_m) continue;
    ++silent;
    along_sum += dir.dot(Eigen::Vector2d(t * d.x(), t * d.z()) - a);
  }
  if (expected < o.min_band_points || silent < o.no_return_min_fraction * expected) return false;
  *along = along_sum / silent;
  return true;
}

// One wall line facing the camera and every column classed against it.
class WallView {
 public:
  enum Kind { kNone, kWall, kDeeper, kOther };

  WallView(const DoorInput& in, const DoorOptions& o, const std::vector<DoorColumn>& columns, const FloorLineFit& wall,
           const Eigen::Vector2d& nrm)
      : in_(in), o_(o), columns_(columns), a_(wall.a), dir_((wall.b - wall.a).normalized()), nrm_(nrm),
        facing_cos_(nrm.dot((0.5 * (wall.a + wall.b)).normalized())), n_(static_cast<int>(columns.size())),
        kind_(n_, kNone), off_(n_, 0.0), along_(n_, 0.0) {
    for (int i = 0; i < n_; ++i) Classify(i);
  }

  // Every door in the wall: gaps between wall columns and, with
  // o.partial, gaps running from a wall's end to the measured field's edge.
  void Doors(std::vector<Door>* doors) const {
    int first_wall = -1, last_wall = -1;
    for (int i = 0; i < n_; ++i) {
      if (kind_[i] != kWall) continue;
      if (first_wall < 0) first_wall = i;
      if (last_wall >= 0 && i > last_wall + 1) Judge(last_wall, i, doors);
      last_wall = i;
    }
    if (o_.partial && first_wall >= 0) {
      Judge(-1, first_wall, doors);
      Judge(last_wall, n_, doors);
    }
  }

 private:
  void Classify(int i) {
    const DoorColumn& c = columns_[i];
    if (!c.valid) {
      // Nothing in the band, but floor seen well behind the wall line: the
      // column looks through an opening.
      if (c.has_floor && nrm_.dot(c.floor_far_xz - a_) >= o_.min_gap_depth_m) {
        kind_[i] = kDeeper;
        off_[i] = nrm_.dot(c.floor_far_xz - a_);
        along_[i] = dir_.dot(c.floor_far_xz - a_);
      } else if (o_.no_return_opening && c.has_floor &&
                 nrm_.dot(c.floor_far_xz - a_) >= -o_.no_return_max_floor_gap_m) {
        double along_at_wall = 0.0;
        if (SilentThroughWall(in_, c, a_, dir_, nrm_, o_, &along_at_wall)) {
          kind_[i] = kDeeper;
          off_[i] = o_.min_gap_depth_m;
          along_[i] = along_at_wall;
        }
      }
      return;
    }
    off_[i] = nrm_.dot(c.xz - a_);
    along_[i] = dir_.dot(c.xz - a_);
    if (std::abs(off_[i]) <= Tolerance(i)) kind_[i] = kWall;
    else if (off_[i] >= o_.min_gap_depth_m) kind_[i] = kDeeper;
    else kind_[i] = kOther;
  }

  double Tolerance(int k) const { return o_.wall_inlier_m + o_.wall_inlier_per_m * columns_[k].range; }

  // Wall columns among the 2 min_side_columns seen columns from i on.
  int SideSupport(int i, int step) const {
    int count = 0, seen = 0;
    for (int k = i; k >= 0 && k < n_ && seen < 2 * o_.min_side_columns; k += step) {
      if (kind_[k] == kNone) continue;
      ++seen;
      if (kind_[k] == kWall) ++count;
    }
    return count;
  }

  // Edges: where the wall ends, at its last column k beside the gap.
  // (a) As an occluding edge: the column's bearing (exact to the pixel),
  // moved half a column step on into the gap (the boundary lies between it
  // and the next column) and o.edge_fattening_px back out of it (a matcher
  // gives the wall's depth to the pixels of the opening within about half
  // its correlation window of the edge), met with the wall line (fitted over
  // many columns): the depth noise of the column stays out. (b) The column's
  // own point along the wall: where the jamb's reveal is in view (the camera
  // between the posts) the wall's tolerance takes in the reveal's first
  // centimetres, whose bearings lie inside the opening. The edge is the
  // outer of (a) and (b). (Not the last column in front of the gap's depth:
  // that is the reveal, the open leaf or a reading mixed across the depth
  // edge, and widens the door; docs/hazards.md, "Doors: stereo near the
  // door, widths, door memory".)
  double EdgeAlong(int k, int outward) const {
    double t = columns_[k].bearing;
    const int k_out = k + outward;
    if (k_out >= 0 && k_out < n_ && kind_[k_out] == kWall) {
      const double per_px = (t - columns_[k_out].bearing) / o_.column_step_px;
      t += per_px * (0.5 * o_.column_step_px - o_.edge_fattening_px);
    }
    const double den = dir_.x() - t * dir_.y();
    if (std::abs(den) < 1e-9) return along_[k];
    const double by_bearing = (t * a_.y() - a_.x()) / den;
    return outward < 0 ? std::min(by_bearing, along_[k]) : std::max(by_bearing, along_[k]);
  }

  // A post hidden behind something nearer: the first seen column inside the
  // gap (k0 + step onwards, up to `stop`) lies in front of the wall. The wall
  // then reappears from behind the occluder, not at the post, and the
  // opening's width is unknown.
  bool Occluded(int k0, int step, int stop) const {
    for (int k = k0 + step; k != stop; k += step) {
      if (kind_[k] == kNone) continue;
      return kind_[k] == kOther && off_[k] < -Tolerance(k);
    }
    return false;
  }

  // The wall beside the gap (from k0 outward) is tall: its highest point over
  // the side's wall columns, over at least 2 min_side_columns columns and
  // jamb_reach_m along the wall (with the camera pitched, a post leans in the
  // image, and the columns just beside its foot look through the opening
  // higher up); or as tall as the view reaches there, less a margin (a low
  // box seen where the view would show more of a wall is no post).
  bool JambOk(int k0, int step) const {
    double top = -1e9, view = -1e9;
    int seen = 0;
    for (int k = k0; k >= 0 && k < n_; k += step) {
      if (kind_[k] == kNone) continue;
      if (seen >= 2 * o_.min_side_columns && std::abs(along_[k] - along_[k0]) > o_.jamb_reach_m) break;
      ++seen;
      if (columns_[k].valid) view = std::max(view, columns_[k].view_top_m);
      if (kind_[k] == kWall) top = std::max(top, columns_[k].surface_top_m);
    }
    return top >= std::min(o_.min_jamb_top_m, view - o_.jamb_view_margin_m);
  }

  // The wall runs on from its last column k0 beside the gap, outward, for at
  // least min_post_wall_m along the line (see DoorOptions), or on out of the
  // measured field (a doorway at the image's edge shows little wall beyond
  // its post).
  bool PostWallOk(int k0, int step) const {
    if (o_.min_post_wall_m <= 0.0) return true;
    for (int k = k0; k >= 0 && k < n_; k += step) {
      if (kind_[k] == kNone) continue;
      if (kind_[k] == kWall) {
        if (std::abs(along_[k] - along_[k0]) >= o_.min_post_wall_m) return true;
        continue;
      }
      // Hidden by something in front of the wall, or a wall turning at a
      // corner: on; an opening seen behind the line ends the wall.
      if (kind_[k] == kOther) continue;
      return false;
    }
    return true;
  }

  // The gap between wall columns lo and hi; lo = -1 / hi = n: the measured
  // field's edge (a partial door: one post out of the field).
  void Judge(int lo, int hi, std::vector<Door>* doors) const {
    if (hi <= lo + 1) return;
    const bool left_edge = lo < 0, right_edge = hi >= n_;
    int deeper = 0, other = 0, down = 0, up = 0, outer_deeper = -1;
    for (int k = lo + 1; k < hi; ++k) {
      if (kind_[k] == kDeeper) {
        ++deeper;
        // The opening looks down onto a lower level (a stairwell or a drop
        // behind the wall line): not a door onto a room.
        if (columns_[k].has_below && nrm_.dot(columns_[k].below_far_xz - a_) > 0.0) ++down;
        // ... or up a flight rising from the wall line: step-high surfaces
        // there or beyond it, and no floor going on through.
        if (columns_[k].has_step && nrm_.dot(columns_[k].step_far_xz - a_) > -Tolerance(k) &&
            !(columns_[k].has_floor && nrm_.dot(columns_[k].floor_far_xz - a_) > o_.up_floor_through_m))
          ++up;
        if (outer_deeper < 0 || right_edge) outer_deeper = k;  // the deeper column nearest the field's edge
      } else if (kind_[k] == kOther) {
        ++other;
      }
    }
    if (deeper < 2 || deeper < o_.min_deeper_fraction * (deeper + other) || down > o_.max_down_fraction * deeper ||
        up > o_.max_up_fraction * deeper)
      return;
    if (!left_edge && SideSupport(lo, -1) < o_.min_side_columns) return;
    if (!right_edge && SideSupport(hi, +1) < o_.min_side_columns) return;
    // Within the range where the wall band is wider than the noise.
    const double range = std::max(left_edge ? 0.0 : columns_[lo].range, right_edge ? 0.0 : columns_[hi].range);
    if (in_.depth_noise_per_m * range * range > o_.max_noise_to_wall_band * (o_.wall_inlier_m + o_.wall_inlier_per_m * range))
      return;
    if (!left_edge && Occluded(lo, +1, hi)) return;
    if (!right_edge && Occluded(hi, -1, lo)) return;
    if (!left_edge && !JambOk(lo, -1)) return;
    if (!right_edge && !JambOk(hi, +1)) return;
    if (!left_edge && !PostWallOk(lo, -1)) return;
    if (!right_edge && !PostWallOk(hi, +1)) return;
    // A partial door runs to the field's edge: the last seen column there
    // looks through the opening; its far end is that column's point on the
    // wall line, and the width seen is a lower bound.
    if (left_edge || right_edge) {
      const int step = left_edge ? +1 : -1;
      for (int k = left_edge ? 0 : n_ - 1; k != (left_edge ? hi : lo); k += step) {
        if (kind_[k] == kNone) continue;
        if (kind_[k] != kDeeper) return;
        break;
      }
    }
    const double t0 = left_edge ? along_[outer_deeper] : EdgeAlong(lo, -1);
    const double t1 = right_edge ? along_[outer_deeper] : EdgeAlong(hi, +1);
    const double width = t1 - t0;
    const bool partial = left_edge || right_edge;
    if (width > o_.max_width_m || width < (partial ? o_.partial_min_width_m : o_.min_width_m)) return;
    if (partial && facing_cos_ < std::cos(o_.partial_max_view_angle_deg * M_PI / 180.0)) return;
    Door door;
    const Eigen::Vector2d pa = a_ + t0 * dir_, pb = a_ + t1 * dir_;
    door.segment.a_in_floor = Eigen::Vector3d(pa.x(), 0.0, pa.y());
    door.segment.b_in_floor = Eigen::Vector3d(pb.x(), 0.0, pb.y());
    door.distance_m = HorizontalDistanceToSegment(door.segment);
    door.width_m = width;
    door.passable = width >= o_.passable_width_m;
    door.partial = partial;
    if (door.distance_m <= (partial ? o_.partial_max_distance_m : o_.max_distance_m)) doors->push_back(door);
  }

  const DoorInput& in_;
  const DoorOptions& o_;
  const std::vector<DoorColumn>& columns_;
  const Eigen::Vector2d a_, dir_, nrm_;
  const double facing_cos_;  // the wall normal against the line of sight to its middle
  const int n_;
  std::vector<Kind> kind_;
  std::vector<double> off_, along_;
};

// Gaps in the walls facing the camera (see DoorOptions).
std::vector<Door> WallGaps(const DoorInput& in, const DoorOptions& o) {
  const std::vector<DoorColumn> columns = BandColumns(in, o);
  std::vector<FloorPoint2> points;
  for (size_t i = 0; i < columns.size(); ++i) {
    if (!columns[i].valid) continue;
    points.push_back({columns[i].xz.x(), columns[i].xz.y(), static_cast<int>(i)});
  }
  const std::vector<FloorLineFit> walls = FitFloorLines(points, o.wall_inlier_m, o.wall_inlier_per_m,
                                                        o.min_wall_columns, 0.3, o.max_walls, 120, 17);
  std::vector<Door> doors;
  for (const FloorLineFit& wall : walls) {
    const Eigen::Vector2d dir = (wall.b - wall.a).normalized();
    Eigen::Vector2d nrm(-dir.y(), dir.x());
    const Eigen::Vector2d mid = 0.5 * (wall.a + wall.b);
    if (nrm.dot(mid) < 0) nrm = -nrm;
    if (nrm.dot(mid.normalized()) < std::cos(o.max_wall_view_angle_deg * M_PI / 180.0)) continue;
    WallView(in, o, columns, wall, nrm).Doors(&doors);
  }
  // A partial door that is part of a door measured whole (its midpoint on
  // that door's segment, within partial_overlap_m) is that door's piece.
  std::vector<Door> kept;
  for (const Door& d : doors) {
    bool piece = false;
    if (d.partial) {
      const Eigen::Vector3d mid = 0.5 * (d.segment.a_in_floor + d.segment.b_in_floor);
      for (const Door& whole : doors) {
        if (whole.partial) continue;
        piece = piece || HorizontalDistanceToSegment(whole.segment, mid) <= o.partial_overlap_m;
      }
    }
    if (!piece) kept.push_back(d);
  }
  return kept;
}

}  // namespace

bool DoorOptions::Check(std::string* why) const {
  if (column_step_px < 1 || min_band_points < 1 || !(band_max_height_m > band_min_height_m))
    return Fail(why, "doors column step, band points and height band out of range");
  if (!(wall_inlier_m > 0 && wall_inlier_per_m >= 0 && min_wall_columns >= 2 && max_walls >= 1 &&
        max_wall_view_angle_deg > 0 && max_wall_view_angle_deg <= 90))
    return Fail(why, "doors wall fit options out of range");
  if (!(no_return_min_fraction > 0 && no_return_min_fraction <= 1))
    return Fail(why, "doors.no_return_min_fraction must lie in (0, 1]");
  if (!(min_gap_depth_m > 0 && floor_band_m > 0 && min_deeper_fraction > 0 && min_deeper_fraction <= 1 && min_side_columns >= 1))
    return Fail(why, "doors gap options out of range");
  if (!(step_min_height_m > floor_band_m && step_min_height_m < band_min_height_m && up_floor_through_m >= 0 &&
        max_up_fraction >= 0 && max_up_fraction <= 1))
    return Fail(why, "doors step options out of range (step_min_height_m between floor_band_m and band_min_height_m)");
  if (!(max_tilt_deg > 0 && max_tilt_deg <= 90)) return Fail(why, "doors.max_tilt_deg must lie in (0, 90]");
  if (!(merge_angle_deg >= 0 && merge_distance_px >= 0 && merge_gap_px >= 0)) return Fail(why, "doors merge options must be >= 0");
  if (side_offset_px < 1 || side_band_px < 1 || sample_step_px < 1 || side_reach_px < side_band_px) return Fail(why, "doors side bands must be >= 1 px");
  if (!(min_type_fraction > 0 && min_type_fraction <= 1)) return Fail(why, "doors.min_type_fraction must lie in (0, 1]");
  if (!(min_step_m > 0 && max_step_m > min_step_m)) return Fail(why, "doors needs 0 < min_step_m < max_step_m");
  if (!(min_width_m > 0 && max_width_m > min_width_m && passable_width_m > 0))
    return Fail(why, "doors needs 0 < min_width_m < max_width_m and passable_width_m > 0");
  if (!(max_noise_to_wall_band > 0)) return Fail(why, "door.max_noise_to_wall_band must be > 0");
  if (!(max_wall_difference_m > 0 && min_jamb_height_m >= 0 && max_distance_m > 0))
    return Fail(why, "doors wall difference, jamb height and distance out of range");
  if (!(edge_fattening_px >= 0)) return Fail(why, "doors.edge_fattening_px must be >= 0");
  if (!(min_post_wall_m >= 0)) return Fail(why, "doors.min_post_wall_m must be >= 0");
  return memory.Check(why);
}

std::vector<LineSegment2> MergeVerticalLines(const std::vector<LineSegment2>& lines, const DoorOptions& o) {
  std::vector<LineSegment2> vertical;
  for (const LineSegment2& l : lines) {
    if (TiltFromVerticalDeg(l) <= o.max_tilt_deg) vertical.push_back(l);
  }
  const int n = static_cast<int>(vertical.size());
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const LineSegment2& a = vertical[i];
      const LineSegment2& b = vertical[j];
      const cv::Point2d da = DownDir(a), db = DownDir(b);
      const double angle = std::acos(std::min(1.0, std::abs(da.dot(db)))) * 180.0 / M_PI;
      if (angle > o.merge_angle_deg) continue;
      const cv::Point2d mb(0.5 * (b.a.x + b.b.x), 0.5 * (b.a.y + b.b.y));
      const cv::Point2d ma(0.5 * (a.a.x + a.b.x), 0.5 * (a.a.y + a.b.y));
      if (0.5 * (PerpDistance(a, mb) + PerpDistance(b, ma)) > o.merge_distance_px) continue;
      const double a0 = std::min(a.a.y, a.b.y), a1 = std::max(a.a.y, a.b.y);
      const double b0 = std::min(b.a.y, b.b.y), b1 = std::max(b.a.y, b.b.y);
      const double gap = std::max(a0, b0) - std::min(a1, b1);
      if (gap > o.merge_gap_px) continue;
      parent[Find(&parent, i)] = Find(&parent, j);
    }
  }
  std::vector<std::vector<int>> groups(n);
  for (int i = 0; i < n; ++i) groups[Find(&parent, i)].push_back(i);
  std::vector<LineSegment2> out;
  for (const auto& g : groups) {
    if (g.empty()) continue;
    // x = m y + c through all end points (length-weighted), spanning the group's rows.
    double sw = 0, sy = 0, sx = 0, syy = 0, sxy = 0, y0 = 1e18, y1 = -1e18;
    for (int i : g) {
      const LineSegment2& l = vertical[i];
      const double w = std::max(1.0, l.LengthPx());
      for (const cv::Point2f& p : {l.a, l.b}) {
        sw += w, sy += w * p.y, sx += w * p.x, syy += w * p.y * p.y, sxy += w * p.x * p.y;
        y0 = std::min<double>(y0, p.y), y1 = std::max<double>(y1, p.y);
      }
    }
    const double den = sw * syy - sy * sy;
    const double m = std::abs(den) > 1e-9 ? (sw * sxy - sy * sx) / den : 0.0;
    const double c = (sx - m * sy) / sw;
    out.push_back({cv::Point2f(static_cast<float>(m * y0 + c), static_cast<float>(y0)),
                   cv::Point2f(static_cast<float>(m * y1 + c), static_cast<float>(y1))});
  }
  return out;
}

DoorResult DetectDoors(const DoorInput& input, const DoorOptions& options) {
  WS_CHECK(input.rays && input.floor, "door input needs rays and the floor frame");
  WS_CHECK(input.depth_m.type() == CV_32F, "door input depth must be CV_32F");
  DoorResult result;
  for (const LineSegment2& line : MergeVerticalLines(input.discontinuity_lines, options)) {
    result.jambs.push_back(AnalyseJamb(input, line, options));
  }
  std::sort(result.jambs.begin(), result.jambs.end(), [](const DoorJamb& a, const DoorJamb& b) {
    return a.line.a.x + a.line.b.x < b.line.a.x + b.line.b.x;
  });
  const int rows = input.depth_m.rows;
  auto tall_enough = [&](const DoorJamb& j) {
    const bool reaches_bottom = std::max(j.line.a.y, j.line.b.y) >= rows - 12;
    const bool reaches_top = std::min(j.line.a.y, j.line.b.y) <= 12;
    if (!reaches_bottom && j.bottom_m > options.max_jamb_bottom_m) return false;
    return j.top_m - j.bottom_m >= options.min_jamb_height_m || (reaches_top && reaches_bottom);
  };
  if (options.geometric) {
    WS_CHECK(input.points_in_floor.type() == CV_32FC3 && input.points_in_floor.size() == input.depth_m.size(),
             "door input points_in_floor must be CV_32FC3 on the depth grid");
    result.doors = WallGaps(input, options);
    return result;
  }
  const int n = static_cast<int>(result.jambs.size());
  for (int i = 0; i < n; ++i) {
    const DoorJamb& left = result.jambs[i];
    if (left.type != 1 || !tall_enough(left)) continue;
    for (int j = i + 1; j < n; ++j) {
      const DoorJamb& right = result.jambs[j];
      if (right.type != 2) continue;
      // The first Type 2 to the right of the Type 1 (the seed's grouping).
      if (!tall_enough(right)) break;
      const double dl = left.edge_xz.norm(), dr = right.edge_xz.norm();
      if (std::abs(dl - dr) > options.max_wall_difference_m) break;
      const double width = (right.edge_xz - left.edge_xz).norm();
      if (width < options.min_width_m || width > options.max_width_m) break;
      Door door;
      door.segment.a_in_floor = Eigen::Vector3d(left.edge_xz.x(), 0, left.edge_xz.y());
      door.segment.b_in_floor = Eigen::Vector3d(right.edge_xz.x(), 0, right.edge_xz.y());
      door.distance_m = HorizontalDistanceToSegment(door.segment);
      if (door.distance_m > options.max_distance_m) break;
      door.width_m = width;
      door.passable = width >= options.passable_width_m;
      result.doors.push_back(door);
      i = j;
      break;
    }
  }
  return result;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, DoorOptions* o, core::OptionRegistry* r) {
  r->AddBool(prefix + "geometric", &o->geometric,
             "Door method: true = gaps in the walls facing the camera (floor-frame column points); false = the seed's "
             "jamb line pairs");
  r->AddInt(
      prefix + "column_step_px", &o->column_step_px, 1, 64, "px",
      "Wall-gap method: every n-th image column gives one point, the median (x, z) of its points in the height band");
  r->AddInt(prefix + "min_band_points", &o->min_band_points, 1, 4096, "",
            "Wall-gap method: a column needs at least this many points in the height band to give a point");
  r->AddDouble(prefix + "band_min_height_m", &o->band_min_height_m, 0.0, 3.0, "m",
               "Wall-gap method: bottom (m above the floor) of the height band of the column points, above skirtings "
               "and low furniture");
  r->AddDouble(prefix + "band_max_height_m", &o->band_max_height_m, 0.0, 3.0, "m",
               "Wall-gap method: top (m above the floor) of the height band of the column points");
  r->AddDouble(prefix + "wall_inlier_m", &o->wall_inlier_m, 0.0, 1.0, "m",
               "Wall-gap method: a column point lies on a wall line within this (m) + wall_inlier_per_m x its range");
  r->AddDouble(prefix + "wall_inlier_per_m", &o->wall_inlier_per_m, 0.0, 1.0, "",
               "Wall-gap method: range-proportional part of the wall line's inlier band (m per m of range)");
  r->AddInt(prefix + "min_wall_columns", &o->min_wall_columns, 2, 4096, "",
            "Wall-gap method: a wall line (sequential RANSAC on the column points) needs at least this many columns");
  r->AddInt(prefix + "max_walls", &o->max_walls, 1, 100, "",
            "Wall-gap method: most wall lines fitted per frame (sequential RANSAC on the column points)");
  r->AddDouble(prefix + "max_wall_view_angle_deg", &o->max_wall_view_angle_deg, 0.0, 90.0, "deg",
               "Wall-gap method: a wall faces the camera, its normal within this (deg) of the line of sight; side "
               "walls are left alone");
  r->AddDouble(
      prefix + "min_gap_depth_m", &o->min_gap_depth_m, 0.0, 20.0, "m",
      "Wall-gap method: a gap column lies at least this (m) behind the wall line, or shows floor that far behind it");
  r->AddDouble(
      prefix + "floor_band_m", &o->floor_band_m, 0.0, 0.5, "m",
      "Wall-gap method: points within this height (m) of the floor are floor, for columns seeing through a doorway");
  r->AddBool(prefix + "no_return_opening", &o->no_return_opening,
            "Wall-gap method: a column whose rays at the wall's band heights returned nothing sees through the wall "
            "(set from the depth model: no return means far)");
  r->AddDouble(prefix + "no_return_min_fraction", &o->no_return_min_fraction, 0.0, 1.0, "",
               "Wall-gap method, no_return_opening: share of a column's wall-band pixels that must have returned "
               "nothing");
  r->AddDouble(prefix + "no_return_max_floor_gap_m", &o->no_return_max_floor_gap_m, 0.0, 10.0, "m",
               "Wall-gap method, no_return_opening: the column's farthest floor point lies at most this (m) short "
               "of the wall line");
  r->AddDouble(prefix + "jamb_reach_m", &o->jamb_reach_m, 0.0, 5.0, "m",
               "Wall-gap method: the wall beside a gap is judged tall over its columns within this (m) along the "
               "wall of the post (and at least 2 min_side_columns of them)");
  r->AddDouble(prefix + "min_post_wall_m", &o->min_post_wall_m, 0.0, 5.0, "m",
               "Wall-gap method: the wall beside a gap runs on from the post for at least this (m) along the line "
               "(0 = not checked; a table's or chair's leg lined up with others ends within centimetres)");
  r->AddBool(prefix + "partial", &o->partial,
            "Wall-gap method: also report a door whose one post is out of the measured field (partial: true; "
            "width_m is the width seen, a lower bound)");
  r->AddDouble(prefix + "partial_min_width_m", &o->partial_min_width_m, 0.0, 5.0, "m",
               "Wall-gap method: a partial door shows at least this width (m) of opening");
  r->AddDouble(prefix + "partial_max_distance_m", &o->partial_max_distance_m, 0.0, 100.0, "m",
               "Wall-gap method: partial doors are reported within this horizontal distance (m)");
  r->AddDouble(prefix + "partial_max_view_angle_deg", &o->partial_max_view_angle_deg, 0.0, 90.0, "deg",
               "Wall-gap method: a partial door's wall faces the camera within this angle (deg)");
  r->AddDouble(prefix + "partial_overlap_m", &o->partial_overlap_m, 0.0, 10.0, "m",
               "Wall-gap method: a partial door whose midpoint lies within this (m) of a whole door's segment is "
               "dropped (a piece of that door)");
  r->AddDouble(prefix + "jamb_view_margin_m", &o->jamb_view_margin_m, 0.0, 5.0, "m",
               "Wall-gap method: where the view ends below min_jamb_top_m, the wall beside a gap reaches to within "
               "this (m) of the view's top");
  r->AddDouble(prefix + "step_min_height_m", &o->step_min_height_m, 0.0, 2.0, "m",
               "Wall-gap method: points from this high up to the band are step-high (treads seen through an opening)");
  r->AddDouble(prefix + "up_floor_through_m", &o->up_floor_through_m, 0.0, 5.0, "m",
               "Wall-gap method: a column whose floor reaches this far behind the wall line sees the floor go on "
               "through the opening");
  r->AddDouble(prefix + "max_up_fraction", &o->max_up_fraction, 0.0, 1.0, "fraction",
               "Wall-gap method: a gap is no door when more than this share of its deeper columns see step-high "
               "surfaces from the wall line on and no floor going on through (stairs up set in a wall opening)");
  r->AddDouble(prefix + "below_floor_m", &o->below_floor_m, 0.0, 5.0, "m",
               "Wall-gap method: points this far (m) under the floor plane are a lower level");
  r->AddDouble(prefix + "max_down_fraction", &o->max_down_fraction, 0.0, 1.0, "",
               "Wall-gap method: a gap is no door when more than this share of its deeper columns see a lower "
               "level behind the wall line (a stairwell or a drop)");
  r->AddDouble(prefix + "min_deeper_fraction", &o->min_deeper_fraction, 0.0, 1.0, "",
               "Wall-gap method: fraction of a gap's columns that must be seen behind the wall (at least two)");
  r->AddInt(prefix + "min_side_columns", &o->min_side_columns, 1, 1000, "",
            "Wall-gap method: wall columns a gap needs on each side, among the valid columns next to it");
  r->AddDouble(prefix + "min_jamb_top_m", &o->min_jamb_top_m, 0.0, 3.0, "m",
               "Wall-gap method: the wall beside a gap must reach this high (m; furniture ends lower) unless the view "
               "ends below it");
  r->AddDouble(prefix + "edge_fattening_px", &o->edge_fattening_px, 0.0, 64.0, "px",
               "Wall-gap method: how far (px) the depth matcher fattens the wall into the opening (stereo: half its "
               "window); 0 = none");
  r->AddDouble(prefix + "max_tilt_deg", &o->max_tilt_deg, 0.0, 90.0, "deg",
               "Line method: depth-discontinuity lines within this angle (deg) of the image columns are jamb "
               "candidates (seed 4.3.5)");
  r->AddDouble(prefix + "merge_angle_deg", &o->merge_angle_deg, 0.0, 90.0, "deg",
               "Line method: jamb lines merge when parallel within this (deg) (seed Fig. 4.26)");
  r->AddDouble(
      prefix + "merge_distance_px", &o->merge_distance_px, 0.0, 4096.0, "px",
      "Line method: jamb lines merge when their mean perpendicular distance is below this (px) (seed Fig. 4.26)");
  r->AddDouble(prefix + "merge_gap_px", &o->merge_gap_px, 0.0, 4096.0, "px",
               "Line method: jamb lines merge when the vertical gap between them is below this (px) (seed Fig. 4.26)");
  r->AddInt(prefix + "side_offset_px", &o->side_offset_px, 1, 256, "px",
            "Line method: the depth band on each side of a jamb line starts this many pixels from it");
  r->AddInt(prefix + "side_band_px", &o->side_band_px, 1, 256, "px",
            "Line method: each side's depth is the median of its first this many readings from the offset (px)");
  r->AddInt(
      prefix + "side_reach_px", &o->side_reach_px, 1, 1024, "px",
      "Line method: a side band looks up to this far (px) for its readings, across the Kinect's shadow beside a jamb");
  r->AddInt(prefix + "sample_step_px", &o->sample_step_px, 1, 256, "px",
            "Line method: a jamb line is sampled every this many pixels for its side depths");
  r->AddDouble(prefix + "min_type_fraction", &o->min_type_fraction, 0.0, 1.0, "",
               "Line method: fraction of a line's samples that must agree on its type (which side is deeper)");
  r->AddDouble(prefix + "min_step_m", &o->min_step_m, 0.0, 20.0, "m",
               "Line method: smallest depth step (m) across a jamb between its near and far side (the seed: 0.5)");
  r->AddDouble(prefix + "max_step_m", &o->max_step_m, 0.0, 20.0, "m",
               "Line method: largest depth step (m) across a jamb between its near and far side (the seed: 2)");
  r->AddDouble(
      prefix + "max_wall_difference_m", &o->max_wall_difference_m, 0.0, 5.0, "m",
      "Line method: both jambs' near sides lie on one wall: their horizontal distances differ by at most this (m)");
  r->AddDouble(prefix + "min_width_m", &o->min_width_m, 0.0, 5.0, "m",
               "Narrowest opening (m) reported as a door; narrower gaps between jambs or walls are ignored");
  r->AddDouble(prefix + "max_width_m", &o->max_width_m, 0.0, 5.0, "m",
               "Widest opening (m) reported as a door; wider gaps between jambs or walls are ignored");
  r->AddDouble(
      prefix + "passable_width_m", &o->passable_width_m, 0.0, 5.0, "m",
      "A door is passable from this clear width (m) on (ADA 2010 404.2.3: 0.815 m; 0.80 m in many European codes)");
  r->AddDouble(prefix + "min_jamb_height_m", &o->min_jamb_height_m, 0.0, 3.0, "m",
               "Line method: a jamb's visible part must span at least this height (m) unless it spans the whole image");
  r->AddDouble(
      prefix + "max_jamb_bottom_m", &o->max_jamb_bottom_m, 0.0, 3.0, "m",
      "Line method: a jamb must start below this height (m; it stands on the floor) unless it leaves the image");
  r->AddDouble(
      prefix + "max_distance_m", &o->max_distance_m, 0.0, 20.0, "m",
      "Doors farther than this (m, horizontal) are not reported; the wall-gap method ignores points beyond it too");
  r->AddDouble(prefix + "max_noise_to_wall_band", &o->max_noise_to_wall_band, 0.0, 10.0, "",
               "Wall-gap method: a gap is judged only where the depth noise sigma_z is at most this share of the "
               "wall's inlier band");
  RegisterOptions(prefix + "memory.", &o->memory, r);
}

}  // namespace wheelsight::detect
